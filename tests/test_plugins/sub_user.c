/* Picks a law by name from its parameters (`law: linear` loads test/law_linear), opens
   its typed interface and reports the stress at `strain` as a metric. */
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "test_law.h"

typedef struct cfg {
  csph_sub *law;
  double strain;
} cfg;

static const csph_param params[] = {
    {"law", CSPH_P_PLUGIN, offsetof(cfg, law), "linear", NULL, 0, 0, "test/law_", "the law"},
    {"strain", CSPH_P_REAL, offsetof(cfg, strain), "0.5", NULL, 0, 0, NULL, "strain"},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  (void)ctx;
  *state = (void *)config;
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *state) {
  const cfg *c = state;
  csph_sub_view law;
  CSPH_TRY(ctx->api->sub_open(ctx, c->law, TEST_LAW_IFACE, 1, &law));
  const test_law_iface *f = law.iface;
  return ctx->api->metric(ctx, "stress", f->stress(law.config, c->strain));
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/sub_user",
    .kind = CSPH_KIND_OTHER,
    .summary = "uses a sub-plug-in",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .create = create,
    .finalize = finalize,
};

CSPH_PLUGIN(desc)
