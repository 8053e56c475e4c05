/* Deformation gradients, stresses and forces of the TL-SPH solver; see tlsph.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

double tl_load_factor(const tl_state *s, double t) {
  if (!(s->cfg.ramp > 0)) return 1;
  double f = t / s->cfg.ramp;
  return f < 0 ? 0 : f > 1 ? 1 : f;
}

int tl_constrain(tl_state *s, double t, double *x, double *v, double *a) {
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->constrain) CSPH_TRY(fn->constrain(s->bc[b].state, t, x, v, a));
  }
  return CSPH_OK;
}

/* F_i = [sum_j (x_j - x_i) (x) V_j gradW_ij] L_i^T, and J, e_fibre where asked for. */
static void deformation(tl_state *s, const double *x) {
  const csph_neighbours *nb = s->nb;
  const double *L = s->L, *vg = s->vg;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double G[9] = {0};
    const double *xi = x + 3 * i;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      const double *xj = x + 3 * nb->j[p], *g = vg + 3 * p;
      double d0 = xj[0] - xi[0], d1 = xj[1] - xi[1], d2 = xj[2] - xi[2];
      G[0] += d0 * g[0], G[1] += d0 * g[1], G[2] += d0 * g[2];
      G[3] += d1 * g[0], G[4] += d1 * g[1], G[5] += d1 * g[2];
      G[6] += d2 * g[0], G[7] += d2 * g[1], G[8] += d2 * g[2];
    }
    const double *Li = L + 9 * i;
    double *Fi = s->F + 9 * i;
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        Fi[3 * a + b] =
            G[3 * a] * Li[3 * b] + G[3 * a + 1] * Li[3 * b + 1] + G[3 * a + 2] * Li[3 * b + 2];
    if (s->J) s->J[i] = m3_det(Fi);
    if (s->efib && s->fibre) {
      const double *f = s->fibre + 3 * i;
      double Ff[3] = {Fi[0] * f[0] + Fi[1] * f[1] + Fi[2] * f[2],
                      Fi[3] * f[0] + Fi[4] * f[1] + Fi[5] * f[2],
                      Fi[6] * f[0] + Fi[7] * f[1] + Fi[8] * f[2]};
      s->efib[i] = 0.5 * (Ff[0] * Ff[0] + Ff[1] * Ff[1] + Ff[2] * Ff[2] - 1);
    }
  }
}

/* P_i from the law (in chunks, one call each), plus the active stress F (sigma f0 (x) f0);
   then A_i = P_i L_i. */
static int stresses(tl_state *s) {
  enum { CHUNK = 256 };
  csph_index n = s->n, bad = n;
  int rc = CSPH_OK;
#pragma omp parallel for schedule(static)
  for (csph_index c0 = 0; c0 < n; c0 += CHUNK) {
    size_t m = (size_t)(n - c0 < CHUNK ? n - c0 : CHUNK), where = 0;
    const double *frame = s->frame ? s->frame + 9 * (size_t)c0 : NULL;
    int r = s->law->stress(s->law_cfg, m, s->F + 9 * (size_t)c0, frame, s->P + 9 * (size_t)c0, NULL,
                           &where);
    if (r != CSPH_OK) {
#pragma omp critical
      {
        if (c0 + (csph_index)where < bad) bad = c0 + (csph_index)where;
        rc = r;
      }
    }
  }
  if (rc != CSPH_OK) {
    double J = bad < n ? m3_det(s->F + 9 * (size_t)bad) : NAN;
    return s->ctx->api->fail_at(s->ctx, rc, bad < n ? bad : -1,
                                "a smaller time step, a slower load ramp (ramp), more damping, "
                                "or a finer cloud",
                                "the particle inverted or collapsed: J = det F = %.4g", J);
  }
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < n; i++) {
    double *P = s->P + 9 * i;
    if (s->sigma1d && s->fibre) { /* P += F (sigma f (x) f) = sigma (F f) (x) f */
      const double *F = s->F + 9 * i, *f = s->fibre + 3 * i;
      double sg = s->sigma1d[i];
      for (int a = 0; a < 3; a++) {
        double Ff = F[3 * a] * f[0] + F[3 * a + 1] * f[1] + F[3 * a + 2] * f[2];
        for (int b = 0; b < 3; b++) P[3 * a + b] += sg * Ff * f[b];
      }
    }
    const double *Li = s->L + 9 * i;
    double *A = s->A + 9 * i;
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        A[3 * a + b] = P[3 * a] * Li[b] + P[3 * a + 1] * Li[3 + b] + P[3 * a + 2] * Li[6 + b];
  }
  return CSPH_OK;
}

int tl_accel(tl_state *s, double t, double *x, double *v, double *a) {
  const csph_neighbours *nb = s->nb;
  deformation(s, x);
  CSPH_TRY(stresses(s));
  const double *A = s->A, *vg = s->vg;
  const tl_cfg *c = &s->cfg;
  double factor = tl_load_factor(s, t);
  double body[3] = {c->body_force[0] * factor, c->body_force[1] * factor,
                    c->body_force[2] * factor};
  double cd = c->damping > 0 ? c->damping * sqrt(s->E0 / c->density) : 0; /* over h_i below */
  int viscous = c->av_alpha > 0 || c->av_beta > 0, hourglass = c->hourglass > 0;
  double scale2 = 0; /* the residual's scale: internal, body and pressure forces */
#pragma omp parallel for reduction(+ : scale2) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    /* sum_j (A_i + A_j) V_j gradW_ij = A_i sum_j V_j gradW_ij + sum_j A_j V_j gradW_ij */
    const double *Ai = A + 9 * i, *gs = s->vg_sum + 3 * i;
    double f[3];
    for (int r = 0; r < 3; r++)
      f[r] = Ai[3 * r] * gs[0] + Ai[3 * r + 1] * gs[1] + Ai[3 * r + 2] * gs[2];
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      const double *Aj = A + 9 * nb->j[p], *g = vg + 3 * p;
      f[0] += Aj[0] * g[0] + Aj[1] * g[1] + Aj[2] * g[2];
      f[1] += Aj[3] * g[0] + Aj[4] * g[1] + Aj[5] * g[2];
      f[2] += Aj[6] * g[0] + Aj[7] * g[1] + Aj[8] * g[2];
    }
    double Vi = s->V[i];
    for (int r = 0; r < 3; r++) f[r] *= Vi;
    const double *xi = x + 3 * i, *vi = v + 3 * i;
    double fv[3] = {0, 0, 0}; /* velocity-dependent: viscosity and damping */
    if (viscous) { /* Monaghan, between approaching pairs, along the current separation */
      for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
        csph_index j = nb->j[p];
        const double *xj = x + 3 * j, *vj = v + 3 * j;
        double dx[3] = {xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]};
        double vr = (vi[0] - vj[0]) * dx[0] + (vi[1] - vj[1]) * dx[1] + (vi[2] - vj[2]) * dx[2];
        if (vr >= 0) continue;
        double r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2], r = sqrt(r2);
        double hb = 0.5 * (nb->h[i] + nb->h[j]);
        double phi = hb * vr / (r2 + 0.01 * hb * hb);
        double Pi = (-c->av_alpha * s->c0 * phi + c->av_beta * phi * phi) / c->density;
        double k = -s->mass[i] * s->mass[j] * Pi * nb->dwdr[p] / r;
        for (int q = 0; q < 3; q++) fv[q] += k * dx[q];
      }
    }
    if (hourglass) { /* Ganzenmueller 2015: penalise the pair error of the linear field */
      const double *Fi = s->F + 9 * i, *Xi = s->X + 3 * i;
      for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
        csph_index j = nb->j[p];
        const double *Fj = s->F + 9 * j, *Xj = s->X + 3 * j, *xj = x + 3 * j;
        double X0[3] = {Xj[0] - Xi[0], Xj[1] - Xi[1], Xj[2] - Xi[2]};
        double dx[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]}, err[3];
        for (int q = 0; q < 3; q++)
          err[q] =
              0.5 * ((Fi[3 * q] + Fj[3 * q]) * X0[0] + (Fi[3 * q + 1] + Fj[3 * q + 1]) * X0[1] +
                     (Fi[3 * q + 2] + Fj[3 * q + 2]) * X0[2]) -
              dx[q];
        double r = sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]), r0 = nb->r[p];
        /* delta: the error along the pair, a length (Ganzenmueller's form; it gives N) */
        double delta = (err[0] * dx[0] + err[1] * dx[1] + err[2] * dx[2]) / r;
        double k = -c->hourglass * Vi * s->V[j] * nb->w[p] * s->E0 * delta / (r0 * r0 * r);
        for (int q = 0; q < 3; q++) f[q] += k * dx[q];
      }
    }
    double m = s->mass[i];
    double damp = cd > 0 ? cd / nb->h[i] : 0;
    for (int q = 0; q < 3; q++) {
      fv[q] -= m * damp * vi[q];
      a[3 * i + q] = f[q] + m * body[q] + fv[q];
      scale2 += f[q] * f[q] + m * body[q] * m * body[q];
    }
    if (s->a_dyn)
      for (int q = 0; q < 3; q++) s->a_dyn[3 * i + q] = fv[q];
  }
  /* Follower pressure (Nanson): f = -p J F^-T N A0 = -p cof(F) N A0. */
  double p = s->cavity_pressure ? *s->cavity_pressure : c->pressure * factor;
  if (p != 0) {
    for (csph_index k = 0; k < s->n_press; k++) {
      csph_index i = s->press_idx[k];
      double cof[9];
      m3_cof(s->F + 9 * i, cof);
      const double *N = s->press_N + 3 * k;
      for (int q = 0; q < 3; q++) {
        double fp = -p * s->press_A[k] *
                    (cof[3 * q] * N[0] + cof[3 * q + 1] * N[1] + cof[3 * q + 2] * N[2]);
        a[3 * i + q] += fp;
        scale2 += fp * fp;
      }
    }
  }
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->forces) CSPH_TRY(fn->forces(s->bc[b].state, t, x, v, a));
  }
  /* The static residual: the net force without its velocity-dependent part, under the
     same constraints (held components take the prescribed acceleration, 0 once loaded). */
  double *ar = s->a_dyn ? s->a_dyn : a;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++)
    for (int q = 0; q < 3; q++) {
      if (s->a_dyn) ar[3 * i + q] = (a[3 * i + q] - ar[3 * i + q]) / s->mass[i];
      a[3 * i + q] /= s->mass[i];
    }
  CSPH_TRY(tl_constrain(s, t, x, v, a));
  if (s->a_dyn) CSPH_TRY(tl_constrain(s, t, x, v, ar));
  double net2 = 0;
#pragma omp parallel for reduction(+ : net2) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double m = s->mass[i];
    for (int q = 0; q < 3; q++) net2 += m * ar[3 * i + q] * m * ar[3 * i + q];
  }
  s->res_net = sqrt(net2);
  s->res_scale = sqrt(scale2);
  return CSPH_OK;
}

double tl_stable_step(tl_state *s) {
  double worst = INFINITY;
  const tl_cfg *c = &s->cfg;
#pragma omp parallel for reduction(min : worst) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double kappa, mu;
    s->law->moduli(s->law_cfg, s->F + 9 * i, s->frame ? s->frame + 9 * i : NULL, &kappa, &mu);
    double sg = s->sigma1d ? fabs(s->sigma1d[i]) : 0; /* active stress stiffens the fibre */
    double cw = sqrt((kappa + 4 * (mu + sg) / 3) / c->density);
    double dt = s->spacing[i] / cw;
    if (dt < worst) worst = dt;
  }
  return c->cfl * worst;
}
