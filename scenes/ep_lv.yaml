# Electrophysiology of an idealised left ventricle: the Land et al. 2015 truncated ellipsoid
# scaled by 2.5 (endocardium 17.5 x 42.5 mm, epicardium 25 x 50 mm, wall 7.5 mm), rule-based
# helix fibres (+60 deg endocardium to -60 deg epicardium), stimulated at the apex for 2 ms.
# The activation spreads from the apex to the base (summary: ep.activation_latest).
scene: ep_lv
time: {end: 200 ms}
output: {every: 10 ms, fields: [ep_v, activation_time, repolarisation_time, apd]}
geometry: {plugin: geometry/land_ellipsoid, scale: 2.5, resolution: 1 mm}
fibres: {plugin: geometry/fibres_helix}
sph: {kernel: wendland_c2, support_radius: 3 mm}   # the thesis' kernel size
ep:
  plugin: ep/mitchell_schaeffer
  stimuli:
    - {shape: apex, radius: 5 mm, amplitude: 5 1/ms, duration: 2 ms}
probes:
  apex: [0 mm, 0 mm, -50 mm]
  mid: [25 mm, 0 mm, -20 mm]
  base: [25 mm, 0 mm, 12 mm]
