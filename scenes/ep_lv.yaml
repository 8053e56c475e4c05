# Electrophysiology of an idealised left ventricle: the Land et al. 2015 truncated ellipsoid
# scaled by 2.5 (endocardium 17.5 x 42.5 mm, epicardium 25 x 50 mm, wall 7.5 mm), rule-based
# helix fibres (+60 deg endocardium to -60 deg epicardium), stimulated at the apex for 2 ms.
# The activation spreads from the apex to the base (summary: ep.activation_latest).
# The operator: positive weights exact for quadratic fields (correction entropic) with a
# support of 2.5 spacings, where every row has such weights for fibres oblique to the
# lattice (at 2 spacings about 1.5% have none). Keep the support at 2.5 spacings when
# refining (geometry.resolution).
scene: ep_lv
time: {end: 200 ms}
output: {every: 10 ms, fields: [ep_v, activation_time, repolarisation_time, apd]}
geometry: {plugin: geometry/land_ellipsoid, scale: 2.5, resolution: 1 mm}
fibres: {plugin: geometry/fibres_helix}
sph: {kernel: wendland_c2, support_radius: 2.5 mm}   # 2.5 spacings (the thesis: 3 mm)
ep:
  plugin: ep/mitchell_schaeffer
  correction: entropic
  stimuli:
    - {shape: apex, radius: 5 mm, amplitude: 5 1/ms, duration: 2 ms}
probes:
  apex: [0 mm, 0 mm, -50 mm]
  mid: [25 mm, 0 mm, -20 mm]
  base: [25 mm, 0 mm, 12 mm]
