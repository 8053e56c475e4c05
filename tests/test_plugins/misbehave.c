/* Breaks the rules on purpose, so that the kernel's checks can be tested. */
#include <stddef.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  int what;
} cfg;

static const csph_param params[] = {
    {"what", CSPH_P_CHOICE, offsetof(cfg, what), "write_required", NULL, 0, 0,
     "write_required|add_particles|undeclared_field|silent_failure", "which rule to break"},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "positions"},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  const cfg *c = config;
  *state = (void *)config;
  if (c->what == 1) return ctx->api->particles_add(ctx, 10);
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  const cfg *c = state;
  csph_view v;
  if (c->what == 0) return ctx->api->field(ctx, "X", CSPH_READ | CSPH_WRITE, &v);
  if (c->what == 2) return ctx->api->field(ctx, "volume", CSPH_READ, &v);
  if (c->what == 3) return CSPH_ERR_NUMERIC; /* no message */
  return CSPH_OK;
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/misbehave",
    .kind = CSPH_KIND_OTHER,
    .summary = "breaks rules",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
};

CSPH_PLUGIN(desc)
