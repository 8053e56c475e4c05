/*
 * mech/point_tracks: the distance between tracked material points and the model, the
 * objective of `cardiosph fit` (thesis section 7.2.2.1), or synthetic tracks made by the
 * model.
 *
 * A tracks file is CSV, one row per point and frame, after a header that names the columns
 * and their units:
 *   point,frame,time_s,x_mm,y_mm,z_mm     (time_s or time_ms; x_m or x_mm, the same for y, z)
 * `point` and `frame` are integers. Frame 0 is the reference: time 0, and each point's
 * position in the scene's reference configuration. Later frames have increasing times, the
 * same time on all of their rows; a point may be missing from a later frame.
 *
 * The model's position of a point is the linear moving-least-squares interpolation of the
 * particles' positions x, with weights fixed at the point's frame-0 position among the
 * reference positions X (plugin_util.h): exact for affine motions. (The thesis' eq 7.3
 * averages the particles within a radius, which is exact only for translations.) A frame
 * time between two steps takes the positions linearly in time between them.
 *
 * Compare (`data`): metric <instance>.rmsd = sqrt(mean over the (point, frame) pairs of the
 * frames after 0 of |x_model - x_data|^2) (m), and per frame k <instance>.frame.<k>.rmsd and
 * .time. A frame after the run's end is an error, not a smaller sum.
 * Record (`record`): writes the model's tracks of `points` random material points at every
 * `every` seconds (default: every step), with Gaussian noise of standard deviation `noise`
 * added to each coordinate of every frame: synthetic data from known parameters.
 */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/rng.h"

typedef struct cfg {
  const char *data, *record;
  int64_t points, seed, neighbours;
  double every, noise;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_PATH(
        "data", cfg, data,
        "Tracks to compare with (CSV: point,frame,time_s,x_mm,y_mm,z_mm; see the summary); give "
        "data or record.",
        0),
    CSPH_PARAM_STRING(
        "record", cfg, record, NULL,
        "Instead of comparing, write the model's tracks to this CSV file (relative to the working "
        "folder)."),
    CSPH_PARAM_INT("points", cfg, points, "200", 1, 1000000,
                   "record: how many random material points."),
    CSPH_PARAM_REAL("every", cfg, every, "0 s", "s", 0, INFINITY,
                    "record: the time between frames; 0: every step."),
    CSPH_PARAM_REAL("noise", cfg, noise, "0 m", "m", 0, INFINITY,
                    "record: standard deviation of the Gaussian noise added to each coordinate."),
    CSPH_PARAM_INT("seed", cfg, seed, "1", 0, 1e15, "record: seed of the points and the noise."),
    CSPH_PARAM_INT("neighbours", cfg, neighbours, "16", 4, 64,
                   "Particles in each point's interpolation."),
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Current position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume (the spacing)."},
    {NULL},
};

typedef struct state {
  cfg c;
  const char *path; /* the data file, for messages */
  int n_pts, n_frames;
  int64_t *point_id; /* n_pts: the file's point numbers */
  int64_t *frame_id; /* n_frames: the file's frame numbers (record: 0, 1, ...) */
  double *time;      /* n_frames (s) */
  double *ref;       /* 3 n_pts: frame-0 positions (m) */
  double *data;      /* 3 n_pts n_frames, frame-major; NaN where a pair is missing (compare) */
  double *model;     /* the same shape: the model's positions at the frames */
  int cap_frames;    /* record: frames allocated */
  int n_w;           /* weights per point */
  csph_index *w_idx; /* n_pts n_w */
  double *w;         /* n_pts n_w */
  double *prev;      /* 3 n_pts: positions at the previous step's end */
  double *cur;       /* 3 n_pts: positions at this step's end */
  double t_prev;
  int next; /* the first frame not yet reached */
} state;

/* ---- reading --------------------------------------------------------------------------- */

typedef struct row {
  int64_t point, frame;
  double time, x[3];
  int line;
} row;

enum { C_POINT, C_FRAME, C_TIME, C_X, C_Y, C_Z, NCOL };

static int cmp_i64(const void *a, const void *b) {
  int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
  return (x > y) - (x < y);
}

static int find_i64(const int64_t *v, int n, int64_t key) {
  const int64_t *p = bsearch(&key, v, (size_t)n, sizeof *v, cmp_i64);
  return p ? (int)(p - v) : -1;
}

/* The header: the column of each quantity and its scale to SI, or an error. */
static int read_header(csph_ctx *ctx, const char *path, char *line, int col[NCOL],
                       double scale[NCOL]) {
  static const char *base[NCOL] = {"point", "frame", "time", "x", "y", "z"};
  for (int k = 0; k < NCOL; k++) col[k] = -1;
  int c = 0;
  char *save = NULL;
  for (char *tok = strtok_r(line, ",", &save); tok; tok = strtok_r(NULL, ",", &save), c++) {
    while (isspace((unsigned char)*tok)) tok++;
    size_t len = strlen(tok);
    while (len && isspace((unsigned char)tok[len - 1])) tok[--len] = '\0';
    for (int k = 0; k < NCOL; k++) {
      size_t b = strlen(base[k]);
      if (strncmp(tok, base[k], b) != 0) continue;
      const char *unit = tok + b;
      double s = NAN;
      if (k <= C_FRAME)
        s = *unit == '\0' ? 1 : NAN;
      else if (k == C_TIME)
        s = !strcmp(unit, "_s") ? 1 : !strcmp(unit, "_ms") ? 1e-3 : NAN;
      else
        s = !strcmp(unit, "_m") ? 1 : !strcmp(unit, "_mm") ? 1e-3 : NAN;
      if (isnan(s)) continue;
      if (col[k] >= 0)
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:1: the column '%s' appears twice", path,
                               base[k]);
      col[k] = c;
      scale[k] = s;
    }
  }
  for (int k = 0; k < NCOL; k++)
    if (col[k] < 0)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s:1: no column for %s; the header names point,frame,time_s (or "
                             "time_ms),x_mm,y_mm,z_mm (or x_m, y_m, z_m)",
                             path, base[k]);
  return CSPH_OK;
}

static int read_rows(csph_ctx *ctx, const char *path, row **out, int *n_out) {
  FILE *f = fopen(path, "r");
  if (f == NULL)
    return ctx->api->error(ctx, CSPH_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  char line[4096];
  int col[NCOL], line_no = 0, n = 0, cap = 0, header = 0, rc = CSPH_OK;
  double scale[NCOL];
  row *rows = NULL;
  while (rc == CSPH_OK && fgets(line, sizeof line, f)) {
    line_no++;
    char *p = line;
    while (isspace((unsigned char)*p)) p++;
    if (*p == '\0' || *p == '#') continue;
    if (!header) {
      rc = read_header(ctx, path, p, col, scale);
      header = 1;
      continue;
    }
    /* the fields between commas, each with its 1-based column for messages */
    enum { MAXF = 64 };
    char *field[MAXF];
    int at[MAXF], nf = 0;
    line[strcspn(line, "\r\n")] = '\0';
    for (char *q = line; nf < MAXF; q++) {
      field[nf] = q;
      at[nf++] = (int)(q - line) + 1;
      q = strchr(q, ',');
      if (q == NULL) break;
      *q = '\0';
    }
    double v[NCOL] = {0};
    for (int k = 0; k < NCOL && rc == CSPH_OK; k++) {
      if (col[k] >= nf) {
        rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s:%d: %d fields, but the header puts %s in column %d", path, line_no,
                             nf,
                             k == C_POINT   ? "point"
                             : k == C_FRAME ? "frame"
                                            : "a value",
                             col[k] + 1);
        break;
      }
      char *end;
      errno = 0;
      double x = strtod(field[col[k]], &end);
      while (isspace((unsigned char)*end)) end++;
      if (end == field[col[k]] || *end != '\0' || errno == ERANGE || !isfinite(x))
        rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: expected a number, found '%s'", path,
                             line_no, at[col[k]], field[col[k]]);
      v[k] = x * scale[k];
    }
    if (rc != CSPH_OK) break;
    if (v[C_POINT] != floor(v[C_POINT]) || v[C_FRAME] != floor(v[C_FRAME]) || v[C_FRAME] < 0 ||
        fabs(v[C_POINT]) > 1e15 || v[C_FRAME] > 1e9) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d: point and frame are integers, the frame 0 or more", path,
                           line_no);
      break;
    }
    if (n == cap) {
      cap = cap ? 2 * cap : 1024;
      row *nr = realloc(rows, sizeof *nr * (size_t)cap);
      if (nr == NULL) {
        rc = CSPH_ERR_NOMEM;
        break;
      }
      rows = nr;
    }
    rows[n++] = (row){
        (int64_t)v[C_POINT], (int64_t)v[C_FRAME], v[C_TIME], {v[C_X], v[C_Y], v[C_Z]}, line_no};
  }
  fclose(f);
  if (rc == CSPH_OK && n == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "%s: no tracks (a header, then one row per point "
                         "and frame)",
                         path);
  if (rc != CSPH_OK) {
    free(rows);
    return rc;
  }
  *out = rows;
  *n_out = n;
  return CSPH_OK;
}

/* The per-point arrays for `frames` frames (the data only when comparing). */
static int alloc_tracks(state *st, int frames) {
  size_t np = (size_t)st->n_pts, nf = (size_t)frames;
  st->ref = malloc(sizeof *st->ref * 3 * np);
  st->data = st->c.record ? NULL : malloc(sizeof *st->data * 3 * np * nf);
  st->model = malloc(sizeof *st->model * 3 * np * nf);
  st->prev = malloc(sizeof *st->prev * 3 * np);
  st->cur = malloc(sizeof *st->cur * 3 * np);
  return st->ref && (st->data || st->c.record) && st->model && st->prev && st->cur ? CSPH_OK
                                                                                   : CSPH_ERR_NOMEM;
}

/* The tracks of the file into st: points and frames sorted by number, checked. */
static int load_tracks(csph_ctx *ctx, state *st) {
  row *rows;
  int n;
  CSPH_TRY(read_rows(ctx, st->path, &rows, &n));
  int rc = CSPH_OK;
  st->point_id = malloc(sizeof *st->point_id * (size_t)n);
  st->frame_id = malloc(sizeof *st->frame_id * (size_t)n);
  if (!st->point_id || !st->frame_id) rc = CSPH_ERR_NOMEM;
  for (int r = 0; rc == CSPH_OK && r < n; r++) {
    st->point_id[r] = rows[r].point;
    st->frame_id[r] = rows[r].frame;
  }
  /* unique, sorted */
  int np = 0, nf = 0;
  if (rc == CSPH_OK) {
    qsort(st->point_id, (size_t)n, sizeof *st->point_id, cmp_i64);
    qsort(st->frame_id, (size_t)n, sizeof *st->frame_id, cmp_i64);
    for (int r = 0; r < n; r++) {
      if (r == 0 || st->point_id[r] != st->point_id[np - 1]) st->point_id[np++] = st->point_id[r];
      if (r == 0 || st->frame_id[r] != st->frame_id[nf - 1]) st->frame_id[nf++] = st->frame_id[r];
    }
    st->n_pts = np;
    st->n_frames = nf;
    if (st->frame_id[0] != 0)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: no frame 0 (the reference positions)",
                           st->path);
    else if (nf < 2)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: only frame 0: nothing to compare", st->path);
  }
  if (rc == CSPH_OK) rc = alloc_tracks(st, nf);
  if (rc == CSPH_OK) st->time = malloc(sizeof *st->time * (size_t)nf);
  if (rc == CSPH_OK && st->time == NULL) rc = CSPH_ERR_NOMEM;
  if (rc == CSPH_OK) {
    for (size_t k = 0; k < 3 * (size_t)np * (size_t)nf; k++) st->data[k] = NAN;
    for (int f = 0; f < nf; f++) st->time[f] = NAN;
  }
  for (int r = 0; rc == CSPH_OK && r < n; r++) {
    const row *w = &rows[r];
    int p = find_i64(st->point_id, np, w->point), f = find_i64(st->frame_id, nf, w->frame);
    double *d = st->data + 3 * ((size_t)f * (size_t)np + (size_t)p);
    if (!isnan(d[0]))
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d: point %lld appears twice in frame %lld",
                           st->path, w->line, (long long)w->point, (long long)w->frame);
    else if (f == 0 && w->time != 0)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d: frame 0 is the reference configuration, at time 0, not %g s",
                           st->path, w->line, w->time);
    else if (!isnan(st->time[f]) && st->time[f] != w->time)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d: frame %lld at time %g s, but an earlier row gives %g s",
                           st->path, w->line, (long long)w->frame, w->time, st->time[f]);
    st->time[f] = w->time;
    for (int a = 0; a < 3; a++) d[a] = w->x[a];
  }
  for (int f = 1; rc == CSPH_OK && f < nf; f++)
    if (!(st->time[f] > st->time[f - 1]))
      rc = ctx->api->error(
          ctx, CSPH_ERR_INPUT, "%s: frame %lld at %g s is not after frame %lld at %g s", st->path,
          (long long)st->frame_id[f], st->time[f], (long long)st->frame_id[f - 1], st->time[f - 1]);
  for (int p = 0; rc == CSPH_OK && p < np; p++) {
    if (isnan(st->data[3 * p]))
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: point %lld has no frame 0 (its reference position)", st->path,
                           (long long)st->point_id[p]);
    for (int a = 0; a < 3; a++) st->ref[3 * p + a] = st->data[3 * p + a];
  }
  free(rows);
  return rc;
}

/* ---- set-up ---------------------------------------------------------------------------- */

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  if ((c->data == NULL) == (c->record == NULL))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "give either data (tracks to compare with) or record (a file to "
                           "write the model's tracks to)");
  state *st = calloc(1, sizeof *st);
  if (st == NULL) return CSPH_ERR_NOMEM;
  *out = st;
  st->c = *c;
  st->path = c->data ? c->data : c->record;
  if (c->data) return load_tracks(ctx, st);
  return CSPH_OK;
}

/* Record: n points inside the tissue, each a random particle moved a random fraction of the
   way towards one of its six nearest. */
static int pick_points(csph_ctx *ctx, state *st, const csph_grid *g, const double *X,
                       csph_index n) {
  st->n_pts = (int)st->c.points;
  st->cap_frames = 16;
  st->n_frames = 1;
  st->point_id = malloc(sizeof *st->point_id * (size_t)st->n_pts);
  st->frame_id = malloc(sizeof *st->frame_id * (size_t)st->cap_frames);
  st->time = malloc(sizeof *st->time * (size_t)st->cap_frames);
  if (!st->point_id || !st->frame_id || !st->time) return CSPH_ERR_NOMEM;
  CSPH_TRY(alloc_tracks(st, st->cap_frames));
  if (n < 7) return ctx->api->error(ctx, CSPH_ERR_INPUT, "record needs at least 7 particles");
  rng r;
  rng_seed(&r, (uint64_t)st->c.seed);
  for (int p = 0; p < st->n_pts; p++) {
    csph_index i = (csph_index)(rng_uniform(&r) * (double)n), near[7];
    double d2[7], u = rng_uniform(&r);
    if (i >= n) i = n - 1;
    csph_grid_nearest(g, X, X + 3 * i, 7, near, d2);
    csph_index j = near[1 + (int)(6 * rng_uniform(&r)) % 6];
    st->point_id[p] = p;
    for (int a = 0; a < 3; a++)
      st->ref[3 * p + a] = X[3 * i + a] + u * (X[3 * j + a] - X[3 * i + a]);
  }
  st->frame_id[0] = 0;
  st->time[0] = 0;
  return CSPH_OK;
}

static void interpolate(const state *st, const double *x, double *q) {
  for (int p = 0; p < st->n_pts; p++) {
    const csph_index *idx = st->w_idx + (size_t)p * (size_t)st->n_w;
    const double *w = st->w + (size_t)p * (size_t)st->n_w;
    double s[3] = {0, 0, 0};
    for (int k = 0; k < st->n_w; k++)
      for (int a = 0; a < 3; a++) s[a] += w[k] * x[3 * idx[k] + a];
    for (int a = 0; a < 3; a++) q[3 * p + a] = s[a];
  }
}

/* Each point's linear MLS weights over its `neighbours` nearest particles. */
static int weigh_points(csph_ctx *ctx, state *st, const csph_grid *g, const double *X,
                        const double *V, csph_index n) {
  st->n_w = (int)(st->c.neighbours < n ? st->c.neighbours : n);
  st->w_idx = malloc(sizeof *st->w_idx * (size_t)st->n_pts * (size_t)st->n_w);
  st->w = malloc(sizeof *st->w * (size_t)st->n_pts * (size_t)st->n_w);
  if (st->w_idx == NULL || st->w == NULL) return CSPH_ERR_NOMEM;
  for (int p = 0; p < st->n_pts; p++) {
    csph_index *idx = st->w_idx + (size_t)p * (size_t)st->n_w;
    double *w = st->w + (size_t)p * (size_t)st->n_w, d2[64];
    const double *q = st->ref + 3 * p;
    int m = csph_grid_nearest(g, X, q, st->n_w, idx, d2);
    double spacing = cbrt(V[idx[0]]);
    if (m > 0 && sqrt(d2[0]) > 1.5 * spacing)
      return ctx->api->error(
          ctx, CSPH_ERR_INPUT,
          "%s: point %lld at (%g, %g, %g) mm lies %g mm from the nearest particle "
          "(spacing %g mm): outside the tissue? Check the units in the header and "
          "that frame 0 is the scene's reference configuration",
          st->path, (long long)st->point_id[p], q[0] * 1e3, q[1] * 1e3, q[2] * 1e3,
          sqrt(d2[0]) * 1e3, spacing * 1e3);
    if (!csph_mls_weights(X, m, idx, d2, q, w))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: point %lld: its %d nearest particles lie on a plane or a line; "
                             "raise neighbours",
                             st->path, (long long)st->point_id[p], m);
  }
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *vs) {
  state *st = vs;
  const csph_api *api = ctx->api;
  csph_view Xv, xv, Vv;
  CSPH_TRY(api->field(ctx, "X", CSPH_READ, &Xv));
  CSPH_TRY(api->field(ctx, "x", CSPH_READ, &xv));
  CSPH_TRY(api->field(ctx, "volume", CSPH_READ, &Vv));
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  csph_index n = parts.n_owned;
  const double *X = Xv.data, *V = Vv.data;
  csph_grid g;
  CSPH_TRY(csph_grid_over(&g, X, n, 2.0));
  int rc = st->c.record ? pick_points(ctx, st, &g, X, n) : CSPH_OK;
  if (rc == CSPH_OK) rc = weigh_points(ctx, st, &g, X, V, n);
  csph_grid_free(&g);
  if (rc != CSPH_OK) return rc;
  interpolate(st, xv.data, st->prev);
  for (int p = 0; p < 3 * st->n_pts; p++) st->model[p] = st->prev[p];
  st->t_prev = 0;
  st->next = 1;
  return CSPH_OK;
}

/* ---- the run --------------------------------------------------------------------------- */

/* Record: room for one more frame. */
static int grow_frames(state *st) {
  if (st->n_frames < st->cap_frames) return CSPH_OK;
  int cap = 2 * st->cap_frames;
  size_t np3 = 3 * (size_t)st->n_pts;
  int64_t *fid = realloc(st->frame_id, sizeof *fid * (size_t)cap);
  if (fid) st->frame_id = fid;
  double *t = realloc(st->time, sizeof *t * (size_t)cap);
  if (t) st->time = t;
  double *m = realloc(st->model, sizeof *m * np3 * (size_t)cap);
  if (m) st->model = m;
  if (!fid || !t || !m) return CSPH_ERR_NOMEM;
  st->cap_frames = cap;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *vs, double t, double dt) {
  state *st = vs;
  csph_view xv;
  CSPH_TRY(ctx->api->field(ctx, "x", CSPH_READ, &xv));
  size_t np3 = 3 * (size_t)st->n_pts;
  double t1 = t + dt, slack = 1e-9 * dt;
  if (st->c.record) { /* the frames this step reaches */
    for (;;) {
      double tf = st->c.every > 0 ? st->n_frames * st->c.every : t1;
      if (tf > t1 + slack) break;
      CSPH_TRY(grow_frames(st));
      st->frame_id[st->n_frames] = st->n_frames;
      st->time[st->n_frames] = tf;
      st->n_frames++;
      if (st->c.every == 0) break;
    }
  }
  double *cur = st->cur;
  interpolate(st, xv.data, cur);
  for (; st->next < st->n_frames && st->time[st->next] <= t1 + slack; st->next++) {
    double s = dt > 0 ? (st->time[st->next] - st->t_prev) / (t1 - st->t_prev) : 1;
    s = fmin(1, fmax(0, s));
    double *now = st->model + np3 * (size_t)st->next;
    for (size_t k = 0; k < np3; k++) now[k] = st->prev[k] + s * (cur[k] - st->prev[k]);
  }
  st->cur = st->prev; /* this step's positions become the previous ones */
  st->prev = cur;
  st->t_prev = t1;
  return CSPH_OK;
}

/* Writes the model's tracks, with noise, through a temporary file and a rename. */
static int write_tracks(csph_ctx *ctx, state *st) {
  char tmp[4200];
  snprintf(tmp, sizeof tmp, "%s.tmp", st->c.record);
  FILE *f = fopen(tmp, "w");
  if (f == NULL)
    return ctx->api->error(ctx, CSPH_ERR_IO, "record: cannot write %s: %s", tmp, strerror(errno));
  rng r;
  rng_seed(&r, (uint64_t)st->c.seed ^ 0x5eedf00dull);
  fprintf(f,
          "# cardiosph point tracks: %d points, %d frames; Gaussian noise of %g mm per "
          "coordinate, seed %lld\npoint,frame,time_s,x_mm,y_mm,z_mm\n",
          st->n_pts, st->n_frames, st->c.noise * 1e3, (long long)st->c.seed);
  for (int fr = 0; fr < st->n_frames; fr++)
    for (int p = 0; p < st->n_pts; p++) {
      const double *q = st->model + 3 * ((size_t)fr * (size_t)st->n_pts + (size_t)p);
      double y[3];
      for (int a = 0; a < 3; a++) y[a] = q[a] + st->c.noise * rng_normal(&r);
      fprintf(f, "%d,%d,%.9g,%.9g,%.9g,%.9g\n", p, fr, st->time[fr], y[0] * 1e3, y[1] * 1e3,
              y[2] * 1e3);
    }
  int ok = fflush(f) == 0 && !ferror(f);
  ok &= fclose(f) == 0;
  if (!ok || rename(tmp, st->c.record) != 0) {
    remove(tmp);
    return ctx->api->error(ctx, CSPH_ERR_IO, "record: cannot write %s", st->c.record);
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *vs) {
  state *st = vs;
  const csph_api *api = ctx->api;
  if (st->c.record) {
    CSPH_TRY(write_tracks(ctx, st));
    CSPH_TRY(api->metric(ctx, "points", st->n_pts));
    return api->metric(ctx, "frames", st->n_frames);
  }
  if (st->next < st->n_frames)
    return api->error(ctx, CSPH_ERR_INPUT,
                      "%s: frame %lld at %g s comes after the run's end at %g s: set time.end "
                      "to %g s or later",
                      st->path, (long long)st->frame_id[st->next], st->time[st->next], st->t_prev,
                      st->time[st->n_frames - 1]);
  double total = 0, worst = 0;
  long long pairs = 0;
  size_t np = (size_t)st->n_pts;
  for (int f = 1; f < st->n_frames; f++) {
    double sum = 0;
    long long cnt = 0;
    for (size_t p = 0; p < np; p++) {
      const double *d = st->data + 3 * ((size_t)f * np + p),
                   *m = st->model + 3 * ((size_t)f * np + p);
      if (isnan(d[0])) continue;
      double e2 = 0;
      for (int a = 0; a < 3; a++) e2 += (m[a] - d[a]) * (m[a] - d[a]);
      sum += e2;
      worst = fmax(worst, e2);
      cnt++;
    }
    char name[64];
    snprintf(name, sizeof name, "frame.%lld.time", (long long)st->frame_id[f]);
    CSPH_TRY(api->metric(ctx, name, st->time[f]));
    snprintf(name, sizeof name, "frame.%lld.rmsd", (long long)st->frame_id[f]);
    CSPH_TRY(api->metric(ctx, name, cnt ? sqrt(sum / (double)cnt) : NAN));
    total += sum;
    pairs += cnt;
  }
  if (pairs == 0)
    return api->error(ctx, CSPH_ERR_INPUT, "%s: no point is tracked after frame 0", st->path);
  CSPH_TRY(api->metric(ctx, "rmsd", sqrt(total / (double)pairs)));
  CSPH_TRY(api->metric(ctx, "max_distance", sqrt(worst)));
  CSPH_TRY(api->metric(ctx, "points", st->n_pts));
  CSPH_TRY(api->metric(ctx, "pairs", (double)pairs));
  return api->metric(ctx, "frames", st->n_frames - 1);
}

static void destroy(void *vs) {
  state *st = vs;
  if (st == NULL) return;
  free(st->point_id);
  free(st->frame_id);
  free(st->time);
  free(st->ref);
  free(st->data);
  free(st->model);
  free(st->w_idx);
  free(st->w);
  free(st->prev);
  free(st->cur);
  free(st);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/point_tracks",
    .kind = CSPH_KIND_OTHER,
    .summary = "Tracked material points against the model (RMS distance over frames, the fit's "
               "objective), or synthetic tracks",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
