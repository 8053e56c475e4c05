# The default scene: the Land et al. 2015 truncated ellipsoid as a lattice-like particle
# cloud, with Land problem-3 fibres, the tags endo/epi/base/apex and their exact surface
# normals and areas, written to out/default/ (open run.xdmf in ParaView).
# A later issue turns this into the beating ventricle.
scene: default
description: Land et al. 2015 ellipsoid with fibres and tags (geometry only)

geometry:
  plugin: geometry/land_ellipsoid
  resolution: 1 mm

fibres:
  plugin: geometry/fibres_land_p3

sph:
  kernel: wendland_c2
  neighbours: 40

output:
  fields: [X, volume, transmural, fibre, sheet, sheet_normal]

probes:
  endo_apex: [0 mm, 0 mm, -17 mm]
  epi_apex: [0 mm, 0 mm, -20 mm]
