/* Relaxed random clouds; see scatter.h. */
#include "scatter.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

int geo_grid_build(csph_grid *g, const double *x, int n, double cell) {
  csph_grid_free(g);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < n; i++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], x[3 * i + a]);
      hi[a] = fmax(hi[a], x[3 * i + a]);
    }
  csph_grid_fit(g, lo, hi, cell, 8000000, 1.5);
  return csph_grid_points(g, x, n);
}

int geo_blue_noise(const geo_solid *m, double h, uint64_t seed, int relax, geo_cloud *c,
                   double *min_distance) {
  double count = round(m->volume / (h * h * h));
  if (!(count >= 1 && count <= 2e9)) return CSPH_ERR_INPUT;
  int n = (int)count;
  rng r;
  rng_seed(&r, seed);
  double *x = malloc(sizeof *x * 3 * (size_t)n), *dx = malloc(sizeof *dx * 3 * (size_t)n);
  unsigned char *far = malloc((size_t)n);
  csph_grid g = {0};
  if (x == NULL || dx == NULL || far == NULL) {
    free(x);
    free(dx);
    free(far);
    return CSPH_ERR_NOMEM;
  }
  int rc = CSPH_OK;
  double tries = 0; /* a solid that fills almost none of its box is refused, not looped on */
  for (int i = 0; i < n && rc == CSPH_OK;) {
    double y[3];
    for (int a = 0; a < 3; a++) y[a] = m->lo[a] + (m->hi[a] - m->lo[a]) * rng_uniform(&r);
    if (m->inside(m->ud, y)) memcpy(x + 3 * i++, y, sizeof y);
    if (++tries > 1e4 * (double)n + 1e6) rc = CSPH_ERR_INPUT;
  }
  /* Repulsion within R = 1.5 h, weight (1 - r/R)^2, a step of at most h/4; Jacobi sweeps, so
     the result does not depend on the threads. */
  const double R = 1.5 * h;
  for (int sweep = 0; sweep < relax && rc == CSPH_OK; sweep++) {
    if ((rc = geo_grid_build(&g, x, n, R)) != CSPH_OK) break;
    /* Particles in the grid's cell order: neighbours close in memory, here and in every
       later loop over the cloud. */
    for (int k = 0; k < n; k++) memcpy(dx + 3 * k, x + 3 * g.items[k], 3 * sizeof(double));
    memcpy(x, dx, sizeof *x * 3 * (size_t)n);
    for (int k = 0; k < n; k++) g.items[k] = k;
#pragma omp parallel for schedule(dynamic, 256)
    for (int i = 0; i < n; i++) {
      const double *p = x + 3 * i;
      double d[3] = {0, 0, 0};
      int64_t near[27];
      int nc = csph_grid_near(&g, p, near);
      for (int b = 0; b < nc; b++)
        for (int64_t q = g.start[near[b]]; q < g.start[near[b] + 1]; q++) {
          int o = g.items[q];
          if (o == i) continue;
          double e[3] = {p[0] - x[3 * o], p[1] - x[3 * o + 1], p[2] - x[3 * o + 2]};
          double rr = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
          if (rr >= R || rr == 0) continue;
          double w = (1 - rr / R) * (1 - rr / R) / rr;
          for (int a = 0; a < 3; a++) d[a] += w * e[a];
        }
      /* The surface repels like the mirror image of the particle, so that the outer layer
         settles about h/2 inside instead of piling up against it. */
      double cp[3], ds = m->surface(m->ud, p, 0.5 * R, cp);
      far[i] = ds > 0.6 * h; /* a step (at most h/4) cannot leave the solid, even when the
                                surface distance is only approximate */
      if (ds > 0 && 2 * ds < R) {
        double w = (1 - 2 * ds / R) * (1 - 2 * ds / R) / (2 * ds);
        for (int a = 0; a < 3; a++) d[a] += w * 2 * (p[a] - cp[a]);
      }
      double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double step = 0.5 * h * len;
      double s = len > 0 ? fmin(step, 0.25 * h) / len : 0;
      for (int a = 0; a < 3; a++) dx[3 * i + a] = s * d[a];
    }
#pragma omp parallel for schedule(dynamic, 256)
    for (int i = 0; i < n; i++) {
      double y[3] = {x[3 * i] + dx[3 * i], x[3 * i + 1] + dx[3 * i + 1],
                     x[3 * i + 2] + dx[3 * i + 2]};
      if (!far[i] && !m->inside(m->ud, y))
        for (int a = 0; a < 3; a++) y[a] = x[3 * i + a] + 0.5 * dx[3 * i + a];
      if (far[i] || m->inside(m->ud, y)) memcpy(x + 3 * i, y, sizeof y);
    }
  }
  /* Voronoi volumes, counted on a lattice of spacing h/4. */
  int *hits = calloc((size_t)n, sizeof *hits);
  if (rc == CSPH_OK && hits == NULL) rc = CSPH_ERR_NOMEM;
  if (rc == CSPH_OK) rc = geo_grid_build(&g, x, n, h);
  if (rc == CSPH_OK) {
    const double s = h / 4;
    int ns[3];
    for (int a = 0; a < 3; a++) ns[a] = (int)ceil((m->hi[a] - m->lo[a]) / s);
      /* One line of samples at a time: its crossings with the surface when the solid gives
         them (an odd number beyond a sample puts it inside), else the inside test. */
#pragma omp parallel for collapse(2) schedule(dynamic, 16)
    for (int k = 0; k < ns[2]; k++)
      for (int j = 0; j < ns[1]; j++) {
        double xs[GEO_MAX_CROSSINGS];
        double y = m->lo[1] + (j + 0.5) * s, z = m->lo[2] + (k + 0.5) * s;
        int nc = m->crossings ? m->crossings(m->ud, y, z, xs, GEO_MAX_CROSSINGS) : -1;
        int q = 0;
        for (int i = 0; i < ns[0]; i++) {
          double p[3] = {m->lo[0] + (i + 0.5) * s, y, z};
          if (nc >= 0) {
            while (q < nc && xs[q] <= p[0]) q++;
            if (!((nc - q) & 1)) continue;
          } else if (!m->inside(m->ud, p)) {
            continue;
          }
          csph_index o = 0; /* the grid holds n >= 1 particles: one is nearest */
          double d2;
          csph_grid_nearest(&g, x, p, 1, &o, &d2);
#pragma omp atomic
          hits[o]++;
        }
      }
  }
  if (rc == CSPH_OK) {
    double total = 0;
    for (int i = 0; i < n; i++) total += hits[i] > 0 ? hits[i] : 0.5;
    double dmin = INFINITY;
    for (int i = 0; i < n && rc == CSPH_OK; i++) {
      if (geo_push(c, x + 3 * i, m->volume * (hits[i] > 0 ? hits[i] : 0.5) / total) < 0)
        rc = CSPH_ERR_NOMEM;
    }
#pragma omp parallel for reduction(min : dmin) schedule(dynamic, 256)
    for (int i = 0; i < n; i++) {
      const double *p = x + 3 * i;
      int64_t near[27];
      int nc = csph_grid_near(&g, p, near);
      for (int b = 0; b < nc; b++)
        for (int64_t q = g.start[near[b]]; q < g.start[near[b] + 1]; q++) {
          int o = g.items[q];
          if (o == i) continue;
          double e[3] = {p[0] - x[3 * o], p[1] - x[3 * o + 1], p[2] - x[3 * o + 2]};
          dmin = fmin(dmin, sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
        }
    }
    *min_distance = dmin / h;
  }
  free(hits);
  csph_grid_free(&g);
  free(x);
  free(dx);
  free(far);
  return rc;
}
