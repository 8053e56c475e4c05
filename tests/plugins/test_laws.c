/* Constitutive-law plug-ins, one suite each: the stress against a finite-difference
   derivative of the strain energy (relative error below 1e-6), objectivity
   P(QF) = Q P(F), the wave moduli against the acoustic tensor, zero stress at zero strain,
   inversion reported, a closed form; and law_util.h's closed-form eigenvalues. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../plugins/mech/common/law_util.h"
#include "loader/loader.h"
#include "scene/params.h"
#include "testutil.h"

static const char *current;
static csk_arena arena;
static csk_loader loader;

typedef struct law {
  const csph_law_fn *fn;
  void *cfg;
} law;

/* The law under test with its defaults, then the settings in `yaml` (a mapping, or NULL). */
static law load(const char *yaml) {
  csk_err e;
  csk_err_clear(&e);
  if (loader.arena == NULL) {
    const char *dirs[] = {CSPH_BUILD_PLUGIN_DIR};
    ck_assert_int_eq(csk_loader_init(&loader, &arena, dirs, 1, &e), CSPH_OK);
  }
  csk_lib *lib;
  ck_assert_msg(csk_loader_open(&loader, current, NULL, &lib, &e) == CSPH_OK, "%s", e.msg);
  ck_assert_str_eq(lib->desc->iface_name, CSPH_LAW_IFACE);
  law l = {lib->desc->iface, csk_arena_alloc(&arena, lib->desc->config_size)};
  csk_ynode *map = NULL;
  if (yaml) ck_assert_int_eq(csk_yaml_parse(&arena, "t", yaml, strlen(yaml), &map, &e), CSPH_OK);
  csk_params_env env = {&arena, &e, NULL, NULL, NULL, NULL};
  ck_assert_msg(csk_params_fill(&env, "law", current, lib->desc->params, map, NULL, l.cfg) ==
                    CSPH_OK,
                "%s", e.msg);
  return l;
}

static void rotation(double ax, double ay, double az, double angle, double *Q) {
  double n = sqrt(ax * ax + ay * ay + az * az), x = ax / n, y = ay / n, z = az / n;
  double c = cos(angle), s = sin(angle), t = 1 - c;
  double R[9] = {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
                 t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
                 t * x * z - s * y, t * y * z + s * x, t * z * z + c};
  memcpy(Q, R, sizeof R);
}

static void mul(const double *a, const double *b, double *c) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* A fibre frame: rows f0, s0, n0 of a rotation. */
static void frame(double *M) { rotation(0.3, -1.1, 0.7, 0.9, M); }

static double energy(law *l, const double *F, const double *M) {
  double P[9], psi;
  size_t bad;
  ck_assert_int_eq(l->fn->stress(l->cfg, 1, F, M, P, &psi, &bad), CSPH_OK);
  return psi;
}

static void check_fd(law *l, const double *F) {
  double M[9], P[9], psi;
  size_t bad;
  frame(M);
  ck_assert_int_eq(l->fn->stress(l->cfg, 1, F, M, P, &psi, &bad), CSPH_OK);
  double scale = 0;
  for (int k = 0; k < 9; k++) scale = fmax(scale, fabs(P[k]));
  for (int k = 0; k < 9; k++) {
    double Fp[9], Fm[9], h = 1e-6;
    memcpy(Fp, F, sizeof Fp);
    memcpy(Fm, F, sizeof Fm);
    Fp[k] += h;
    Fm[k] -= h;
    double fd = (energy(l, Fp, M) - energy(l, Fm, M)) / (2 * h);
    ck_assert_msg(fabs(P[k] - fd) <= 1e-6 * scale, "%s: P[%d] = %.12g, d psi/dF = %.12g", current,
                  k, P[k], fd);
  }
}

/* The largest eigenvalue of the symmetric part of a 3x3 matrix, by Jacobi rotations. */
static double sym3_max_eig(const double *Q) {
  double a[3][3];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) a[i][j] = 0.5 * (Q[3 * i + j] + Q[3 * j + i]);
  for (int sweep = 0; sweep < 50; sweep++) {
    double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
    if (off <= 1e-15 * (fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]))) break;
    for (int p = 0; p < 2; p++)
      for (int q = p + 1; q < 3; q++) {
        if (a[p][q] == 0) continue;
        double th = 0.5 * atan2(2 * a[p][q], a[q][q] - a[p][p]), c = cos(th), s = sin(th);
        for (int k = 0; k < 3; k++) { /* columns p, q */
          double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq, a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; k++) { /* rows p, q */
          double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk, a[q][k] = s * apk + c * aqk;
        }
      }
  }
  return fmax(a[0][0], fmax(a[1][1], a[2][2]));
}

/* The largest eigenvalue of the reference acoustic tensor Q_ik(N) = dP_iJ/dF_kL N_J N_L over
   unit directions N: rho0 c^2 of the fastest plane wave in the reference configuration, which
   sets TL-SPH's explicit step (reference spacing / c). The tangent by central differences of
   the stress; the directions a Fibonacci sphere of 2,000 points, then a local refinement. */
static double acoustic_max(law *l, const double *F, const double *M) {
  double A[81];
  size_t bad;
  for (int k = 0; k < 9; k++) {
    double Fp[9], Fm[9], Pp[9], Pm[9], h = 1e-6 * (1 + fabs(F[k]));
    memcpy(Fp, F, sizeof Fp);
    memcpy(Fm, F, sizeof Fm);
    Fp[k] += h;
    Fm[k] -= h;
    ck_assert_int_eq(l->fn->stress(l->cfg, 1, Fp, M, Pp, NULL, &bad), CSPH_OK);
    ck_assert_int_eq(l->fn->stress(l->cfg, 1, Fm, M, Pm, NULL, &bad), CSPH_OK);
    for (int q = 0; q < 9; q++) A[9 * q + k] = (Pp[q] - Pm[q]) / (2 * h); /* dP_q / dF_k */
  }
  double best = -INFINITY, bestN[3] = {0, 0, 1};
  for (int pass = 0; pass < 2; pass++) { /* the sphere, then within 0.05 of the best */
    int n = 2000;
    double c[3] = {bestN[0], bestN[1], bestN[2]}, w = pass == 0 ? 1 : 0.05;
    for (int p = 0; p < n; p++) {
      double z = 1 - (2 * p + 1.0) / n, r = sqrt(1 - z * z), phi = p * 2.399963229728653;
      double N[3] = {r * cos(phi), r * sin(phi), z};
      if (pass == 1) {
        for (int q = 0; q < 3; q++) N[q] = c[q] + w * N[q];
        double m = sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
        for (int q = 0; q < 3; q++) N[q] /= m;
      }
      double Q[9] = {0};
      for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
          for (int J = 0; J < 3; J++)
            for (int L = 0; L < 3; L++)
              Q[3 * i + k] += A[9 * (3 * i + J) + 3 * k + L] * N[J] * N[L];
      double lam = sym3_max_eig(Q);
      if (lam > best) best = lam, memcpy(bestN, N, sizeof bestN);
    }
  }
  return best;
}

static const char *variants[] = {NULL, "{isochoric: true}", "{volumetric: quadratic}",
                                 "{kappa: 1 MPa, isochoric: true, volumetric: quadratic}"};

START_TEST(stress_is_energy_derivative) {
  const double Fs[3][9] = {{1.05, 0.02, -0.01, 0.03, 0.97, 0.04, -0.02, 0.01, 1.02},
                           {1.3, 0.2, -0.1, 0.05, 0.85, 0.15, 0.1, -0.2, 1.1},
                           {0.8, -0.3, 0.2, 0.25, 1.4, -0.1, 0.0, 0.3, 0.9}};
  int nv = strstr(current, "svk") || strstr(current, "linear") ? 1 : 4;
  for (int v = 0; v < nv; v++) {
    law l = load(variants[v]);
    for (int k = 0; k < 3; k++) check_fd(&l, Fs[k]);
  }
}
END_TEST

/* The moduli against the fastest wave: kappa + 4 mu / 3 against the largest eigenvalue of the
   reference acoustic tensor. At rest, every law within [0.97, 1.5] of it. Strained (a beat's
   strains, and the elastodynamics benchmark's apex: fibre compressed or stretched, the sheet
   stretched by 24%, fibre-sheet shear), Holzapfel-Ogden bounds it from above and within 1.5
   times. The other laws' estimates still fall below it at large strain (to 0.45 of it for F2
   and F3): their step relies on cfl's margin there. */
START_TEST(moduli_bound_the_waves) {
  const double Fs[6][9] = {{1, 0, 0, 0, 1, 0, 0, 0, 1},
                           {1.05, 0.02, -0.01, 0.03, 0.97, 0.04, -0.02, 0.01, 1.02},
                           {1.3, 0.2, -0.1, 0.05, 0.85, 0.15, 0.1, -0.2, 1.1},
                           {0.8, -0.3, 0.2, 0.25, 1.4, -0.1, 0.0, 0.3, 0.9},
                           {0.99, 0.02, 0.01, 0.21, 1.0, 0.01, -0.07, 0, 1.01},
                           {0.75, 0.35, 0, 0, 1.24, 0, 0, 0, 1.08}};
  int nv = strstr(current, "svk") || strstr(current, "linear") ? 1 : 4;
  int bounded = strstr(current, "holzapfel") != NULL;
  for (int v = 0; v < nv; v++) {
    law l = load(variants[v]);
    for (int k = 0; k < (bounded ? 6 : 1); k++) {
      double M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, kappa, mu;
      if (k < 4) frame(M);
      double truth = acoustic_max(&l, Fs[k], M);
      l.fn->moduli(l.cfg, k == 0 ? NULL : Fs[k], M, &kappa, &mu);
      double ratio = (kappa + 4 * mu / 3) / truth;
      ck_assert_msg(ratio >= (k == 0 ? 0.97 : 1 - 1e-6) && ratio <= 1.5,
                    "%s %s F%d: kappa + 4 mu / 3 = %.6g, the acoustic tensor's largest eigenvalue "
                    "%.6g (ratio %.4f)",
                    current, variants[v] ? variants[v] : "{}", k, kappa + 4 * mu / 3, truth, ratio);
    }
  }
}
END_TEST

START_TEST(objective) {
  law l = load(NULL);
  const double F[9] = {1.2, 0.1, -0.05, 0.07, 0.9, 0.12, -0.03, 0.08, 1.1};
  double M[9], Q[9], QF[9], P[9], PQ[9], QP[9];
  size_t bad;
  frame(M);
  rotation(1, 2, -0.5, 2.3, Q); /* a large rotation */
  mul(Q, F, QF);
  ck_assert_int_eq(l.fn->stress(l.cfg, 1, F, M, P, NULL, &bad), CSPH_OK);
  ck_assert_int_eq(l.fn->stress(l.cfg, 1, QF, M, PQ, NULL, &bad), CSPH_OK);
  mul(Q, P, QP);
  double scale = 0, worst = 0;
  for (int k = 0; k < 9; k++) {
    scale = fmax(scale, fabs(QP[k]));
    worst = fmax(worst, fabs(PQ[k] - QP[k]));
  }
  if (l.fn->flags & CSPH_LAW_NOT_OBJECTIVE) {
    /* Documented: small-strain elasticity is frame-dependent under finite rotations. */
    ck_assert_msg(worst > 0.1 * scale, "%s claims not to be objective, but is", current);
    return;
  }
  ck_assert_msg(worst <= 1e-12 * scale, "%s: |P(QF) - Q P(F)| = %g of %g", current, worst, scale);
}
END_TEST

/* The closed-form eigenvalues of law_util.h (the laws' wave bound takes C's smallest): known
   spectra, a repeated and a nearly repeated one, and random symmetric matrices against their
   trace, determinant and Jacobi's largest eigenvalue. */
START_TEST(sym3_eigenvalues) {
  const double cases[4][9] = {{3, 0, 0, 0, 1, 0, 0, 0, 2},
                              {2, 1, 0, 1, 2, 0, 0, 0, 5},
                              {1, 0, 0, 0, 1, 0, 0, 0, 1},
                              {1, 1e-9, 0, 1e-9, 1, 0, 0, 0, 1}};
  const double want[4][3] = {{1, 2, 3}, {1, 3, 5}, {1, 1, 1}, {1 - 1e-9, 1, 1 + 1e-9}};
  for (int k = 0; k < 4; k++) {
    double ev[3];
    law_sym3_eigenvalues(cases[k], ev);
    for (int q = 0; q < 3; q++)
      ck_assert_msg(fabs(ev[q] - want[k][q]) <= 1e-12, "case %d: eigenvalue %d = %.15g, not %.15g",
                    k, q, ev[q], want[k][q]);
  }
  uint64_t r = 12345;
  for (int t = 0; t < 1000; t++) {
    double A[9];
    for (int i = 0; i < 3; i++)
      for (int j = i; j < 3; j++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        A[3 * i + j] = A[3 * j + i] = (double)(r >> 11) / 9007199254740992.0 * 4 - 2;
      }
    double ev[3];
    law_sym3_eigenvalues(A, ev);
    double tr = A[0] + A[4] + A[8], scale = fabs(ev[0]) + fabs(ev[2]) + 1e-300;
    ck_assert(ev[0] <= ev[1] && ev[1] <= ev[2]);
    ck_assert_msg(fabs(ev[0] + ev[1] + ev[2] - tr) <= 1e-12 * scale, "trace, matrix %d", t);
    ck_assert_msg(fabs(ev[0] * ev[1] * ev[2] - csph_m3_det(A)) <= 1e-11 * scale * scale * scale,
                  "determinant, matrix %d", t);
    ck_assert_msg(fabs(ev[2] - sym3_max_eig(A)) <= 1e-10 * scale, "largest, matrix %d", t);
  }
}
END_TEST

START_TEST(zero_strain_zero_stress) {
  for (int v = 0; v < 2; v++) {
    law l = load(strstr(current, "svk") || strstr(current, "linear") ? NULL : variants[v]);
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double M[9], P[9], psi;
    size_t bad;
    frame(M);
    ck_assert_int_eq(l.fn->stress(l.cfg, 1, I, M, P, &psi, &bad), CSPH_OK);
    double kappa, mu;
    l.fn->moduli(l.cfg, NULL, NULL, &kappa, &mu);
    ck_assert(kappa > 0 && mu > 0);
    for (int k = 0; k < 9; k++)
      ck_assert_msg(fabs(P[k]) <= 1e-12 * mu, "%s: P(I)[%d] = %g", current, k, P[k]);
    ck_assert_double_eq_tol(psi, 0, 1e-15 * mu);
  }
}
END_TEST

START_TEST(inversion_reported) {
  law l = load(NULL);
  const double F[18] = {1, 0, 0, 0, 1, 0, 0, 0, 1,     /* fine */
                        1, 0, 0, 0, 1, 0, 0, 0, -0.5}; /* inverted */
  double M[18], P[18];
  frame(M);
  frame(M + 9);
  size_t bad = 99;
  int rc = l.fn->stress(l.cfg, 2, F, M, P, NULL, &bad);
  if (strstr(current, "svk") || strstr(current, "linear")) {
    ck_assert_int_eq(rc, CSPH_OK); /* no volumetric barrier: defined for J <= 0 */
  } else {
    ck_assert_int_eq(rc, CSPH_ERR_NUMERIC);
    ck_assert_uint_eq(bad, 1);
  }
}
END_TEST

START_TEST(guccione_fibre_stretch) {
  /* Stretch lambda along the fibre (x): E_ff = (lambda^2 - 1)/2, Q = bf E_ff^2, and
     P_xx = lambda C exp(Q) bf E_ff + dU/dJ * cof(F)_xx, cof_xx = 1, J = lambda. */
  law l = load("{C: 2 kPa, bf: 8, bt: 2, bfs: 4, kappa: 50 kPa, volumetric: quadratic}");
  double lam = 1.15, F[9] = {lam, 0, 0, 0, 1, 0, 0, 0, 1};
  double M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, P[9];
  size_t bad;
  ck_assert_int_eq(l.fn->stress(l.cfg, 1, F, M, P, NULL, &bad), CSPH_OK);
  double E = 0.5 * (lam * lam - 1), Q = 8 * E * E;
  double want = lam * 2e3 * exp(Q) * 8 * E + 50e3 * (lam - 1);
  ck_assert_msg(fabs(P[0] / want - 1) < 1e-12, "P_xx = %.12g, closed form %.12g", P[0], want);
  /* A stretch along the fibre stiffens: the tangent shear modulus grows. */
  double k0, m0, k1, m1;
  l.fn->moduli(l.cfg, NULL, M, &k0, &m0);
  l.fn->moduli(l.cfg, F, M, &k1, &m1);
  ck_assert(m1 > m0);
}
END_TEST

START_TEST(neo_hookean_uniaxial) {
  /* Without the penalty's isochoric split: P = mu (F - F^-T) + dU/dJ cof F. */
  law l = load("{mu: 3 kPa, kappa: 40 kPa, volumetric: quadratic}");
  double lam = 1.3, F[9] = {lam, 0, 0, 0, 1, 0, 0, 0, 1}, P[9];
  size_t bad;
  ck_assert_int_eq(l.fn->stress(l.cfg, 1, F, NULL, P, NULL, &bad), CSPH_OK);
  double want = 3e3 * (lam - 1 / lam) + 40e3 * (lam - 1);
  ck_assert_double_eq_tol(P[0], want, 1e-9 * want);
  ck_assert_double_eq_tol(P[4], 40e3 * (lam - 1) * lam, 1e-9 * want); /* cof_yy = lambda */
}
END_TEST

START_TEST(ho_tension_switches) {
  /* The smooth Heaviside switch (steep and gentle) and no switch keep P = d psi/dF, in
     tension and in compression of the fibre; a very steep smooth switch is the sharp one,
     and a gentle one is not. */
  const char *sw[3] = {"{tension_only: smooth}", "{tension_only: smooth, switch_k: 5}",
                       "{tension_only: none}"};
  const double Fs[3][9] = {{1.05, 0.02, -0.01, 0.03, 0.97, 0.04, -0.02, 0.01, 1.02},
                           {1.3, 0.2, -0.1, 0.05, 0.85, 0.15, 0.1, -0.2, 1.1},
                           {0.8, -0.3, 0.2, 0.25, 1.4, -0.1, 0.0, 0.3, 0.9}};
  for (int v = 0; v < 3; v++) {
    law l = load(sw[v]);
    for (int k = 0; k < 3; k++) check_fd(&l, Fs[k]);
  }
  double M[9];
  frame(M);
  const char *cmp[3] = {"{tension_only: sharp}", "{tension_only: smooth, switch_k: 1e5}",
                        "{tension_only: smooth, switch_k: 5}"};
  double psi[3];
  for (int v = 0; v < 3; v++) {
    law l = load(cmp[v]);
    psi[v] = energy(&l, Fs[2], M);
  }
  ck_assert_msg(fabs(psi[1] / psi[0] - 1) < 1e-9, "psi sharp %g, steep smooth %g", psi[0], psi[1]);
  ck_assert_msg(fabs(psi[2] / psi[0] - 1) > 1e-3, "psi sharp %g, gentle smooth %g", psi[0], psi[2]);
}
END_TEST

static void use(const char *name) { current = name; }
static void use_guccione(void) { use("mech/law_guccione"); }
static void use_neo(void) { use("mech/law_neo_hookean"); }
static void use_ho(void) { use("mech/law_holzapfel_ogden"); }
static void use_svk(void) { use("mech/law_svk"); }
static void use_linear(void) { use("mech/law_linear"); }

static Suite *law_suite(const char *name, void (*setup)(void), const TTest *extra) {
  Suite *s = suite_create(name);
  TCase *tc = tcase_create("law");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_add_test(tc, stress_is_energy_derivative);
  tcase_add_test(tc, objective);
  tcase_add_test(tc, moduli_bound_the_waves);
  tcase_add_test(tc, zero_strain_zero_stress);
  tcase_add_test(tc, inversion_reported);
  if (extra) tcase_add_test(tc, extra);
  suite_add_tcase(s, tc);
  return s;
}

static Suite *util_suite(void) {
  Suite *s = suite_create("law_util");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, sym3_eigenvalues);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) {
  return tu_main(util_suite(), law_suite("mech/law_guccione", use_guccione, guccione_fibre_stretch),
                 law_suite("mech/law_neo_hookean", use_neo, neo_hookean_uniaxial),
                 law_suite("mech/law_holzapfel_ogden", use_ho, ho_tension_switches),
                 law_suite("mech/law_svk", use_svk, NULL),
                 law_suite("mech/law_linear", use_linear, NULL), NULL);
}
