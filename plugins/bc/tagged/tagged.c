/*
 * bc/tagged: tagged-point Dirichlet conditions (MODEL.md section 7; the thesis tracked 70
 * tagged-MRI points near the base). A CSV file gives tracked points at several frames, one
 * row per point and frame: `point, t, x, y, z` (an integer id, s, m). Each point is tied to
 * the particle nearest to its first-frame position (in the reference configuration), which
 * then moves by the point's displacement from its first frame: x = X + P(t) - P(t_0), with
 * P interpolated between frames linearly or by cubic Hermite (slopes by centred differences,
 * one-sided at the ends), and v = dP/dt. Before the first frame it stays at X; after the last
 * it holds, extrapolates the last interval linearly, or is released (`after`).
 *
 * An HDF5 file (.h5, .hdf5) holds the same as frames, in the group `group`: `time` (F frame
 * times, s, increasing), `position` (F x P x 3, m) and optionally `id` (P integers; default
 * 0 .. P-1). A NaN position is a frame where that point was not tracked: it is skipped.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hdf5.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

enum { AFTER_HOLD = 0, AFTER_EXTRAPOLATE = 1, AFTER_RELEASE = 2 };

typedef struct cfg {
  const char *file, *group;
  int cubic, after;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_PATH("file", cfg, file,
                    "Tracked points: a CSV of rows `point, t, x, y, z` (id, s, m; a header line "
                    "and # comments allowed; each point's frames in increasing time), or an "
                    "HDF5 file (.h5, .hdf5) with `time` (F), `position` (F x P x 3) and "
                    "optionally `id` (P) in `group`; NaN: not tracked in that frame.",
                    CSPH_PF_REQUIRED),
    CSPH_PARAM_STRING("group", cfg, group, "/",
                      "HDF5 file: the group that holds time, position and id."),
    CSPH_PARAM_CHOICE("interpolation", cfg, cubic, "linear", "linear|cubic",
                      "Between frames: linear, or cubic Hermite (C1, exact for quadratic motion "
                      "at interior frames of a uniform sequence)."),
    CSPH_PARAM_CHOICE("after", cfg, after, "hold", "hold|extrapolate|release",
                      "After a point's last frame: hold its last position, extrapolate its last "
                      "interval linearly, or release the particle."),
    CSPH_PARAM_END,
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

typedef struct track {
  long id;
  csph_index particle;
  int n;         /* frames */
  double *t, *p; /* n times, 3n positions */
} track;

typedef struct state {
  cfg c;
  int n, cap;
  track *tr;
  double worst_distance;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

static track *track_of(state *s, long id) {
  for (int k = 0; k < s->n; k++)
    if (s->tr[k].id == id) return &s->tr[k];
  if (s->n == s->cap) {
    int nc = s->cap ? 2 * s->cap : 16;
    track *nt = realloc(s->tr, sizeof *nt * (size_t)nc);
    if (nt == NULL) return NULL;
    s->tr = nt;
    s->cap = nc;
  }
  track *t = &s->tr[s->n++];
  memset(t, 0, sizeof *t);
  t->id = id;
  return t;
}

static int add_frame(track *t, double time, const double *p) {
  double *nt = realloc(t->t, sizeof *nt * (size_t)(t->n + 1));
  if (nt == NULL) return CSPH_ERR_NOMEM;
  t->t = nt;
  double *np = realloc(t->p, sizeof *np * 3 * (size_t)(t->n + 1));
  if (np == NULL) return CSPH_ERR_NOMEM;
  t->p = np;
  t->t[t->n] = time;
  memcpy(t->p + 3 * t->n, p, 3 * sizeof *p);
  t->n++;
  return CSPH_OK;
}

static int is_hdf5(const char *path) {
  const char *dot = strrchr(path, '.');
  return dot && (strcmp(dot, ".h5") == 0 || strcmp(dot, ".hdf5") == 0);
}

/* Reads dataset `name` of `g` as doubles into a new buffer of its `want` dimensions (dims
   out); 1 if absent, 0 read, < 0 an error already reported. */
static int h5_read(csph_ctx *ctx, hid_t g, const char *path, const char *name, int rank,
                   hsize_t *dims, hid_t type, void **out) {
  if (H5Lexists(g, name, H5P_DEFAULT) <= 0) return 1;
  hid_t d = H5Dopen2(g, name, H5P_DEFAULT), sp = d < 0 ? -1 : H5Dget_space(d);
  int r = sp < 0 ? -1 : H5Sget_simple_extent_ndims(sp), rc = 0;
  if (r != rank) {
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: dataset '%s' must have %d dimension(s), not %d",
                         path, name, rank, r);
  } else {
    H5Sget_simple_extent_dims(sp, dims, NULL);
    size_t n = 1;
    for (int k = 0; k < rank; k++) n *= (size_t)dims[k];
    *out = malloc((n ? n : 1) * H5Tget_size(type));
    if (*out == NULL)
      rc = CSPH_ERR_NOMEM;
    else if (H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, *out) < 0)
      rc = ctx->api->error(ctx, CSPH_ERR_IO, "%s: cannot read dataset '%s'", path, name);
  }
  if (sp >= 0) H5Sclose(sp);
  if (d >= 0) H5Dclose(d);
  return rc > 0 ? -rc : rc;
}

static int read_hdf5(csph_ctx *ctx, state *s) {
  const char *path = s->c.file;
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL); /* errors are reported here, with the file */
  hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return ctx->api->error(ctx, CSPH_ERR_IO, "cannot open the tracked points %s", path);
  hid_t g = H5Gopen2(f, s->c.group, H5P_DEFAULT);
  double *time = NULL, *pos = NULL;
  long long *ids = NULL;
  int rc = CSPH_OK;
  hsize_t dt[1], dp[3], di[1];
  if (g < 0) {
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: no group '%s'", path, s->c.group);
    goto done;
  }
  int a = h5_read(ctx, g, path, "time", 1, dt, H5T_NATIVE_DOUBLE, (void **)&time);
  int b = a < 0 ? a : h5_read(ctx, g, path, "position", 3, dp, H5T_NATIVE_DOUBLE, (void **)&pos);
  if (a < 0 || b < 0) {
    rc = -(a < 0 ? a : b);
    goto done;
  }
  if (a == 1 || b == 1) {
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: group '%s' needs datasets time and position",
                         path, s->c.group);
    goto done;
  }
  if (dp[0] != dt[0] || dp[2] != 3) {
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "%s: position is %llu x %llu x %llu; with %llu frame times it must be "
                         "%llu x P x 3",
                         path, (unsigned long long)dp[0], (unsigned long long)dp[1],
                         (unsigned long long)dp[2], (unsigned long long)dt[0],
                         (unsigned long long)dt[0]);
    goto done;
  }
  for (hsize_t k = 1; k < dt[0]; k++)
    if (!(time[k] > time[k - 1])) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: frame times must increase (%g after %g)", path,
                           time[k], time[k - 1]);
      goto done;
    }
  int c = h5_read(ctx, g, path, "id", 1, di, H5T_NATIVE_LLONG, (void **)&ids);
  if (c < 0) {
    rc = -c;
    goto done;
  }
  if (c == 0 && di[0] != dp[1]) {
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: id has %llu entries for %llu points", path,
                         (unsigned long long)di[0], (unsigned long long)dp[1]);
    goto done;
  }
  for (hsize_t p = 0; p < dp[1] && rc == CSPH_OK; p++) {
    long id = ids ? (long)ids[p] : (long)p;
    for (int k = 0; k < s->n; k++)
      if (s->tr[k].id == id) {
        rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the point id %ld appears twice", path, id);
        goto done;
      }
    track *t = track_of(s, id);
    if (t == NULL) {
      rc = CSPH_ERR_NOMEM;
      break;
    }
    for (hsize_t k = 0; k < dt[0] && rc == CSPH_OK; k++) {
      const double *x = pos + 3 * (k * dp[1] + p);
      if (isnan(x[0]) || isnan(x[1]) || isnan(x[2])) continue; /* not tracked then */
      if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2])) {
        rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: point %ld, frame %llu: position not finite",
                             path, id, (unsigned long long)k);
        break;
      }
      rc = add_frame(t, time[k], x);
    }
    if (rc == CSPH_OK && t->n == 0)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: point %ld is tracked in no frame", path, id);
  }
  if (rc == CSPH_OK && s->n == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "the tracked points %s hold no point", path);
done:
  free(time);
  free(pos);
  free(ids);
  if (g >= 0) H5Gclose(g);
  H5Fclose(f);
  return rc;
}

static int read_file(csph_ctx *ctx, state *s) {
  const char *path = s->c.file;
  if (is_hdf5(path)) return read_hdf5(ctx, s);
  FILE *f = fopen(path, "r");
  if (f == NULL)
    return ctx->api->error(ctx, CSPH_ERR_IO, "cannot open the tracked points %s: %s", path,
                           strerror(errno));
  char line[512];
  int lineno = 0, rc = CSPH_OK, rows = 0, header = 0;
  while (rc == CSPH_OK && fgets(line, sizeof line, f)) {
    lineno++;
    char *p = line;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0') continue;
    double v[5];
    int k = 0;
    char *end = p;
    for (; k < 5; k++) {
      while (*p == ' ' || *p == '\t' || (k > 0 && (*p == ',' || *p == ';'))) p++;
      v[k] = strtod(p, &end);
      if (end == p || !isfinite(v[k])) break;
      p = end;
    }
    if (k < 5) {
      if (rows == 0 && !header && k == 0) { /* a header: the first line that is no comment */
        header = 1;
        continue;
      }
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d:%d: expected `point, t, x, y, z` (five finite numbers)", path,
                           lineno, (int)(p - line) + 1);
      break;
    }
    /* ids are whole and within 2^53, where a double still holds every integer (found by
       tests/fuzz/fuzz_tracks: 1e23 passed as whole and did not fit a long) */
    if (v[0] != floor(v[0]) || fabs(v[0]) > 9007199254740992.0) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d:1: the point id %g is not an integer from -2^53 to 2^53", path,
                           lineno, v[0]);
      break;
    }
    track *t = track_of(s, (long)v[0]);
    if (t == NULL) {
      rc = CSPH_ERR_NOMEM;
      break;
    }
    if (t->n > 0 && !(v[1] > t->t[t->n - 1])) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d:1: point %ld: frame times must increase (%g after %g)", path,
                           lineno, t->id, v[1], t->t[t->n - 1]);
      break;
    }
    rc = add_frame(t, v[1], v + 2);
    rows++;
  }
  fclose(f);
  if (rc == CSPH_OK && s->n == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "the tracked points %s hold no row", path);
  return rc;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  CSPH_TRY(read_file(ctx, s));
  csph_view Xv;
  CSPH_TRY(ctx->api->field(ctx, "X", CSPH_READ, &Xv));
  csph_particles parts;
  CSPH_TRY(ctx->api->particles(ctx, &parts));
  csph_grid g;
  int rc = csph_grid_over(&g, Xv.data, parts.n_owned, 2.0);
  if (rc != CSPH_OK) return rc;
  for (int k = 0; k < s->n && rc == CSPH_OK; k++) {
    track *t = &s->tr[k];
    double best = INFINITY;
    if (csph_grid_nearest(&g, Xv.data, t->p, 1, &t->particle, &best) == 0)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the cloud has no particle", s->c.file);
    s->worst_distance = fmax(s->worst_distance, sqrt(best));
    for (int j = 0; j < k && rc == CSPH_OK; j++)
      if (s->tr[j].particle == t->particle)
        rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: points %ld and %ld share their nearest particle: the cloud is "
                             "too coarse for the tracked points",
                             s->c.file, s->tr[j].id, t->id);
  }
  csph_grid_free(&g);
  return rc;
}

/* The displacement P(t) - P(t_0) and its rate; 0 when the particle is released. */
static int displacement(const state *s, const track *tr, double t, double d[3], double dd[3]) {
  const double *p0 = tr->p;
  int n = tr->n;
  for (int q = 0; q < 3; q++) d[q] = dd[q] = 0;
  if (t <= tr->t[0] || n == 1) return 1;
  if (t >= tr->t[n - 1]) {
    if (s->c.after == AFTER_RELEASE) return 0;
    const double *pl = tr->p + 3 * (n - 1), *pm = tr->p + 3 * (n - 2);
    double dt = tr->t[n - 1] - tr->t[n - 2], ext = t - tr->t[n - 1];
    for (int q = 0; q < 3; q++) {
      double slope = s->c.after == AFTER_EXTRAPOLATE ? (pl[q] - pm[q]) / dt : 0;
      d[q] = pl[q] - p0[q] + slope * ext;
      dd[q] = slope;
    }
    return 1;
  }
  int k = 0;
  while (k < n - 2 && t >= tr->t[k + 1]) k++;
  double t0 = tr->t[k], t1 = tr->t[k + 1], h = t1 - t0, w = (t - t0) / h;
  const double *a = tr->p + 3 * k, *b = tr->p + 3 * (k + 1);
  for (int q = 0; q < 3; q++) {
    if (!s->c.cubic) {
      d[q] = a[q] + w * (b[q] - a[q]) - p0[q];
      dd[q] = (b[q] - a[q]) / h;
      continue;
    }
    /* slopes: centred differences inside, one-sided at the ends */
    double ma = k > 0 ? (b[q] - tr->p[3 * (k - 1) + q]) / (t1 - tr->t[k - 1]) : (b[q] - a[q]) / h;
    double mb =
        k + 2 < n ? (tr->p[3 * (k + 2) + q] - a[q]) / (tr->t[k + 2] - t0) : (b[q] - a[q]) / h;
    double w2 = w * w, w3 = w2 * w;
    double h00 = 2 * w3 - 3 * w2 + 1, h10 = w3 - 2 * w2 + w, h01 = -2 * w3 + 3 * w2, h11 = w3 - w2;
    d[q] = h00 * a[q] + h10 * h * ma + h01 * b[q] + h11 * h * mb - p0[q];
    double g00 = (6 * w2 - 6 * w) / h, g10 = 3 * w2 - 4 * w + 1, g01 = (-6 * w2 + 6 * w) / h,
           g11 = 3 * w2 - 2 * w;
    dd[q] = g00 * a[q] + g10 * ma + g01 * b[q] + g11 * mb;
  }
  return 1;
}

static int constrain(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *x, double *v,
                     double *a) {
  (void)ctx;
  const state *s = st;
  for (int k = 0; k < s->n; k++) {
    const track *tr = &s->tr[k];
    double d[3], dd[3];
    if (!displacement(s, tr, stage->t, d, dd)) continue;
    csph_index i = tr->particle;
    for (int q = 0; q < 3; q++) {
      if (x) x[3 * i + q] = stage->X[3 * i + q] + d[q];
      if (v) v[3 * i + q] = dd[q];
      if (a) a[3 * i + q] = 0;
    }
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  const state *s = st;
  CSPH_TRY(ctx->api->metric(ctx, "points", (double)s->n));
  return ctx->api->metric(ctx, "max_distance", s->worst_distance);
}

static void destroy(void *st) {
  state *s = st;
  if (s == NULL) return;
  for (int k = 0; k < s->n; k++) {
    free(s->tr[k].t);
    free(s->tr[k].p);
  }
  free(s->tr);
  free(s);
}

static const csph_bc_fn fn = {NULL, constrain, NULL};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "bc/tagged",
    .kind = CSPH_KIND_BC,
    .summary = "Tagged-point Dirichlet: the particles nearest to tracked points follow them, "
               "interpolated in time",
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
