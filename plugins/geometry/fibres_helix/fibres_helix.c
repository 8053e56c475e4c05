/*
 * Rule-based fibres from the local frame of a ventricle geometry: with the transmural
 * coordinate t (0 endocardium, 1 epicardium), the circumferential unit vector e_circ and
 * the longitudinal one e_long (apex to base), the helix angle varies linearly through the
 * wall, alpha(t) = endo_angle + (epi_angle - endo_angle) t, and
 *   f0 = cos(alpha) e_circ + sin(alpha) e_long,
 *   s0 = the transmural direction e_circ x e_long (outwards), n0 = f0 x s0;
 * or, with `sheet: in_plane`, s0 = e_t x f0 in the wall's tangent plane across the fibre and
 * n0 = f0 x s0 = e_t transmural (the convention of Arostica et al. 2025, whose Holzapfel-Ogden
 * sheet term then stiffens the wall across the fibres within the wall).
 * geometry/fibres_helix defaults to +60 deg at the endocardium and -60 deg at the
 * epicardium (the thesis, after Greenbaum 1981). Built with LAND_P3 this source is
 * geometry/fibres_land_p3: alpha = 90 deg - 180 deg t, the fibres of Land et al. 2015
 * problem 3 (f = sin(alpha) e_u + cos(alpha) e_v with e_u = e_long, e_v = e_circ).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double endo_angle, epi_angle;
  double endo_transverse, epi_transverse;
  int in_plane; /* 0: s0 transmural, 1: s0 in the wall's plane across the fibre */
} cfg;

#ifdef LAND_P3
#define PLUGIN_NAME "geometry/fibres_land_p3"
#define PLUGIN_SUMMARY "Land et al. 2015 problem-3 fibres: helix angle 90 deg - 180 deg t"
#define PARAMS NULL
#else
#define PLUGIN_NAME "geometry/fibres_helix"
#define PLUGIN_SUMMARY "Rule-based helix fibres, angle linear in the transmural coordinate"
static const csph_param params[] = {
    CSPH_PARAM_REAL("endo_angle", cfg, endo_angle, "60 deg", "rad", -CSPH_PI, CSPH_PI,
                    "Helix angle at the endocardium (t = 0), from e_circ towards e_long."),
    CSPH_PARAM_REAL("epi_angle", cfg, epi_angle, "-60 deg", "rad", -CSPH_PI, CSPH_PI,
                    "Helix angle at the epicardium (t = 1)."),
    CSPH_PARAM_REAL(
        "endo_transverse", cfg, endo_transverse, "0 deg", "rad", -CSPH_PI / 2, CSPH_PI / 2,
        "Transverse angle at the endocardium: the fibre tilted from the wall's plane towards "
        "the outward normal e_t, f0 = cos(beta) f_helix + sin(beta) e_t."),
    CSPH_PARAM_REAL("epi_transverse", cfg, epi_transverse, "0 deg", "rad", -CSPH_PI / 2,
                    CSPH_PI / 2, "Transverse angle at the epicardium (linear in t between)."),
    CSPH_PARAM_CHOICE("sheet", cfg, in_plane, "transmural", "transmural|in_plane",
                      "transmural: s0 = e_t, the outward wall normal, and n0 = f0 x s0 in the "
                      "wall; in_plane: s0 = e_t x f0 in the wall across the fibre and n0 = e_t."),
    CSPH_PARAM_END,
};
#define PARAMS params
#endif

static const csph_field_spec provides[] = {
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction f0 (unit)."},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Sheet direction s0: transmural outwards, or in the wall across the fibre (`sheet`)."},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal n0 = f0 x s0."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Transmural coordinate t."},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Circumferential unit vector."},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Longitudinal unit vector."},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  (void)ctx;
  cfg *c = malloc(sizeof *c);
  if (c == NULL) return CSPH_ERR_NOMEM;
#ifdef LAND_P3
  (void)config;
  c->endo_angle = CSPH_PI / 2;
  c->epi_angle = -CSPH_PI / 2;
  c->endo_transverse = c->epi_transverse = 0;
  c->in_plane = 0;
#else
  *c = *(const cfg *)config;
#endif
  *state = c;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  const cfg *c = state;
  csph_view t, ec, el, f, s, n;
  CSPH_TRY(ctx->api->field(ctx, "transmural", CSPH_READ, &t));
  CSPH_TRY(ctx->api->field(ctx, "e_circ", CSPH_READ, &ec));
  CSPH_TRY(ctx->api->field(ctx, "e_long", CSPH_READ, &el));
  CSPH_TRY(ctx->api->field(ctx, "fibre", CSPH_READ | CSPH_WRITE, &f));
  CSPH_TRY(ctx->api->field(ctx, "sheet", CSPH_READ | CSPH_WRITE, &s));
  CSPH_TRY(ctx->api->field(ctx, "sheet_normal", CSPH_READ | CSPH_WRITE, &n));
  const double *T = t.data, *C = ec.data, *L = el.data;
  double *F = f.data, *S = s.data, *N = n.data;
  int bad = -1;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < f.n; i++) {
    const double *ci = C + 3 * i, *li = L + 3 * i;
    double alpha = c->endo_angle + (c->epi_angle - c->endo_angle) * T[i];
    double beta = c->endo_transverse + (c->epi_transverse - c->endo_transverse) * T[i];
    double fi[3], si[3];
    si[0] = ci[1] * li[2] - ci[2] * li[1];
    si[1] = ci[2] * li[0] - ci[0] * li[2];
    si[2] = ci[0] * li[1] - ci[1] * li[0];
    double mt = sqrt(si[0] * si[0] + si[1] * si[1] + si[2] * si[2]);
    for (int a = 0; a < 3; a++)
      fi[a] = cos(beta) * (cos(alpha) * ci[a] + sin(alpha) * li[a]) +
              (mt > 0 ? sin(beta) * si[a] / mt : 0);
    double d = fi[0] * si[0] + fi[1] * si[1] + fi[2] * si[2];
    for (int a = 0; a < 3; a++) si[a] -= d * fi[a];
    double mf = sqrt(fi[0] * fi[0] + fi[1] * fi[1] + fi[2] * fi[2]);
    double ms = sqrt(si[0] * si[0] + si[1] * si[1] + si[2] * si[2]);
    if (!(mf > 1e-9) || !(ms > 1e-9)) {
#pragma omp atomic write
      bad = i;
      continue;
    }
    for (int a = 0; a < 3; a++) {
      fi[a] /= mf;
      si[a] /= ms;
    }
    if (c->in_plane) { /* s0 = e_t x f0: then f0 x s0 = e_t */
      double et[3] = {si[0], si[1], si[2]};
      csph_v3_cross(et, fi, si);
    }
    for (int a = 0; a < 3; a++) {
      F[3 * i + a] = fi[a];
      S[3 * i + a] = si[a];
    }
    N[3 * i] = fi[1] * si[2] - fi[2] * si[1];
    N[3 * i + 1] = fi[2] * si[0] - fi[0] * si[2];
    N[3 * i + 2] = fi[0] * si[1] - fi[1] * si[0];
  }
  if (bad >= 0)
    return ctx->api->fail_at(ctx, CSPH_ERR_INPUT, bad, "check e_circ and e_long of the geometry",
                             "the local frame is degenerate (e_circ parallel to e_long)");
  return CSPH_OK;
}

static void destroy(void *state) { free(state); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = PLUGIN_NAME,
    .kind = CSPH_KIND_FIBRES,
    .summary = PLUGIN_SUMMARY,
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = PARAMS,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
