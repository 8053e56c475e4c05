/*
 * The tissue viscosity's operator: its largest rate, for the explicit step, and its split
 * integration (viscosity_scheme split).
 *
 * At a fixed configuration the viscous stress S_v = eta dE/dt gives a force linear in the
 * velocities, f_v = -K v: f_v is -dR/dv of the Rayleigh function
 *   R(v) = 1/2 sum_i V_i eta |sym(F_i^T dF_i/dt)|^2
 * (its pair sums are the stress's, which is -d/dx of the stored energy), so K is symmetric and
 * positive semi-definite, with the rigid motions in its null space. Its explicit step falls
 * with the square of the spacing. The split integrates the viscous flow M dv/dt = -K v + M a at a
 * fixed configuration (a: a constant forcing, or none) by the s-stage Runge-Kutta-Legendre
 * method of second order (RKL2: Meyer, Balsara and Aslam 2014, J. Comput. Phys. 257, 594-626):
 * explicit, stable for tau lambda <= (s^2 + s - 2) / 2, lambda the largest eigenvalue of M^-1 K,
 * so that the stages grow with sqrt(tau lambda), not with tau lambda. Each stage is two pair
 * passes (the rate of the stage's velocities, then the divergence of their viscous stress).
 * Verlet's kicks are such flows driven by the kick's acceleration; RK4's step is wrapped in two
 * half-step flows without forcing (Strang; integrate.c).
 *
 * lambda comes from Lanczos iterations on M^-1 K (its Ritz value approaches it from below),
 * restarted from the last Ritz vector every few rechecks of the stable step, times a safety
 * factor. The explicit scheme takes its step limit from the same estimate (on the clouds of
 * the elastodynamics benchmark, 6 to 9 times the diffusion limit rho h^2 / (6 eta) of the
 * spacing that it replaced). The exact viscous flow never raises the kinetic energy (unless a
 * constraint moves the particles it holds): a flow without forcing that does is taken again
 * after a fresh Lanczos run and with a larger factor, up to RETRIES times; a gain that persists
 * is counted (the metric viscous.energy_gains).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin_util.h>

#include "tlsph.h"

/* Lanczos steps: per round of the first estimate, and of the later ones; the later ones come
   at every ESTIMATE_EVERY-th recheck of the stable step. */
enum { LANCZOS_MAX = 12, LANCZOS_MORE = 6, ESTIMATE_EVERY = 5, RETRIES = 4 };
_Static_assert((int)LANCZOS_MAX <= (int)CSPH_DENSE_MAX,
               "the Ritz vector's solve is csph_dense_solve's");
static const double SAFETY = 1.25, RISE = 1.05;

int tl_viscous_setup(tl_state *s, const csph_gid *gid) {
  tl_viscous *vs = &s->visc;
  if (!(s->cfg.eta > 0)) return CSPH_OK;
  size_t n = (size_t)(s->n ? s->n : 1);
  if ((vs->r = calloc(3 * n, sizeof(double))) == NULL ||
      (vs->probe = calloc(3 * n, sizeof(double))) == NULL ||
      (vs->basis = calloc(3 * n * LANCZOS_MAX, sizeof(double))) == NULL ||
      (vs->G = calloc(9 * n, sizeof(double))) == NULL ||
      (vs->A = calloc(9 * n, sizeof(double))) == NULL)
    return CSPH_ERR_NOMEM;
  /* the Lanczos start: a fixed pseudo-random field of the global ids (the same on
     any partition) */
  for (csph_index i = 0; i < s->n; i++) {
    uint64_t z = (uint64_t)gid[i] * 0x9E3779B97F4A7C15u + 0x632BE59BD9B4E019u;
    for (int q = 0; q < 3; q++) {
      z ^= z >> 31, z *= 0xBF58476D1CE4E5B9u, z ^= z >> 29;
      vs->probe[3 * i + q] = (double)(z >> 11) / 9007199254740992.0 - 0.5;
    }
  }
  vs->safety = SAFETY;
  return CSPH_OK;
}

/* RKL2's stages for tau lambda = z: stable for z <= (s^2 + s - 2) / 2, and at least 2. */
static int rkl2_stages(double z) {
  int stages = (int)ceil(0.5 * (sqrt(9 + 8 * z) - 1));
  return stages < 2 ? 2 : stages;
}

int tl_viscous_choose(tl_state *s) {
  tl_viscous *vs = &s->visc;
  int scheme = s->cfg.viscous_scheme;
  if (!(s->cfg.eta > 0) || s->cfg.integrator == TL_QUASI_STATIC) return CSPH_OK;
  if (scheme == TL_VISCOUS_SPLIT && s->modes.n > 0)
    return s->ctx->api->error(s->ctx, CSPH_ERR_INPUT,
                              "viscosity_scheme split cannot be combined with cavity_scheme "
                              "implicit (its kicks assume no viscous flow): use one of them");
  /* auto: split where the explicit steps it saves cost more than its stages. In passes over
     the neighbour pairs, a step without the viscosity is about 12 (RK4's four evaluations)
     or 3 (Verlet's one), a stage 2, and RK4's wrap recomputes F twice; at 2.5 mm on the
     benchmark's step 1 the explicit limit is 0.89 of the wave's, and the split was 2.7 times
     slower. */
  int rk4 = s->cfg.integrator == TL_RK4;
  double saved = s->st.dt_wave / s->st.dt_viscous; /* explicit steps per wave step */
  double passes = rk4 ? 12 : 3,
         split = 2 * 2 * rkl2_stages(0.5 * s->st.dt_wave * tl_viscous_rate(s)) + (rk4 ? 2 : 0);
  vs->on = scheme == TL_VISCOUS_SPLIT ||
           (scheme == TL_VISCOUS_AUTO && s->modes.n == 0 && saved * passes > passes + split);
  if (!vs->on) return CSPH_OK;
  size_t n = (size_t)(s->n ? s->n : 1);
  double **stage[] = {&vs->y0, &vs->r0, &vs->y1, &vs->y2};
  for (size_t k = 0; k < sizeof stage / sizeof stage[0]; k++)
    if ((*stage[k] = calloc(3 * n, sizeof(double))) == NULL) return CSPH_ERR_NOMEM;
  return CSPH_OK;
}

void tl_viscous_free(tl_viscous *vs) {
  double *arrays[] = {vs->y0, vs->r0, vs->y1, vs->y2, vs->r, vs->probe, vs->basis, vs->G, vs->A};
  for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++) free(arrays[k]);
}

/* f = M^-1 f_v(u) + a = -M^-1 K u + a at the current F (unconstrained; a may be NULL). */
static void viscous_accel(tl_state *s, const double *u, const double *a, double *f) {
  tl_viscous *vs = &s->visc;
  const double *F = s->fd.F, *L = s->nbr.L;
  double eta = s->cfg.eta;
  tl_rate(s, u, NULL, s->n, vs->G);
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) { /* A_i = F_i eta sym(F_i^T dF_i/dt) L_i */
    double T[9], Ed[9], Pv[9];
    csph_m3_tmul(F + 9 * i, vs->G + 9 * i, T);
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) Ed[3 * r + c] = 0.5 * eta * (T[3 * r + c] + T[3 * c + r]);
    csph_m3_mul(F + 9 * i, Ed, Pv);
    csph_m3_mul(Pv, L + 9 * i, vs->A + 9 * i);
  }
  memset(f, 0, sizeof *f * 3 * (size_t)s->n);
  tl_divergence(s, vs->A, f);
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++)
    for (int q = 0; q < 3; q++) f[3 * i + q] = f[3 * i + q] / s->w.mass[i] + (a ? a[3 * i + q] : 0);
  vs->applications++;
}

/* u^T M w over the owned particles, reduced. */
static int m_dot(tl_state *s, const double *u, const double *w, double *out) {
  double d = 0;
#pragma omp parallel for reduction(+ : d) schedule(static)
  for (csph_index i = 0; i < s->n; i++)
    d += s->w.mass[i] *
         (u[3 * i] * w[3 * i] + u[3 * i + 1] * w[3 * i + 1] + u[3 * i + 2] * w[3 * i + 2]);
  *out = d;
  return s->ctx->api->reduce(s->ctx, CSPH_SUM, out, 1);
}

/* The largest eigenvalue of the symmetric tridiagonal matrix T (diagonal d[0..k), off-diagonal
   e[0..k-1)), by bisection on its Sturm counts, and its eigenvector y by inverse iteration with
   the shift sigma just above it. */
static double tridiagonal_top(int k, const double *d, const double *e, double *y) {
  double lo = INFINITY, hi = -INFINITY;
  for (int j = 0; j < k; j++) { /* Gershgorin */
    double r = (j > 0 ? fabs(e[j - 1]) : 0) + (j + 1 < k ? fabs(e[j]) : 0);
    lo = fmin(lo, d[j] - r);
    hi = fmax(hi, d[j] + r);
  }
  double scale = fmax(fabs(lo), fabs(hi));
  for (int it = 0; it < 200 && hi - lo > 1e-14 * scale; it++) {
    double x = 0.5 * (lo + hi), q = 1;
    int below = 0; /* eigenvalues below x */
    for (int j = 0; j < k; j++) {
      q = d[j] - x - (j > 0 ? e[j - 1] * e[j - 1] / q : 0);
      if (q == 0) q = -1e-300;
      below += q < 0;
    }
    if (below == k)
      hi = x;
    else
      lo = x;
  }
  /* (T - sigma I) y' = y twice (csph_dense_solve: k is at most LANCZOS_MAX), normalised */
  double sigma = hi + 1e-10 * scale + 1e-300, M[LANCZOS_MAX * LANCZOS_MAX];
  for (int j = 0; j < k; j++) y[j] = 1;
  for (int pass = 0; pass < 2; pass++) {
    memset(M, 0, sizeof M);
    for (int j = 0; j < k; j++) {
      M[j * k + j] = d[j] - sigma;
      if (j + 1 < k) M[j * k + j + 1] = M[(j + 1) * k + j] = e[j];
    }
    if (!csph_dense_solve(k, M, y, 0)) { /* sigma on an eigenvalue to round-off: start over */
      for (int j = 0; j < k; j++) y[j] = 1 / sqrt((double)k);
      break;
    }
    double norm = 0;
    for (int j = 0; j < k; j++) norm += y[j] * y[j];
    norm = sqrt(norm);
    for (int j = 0; j < k; j++) y[j] /= norm;
  }
  return hi;
}

/* u += c w over the owned particles' components. */
static void axpy(const tl_state *s, double c, const double *w, double *u) {
#pragma omp parallel for schedule(static)
  for (csph_index q = 0; q < 3 * s->n; q++) u[q] += c * w[q];
}

/* Lanczos on M^-1 K (self-adjoint in the M inner product) from the probe, k steps with full
   reorthogonalisation; the probe becomes the top Ritz vector, and the Ritz value (which lies
   below the largest eigenvalue and approaches it fast) is returned in theta. */
static int lanczos(tl_state *s, int k, double *theta) {
  tl_viscous *vs = &s->visc;
  size_t n3 = 3 * (size_t)s->n;
  double d[LANCZOS_MAX], e[LANCZOS_MAX], y[LANCZOS_MAX], norm;
  CSPH_TRY(m_dot(s, vs->probe, vs->probe, &norm));
  *theta = 0;
  if (!(norm > 0)) return CSPH_OK;
  memcpy(vs->basis, vs->probe, sizeof(double) * n3);
  for (size_t q = 0; q < n3; q++) vs->basis[q] /= sqrt(norm);
  int m = 0;
  for (int j = 0; j < k; j++) {
    double *qj = vs->basis + n3 * (size_t)j, *w = vs->r;
    viscous_accel(s, qj, NULL, w); /* w = -M^-1 K q_j */
    for (size_t q = 0; q < n3; q++) w[q] = -w[q];
    m = j + 1;
    for (int i = 0; i <= j; i++) { /* w -= <w, q_i> q_i: the recurrence and the rest */
      double c;
      CSPH_TRY(m_dot(s, w, vs->basis + n3 * (size_t)i, &c));
      if (i == j) d[j] = c;
      axpy(s, -c, vs->basis + n3 * (size_t)i, w);
    }
    if (j + 1 == k) break;
    double beta;
    CSPH_TRY(m_dot(s, w, w, &beta));
    beta = sqrt(beta);
    if (!(beta > 1e-12 * fabs(d[j]))) break; /* an invariant subspace */
    e[j] = beta;
    double *next = vs->basis + n3 * (size_t)(j + 1);
    for (size_t q = 0; q < n3; q++) next[q] = w[q] / beta;
  }
  *theta = tridiagonal_top(m, d, e, y);
  memset(vs->probe, 0, sizeof(double) * n3);
  for (int j = 0; j < m; j++) axpy(s, y[j], vs->basis + n3 * (size_t)j, vs->probe);
  return CSPH_OK;
}

/* The estimate of the largest eigenvalue of M^-1 K: at the first call restarted Lanczos runs
   until the Ritz value settles; then a short run every ESTIMATE_EVERY calls (the Ritz vector
   of the last one starts it). lambda never falls, and rises only past RISE: a smaller or
   slightly larger Ritz value is the estimate's own scatter, which the safety factor covers
   (and a step limit that moved by a hair would halve the step), a larger one the
   configuration stiffening. */
int tl_viscous_estimate(tl_state *s) {
  tl_viscous *vs = &s->visc;
  if (vs->probe == NULL) return CSPH_OK;
  if (vs->lambda > 0 && ++vs->calls % ESTIMATE_EVERY != 0) return CSPH_OK;
  int first = !(vs->lambda > 0);
  for (int round = 0; round < (first ? 20 : 1); round++) {
    double theta, before = vs->lambda;
    CSPH_TRY(lanczos(s, first ? LANCZOS_MAX : LANCZOS_MORE, &theta));
    if (isfinite(theta) && theta > vs->lambda * (first ? 1 : RISE)) vs->lambda = theta;
    if (first && round > 0 && vs->lambda <= before * (1 + 1e-3)) break; /* settled */
  }
  return CSPH_OK;
}

double tl_viscous_rate(const tl_state *s) { return s->visc.safety * s->visc.lambda; }

/* RKL2's b_j = (j^2 + j - 2) / (2 j (j + 1)), with b_0 = b_1 = 1/3. */
static double rkl2_b(int j) {
  return j < 2 ? 1.0 / 3 : (double)(j * j + j - 2) / (2.0 * j * (j + 1));
}

/* The viscous flow dv/dt = -M^-1 K v + a over tau from v (a: a constant acceleration, or NULL),
   at time t (the constraints' prescribed velocities held), by RKL2 with s stages; the kinetic
   energy before and after. */
static int rkl2(tl_state *s, double t, double dt, double tau, const double *a, int stages,
                double *ke0, double *ke1) {
  tl_viscous *vs = &s->visc;
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->fd.x, *v = s->fd.v;
  double *y0 = vs->y0, *r0 = vs->r0, *prev = vs->y1, *prev2 = vs->y2, *r = vs->r;
  memcpy(y0, v, sizeof *v * n3);
  *ke0 = tl_kinetic_energy(s);
  double w1 = 4.0 / (stages * stages + stages - 2);
  viscous_accel(s, y0, a, r0);
  CSPH_TRY(tl_constrain(s, t, dt, x, y0, r0));
  double mu1 = w1 / 3; /* Y_1 = Y_0 + mu~_1 tau M(Y_0) */
  memcpy(prev2, y0, sizeof *v * n3);
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) prev[q] = y0[q] + mu1 * tau * r0[q];
  CSPH_TRY(tl_constrain(s, t, dt, x, prev, NULL));
  for (int j = 2; j <= stages; j++) {
    double bj = rkl2_b(j), bj1 = rkl2_b(j - 1), bj2 = rkl2_b(j - 2);
    double mu = (2.0 * j - 1) / j * bj / bj1, nu = -(j - 1.0) / j * bj / bj2;
    double mut = mu * w1, gam = -(1 - bj1) * mut;
    viscous_accel(s, prev, a, r);
    CSPH_TRY(tl_constrain(s, t, dt, x, prev, r));
    double *next = j == stages ? v : prev2; /* Y_j overwrites Y_{j-2} */
#pragma omp parallel for schedule(static)
    for (size_t q = 0; q < n3; q++)
      next[q] = mu * prev[q] + nu * prev2[q] + (1 - mu - nu) * y0[q] + mut * tau * r[q] +
                gam * tau * r0[q];
    CSPH_TRY(tl_constrain(s, t, dt, x, next, NULL));
    if (j < stages) { /* Y_{j-1} becomes Y_{j-2}, Y_j becomes Y_{j-1} */
      double *swap = prev;
      prev = next;
      prev2 = swap;
    }
  }
  *ke1 = tl_kinetic_energy(s);
  return CSPH_OK;
}

int tl_viscous_flow(tl_state *s, double t, double dt, double tau, const double *a) {
  tl_viscous *vs = &s->visc;
  if (!vs->on || !(tau > 0)) return CSPH_OK;
  if (!(vs->lambda > 0)) CSPH_TRY(tl_viscous_estimate(s));
  for (int attempt = 0;; attempt++) {
    int stages = rkl2_stages(tau * tl_viscous_rate(s));
    double ke0, ke1, work = 0;
    CSPH_TRY(rkl2(s, t, dt, tau, a, stages, &ke0, &ke1));
    if (stages > vs->stages_max) vs->stages_max = stages;
    vs->stages_total += stages;
    vs->halves++;
    if (a) { /* the work of a over the flow, by the trapezoid */
      const double *v0 = vs->y0, *v1 = s->fd.v;
#pragma omp parallel for reduction(+ : work) schedule(static)
      for (csph_index i = 0; i < s->n; i++)
        for (int q = 0; q < 3; q++)
          work += s->w.mass[i] * a[3 * i + q] * 0.5 * (v0[3 * i + q] + v1[3 * i + q]);
      work *= tau;
      CSPH_TRY(s->ctx->api->reduce(s->ctx, CSPH_SUM, &work, 1));
    }
    /* The viscous work of the flow (with a, to the trapezoid's error). The viscous flow
       alone never adds energy unless a constraint moves its particles: a gain is a stage
       count too small for the operator, taken again. */
    double gain = ke1 - ke0 - work;
    int gained = a == NULL && gain > 1e-12 * ke0 + 1e-300;
    if (!gained || attempt == RETRIES) {
      vs->gains += gained; /* left after the retries: a moving constraint's drag, or an
                              instability that J's band will stop */
      s->acc.w_dissipated -= gain;
      return CSPH_OK;
    }
    memcpy(s->fd.v, vs->y0, sizeof *s->fd.v * 3 * (size_t)s->n); /* again, more carefully */
    vs->retries++;
    vs->safety *= 1.5;
    double theta;
    CSPH_TRY(lanczos(s, LANCZOS_MAX, &theta));
    if (isfinite(theta) && theta > vs->lambda) vs->lambda = theta;
  }
}
