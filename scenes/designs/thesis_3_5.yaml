# The thesis' second step (chapter 6): the factors that came out strongest in the screening
# (scenes/designs/thesis_2_13-6.yaml: F > 500 for some output; the five largest F of the seven
# above it are kept, as the thesis kept five) in a three-level full factorial, 3^5 = 243 runs,
# on the reduced 0D ventricle, whose linear and quadratic contrasts tell a non-linear effect:
#   build/bin/cardiosph sweep scenes/lv_beat_0d.yaml --design scenes/designs/thesis_3_5.yaml
#   /usr/bin/python3 tools/sensitivity.py out/sweep-thesis_3_5
# The middle levels are the screening's midpoints (geometric for the wide ranges).
scene: ../lv_beat_0d.yaml   # the scene it was written for (the SCENE argument overrides it)
design: full
factors:
  - {key: sarcomere.sigma0, levels: [300 kPa, 450 kPa, 600 kPa]}
  - {key: wk.atrial_low, levels: [100 Pa, 425 Pa, 750 Pa]}
  - {key: wk.K_at, levels: [1e-6, 1e-5, 1e-4]}
  - {key: wk.av_delay, levels: [20 ms, 35 ms, 50 ms]}
  - {key: sarcomere.Es, levels: [0.45 MPa, 2.1 MPa, 10 MPa]}
set: [time.end=3.21s, output.every=3.21s, output.series_every=0]   # four beats
metrics: [lv.edv, lv.esv, lv.v_max, lv.p_ed, lv.p_es, lv.p_max, lv.ef, lv.cycle_change]
