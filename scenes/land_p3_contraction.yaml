# Land et al. 2015, problem 3: the truncated ellipsoid with the problem-3 fibres (helix
# angle 90 deg - 180 deg t), Guccione C = 2 kPa, bf = 8, bt = 2, bfs = 4, an endocardial
# pressure of 15 kPa and an active tension Ta = 60 kPa along the fibres (S = Ta f0 (x) f0),
# both ramped together; the base fixed in all directions. Solved to its static state.
# The benchmark's tissue is incompressible: poisson_ratio 0.4999 (kappa = 5000 mu0) puts the
# apexes within 0.5% of the limit kappa -> infinity and J in [0.995, 1.002] (VERIFICATION.md,
# "Problem 3 towards the incompressible limit"); 0.495, the thesis' value, is 4-5% short.
scene: land_p3_contraction
time: {end: 1 s, dt: 1 s}      # one quasi-static step: the static state of the full load
output: {fields: [X, x, J]}
geometry: {plugin: geometry/land_ellipsoid, resolution: 0.6 mm}  # VERIFICATION.md: its distance to finer runs
fibres: {plugin: geometry/fibres_land_p3}
sph: {kernel: wendland_c2, neighbours: 20}
mech:
  plugin: mech/tlsph
  integrator: quasi_static
  law: {plugin: guccione, C: 2 kPa, bf: 8, bt: 2, bfs: 4, poisson_ratio: 0.4999}
  pressure: 15 kPa
  pressure_set: endo
  ramp: 1 s                    # the load at the step's end is the full load
  tolerance: 1e-6
  viscosity_alpha: 0.1         # damps the high-frequency ringing that stalls the relaxation;
                               # it vanishes with v, so the static state is the same
active: {plugin: sarcomere/prescribed, tension: 60 kPa, ramp: 1 s}
base: {plugin: bc/fixed, set: base}
# The cavity: volume and flow as the global fields lv.volume and lv.flow (metrics lv.volume).
lv: {plugin: mech/cavity, wall: endo, lid: base}
# The benchmark's long-axis lines (v = 0, apex to base) at the endocardium, midwall and
# epicardium: metrics strains.<line>.<k>.{s, x, y, z, e_circ, e_long, e_trans}.
strains:
  plugin: mech/strain_lines
  lines:
    - {name: endo, ellipsoid: [7 mm, 17 mm, 0]}
    - {name: mid, ellipsoid: [8.5 mm, 18.5 mm, 0]}
    - {name: epi, ellipsoid: [10 mm, 20 mm, 0]}
probes:
  endo_apex: [0 mm, 0 mm, -17 mm]
  epi_apex: [0 mm, 0 mm, -20 mm]
