/* Asks the kernel for a set's surface (normals and areas) and copies them into per-particle
   fields, so that tests can compare the exact and the estimated surfaces. Its metric
   kept_address is 1 when the arrays of an earlier set_get (without CSPH_SET_SURFACE) are
   still the set's after the surface was asked for (plugin.h: they stay valid for the run). */
#include <stddef.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  const char *set;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING("set", cfg, set, "endo", "the set"),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"set_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "the set's normals, 0 elsewhere"},
    {"set_area", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^2", "the set's areas, 0 elsewhere"},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "positions"},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "volumes"},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  (void)ctx;
  *state = (void *)config;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  const cfg *c = state;
  csph_set before, s;
  CSPH_TRY(ctx->api->set_get(ctx, c->set, 0, &before));
  CSPH_TRY(ctx->api->set_get(ctx, c->set, CSPH_SET_SURFACE, &s));
  int kept = (before.normal == NULL || before.normal == s.normal) &&
             (before.area == NULL || before.area == s.area);
  CSPH_TRY(ctx->api->metric(ctx, "kept_address", kept));
  csph_view n, a;
  CSPH_TRY(ctx->api->field(ctx, "set_normal", CSPH_READ | CSPH_WRITE, &n));
  CSPH_TRY(ctx->api->field(ctx, "set_area", CSPH_READ | CSPH_WRITE, &a));
  double *N = n.data, *A = a.data, total = 0;
  for (csph_index k = 0; k < s.n; k++) {
    memcpy(N + 3 * s.index[k], s.normal + 3 * k, 3 * sizeof(double));
    A[s.index[k]] = s.area[k];
    total += s.area[k];
  }
  return ctx->api->metric(ctx, "area", total);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/surface_probe",
    .kind = CSPH_KIND_OTHER,
    .summary = "copies a set's surface into fields",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
};

CSPH_PLUGIN(desc)
