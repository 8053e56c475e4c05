/*
 * Compressible neo-Hookean: psi = mu/2 (I1 - 3 - 2 ln J) + U(J), or with `isochoric`,
 * psi = mu/2 (I1_bar - 3) + U(J), where I1 = tr C. Reference shear modulus mu.
 */
#include <math.h>
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "../common/law_util.h"

typedef struct cfg {
  double mu;
  law_vol_cfg vol;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("mu", cfg, mu, "10 kPa", "Pa", 0, INFINITY, "Shear modulus.",
                      CSPH_PF_MIN_OPEN),
    LAW_VOL_PARAMS(cfg, vol),
    {NULL},
};

static int stress(const void *config, size_t n, const double *F, const double *frame, double *P,
                  double *psi, size_t *bad) {
  (void)frame;
  const cfg *c = config;
  law_vol v = law_vol_from(&c->vol, c->mu);
  for (size_t i = 0; i < n; i++) {
    const double *Fi = F + 9 * i;
    double J = csph_m3_det(Fi);
    if (!(J > 0)) {
      *bad = i;
      return CSPH_ERR_NUMERIC;
    }
    double Cg[9], Sbar[9];
    law_right_cauchy_green(&v, Fi, J, Cg);
    for (int k = 0; k < 9; k++) Sbar[k] = c->mu * (k % 4 == 0);
    law_first_piola(&v, Fi, J, Sbar, P + 9 * i);
    if (!v.isochoric) { /* the -mu ln J term: -mu F^-T = -(mu / J) cof F */
      double cof[9];
      csph_m3_cof(Fi, cof);
      for (int k = 0; k < 9; k++) P[9 * i + k] -= c->mu / J * cof[k];
    }
    if (psi) {
      double dU, I1 = Cg[0] + Cg[4] + Cg[8];
      psi[i] = 0.5 * c->mu * (I1 - 3 - (v.isochoric ? 0 : 2 * log(J))) + law_vol_energy(&v, J, &dU);
    }
  }
  return CSPH_OK;
}

static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  (void)frame;
  const cfg *c = config;
  law_vol v = law_vol_from(&c->vol, c->mu);
  double J = F ? csph_m3_det(F) : 1;
  *mu = c->mu;
  *kappa = law_vol_tangent(&v, J > 0 ? J : 1);
}

static const csph_law_fn fn = {0, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_neo_hookean",
    .kind = CSPH_KIND_LAW,
    .summary = "Compressible neo-Hookean law",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
