/*
 * Guccione et al. 1995, transversely isotropic (MODEL.md 2.3): with E_f = R^T E R in the
 * fibre frame R = [f0, s0, n0],
 *   psi = C/2 (exp(Q) - 1) + U(J),
 *   Q = bf Eff^2 + bt (Ess^2 + Enn^2 + Esn^2 + Ens^2) + bfs (Efs^2 + Esf^2 + Efn^2 + Enf^2),
 *   S = C exp(Q) R (B o E_f) R^T,  B = [[bf, bfs, bfs], [bfs, bt, bt], [bfs, bt, bt]].
 * Defaults: Land et al. 2015, problems 1 and 3. Reference shear modulus mu0 = C bt / 2.
 */
#include <math.h>
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "../common/law_util.h"

typedef struct cfg {
  double C, bf, bt, bfs;
  law_vol_cfg vol;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("C", cfg, C, "2 kPa", "Pa", 0, INFINITY, "Stiffness scale C.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("bf", cfg, bf, "8", NULL, 0, 1e4, "Fibre exponent."),
    CSPH_PARAM_REAL_F("bt", cfg, bt, "2", NULL, 0, 1e4, "Transverse exponent.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("bfs", cfg, bfs, "4", NULL, 0, 1e4, "Fibre-sheet shear exponent."),
    LAW_VOL_PARAMS(cfg, vol),
    {NULL},
};

static const csph_field_spec requires[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction f0."},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet direction s0."},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal n0."},
    {NULL},
};

/* B o E_f and Q for the strain E (from C or C_bar) in the frame M. */
static double fibre_strain(const cfg *c, const double *M, const double *Cg, double *BE) {
  double E[9], Ef[9];
  for (int k = 0; k < 9; k++) E[k] = 0.5 * (Cg[k] - (k % 4 == 0));
  law_to_fibres(M, E, Ef);
  const double B[9] = {c->bf, c->bfs, c->bfs, c->bfs, c->bt, c->bt, c->bfs, c->bt, c->bt};
  double Q = 0;
  for (int k = 0; k < 9; k++) {
    BE[k] = B[k] * Ef[k];
    Q += BE[k] * Ef[k];
  }
  return Q;
}

static int stress(const void *config, size_t n, const double *F, const double *frame, double *P,
                  double *psi, size_t *bad) {
  const cfg *c = config;
  law_vol v = law_vol_from(&c->vol, 0.5 * c->C * c->bt);
  const double B[9] = {c->bf, c->bfs, c->bfs, c->bfs, c->bt, c->bt, c->bfs, c->bt, c->bt};
  for (size_t i = 0; i < n; i++) {
    const double *Fi = F + 9 * i, *M = frame + 9 * i;
    double J = csph_m3_det(Fi);
    if (!(J > 0)) {
      *bad = i;
      return CSPH_ERR_NUMERIC;
    }
    if (v.isochoric) { /* the general path, through C_bar and its split */
      double Cg[9], BE[9], Sf[9], Sbar[9];
      law_right_cauchy_green(&v, Fi, J, Cg);
      double Q = fibre_strain(c, M, Cg, BE);
      double eQ = exp(Q);
      for (int k = 0; k < 9; k++) Sf[k] = c->C * eQ * BE[k];
      law_from_fibres(M, Sf, Sbar);
      law_first_piola(&v, Fi, J, Sbar, P + 9 * i);
      if (psi) {
        double dU;
        psi[i] = 0.5 * c->C * (eQ - 1) + law_vol_energy(&v, J, &dU);
      }
      continue;
    }
    /* In the fibre frame directly: G = F M^T, C_f = G^T G, E_f = (C_f - I)/2,
       S_f = C exp(Q) (B o E_f), and P = F M^T S_f M = (G S_f) M. */
    double G[9], Ef[9], T[9];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        G[3 * a + b] =
            Fi[3 * a] * M[3 * b] + Fi[3 * a + 1] * M[3 * b + 1] + Fi[3 * a + 2] * M[3 * b + 2];
    csph_m3_tmul(G, G, Ef);
    double Q = 0;
    for (int k = 0; k < 9; k++) {
      Ef[k] = 0.5 * (Ef[k] - (k % 4 == 0));
      Q += B[k] * Ef[k] * Ef[k];
    }
    double s = c->C * exp(Q);
    for (int k = 0; k < 9; k++) Ef[k] *= s * B[k]; /* now S_f */
    csph_m3_mul(G, Ef, T);
    double *Pi = P + 9 * i, cof[9], dU;
    csph_m3_mul(T, M, Pi);
    csph_m3_cof(Fi, cof);
    double U = law_vol_energy(&v, J, &dU);
    for (int k = 0; k < 9; k++) Pi[k] += dU * cof[k];
    if (psi) psi[i] = 0.5 * c->C * (s / c->C - 1) + U;
  }
  return CSPH_OK;
}

static void moduli(const void *config, const double *F, const double *frame, double *kappa,
                   double *mu) {
  const cfg *c = config;
  law_vol v = law_vol_from(&c->vol, 0.5 * c->C * c->bt);
  double bmax = fmax(c->bf, fmax(c->bt, c->bfs)), grow = 1, J = 1;
  if (F) {
    double Cg[9], BE[9];
    J = csph_m3_det(F);
    law_right_cauchy_green(&v, F, J > 0 ? J : 1, Cg);
    double Q = fibre_strain(c, frame, Cg, BE);
    grow = exp(Q) * (1 + 2 * Q); /* d/dE of exp(Q) B E grows like this */
  }
  *mu = 0.5 * c->C * bmax * grow;
  *kappa = law_vol_tangent(&v, J > 0 ? J : 1);
}

static const csph_law_fn fn = {CSPH_LAW_FIBRES, stress, moduli};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/law_guccione",
    .kind = CSPH_KIND_LAW,
    .summary = "Guccione transversely isotropic exponential law with a volumetric penalty",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .iface_name = CSPH_LAW_IFACE,
    .iface_version = CSPH_LAW_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
