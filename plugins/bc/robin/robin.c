/*
 * bc/robin: a spring and a dashpot on a surface set, the traction t = -alpha u - beta v per
 * unit reference area (Arostica et al. 2025: the epicardium's normal support and the base),
 * on every component or on the normal one only: t = -(alpha u.N + beta v.N) N with N the
 * set's reference outward normal. Each particle of the set gets t A0_i.
 */
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  const char *set;
  double alpha, beta;
  int normal_only;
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
                      "set's reference normal (the surface slides freely)."),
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
  (void)ctx;
  const state *s = st;
  const cfg *c = &s->c;
  for (csph_index k = 0; k < s->set.n; k++) {
    csph_index i = s->set.index[k];
    const double *x = stage->x + 3 * i, *X = stage->X + 3 * i, *v = stage->v + 3 * i;
    double u[3] = {x[0] - X[0], x[1] - X[1], x[2] - X[2]}, A = s->set.area[k];
    if (c->normal_only) {
      const double *N = s->set.normal + 3 * k;
      double t = -(c->alpha * csph_v3_dot(u, N) + c->beta * csph_v3_dot(v, N));
      for (int q = 0; q < 3; q++) f[3 * i + q] += t * A * N[q];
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

static const csph_bc_fn fn = {forces, NULL, NULL};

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
