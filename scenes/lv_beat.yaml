# The beating left ventricle, coarse, the whole chain: Mitchell-Schaeffer EP -> Bestel-Clement-
# Sorine sarcomere -> TL-SPH with Guccione <-> the thesis' valve law and Windkessel, on a
# human-sized truncated ellipsoid (the Land et al. 2015 shape scaled by 3.5: endocardium
# 24.5 x 59.5 mm, epicardium 35 x 70 mm, base at z = 17.5 mm; 107 mL at rest) with helical fibres
# (+60 deg endocardium to -60 deg epicardium), the base fixed and the epicardium inside a fitted
# ellipsoid pericardium. Two beats at 0.8 s, each started by a 2 ms stimulus at the apex at
# 0.1 s (the Windkessel's ventricular onset; the atria contract before).
#
# The EP at this spacing (5 mm, three particles across the wall). Its front (0.3 mm wide) is far
# below the spacing, so the wave jumps from particle to particle; at the default d_f = 3e-4 and
# ar = 0.16 it does not conduct at all. d_f and ar are therefore tuned to the cloud, as cardiac
# codes tune conductivities to a mesh: tools/tune_cv.py --spacing 5mm --neighbours 30 finds
# d_f = 5.0e-4 m^2/s and ar = 0.387, with which a planar wave on a lattice slab of this spacing
# travels at 0.591 m/s along and 0.250 m/s across the fibres; the converged velocities of the
# default model are 0.592 and 0.237 (docs/VERIFICATION.md). At 30 and 60 degrees to the fibres
# the slab's wave runs 13% faster and 8% slower than the continuum's (--angles): the lattice's
# own anisotropy, which tuning two directions does not remove. The endocardial layer conducts
# 10 times faster, in place of the Purkinje network: without it the apex-to-base activation
# takes 276 ms, with it 121 ms (a human QRS is 80-120 ms). tau_close = 175 ms gives an APD of
# 296 ms.
#
# Calibration of the mechanics:
#   * Es = 1 MPa (the thesis' range is 0.45-300 MPa): the default 10 MPa with mu = 70 Pa s relaxes
#     at Es/mu = 1.4e5 1/s, which limits the step to 7 us with mech.sarcomere_scheme: explicit
#     (the default implicit scheme steps at 33-70 us with it).
#   * sigma0 = 450 kPa: the piecewise Starling factor is 0.22-0.3 at these strains.
#   * poisson_ratio 0.499: J stays in a band of about +-10%, not incompressible (RESULTS.md).
# What it gives: docs/RESULTS.md (command: build/bin/cardiosph run scenes/lv_beat.yaml
# --threads 2; the metrics are those of the second beat, 0.8-1.6 s).
scene: lv_beat
time: {end: 1.61 s}             # two beats, and a step into a third: both beats complete
output: {fields: [x, e_fibre, sigma_1D, J, activation_time], every: 20 ms, series_every: 1 ms}
geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 5 mm}
fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}
sph: {kernel: wendland_c2, neighbours: 30}
ep:
  plugin: ep/mitchell_schaeffer
  d_f: 5.0e-4 m^2/s              # tuned to the spacing (header)
  ar: 0.387
  cycle_length: 0.8 s
  tau_close: 175 ms              # APD 296 ms, a human one at 75 bpm (the default 150: 255 ms)
  regions: [{shape: set, set: endo, scale: 10}]   # a fast endocardial layer (header)
  stimuli:
    - {shape: apex, radius: 10 mm, amplitude: 5 1/ms, duration: 2 ms, start: 0.1 s}
sarcomere:
  plugin: sarcomere/bestel_clement_sorine
  activation: ep
  Es: 1 MPa
  sigma0: 450 kPa
mech:
  plugin: mech/tlsph
  integrator: verlet             # 4x cheaper than rk4 here, and the same beat (RESULTS.md)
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
probes:                          # mid-wall: the apex, the lateral wall at mid height, the base
  apex: {at: [0 mm, 0 mm, -64 mm], fields: [ep_v, sigma_1D, e_fibre]}
  mid: {at: [29.5 mm, 0 mm, -20 mm], fields: [ep_v, sigma_1D, e_fibre]}
  base: {at: [29.5 mm, 0 mm, 12 mm], fields: [ep_v, sigma_1D, e_fibre]}
