/*
 * Test inputs of the EP plug-in. Built twice:
 *   test/ep_initial   provides v_initial = c + g.X + X.H X / 2 + noise * uniform(-1, 1)
 *                     + amplitude cos(kx x) cos(ky y) cos(kz z) (k = `cosine`),
 *                     H symmetric with diagonal `hess_diag` and (xy, yz, xz) `hess_off`
 *                     (binary: 1 for that value > 0, else 0);
 *   test/fibre_twist  (FIBRE_TWIST) provides fibre = (cos k x, sin k x, 0), with its div D
 *                     known in closed form;
 *   test/fibre_tube   (FIBRE_TUBE) provides the helical fibres of a thick tube around the z
 *                     axis: fibre = cos a e_theta + sin a e_z, the helix angle a rotating
 *                     linearly in r from `angle_in` at r_in to `angle_out` at r_out.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>

typedef struct cfg {
  double c, g[3], hd[3], ho[3], noise, k, amplitude, kc[3];
  double r_in, r_out, angle_in, angle_out;
  int64_t seed, binary;
} cfg;

#if defined FIBRE_TUBE
static const csph_param params[] = {
    {"r_in", CSPH_P_REAL, offsetof(cfg, r_in), "0", "m", 0, 0, NULL, "inner radius"},
    {"r_out", CSPH_P_REAL, offsetof(cfg, r_out), "1", "m", 0, 0, NULL, "outer radius"},
    {"angle_in", CSPH_P_REAL, offsetof(cfg, angle_in), "0", "rad", 0, 0, NULL, "inner helix angle"},
    {"angle_out", CSPH_P_REAL, offsetof(cfg, angle_out), "0", "rad", 0, 0, NULL,
     "outer helix angle"},
    {NULL},
};
static const csph_field_spec provides[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "helical fibre of the tube"}, {NULL}};
#define NAME "test/fibre_tube"
#define OUT "fibre"
#elif defined FIBRE_TWIST
static const csph_param params[] = {
    {"k", CSPH_P_REAL, offsetof(cfg, k), "0", "1/m", 0, 0, NULL, "twist rate"},
    {NULL},
};
static const csph_field_spec provides[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "fibre (cos kx, sin kx, 0)"}, {NULL}};
#define NAME "test/fibre_twist"
#define OUT "fibre"
#else
static const csph_param params[] = {
    {"c", CSPH_P_REAL, offsetof(cfg, c), "0", NULL, 0, 0, NULL, "constant"},
    {"gradient", CSPH_P_VEC3, offsetof(cfg, g), "[0, 0, 0]", "1/m", 0, 0, NULL, "gradient"},
    {"hess_diag", CSPH_P_VEC3, offsetof(cfg, hd), "[0, 0, 0]", "1/m^2", 0, 0, NULL, "H diagonal"},
    {"hess_off", CSPH_P_VEC3, offsetof(cfg, ho), "[0, 0, 0]", "1/m^2", 0, 0, NULL,
     "H off-diagonal xy, yz, xz"},
    {"noise", CSPH_P_REAL, offsetof(cfg, noise), "0", NULL, 0, 0, NULL, "random amplitude"},
    {"seed", CSPH_P_INT, offsetof(cfg, seed), "1", NULL, 0, 1e9, NULL, "seed"},
    {"binary", CSPH_P_INT, offsetof(cfg, binary), "0", NULL, 0, 1, NULL, "1: v > 0 ? 1 : 0"},
    {"amplitude", CSPH_P_REAL, offsetof(cfg, amplitude), "0", NULL, 0, 0, NULL, "cosine amplitude"},
    {"cosine", CSPH_P_VEC3, offsetof(cfg, kc), "[0, 0, 0]", "1/m", 0, 0, NULL,
     "cosine wave numbers"},
    {NULL},
};
static const csph_field_spec provides[] = {
    {"v_initial", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "initial v"}, {NULL}};
#define NAME "test/ep_initial"
#define OUT "v_initial"
#endif

static const csph_field_spec requires[] = {{"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "X"}, {NULL}};

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  cfg *c = malloc(sizeof *c);
  if (c == NULL) return CSPH_ERR_NOMEM;
  *c = *(const cfg *)config;
  *out = c;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  const cfg *c = st;
  csph_view X, o;
  CSPH_TRY(ctx->api->field(ctx, "X", CSPH_READ, &X));
  CSPH_TRY(ctx->api->field(ctx, OUT, CSPH_READ | CSPH_WRITE, &o));
  const double *x = X.data;
  double *out = o.data;
  uint64_t r = (uint64_t)c->seed * 0x9E3779B97F4A7C15ull + 1;
  for (csph_index i = 0; i < o.n; i++) {
    const double *p = x + 3 * i;
#if defined FIBRE_TUBE
    double rad = hypot(p[0], p[1]), s = (rad - c->r_in) / (c->r_out - c->r_in);
    double a = c->angle_in + (c->angle_out - c->angle_in) * s;
    double et[2] = {-p[1] / rad, p[0] / rad};
    out[3 * i] = cos(a) * et[0];
    out[3 * i + 1] = cos(a) * et[1];
    out[3 * i + 2] = sin(a);
    (void)r;
#elif defined FIBRE_TWIST
    out[3 * i] = cos(c->k * p[0]);
    out[3 * i + 1] = sin(c->k * p[0]);
    out[3 * i + 2] = 0;
    (void)r;
#else
    double q = c->hd[0] * p[0] * p[0] + c->hd[1] * p[1] * p[1] + c->hd[2] * p[2] * p[2] +
               2 * (c->ho[0] * p[0] * p[1] + c->ho[1] * p[1] * p[2] + c->ho[2] * p[0] * p[2]);
    r ^= r << 13, r ^= r >> 7, r ^= r << 17;
    double u = 2.0 * (double)(r >> 11) / 9007199254740992.0 - 1.0;
    out[i] = c->c + c->g[0] * p[0] + c->g[1] * p[1] + c->g[2] * p[2] + 0.5 * q + c->noise * u +
             c->amplitude * cos(c->kc[0] * p[0]) * cos(c->kc[1] * p[1]) * cos(c->kc[2] * p[2]);
    if (c->binary) out[i] = out[i] > 0 ? 1 : 0;
#endif
  }
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = NAME,
    .kind = CSPH_KIND_OTHER,
    .summary = "EP test input",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
