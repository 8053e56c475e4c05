# The cardiac elastodynamics benchmark of Arostica et al. 2025, problem 1, step 0A: active stress only (no endocardial pressure).
# Everything else as scenes/elastodynamics_step1.yaml, which documents the problem.
scene: elastodynamics_step0a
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
epi_support: {plugin: bc/robin, set: epi, alpha: 1e8 Pa/m, beta: 5e3 Pa*s/m, components: normal}
base_support: {plugin: bc/robin, set: base, alpha: 1e5 Pa/m, beta: 5e3 Pa*s/m}
probes:
  p0: {at: [25 mm, 30 mm, 0 mm], fields: [x], sample: mls}
  p1: {at: [0 mm, 30 mm, 0 mm], fields: [x], sample: mls}
