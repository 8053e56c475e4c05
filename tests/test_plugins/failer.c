/*
 * Fails on purpose at a chosen step: `nan` writes a NaN into the field it provides (the
 * kernel's scan must catch it), `error` reports a numerical failure at a particle.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  int mode;
  int64_t at_step, particle;
  double stable;
} cfg;

static const csph_param params[] = {
    {"mode", CSPH_P_CHOICE, offsetof(cfg, mode), "nan", NULL, 0, 0, "nan|error", "how to fail"},
    {"at_step", CSPH_P_INT, offsetof(cfg, at_step), "5", NULL, 0, 1e9, NULL, "when"},
    {"particle", CSPH_P_INT, offsetof(cfg, particle), "3", NULL, 0, 1e9, NULL, "where"},
    {"stable", CSPH_P_REAL, offsetof(cfg, stable), "1 ms", "s", 0, INFINITY, NULL,
     "its stable step", CSPH_PF_MIN_OPEN},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"junk", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "a field that goes bad"},
    {NULL},
};

typedef struct state {
  cfg c;
  double *junk;
  csph_index n;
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
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "junk", CSPH_READ | CSPH_WRITE, &v));
  s->junk = v.data;
  s->n = v.n;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)dt;
  state *s = st;
  int64_t k;
  CSPH_TRY(ctx->api->clock(ctx, NULL, &k));
  for (csph_index i = 0; i < s->n; i++) s->junk[i] = t;
  if (k != s->c.at_step || s->c.particle >= s->n) return CSPH_OK;
  if (s->c.mode == 0) {
    s->junk[s->c.particle] = NAN;
    return CSPH_OK;
  }
  return ctx->api->fail_at(ctx, CSPH_ERR_NUMERIC, (csph_index)s->c.particle, "reduce the load ramp",
                           "J = %g <= 0 (inverted particle)", -0.5);
}

static int stable_dt(csph_ctx *ctx, void *st, double *dt) {
  (void)ctx;
  *dt = ((state *)st)->c.stable;
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/failer",
    .kind = CSPH_KIND_OTHER,
    .summary = "fails on purpose",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .stable_dt = stable_dt,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
