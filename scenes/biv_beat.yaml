# Two ventricles in one cloud: scenes/lv_beat_closed_loop.yaml on the analytic biventricle
# (geometry/biventricle: lv_beat's LV, and an RV shell beside it whose cavity is the crescent
# between its free wall and the septum), with both ventricles 3D cavities of the closed-loop
# circulation of Regazzoni et al. 2022: the LV `lv` in the systemic loop, the RV `rv` in the
# pulmonary one; the atria stay 0D. The same tags, plug-ins and parameters as the LV scenes:
# each cavity is its own instance (wall and lid by set), the fast endocardial layer covers both
# endocardia, the fibres run +60 to -60 degrees through each shell's own wall, and the base of
# both is fixed. What it gives: docs/RESULTS.md (command: build/bin/cardiosph run
# scenes/biv_beat.yaml --threads 2; the metrics are those of the second beat).
scene: biv_beat
time: {end: 1.61 s}             # two beats, and a step into a third: both beats complete
output: {fields: [x, e_fibre, sigma_1D, J, activation_time], every: 20 ms, series_every: 1 ms}
geometry: {plugin: geometry/biventricle, resolution: 5 mm}
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: 5.0e-4 m^2/s              # tuned to the spacing (lv_beat.yaml)
  ar: 0.387
  cycle_length: 0.8 s
  tau_close: 175 ms
  regions:                       # the fast endocardial layers, for the Purkinje network
    - {shape: set, set: lv_endo, scale: 10}
    - {shape: set, set: rv_endo, scale: 10}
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
lv: {plugin: mech/cavity, wall: lv_endo, lid: base}
rv: {plugin: mech/cavity, wall: rv_endo, lid: base}
circulation:
  plugin: circulation/closed_loop
  LV_cavity: lv
  RV_cavity: rv
  period: 0.8 s
  LA_tC: 0.74 s
  RA_tC: 0.74 s
base: {plugin: bc/fixed, set: base}
pericardium: {plugin: bc/pericardium, set: epi, exclude: base}
probes:                          # mid-wall: the LV's lateral wall, the septum, the RV free wall
  lv_wall: {at: [-28 mm, 0 mm, -20 mm], fields: [ep_v, sigma_1D, e_fibre]}
  septum: {at: [28 mm, 0 mm, -20 mm], fields: [ep_v, sigma_1D, e_fibre]}
  rv_wall: {at: [64 mm, 0 mm, -20 mm], fields: [ep_v, sigma_1D, e_fibre]}
