/* The TL-SPH mechanics, its boundary conditions and active stress: conservation of linear
   and angular momentum, zero force under rigid rotation, the affine patch test, the cavity
   volume, the loads' directions, constraints, failures reported; the strain lines. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

#define PI 3.14159265358979323846

static tu_run run_ok(const char *yaml) {
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

/* Sum V v and sum V x x v of the final state. */
static void momenta(tu_run *r, double p[3], double l[3]) {
  const double *x = tu_field(r->s, "x"), *v = tu_field(r->s, "v"), *V = tu_field(r->s, "volume");
  for (int q = 0; q < 3; q++) p[q] = l[q] = 0;
  for (csph_index i = 0; i < r->s->reg.n_owned; i++) {
    const double *xi = x + 3 * i, *vi = v + 3 * i;
    for (int q = 0; q < 3; q++) p[q] += V[i] * vi[q];
    l[0] += V[i] * (xi[1] * vi[2] - xi[2] * vi[1]);
    l[1] += V[i] * (xi[2] * vi[0] - xi[0] * vi[2]);
    l[2] += V[i] * (xi[0] * vi[1] - xi[1] * vi[0]);
  }
}

static const char *cloud =
    "geometry: {plugin: geometry/box, size: [4 mm, 3 mm, 2 mm], spacing: 0.5 mm, "
    "fill: random, seed: 4}\n"
    "sph: {kernel: wendland_c2, neighbours: 35}\n";

START_TEST(momentum_conserved) {
  const char *integrators[2] = {"verlet", "rk4"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 2 ms}\n"
             "mech:\n  plugin: mech/tlsph\n  integrator: %s\n"
             "  law: {plugin: neo_hookean, mu: 10 kPa, poisson_ratio: 0.45}\n"
             "  viscosity_alpha: 0.04\n  viscosity_beta: 0.08\n  hourglass: 5\n"
             "kick: {plugin: test/kick, noise_x: 20 um, noise_v: 0.05 m/s, spin: 30 1/s}\n",
             cloud, integrators[k]);
    tu_run r = run_ok(yaml);
    ck_assert_int_gt(r.s->n_steps, 20);
    double p[3], l[3];
    momenta(&r, p, l);
    double ps = 0, ls = 0;
    const char *pn[3] = {"kick.p.x", "kick.p.y", "kick.p.z"},
               *ln[3] = {"kick.l.x", "kick.l.y", "kick.l.z"};
    for (int q = 0; q < 3; q++) {
      ps = fmax(ps, fabs(tu_metric(r.s, pn[q])));
      ls = fmax(ls, fabs(tu_metric(r.s, ln[q])));
    }
    ps = fmax(ps, 1e-12 * 0.05 * 24e-9); /* the noise's scale: V_total * noise_v */
    for (int q = 0; q < 3; q++) {
      double dp = fabs(p[q] - tu_metric(r.s, pn[q])), dl = fabs(l[q] - tu_metric(r.s, ln[q]));
      ck_assert_msg(dp <= 1e-10 * 0.05 * 24e-9, "%s: linear momentum drifted by %g (scale %g)",
                    integrators[k], dp, 0.05 * 24e-9);
      /* Verlet keeps angular momentum exactly; RK4 to its truncation error. */
      double tol = k == 0 ? 1e-9 : 1e-4;
      ck_assert_msg(dl <= tol * ls, "%s: angular momentum %d drifted by %g of %g", integrators[k],
                    q, dl, ls);
    }
    tu_done(&r);
  }
}
END_TEST

START_TEST(rigid_rotation_no_force) {
  const char *laws[2] = {"{plugin: neo_hookean, mu: 10 kPa}",
                         "{plugin: guccione, C: 2 kPa, bf: 8, bt: 2, bfs: 4}"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 0.1 us, dt: 0.1 us}\n"
             "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
             "mech:\n  plugin: mech/tlsph\n  integrator: rk4\n  law: %s\n"
             "  viscosity_alpha: 1\n  hourglass: 5\n"
             "kick: {plugin: test/kick, angle: 2.1}\n",
             cloud, laws[k]);
    tu_run r = run_ok(yaml);
    const double *v = tu_field(r.s, "v"), *F = tu_field(r.s, "F");
    double c = cos(2.1), s = sin(2.1), Q[9] = {c, -s, 0, s, c, 0, 0, 0, 1}, vmax = 0, ferr = 0;
    for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
      for (int q = 0; q < 3; q++) vmax = fmax(vmax, fabs(v[3 * i + q]));
      for (int q = 0; q < 9; q++) ferr = fmax(ferr, fabs(F[9 * i + q] - Q[q]));
    }
    /* A 1% strain would give about 2e-5 m/s in this step; a rotation gives round-off. */
    ck_assert_msg(vmax < 1e-9, "law %d: a rigid rotation of 2.1 rad moved particles at %g m/s", k,
                  vmax);
    ck_assert_msg(ferr < 1e-10, "law %d: F differs from the rotation by %g", k, ferr);
    tu_done(&r);
  }
}
END_TEST

START_TEST(affine_patch_exact) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 1 ns, dt: 1 ns}\n"
           "mech: {plugin: mech/tlsph, law: {plugin: svk, youngs_modulus: 30 kPa}}\n"
           "kick: {plugin: test/kick, angle: 0.4, stretch: [1.05, 0.98, 1.02], shear: 0.03}\n",
           cloud);
  tu_run r = run_ok(yaml);
  const double *F = tu_field(r.s, "F");
  double c = cos(0.4), s = sin(0.4);
  double A[9] = {1.05, 0.03, 0, 0, 0.98, 0, 0, 0, 1.02}, R[9] = {c, -s, 0, s, c, 0, 0, 0, 1}, RA[9];
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      RA[3 * a + b] = R[3 * a] * A[b] + R[3 * a + 1] * A[3 + b] + R[3 * a + 2] * A[6 + b];
  double worst = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++)
    for (int q = 0; q < 9; q++) worst = fmax(worst, fabs(F[9 * i + q] - RA[q]));
  ck_assert_msg(worst < 1e-9, "an affine motion gives F off by %g (boundaries included)", worst);
  tu_done(&r);
}
END_TEST

/* The pair loops (F, dF/dt, the stress divergence, the artificial viscosity) were rewritten
   for speed with the scheme unchanged (issue 23, part 3): a kicked random cloud with every
   pair term on (Guccione with fibres, tissue viscosity, Monaghan's viscosity, hourglass
   control) ends where the code before the rewrite put it, to round-off. The reference is that
   code's output (tests/plugins/data/tlsph_pair_loops.txt says how it was made). Round-off
   moved x by 1.5e-16, v by 2e-14 and the fibre strain rate by 4e-14 of their largest values;
   a 1% change of the viscosity's softening (0.01 h^2) moves x by 1e-6. */
START_TEST(pair_loops_reproduce_the_reference) {
  enum { N = 96 };
  static double ref[2][N][7];
  FILE *f = fopen(CSPH_SOURCE_DIR "/tests/plugins/data/tlsph_pair_loops.txt", "r");
  ck_assert_msg(f != NULL, "the reference data is missing");
  char line[1024], name[16];
  int rows = 0;
  while (fgets(line, sizeof line, f)) {
    int i;
    double *q;
    if (line[0] == '#') continue;
    ck_assert(sscanf(line, "%15s %d", name, &i) == 2 && i >= 0 && i < N);
    q = ref[strcmp(name, "rk4") == 0][i];
    ck_assert(sscanf(line, "%*s %*d %lf %lf %lf %lf %lf %lf %lf", q, q + 1, q + 2, q + 3, q + 4,
                     q + 5, q + 6) == 7);
    rows++;
  }
  fclose(f);
  ck_assert_int_eq(rows, 2 * N);
  const char *integrators[2] = {"verlet", "rk4"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.5 mm, "
             "fill: random, seed: 4}\n"
             "sph: {kernel: wendland_c2, neighbours: 35}\n"
             "time: {end: 0.3 ms}\n"
             "output: {every: 0.3 ms, fields: [x, v, e_fibre_rate]}\n"
             "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
             "mech:\n  plugin: mech/tlsph\n  integrator: %s\n"
             "  law: {plugin: guccione, C: 2 kPa, bf: 8, bt: 2, bfs: 4}\n"
             "  tissue_viscosity: 50 Pa*s\n  viscosity_alpha: 1\n  viscosity_beta: 0.5\n"
             "  hourglass: 5\n"
             "kick: {plugin: test/kick, noise_x: 20 um, noise_v: 0.05 m/s, spin: 30 1/s, "
             "stretch: [1.02, 0.99, 1]}\n",
             integrators[k]);
    tu_run r = run_ok(yaml);
    ck_assert_int_eq(r.s->reg.n_owned, N);
    const double *x = tu_field(r.s, "x"), *v = tu_field(r.s, "v"),
                 *e = tu_field(r.s, "e_fibre_rate");
    double err[3] = {0}, big[3] = {0};
    for (int i = 0; i < N; i++) {
      const double *q = ref[k][i];
      for (int c = 0; c < 3; c++) {
        err[0] = fmax(err[0], fabs(x[3 * i + c] - q[c])), big[0] = fmax(big[0], fabs(q[c]));
        err[1] = fmax(err[1], fabs(v[3 * i + c] - q[3 + c])), big[1] = fmax(big[1], fabs(q[3 + c]));
      }
      err[2] = fmax(err[2], fabs(e[i] - q[6])), big[2] = fmax(big[2], fabs(q[6]));
    }
    const char *what[3] = {"x", "v", "e_fibre_rate"};
    for (int c = 0; c < 3; c++)
      ck_assert_msg(err[c] <= 1e-11 * big[c], "%s: %s is %g from the reference (largest %g)",
                    integrators[k], what[c], err[c], big[c]);
    tu_done(&r);
  }
}
END_TEST

#ifndef CSPH_SANITIZED /* three quasi-static solves of up to 7 layers: release only */
/* A cantilever 6 x 1 x 1 mm in linear bending (neo-Hookean, mu 10 kPa, nu 0.3; x = 0
   clamped, 0.1 Pa on z = 0) with 3, 5 and 7 particle layers across it and the support of
   30 neighbours of the elastodynamics benchmark's scenes, against Timoshenko's beam:
   delta = q L^4 / (8 E I) + q L^2 / (2 k G A), k = 10 (1 + nu) / (12 + 11 nu). A wall of few
   layers is too compliant in bending: +77% at 3 layers, +15% at 5, +4% at 7 (the wall of the
   elastodynamics benchmark has 2 to 5 layers at 10 to 2.5 mm). The deflection falls
   monotonically with the layers and comes within 6% of the beam at 7. */
START_TEST(bending_converges_with_the_layers) {
  const double mu = 10e3, nu = 0.3, p = 0.1, L = 6e-3, h = 1e-3;
  double E = 2 * mu * (1 + nu), I = h * h * h * h / 12, q = p * h,
         k = 10 * (1 + nu) / (12 + 11 * nu);
  double beam = q * L * L * L * L / (8 * E * I) + q * L * L / (2 * k * mu * h * h);
  const char *spacings[3] = {"0.5 mm", "0.25 mm", "0.16666667 mm"};
  double tip[3];
  for (int c = 0; c < 3; c++) {
    char yaml[1024];
    snprintf(yaml, sizeof yaml,
             "time: {end: 1 s, dt: 1 s}\n"
             "geometry: {plugin: geometry/box, size: [6 mm, 1 mm, 1 mm], spacing: %s}\n"
             "sph: {kernel: wendland_c2, neighbours: 30}\n"
             "mech: {plugin: mech/tlsph, integrator: quasi_static, law: {plugin: neo_hookean, "
             "mu: 10 kPa, poisson_ratio: 0.3}, pressure: 0.1 Pa, pressure_set: z0, ramp: 1 s, "
             "tolerance: 1e-8}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n",
             spacings[c]);
    tu_run r = run_ok(yaml);
    const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X");
    double sum = 0;
    int n = 0;
    for (csph_index i = 0; i < r.s->reg.n_owned; i++)
      if (X[3 * i] > L - 1e-9) sum += x[3 * i + 2] - X[3 * i + 2], n++;
    tip[c] = sum / n;
    fprintf(stderr, "%d layers: tip deflection %.4g m, %+.1f%% against Timoshenko's %.4g m\n",
            2 * c + 3, tip[c], 100 * (tip[c] / beam - 1), beam);
    tu_done(&r);
  }
  ck_assert_msg(tip[0] > tip[1] && tip[1] > tip[2], "the deflection should fall with the layers");
  ck_assert_msg(fabs(tip[2] / beam - 1) < 0.06, "7 layers: %g against the beam's %g", tip[2], beam);
}
END_TEST
#endif

START_TEST(cavity_volume_of_the_land_ellipsoid) {
  tu_run r = run_ok("geometry: {plugin: geometry/land_ellipsoid}\n"
                    "fibres: {plugin: geometry/fibres_land_p3}\n"
                    "sph: {neighbours: 40}\n"
                    "mech: {plugin: mech/tlsph, law: guccione}\n"
                    "lv: {plugin: mech/cavity, wall: endo, lid: base}\n");
  double rs = 7e-3, rl = 17e-3, zb = 5e-3;
  double exact =
      TU_PI * rs * rs * (zb + rl) - TU_PI * rs * rs / (3 * rl * rl) * (zb * zb * zb + rl * rl * rl);
  double got = tu_metric(r.s, "lv.volume_reference");
  fprintf(stderr, "cavity volume %.6g m^3, analytic %.6g: %+.3f%%\n", got, exact,
          100 * (got / exact - 1));
  ck_assert_msg(fabs(got / exact - 1) < 0.01, "cavity volume %g, analytic %g", got, exact);
  tu_done(&r);
}
END_TEST

/* The crescent between the RV's endocardial spheroid (centre (d, 0, 0), radii a, c) and the
   LV's epicardial one (radii A, C), below z = zb: counted on a grid of cells of side h. */
static double crescent_volume(double a, double c, double d, double A, double C, double zb,
                              double h) {
  double vol = 0, hz = (zb + c) / ceil((zb + c) / h); /* cells end on the base */
  for (double z = -c + hz / 2; z < zb; z += hz)
    for (double y = -a + h / 2; y < a; y += h)
      for (double x = d - a + h / 2; x < d + a; x += h) {
        double rv = ((x - d) * (x - d) + y * y) / (a * a) + z * z / (c * c);
        double lv = (x * x + y * y) / (A * A) + z * z / (C * C);
        if (rv < 1 && lv > 1) vol += h * h * hz;
      }
  return vol;
}

START_TEST(cavity_volumes_of_the_biventricle) {
  /* Two cavities in one cloud: the LV's, and the RV's crescent, whose lid's rim wraps around
     the septum (not star-shaped about its centroid). Their volumes at rest against the
     spheroids' (a grid count here), converging with the spacing. */
  double rv_exact = crescent_volume(40e-3, 55e-3, 25e-3, 35e-3, 70e-3, 17.5e-3, 0.2e-3);
  double lv_exact =
      TU_PI * 24.5e-3 * 24.5e-3 * (17.5e-3 + 59.5e-3) -
      TU_PI * 24.5e-3 * 24.5e-3 / (3 * 59.5e-3 * 59.5e-3) * (pow(17.5e-3, 3) + pow(59.5e-3, 3));
  const char *res[2] = {"5 mm", "2.5 mm"};
  double err[2][2];
  for (int k = 0; k < 2; k++) {
    char yaml[1024];
    snprintf(yaml, sizeof yaml,
             "geometry: {plugin: geometry/biventricle, resolution: %s}\n"
             "fibres: {plugin: geometry/fibres_helix}\n"
             "sph: {neighbours: 30}\n"
             "mech: {plugin: mech/tlsph, law: guccione}\n"
             "lv: {plugin: mech/cavity, wall: lv_endo, lid: base}\n"
             "rv: {plugin: mech/cavity, wall: rv_endo, lid: base}\n",
             res[k]);
    tu_run r = run_ok(yaml);
    err[k][0] = tu_metric(r.s, "lv.volume_reference") / lv_exact - 1;
    err[k][1] = tu_metric(r.s, "rv.volume_reference") / rv_exact - 1;
    fprintf(stderr,
            "biventricle at %s: LV cavity %+.3f%%, RV cavity %+.3f%% (RV exact %.4g mL; "
            "the plug-in's own %.4g)\n",
            res[k], 100 * err[k][0], 100 * err[k][1], 1e6 * rv_exact,
            1e6 * tu_metric(r.s, "geometry.rv_cavity_volume_exact"));
    ck_assert_double_eq_tol(tu_metric(r.s, "geometry.rv_cavity_volume_exact"), rv_exact,
                            2e-3 * rv_exact);
    tu_done(&r);
  }
  ck_assert(fabs(err[0][0]) < 0.01 && fabs(err[1][0]) < 0.01);
  ck_assert(fabs(err[0][1]) < 0.02 && fabs(err[1][1]) < 0.006);
  ck_assert(fabs(err[1][1]) < fabs(err[0][1]));
}
END_TEST

static const char *beam = "geometry: {plugin: geometry/land_beam, divisions: 2}\n"
                          "fibres: {plugin: geometry/fibres_constant}\n"
                          "sph: {kernel: wendland_c2, support_radius: 1.01 mm}\n";

START_TEST(pressure_lifts_a_clamped_beam) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 5 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: verlet, law: guccione, pressure: 4 Pa, "
           "pressure_set: z0, ramp: 2 ms, damping: 0.2}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam);
  tu_run r = run_ok(yaml);
  const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X");
  const csk_pset *x0 = csk_reg_set_find(&r.s->reg, "x0");
  for (csph_index k = 0; k < x0->n; k++)
    for (int q = 0; q < 3; q++)
      ck_assert_double_eq(x[3 * x0->index[k] + q], X[3 * x0->index[k] + q]);
  double tip = -1;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++)
    if (X[3 * i] > 9.99e-3) tip = fmax(tip, x[3 * i + 2] - X[3 * i + 2]);
  ck_assert_msg(tip > 1e-5, "the pressure on z0 should lift the free end (uz = %g)", tip);
  ck_assert_double_eq(tu_metric(r.s, "clamp.held"), 9);
  tu_done(&r);
}
END_TEST

START_TEST(sliding_and_prescribed) {
  char yaml[2048];
  snprintf(
      yaml, sizeof yaml,
      "geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
      "sph: {support_radius: 1.01 mm}\n"
      "time: {end: 3 ms}\n"
      "mech: {plugin: mech/tlsph, integrator: verlet, law: {plugin: neo_hookean, mu: 5 kPa}, "
      "body_force: [3 m/s^2, 0, -9 m/s^2], damping: 0.2}\n"
      "floor: {plugin: bc/fixed, set: z0, components: z}\n"
      "pull: {plugin: bc/displacement, set: x1, displacement: [0.1 mm, 0, 0.05 mm], ramp: 1 ms}\n");
  tu_run r = run_ok(yaml);
  const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X");
  const csk_pset *z0 = csk_reg_set_find(&r.s->reg, "z0"), *x1 = csk_reg_set_find(&r.s->reg, "x1");
  double slid = 0;
  for (csph_index k = 0; k < z0->n; k++) {
    csph_index i = z0->index[k];
    if (X[3 * i] > 3.99e-3) continue;                /* also in x1: the later BC (pull) wins */
    ck_assert_double_eq(x[3 * i + 2], X[3 * i + 2]); /* held along z only */
    slid = fmax(slid, fabs(x[3 * i] - X[3 * i]));
  }
  ck_assert_msg(slid > 1e-7, "z0 particles should slide in x (max %g)", slid);
  for (csph_index k = 0; k < x1->n; k++) {
    csph_index i = x1->index[k];
    ck_assert_double_eq_tol(x[3 * i] - X[3 * i], 1e-4, 1e-15);
    ck_assert_double_eq_tol(x[3 * i + 2] - X[3 * i + 2], 5e-5, 1e-15);
  }
  tu_done(&r);
}
END_TEST

START_TEST(active_stress_shortens_the_fibre) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 5 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: verlet, law: guccione, damping: 0.2}\n"
           "active: {plugin: sarcomere/prescribed, tension: 1 kPa, ramp: 2 ms}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n"
           "output: {fields: [x, e_fibre]}\n",
           beam);
  tu_run r = run_ok(yaml);
  const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X"), *e = tu_field(r.s, "e_fibre");
  double ux = 0, emean = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    if (X[3 * i] > 9.99e-3) ux = fmin(ux, x[3 * i] - X[3 * i]);
    emean += e[i] / r.s->reg.n_owned;
  }
  ck_assert_msg(ux < -1e-6, "active tension along x should pull the free end back (ux = %g)", ux);
  ck_assert_msg(emean < 0, "the mean fibre strain should be negative (%g)", emean);
  ck_assert_double_eq_tol(tu_field(r.s, "sigma_1D")[0], 1e3, 1e-9);
  tu_done(&r);
}
END_TEST

/* The beam under 4 Pa, clamped, in one quasi-static step. */
static void quasi_static_beam(char *yaml, size_t size) {
  snprintf(yaml, size,
           "%stime: {end: 1 s, dt: 1 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione, pressure: 4 Pa, "
           "pressure_set: z0, ramp: 1 s, tolerance: 1e-6}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam);
}

START_TEST(quasi_static_reaches_equilibrium) {
  /* One quasi-static step relaxes to the static state of the full load, within the step:
     the scene time is the step's, however many iterates it took. */
  char yaml[2048];
  quasi_static_beam(yaml, sizeof yaml);
  tu_run r = run_ok(yaml);
  ck_assert_ptr_null(r.s->stop_reason);
  ck_assert_int_eq(r.s->step, 1);
  ck_assert_double_eq_tol(r.s->t, 1, 1e-12);
  ck_assert(tu_metric(r.s, "mech.residual") < 1e-6);
  ck_assert(tu_metric(r.s, "mech.iterations_max") > 100);
  ck_assert(tu_metric(r.s, "mech.kinetic_resets") > 0);
  /* The same load, relaxed with a stricter tolerance, moves the tip by less than the first
     tolerance suggests: the stop criterion means equilibrium. */
  const double *x = tu_field(r.s, "x");
  double tip = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) tip = fmax(tip, x[3 * i + 2]);
  tu_done(&r);
  const char *const strict[] = {"mech.tolerance=1e-8", NULL};
  r = tu_scene(yaml, strict, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  x = tu_field(r.s, "x");
  double tip2 = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) tip2 = fmax(tip2, x[3 * i + 2]);
  ck_assert_msg(fabs(tip2 - tip) < 1e-4 * tip2, "tip %g then %g", tip, tip2);
  ck_assert(tip2 > 3e-3); /* a large deflection of the 1 mm thick beam */
  tu_done(&r);
}
END_TEST

/* The top of the beam: the largest z of the final state. */
static double beam_top(tu_run *r) {
  const double *x = tu_field(r->s, "x");
  double top = 0;
  for (csph_index i = 0; i < r->s->reg.n_owned; i++) top = fmax(top, x[3 * i + 2]);
  return top;
}

START_TEST(newton_matches_relaxation) {
  /* mech/static_newton reaches the relaxation's static state (each to the tolerance 1e-6)
     in fewer force evaluations; the metrics say what it took. */
  char yaml[2048];
  quasi_static_beam(yaml, sizeof yaml);
  tu_run r = run_ok(yaml);
  double top_relax = beam_top(&r), relax_iterations = tu_metric(r.s, "mech.iterations_max");
  tu_done(&r);
  const char *const newton[] = {"mech.static_solver.plugin=newton", NULL};
  r = tu_scene(yaml, newton, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double top = beam_top(&r);
  ck_assert_msg(fabs(top - top_relax) < 1e-4 * top_relax, "tip %g against %g", top, top_relax);
  ck_assert(top > 3e-3); /* the large deflection, not the reference */
  ck_assert(tu_metric(r.s, "mech.residual") < 1e-6);
  double evaluations = tu_metric(r.s, "mech.newton.residuals");
  /* on this 2-division beam 2,244 against 10,647; at 8 divisions 1,337 against 32,806 */
  ck_assert_msg(evaluations > 0 && evaluations < relax_iterations / 2,
                "%g residuals against %g relaxation iterates", evaluations, relax_iterations);
  ck_assert(tu_metric(r.s, "mech.newton.increments") >= 1);
  tu_done(&r);
}
END_TEST

START_TEST(newton_failure_reported) {
  /* A solve that cannot converge stops the run with its residual history, never with a
     state that looks converged; static_solver outside quasi_static is refused. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 1 s, dt: 1 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione, pressure: 4 Pa, "
           "pressure_set: z0, ramp: 1 s, tolerance: 1e-6, min_increment: 0.5,\n"
           "       static_solver: {plugin: newton, max_iterations: 1}}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "the Newton solve at t = ");
  tu_assert_error_has(r.s, "did not converge: max_iterations reached");
  tu_assert_error_has(r.s, "its residual went ");
  tu_done(&r);
  const char *const verlet[] = {"mech.integrator=verlet", NULL};
  r = tu_scene(yaml, verlet, 0);
  ck_assert_int_ne(r.status, CSPH_OK);
  tu_assert_error_has(r.s, "static_solver is for integrator quasi_static");
  tu_done(&r);
}
END_TEST

/* mech/static_newton alone, through test/static_probe: y^3 + y = b, roots known. */
static tu_run static_probe(const char *probe, const char *solver) {
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
           "probe: {plugin: test/static_probe%s, solver: {plugin: newton%s}}\n",
           probe, solver);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

START_TEST(static_newton_solves_a_known_problem) {
  const char *pcs[] = {"", ", preconditioner: lu", ", preconditioner: jacobi",
                       ", preconditioner: none"};
  for (int k = 0; k < 4; k++) {
    tu_run r = static_probe("", pcs[k]);
    ck_assert_msg(tu_metric(r.s, "probe.converged") == 1, "%s", pcs[k]);
    ck_assert_msg(tu_metric(r.s, "probe.error") < 1e-10, "%s: error %g", pcs[k],
                  tu_metric(r.s, "probe.error"));
    double its = tu_metric(r.s, "probe.iterations");
    ck_assert_msg(its >= 3 && its <= 15, "%s: %g iterations", pcs[k], its);
    ck_assert(tu_metric(r.s, "probe.history") == its + 1); /* the start and each iteration */
    ck_assert(tu_metric(r.s, "probe.measure") < 1e-12);
    tu_done(&r);
  }
}
END_TEST

START_TEST(static_newton_reports_what_stopped_it) {
  tu_run r = static_probe("", ", max_iterations: 2");
  ck_assert(tu_metric(r.s, "probe.converged") == 0);
  ck_assert(tu_metric(r.s, "probe.iterations") == 2);
  ck_assert(tu_metric(r.s, "probe.reason_max_iterations") == 1);
  ck_assert(tu_metric(r.s, "probe.measure") > 1e-12);
  tu_done(&r);
  /* the first full step (y = b, up to 10) leaves the domain y <= 5: the full step stops
     there and says so; the backtracking search shortens it and converges */
  r = static_probe(", domain_limit: 5", "");
  ck_assert(tu_metric(r.s, "probe.converged") == 0);
  ck_assert(tu_metric(r.s, "probe.reason_domain") == 1);
  tu_done(&r);
  r = static_probe(", domain_limit: 5", ", line_search: bt");
  ck_assert(tu_metric(r.s, "probe.converged") == 1);
  ck_assert(tu_metric(r.s, "probe.error") < 1e-10);
  tu_done(&r);
}
END_TEST

#ifndef CSPH_SANITIZED
START_TEST(quasi_static_steps_follow_the_load) {
  /* Four steps of a load ramped over the run: each ends in equilibrium with its own load,
     the last with the full one (the same tip as one step), and the load's work by the
     trapezoid over the four states matches the stored energy better than over one. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 1 s, dt: 1 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione, pressure: 4 Pa, "
           "pressure_set: z0, ramp: 1 s, tolerance: 1e-7}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam);
  double tip[2], mismatch[2];
  for (int k = 0; k < 2; k++) {
    const char *const set[] = {k ? "time.dt=0.25s" : "time.dt=1s", NULL};
    tu_run r = tu_scene(yaml, set, 1);
    ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
    ck_assert_int_eq(r.s->step, k ? 4 : 1);
    const double *x = tu_field(r.s, "x");
    tip[k] = 0;
    for (csph_index i = 0; i < r.s->reg.n_owned; i++) tip[k] = fmax(tip[k], x[3 * i + 2]);
    mismatch[k] = tu_metric(r.s, "mech.energy.mismatch");
    ck_assert(tu_metric(r.s, "mech.energy.stored") > 0);
    tu_done(&r);
  }
  fprintf(stderr, "quasi-static energy mismatch: %.3g in one step, %.3g in four\n", mismatch[0],
          mismatch[1]);
  ck_assert_msg(fabs(tip[1] - tip[0]) < 1e-4 * tip[0], "tip %g in one step, %g in four", tip[0],
                tip[1]);
  ck_assert_msg(mismatch[1] < 0.25 * mismatch[0], "mismatch %g in one step, %g in four",
                mismatch[0], mismatch[1]);
}
END_TEST
#endif

#ifndef CSPH_SANITIZED
START_TEST(quasi_static_ignores_damping_forces) {
  /* Damping and viscosity vanish with v, so they must not count in the residual: an
     overdamped relaxation creeps with a small net force that damping balances, and would
     otherwise stop short of equilibrium. */
  double tip[2];
  const char *extra[2] = {"", ", damping: 0.05, viscosity_alpha: 0.1"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 1 s, dt: 1 s}\n"
             "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione, "
             "pressure: 4 Pa, pressure_set: z0, ramp: 1 s, tolerance: 1e-6%s}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n",
             beam, extra[k]);
    tu_run r = run_ok(yaml);
    const double *x = tu_field(r.s, "x");
    tip[k] = 0;
    for (csph_index i = 0; i < r.s->reg.n_owned; i++) tip[k] = fmax(tip[k], x[3 * i + 2]);
    tu_done(&r);
  }
  ck_assert_msg(fabs(tip[1] - tip[0]) < 1e-4 * tip[0], "damped tip %g, undamped %g", tip[1],
                tip[0]);
}
END_TEST
#endif

START_TEST(inversion_stops_the_run) {
  tu_run r = tu_scene(
      "geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
      "sph: {support_radius: 1.01 mm}\n"
      "time: {end: 2 ms}\n"
      "mech: {plugin: mech/tlsph, integrator: verlet, law: {plugin: neo_hookean, mu: 5 kPa}, "
      "j_min: 0}\n"
      "hold: {plugin: bc/fixed, set: x0}\n"
      "crush: {plugin: bc/displacement, set: x1, displacement: [-3.9 mm, 0, 0], ramp: 0.2 ms}\n",
      NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(
      r.s, "plug-in mech (mech/tlsph): the particle inverted or collapsed: J = det F = ");
  tu_assert_error_has(r.s, " at particle ");
  tu_assert_error_has(r.s, "Hint: a smaller time step");
  tu_done(&r);
}
END_TEST

START_TEST(step_above_stability_refused) {
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
               "sph: {support_radius: 1.01 mm}\n"
               "time: {end: 2 ms}\n"
               "mech: {plugin: mech/tlsph, law: {plugin: neo_hookean, mu: 5 kPa}, dt: 1 ms}\n",
               NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "mech (mech/tlsph): the fixed step 1 ms exceeds its stability limit");
  tu_done(&r);
}
END_TEST

START_TEST(stable_step_field_is_the_wave_limit) {
  /* The on-demand stable_step field: on a lattice with a linear law, every particle's limit
     is cfl * spacing / c with c = sqrt((kappa + 4 mu / 3) / rho), and the smallest is the
     mechanics' step (no sarcomere, no tissue viscosity here). */
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
               "sph: {support_radius: 1.01 mm}\n"
               "time: {end: 0.1 ms}\n"
               "output: {fields: [stable_step]}\n"
               "mech: {plugin: mech/tlsph, integrator: verlet, cfl: 0.6, law: {plugin: linear, "
               "youngs_modulus: 30 kPa, poisson_ratio: 0.4}}\n",
               NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double E = 30e3, nu = 0.4, mu = E / (2 * (1 + nu)), kappa = E / (3 * (1 - 2 * nu));
  double want = 0.6 * 0.5e-3 / sqrt((kappa + 4 * mu / 3) / 1000);
  const double *dt = tu_field(r.s, "stable_step");
  double lo = INFINITY;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    ck_assert_msg(fabs(dt[i] - want) < 1e-9 * want, "particle %d: %.12g s, want %.12g s", (int)i,
                  dt[i], want);
    lo = fmin(lo, dt[i]);
  }
  ck_assert_msg(fabs(tu_metric(r.s, "mech.stable_step") - lo) < 1e-12 * lo,
                "mech.stable_step %.12g against the field's smallest %.12g",
                tu_metric(r.s, "mech.stable_step"), lo);
  tu_done(&r);
}
END_TEST

/* ---- stiff and extreme cases (issue 3, section 7) ------------------------------------ */

static double max_abs_J_minus_1(tu_run *r) {
  const double *F = tu_field(r->s, "F");
  double worst = 0;
  for (csph_index i = 0; i < r->s->reg.n_owned; i++) {
    const double *f = F + 9 * i;
    double J = f[0] * (f[4] * f[8] - f[5] * f[7]) - f[1] * (f[3] * f[8] - f[5] * f[6]) +
               f[2] * (f[3] * f[7] - f[4] * f[6]);
    worst = fmax(worst, fabs(J - 1));
  }
  return worst;
}

static const char *beam_p1 = "%s"
                             "time: {end: 1 s, dt: 1 s}\n"
                             "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, "
                             "pressure: 4 Pa, pressure_set: z0, tolerance: 1e-5, law: %s}\n"
                             "clamp: {plugin: bc/fixed, set: x0}\n";

START_TEST(nearly_incompressible) {
  /* nu = 0.4999: kappa/mu ~ 5000. It still relaxes, and the volume barely changes. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml, beam_p1, beam, "{plugin: guccione, poisson_ratio: 0.4999}");
  tu_run r = run_ok(yaml);
  double dJ = max_abs_J_minus_1(&r);
  ck_assert_double_eq_tol(tu_metric(r.s, "mech.j_min"), 1 - dJ, 1e-3);
  fprintf(stderr, "nu 0.4999: max |J - 1| = %.3g\n", dJ);
  ck_assert_msg(dJ < 5e-3, "max |J - 1| = %g", dJ);
  tu_done(&r);
}
END_TEST

START_TEST(guccione_very_stiff_fibres) {
  /* bf = 50 stiffens fast under strain: the relaxation shortens its pseudo-step instead of
     blowing up. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%s"
           "time: {end: 1 s, dt: 1 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, tolerance: 1e-5, "
           "law: {plugin: guccione, bf: 50}}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n"
           "pull: {plugin: bc/displacement, set: x1, displacement: [1.5 mm, 0, 0], ramp: 1 s}\n",
           beam);
  tu_run r = run_ok(yaml);
  ck_assert_msg(tu_metric(r.s, "mech.stable_step") <
                    0.8 * tu_metric(r.s, "mech.stable_step_reference"),
                "a 15%% stretch with bf = 50 should shorten the stable step");
  ck_assert(tu_metric(r.s, "mech.residual") < 1e-5);
  tu_done(&r);
}
END_TEST

static const char *p2_scene = "geometry: {plugin: geometry/land_ellipsoid, resolution: 1.5 mm}\n"
                              "fibres: {plugin: geometry/fibres_land_p3}\n"
                              "sph: {neighbours: 20}\n"
                              "time: {end: 1 s, dt: 1 s}\n"
                              "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, "
                              "tolerance: 1e-5, law: {plugin: guccione, C: 10 kPa, bf: 1, bt: 1, "
                              "bfs: 1}, pressure_set: endo, pressure: %s}\n"
                              "base: {plugin: bc/fixed, set: base}\n"
                              "lv: {plugin: mech/cavity, wall: endo, lid: base}\n%s";

START_TEST(land_p2_twice_the_pressure) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml, p2_scene, "10 kPa", "");
  tu_run r = run_ok(yaml);
  double v1 = tu_metric(r.s, "lv.volume");
  tu_done(&r);
  snprintf(yaml, sizeof yaml, p2_scene, "20 kPa", "");
  r = run_ok(yaml);
  double v2 = tu_metric(r.s, "lv.volume"), v0 = tu_metric(r.s, "lv.volume_reference");
  fprintf(stderr, "P2 cavity: %.3g mL at rest, %.3g at 10 kPa, %.3g at 20 kPa\n", v0 * 1e6,
          v1 * 1e6, v2 * 1e6);
  ck_assert(v2 > v1 && v1 > v0);
  double dJ = max_abs_J_minus_1(&r);
  fprintf(stderr, "P2 at 20 kPa: max |J - 1| = %.3g\n", dJ);
  /* kappa = 100 mu0 = 500 kPa against wall stresses of tens of kPa: a few % at most (measured
     6.1% at the worst particle). */
  ck_assert_msg(dJ < 0.1, "the wall should stay nearly incompressible: max |J - 1| = %g", dJ);
  tu_done(&r);
}
END_TEST

START_TEST(two_cavities_with_their_own_providers) {
  /* Two cavity instances on the same wall, each loaded by its own prescribed pressure
     (4 and 6 kPa, through their csph_pressure providers at every iterate), load the wall
     like one follower pressure of 10 kPa: the same static state. Each has its own scoped
     fields. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml, p2_scene, "10 kPa", "");
  tu_run r = run_ok(yaml);
  double z1 = tu_field(r.s, "x")[2], v1 = tu_metric(r.s, "lv.volume");
  tu_done(&r);
  snprintf(
      yaml, sizeof yaml, p2_scene, "0 Pa",
      "rv: {plugin: mech/cavity, wall: endo, lid: base}\n"
      "lv_pressure: {plugin: circulation/prescribed, cavity: lv, pressure: 4 kPa, ramp: 1 s}\n"
      "rv_pressure: {plugin: circulation/prescribed, cavity: rv, pressure: 6 kPa, ramp: 1 s}\n");
  r = run_ok(yaml);
  double z2 = tu_field(r.s, "x")[2];
  fprintf(stderr, "apex z: %.9g (one 10 kPa load), %.9g (4 + 6 kPa cavities)\n", z1, z2);
  ck_assert_msg(fabs(z2 - z1) < 1e-4 * fabs(z1), "apex z %g against %g", z2, z1);
  ck_assert_double_eq_tol(tu_metric(r.s, "lv.volume"), v1, 1e-4 * v1);
  ck_assert_double_eq_tol(tu_metric(r.s, "rv.volume"), v1, 1e-4 * v1);
  ck_assert_double_eq_tol(tu_metric(r.s, "lv.pressure"), 4e3, 1e-6);
  ck_assert_double_eq_tol(tu_metric(r.s, "rv.pressure"), 6e3, 1e-6);
  tu_done(&r);
}
END_TEST

START_TEST(one_and_a_half_times_the_stable_step) {
  const char *yaml =
      "geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
      "sph: {support_radius: 1.01 mm}\n"
      "time: {end: 1 ms}\n"
      "mech: {plugin: mech/tlsph, integrator: verlet, law: {plugin: neo_hookean, mu: 5 kPa}}\n";
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double stable = r.s->dt;
  tu_done(&r);
  char dt[64];
  snprintf(dt, sizeof dt, "mech.dt=%.17g s", 1.5 * stable);
  const char *const set[] = {dt, NULL};
  r = tu_scene(yaml, set, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "exceeds its stability limit");
  tu_assert_error_has(r.s, "by 50% (factor 1.5)");
  tu_done(&r);
}
END_TEST

START_TEST(too_few_neighbours_named) {
  /* A support just over the spacing leaves corner particles with 3 neighbours. */
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
               "sph: {support_radius: 0.55 mm, min_neighbours: 4}\n"
               "mech: {plugin: mech/tlsph, law: neo_hookean}\n",
               NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "corrected gradients: K_i is singular or ill-conditioned at ");
  tu_assert_error_has(r.s, "particle 0 at (0, 0, 0) m with 3 neighbours");
  tu_assert_error_has(r.s, "Hint: enlarge sph.support_radius or sph.neighbours");
  tu_done(&r);
}
END_TEST

/* mech/strain_lines: under an affine motion x = c + R A (X - c) the strain along a unit
   direction d is |A d| - 1 everywhere, and positions differ by R A (q - q0). */
static void affine(const double *d, double out[3]) {
  const double A[9] = {1.05, 0.03, 0, 0, 0.98, 0, 0, 0, 1.02};
  for (int a = 0; a < 3; a++) out[a] = A[3 * a] * d[0] + A[3 * a + 1] * d[1] + A[3 * a + 2] * d[2];
}

static double stretch_minus_one(const double *d) {
  double Ad[3];
  affine(d, Ad);
  return sqrt(Ad[0] * Ad[0] + Ad[1] * Ad[1] + Ad[2] * Ad[2]) - 1;
}

static const char *affine_kick =
    "time: {end: 1 ns, dt: 1 ns}\n"
    "kick: {plugin: test/kick, angle: 0.4, stretch: [1.05, 0.98, 1.02], shear: 0.03}\n";

START_TEST(strain_lines_straight_affine) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%s%smech: {plugin: mech/tlsph, law: {plugin: svk, youngs_modulus: 30 kPa}}\n"
           "lines:\n  plugin: mech/strain_lines\n"
           "  lines: [{name: diag, from: [0.3 mm, 0.2 mm, 0.1 mm], to: [3.7 mm, 2.9 mm, 1.9 mm],"
           " points: 7}]\n",
           cloud, affine_kick);
  tu_run r = run_ok(yaml);
  const double e[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const char *en[3] = {"e_x", "e_y", "e_z"}, *xn[3] = {"x", "y", "z"};
  double c = cos(0.4), sn = sin(0.4), x0[3];
  for (int k = 0; k < 7; k++) {
    char name[64];
    for (int d = 0; d < 3; d++) {
      snprintf(name, sizeof name, "lines.diag.%d.%s", k, en[d]);
      double got = tu_metric(r.s, name), want = stretch_minus_one(e[d]);
      ck_assert_msg(fabs(got - want) < 1e-9, "%s = %.12g, not %.12g", name, got, want);
    }
    /* Reference point and its arc length. */
    double f = k / 6.0, q[3] = {0.3e-3 + f * 3.4e-3, 0.2e-3 + f * 2.7e-3, 0.1e-3 + f * 1.8e-3};
    snprintf(name, sizeof name, "lines.diag.%d.s", k);
    ck_assert_msg(fabs(tu_metric(r.s, name) - f * sqrt(3.4 * 3.4 + 2.7 * 2.7 + 1.8 * 1.8) * 1e-3) <
                      1e-15,
                  "%s", name);
    double x[3], dq[3], Adq[3];
    for (int a = 0; a < 3; a++) {
      snprintf(name, sizeof name, "lines.diag.%d.%s", k, xn[a]);
      x[a] = tu_metric(r.s, name);
    }
    if (k == 0) {
      for (int a = 0; a < 3; a++) x0[a] = x[a];
      continue;
    }
    for (int a = 0; a < 3; a++)
      dq[a] = q[a] - (0.3e-3 * (a == 0) + 0.2e-3 * (a == 1) + 0.1e-3 * (a == 2));
    affine(dq, Adq);
    double want[3] = {c * Adq[0] - sn * Adq[1], sn * Adq[0] + c * Adq[1], Adq[2]};
    for (int a = 0; a < 3; a++)
      ck_assert_msg(fabs(x[a] - x0[a] - want[a]) < 1e-12, "point %d: position %d off by %g", k, a,
                    x[a] - x0[a] - want[a]);
  }
  tu_done(&r);
}
END_TEST

START_TEST(strain_lines_meridian_affine) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/land_ellipsoid, resolution: 1.5 mm}\n"
           "sph: {kernel: wendland_c2, neighbours: 20}\n%s"
           "mech: {plugin: mech/tlsph, law: {plugin: svk, youngs_modulus: 30 kPa}}\n"
           "lines:\n  plugin: mech/strain_lines\n"
           "  lines: [{name: mid, ellipsoid: [8.5 mm, 18.5 mm, 0], v: 0.7, points: 9}]\n",
           affine_kick);
  tu_run r = run_ok(yaml);
  double a = 8.5e-3, b = 18.5e-3, v = 0.7, u1 = -acos(5.0 / 18.5);
  for (int k = 0; k < 9; k++) {
    double u = -PI + k / 8.0 * (u1 + PI);
    double circ[3] = {-sin(v), cos(v), 0};
    double lng[3] = {a * cos(u) * cos(v), a * cos(u) * sin(v), -b * sin(u)};
    double nl = sqrt(lng[0] * lng[0] + lng[1] * lng[1] + lng[2] * lng[2]);
    for (int q = 0; q < 3; q++) lng[q] /= nl;
    double tr[3] = {circ[1] * lng[2] - circ[2] * lng[1], circ[2] * lng[0] - circ[0] * lng[2],
                    circ[0] * lng[1] - circ[1] * lng[0]};
    const double *dirs[3] = {circ, lng, tr};
    const char *en[3] = {"e_circ", "e_long", "e_trans"};
    for (int d = 0; d < 3; d++) {
      char name[64];
      snprintf(name, sizeof name, "lines.mid.%d.%s", k, en[d]);
      double got = tu_metric(r.s, name), want = stretch_minus_one(dirs[d]);
      ck_assert_msg(fabs(got - want) < 1e-9, "%s = %.12g, not %.12g", name, got, want);
    }
  }
  /* The arc length to the base, against a fine polyline of the same ellipse. */
  double len = 0;
  for (int i = 0; i < 100000; i++) {
    double ua = -PI + i / 1e5 * (u1 + PI), ub = -PI + (i + 1) / 1e5 * (u1 + PI);
    len += hypot(a * (sin(ub) - sin(ua)), b * (cos(ub) - cos(ua)));
  }
  ck_assert_msg(fabs(tu_metric(r.s, "lines.mid.8.s") - len) < 1e-6 * len, "arc %g, not %g",
                tu_metric(r.s, "lines.mid.8.s"), len);
  tu_done(&r);
}
END_TEST

START_TEST(strain_lines_bad_line_refused) {
  const char *bad[2] = {"{name: l, from: [0, 0, 0], to: [1 mm, 0, 0], ellipsoid: [1 mm, 2 mm, 0]}",
                        "{name: l, points: 3}"};
  for (int k = 0; k < 2; k++) {
    char yaml[1024];
    snprintf(yaml, sizeof yaml,
             "%smech: {plugin: mech/tlsph, law: neo_hookean}\n"
             "lines: {plugin: mech/strain_lines, lines: [%s]}\n",
             cloud, bad[k]);
    tu_run r = tu_scene(yaml, NULL, 0);
    ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
    tu_assert_error_has(r.s, "line l: give either from and to (a straight line) or ellipsoid");
    tu_done(&r);
  }
}
END_TEST

START_TEST(too_much_tension_stops_on_J) {
  /* Land problem 3 with ten times its active tension (600 kPa), at the thesis' poisson_ratio
     0.495, converges to a state whose apex has lost most of its volume: the run must stop
     with a diagnosis, not report ok. */
  const char *const set[] = {"geometry.resolution=1.5mm", "active.tension=600kPa",
                             "mech.law.poisson_ratio=0.495", NULL};
  char *yaml = tu_read(CSPH_SOURCE_DIR "/scenes/land_p3_contraction.yaml");
  ck_assert_ptr_nonnull(yaml);
  tu_run r = tu_scene(yaml, set, 1);
  free(yaml);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "the volume ratio J = det F reached ");
  tu_assert_error_has(r.s, "outside [j_min, j_max] = [0.5, 2] at particle ");
  tu_assert_error_has(r.s, "Hint: the load (active tension, pressure) is too large");
  char *js = tu_read(tu_join(r.out, "summary.json"));
  ck_assert_ptr_nonnull(js);
  ck_assert_ptr_nonnull(strstr(js, "\"status\": \"failed\""));
  free(js);
  tu_done(&r);
}
END_TEST

START_TEST(too_much_pressure_stops_on_stiffening) {
  /* Land problem 1 with a thousand times its pressure (4 kPa): the exponential law stiffens
     without bound and the relaxation would creep on ever finer pseudo-steps. It stops once
     the stable step falls below 1/max_substeps of the one at rest. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml, beam_p1, beam, "{plugin: guccione, C: 2 kPa, bf: 8, bt: 2, bfs: 4}");
  const char *const set[] = {"mech.pressure=4kPa", "mech.max_substeps=8", NULL};
  tu_run r = tu_scene(yaml, set, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "the material stiffened until its stable pseudo-step fell to 1/");
  tu_assert_error_has(r.s, "Hint: the load is probably far beyond what the tissue bears");
  tu_done(&r);
  /* The dynamic integrators stop the same way, on the sub-steps a kernel step needs. */
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 50 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: verlet, damping: 0.2, ramp: 10 ms, "
           "pressure: 4 kPa, pressure_set: z0, max_substeps: 1, j_min: 0, law: guccione}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam);
  r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "sub-steps of its stable step");
  tu_done(&r);
}
END_TEST

START_TEST(energy_balance_of_a_dynamic_run) {
  /* A beam under a suddenly applied follower pressure, with tissue and artificial
     viscosity, integrated by RK4 and Verlet (and Verlet with the viscosity split): external
     work = stored + kinetic + dissipated to the integrator's error, and the run says so in
     its metrics. */
  const char *integrators[3] = {"rk4", "verlet", "verlet"}, *scheme[3] = {"auto", "auto", "split"};
  for (int k = 0; k < 3; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 5 ms}\n"
             "mech: {plugin: mech/tlsph, integrator: %s, pressure: 4 Pa, pressure_set: z0, "
             "tissue_viscosity: 0.5 Pa*s, viscosity_scheme: %s, viscosity_alpha: 0.05, "
             "law: guccione}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n",
             beam, integrators[k], scheme[k]);
    tu_run r = run_ok(yaml);
    double ext = tu_metric(r.s, "mech.energy.external"), st = tu_metric(r.s, "mech.energy.stored"),
           ke = tu_metric(r.s, "mech.energy.kinetic"), d = tu_metric(r.s, "mech.energy.dissipated"),
           mis = tu_metric(r.s, "mech.energy.mismatch");
    fprintf(stderr,
            "%s, %s: W_ext %.4g = stored %.4g + kinetic %.4g + dissipated %.4g (mismatch %.2g)\n",
            integrators[k], scheme[k], ext, st, ke, d, mis);
    ck_assert(ext > 0 && st > 0 && ke > 0 && d > 0);
    ck_assert_msg(mis < (k == 0 ? 1e-3 : 1e-2), "%s, %s: energy mismatch %g", integrators[k],
                  scheme[k], mis);
    tu_done(&r);
  }
}
END_TEST

/* summary.json names the term that set the run's smallest step: the wave speed of the
   tissue, or its viscosity once eta is large enough and integrated explicitly; split (auto
   picks it there) it no longer limits the step (issue 23). */
START_TEST(step_limit_named) {
  const char *eta[3] = {"0 Pa*s", "2000 Pa*s", "2000 Pa*s"},
             *scheme[3] = {"auto", "explicit", "auto"};
  const char *term[3] = {"wave", "viscosity", "wave"};
  for (int k = 0; k < 3; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 0.2 ms}\n"
             "mech: {plugin: mech/tlsph, integrator: rk4, law: guccione, tissue_viscosity: %s, "
             "viscosity_scheme: %s}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n",
             beam, eta[k], scheme[k]);
    tu_run r = run_ok(yaml);
    tu_step step = tu_smallest_step(&r);
    ck_assert_msg(strcmp(step.instance, "mech") == 0 && strcmp(step.term, term[k]) == 0,
                  "eta %s, %s: expected %s, got %s: %s", eta[k], scheme[k], term[k], step.instance,
                  step.term);
    ck_assert_double_eq_tol(step.dt, r.s->dt, 1e-12 * r.s->dt); /* mech sets the scene's step */
    tu_done(&r);
  }
}
END_TEST

#ifndef CSPH_SANITIZED /* the split against the explicit: seven runs, one of 5000 RK4 steps */
/* The beam under a slowly ramped pressure with the tissue viscosity eta; its tip's rise (the
   last particle's z displacement) at 2 ms. `extra` adds to the mech line. */
static double viscous_rise(const char *eta, const char *dt, const char *extra, tu_run *keep) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 2 ms, dt: %s}\n"
           "mech: {plugin: mech/tlsph, law: guccione, pressure: 4 Pa, pressure_set: z0, "
           "ramp: 2 ms, tissue_viscosity: %s, %s}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n",
           beam, dt, eta, extra);
  tu_run r = run_ok(yaml);
  ck_assert_double_eq_tol(r.s->t, 2e-3, 1e-12);
  csph_index last = r.s->reg.n_owned - 1;
  double rise = tu_field(r.s, "x")[3 * last + 2] - tu_field(r.s, "X")[3 * last + 2];
  if (keep)
    *keep = r;
  else
    tu_done(&r);
  return rise;
}

START_TEST(split_viscosity_matches_explicit) {
  /* Issue 23: the split viscosity against the explicit one. The reference is RK4 with the
     viscosity explicit, at 400 ns (within its limit; the split's steps are 50 and 25 times
     larger). eta = 500 Pa s makes the beam creep, viscosity-dominated: M^-1 K's largest rate is
     5e6 1/s, a hundred times the tissue's wave rate. Verlet's split kicks, viscous flows driven
     by the kick's acceleration, stay within 1e-4 of it at the wave step (20 us, about 10
     stages a kick: measured 8e-6) and at half of it (4e-5). RK4's Strang split is second order
     where the viscosity is mild (eta = 5 Pa s: 2.7e-4, then 6e-5 at half the step), but loses
     accuracy where it dominates (2% at 500 Pa s; docs/ARCHITECTURE.md). */
  double ref =
      viscous_rise("500 Pa*s", "400 ns", "integrator: rk4, viscosity_scheme: explicit", NULL);
  tu_run r;
  double v20 = viscous_rise("500 Pa*s", "20 us", "integrator: verlet, viscosity_scheme: split", &r);
  double stages = tu_metric(r.s, "mech.viscous.stages_max"),
         retries = tu_metric(r.s, "mech.viscous.retries");
  tu_done(&r);
  double v10 = viscous_rise("500 Pa*s", "10 us",
                            "integrator: verlet, viscosity_scheme: split, cfl: 0.35", NULL);
  fprintf(stderr,
          "eta 500 Pa s: rise %.9g um (rk4 explicit), verlet split %.9g (20 us, %g stages), %.9g "
          "(10 us)\n",
          ref * 1e6, v20 * 1e6, stages, v10 * 1e6);
  ck_assert_msg(stages >= 8 && retries == 0, "stages %g, retries %g", stages, retries);
  ck_assert_msg(fabs(v20 - ref) < 1e-4 * ref && fabs(v10 - ref) < 1e-4 * ref,
                "verlet split: %g and %g against %g", v20, v10, ref);
  /* RK4's Strang split where the viscosity dominates: a few percent off (documented, not a
     goal; Verlet's driven kicks are the scheme for this regime) */
  double r500 = viscous_rise("500 Pa*s", "20 us", "integrator: rk4, viscosity_scheme: split", NULL);
  fprintf(stderr, "eta 500 Pa s: rk4 split %.9g um (20 us), %.2g off\n", r500 * 1e6,
          fabs(r500 - ref) / ref);
  ck_assert_msg(fabs(r500 - ref) < 5e-2 * ref, "rk4 split at 500 Pa s: %g against %g", r500, ref);
  double mild = viscous_rise("5 Pa*s", "1 us",
                             "integrator: rk4, viscosity_scheme: explicit, cfl: 0.03", NULL);
  double r20 = viscous_rise("5 Pa*s", "20 us", "integrator: rk4, viscosity_scheme: split", NULL);
  double r10 =
      viscous_rise("5 Pa*s", "10 us", "integrator: rk4, viscosity_scheme: split, cfl: 0.5", NULL);
  double e20 = fabs(r20 - mild), e10 = fabs(r10 - mild);
  fprintf(stderr, "eta 5 Pa s: rk4 split errors %.3g (20 us), %.3g (10 us)\n", e20 / mild,
          e10 / mild);
  ck_assert_msg(e20 < 5e-4 * mild && e10 < e20 / 3, "rk4 split: errors %g, %g", e20, e10);
}
END_TEST
#endif

START_TEST(split_viscosity_stiff_extremes) {
  /* eta = 1e5 Pa s (1000 times the benchmark's; M^-1 K's largest rate 1e9 1/s): the split
     runs at the tissue's wave step with over a hundred stages a half-step, no retry, and the
     beam barely moves; with eta = 1e7 Pa s too (over a thousand stages). */
  const char *eta[2] = {"1e5 Pa*s", "1e7 Pa*s"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: %s}\n"
             "mech: {plugin: mech/tlsph, integrator: verlet, law: guccione, pressure: 4 Pa, "
             "pressure_set: z0, ramp: 2 ms, tissue_viscosity: %s}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n",
             beam, k ? "0.2 ms" : "2 ms", eta[k]);
    tu_run r = run_ok(yaml);
    tu_step step = tu_smallest_step(&r);
    double stages = tu_metric(r.s, "mech.viscous.stages_max");
    fprintf(stderr, "eta %s: step %g s (%s), %g stages, J in [%.9f, %.9f]\n", eta[k], step.dt,
            step.term, stages, tu_metric(r.s, "mech.j_min"), tu_metric(r.s, "mech.j_max"));
    ck_assert_str_eq(step.term, "wave");
    ck_assert_msg(stages > (k ? 1000 : 100), "%g stages", stages);
    ck_assert_double_eq(tu_metric(r.s, "mech.viscous.retries"), 0);
    ck_assert_double_eq(tu_metric(r.s, "mech.viscous.energy_gains"), 0);
    ck_assert(fabs(tu_metric(r.s, "mech.j_min") - 1) < 1e-4 &&
              fabs(tu_metric(r.s, "mech.j_max") - 1) < 1e-4);
    tu_done(&r);
  }
}
END_TEST

START_TEST(momentum_drift_reported) {
  /* A free, spinning, noisy block: no constraint acts, so the run reports its momentum
     balance, to round-off. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 1 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: rk4, law: {plugin: neo_hookean, mu: 10 kPa}, "
           "body_force: [0, 0, -9.81]}\n",
           cloud);
  tu_run r = run_ok(yaml);
  double drift = tu_metric(r.s, "mech.momentum_drift");
  ck_assert_msg(drift < 1e-10, "momentum drift %g", drift);
  tu_done(&r);
}
END_TEST

START_TEST(arostica_drivers) {
  /* The drivers of the cardiac elastodynamics benchmark (Arostica et al. 2025), integrated
     at init: the values from a stiff solver are tau peaking at 118.1 kPa near
     0.48 s, p at 16.07 kPa near 0.482 s, and p(0.16 s) = 286 Pa. */
  const char *yaml =
      "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
      "time: {end: 1 s, dt: 1 ms}\n"
      "output: {series_every: 1 ms, every: 1 s}\n"
      "active: {plugin: sarcomere/prescribed, curve: arostica_active, tension: 150 kPa}\n"
      "p: {plugin: circulation/prescribed, cavity: lv, curve: arostica_pressure, pressure: 16 "
      "kPa}\n"
      "probes: {c: {at: [0, 0, 0], fields: [sigma_1D]}}\n";
  tu_run r = run_ok(yaml);
  char *csv = tu_read(tu_join(r.out, "series.csv"));
  ck_assert_ptr_nonnull(csv);
  double tau_max = 0, t_tau = 0, p_max = 0, t_p = 0, p16 = NAN;
  char *line = strchr(csv, '\n') + 1; /* t, lv.pressure, c.x.x, c.x.y, c.x.z, c.sigma_1D */
  while (line && *line) {
    double t, p, x0, x1, x2, sg;
    if (sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf", &t, &p, &x0, &x1, &x2, &sg) == 6) {
      if (sg > tau_max) tau_max = sg, t_tau = t;
      if (p > p_max) p_max = p, t_p = t;
      if (fabs(t - 0.16) < 1e-9) p16 = p;
    }
    line = strchr(line, '\n');
    if (line) line++;
  }
  free(csv);
  fprintf(stderr, "tau peaks at %.2f kPa at %.3f s, p at %.3f kPa at %.3f s, p(0.16 s) = %.1f Pa\n",
          tau_max / 1e3, t_tau, p_max / 1e3, t_p, p16);
  ck_assert_msg(fabs(tau_max - 118.1e3) < 0.1e3, "tau peak %g", tau_max);
  ck_assert_msg(fabs(t_tau - 0.48) < 0.01, "tau peak at %g s", t_tau);
  ck_assert_msg(fabs(p_max - 16.07e3) < 0.01e3, "p peak %g", p_max);
  ck_assert_msg(fabs(t_p - 0.482) < 0.005, "p peak at %g s", t_p);
  ck_assert_msg(fabs(p16 - 286) < 1, "p(0.16 s) = %g", p16);
  tu_done(&r);
}
END_TEST

START_TEST(material_scale_scales_the_law) {
  /* A uniform material scale of 2 is the same material as C doubled (Guccione's energy, and
     its penalty through poisson_ratio, are linear in C): the same static state. A region
     sets its own scale on its particles. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml, beam_p1, beam, "{plugin: guccione, C: 4 kPa}");
  tu_run r = run_ok(yaml);
  double z1 = tu_field(r.s, "x")[3 * (r.s->reg.n_owned - 1) + 2];
  tu_done(&r);
  char scaled[2560];
  snprintf(yaml, sizeof yaml, beam_p1, beam, "{plugin: guccione, C: 2 kPa}");
  snprintf(scaled, sizeof scaled,
           "%sscar: {plugin: mech/material_regions, field: stiffness, value: 2, regions: "
           "[{set: x0, scale: 2}]}\n",
           yaml);
  const char *const set[] = {"mech.material_scale=stiffness", NULL};
  r = tu_scene(scaled, set, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double z2 = tu_field(r.s, "x")[3 * (r.s->reg.n_owned - 1) + 2];
  fprintf(stderr, "tip z %.9g (C = 4 kPa), %.9g (C = 2 kPa, scale 2)\n", z1, z2);
  ck_assert_msg(fabs(z2 - z1) < 1e-6 * fabs(z1), "tip z %g against %g", z2, z1);
  const double *k = tu_field(r.s, "stiffness");
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) ck_assert_double_eq(k[i], 2);
  tu_done(&r);
  /* a softer sphere at the clamp: the beam then bends more */
  const char *const soft[] = {"mech.material_scale=stiffness", "scar.value=1",
                              "scar.regions.0.scale=0.5", NULL};
  r = tu_scene(scaled, soft, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double z3 = tu_field(r.s, "x")[3 * (r.s->reg.n_owned - 1) + 2];
  ck_assert_double_eq(tu_field(r.s, "stiffness")[0], 0.5);
  ck_assert_msg(z3 > z2, "a softer clamp region should let the tip rise more (%g, %g)", z3, z2);
  tu_done(&r);
}
END_TEST

static Suite *one(const char *name, const TTest *const *tests, int n) {
  Suite *s = suite_create(name);
  TCase *tc = tcase_create("mech");
  tcase_set_timeout(tc, 600); /* the sanitizer build runs the suite in about 1.5 minutes */
  for (int k = 0; k < n; k++) tcase_add_test(tc, tests[k]);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) {
  const TTest *tl[] = {
      momentum_conserved,
      rigid_rotation_no_force,
      affine_patch_exact,
      pair_loops_reproduce_the_reference,
      cavity_volume_of_the_land_ellipsoid,
      cavity_volumes_of_the_biventricle,
      quasi_static_reaches_equilibrium,
      newton_matches_relaxation,
      newton_failure_reported,
      energy_balance_of_a_dynamic_run,
      step_limit_named,
      split_viscosity_stiff_extremes,
      momentum_drift_reported,
      inversion_stops_the_run,
      step_above_stability_refused,
      stable_step_field_is_the_wave_limit,
#ifndef CSPH_SANITIZED /* properties of the solver on paths the tests above run: release only */
      bending_converges_with_the_layers,
      quasi_static_steps_follow_the_load,
      quasi_static_ignores_damping_forces,
      split_viscosity_matches_explicit,
#endif
  };
  const int n_tl = (int)(sizeof tl / sizeof tl[0]);
  const TTest *bcs[] = {pressure_lifts_a_clamped_beam, sliding_and_prescribed};
  const TTest *act[] = {active_stress_shortens_the_fibre, arostica_drivers};
  const TTest *cav[] = {two_cavities_with_their_own_providers};
  const TTest *stiff[] = {nearly_incompressible,
                          guccione_very_stiff_fibres,
                          land_p2_twice_the_pressure,
                          one_and_a_half_times_the_stable_step,
                          too_few_neighbours_named,
                          too_much_tension_stops_on_J,
                          too_much_pressure_stops_on_stiffening,
                          material_scale_scales_the_law};
  const TTest *lines[] = {strain_lines_straight_affine, strain_lines_meridian_affine,
                          strain_lines_bad_line_refused};
  const TTest *statics[] = {static_newton_solves_a_known_problem,
                            static_newton_reports_what_stopped_it};
  return tu_main(one("mech/tlsph", tl, n_tl), one("bc/fixed+bc/displacement", bcs, 2),
                 one("sarcomere/prescribed", act, 2), one("mech/cavity", cav, 1),
                 one("mech/tlsph stiff and extreme", stiff, 8), one("mech/strain_lines", lines, 3),
                 one("mech/static_newton", statics, 2), NULL);
}
