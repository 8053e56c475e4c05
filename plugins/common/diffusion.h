/*
 * The SPH diffusion operator (L v)_i = sum_j a_ij (v_j - v_i) of a per-particle diffusivity
 * tensor D_i: the monodomain's (ep/mitchell_schaeffer) and the Laplace frame's
 * (geometry/laplace_frame, D = I). Compiled into each plug-in that uses it.
 *
 * It is linear and fixed in the reference configuration, so it is assembled once into a
 * sparse matrix. The caller gives each particle's tensor D_i (6 per particle: xx, yy, zz, xy,
 * yz, xz; unscaled) and optionally a scale s_i. With the pair mean
 * Dbar_ij = s_ij (D_i + D_j) / 2, s_ij the harmonic mean of the scales (0 when either is 0:
 * a scar conducts nothing, in or out; arithmetic as an option), e = (X_i - X_j)/r, W' and W''
 * the kernel's radial derivatives:
 *   pair    (Espanol & Revenga 2003; Brookshaw when D is isotropic)
 *           a_ij = -V_j (W'/r) [ (d + 2) e.Dbar e - tr Dbar ],   d = 3
 *   hessian (the thesis' eq 4.18-4.19, D : sum_j V_j (v_j - v_i) Hess W_ij + div(D) . grad v)
 *           a_ij =  V_j Dbar : Hess W_ij = V_j [ W'' e.Dbar e + (W'/r)(tr Dbar - e.Dbar e) ].
 *           Taking D at the pair mean folds the thesis' div(D) . grad v term into the Hessian
 *           term: in the continuum limit sum_j V_j (D_j - D_i)/2 : Hess W_ij (v_j - v_i)
 *           tends to div(D) . grad v.
 * In both V_i a_ij is symmetric in i, j, so sum_i V_i (L v)_i = 0 to round-off (no flux
 * leaves the body: the natural no-flux boundary of SPH). The corrections that make them exact
 * for quadratic fields (`tensor` on lattices, `weights` on any cloud) keep that symmetry;
 * `positive` and `entropic` instead give each particle its own row of non-negative weights
 * exact for quadratic fields (a maximum principle; not symmetric); diffusion.c describes them.
 */
#ifndef CSPH_COMMON_DIFFUSION_H
#define CSPH_COMMON_DIFFUSION_H

#include <stdint.h>

#include <cardiosph/plugin.h>

enum { DIFF_PAIR = 0, DIFF_HESSIAN = 1 };
enum {
  DIFF_CORRECT_NONE = 0,
  DIFF_CORRECT_TENSOR = 1,
  DIFF_CORRECT_WEIGHTS = 2,
  DIFF_CORRECT_POSITIVE = 3,
  DIFF_CORRECT_ENTROPIC = 4
};

/* The assembled operator: (L v)_i = sum_p a[p] (v[col[p]] - v[i]), p in [row[i], row[i+1]). */
typedef struct diff_matrix {
  csph_index n;
  const int64_t *row;     /* row offsets: the neighbour list's (owned by the kernel), or */
  const csph_index *col;  /* own_row / own_col; columns: local particle indices */
  double *a;              /* one weight per pair (1/s), owned here */
  double gersh;           /* max_i sum_j |a_ij| (1/s) */
  int64_t negative;       /* entries below zero (anti-diffusive pairs; allowed, counted) */
  csph_index corrected;   /* particles whose moments were corrected */
  csph_index constrained; /* correction weights: particles whose moments were imposed */
  int cg_iterations;      /* correction weights: conjugate-gradient iterations */
  double cg_residual;     /* and the final relative residual */
  csph_index positive;    /* correction positive: rows replaced by a positive stencil */
  csph_index infeasible;  /* and rows for which none exists (kept as they were) */
  csph_index boundary;    /* of the positive rows, those with the no-flux conditions */
  csph_index widened;     /* of the positive rows, those found beyond the support */
  int64_t *own_row;       /* row and col when this matrix owns them (widened rows, */
  csph_index *own_col;    /* diff_split_stiff); NULL when they are the neighbour list's */
} diff_matrix;

/* The body's surface as its geometry knows it, per particle: the distance (m) to the nearest
   surface point and the outward unit normal there. Borrowed from the registry. */
typedef struct diff_wall {
  const double *distance, *normal;
} diff_wall;

/* Assembles the operator from the neighbour list, the reference positions X and volumes V,
   the tensors D (6 per particle, m^2/s; the caller's, read during the call) and the scales
   s (NULL: all 1), with the moment correction `correct`; `wall` (NULL: unknown) places the
   positive corrections' no-flux conditions on the surface rather than at the particle.
   `arithmetic`: the scales' pair mean is arithmetic, not harmonic. `widen` (positive and
   entropic; 1: never): a row without a positive stencil among its neighbours looks for one
   among the particles up to widen times its support away (then m owns its structure).
   Returns CSPH_OK,
   CSPH_ERR_NOMEM, or CSPH_ERR_INPUT with *bad the first particle without neighbours. */
int diff_assemble(diff_matrix *m, int op, int correct, const csph_neighbours *nb, const double *X,
                  const double *V, const double *D, const double *scale, const diff_wall *wall,
                  int arithmetic, double widen, csph_index *bad);
/* The operator's graph, over the conducting particles (scale > 0; all without scales): its
   connected components through positive weights, and the weakest row's sum of positive
   weights relative to the mean row's (a particle that barely exchanges current). */
int diff_structure(const diff_matrix *m, const double *scale, csph_index *components,
                   double *weakest);
/* out_i = (L v)_i for all rows. */
void diff_apply(const diff_matrix *m, const double *v, double *out);
/* The stiff pairs of an operator, split off for an implicit-explicit step: the operator
   among the rows they touch, numbered 0 .. n-1 (rows[k] is row k's index in the whole), its
   columns in that numbering. */
typedef struct diff_stiff {
  diff_matrix m;    /* owns its structure; m.n = n */
  csph_index n;     /* the rows touched */
  csph_index *rows; /* n: their indices in the whole operator */
  int64_t pairs;    /* the pairs moved */
} diff_stiff;

/* Splits the stiff pairs off m: in each row whose sum_j |a_ij| exceeds row_limit, its largest
   positive weights, until the rest is below it (or no positive weight is left); then, so that
   the symmetric forms stay conservative, the reverse pair of each one taken. They move into *out
   and are zeroed in m, whose gersh becomes the explicit rest's. m + out is the operator unchanged.
   Free with diff_stiff_free. */
int diff_split_stiff(diff_matrix *m, double row_limit, diff_stiff *out);
void diff_stiff_free(diff_stiff *s);
/* Drops m's zero weights (a positive row's unused neighbours, the pairs diff_split_stiff
   moved), so that diff_apply reads only the weights that act: the same sums to the bit (a zero
   term adds nothing), m then owning its structure. Its pairs no longer line up with the
   neighbour list. Returns CSPH_OK or CSPH_ERR_NOMEM (m unchanged). */
int diff_compact(diff_matrix *m);
/* What diff_solve did. */
typedef struct diff_solve_report {
  int converged;   /* the tolerance was reached */
  int iterations;  /* BiCGSTAB iterations taken */
  int breakdown;   /* it stopped on a breakdown (after one restart) */
  double residual; /* the final |b - A u|_2 of its recurrence */
} diff_solve_report;

/* Solves A u = b, with (A u)_i = c0 u_i + c1 (L u)_i on the free rows and u_i on the rows
   where fixed[i] (fixed: NULL for none), by BiCGSTAB with a Jacobi preconditioner, from u as
   the first guess (a warm start). Stops when |b - A u|_2 <= atol + rtol |b|_2 (|b| = 1 when
   b = 0), after max_it iterations, or on a second breakdown (the first restarts it). Users:
   the Laplace frame (c0 = 0, c1 = 1, the boundary values on the fixed rows), the
   monodomain's implicit diffusion (c0 = 1, c1 = -dt). `work` holds 9 n doubles (the
   caller's). Returns rep->converged. */
int diff_solve(const diff_matrix *m, double c0, double c1, const unsigned char *fixed,
               const double *b, double *u, double atol, double rtol, int max_it, double *work,
               diff_solve_report *rep);
void diff_free(diff_matrix *m);

#endif
