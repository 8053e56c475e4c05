# The out-of-tree law in a mechanics run: a box clamped at x0, pulled 0.2 mm at x1, relaxed
# to its static state by the installed solver, in one quasi-static step.
scene: out_of_tree_law
time: {end: 1 s, dt: 1 s}
geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}
sph: {kernel: wendland_c2, neighbours: 20}
mech:
  plugin: mech/tlsph
  integrator: quasi_static
  law: {plugin: mooney_rivlin, c1: 2 kPa, c2: 0.5 kPa, kappa: 100 kPa}
  tolerance: 1e-5
clamp: {plugin: bc/fixed, set: x0}
pull: {plugin: bc/displacement, set: x1, displacement: [0.2 mm, 0, 0], ramp: 1 s}
probes:
  middle: [2 mm, 1 mm, 1 mm]
