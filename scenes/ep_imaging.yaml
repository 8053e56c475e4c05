# Electrophysiology on a cloud made from a surface, as from a segmented image: the wall of
# ep_lv.yaml's ventricle (endocardium 17.5 x 42.5 mm, epicardium 25 x 50 mm, base z = 12.5 mm),
# triangulated and perturbed so that it is not analytic (scenes/data/lv_surface.ply, written by
# tools/make_surface.py), filled with a relaxed random (blue-noise) cloud; the wall's frame by
# the Laplace-Dirichlet rule on the cloud, and helix fibres (+60 deg endocardium to -60 deg
# epicardium) on that frame. Stimulated at the apex for 2 ms.
scene: ep_imaging
time: {end: 200 ms}
output: {every: 10 ms, fields: [ep_v, activation_time, fibre, transmural]}
geometry:
  plugin: geometry/point_cloud
  file: data/lv_surface.ply          # face labels 0, 1, 2: endo, epi, base
  length_unit: 1 mm
  tag_names: [endo, epi, base]
  resolution: 1 mm
  fill: blue_noise
frame: {plugin: geometry/laplace_frame}
fibres: {plugin: geometry/fibres_helix}
sph: {kernel: wendland_c2, support_radius: 2.5 mm}   # 2.5 spacings: keep it when refining
ep:
  plugin: ep/mitchell_schaeffer
  correction: entropic   # positive weights; the fill gives the walls for the no-flux rows
  stimuli:
    - {shape: apex, radius: 5 mm, amplitude: 5 1/ms, duration: 2 ms}
