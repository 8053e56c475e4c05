/*
 * Two plug-ins that need each other (built as test/cycle_a and test/cycle_b): each step
 * sets its own global to the other's plus one, so the values show the order and the lag.
 * test/cycle_c reads a without being read: downstream of the cycle, not in it.
 */
#include <stdlib.h>

#include <cardiosph/plugin.h>

#if defined(CYCLE_B)
#define MINE "b"
#define OTHER "a"
#elif defined(CYCLE_C)
#define MINE "c"
#define OTHER "a"
#else
#define MINE "a"
#define OTHER "b"
#endif

static const csph_field_spec provides[] = {{MINE, CSPH_SCALAR, CSPH_GLOBAL, NULL, "mine"}, {NULL}};
static const csph_field_spec requires[] = {{OTHER, CSPH_SCALAR, CSPH_GLOBAL, NULL, "other"},
                                           {NULL}};

typedef struct state {
  double *mine;
  const double *other;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  (void)config;
  *out = calloc(1, sizeof(state));
  return *out ? CSPH_OK : CSPH_ERR_NOMEM;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, MINE, CSPH_READ | CSPH_WRITE, &v));
  s->mine = v.data;
  CSPH_TRY(ctx->api->field(ctx, OTHER, CSPH_READ, &v));
  s->other = v.data;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)ctx;
  (void)t;
  (void)dt;
  state *s = st;
  *s->mine = *s->other + 1;
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/cycle_" MINE,
    .kind = CSPH_KIND_OTHER,
    .summary = "half of a dependency cycle",
    .version = "0",
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
