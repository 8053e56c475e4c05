/*
 * cardiosph/plugin_util.h -- inline helpers for plug-ins, built only on plugin.h.
 *
 * Header only, no state and no kernel symbol: rows for the parameter tables, field views,
 * the 3x3 algebra of mechanics (row-major, 9 doubles), small dense solves, the cell grid
 * (fixed-radius and nearest queries) and linear MLS weights. The kernel uses the same code.
 * Plug-ins in the tree and out of it include it next to plugin.h; nothing here is part of
 * the ABI, so it may grow freely.
 */
#ifndef CARDIOSPH_PLUGIN_UTIL_H
#define CARDIOSPH_PLUGIN_UTIL_H

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>

#define CSPH_PI 3.14159265358979323846

/* ---- Parameter-table rows ------------------------------------------------------------ */
/* One row each: the scene key, the config struct and its member, the default as scene text
   (NULL: required or absent), the SI unit, the range (lo == hi: none), a one-sentence doc.
   The _F forms take CSPH_PF_* flags. End a table with CSPH_PARAM_END.

   Each macro checks the member's C type when it compiles: the kernel writes an int64_t for
   CSPH_PARAM_INT, a double for CSPH_PARAM_REAL and so on, and a member of another type would
   be overwritten or overwrite its neighbour. A mismatch stops the build with the macro, the
   member and the type it needs:
     static assertion failed: "CSPH_PARAM_INT: cfg.steps must be int64_t"
   Write rows with these macros rather than by hand: a hand-written csph_param is not checked. */

/* offsetof(type, member), once the member's address has the pointer type ptr_type. */
#define CSPH_CHECKED_OFFSET(macro, type, member, ptr_type, what)                                   \
  (offsetof(type, member) +                                                                        \
   0 * sizeof(struct {                                                                             \
     _Static_assert(_Generic(&((type *)0)->member, ptr_type : 1, default : 0),                     \
                    macro ": " #type "." #member " must be " what);                                \
     int csph_checked_;                                                                            \
   }))

#define CSPH_PARAM_REAL_F(key, type, member, def, unit, lo, hi, doc, flags)                        \
  {                                                                                                \
    key, CSPH_P_REAL, CSPH_CHECKED_OFFSET("CSPH_PARAM_REAL", type, member, double *, "double"),    \
        def, unit, lo, hi, NULL, doc, flags, NULL, 0                                               \
  }
#define CSPH_PARAM_REAL(key, type, member, def, unit, lo, hi, doc)                                 \
  CSPH_PARAM_REAL_F(key, type, member, def, unit, lo, hi, doc, 0)
#define CSPH_PARAM_INT_F(key, type, member, def, lo, hi, doc, flags)                               \
  {                                                                                                \
    key, CSPH_P_INT, CSPH_CHECKED_OFFSET("CSPH_PARAM_INT", type, member, int64_t *, "int64_t"),    \
        def, NULL, lo, hi, NULL, doc, flags, NULL, 0                                               \
  }
#define CSPH_PARAM_INT(key, type, member, def, lo, hi, doc)                                        \
  CSPH_PARAM_INT_F(key, type, member, def, lo, hi, doc, 0)
#define CSPH_PARAM_BOOL(key, type, member, def, doc)                                               \
  {                                                                                                \
    key, CSPH_P_BOOL, CSPH_CHECKED_OFFSET("CSPH_PARAM_BOOL", type, member, int *, "int"), def,     \
        NULL, 0, 0, NULL, doc, 0, NULL, 0                                                          \
  }
#define CSPH_PARAM_STRING_F(key, type, member, def, doc, flags)                                    \
  {                                                                                                \
    key, CSPH_P_STRING,                                                                            \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_STRING", type, member, const char **, "const char *"),     \
        def, NULL, 0, 0, NULL, doc, flags, NULL, 0                                                 \
  }
#define CSPH_PARAM_STRING(key, type, member, def, doc)                                             \
  CSPH_PARAM_STRING_F(key, type, member, def, doc, 0)
/* A file path; a relative one is taken from the scene file's folder. */
#define CSPH_PARAM_PATH_DEF(key, type, member, def, doc, flags)                                    \
  {                                                                                                \
    key, CSPH_P_PATH,                                                                              \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_PATH", type, member, const char **, "const char *"), def,  \
        NULL, 0, 0, NULL, doc, flags, NULL, 0                                                      \
  }
#define CSPH_PARAM_PATH(key, type, member, doc, flags)                                             \
  CSPH_PARAM_PATH_DEF(key, type, member, NULL, doc, flags)
/* choices: "a|b|c"; the member holds the index of the value. */
#define CSPH_PARAM_CHOICE(key, type, member, def, choices, doc)                                    \
  {                                                                                                \
    key, CSPH_P_CHOICE, CSPH_CHECKED_OFFSET("CSPH_PARAM_CHOICE", type, member, int *, "int"), def, \
        NULL, 0, 0, choices, doc, 0, NULL, 0                                                       \
  }
/* _F: with a range that every component must lie in, and flags. */
#define CSPH_PARAM_VEC3_F(key, type, member, def, unit, lo, hi, doc, flags)                        \
  {                                                                                                \
    key, CSPH_P_VEC3,                                                                              \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_VEC3", type, member, double(*)[3], "double[3]"), def,      \
        unit, lo, hi, NULL, doc, flags, NULL, 0                                                    \
  }
#define CSPH_PARAM_VEC3(key, type, member, def, unit, doc)                                         \
  CSPH_PARAM_VEC3_F(key, type, member, def, unit, 0, 0, doc, 0)
/* A list of words or numbers as written, e.g. [endo, base]. */
#define CSPH_PARAM_STRINGS(key, type, member, def, doc)                                            \
  {                                                                                                \
    key, CSPH_P_STRINGS,                                                                           \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_STRINGS", type, member, csph_strings *, "csph_strings"),   \
        def, NULL, 0, 0, NULL, doc, 0, NULL, 0                                                     \
  }
/* A sub-plug-in: the scene value `guccione` with prefix "mech/law_" loads mech/law_guccione
   (sub_open opens it). */
#define CSPH_PARAM_PLUGIN_F(key, type, member, def, prefix, doc, flags)                            \
  {                                                                                                \
    key, CSPH_P_PLUGIN,                                                                            \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_PLUGIN", type, member, csph_sub **, "csph_sub *"), def,    \
        NULL, 0, 0, prefix, doc, flags, NULL, 0                                                    \
  }
#define CSPH_PARAM_PLUGIN(key, type, member, def, prefix, doc)                                     \
  CSPH_PARAM_PLUGIN_F(key, type, member, def, prefix, doc, 0)
/* A list of maps, each read by the table `items` into a struct item_type. */
#define CSPH_PARAM_LIST_F(key, type, member, items, item_type, doc, flags)                         \
  {                                                                                                \
    key, CSPH_P_LIST,                                                                              \
        CSPH_CHECKED_OFFSET("CSPH_PARAM_LIST", type, member, csph_list *, "csph_list"), NULL,      \
        NULL, 0, 0, NULL, doc, flags, items, sizeof(item_type)                                     \
  }
#define CSPH_PARAM_LIST(key, type, member, items, item_type, doc)                                  \
  CSPH_PARAM_LIST_F(key, type, member, items, item_type, doc, 0)
#define CSPH_PARAM_END                                                                             \
  { NULL, CSPH_P_END, 0, NULL, NULL, 0, 0, NULL, NULL, 0, NULL, 0 }

/* ---- Field views ---------------------------------------------------------------------- */

/* The data of a declared field (NULL for an optional one nobody asked for). write: ask
   for CSPH_READ | CSPH_WRITE. A failure is kept in *rc (the first one wins), so that a
   plug-in fetches all its fields and checks once. */
static inline void *csph_field_data(csph_ctx *ctx, const char *name, int write, int *rc) {
  csph_view v;
  int r = ctx->api->field(ctx, name, write ? CSPH_READ | CSPH_WRITE : CSPH_READ, &v);
  if (r != CSPH_OK) {
    if (*rc == CSPH_OK) *rc = r;
    return NULL;
  }
  return v.data;
}

/* ---- 3x3 algebra, row-major ----------------------------------------------------------- */

static inline void csph_m3_identity(double *a) {
  for (int k = 0; k < 9; k++) a[k] = (k % 4 == 0);
}

/* c = a b */
static inline void csph_m3_mul(const double *a, const double *b, double *c) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* c = a^T b */
static inline void csph_m3_tmul(const double *a, const double *b, double *c) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j];
}

/* c = a b^T */
static inline void csph_m3_mult(const double *a, const double *b, double *c) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] =
          a[3 * i] * b[3 * j] + a[3 * i + 1] * b[3 * j + 1] + a[3 * i + 2] * b[3 * j + 2];
}

static inline double csph_m3_det(const double *a) {
  return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
         a[2] * (a[3] * a[7] - a[4] * a[6]);
}

/* Cofactor matrix cof(a) = det(a) a^-T. */
static inline void csph_m3_cof(const double *a, double *c) {
  c[0] = a[4] * a[8] - a[5] * a[7];
  c[1] = a[5] * a[6] - a[3] * a[8];
  c[2] = a[3] * a[7] - a[4] * a[6];
  c[3] = a[2] * a[7] - a[1] * a[8];
  c[4] = a[0] * a[8] - a[2] * a[6];
  c[5] = a[1] * a[6] - a[0] * a[7];
  c[6] = a[1] * a[5] - a[2] * a[4];
  c[7] = a[2] * a[3] - a[0] * a[5];
  c[8] = a[0] * a[4] - a[1] * a[3];
}

/* Inverse; returns the determinant (the inverse is not written when it is 0). */
static inline double csph_m3_inv(const double *a, double *inv) {
  double c[9], d = csph_m3_det(a);
  if (d == 0) return 0;
  csph_m3_cof(a, c);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) inv[3 * i + j] = c[3 * j + i] / d;
  return d;
}

/* y = a x */
static inline void csph_m3_apply(const double *a, const double *x, double *y) {
  for (int i = 0; i < 3; i++) y[i] = a[3 * i] * x[0] + a[3 * i + 1] * x[1] + a[3 * i + 2] * x[2];
}

/* a . (m b) */
static inline double csph_m3_quad(const double *m, const double *a, const double *b) {
  double s = 0;
  for (int i = 0; i < 3; i++)
    s += a[i] * (m[3 * i] * b[0] + m[3 * i + 1] * b[1] + m[3 * i + 2] * b[2]);
  return s;
}

static inline double csph_v3_dot(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline double csph_v3_norm(const double *a) { return sqrt(csph_v3_dot(a, a)); }

static inline void csph_v3_cross(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* ---- Small dense systems ------------------------------------------------------------ */
/* The one Gaussian elimination of the tree (MLS weights, the EP's corrected operators and
   stencils, the pericardium's ellipsoid, strain lines): LU with partial pivoting of an
   n x n row-major matrix, n <= CSPH_DENSE_MAX, and the solves and inverse built on it. */

enum { CSPH_DENSE_MAX = 16 };

/* Factors M in place into L (unit lower, below the diagonal) and U, rows permuted: row i of
   the factors is row perm[i] of the original. Returns 0 when a pivot is not above `tiny` in
   magnitude (singular, or too ill-conditioned for the caller), or n is out of range. */
static inline int csph_dense_lu(int n, double *M, int *perm, double tiny) {
  if (n < 1 || n > CSPH_DENSE_MAX) return 0;
  for (int k = 0; k < n; k++) perm[k] = k;
  for (int k = 0; k < n; k++) {
    int p = k;
    for (int r = k + 1; r < n; r++)
      if (fabs(M[r * n + k]) > fabs(M[p * n + k])) p = r;
    if (!(fabs(M[p * n + k]) > tiny)) return 0;
    for (int c = 0; c < n; c++) {
      double t = M[k * n + c];
      M[k * n + c] = M[p * n + c];
      M[p * n + c] = t;
    }
    int t = perm[k];
    perm[k] = perm[p];
    perm[p] = t;
    for (int r = k + 1; r < n; r++) {
      double f = M[r * n + k] / M[k * n + k];
      for (int c = k + 1; c < n; c++) M[r * n + c] -= f * M[k * n + c];
      M[r * n + k] = f;
    }
  }
  return 1;
}

/* Solves LU y = P b with the factors of csph_dense_lu: b becomes y. */
static inline void csph_dense_lu_solve(int n, const double *LU, const int *perm, double *b) {
  double y[CSPH_DENSE_MAX];
  for (int i = 0; i < n; i++) {
    y[i] = b[perm[i]];
    for (int j = 0; j < i; j++) y[i] -= LU[i * n + j] * y[j];
  }
  for (int i = n - 1; i >= 0; i--) {
    for (int j = i + 1; j < n; j++) y[i] -= LU[i * n + j] * y[j];
    y[i] /= LU[i * n + i];
  }
  for (int i = 0; i < n; i++) b[i] = y[i];
}

/* Solves M y = b in place: b becomes y, M is destroyed. Returns 0, leaving b undefined, when
   csph_dense_lu refuses M. */
static inline int csph_dense_solve(int n, double *M, double *b, double tiny) {
  int perm[CSPH_DENSE_MAX];
  if (!csph_dense_lu(n, M, perm, tiny)) return 0;
  csph_dense_lu_solve(n, M, perm, b);
  return 1;
}

/* Inverts M in place by Gauss-Jordan elimination with partial pivoting (the EP's
   preconditioner blocks and Newton steps). Returns 0 when a pivot is not above `tiny` in
   magnitude, or n is out of range. */
static inline int csph_dense_invert(int n, double *M, double tiny) {
  enum { W = 2 * CSPH_DENSE_MAX };
  double A[CSPH_DENSE_MAX][W];
  if (n < 1 || n > CSPH_DENSE_MAX) return 0;
  for (int r = 0; r < n; r++)
    for (int c = 0; c < 2 * n; c++) A[r][c] = c < n ? M[n * r + c] : (c - n == r);
  for (int c = 0; c < n; c++) {
    int piv = c;
    for (int r = c + 1; r < n; r++)
      if (fabs(A[r][c]) > fabs(A[piv][c])) piv = r;
    if (!(fabs(A[piv][c]) > tiny)) return 0;
    if (piv != c)
      for (int k = 0; k < 2 * n; k++) {
        double t = A[c][k];
        A[c][k] = A[piv][k];
        A[piv][k] = t;
      }
    double d = A[c][c];
    for (int k = 0; k < 2 * n; k++) A[c][k] /= d;
    for (int r = 0; r < n; r++) {
      if (r == c || A[r][c] == 0) continue;
      double f = A[r][c];
      for (int k = 0; k < 2 * n; k++) A[r][k] -= f * A[c][k];
    }
  }
  for (int r = 0; r < n; r++)
    for (int c = 0; c < n; c++) M[n * r + c] = A[r][n + c];
  return 1;
}

/* ---- Cell grid ----------------------------------------------------------------------- */
/* The one uniform grid of the tree, for fixed-radius and nearest queries: the kernel's
   neighbour lists, the geometries' fills, the surfaces' triangle index, probes and tracked
   points. Cell (i, j, k) spans lo + [i, i + 1) cell along x, and so on; a point outside the
   grid belongs to the nearest border cell. Items of cell c: items[start[c] .. start[c + 1]),
   in increasing order of the item's index. */

typedef struct csph_grid {
  double lo[3], cell;
  int dims[3];
  int64_t ncell;
  int64_t *start;    /* ncell + 1 */
  csph_index *items; /* malloc'ed with start; csph_grid_free frees both */
} csph_grid;

static inline void csph_grid_free(csph_grid *g) {
  free(g->start);
  free(g->items);
  g->start = NULL;
  g->items = NULL;
}

/* Sizes g over the box [lo, hi]: cells of `cell` (1 when not positive), grown by the factor
   `grow` until there are at most max_cells (and at most 1e6 along an axis). */
static inline void csph_grid_fit(csph_grid *g, const double lo[3], const double hi[3], double cell,
                                 int64_t max_cells, double grow) {
  if (!(cell > 0)) cell = 1;
  for (;;) {
    int64_t total = 1;
    for (int a = 0; a < 3; a++) {
      double d = floor((hi[a] - lo[a]) / cell) + 1; /* not >= 1 for an empty box */
      g->dims[a] = d >= 1 ? (int)fmin(d, 1e6) : 1;
      total *= g->dims[a];
    }
    if (total <= max_cells) {
      g->ncell = total;
      break;
    }
    cell *= grow;
  }
  g->cell = cell;
  for (int a = 0; a < 3; a++) g->lo[a] = lo[a];
}

/* The cell index along axis a of the coordinate x, and the cell of the point x as (i, j, k). */
static inline int csph_grid_axis(const csph_grid *g, double x, int a) {
  double k = floor((x - g->lo[a]) / g->cell); /* clamped before it becomes an int */
  return !(k >= 0) ? 0 : k >= g->dims[a] ? g->dims[a] - 1 : (int)k;
}

static inline void csph_grid_cell(const csph_grid *g, const double *x, int c[3]) {
  for (int a = 0; a < 3; a++) c[a] = csph_grid_axis(g, x[a], a);
}

static inline int64_t csph_grid_id(const csph_grid *g, int i, int j, int k) {
  return ((int64_t)k * g->dims[1] + j) * g->dims[0] + i;
}

/* Fills a sized grid with the n points X (3 each). CSPH_OK or CSPH_ERR_NOMEM. */
static inline int csph_grid_points(csph_grid *g, const double *X, csph_index n) {
  g->start = (int64_t *)calloc((size_t)g->ncell + 1, sizeof *g->start);
  g->items = (csph_index *)malloc(sizeof *g->items * (size_t)(n ? n : 1));
  int64_t *cid = (int64_t *)malloc(sizeof *cid * (size_t)(n ? n : 1));
  int64_t *fill = (int64_t *)malloc(sizeof *fill * (size_t)(g->ncell ? g->ncell : 1));
  if (!g->start || !g->items || !cid || !fill) {
    free(cid);
    free(fill);
    csph_grid_free(g);
    return CSPH_ERR_NOMEM;
  }
  for (csph_index i = 0; i < n; i++) {
    int c[3];
    csph_grid_cell(g, X + 3 * i, c);
    cid[i] = csph_grid_id(g, c[0], c[1], c[2]);
    g->start[cid[i] + 1]++;
  }
  for (int64_t c = 0; c < g->ncell; c++) g->start[c + 1] += g->start[c];
  memcpy(fill, g->start, sizeof *fill * (size_t)g->ncell);
  for (csph_index i = 0; i < n; i++) g->items[fill[cid[i]]++] = i;
  free(fill);
  free(cid);
  return CSPH_OK;
}

/* Fills a sized grid with n boxes (lo, hi: 3 each per box), each in every cell its box
   meets. CSPH_OK or CSPH_ERR_NOMEM. */
static inline int csph_grid_boxes(csph_grid *g, const double *lo, const double *hi, csph_index n) {
  g->items = NULL;
  g->start = (int64_t *)calloc((size_t)g->ncell + 1, sizeof *g->start);
  if (g->start == NULL) return CSPH_ERR_NOMEM;
  for (int pass = 0; pass < 2; pass++) {
    for (csph_index t = 0; t < n; t++) {
      int i0[3], i1[3];
      csph_grid_cell(g, lo + 3 * t, i0);
      csph_grid_cell(g, hi + 3 * t, i1);
      for (int k = i0[2]; k <= i1[2]; k++)
        for (int j = i0[1]; j <= i1[1]; j++)
          for (int i = i0[0]; i <= i1[0]; i++) {
            int64_t c = csph_grid_id(g, i, j, k);
            if (pass == 0)
              g->start[c + 1]++;
            else
              g->items[g->start[c]++] = t;
          }
    }
    if (pass == 0) {
      for (int64_t c = 0; c < g->ncell; c++) g->start[c + 1] += g->start[c];
      int64_t total = g->start[g->ncell];
      g->items = (csph_index *)malloc(sizeof *g->items * (size_t)(total ? total : 1));
      if (g->items == NULL) {
        csph_grid_free(g);
        return CSPH_ERR_NOMEM;
      }
    } else {
      for (int64_t c = g->ncell; c > 0; c--) g->start[c] = g->start[c - 1];
      g->start[0] = 0;
    }
  }
  return CSPH_OK;
}

/* The cells of p's 3 x 3 x 3 block inside the grid, z slowest, into cells; returns their
   number. With cell >= R they hold every point within R of p. */
static inline int csph_grid_near(const csph_grid *g, const double *p, int64_t cells[27]) {
  int c0[3], n = 0;
  csph_grid_cell(g, p, c0);
  for (int k = c0[2] - 1; k <= c0[2] + 1; k++)
    for (int j = c0[1] - 1; j <= c0[1] + 1; j++)
      for (int i = c0[0] - 1; i <= c0[0] + 1; i++)
        if (k >= 0 && j >= 0 && i >= 0 && k < g->dims[2] && j < g->dims[1] && i < g->dims[0])
          cells[n++] = csph_grid_id(g, i, j, k);
  return n;
}

/* The squared distance from p to cell (i, j, k)'s box; how far p lies outside the grid's. */
static inline double csph_grid_gap2(const csph_grid *g, const double *p, int i, int j, int k) {
  int ijk[3] = {i, j, k};
  double gap2 = 0;
  for (int a = 0; a < 3; a++) {
    double lo = g->lo[a] + ijk[a] * g->cell, hi = lo + g->cell;
    double d = p[a] < lo ? lo - p[a] : p[a] > hi ? p[a] - hi : 0;
    gap2 += d * d;
  }
  return gap2;
}

static inline double csph_grid_outside(const csph_grid *g, const double *p) {
  double outside = 0;
  for (int a = 0; a < 3; a++) {
    double lo = g->lo[a], hi = g->lo[a] + g->dims[a] * g->cell;
    outside = fmax(outside, p[a] < lo ? lo - p[a] : p[a] > hi ? p[a] - hi : 0);
  }
  return outside;
}

/* The k points of a point grid over X nearest to q: their indices into idx and squared
   distances into d2, nearest first, ties to the lower index. Cells are searched in rings
   around q's until no closer point can remain. Returns how many (k, or all when fewer). */
static inline int csph_grid_nearest(const csph_grid *g, const double *X, const double *q, int k,
                                    csph_index *idx, double *d2) {
  int c0[3], have = 0;
  if (k <= 0) return 0;
  csph_grid_cell(g, q, c0);
  double outside = csph_grid_outside(g, q);
  int rmax = g->dims[0] + g->dims[1] + g->dims[2];
  for (int r = 0; r <= rmax; r++) {
    for (int kk = c0[2] - r; kk <= c0[2] + r; kk++) {
      if (kk < 0 || kk >= g->dims[2]) continue;
      for (int j = c0[1] - r; j <= c0[1] + r; j++) {
        if (j < 0 || j >= g->dims[1]) continue;
        for (int i = c0[0] - r; i <= c0[0] + r; i++) {
          if (i < 0 || i >= g->dims[0]) continue;
          if (abs(i - c0[0]) != r && abs(j - c0[1]) != r && abs(kk - c0[2]) != r) continue;
          if (have == k && csph_grid_gap2(g, q, i, j, kk) > d2[have - 1]) continue;
          int64_t c = csph_grid_id(g, i, j, kk);
          for (int64_t p = g->start[c]; p < g->start[c + 1]; p++) {
            csph_index o = g->items[p];
            double d = 0;
            for (int a = 0; a < 3; a++) d += (X[3 * o + a] - q[a]) * (X[3 * o + a] - q[a]);
            if (have == k && (d > d2[have - 1] || (d == d2[have - 1] && o > idx[have - 1])))
              continue;
            int at = have < k ? have++ : k - 1; /* k - 1: have == k here */
            while (at > 0 && (d2[at - 1] > d || (d2[at - 1] == d && idx[at - 1] > o))) {
              d2[at] = d2[at - 1];
              idx[at] = idx[at - 1];
              at--;
            }
            d2[at] = d;
            idx[at] = o;
          }
        }
      }
    }
    /* what is left lies beyond ring r: r cells from q's cell along one axis at least, and
       `outside` away from the grid's box */
    if (have == k && d2[have - 1] <= outside * outside + (r * g->cell) * (r * g->cell)) break;
  }
  return have;
}

/* A point grid over the n points X with about `per_cell` points per cell (at most 8 n + 1024
   cells), for csph_grid_nearest. CSPH_OK, CSPH_ERR_NOMEM, or CSPH_ERR_INPUT when a position
   is not finite. */
static inline int csph_grid_over(csph_grid *g, const double *X, csph_index n, double per_cell) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  memset(g, 0, sizeof *g);
  for (csph_index i = 0; i < n; i++)
    for (int a = 0; a < 3; a++) {
      double v = X[3 * i + a];
      if (!isfinite(v)) return CSPH_ERR_INPUT;
      lo[a] = fmin(lo[a], v);
      hi[a] = fmax(hi[a], v);
    }
  if (n == 0)
    for (int a = 0; a < 3; a++) lo[a] = hi[a] = 0;
  double vol = 1;
  for (int a = 0; a < 3; a++) vol *= fmax(hi[a] - lo[a], 1e-300);
  double cell = cbrt(per_cell * vol / (n ? n : 1));
  double span = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
  csph_grid_fit(g, lo, hi, fmax(cell, 1e-6 * span), 8 * (int64_t)n + 1024, 1.26);
  return csph_grid_points(g, X, n);
}

/* ---- Moving least squares ------------------------------------------------------------ */

/* Linear moving-least-squares weights at q over m points of X (indices idx, squared
   distances d2, nearest first, as from csph_grid_nearest): w_k = phi_k e0 . A^-1 p_k with
   p = (1, (X - q) / R), A = sum phi p p^T and phi the Wendland C2 weight of r / R, R 1.2
   times the farthest distance. Then sum w = 1 and sum w X = q: the value sum w f is exact
   for fields linear in X. Returns 0 when the points lie on a plane or a line. */
static inline int csph_mls_weights(const double *X, int m, const csph_index *idx, const double *d2,
                                   const double *q, double *w) {
  if (m < 4) return 0;
  double R = 1.2 * sqrt(d2[m - 1]), A[16] = {0}, y[4] = {1, 0, 0, 0};
  if (!(R > 0)) return 0;
  for (int pass = 0; pass < 2; pass++) {
    for (int k = 0; k < m; k++) {
      const double *x = X + 3 * idx[k];
      double r = sqrt(d2[k]) / R, phi = pow(1 - r, 4) * (1 + 4 * r);
      double p[4] = {1, (x[0] - q[0]) / R, (x[1] - q[1]) / R, (x[2] - q[2]) / R};
      if (pass == 0) {
        for (int a = 0; a < 4; a++)
          for (int b = 0; b < 4; b++) A[4 * a + b] += phi * p[a] * p[b];
      } else {
        w[k] = phi * (y[0] * p[0] + y[1] * p[1] + y[2] * p[2] + y[3] * p[3]);
      }
    }
    if (pass == 0 && !csph_dense_solve(4, A, y, 1e-12 * fabs(A[0]))) return 0; /* A y = e0 */
  }
  return 1;
}

#endif /* CARDIOSPH_PLUGIN_UTIL_H */
