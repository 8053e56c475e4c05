/*
 * A stand-in for a cavity whose volume follows a prescribed outflow q(t) = q_mean + q_amp
 * sin(2 pi f (t - start)) between `start` and `stop` (0 outside): it provides
 * `<instance>.volume` and `<instance>.flow` (= -q), so that a circulation model can be tested
 * against the analytic response of its arteries. It asks the pressure provider at the end of
 * each step, as a cavity's last stage does, and reports the largest pressure it was given.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double V0, q_mean, q_amp, f, start, stop;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL("V0", cfg, V0, "100 mL", "m^3", 0, INFINITY, "initial volume"),
    CSPH_PARAM_REAL("q_mean", cfg, q_mean, "0 mL/s", "m^3/s", -INFINITY, INFINITY, "mean outflow"),
    CSPH_PARAM_REAL("q_amp", cfg, q_amp, "0 mL/s", "m^3/s", -INFINITY, INFINITY, "its amplitude"),
    CSPH_PARAM_REAL("f", cfg, f, "1 1/s", "1/s", 0, INFINITY, "its frequency"),
    CSPH_PARAM_REAL("start", cfg, start, "0 s", "s", 0, INFINITY, "outflow from"),
    CSPH_PARAM_REAL("stop", cfg, stop, "1e9 s", "s", 0, INFINITY, "outflow until"),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{instance}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "volume"},
    {"{instance}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s", "dV/dt"},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"{instance}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "pressure", CSPH_FF_OPTIONAL},
    {NULL},
};

typedef struct state {
  cfg c;
  const char *name;
  double *V, *Q;
  csph_instance_view provider;
  double p_max;
} state;

/* The outflow and the volume that has left by time t. */
static double outflow(const cfg *c, double t, double *left) {
  double a = fmin(fmax(t, c->start), c->stop) - c->start, w = 2 * CSPH_PI * c->f;
  *left = c->q_mean * a + (w > 0 ? c->q_amp * (1 - cos(w * a)) / w : 0);
  return t >= c->start && t < c->stop ? c->q_mean + c->q_amp * sin(w * (t - c->start)) : 0;
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  csph_instance_view self;
  CSPH_TRY(ctx->api->self(ctx, &self));
  s->name = self.name;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  s->V = csph_field_data(ctx, "{instance}.volume", 1, &rc);
  s->Q = csph_field_data(ctx, "{instance}.flow", 1, &rc);
  if (rc != CSPH_OK) return rc;
  double left;
  *s->Q = -outflow(&s->c, 0, &left);
  *s->V = s->c.V0 - left;
  s->p_max = -INFINITY;
  return ctx->api->provider(ctx, "{instance}.pressure", CSPH_PRESSURE_IFACE,
                            CSPH_PRESSURE_IFACE_VERSION, &s->provider);
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)ctx;
  state *s = st;
  double left;
  *s->Q = -outflow(&s->c, t + dt, &left);
  *s->V = s->c.V0 - left;
  if (s->provider.iface) {
    const csph_pressure_fn *fn = s->provider.iface;
    double p;
    CSPH_TRY(fn->pressure(s->provider.ctx, s->provider.state, s->name, t + dt, *s->V, *s->Q, &p,
                          NULL, NULL));
    s->p_max = fmax(s->p_max, p);
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  return ctx->api->metric(ctx, "p_max", ((state *)st)->p_max);
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/cavity_driver",
    .kind = CSPH_KIND_OTHER,
    .summary = "a cavity with a prescribed outflow",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
