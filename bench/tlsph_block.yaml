# Throughput case of issue 3: a 60 x 18 x 18 simple-cubic block, 19,440 particles at 1 mm,
# support radius 2.01 mm (32 neighbours inside), linear elastic, clamped at x = 0, under a
# body force; 400 explicit (velocity Verlet) steps. bench/run_tlsph.sh times it.
scene: tlsph_block
time: {end: 4 ms}
output: {fields: [x]}
geometry: {plugin: geometry/box, size: [60 mm, 18 mm, 18 mm], spacing: 1 mm, fill: centred}
sph: {kernel: wendland_c2, support_radius: 2.01 mm}
mech:
  plugin: mech/tlsph
  integrator: verlet
  dt: 10 us                    # 400 steps; the stable limit is 19 us
  law: {plugin: linear, youngs_modulus: 1 MPa, poisson_ratio: 0.3}
  body_force: [0, 0, -9.81 m/s^2]
clamp: {plugin: bc/fixed, set: x0}
