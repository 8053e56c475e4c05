/*
 * mech/strain_lines: strains along lines of material points, for the benchmark curves (the
 * thesis' Figures 5.6, 5.10, 5.14; Land et al. 2015). A line is `points` reference points,
 * equally spaced in its parameter, on either
 *   - a straight segment `from` -> `to` (P1's centre line), or
 *   - a meridian of the ellipsoid x = a sin u cos v, y = a sin u sin v, z = b cos u
 *     (`ellipsoid: [a, b, 0]`), from the apex u = -pi to the plane z = `base_z`, at the
 *     angle `v` (the long-axis lines of P2 and P3: a = 7 + 3t, b = 17 + 3t mm).
 * At each point q the fields F and x are sampled by a linear, nearly interpolating
 * moving-least-squares fit over the `neighbours` nearest particles: a point on a particle
 * gets that particle's values, a point between particles a fit exact for affine fields. The
 * strain along a unit reference direction d is |F d| - 1, the stretch of a short material
 * fibre minus one (the limit of the thesis' two-point strain, eq 5.3). On a straight line
 * d is x, y and z; on a meridian it is the meridian's own frame: circumferential
 * (-sin v, cos v, 0), longitudinal (its tangent) and transmural (circ x long, the wall
 * normal), which is the Land e_v, e_u basis and stays defined at the apex.
 * Reported at the end as metrics <instance>.<line>.<k>.<name>: s (the reference arc length
 * from the start, m), x, y, z (the deformed position, m), and the strains e_x, e_y, e_z or
 * e_circ, e_long, e_trans.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct line_cfg {
  const char *name;
  double from[3], to[3];
  double ellipsoid[3], base_z, v;
  int64_t points;
} line_cfg;

static const csph_param line_params[] = {
    CSPH_PARAM_STRING_F("name", line_cfg, name, NULL,
                        "Line name, the middle part of its metric names.", CSPH_PF_REQUIRED),
    CSPH_PARAM_VEC3("from", line_cfg, from, "[0, 0, 0]", "m",
                    "Straight line: its start (reference configuration)."),
    CSPH_PARAM_VEC3("to", line_cfg, to, "[0, 0, 0]", "m",
                    "Straight line: its end; give either from/to or ellipsoid."),
    CSPH_PARAM_VEC3("ellipsoid", line_cfg, ellipsoid, "[0, 0, 0]", "m",
                    "Meridian: the ellipsoid's short radius, long radius, and 0."),
    CSPH_PARAM_REAL("base_z", line_cfg, base_z, "5 mm", "m", 0, 0,
                    "Meridian: it ends at the plane z = base_z."),
    CSPH_PARAM_REAL("v", line_cfg, v, "0", NULL, -CSPH_PI, CSPH_PI,
                    "Meridian: its circumferential angle v (radians)."),
    CSPH_PARAM_INT("points", line_cfg, points, "11", 2, 10000,
                   "Points on the line, equally spaced in its parameter."),
    {NULL},
};

typedef struct cfg {
  csph_list lines;
  int64_t neighbours;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_LIST_F("lines", cfg, lines, line_params, line_cfg, "The lines.", CSPH_PF_REQUIRED),
    CSPH_PARAM_INT("neighbours", cfg, neighbours, "20", 4, 200,
                   "Particles in each point's least-squares fit."),
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Current position."},
    {"F", CSPH_MAT3, CSPH_PER_PARTICLE, NULL, "Deformation gradient."},
    {NULL},
};

static int is_zero(const double *a) { return a[0] == 0 && a[1] == 0 && a[2] == 0; }

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  const line_cfg *lines = c->lines.items;
  for (int k = 0; k < c->lines.n; k++) {
    const line_cfg *l = &lines[k];
    int straight = !(is_zero(l->from) && is_zero(l->to)), meridian = !is_zero(l->ellipsoid);
    if (straight == meridian)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "line %s: give either from and to (a straight line) or ellipsoid "
                             "(a meridian)",
                             l->name);
    if (meridian && (l->ellipsoid[0] <= 0 || l->ellipsoid[1] <= 0 || l->ellipsoid[2] != 0 ||
                     fabs(l->base_z) >= l->ellipsoid[1]))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "line %s: ellipsoid is [short radius, long radius, 0], both radii "
                             "positive, and |base_z| below the long radius",
                             l->name);
  }
  cfg *s = malloc(sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *s = *c;
  *out = s;
  return CSPH_OK;
}

static double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The reference point k of line l, the arc length to it from the start, and
   the three unit strain directions. */
static void line_point(const line_cfg *l, int64_t k, double q[3], double *s, double dirs[3][3]) {
  double f = (double)k / (double)(l->points - 1);
  if (is_zero(l->ellipsoid)) {
    double d[3];
    for (int a = 0; a < 3; a++) {
      d[a] = l->to[a] - l->from[a];
      q[a] = l->from[a] + f * d[a];
    }
    *s = f * sqrt(dot3(d, d));
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) dirs[a][b] = a == b;
    return;
  }
  double a = l->ellipsoid[0], b = l->ellipsoid[1];
  double u0 = -CSPH_PI, u1 = -acos(l->base_z / b), u = u0 + f * (u1 - u0);
  q[0] = a * sin(u) * cos(l->v);
  q[1] = a * sin(u) * sin(l->v);
  q[2] = b * cos(u);
  const int m = 128; /* arc length by Simpson's rule: the integrand is smooth */
  double acc = 0, du = (u - u0) / m;
  for (int i = 0; i <= m; i++) {
    double w = (i == 0 || i == m) ? 1 : (i % 2 ? 4 : 2), ui = u0 + i * du;
    acc += w * sqrt(a * a * cos(ui) * cos(ui) + b * b * sin(ui) * sin(ui));
  }
  *s = acc * fabs(du) / 3;
  double *circ = dirs[0], *lng = dirs[1], *trans = dirs[2];
  circ[0] = -sin(l->v);
  circ[1] = cos(l->v);
  circ[2] = 0;
  lng[0] = a * cos(u) * cos(l->v);
  lng[1] = a * cos(u) * sin(l->v);
  lng[2] = -b * sin(u);
  double nl = sqrt(dot3(lng, lng));
  for (int i = 0; i < 3; i++) lng[i] /= nl;
  trans[0] = circ[1] * lng[2] - circ[2] * lng[1];
  trans[1] = circ[2] * lng[0] - circ[0] * lng[2];
  trans[2] = circ[0] * lng[1] - circ[1] * lng[0];
}

typedef struct near {
  double d2;
  csph_index i;
} near;

/* Solves the 4x4 system A z = r in place for `nr` right-hand sides stored as rows r[k][0..3].
   Returns -1 when a pivot falls below 1e-12 of A's diagonal (singular). */
static int solve4(double A[4][4], double (*r)[4], int nr) {
  int perm[4];
  double scale = fabs(A[0][0]) + fabs(A[1][1]) + fabs(A[2][2]) + fabs(A[3][3]);
  if (!csph_dense_lu(4, &A[0][0], perm, 1e-12 * scale)) return -1;
  for (int k = 0; k < nr; k++) csph_dense_lu_solve(4, &A[0][0], perm, r[k]);
  return 0;
}

enum { NVAL = 9 + 3 }; /* F, x */

/* Linear MLS at q over the nn nearest particles: values val[0..NVAL) of the fit at q. The
   weight is Wendland C2 in r / R over (r / R)^2 + 1e-6, R 1.5 times the distance to the
   farthest of them: nearly interpolating, so a point on a particle gets that particle's
   values (to about 1e-5 of the spread), and exact for affine fields everywhere. */
static int sample(const near *nb, int nn, const double *q, const double *X, const double *F,
                  const double *x, double *val) {
  double R = 1.5 * sqrt(nb[nn - 1].d2), A[4][4] = {{0}}, rhs[NVAL][4] = {{0}};
  for (int k = 0; k < nn; k++) {
    csph_index i = nb[k].i;
    double p[4] = {1, (X[3 * i] - q[0]) / R, (X[3 * i + 1] - q[1]) / R, (X[3 * i + 2] - q[2]) / R};
    double r = sqrt(nb[k].d2) / R, w = pow(1 - r, 4) * (1 + 4 * r) / (r * r + 1e-6);
    double v[NVAL];
    for (int c = 0; c < 9; c++) v[c] = F[9 * i + c];
    for (int c = 0; c < 3; c++) v[9 + c] = x[3 * i + c];
    for (int a = 0; a < 4; a++) {
      for (int b = 0; b < 4; b++) A[a][b] += w * p[a] * p[b];
      for (int c = 0; c < NVAL; c++) rhs[c][a] += w * p[a] * v[c];
    }
  }
  if (solve4(A, rhs, NVAL) != 0) return -1;
  for (int c = 0; c < NVAL; c++) val[c] = rhs[c][0];
  return 0;
}

static int finalize(csph_ctx *ctx, void *st) {
  const cfg *c = st;
  const csph_api *api = ctx->api;
  csph_view Xv, xv, Fv;
  CSPH_TRY(api->field(ctx, "X", CSPH_READ, &Xv));
  CSPH_TRY(api->field(ctx, "x", CSPH_READ, &xv));
  CSPH_TRY(api->field(ctx, "F", CSPH_READ, &Fv));
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  csph_index np = parts.n_owned;
  int nn = (int)(c->neighbours < np ? c->neighbours : np);
  if (nn < 4)
    return api->error(ctx, CSPH_ERR_INPUT, "strain lines need at least 4 particles, not %d",
                      (int)np);
  const double *X = Xv.data, *x = xv.data, *F = Fv.data;
  near *all = malloc(sizeof *all * (size_t)nn);
  csph_index *idx = malloc(sizeof *idx * (size_t)nn);
  double *d2 = malloc(sizeof *d2 * (size_t)nn);
  csph_grid g;
  int rc = all && idx && d2 ? csph_grid_over(&g, X, np, 2.0) : CSPH_ERR_NOMEM;
  if (rc != CSPH_OK) {
    free(all), free(idx), free(d2);
    return rc;
  }
  const line_cfg *lines = c->lines.items;
  static const char *axes[3] = {"e_x", "e_y", "e_z"};
  static const char *cardiac[3] = {"e_circ", "e_long", "e_trans"};
  for (int k = 0; k < c->lines.n && rc == CSPH_OK; k++) {
    const line_cfg *l = &lines[k];
    for (int64_t p = 0; p < l->points && rc == CSPH_OK; p++) {
      double q[3], s, val[NVAL], dirs[3][3];
      line_point(l, p, q, &s, dirs);
      csph_grid_nearest(&g, X, q, nn, idx, d2);
      for (int m = 0; m < nn; m++) all[m] = (near){d2[m], idx[m]};
      if (sample(all, nn, q, X, F, x, val) != 0) {
        rc = api->error(ctx, CSPH_ERR_INPUT,
                        "line %s, point %d at (%g, %g, %g) mm: its %d nearest particles lie "
                        "in a plane; raise neighbours",
                        l->name, (int)p, q[0] * 1e3, q[1] * 1e3, q[2] * 1e3, nn);
        break;
      }
      char name[256];
      const char *names[4] = {"s", "x", "y", "z"};
      double vals[4] = {s, val[9], val[10], val[11]};
      for (int m = 0; m < 4 && rc == CSPH_OK; m++) {
        snprintf(name, sizeof name, "%s.%d.%s", l->name, (int)p, names[m]);
        rc = api->metric(ctx, name, vals[m]);
      }
      for (int d = 0; d < 3 && rc == CSPH_OK; d++) {
        const double *e = dirs[d];
        double Fe[3] = {dot3(val, e), dot3(val + 3, e), dot3(val + 6, e)};
        snprintf(name, sizeof name, "%s.%d.%s", l->name, (int)p,
                 is_zero(l->ellipsoid) ? axes[d] : cardiac[d]);
        rc = api->metric(ctx, name, sqrt(dot3(Fe, Fe)) - 1);
      }
    }
  }
  csph_grid_free(&g);
  free(all), free(idx), free(d2);
  return rc;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/strain_lines",
    .kind = CSPH_KIND_OTHER,
    .summary = "Strains and deformed positions along benchmark lines, as metrics",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
