/*
 * A boundary condition that acts once: at its first call it moves every particle to
 * x = c + R(angle about z) A (X - c) + random displacement, and gives it the velocity
 * spin x (x - c) + random velocity (c the centroid). Afterwards it holds nothing, so the
 * motion is free: for conservation, rotation and patch tests of the mechanics.
 */
#define _POSIX_C_SOURCE 200809L /* rand_r */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  double angle, spin, stretch[3], shear, noise_x, noise_v;
  int64_t seed;
} cfg;

static const csph_param params[] = {
    {"angle", CSPH_P_REAL, offsetof(cfg, angle), "0", "rad", 0, 0, NULL, "rigid rotation about z"},
    {"spin", CSPH_P_REAL, offsetof(cfg, spin), "0", "1/s", 0, 0, NULL, "angular velocity about z"},
    {"stretch", CSPH_P_VEC3, offsetof(cfg, stretch), "[1, 1, 1]", NULL, 0, 0, NULL,
     "diagonal of A"},
    {"shear", CSPH_P_REAL, offsetof(cfg, shear), "0", NULL, 0, 0, NULL, "A_xy"},
    {"noise_x", CSPH_P_REAL, offsetof(cfg, noise_x), "0", "m", 0, 0, NULL, "random displacement"},
    {"noise_v", CSPH_P_REAL, offsetof(cfg, noise_v), "0", "m/s", 0, 0, NULL, "random velocity"},
    {"seed", CSPH_P_INT, offsetof(cfg, seed), "1", NULL, 0, 1e9, NULL, "seed"},
    {NULL},
};

static const csph_field_spec requires[] = {{"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "X"},
                                           {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "V"},
                                           {NULL}};

typedef struct state {
  cfg c;
  const double *X, *V;
  csph_index n;
  int done;
  double p[3], l[3]; /* sum V v and sum V x x v right after the kick */
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "X", CSPH_READ, &v));
  s->X = v.data;
  s->n = v.n;
  CSPH_TRY(ctx->api->field(ctx, "volume", CSPH_READ, &v));
  s->V = v.data;
  return CSPH_OK;
}

static int constrain(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *x, double *v,
                     double *a) {
  (void)ctx;
  (void)stage;
  (void)a;
  state *s = st;
  if (s->done || x == NULL || v == NULL) return CSPH_OK;
  s->done = 1;
  const cfg *c = &s->c;
  double cen[3] = {0, 0, 0};
  for (csph_index i = 0; i < s->n; i++)
    for (int q = 0; q < 3; q++) cen[q] += s->X[3 * i + q] / s->n;
  unsigned seed = (unsigned)c->seed;
  double co = cos(c->angle), si = sin(c->angle);
  for (csph_index i = 0; i < s->n; i++) {
    const double *X = s->X + 3 * i;
    double d[3] = {X[0] - cen[0], X[1] - cen[1], X[2] - cen[2]};
    double ad[3] = {c->stretch[0] * d[0] + c->shear * d[1], c->stretch[1] * d[1],
                    c->stretch[2] * d[2]};
    double r[3] = {co * ad[0] - si * ad[1], si * ad[0] + co * ad[1], ad[2]};
    for (int q = 0; q < 3; q++) {
      x[3 * i + q] = cen[q] + r[q] + c->noise_x * (2.0 * rand_r(&seed) / RAND_MAX - 1);
    }
    double rr[3] = {x[3 * i] - cen[0], x[3 * i + 1] - cen[1], 0};
    v[3 * i] = -c->spin * rr[1] + c->noise_v * (2.0 * rand_r(&seed) / RAND_MAX - 1);
    v[3 * i + 1] = c->spin * rr[0] + c->noise_v * (2.0 * rand_r(&seed) / RAND_MAX - 1);
    v[3 * i + 2] = c->noise_v * (2.0 * rand_r(&seed) / RAND_MAX - 1);
    const double *xi = x + 3 * i, *vi = v + 3 * i;
    double Vi = s->V[i];
    for (int q = 0; q < 3; q++) s->p[q] += Vi * vi[q];
    s->l[0] += Vi * (xi[1] * vi[2] - xi[2] * vi[1]);
    s->l[1] += Vi * (xi[2] * vi[0] - xi[0] * vi[2]);
    s->l[2] += Vi * (xi[0] * vi[1] - xi[1] * vi[0]);
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  static const char *pn[3] = {"p.x", "p.y", "p.z"}, *ln[3] = {"l.x", "l.y", "l.z"};
  for (int q = 0; q < 3; q++) {
    CSPH_TRY(ctx->api->metric(ctx, pn[q], s->p[q]));
    CSPH_TRY(ctx->api->metric(ctx, ln[q], s->l[q]));
  }
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_bc_fn fn = {NULL, constrain, NULL};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/kick",
    .kind = CSPH_KIND_BC,
    .summary = "sets an initial state once",
    .version = "0",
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
