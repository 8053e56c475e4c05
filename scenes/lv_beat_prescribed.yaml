# scenes/lv_beat.yaml without the EP: the same beating left ventricle, with the activation
# prescribed instead (sarcomere `activation: prescribed`: onset 0.1 s at the endocardial apex,
# spreading at 1 m/s, APD 0.3 s). Sarcomere -> TL-SPH with Guccione <-> the thesis' valve law
# and Windkessel, on a human-sized truncated ellipsoid (the Land et al. 2015 shape scaled by 3.5:
# endocardium 24.5 x 59.5 mm, epicardium 35 x 70 mm, base at z = 17.5 mm; 107 mL at rest) with
# helical fibres (+60 deg endocardium to -60 deg epicardium), the base fixed and the epicardium
# inside a fitted ellipsoid pericardium. Two beats at 0.8 s. Use it where the activation
# sequence is an input (a sweep over its speed or APD, or an activation map from data).
#
# Calibration (as lv_beat's):
#   * Es = 1 MPa (the thesis' range is 0.45-300 MPa): the default 10 MPa with mu = 70 Pa s relaxes
#     at Es/mu = 1.4e5 1/s, which limits the step to 7 us with mech.sarcomere_scheme: explicit
#     (the default implicit scheme steps at 33-70 us with it).
#   * sigma0 = 450 kPa: the piecewise Starling factor is 0.22-0.3 at these strains.
#   * poisson_ratio 0.499: J stays in [0.855, 1.062], not incompressible.
# What it gives (1666 particles, 2 threads, 41 s; the metrics are those of the second beat,
# 0.8-1.6 s; command: build/bin/cardiosph run scenes/lv_beat_prescribed.yaml --threads 2):
#   EDV 138.8 mL, ESV 65.5 mL, EF 52.8%, peak pressure 18.35 kPa (137.6 mmHg), end-diastolic
#   pressure 1.07 kPa; filling 0.348 s, isovolumetric contraction 0.069 s, ejection 0.264 s,
#   isovolumetric relaxation 0.120 s; the loop closes to 0.02% of EDV (lv.cycle_change);
#   arterial pressure 72-133 mmHg.
# The step (the tissue's wave limit, with the sarcomere's implicit step; 3 sub-steps at most in
#   systole) is converged: ESV 65.4762 mL here (41 s), 65.4766 with --set mech.cfl=0.35 (76 s);
#   peak pressure within 0.001%.
scene: lv_beat_prescribed
time: {end: 1.61 s}             # two beats, and a step into a third: both beats complete
output: {fields: [x, e_fibre, sigma_1D, J], every: 20 ms, series_every: 1 ms}
geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 5 mm}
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
