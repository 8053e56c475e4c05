/*
 * bc/fixed: holds particles at their reference position, in every direction, along their
 * normal only (sliding), or along one axis. The particles: a set (base, x0, ...) or those
 * within a tolerance of a plane.
 */
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

#include "../common/bc.h"

typedef struct cfg {
  bc_select_cfg sel;
} cfg;

static const csph_param params[] = {
    BC_SELECT_PARAMS(cfg, sel),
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
  (void)stage;
  const double zero[3] = {0, 0, 0};
  bc_impose(&((state *)st)->held, zero, zero, x, v, a);
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  return ctx->api->metric(ctx, "held", (double)((state *)st)->held.n);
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
    .name = "bc/fixed",
    .kind = CSPH_KIND_BC,
    .summary = "Holds a set (or a plane's particles) fixed: all directions, the normal, or an axis",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
    .iface_name = CSPH_BC_IFACE,
    .iface_version = CSPH_BC_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
