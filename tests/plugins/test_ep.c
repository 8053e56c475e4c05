/* The Mitchell-Schaeffer EP plug-in: its diffusion operators (consistency on quadratic
   fields, conservation), time integration against an independent ODE solution, stimuli,
   regions, activation tracking, stability limits and the stiff and extreme cases. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

/* Error of the operator on v = X.H X / 2 + g.X against D : H (constant fibres f) on a cube of
   `cells` spacings dx, support radius R, over the particles further than `margin` R from the
   faces; returns max |err| / (|D| |H|). */
static double quadratic_error_in(const char *fill, double dx, int cells, double margin, double R,
                                 const char *kernel, const char *op, const double fib[3],
                                 const char *extra, double *l2) {
  double fn = sqrt(fib[0] * fib[0] + fib[1] * fib[1] + fib[2] * fib[2]);
  const double f[3] = {fib[0] / fn, fib[1] / fn, fib[2] / fn};
  const double hd[3] = {2e6, -1e6, 3e6}, ho[3] = {0.5e6, 1e6, -0.7e6}; /* 1/m^2 */
  const double d_f = 1e-4, ar = 0.16, edge = cells * dx;
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [%g, %g, %g], spacing: %g, fill: %s, seed: 3}\n"
           "fibres: {plugin: geometry/fibres_constant, direction: [%.17g, %.17g, %.17g]}\n"
           "sph: {kernel: %s, support_radius: %.17g, volumes: %s}\n"
           "init: {plugin: test/ep_initial, gradient: [100, -50, 30], hess_diag: [%g, %g, %g], "
           "hess_off: [%g, %g, %g]}\n"
           "ep: {plugin: ep/mitchell_schaeffer, operator: %s, d_f: %g, ar: %g%s}\n"
           "output: {fields: [diffusion]}\n",
           edge, edge, edge, dx, fill, f[0], f[1], f[2], kernel, R,
           strcmp(fill, "random") ? "geometry" : "shepard", hd[0], hd[1], hd[2], ho[0], ho[1],
           ho[2], op, d_f, ar, extra ? extra : "");
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double H[3][3] = {{hd[0], ho[0], ho[2]}, {ho[0], hd[1], ho[1]}, {ho[2], ho[1], hd[2]}};
  double DH = 0, nD = 0, nH = 0;
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      double Dab = d_f * (ar * (a == b) + (1 - ar) * f[a] * f[b]);
      DH += Dab * H[a][b];
      nD += Dab * Dab;
      nH += H[a][b] * H[a][b];
    }
  double scale = sqrt(nD * nH);
  const double *X = tu_field(r.s, "X"), *L = tu_field(r.s, "diffusion");
  double worst = 0, sum2 = 0;
  int n_in = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    const double *x = X + 3 * i;
    int inside = 1;
    for (int a = 0; a < 3; a++)
      inside &= x[a] > margin * R * 1.0001 && x[a] < edge - margin * R * 1.0001;
    if (!inside) continue;
    double e = fabs(L[i] - DH) / scale;
    worst = fmax(worst, e);
    sum2 += e * e;
    n_in++;
  }
  ck_assert_int_gt(n_in, 0);
  tu_done(&r);
  if (l2) *l2 = sqrt(sum2 / n_in);
  return worst;
}

/* As above on a cube of 16 spacings, over the particles further than 2R from the faces (whose
   neighbours all have complete neighbourhoods). */
static double quadratic_error(const char *fill, double dx, double R, const char *kernel,
                              const char *op, const double fib[3], const char *extra, double *l2) {
  return quadratic_error_in(fill, dx, 16, 2, R, kernel, op, fib, extra, l2);
}

/* ---- The operator ------------------------------------------------------------------- */

/* On a lattice, with the moment correction, both operators are exact for quadratic fields
   away from the surface, for any fibre direction and support. */
START_TEST(quadratic_on_lattice) {
  const double dirs[3][3] = {{1, 0, 0}, {0.233, 0.972, 0}, {1, 2, 3}};
  const char *ops[2] = {"pair", "hessian"};
  for (int o = 0; o < 2; o++)
    for (int d = 0; d < 3; d++)
      for (int k = 0; k < 2; k++) {
        double ratio = k ? 3.0 : 2.5;
        double e = quadratic_error("vertex", 0.25e-3, ratio * 0.25e-3, "wendland_c2", ops[o],
                                   dirs[d], NULL, NULL);
        ck_assert_msg(e < 1e-10, "%s, fibre %d, R/dx %g: relative error %g", ops[o], d, ratio, e);
      }
  /* Without the correction the lattice's cubic (not isotropic) kernel moments leave an error
     that refinement at a fixed R / dx does not remove. */
  double e1 = quadratic_error("vertex", 0.25e-3, 0.75e-3, "wendland_c2", "pair", dirs[0],
                              ", correction: none", NULL);
  double e2 = quadratic_error("vertex", 0.125e-3, 0.375e-3, "wendland_c2", "pair", dirs[0],
                              ", correction: none", NULL);
  ck_assert_msg(e1 > 1e-2 && fabs(e2 - e1) < 1e-3 * e1, "uncorrected: %g at dx, %g at dx/2", e1,
                e2);
}
END_TEST

/* Fibres turning along x: D varies, div D = d_f (1 - ar) k (-sin 2kx, cos 2kx, 0). The error
   is the kernel's smoothing of the varying D: second order in the spacing at a fixed R / dx.
   The box is 15 spacings around (1.5, 1.5, 1.5) mm, and the error is taken over the window
   [1.3, 1.7]^3 mm, further than 2R from its faces at both spacings tested. */
static double twisted_error(const char *op, double dx, double ratio) {
  const double d_f = 1e-4, ar = 0.16, k = 2 * TU_PI / 8e-3, edge = 15 * dx, R = ratio * dx;
  const double lo = 1.5e-3 - edge / 2;
  const double g[3] = {100, -50, 30};
  const double hd[3] = {2e6, -1e6, 3e6}, ho[3] = {0.5e6, 1e6, -0.7e6};
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, origin: [%.17g, %.17g, %.17g], size: [%g, %g, %g], "
           "spacing: %.17g}\n"
           "fibres: {plugin: test/fibre_twist, k: %.17g}\n"
           "sph: {kernel: wendland_c2, support_radius: %.17g}\n"
           "init: {plugin: test/ep_initial, gradient: [%g, %g, %g], hess_diag: [%g, %g, %g], "
           "hess_off: [%g, %g, %g]}\n"
           "ep: {plugin: ep/mitchell_schaeffer, operator: %s, d_f: %g, ar: %g}\n"
           "output: {fields: [diffusion]}\n",
           lo, lo, lo, edge, edge, edge, dx, k, R, g[0], g[1], g[2], hd[0], hd[1], hd[2], ho[0],
           ho[1], ho[2], op, d_f, ar);
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double H[3][3] = {{hd[0], ho[0], ho[2]}, {ho[0], hd[1], ho[1]}, {ho[2], ho[1], hd[2]}};
  const double *X = tu_field(r.s, "X"), *L = tu_field(r.s, "diffusion");
  double worst = 0, scale = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    const double *x = X + 3 * i;
    int inside = 1;
    for (int a = 0; a < 3; a++) inside &= x[a] > 1.3e-3 && x[a] < 1.7e-3;
    if (!inside) continue;
    ck_assert(x[0] - lo > 2 * R && lo + edge - x[0] > 2 * R);
    double f[3] = {cos(k * x[0]), sin(k * x[0]), 0}, grad[3], exact = 0;
    for (int a = 0; a < 3; a++) {
      grad[a] = g[a];
      for (int b = 0; b < 3; b++) grad[a] += H[a][b] * x[b];
    }
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) exact += d_f * (ar * (a == b) + (1 - ar) * f[a] * f[b]) * H[a][b];
    double divD[3] = {-d_f * (1 - ar) * k * sin(2 * k * x[0]),
                      d_f * (1 - ar) * k * cos(2 * k * x[0]), 0};
    for (int a = 0; a < 3; a++) exact += divD[a] * grad[a];
    worst = fmax(worst, fabs(L[i] - exact));
    scale = fmax(scale, fabs(exact));
  }
  tu_done(&r);
  return worst / scale;
}

/* On a random cloud only the weights correction is consistent: the kernel's and the tensor-
   corrected weights keep O(1) errors (their first moments do not vanish). */
START_TEST(quadratic_on_random_cloud) {
  const double dir[3] = {1, 2, 3};
  const char *ops[2] = {"pair", "hessian"};
  for (int o = 0; o < 2; o++) {
    /* The weights are exact at every particle with a complete neighbourhood: further than R
       from the faces is enough. */
    double e = quadratic_error_in("random", 0.25e-3, 12, 1, 0.75e-3, "wendland_c2", ops[o], dir,
                                  ", correction: weights", NULL);
    double et = quadratic_error_in("random", 0.25e-3, 12, 1, 0.75e-3, "wendland_c2", ops[o], dir,
                                   NULL, NULL);
    fprintf(stderr, "%s random: weights %.3e, tensor %.3e\n", ops[o], e, et);
    ck_assert_msg(e < 1e-6, "%s, weights: relative error %g", ops[o], e);
    ck_assert_msg(et > 0.1, "%s, tensor: relative error %g", ops[o], et);
  }
}
END_TEST

/* correction: positive. Every interior row gets non-negative weights exact for quadratic
   fields, on a lattice and on a random cloud, for fibres along an axis and oblique. */
START_TEST(positive_stencils_exact) {
  /* Interior rows exact for quadratics on a lattice, jittered lattices, a random and a relaxed
     random cloud. */
  const double dirs[2][3] = {{1, 0, 0}, {1, 2, 3}};
  const char *fills[6] = {
      "vertex", "vertex, jitter: 0.1", "vertex, jitter: 0.3", "vertex, jitter: 0.5",
      "random", "blue_noise"};
  for (int f = 0; f < 6; f++)
    for (int d = 0; d < 2; d++) {
      double e = quadratic_error_in(fills[f], 0.25e-3, 12, 1, 0.75e-3, "wendland_c2", "pair",
                                    dirs[d], ", correction: positive", NULL);
      fprintf(stderr, "positive, %s, fibre %d: relative error %.3e\n", fills[f], d, e);
      ck_assert_msg(e < 1e-10, "%s, fibre %d: relative error %g", fills[f], d, e);
    }
}
END_TEST

/* widen: on a uniform random cloud at 2 spacings of support, interior rows exist without a
   positive stencil among their neighbours (widen 1 leaves them first order); looking up to
   twice the support makes every interior row exact for quadratics. */
START_TEST(widened_rows_exact) {
  const double dir[3] = {1, 2, 3};
  double e1 = quadratic_error_in("random", 0.25e-3, 12, 1, 0.5e-3, "wendland_c2", "pair", dir,
                                 ", correction: positive, widen: 1", NULL);
  double e2 = quadratic_error_in("random", 0.25e-3, 12, 1, 0.5e-3, "wendland_c2", "pair", dir,
                                 ", correction: positive", NULL);
  fprintf(stderr, "random cloud, support 2 spacings: relative error widen 1 %.3e, widen 2 %.3e\n",
          e1, e2);
  ck_assert_double_gt(e1, 1e-3);
  ck_assert_double_lt(e2, 1e-10);
  /* On a lattice no interior row needs it (the rows without a stencil are its corners, at
     the wall): widen 2 leaves the operator bit for bit as widen 1. */
  const char *lattice =
      "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.25 mm}\n"
      "fibres: {plugin: geometry/fibres_constant, direction: [1, 2, 3]}\n"
      "sph: {kernel: wendland_c2, support_radius: 0.5 mm}\n"
      "init: {plugin: test/ep_initial, noise: 1}\n"
      "ep: {plugin: ep/mitchell_schaeffer, correction: positive}\n"
      "time: {end: 0 s}\n" /* no step: the operator at the start, and the metrics */
      "output: {fields: [diffusion]}\n";
  const char *one[] = {"ep.widen=1", NULL};
  tu_run a = tu_scene(lattice, one, 1), b = tu_scene(lattice, NULL, 1);
  ck_assert_msg(a.status == CSPH_OK && b.status == CSPH_OK, "%s", csph_session_error(a.s));
  ck_assert_double_eq(tu_metric(b.s, "ep.operator_widened_rows"), 0);
  ck_assert_double_gt(tu_metric(b.s, "ep.operator_infeasible_rows"), 0);
  ck_assert(memcmp(tu_field(a.s, "diffusion"), tu_field(b.s, "diffusion"),
                   sizeof(double) * (size_t)a.s->reg.n_owned) == 0);
  tu_done(&a);
  tu_done(&b);
}
END_TEST

/* The largest excursion out of [0, 1] of one forward-Euler diffusion step at the operator's
   limit 1 / max_i sum_j |a_ij| from a random 0/1 field, with fibres at an angle (ar 0.16: the
   natural weights of cross-fibre pairs are negative); and the rows left without a positive
   stencil. */
static double euler_overshoot(const char *fill, const char *correction, double ratio,
                              double *infeasible, double *components, double *weakest) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [3 mm, 3 mm, 3 mm], spacing: 0.25 mm, "
           "fill: %s, seed: 4}\n"
           "fibres: {plugin: geometry/fibres_constant, direction: [1, 2, 3]}\n"
           "sph: {kernel: wendland_c2, support_radius: %g mm, volumes: %s}\n"
           "init: {plugin: test/ep_initial, noise: 1, binary: 1}\n"
           "ep: {plugin: ep/mitchell_schaeffer, d_f: 1e-4, ar: 0.16, correction: %s, "
           "scheme: split}\n"   /* the whole operator's explicit limit */
           "time: {end: 0 s}\n" /* no step: the fields at the start, and the metrics */
           "output: {fields: [diffusion]}\n",
           fill, ratio * 0.25, strcmp(fill, "random") ? "geometry" : "shepard", correction);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *v = tu_field(r.s, "v_initial"), *L = tu_field(r.s, "diffusion");
  double dt = tu_metric(r.s, "ep.dt_diffusion_limit"), worst = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    double v1 = v[i] + dt * L[i];
    worst = fmax(worst, fmax(-v1, v1 - 1));
  }
  *infeasible = strcmp(correction, "tensor") ? tu_metric(r.s, "ep.operator_infeasible_rows") : -1;
  *components = tu_metric(r.s, "ep.operator_components");
  *weakest = tu_metric(r.s, "ep.operator_weakest_row");
  tu_done(&r);
  return worst;
}

START_TEST(positive_stencils_keep_the_maximum_principle) {
  /* Every row non-negative: one step at the limit stays in [0, 1], on a lattice, a random and
     a relaxed random (blue-noise) cloud, at 2 and 3 spacings of support; the tensor-corrected
     natural weights leave it. The rows with no consistent positive stencil (edges and corners
     of this oblique anisotropy) are reported. */
  /* Structure: one connected part, and no particle that barely exchanges current (the
     weakest row's positive weights against the mean row's; a uniform random cloud has such
     particles, below 0.001 here at 2 spacings, a lattice's corners 0.16, a blue-noise cloud
     0.25). */
  const char *fills[3] = {"vertex", "random", "blue_noise"};
  for (int f = 0; f < 3; f++)
    for (int k = 2; k <= 3; k++) {
      double infeasible, parts, weakest;
      double e = euler_overshoot(fills[f], "positive", k, &infeasible, &parts, &weakest);
      fprintf(stderr,
              "positive, %s, support %d spacings: overshoot %.3g, %g rows without a "
              "consistent positive stencil, %g connected part(s), weakest row %.3f of the "
              "mean\n",
              fills[f], k, e, infeasible, parts, weakest);
      ck_assert_msg(e < 1e-12, "%s, support %d: overshoot %g", fills[f], k, e);
      ck_assert_double_eq(parts, 1);
      if (strcmp(fills[f], "random")) ck_assert_double_gt(weakest, 0.1);
    }
  /* A scar that cuts the cube in two leaves two parts, and says so. */
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [3 mm, 3 mm, 3 mm], spacing: 0.25 mm}\n"
               "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
               "sph: {kernel: wendland_c2, support_radius: 0.5 mm}\n"
               "ep:\n  plugin: ep/mitchell_schaeffer\n  correction: positive\n"
               "  regions:\n    - {shape: box, min: [1.3 mm, -1 mm, -1 mm], "
               "max: [1.7 mm, 4 mm, 4 mm], scale: 0}\n"
               "time: {end: 0 s}\n",
               NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq(tu_metric(r.s, "ep.operator_components"), 2);
  tu_done(&r);
  double none, parts, weakest, e = euler_overshoot("vertex", "tensor", 3, &none, &parts, &weakest);
  fprintf(stderr, "tensor, lattice: overshoot %.3g\n", e);
  ck_assert_msg(e > 1e-3, "the natural weights kept the bound too (%g)", e);
}
END_TEST

START_TEST(variable_conductivity_second_order) {
  const char *ops[2] = {"pair", "hessian"};
  const double ratio[2] = {2.5, 2.5};
  for (int o = 0; o < 2; o++) {
    double e1 = twisted_error(ops[o], 0.2e-3, ratio[o]);
    double e2 = twisted_error(ops[o], 0.1e-3, ratio[o]);
    double order = log(e1 / e2) / log(2.0);
    printf("%s: twisted fibres, error %.3e at dx 0.2 mm, %.3e at 0.1 mm: order %.2f\n", ops[o], e1,
           e2, order);
    ck_assert_msg(order > 1.8, "%s: observed order %g (errors %g, %g)", ops[o], order, e1, e2);
  }
}
END_TEST

/* sum_i V_i (L v)_i = 0 to round-off for any v, on a lattice and a random cloud, with a
   scar and a grey zone. */
START_TEST(operators_conserve) {
  const char *ops[2] = {"pair", "hessian"}, *fills[2] = {"vertex", "random"};
  for (int o = 0; o < 2; o++)
    for (int f = 0; f < 2; f++) {
      char yaml[2048];
      snprintf(yaml, sizeof yaml,
               "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.25 mm, "
               "fill: %s, seed: 5}\n"
               "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
               "sph: {kernel: wendland_c2, support_radius: 0.8 mm, volumes: %s}\n"
               "init: {plugin: test/ep_initial, noise: 1, c: 0.5}\n"
               "ep:\n  plugin: ep/mitchell_schaeffer\n  operator: %s\n"
               "  regions:\n"
               "    - {shape: sphere, centre: [1.5 mm, 1 mm, 1 mm], radius: 0.8 mm, scale: 0.1}\n"
               "    - {shape: sphere, centre: [1.5 mm, 1 mm, 1 mm], radius: 0.4 mm, scale: 0}\n"
               "output: {fields: [diffusion, conductivity_scale]}\n",
               fills[f], f ? "shepard" : "geometry", ops[o]);
      tu_run r = tu_scene(yaml, NULL, 0);
      ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
      const double *V = tu_field(r.s, "volume"), *L = tu_field(r.s, "diffusion");
      const double *sc = tu_field(r.s, "conductivity_scale");
      double sum = 0, mag = 0;
      int scar = 0;
      for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
        sum += V[i] * L[i];
        mag += V[i] * fabs(L[i]);
        scar += sc[i] == 0;
        if (sc[i] == 0) ck_assert_msg(L[i] == 0, "a scar particle exchanges current");
      }
      ck_assert_int_gt(scar, 0);
      ck_assert_msg(fabs(sum) < 1e-13 * mag, "%s on %s: sum V Lv = %g of %g", ops[o], fills[f], sum,
                    mag);
      tu_done(&r);
    }
}
END_TEST

/* The relative drift of sum V v from the initial field v_initial over a run, and how much the
   field itself changed (sum V |v - v0| over sum V v0). */
static double volume_drift(const tu_run *r, double *change) {
  const double *V = tu_field(r->s, "volume"), *v0 = tu_field(r->s, "v_initial");
  const double *v = tu_field(r->s, "ep_v");
  double s0 = 0, s1 = 0, moved = 0;
  for (csph_index i = 0; i < r->s->reg.n_owned; i++) {
    s0 += V[i] * v0[i];
    s1 += V[i] * v[i];
    moved += V[i] * fabs(v[i] - v0[i]);
  }
  *change = moved / s0;
  return (s1 - s0) / s0;
}

/* The row-wise positive forms do not conserve sum V v exactly (V_i a_ij is not symmetric):
   their drift over a pure-diffusion run (no reaction: tau_in = tau_out = 1e15 s) from a random
   field, 20 ms at the default step, on a lattice and a blue-noise cloud, against the symmetric
   tensor form's round-off. */
START_TEST(positive_forms_drift) {
  const char *fills[2] = {"vertex", "blue_noise"}, *corr[3] = {"tensor", "positive", "entropic"};
  for (int f = 0; f < 2; f++)
    for (int c = 0; c < 3; c++) {
      char yaml[2048];
      snprintf(yaml, sizeof yaml,
               "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.25 mm, "
               "fill: %s, seed: 5}\n"
               "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
               "sph: {kernel: wendland_c2, support_radius: %s}\n"
               "init: {plugin: test/ep_initial, noise: 0.5, c: 0.5}\n"
               "ep: {plugin: ep/mitchell_schaeffer, d_f: 1e-4, tau_in: 1e15 s, tau_out: 1e15 s, "
               "correction: %s}\n"
               "time: {end: 20 ms}\n",
               fills[f], c ? "0.5 mm" : "0.75 mm", corr[c]);
      tu_run r = tu_scene(yaml, NULL, 1);
      ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
      double change, drift = volume_drift(&r, &change);
      fprintf(stderr,
              "conservation, %s, correction %s: sum V v drifts by %.3e over 20 ms (the field "
              "itself changes by %.3f of it)\n",
              fills[f], corr[c], drift, change);
      /* measured: tensor 2e-15; positive -5.3e-3 (lattice) and 6.3e-3 (blue noise), entropic
         1.2e-2 and 6.1e-3, while the field itself changes by half its mean: the price of
         rows that are not symmetric, reported here, bounded loosely */
      double bound = c ? 2e-2 : 1e-12;
      ck_assert_double_lt(fabs(drift), bound);
      tu_done(&r);
    }
}
END_TEST

/* A Neumann eigenmode of the box [0, 6] x [0, 3] x [0, 3] mm, fibres along x: v = 0.5 + 0.1
   cos(pi x / Lx) cos(pi y / Ly) decays as exp(-lambda t), lambda = d_f (pi/Lx)^2 +
   ar d_f (pi/Ly)^2, under pure diffusion (no reaction), for 10 ms. Refined at a fixed support
   of k spacings. The volume-weighted L2 error relative to the mode's amplitude, split into its
   mean (what a form that does not conserve sum V v drifts by) and the rest (the mode's
   shape); and the shape error more than 0.9 mm from the surfaces (the boundary layer apart). */
typedef struct mode_error {
  double all, mean, shape, interior;
} mode_error;

/* The volume-weighted L2 norms of the error e of a mode of amplitude amp (taken over the
   particles, over the interior ones, inner[i] != 0, for `interior`), relative to amp; frees
   e and inner. */
static mode_error mode_stats(csph_index n, const double *V, double *e, unsigned char *inner,
                             double amp) {
  double se = 0, sv = 0;
  for (csph_index i = 0; i < n; i++) {
    se += V[i] * e[i];
    sv += V[i];
  }
  double mean = se / sv, a2 = 0, s2 = 0, i2 = 0, iv = 0;
  for (csph_index i = 0; i < n; i++) {
    double d = e[i] - mean;
    a2 += V[i] * e[i] * e[i];
    s2 += V[i] * d * d;
    if (inner[i]) i2 += V[i] * d * d, iv += V[i];
  }
  free(e);
  free(inner);
  return (mode_error){sqrt(a2 / sv) / amp, fabs(mean) / amp, sqrt(s2 / sv) / amp,
                      sqrt(i2 / iv) / amp};
}

/* Prints one form's errors at the three spacings hs. */
static void print_modes(const char *what, const char *fill, const char *corr, double k,
                        const mode_error m[3], const double hs[3]) {
  double rate = log(hs[1] / hs[2]);
  fprintf(stderr,
          "%s, %s, %s, support %g: L2 %.2e %.2e %.2e (order %.2f); mean %.2e %.2e %.2e; shape "
          "%.2e %.2e %.2e (order %.2f); interior shape %.2e %.2e %.2e (order %.2f)\n",
          what, fill, corr, k, m[0].all, m[1].all, m[2].all, log(m[1].all / m[2].all) / rate,
          m[0].mean, m[1].mean, m[2].mean, m[0].shape, m[1].shape, m[2].shape,
          log(m[1].shape / m[2].shape) / rate, m[0].interior, m[1].interior, m[2].interior,
          log(m[1].interior / m[2].interior) / rate);
}

/* What a run of eigenmode_run used: its step, whether it was imex, the whole operator's
   explicit limit. */
typedef struct mode_run {
  double dt, imex, full_limit;
} mode_run;

static mode_error eigenmode_run(const char *fill, const char *corr, double k, double h,
                                const char *extra, mode_run *used) {
  const double Lx = 6e-3, Ly = 3e-3, d_f = 1e-4, ar = 0.16, T = 10e-3, skin = 0.9e-3;
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [6 mm, 3 mm, 3 mm], spacing: %g mm, fill: %s, "
           "seed: 2}\n"
           "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
           "sph: {kernel: wendland_c2, support_radius: %g mm}\n"
           "init: {plugin: test/ep_initial, c: 0.5, amplitude: 0.1, cosine: [%.17g, %.17g, 0]}\n"
           "ep: {plugin: ep/mitchell_schaeffer, d_f: %g, ar: %g, tau_in: 1e15 s, tau_out: 1e15 s, "
           "correction: %s%s}\n"
           "time: {end: %g s}\n",
           1e3 * h, fill, 1e3 * k * h, TU_PI / Lx, TU_PI / Ly, d_f, ar, corr, extra ? extra : "",
           T);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume"), *v = tu_field(r.s, "ep_v");
  double amp =
      0.1 * exp(-(d_f * (TU_PI / Lx) * (TU_PI / Lx) + ar * d_f * (TU_PI / Ly) * (TU_PI / Ly)) * T);
  csph_index n = r.s->reg.n_owned;
  double *e = malloc(sizeof *e * (size_t)n);
  unsigned char *inner = malloc((size_t)n);
  ck_assert(e && inner);
  for (csph_index i = 0; i < n; i++) {
    const double *x = X + 3 * i;
    e[i] = v[i] - (0.5 + amp * cos(TU_PI * x[0] / Lx) * cos(TU_PI * x[1] / Ly));
    inner[i] = x[0] > skin && x[0] < Lx - skin && x[1] > skin && x[1] < Ly - skin && x[2] > skin &&
               x[2] < Ly - skin;
  }
  mode_error m = mode_stats(n, V, e, inner, amp);
  if (used) {
    used->dt = r.s->dt;
    used->imex = tu_metric(r.s, "ep.implicit_diffusion");
    used->full_limit = used->imex ? tu_metric(r.s, "ep.dt_diffusion_full_limit")
                                  : tu_metric(r.s, "ep.dt_diffusion_limit");
  }
  tu_done(&r);
  return m;
}

static mode_error eigenmode_error(const char *fill, const char *corr, double k, double h) {
  return eigenmode_run(fill, corr, k, h, NULL, NULL);
}

START_TEST(neumann_eigenmode_converges) {
  /* Measured (0.3, 0.2, 0.15 mm): see the printed table; the assertions are the trends that
     hold, not the order 1.8, which needs the symmetric positive form not built yet. */
  struct {
    const char *fill, *corr;
    double k;
  } cases[] = {{"vertex", "tensor", 3},
               {"vertex", "positive", 2},
               {"vertex", "entropic", 2},
               {"blue_noise", "positive", 2}};
  const double hs[3] = {0.3e-3, 0.2e-3, 0.15e-3};
  for (int c = 0; c < 4; c++) {
    mode_error m[3];
    for (int q = 0; q < 3; q++)
      m[q] = eigenmode_error(cases[c].fill, cases[c].corr, cases[c].k, hs[q]);
    print_modes("eigenmode", cases[c].fill, cases[c].corr, cases[c].k, m, hs);
    ck_assert(m[2].shape < m[0].shape); /* the mode's shape converges on every form */
    if (!strcmp(cases[c].corr, "tensor")) ck_assert_double_lt(m[2].mean, 1e-10); /* conserved */
  }
}
END_TEST

/* scheme auto on a uniform random cloud, whose close pairs make the explicit limit tens of
   times the typical particle's: it takes imex there and split on a lattice. imex's step is at
   least 8 times the explicit limit, and the Neumann eigenmode decays as analytically: its
   error at that step is within 10% of the explicit scheme's at its own step, plus 1e-3 of the
   amplitude (both against the exact mode, not against each other). */
START_TEST(imex_eigenmode_on_random_cloud) {
  mode_run used_imex, used_split, used_lattice;
  mode_error imex = eigenmode_run("random", "positive", 2.5, 0.25e-3, NULL, &used_imex);
  mode_error split =
      eigenmode_run("random", "positive", 2.5, 0.25e-3, ", scheme: split", &used_split);
  mode_error lattice = eigenmode_run("vertex", "positive", 2, 0.25e-3, NULL, &used_lattice);
  fprintf(stderr,
          "imex on a random cloud: step %.3g ms (the whole operator's explicit limit %.3g ms), "
          "L2 error %.3e, shape %.3e; split at %.3g ms: L2 %.3e, shape %.3e; lattice: imex %g\n",
          1e3 * used_imex.dt, 1e3 * used_imex.full_limit, imex.all, imex.shape, 1e3 * used_split.dt,
          split.all, split.shape, used_lattice.imex);
  ck_assert_double_eq(used_imex.imex, 1);
  ck_assert_double_eq(used_split.imex, 0);
  ck_assert_double_eq(used_lattice.imex, 0);
  ck_assert_double_gt(used_imex.dt, 8 * used_split.dt);
  ck_assert_double_lt(imex.all, 1.1 * split.all + 1e-3);
  ck_assert_double_lt(imex.shape, 1.1 * split.shape + 1e-3);
  (void)lattice;
}
END_TEST

/* The stiff pairs are split off symmetrically: with the symmetric tensor form, imex conserves
   sum V v to the solver's tolerance on a random cloud (pure diffusion, 20 ms). */
START_TEST(imex_conserves_symmetric_forms) {
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.25 mm, "
               "fill: random, seed: 5}\n"
               "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
               "sph: {kernel: wendland_c2, support_radius: 0.75 mm, volumes: shepard}\n"
               "init: {plugin: test/ep_initial, noise: 0.5, c: 0.5}\n"
               "ep: {plugin: ep/mitchell_schaeffer, d_f: 1e-4, tau_in: 1e15 s, tau_out: 1e15 s, "
               "correction: tensor, scheme: imex, implicit_tolerance: 1e-13}\n"
               "time: {end: 20 ms}\n",
               NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double change, drift = volume_drift(&r, &change);
  double pairs = tu_metric(r.s, "ep.implicit_pairs");
  fprintf(stderr, "imex, tensor, random cloud: %g stiff pairs, drift %.3e (change %.3f)\n", pairs,
          drift, change);
  ck_assert_double_gt(pairs, 0);
  ck_assert_double_gt(change, 0.05);
  ck_assert_double_lt(fabs(drift), 1e-10);
  tu_done(&r);
}
END_TEST

/* A solve that does not reach its tolerance stops the run, with the residual and a hint. */
START_TEST(imex_failure_reported) {
  tu_run r = tu_scene(
      "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 2 mm], spacing: 0.25 mm, "
      "fill: random, seed: 5}\n"
      "fibres: {plugin: geometry/fibres_constant, direction: [1, 1, 0]}\n"
      "sph: {kernel: wendland_c2, support_radius: 0.5 mm, volumes: shepard}\n"
      "init: {plugin: test/ep_initial, noise: 0.5, c: 0.5}\n"
      "ep: {plugin: ep/mitchell_schaeffer, d_f: 1e-4, scheme: imex, implicit_tolerance: 1e-300, "
      "implicit_max_iterations: 1}\n"
      "time: {end: 1 ms}\n",
      NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "implicit diffusion did not converge");
  tu_assert_error_has(r.s, "implicit_max_iterations");
  tu_done(&r);
}
END_TEST

/* A thick tube r_in < r < r_out, 0 < z < Lz, around the z axis, with helical fibres whose
   helix angle turns from +60 deg at r_in to -60 deg at r_out. v = cos(k z) g(r), k = pi / Lz,
   is a Neumann eigenmode when g solves the radial problem
     -(1/r) (r d_t g')' + k^2 c(r) g = lambda g,   g'(r_in) = g'(r_out) = 0,
   with c = d_t + (d_f - d_t) sin^2 a(r), D's zz entry (the e_theta part of D grad v has no
   divergence on an axisymmetric tube). The radial problem is solved here by finite volumes on
   4000 cells and inverse iteration, for the mode with one radial node: a mode that varies
   through the wall and along the axis, so that it sees the fibres' rotation. The tube is an
   STL surface filled by geometry/point_cloud (lattice with cut cells, or blue noise); the
   mode replaces ep_v after the set-up, and 10 ms of pure diffusion follow. */
enum { TUBE_CELLS = 4000 };
static const double tube_in = 2e-3, tube_out = 3.5e-3, tube_len = 3e-3;

typedef struct tube_mode {
  double lambda, g[TUBE_CELLS];
} tube_mode;

static double tube_c(double r, double d_f, double ar) {
  double a = TU_PI / 3 - 2 * TU_PI / 3 * (r - tube_in) / (tube_out - tube_in);
  return ar * d_f + (1 - ar) * d_f * sin(a) * sin(a);
}

static void tube_solve(double d_f, double ar, tube_mode *m) {
  const int n = TUBE_CELLS;
  const double w = tube_out - tube_in, dr = w / n, k = TU_PI / tube_len, dt = ar * d_f;
  static double diag[TUBE_CELLS], off[TUBE_CELLS], mass[TUBE_CELLS], y[TUBE_CELLS];
  static double cp[TUBE_CELLS], dp[TUBE_CELLS];
  for (int i = 0; i < n; i++) {
    double r = tube_in + (i + 0.5) * dr, lo = tube_in + i * dr, hi = lo + dr;
    mass[i] = r * dr;
    off[i] = i + 1 < n ? -hi * dt / dr : 0; /* A(i, i+1) */
    diag[i] = (i > 0 ? lo * dt / dr : 0) + (i + 1 < n ? hi * dt / dr : 0) +
              k * k * tube_c(r, d_f, ar) * r * dr;
    m->g[i] = cos(TU_PI * (i + 0.5) / n); /* one node: the start */
  }
  /* the shift: the mode's eigenvalue for a constant c, nearer to it than to its neighbours' */
  double cbar = 0;
  for (int i = 0; i < n; i++) cbar += tube_c(tube_in + (i + 0.5) * dr, d_f, ar) / n;
  const double sigma = dt * (TU_PI / w) * (TU_PI / w) + k * k * cbar;
  for (int it = 0; it < 30; it++) { /* (A - sigma M) y = M g, by the Thomas algorithm */
    for (int i = 0; i < n; i++) {
      double b = diag[i] - sigma * mass[i], a = i > 0 ? off[i - 1] : 0, rhs = mass[i] * m->g[i];
      double den = b - (i > 0 ? a * cp[i - 1] : 0);
      cp[i] = off[i] / den;
      dp[i] = (rhs - (i > 0 ? a * dp[i - 1] : 0)) / den;
    }
    for (int i = n - 1; i >= 0; i--) y[i] = dp[i] - (i + 1 < n ? cp[i] * y[i + 1] : 0);
    double big = 0;
    for (int i = 0; i < n; i++) big = fmax(big, fabs(y[i]));
    for (int i = 0; i < n; i++) m->g[i] = y[i] / big * (y[0] > 0 ? 1 : -1);
  }
  double num = 0, den = 0;
  int nodes = 0;
  for (int i = 0; i < n; i++) {
    double Ag = diag[i] * m->g[i] + (i + 1 < n ? off[i] * m->g[i + 1] : 0) +
                (i > 0 ? off[i - 1] * m->g[i - 1] : 0);
    num += m->g[i] * Ag;
    den += mass[i] * m->g[i] * m->g[i];
    if (i > 0) nodes += (m->g[i] > 0) != (m->g[i - 1] > 0);
  }
  ck_assert_int_eq(nodes, 1);
  m->lambda = num / den;
}

static double tube_g(const tube_mode *m, double r) { /* linear between the cell centres */
  double s = (r - tube_in) / (tube_out - tube_in) * TUBE_CELLS - 0.5;
  int i = (int)floor(s);
  if (i < 0) return m->g[0];
  if (i >= TUBE_CELLS - 1) return m->g[TUBE_CELLS - 1];
  return m->g[i] + (s - i) * (m->g[i + 1] - m->g[i]);
}

/* The tube as a closed STL surface of 256 sectors (outward normals). */
static const char *tube_surface(void) {
  static char path[512];
  if (path[0]) return path;
  const int sectors = 256;
  size_t cap = (size_t)sectors * 8 * 320 + 64, len = 0;
  char *text = malloc(cap);
  ck_assert_ptr_nonnull(text);
  len += (size_t)snprintf(text + len, cap - len, "solid tube\n");
  for (int k = 0; k < sectors; k++) {
    double t0 = 2 * TU_PI * k / sectors, t1 = 2 * TU_PI * ((k + 1) % sectors) / sectors;
    double c0 = cos(t0), s0 = sin(t0), c1 = cos(t1), s1 = sin(t1);
    /* the corners of the sector: o/i outer/inner, 0/1 the two angles, b/t bottom/top */
    double P[8][3] = {
        {tube_out * c0, tube_out * s0, 0},        {tube_out * c1, tube_out * s1, 0},
        {tube_out * c1, tube_out * s1, tube_len}, {tube_out * c0, tube_out * s0, tube_len},
        {tube_in * c0, tube_in * s0, 0},          {tube_in * c1, tube_in * s1, 0},
        {tube_in * c1, tube_in * s1, tube_len},   {tube_in * c0, tube_in * s0, tube_len}};
    /* outer wall, inner wall, top, bottom: two triangles each, counter-clockwise seen from
       outside */
    const int tri[8][3] = {{0, 1, 2}, {0, 2, 3}, {4, 6, 5}, {4, 7, 6},
                           {7, 3, 2}, {7, 2, 6}, {4, 1, 0}, {4, 5, 1}};
    for (int q = 0; q < 8; q++) {
      const double *a = P[tri[q][0]], *b = P[tri[q][1]], *c = P[tri[q][2]];
      double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      double nrm[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
      double nn = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
      len += (size_t)snprintf(text + len, cap - len, "facet normal %.17g %.17g %.17g\nouter loop\n",
                              nrm[0] / nn, nrm[1] / nn, nrm[2] / nn);
      for (int e = 0; e < 3; e++) {
        const double *p = P[tri[q][e]];
        len +=
            (size_t)snprintf(text + len, cap - len, "vertex %.17g %.17g %.17g\n", p[0], p[1], p[2]);
      }
      len += (size_t)snprintf(text + len, cap - len, "endloop\nendfacet\n");
      ck_assert(len < cap);
    }
  }
  snprintf(text + len, cap - len, "endsolid tube\n");
  snprintf(path, sizeof path, "%s", tu_write("tube.stl", text));
  free(text);
  return path;
}

static mode_error tube_error(const tube_mode *m, const char *fill, const char *corr, double k,
                             double h, double d_f, double ar) {
  const double T = 10e-3, skin = 0.4e-3, kz = TU_PI / tube_len;
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/point_cloud, file: '%s', resolution: %g mm, fill: %s, "
           "seed: 2}\n"
           "fibres: {plugin: test/fibre_tube, r_in: %.17g, r_out: %.17g, angle_in: 60 deg, "
           "angle_out: -60 deg}\n"
           "sph: {kernel: wendland_c2, support_radius: %g mm}\n"
           "ep: {plugin: ep/mitchell_schaeffer, d_f: %g, ar: %g, tau_in: 1e15 s, tau_out: 1e15 s, "
           "correction: %s}\n"
           "time: {end: %g s}\n",
           tube_surface(), 1e3 * h, fill, tube_in, tube_out, 1e3 * k * h, d_f, ar, corr, T);
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  csph_index n = r.s->reg.n_owned;
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  double *v = csk_reg_find(&r.s->reg, "ep_v")->data; /* the mode, in place of v_initial */
  for (csph_index i = 0; i < n; i++) {
    const double *x = X + 3 * i;
    v[i] = 0.5 + 0.1 * cos(kz * x[2]) * tube_g(m, hypot(x[0], x[1]));
  }
  ck_assert_int_eq(csph_session_run(r.s), CSPH_OK);
  double amp = 0.1 * exp(-m->lambda * T);
  double *e = malloc(sizeof *e * (size_t)n);
  unsigned char *inner = malloc((size_t)n);
  ck_assert(e && inner);
  for (csph_index i = 0; i < n; i++) {
    const double *x = X + 3 * i;
    double rad = hypot(x[0], x[1]);
    e[i] = v[i] - (0.5 + amp * cos(kz * x[2]) * tube_g(m, rad));
    inner[i] =
        rad > tube_in + skin && rad < tube_out - skin && x[2] > skin && x[2] < tube_len - skin;
  }
  mode_error me = mode_stats(n, V, e, inner, amp);
  tu_done(&r);
  return me;
}

START_TEST(helical_tube_eigenmode_converges) {
  const double d_f = 1e-4, ar = 0.16;
  static tube_mode m;
  tube_solve(d_f, ar, &m);
  /* lambda = 130.7044 1/s; the radial solve at 8000 cells moves it by 4e-8 relative, and for
     ar = 1 it gives the annulus' Bessel-function eigenvalue to 1e-8 (checked with scipy) */
  ck_assert_double_lt(fabs(m.lambda - 130.7044) / 130.7044, 1e-6);
  /* Measured (0.3, 0.2, 0.15 mm), L2 error over the tube and, apart, the interior's (further
     than 0.4 mm from the walls):
       lattice, tensor, 3 spacings:      8.4%, 5.7%, 2.9%  (order 2.4); interior 0.90%
       lattice, positive, 2 spacings:   15.0%, 11.6%, 10.5%;             interior 5.6%
       lattice, positive, 2.5 spacings:  5.8%, 2.4%, 1.26% (order 2.2); interior 0.97%
       (lattice, entropic, 2.5 spacings: 4.7%, 1.6%, 1.29%; interior 0.94%; not run here)
       blue noise, entropic, 2.5:        6.3%, 2.7%, 1.27% (order 2.3); interior 0.92%
     The positive forms need the surface fill's wall_distance and wall_normal: their no-flux
     rows then hold at the wall, not at the particle (without them, at 3 spacings, the
     lattice's error stalls at 5.0% where it reaches 1.5% with them: the surface rows'
     truncation error stays at 20-90% of D:H). At 2 spacings
     about 10% of the lattice's rows, interior ones too, have no positive stencil for these
     oblique fibres (at 2.5 spacings 0.9%, all at the walls), and the error stalls. */
  struct {
    const char *fill, *corr;
    double k;
  } cases[] = {{"lattice", "tensor", 3},
               {"lattice", "positive", 2},
               {"lattice", "positive", 2.5},
               {"blue_noise", "entropic", 2.5}};
  double finest[4];
  const double hs[3] = {0.3e-3, 0.2e-3, 0.15e-3};
  for (int c = 0; c < 4; c++) {
    mode_error e[3];
    for (int q = 0; q < 3; q++)
      e[q] = tube_error(&m, cases[c].fill, cases[c].corr, cases[c].k, hs[q], d_f, ar);
    print_modes("helical tube", cases[c].fill, cases[c].corr, cases[c].k, e, hs);
    finest[c] = e[2].all;
    ck_assert(e[2].interior < e[0].interior); /* the interior converges on every form */
    ck_assert(e[2].all < e[0].all);
    double order = log(e[0].all / e[2].all) / log(hs[0] / hs[2]);
    if (cases[c].k != 2) { /* the consistent ones: monotone, and (from 0.3 to 0.15 mm) of
                              order 1.55 (tensor) and 2.2-2.3 (the positive forms) */
      ck_assert(e[2].all < e[1].all && e[1].all < e[0].all);
      ck_assert_double_gt(order, strcmp(cases[c].corr, "tensor") ? 1.75 : 1.4);
    }
  }
  /* at 2.5 spacings the positive forms beat the tensor form at 3 */
  for (int c = 2; c < 4; c++) ck_assert_double_lt(finest[c], 0.6 * finest[0]);
}
END_TEST

/* ---- Time integration against an independent ODE solution --------------------------- */

typedef struct ode_times {
  double act, rep;
} ode_times;

/* The space-clamped MS cell under a stimulus of 1/ms for 2 ms, by RK4 at 0.1 us. */
static ode_times ode_reference(void) {
  const double ti = 0.3e-3, to = 6e-3, top = 120e-3, tc = 150e-3, vg = 0.13, thr = 0.5;
  double v = 0, w = 1, t = 0, h = 1e-7;
  ode_times r = {-1, -1};
  while (t < 0.5) {
    double y[2] = {v, w}, k[4][2];
    for (int s = 0; s < 4; s++) {
      double c = s == 0 ? 0 : (s == 3 ? 1 : 0.5), ts = t + c * h;
      double vv = y[0] + (s ? c * h * k[s - 1][0] : 0), ww = y[1] + (s ? c * h * k[s - 1][1] : 0);
      double J = ts < 2e-3 ? 1e3 : 0;
      k[s][0] = ww * vv * vv * (1 - vv) / ti - vv / to + J;
      k[s][1] = vv < vg ? (1 - ww) / top : -ww / tc;
    }
    double vn = v + h / 6 * (k[0][0] + 2 * k[1][0] + 2 * k[2][0] + k[3][0]);
    w += h / 6 * (k[0][1] + 2 * k[1][1] + 2 * k[2][1] + k[3][1]);
    if (r.act < 0 && v < thr && vn >= thr) r.act = t + h * (thr - v) / (vn - v);
    if (r.act >= 0 && r.rep < 0 && v >= thr && vn < thr) r.rep = t + h * (v - thr) / (v - vn);
    v = vn;
    t += h;
  }
  return r;
}

static ode_times uniform_cell(const char *scheme, double dt) {
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "time: {end: 0.5 s}\n"
           "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
           "sph: {kernel: wendland_c2, support_radius: 1.2 mm}\n"
           "ep:\n  plugin: ep/mitchell_schaeffer\n  dt: %.17g\n  ar: 1\n  scheme: %s\n"
           "  stimuli: [{shape: box, min: [-1 mm, -1 mm, -1 mm], max: [2 mm, 2 mm, 2 mm], "
           "amplitude: 1 1/ms, duration: 2 ms}]\n",
           dt, scheme);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *ta = tu_field(r.s, "activation_time"), *tr = tu_field(r.s, "repolarisation_time");
  ode_times o = {ta[0], tr[0]};
  for (csph_index i = 1; i < r.s->reg.n_owned; i++)
    ck_assert_msg(ta[i] == ta[0] && tr[i] == tr[0], "a uniform state stays uniform");
  tu_done(&r);
  return o;
}

START_TEST(cell_against_rk4) {
  ode_times ref = ode_reference();
  ck_assert(ref.act > 0 && ref.rep > ref.act);
  const char *schemes[2] = {"euler", "split"};
  for (int s = 0; s < 2; s++) {
    ode_times a = uniform_cell(schemes[s], 0.02e-3), b = uniform_cell(schemes[s], 0.01e-3);
    double eb = fabs(b.rep - ref.rep);
    fprintf(stderr,
            "%s: activation %.5f / %.5f ms (rk4 %.5f), repolarisation %.4f / %.4f ms (rk4 "
            "%.4f): activation order %.2f\n",
            schemes[s], 1e3 * a.act, 1e3 * b.act, 1e3 * ref.act, 1e3 * a.rep, 1e3 * b.rep,
            1e3 * ref.rep, log(fabs(a.act - ref.act) / fabs(b.act - ref.act)) / log(2.0));
    ck_assert_msg(fabs(b.act - ref.act) < 3 * 0.01e-3, "%s: activation off by %g s", schemes[s],
                  b.act - ref.act);
    ck_assert_msg(eb < 1e-3 * (ref.rep - ref.act), "%s: APD off by %g s", schemes[s], eb);
    /* The upstroke converges at first order; the repolarisation error, a few us, is set by
       where the gate's switch falls between steps and does not fall monotonically. */
    double order = log(fabs(a.act - ref.act) / fabs(b.act - ref.act)) / log(2.0);
    ck_assert_msg(order > 0.8 && order < 1.3, "%s: first order expected, got %g", schemes[s],
                  order);
  }
}
END_TEST

/* Beats at a cycle length: three activations, no re-activation, APD statistics. */
START_TEST(beats_at_cycle_length) {
  tu_run r =
      tu_scene("time: {end: 1.05 s, dt: 0.05 ms}\n"
               "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
               "sph: {kernel: wendland_c2, support_radius: 1.2 mm}\n"
               "ep:\n  plugin: ep/mitchell_schaeffer\n  ar: 1\n  cycle_length: 0.5 s\n"
               "  stimuli: [{shape: box, min: [0, 0, 0], max: [1 mm, 1 mm, 1 mm]}]\n",
               NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const int32_t *count = NULL;
  for (int f = 0; f < r.s->reg.n_fields; f++)
    if (strcmp(r.s->reg.fields[f]->name, "activations") == 0) count = r.s->reg.fields[f]->data;
  ck_assert_ptr_nonnull(count);
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) ck_assert_int_eq(count[i], 3);
  ck_assert_double_eq(tu_metric(r.s, "ep.reactivations"), 0);
  double ta = tu_field(r.s, "activation_time")[0];
  ck_assert_msg(ta > 1.0 && ta < 1.002, "latest activation %g s", ta);
  double apd = tu_metric(r.s, "ep.apd_mean");
  ck_assert_msg(apd > 0.1 && apd < 0.45, "APD %g s", apd);
  ck_assert_double_eq(tu_metric(r.s, "ep.apd_min"), tu_metric(r.s, "ep.apd_max"));
  tu_done(&r);
}
END_TEST

/* A bar stimulated at x = 0: the wave reaches the far end; used by the cases below. */
static const char *bar =
    "geometry: {plugin: geometry/box, size: [6 mm, 1 mm, 1 mm], spacing: 0.1 mm}\n"
    "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
    "sph: {kernel: wendland_c2, support_radius: 0.3 mm}\n";

/* The same at 0.2 mm: its diffusion limit (75 us) is above the reaction's at tau_in =
   0.03 ms (60 us), so the reaction limit decides. */
static const char *coarse_bar =
    "geometry: {plugin: geometry/box, size: [6 mm, 1 mm, 1 mm], spacing: 0.2 mm}\n"
    "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
    "sph: {kernel: wendland_c2, support_radius: 0.6 mm}\n";

static double far_activation(tu_run *r, double *vmin, double *vmax) {
  const double *X = tu_field(r->s, "X"), *ta = tu_field(r->s, "activation_time");
  const double *v = tu_field(r->s, "ep_v");
  double far = -2;
  *vmin = INFINITY;
  *vmax = -INFINITY;
  for (csph_index i = 0; i < r->s->reg.n_owned; i++) {
    if (X[3 * i] > 6e-3 - 1e-9) far = fmax(far, ta[i]);
    *vmin = fmin(*vmin, v[i]);
    *vmax = fmax(*vmax, v[i]);
  }
  return far;
}

/* tau_in = 0.03 ms: forward Euler at 0.035 ms is refused with the number; the split scheme
   runs it at that step, stays bounded and conducts. */
START_TEST(stiff_tau_in) {
  char yaml[2048];
  const char *fmt = "%stime: {end: 20 ms, dt: 0.035 ms}\n"
                    "ep:\n  plugin: ep/mitchell_schaeffer\n  tau_in: 0.03 ms\n  scheme: %s\n"
                    "  stimuli: [{shape: set, set: x0}]\n";
  snprintf(yaml, sizeof yaml, fmt, coarse_bar, "euler");
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "exceeds the stability limit");
  tu_done(&r);
  snprintf(yaml, sizeof yaml, fmt, coarse_bar, "split");
  r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double lo, hi, far = far_activation(&r, &lo, &hi);
  ck_assert_msg(far > 0, "the wave did not reach the far end");
  ck_assert_msg(lo > -1e-6 && hi < 1.5, "v left its range: [%g, %g]", lo, hi);
  tu_done(&r);
}
END_TEST

/* ar = 0.01: the transverse diffusivity is 1% of the fibre one (a quarter of the weights
   become negative). The run stays bounded and the planar wave along the fibres crosses the
   bar. */
START_TEST(tiny_anisotropy_ratio) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 15 ms}\n"
           "ep:\n  plugin: ep/mitchell_schaeffer\n  ar: 0.01\n"
           "  stimuli: [{shape: set, set: x0}]\n",
           coarse_bar);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double lo, hi, far = far_activation(&r, &lo, &hi);
  ck_assert_msg(far > 0, "the wave did not reach the far end along the fibres");
  ck_assert_msg(lo > -0.05 && hi < 1.5, "v left its range: [%g, %g]", lo, hi);
  tu_done(&r);
}
END_TEST

/* The far end's activation of the coarse bar (split scheme) with a splitting at a cfl. */
static double bar_front(const char *splitting, double cfl) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 20 ms}\n"
           "ep:\n  plugin: ep/mitchell_schaeffer\n  scheme: split\n  splitting: %s\n  cfl: %g\n"
           "  stimuli: [{shape: set, set: x0}]\n",
           coarse_bar, splitting, cfl);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double lo, hi, far = far_activation(&r, &lo, &hi);
  ck_assert_msg(far > 0, "the wave did not reach the far end");
  ck_assert_msg(lo > -1e-6 && hi < 1.5, "v left its range: [%g, %g]", lo, hi);
  tu_done(&r);
  return far;
}

/* Strang splitting (the reaction over half the step on each side of the diffusion) against
   lie, the default, on the coarse bar. Lie's splitting error is first order, Strang's second:
   their difference halves with the step (ratio 2 within 25%), and is well above what is
   left at a small step. Both converge to one front. What strang keeps is forward Euler's
   error in the diffusion, whose sign (fronts run ahead) is the opposite of lie's splitting
   error here: so strang's whole step error is not always the smaller (printed). */
START_TEST(strang_splitting_removes_the_splitting_error) {
  double ref = bar_front("strang", 1.0 / 32), ref_lie = bar_front("lie", 1.0 / 32);
  double lie[2], strang[2], cfls[2] = {1, 0.5};
  for (int k = 0; k < 2; k++) {
    lie[k] = bar_front("lie", cfls[k]);
    strang[k] = bar_front("strang", cfls[k]);
    fprintf(stderr,
            "coarse bar at cfl %g: far activation lie %.5f ms, strang %.5f ms (at cfl 1/32: "
            "strang %.5f ms, lie %.5f ms)\n",
            cfls[k], 1e3 * lie[k], 1e3 * strang[k], 1e3 * ref, 1e3 * ref_lie);
  }
  double d1 = lie[0] - strang[0], d05 = lie[1] - strang[1];
  ck_assert_double_gt(d05, 5 * fabs(ref_lie - ref));
  ck_assert_double_gt(d1 / d05, 1.5);
  ck_assert_double_lt(d1 / d05, 2.5);
  ck_assert_double_lt(fabs(ref_lie - ref), 0.002 * ref);
}
END_TEST

/* The EP instance of a prepared session. */
static csk_inst *ep_instance(tu_run *r) {
  for (int k = 0; k < r->s->n_inst; k++)
    if (strcmp(r->s->inst[k]->name, "ep") == 0) return r->s->inst[k];
  ck_abort_msg("no ep instance");
  return NULL;
}

/* A fixed step 1.5x the diffusion limit is refused at check, with the limit; at the limit
   it runs. */
START_TEST(step_above_diffusion_limit) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 1 ms}\n"
           "ep: {plugin: ep/mitchell_schaeffer, cfl: 1, stimuli: [{shape: set, set: x0}]}\n",
           bar);
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double limit = ep_instance(&r)->dt_stable;
  /* The diffusion limit of a lattice is about dx^2 / (2 (d_x + d_y + d_z)) (the 7-point
     stencil's); the SPH stencil is wider, so its limit is of that order. */
  double fd = 1e-8 / (2 * 3e-4 * 1.32);
  ck_assert_msg(limit > 0.3 * fd && limit < 3 * fd, "limit %g s, stencil estimate %g s", limit, fd);
  tu_done(&r);
  char over[64];
  snprintf(over, sizeof over, "time.dt=%.17gs", 1.5 * limit);
  const char *ov[] = {over, NULL};
  r = tu_scene(yaml, ov, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "exceeds the stability limit");
  tu_assert_error_has(r.s, "factor 1.5");
  tu_done(&r);
  snprintf(over, sizeof over, "time.dt=%.17gs", limit);
  r = tu_scene(yaml, ov, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  tu_done(&r);
}
END_TEST

/* A wall of zero conductivity across most of a sheet: nothing inside it activates, and the
   wave reaches the far side later, around the wall's end. */
START_TEST(zero_conductivity_region) {
  const char *sheet =
      "time: {end: 40 ms}\n"
      "geometry: {plugin: geometry/box, size: [6 mm, 6 mm, 0.4 mm], spacing: 0.2 mm}\n"
      "sph: {kernel: wendland_c2, support_radius: 0.6 mm}\n"
      "ep:\n  plugin: ep/mitchell_schaeffer\n  ar: 1\n"
      "  stimuli: [{shape: set, set: x0}]\n"
      "%s";
  char yaml[2048];
  snprintf(yaml, sizeof yaml, sheet, "");
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = tu_field(r.s, "X"), *ta = tu_field(r.s, "activation_time");
  csph_index far = -1;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++)
    if (fabs(X[3 * i] - 6e-3) < 1e-9 && fabs(X[3 * i + 1]) < 1e-9 && X[3 * i + 2] == 0) far = i;
  ck_assert_int_ge(far, 0);
  double t_open = ta[far];
  ck_assert_msg(t_open > 0, "no activation without the wall");
  tu_done(&r);
  snprintf(yaml, sizeof yaml, sheet,
           "  regions: [{shape: box, min: [2.5 mm, -1 mm, -1 mm], max: [3.5 mm, 4.5 mm, 1 mm], "
           "scale: 0}]\n");
  r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  X = tu_field(r.s, "X");
  ta = tu_field(r.s, "activation_time");
  int inside = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++)
    if (X[3 * i] > 2.5e-3 - 1e-9 && X[3 * i] < 3.5e-3 + 1e-9 && X[3 * i + 1] < 4.5e-3) {
      inside++;
      ck_assert_msg(ta[i] == -1, "a particle of the scar activated at %g s", ta[i]);
    }
  ck_assert_int_gt(inside, 0);
  ck_assert_msg(ta[far] > t_open + 2e-3, "the wave went through the wall: %g s vs %g s", ta[far],
                t_open);
  tu_done(&r);
}
END_TEST

/* A stray particle far from the cloud: the run does not start, and the message names it. */
START_TEST(isolated_particle) {
  char csv[8192] = "x,y,z,volume\n";
  size_t n = strlen(csv);
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++)
      for (int k = 0; k < 4; k++)
        n += (size_t)snprintf(csv + n, sizeof csv - n, "%g,%g,%g,0.125\n", 0.5 * i, 0.5 * j,
                              0.5 * k);
  snprintf(csv + n, sizeof csv - n, "9,9,9,0.125\n");
  const char *path = tu_write("stray.csv", csv);
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm}\n"
           "sph: {kernel: wendland_c2, support_radius: 1.2 mm}\n"
           "ep: {plugin: ep/mitchell_schaeffer, ar: 1}\n",
           path);
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "isolated");
  tu_assert_error_has(r.s, "64"); /* its global id */
  tu_assert_error_has(r.s, "0.009");
  tu_done(&r);
}
END_TEST

/* Scene errors: clear messages, no run. */
START_TEST(bad_input) {
  struct {
    const char *ep, *needle;
  } cases[] = {
      {"{plugin: ep/mitchell_schaeffer}", "needs fibres"},
      {"{plugin: ep/mitchell_schaeffer, ar: 1, stimuli: [{shape: sphere}]}", "needs a radius"},
      {"{plugin: ep/mitchell_schaeffer, ar: 1, stimuli: [{shape: set, set: nowhere}]}", "nowhere"},
      {"{plugin: ep/mitchell_schaeffer, ar: 1, regions: [{shape: sphere, radius: 1 mm, "
       "centre: [50 mm, 0, 0], scale: 0}]}",
       "holds no particle"},
      {"{plugin: ep/mitchell_schaeffer, ar: 1, support_radius: 1 mm, neighbours: 20}", "not both"},
      {"{plugin: ep/mitchell_schaeffer, ar: 1, tau_in: -1 ms}", "tau_in"},
  };
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    char yaml[1024];
    snprintf(yaml, sizeof yaml,
             "geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
             "sph: {kernel: wendland_c2, support_radius: 1.2 mm}\n"
             "ep: %s\n",
             cases[k].ep);
    tu_run r = tu_scene(yaml, NULL, 0);
    ck_assert_msg(r.status == CSPH_ERR_INPUT, "case %zu: status %d", k, r.status);
    tu_assert_error_has(r.s, cases[k].needle);
    tu_done(&r);
  }
}
END_TEST

/* The EP slab scene loads the EP plug-in and no mechanics. */
START_TEST(ep_scene_loads_no_mechanics) {
  char *text = tu_read(CSPH_SOURCE_DIR "/scenes/ep_slab.yaml");
  ck_assert_ptr_nonnull(text);
  const char *ov[] = {"geometry.spacing=1mm", "sph.support_radius=3mm", NULL};
  tu_run r = tu_scene(text, ov, 0);
  free(text);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  int ep = 0;
  for (int k = 0; k < r.s->n_inst; k++) {
    const char *name = r.s->inst[k]->desc->name;
    ck_assert_msg(strncmp(name, "mech/", 5) != 0, "loaded %s", name);
    ep += strcmp(name, "ep/mitchell_schaeffer") == 0;
  }
  ck_assert_int_eq(ep, 1);
  tu_done(&r);
}
END_TEST

int main(void) {
  Suite *s = suite_create("ep/mitchell_schaeffer");
  /* Timeouts also when run by hand, outside ctest's CK_DEFAULT_TIMEOUT. */
  TCase *op = tcase_create("operator");
  tcase_set_timeout(op, 300);
  tcase_add_test(op, quadratic_on_lattice);
  tcase_add_test(op, quadratic_on_random_cloud);
  tcase_add_test(op, positive_stencils_exact);
  tcase_add_test(op, widened_rows_exact);
  tcase_add_test(op, positive_stencils_keep_the_maximum_principle);
  tcase_add_test(op, variable_conductivity_second_order);
  tcase_add_test(op, operators_conserve);
  tcase_add_test(op, positive_forms_drift);
  tcase_add_test(op, neumann_eigenmode_converges);
  tcase_add_test(op, helical_tube_eigenmode_converges);
  tcase_add_test(op, imex_eigenmode_on_random_cloud);
  tcase_add_test(op, imex_conserves_symmetric_forms);
  tcase_add_test(op, imex_failure_reported);
  suite_add_tcase(s, op);
  TCase *t = tcase_create("time");
  tcase_set_timeout(t, 300);
  tcase_add_test(t, cell_against_rk4);
  tcase_add_test(t, beats_at_cycle_length);
  tcase_add_test(t, strang_splitting_removes_the_splitting_error);
  suite_add_tcase(s, t);
  TCase *x = tcase_create("extreme");
  tcase_set_timeout(x, 300);
  tcase_add_test(x, stiff_tau_in);
  tcase_add_test(x, tiny_anisotropy_ratio);
  tcase_add_test(x, step_above_diffusion_limit);
  tcase_add_test(x, zero_conductivity_region);
  tcase_add_test(x, isolated_particle);
  tcase_add_test(x, bad_input);
  tcase_add_test(x, ep_scene_loads_no_mechanics);
  suite_add_tcase(s, x);
  return tu_main(s, NULL);
}
