# A 20 x 7 x 3 mm slab with fibres along x (the N-version EP benchmark geometry of
# Niederer et al. 2011), as a 0.5 mm vertex lattice. Geometry only for now.
scene: slab
geometry:
  plugin: geometry/box
  size: [20 mm, 7 mm, 3 mm]
  spacing: 0.5 mm
fibres:
  plugin: geometry/fibres_constant
  direction: [1, 0, 0]
sph:
  kernel: cubic_spline
  smoothing_length: 0.6 mm
probes:
  p1: [0 mm, 0 mm, 0 mm]
  p8: [20 mm, 7 mm, 3 mm]
  p9: [10 mm, 3.5 mm, 1.5 mm]
