/*
 * bc/displacement: prescribes a displacement u(t) = displacement * min(t / ramp, 1) on a set
 * (or a plane's particles), along the held directions; x = X + u, v = du/dt.
 */
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/bc.h"

typedef struct cfg {
  bc_select_cfg sel;
  double displacement[3], ramp;
} cfg;

static const csph_param params[] = {
    BC_SELECT_PARAMS(cfg, sel),
    CSPH_PARAM_VEC3_F("displacement", cfg, displacement, NULL, "m", 0, 0,
                      "Displacement reached at the end of the ramp.", CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL("ramp", cfg, ramp, "0 s", "s", 0, INFINITY,
                    "Time over which the displacement grows linearly from zero; 0: at once."),
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

typedef struct state {
  cfg c;
  bc_held held;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  s->held.ctx = ctx;
  *out = s;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  return bc_select(ctx, &s->c.sel, &s->held);
}

static int constrain(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *x, double *v,
                     double *a) {
  (void)ctx;
  double t = stage->t;
  const state *s = st;
  double f = 1, df = 0;
  if (s->c.ramp > 0 && t < s->c.ramp) {
    f = t > 0 ? t / s->c.ramp : 0;
    df = 1 / s->c.ramp;
  }
  double u[3], du[3];
  for (int q = 0; q < 3; q++) {
    u[q] = f * s->c.displacement[q];
    du[q] = df * s->c.displacement[q];
  }
  bc_impose(&s->held, u, du, x, v, a);
  return CSPH_OK;
}

static void destroy(void *st) {
  state *s = st;
  if (s) bc_held_free(&s->held);
  free(s);
}

static const csph_bc_fn fn = {NULL, constrain, NULL};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "bc/displacement",
    .kind = CSPH_KIND_BC,
    .summary = "Prescribes a ramped displacement on a set (or a plane's particles)",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
    .destroy = destroy,
    .iface_name = CSPH_BC_IFACE,
    .iface_version = CSPH_BC_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
