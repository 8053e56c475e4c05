# Throughput case of issue 4 (the thesis' configuration): about 51,000 particles with about
# 60 neighbours each, 150 ms of simulated time at dt = 0.1 ms (1,500 steps). The idealised LV
# of scenes/ep_lv.yaml at a spacing of 1.055 mm, support radius 2.62 mm. bench/run_ep.sh
# times it.
scene: ep_lv_bench
time: {end: 150 ms}
output: {fields: [activation_time]}
geometry: {plugin: geometry/land_ellipsoid, scale: 2.5, resolution: 1.055 mm}
fibres: {plugin: geometry/fibres_helix}
sph: {kernel: wendland_c2, support_radius: 2.62 mm}
ep:
  plugin: ep/mitchell_schaeffer
  dt: 0.1 ms
  stimuli:
    - {shape: apex, radius: 5 mm, amplitude: 5 1/ms, duration: 2 ms}
