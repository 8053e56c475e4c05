/*
 * sarcomere/prescribed: a prescribed active fibre stress sigma_1D (the second Piola-Kirchhoff
 * stress along the fibre, S_act = sigma_1D f0 (x) f0), the same at every particle, following
 * a time curve: a ramp to a tension Ta (Land et al. 2015 problem 3: Ta = 60 kPa, ramped with
 * the pressure), a CSV table, or the active-tension ODE of the Arostica et al. 2025
 * benchmark. It has no state of its own: the mechanics reads its field after each step.
 * A sarcomere model (sarcomere/bestel_clement_sorine) makes the stress follow the tissue.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/curve.h"

typedef struct cfg {
  curve_cfg curve;
} cfg;

static const csph_param params[] = {
    CURVE_PARAMS(cfg, curve, "tension", "Pa", "0 Pa",
                 "ramp: the tension Ta reached after the ramp; arostica_active: sigma0 (150 kPa "
                 "in the benchmark)."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa",
     "Active second Piola-Kirchhoff stress along the fibre, at the end of each step."},
    {NULL},
};

typedef struct state {
  curve curve;
  double *sigma;
  csph_index n;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  return curve_init(ctx, &((const cfg *)config)->curve, "tension", &s->curve);
}

static int fill(csph_ctx *ctx, state *s, double t) {
  double sg;
  CSPH_TRY(curve_eval(ctx, &s->curve, t, &sg));
  for (csph_index i = 0; i < s->n; i++) s->sigma[i] = sg;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "sigma_1D", CSPH_READ | CSPH_WRITE, &v));
  s->sigma = v.data;
  s->n = v.n;
  return fill(ctx, s, 0);
}

/* The stress the mechanics uses over [t, t + dt] is the value at the step's end. */
static int step(csph_ctx *ctx, void *st, double t, double dt) { return fill(ctx, st, t + dt); }

static void destroy(void *st) {
  state *s = st;
  if (s) curve_free(&s->curve);
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "sarcomere/prescribed",
    .kind = CSPH_KIND_SARCOMERE,
    .summary = "Prescribed active fibre stress sigma_1D from a time curve (ramp, table, or the "
               "Arostica et al. 2025 ODE)",
    .version = "1.1",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
