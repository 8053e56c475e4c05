# Land et al. 2015, problem 1: a 10 x 1 x 1 mm beam, fibres along x, the face x = 0
# clamped, a follower pressure of 4 Pa on the face z = 0, Guccione C = 2 kPa, bf = 8,
# bt = 2, bfs = 4, nearly incompressible (equivalent Poisson ratio 0.495, the thesis').
# Solved to its static state by dynamic relaxation, in one quasi-static step (the load
# continued over 20 ms of pseudo-time). Reported: `tip`, the deformed (10, 0.5, 1) mm (the FEM consensus z is 4.17 mm),
# and the strains along the centre line.
# 8 divisions put the tip on a particle: (10*8 + 1)(8 + 1)^2 = 6561 particles.
scene: land_p1_beam
time: {end: 1 s, dt: 1 s}      # one quasi-static step: the static state of the full load
output: {fields: [X, x, J]}
geometry: {plugin: geometry/land_beam, divisions: 8}
fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}
sph: {kernel: wendland_c2, neighbours: 20}
mech:
  plugin: mech/tlsph
  integrator: quasi_static
  law: {plugin: guccione, C: 2 kPa, bf: 8, bt: 2, bfs: 4, poisson_ratio: 0.495}
  pressure: 4 Pa
  pressure_set: z0
  ramp: 1 s                    # the load at the step's end is the full load
  tolerance: 1e-6
clamp: {plugin: bc/fixed, set: x0}
# The benchmark's centre line, points every 1 mm: metrics strains.centre.<k>.{s, x, y, z,
# e_x, e_y, e_z}. The top line ends at the tip, so strains.top.10.z is the tip's z also
# when no particle sits at (10, 0.5, 1) mm (an odd number of divisions).
strains:
  plugin: mech/strain_lines
  lines:
    - {name: centre, from: [0, 0.5 mm, 0.5 mm], to: [10 mm, 0.5 mm, 0.5 mm], points: 11}
    - {name: top, from: [0, 0.5 mm, 1 mm], to: [10 mm, 0.5 mm, 1 mm], points: 11}
probes:
  tip: [10 mm, 0.5 mm, 1 mm]
