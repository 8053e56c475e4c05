# A cloud read from a file (coordinates in mm, volumes in mm^3, tag bit 0 = bottom face).
# Normals and areas of `bottom` come from the SPH indicator-gradient estimate, since a
# cloud file carries no surface.
scene: point_cloud
geometry:
  plugin: geometry/point_cloud
  file: data/cube_cloud.csv      # relative to this scene's folder
  length_unit: 1 mm
  tag_names: [bottom]
fibres:
  plugin: geometry/fibres_constant
sph:
  kernel: wendland_c2
  support_radius: 1.1 mm
  surfaces: indicator
  surface_sets: [bottom]
