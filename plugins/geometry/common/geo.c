/* Helpers shared by the geometry plug-ins; see geo.h. */
#include "geo.h"

#include "scatter.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int grow(void **p, size_t elem, csph_index cap) {
  void *q = realloc(*p, elem * (size_t)cap);
  if (q == NULL) return -1;
  *p = q;
  return 0;
}

csph_index geo_push(geo_cloud *c, const double x[3], double volume) {
  if (c->n == c->cap) {
    csph_index nc = c->cap ? 2 * c->cap : 1024;
    if (grow((void **)&c->X, 3 * sizeof(double), nc) || grow((void **)&c->V, sizeof(double), nc))
      return -1;
    if ((c->has & GEO_TRANSMURAL) && grow((void **)&c->transmural, sizeof(double), nc)) return -1;
    if ((c->has & GEO_FRAME) && (grow((void **)&c->e_circ, 3 * sizeof(double), nc) ||
                                 grow((void **)&c->e_long, 3 * sizeof(double), nc)))
      return -1;
    c->cap = nc;
  }
  csph_index i = c->n++;
  memcpy(c->X + 3 * i, x, 3 * sizeof(double));
  c->V[i] = volume;
  return i;
}

geo_set *geo_find_set(geo_cloud *c, const char *name) {
  for (int k = 0; k < c->n_sets; k++)
    if (strcmp(c->sets[k].name, name) == 0) return &c->sets[k];
  return NULL;
}

int geo_tag(geo_cloud *c, const char *name, csph_index i, const double normal[3], double area) {
  geo_set *s = geo_find_set(c, name);
  if (s == NULL) {
    geo_set *ns = realloc(c->sets, sizeof *ns * (size_t)(c->n_sets + 1));
    if (ns == NULL) return -1;
    c->sets = ns;
    s = &c->sets[c->n_sets++];
    memset(s, 0, sizeof *s);
    s->name = name;
    s->surface = normal != NULL;
  }
  if (s->n == s->cap) {
    csph_index nc = s->cap ? 2 * s->cap : 256;
    if (grow((void **)&s->idx, sizeof(csph_index), nc) ||
        grow((void **)&s->normal, 3 * sizeof(double), nc) ||
        grow((void **)&s->area, sizeof(double), nc))
      return -1;
    s->cap = nc;
  }
  s->idx[s->n] = i;
  if (normal)
    memcpy(s->normal + 3 * s->n, normal, 3 * sizeof(double));
  else
    memset(s->normal + 3 * s->n, 0, 3 * sizeof(double));
  s->area[s->n] = area;
  s->n++;
  return 0;
}

static void free_arrays(geo_cloud *c) {
  free(c->X);
  free(c->V);
  free(c->transmural);
  free(c->e_circ);
  free(c->e_long);
  c->X = c->V = c->transmural = c->e_circ = c->e_long = NULL;
  for (int k = 0; k < c->n_sets; k++) {
    free(c->sets[k].idx);
    free(c->sets[k].normal);
    c->sets[k].idx = NULL;
    c->sets[k].normal = NULL;
  }
}

void geo_free(geo_cloud *c) {
  if (c == NULL) return;
  free_arrays(c);
  for (int k = 0; k < c->n_sets; k++) free(c->sets[k].area);
  free(c->sets);
  memset(c, 0, sizeof *c);
}

static int copy_field(csph_ctx *ctx, const char *name, const double *src, int ncomp, csph_index n) {
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, name, CSPH_READ | CSPH_WRITE, &v));
  if (v.data == NULL) return CSPH_OK; /* on demand, and nobody asked */
  if (src == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "field '%s' is needed but this cloud has no %s",
                           name, name);
  memcpy(v.data, src, sizeof(double) * (size_t)ncomp * (size_t)n);
  return CSPH_OK;
}

static int write_wall(csph_ctx *ctx, const geo_cloud *c) {
  csph_view dv, nv;
  CSPH_TRY(ctx->api->field(ctx, "wall_distance", CSPH_READ | CSPH_WRITE, &dv));
  CSPH_TRY(ctx->api->field(ctx, "wall_normal", CSPH_READ | CSPH_WRITE, &nv));
  double *dist = dv.data, *nrm = nv.data;
  if (dist == NULL && nrm == NULL) return CSPH_OK;
  const geo_solid *w = &c->wall;
  if (w->surface == NULL) { /* a plug-in that knows the surface of some of its bodies only */
    for (csph_index i = 0; i < c->n; i++) {
      if (dist) dist[i] = NAN;
      for (int a = 0; nrm && a < 3; a++) nrm[3 * i + a] = NAN;
    }
    return CSPH_OK;
  }
  double ext = 0; /* below 1e-9 of the body's size a particle is on its surface */
  for (int a = 0; a < 3; a++) ext = fmax(ext, w->hi[a] - w->lo[a]);
#pragma omp parallel for schedule(dynamic, 256)
  for (csph_index i = 0; i < c->n; i++) {
    const double *x = c->X + 3 * i;
    double cp[3], d = w->surface(w->ud, x, INFINITY, cp), n[3] = {0, 0, 0};
    int in = !w->inside || w->inside(w->ud, x);
    if (!(d < INFINITY)) d = 0;
    if (d > 1e-9 * ext)
      for (int a = 0; a < 3; a++) n[a] = (in ? cp[a] - x[a] : x[a] - cp[a]) / d;
    if (dist) dist[i] = in ? d : 0;
    if (nrm) memcpy(nrm + 3 * i, n, sizeof n);
  }
  return CSPH_OK;
}

int geo_write(csph_ctx *ctx, geo_cloud *c) {
  csph_particles p;
  CSPH_TRY(ctx->api->particles(ctx, &p));
  if (p.n_total != c->n)
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "cloud has %d particles, kernel %d", (int)c->n,
                           (int)p.n_total);
  CSPH_TRY(copy_field(ctx, "X", c->X, 3, c->n));
  CSPH_TRY(copy_field(ctx, "volume", c->V, 1, c->n));
  if (c->has & GEO_TRANSMURAL) CSPH_TRY(copy_field(ctx, "transmural", c->transmural, 1, c->n));
  if (c->has & GEO_FRAME) {
    CSPH_TRY(copy_field(ctx, "e_circ", c->e_circ, 3, c->n));
    CSPH_TRY(copy_field(ctx, "e_long", c->e_long, 3, c->n));
  }
  if (c->wall.surface || c->wall_unknown) CSPH_TRY(write_wall(ctx, c));
  for (int k = 0; k < c->n_sets; k++) {
    geo_set *s = &c->sets[k];
    CSPH_TRY(ctx->api->set_define(ctx, s->name, s->n, s->idx, s->surface ? s->normal : NULL,
                                  s->surface ? s->area : NULL));
  }
  c->volume_sum = 0;
  for (csph_index i = 0; i < c->n; i++) c->volume_sum += c->V[i];
  c->particles = c->n;
  free_arrays(c); /* the registry holds the data now; set areas stay for the metrics */
  return CSPH_OK;
}

int geo_metrics(csph_ctx *ctx, const geo_cloud *c, const char *const *set_names, int n_sets,
                double *areas) {
  CSPH_TRY(ctx->api->metric(ctx, "particles", (double)c->particles));
  CSPH_TRY(ctx->api->metric(ctx, "volume", c->volume_sum));
  for (int k = 0; k < c->n_sets; k++) {
    const geo_set *s = &c->sets[k];
    if (!s->surface) continue;
    double a = 0;
    for (csph_index q = 0; q < s->n; q++) a += s->area[q];
    char name[128];
    snprintf(name, sizeof name, "area.%s", s->name);
    CSPH_TRY(ctx->api->metric(ctx, name, a));
    for (int j = 0; j < n_sets; j++)
      if (areas && strcmp(set_names[j], s->name) == 0) areas[j] = a;
  }
  return CSPH_OK;
}

int geo_hook_init(csph_ctx *ctx, void *cloud) { return geo_write(ctx, cloud); }

int geo_hook_finalize(csph_ctx *ctx, void *cloud) { return geo_metrics(ctx, cloud, NULL, 0, NULL); }

void geo_hook_destroy(void *cloud) {
  geo_free(cloud);
  free(cloud);
}

/* ---- boxes ------------------------------------------------------------------------- */

static const char *face_name[3][2] = {{"x0", "x1"}, {"y0", "y1"}, {"z0", "z1"}};

typedef struct box_solid {
  double lo[3], hi[3];
} box_solid;

static int box_inside(void *ud, const double x[3]) {
  const box_solid *b = ud;
  for (int a = 0; a < 3; a++)
    if (!(x[a] > b->lo[a] && x[a] < b->hi[a])) return 0;
  return 1;
}

static double box_surface(void *ud, const double x[3], double limit, double cp[3]) {
  const box_solid *b = ud;
  double best = INFINITY;
  for (int a = 0; a < 3; a++)
    for (int side = 0; side < 2; side++) {
      double d = side ? b->hi[a] - x[a] : x[a] - b->lo[a];
      if (d < best) {
        best = d;
        memcpy(cp, x, 3 * sizeof(double));
        cp[a] = side ? b->hi[a] : b->lo[a];
      }
    }
  return best <= limit ? best : INFINITY;
}

void geo_box_wall(geo_cloud *c, const double lo[3], const double hi[3]) {
  for (int a = 0; a < 3; a++) c->wall_box[a] = lo[a], c->wall_box[3 + a] = hi[a];
  geo_solid s = {c->wall_box,
                 {lo[0], lo[1], lo[2]},
                 {hi[0], hi[1], hi[2]},
                 (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]),
                 NULL,
                 box_surface,
                 NULL};
  c->wall = s;
}

int geo_box(geo_cloud *c, const double origin[3], const double size[3], const int cells[3],
            int fill, double spacing, uint64_t seed, double jitter) {
  if (fill == GEO_RANDOM || fill == GEO_BLUE_NOISE) {
    double vol = size[0] * size[1] * size[2];
    double count = round(vol / (spacing * spacing * spacing));
    if (count < 1 || count > 1e9) return -1;
    if (fill == GEO_BLUE_NOISE) {
      box_solid b;
      for (int a = 0; a < 3; a++) {
        b.lo[a] = origin[a];
        b.hi[a] = origin[a] + size[a];
      }
      geo_solid s = {&b,
                     {b.lo[0], b.lo[1], b.lo[2]},
                     {b.hi[0], b.hi[1], b.hi[2]},
                     vol,
                     box_inside,
                     box_surface,
                     NULL};
      double dmin;
      if (geo_blue_noise(&s, spacing, seed, GEO_BLUE_NOISE_SWEEPS, c, &dmin) != CSPH_OK) return -1;
    } else {
      csph_index n = (csph_index)count;
      rng r;
      rng_seed(&r, seed);
      for (csph_index i = 0; i < n; i++) {
        double x[3];
        for (int a = 0; a < 3; a++) x[a] = origin[a] + size[a] * rng_uniform(&r);
        if (geo_push(c, x, vol / n) < 0) return -1;
      }
    }
    csph_index n = c->n;
    double face_area[3] = {size[1] * size[2], size[0] * size[2], size[0] * size[1]};
    /* Faces: particles within spacing/2 (blue noise: 3/4 spacing, its outer layer settles
       about spacing/2 inside); each face's exact area shared equally. */
    double band = (fill == GEO_BLUE_NOISE ? 0.75 : 0.5) * spacing;
    for (int a = 0; a < 3; a++)
      for (int side = 0; side < 2; side++) {
        double plane = origin[a] + side * size[a];
        csph_index count_face = 0;
        for (csph_index i = 0; i < n; i++) count_face += fabs(c->X[3 * i + a] - plane) < band;
        double nrm[3] = {0, 0, 0};
        nrm[a] = side ? 1 : -1;
        for (csph_index i = 0; i < n; i++)
          if (fabs(c->X[3 * i + a] - plane) < band &&
              geo_tag(c, face_name[a][side], i, nrm, face_area[a] / count_face) != 0)
            return -1;
      }
    return 0;
  }
  double d[3];
  for (int a = 0; a < 3; a++) d[a] = size[a] / cells[a];
  int np[3];
  for (int a = 0; a < 3; a++) np[a] = fill == GEO_VERTEX ? cells[a] + 1 : cells[a];
  rng jr;
  rng_seed(&jr, seed);
  for (int k = 0; k < np[2]; k++)
    for (int j = 0; j < np[1]; j++)
      for (int i = 0; i < np[0]; i++) {
        int ijk[3] = {i, j, k};
        double x[3], w[3];
        for (int a = 0; a < 3; a++) {
          int edge = ijk[a] == 0 || ijk[a] == np[a] - 1;
          x[a] = origin[a] + (fill == GEO_VERTEX ? ijk[a] : ijk[a] + 0.5) * d[a];
          w[a] = fill == GEO_VERTEX && edge ? 0.5 * d[a] : d[a]; /* dual-cell extent */
          /* Jitter: a uniform shift within +-jitter cells, none across a face a vertex
             particle lies on, and kept inside the box. */
          double u = rng_uniform(&jr);
          if (jitter > 0 && !(fill == GEO_VERTEX && edge))
            x[a] = fmin(origin[a] + size[a], fmax(origin[a], x[a] + (2 * u - 1) * jitter * d[a]));
        }
        csph_index id = geo_push(c, x, w[0] * w[1] * w[2]);
        if (id < 0) return -1;
        for (int a = 0; a < 3; a++)
          for (int side = 0; side < 2; side++) {
            if (ijk[a] != (side ? np[a] - 1 : 0)) continue;
            double nrm[3] = {0, 0, 0};
            nrm[a] = side ? 1 : -1;
            double area = w[(a + 1) % 3] * w[(a + 2) % 3];
            if (geo_tag(c, face_name[a][side], id, nrm, area) != 0) return -1;
          }
      }
  return 0;
}
