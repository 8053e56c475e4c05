/* Filling a closed surface with particles; see fill.h. */
#include "fill.h"

#include "../common/scatter.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_CROSSINGS = 4096 };

/* ---- lattice ------------------------------------------------------------------------ */

/* Inside flags of the lattice cells' centres, one ray per row. */
static int classify_rows(const pc_mesh *m, const double lo[3], double h, const int n[3],
                         uint8_t *in) {
  int bad = 0;
#pragma omp parallel for collapse(2) schedule(dynamic, 16)
  for (int k = 0; k < n[2]; k++)
    for (int j = 0; j < n[1]; j++) {
      double xs[MAX_CROSSINGS];
      int nc =
          pc_mesh_crossings(m, lo[1] + (j + 0.5) * h, lo[2] + (k + 0.5) * h, xs, MAX_CROSSINGS);
      if (nc == MAX_CROSSINGS) {
#pragma omp atomic write
        bad = 1;
      }
      int q = 0;
      for (int i = 0; i < n[0]; i++) {
        double x = lo[0] + (i + 0.5) * h;
        while (q < nc && xs[q] <= x) q++;
        in[((int64_t)k * n[1] + j) * n[0] + i] = (uint8_t)((nc - q) & 1);
      }
    }
  return bad ? CSPH_ERR_INPUT : CSPH_OK;
}

static double inside_fraction(const pc_mesh *m, const double c[3], double h) {
  int count = 0;
  for (int a = 0; a < 4; a++)
    for (int b = 0; b < 4; b++)
      for (int d = 0; d < 4; d++) {
        double x[3] = {c[0] + ((a + 0.5) / 4 - 0.5) * h, c[1] + ((b + 0.5) / 4 - 0.5) * h,
                       c[2] + ((d + 0.5) / 4 - 0.5) * h};
        count += pc_mesh_inside(m, x);
      }
  return count / 64.0;
}

static int fill_lattice(csph_ctx *ctx, const pc_mesh *m, double h, geo_cloud *c,
                        pc_fill_stats *st) {
  int n[3];
  double lo[3];
  int64_t cells = 1;
  for (int a = 0; a < 3; a++) {
    n[a] = (int)ceil((m->hi[a] - m->lo[a]) / h) + 2; /* one cell of margin each side */
    lo[a] = m->lo[a] - h;
    cells *= n[a];
  }
  if (cells > 300000000 || m->volume / (h * h * h) > 2e9) /* 9 bytes a cell */
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "resolution %g m is too fine for this surface (%lld lattice cells)", h,
                           (long long)cells);
  uint8_t *in = malloc((size_t)cells);
  float *frac = malloc(sizeof *frac * (size_t)cells);
  int *idx = malloc(sizeof *idx * (size_t)cells);
  if (in == NULL || frac == NULL || idx == NULL) {
    free(in);
    free(frac);
    free(idx);
    return CSPH_ERR_NOMEM;
  }
  int rc = classify_rows(m, lo, h, n, in);
  if (rc != CSPH_OK) {
    free(in);
    free(frac);
    free(idx);
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "a lattice row crosses the surface more than %d "
                           "times",
                           MAX_CROSSINGS);
  }
  /* Cut cells: inside ones within half a diagonal of the surface, and outside ones beside an
     inside cell; their inside fraction by sampling. */
#pragma omp parallel for schedule(dynamic, 4096)
  for (int64_t q = 0; q < cells; q++) {
    int i = (int)(q % n[0]), j = (int)((q / n[0]) % n[1]), k = (int)(q / ((int64_t)n[0] * n[1]));
    frac[q] = in[q] ? 1.0f : 0.0f;
    int near = in[q];
    if (!in[q])
      for (int dk = -1; dk <= 1 && !near; dk++)
        for (int dj = -1; dj <= 1 && !near; dj++)
          for (int di = -1; di <= 1 && !near; di++) {
            int a = i + di, b = j + dj, e = k + dk;
            if (a >= 0 && a < n[0] && b >= 0 && b < n[1] && e >= 0 && e < n[2])
              near = in[((int64_t)e * n[1] + b) * n[0] + a];
          }
    if (!near) continue;
    double x[3] = {lo[0] + (i + 0.5) * h, lo[1] + (j + 0.5) * h, lo[2] + (k + 0.5) * h};
    if (pc_mesh_nearest(m, x, 0.8661 * h, NULL, NULL) < 0.8661 * h)
      frac[q] = (float)inside_fraction(m, x, h);
  }
  csph_index count = 0;
  for (int64_t q = 0; q < cells; q++) {
    idx[q] = -1;
    if (!in[q]) continue;
    int i = (int)(q % n[0]), j = (int)((q / n[0]) % n[1]), k = (int)(q / ((int64_t)n[0] * n[1]));
    double x[3] = {lo[0] + (i + 0.5) * h, lo[1] + (j + 0.5) * h, lo[2] + (k + 0.5) * h};
    idx[q] = (int)count++;
    if (geo_push(c, x, frac[q] * h * h * h) < 0) rc = CSPH_ERR_NOMEM;
  }
  /* The inside part of a cut cell whose centre is outside goes to an inside face neighbour,
     else to any inside neighbour. */
  double lost = 0;
  for (int64_t q = 0; q < cells && rc == CSPH_OK; q++) {
    if (in[q] || frac[q] == 0) continue;
    int i = (int)(q % n[0]), j = (int)((q / n[0]) % n[1]), k = (int)(q / ((int64_t)n[0] * n[1]));
    int to = -1;
    for (int pass = 0; pass < 2 && to < 0; pass++)
      for (int dk = -1; dk <= 1 && to < 0; dk++)
        for (int dj = -1; dj <= 1 && to < 0; dj++)
          for (int di = -1; di <= 1 && to < 0; di++) {
            if (pass == 0 && abs(di) + abs(dj) + abs(dk) != 1) continue;
            int a = i + di, b = j + dj, e = k + dk;
            if (a >= 0 && a < n[0] && b >= 0 && b < n[1] && e >= 0 && e < n[2])
              to = idx[((int64_t)e * n[1] + b) * n[0] + a];
          }
    if (to >= 0)
      c->V[to] += frac[q] * h * h * h;
    else
      lost += frac[q] * h * h * h;
  }
  st->lost_volume = lost;
  st->min_distance = 1;
  free(in);
  free(frac);
  free(idx);
  return rc;
}

/* ---- blue noise ------------------------------------------------------------------------- */

static int mesh_inside(void *ud, const double x[3]) { return pc_mesh_inside(ud, x); }

static double mesh_surface(void *ud, const double x[3], double limit, double cp[3]) {
  return pc_mesh_nearest(ud, x, limit, NULL, cp);
}

static int mesh_crossings(void *ud, double y, double z, double *xs, int max) {
  return pc_mesh_crossings(ud, y, z, xs, max);
}

static int fill_blue_noise(csph_ctx *ctx, const pc_mesh *m, double h, uint64_t seed, int relax,
                           geo_cloud *c, pc_fill_stats *st) {
  geo_solid s = {(void *)m,
                 {m->lo[0], m->lo[1], m->lo[2]},
                 {m->hi[0], m->hi[1], m->hi[2]},
                 m->volume,
                 mesh_inside,
                 mesh_surface,
                 mesh_crossings};
  int rc = geo_blue_noise(&s, h, seed, relax, c, &st->min_distance);
  if (rc == CSPH_ERR_INPUT)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "resolution %g m is too fine (%g particles)", h,
                           m->volume / (h * h * h));
  st->relax_sweeps = relax;
  return rc;
}

/* ---- surface patches -------------------------------------------------------------------- */

static int tag_patches(const pc_mesh *m, double h, char *const *names, geo_cloud *c) {
  int *per = malloc(sizeof *per * ((size_t)m->nt + 1));
  if (per == NULL) return CSPH_ERR_NOMEM;
  int64_t total = 0;
  for (int t = 0; t < m->nt; t++) {
    const int *v = m->tri + 3 * t;
    double len = 0;
    for (int k = 0; k < 3; k++) {
      const double *a = m->v + 3 * v[k], *b = m->v + 3 * v[(k + 1) % 3];
      len = fmax(len, sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                           (a[2] - b[2]) * (a[2] - b[2])));
    }
    per[t] = (int)fmin(ceil(len / (h / 3)), 1000);
    if (per[t] < 1) per[t] = 1;
    total += (int64_t)per[t] * per[t];
  }
  int64_t *first = malloc(sizeof *first * ((size_t)m->nt + 1));
  csph_index *owner = malloc(sizeof *owner * (size_t)(total ? total : 1));
  csph_grid g = {0};
  int rc = first && owner ? geo_grid_build(&g, c->X, (int)c->n, h) : CSPH_ERR_NOMEM;
  if (rc == CSPH_OK) {
    first[0] = 0;
    for (int t = 0; t < m->nt; t++) first[t + 1] = first[t] + (int64_t)per[t] * per[t];
#pragma omp parallel for schedule(dynamic, 64)
    for (int t = 0; t < m->nt; t++) {
      const int *v = m->tri + 3 * t;
      const double *A = m->v + 3 * v[0], *B = m->v + 3 * v[1], *C = m->v + 3 * v[2];
      int s = per[t];
      int64_t q = first[t];
      /* The s^2 sub-triangles of the regular subdivision, by their centroids. */
      for (int i = 0; i < s; i++)
        for (int j = 0; i + j < s; j++)
          for (int up = 0; up < 2; up++) {
            if (up == 1 && i + j + 2 > s) continue;
            double bu = (i + (up ? 2.0 : 1.0) / 3) / s, bv = (j + (up ? 2.0 : 1.0) / 3) / s;
            double p[3];
            for (int a = 0; a < 3; a++) p[a] = A[a] + bu * (B[a] - A[a]) + bv * (C[a] - A[a]);
            double d2;
            csph_grid_nearest(&g, c->X, p, 1, &owner[q], &d2);
            q++;
          }
    }
    double *area = calloc((size_t)c->n, sizeof *area), *nrm = calloc(3 * (size_t)c->n, sizeof *nrm);
    if (area == NULL || nrm == NULL) rc = CSPH_ERR_NOMEM;
    for (int p = 0; p < m->n_names && rc == CSPH_OK; p++) {
      memset(area, 0, sizeof *area * (size_t)c->n);
      memset(nrm, 0, sizeof *nrm * 3 * (size_t)c->n);
      for (int t = 0; t < m->nt; t++) {
        if (m->patch[t] != p) continue;
        double n[3], a = pc_mesh_triangle(m, t, n) / ((double)per[t] * per[t]);
        for (int64_t q = first[t]; q < first[t + 1]; q++) {
          area[owner[q]] += a;
          for (int k = 0; k < 3; k++) nrm[3 * owner[q] + k] += a * n[k];
        }
      }
      for (csph_index i = 0; i < c->n && rc == CSPH_OK; i++) {
        if (area[i] == 0) continue;
        double *n = nrm + 3 * i, len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double u[3] = {len > 0 ? n[0] / len : 0, len > 0 ? n[1] / len : 0,
                       len > 0 ? n[2] / len : 0};
        if (geo_tag(c, names[p], i, u, area[i]) != 0) rc = CSPH_ERR_NOMEM;
      }
    }
    free(area);
    free(nrm);
  }
  csph_grid_free(&g);
  free(per);
  free(first);
  free(owner);
  return rc;
}

int pc_fill(csph_ctx *ctx, const pc_mesh *m, int mode, double h, uint64_t seed, int relax,
            char *const *names, geo_cloud *c, pc_fill_stats *stats) {
  memset(stats, 0, sizeof *stats);
  if (m->volume / (h * h * h) < 8)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "resolution %g m is too coarse for a solid of %g m^3 (fewer than 8 "
                           "particles)",
                           h, m->volume);
  int rc = mode == PC_FILL_LATTICE ? fill_lattice(ctx, m, h, c, stats)
                                   : fill_blue_noise(ctx, m, h, seed, relax, c, stats);
  if (rc != CSPH_OK) return rc;
  return tag_patches(m, h, names, c);
}
