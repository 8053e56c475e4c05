# scenes/lv_beat.yaml at 2 mm: 20,591 particles, like the thesis' canine LV (about 20,000), for
# one beat from rest. Everything else is lv_beat's; docs/RESULTS.md has what it gives and
# docs/BENCHMARKS.md where its time goes.
scene: lv_beat_fine
time: {end: 0.81 s}             # one beat, and a step into the next: it completes
output: {fields: [x, e_fibre, sigma_1D, J], every: 40 ms, series_every: 1 ms}
geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 2 mm}
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
sarcomere:
  plugin: sarcomere/bestel_clement_sorine
  activation: prescribed
  onset: 0.1 s
  period: 0.8 s
  apd: 0.3 s
  speed: 1 m/s
  origin: [0 mm, 0 mm, -59.5 mm]   # the endocardial apex
  Es: 1 MPa
  sigma0: 450 kPa
mech:
  plugin: mech/tlsph
  integrator: verlet             # 4x cheaper than rk4 here, and the same beat (header)
  law: {plugin: guccione, C: 1 kPa, poisson_ratio: 0.499}
  viscosity_alpha: 1
lv: {plugin: mech/cavity, wall: endo, lid: base}
wk: {plugin: circulation/windkessel, cavity: lv, period: 0.8 s, ventricular_onset: 0.1 s}
base: {plugin: bc/fixed, set: base}
pericardium: {plugin: bc/pericardium, set: epi, exclude: base}
