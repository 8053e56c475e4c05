# The thesis' third step: the factors kept by the 0D analysis (scenes/designs/thesis_3_5.yaml)
# on the coarse 3D ventricle of scenes/lv_beat.yaml, at two levels in a 2^(5-1) = 16-run half
# fraction of resolution V (E = ABCD: main effects and two-factor interactions clear of each
# other); the thesis ran a mixed 3^3 x 2^2 design, beyond this machine's time here:
#   build/bin/cardiosph sweep scenes/lv_beat.yaml --design scenes/designs/thesis_3d_2_5-1.yaml
#   /usr/bin/python3 tools/sensitivity.py out/sweep-thesis_3d_2_5-1
# Two beats, as lv_beat.yaml; the metrics are the second's.
scene: ../lv_beat.yaml   # the scene it was written for (the SCENE argument overrides it)
design: fractional
factors:
  - {key: sarcomere.sigma0, levels: [300 kPa, 600 kPa]}
  - {key: wk.atrial_low, levels: [100 Pa, 750 Pa]}
  - {key: wk.K_at, levels: [1e-6, 1e-4]}
  - {key: wk.av_delay, levels: [20 ms, 50 ms]}
  - {key: sarcomere.Es, levels: [0.45 MPa, 10 MPa]}
generators: [E = ABCD]
set: [output.every=1.61s, output.series_every=0]
metrics: [lv.edv, lv.esv, lv.v_max, lv.p_ed, lv.p_es, lv.p_max, lv.ef, lv.cycle_change, mech.j_min, mech.j_max]
