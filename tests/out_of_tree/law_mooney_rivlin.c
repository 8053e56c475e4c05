/*
 * An out-of-tree constitutive law, built against the installed <cardiosph/plugin.h> and
 * <cardiosph/plugin_util.h> (its 3x3 algebra) only:
 * compressible Mooney-Rivlin,
 *   psi = c1 (I1 - 3 - 2 ln J) + c2 (I2 - 3 - 4 ln J) + kappa/2 (J - 1)^2,
 *   P   = 2 c1 (F - F^-T) + 2 c2 (I1 F - F C - 2 F^-T) + kappa (J - 1) J F^-T.
 * Its folder is mech/, so that a mechanics scene picks it with `law: mooney_rivlin`.
 */
#include <stddef.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double c1, c2, kappa;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL("c1", cfg, c1, "2 kPa", "Pa", 0, 1e12, "First coefficient."),
    CSPH_PARAM_REAL("c2", cfg, c2, "0.5 kPa", "Pa", 0, 1e12, "Second coefficient."),
    CSPH_PARAM_REAL_F("kappa", cfg, kappa, "100 kPa", "Pa", 0, 1e15, "Bulk modulus.",
                      CSPH_PF_MIN_OPEN),
    {NULL},
};

static int stress(const void *config, size_t n, const double *F, const double *frame, double *P,
                  double *psi, size_t *bad) {
  (void)frame;
  (void)psi; /* not needed by the solver */
  const cfg *c = config;
  for (size_t i = 0; i < n; i++) {
    const double *f = F + 9 * i;
    double cof[9], C[9], FC[9];
    csph_m3_cof(f, cof);
    double J = f[0] * cof[0] + f[1] * cof[1] + f[2] * cof[2];
    if (!(J > 0)) {
      *bad = i;
      return CSPH_ERR_NUMERIC;
    }
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        C[3 * a + b] = f[a] * f[b] + f[3 + a] * f[3 + b] + f[6 + a] * f[6 + b];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        FC[3 * a + b] = f[3 * a] * C[b] + f[3 * a + 1] * C[3 + b] + f[3 * a + 2] * C[6 + b];
    double I1 = C[0] + C[4] + C[8];
    for (int k = 0; k < 9; k++) {
      double Finv_t = cof[k] / J;
      P[9 * i + k] = 2 * c->c1 * (f[k] - Finv_t) + 2 * c->c2 * (I1 * f[k] - FC[k] - 2 * Finv_t) +
                     c->kappa * (J - 1) * cof[k];
    }
  }
  return CSPH_OK;
}

static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  (void)F;
  (void)frame;
  const cfg *c = config;
  *mu = 2 * (c->c1 + c->c2);
  *kappa = c->kappa;
}

static const csph_law_fn fn = {0, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_mooney_rivlin",
    .kind = CSPH_KIND_LAW,
    .summary = "Compressible Mooney-Rivlin (an out-of-tree example law)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
