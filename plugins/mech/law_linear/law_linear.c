/*
 * Linear (small-strain) elasticity, for comparisons with other SPH codes:
 *   eps = sym(F) - I,  P = sigma = lambda tr(eps) I + 2 mu eps,  psi = lambda/2 tr(eps)^2 + mu
 * eps:eps. It is not objective: a finite rigid rotation gives stress. Use it for small
 * deformations.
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
    double eps[9];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) eps[3 * a + b] = 0.5 * (Fi[3 * a + b] + Fi[3 * b + a]) - (a == b);
    double tr = eps[0] + eps[4] + eps[8], ee = 0;
    for (int k = 0; k < 9; k++) {
      P[9 * i + k] = lambda * tr * (k % 4 == 0) + 2 * mu * eps[k];
      ee += eps[k] * eps[k];
    }
    if (psi) psi[i] = 0.5 * lambda * tr * tr + mu * ee;
  }
  return CSPH_OK;
}

static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  (void)F;
  (void)frame;
  double lambda;
  lame(config, &lambda, mu);
  *kappa = lambda + 2 * *mu / 3;
}

static const csph_law_fn fn = {CSPH_LAW_NOT_OBJECTIVE, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_linear",
    .kind = CSPH_KIND_LAW,
    .summary = "Linear small-strain elasticity (not objective: for small deformations)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
