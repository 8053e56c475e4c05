/* An out-of-tree plug-in: sums `weight` * volume over the particles into a global field
   and a metric. It includes only the installed <cardiosph/plugin.h> and plugin_util.h. */
#include <stddef.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double weight;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL("weight", cfg, weight, "1", NULL, 0, 1e9, "weight"),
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
  /* api->reduce came after the first kernels of this ABI: check that the running one has it
     (an older kernel's api is shorter). */
  if (!CSPH_API_HAS(ctx->api, reduce))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "this kernel is too old for oot/weighted_sum (it needs api->reduce)");
  csph_view v, out;
  csph_particles parts;
  CSPH_TRY(ctx->api->field(ctx, "volume", CSPH_READ, &v));
  CSPH_TRY(ctx->api->field(ctx, "weighted_volume", CSPH_READ | CSPH_WRITE, &out));
  CSPH_TRY(ctx->api->particles(ctx, &parts));
  const double *V = v.data;
  double s = 0;
  for (csph_index i = 0; i < parts.n_owned; i++) s += V[i]; /* owned only: not the ghosts */
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &s, 1));         /* over every process */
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
