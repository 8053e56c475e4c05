# The thesis' screening design (its Table 6.1, chapter 6): 13 factors at two levels in a
# 2^(13-6) = 128-run fractional factorial, on the reduced 0D ventricle:
#   build/bin/cardiosph sweep scenes/lv_beat_0d.yaml --design scenes/designs/thesis_2_13-6.yaml
#   /usr/bin/python3 tools/sensitivity.py out/sweep-thesis_2_13-6
# The thesis' factors and where they enter this model (MODEL.md sections 4-6):
#   sigma0 (sarcomere.sigma0), k_ATP (sarcomere.k_atp), the lower aortic pressure
#   (wk.p_ve, the pressure the arteries relax to while the aortic valve is shut), R_p, Z_c,
#   the APD (ep.tau_close: the APD is 1.69 tau_close here), the AV delay (wk.av_delay), the
#   QRS duration (sarcomere.qrs, the ramp of the activation), E_s (sarcomere.Es), the lower
#   atrial pressure (wk.atrial_low), K_ar, K_at, and tau = R_p C_ar (wk.C_ar: tau / the
#   default R_p).
# Levels: the thesis' ranges where the model takes them as they are; sigma0 and the APD
# around this scene's calibration instead (its sigma0 of 450 kPa goes with the piecewise
# Starling factor, the thesis' 50-150 kPa with n0 = 1; its APD of 296 ms at 75 bpm is a human
# one, the thesis' 200-240 ms a canine one at 120 bpm), over the same relative spans; E_s up
# to 10 MPa (the thesis' 300 MPa is far beyond the typical 3-30 MPa).
# Generators: resolution IV (no main effect aliased with a two-factor interaction; 13 factors
# in 128 runs allow no more).
scene: ../lv_beat_0d.yaml   # the scene it was written for (the SCENE argument overrides it)
design: fractional
factors:
  - {key: sarcomere.sigma0, levels: [300 kPa, 600 kPa]}      # A
  - {key: sarcomere.k_atp, levels: [5 1/s, 60 1/s]}          # B
  - {key: wk.p_ve, levels: [6.5 kPa, 12 kPa]}                # C  lower aortic pressure
  - {key: wk.R_p, levels: [3e7, 3e8]}                        # D  Pa s/m^3
  - {key: wk.Z_c, levels: [1e6, 1e7]}                        # E  Pa s/m^3
  - {key: ep.tau_close, levels: [160 ms, 190 ms]}            # F  APD 270-320 ms
  - {key: wk.av_delay, levels: [20 ms, 50 ms]}               # G
  - {key: sarcomere.qrs, levels: [75 ms, 100 ms]}            # H
  - {key: sarcomere.Es, levels: [0.45 MPa, 10 MPa]}          # I
  - {key: wk.atrial_low, levels: [100 Pa, 750 Pa]}           # J  lower atrial pressure
  - {key: wk.K_ar, levels: [1e-7, 1e-4]}                     # K  m^3/(Pa s)
  - {key: wk.K_at, levels: [1e-6, 1e-4]}                     # L  m^3/(Pa s)
  - {key: wk.C_ar, levels: [3e-9, 1.5e-8]}                   # M  tau 0.4-2 s at R_p 1.33e8
generators: [H = ABCDF, I = CDE, J = BDEG, K = BCD, L = CDG, M = ABEG]
set: [time.end=3.21s, output.every=3.21s, output.series_every=0]   # four beats; the metrics: the fourth
metrics: [lv.edv, lv.esv, lv.v_max, lv.p_ed, lv.p_es, lv.p_max, lv.ef, lv.cycle_change]
