/*
 * Time integration of m x'' = f(x, x', t): RK4 (the thesis' choice, four force evaluations
 * per step) and velocity Verlet (kick-drift-kick, one evaluation), with the work of the
 * external, dissipative and active forces integrated by the same rule as the velocities
 * (so that the energy balance measures the integrator's error); and the quasi-static solve:
 * dynamic relaxation (Verlet in pseudo-time with kinetic damping: all velocities are zeroed
 * each time the kinetic energy passes a peak) at the fixed scene time of the step's end.
 * Boundary conditions are imposed on every stage's state. With viscosity_scheme split the
 * tissue viscosity is integrated apart (viscous.c): RK4's step is wrapped in its half-steps
 * (Strang), and Verlet's kicks become viscous flows driven by the kick's acceleration.
 *
 * A sarcomere with a state (csph_active) is one more ODE per particle: RK4 integrates its
 * state with the same stages as x and v, Verlet with explicit Euler from the last
 * evaluation, and after every step the sarcomere takes the result (the quasi-static solve
 * refuses it for now). With sarcomere_scheme implicit, every stage asks the sarcomere for its
 * own implicit step from the committed state to the stage's time instead, and the step's end
 * commits it.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tlsph.h"

double tl_kinetic_energy(const tl_state *s) {
  double ke = 0;
#pragma omp parallel for reduction(+ : ke) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *v = s->fd.v + 3 * i;
    ke += 0.5 * s->w.mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  }
  s->ctx->api->reduce(s->ctx, CSPH_SUM, &ke, 1);
  return ke;
}

/* Adds weight * (the last stage's powers and external force) to the run's integrals. */
static void accumulate(tl_state *s, double weight) {
  tl_accuracy *a = &s->acc;
  a->w_external += weight * s->power.external;
  a->w_dissipated += weight * s->power.dissipated;
  a->w_active += weight * s->power.active;
  for (int q = 0; q < 3; q++) a->impulse[q] += weight * s->power.force[q];
}

/* RK4 on the sarcomere's state, after stage k (0-3) whose rates are in dy: accumulates the
   weighted rates in ky and sets the state of the next stage, or after the last the step's
   result y0 + h/6 (k1 + 2 k2 + 2 k3 + k4). */
static void active_stage(tl_active *ac, int k, double h) {
  static const double weight[4] = {1, 2, 2, 1}, next[3] = {0.5, 0.5, 1};
  double *y = ac->y, *y0 = ac->y0, *ky = ac->ky;
  const double *dy = ac->dy;
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < ac->m; q++) {
    ky[q] = k == 0 ? dy[q] : ky[q] + weight[k] * dy[q];
    y[q] = k < 3 ? y0[q] + next[k] * h * dy[q] : y0[q] + h / 6 * ky[q];
  }
}

static int rk4(tl_state *s, double t, double h, double dt) {
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->fd.x, *v = s->fd.v, *a = s->w.a, *x0 = s->w.x0, *v0 = s->w.v0, *kx = s->w.kx,
         *kv = s->w.kv, *xs = s->w.xs, *vs = s->w.vs;
  memcpy(x0, x, sizeof *x * n3);
  memcpy(v0, v, sizeof *v * n3);
  tl_active *ac = s->act.fn && !s->act.implicit ? &s->act : NULL;
  if (ac) memcpy(ac->y0, ac->y, sizeof *ac->y * ac->m);
  CSPH_TRY(tl_accel(s, t, dt, x, v, a)); /* k1 = (v, a) */
  accumulate(s, h / 6);
  if (ac) active_stage(ac, 0, h);
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    kx[q] = v[q];
    kv[q] = a[q];
    xs[q] = x0[q] + 0.5 * h * v[q];
    vs[q] = v0[q] + 0.5 * h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + 0.5 * h, dt, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + 0.5 * h, dt, xs, vs, a)); /* k2 = (vs, a) */
  accumulate(s, h / 3);
  if (ac) active_stage(ac, 1, h);
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    double k2x = vs[q];
    kx[q] += 2 * k2x;
    kv[q] += 2 * a[q];
    xs[q] = x0[q] + 0.5 * h * k2x;
    vs[q] = v0[q] + 0.5 * h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + 0.5 * h, dt, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + 0.5 * h, dt, xs, vs, a)); /* k3 */
  accumulate(s, h / 3);
  if (ac) active_stage(ac, 2, h);
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    double k3x = vs[q];
    kx[q] += 2 * k3x;
    kv[q] += 2 * a[q];
    xs[q] = x0[q] + h * k3x;
    vs[q] = v0[q] + h * a[q];
  }
  CSPH_TRY(tl_constrain(s, t + h, dt, xs, vs, NULL));
  CSPH_TRY(tl_accel(s, t + h, dt, xs, vs, a)); /* k4 */
  accumulate(s, h / 6);
  if (ac) active_stage(ac, 3, h);
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    x[q] = x0[q] + h / 6 * (kx[q] + vs[q]);
    v[q] = v0[q] + h / 6 * (kv[q] + a[q]);
  }
  return tl_constrain(s, t + h, dt, x, v, NULL);
}

/* One kick-drift-kick step; `a` holds the accelerations at (x, v) on entry. With the split
   viscosity a kick is the viscous flow with the kick's acceleration as its forcing, at the
   kick's configuration: a creeping, viscosity-dominated motion then reaches its balance
   K v = M a within the kick (Strang around plain kicks reduces to first order there). */
static int verlet(tl_state *s, double t_end, double h, double dt) {
  size_t n3 = 3 * (size_t)s->n;
  double *x = s->fd.x, *v = s->fd.v, *a = s->w.a;
  int viscous = s->visc.on; /* never on in the relaxation (quasi_static) */
  if (viscous) CSPH_TRY(tl_viscous_flow(s, t_end - h, dt, 0.5 * h, a));
#pragma omp parallel for schedule(static)
  for (size_t q = 0; q < n3; q++) {
    if (!viscous) v[q] += 0.5 * h * a[q];
    x[q] += h * v[q];
  }
  CSPH_TRY(tl_constrain(s, t_end, dt, x, v, NULL));
  s->modes.h = h; /* the next evaluation's accelerations act over this step and the next */
  if (s->act.fn && !s->act.implicit) { /* the sarcomere: explicit Euler */
    tl_active *ac = &s->act;
#pragma omp parallel for schedule(static)
    for (size_t q = 0; q < ac->m; q++) ac->y[q] += h * ac->dy[q];
  }
  CSPH_TRY(tl_accel(s, t_end, dt, x, v, a));
  if (viscous) {
    CSPH_TRY(tl_viscous_flow(s, t_end, dt, 0.5 * h, a));
  } else {
#pragma omp parallel for schedule(static)
    for (size_t q = 0; q < n3; q++) v[q] += 0.5 * h * a[q];
  }
  return tl_constrain(s, t_end, dt, x, v, a);
}

/* After every integrator step the sarcomere (csph_active) takes the state integrated with the
   mechanics (implicit: its own step to t_end), with the final fibre strain. */
static int commit_active(tl_state *s, double t_end) {
  const csph_instance_view *a = &s->fd.active;
  if (s->cfg.integrator == TL_RK4) tl_deformation(s, s->fd.x, s->fd.v); /* F of the final x */
  tl_fibre_strain(s);
  return s->act.fn->commit(a->ctx, a->state, t_end, s->n, s->w.e1d, s->w.e1d_rate, s->act.y);
}

int tl_advance(tl_state *s, double t, double dt) {
  int rc;
  /* split viscosity: V(h/2) E(h) V(h/2), each at its own x. F is that of this x already: from
     start(), or from the last step's closing half (the flow moves only v). */
  int wrap = s->visc.on && s->cfg.integrator == TL_RK4;
  if (wrap) CSPH_TRY(tl_viscous_flow(s, t, dt, 0.5 * dt, NULL));
  if (s->cfg.integrator == TL_RK4) {
    rc = rk4(s, t, dt, dt);
  } else {
    if (s->st.steps == 0) { /* later: a from the last step */
      s->modes.h = dt;
      CSPH_TRY(tl_accel(s, t, dt, s->fd.x, s->fd.v, s->w.a));
    }
    accumulate(s, dt / 2);
    rc = verlet(s, t + dt, dt, dt);
    if (rc == CSPH_OK) accumulate(s, dt / 2);
  }
  if (rc != CSPH_OK) return rc;
  if (wrap) {
    tl_deformation(s, s->fd.x, s->fd.v); /* RK4's last evaluation was at stage 4's x */
    CSPH_TRY(tl_viscous_flow(s, t + dt, dt, 0.5 * dt, NULL));
  }
  if (s->act.fn) CSPH_TRY(commit_active(s, t + dt));
  s->st.steps++;
  s->st.ke_prev = tl_kinetic_energy(s);
  return CSPH_OK;
}

int tl_relax(tl_state *s, double t, double dt) {
  double t1 = t + dt;
  size_t n3 = 3 * (size_t)s->n;
  const tl_cfg *c = &s->cfg;
  /* The loads move from their values at t to those at t1 over the first `continuation` of
     pseudo-time (a continuation in the load parameter), then hold while the state relaxes:
     a sudden load rings, and kinetic damping removes ringing slowly. */
  double tau = 0, tl = c->continuation > 0 ? t : t1;
  s->continued = tl == t1 ? 1 : 0; /* the active stress moves with the loads */
  memset(s->fd.v, 0, sizeof *s->fd.v * n3);
  CSPH_TRY(tl_constrain(s, tl, dt, s->fd.x, s->fd.v, NULL));
  CSPH_TRY(tl_accel(s, tl, dt, s->fd.x, s->fd.v, s->w.a));
  double ke_prev = 0;
  int64_t it = 0;
  for (;;) {
    s->st.residual = tl_residual(s);
    if (tl == t1 && s->st.residual < c->tolerance) break;
    if (it == c->max_iterations) {
      return s->ctx->api->error(
          s->ctx, CSPH_ERR_NUMERIC,
          "the quasi-static solve at t = %.6g s did not converge in %lld iterations: the residual "
          "is %.3g, the tolerance %.3g. Hint: viscosity_alpha: 0.1 against ringing, a longer "
          "continuation, smaller load increments (a smaller time.dt with the load ramped over "
          "`ramp`), or a larger max_iterations",
          t1, (long long)it, s->st.residual, c->tolerance);
    }
    /* never above the step at rest: the moduli are estimates, and a softer state's larger
       estimate is not a safe step */
    double h = fmin(s->st.dt_limit, s->st.dt_limit0);
    tau += h;
    tl = c->continuation > 0 && tau < c->continuation ? t + dt * tau / c->continuation : t1;
    s->continued = tl == t1 ? 1 : tau / c->continuation;
    CSPH_TRY(verlet(s, tl, h, dt));
    it++;
    s->st.steps++;
    double ke = tl_kinetic_energy(s);
    if (ke < ke_prev) { /* kinetic damping: past a peak */
      memset(s->fd.v, 0, sizeof *s->fd.v * n3);
      s->st.ke_resets++;
      ke = 0;
    }
    ke_prev = ke;
    if (it % c->recheck_every == 0) {
      s->st.dt_limit = tl_stable_step(s);
      if (s->st.dt_limit * (double)c->max_substeps < s->st.dt_limit0) {
        return s->ctx->api->error(
            s->ctx, CSPH_ERR_NUMERIC,
            "the quasi-static solve at t = %.6g s: the material stiffened until its stable "
            "pseudo-step fell to 1/%.0f of the step at rest (max_substeps %lld), after %lld "
            "iterations at a residual of %.3g. Hint: the load is probably far beyond what "
            "the tissue bears (an exponential law stiffens without bound); lower it, or ramp "
            "it over more, smaller steps",
            t1, s->st.dt_limit0 / s->st.dt_limit, (long long)c->max_substeps, (long long)it,
            s->st.residual);
      }
    }
  }
  memset(s->fd.v, 0, sizeof *s->fd.v * n3); /* the static state */
  if (it > s->st.iterations_max) s->st.iterations_max = it;
  s->st.ke_prev = 0;
  return CSPH_OK;
}
