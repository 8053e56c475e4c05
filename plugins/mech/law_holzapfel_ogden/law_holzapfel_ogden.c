/*
 * Holzapfel & Ogden 2009, orthotropic myocardium:
 *   psi = a/(2b) (exp(b (I1_bar - 3)) - 1)
 *       + sum_{i=f,s} H(I4i) a_i/(2 b_i) (exp(b_i (I4i - 1)^2) - 1)
 *       + a_fs/(2 b_fs) (exp(b_fs I8fs^2) - 1) + U(J),
 * with I1_bar = J^(-2/3) tr C, I4f = f0.C f0, I4s = s0.C s0, I8fs = f0.C s0, and the switch H
 * that keeps the fibre and sheet terms to tension: sharp (H = 1 for I4 > 1, else 0), smooth
 * (H = 1 / (1 + exp(-k (I4 - 1))), Arostica et al. 2025: k = 100) or none (H = 1). The isotropic
 * term is always isochoric (so the `isochoric` switch has no effect here). Defaults: the
 * values of Holzapfel & Ogden 2009, Table 1. Reference shear modulus mu0 = a.
 */
#include <math.h>
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "../common/law_util.h"

typedef struct cfg {
  double a, b, af, bf, as, bs, afs, bfs;
  int tension;
  double k;
  law_vol_cfg vol;
} cfg;

enum { SWITCH_SHARP = 0, SWITCH_SMOOTH = 1, SWITCH_NONE = 2 };

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("a", cfg, a, "0.059 kPa", "Pa", 0, INFINITY, "Isotropic stiffness.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("b", cfg, b, "8.023", NULL, 0, 1e3, "Isotropic exponent.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("af", cfg, af, "18.472 kPa", "Pa", 0, INFINITY, "Fibre stiffness."),
    CSPH_PARAM_REAL_F("bf", cfg, bf, "16.026", NULL, 0, 1e3, "Fibre exponent.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("as", cfg, as, "2.481 kPa", "Pa", 0, INFINITY, "Sheet stiffness."),
    CSPH_PARAM_REAL_F("bs", cfg, bs, "11.120", NULL, 0, 1e3, "Sheet exponent.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("afs", cfg, afs, "0.216 kPa", "Pa", 0, INFINITY,
                    "Fibre-sheet shear stiffness."),
    CSPH_PARAM_REAL_F("bfs", cfg, bfs, "11.436", NULL, 0, 1e3, "Fibre-sheet shear exponent.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE("tension_only", cfg, tension, "sharp", "sharp|smooth|none",
                      "The fibre and sheet terms act in tension only: sharp (I4 > 1), smooth "
                      "(the Heaviside 1 / (1 + exp(-k (I4 - 1)))), or none (always)."),
    CSPH_PARAM_REAL_F("switch_k", cfg, k, "100", NULL, 0, 1e6, "Steepness k of the smooth switch.",
                      CSPH_PF_MIN_OPEN),
    LAW_VOL_PARAMS(cfg, vol),
    {NULL},
};

static const csph_field_spec requires[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction f0."},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet direction s0."},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal n0."},
    {NULL},
};

static double dot_c(const double *C, const double *a, const double *b) {
  double s = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) s += a[i] * C[3 * i + j] * b[j];
  return s;
}

/* A fibre or sheet term H(I4) a/(2b) (exp(b (I4 - 1)^2) - 1): its energy, and 2 dpsi/dI4. */
static double fibre_term(const cfg *c, double a, double b, double I4, double *psi) {
  double d = I4 - 1, e = exp(b * d * d), base = a / (2 * b) * (e - 1), dbase = a * d * e;
  if (c->tension == SWITCH_NONE) {
    *psi = base;
    return 2 * dbase;
  }
  if (c->tension == SWITCH_SHARP) {
    *psi = d > 0 ? base : 0;
    return d > 0 ? 2 * dbase : 0;
  }
  double H = 1 / (1 + exp(-c->k * d)), dH = c->k * H * (1 - H);
  *psi = H * base;
  return 2 * (H * dbase + dH * base);
}

static int stress(const void *config, size_t n, const double *F, const double *frame, double *P,
                  double *psi, size_t *bad) {
  const cfg *c = config;
  law_vol iso = law_vol_from(&c->vol, c->a), full = iso;
  iso.isochoric = 1;
  full.isochoric = 0;
  for (size_t i = 0; i < n; i++) {
    const double *Fi = F + 9 * i, *f = frame + 9 * i, *s = f + 3;
    double J = csph_m3_det(Fi);
    if (!(J > 0)) {
      *bad = i;
      return CSPH_ERR_NUMERIC;
    }
    double Cb[9], C[9], Sbar[9], Sani[9], Pi[9], Pa[9];
    law_right_cauchy_green(&iso, Fi, J, Cb);
    csph_m3_tmul(Fi, Fi, C);
    double I1b = Cb[0] + Cb[4] + Cb[8];
    double ei = exp(c->b * (I1b - 3));
    for (int k = 0; k < 9; k++) Sbar[k] = c->a * ei * (k % 4 == 0);
    law_first_piola(&iso, Fi, J, Sbar, Pi); /* isotropic part and the penalty */
    double I4f = dot_c(C, f, f), I4s = dot_c(C, s, s), I8 = dot_c(C, f, s);
    double psi_f, psi_s;
    double wf = fibre_term(c, c->af, c->bf, I4f, &psi_f); /* 2 dpsi/dI4f */
    double ws = fibre_term(c, c->as, c->bs, I4s, &psi_s);
    double efs = exp(c->bfs * I8 * I8);
    double wfs = c->afs * I8 * efs; /* dpsi/dI8 */
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        Sani[3 * a + b] = wf * f[a] * f[b] + ws * s[a] * s[b] + wfs * (f[a] * s[b] + s[a] * f[b]);
    csph_m3_mul(Fi, Sani, Pa);
    for (int k = 0; k < 9; k++) P[9 * i + k] = Pi[k] + Pa[k];
    if (psi) {
      double dU;
      psi[i] = c->a / (2 * c->b) * (ei - 1) + psi_f + psi_s + c->afs / (2 * c->bfs) * (efs - 1) +
               law_vol_energy(&full, J, &dU);
    }
  }
  return CSPH_OK;
}

/* A fibre or sheet term's psi(I4) = H(I4) a/(2b) (exp(b (I4 - 1)^2) - 1): its first and
   second derivatives in I4. */
static void fibre_derivs(const cfg *c, double a, double b, double I4, double *d1, double *d2) {
  double d = I4 - 1, e = exp(b * d * d);
  double f0 = a / (2 * b) * (e - 1), f1 = a * d * e, f2 = a * e * (1 + 2 * b * d * d);
  if (c->tension == SWITCH_NONE || (c->tension == SWITCH_SHARP && d > 0)) {
    *d1 = f1, *d2 = f2;
  } else if (c->tension == SWITCH_SHARP) {
    *d1 = *d2 = 0;
  } else {
    double H = 1 / (1 + exp(-c->k * d)), H1 = c->k * H * (1 - H), H2 = c->k * H1 * (1 - 2 * H);
    *d1 = H * f1 + H1 * f0;
    *d2 = H * f2 + 2 * H1 * f1 + H2 * f0;
  }
}

/* At rest: the moduli of the linearised law (hourglass control, damping). At F: the largest
   eigenvalue of the reference acoustic tensor, bounded term by term (for a rank-one change
   H = g (x) N of F, |g| = |N| = 1, with C's eigenvalues c1 <= c2 <= c3):
   - psi(I4): d I4 = 2 (F f0 . g)(f0 . N), d^2 I4 = 2 (f0 . N)^2, so psi'' 4 I4 + psi' 2 (positive
     parts);
   - psi(I8): d I8^2 <= I4f + I4s, |d^2 I8| <= 1;
   - psi(I1_bar): |d I1_bar| <= 2 J^(-2/3) max_i |sqrt(c_i) - I1 / (3 sqrt(c_i))|,
     |d^2 I1_bar| <= J^(-2/3) (10 I1 / (9 c1) + 8 sqrt(c3 / c1) / 3 + 2);
   - the penalty: U'' J^2 / c1 (law_vol_wave).
   Each term's bound is reached for its own g and N, so the sum bounds the whole; the fibre
   and sheet terms are no longer lumped under one exponent (on the elastodynamics benchmark's
   apex that overstated the fastest wave's modulus up to 30 times). kappa: the penalty's part;
   mu: 3/4 of the rest. */
static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  const cfg *c = config;
  law_vol v = law_vol_from(&c->vol, c->a);
  if (F == NULL || frame == NULL) {
    *mu = c->a + 2 * (c->af + c->as) + c->afs;
    *kappa = law_vol_tangent(&v, 1);
    return;
  }
  double C[9], ev[3], J = csph_m3_det(F);
  if (!(J > 0)) J = 1;
  csph_m3_tmul(F, F, C);
  law_sym3_eigenvalues(C, ev);
  double c1 = fmax(ev[0], 1e-12), I1 = C[0] + C[4] + C[8], j = pow(J, -2.0 / 3.0);
  double e = exp(c->b * (j * I1 - 3)), dmax = 0;
  for (int k = 0; k < 3; k++) {
    double sk = sqrt(fmax(ev[k], 1e-12));
    dmax = fmax(dmax, fabs(sk - I1 / (3 * sk)));
  }
  dmax *= 2 * j;
  double d2max = j * (10 * I1 / (9 * c1) + 8 * sqrt(fmax(ev[2], 0) / c1) / 3 + 2);
  double iso = 0.5 * c->a * e * (c->b * dmax * dmax + d2max);
  const double *f = frame, *s = frame + 3;
  double I4f = dot_c(C, f, f), I4s = dot_c(C, s, s), I8 = dot_c(C, f, s), p1, p2, q1, q2;
  fibre_derivs(c, c->af, c->bf, I4f, &p1, &p2);
  fibre_derivs(c, c->as, c->bs, I4s, &q1, &q2);
  double ani = 4 * fmax(p2, 0) * I4f + 2 * fmax(p1, 0) + 4 * fmax(q2, 0) * I4s + 2 * fmax(q1, 0);
  double efs = exp(c->bfs * I8 * I8);
  ani += c->afs * efs * ((1 + 2 * c->bfs * I8 * I8) * (I4f + I4s) + fabs(I8));
  *kappa = law_vol_wave(&v, J, c1);
  *mu = 0.75 * (iso + ani);
}

static const csph_law_fn fn = {CSPH_LAW_FIBRES, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_holzapfel_ogden",
    .kind = CSPH_KIND_LAW,
    .summary = "Holzapfel-Ogden 2009 orthotropic myocardium law with a volumetric penalty",
    .version = "1.1",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
