/*
 * Counts its step calls, for the scheduler's tests. Built three times:
 * test/counter_a, test/counter_b and test/counter_sub (which sub-steps, so that its
 * stable step is advice only). Each provides the global fields calls_<x> and
 * reached_<x> (the time its state has been advanced to).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

#if defined(COUNTER_B)
#define SUFFIX "b"
#define FLAGS 0u
#elif defined(COUNTER_SUB)
#define SUFFIX "sub"
#define FLAGS CSPH_PLUGIN_SUBSTEPS
#else
#define SUFFIX "a"
#define FLAGS 0u
#endif

typedef struct cfg {
  double stable;
  int64_t stop_after;
} cfg;

static const csph_param params[] = {
    {"stable", CSPH_P_REAL, offsetof(cfg, stable), "0 s", "s", 0, INFINITY, NULL,
     "Stable step it reports; 0: none."},
    {"stop_after", CSPH_P_INT, offsetof(cfg, stop_after), "0", NULL, 0, 1e9, NULL,
     "Asks the kernel to stop after this many calls; 0: never."},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"calls_" SUFFIX, CSPH_SCALAR, CSPH_GLOBAL, NULL, "step calls so far"},
    {"reached_" SUFFIX, CSPH_SCALAR, CSPH_GLOBAL, "s", "time advanced to"},
    {NULL},
};

typedef struct state {
  double stable;
  int64_t stop_after;
  double *calls, *reached;
  double last_t, last_dt;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->stable = ((const cfg *)config)->stable;
  s->stop_after = ((const cfg *)config)->stop_after;
  *out = s;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "calls_" SUFFIX, CSPH_READ | CSPH_WRITE, &v));
  s->calls = v.data;
  CSPH_TRY(ctx->api->field(ctx, "reached_" SUFFIX, CSPH_READ | CSPH_WRITE, &v));
  s->reached = v.data;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  if (fabs(t - *s->reached) > 1e-12)
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "called at t = %g, but state is at %g", t,
                           *s->reached);
  *s->calls += 1;
  *s->reached = t + dt;
  s->last_t = t;
  s->last_dt = dt;
  if (s->stop_after > 0 && *s->calls == (double)s->stop_after) return ctx->api->stop(ctx, "enough");
  return CSPH_OK;
}

static int stable_dt(csph_ctx *ctx, void *st, double *dt) {
  (void)ctx;
  state *s = st;
  *dt = s->stable > 0 ? s->stable : INFINITY;
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  CSPH_TRY(ctx->api->metric(ctx, "calls", *s->calls));
  CSPH_TRY(ctx->api->metric(ctx, "reached", *s->reached));
  return ctx->api->metric(ctx, "last_dt", s->last_dt);
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/counter_" SUFFIX,
    .kind = CSPH_KIND_OTHER,
    .summary = "counts its step calls",
    .version = "0",
    .flags = FLAGS,
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .stable_dt = stable_dt,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
