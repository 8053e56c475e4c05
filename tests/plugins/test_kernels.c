/* SPH kernel plug-ins, one suite each: normalisation (the integral of W is 1 within 1e-3),
   derivatives against finite differences, compact support, lattice moments. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <string.h>

#include "loader/loader.h"
#include "testutil.h"

static const char *current; /* the plug-in under test, set by each suite's fixture */

static const csph_kernel_fn *kernel(void) {
  static csk_arena a;
  static csk_loader L;
  csk_err e;
  csk_err_clear(&e);
  if (L.arena == NULL) {
    const char *dirs[] = {CSPH_BUILD_PLUGIN_DIR};
    ck_assert_int_eq(csk_loader_init(&L, &a, dirs, 1, &e), CSPH_OK);
  }
  csk_lib *lib;
  ck_assert_msg(csk_loader_open(&L, current, NULL, &lib, &e) == CSPH_OK, "%s", e.msg);
  ck_assert_str_eq(lib->desc->iface_name, CSPH_KERNEL_IFACE);
  return lib->desc->iface;
}

static double W(const csph_kernel_fn *k, double r, double h) {
  double w = NAN;
  k->eval(1, &r, &h, &w, NULL, NULL);
  return w;
}

static double dW(const csph_kernel_fn *k, double r, double h) {
  double d = NAN;
  k->eval(1, &r, &h, NULL, &d, NULL);
  return d;
}

static double d2W(const csph_kernel_fn *k, double r, double h) {
  double d = NAN;
  k->eval(1, &r, &h, NULL, NULL, &d);
  return d;
}

static const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                             0.8611363115940526};
static const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                             0.3478548451374538};

START_TEST(integral_is_one) {
  const csph_kernel_fn *k = kernel();
  double h = 1.3e-3, R = k->support * h, sum = 0;
  int panels = 400;
  for (int p = 0; p < panels; p++) {
    double a = R * p / panels, b = R * (p + 1) / panels;
    for (int q = 0; q < 4; q++) {
      double r = 0.5 * (a + b) + 0.5 * (b - a) * gx[q];
      sum += 0.5 * (b - a) * gw[q] * 4 * TU_PI * r * r * W(k, r, h);
    }
  }
  ck_assert_msg(fabs(sum - 1) < 1e-3, "%s: integral of W = %.8f", current, sum);
}
END_TEST

START_TEST(lattice_sum_is_one) {
  const csph_kernel_fn *k = kernel();
  if (!(k->caps & CSPH_KCAP_W_ZERO)) return; /* singular at r = 0: no lattice sum */
  double h = 1e-3, d = h / 8, R = k->support * h, sum = 0;
  int n = (int)ceil(R / d) + 1;
  for (int x = -n; x <= n; x++)
    for (int y = -n; y <= n; y++)
      for (int z = -n; z <= n; z++)
        sum += W(k, d * sqrt((double)(x * x + y * y + z * z)), h) * d * d * d;
  ck_assert_msg(fabs(sum - 1) < 1e-3, "%s: lattice sum of W = %.8f", current, sum);
}
END_TEST

START_TEST(derivatives_match_finite_differences) {
  const csph_kernel_fn *k = kernel();
  ck_assert(k->caps & CSPH_KCAP_DW);
  double h = 2e-3, R = k->support * h;
  for (int s = 1; s < 40; s++) {
    double r = R * (0.05 + 0.9 * s / 40.0), eps = 1e-6 * R;
    double fd = (W(k, r + eps, h) - W(k, r - eps, h)) / (2 * eps);
    double scale = fabs(dW(k, 0.5 * R, h)) + fabs(fd);
    ck_assert_msg(fabs(dW(k, r, h) - fd) <= 1e-6 * scale, "%s: dW/dr at r/R = %g: %g vs %g",
                  current, r / R, dW(k, r, h), fd);
    if (k->caps & CSPH_KCAP_D2W) {
      double fd2 = (dW(k, r + eps, h) - dW(k, r - eps, h)) / (2 * eps);
      double s2 = fabs(d2W(k, 0.5 * R, h)) + fabs(fd2);
      ck_assert_msg(fabs(d2W(k, r, h) - fd2) <= 1e-5 * s2, "%s: d2W/dr2 at r/R = %g: %g vs %g",
                    current, r / R, d2W(k, r, h), fd2);
    }
  }
}
END_TEST

START_TEST(compact_support_and_sign) {
  const csph_kernel_fn *k = kernel();
  double h = 1e-3, R = k->support * h;
  ck_assert_double_eq(W(k, R * 1.0001, h), 0);
  ck_assert_double_eq(dW(k, R * 1.0001, h), 0);
  ck_assert_double_eq(W(k, 5 * R, h), 0);
  for (int s = 1; s < 50; s++) {
    double r = R * s / 50.0;
    ck_assert(W(k, r, h) >= 0);
    ck_assert(dW(k, r, h) <= 0); /* decreasing: gradients point towards neighbours */
  }
  if (k->caps & CSPH_KCAP_W_ZERO) ck_assert(isfinite(W(k, 0, h)) && W(k, 0, h) > 0);
  /* Batch and single evaluations agree, including the h scaling W(r, h) = W(r/h, 1)/h^3. */
  double r[3] = {0.1 * R, 0.4 * R, 0.8 * R}, hh[3] = {h, h, h}, w[3];
  k->eval(3, r, hh, w, NULL, NULL);
  for (int q = 0; q < 3; q++) {
    ck_assert_double_eq(w[q], W(k, r[q], h));
    ck_assert_double_eq_tol(W(k, r[q] / h, 1.0) / (h * h * h), w[q], 1e-9 * w[q]);
  }
}
END_TEST

START_TEST(lattice_gradient_moments) {
  /* Interior of a lattice: sum_j V grad_i W_ij = 0 by symmetry, and
     sum_j V (X_j - X_i) (x) grad_i W_ij is the identity (the continuum limit). */
  const csph_kernel_fn *k = kernel();
  double h = 1e-3, d = h / (4 * k->support), R = k->support * h;
  int n = (int)ceil(R / d) + 1;
  double M[9] = {0}, g[3] = {0};
  for (int x = -n; x <= n; x++)
    for (int y = -n; y <= n; y++)
      for (int z = -n; z <= n; z++) {
        double X[3] = {x * d, y * d, z * d}, r = sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2]);
        if (r == 0 || r >= R) continue;
        double s = dW(k, r, h) / r; /* grad_i W_ij = dW/dr (X_i - X_j)/r, X_i = 0 */
        for (int a = 0; a < 3; a++) {
          g[a] += d * d * d * s * -X[a];
          for (int b = 0; b < 3; b++) M[3 * a + b] += d * d * d * X[a] * s * -X[b];
        }
      }
  for (int a = 0; a < 3; a++)
    ck_assert_msg(fabs(g[a]) < 1e-9 / h, "%s: sum grad W = %g", current, g[a]);
  for (int a = 0; a < 9; a++)
    ck_assert_msg(fabs(M[a] - (a % 4 == 0)) < 1e-2, "%s: moment %d = %g", current, a, M[a]);
}
END_TEST

START_TEST(mueller_laplacian) {
  const csph_kernel_fn *k = kernel();
  ck_assert(!(k->caps & CSPH_KCAP_W_ZERO));
  double h = 1e-3;
  for (int s = 1; s < 20; s++) {
    double r = h * s / 20.0;
    double lap = d2W(k, r, h) + 2 * dW(k, r, h) / r;
    double want = 45 / (TU_PI * pow(h, 6)) * (h - r);
    ck_assert_msg(fabs(lap - want) <= 1e-9 * want, "Laplacian at r/h = %g: %g vs %g", r / h, lap,
                  want);
  }
}
END_TEST

static void use_wendland(void) { current = "kernels/wendland_c2"; }
static void use_cubic(void) { current = "kernels/cubic_spline"; }
static void use_gaussian(void) { current = "kernels/gaussian"; }
static void use_mueller(void) { current = "kernels/mueller_viscosity"; }

static Suite *kernel_suite(const char *name, void (*setup)(void), int mueller) {
  Suite *s = suite_create(name);
  TCase *tc = tcase_create("kernel");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_add_test(tc, integral_is_one);
  tcase_add_test(tc, lattice_sum_is_one);
  tcase_add_test(tc, derivatives_match_finite_differences);
  tcase_add_test(tc, compact_support_and_sign);
  if (!mueller) tcase_add_test(tc, lattice_gradient_moments);
  if (mueller) tcase_add_test(tc, mueller_laplacian);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) {
  return tu_main(kernel_suite("kernels/wendland_c2", use_wendland, 0),
                 kernel_suite("kernels/cubic_spline", use_cubic, 0),
                 kernel_suite("kernels/gaussian", use_gaussian, 0),
                 kernel_suite("kernels/mueller_viscosity", use_mueller, 1), NULL);
}
