/*
 * test/affine_motion: moves every particle along x(t) = X + (t / T) (G X + b), a motion
 * affine in X and linear in t, so that an interpolation exact for affine fields and linear
 * in time reproduces it exactly, for the tests of mech/point_tracks.
 */
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

#include "affine_motion.h"

typedef struct cfg {
  double T;
} cfg;

static const csph_param params[] = {
    {"T", CSPH_P_REAL, offsetof(cfg, T), "1 s", "s", 0, 1e9, NULL,
     "The time at which the motion reaches G X + b.", CSPH_PF_MIN_OPEN},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Current position."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  cfg *c = malloc(sizeof *c);
  if (c == NULL) return CSPH_ERR_NOMEM;
  *c = *(const cfg *)config;
  *out = c;
  return CSPH_OK;
}

static int move(csph_ctx *ctx, const cfg *c, double t) {
  csph_view Xv, xv;
  CSPH_TRY(ctx->api->field(ctx, "X", CSPH_READ, &Xv));
  CSPH_TRY(ctx->api->field(ctx, "x", CSPH_READ | CSPH_WRITE, &xv));
  const double *X = Xv.data;
  for (csph_index i = 0; i < Xv.n; i++)
    affine_motion(X + 3 * i, t / c->T, (double *)xv.data + 3 * i);
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) { return move(ctx, st, 0); }

static int step(csph_ctx *ctx, void *st, double t, double dt) { return move(ctx, st, t + dt); }

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/affine_motion",
    .kind = CSPH_KIND_OTHER,
    .summary = "x = X + (t/T)(G X + b), for the tracked-point tests",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
