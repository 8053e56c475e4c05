/*
 * SPH services of the kernel, all in the reference configuration (Total Lagrangian):
 * neighbour lists (cell list, CSR), corrected kernel gradients, Shepard volumes and
 * surface normals/areas by the indicator-gradient method. See MODEL.md section 1.
 */
#ifndef CSK_SPH_H
#define CSK_SPH_H

#include "base/base.h"

typedef struct csk_nbr {
  csph_neighbours pub; /* the read-only view handed to plug-ins */
  const csph_kernel_fn *kfn;
  double fixed_support; /* the request this list answers */
  int target;
  const void *kernel_key;
  int64_t *offset;
  csph_index *j;
  double *r, *w, *dwdr, *d2wdr2, *grad_w, *h, *support, *w_self;
  csph_corrected corr;
  double *L, *g, *cond;
  int corrected_ready;
  csph_index n_uncorrected; /* particles left with L = I by the fallback */
  size_t bytes;
  struct csk_nbr *next;
} csk_nbr;

/* Builds the neighbour lists of the first n particles of X (3n). Either fixed_support > 0
   (one support radius), or target > 0 (per-particle support enclosing about `target`
   neighbours; a pair interacts when r < (R_i + R_j)/2, which keeps lists symmetric). */
int csk_nbr_build(const double *X, csph_index n, const csph_kernel_fn *k, const char *kname,
                  double fixed_support, int target, const csph_gid *gid, csk_nbr **out, csk_err *e);
void csk_nbr_free(csk_nbr *nb);

/* Corrected gradients. A particle whose K_i has fewer than min_count neighbours, a
   non-positive determinant or a condition number above max_cond is ill-conditioned:
   with fallback == 0 the call fails and names such particles; otherwise they keep the
   plain kernel gradient (L_i = I) and are counted in n_uncorrected. */
int csk_nbr_correct(csk_nbr *nb, const double *X, const double *V, const csph_gid *gid,
                    int min_count, double max_cond, int fallback, csk_err *e);

/* Shepard volumes V_i = 1 / (W(0, h_i) + sum_j W_ij). */
int csk_sph_shepard(const csk_nbr *nb, double *V, csk_err *e);

/* Normals and areas of the particle set `idx` (ns sorted indices): normals by the SPH
   indicator-gradient method, n_i = grad c_i / |grad c_i| for c the indicator of the set;
   areas as each member's Voronoi cell in its tangent plane among the set's neighbouring
   members, clipped to their convex hull, so that the cells tile the surface. */
int csk_sph_surface(const csk_nbr *nb, const double *X, const double *V, csph_index n_total,
                    const csph_index *idx, csph_index ns, double *normal, double *area, csk_err *e);

/* 3x3 helpers (row-major). */
double csk_mat3_det(const double a[9]);
/* Inverse by adjugate; returns the determinant (the inverse is unset if it is 0). */
double csk_mat3_inv(const double a[9], double inv[9]);
double csk_mat3_norm1(const double a[9]);

#endif
