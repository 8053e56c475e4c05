# Land et al. 2015, problem 2: the truncated ellipsoid, isotropic Guccione C = 10 kPa,
# bf = bt = bfs = 1, an endocardial pressure of 10 kPa, the base fixed in all directions.
# Solved to its static state by dynamic relaxation. Reported: the deformed z of the
# endocardial and epicardial apex, the cavity volume (metrics lv.volume), and
# the strains along the long-axis lines.
scene: land_p2_inflation
time: {end: 1 s, dt: 1 s}      # one quasi-static step: the static state of the full load
output: {fields: [X, x, J]}
geometry: {plugin: geometry/land_ellipsoid, resolution: 0.5 mm}  # VERIFICATION.md: its distance to finer runs
fibres: {plugin: geometry/fibres_land_p3}   # the law needs a frame; it is isotropic here
sph: {kernel: wendland_c2, neighbours: 20}
mech:
  plugin: mech/tlsph
  integrator: quasi_static
  law: {plugin: guccione, C: 10 kPa, bf: 1, bt: 1, bfs: 1, poisson_ratio: 0.495}
  pressure: 10 kPa
  pressure_set: endo
  ramp: 1 s                    # the load at the step's end is the full load
  tolerance: 1e-6
  viscosity_alpha: 0.1         # damps the high-frequency ringing that stalls the relaxation;
                               # it vanishes with v, so the static state is the same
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
