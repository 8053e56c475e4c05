# The cardiac elastodynamics benchmark of Arostica et al. 2025 (Comput. Methods Appl. Mech.
# Engrg. 435, 117485), problem 1, the monoventricle, step 1: active stress and endocardial
# pressure together, 0 to 1 s.
#   Geometry: a truncated prolate ellipsoid, long axis x, apex at -x; endocardium r_short
#   25 mm, r_long 90 mm; epicardium 35 mm, 97 mm; the base cut at the ellipsoidal angle
#   -acos(5/17) = -1.2722641 rad on the endocardium and -acos(5/20) = -1.3181161 rad on the
#   epicardium. Fibres: helix angle -60 deg (endocardium) to +60 deg (epicardium) in the
#   benchmark's frame, f0 = sin(alpha) e_mu + cos(alpha) e_theta with e_mu pointing from the
#   base to the apex; our e_long points from the apex to the base, so the same fibres are
#   endo_angle +60 deg, epi_angle -60 deg here. The benchmark's sheet s0 lies in the wall
#   across the fibre and its sheet normal is transmural: `sheet: in_plane`.
#   Material: Holzapfel-Ogden with the smooth tension switch (k = 100), I1 isochoric, I4 not;
#   U = kappa/4 (J^2 - 1 - 2 ln J), kappa = 1 MPa; viscosity eta = 100 Pa s; 1000 kg/m^3.
#   Active stress S_a = tau f0 (x) f0 and the pressure p from the benchmark's ODEs (the
#   curve plug-ins integrate them: tau peaks at 118.1 kPa, p at 16.07 kPa).
#   Epicardium: Robin along the reference normal only, t = -(alpha u.N + beta v.N) N,
#   alpha 1e8 Pa/m, beta 5e3 Pa s/m (bc/robin, components: normal); base: Robin on every
#   component, alpha 1e5 Pa/m, beta 5e3 Pa s/m; endocardium: the follower pressure of the
#   cavity lv. These are the benchmark's own conditions: under the pressure the pre-tensioned
#   normal springs make a rigid turn about the long axis cheaper, and from about 0.2 s the
#   ventricle turns and slides towards the apex (step 0B; docs/VERIFICATION.md).
# Probes p0 (25, 30, 0) mm and p1 (0, 30, 0) mm, sampled at those material points (mls); series
# every 10 ms (lv.volume, p0.x.*, ...).
# The other cases are elastodynamics_step0a/0b and _variant_a/b/c.
scene: elastodynamics_step1
time: {end: 1 s}
output: {fields: [X, x, J], every: 50 ms, series_every: 10 ms}
geometry:
  plugin: geometry/land_ellipsoid
  endo_short: 25 mm
  endo_long: 90 mm
  epi_short: 35 mm
  epi_long: 97 mm
  base_angle_endo: -1.2722641 rad
  base_angle_epi: -1.3181161 rad
  long_axis: x
  resolution: 5 mm
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg, sheet: in_plane}
sph: {kernel: wendland_c2, neighbours: 30}
mech:
  plugin: mech/tlsph
  integrator: rk4
  # In systole the pressure squeezes the epicardial apex (J to 0.7 at 5 mm) and its wave limit
  # falls to about 1.5 us, 65 sub-steps of the 100 us step at rest (docs/BENCHMARKS.md, "Tissue
  # viscosity"): room for that, not the default 64.
  max_substeps: 256
  density: 1000 kg/m^3
  tissue_viscosity: 100 Pa*s
  law:
    plugin: holzapfel_ogden
    a: 59 Pa
    b: 8.023
    af: 18472 Pa
    bf: 16.026
    as: 2481 Pa
    bs: 11.12
    afs: 216 Pa
    bfs: 11.436
    tension_only: smooth
    switch_k: 100
    kappa: 1 MPa
    volumetric: log
active: {plugin: sarcomere/prescribed, curve: arostica_active, tension: 150 kPa}
lv: {plugin: mech/cavity, wall: endo, lid: base}
lv_pressure: {plugin: circulation/prescribed, cavity: lv, curve: arostica_pressure, pressure: 16 kPa}
epi_support: {plugin: bc/robin, set: epi, alpha: 1e8 Pa/m, beta: 5e3 Pa*s/m, components: normal}
base_support: {plugin: bc/robin, set: base, alpha: 1e5 Pa/m, beta: 5e3 Pa*s/m}
probes:
  p0: {at: [25 mm, 30 mm, 0 mm], fields: [x], sample: mls}
  p1: {at: [0 mm, 30 mm, 0 mm], fields: [x], sample: mls}
