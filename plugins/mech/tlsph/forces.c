/*
 * Deformation gradients, stresses and the force terms of the TL-SPH solver; see tlsph.h.
 *
 * A stage's forces go into three buckets: internal (stress, hourglass control), velocity-
 * dependent (artificial viscosity, damping) and external (follower pressure, body force,
 * boundary conditions, cavities). Each term is a short function over the particles; the
 * ones a scene uses are picked once (tl_terms_setup), so no loop branches on them. The
 * buckets give the static residual (internal + external, under the constraints) and the
 * powers of the energy balance.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

double tl_load_factor(const tl_state *s, double t) {
  if (!(s->cfg.ramp > 0)) return 1;
  double f = t / s->cfg.ramp;
  return f < 0 ? 0 : f > 1 ? 1 : f;
}

csph_mech_stage tl_stage(const tl_state *s, double t, double dt, const double *x, const double *v,
                         int with_F) {
  csph_mech_stage st = {.mech = s->name,
                        .t = t,
                        .dt = dt,
                        .n = s->n,
                        .X = s->fd.X,
                        .x = x,
                        .v = v,
                        .F = with_F ? s->fd.F : NULL,
                        .quasi_static = s->cfg.integrator == TL_QUASI_STATIC,
                        .Fdot = with_F && s->want_rate ? s->w.Fdot : NULL};
  return st;
}

int tl_constrain(tl_state *s, double t, double dt, double *x, double *v, double *a) {
  csph_mech_stage st = tl_stage(s, t, dt, x, v, 0);
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->constrain) CSPH_TRY(fn->constrain(s->bc[b].ctx, s->bc[b].state, &st, x, v, a));
  }
  return CSPH_OK;
}

/* The pair loops below use two-wide vectors: each lane does the scalar loop's operations in
   its order (no reassociation), so that the results are bitwise those of the scalar loops
   compiled alike, with half the arithmetic instructions. */
typedef double tl_pair2 __attribute__((vector_size(16)));

/* G = sum_j (u_j - u_i) (x) V_j gradW_ij over the pairs of i, as (G0 G1) (G3 G4) (G6 G7) by
   rows, (G2 G5) by the third column, and G8. */
static inline void pair_gradient(const csph_neighbours *nb, const double *vg, const double *u,
                                 csph_index i, double G[9]) {
  const double *ui = u + 3 * i;
  const tl_pair2 ui01 = {ui[0], ui[1]};
  const double ui2 = ui[2];
  tl_pair2 r0 = {0, 0}, r1 = r0, r2 = r0, c2 = r0;
  double g8 = 0;
  for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
    const double *uj = u + 3 * nb->j[p], *g = vg + 3 * p;
    const tl_pair2 d01 = (tl_pair2){uj[0], uj[1]} - ui01, g01 = {g[0], g[1]};
    const double d2 = uj[2] - ui2, g2 = g[2];
    r0 += (tl_pair2){d01[0], d01[0]} * g01;
    r1 += (tl_pair2){d01[1], d01[1]} * g01;
    r2 += (tl_pair2){d2, d2} * g01;
    c2 += d01 * (tl_pair2){g2, g2};
    g8 += d2 * g2;
  }
  G[0] = r0[0], G[1] = r0[1], G[2] = c2[0];
  G[3] = r1[0], G[4] = r1[1], G[5] = c2[1];
  G[6] = r2[0], G[7] = r2[1], G[8] = g8;
}

/* F and dF/dt in one pass: each accumulator holds the same component of both sums, (x, v),
   so that 18 sums fit in 9 two-wide registers. */
static void deformation_and_rate(tl_state *s, const double *x, const double *v) {
  const csph_neighbours *nb = s->nbr.nb;
  const double *L = s->nbr.L, *vg = s->nbr.vg;
  double *Fdot = s->w.Fdot;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *xi = x + 3 * i, *vi = v + 3 * i;
    const tl_pair2 b0 = {xi[0], vi[0]}, b1 = {xi[1], vi[1]}, b2 = {xi[2], vi[2]};
    tl_pair2 a0 = {0, 0}, a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0, a8 = a0;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      const double *xj = x + 3 * nb->j[p], *vj = v + 3 * nb->j[p], *g = vg + 3 * p;
      const tl_pair2 d0 = (tl_pair2){xj[0], vj[0]} - b0, d1 = (tl_pair2){xj[1], vj[1]} - b1,
                     d2 = (tl_pair2){xj[2], vj[2]} - b2;
      const tl_pair2 g0 = {g[0], g[0]}, g1 = {g[1], g[1]}, g2 = {g[2], g[2]};
      a0 += d0 * g0, a1 += d0 * g1, a2 += d0 * g2;
      a3 += d1 * g0, a4 += d1 * g1, a5 += d1 * g2;
      a6 += d2 * g0, a7 += d2 * g1, a8 += d2 * g2;
    }
    const double G[9] = {a0[0], a1[0], a2[0], a3[0], a4[0], a5[0], a6[0], a7[0], a8[0]};
    const double H[9] = {a0[1], a1[1], a2[1], a3[1], a4[1], a5[1], a6[1], a7[1], a8[1]};
    const double *Li = L + 9 * i;
    csph_m3_mult(G, Li, s->fd.F + 9 * i);
    csph_m3_mult(H, Li, Fdot + 9 * i);
  }
}

/* F, and dF/dt from v the same way where the run needs it. */
void tl_deformation(tl_state *s, const double *x, const double *v) {
  if (s->want_rate)
    deformation_and_rate(s, x, v);
  else /* F_i = [sum_j (x_j - x_i) (x) V_j gradW_ij] L_i^T: the rate's sum of x */
    tl_rate(s, x, NULL, s->n, s->fd.F);
}

void tl_rate(const tl_state *s, const double *u, const csph_index *subset, csph_index m,
             double *out) {
  const csph_neighbours *nb = s->nbr.nb;
  const double *vg = s->nbr.vg, *L = s->nbr.L;
#pragma omp parallel for schedule(static)
  for (csph_index k = 0; k < m; k++) {
    csph_index i = subset ? subset[k] : k;
    double H[9];
    pair_gradient(nb, vg, u, i, H);
    csph_m3_mult(H, L + 9 * i, out + 9 * i);
  }
}

/* ---- internal forces ------------------------------------------------------------------ */

void tl_fibre_strain(tl_state *s) {
  const double *Fdot = s->want_rate ? s->w.Fdot : NULL;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *f = s->fd.fibre + 3 * i;
    double Ff[3], Fdf[3];
    csph_m3_apply(s->fd.F + 9 * i, f, Ff);
    s->w.e1d[i] = 0.5 * (csph_v3_dot(Ff, Ff) - 1);
    if (Fdot) {
      csph_m3_apply(Fdot + 9 * i, f, Fdf);
      s->w.e1d_rate[i] = csph_v3_dot(Ff, Fdf);
    }
  }
}

int tl_active_stress(tl_state *s, double t) {
  const csph_instance_view *a = &s->fd.active;
  const csph_active_fn *fn = s->act.fn;
  tl_work *w = &s->w;
  tl_fibre_strain(s);
  if (s->act.implicit) /* the step's own tangent as dsig: no relaxation limit on the step */
    return fn->implicit(a->ctx, a->state, t, s->n, w->e1d, w->e1d_rate, w->sig, w->dsig);
  return fn->rates(a->ctx, a->state, t, s->n, w->e1d, w->e1d_rate, s->act.y, w->sig, s->act.dy,
                   w->dsig, &s->act.rate_max);
}

/* P_i from the law (in chunks, one call each) times the material scale, plus the tissue
   viscosity F (eta dE/dt) and the active stress F (sigma f0 (x) f0); then A_i = P_i L_i.
   The viscous and active powers are -sum V S : dE/dt of their stresses. A sarcomere
   (csph_active) gives sigma_1D for the stage's own fibre strain and state. */
static int stresses(tl_state *s, const csph_mech_stage *st, tl_power *pw) {
  enum { CHUNK = 256 };
  csph_index n = s->n, bad = n;
  int rc = CSPH_OK;
  const tl_fields *fd = &s->fd;
#pragma omp parallel for schedule(static)
  for (csph_index c0 = 0; c0 < n; c0 += CHUNK) {
    size_t m = (size_t)(n - c0 < CHUNK ? n - c0 : CHUNK), where = 0;
    const double *frame = s->w.frame ? s->w.frame + 9 * (size_t)c0 : NULL;
    int r = s->law->stress(s->law_cfg, m, fd->F + 9 * (size_t)c0, frame, s->w.P + 9 * (size_t)c0,
                           NULL, &where);
    if (r != CSPH_OK) {
#pragma omp critical
      {
        if (c0 + (csph_index)where < bad) bad = c0 + (csph_index)where;
        rc = r;
      }
    }
  }
  if (rc != CSPH_OK && s->quiet) return rc;
  if (rc != CSPH_OK) {
    double J = bad < n ? csph_m3_det(fd->F + 9 * (size_t)bad) : NAN;
    return s->ctx->api->fail_at(s->ctx, rc, bad < n ? bad : -1,
                                "a smaller time step, a slower load ramp (ramp), more damping, "
                                "or a finer cloud",
                                "the particle inverted or collapsed: J = det F = %.4g", J);
  }
  double eta = s->visc.on ? 0 : s->cfg.eta, p_visc = 0, p_act = 0, lambda = s->continued;
  const double *sig_prev = lambda < 1 ? s->acc.sig_prev : NULL;
  const double *sigma = fd->sigma1d;
  if (s->act.fn) {
    CSPH_TRY(tl_active_stress(s, st->t));
    sigma = s->w.sig;
    sig_prev = NULL;
  }
  const double *Fdot = s->want_rate ? s->w.Fdot : NULL;
#pragma omp parallel for reduction(+ : p_visc, p_act) schedule(static)
  for (csph_index i = 0; i < n; i++) {
    double *P = s->w.P + 9 * i;
    const double *F = fd->F + 9 * i;
    if (fd->scale)
      for (int k = 0; k < 9; k++) P[k] *= fd->scale[i];
    double Ed[9] = {0}; /* dE/dt = sym(F^T dF/dt) */
    if (Fdot) {
      double T[9];
      csph_m3_tmul(F, Fdot + 9 * i, T);
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) Ed[3 * a + b] = 0.5 * (T[3 * a + b] + T[3 * b + a]);
    }
    if (eta > 0) { /* P += F (eta dE/dt) */
      double Pv[9];
      csph_m3_mul(F, Ed, Pv);
      double ee = 0;
      for (int k = 0; k < 9; k++) {
        P[k] += eta * Pv[k];
        ee += Ed[k] * Ed[k];
      }
      p_visc += s->fd.V[i] * eta * ee;
    }
    if (sigma) { /* P += F (sigma f (x) f) = sigma (F f) (x) f */
      const double *f = fd->fibre + 3 * i;
      double sg = sigma[i], Ff[3];
      if (sig_prev) sg = sig_prev[i] + lambda * (sg - sig_prev[i]); /* the continuation */
      csph_m3_apply(F, f, Ff);
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) P[3 * a + b] += sg * Ff[a] * f[b];
      if (Fdot) p_act -= s->fd.V[i] * sg * csph_m3_quad(Ed, f, f);
    }
    csph_m3_mul(P, s->nbr.L + 9 * i, s->w.A + 9 * i);
  }
  pw->dissipated += p_visc;
  pw->active += p_act;
  return CSPH_OK;
}

void tl_divergence(const tl_state *s, const double *A, double *f) {
  const csph_neighbours *nb = s->nbr.nb;
  const double *vg = s->nbr.vg;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *Ai = A + 9 * i, *gs = s->nbr.vg_sum + 3 * i;
    double fi[3];
    csph_m3_apply(Ai, gs, fi);
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      const double *Aj = A + 9 * nb->j[p], *g = vg + 3 * p;
      fi[0] += Aj[0] * g[0] + Aj[1] * g[1] + Aj[2] * g[2];
      fi[1] += Aj[3] * g[0] + Aj[4] * g[1] + Aj[5] * g[2];
      fi[2] += Aj[6] * g[0] + Aj[7] * g[1] + Aj[8] * g[2];
    }
    double Vi = s->fd.V[i];
    for (int q = 0; q < 3; q++) f[3 * i + q] += Vi * fi[q];
  }
}

static int term_stress(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  CSPH_TRY(stresses(s, st, pw));
  tl_divergence(s, s->w.A, f_int);
  return CSPH_OK;
}

/* Ganzenmueller 2015: penalise the pair error of the linear field. Its work counts as
   dissipated (it acts on the zero-energy modes only). */
static int term_hourglass(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  const csph_neighbours *nb = s->nbr.nb;
  const double *x = st->x, *v = st->v, *F = s->fd.F, *X = s->fd.X, *V = s->fd.V;
  double xi_hg = s->cfg.hourglass, E0 = s->st.E0, power = 0;
#pragma omp parallel for reduction(+ : power) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *Fi = F + 9 * i, *Xi = X + 3 * i, *xi = x + 3 * i;
    double f[3] = {0, 0, 0};
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      const double *Fj = F + 9 * j, *Xj = X + 3 * j, *xj = x + 3 * j;
      double X0[3] = {Xj[0] - Xi[0], Xj[1] - Xi[1], Xj[2] - Xi[2]};
      double dx[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]}, err[3];
      for (int q = 0; q < 3; q++)
        err[q] = 0.5 * ((Fi[3 * q] + Fj[3 * q]) * X0[0] + (Fi[3 * q + 1] + Fj[3 * q + 1]) * X0[1] +
                        (Fi[3 * q + 2] + Fj[3 * q + 2]) * X0[2]) -
                 dx[q];
      double r = csph_v3_norm(dx), r0 = nb->r[p];
      /* delta: the error along the pair, a length (Ganzenmueller's form; it gives N) */
      double delta = csph_v3_dot(err, dx) / r;
      double k = -xi_hg * V[i] * V[j] * nb->w[p] * E0 * delta / (r0 * r0 * r);
      for (int q = 0; q < 3; q++) f[q] += k * dx[q];
    }
    for (int q = 0; q < 3; q++) f_int[3 * i + q] += f[q];
    power += csph_v3_dot(f, v + 3 * i);
  }
  pw->dissipated -= power;
  return CSPH_OK;
}

/* Monaghan, between approaching pairs, along the current separation:
   f_i = -sum_j m_i m_j Pi_ij dW/dr (x_i - x_j) / r with Pi = (-alpha c0 phi + beta phi^2) / rho
   and phi = h vr / (r^2 + 0.01 h^2). One division a pair: t = 1 / (r (r^2 + 0.01 h^2)) gives
   both phi = h vr r t and 1 / r = (r^2 + 0.01 h^2) t; m_i / rho is taken out of the sum.
   A row's pairs go in blocks: the approaching ones are gathered without a branch, their
   coefficients computed by a loop the compiler vectorises (the square root and the division
   dominate), then summed in the pairs' order. */
static int term_viscosity(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  (void)f_int;
  (void)pw;
  enum { BLOCK = 64 };
  const csph_neighbours *nb = s->nbr.nb;
  const double *x = st->x, *v = st->v, *mass = s->w.mass, *h = nb->h;
  const double alpha_c0 = s->cfg.av_alpha * s->st.c0, beta = s->cfg.av_beta;
  const double rho = s->cfg.density;
  double *fd = s->w.f_dyn;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *xi = x + 3 * i, *vi = v + 3 * i;
    double f0 = 0, f1 = 0, f2 = 0;
    for (int64_t p0 = nb->offset[i]; p0 < nb->offset[i + 1]; p0 += BLOCK) {
      int64_t p1 = p0 + BLOCK < nb->offset[i + 1] ? p0 + BLOCK : nb->offset[i + 1];
      double d0[BLOCK], d1[BLOCK], d2[BLOCK], vr[BLOCK], hb[BLOCK], mj[BLOCK], dw[BLOCK], k[BLOCK];
      int m = 0;
      for (int64_t p = p0; p < p1; p++) {
        csph_index j = nb->j[p];
        const double *xj = x + 3 * j, *vj = v + 3 * j;
        double e0 = xi[0] - xj[0], e1 = xi[1] - xj[1], e2 = xi[2] - xj[2];
        double approach = (vi[0] - vj[0]) * e0 + (vi[1] - vj[1]) * e1 + (vi[2] - vj[2]) * e2;
        d0[m] = e0, d1[m] = e1, d2[m] = e2, vr[m] = approach;
        hb[m] = 0.5 * (h[i] + h[j]);
        mj[m] = mass[j], dw[m] = nb->dwdr[p];
        m += approach < 0; /* the slot is kept only for an approaching pair */
      }
      for (int q = 0; q < m; q++) {
        double r2 = d0[q] * d0[q] + d1[q] * d1[q] + d2[q] * d2[q], r = sqrt(r2);
        double den = r2 + 0.01 * hb[q] * hb[q];
        double t = 1 / (r * den), phi = hb[q] * vr[q] * r * t;
        k[q] = mj[q] * phi * (alpha_c0 - beta * phi) * dw[q] * den * t;
      }
      for (int q = 0; q < m; q++) f0 += k[q] * d0[q], f1 += k[q] * d1[q], f2 += k[q] * d2[q];
    }
    double mi = mass[i] / rho;
    fd[3 * i] += mi * f0, fd[3 * i + 1] += mi * f1, fd[3 * i + 2] += mi * f2;
  }
  return CSPH_OK;
}

/* f = -m c_d v, c_d = xi_d sqrt(E / (rho0 h^2)) */
static int term_damping(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  (void)f_int;
  (void)pw;
  double cd = s->cfg.damping * sqrt(s->st.E0 / s->cfg.density);
  double *fd = s->w.f_dyn;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double k = s->w.mass[i] * cd / s->nbr.nb->h[i];
    for (int q = 0; q < 3; q++) fd[3 * i + q] -= k * st->v[3 * i + q];
  }
  return CSPH_OK;
}

/* Follower pressure (Nanson): f = -p J F^-T N A0 = -p cof(F) N A0. */
static int term_pressure(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  (void)f_int;
  (void)pw;
  double p = s->cfg.pressure * tl_load_factor(s, st->t);
  if (p == 0) return CSPH_OK;
  for (csph_index k = 0; k < s->n_press; k++) {
    csph_index i = s->press_idx[k];
    double cof[9], an[3];
    csph_m3_cof(s->fd.F + 9 * i, cof);
    csph_m3_apply(cof, s->press_N + 3 * k, an);
    for (int q = 0; q < 3; q++) s->w.f_ext[3 * i + q] -= p * s->press_A[k] * an[q];
  }
  return CSPH_OK;
}

static int term_body(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  (void)f_int;
  (void)pw;
  double factor = tl_load_factor(s, st->t), b[3];
  for (int q = 0; q < 3; q++) b[q] = s->cfg.body_force[q] * factor;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++)
    for (int q = 0; q < 3; q++) s->w.f_ext[3 * i + q] += s->w.mass[i] * b[q];
  return CSPH_OK;
}

/* The scene's boundary conditions and cavities. */
static int term_bc(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw) {
  (void)f_int;
  (void)pw;
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->forces) CSPH_TRY(fn->forces(s->bc[b].ctx, s->bc[b].state, st, s->w.f_ext));
  }
  return CSPH_OK;
}

static const tl_term T_STRESS = {"stress", term_stress},
                     T_HOURGLASS = {"hourglass", term_hourglass},
                     T_VISCOSITY = {"viscosity", term_viscosity},
                     T_DAMPING = {"damping", term_damping},
                     T_PRESSURE = {"pressure", term_pressure}, T_BODY = {"body force", term_body},
                     T_BC = {"boundary conditions", term_bc};

void tl_terms_setup(tl_state *s) {
  const tl_term **all = s->terms;
  int n = 0;
  const tl_cfg *c = &s->cfg;
  all[n++] = &T_STRESS;
  if (c->hourglass > 0) all[n++] = &T_HOURGLASS;
  if (c->av_alpha > 0 || c->av_beta > 0) all[n++] = &T_VISCOSITY;
  if (c->damping > 0) all[n++] = &T_DAMPING;
  if (c->pressure != 0 && s->n_press > 0) all[n++] = &T_PRESSURE;
  if (c->body_force[0] != 0 || c->body_force[1] != 0 || c->body_force[2] != 0) all[n++] = &T_BODY;
  int bc_forces = 0;
  for (int b = 0; b < s->n_bc; b++)
    bc_forces |= ((const csph_bc_fn *)s->bc[b].iface)->forces != NULL;
  if (bc_forces) all[n++] = &T_BC;
  s->n_terms = n;
}

int tl_accel(tl_state *s, double t, double dt, double *x, double *v, double *a) {
  size_t n3 = 3 * (size_t)s->n;
  tl_deformation(s, x, v);
  csph_mech_stage st = tl_stage(s, t, dt, x, v, 1);
  tl_power pw = {0};
  double *f_int = a, *f_ext = s->w.f_ext, *f_dyn = s->w.f_dyn;
  memset(f_int, 0, sizeof *f_int * n3);
  memset(f_ext, 0, sizeof *f_ext * n3);
  if (f_dyn) memset(f_dyn, 0, sizeof *f_dyn * n3);
  for (int k = 0; k < s->n_terms; k++) CSPH_TRY(s->terms[k]->add(s, &st, f_int, &pw));

  /* a = (internal + external + dynamic) / m; the static remainder (internal + external)
     goes to f_dyn's storage for the residual; the powers and the net external force. */
  double scale2 = 0, p_ext = 0, p_dyn = 0, fx = 0, fy = 0, fz = 0;
#pragma omp parallel for reduction(+ : scale2, p_ext, p_dyn, fx, fy, fz) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double m = s->w.mass[i];
    const double *vi = v + 3 * i;
    double *fi = f_int + 3 * i, *fe = f_ext + 3 * i;
    scale2 += csph_v3_dot(fi, fi) + csph_v3_dot(fe, fe);
    p_ext += csph_v3_dot(fe, vi);
    fx += fe[0], fy += fe[1], fz += fe[2];
    for (int q = 0; q < 3; q++) {
      double stat = fi[q] + fe[q];
      if (f_dyn) {
        double fdq = f_dyn[3 * i + q];
        p_dyn += fdq * vi[q];
        f_dyn[3 * i + q] = stat / m;
        a[3 * i + q] = (stat + fdq) / m;
      } else {
        a[3 * i + q] = stat / m;
      }
    }
  }
  double sums[7] = {scale2, p_ext, p_dyn, fx, fy, fz, 0};
  CSPH_TRY(s->ctx->api->reduce(s->ctx, CSPH_SUM, sums, 6));
  pw.external += sums[1];
  pw.dissipated -= sums[2];
  for (int q = 0; q < 3; q++) pw.force[q] = sums[3 + q];
  s->power = pw;

  /* The static residual: the net force without its velocity-dependent part, under the
     same constraints (held components take the prescribed acceleration, 0 once loaded). */
  CSPH_TRY(tl_constrain(s, t, dt, x, v, a));
  if (s->modes.n > 0 && !st.quasi_static) CSPH_TRY(tl_modes_apply(s, &st, x, v, a));
  double *ar = a;
  if (f_dyn) {
    ar = f_dyn;
    CSPH_TRY(tl_constrain(s, t, dt, x, v, ar));
  }
  double net2 = 0;
#pragma omp parallel for reduction(+ : net2) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double m = s->w.mass[i];
    net2 += m * m * csph_v3_dot(ar + 3 * i, ar + 3 * i);
  }
  double r2[2] = {net2, sums[0]};
  CSPH_TRY(s->ctx->api->reduce(s->ctx, CSPH_SUM, r2, 2));
  s->st.res_net = sqrt(r2[0]);
  s->st.res_scale = sqrt(r2[1]);
  return CSPH_OK;
}

double tl_stable_step(tl_state *s) {
  double worst = INFINITY;
  const tl_cfg *c = &s->cfg;
#pragma omp parallel for reduction(min : worst) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double kappa, mu;
    s->law->moduli(s->law_cfg, s->fd.F + 9 * i, s->w.frame ? s->w.frame + 9 * i : NULL, &kappa,
                   &mu);
    double k = s->fd.scale ? s->fd.scale[i] : 1;
    /* active stress stiffens the fibre: its geometric part, and a sarcomere's series element
       d sigma_1D / d e1D times the fibre stretch squared */
    double sg = 0;
    if (s->w.sig)
      sg = 4 * fabs(s->w.sig[i]) / 3 + s->w.dsig[i] * (1 + 2 * s->w.e1d[i]);
    else if (s->fd.sigma1d)
      sg = 4 * fabs(s->fd.sigma1d[i]) / 3;
    double cw = sqrt((k * (kappa + 4 * mu / 3) + sg) / c->density);
    double dt = s->nbr.spacing[i] / cw;
    if (dt < worst) worst = dt;
    if (s->fd.dt_local) s->fd.dt_local[i] = c->cfl * dt;
  }
  s->ctx->api->reduce(s->ctx, CSPH_MIN, &worst, 1);
  s->st.limit_term = s->w.sig || s->fd.sigma1d ? "wave (with the active stiffness)" : "wave";
  s->st.dt_wave = c->cfl * worst;
  s->st.dt_viscous = INFINITY;
  /* Tissue viscosity, explicit: the largest rate lambda of M^-1 K (Lanczos) within
     the integrator's real stability interval, RK4's 2.785 / lambda, Verlet's 2 / lambda. */
  if (c->eta > 0) {
    (void)tl_viscous_estimate(s);
    double rate = tl_viscous_rate(s);
    if (rate > 0) s->st.dt_viscous = c->cfl * (c->integrator == TL_RK4 ? 2.785 : 2.0) / rate;
    if (!s->visc.on && rate > 0) {
      double visc = s->st.dt_viscous / c->cfl;
      if (visc < worst) s->st.limit_term = "viscosity";
      worst = fmin(worst, visc);
    }
  }
  /* A sarcomere's fastest relaxation, integrated explicitly with the rest. */
  if (s->act.fn && s->act.rate_max > 0 && 1 / s->act.rate_max < c->cfl * worst) {
    s->st.limit_term = "sarcomere relaxation";
    return 1 / s->act.rate_max;
  }
  return c->cfl * worst;
}

int tl_bc_stable_step(tl_state *s, double t, double dt) {
  csph_mech_stage st = tl_stage(s, t, dt, s->fd.x, s->fd.v, 1);
  double worst = INFINITY;
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->stable_step == NULL) continue;
    double h = INFINITY;
    CSPH_TRY(fn->stable_step(s->bc[b].ctx, s->bc[b].state, &st, s->w.mass, &h));
    if (!(h > 0))
      return s->ctx->api->error(s->ctx, CSPH_ERR_INTERNAL, "%s's stable step is %g s, not > 0",
                                s->bc[b].name, h);
    if (tl_mode_of(s, b)) { /* implicit: only its explicit remainder limits the step */
      s->st.dt_modes_min = fmin(s->st.dt_modes_min, s->cfg.cfl * h);
      h = s->st.mode_rate > 0 ? 2 / s->st.mode_rate : INFINITY;
    }
    if (h < worst) s->st.bc_term = s->bc[b].name;
    worst = fmin(worst, h);
  }
  s->st.dt_bc = s->cfg.cfl * worst;
  s->st.dt_bc_min = fmin(s->st.dt_bc_min, s->st.dt_bc);
  return CSPH_OK;
}

int tl_report_limit(tl_state *s, double dt) {
  if (!CSPH_API_HAS(s->ctx->api, step_limit)) return CSPH_OK;
  char term[64];
  if (isfinite(s->st.dt_bc) && s->st.dt_bc < s->st.dt_limit)
    snprintf(term, sizeof term, "bc %s", s->st.bc_term ? s->st.bc_term : "?");
  else
    snprintf(term, sizeof term, "%s", s->st.limit_term ? s->st.limit_term : "wave");
  return s->ctx->api->step_limit(s->ctx, dt, term);
}

double tl_step_limit(const tl_state *s) {
  double a = s->st.dt_limit, b = s->st.dt_bc;
  if (!isfinite(b)) return a;
  return 1 / sqrt(1 / (a * a) + 1 / (b * b));
}

int tl_stored_energy(tl_state *s, double *out) {
  enum { CHUNK = 256 };
  csph_index n = s->n;
  int rc = CSPH_OK;
  double total = 0;
#pragma omp parallel for reduction(+ : total) schedule(static)
  for (csph_index c0 = 0; c0 < n; c0 += CHUNK) {
    size_t m = (size_t)(n - c0 < CHUNK ? n - c0 : CHUNK), where = 0;
    const double *frame = s->w.frame ? s->w.frame + 9 * (size_t)c0 : NULL;
    double *psi = s->w.psi + c0;
    int r = s->law->stress(s->law_cfg, m, s->fd.F + 9 * (size_t)c0, frame, s->w.P + 9 * (size_t)c0,
                           psi, &where);
    if (r != CSPH_OK) {
#pragma omp critical
      rc = r;
      continue;
    }
    for (size_t k = 0; k < m; k++)
      total += s->fd.V[c0 + (csph_index)k] * psi[k] *
               (s->fd.scale ? s->fd.scale[c0 + (csph_index)k] : 1);
  }
  *out = rc == CSPH_OK ? total : NAN;
  CSPH_TRY(s->ctx->api->reduce(s->ctx, CSPH_SUM, out, 1));
  return CSPH_OK;
}
