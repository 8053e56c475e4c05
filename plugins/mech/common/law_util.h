/*
 * Inline helpers shared by the constitutive-law plug-ins (header only, no state), on top of
 * <cardiosph/plugin_util.h> (3x3 algebra): the volumetric penalty, the isochoric split, and the bulk modulus from
 * an equivalent Poisson ratio. SI units.
 */
#ifndef CSPH_LAW_UTIL_H
#define CSPH_LAW_UTIL_H

#include <math.h>
#include <string.h>

#include <cardiosph/plugin_util.h>

typedef struct law_vol {
  double kappa;  /* bulk modulus (Pa) */
  int log_form;  /* U = kappa/4 (J^2 - 1 - 2 ln J); else U = kappa/2 (J - 1)^2 */
  int isochoric; /* the deviatoric energy takes C_bar = J^(-2/3) C */
} law_vol;

/* Volumetric energy U(J) and dU/dJ; J > 0 for the log form. */
static inline double law_vol_energy(const law_vol *v, double J, double *dU) {
  if (v->log_form) {
    *dU = 0.5 * v->kappa * (J - 1 / J);
    return 0.25 * v->kappa * (J * J - 1 - 2 * log(J));
  }
  *dU = v->kappa * (J - 1);
  return 0.5 * v->kappa * (J - 1) * (J - 1);
}

/* The strain measure a law works with: C = F^T F, or C_bar = J^(-2/3) C when isochoric. */
static inline void law_right_cauchy_green(const law_vol *v, const double *F, double J, double *C) {
  csph_m3_tmul(F, F, C);
  if (v->isochoric) {
    double s = pow(J, -2.0 / 3.0);
    for (int k = 0; k < 9; k++) C[k] *= s;
  }
}

/* Second Piola-Kirchhoff stress from dpsi/dC (Sbar = 2 dpsi/dC of the measure above):
   S = Sbar, or S = J^(-2/3) (Sbar - (Sbar : C) C^-1 / 3) for the isochoric measure. Then P =
   F S + dU/dJ cof(F). */
static inline void law_first_piola(const law_vol *v, const double *F, double J, const double *Sbar,
                                   double *P) {
  double S[9];
  memcpy(S, Sbar, sizeof S);
  if (v->isochoric) {
    double C[9], cof[9], Ci[9];
    csph_m3_tmul(F, F, C);
    csph_m3_cof(F, cof); /* C^-1 = F^-1 F^-T = cof^T cof / J^2 */
    csph_m3_tmul(cof, cof, Ci);
    for (int k = 0; k < 9; k++) Ci[k] /= J * J;
    double sc = 0;
    for (int k = 0; k < 9; k++) sc += Sbar[k] * C[k];
    double s = pow(J, -2.0 / 3.0);
    for (int k = 0; k < 9; k++) S[k] = s * (Sbar[k] - sc * Ci[k] / 3);
  }
  double dU, cof[9];
  law_vol_energy(v, J, &dU);
  csph_m3_cof(F, cof);
  csph_m3_mul(F, S, P);
  for (int k = 0; k < 9; k++) P[k] += dU * cof[k];
}

/* Bulk modulus: `kappa` when given (> 0), else from an equivalent Poisson ratio and the law's
   reference shear modulus mu0: kappa = 2 mu0 (1 + nu) / (3 (1 - 2 nu)). */
static inline double law_bulk_modulus(double kappa, double nu, double mu0) {
  return kappa > 0 ? kappa : 2 * mu0 * (1 + nu) / (3 * (1 - 2 * nu));
}

/* Transforms a symmetric tensor to the fibre basis (M has rows f0, s0, n0): A_f = M A M^T,
   and back: A = M^T A_f M. */
static inline void law_to_fibres(const double *M, const double *A, double *Af) {
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      T[3 * i + j] =
          A[3 * i] * M[3 * j] + A[3 * i + 1] * M[3 * j + 1] + A[3 * i + 2] * M[3 * j + 2];
  csph_m3_mul(M, T, Af);
}

static inline void law_from_fibres(const double *M, const double *Af, double *A) {
  double T[9];
  csph_m3_mul(Af, M, T);
  csph_m3_tmul(M, T, A);
}

/* The volumetric parameters every law has, as scene values (see LAW_VOL_PARAMS). */
typedef struct law_vol_cfg {
  double kappa, nu;
  int form, isochoric;
} law_vol_cfg;

/* Table rows for a config struct `type` with a law_vol_cfg member `m`. */
#define LAW_VOL_PARAMS(type, m)                                                                    \
  CSPH_PARAM_REAL("kappa", type, m.kappa, "0 Pa", "Pa", 0, INFINITY,                               \
                  "Bulk modulus of the volumetric penalty; 0 takes it from poisson_ratio."),       \
      CSPH_PARAM_REAL_F("poisson_ratio", type, m.nu, "0.495", NULL, 0, 0.5,                        \
                        "Equivalent Poisson ratio giving kappa from the law's reference shear "    \
                        "modulus (the thesis used 0.495).",                                        \
                        CSPH_PF_MAX_OPEN),                                                         \
      CSPH_PARAM_CHOICE("volumetric", type, m.form, "log", "log|quadratic",                        \
                        "Penalty U(J): log = kappa/4 (J^2 - 1 - 2 ln J), quadratic = kappa/2 "     \
                        "(J - 1)^2."),                                                             \
      CSPH_PARAM_BOOL("isochoric", type, m.isochoric, "false",                                     \
                      "Apply the deviatoric energy to the isochoric C_bar = J^(-2/3) C.")

static inline law_vol law_vol_from(const law_vol_cfg *c, double mu0) {
  law_vol v = {law_bulk_modulus(c->kappa, c->nu, mu0), c->form == 0, c->isochoric};
  return v;
}

/* Tangent bulk modulus of the penalty at J. */
static inline double law_vol_tangent(const law_vol *v, double J) {
  return v->log_form ? 0.5 * v->kappa * (1 + 1 / (J * J)) : v->kappa;
}

/* The eigenvalues of a symmetric 3x3 matrix, ascending (the trigonometric closed form). */
static inline void law_sym3_eigenvalues(const double *A, double ev[3]) {
  double p1 = A[1] * A[1] + A[2] * A[2] + A[5] * A[5], q = (A[0] + A[4] + A[8]) / 3;
  if (p1 <= 1e-30 * (q * q + 1e-300)) { /* diagonal */
    double a = A[0], b = A[4], c = A[8], t;
    if (a > b) t = a, a = b, b = t;
    if (b > c) t = b, b = c, c = t;
    if (a > b) t = a, a = b, b = t;
    ev[0] = a, ev[1] = b, ev[2] = c;
    return;
  }
  double d0 = A[0] - q, d1 = A[4] - q, d2 = A[8] - q;
  double p = sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2 * p1) / 6);
  double B[9];
  for (int k = 0; k < 9; k++) B[k] = (A[k] - (k % 4 == 0 ? q : 0)) / p;
  double r = 0.5 * csph_m3_det(B), phi = r <= -1 ? CSPH_PI / 3 : r >= 1 ? 0 : acos(r) / 3;
  ev[2] = q + 2 * p * cos(phi);
  ev[0] = q + 2 * p * cos(phi + 2 * CSPH_PI / 3);
  ev[1] = 3 * q - ev[0] - ev[2];
}

/* The penalty's part of the largest eigenvalue of the reference acoustic tensor at F: for a
   rank-one change g (x) N, d^2 J = 0, so it is U''(J) (g . cof(F) N)^2, at most
   U''(J) J^2 / lambda_min(C). c_min is lambda_min(C). */
static inline double law_vol_wave(const law_vol *v, double J, double c_min) {
  return law_vol_tangent(v, J) * J * J / c_min;
}

#endif
