/*
 * bc/robin: a spring and a dashpot on a surface set, the traction t = -alpha u - beta v per
 * unit reference area (Arostica et al. 2025: the epicardium's normal support and the base),
 * on every component or on the normal one only: t = -(alpha u.n + beta v.n) n, with n the
 * set's reference outward normal N (`normal: reference`, what a total-Lagrangian weak form
 * with the reference facet normal gives) or the current one, n = F^-T N / |F^-T N|
 * (`normal: current`). Each particle of the set gets t A0_i (A0_i: its reference area).
 *
 * Why both: a spring along the fixed N is pre-tensioned by the load it carries (under an
 * inflation the epicardium pushes out, u.N > 0), and for a rigid rotation theta about an axis
 * of a surface of revolution u.N drops by r N_r (1 - cos theta): the springs then lower their
 * energy by turning, a torsional stiffness of -sum alpha (u.N) A r N_r that only the other
 * supports offset. Along the current normal the same rotation raises u.n instead, but a
 * long slide along a curved surface then reads as a normal displacement; bc/pericardium's
 * springs on the distance to a fitted ellipsoid have neither defect.
 */
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/bc.h"

typedef struct cfg {
  const char *set;
  double alpha, beta;
  int normal_only;
  int current; /* normal_only: along the current normal F^-T N instead of N */
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING_F("set", cfg, set, NULL, "Surface set the springs act on (e.g. epi, base).",
                        CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL("alpha", cfg, alpha, "0 Pa/m", "Pa/m", 0, INFINITY,
                    "Spring stiffness per unit area: the traction -alpha u."),
    CSPH_PARAM_REAL("beta", cfg, beta, "0 Pa*s/m", "Pa*s/m", 0, INFINITY,
                    "Dashpot per unit area: the traction -beta v."),
    CSPH_PARAM_CHOICE("components", cfg, normal_only, "all", "all|normal",
                      "all: every component of u and v; normal: only their components along the "
                      "set's normal (the surface slides freely)."),
    CSPH_PARAM_CHOICE("normal", cfg, current, "reference", "reference|current",
                      "components: normal: along the reference outward normal N, or the current "
                      "one F^-T N / |F^-T N| (it turns with the tissue; see the plug-in's notes "
                      "on a pre-tensioned support that turns)."),
    CSPH_PARAM_END,
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

typedef struct state {
  cfg c;
  csph_set set;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  CSPH_TRY(ctx->api->set_get(ctx, s->c.set, CSPH_SET_SURFACE, &s->set));
  if (s->set.n == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "the set '%s' holds no particle", s->c.set);
  return CSPH_OK;
}

static int forces(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *f) {
  const state *s = st;
  const cfg *c = &s->c;
  for (csph_index k = 0; k < s->set.n; k++) {
    csph_index i = s->set.index[k];
    const double *x = stage->x + 3 * i, *X = stage->X + 3 * i, *v = stage->v + 3 * i;
    double u[3] = {x[0] - X[0], x[1] - X[1], x[2] - X[2]}, A = s->set.area[k];
    if (c->normal_only) {
      const double *N = s->set.normal + 3 * k;
      double n[3] = {N[0], N[1], N[2]};
      if (c->current) { /* F^-T N = cof(F) N / J: only its direction counts */
        double cof[9];
        csph_m3_cof(stage->F + 9 * i, cof);
        csph_m3_apply(cof, N, n);
        double m = csph_v3_norm(n);
        if (!(m > 0))
          return ctx->api->fail_at(ctx, CSPH_ERR_NUMERIC, i, "the tissue is inverted there",
                                   "the deformation gradient is singular on the set '%s'", c->set);
        for (int q = 0; q < 3; q++) n[q] /= m;
      }
      double t = -(c->alpha * csph_v3_dot(u, n) + c->beta * csph_v3_dot(v, n));
      for (int q = 0; q < 3; q++) f[3 * i + q] += t * A * n[q];
    } else {
      for (int q = 0; q < 3; q++) f[3 * i + q] -= (c->alpha * u[q] + c->beta * v[q]) * A;
    }
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  const state *s = st;
  double area = 0;
  for (csph_index k = 0; k < s->set.n; k++) area += s->set.area[k];
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &area, 1));
  return ctx->api->metric(ctx, "area", area);
}

static void destroy(void *st) { free(st); }

/* The springs' and dashpots' stable step (normal only: the same along n). */
static int stable_step(csph_ctx *ctx, void *st, const csph_mech_stage *stage, const double *mass,
                       double *dt) {
  const state *s = st;
  *dt = bc_spring_step(stage, s->set.index, s->set.area, s->set.n, s->c.alpha, s->c.beta, mass);
  return ctx->api->reduce(ctx, CSPH_MIN, dt, 1);
}

static const csph_bc_fn fn = {forces, NULL, NULL, stable_step};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "bc/robin",
    .kind = CSPH_KIND_BC,
    .summary = "Springs and dashpots on a surface set: traction -alpha u - beta v, all or normal",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
    .iface_name = CSPH_BC_IFACE,
    .iface_version = CSPH_BC_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
