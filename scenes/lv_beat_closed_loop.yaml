# scenes/lv_beat.yaml with the closed-loop circulation of Regazzoni et al. 2022 instead of the
# Windkessel: the LV is the 3D cavity `lv`, the atria and the RV stay 0D (the paper's
# parameters), all at the LV's period of 0.8 s: the RV contracts with the LV (RV_tC = 0.1 s),
# the atria 0.16 s before (LA_tC = RA_tC = 0.74 s). Everything else is lv_beat's.
scene: lv_beat_closed_loop
time: {end: 1.61 s}
output: {fields: [x, e_fibre, sigma_1D, J, activation_time], every: 20 ms, series_every: 1 ms}
geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 5 mm}
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: 5.0e-4 m^2/s              # tuned to the spacing (lv_beat.yaml)
  ar: 0.387
  cycle_length: 0.8 s
  tau_close: 175 ms
  regions: [{shape: set, set: endo, scale: 10}]
  stimuli:
    - {shape: apex, radius: 10 mm, amplitude: 5 1/ms, duration: 2 ms, start: 0.1 s}
sarcomere:
  plugin: sarcomere/bestel_clement_sorine
  activation: ep
  Es: 1 MPa
  sigma0: 450 kPa
mech:
  plugin: mech/tlsph
  integrator: verlet
  law: {plugin: guccione, C: 1 kPa, poisson_ratio: 0.499}
  viscosity_alpha: 1
lv: {plugin: mech/cavity, wall: endo, lid: base}
circulation:
  plugin: circulation/closed_loop
  LV_cavity: lv
  period: 0.8 s
  LA_tC: 0.74 s
  RA_tC: 0.74 s
  RV_tC: 0.1 s
base: {plugin: bc/fixed, set: base}
pericardium: {plugin: bc/pericardium, set: epi, exclude: base}
