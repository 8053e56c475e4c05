/*
 * A stand-in for a mechanics that prescribes the fibre strain: e1D(t) = e0 + rate *
 * clamp(t - start, 0, duration) at every particle. It drives the provider of sigma_1D
 * through its csph_active interface as a mechanics does, so that a sarcomere can be tested on
 * its own (isometric twitches, releases at a set velocity): scheme implicit as a static
 * solve (an implicit stage at mid-step, then the commit of the implicit step), or rk4 as an
 * explicit mechanics (the state integrated by RK4 through `rates`).
 */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double e0, rate, start, duration;
  int rk4;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL("e0", cfg, e0, "0", NULL, -0.4, 1, "the strain before the ramp"),
    CSPH_PARAM_REAL("rate", cfg, rate, "0 1/s", "1/s", -100, 100, "de1D/dt during the ramp"),
    CSPH_PARAM_REAL("start", cfg, start, "0 s", "s", 0, INFINITY, "the ramp's start"),
    CSPH_PARAM_REAL("duration", cfg, duration, "0 s", "s", 0, INFINITY, "the ramp's length"),
    CSPH_PARAM_CHOICE("scheme", cfg, rk4, "implicit", "implicit|rk4", "how to drive it"),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"e_fibre", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "the prescribed fibre strain"},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa", "the active stress"},
    {NULL},
};

typedef struct state {
  cfg c;
  csph_index n;
  double *e, *rate, *sig;
  double *y, *y0, *k, *ky; /* rk4 */
  size_t m;
  csph_instance_view active;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

static void strain(const state *s, double t, double *e, double *rate) {
  double since = t - s->c.start;
  int on = since > 0 && since < s->c.duration;
  if (since < 0) since = 0;
  if (since > s->c.duration) since = s->c.duration;
  for (csph_index i = 0; i < s->n; i++) {
    e[i] = s->c.e0 + s->c.rate * since;
    rate[i] = on ? s->c.rate : 0;
  }
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "e_fibre", CSPH_WRITE, &v));
  s->e = v.data;
  s->n = v.n;
  s->rate = calloc((size_t)s->n + 1, sizeof *s->rate);
  s->sig = calloc((size_t)s->n + 1, sizeof *s->sig);
  if (!s->rate || !s->sig) return CSPH_ERR_NOMEM;
  CSPH_TRY(ctx->api->provider(ctx, "sigma_1D", CSPH_ACTIVE_IFACE, CSPH_ACTIVE_IFACE_VERSION,
                              &s->active));
  if (s->active.iface == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "sigma_1D's provider has no csph_active");
  const csph_active_fn *fn = s->active.iface;
  s->m = (size_t)s->n * (size_t)fn->n_state;
  double **arrays[] = {&s->y, &s->y0, &s->k, &s->ky};
  for (int q = 0; q < 4; q++)
    if ((*arrays[q] = calloc(s->m + 1, sizeof(double))) == NULL) return CSPH_ERR_NOMEM;
  strain(s, 0, s->e, s->rate);
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)ctx;
  state *s = st;
  const csph_active_fn *fn = s->active.iface;
  void *ps = s->active.state;
  csph_ctx *pc = s->active.ctx;
  if (!s->c.rk4) {
    strain(s, t + 0.5 * dt, s->e, s->rate);
    CSPH_TRY(fn->implicit(pc, ps, t + 0.5 * dt, s->n, s->e, s->rate, s->sig, NULL));
    strain(s, t + dt, s->e, s->rate);
    return fn->commit(pc, ps, t + dt, s->n, s->e, s->rate, NULL);
  }
  double tc;
  memcpy(s->y0, fn->state(ps, &tc), sizeof(double) * s->m);
  static const double at[4] = {0, 0.5, 0.5, 1}, w[4] = {1, 2, 2, 1};
  memcpy(s->y, s->y0, sizeof(double) * s->m);
  for (int k = 0; k < 4; k++) {
    strain(s, t + at[k] * dt, s->e, s->rate);
    CSPH_TRY(fn->rates(pc, ps, t + at[k] * dt, s->n, s->e, s->rate, s->y, s->sig, s->k, NULL,
                       NULL));
    for (size_t q = 0; q < s->m; q++) {
      s->ky[q] = (k ? s->ky[q] : 0) + w[k] * s->k[q];
      s->y[q] = k < 3 ? s->y0[q] + at[k + 1] * dt * s->k[q] : s->y0[q] + dt / 6 * s->ky[q];
    }
  }
  strain(s, t + dt, s->e, s->rate);
  return fn->commit(pc, ps, t + dt, s->n, s->e, s->rate, s->y);
}

static void destroy(void *st) {
  state *s = st;
  if (s) {
    free(s->rate);
    free(s->sig);
    free(s->y);
    free(s->y0);
    free(s->k);
    free(s->ky);
  }
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/fibre_driver",
    .kind = CSPH_KIND_OTHER,
    .summary = "prescribes the fibre strain and drives a csph_active provider",
    .version = "0",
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
