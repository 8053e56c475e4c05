/* Assembly and application of the SPH diffusion operator; see diffusion.h for the formulas.

   Both operators have pair weights a_ij = V_j [alpha_ij e.A e + beta_ij tr A] with radial
   factors of the kernel (pair: alpha = -5 W'/r, beta = W'/r; hessian: alpha = W'' - W'/r,
   beta = W'/r) and a conductivity-like tensor A. With A = D they reproduce div(D grad v)
   when the kernel's fourth moments are isotropic, as in the continuum. A lattice's are not
   (cubic symmetry), which leaves an error of a few percent that refinement at a fixed
   support / spacing ratio does not remove. The moment correction solves, per particle, the
   6 x 6 system
       sum_j a_ij (X_j - X_i) (x) (X_j - X_i) / 2 = D_i
   for A_i, so that the operator is exact for quadratic fields wherever the neighbourhood is
   complete; A_ij = (A_i + A_j) / 2 keeps V_i a_ij symmetric (conservation). Near the surface
   the truncated neighbourhood is left uncorrected (its deficit is the no-flux boundary). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diffusion.h"

#include <cardiosph/plugin_util.h>

/* The pair's share of two conductivity scales: zero when either is zero (a scar insulates);
   otherwise their harmonic mean (series resistances) or, with `arithmetic`, the pair mean
   that D_bar takes for the fibre tensor. */
static double pair_scale(double a, double b, int arithmetic) {
  if (!(a > 0 && b > 0)) return 0;
  return arithmetic ? 0.5 * (a + b) : 2 * a * b / (a + b);
}

/* Symmetric tensors are 6-vectors (xx, yy, zz, xy, yz, xz). */

/* out = T e for the symmetric T stored as (xx, yy, zz, xy, yz, xz). */
static void sym_apply(const double t[6], const double e[3], double out[3]) {
  out[0] = t[0] * e[0] + t[3] * e[1] + t[5] * e[2];
  out[1] = t[3] * e[0] + t[1] * e[1] + t[4] * e[2];
  out[2] = t[5] * e[0] + t[4] * e[1] + t[2] * e[2];
}

static double quad(const double t[6], const double e[3]) {
  return t[0] * e[0] * e[0] + t[1] * e[1] * e[1] + t[2] * e[2] * e[2] +
         2 * (t[3] * e[0] * e[1] + t[4] * e[1] * e[2] + t[5] * e[0] * e[2]);
}

static void radial(int op, const csph_neighbours *nb, int64_t p, double *alpha, double *beta) {
  double dw_r = nb->dwdr[p] / nb->r[p];
  *beta = dw_r;
  *alpha = op == DIFF_HESSIAN ? nb->d2wdr2[p] - dw_r : -5 * dw_r;
}

/* A_i from the moment system, or D_i where the neighbourhood is truncated. Returns 1 when
   corrected. */
static int corrected_tensor(int op, const csph_neighbours *nb, const double *X, const double *V,
                            csph_index i, const double D[6], double A[6]) {
  double M[6][6] = {{0}}, got[6] = {0};
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
    csph_index j = nb->j[p];
    double r = nb->r[p], e[3], alpha, beta;
    for (int q = 0; q < 3; q++) e[q] = (X[3 * i + q] - X[3 * j + q]) / r;
    radial(op, nb, p, &alpha, &beta);
    double w = 0.5 * V[j] * r * r;
    double row[6] = {e[0] * e[0], e[1] * e[1], e[2] * e[2], e[0] * e[1], e[1] * e[2], e[0] * e[2]};
    /* d(alpha e.A e + beta tr A) / dA in the 6-vector basis */
    double col[6] = {alpha * row[0] + beta, alpha * row[1] + beta, alpha * row[2] + beta,
                     2 * alpha * row[3],    2 * alpha * row[4],    2 * alpha * row[5]};
    double aD = alpha * quad(D, e) + beta * (D[0] + D[1] + D[2]);
    for (int a = 0; a < 6; a++) {
      got[a] += w * aD * row[a];
      for (int b = 0; b < 6; b++) M[a][b] += w * row[a] * col[b];
    }
  }
  /* Uncorrected moments far from D: a truncated (surface) neighbourhood. */
  double dev = 0, norm = 0;
  for (int a = 0; a < 6; a++) {
    double k = a < 3 ? 1 : 2;
    dev += k * (got[a] - D[a]) * (got[a] - D[a]);
    norm += k * D[a] * D[a];
  }
  memcpy(A, D, 6 * sizeof(double));
  if (!(dev < 0.0625 * norm)) return 0; /* more than 25% off */
  double x[6];
  memcpy(x, D, sizeof x);
  if (!csph_dense_solve(6, &M[0][0], x, 1e-300)) return 0;
  memcpy(A, x, sizeof x);
  return 1;
}

/* ---- The least-change correction of the pair weights (correction: weights) ------------

   On an irregular cloud the tensor correction is not enough: the weights' first moments
   sum_j a_ij (X_j - X_i) do not vanish, so the operator answers a gradient. This finds the
   smallest change delta_ij = delta_ji (weighted by |B_ij|, B_ij = V_i a_ij, so that a zero
   weight, a scar's, stays zero) of the symmetric weights such that at every interior particle
       sum_j a_ij g_ij = t_i,   g_ij = [y; y_x^2/2, y_y^2/2, y_z^2/2, y_x y_y/2, y_y y_z/2, y_x
   y_z/2], y = X_j - X_i, t_i = [div D_i; D_i]: exact for quadratic fields, conservation kept. The
   Lagrange multipliers lambda_i (9 per interior particle) solve K lambda = r, K symmetric
   positive definite, by conjugate gradients with block-Jacobi preconditioning; then
   delta_ij = w_ij (lambda_i . g_ij / V_i + lambda_j . g_ji / V_j). */

static void moments9(const double *y, double L, double g[9]) {
  double u[3] = {y[0] / L, y[1] / L, y[2] / L};
  g[0] = u[0], g[1] = u[1], g[2] = u[2];
  g[3] = 0.5 * u[0] * u[0], g[4] = 0.5 * u[1] * u[1], g[5] = 0.5 * u[2] * u[2];
  g[6] = 0.5 * u[0] * u[1], g[7] = 0.5 * u[1] * u[2], g[8] = 0.5 * u[0] * u[2];
}

/* Inverts a symmetric positive definite 9 x 9 matrix in place; 0 when a pivot falls below
   1e-14 of the first (singular at the moments' precision). */
static int invert9(double M[81]) {
  double first = 0;
  for (int r = 0; r < 9; r++) first = fmax(first, fabs(M[9 * r]));
  return csph_dense_invert(9, M, 1e-14 * (first + 1e-300));
}

typedef struct wsys {
  const csph_neighbours *nb;
  const double *X, *V, *B0; /* B0: |V_i a_ij| per pair, the change's weights */
  const unsigned char *in;  /* interior particles: their constraints are imposed */
  double L;                 /* length scale of the moments */
} wsys;

/* The pair's s_p = lambda_i . g_ij / V_i + lambda_j . g_ji / V_j. */
static double pair_s(const wsys *w, csph_index i, int64_t p, const double *lam) {
  csph_index j = w->nb->j[p];
  double y[3], g[9], s = 0;
  for (int q = 0; q < 3; q++) y[q] = w->X[3 * j + q] - w->X[3 * i + q];
  moments9(y, w->L, g);
  if (w->in[i])
    for (int q = 0; q < 9; q++) s += lam[9 * i + q] * g[q] / w->V[i];
  if (w->in[j]) /* g_ji: the first moments change sign */
    for (int q = 0; q < 9; q++) s += lam[9 * j + q] * (q < 3 ? -g[q] : g[q]) / w->V[j];
  return s;
}

static void apply_K(const wsys *w, const double *lam, double *out) {
  const csph_neighbours *nb = w->nb;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++) {
    double acc[9] = {0};
    if (w->in[i])
      for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
        csph_index j = nb->j[p];
        double y[3], g[9];
        for (int q = 0; q < 3; q++) y[q] = w->X[3 * j + q] - w->X[3 * i + q];
        moments9(y, w->L, g);
        double sp = w->B0[p] * pair_s(w, i, p, lam) / w->V[i];
        for (int q = 0; q < 9; q++) acc[q] += g[q] * sp;
      }
    for (int q = 0; q < 9; q++) out[9 * i + q] = acc[q];
  }
}

static double dot(const double *a, const double *b, size_t n) {
  double s = 0;
#pragma omp parallel for schedule(static) reduction(+ : s)
  for (size_t k = 0; k < n; k++) s += a[k] * b[k];
  return s;
}

/* div D_i by corrected gradients, for the unscaled tensors D (6 per particle). */
static void div_tensor(const csph_neighbours *nb, const double *X, const double *V, const double *D,
                       csph_index i, double out[3]) {
  double K[9] = {0};
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
    csph_index j = nb->j[p];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        K[3 * a + b] += V[j] * nb->grad_w[3 * p + a] * (X[3 * j + b] - X[3 * i + b]);
  }
  double det = K[0] * (K[4] * K[8] - K[5] * K[7]) - K[1] * (K[3] * K[8] - K[5] * K[6]) +
               K[2] * (K[3] * K[7] - K[4] * K[6]);
  out[0] = out[1] = out[2] = 0;
  if (!(fabs(det) > 1e-300)) return;
  double Li[9] = {(K[4] * K[8] - K[5] * K[7]) / det, (K[2] * K[7] - K[1] * K[8]) / det,
                  (K[1] * K[5] - K[2] * K[4]) / det, (K[5] * K[6] - K[3] * K[8]) / det,
                  (K[0] * K[8] - K[2] * K[6]) / det, (K[2] * K[3] - K[0] * K[5]) / det,
                  (K[3] * K[7] - K[4] * K[6]) / det, (K[1] * K[6] - K[0] * K[7]) / det,
                  (K[0] * K[4] - K[1] * K[3]) / det};
  static const int idx[3][3] = {{0, 3, 5}, {3, 1, 4}, {5, 4, 2}}; /* (a, b) -> 6-vector */
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
    csph_index j = nb->j[p];
    double g[3];
    for (int a = 0; a < 3; a++)
      g[a] = Li[3 * a] * nb->grad_w[3 * p] + Li[3 * a + 1] * nb->grad_w[3 * p + 1] +
             Li[3 * a + 2] * nb->grad_w[3 * p + 2];
    for (int b = 0; b < 3; b++)
      for (int a = 0; a < 3; a++)
        out[b] += V[j] * (D[6 * j + idx[a][b]] - D[6 * i + idx[a][b]]) * g[a];
  }
}

/* Whether i's neighbourhood is complete enough for its constraints: the neighbours' volume
   fills most of the support sphere and is not lopsided (a particle on or next to the surface
   keeps the natural weights, which make the no-flux boundary). */
static int complete(const csph_neighbours *nb, const double *X, const double *V, csph_index i) {
  double vol = V[i], first[3] = {0, 0, 0}, mean_r = 0;
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
    csph_index j = nb->j[p];
    vol += V[j];
    mean_r += V[j] * nb->r[p];
    for (int q = 0; q < 3; q++) first[q] += V[j] * (X[3 * j + q] - X[3 * i + q]);
  }
  double R = nb->support[i], ball = 4.0 / 3.0 * 3.14159265358979323846 * R * R * R;
  double lop = sqrt(first[0] * first[0] + first[1] * first[1] + first[2] * first[2]) /
               (mean_r > 0 ? mean_r : 1);
  return vol > 0.7 * ball && lop < 0.3;
}

static int correct_weights(diff_matrix *m, const csph_neighbours *nb, const double *X,
                           const double *V, const double *D, const double *scale,
                           unsigned char *in) {
  size_t n9 = 9 * (size_t)(nb->n ? nb->n : 1);
  double *B0 = malloc(sizeof *B0 * (size_t)(nb->pairs ? nb->pairs : 1));
  double *r = calloc(n9, sizeof *r), *z = calloc(n9, sizeof *z), *d = calloc(n9, sizeof *d);
  double *q = calloc(n9, sizeof *q), *lam = calloc(n9, sizeof *lam);
  double *P = calloc(81 * (size_t)(nb->n ? nb->n : 1), sizeof *P);
  int rc = CSPH_OK;
  if (!B0 || !r || !z || !d || !q || !lam || !P) {
    rc = CSPH_ERR_NOMEM;
    goto done;
  }
  double L = 0;
  for (int64_t p = 0; p < nb->pairs; p++) L += nb->r[p];
  L = nb->pairs ? L / (double)nb->pairs : 1;
  wsys w = {nb, X, V, B0, in, L};
  /* Weights of the change, residuals of the constraints, block-Jacobi blocks. */
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++) {
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) B0[p] = fabs(V[i] * m->a[p]);
  }
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++) {
    if (!in[i]) continue;
    double t[9], dv[3];
    div_tensor(nb, X, V, D, i, dv);
    double si = scale ? scale[i] : 1;
    for (int k = 0; k < 3; k++) t[k] = si * dv[k] / L; /* in the units of the scaled moments */
    for (int k = 0; k < 6; k++) t[3 + k] = si * D[6 * i + k] / (L * L);
    double *blk = P + 81 * (size_t)i;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      double y[3], g[9];
      for (int k = 0; k < 3; k++) y[k] = X[3 * j + k] - X[3 * i + k];
      moments9(y, L, g);
      for (int k = 0; k < 9; k++) {
        t[k] -= m->a[p] * g[k];
        for (int l = 0; l < 9; l++) blk[9 * k + l] += B0[p] * g[k] * g[l] / (V[i] * V[i]);
      }
    }
    for (int k = 0; k < 9; k++) r[9 * i + k] = t[k];
    if (!invert9(blk)) {
      in[i] = 0; /* degenerate: left uncorrected */
      for (int k = 0; k < 9; k++) r[9 * i + k] = 0;
    }
  }
  double r0 = sqrt(dot(r, r, n9)), rr = 0;
  int it = 0;
  if (r0 > 0) {
#define PRECOND(src, dst)                                                                          \
  _Pragma("omp parallel for schedule(static)") for (csph_index i = 0; i < nb->n; i++) {            \
    for (int k = 0; k < 9; k++) {                                                                  \
      double acc = 0;                                                                              \
      if (in[i])                                                                                   \
        for (int l = 0; l < 9; l++) acc += P[81 * (size_t)i + 9 * k + l] * (src)[9 * i + l];       \
      (dst)[9 * i + k] = acc;                                                                      \
    }                                                                                              \
  }
    PRECOND(r, z);
    memcpy(d, z, sizeof *d * n9);
    rr = dot(r, z, n9);
    for (it = 0; it < 5000; it++) {
      apply_K(&w, d, q);
      double alpha = rr / dot(d, q, n9);
      for (size_t k = 0; k < n9; k++) {
        lam[k] += alpha * d[k];
        r[k] -= alpha * q[k];
      }
      if (sqrt(dot(r, r, n9)) < 1e-10 * r0) break;
      PRECOND(r, z);
      double rr_new = dot(r, z, n9);
      for (size_t k = 0; k < n9; k++) d[k] = z[k] + rr_new / rr * d[k];
      rr = rr_new;
    }
#undef PRECOND
  }
  m->cg_iterations = it;
  m->cg_residual = r0 > 0 ? sqrt(dot(r, r, n9)) / r0 : 0;
  /* delta_ij = w_ij s_ij; a_ij += delta_ij / V_i. */
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++)
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++)
      m->a[p] += B0[p] * pair_s(&w, i, p, lam) / V[i];
done:
  free(B0), free(r), free(z), free(d), free(q), free(lam), free(P);
  return rc;
}

/* ---- Positive stencils (correction: positive) ------------------------------------------

   A row of its own for each particle: weights a_ij >= 0 over its neighbours with
       sum_j a_ij y_ij = div D_i,   sum_j a_ij y_ij (x) y_ij = 2 D_i,   y_ij = X_j - X_i,
   so that (L v)_i = sum_j a_ij (v_j - v_i) is exact for every quadratic v, and, the weights
   being non-negative, forward Euler below 1 / sum_j a_ij keeps v between its neighbours'
   values (a discrete maximum principle). Such a stencil is found by non-negative least
   squares on the 9 conditions (Lawson and Hanson's active-set method): where one exists the
   residual vanishes, and the solution is a vertex of the feasible set, a minimal positive
   stencil of at most 9 neighbours (Seibold, CMAME 198 (2008) 592). Where none exists (a
   surface particle: all its neighbours lie in a half-space) the row asks only what the
   no-flux condition allows (below); where even that has no positive solution (an edge, a
   corner) the second moments alone; and failing those, the row from above keeps only its
   non-negative weights, and is counted (operator_infeasible_rows). Every row is then
   non-negative, but at a region's interface (where the scales differ; those rows keep their
   weights from above, and are not counted). The rows are no longer symmetric: sum_i V_i (L v)_i is
   not conserved exactly. `entropic` finds the interior rows as the entropic projection of the
   kernel's weights instead (entropic9) where a minimal stencil exists, that stencil where the
   projection fails, and the others as above. */

enum { NN_ROWS = 9, NN_MAX = 256 };

/* Least squares on the passive columns P (k of them) of the 9 x m matrix G (column-major,
   9 per column): z = argmin |G_P z - t|, by the normal equations with partial pivoting.
   Returns 0 when they are singular. */
static int nn_ls(const double *G, const double *t, const int *P, int k, double *z) {
  double M[NN_ROWS * NN_ROWS], first = 0;
  for (int a = 0; a < k; a++) {
    const double *ga = G + NN_ROWS * P[a];
    for (int b = 0; b <= a; b++) {
      const double *gb = G + NN_ROWS * P[b];
      double s = 0;
      for (int q = 0; q < NN_ROWS; q++) s += ga[q] * gb[q];
      M[k * a + b] = M[k * b + a] = s;
    }
    double s = 0;
    for (int q = 0; q < NN_ROWS; q++) s += ga[q] * t[q];
    z[a] = s;
    first = fmax(first, fabs(M[k * a]));
  }
  /* a pivot below 1e-13 of the first: the columns are dependent */
  return csph_dense_solve(k, M, z, 1e-13 * (first + 1e-300));
}

/* min |G x - t| over x >= 0 (m columns, m <= NN_MAX), Lawson-Hanson; returns the residual's
   norm, or -1 when the inner least squares fail. */
static double nnls9(const double *G, const double *t, int m, double *x) {
  int P[NN_ROWS], k = 0;
  unsigned char in[NN_MAX] = {0};
  double z[NN_ROWS], res[NN_ROWS], tnorm = 0;
  for (int q = 0; q < NN_ROWS; q++) tnorm += t[q] * t[q];
  tnorm = sqrt(tnorm);
  for (int j = 0; j < m; j++) x[j] = 0;
  memcpy(res, t, sizeof res);
  int dependent = 0; /* a column the passive ones already span: no better x exists */
  for (int outer = 0; outer < 3 * m + 10 && !dependent; outer++) {
    /* the most promising column outside P: the largest gradient G^T (t - G x) */
    int best = -1;
    double wmax = 1e-14 * tnorm;
    for (int j = 0; j < m && k < NN_ROWS; j++) {
      if (in[j]) continue;
      double w = 0;
      for (int q = 0; q < NN_ROWS; q++) w += G[NN_ROWS * j + q] * res[q];
      if (w > wmax) wmax = w, best = j;
    }
    if (best < 0) break;
    P[k++] = best;
    in[best] = 1;
    for (int inner = 0; inner < 3 * NN_ROWS; inner++) {
      if (!nn_ls(G, t, P, k, z)) { /* the new column is dependent: drop it, and stop */
        in[P[--k]] = 0;
        if (k == 0) return -1;
        dependent = 1;
        break;
      }
      double alpha = 1;
      int clip = 0;
      for (int a = 0; a < k; a++)
        if (z[a] <= 0) {
          double xa = x[P[a]], f = xa / (xa - z[a]);
          if (f < alpha) alpha = f;
          clip = 1;
        }
      if (!clip) {
        for (int a = 0; a < k; a++) x[P[a]] = z[a];
        break;
      }
      /* step towards z until a weight reaches zero, and free it */
      for (int a = 0; a < k; a++) x[P[a]] += alpha * (z[a] - x[P[a]]);
      int kk = 0;
      for (int a = 0; a < k; a++) {
        if (x[P[a]] > 1e-15 * tnorm)
          P[kk++] = P[a];
        else
          x[P[a]] = 0, in[P[a]] = 0;
      }
      k = kk;
      if (k == 0) break;
    }
    for (int q = 0; q < NN_ROWS; q++) {
      double v = t[q];
      for (int a = 0; a < k; a++) v -= G[NN_ROWS * P[a] + q] * x[P[a]];
      res[q] = v;
    }
  }
  double r2 = 0;
  for (int q = 0; q < NN_ROWS; q++) r2 += res[q] * res[q];
  return sqrt(r2);
}

/* The entropic projection of the prior weights w0 > 0 onto G x = t: x_j = w0_j exp(g_j . lam)
   minimises sum_j x_j log(x_j / w0_j) - x_j + w0_j under the constraints; lam maximises the
   concave dual lam . t - sum_j x_j(lam), by Newton's method with a backtracking line search.
   Every weight stays positive and as close to the smooth prior as the constraints allow (not
   a sparse vertex). Returns the residual's norm (not small when the constraints have no
   positive solution: lam then diverges). */
static double entropic9(const double *G, const double *t, const double *w0, int m, double *x) {
  double lam[NN_ROWS] = {0}, tn = 0, hist[5];
  for (int q = 0; q < NN_ROWS; q++) tn += t[q] * t[q];
  tn = sqrt(tn);
  double res = INFINITY, xt[NN_MAX];
  memcpy(x, w0, sizeof *x * (size_t)m); /* x(lam) at lam = 0; later the line search's */
  for (int it = 0; it < 60; it++) {
    double grad[NN_ROWS], H[NN_ROWS * NN_ROWS] = {0}, dual = 0;
    memcpy(grad, t, sizeof grad);
    for (int q = 0; q < NN_ROWS; q++) dual += lam[q] * t[q];
    for (int j = 0; j < m; j++) {
      const double *g = G + NN_ROWS * j;
      dual -= x[j];
      for (int q = 0; q < NN_ROWS; q++) {
        grad[q] -= x[j] * g[q];
        for (int r = 0; r <= q; r++) H[NN_ROWS * q + r] += x[j] * g[q] * g[r];
      }
    }
    res = 0;
    for (int q = 0; q < NN_ROWS; q++) res += grad[q] * grad[q];
    res = sqrt(res);
    if (res < 1e-13 * tn) break;
    /* Newton converges in under 15 iterations where the projection exists (measured on the
       LV's lattice); a residual that has not halved over 5 iterations sits at the floor that
       a thin feasible set's diverging multipliers leave, and will stay there. */
    if (it >= 10 && res > 0.5 * hist[it % 5]) break;
    hist[it % 5] = res;
    for (int q = 0; q < NN_ROWS; q++)
      for (int r = 0; r < q; r++) H[NN_ROWS * r + q] = H[NN_ROWS * q + r];
    if (!invert9(H)) return res;
    double step[NN_ROWS] = {0}, slope = 0;
    for (int q = 0; q < NN_ROWS; q++) {
      for (int r = 0; r < NN_ROWS; r++) step[q] += H[NN_ROWS * q + r] * grad[r];
      slope += step[q] * grad[q];
    }
    double a = 1;
    for (int ls = 0; ls < 40; ls++, a *= 0.5) { /* Armijo on the dual */
      double trial[NN_ROWS], d2 = 0;
      for (int q = 0; q < NN_ROWS; q++) {
        trial[q] = lam[q] + a * step[q];
        d2 += trial[q] * t[q];
      }
      for (int j = 0; j < m; j++) {
        const double *g = G + NN_ROWS * j;
        double e = 0;
        for (int q = 0; q < NN_ROWS; q++) e += g[q] * trial[q];
        xt[j] = w0[j] * exp(e);
        d2 -= xt[j];
      }
      if (d2 >= dual + 1e-4 * a * slope) {
        memcpy(lam, trial, sizeof lam);
        memcpy(x, xt, sizeof *x * (size_t)m);
        break;
      }
      if (ls == 39) return res; /* no ascent left: the dual's roundoff floor */
    }
  }
  return res;
}

/* What a positive row needs to know of its particle: the targets of the 9 conditions (in units
   of the support R and the mean diffusivity d), the tensor, the kernel's outward normal and the
   wall, from the particle's own neighbourhood. */
typedef struct pos_row {
  csph_index i;
  double R, d, t[NN_ROWS];
  const double *Di;
  double nrm[3];    /* -sum_j V_j grad W_ij */
  double delta;     /* distance to the wall (0: at the particle) */
  double wall_n[3]; /* and its normal, where delta applies */
  int has_wall;
} pos_row;

/* The row's targets and surface data (pos_row). */
static void positive_setup(pos_row *r, const csph_neighbours *nb, const double *X, const double *V,
                           const double *D, double si, const diff_wall *wall, csph_index i) {
  const double *Di = D + 6 * i;
  double R = nb->support[i], d = si * (Di[0] + Di[1] + Di[2]) / 3, dv[3];
  div_tensor(nb, X, V, D, i, dv);
  double t[NN_ROWS] = {si * dv[0] * R / d, si * dv[1] * R / d, si * dv[2] * R / d,
                       2 * si * Di[0] / d, 2 * si * Di[1] / d, 2 * si * Di[2] / d,
                       2 * si * Di[3] / d, 2 * si * Di[4] / d, 2 * si * Di[5] / d};
  r->i = i;
  r->R = R;
  r->d = d;
  r->Di = Di;
  memcpy(r->t, t, sizeof t);
  r->nrm[0] = r->nrm[1] = r->nrm[2] = 0;
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++)
    for (int q = 0; q < 3; q++) r->nrm[q] -= V[nb->j[p]] * nb->grad_w[3 * p + q];
  /* The wall: where the geometry knows it (wall_distance, wall_normal), the no-flux condition
     holds at the nearest surface point x_i + delta n, not at the particle; otherwise at the
     particle, with the kernel's normal. */
  r->delta = 0;
  r->has_wall = 0;
  if (wall && wall->distance[i] < R) {
    const double *wn = wall->normal + 3 * i;
    double wl = csph_v3_norm(wn);
    if (wl > 0) {
      r->delta = fmax(wall->distance[i], 0);
      r->has_wall = 1;
      for (int q = 0; q < 3; q++) r->wall_n[q] = wn[q] / wl;
    }
  }
}

/* The 9 moment columns of the candidates cols[0..cnt) of row r. */
static void moment_columns(const pos_row *r, const double *X, const csph_index *cols, int cnt,
                           double *G) {
  csph_index i = r->i;
  for (int c = 0; c < cnt; c++) {
    csph_index j = cols[c];
    double u[3] = {(X[3 * j] - X[3 * i]) / r->R, (X[3 * j + 1] - X[3 * i + 1]) / r->R,
                   (X[3 * j + 2] - X[3 * i + 2]) / r->R};
    double *g = G + NN_ROWS * c;
    g[0] = u[0], g[1] = u[1], g[2] = u[2];
    g[3] = u[0] * u[0], g[4] = u[1] * u[1], g[5] = u[2] * u[2];
    g[6] = u[0] * u[1], g[7] = u[1] * u[2], g[8] = u[0] * u[2];
  }
}

/* The positive row of r over the candidates cols[0..cnt): weights x (units d / R^2). With a
   prior w0 (entropic), its entropic projection where one exists. Returns 1 for an interior
   row, 2 for a surface row (the no-flux conditions, or the second moments alone), 0 when
   none exists (or, with interior_only, when no interior row does). G: 9 x cnt, xs: cnt, the
   caller's. */
static int positive_row(const pos_row *r, const double *X, const csph_index *cols, int cnt,
                        const double *w0, int interior_only, double *G, double *x, double *xs) {
  double t[NN_ROWS];
  memcpy(t, r->t, sizeof t);
  moment_columns(r, X, cols, cnt, G);
  double tn = 0;
  for (int q = 0; q < NN_ROWS; q++) tn += t[q] * t[q];
  double res = nnls9(G, t, cnt, x);
  /* The minimal stencil first: it is cheap, says whether any positive row exists (surface
     rows, whose neighbours lie in a half-space, have none, and would cost the Newton
     iteration its whole budget), and is the row where the feasible set is too thin for the
     entropic iteration. */
  if (res >= 0 && res < 1e-11 * sqrt(tn)) {
    if (w0) {
      memcpy(xs, x, sizeof *x * (size_t)cnt);
      double re = entropic9(G, t, w0, cnt, x);
      if (!(re >= 0 && re < 1e-11 * sqrt(tn))) memcpy(x, xs, sizeof *x * (size_t)cnt);
    }
    return 1;
  }
  if (interior_only) return 0;
  /* A surface row: ask only what the no-flux condition allows. Exactness for the quadratics
     whose flux D grad v . n vanishes here needs the first moment only orthogonally to D n (its
     component along D n meets grad v . D n = 0), with n the outward normal. Solved by least
     squares (a stencil). */
  double nl = csph_v3_norm(r->nrm), nn[3], mv[3], b1[3], b2[3];
  if (!(nl * r->R >= 0.05)) return 0; /* not a surface: no such row */
  for (int q = 0; q < 3; q++) nn[q] = r->has_wall ? r->wall_n[q] : r->nrm[q] / nl;
  sym_apply(r->Di, nn, mv);
  double mn = csph_v3_norm(mv);
  if (!(mn > 0)) return 0;
  for (int q = 0; q < 3; q++) mv[q] /= mn;
  if (r->delta > 0) {
    /* With g = grad v(x_i) and m = D n / |D n|, no flux at the wall is g . m = -delta n.H.m
       for a quadratic v: the component of g along m is no longer free but set by H, so each
       second-moment condition gains the first moment along m times -2 delta/R sym(n m) (and
       its target the same times div D . m). */
    double dl = r->delta / r->R, tdm = t[0] * mv[0] + t[1] * mv[1] + t[2] * mv[2];
    double N[6] = {nn[0] * mv[0],
                   nn[1] * mv[1],
                   nn[2] * mv[2],
                   0.5 * (nn[0] * mv[1] + nn[1] * mv[0]),
                   0.5 * (nn[1] * mv[2] + nn[2] * mv[1]),
                   0.5 * (nn[0] * mv[2] + nn[2] * mv[0])};
    for (int c = 0; c < cnt; c++) {
      double *g = G + NN_ROWS * c, mu = g[0] * mv[0] + g[1] * mv[1] + g[2] * mv[2];
      for (int q = 0; q < 6; q++) g[3 + q] -= 2 * dl * mu * N[q];
    }
    for (int q = 0; q < 6; q++) t[3 + q] -= 2 * dl * tdm * N[q];
  }
  double e0[3] = {fabs(mv[0]) < 0.9 ? 1 : 0, fabs(mv[0]) < 0.9 ? 0 : 1, 0};
  csph_v3_cross(mv, e0, b1);
  double b1n = csph_v3_norm(b1);
  for (int q = 0; q < 3; q++) b1[q] /= b1n;
  csph_v3_cross(mv, b1, b2);
  double dvs[3] = {t[0], t[1], t[2]};
  t[0] = csph_v3_dot(dvs, b1), t[1] = csph_v3_dot(dvs, b2), t[2] = 0;
  for (int c = 0; c < cnt; c++) {
    double *g = G + NN_ROWS * c, u[3] = {g[0], g[1], g[2]};
    g[0] = csph_v3_dot(u, b1), g[1] = csph_v3_dot(u, b2), g[2] = 0;
  }
  tn = 0;
  for (int q = 0; q < NN_ROWS; q++) tn += t[q] * t[q];
  res = nnls9(G, t, cnt, x);
  if (res >= 0 && res < 1e-11 * sqrt(tn)) return 2;
  /* An edge or a corner, where one normal does not say which first moments the flux condition
     frees: the second moments alone (positive, first order at the surface, as the natural
     rows). */
  for (int c = 0; c < cnt; c++) G[NN_ROWS * c] = G[NN_ROWS * c + 1] = 0;
  t[0] = t[1] = 0;
  tn = 0;
  for (int q = 0; q < NN_ROWS; q++) tn += t[q] * t[q];
  res = nnls9(G, t, cnt, x);
  return res >= 0 && res < 1e-11 * sqrt(tn) ? 2 : 0;
}

/* The candidates of a widened row: the particles other than i within rw of it and of its
   scale, nearest first, at most NN_MAX. Returns their number. */
static int widened_candidates(const csph_grid *g, const double *X, const double *scale,
                              csph_index i, double rw, csph_index *cols, double *dist) {
  int n = 0, reach = (int)ceil(rw / g->cell);
  int c0[3];
  csph_grid_cell(g, X + 3 * i, c0);
  double si = scale ? scale[i] : 1;
  for (int k = c0[2] - reach; k <= c0[2] + reach; k++)
    for (int jj = c0[1] - reach; jj <= c0[1] + reach; jj++)
      for (int ii = c0[0] - reach; ii <= c0[0] + reach; ii++) {
        if (k < 0 || jj < 0 || ii < 0 || k >= g->dims[2] || jj >= g->dims[1] || ii >= g->dims[0])
          continue;
        if (csph_grid_gap2(g, X + 3 * i, ii, jj, k) > rw * rw) continue;
        int64_t c = csph_grid_id(g, ii, jj, k);
        for (int64_t q = g->start[c]; q < g->start[c + 1]; q++) {
          csph_index j = g->items[q];
          if (j == i || (scale && scale[j] != si)) continue;
          double d2 = 0;
          for (int a = 0; a < 3; a++)
            d2 += (X[3 * j + a] - X[3 * i + a]) * (X[3 * j + a] - X[3 * i + a]);
          if (d2 >= rw * rw) continue;
          /* insertion into the nearest NN_MAX */
          int at = n < NN_MAX ? n++ : NN_MAX;
          if (at == NN_MAX && d2 >= dist[NN_MAX - 1]) continue;
          if (at == NN_MAX) at = NN_MAX - 1;
          while (at > 0 && dist[at - 1] > d2) {
            dist[at] = dist[at - 1];
            cols[at] = cols[at - 1];
            at--;
          }
          dist[at] = d2;
          cols[at] = j;
        }
      }
  return n;
}

/* A widened row, found in the second pass. */
typedef struct wide_row {
  csph_index i;
  int cnt;
  csph_index *cols;
  double *a;
} wide_row;

/* The operator's structure with the widened rows in place of the neighbour list's: m then
   owns row, col and new weights. */
static int splice_rows(diff_matrix *m, const csph_neighbours *nb, const wide_row *wide,
                       csph_index n_wide) {
  csph_index n = nb->n;
  int64_t *row = malloc(sizeof *row * ((size_t)n + 1));
  if (row == NULL) return CSPH_ERR_NOMEM;
  row[0] = 0;
  for (csph_index i = 0, q = 0; i < n; i++) {
    int64_t cnt = nb->offset[i + 1] - nb->offset[i];
    if (q < n_wide && wide[q].i == i) {
      if (wide[q].cnt > 0) cnt = wide[q].cnt;
      q++;
    }
    row[i + 1] = row[i] + cnt;
  }
  csph_index *col = malloc(sizeof *col * (size_t)(row[n] ? row[n] : 1));
  double *a = malloc(sizeof *a * (size_t)(row[n] ? row[n] : 1));
  if (col == NULL || a == NULL) {
    free(row), free(col), free(a);
    return CSPH_ERR_NOMEM;
  }
  for (csph_index i = 0, q = 0; i < n; i++) {
    const wide_row *w = q < n_wide && wide[q].i == i ? &wide[q++] : NULL;
    int64_t at = row[i];
    if (w && w->cnt > 0) {
      memcpy(col + at, w->cols, sizeof *col * (size_t)w->cnt);
      memcpy(a + at, w->a, sizeof *a * (size_t)w->cnt);
    } else {
      int64_t p0 = nb->offset[i], cnt = nb->offset[i + 1] - p0;
      memcpy(col + at, nb->j + p0, sizeof *col * (size_t)cnt);
      memcpy(a + at, m->a + p0, sizeof *a * (size_t)cnt);
    }
  }
  free(m->a);
  m->a = a;
  m->row = m->own_row = row;
  m->col = m->own_col = col;
  return CSPH_OK;
}

/* Replaces each row that has a positive stencil (and no region interface) by it: an interior
   stencil among its neighbours; failing that, with widen above 1 and away from the wall (its
   distance to the wall, where the geometry knows it, at least the support), an interior one
   among the particles within 1.25, 1.5, ... up to widen times its support (the nearest
   NN_MAX, so that a dense cloud reaches less far; the first found; a minimal stencil, also
   under `entropic`, whose prior is the kernel's and vanishes beyond the support); failing that, a
   surface row among its neighbours; failing that, its non-negative weights (counted). A wider reach
   along a wall would cost more accuracy than the first-order row it replaces (the helical tube of
   test_ep). */
static int correct_positive(diff_matrix *m, int entropic, const csph_neighbours *nb,
                            const double *X, const double *V, const double *D, const double *scale,
                            const diff_wall *wall, double widen) {
  csph_index positive = 0, boundary = 0, widened = 0, n = nb->n;
  unsigned char *pending = calloc((size_t)(n ? n : 1), 1);
  if (pending == NULL) return CSPH_ERR_NOMEM;
  int oom = 0;
#pragma omp parallel reduction(+ : positive) reduction(| : oom)
  {
    double *G = malloc(sizeof *G * NN_ROWS * NN_MAX), *x = malloc(sizeof *x * NN_MAX);
    double *w0 = entropic ? malloc(sizeof *w0 * NN_MAX) : NULL;
    double *xs = malloc(sizeof *xs * NN_MAX);
    if (G == NULL || x == NULL || xs == NULL || (entropic && w0 == NULL)) oom = 1;
#pragma omp for schedule(dynamic, 64)
    for (csph_index i = 0; i < n; i++) {
      if (oom) continue;
      int64_t p0 = nb->offset[i], cnt = nb->offset[i + 1] - p0;
      double si = scale ? scale[i] : 1;
      int iface = !(si > 0);
      for (int64_t p = p0; scale && p < p0 + cnt; p++) iface |= scale[nb->j[p]] != si;
      if (iface) continue; /* keeps its weights from above: not counted */
      pending[i] = 1;
      if (cnt > NN_MAX || cnt < NN_ROWS) continue;
      pos_row r;
      positive_setup(&r, nb, X, V, D, si, wall, i);
      if (w0) /* the prior: the isotropic kernel weight V_j |W'| / r, in the same units */
        for (int64_t c = 0; c < cnt; c++) {
          int64_t p = p0 + c;
          w0[c] = V[nb->j[p]] * fabs(nb->dwdr[p]) / nb->r[p] * r.R * r.R;
        }
      if (positive_row(&r, X, nb->j + p0, (int)cnt, w0, 1, G, x, xs) != 1) continue;
      for (int64_t c = 0; c < cnt; c++) m->a[p0 + c] = x[c] * r.d / (r.R * r.R);
      positive++;
      pending[i] = 0;
    }
    free(G);
    free(x);
    free(w0);
    free(xs);
  }
  csph_index n_pending = 0, k = 0;
  for (csph_index i = 0; i < n; i++) n_pending += pending[i];
  wide_row *wide = calloc((size_t)(n_pending ? n_pending : 1), sizeof *wide);
  csph_grid grid = {0};
  if (wide == NULL) oom = 1;
  for (csph_index i = 0; wide && i < n; i++)
    if (pending[i]) wide[k++].i = i;
  if (!oom && n_pending > 0 && widen > 1) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double rmax = 0;
    for (csph_index i = 0; i < n; i++) {
      for (int a = 0; a < 3; a++)
        lo[a] = fmin(lo[a], X[3 * i + a]), hi[a] = fmax(hi[a], X[3 * i + a]);
      rmax = fmax(rmax, nb->support[i]);
    }
    csph_grid_fit(&grid, lo, hi, rmax, 8 * (int64_t)n + 64, 1.5);
    if (csph_grid_points(&grid, X, n) != CSPH_OK) oom = 1;
  }
  csph_index infeasible = 0;
  if (!oom && n_pending > 0) {
#pragma omp parallel reduction(+ : positive, boundary, widened, infeasible) reduction(| : oom)
    {
      double *G = malloc(sizeof *G * NN_ROWS * NN_MAX), *x = malloc(sizeof *x * NN_MAX);
      double *xs = malloc(sizeof *xs * NN_MAX), *dist = malloc(sizeof *dist * NN_MAX);
      csph_index *cols = malloc(sizeof *cols * NN_MAX);
      if (!G || !x || !xs || !dist || !cols) oom = 1;
#pragma omp for schedule(dynamic, 16)
      for (csph_index q = 0; q < n_pending; q++) {
        if (oom) continue;
        csph_index i = wide[q].i;
        int64_t p0 = nb->offset[i], cnt = nb->offset[i + 1] - p0;
        double si = scale ? scale[i] : 1;
        pos_row r;
        positive_setup(&r, nb, X, V, D, si, wall, i);
        int at_wall = wall && wall->distance[i] < r.R;
        double reached = r.R; /* the radius the last candidate set spanned */
        for (double f = 1.25; grid.start && !at_wall && f <= widen + 1e-9; f += 0.25) {
          int wc = widened_candidates(&grid, X, scale, i, f * r.R, cols, dist);
          /* capped at NN_MAX inside the last radius: the same set as the last try */
          if (wc == NN_MAX && sqrt(dist[NN_MAX - 1]) < reached) break;
          reached = f * r.R;
          if (wc < NN_ROWS || positive_row(&r, X, cols, wc, NULL, 1, G, x, xs) != 1) continue;
          int keep = 0;
          for (int c = 0; c < wc; c++) keep += x[c] > 0;
          if (keep == 0) continue;
          wide[q].cols = malloc(sizeof *wide[q].cols * (size_t)keep);
          wide[q].a = malloc(sizeof *wide[q].a * (size_t)keep);
          if (!wide[q].cols || !wide[q].a) {
            oom = 1;
            break;
          }
          for (int c = 0; c < wc; c++)
            if (x[c] > 0) {
              wide[q].cols[wide[q].cnt] = cols[c];
              wide[q].a[wide[q].cnt++] = x[c] * r.d / (r.R * r.R);
            }
          break;
        }
        if (wide[q].cnt > 0) {
          positive++;
          widened++;
          continue;
        }
        int kind = cnt > NN_MAX || cnt < NN_ROWS
                       ? 0
                       : positive_row(&r, X, nb->j + p0, (int)cnt, NULL, 0, G, x, xs);
        if (kind == 0) { /* none: the row from above without its negative weights, so that
                            the maximum principle still holds */
          for (int64_t c = 0; c < cnt; c++) m->a[p0 + c] = fmax(m->a[p0 + c], 0);
          infeasible++;
          continue;
        }
        for (int64_t c = 0; c < cnt; c++) m->a[p0 + c] = x[c] * r.d / (r.R * r.R);
        positive++;
        boundary++;
      }
      free(G), free(x), free(xs), free(dist), free(cols);
    }
  }
  csph_grid_free(&grid);
  int rc = oom ? CSPH_ERR_NOMEM : CSPH_OK;
  if (rc == CSPH_OK && widened > 0) rc = splice_rows(m, nb, wide, n_pending);
  for (csph_index q = 0; wide && q < n_pending; q++) free(wide[q].cols), free(wide[q].a);
  free(wide);
  free(pending);
  m->positive = positive;
  m->infeasible = infeasible;
  m->widened = widened;
  m->boundary = boundary;
  return rc;
}

int diff_assemble(diff_matrix *m, int op, int correct, const csph_neighbours *nb, const double *X,
                  const double *V, const double *D, const double *scale, const diff_wall *wall,
                  int arithmetic, double widen, csph_index *bad) {
  m->n = nb->n;
  m->row = nb->offset;
  m->col = nb->j;
  m->own_row = NULL;
  m->own_col = NULL;
  m->a = malloc(sizeof *m->a * (size_t)(nb->pairs ? nb->pairs : 1));
  double *A = malloc(sizeof *A * 6 * (size_t)(nb->n ? nb->n : 1));
  unsigned char *in = calloc((size_t)(nb->n ? nb->n : 1), 1);
  if (m->a == NULL || A == NULL || in == NULL) {
    free(A), free(in);
    return CSPH_ERR_NOMEM;
  }
  csph_index first_bad = nb->n, corrected = 0;
#pragma omp parallel for schedule(static) reduction(min : first_bad) reduction(+ : corrected)
  for (csph_index i = 0; i < nb->n; i++) {
    if (nb->offset[i + 1] == nb->offset[i] && i < first_bad) first_bad = i;
    if (correct >= DIFF_CORRECT_TENSOR) {
      in[i] = (unsigned char)corrected_tensor(op, nb, X, V, i, D + 6 * i, A + 6 * i);
      corrected += in[i];
    } else {
      memcpy(A + 6 * i, D + 6 * i, 6 * sizeof(double));
    }
  }
  if (first_bad < nb->n) {
    free(A), free(in);
    *bad = first_bad;
    return CSPH_ERR_INPUT;
  }
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++) {
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      double r = nb->r[p], e[3], Aij[6], alpha, beta;
      for (int q = 0; q < 3; q++) e[q] = (X[3 * i + q] - X[3 * j + q]) / r;
      for (int q = 0; q < 6; q++) Aij[q] = 0.5 * (A[6 * i + q] + A[6 * j + q]);
      radial(op, nb, p, &alpha, &beta);
      double s = scale ? pair_scale(scale[i], scale[j], arithmetic) : 1.0;
      m->a[p] = s * V[j] * (alpha * quad(Aij, e) + beta * (Aij[0] + Aij[1] + Aij[2]));
    }
  }
  int rc = CSPH_OK;
  m->cg_iterations = 0;
  m->cg_residual = 0;
  m->constrained = 0;
  if (correct == DIFF_CORRECT_WEIGHTS) {
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < nb->n; i++) {
      int iface = 0;
      for (int64_t p = nb->offset[i]; scale && p < nb->offset[i + 1]; p++)
        iface |= scale[nb->j[p]] != scale[i];
      in[i] = (unsigned char)(!iface && complete(nb, X, V, i));
    }
    for (csph_index i = 0; i < nb->n; i++) m->constrained += in[i];
    rc = correct_weights(m, nb, X, V, D, scale, in);
  }
  m->positive = m->infeasible = m->widened = 0;
  if (correct == DIFF_CORRECT_POSITIVE || correct == DIFF_CORRECT_ENTROPIC)
    rc = correct_positive(m, correct == DIFF_CORRECT_ENTROPIC, nb, X, V, D, scale, wall, widen);
  free(A), free(in);
  if (rc != CSPH_OK) return rc;
  double gersh = 0;
  int64_t negative = 0;
#pragma omp parallel for schedule(static) reduction(max : gersh) reduction(+ : negative)
  for (csph_index i = 0; i < nb->n; i++) {
    double row_abs = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) {
      row_abs += fabs(m->a[p]);
      if (m->a[p] < 0) negative++;
    }
    if (row_abs > gersh) gersh = row_abs;
  }
  m->gersh = gersh;
  m->negative = negative;
  m->corrected = corrected;
  return CSPH_OK;
}

void diff_apply(const diff_matrix *m, const double *v, double *out) {
  const int64_t *row = m->row;
  const csph_index *col = m->col;
  const double *a = m->a;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < m->n; i++) {
    double vi = v[i], acc = 0;
    for (int64_t p = row[i]; p < row[i + 1]; p++) acc += a[p] * (v[col[p]] - vi);
    out[i] = acc;
  }
}

/* y = A x (diffusion.h, diff_solve). */
static void shifted_apply(const diff_matrix *m, double c0, double c1, const unsigned char *fixed,
                          const double *x, double *y) {
  diff_apply(m, x, y);
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < m->n; i++) y[i] = fixed && fixed[i] ? x[i] : c0 * x[i] + c1 * y[i];
}

int diff_solve(const diff_matrix *m, double c0, double c1, const unsigned char *fixed,
               const double *b, double *u, double atol, double rtol, int max_it, double *work,
               diff_solve_report *rep) {
  csph_index n = m->n;
  double *r = work, *r0 = work + n, *p = work + 2 * n, *v = work + 3 * n, *s = work + 4 * n;
  double *t = work + 5 * n, *ph = work + 6 * n, *sh = work + 7 * n, *dinv = work + 8 * n;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    double rowsum = 0;
    for (int64_t q = m->row[i]; q < m->row[i + 1]; q++) rowsum += m->a[q];
    double d = c0 - c1 * rowsum; /* L's diagonal is -sum_j a_ij */
    dinv[i] = (fixed && fixed[i]) || d == 0 ? 1 : 1 / d;
  }
  double bn = sqrt(dot(b, b, n));
  shifted_apply(m, c0, c1, fixed, u, r);
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    r[i] = b[i] - r[i];
    r0[i] = r[i];
    p[i] = v[i] = 0;
  }
  double rho = 1, alpha = 1, omega = 1, rn = sqrt(dot(r, r, n));
  double tol = atol + rtol * (bn > 0 ? bn : 1);
  int it = 0, restarts = 0;
  *rep = (diff_solve_report){0};
  while (rn > tol && it < max_it) {
    double rho1 = dot(r0, r, n);
    int broke = rho1 == 0 || !isfinite(rho1);
    if (!broke) {
      double beta = (rho1 / rho) * (alpha / omega);
#pragma omp parallel for schedule(static)
      for (csph_index i = 0; i < n; i++) {
        p[i] = r[i] + beta * (p[i] - omega * v[i]);
        ph[i] = dinv[i] * p[i];
      }
      shifted_apply(m, c0, c1, fixed, ph, v);
      alpha = rho1 / dot(r0, v, n);
      broke = !isfinite(alpha);
    }
    if (!broke) {
#pragma omp parallel for schedule(static)
      for (csph_index i = 0; i < n; i++) {
        s[i] = r[i] - alpha * v[i];
        sh[i] = dinv[i] * s[i];
      }
      shifted_apply(m, c0, c1, fixed, sh, t);
      double tt = dot(t, t, n);
      omega = tt > 0 ? dot(t, s, n) / tt : 0;
#pragma omp parallel for schedule(static)
      for (csph_index i = 0; i < n; i++) {
        u[i] += alpha * ph[i] + omega * sh[i];
        r[i] = s[i] - omega * t[i];
      }
      rho = rho1;
      rn = sqrt(dot(r, r, n));
      it++;
      broke = omega == 0 || !isfinite(rn);
    }
    if (broke) { /* a breakdown: once, start again from the shadow residual r0 = r */
      if (restarts++ > 0 || !isfinite(rn)) {
        rep->breakdown = 1;
        break;
      }
#pragma omp parallel for schedule(static)
      for (csph_index i = 0; i < n; i++) {
        r0[i] = r[i];
        p[i] = v[i] = 0;
      }
      rho = alpha = omega = 1;
    }
  }
  rep->iterations = it;
  rep->residual = rn;
  rep->converged = rn <= tol;
  return rep->converged;
}

static csph_index find_root(csph_index *parent, csph_index i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]]; /* path halving */
    i = parent[i];
  }
  return i;
}

int diff_structure(const diff_matrix *m, const double *scale, csph_index *components,
                   double *weakest) {
  csph_index n = m->n, *parent = malloc(sizeof *parent * (size_t)(n ? n : 1));
  double *rowsum = malloc(sizeof *rowsum * (size_t)(n ? n : 1));
  if (parent == NULL || rowsum == NULL) {
    free(parent);
    free(rowsum);
    return CSPH_ERR_NOMEM;
  }
  for (csph_index i = 0; i < n; i++) parent[i] = i;
  double total = 0;
  csph_index conducting = 0;
  for (csph_index i = 0; i < n; i++) {
    double r = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) {
      if (!(m->a[p] > 0)) continue;
      r += m->a[p];
      csph_index a = find_root(parent, i), b = find_root(parent, m->col[p]);
      if (a != b) parent[a < b ? b : a] = a < b ? a : b;
    }
    rowsum[i] = r;
    if (!scale || scale[i] > 0) {
      total += r;
      conducting++;
    }
  }
  csph_index comps = 0;
  double low = INFINITY;
  for (csph_index i = 0; i < n; i++) {
    if (scale && !(scale[i] > 0)) continue; /* a scar conducts nothing, by design */
    comps += find_root(parent, i) == i;
    low = fmin(low, rowsum[i]);
  }
  *components = comps;
  *weakest = conducting && total > 0 ? low / (total / conducting) : 0;
  free(parent);
  free(rowsum);
  return CSPH_OK;
}

int diff_split_stiff(diff_matrix *m, double row_limit, diff_stiff *out) {
  csph_index n = m->n;
  int64_t total = m->row[n];
  *out = (diff_stiff){0};
  diff_matrix *st = &out->m;
  unsigned char *take = calloc((size_t)(total ? total : 1), 1);
  unsigned char *closed = calloc((size_t)(total ? total : 1), 1);
  csph_index *loc = malloc(sizeof *loc * (size_t)(n ? n : 1));
  if (!take || !closed || !loc) {
    free(take), free(closed), free(loc);
    return CSPH_ERR_NOMEM;
  }
#pragma omp parallel for schedule(dynamic, 256)
  for (csph_index i = 0; i < n; i++) {
    double sum = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) sum += fabs(m->a[p]);
    /* the largest positive weight left (rows are short): only those, so that the stiff
       operator keeps non-negative weights and I - dt L_stiff is an M-matrix; a negative
       weight stays in the explicit rest, in its Gershgorin bound */
    while (sum > row_limit) {
      int64_t best = -1;
      for (int64_t p = m->row[i]; p < m->row[i + 1]; p++)
        if (!take[p] && m->a[p] > 0 && (best < 0 || m->a[p] > m->a[best])) best = p;
      if (best < 0) break;
      take[best] = 1;
      sum -= m->a[best];
    }
  }
  /* The reverse pairs (positive too): closed = take, then from each taken pair (j, i) to its
     reverse in row i, one scan of row i per taken pair. */
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < total; p++) closed[p] = take[p];
#pragma omp parallel for schedule(dynamic, 256)
  for (csph_index j = 0; j < n; j++)
    for (int64_t q = m->row[j]; q < m->row[j + 1]; q++) {
      if (!take[q]) continue;
      csph_index i = m->col[q];
      for (int64_t p = m->row[i]; p < m->row[i + 1]; p++)
        if (m->col[p] == j && m->a[p] > 0) {
#pragma omp atomic write
          closed[p] = 1;
        }
    }
  /* The rows the stiff pairs touch, numbered: both ends of each pair (a neighbour list that
     is not symmetric may lack the reverse pair; that row is then an identity row). */
  for (csph_index i = 0; i < n; i++) loc[i] = -1;
  int64_t moved = 0;
  for (csph_index i = 0; i < n; i++)
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++)
      if (closed[p]) {
        loc[i] = loc[m->col[p]] = 0;
        moved++;
      }
  csph_index k = 0;
  for (csph_index i = 0; i < n; i++)
    if (loc[i] == 0) loc[i] = k++;
  st->n = out->n = k;
  out->pairs = moved;
  out->rows = malloc(sizeof *out->rows * (size_t)(k ? k : 1));
  st->own_row = calloc((size_t)k + 1, sizeof *st->own_row);
  st->own_col = malloc(sizeof *st->own_col * (size_t)(moved ? moved : 1));
  st->a = malloc(sizeof *st->a * (size_t)(moved ? moved : 1));
  if (!out->rows || !st->own_row || !st->own_col || !st->a) {
    free(take), free(closed), free(loc);
    diff_stiff_free(out);
    return CSPH_ERR_NOMEM;
  }
  for (csph_index i = 0; i < n; i++) {
    if (loc[i] < 0) continue;
    csph_index r = loc[i];
    out->rows[r] = i;
    int64_t at = st->own_row[r];
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++)
      if (closed[p]) {
        st->own_col[at] = loc[m->col[p]];
        st->a[at++] = m->a[p];
      }
    st->own_row[r + 1] = at;
  }
  st->row = st->own_row;
  st->col = st->own_col;
  double gersh = 0, gersh_stiff = 0;
#pragma omp parallel for schedule(static) reduction(max : gersh, gersh_stiff)
  for (csph_index i = 0; i < n; i++) {
    double rest = 0, moved_sum = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) {
      if (closed[p]) {
        moved_sum += fabs(m->a[p]);
        m->a[p] = 0;
      }
      rest += fabs(m->a[p]);
    }
    gersh = fmax(gersh, rest);
    gersh_stiff = fmax(gersh_stiff, moved_sum);
  }
  st->gersh = gersh_stiff;
  m->gersh = gersh;
  free(take), free(closed), free(loc);
  return CSPH_OK;
}

int diff_compact(diff_matrix *m) {
  csph_index n = m->n;
  int64_t *row = malloc(sizeof *row * ((size_t)n + 1));
  if (row == NULL) return CSPH_ERR_NOMEM;
  row[0] = 0;
  for (csph_index i = 0; i < n; i++) {
    int64_t k = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) k += m->a[p] != 0;
    row[i + 1] = row[i] + k;
  }
  int64_t nnz = row[n];
  csph_index *col = malloc(sizeof *col * (size_t)(nnz ? nnz : 1));
  double *a = malloc(sizeof *a * (size_t)(nnz ? nnz : 1));
  if (col == NULL || a == NULL) {
    free(row), free(col), free(a);
    return CSPH_ERR_NOMEM;
  }
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    int64_t at = row[i];
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++)
      if (m->a[p] != 0) {
        col[at] = m->col[p];
        a[at++] = m->a[p];
      }
  }
  diff_free(m);
  m->a = a;
  m->row = m->own_row = row;
  m->col = m->own_col = col;
  return CSPH_OK;
}

void diff_stiff_free(diff_stiff *s) {
  diff_free(&s->m);
  free(s->rows);
  s->rows = NULL;
}

void diff_free(diff_matrix *m) {
  free(m->a);
  free(m->own_row);
  free(m->own_col);
  m->a = NULL;
  m->own_row = NULL;
  m->own_col = NULL;
}
