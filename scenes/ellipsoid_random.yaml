# The Land ellipsoid filled the thesis' way: random points in the bounding box at density
# 1/resolution^3, kept inside the wall. Shepard volumes, helix fibres (+60 to -60 deg),
# surface normals and areas exact on the analytic surfaces.
scene: ellipsoid_random
geometry:
  plugin: geometry/land_ellipsoid
  fill: random
  resolution: 0.8 mm
  seed: 2
fibres:
  plugin: geometry/fibres_helix
  endo_angle: 60 deg
  epi_angle: -60 deg
sph:
  kernel: wendland_c2
  neighbours: 50
  volumes: shepard
output:
  fields: [X, volume, transmural, fibre]
