# The idealised left ventricle of ep_lv.yaml with a basal scar, over two beats at a cycle
# length of 0.8 s (75 bpm), as in the thesis' Appendix A.1. The scar (zero conductivity) is a
# sphere of 7 mm in the septal wall near the base; around it a grey zone of 14 mm conducts at
# a tenth of healthy tissue and has a shorter action potential (tau_close x 0.5).
#  - Activation is delayed around the scar: ep.activation_latest against ep_lv.yaml's.
#  - The grey zone repolarises early and is re-excited by the tissue around it while that is
#    still depolarised; the wave comes back out long before the next beat: premature
#    re-activation, the thesis' re-entry (ep.reactivations > 0, ep.first_reactivation).
# Variants: a scar that still conducts (`--set ep.regions.1.scale=0.1`), or no pathology
# (`--set ep.regions=[]`).
scene: ep_lv_scar
time: {end: 1.6 s}
output: {every: 10 ms, fields: [ep_v, activation_time, activations, conductivity_scale]}
geometry: {plugin: geometry/land_ellipsoid, scale: 2.5, resolution: 1 mm}
fibres: {plugin: geometry/fibres_helix}
sph: {kernel: wendland_c2, support_radius: 3 mm}
ep:
  plugin: ep/mitchell_schaeffer
  cycle_length: 0.8 s
  stimuli:
    - {shape: apex, radius: 5 mm, amplitude: 5 1/ms, duration: 2 ms}
  regions:
    - {shape: sphere, centre: [-21 mm, 0 mm, 0 mm], radius: 14 mm, scale: 0.1, tau_close_scale: 0.5}
    - {shape: sphere, centre: [-21 mm, 0 mm, 0 mm], radius: 7 mm, scale: 0}
probes:
  apex: [0 mm, 0 mm, -50 mm]
  grey: [-21 mm, 0 mm, 10 mm]
  remote: [21 mm, 0 mm, 0 mm]
