/*
 * mech/active_stress: a prescribed active fibre stress sigma_1D (the second Piola-Kirchhoff
 * stress along the fibre, S_act = sigma_1D f0 (x) f0), for benchmarks: the tension Ta from
 * `start`, constant or ramped linearly over `ramp` (Land et al. 2015 problem 3: Ta = 60 kPa,
 * ramped with the pressure). The coupled beat replaces it by the sarcomere model.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  double tension, start, ramp;
} cfg;

static const csph_param params[] = {
    {"tension", CSPH_P_REAL, offsetof(cfg, tension), NULL, "Pa", -INFINITY, INFINITY, NULL,
     "Active tension Ta reached after the ramp.", CSPH_PF_REQUIRED},
    {"start", CSPH_P_REAL, offsetof(cfg, start), "0 s", "s", 0, INFINITY, NULL,
     "Time the tension starts."},
    {"ramp", CSPH_P_REAL, offsetof(cfg, ramp), "0 s", "s", 0, INFINITY, NULL,
     "Time over which it grows linearly from zero; 0: a step."},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa",
     "Active second Piola-Kirchhoff stress along the fibre."},
    {NULL},
};

typedef struct state {
  cfg c;
  double *sigma;
  csph_index n;
} state;

static double tension_at(const cfg *c, double t) {
  if (t < c->start) return 0;
  if (!(c->ramp > 0)) return c->tension;
  double f = (t - c->start) / c->ramp;
  return c->tension * (f > 1 ? 1 : f);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

static void fill(state *s, double t) {
  double sg = tension_at(&s->c, t);
  for (csph_index i = 0; i < s->n; i++) s->sigma[i] = sg;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "sigma_1D", CSPH_READ | CSPH_WRITE, &v));
  s->sigma = v.data;
  s->n = v.n;
  fill(s, 0);
  return CSPH_OK;
}

/* The stress the mechanics uses over [t, t + dt] is the value at the step's end. */
static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)ctx;
  fill(st, t + dt);
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/active_stress",
    .kind = CSPH_KIND_OTHER,
    .summary = "Prescribed active fibre stress sigma_1D: constant or ramped to a tension Ta",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
