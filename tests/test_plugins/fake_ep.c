/* Provides activation_time (so that a missing-provider message can name it as a hint). */
#include <cardiosph/plugin.h>

static const csph_field_spec provides[] = {
    {"activation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s", "fake activation times"},
    {NULL},
};

static int init(csph_ctx *ctx, void *st) {
  (void)st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "activation_time", CSPH_READ | CSPH_WRITE, &v));
  double *a = v.data;
  for (csph_index i = 0; i < v.n; i++) a[i] = 1e-3 * i;
  return CSPH_OK;
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/fake_ep",
    .kind = CSPH_KIND_EP,
    .summary = "provides activation_time",
    .version = "0",
    .provides = provides,
    .init = init,
};

CSPH_PLUGIN(desc)
