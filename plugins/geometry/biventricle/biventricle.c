/*
 * A simple analytic biventricular geometry: the LV is the truncated-ellipsoid shell of
 * geometry/land_ellipsoid (axis z, apex at -z), and the RV a second, wider and shorter shell
 * whose axis is shifted by rv_offset along +x, so that its cavity is the crescent between its
 * own endocardium and the LV's epicardium (the septum is the LV's wall). Both are cut by the
 * same base plane z = base_z. MODEL.md section 8 gives the shells' map.
 *
 * Both shells are filled as land_ellipsoid's lattice (common/shell.h): layers through the wall,
 * exact cell volumes, surface normals and areas. The LV is kept whole. An RV particle is kept
 * when it lies outside the LV's epicardium by more than `junction_gap` spacings (the RV wall
 * joins the LV there; nearer, the two lattices would overlap); the surface area of those left
 * out outside the LV goes to their nearest kept neighbour on the same surface. The sets:
 *   lv_endo   the LV's inner layer;
 *   rv_endo   the RV's inner layer, and the LV's outer layer inside the RV's endocardial
 *             spheroid (the septum's RV side): together the RV cavity's wall;
 *   epi       the LV's outer layer outside the RV's epicardial spheroid, and the RV's outer
 *             layer;
 *   base      both base rings (the plane z = base_z); apex: the LV's apex;
 *   lv, rv    the particles of each shell (plain sets, for regions).
 * The LV's outer layer between the RV's two spheroids lies under the RV wall's junction and is
 * on no surface. transmural, e_circ and e_long are each shell's own, so that a fibre rule
 * (fibres_helix) runs from each endocardium to its epicardium; the septum is the LV's.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"
#include "../common/shell.h"

typedef struct cfg {
  double lv[4], rv[4]; /* endo short, endo long, epi short, epi long */
  double offset, base_z, resolution, gap;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("lv_endo_short", cfg, lv[0], "24.5 mm", "m", 0, INFINITY,
                      "LV endocardial short radius (the defaults: lv_beat's LV, Land et al. 2015 "
                      "scaled by 3.5).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("lv_endo_long", cfg, lv[1], "59.5 mm", "m", 0, INFINITY,
                      "LV endocardial long radius.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("lv_epi_short", cfg, lv[2], "35 mm", "m", 0, INFINITY,
                      "LV epicardial short radius.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("lv_epi_long", cfg, lv[3], "70 mm", "m", 0, INFINITY,
                      "LV epicardial long radius.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("rv_endo_short", cfg, rv[0], "40 mm", "m", 0, INFINITY,
                      "RV endocardial short radius, about the RV's own axis.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("rv_endo_long", cfg, rv[1], "55 mm", "m", 0, INFINITY,
                      "RV endocardial long radius (shorter than the LV's: the RV ends above "
                      "the apex).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("rv_epi_short", cfg, rv[2], "44 mm", "m", 0, INFINITY,
                      "RV epicardial short radius (the free wall is rv_epi_short - "
                      "rv_endo_short thick, 4 mm by default).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("rv_epi_long", cfg, rv[3], "59 mm", "m", 0, INFINITY,
                      "RV epicardial long radius.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("rv_offset", cfg, offset, "25 mm", "m", 0, INFINITY,
                    "Distance of the RV's axis from the LV's, along +x."),
    CSPH_PARAM_REAL("base_z", cfg, base_z, "17.5 mm", "m", -INFINITY, INFINITY,
                    "Height of the base plane that truncates both shells."),
    CSPH_PARAM_REAL_F("resolution", cfg, resolution, "5 mm", "m", 0, INFINITY, "Particle spacing.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("junction_gap", cfg, gap, "0.5", NULL, 0, 2,
                    "RV particles nearer the LV's epicardium than this many spacings are left "
                    "out, so that the two lattices do not overlap where the RV wall joins the "
                    "LV."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Transmural coordinate t of the particle's own shell: 0 at its endocardium, 1 at its "
     "epicardium.",
     CSPH_FF_OPTIONAL},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Circumferential unit vector of its shell.",
     CSPH_FF_OPTIONAL},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Longitudinal unit vector of its shell, apex to base.", CSPH_FF_OPTIONAL},
    {NULL},
};

/* A surface cell of an RV particle left out at the junction, outside the LV. */
typedef struct lost_cell {
  double x[3], area;
  int surface; /* 0 rv_endo, 1 epi, 2 base */
} lost_cell;

typedef struct state {
  geo_cloud cloud;
  geo_shell lv, rv;
  double gap;      /* m */
  csph_index n_lv; /* the RV's particles come after the LV's */
  lost_cell *lost; /* for the areas they leave behind */
  csph_index n_lost, cap_lost;
  double exact_volume, exact_lv, exact_rv;
} state;

static const char *const surface_set[3] = {"rv_endo", "epi", "base"};

/* The spheroid (x - c)^2 / a^2 + ... = 1 of a shell's layer t: F = 1 on it, and an estimate of
   the signed distance to it (F - 1) / |grad F| (positive outside). */
static double spheroid_distance(const geo_shell *s, double t, const double x[3], double *F) {
  double a = geo_shell_rs(s, t), c = geo_shell_rl(s, t);
  double d[3] = {x[0] - s->centre[0], x[1] - s->centre[1], x[2] - s->centre[2]};
  double g[3] = {2 * d[0] / (a * a), 2 * d[1] / (a * a), 2 * d[2] / (c * c)};
  *F = (d[0] * d[0] + d[1] * d[1]) / (a * a) + d[2] * d[2] / (c * c);
  return (*F - 1) / fmax(csph_v3_norm(g), 1e-300);
}

static csph_index push(geo_cloud *c, const geo_shell_point *p, const char *shell) {
  csph_index i = geo_shell_push(c, p);
  if (i < 0) return -1;
  if (geo_tag(c, shell, i, NULL, 0)) return -1;
  if ((p->on & GEO_SHELL_BASE) && geo_tag(c, "base", i, p->normal[2], p->area[2])) return -1;
  return i;
}

static int push_lv(void *ud, const geo_shell_point *p) {
  state *st = ud;
  geo_cloud *c = &st->cloud;
  csph_index i = push(c, p, "lv");
  if (i < 0) return -1;
  if ((p->on & GEO_SHELL_ENDO) && geo_tag(c, "lv_endo", i, p->normal[0], p->area[0])) return -1;
  if (p->on & GEO_SHELL_EPI) {
    double F0, F1;
    spheroid_distance(&st->rv, 0, p->x, &F0);
    spheroid_distance(&st->rv, 1, p->x, &F1);
    const char *set = F0 < 1 ? "rv_endo" : F1 > 1 ? "epi" : NULL; /* else: under the junction */
    if (set && geo_tag(c, set, i, p->normal[1], p->area[1])) return -1;
  }
  if ((p->on & GEO_SHELL_APEX) && geo_tag(c, "apex", i, NULL, 0)) return -1;
  return 0;
}

static int push_rv(void *ud, const geo_shell_point *p) {
  state *st = ud;
  geo_cloud *c = &st->cloud;
  double F;
  if (spheroid_distance(&st->lv, 1, p->x, &F) < st->gap) { /* in or next to the LV */
    for (int k = 0; k < 3 && F > 1; k++) { /* outside it: its surface cells are the RV's */
      if (!(p->on & (k == 0 ? GEO_SHELL_ENDO : k == 1 ? GEO_SHELL_EPI : GEO_SHELL_BASE))) continue;
      if (st->n_lost == st->cap_lost) {
        csph_index nc = st->cap_lost ? 2 * st->cap_lost : 256;
        lost_cell *nl = realloc(st->lost, sizeof *nl * (size_t)nc);
        if (nl == NULL) return -1;
        st->lost = nl;
        st->cap_lost = nc;
      }
      lost_cell *l = &st->lost[st->n_lost++];
      memcpy(l->x, p->x, sizeof l->x);
      l->area = p->area[k];
      l->surface = k;
    }
    return 0;
  }
  csph_index i = push(c, p, "rv");
  if (i < 0) return -1;
  if ((p->on & GEO_SHELL_ENDO) && geo_tag(c, "rv_endo", i, p->normal[0], p->area[0])) return -1;
  if ((p->on & GEO_SHELL_EPI) && geo_tag(c, "epi", i, p->normal[1], p->area[1])) return -1;
  return 0;
}

/* The surface cells of the RV particles left out beside the LV go to the nearest kept RV
   particle of the same surface, so that the RV's surfaces keep their area where the RV wall
   joins the LV (the cavity's volume, a sum of x . N A, would lose a strip along the junction:
   7% at 5 mm). That neighbour lies on the same spheroid, a spacing or so away: its normal
   differs by about a spacing over the radius. */
static void reassign_lost(state *st) {
  for (csph_index q = 0; q < st->n_lost; q++) {
    const lost_cell *l = &st->lost[q];
    geo_set *set = geo_find_set(&st->cloud, surface_set[l->surface]);
    csph_index best = -1;
    double best_d2 = INFINITY;
    for (csph_index k = 0; set && k < set->n; k++) {
      if (set->idx[k] < st->n_lv) continue;
      const double *x = st->cloud.X + 3 * set->idx[k];
      double d2 = 0;
      for (int a = 0; a < 3; a++) d2 += (x[a] - l->x[a]) * (x[a] - l->x[a]);
      if (d2 < best_d2) best_d2 = d2, best = k;
    }
    if (best >= 0) set->area[best] += l->area;
  }
}

/* ---- exact volumes ------------------------------------------------------------------- */

/* Radius at height z of a shell's layer t (0 outside its z range), z from the centre. */
static double section(const geo_shell *s, double t, double z) {
  double a = geo_shell_rs(s, t), c = geo_shell_rl(s, t), q = 1 - z * z / (c * c);
  return q > 0 ? a * sqrt(q) : 0;
}

/* Area of the intersection of two discs of radii r and R whose centres are d apart. */
static double lens(double r, double R, double d) {
  if (r <= 0 || R <= 0 || d >= r + R) return 0;
  if (d <= fabs(R - r)) return CSPH_PI * fmin(r, R) * fmin(r, R);
  double a = acos((d * d + r * r - R * R) / (2 * d * r));
  double b = acos((d * d + R * R - r * r) / (2 * d * R));
  return r * r * (a - sin(2 * a) / 2) + R * R * (b - sin(2 * b) / 2);
}

/* The RV's layer t, section by section, outside the LV's epicardium, up to the base: the
   crescent's area integrated over z (Gauss-Legendre on 400 panels). */
static double rv_outside_lv(const state *st, double t) {
  static const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                               0.8611363115940526};
  static const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                               0.3478548451374538};
  const geo_shell *rv = &st->rv, *lv = &st->lv;
  double z0 = -geo_shell_rl(rv, t), z1 = rv->zb, sum = 0;
  const int panels = 400;
  for (int k = 0; k < panels; k++)
    for (int g = 0; g < 4; g++) {
      double z = z0 + (z1 - z0) * (k + 0.5 + 0.5 * gx[g]) / panels;
      double r = section(rv, t, z), R = section(lv, 1, z);
      sum += gw[g] * 0.5 * (CSPH_PI * r * r - lens(r, R, rv->centre[0]));
    }
  return sum * (z1 - z0) / panels;
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  state *st = calloc(1, sizeof *st);
  if (st == NULL) return CSPH_ERR_NOMEM;
  *out = st;
  geo_shell lv = {c->lv[0], c->lv[1], c->lv[2], c->lv[3], c->base_z, 0, 0, 0, {0, 0, 0}};
  geo_shell rv = {c->rv[0], c->rv[1], c->rv[2], c->rv[3], c->base_z, 0, 0, 0, {c->offset, 0, 0}};
  const geo_shell *sh[2] = {&lv, &rv};
  for (int k = 0; k < 2; k++) {
    const char *v = k ? "rv" : "lv";
    if (!(sh[k]->rs1 > sh[k]->rs0) || !(sh[k]->rl1 > sh[k]->rl0))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "the %s's epicardium must enclose its endocardium: %s_epi_short > "
                             "%s_endo_short and %s_epi_long > %s_endo_long",
                             v, v, v, v, v);
    if (!(c->base_z > -sh[k]->rl0 && c->base_z < sh[k]->rl0))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "base_z = %g m must cut the %s's endocardium: -%s_endo_long < base_z "
                             "< %s_endo_long",
                             c->base_z, v, v, v);
  }
  /* The RV's cavity must be a crescent outside the LV: its endocardium reaches beyond the
     LV's epicardium on the far side, and the LV's axis stays outside the RV's cavity. */
  if (!(rv.centre[0] + rv.rs0 > lv.rs1) || !(rv.centre[0] - rv.rs0 < lv.rs1))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the RV's endocardium (rv_offset %g m, rv_endo_short %g m) must cross "
                           "the LV's epicardium (lv_epi_short %g m) on the x axis: rv_offset - "
                           "rv_endo_short < lv_epi_short < rv_offset + rv_endo_short",
                           c->offset, rv.rs0, lv.rs1);
  double n_est = (geo_cap_volume(lv.rs1, lv.rl1, lv.zb) + geo_cap_volume(rv.rs1, rv.rl1, rv.zb)) /
                 (c->resolution * c->resolution * c->resolution);
  if (n_est > 5e8)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "resolution %g m would make about %.3g particles",
                           c->resolution, n_est);
  st->lv = lv;
  st->rv = rv;
  st->gap = c->gap * c->resolution;
  st->exact_lv = geo_cap_volume(lv.rs0, lv.rl0, lv.zb);
  st->exact_rv = rv_outside_lv(st, 0);
  st->exact_volume =
      geo_cap_volume(lv.rs1, lv.rl1, lv.zb) - st->exact_lv + rv_outside_lv(st, 1) - st->exact_rv;
  st->cloud.has = GEO_TRANSMURAL | GEO_FRAME;
  int rc = geo_shell_lattice(&st->lv, c->resolution, push_lv, st);
  st->n_lv = st->cloud.n;
  if (rc == 0) rc = geo_shell_lattice(&st->rv, c->resolution, push_rv, st);
  if (rc != 0) return ctx->api->error(ctx, CSPH_ERR_NOMEM, "cannot fill the biventricle");
  reassign_lost(st);
  free(st->lost);
  st->lost = NULL;
  return ctx->api->particles_add(ctx, st->cloud.n);
}

static int init(csph_ctx *ctx, void *state_) {
  state *st = state_;
  return geo_write(ctx, &st->cloud);
}

static int finalize(csph_ctx *ctx, void *state_) {
  state *st = state_;
  CSPH_TRY(geo_metrics(ctx, &st->cloud, NULL, 0, NULL));
  CSPH_TRY(ctx->api->metric(ctx, "volume_exact", st->exact_volume));
  CSPH_TRY(ctx->api->metric(ctx, "lv_cavity_volume_exact", st->exact_lv));
  CSPH_TRY(ctx->api->metric(ctx, "rv_cavity_volume_exact", st->exact_rv));
  return CSPH_OK;
}

static void destroy(void *state_) {
  state *st = state_;
  if (st == NULL) return;
  free(st->lost);
  geo_free(&st->cloud);
  free(st);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/biventricle",
    .kind = CSPH_KIND_GEOMETRY,
    .summary = "Analytic biventricle: the LV's truncated ellipsoid and an RV shell beside it; "
               "sets lv_endo, rv_endo, epi, base, apex, lv, rv",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
