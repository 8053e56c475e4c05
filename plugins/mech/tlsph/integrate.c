/*
 * Time integration of m x'' = f(x, x', t). RK4 (the thesis' choice, four force evaluations
 * per step), velocity Verlet (kick-drift-kick, one evaluation), and a quasi-static solver:
 * Verlet with kinetic damping (dynamic relaxation: all velocities are zeroed each time the
 * kinetic energy passes a peak), which reaches the static state of the current load.
 * Boundary conditions are imposed on every stage's state.
 */
#include <string.h>

#include "tlsph.h"

static double kinetic_energy(const tl_state *s) {
  double ke = 0;
#pragma omp parallel for reduction(+ : ke) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *v = s->v + 3 * i;
    ke += 0.5 * s->mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  }
  return ke;
}

static int rk4(tl_state *s, double t, double h) {
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->x, *v = s->v, *a = s->a, *x0 = s->x0, *v0 = s->v0, *kx = s->kx, *kv = s->kv,
         *xs = s->xs, *vs = s->vs;
  memcpy(x0, x, sizeof *x * n3);
  memcpy(v0, v, sizeof *v * n3);
  CSPH_TRY(tl_accel(s, t, x, v, a)); /* k1 = (v, a) */
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    kx[q] = v[q];
    kv[q] = a[q];
    xs[q] = x0[q] + 0.5 * h * v[q];
    vs[q] = v0[q] + 0.5 * h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + 0.5 * h, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + 0.5 * h, xs, vs, a)); /* k2 = (vs, a) */
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    double k2x = vs[q];
    kx[q] += 2 * k2x;
    kv[q] += 2 * a[q];
    xs[q] = x0[q] + 0.5 * h * k2x;
    vs[q] = v0[q] + 0.5 * h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + 0.5 * h, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + 0.5 * h, xs, vs, a)); /* k3 */
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    double k3x = vs[q];
    kx[q] += 2 * k3x;
    kv[q] += 2 * a[q];
    xs[q] = x0[q] + h * k3x;
    vs[q] = v0[q] + h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + h, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + h, xs, vs, a)); /* k4 */
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    x[q] = x0[q] + h / 6 * (kx[q] + vs[q]);
    v[q] = v0[q] + h / 6 * (kv[q] + a[q]);
  }
  return tl_constrain(s, t + h, x, v, NULL);
}

static int verlet(tl_state *s, double t, double h) {
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->x, *v = s->v, *a = s->a;
  if (s->steps == 0) CSPH_TRY(tl_accel(s, t, x, v, a)); /* later: a from the last step */
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    v[q] += 0.5 * h * a[q];
    x[q] += h * v[q];
  }
  CSPH_TRY(tl_constrain(s, t + h, x, v, NULL));
  CSPH_TRY(tl_accel(s, t + h, x, v, a));
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) v[q] += 0.5 * h * a[q];
  return tl_constrain(s, t + h, x, v, a);
}

int tl_advance(tl_state *s, double t, double dt) {
  int rc = s->cfg.integrator == TL_RK4 ? rk4(s, t, dt) : verlet(s, t, dt);
  if (rc != CSPH_OK) return rc;
  s->steps++;
  double ke = kinetic_energy(s);
  if (s->cfg.integrator == TL_QUASI_STATIC && ke < s->ke_prev) {
    memset(s->v, 0, sizeof *s->v * 3 * (size_t)s->n); /* kinetic damping: past a peak */
    s->ke_resets++;
    ke = 0;
  }
  s->ke_prev = ke;
  if (s->g_kinetic) *s->g_kinetic = ke;
  return CSPH_OK;
}
