/* Assembly and application of the diffusion operator; see ms.h for the formulas.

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

#include "ms.h"

/* The pair's share of two conductivity scales: zero when either is zero (a scar insulates);
   otherwise their harmonic mean (series resistances) or, with `arithmetic`, the pair mean
   that D_bar takes for the fibre tensor. */
static double pair_scale(double a, double b, int arithmetic) {
  if (!(a > 0 && b > 0)) return 0;
  return arithmetic ? 0.5 * (a + b) : 2 * a * b / (a + b);
}

/* Symmetric tensors as 6-vectors (xx, yy, zz, xy, yz, xz). */
static void d_tensor(const double *f, double d_f, double ar, double t[6]) {
  if (f == NULL) {
    t[0] = t[1] = t[2] = d_f;
    t[3] = t[4] = t[5] = 0;
    return;
  }
  double b = d_f * (1 - ar);
  t[0] = d_f * ar + b * f[0] * f[0];
  t[1] = d_f * ar + b * f[1] * f[1];
  t[2] = d_f * ar + b * f[2] * f[2];
  t[3] = b * f[0] * f[1];
  t[4] = b * f[1] * f[2];
  t[5] = b * f[0] * f[2];
}

static double quad(const double t[6], const double e[3]) {
  return t[0] * e[0] * e[0] + t[1] * e[1] * e[1] + t[2] * e[2] * e[2] +
         2 * (t[3] * e[0] * e[1] + t[4] * e[1] * e[2] + t[5] * e[0] * e[2]);
}

static void radial(int op, const csph_neighbours *nb, int64_t p, double *alpha, double *beta) {
  double dw_r = nb->dwdr[p] / nb->r[p];
  *beta = dw_r;
  *alpha = op == MS_HESSIAN ? nb->d2wdr2[p] - dw_r : -5 * dw_r;
}

/* Solves the 6 x 6 system M x = b by Gaussian elimination with partial pivoting; returns 0
   when M is singular. */
static int solve6(double M[6][6], double b[6], double x[6]) {
  for (int c = 0; c < 6; c++) {
    int piv = c;
    for (int r = c + 1; r < 6; r++)
      if (fabs(M[r][c]) > fabs(M[piv][c])) piv = r;
    if (!(fabs(M[piv][c]) > 1e-300)) return 0;
    if (piv != c) {
      for (int k = 0; k < 6; k++) {
        double t = M[c][k];
        M[c][k] = M[piv][k];
        M[piv][k] = t;
      }
      double t = b[c];
      b[c] = b[piv];
      b[piv] = t;
    }
    for (int r = c + 1; r < 6; r++) {
      double m = M[r][c] / M[c][c];
      for (int k = c; k < 6; k++) M[r][k] -= m * M[c][k];
      b[r] -= m * b[c];
    }
  }
  for (int c = 5; c >= 0; c--) {
    double s = b[c];
    for (int k = c + 1; k < 6; k++) s -= M[c][k] * x[k];
    x[c] = s / M[c][c];
  }
  return 1;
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
  double b[6];
  memcpy(b, D, sizeof b);
  double x[6];
  if (!solve6(M, b, x)) return 0;
  memcpy(A, x, sizeof x);
  return 1;
}

int ms_assemble(ms_matrix *m, int op, int correct, const csph_neighbours *nb, const double *X,
                const double *V, const double *fibre, const double *scale, int arithmetic,
                double d_f, double ar, csph_index *bad) {
  m->n = nb->n;
  m->row = nb->offset;
  m->col = nb->j;
  m->a = malloc(sizeof *m->a * (size_t)(nb->pairs ? nb->pairs : 1));
  double *A = malloc(sizeof *A * 6 * (size_t)(nb->n ? nb->n : 1));
  if (m->a == NULL || A == NULL) {
    free(A);
    return CSPH_ERR_NOMEM;
  }
  csph_index first_bad = nb->n, corrected = 0;
#pragma omp parallel for schedule(static) reduction(min : first_bad) reduction(+ : corrected)
  for (csph_index i = 0; i < nb->n; i++) {
    if (nb->offset[i + 1] == nb->offset[i] && i < first_bad) first_bad = i;
    double D[6];
    d_tensor(fibre ? fibre + 3 * i : NULL, d_f, ar, D);
    if (correct)
      corrected += corrected_tensor(op, nb, X, V, i, D, A + 6 * i);
    else
      memcpy(A + 6 * i, D, sizeof D);
  }
  double gersh = 0;
  int64_t negative = 0;
#pragma omp parallel for schedule(static) reduction(max : gersh) reduction(+ : negative)
  for (csph_index i = 0; i < nb->n; i++) {
    double row_abs = 0;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      double r = nb->r[p], e[3], Aij[6], alpha, beta;
      for (int q = 0; q < 3; q++) e[q] = (X[3 * i + q] - X[3 * j + q]) / r;
      for (int q = 0; q < 6; q++) Aij[q] = 0.5 * (A[6 * i + q] + A[6 * j + q]);
      radial(op, nb, p, &alpha, &beta);
      double s = scale ? pair_scale(scale[i], scale[j], arithmetic) : 1.0;
      double a = s * V[j] * (alpha * quad(Aij, e) + beta * (Aij[0] + Aij[1] + Aij[2]));
      m->a[p] = a;
      row_abs += fabs(a);
      if (a < 0) negative++;
    }
    if (row_abs > gersh) gersh = row_abs;
  }
  free(A);
  m->gersh = gersh;
  m->negative = negative;
  m->corrected = corrected;
  if (first_bad < nb->n) {
    *bad = first_bad;
    return CSPH_ERR_INPUT;
  }
  return CSPH_OK;
}

void ms_apply(const ms_matrix *m, const double *v, double *out) {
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

void ms_matrix_free(ms_matrix *m) {
  free(m->a);
  m->a = NULL;
}
