/*
 * St Venant-Kirchhoff: S = lambda tr(E) I + 2 mu E, psi = lambda/2 tr(E)^2 + mu E:E, with
 * E = (F^T F - I)/2; P = F S. Objective, but it softens and can invert under strong
 * compression (no volumetric barrier).
 */
#include <math.h>
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "../common/law_util.h"

typedef struct cfg {
  double E, nu;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("youngs_modulus", cfg, E, "10 kPa", "Pa", 0, INFINITY, "Young's modulus.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("poisson_ratio", cfg, nu, "0.3", NULL, -1, 0.5, "Poisson ratio.",
                      CSPH_PF_MIN_OPEN | CSPH_PF_MAX_OPEN),
    {NULL},
};

static void lame(const cfg *c, double *lambda, double *mu) {
  *mu = c->E / (2 * (1 + c->nu));
  *lambda = c->E * c->nu / ((1 + c->nu) * (1 - 2 * c->nu));
}

static int stress(const void *config, size_t n, const double *F, const double *frame, double *P,
                  double *psi, size_t *bad) {
  (void)frame;
  (void)bad;
  double lambda, mu;
  lame(config, &lambda, &mu);
  for (size_t i = 0; i < n; i++) {
    const double *Fi = F + 9 * i;
    double C[9], E[9], S[9];
    csph_m3_tmul(Fi, Fi, C);
    for (int k = 0; k < 9; k++) E[k] = 0.5 * (C[k] - (k % 4 == 0));
    double tr = E[0] + E[4] + E[8], ee = 0;
    for (int k = 0; k < 9; k++) {
      S[k] = lambda * tr * (k % 4 == 0) + 2 * mu * E[k];
      ee += E[k] * E[k];
    }
    csph_m3_mul(Fi, S, P + 9 * i);
    if (psi) psi[i] = 0.5 * lambda * tr * tr + mu * ee;
  }
  return CSPH_OK;
}

static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  (void)frame;
  double lambda, m;
  lame(config, &lambda, &m);
  double grow = 1;
  if (F) { /* the tangent grows with the stretch: scale by the largest of |F| squared */
    double C[9];
    csph_m3_tmul(F, F, C);
    grow = fmax(1, fmax(C[0], fmax(C[4], C[8])));
  }
  *mu = m * grow;
  *kappa = (lambda + 2 * m / 3) * grow;
}

static const csph_law_fn fn = {0, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_svk",
    .kind = CSPH_KIND_LAW,
    .summary = "St Venant-Kirchhoff law (linear in the Green strain)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
