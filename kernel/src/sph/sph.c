/* SPH services in the reference configuration; see sph.h. */
#include "sph/sph.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cardiosph/plugin_util.h"

/* ---- 3x3 helpers ------------------------------------------------------------------- */

double csk_mat3_det(const double a[9]) {
  return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
         a[2] * (a[3] * a[7] - a[4] * a[6]);
}

double csk_mat3_inv(const double a[9], double inv[9]) {
  double c[9] = {a[4] * a[8] - a[5] * a[7], a[2] * a[7] - a[1] * a[8], a[1] * a[5] - a[2] * a[4],
                 a[5] * a[6] - a[3] * a[8], a[0] * a[8] - a[2] * a[6], a[2] * a[3] - a[0] * a[5],
                 a[3] * a[7] - a[4] * a[6], a[1] * a[6] - a[0] * a[7], a[0] * a[4] - a[1] * a[3]};
  double det = a[0] * c[0] + a[1] * c[3] + a[2] * c[6];
  if (det != 0.0)
    for (int k = 0; k < 9; k++) inv[k] = c[k] / det;
  return det;
}

double csk_mat3_norm1(const double a[9]) {
  double best = 0;
  for (int col = 0; col < 3; col++) {
    double s = fabs(a[col]) + fabs(a[3 + col]) + fabs(a[6 + col]);
    if (s > best) best = s;
  }
  return best;
}

/* ---- cell grid --------------------------------------------------------------------- */

typedef csph_grid grid; /* plugin_util.h's, shared with the plug-ins */

/* About 8 particles' worth of cells at most: a tiny support on a big box would otherwise ask
   for billions of empty cells. Bigger cells stay correct. */
static int grid_build(grid *g, const double *X, csph_index n, double cell, csk_err *e) {
  memset(g, 0, sizeof *g);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (csph_index i = 0; i < n; i++)
    for (int a = 0; a < 3; a++) {
      double v = X[3 * i + a];
      if (!isfinite(v))
        return csk_err_set(e, CSPH_ERR_INPUT, "particle %d has a non-finite position", (int)i);
      if (v < lo[a]) lo[a] = v;
      if (v > hi[a]) hi[a] = v;
    }
  csph_grid_fit(g, lo, hi, cell, 8 * (int64_t)n + 1024, 1.26);
  if (csph_grid_points(g, X, n) != CSPH_OK)
    return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for the cell list");
  return CSPH_OK;
}

/* ---- k-th nearest distance --------------------------------------------------------- */

static double select_kth(double *a, long n, long k) {
  long lo = 0, hi = n - 1;
  while (lo < hi) {
    double pivot = a[lo + (hi - lo) / 2];
    long i = lo, j = hi;
    while (i <= j) {
      while (a[i] < pivot) i++;
      while (a[j] > pivot) j--;
      if (i <= j) {
        double t = a[i];
        a[i] = a[j];
        a[j] = t;
        i++;
        j--;
      }
    }
    if (k <= j)
      hi = j;
    else if (k >= i)
      lo = i;
    else
      return a[k];
  }
  return a[k];
}

typedef struct dbuf {
  double *v;
  long n, cap;
} dbuf;

static int dbuf_push(dbuf *b, double x) {
  if (b->n == b->cap) {
    long nc = b->cap ? b->cap * 2 : 256;
    double *nv = realloc(b->v, sizeof *nv * (size_t)nc);
    if (nv == NULL) return -1;
    b->v = nv;
    b->cap = nc;
  }
  b->v[b->n++] = x;
  return 0;
}

/* Support radius enclosing about k neighbours of particle i: halfway between the k-th
   and (k+1)-th nearest distances, found by widening rings of cells. */
static double target_radius(const grid *g, const double *X, csph_index i, int k, dbuf *buf,
                            int *oom) {
  int c[3];
  csph_grid_cell(g, X + 3 * i, c);
  int max_ring = g->dims[0];
  if (g->dims[1] > max_ring) max_ring = g->dims[1];
  if (g->dims[2] > max_ring) max_ring = g->dims[2];
  for (int ring = 1;; ring++) {
    buf->n = 0;
    for (int z = c[2] - ring; z <= c[2] + ring; z++) {
      if (z < 0 || z >= g->dims[2]) continue;
      for (int y = c[1] - ring; y <= c[1] + ring; y++) {
        if (y < 0 || y >= g->dims[1]) continue;
        for (int x = c[0] - ring; x <= c[0] + ring; x++) {
          if (x < 0 || x >= g->dims[0]) continue;
          int64_t id = csph_grid_id(g, x, y, z);
          for (int64_t p = g->start[id]; p < g->start[id + 1]; p++) {
            csph_index j = g->items[p];
            if (j == i) continue;
            double d2 = 0;
            for (int a = 0; a < 3; a++) {
              double dx = X[3 * j + a] - X[3 * i + a];
              d2 += dx * dx;
            }
            if (dbuf_push(buf, d2) != 0) {
              *oom = 1;
              return 0;
            }
          }
        }
      }
    }
    int covered = ring >= max_ring;
    if (buf->n >= k + 1) {
      double dk = select_kth(buf->v, buf->n, k - 1);
      double dk1 = INFINITY;
      for (long q = k; q < buf->n; q++)
        if (buf->v[q] < dk1) dk1 = buf->v[q];
      double reach = ring * g->cell;
      if (covered || dk1 <= reach * reach) return 0.5 * (sqrt(dk) + sqrt(dk1));
    } else if (covered) {
      /* Fewer particles than the target in the whole cloud: take them all. */
      double far = 0;
      for (long q = 0; q < buf->n; q++)
        if (buf->v[q] > far) far = buf->v[q];
      return buf->n ? 1.05 * sqrt(far) : 0;
    }
  }
}

/* ---- neighbour lists --------------------------------------------------------------- */

void csk_nbr_free(csk_nbr *nb) {
  if (nb == NULL) return;
  free(nb->offset);
  free(nb->j);
  free(nb->r);
  free(nb->w);
  free(nb->dwdr);
  free(nb->d2wdr2);
  free(nb->grad_w);
  free(nb->h);
  free(nb->support);
  free(nb->w_self);
  free(nb->L);
  free(nb->g);
  free(nb->cond);
  free(nb);
}

static int pair_in(const double *R, int fixed, double Rfix, csph_index i, csph_index j, double d2) {
  double Rij = fixed ? Rfix : 0.5 * (R[i] + R[j]);
  return d2 < Rij * Rij;
}

/* Visits the 27 cells around particle i and counts its neighbours; with j_out and r_out,
   also writes them (unsorted). Sets *coincide when a neighbour sits on i. */
static int64_t scan_block(const grid *g, const double *X, const double *R, int fixed, double Rfix,
                          csph_index i, csph_index *j_out, double *r_out, int *coincide) {
  int c[3];
  csph_grid_cell(g, X + 3 * i, c);
  int64_t q = 0;
  for (int z = c[2] - 1; z <= c[2] + 1; z++) {
    if (z < 0 || z >= g->dims[2]) continue;
    for (int y = c[1] - 1; y <= c[1] + 1; y++) {
      if (y < 0 || y >= g->dims[1]) continue;
      for (int x = c[0] - 1; x <= c[0] + 1; x++) {
        if (x < 0 || x >= g->dims[0]) continue;
        int64_t id = csph_grid_id(g, x, y, z);
        for (int64_t p = g->start[id]; p < g->start[id + 1]; p++) {
          csph_index j = g->items[p];
          if (j == i) continue;
          double d2 = 0;
          for (int a = 0; a < 3; a++) {
            double dx = X[3 * j + a] - X[3 * i + a];
            d2 += dx * dx;
          }
          if (!pair_in(R, fixed, Rfix, i, j, d2)) continue;
          if (j_out) {
            j_out[q] = j;
            r_out[q] = sqrt(d2);
            if (d2 == 0.0) *coincide = 1;
          }
          q++;
        }
      }
    }
  }
  return q;
}

static void sort_list(csph_index *j, double *r, int64_t n) {
  for (int64_t a = 1; a < n; a++) {
    csph_index kj = j[a];
    double kr = r[a];
    int64_t b = a - 1;
    while (b >= 0 && j[b] > kj) {
      j[b + 1] = j[b];
      r[b + 1] = r[b];
      b--;
    }
    j[b + 1] = kj;
    r[b + 1] = kr;
  }
}

int csk_nbr_build(const double *X, csph_index n, const csph_kernel_fn *k, const char *kname,
                  double fixed_support, int target, const csph_gid *gid, csk_nbr **out,
                  csk_err *e) {
  if (!(k->caps & CSPH_KCAP_DW) || k->eval == NULL || !(k->support > 0))
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "kernel %s provides no dW/dr; it cannot build "
                       "neighbour lists",
                       kname);
  int fixed = fixed_support > 0;
  if (!fixed && target <= 0)
    return csk_err_set(e, CSPH_ERR_INTERNAL, "neighbour request without support or target");
  csk_nbr *nb = calloc(1, sizeof *nb);
  if (nb == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
  nb->kfn = k;
  nb->fixed_support = fixed_support;
  nb->target = target;
  nb->support = malloc(sizeof *nb->support * (size_t)(n ? n : 1));
  nb->h = malloc(sizeof *nb->h * (size_t)(n ? n : 1));
  nb->offset = calloc((size_t)n + 1, sizeof *nb->offset);
  int rc = CSPH_OK;
  grid g = {0};
  if (!nb->support || !nb->h || !nb->offset) {
    rc = csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for neighbour lists");
    goto fail;
  }

  /* 1. Support radii. */
  if (fixed) {
    for (csph_index i = 0; i < n; i++) nb->support[i] = fixed_support;
  } else {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (csph_index i = 0; i < n; i++)
      for (int a = 0; a < 3; a++) {
        lo[a] = fmin(lo[a], X[3 * i + a]);
        hi[a] = fmax(hi[a], X[3 * i + a]);
      }
    double vol = 1;
    for (int a = 0; a < 3; a++) vol *= fmax(hi[a] - lo[a], 1e-12);
    double est = cbrt(3.0 * target * vol / (4.0 * CSK_PI * (n ? n : 1)));
    rc = grid_build(&g, X, n, est, e);
    if (rc != CSPH_OK) goto fail;
    int oom = 0;
#pragma omp parallel
    {
      dbuf buf = {0};
#pragma omp for schedule(dynamic, 64)
      for (csph_index i = 0; i < n; i++)
        nb->support[i] = target_radius(&g, X, i, target, &buf, &oom);
      free(buf.v);
    }
    csph_grid_free(&g);
    if (oom) {
      rc = csk_err_set(e, CSPH_ERR_NOMEM, "out of memory in the neighbour search");
      goto fail;
    }
  }
  double Rmax = 0;
  for (csph_index i = 0; i < n; i++) Rmax = fmax(Rmax, nb->support[i]);
  for (csph_index i = 0; i < n; i++) nb->h[i] = nb->support[i] / k->support;

  /* 2. Count, then fill, pairs from the 27 cells around each particle. */
  rc = grid_build(&g, X, n, Rmax > 0 ? Rmax : 1, e);
  if (rc != CSPH_OK) goto fail;
  const double *R = nb->support;
#pragma omp parallel for schedule(dynamic, 64)
  for (csph_index i = 0; i < n; i++)
    nb->offset[i + 1] = scan_block(&g, X, R, fixed, fixed_support, i, NULL, NULL, NULL);
  for (csph_index i = 0; i < n; i++) nb->offset[i + 1] += nb->offset[i];
  int64_t pairs = nb->offset[n];
  size_t np = (size_t)(pairs ? pairs : 1);
  nb->j = malloc(sizeof *nb->j * np);
  nb->r = malloc(sizeof *nb->r * np);
  nb->dwdr = malloc(sizeof *nb->dwdr * np);
  nb->grad_w = malloc(sizeof *nb->grad_w * 3 * np);
  if (k->caps & CSPH_KCAP_W) nb->w = malloc(sizeof *nb->w * np);
  if (k->caps & CSPH_KCAP_D2W) nb->d2wdr2 = malloc(sizeof *nb->d2wdr2 * np);
  if (k->caps & CSPH_KCAP_W_ZERO) nb->w_self = malloc(sizeof *nb->w_self * (size_t)(n ? n : 1));
  if (!nb->j || !nb->r || !nb->dwdr || !nb->grad_w || ((k->caps & CSPH_KCAP_W) && !nb->w) ||
      ((k->caps & CSPH_KCAP_D2W) && !nb->d2wdr2) || ((k->caps & CSPH_KCAP_W_ZERO) && !nb->w_self)) {
    rc = csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for %lld neighbour pairs", (long long)pairs);
    goto fail;
  }
  csph_index coincide_i = -1;
#pragma omp parallel for schedule(dynamic, 64)
  for (csph_index i = 0; i < n; i++) {
    int64_t o = nb->offset[i];
    int coincide = 0;
    scan_block(&g, X, R, fixed, fixed_support, i, nb->j + o, nb->r + o, &coincide);
    sort_list(nb->j + o, nb->r + o, nb->offset[i + 1] - o);
    if (coincide) {
#pragma omp atomic write
      coincide_i = i;
    }
  }
  csph_grid_free(&g);
  if (coincide_i >= 0) {
    csph_index a = coincide_i, b = a;
    for (int64_t p = nb->offset[a]; p < nb->offset[a + 1]; p++)
      if (nb->r[p] == 0.0) b = nb->j[p];
    rc = csk_err_set(e, CSPH_ERR_INPUT,
                     "particles %lld and %lld coincide at (%g, %g, %g) m: remove duplicates "
                     "from the cloud",
                     (long long)(gid ? gid[a] : a), (long long)(gid ? gid[b] : b), X[3 * a],
                     X[3 * a + 1], X[3 * a + 2]);
    goto fail;
  }

  /* 3. Kernel values: one call per particle over its pairs. */
  int64_t maxc = 0, minc = n ? INT64_MAX : 0;
  for (csph_index i = 0; i < n; i++) {
    int64_t c = nb->offset[i + 1] - nb->offset[i];
    if (c > maxc) maxc = c;
    if (c < minc) minc = c;
  }
#pragma omp parallel
  {
    double *hij = malloc(sizeof *hij * (size_t)(maxc ? maxc : 1));
#pragma omp for schedule(dynamic, 64)
    for (csph_index i = 0; i < n; i++) {
      if (hij == NULL) continue;
      int64_t o = nb->offset[i], c = nb->offset[i + 1] - o;
      for (int64_t p = 0; p < c; p++) hij[p] = 0.5 * (nb->h[i] + nb->h[nb->j[o + p]]);
      k->eval((size_t)c, nb->r + o, hij, nb->w ? nb->w + o : NULL, nb->dwdr + o,
              nb->d2wdr2 ? nb->d2wdr2 + o : NULL);
      for (int64_t p = 0; p < c; p++) {
        csph_index j = nb->j[o + p];
        double s = nb->dwdr[o + p] / nb->r[o + p];
        for (int a = 0; a < 3; a++) nb->grad_w[3 * (o + p) + a] = s * (X[3 * i + a] - X[3 * j + a]);
      }
    }
    if (hij == NULL) {
#pragma omp atomic write
      rc = CSPH_ERR_NOMEM;
    }
    free(hij);
  }
  if (rc != CSPH_OK) {
    csk_err_set(e, rc, "out of memory evaluating the kernel");
    goto fail;
  }
  if (nb->w_self) {
    double *zeros = calloc((size_t)(n ? n : 1), sizeof *zeros);
    if (zeros == NULL) {
      rc = csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
      goto fail;
    }
    k->eval((size_t)n, zeros, nb->h, nb->w_self, NULL, NULL);
    free(zeros);
  }

  nb->pub.n = n;
  nb->pub.pairs = pairs;
  nb->pub.offset = nb->offset;
  nb->pub.j = nb->j;
  nb->pub.r = nb->r;
  nb->pub.w = nb->w;
  nb->pub.dwdr = nb->dwdr;
  nb->pub.d2wdr2 = nb->d2wdr2;
  nb->pub.grad_w = nb->grad_w;
  nb->pub.h = nb->h;
  nb->pub.support = nb->support;
  nb->pub.w_self = nb->w_self;
  nb->pub.kernel = kname;
  nb->pub.min_count = (csph_index)minc;
  nb->pub.max_count = (csph_index)maxc;
  nb->pub.mean_count = n ? (double)pairs / n : 0;
  nb->bytes =
      (size_t)pairs *
          (sizeof(csph_index) + sizeof(double) * (5 + (nb->w != NULL) + (nb->d2wdr2 != NULL))) +
      (size_t)n * sizeof(double) * (3 + (nb->w_self != NULL)) + ((size_t)n + 1) * sizeof(int64_t);
  *out = nb;
  return CSPH_OK;
fail:
  csph_grid_free(&g);
  csk_nbr_free(nb);
  return rc;
}

/* ---- corrected gradients ----------------------------------------------------------- */

int csk_nbr_correct(csk_nbr *nb, const double *X, const double *V, const csph_gid *gid,
                    int min_count, double max_cond, int fallback, csk_err *e) {
  if (nb->corrected_ready) return CSPH_OK;
  csph_index n = nb->pub.n;
  size_t np = (size_t)(nb->pub.pairs ? nb->pub.pairs : 1);
  nb->L = malloc(sizeof *nb->L * 9 * (size_t)(n ? n : 1));
  nb->g = malloc(sizeof *nb->g * 3 * np);
  nb->cond = malloc(sizeof *nb->cond * (size_t)(n ? n : 1));
  if (!nb->L || !nb->g || !nb->cond) {
    free(nb->L);
    free(nb->g);
    free(nb->cond);
    nb->L = nb->g = nb->cond = NULL;
    return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for corrected gradients");
  }
  enum { SHOW = 5 };
  csph_index bad[SHOW];
  int n_bad = 0;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    double K[9] = {0};
    int64_t o = nb->offset[i], c = nb->offset[i + 1] - o;
    for (int64_t p = o; p < o + c; p++) {
      csph_index j = nb->j[p];
      const double *gw = nb->grad_w + 3 * p;
      double dX[3] = {X[3 * j] - X[3 * i], X[3 * j + 1] - X[3 * i + 1],
                      X[3 * j + 2] - X[3 * i + 2]};
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) K[3 * a + b] += V[j] * gw[a] * dX[b];
    }
    double L[9];
    double det = csk_mat3_inv(K, L);
    double cond = det > 0 ? csk_mat3_norm1(K) * csk_mat3_norm1(L) : INFINITY;
    int ill = c < min_count || !(det > 0) || !(cond <= max_cond);
    if (ill) {
      for (int a = 0; a < 9; a++) L[a] = (a % 4 == 0) ? 1.0 : 0.0;
      cond = INFINITY; /* marks the particle for the report below */
#pragma omp atomic
      n_bad++;
    }
    memcpy(nb->L + 9 * i, L, sizeof L);
    nb->cond[i] = cond;
    for (int64_t p = o; p < o + c; p++) {
      const double *gw = nb->grad_w + 3 * p;
      for (int a = 0; a < 3; a++)
        nb->g[3 * p + a] = L[3 * a] * gw[0] + L[3 * a + 1] * gw[1] + L[3 * a + 2] * gw[2];
    }
  }
  /* The first ill-conditioned particles by index, whatever the thread order. */
  int shown = 0;
  for (csph_index i = 0; i < n && shown < SHOW && n_bad > 0; i++)
    if (!isfinite(nb->cond[i])) bad[shown++] = i;
  if (n_bad > 0 && !fallback) {
    csk_buf b;
    csk_buf_init(&b);
    for (int k = 0; k < shown; k++) {
      csph_index i = bad[k];
      csk_buf_printf(&b, "%s particle %lld at (%g, %g, %g) m with %lld neighbours", k ? ";" : "",
                     (long long)(gid ? gid[i] : i), X[3 * i], X[3 * i + 1], X[3 * i + 2],
                     (long long)(nb->offset[i + 1] - nb->offset[i]));
    }
    int rc =
        csk_err_set(e, CSPH_ERR_INPUT,
                    "corrected gradients: K_i is singular or ill-conditioned at %d "
                    "particle%s (too few or coplanar neighbours):%s%s. Hint: enlarge "
                    "sph.support_radius or sph.neighbours, remove isolated particles, or "
                    "set sph.ill_conditioned: uncorrected",
                    n_bad, n_bad == 1 ? "" : "s", csk_buf_str(&b), n_bad > shown ? "; ..." : "");
    csk_buf_free(&b);
    free(nb->L);
    free(nb->g);
    free(nb->cond);
    nb->L = nb->g = nb->cond = NULL;
    return rc;
  }
  nb->n_uncorrected = (csph_index)n_bad;
  nb->corr.L = nb->L;
  nb->corr.g = nb->g;
  nb->corr.cond = nb->cond;
  nb->corrected_ready = 1;
  nb->bytes += (size_t)n * 10 * sizeof(double) + np * 3 * sizeof(double);
  return CSPH_OK;
}

/* ---- volumes and surfaces ---------------------------------------------------------- */

int csk_sph_shepard(const csk_nbr *nb, double *V, csk_err *e) {
  if (nb->w == NULL || nb->w_self == NULL)
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "Shepard volumes need W(0), which kernel %s does not provide; choose "
                       "another sph.kernel or sph.volumes: geometry",
                       nb->pub.kernel);
  csph_index n = nb->pub.n;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    double s = nb->w_self[i];
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) s += nb->w[p];
    V[i] = 1.0 / s;
  }
  return CSPH_OK;
}

/* ---- tangent-plane Voronoi areas --------------------------------------------------- */

typedef struct pt2 {
  double x, y;
} pt2;

enum { POLY_MAX = 512 };

/* Keeps the part of the convex polygon where a x + b y <= c. */
static int clip(const pt2 *in, int n, double a, double b, double c, pt2 *out) {
  int m = 0;
  for (int k = 0; k < n && m < POLY_MAX - 1; k++) {
    pt2 p = in[k], q = in[(k + 1) % n];
    double fp = a * p.x + b * p.y - c, fq = a * q.x + b * q.y - c;
    if (fp <= 0) out[m++] = p;
    if ((fp < 0 && fq > 0) || (fp > 0 && fq < 0)) {
      double t = fp / (fp - fq);
      out[m++] = (pt2){p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
    }
  }
  return m;
}

static double poly_area(const pt2 *p, int n) {
  double s = 0;
  for (int k = 0; k < n; k++) s += p[k].x * p[(k + 1) % n].y - p[(k + 1) % n].x * p[k].y;
  return 0.5 * fabs(s);
}

static int cmp_pt(const void *a, const void *b) {
  const pt2 *p = a, *q = b;
  if (p->x != q->x) return p->x < q->x ? -1 : 1;
  return (p->y > q->y) - (p->y < q->y);
}

static double cross3(pt2 o, pt2 a, pt2 b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/* Convex hull, counter-clockwise (monotone chain); sorts pts. */
static int hull(pt2 *pts, int n, pt2 *h) {
  qsort(pts, (size_t)n, sizeof *pts, cmp_pt);
  int k = 0;
  for (int i = 0; i < n; i++) {
    while (k >= 2 && cross3(h[k - 2], h[k - 1], pts[i]) <= 0) k--;
    h[k++] = pts[i];
  }
  for (int i = n - 2, t = k + 1; i >= 0; i--) {
    while (k >= t && cross3(h[k - 2], h[k - 1], pts[i]) <= 0) k--;
    h[k++] = pts[i];
  }
  return k > 1 ? k - 1 : k;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Area of member i's Voronoi cell among the projected members pts[0..n) (i at the
   origin, not in pts). On a rim of the set, the neighbours leave a wide angular gap; the
   cell is cut there: by the gap's two edge rays when the gap exceeds half a turn (a
   convex rim or a corner), by the line across the gap's bisector when it is nearly half
   a turn (a straight or concave rim). The convex hull of the points bounds it too. */
static double voronoi_area(pt2 *pts, int n, double reach) {
  pt2 a[POLY_MAX], b[POLY_MAX], h[POLY_MAX];
  double ang[POLY_MAX];
  int m = 4;
  a[0] = (pt2){-reach, -reach};
  a[1] = (pt2){reach, -reach};
  a[2] = (pt2){reach, reach};
  a[3] = (pt2){-reach, reach};
  int na = 0;
  for (int k = 0; k < n && m > 0; k++) {
    double d2 = pts[k].x * pts[k].x + pts[k].y * pts[k].y;
    if (d2 == 0) continue;
    ang[na++] = atan2(pts[k].y, pts[k].x);
    m = clip(a, m, pts[k].x, pts[k].y, 0.5 * d2, b);
    memcpy(a, b, sizeof *a * (size_t)m);
  }
  if (na < 2) return 0;
  qsort(ang, (size_t)na, sizeof *ang, cmp_double);
  double gap = ang[0] + 2 * CSK_PI - ang[na - 1], from = ang[na - 1];
  for (int k = 1; k < na; k++)
    if (ang[k] - ang[k - 1] > gap) {
      gap = ang[k] - ang[k - 1];
      from = ang[k - 1];
    }
  double to = from + gap;
  if (gap > CSK_PI) {
    /* Occupied wedge: clockwise of the ray at `from`, counter-clockwise of the one at `to`. */
    m = clip(a, m, -sin(from), cos(from), 0, b);
    memcpy(a, b, sizeof *a * (size_t)m);
    m = clip(a, m, sin(to), -cos(to), 0, b);
    memcpy(a, b, sizeof *a * (size_t)m);
  } else if (gap > 5 * CSK_PI / 6) {
    double mid = from + 0.5 * gap; /* keep the side away from the gap */
    m = clip(a, m, cos(mid), sin(mid), 0, b);
    memcpy(a, b, sizeof *a * (size_t)m);
  }
  pts[n] = (pt2){0, 0};
  int nh = hull(pts, n + 1, h);
  if (nh < 3) return 0;
  for (int k = 0; k < nh && m > 0; k++) {
    pt2 p = h[k], q = h[(k + 1) % nh];
    double ea = q.y - p.y, eb = -(q.x - p.x);
    m = clip(a, m, ea, eb, ea * p.x + eb * p.y + 1e-12 * reach * reach, b);
    memcpy(a, b, sizeof *a * (size_t)m);
  }
  return m >= 3 ? poly_area(a, m) : 0;
}

int csk_sph_surface(const csk_nbr *nb, const double *X, const double *V, csph_index n_total,
                    const csph_index *idx, csph_index ns, double *normal, double *area,
                    csk_err *e) {
  const double *grad = nb->corrected_ready ? nb->g : nb->grad_w;
  unsigned char *in = calloc((size_t)(n_total ? n_total : 1), 1);
  if (in == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for surface normals");
  for (csph_index k = 0; k < ns; k++) in[idx[k]] = 1;
  /* Normals: n_i = grad c_i / |grad c_i| with c the indicator of the set and
     grad c_i = sum_j V_j (c_j - c_i) g_ij (corrected where available). */
  csph_index bad = -1;
#pragma omp parallel for schedule(static)
  for (csph_index k = 0; k < ns; k++) {
    csph_index i = idx[k];
    double s[3] = {0, 0, 0};
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      if (in[j]) continue;
      for (int a = 0; a < 3; a++) s[a] -= V[j] * grad[3 * p + a];
    }
    double m = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    if (!(m > 0)) {
#pragma omp atomic write
      bad = i;
      continue;
    }
    for (int a = 0; a < 3; a++) normal[3 * k + a] = s[a] / m;
  }
  if (bad >= 0) {
    free(in);
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "cannot estimate a surface normal at particle %d: none of its "
                       "neighbours lies outside the set, so it is not on a surface",
                       (int)bad);
  }
  /* Areas: the member's Voronoi cell in its tangent plane, among the set's members in its
     neighbourhood, clipped to their convex hull (half a cell on a rim, a quarter at a
     corner), so that the cells tile the surface. */
  int oom = 0;
#pragma omp parallel
  {
    pt2 *pts = malloc(sizeof *pts * POLY_MAX);
    if (pts == NULL) oom = 1;
#pragma omp for schedule(dynamic, 32)
    for (csph_index k = 0; k < ns; k++) {
      if (pts == NULL) continue;
      csph_index i = idx[k];
      const double *nk = normal + 3 * k;
      /* Tangent basis t1, t2 of the normal. */
      double t1[3], t2[3];
      double ax = fabs(nk[0]) < 0.9 ? 1 : 0, ay = 1 - ax;
      double helper[3] = {ax, ay, 0};
      t1[0] = helper[1] * nk[2] - helper[2] * nk[1];
      t1[1] = helper[2] * nk[0] - helper[0] * nk[2];
      t1[2] = helper[0] * nk[1] - helper[1] * nk[0];
      double m = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
      for (int a = 0; a < 3; a++) t1[a] /= m;
      t2[0] = nk[1] * t1[2] - nk[2] * t1[1];
      t2[1] = nk[2] * t1[0] - nk[0] * t1[2];
      t2[2] = nk[0] * t1[1] - nk[1] * t1[0];
      int np = 0;
      for (int64_t p = nb->offset[i]; p < nb->offset[i + 1] && np < POLY_MAX - 8; p++) {
        csph_index j = nb->j[p];
        if (!in[j]) continue;
        double d[3] = {X[3 * j] - X[3 * i], X[3 * j + 1] - X[3 * i + 1],
                       X[3 * j + 2] - X[3 * i + 2]};
        pts[np++] = (pt2){d[0] * t1[0] + d[1] * t1[1] + d[2] * t1[2],
                          d[0] * t2[0] + d[1] * t2[1] + d[2] * t2[2]};
      }
      area[k] = voronoi_area(pts, np, nb->support[i]);
    }
    free(pts);
  }
  free(in);
  if (oom) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for surface areas");
  return CSPH_OK;
}
