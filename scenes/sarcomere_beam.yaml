# The Bestel-Clement-Sorine sarcomere driving TL-SPH mechanics: the Land beam (10 x 1 x 1 mm,
# fibres along x) clamped at x = 0 contracts freely under a prescribed activation at 5 ms.
# At every RK4 stage the sarcomere takes its own implicit step to the stage's strain (the
# mechanics' default sarcomere_scheme); its series element (Es) stiffens the fibre and enters
# the step (summary.json: mech.stable_step). tests/plugins/test_sarcomere.c runs the same beam
# with the explicit scheme at two steps, and both schemes against each other.
scene: sarcomere_beam
time: {end: 50 ms}
output: {series_every: 1 ms, every: 10 ms, fields: [x, e_fibre, sigma_1D, e_c]}
geometry: {plugin: geometry/land_beam, divisions: 2}
fibres: {plugin: geometry/fibres_constant}
sph: {kernel: wendland_c2, support_radius: 1.01 mm}
sarcomere:
  plugin: sarcomere/bestel_clement_sorine
  activation: prescribed
  onset: 5 ms
  apd: 150 ms
  sigma0: 40 kPa
  Es: 2 MPa
mech:
  plugin: mech/tlsph
  integrator: rk4
  law: {plugin: guccione, poisson_ratio: 0.45}
  damping: 0.2
clamp: {plugin: bc/fixed, set: x0}
probes:
  tip: {at: [10 mm, 0.5 mm, 0.5 mm], fields: [x, e_fibre, sigma_1D]}
