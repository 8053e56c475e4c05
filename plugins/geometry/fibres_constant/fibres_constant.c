/*
 * A constant fibre frame: the fibre along `direction`, the sheet along the part of `sheet`
 * orthogonal to it, the sheet normal completing a right-handed orthonormal frame.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double direction[3], sheet[3];
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_VEC3("direction", cfg, direction, "[1, 0, 0]", NULL,
                    "Fibre direction (normalised)."),
    CSPH_PARAM_VEC3("sheet", cfg, sheet, "[0, 1, 0]", NULL,
                    "Sheet direction; its part orthogonal to the fibre is used."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction f0 (unit)."},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet direction s0 (unit, orthogonal to f0)."},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal n0 = f0 x s0."},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  const cfg *c = config;
  double f[3], s[3], n[3];
  double m = sqrt(c->direction[0] * c->direction[0] + c->direction[1] * c->direction[1] +
                  c->direction[2] * c->direction[2]);
  if (!(m > 0)) return ctx->api->error(ctx, CSPH_ERR_INPUT, "direction must not be zero");
  for (int a = 0; a < 3; a++) f[a] = c->direction[a] / m;
  double d = f[0] * c->sheet[0] + f[1] * c->sheet[1] + f[2] * c->sheet[2];
  for (int a = 0; a < 3; a++) s[a] = c->sheet[a] - d * f[a];
  m = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
  if (!(m > 1e-9))
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "sheet must not be parallel to direction");
  for (int a = 0; a < 3; a++) s[a] /= m;
  n[0] = f[1] * s[2] - f[2] * s[1];
  n[1] = f[2] * s[0] - f[0] * s[2];
  n[2] = f[0] * s[1] - f[1] * s[0];
  double *frame = calloc(9, sizeof *frame);
  if (frame == NULL) return CSPH_ERR_NOMEM;
  for (int a = 0; a < 3; a++) {
    frame[a] = f[a];
    frame[3 + a] = s[a];
    frame[6 + a] = n[a];
  }
  *state = frame;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  const double *frame = state;
  static const char *names[3] = {"fibre", "sheet", "sheet_normal"};
  for (int k = 0; k < 3; k++) {
    csph_view v;
    CSPH_TRY(ctx->api->field(ctx, names[k], CSPH_READ | CSPH_WRITE, &v));
    double *out = v.data;
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < v.n; i++)
      for (int a = 0; a < 3; a++) out[3 * i + a] = frame[3 * k + a];
  }
  return CSPH_OK;
}

static void destroy(void *state) { free(state); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/fibres_constant",
    .kind = CSPH_KIND_FIBRES,
    .summary = "Constant fibre frame (e.g. along a beam or slab)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
