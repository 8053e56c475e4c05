# The Land et al. 2015 problem-1 beam (10 x 1 x 1 mm) as the thesis' 4544-particle vertex
# lattice, with fibres along x. Geometry only: the mechanics issue adds the load.
# The face x0 is the one to clamp, z0 the one to load; `tip` is the benchmark's point.
scene: beam
geometry:
  plugin: geometry/land_beam
  divisions: 7          # (10*7 + 1) * (7 + 1)^2 = 4544 particles
fibres:
  plugin: geometry/fibres_constant
  direction: [1, 0, 0]
sph:
  kernel: wendland_c2
  support_radius: 0.45 mm
probes:
  tip: [10 mm, 0.5 mm, 1 mm]
