# scenes/lv_beat.yaml with tagged-point boundary conditions at the base instead of a fixed
# base: 24 points of the base's rims follow tracked positions, as from imaging
# (scenes/data/lv_beat_base_track.csv, written by tools/make_base_track.py: the base descends
# 5 mm along the long axis in each systole); the rest of the base is free. Everything else is
# lv_beat's.
scene: lv_beat_tagged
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
wk:
  plugin: circulation/windkessel
  cavity: lv
  period: 0.8 s
  ventricular_onset: 0.1 s
  isovolumic_compliance: 4e-12 m^3/Pa   # 4 x the default: the volume changes by 0.05 mL per
                                        # 100 mmHg while shut. It halved the shut cavity's
                                        # frequency, which limited the step when the cavity was
                                        # coupled explicitly (RESULTS.md); the implicit
                                        # coupling, the default, holds at any compliance
base: {plugin: bc/tagged, file: data/lv_beat_base_track.csv, interpolation: cubic}
pericardium: {plugin: bc/pericardium, set: epi, exclude: base}
