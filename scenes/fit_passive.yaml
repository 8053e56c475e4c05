# Passive filling for the personalisation of the passive law (thesis section 7.2.2.1):
# the Land et al. 2015 truncated ellipsoid with its rule-based fibres (helix -90 to +90
# degrees), the base fixed, and the cavity pressure ramped to 6.2 mmHg over 0.112 s (the
# thesis' diastasis-to-end-diastole loading, with sigma0 = 0: no active stress). Each of the
# four frames is solved to its static state. The law starts from Omens et al. 1993:
# C = 1.2 kPa, bf = 26.7, bt = 2.0, bfs = 14.7.
#   cardiosph fit scenes/fit_passive.yaml --data TRACKS.csv --params C,bf,bt,bfs
# fits them to tracked points (docs/SCENES.md, "Fitting passive parameters"); RESULTS.md
# recovers known parameters from synthetic tracks made with this scene.
scene: fit_passive
time: {end: 0.112 s, dt: 0.028 s}   # the tracked frames: one static solve each
output: {fields: [X, x, J]}
geometry: {plugin: geometry/land_ellipsoid, resolution: 1.5 mm}
fibres: {plugin: geometry/fibres_land_p3}
sph: {kernel: wendland_c2, neighbours: 20}
mech:
  plugin: mech/tlsph
  integrator: quasi_static
  law: {plugin: guccione, C: 1.2 kPa, bf: 26.7, bt: 2.0, bfs: 14.7, poisson_ratio: 0.495}
  pressure: 6.2 mmHg
  pressure_set: endo
  ramp: 0.112 s
  tolerance: 1e-6
  viscosity_alpha: 0.1
base: {plugin: bc/fixed, set: base}
lv: {plugin: mech/cavity, wall: endo, lid: base}
