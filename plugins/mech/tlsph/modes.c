/*
 * A cavity's pressure on its wall, taken implicitly in its volume mode (Verlet).
 *
 * A cavity loads its wall with f_i = -p(t, V, Q) a_i, a_i = cof(F_i) N_i A0_i. The load is
 * stiff in one collective mode only: its spring dp/dV and its damper dp/dQ (a shut valve's
 * blood, an open valve's resistance) act with the rates sqrt(|dp/dV| M) and |dp/dQ| M
 * through the wall's mobility M = sum_i |a_i|^2 / m_i, far faster than the tissue's waves.
 *
 * Verlet applies the accelerations of one evaluation over a step h (the kick that ends
 * this step and the one that starts the next), then drifts by h. Here the pressure of that
 * kick is the one of the mode's state after the kick and the drift. With A the explicit
 * accelerations (constrained), W_c = a_i / m_i of cavity c (constrained), and Q_b(u) the
 * flow of cavity b for a velocity field u (its own functional, dF/dt of u included: a kick
 * of the wall particles alone moves the discrete V by about two thirds of -sum a_i . u_i),
 *
 *   Q_b' = Q_b + h Q_b(A) - h sum_c Q_b(W_c) dp_c,   V_b' = V_b + h Q_b',
 *   p_b + dp_b = p_b(V_b', Q_b'),
 *
 * backward Euler in the mode: stable and damped at any h where p falls with V and Q, and on
 * the slow manifold the pressure that the stiff mode holds. Each cavity solves its own scalar
 * equation with its provider's p (mode_solve: a valve's branches and bounds included, which a
 * linearisation would overshoot); walls that share particles are coupled by Gauss-Seidel
 * sweeps, walls apart (LV and RV) exactly in one. The correction -dp_c W_c is added to the
 * accelerations. Any amplifying part (dp/dV or dp/dQ > 0) stays explicit, and its rate bounds
 * the step (tl_bc_stable_step).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin_util.h>

#include "tlsph.h"

int tl_modes_setup(tl_state *s) {
  tl_modes *m = &s->modes;
  int scheme = s->cfg.cavity_scheme;
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    m->loads += fn->mode != NULL && fn->mode_solve != NULL;
  }
  if (scheme == TL_CAVITY_EXPLICIT || m->loads == 0) return CSPH_OK;
  if (scheme == TL_CAVITY_AUTO &&
      (s->cfg.integrator != TL_VERLET || s->cfg.viscous_scheme == TL_VISCOUS_SPLIT ||
       m->loads > TL_MAX_MODES))
    return CSPH_OK; /* rk4, the relaxation and the split viscosity couple explicitly */
  if (s->cfg.integrator != TL_VERLET)
    return s->ctx->api->error(s->ctx, CSPH_ERR_INPUT,
                              "cavity_scheme implicit needs integrator verlet (rk4 couples its "
                              "cavities explicitly, quasi_static monolithically)");
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->mode == NULL || fn->mode_solve == NULL) continue;
    if (m->n == TL_MAX_MODES)
      return s->ctx->api->error(s->ctx, CSPH_ERR_INPUT,
                                "more than %d cavities to couple implicitly: use cavity_scheme "
                                "explicit",
                                TL_MAX_MODES);
    m->bc[m->n++] = b;
  }
  if (m->n == 0) return CSPH_OK;
  m->scratch = calloc(3 * (size_t)s->n, sizeof *m->scratch);
  m->fdot = calloc(9 * (size_t)s->n, sizeof *m->fdot);
  return m->scratch && m->fdot ? CSPH_OK : CSPH_ERR_NOMEM;
}

void tl_modes_free(tl_modes *m) {
  for (int c = 0; c < m->n; c++) free(m->w[c]);
  free(m->scratch);
  free(m->fdot);
}

/* The flow of mode b for the field u. */
static int flow_of(tl_state *s, const csph_mech_stage *st, const csph_bc_mode *md, const double *u,
                   double *Q) {
  tl_rate(s, u, md->index, md->n, s->modes.fdot);
  return md->flow(md->flow_state, st, u, s->modes.fdot, Q);
}

int tl_modes_apply(tl_state *s, const csph_mech_stage *st, double *x, double *v, double *a) {
  tl_modes *m = &s->modes;
  const csph_api *api = s->ctx->api;
  csph_bc_mode md[TL_MAX_MODES];
  int n = 0, bc_of[TL_MAX_MODES]; /* the modes with a load at this stage, packed */
  for (int c = 0; c < m->n; c++) {
    const csph_instance_view *bc = &s->bc[m->bc[c]];
    CSPH_TRY(((const csph_bc_fn *)bc->iface)->mode(bc->ctx, bc->state, st, &md[n]));
    if (md[n].n == 0) continue;
    bc_of[n] = m->bc[c];
    if (!isfinite(md[n].dpdV) || !isfinite(md[n].dpdQ) || !isfinite(md[n].Q))
      return api->error(s->ctx, CSPH_ERR_NUMERIC,
                        "at t = %.6g s the load of %s has dp/dV = %g Pa/m^3, dp/dQ = %g "
                        "Pa s/m^3 and Q = %g m^3/s: not finite. Hint: its pressure provider",
                        st->t, bc->name, md[n].dpdV, md[n].dpdQ, md[n].Q);
    if (m->w[n] == NULL || m->n_w[n] != md[n].n) {
      free(m->w[n]);
      m->n_w[n] = md[n].n;
      if ((m->w[n] = malloc(sizeof(double) * 3 * (size_t)md[n].n)) == NULL) return CSPH_ERR_NOMEM;
    }
    n++;
  }
  s->st.mode_rate = 0;
  if (n == 0) return CSPH_OK;

  /* W_c = a_i / m_i under the constraints (a held direction takes no correction), the flows
     S_bc = Q_b(W_c) and G_b = Q_b(A), the correction's power and force per unit pressure: sums
     of the owned particles, combined by api->reduce. */
  double sums[TL_MAX_MODES * TL_MAX_MODES + 5 * TL_MAX_MODES];
  double *G = sums + n * n, *work = G + n, *force = work + n; /* force: 3 per mode */
  memset(sums, 0, sizeof sums);
  double *scratch = m->scratch;
  for (int c = 0; c < n; c++) {
    const csph_bc_mode *mc = &md[c];
    for (csph_index k = 0; k < mc->n; k++) {
      csph_index i = mc->index[k];
      for (int q = 0; q < 3; q++) scratch[3 * i + q] = mc->area[3 * k + q] / s->w.mass[i];
    }
    CSPH_TRY(tl_constrain(s, st->t, st->dt, x, v, scratch));
    for (int b = 0; b < n; b++) CSPH_TRY(flow_of(s, st, &md[b], scratch, &sums[b * n + c]));
    for (csph_index k = 0; k < mc->n; k++) {
      csph_index i = mc->index[k];
      for (int q = 0; q < 3; q++) {
        m->w[c][3 * k + q] = scratch[3 * i + q];
        scratch[3 * i + q] = 0;
      }
    }
    CSPH_TRY(flow_of(s, st, mc, a, &G[c]));
    double pw = 0;
    for (csph_index k = 0; k < mc->n; k++) {
      const double *ak = mc->area + 3 * k;
      pw += csph_v3_dot(ak, v + 3 * mc->index[k]);
      for (int q = 0; q < 3; q++) force[3 * c + q] += ak[q];
    }
    work[c] = pw;
  }
  CSPH_TRY(api->reduce(s->ctx, CSPH_SUM, sums, n * n + 5 * n));

  /* Each cavity's own backward-Euler pressure (mode_solve, with its provider's p(V, Q)); the
     couplings of walls that share particles by Gauss-Seidel sweeps (walls apart: exact in
     one). The rate of any amplifying part (dp/dV, dp/dQ > 0) bounds the step. */
  double h = m->h, dp[TL_MAX_MODES] = {0}, rate = 0;
  int coupled = 0;
  for (int b = 0; b < n; b++) {
    for (int c = 0; c < n; c++) coupled |= c != b && sums[b * n + c] != 0;
    double M = -sums[b * n + b], kp = fmax(md[b].dpdV, 0), cp = fmax(md[b].dpdQ, 0);
    if (M > 0) rate = fmax(rate, fmax(sqrt(kp * M), cp * M));
  }
  for (int sweep = 0; sweep < (coupled ? 50 : 1); sweep++) {
    double change = 0, scale = 0;
    for (int b = 0; b < n; b++) {
      const csph_instance_view *bc = &s->bc[bc_of[b]];
      double g = G[b], old = dp[b];
      for (int c = 0; c < n; c++)
        if (c != b) g -= sums[b * n + c] * dp[c];
      CSPH_TRY(((const csph_bc_fn *)bc->iface)
                   ->mode_solve(bc->ctx, bc->state, st, h, h * g, -sums[b * n + b], &dp[b]));
      change = fmax(change, fabs(dp[b] - old));
      scale = fmax(scale, fabs(md[b].p) + fabs(dp[b]));
    }
    if (change <= 1e-10 * scale) break;
  }
  s->st.mode_rate = rate;

  /* a_i -= dp_c W_c(i); the correction's power and net force join the external ones. */
  for (int c = 0; c < n; c++) {
    const csph_bc_mode *mc = &md[c];
    for (csph_index k = 0; k < mc->n; k++) {
      csph_index i = mc->index[k];
      for (int q = 0; q < 3; q++) a[3 * i + q] -= dp[c] * m->w[c][3 * k + q];
    }
    s->power.external -= dp[c] * work[c];
    for (int q = 0; q < 3; q++) s->power.force[q] -= dp[c] * force[3 * c + q];
    *mc->correction = dp[c];
  }
  return CSPH_OK;
}
