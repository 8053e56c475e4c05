# scenes/lv_beat.yaml at 2 mm: 20,591 particles, like the thesis' canine LV (about 20,000), for
# one beat from rest. The EP's d_f and ar are tuned to this spacing (tools/tune_cv.py, as
# lv_beat's are to 5 mm); everything else is lv_beat's. docs/RESULTS.md has what it gives and
# docs/BENCHMARKS.md where its time goes.
scene: lv_beat_fine
time: {end: 0.81 s}             # one beat, and a step into the next: it completes
output: {fields: [x, e_fibre, sigma_1D, J, activation_time], every: 40 ms, series_every: 1 ms}
geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 2 mm}
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: 3.03e-4 m^2/s             # tuned to 2 mm: tools/tune_cv.py --spacing 2mm --neighbours 30
  ar: 0.374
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
  integrator: verlet             # 4x cheaper than rk4 here, and the same beat (header)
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
base: {plugin: bc/fixed, set: base}
pericardium: {plugin: bc/pericardium, set: epi, exclude: base}
