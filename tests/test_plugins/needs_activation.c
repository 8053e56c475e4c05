/* Requires activation_time and reports its mean as a metric. */
#include <stdlib.h>

#include <cardiosph/plugin.h>

static const csph_field_spec requires[] = {
    {"activation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s", "activation times"},
    {NULL},
};

static int finalize(csph_ctx *ctx, void *st) {
  (void)st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "activation_time", CSPH_READ, &v));
  const double *a = v.data;
  double sum = 0;
  for (csph_index i = 0; i < v.n; i++) sum += a[i];
  return ctx->api->metric(ctx, "mean_activation", v.n ? sum / v.n : 0);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/needs_activation",
    .kind = CSPH_KIND_OTHER,
    .summary = "requires activation_time",
    .version = "0",
    .requires = requires,
    .finalize = finalize,
};

CSPH_PLUGIN(desc)
