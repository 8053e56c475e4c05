/*
 * The truncated ellipsoid of Land et al. 2015 (problems 2 and 3), MODEL.md section 8:
 *   x = rs(t) sin u cos v,  y = rs(t) sin u sin v,  z = rl(t) cos u,   v in [-pi, pi],
 *   rs(t) = rs_endo + (rs_epi - rs_endo) t,  rl(t) likewise,  t in [0, 1] transmural,
 *   u from -pi (apex) up to the base plane z = base_z.
 * Land's values (mm): rs 7 -> 10, rl 17 -> 20, base at z = 5. `scale` multiplies every
 * length, so a realistic-size ventricle is the same plug-in. The base may instead be cut at
 * the angles u = base_angle_endo on the endocardium and base_angle_epi on the epicardium,
 * linear in t (the monoventricle of Arostica et al. 2025: -acos(5/17) and -acos(5/20) on
 * 25/90 and 35/97 mm radii), a ruled, not planar, base; lattice fill only. long_axis: x
 * turns the whole cloud so that the long axis is x (apex at -x): global (x, y, z) = local (z, x,
 * y).
 *
 * lattice: layers t = l/Nt; on each layer, rings equally spaced in meridional arc length
 *   s (normalised to [0, 1]) and about 2 pi rho / resolution particles per ring (one at
 *   the apex). Each particle owns the cell [t +- dt/2] x [s +- ds/2] x [v +- pi/n];
 *   volumes and surface areas are Gauss quadratures of the exact map over that cell, so
 *   they partition the wall and its surfaces.
 * random: the thesis' method -- uniform random points in the bounding box at density
 *   1/resolution^3, kept when inside the wall; volumes and surface areas are the exact
 *   totals shared equally; surface sets are the particles within one resolution of the
 *   surface, with the exact normal of the surface point of the same (u, v).
 * blue_noise: the wall's volume / resolution^3 random points relaxed by a short-range
 *   repulsion (geometry/common/scatter.h), with Voronoi volumes; surface sets as random's,
 *   within 3/4 resolution.
 *
 * Sets: endo, epi, base (with outward normals and areas), apex (the particles on, or
 * within one resolution of, the long axis at the apex). On demand: transmural (t),
 * e_circ = d x/d v and e_long = d x/d u, normalised (the Land problem-3 fibre basis).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"
#include "../common/scatter.h"
#include "../common/shell.h"

typedef struct cfg {
  double scale, endo_short, endo_long, epi_short, epi_long, base_z, resolution;
  double angle_endo, angle_epi;
  int fill, axis;
  int64_t seed;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("scale", cfg, scale, "1", NULL, 0, 1e3,
                      "Multiplies every length of the shape (not the resolution).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("endo_short", cfg, endo_short, "7 mm", "m", 0, INFINITY,
                      "Endocardial short radius rs at t = 0.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("endo_long", cfg, endo_long, "17 mm", "m", 0, INFINITY,
                      "Endocardial long radius rl at t = 0.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("epi_short", cfg, epi_short, "10 mm", "m", 0, INFINITY,
                      "Epicardial short radius at t = 1.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("epi_long", cfg, epi_long, "20 mm", "m", 0, INFINITY,
                      "Epicardial long radius at t = 1.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("base_z", cfg, base_z, "5 mm", "m", 0, 0,
                    "Height of the base plane that truncates the ellipsoids."),
    CSPH_PARAM_REAL_F("resolution", cfg, resolution, "1 mm", "m", 0, INFINITY,
                      "Particle spacing (after scaling).", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE(
        "fill", cfg, fill, "lattice", "lattice|random|blue_noise",
        "lattice: layered, lattice-like cloud; random: the thesis' random cloud; blue_noise: "
        "that cloud relaxed by a short-range repulsion (Voronoi volumes)."),
    CSPH_PARAM_INT("seed", cfg, seed, "1", 0, 9.2e18, "Seed of the random fill."),
    CSPH_PARAM_REAL("base_angle_endo", cfg, angle_endo, "0 rad", "rad", -CSPH_PI, 0,
                    "With base_angle_epi: cut the base at this ellipsoidal angle u on the "
                    "endocardium (u = -pi at the apex) instead of the plane base_z."),
    CSPH_PARAM_REAL("base_angle_epi", cfg, angle_epi, "0 rad", "rad", -CSPH_PI, 0,
                    "The cut's angle on the epicardium; between them it is linear in t."),
    CSPH_PARAM_CHOICE("long_axis", cfg, axis, "z", "z|x",
                      "The long axis, apex at its negative end: z (Land), or x (Arostica et al. "
                      "2025: global (x, y, z) = local (z, x, y))."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Transmural coordinate t: 0 at the endocardium, 1 at the epicardium.", CSPH_FF_OPTIONAL},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Circumferential unit vector (d x/d v normalised).", CSPH_FF_OPTIONAL},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Longitudinal unit vector, apex to base (d x/d u normalised).", CSPH_FF_OPTIONAL},
    GEO_WALL_FIELDS, /* NaN with a base cut at angles or long_axis x */
    {NULL},
};

enum { FILL_LATTICE = 0, FILL_RANDOM = 1, FILL_BLUE_NOISE = 2 };

typedef struct state {
  geo_cloud cloud;
  geo_shell sh;
  double exact_volume, exact_cavity, exact_area[3]; /* endo, epi, base */
} state;

static void push_frame(geo_cloud *c, csph_index i, const geo_shell *s, double t, double u,
                       double v) {
  c->transmural[i] = t;
  geo_shell_frame(s, t, u, v, c->e_circ + 3 * i, c->e_long + 3 * i);
}

/* ---- fills ------------------------------------------------------------------------- */

static int push_lattice(void *ud, const geo_shell_point *p) {
  geo_cloud *c = ud;
  csph_index i = geo_shell_push(c, p);
  if (i < 0) return -1;
  if ((p->on & GEO_SHELL_ENDO) && geo_tag(c, "endo", i, p->normal[0], p->area[0])) return -1;
  if ((p->on & GEO_SHELL_EPI) && geo_tag(c, "epi", i, p->normal[1], p->area[1])) return -1;
  if ((p->on & GEO_SHELL_BASE) && geo_tag(c, "base", i, p->normal[2], p->area[2])) return -1;
  if ((p->on & GEO_SHELL_APEX) && geo_tag(c, "apex", i, NULL, 0)) return -1;
  return 0;
}

static int fill_lattice(state *st, double res) {
  return geo_shell_lattice(&st->sh, res, push_lattice, &st->cloud);
}

/* The wall as a solid for the blue-noise fill (planar base). The distance to a spheroid
   F = rho^2/a^2 + z^2/c^2 = 1 is taken to first order, |F - 1| / |grad F|: enough for the
   fill's wall repulsion. */
static int wall_inside(void *ud, const double x[3]) {
  const geo_shell *s = ud;
  double rho2 = x[0] * x[0] + x[1] * x[1];
  return x[2] < s->zb && rho2 / (s->rs1 * s->rs1) + x[2] * x[2] / (s->rl1 * s->rl1) < 1 &&
         rho2 / (s->rs0 * s->rs0) + x[2] * x[2] / (s->rl0 * s->rl0) > 1;
}

static double wall_surface(void *ud, const double x[3], double limit, double cp[3]) {
  const geo_shell *s = ud;
  double best = s->zb - x[2];
  memcpy(cp, x, 3 * sizeof(double));
  cp[2] = s->zb;
  for (int k = 0; k < 2; k++) {
    double a = k ? s->rs1 : s->rs0, c = k ? s->rl1 : s->rl0;
    double F = (x[0] * x[0] + x[1] * x[1]) / (a * a) + x[2] * x[2] / (c * c);
    double g[3] = {2 * x[0] / (a * a), 2 * x[1] / (a * a), 2 * x[2] / (c * c)};
    double gn = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    double d = gn > 0 ? fabs(F - 1) / gn : INFINITY;
    if (d < best) {
      best = d;
      for (int q = 0; q < 3; q++) cp[q] = x[q] - (F - 1) * g[q] / (gn * gn);
    }
  }
  return best <= limit ? best : INFINITY;
}

/* random: uniform points of the bounding box kept inside the wall, equal volumes; blue: the
   relaxed cloud of scatter.h with its Voronoi volumes. Surface sets: within `res` of the
   surface (blue: 3/4 res, its outer layer settles about res/2 inside), exact areas shared
   equally, exact normals of the surface point of the same (u, v). */
static int fill_random(state *st, double res, uint64_t seed, int blue) {
  const geo_shell *s = &st->sh;
  geo_cloud *c = &st->cloud;
  double lo[3] = {-s->rs1, -s->rs1, -s->rl1}, hi[3] = {s->rs1, s->rs1, s->zb};
  double box = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  double count = round(box / (res * res * res));
  if (count > 2e9) return -1;
  rng r;
  rng_seed(&r, seed);
  double *uvt = NULL;
  csph_index cap = 0;
  if (blue) {
    geo_solid solid = {(void *)s,
                       {lo[0], lo[1], lo[2]},
                       {hi[0], hi[1], hi[2]},
                       st->exact_volume,
                       wall_inside,
                       wall_surface,
                       NULL};
    double dmin;
    if (geo_blue_noise(&solid, res, seed, GEO_BLUE_NOISE_SWEEPS, c, &dmin) != CSPH_OK) return -1;
    count = c->n;
  }
  for (double q = 0; q < count; q++) {
    double x[3];
    csph_index i;
    if (blue) {
      i = (csph_index)q;
      memcpy(x, c->X + 3 * i, sizeof x);
    } else {
      for (int a = 0; a < 3; a++) x[a] = lo[a] + (hi[a] - lo[a]) * rng_uniform(&r);
      if (!wall_inside((void *)s, x)) continue;
      i = geo_push(c, x, 0);
      if (i < 0) goto oom;
    }
    double rho2 = x[0] * x[0] + x[1] * x[1];
    if (i >= cap) {
      cap = cap ? 2 * cap : 4096;
      double *nu = realloc(uvt, sizeof *nu * 3 * (size_t)cap);
      if (nu == NULL) goto oom;
      uvt = nu;
    }
    double t = geo_shell_solve_t(s, rho2, x[2]);
    double cz = x[2] / geo_shell_rl(s, t);
    double u = -acos(cz > 1 ? 1 : cz < -1 ? -1 : cz);
    double v = atan2(x[1], x[0]) - CSPH_PI;
    if (v < -CSPH_PI) v += 2 * CSPH_PI;
    uvt[3 * i] = u;
    uvt[3 * i + 1] = v;
    uvt[3 * i + 2] = t;
    push_frame(c, i, s, t, u, v);
  }
  if (c->n == 0) goto oom;
  double w = s->rs1 - s->rs0;
  csph_index n_endo = 0, n_epi = 0, n_base = 0;
  if (blue) res *= 0.75;
  for (csph_index i = 0; i < c->n; i++) {
    if (!blue) c->V[i] = st->exact_volume / c->n;
    double t = uvt[3 * i + 2];
    n_endo += t * w < res;
    n_epi += (1 - t) * w < res;
    n_base += s->zb - c->X[3 * i + 2] < res;
  }
  for (csph_index i = 0; i < c->n; i++) {
    double u = uvt[3 * i], v = uvt[3 * i + 1], t = uvt[3 * i + 2], nrm[3];
    const double *x = c->X + 3 * i;
    if (t * w < res) {
      geo_shell_normal(s, 0, u, v, nrm);
      if (geo_tag(c, "endo", i, nrm, st->exact_area[0] / n_endo)) goto oom;
    }
    if ((1 - t) * w < res) {
      geo_shell_normal(s, 1, u, v, nrm);
      if (geo_tag(c, "epi", i, nrm, st->exact_area[1] / n_epi)) goto oom;
    }
    if (s->zb - x[2] < res) {
      const double up[3] = {0, 0, 1};
      if (geo_tag(c, "base", i, up, st->exact_area[2] / n_base)) goto oom;
    }
    if (x[0] * x[0] + x[1] * x[1] < res * res && x[2] < -s->rl0 + res &&
        geo_tag(c, "apex", i, NULL, 0))
      goto oom;
  }
  free(uvt);
  return 0;
oom:
  free(uvt);
  return -1;
}

enum { AXIS_Z = 0, AXIS_X = 1 };

/* Global (x, y, z) = local (z, x, y): the long axis becomes x, a right-handed turn. */
static void turn3(double *a) {
  double x = a[0], y = a[1], z = a[2];
  a[0] = z, a[1] = x, a[2] = y;
}

static void turn_to_x(geo_cloud *c) {
  for (csph_index i = 0; i < c->n; i++) {
    turn3(c->X + 3 * i);
    turn3(c->e_circ + 3 * i);
    turn3(c->e_long + 3 * i);
  }
  for (int k = 0; k < c->n_sets; k++)
    if (c->sets[k].normal)
      for (csph_index j = 0; j < c->sets[k].n; j++) turn3(c->sets[k].normal + 3 * j);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  state *st = calloc(1, sizeof *st);
  if (st == NULL) return CSPH_ERR_NOMEM;
  *out = st;
  geo_shell *s = &st->sh;
  s->rs0 = c->scale * c->endo_short;
  s->rl0 = c->scale * c->endo_long;
  s->rs1 = c->scale * c->epi_short;
  s->rl1 = c->scale * c->epi_long;
  s->zb = c->scale * c->base_z;
  s->angles = c->angle_endo != 0 || c->angle_epi != 0;
  s->mu0 = c->angle_endo;
  s->mu1 = c->angle_epi;
  if (s->angles) {
    if (!(c->angle_endo < 0 && c->angle_epi < 0 && c->angle_endo > -CSPH_PI &&
          c->angle_epi > -CSPH_PI))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "base_angle_endo and base_angle_epi must both lie in (-pi, 0)");
    if (c->fill != FILL_LATTICE)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "a base cut at angles needs fill: lattice (the random fills cut a "
                             "plane base_z)");
    s->zb = s->rl0 * cos(s->mu0); /* the endocardial rim, where the cavity's lid lies */
  }
  if (!(s->rs1 > s->rs0) || !(s->rl1 > s->rl0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the epicardium must enclose the endocardium: epi_short > endo_short "
                           "and epi_long > endo_long");
  if (!(s->zb > -s->rl0 && s->zb < s->rl0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "base_z = %g m must cut the endocardium: -endo_long < base_z < "
                           "endo_long",
                           s->zb);
  double n_est = (geo_cap_volume(s->rs1, s->rl1, s->zb) - geo_cap_volume(s->rs0, s->rl0, s->zb)) /
                 (c->resolution * c->resolution * c->resolution);
  if (n_est > 5e8)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "resolution %g m would make about %.3g particles",
                           c->resolution, n_est);
  double zb1 = s->angles ? s->rl1 * cos(s->mu1) : s->zb; /* the epicardial rim */
  st->exact_cavity = geo_cap_volume(s->rs0, s->rl0, s->zb);
  st->exact_volume = s->angles ? geo_shell_wall_volume(s)
                               : geo_cap_volume(s->rs1, s->rl1, s->zb) - st->exact_cavity;
  st->exact_area[0] = geo_cap_area(s->rs0, s->rl0, s->zb);
  st->exact_area[1] = geo_cap_area(s->rs1, s->rl1, zb1);
  st->exact_area[2] = geo_shell_base_area(s, 0, 1);
  st->cloud.has = GEO_TRANSMURAL | GEO_FRAME;
  int rc = c->fill == FILL_LATTICE
               ? fill_lattice(st, c->resolution)
               : fill_random(st, c->resolution, (uint64_t)c->seed, c->fill == FILL_BLUE_NOISE);
  if (rc != 0)
    return ctx->api->error(ctx, CSPH_ERR_NOMEM,
                           "cannot fill the ellipsoid (out of memory, or "
                           "no particle inside the wall)");
  if (c->axis == AXIS_X) turn_to_x(&st->cloud);
  /* The wall for the EP's no-flux rows: the spheroids and the plane base, in the local
     frame (the distance to a spheroid to first order, within a few percent over a wall's
     thickness). */
  double lo[3] = {-s->rs1, -s->rs1, -s->rl1}, hi[3] = {s->rs1, s->rs1, s->zb};
  geo_solid wall = {s,
                    {lo[0], lo[1], lo[2]},
                    {hi[0], hi[1], hi[2]},
                    st->exact_volume,
                    wall_inside,
                    wall_surface,
                    NULL};
  if (c->axis == AXIS_Z && !s->angles)
    st->cloud.wall = wall;
  else
    st->cloud.wall_unknown = 1;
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
  CSPH_TRY(ctx->api->metric(ctx, "cavity_volume_exact", st->exact_cavity));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.endo", st->exact_area[0]));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.epi", st->exact_area[1]));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.base", st->exact_area[2]));
  return CSPH_OK;
}

static void destroy(void *state_) {
  state *st = state_;
  if (st == NULL) return;
  geo_free(&st->cloud);
  free(st);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/land_ellipsoid",
    .kind = CSPH_KIND_GEOMETRY,
    .summary = "Land et al. 2015 truncated ellipsoid (scalable LV), lattice-like, random or "
               "blue-noise cloud; sets endo, epi, base, apex",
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
