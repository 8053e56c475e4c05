/*
 * circulation/prescribed: the pressure of a cavity as a function of time only, from a time
 * curve (a ramp, a CSV table, or the pressure ODE of the Arostica et al. 2025 benchmark).
 * It provides `<cavity>.pressure` and implements csph_pressure, so that the cavity asks it
 * at every integrator stage; dp/dV = dp/dQ = 0.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/curve.h"

typedef struct cfg {
  const char *cavity;
  curve_cfg curve;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING_F("cavity", cfg, cavity, NULL,
                        "The cavity instance (mech/cavity) whose pressure this is, e.g. lv.",
                        CSPH_PF_REQUIRED),
    CURVE_PARAMS(cfg, curve, "pressure", "Pa", "0 Pa",
                 "ramp: the pressure reached after the ramp; arostica_pressure: the scale of "
                 "its max(b, 0) term (16 kPa in the benchmark)."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{cavity}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Pressure in the cavity, at the end of each step."},
    {NULL},
};

typedef struct state {
  curve curve;
  const char *cavity;
  double *p;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->cavity = ((const cfg *)config)->cavity;
  return curve_init(ctx, &((const cfg *)config)->curve, "pressure", &s->curve);
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  s->p = csph_field_data(ctx, "{cavity}.pressure", 1, &rc);
  if (rc != CSPH_OK) return rc;
  return curve_eval(ctx, &s->curve, 0, s->p);
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  return curve_eval(ctx, &s->curve, t + dt, s->p);
}

static int pressure(csph_ctx *ctx, void *st, const char *cavity, double t, double V, double Q,
                    double *p, double *dpdV, double *dpdQ) {
  (void)V;
  (void)Q;
  const state *s = st;
  if (strcmp(cavity, s->cavity) != 0)
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "asked for cavity '%s', but it serves '%s'",
                           cavity, s->cavity);
  if (dpdV) *dpdV = 0;
  if (dpdQ) *dpdQ = 0;
  return curve_eval(ctx, &s->curve, t, p);
}

static void destroy(void *st) {
  state *s = st;
  if (s) curve_free(&s->curve);
  free(s);
}

static const csph_pressure_fn fn = {pressure};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "circulation/prescribed",
    .kind = CSPH_KIND_CIRCULATION,
    .summary = "A cavity's pressure from a time curve (ramp, table, or the Arostica et al. 2025 "
               "ODE)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .destroy = destroy,
    .iface_name = CSPH_PRESSURE_IFACE,
    .iface_version = CSPH_PRESSURE_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
