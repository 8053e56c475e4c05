/*
 * The quasi-static solve by a static solver (static_solver, a csph_static sub-plug-in):
 * each kernel step's static state by Newton's method, with the loads stepped from the
 * step's start to its end in increments that adapt to how hard each one was.
 *
 * The problem handed to the solver, with y the particles' positions (3 n unknowns):
 *   g(y) = -f(P(y)) + k_held (y - P(y)),
 * f the static net force (internal + external, v = 0, under the constraints: held components
 * get 0), P the boundary conditions' projection of y (tl_constrain), k_held a stiffness of
 * the tissue's own size for the held components. Its Jacobian's preconditioner is the
 * internal force's exact tangent where the constraints hold nothing: f_int = -B^T (V P(F)),
 * F = B x (tlsph.h), so that -df_int/dx = B^T diag(V_i dP/dF_i) B, with dP/dF of the law
 * (directional differences of its stress, particle by particle), the material scale and the
 * active stress, plus hourglass control's energy E^T diag(w) E (build_b), which gives B's
 * zero-energy modes a stiffness in the preconditioner only. The external loads' stiffness
 * (follower pressure, springs) and the scene's own hourglass control are left to the Krylov
 * iterations, which see the whole residual.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

/* The preconditioner's stabilisation weight: the pair error's stiffness in units of hourglass
   control's (Ganzenmueller 2015, xi = 1). */
#define STABILISATION 1.0

/* B's rows: F_i[a][b] = sum_j (x_j - x_i)_a (L_i vg_ij)_b, one row per (i, a, b), its
   columns the components a of i and its neighbours, in ascending order. E's rows: the error
   of the pair (i, j) against i's linear field, e_ij = u_j - u_i - (B u)_i (X_j - X_i), one
   row per (pair, component), with the weight STABILISATION E0 V_i V_j W_ij / r_ij^2: the
   energy of hourglass control, which is zero for any linear field and gives the zero-energy
   modes of B a stiffness of the tissue's size (in the preconditioner only). */
static int build_b(tl_state *s) {
  tl_newton *nw = &s->newton;
  const csph_neighbours *nb = s->nbr.nb;
  csph_index n = s->n;
  size_t m = 9 * (size_t)n;
  nw->row = malloc(sizeof *nw->row * (m + 1));
  if (nw->row == NULL) return CSPH_ERR_NOMEM;
  nw->row[0] = 0;
  for (csph_index i = 0; i < n; i++) {
    int64_t k = nb->offset[i + 1] - nb->offset[i] + 1;
    for (int q = 0; q < 9; q++) nw->row[9 * (size_t)i + q + 1] = nw->row[9 * (size_t)i + q] + k;
  }
  size_t nnz = (size_t)nw->row[m];
  nw->col = malloc(sizeof *nw->col * (nnz ? nnz : 1));
  nw->val = malloc(sizeof *nw->val * (nnz ? nnz : 1));
  if (nw->col == NULL || nw->val == NULL) return CSPH_ERR_NOMEM;
  /* E: 3 rows per pair, k entries each (k: the particle's neighbours and itself) */
  size_t m2 = 3 * (size_t)nb->pairs;
  nw->m2 = m2;
  nw->row2 = malloc(sizeof *nw->row2 * (m2 + 1));
  nw->w2 = malloc(sizeof *nw->w2 * (m2 ? m2 : 1));
  if (nw->row2 == NULL || nw->w2 == NULL) return CSPH_ERR_NOMEM;
  nw->row2[0] = 0;
  for (csph_index i = 0; i < n; i++) {
    int64_t k = nb->offset[i + 1] - nb->offset[i] + 1;
    for (int64_t r = 3 * nb->offset[i]; r < 3 * nb->offset[i + 1]; r++)
      nw->row2[r + 1] = nw->row2[r] + k;
  }
  size_t nnz2 = (size_t)nw->row2[m2];
  nw->col2 = malloc(sizeof *nw->col2 * (nnz2 ? nnz2 : 1));
  nw->val2 = malloc(sizeof *nw->val2 * (nnz2 ? nnz2 : 1));
  if (nw->col2 == NULL || nw->val2 == NULL) return CSPH_ERR_NOMEM;
  int rc = CSPH_OK;
#pragma omp parallel
  {
    size_t cap = 0;
    csph_index *order = NULL;
    double *coef = NULL;
#pragma omp for schedule(dynamic, 64)
    for (csph_index i = 0; i < n; i++) {
      int64_t p0 = nb->offset[i], k = nb->offset[i + 1] - p0 + 1;
      if ((size_t)k > cap) {
        free(order);
        free(coef);
        cap = (size_t)k * 2;
        order = malloc(sizeof *order * cap);
        coef = malloc(sizeof *coef * 3 * cap);
        if (order == NULL || coef == NULL) {
#pragma omp critical
          rc = CSPH_ERR_NOMEM;
          cap = 0;
          continue;
        }
      }
      const double *L = s->nbr.L + 9 * i;
      /* (column particle, L_i vg) pairs, self first, then sorted by particle */
      order[0] = i;
      csph_m3_apply(L, s->nbr.vg_sum + 3 * i, coef);
      for (int q = 0; q < 3; q++) coef[q] = -coef[q];
      for (int64_t p = 0; p + 1 < k; p++) {
        order[p + 1] = nb->j[p0 + p];
        csph_m3_apply(L, s->nbr.vg + 3 * (p0 + p), coef + 3 * (p + 1));
      }
      for (int64_t a = 1; a < k; a++) { /* insertion sort: lists are short */
        csph_index oj = order[a];
        double c3[3] = {coef[3 * a], coef[3 * a + 1], coef[3 * a + 2]};
        int64_t b = a - 1;
        while (b >= 0 && order[b] > oj) {
          order[b + 1] = order[b];
          memcpy(coef + 3 * (b + 1), coef + 3 * b, sizeof c3);
          b--;
        }
        order[b + 1] = oj;
        memcpy(coef + 3 * (b + 1), c3, sizeof c3);
      }
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
          int64_t r0 = nw->row[9 * (size_t)i + 3 * a + b];
          for (int64_t q = 0; q < k; q++) {
            nw->col[r0 + q] = 3 * (int64_t)order[q] + a;
            nw->val[r0 + q] = coef[3 * q + b];
          }
        }
      /* E's rows of the pairs (i, j): -c_il . (X_j - X_i), +1 at j, -1 at i */
      const double *Xi = s->fd.X + 3 * i;
      for (int64_t p = p0; p < nb->offset[i + 1]; p++) {
        csph_index j = nb->j[p];
        const double *Xj = s->fd.X + 3 * j;
        double dX[3] = {Xj[0] - Xi[0], Xj[1] - Xi[1], Xj[2] - Xi[2]}, r0 = nb->r[p];
        double Wp = nb->w ? nb->w[p] : 1 / (r0 * r0 * r0); /* a kernel without W: its scale */
        double w = STABILISATION * s->st.E0 * s->fd.V[i] * s->fd.V[j] * Wp / (r0 * r0);
        for (int a = 0; a < 3; a++) {
          int64_t r = 3 * p + a, e0 = nw->row2[r];
          nw->w2[r] = w;
          for (int64_t q = 0; q < k; q++) {
            nw->col2[e0 + q] = 3 * (int64_t)order[q] + a;
            nw->val2[e0 + q] = -csph_v3_dot(coef + 3 * q, dX) + (order[q] == j) - (order[q] == i);
          }
        }
      }
    }
    free(order);
    free(coef);
  }
  return rc;
}

int tl_newton_open(tl_state *s) {
  tl_newton *nw = &s->newton;
  if (s->cfg.integrator != TL_QUASI_STATIC)
    return s->ctx->api->error(s->ctx, CSPH_ERR_INPUT,
                              "static_solver is for integrator quasi_static; this scene's "
                              "integrator steps in time (remove static_solver)");
  csph_sub_view v;
  CSPH_TRY(s->ctx->api->sub_open(s->ctx, s->cfg.static_solver, CSPH_STATIC_IFACE,
                                 CSPH_STATIC_IFACE_VERSION, &v));
  nw->fn = v.iface;
  nw->solver = v.state;
  return CSPH_OK;
}

int tl_newton_setup(tl_state *s) {
  tl_newton *nw = &s->newton;
  size_t n3 = 3 * (size_t)s->n;
  nw->C = malloc(sizeof *nw->C * 81 * (size_t)(s->n ? s->n : 1));
  nw->d = calloc(n3 ? n3 : 1, sizeof *nw->d);
  nw->fixed = calloc(n3 ? n3 : 1, 1);
  nw->y = malloc(sizeof *nw->y * (n3 ? n3 : 1));
  nw->g = malloc(sizeof *nw->g * (n3 ? n3 : 1));
  nw->x_base = malloc(sizeof *nw->x_base * (n3 ? n3 : 1));
  if (!nw->C || !nw->d || !nw->fixed || !nw->y || !nw->g || !nw->x_base) return CSPH_ERR_NOMEM;
  CSPH_TRY(build_b(s));
  /* the held components' stiffness: a particle's own, E h */
  nw->k_held = s->st.E0 * s->nbr.spacing_min;
  nw->dtheta = 1;
  return CSPH_OK;
}

void tl_newton_free(tl_newton *nw) {
  void *arrays[] = {nw->row, nw->col, nw->val,   nw->row2, nw->col2, nw->val2,  nw->w2,
                    nw->C,   nw->d,   nw->fixed, nw->y,    nw->g,    nw->x_base};
  for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++) free(arrays[k]);
}

/* The state x = P(y) (v = 0) the solver's iterate y stands for. */
static int take(tl_state *s, const double *y) {
  memcpy(s->fd.x, y, sizeof *y * 3 * (size_t)s->n);
  return tl_constrain(s, s->newton.t, s->newton.dt, s->fd.x, s->fd.v, NULL);
}

/* g(y) at the solve's time: see the top. A particle that inverts is outside the domain. */
static int residual(void *user, const double *y, double *g, double *measure) {
  tl_state *s = user;
  tl_newton *nw = &s->newton;
  double *x = s->fd.x, *v = s->fd.v;
  CSPH_TRY(take(s, y));
  s->quiet = 1; /* an inverted trial state is the solver's to shorten, not an error */
  int rc = tl_accel(s, nw->t, nw->dt, x, v, s->w.a);
  s->quiet = 0;
  if (rc != CSPH_OK) return rc;
  const double *a = s->w.f_dyn ? s->w.f_dyn : s->w.a; /* the static part, per unit mass */
  double k = nw->k_held;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double m = s->w.mass[i];
    for (int q = 0; q < 3; q++) {
      size_t c = 3 * (size_t)i + q;
      g[c] = -m * a[c] + k * (y[c] - x[c]);
    }
  }
  *measure = tl_residual(s);
  return CSPH_OK;
}

/* V_i dP/dF at F_i (81 per particle, row (a, b), column (c, d)), by forward differences of
   the law's stress, plus the material scale and the active stress sigma (F f) (x) f. */
static int tangent(tl_state *s) {
  enum { CHUNK = 64 };
  const tl_fields *fd = &s->fd;
  csph_index n = s->n;
  int rc = CSPH_OK;
  const double *sig_prev = s->continued < 1 ? s->acc.sig_prev : NULL;
#pragma omp parallel for schedule(static)
  for (csph_index c0 = 0; c0 < n; c0 += CHUNK) {
    size_t m = (size_t)(n - c0 < CHUNK ? n - c0 : CHUNK), where;
    double F[9 * CHUNK], P0[9 * CHUNK], P1[9 * CHUNK];
    const double *frame = s->w.frame ? s->w.frame + 9 * (size_t)c0 : NULL;
    const double *Fc = fd->F + 9 * (size_t)c0;
    int r = s->law->stress(s->law_cfg, m, Fc, frame, P0, NULL, &where);
    for (int q = 0; q < 9 && r == CSPH_OK; q++) {
      memcpy(F, Fc, sizeof(double) * 9 * m);
      double h[CHUNK];
      for (size_t k = 0; k < m; k++) {
        h[k] = 1e-7 * fmax(1, fabs(F[9 * k + q]));
        F[9 * k + q] += h[k];
      }
      r = s->law->stress(s->law_cfg, m, F, frame, P1, NULL, &where);
      for (size_t k = 0; k < m && r == CSPH_OK; k++) {
        double *C = s->newton.C + 81 * ((size_t)c0 + k);
        for (int ab = 0; ab < 9; ab++) C[9 * ab + q] = (P1[9 * k + ab] - P0[9 * k + ab]) / h[k];
      }
    }
    if (r != CSPH_OK) {
#pragma omp critical
      rc = r;
      continue;
    }
    for (size_t k = 0; k < m; k++) {
      csph_index i = c0 + (csph_index)k;
      double *C = s->newton.C + 81 * (size_t)i;
      double w = fd->V[i] * (fd->scale ? fd->scale[i] : 1);
      for (int e = 0; e < 81; e++) C[e] *= w;
      if (fd->sigma1d) { /* d/dF_cd [sigma F_ae f_e f_b] = sigma delta_ac f_d f_b */
        const double *f = fd->fibre + 3 * (size_t)i;
        double sg = fd->sigma1d[i];
        if (sig_prev) sg = sig_prev[i] + s->continued * (sg - sig_prev[i]);
        sg *= fd->V[i];
        for (int a = 0; a < 3; a++)
          for (int b = 0; b < 3; b++)
            for (int d = 0; d < 3; d++) C[9 * (3 * a + b) + 3 * a + d] += sg * f[d] * f[b];
      }
    }
  }
  if (rc != CSPH_OK)
    return s->ctx->api->error(s->ctx, rc, "the law's stress failed in its tangent (J <= 0)");
  return CSPH_OK;
}

static int hessian(void *user, const double *y, csph_static_hessian *h) {
  tl_state *s = user;
  tl_newton *nw = &s->newton;
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->fd.x, *v = s->fd.v;
  CSPH_TRY(take(s, y));
  tl_deformation(s, x, v);
  CSPH_TRY(tangent(s));
  /* the held components: those the constraints zero in a field of ones */
  double *probe = s->w.a;
  for (size_t c = 0; c < n3; c++) probe[c] = 1;
  CSPH_TRY(tl_constrain(s, nw->t, nw->dt, x, v, probe));
  for (size_t c = 0; c < n3; c++) {
    nw->fixed[c] = probe[c] != 1;
    nw->d[c] = nw->fixed[c] ? nw->k_held : 0;
  }
  *h = (csph_static_hessian){.m = 9 * (size_t)s->n,
                             .cb = 9,
                             .row = nw->row,
                             .col = nw->col,
                             .val = nw->val,
                             .C = nw->C,
                             .m2 = nw->m2,
                             .row2 = nw->row2,
                             .col2 = nw->col2,
                             .val2 = nw->val2,
                             .w = nw->w2,
                             .d = nw->d,
                             .fixed = nw->fixed,
                             .coords = x};
  return CSPH_OK;
}

/* "1.2e-02 -> 3.1e-05 -> ..." of the last solve's measures, into buf. */
static void history_text(const csph_static_report *rep, char *buf, size_t size) {
  size_t used = 0;
  buf[0] = 0;
  int n = rep->n_history, first = n > 8 ? n - 8 : 0;
  if (first > 0) used += (size_t)snprintf(buf, size, "... -> ");
  for (int k = first; k < n && used < size; k++)
    used +=
        (size_t)snprintf(buf + used, size - used, k + 1 < n ? "%.3g -> " : "%.3g", rep->history[k]);
}

int tl_newton_solve(tl_state *s, double t, double dt) {
  tl_newton *nw = &s->newton;
  size_t n3 = 3 * (size_t)s->n;
  csph_static_problem prob = {
      .n = n3, .user = s, .residual = residual, .hessian = hessian, .tolerance = s->cfg.tolerance};
  memset(s->fd.v, 0, sizeof *s->fd.v * n3);
  memcpy(nw->x_base, s->fd.x, sizeof *nw->x_base * n3);
  nw->dt = dt;
  double theta = 0, dth = fmin(1, nw->dtheta);
  int64_t its = 0;
  while (theta < 1) {
    double th1 = 1 - (theta + dth) < 1e-9 ? 1 : theta + dth;
    nw->t = t + th1 * dt;
    s->continued = th1; /* the active stress moves with the loads (tl_relax) */
    memcpy(nw->y, nw->x_base, sizeof *nw->y * n3);
    csph_static_report rep;
    CSPH_TRY(nw->fn->solve(s->ctx, nw->solver, &prob, nw->y, &rep));
    nw->solves++;
    nw->iterations += rep.iterations;
    nw->linear += rep.linear_iterations;
    nw->residuals += rep.residuals;
    its += rep.iterations;
    if (rep.converged) {
      memcpy(nw->x_base, nw->y, sizeof *nw->y * n3);
      theta = th1;
      nw->increments++;
      if (rep.iterations <= 5) dth = fmin(1, 2 * dth); /* an easy increment: a longer one */
      continue;
    }
    nw->cuts++;
    if (dth / 4 < s->cfg.min_increment) {
      char hist[200];
      history_text(&rep, hist, sizeof hist);
      memcpy(s->fd.x, nw->x_base, sizeof *nw->x_base * n3); /* the last converged state */
      return s->ctx->api->error(
          s->ctx, CSPH_ERR_NUMERIC,
          "the Newton solve at t = %.6g s did not converge: %s, with the load increment cut to "
          "%.3g of the step (min_increment %.3g) at %.3g of the way; its residual went %s "
          "(tolerance %.3g). Hint: the load may be beyond what the tissue bears; a smaller "
          "time.dt, a longer ramp, or static_solver's preconditioner cholesky",
          t + dt * th1, rep.reason, dth, s->cfg.min_increment, theta, hist, s->cfg.tolerance);
    }
    dth /= 4;
  }
  nw->dtheta = dth;
  s->continued = 1;
  if (its > s->st.iterations_max) s->st.iterations_max = its;
  /* the converged state, evaluated once more: F, the powers and the residual are its own */
  double m;
  nw->t = t + dt;
  if (residual(s, nw->x_base, nw->g, &m) != CSPH_OK)
    return s->ctx->api->error(s->ctx, CSPH_ERR_INTERNAL, "the converged state left the domain");
  s->st.residual = m;
  memset(s->fd.v, 0, sizeof *s->fd.v * n3);
  s->st.ke_prev = 0;
  return CSPH_OK;
}

int tl_newton_metrics(tl_state *s) {
  const csph_api *api = s->ctx->api;
  const tl_newton *nw = &s->newton;
  CSPH_TRY(api->metric(s->ctx, "newton.iterations", (double)nw->iterations));
  CSPH_TRY(api->metric(s->ctx, "newton.linear_iterations", (double)nw->linear));
  CSPH_TRY(api->metric(s->ctx, "newton.residuals", (double)nw->residuals));
  CSPH_TRY(api->metric(s->ctx, "newton.increments", (double)nw->increments));
  CSPH_TRY(api->metric(s->ctx, "newton.cuts", (double)nw->cuts));
  return CSPH_OK;
}
