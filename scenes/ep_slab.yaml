# The slab of the N-version EP benchmark (Niederer et al. 2011): 20 x 7 x 3 mm, fibres
# along x, a 1.5 mm cube stimulated at the corner (0, 0, 0), here with the Mitchell-Schaeffer
# model. The activation time at the far corner p8 is the benchmark's headline number;
# tools/verify/verify.py compares the whole map with the finite-difference reference
# (tools/ep_grid) and refines this scene's spacing and support radius.
# The operator: minimal positive stencils (correction positive) with a support of 2 spacings,
# which keep a maximum principle and are exact for quadratic fields; on the thin fronts of
# d_f = 1e-4 m^2/s they reach the far corner within 2% at 0.125 mm (docs/VERIFICATION.md,
# "Electrophysiology with thin fronts"). Keep the support at 2 spacings when refining: it
# suffices here because the fibres follow a lattice axis; with oblique fibres use 2.5. On a
# relaxed random cloud (geometry.fill=blue_noise) use correction entropic.
scene: ep_slab
time: {end: 80 ms}
output: {every: 10 ms, fields: [ep_v, activation_time]}
geometry: {plugin: geometry/box, size: [20 mm, 7 mm, 3 mm], spacing: 0.25 mm}
fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}
sph: {kernel: wendland_c2, support_radius: 0.5 mm}   # 2 spacings
ep:
  plugin: ep/mitchell_schaeffer
  operator: pair
  correction: positive
  stimuli:
    - {shape: box, min: [0, 0, 0], max: [1.5 mm, 1.5 mm, 1.5 mm], amplitude: 1 1/ms, duration: 2 ms}
probes:
  p1: [0 mm, 0 mm, 0 mm]
  p8: [20 mm, 7 mm, 3 mm]
  p9: [10 mm, 3.5 mm, 1.5 mm]
