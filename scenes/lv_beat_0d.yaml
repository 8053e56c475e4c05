# The beat of lv_beat.yaml on the reduced 0D ventricle (Caruel et al. 2014, MODEL.md section 6):
# the same EP, sarcomere and Windkessel, with the 3D mechanics (mech/tlsph, its cavity, the
# fixed base and the pericardium) swapped for mech/sphere0d and the geometry for a spherical
# shell. Nothing else changes, so the two scenes compare the mechanics alone.
#
# The sphere has lv_beat's cavity and wall volumes at rest (106.8 mL and 138.7 mL, from
# `build/bin/cardiosph run scenes/lv_beat.yaml`: lv.volume_reference, geometry.volume):
# R0 = (3 V_cavity / 4 pi)^(1/3) = 29.4 mm, d0 = 9.4 mm. The shell that carries the EP's
# activation times (the sarcomere's stress is their volume-weighted mean over it) is the
# truncated sphere of those radii at lv_beat's spacing (5 mm), base plane at z = 17.5 mm, with
# lv_beat's fibres, stimulus and fast endocardial layer. The probes lie in its mid-wall.
# What it gives: docs/RESULTS.md (command: build/bin/cardiosph run scenes/lv_beat_0d.yaml; the
# metrics are those of the second beat, 0.8-1.6 s).
scene: lv_beat_0d
time: {end: 1.61 s}             # two beats, and a step into a third: both beats complete
output: {fields: [x, e_fibre, sigma_1D, J, activation_time], every: 20 ms, series_every: 1 ms}
geometry:
  plugin: geometry/land_ellipsoid
  endo_short: 29.4 mm
  endo_long: 29.4 mm
  epi_short: 38.8 mm
  epi_long: 38.8 mm
  base_z: 17.5 mm
  resolution: 5 mm
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: 5.0e-4 m^2/s              # tuned to the spacing (lv_beat.yaml)
  ar: 0.387
  cycle_length: 0.8 s
  tau_close: 175 ms              # APD 296 ms, a human one at 75 bpm (the default 150: 255 ms)
  regions: [{shape: set, set: endo, scale: 10}]   # a fast endocardial layer (lv_beat.yaml)
  stimuli:
    - {shape: apex, radius: 10 mm, amplitude: 5 1/ms, duration: 2 ms, start: 0.1 s}
sarcomere:
  plugin: sarcomere/bestel_clement_sorine
  activation: ep
  Es: 1 MPa
  sigma0: 450 kPa
lv:
  plugin: mech/sphere0d
  law: {plugin: guccione, C: 1 kPa, poisson_ratio: 0.499}
  radius: 29.4 mm
  thickness: 9.4 mm
wk:
  plugin: circulation/windkessel
  cavity: lv
  period: 0.8 s
  ventricular_onset: 0.1 s
  isovolumic_compliance: 4e-12 m^3/Pa
probes:                          # mid-wall: the apex, the equator, near the base
  apex: {at: [0 mm, 0 mm, -34.1 mm], fields: [ep_v, sigma_1D, e_fibre]}
  mid: {at: [34.1 mm, 0 mm, 0 mm], fields: [ep_v, sigma_1D, e_fibre]}
  base: {at: [29 mm, 0 mm, 15 mm], fields: [ep_v, sigma_1D, e_fibre]}
