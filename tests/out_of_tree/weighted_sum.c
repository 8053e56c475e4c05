/* An out-of-tree plug-in: sums `weight` * volume over the particles into a global field
   and a metric. It includes only the installed <cardiosph/plugin.h>. */
#include <stddef.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  double weight;
} cfg;

static const csph_param params[] = {
    {"weight", CSPH_P_REAL, offsetof(cfg, weight), "1", NULL, 0, 1e9, NULL, "weight"},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "reference volume"},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"weighted_volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "weight times the total volume"},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  (void)ctx;
  *state = (void *)config;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  const cfg *c = state;
  csph_view v, out;
  CSPH_TRY(ctx->api->field(ctx, "volume", CSPH_READ, &v));
  CSPH_TRY(ctx->api->field(ctx, "weighted_volume", CSPH_READ | CSPH_WRITE, &out));
  const double *V = v.data;
  double s = 0;
  for (csph_index i = 0; i < v.n; i++) s += V[i];
  *(double *)out.data = c->weight * s;
  return ctx->api->metric(ctx, "total", c->weight * s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "oot/weighted_sum",
    .kind = CSPH_KIND_OTHER,
    .summary = "weighted total volume (out-of-tree example)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
};

CSPH_PLUGIN(desc)
