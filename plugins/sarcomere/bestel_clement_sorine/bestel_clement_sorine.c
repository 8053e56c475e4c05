/*
 * sarcomere/bestel_clement_sorine: the Hill-Maxwell sarcomere of Bestel, Clement and Sorine
 * (MODEL.md section 4; thesis eq. 4.4-4.7), one per particle, giving the active fibre stress
 * sigma_1D to the mechanics.
 *
 *   u(t)      = +k_ATP while depolarised, -k_RS otherwise (optionally ramped over `qrs`)
 *   dk_c/dt   = -(|u| + alpha |de_c/dt|) k_c   + n0(e_c) k0 |u|+
 *   dtau_c/dt = -(|u| + alpha |de_c/dt|) tau_c + k_c de_c/dt + n0(e_c) sigma0 |u|+
 *   (tau_c + mu de_c/dt) (1 + 2 e_c)^3 = Es (e1D - e_c) (1 + 2 e1D)
 *   sigma_1D  = Es (e1D - e_c) / (1 + 2 e_c)^2
 *
 * Stored energy. With W_s = Es (e1D - e_c)^2 / (2 (1 + 2 e_c)^2), dW_s/de1D = sigma_1D and
 * -dW_s/de_c is the series element's force Es (e1D - e_c)(1 + 2 e1D)/(1 + 2 e_c)^3, so
 * W = W_s + tau_c^2 / (2 k_c) obeys dW/dt = sigma_1D de1D/dt - mu (de_c/dt)^2
 * - (|u| + alpha |de_c/dt|) tau_c^2 / (2 k_c) when u <= 0: without activation the sarcomere
 * only dissipates (the `energy` field; tested).
 *
 * Two discretisations, both through the csph_active interface (plugin.h):
 * - With an explicit mechanics, the model is an ODE in y = (e_c, k_c, tau_c), with
 *   de_c/dt = (Es (e1D - e_c)(1 + 2 e1D)/(1 + 2 e_c)^3 - tau_c) / mu, that the mechanics
 *   integrates with its own rule (RK4) at every stage together with x and v. Staggered
 *   schemes (a step of the sarcomere per mechanics step, implicit or not) were tried first:
 *   the series element's viscous relaxation, at a rate Es / mu of about 1.4e5 1/s, is as fast
 *   as the cloud's highest elastic modes, and any lag between the two made a contracting beam
 *   depend on the step by a factor of two. Integrated together they converge; the mechanics
 *   keeps its step below the inverse of the fastest relaxation rate (reported by `rates`).
 * - On its own, and inside the mechanics' stages when the mechanics asks for it
 *   (mech/tlsph sarcomere_scheme: implicit), backward Euler in (e_c, k_c, tau_c) together, with
 *   the control u integrated exactly over the step (a switch inside a step counts from its
 *   time on) and the Starling factor taken at the step's start, solved per particle as one
 *   scalar equation in e_c by Newton's method safeguarded by a bracket: stable at any step
 *   (tested at 700 times mu / Es), first order. Each stage steps from the committed state to
 *   the stage's time with the stage's own strain, so nothing lags the mechanics, and the
 *   tangent it returns (the series element in series with mu / h) enters the wave limit.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

enum { ACT_EP = 0, ACT_PRESCRIBED = 1 };
enum { STARLING_NONE = 0, STARLING_PIECEWISE = 1 };

typedef struct cfg {
  double sigma0, k0, Es, mu, alpha, k_atp, k_rs, qrs;
  int starling, activation;
  double onset, apd, period, speed, origin[3];
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_REAL("sigma0", cfg, sigma0, "125 kPa", "Pa", 0, INFINITY,
                    "Peak active stress of the contractile element (MODEL.md: 125 kPa with "
                    "the piecewise Starling factor; calibrate it with the n0 chosen)."),
    CSPH_PARAM_REAL("k0", cfg, k0, "100 kPa", "Pa", 0, INFINITY,
                    "Peak stiffness of the contractile element."),
    CSPH_PARAM_REAL_F("Es", cfg, Es, "10 MPa", "Pa", 0, INFINITY,
                      "Stiffness of the series elastic element (typical 3-30 MPa); it enters "
                      "the mechanics' stable step.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("mu", cfg, mu, "70 Pa*s", "Pa*s", 0, INFINITY,
                      "Viscosity of the contractile element; with Es it sets the fastest "
                      "relaxation, about Es / mu, which bounds an explicit mechanics' step.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("alpha", cfg, alpha, "1.5", NULL, 0, INFINITY,
                    "Cross-bridge destruction by fast length changes, the factor of |de_c/dt|."),
    CSPH_PARAM_REAL("k_atp", cfg, k_atp, "35 1/s", "1/s", 0, INFINITY,
                    "Chemical activation rate u while depolarised."),
    CSPH_PARAM_REAL("k_rs", cfg, k_rs, "20 1/s", "1/s", 0, INFINITY,
                    "Relaxation rate: u = -k_rs outside the action potential."),
    CSPH_PARAM_REAL("qrs", cfg, qrs, "0 s", "s", 0, 1,
                    "Ramp of u: from 0 to k_atp over this time after activation, and from k_atp "
                    "to -k_rs over it after repolarisation (Mollero's 0D model); 0: sharp "
                    "switches."),
    CSPH_PARAM_CHOICE("starling", cfg, starling, "piecewise", "none|piecewise",
                      "Starling factor n0(e_c): none (n0 = 1), or piecewise linear: 0.22 + "
                      "0.53 e_c up to e_c = 0.3, then to 1 at e_c = 1, flat to 1.3, down to 0 at "
                      "2.4, never below 0 (MODEL.md section 4)."),
    CSPH_PARAM_CHOICE("activation", cfg, activation, "ep", "ep|prescribed",
                      "What depolarises each particle: ep (the EP's activation_time and "
                      "repolarisation_time) or prescribed (onset, apd, period, speed)."),
    CSPH_PARAM_REAL("onset", cfg, onset, "0 s", "s", 0, INFINITY,
                    "prescribed: activation time at `origin` (everywhere when speed is 0)."),
    CSPH_PARAM_REAL("apd", cfg, apd, "300 ms", "s", 0, INFINITY,
                    "prescribed: action potential duration."),
    CSPH_PARAM_REAL("period", cfg, period, "0 s", "s", 0, INFINITY,
                    "prescribed: beats repeat with this period; 0: one beat."),
    CSPH_PARAM_REAL("speed", cfg, speed, "0 m/s", "m/s", 0, INFINITY,
                    "prescribed: activation spreads from `origin` at this speed (activation "
                    "time onset + |X - origin| / speed); 0: all at once."),
    CSPH_PARAM_VEC3("origin", cfg, origin, "[0, 0, 0]", "m",
                    "prescribed: where activation starts."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa",
     "Active second Piola-Kirchhoff stress along the fibre, of the mechanics' state at the end "
     "of each step."},
    {"e_c", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Strain of the contractile element.",
     CSPH_FF_OPTIONAL},
    {"k_c", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa", "Stiffness of the contractile element.",
     CSPH_FF_OPTIONAL},
    {"tau_c", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa", "Stress of the contractile element.",
     CSPH_FF_OPTIONAL},
    {"{instance}.tension", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Volume-weighted mean of sigma_1D, at the end of each step."},
    {"{instance}.energy", CSPH_SCALAR, CSPH_GLOBAL, "J",
     "Energy stored in the sarcomeres, sum V (W_s + tau_c^2 / (2 k_c)), at the end of each "
     "step."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position (a prescribed activation map)."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume (the means)."},
    {"activation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "activation: ep: the latest activation (-1 before the first).", CSPH_FF_OPTIONAL},
    {"repolarisation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "activation: ep: the latest repolarisation.", CSPH_FF_OPTIONAL},
    {NULL},
};

/* Per particle: the committed (e_c, k_c, tau_c) and the committed time. */
typedef struct state {
  cfg c;
  const char *name;
  csph_index n;
  const double *X, *V, *t_act, *t_rep;
  double *sigma, *out_ec, *out_kc, *out_tc, *g_tension, *g_energy;
  double *y;   /* 3 per particle: e_c, k_c, tau_c at t_c */
  double *tmp; /* 3 per particle: the state of a trial step */
  /* The last implicit trial, kept for the commit that usually follows it with the same time
     and strain (Verlet's last stage is the step's end): its time and strains (allocated on
     the first implicit call), and whether tmp still holds it. */
  double trial_t, *trial_e;
  int trial_valid;
  double t_c;
  int64_t commits, newton_max;
  double tension_max, tension_max_time, energy_max;
} state;

/* The Starling factor n0(e_c). */
static double starling(const cfg *c, double e) {
  if (c->starling == STARLING_NONE) return 1;
  double n;
  if (e <= 0.3)
    n = 0.22 + 0.53 * e;
  else if (e <= 1)
    n = 0.379 + (1 - 0.379) * (e - 0.3) / 0.7;
  else if (e <= 1.3)
    n = 1;
  else
    n = 1 - (e - 1.3) / 1.1;
  return n > 0 ? n : 0;
}

/* The chemical control u at time t for a particle activated at ta and repolarised at tr
   (tr < ta while depolarised; ta < 0: never activated). The EP may have stepped past t, so
   either time may lie after t. */
static double control(const cfg *c, double t, double ta, double tr) {
  if (ta < 0 || t < ta) return -c->k_rs;
  if (tr < ta || t < tr) { /* depolarised */
    double s = t - ta;
    return c->qrs > 0 && s < c->qrs ? c->k_atp * s / c->qrs : c->k_atp;
  }
  double s = t - tr;
  if (c->qrs > 0 && s >= 0 && s < c->qrs) return c->k_atp - (c->k_atp + c->k_rs) * s / c->qrs;
  return -c->k_rs;
}

/* activation: prescribed: particle i's first activation, onset + |X - origin| / speed. */
static double prescribed_onset(const state *s, csph_index i) {
  const cfg *c = &s->c;
  if (!(c->speed > 0)) return c->onset;
  const double *X = s->X + 3 * i;
  double d[3] = {X[0] - c->origin[0], X[1] - c->origin[1], X[2] - c->origin[2]};
  return c->onset + csph_v3_norm(d) / c->speed;
}

static double control_at(const state *s, csph_index i, double t) {
  const cfg *c = &s->c;
  if (c->activation == ACT_EP) return control(c, t, s->t_act[i], s->t_rep[i]);
  double td = prescribed_onset(s, i);
  if (t < td) return -c->k_rs;
  double since = t - td;
  if (c->period > 0) since = fmod(since, c->period);
  /* this beat's activation at t - since, its repolarisation apd later */
  double ta = t - since;
  return since <= c->apd ? control(c, t, ta, ta - 1) : control(c, t, ta, ta + c->apd);
}

/* The times in (a, b) where particle i's control u(t) has a kink or a jump: the activation
   and repolarisation of the beats at a and at b, the ends of their ramps and the zero of
   the ramp down. Between two of them u is linear. Returns how many, into p (room for 12). */
static int control_breaks(const state *s, csph_index i, double a, double b, double *p) {
  const cfg *c = &s->c;
  double beats[2][2]; /* (activation, repolarisation) */
  int nb = 0;
  if (c->activation == ACT_EP) {
    if (s->t_act[i] >= 0) {
      beats[0][0] = s->t_act[i];
      beats[0][1] = s->t_rep[i] >= s->t_act[i] ? s->t_rep[i] : INFINITY;
      nb = 1;
    }
  } else {
    double td = prescribed_onset(s, i), ends[2] = {a, b};
    for (int k = 0; k < 2; k++) {
      double ta = td;
      if (c->period > 0 && ends[k] > td) ta = td + floor((ends[k] - td) / c->period) * c->period;
      beats[nb][0] = ta;
      beats[nb][1] = ta + c->apd;
      nb++;
    }
  }
  double zero = c->k_atp + c->k_rs > 0 ? c->qrs * c->k_atp / (c->k_atp + c->k_rs) : 0;
  int m = 0;
  for (int k = 0; k < nb; k++) {
    double cand[5] = {beats[k][0], beats[k][0] + c->qrs, beats[k][1], beats[k][1] + c->qrs,
                      beats[k][1] + zero};
    for (int q = 0; q < 5; q++)
      if (cand[q] > a && cand[q] < b && m < 12) p[m++] = cand[q];
  }
  for (int x = 1; x < m; x++) /* insertion sort: a handful at most */
    for (int y = x; y > 0 && p[y - 1] > p[y]; y--) {
      double tmp = p[y];
      p[y] = p[y - 1];
      p[y - 1] = tmp;
    }
  return m;
}

/* The integrals of |u| and max(u, 0) over the step [a, b], exact for the piecewise linear
   control (midpoints between its breaks), so that a switch inside a step counts for the
   part of the step after it. */
static void control_integrals(const state *s, csph_index i, double a, double b, double *i_abs,
                              double *i_pos) {
  double p[14];
  int m = control_breaks(s, i, a, b, p + 1);
  p[0] = a;
  p[m + 1] = b;
  *i_abs = *i_pos = 0;
  for (int k = 0; k <= m; k++) {
    double len = p[k + 1] - p[k];
    if (!(len > 0)) continue;
    double u = control_at(s, i, 0.5 * (p[k] + p[k + 1]));
    *i_abs += fabs(u) * len;
    *i_pos += (u > 0 ? u : 0) * len;
  }
}

/* The residual g(x) of the series-element equation for the trial e_c = x of a backward-Euler
   step h from y0 = (e_c, k_c, tau_c), with its derivative and the trial k_c and tau_c. */
typedef struct be_step {
  const cfg *c;
  double h, au, up, n0, e, B; /* step; the integrals of |u| and |u|+ over it; n0, e1D, 1 + 2 e1D */
  const double *y0;
} be_step;

static double be_residual(const be_step *b, double x, double *dg, double *kc, double *tc) {
  const cfg *c = b->c;
  double r = 1 / b->h, ed = (x - b->y0[0]) * r, sg = ed > 0 ? 1 : ed < 0 ? -1 : 0;
  double D = 1 + b->au + b->h * c->alpha * fabs(ed), dD = c->alpha * sg;
  double Nk = b->y0[1] + b->n0 * c->k0 * b->up;
  double k = Nk / D, dk = -Nk * dD / (D * D);
  double Nt = b->y0[2] + b->h * k * ed + b->n0 * c->sigma0 * b->up;
  double dNt = b->h * dk * ed + k;
  double t = Nt / D, dt = (dNt * D - Nt * dD) / (D * D);
  double w = 1 + 2 * x, w2 = w * w, w3 = w2 * w;
  *kc = k;
  *tc = t;
  if (dg) *dg = (dt + c->mu * r) * w3 + (t + c->mu * ed) * 6 * w2 + c->Es * b->B;
  return (t + c->mu * ed) * w3 - c->Es * (b->e - x) * b->B;
}

/* One backward-Euler step of length h >= 0 from y0 into y, with the integrals i_abs, i_pos
   of |u| and max(u, 0) over it and the fibre strain e at its end. Returns the Newton
   iterations used, or -1 when the equation has no root in reach. */
static int be_advance(const cfg *c, double h, double i_abs, double i_pos, const double *y0,
                      double e, double *y, double *dxde) {
  *dxde = 0;
  if (!(h > 0)) {
    memcpy(y, y0, 3 * sizeof *y);
    return 0;
  }
  be_step b = {c, h, i_abs, i_pos, starling(c, y0[0]), e, 1 + 2 * e, y0};
  const double x_min = -0.49; /* 1 + 2 e_c stays positive */
  double kc, tc, dg;
  /* A bracket lo < root < hi, grown from the last e_c towards e1D and beyond. */
  double x0 = y0[0], g0 = be_residual(&b, x0, NULL, &kc, &tc);
  if (g0 == 0) {
    y[0] = x0, y[1] = kc, y[2] = tc;
    be_residual(&b, x0, &dg, &kc, &tc);
    if (dg > 0) *dxde = c->Es * (1 + 4 * e - 2 * x0) / dg;
    return 0;
  }
  double lo = x0, hi = x0, glo = g0, ghi = g0, step = fmax(fabs(e - x0), 1e-6);
  for (int k = 0; k < 80 && (glo > 0 || ghi < 0); k++) {
    if (glo > 0) {
      hi = lo, ghi = glo;
      lo = lo - step > x_min ? lo - step : 0.5 * (lo + x_min);
      glo = be_residual(&b, lo, NULL, &kc, &tc);
    } else {
      lo = hi, glo = ghi;
      hi += step;
      ghi = be_residual(&b, hi, NULL, &kc, &tc);
    }
    step *= 2;
  }
  if (glo > 0 || ghi < 0 || !isfinite(glo) || !isfinite(ghi)) return -1;
  /* Newton, kept inside the bracket (bisection where it would leave it). */
  double x = fabs(glo) < fabs(ghi) ? lo : hi;
  double scale = c->Es * b.B * (1 + fabs(e)) + fabs(c->mu / h);
  for (int it = 1; it <= 100; it++) {
    double g = be_residual(&b, x, &dg, &kc, &tc);
    if (!isfinite(g)) return -1;
    /* converged at x itself: return x (not a step from it, which may fall on the bracket) */
    int done = fabs(g) <= 1e-13 * scale;
    double xn = x;
    if (!done) {
      if (g < 0)
        lo = x;
      else
        hi = x;
      xn = dg > 0 ? x - g / dg : 0.5 * (lo + hi);
      if (!(xn >= lo && xn <= hi)) xn = 0.5 * (lo + hi);
      done = fabs(xn - x) <= 1e-15 * (1 + fabs(x)) || hi - lo < 1e-15;
      if (done) be_residual(&b, xn, &dg, &kc, &tc);
    }
    if (done) {
      y[0] = xn, y[1] = kc, y[2] = tc;
      /* how the root moves with e1D: dg/de = -Es (1 + 4 e - 2 x) */
      if (dg > 0) *dxde = c->Es * (1 + 4 * e - 2 * xn) / dg;
      return it;
    }
    x = xn;
  }
  return -1;
}

static double sigma_of(const cfg *c, double ec, double e) {
  double w = 1 + 2 * ec;
  return c->Es * (e - ec) / (w * w);
}

static double energy_of(const cfg *c, const double *y, double e) {
  double w = 1 + 2 * y[0], ws = c->Es * (e - y[0]) * (e - y[0]) / (2 * w * w);
  return ws + (y[1] > 0 ? y[2] * y[2] / (2 * y[1]) : 0);
}

/* Steps every particle from the committed state to time t with strains e into ys, and the
   stresses; the first particle whose step fails, or -1. */
static csph_index advance_all(state *s, double t, const double *e, double *ys, double *sigma,
                              double *dsigma, int64_t *iters) {
  const cfg *c = &s->c;
  double h = t - s->t_c;
  csph_index bad = s->n;
  int64_t imax = 0;
#pragma omp parallel for reduction(min : bad) reduction(max : imax) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double *y = ys + 3 * i;
    double i_abs = 0, i_pos = 0;
    if (h > 0) control_integrals(s, i, s->t_c, t, &i_abs, &i_pos);
    double dxde;
    int it = be_advance(c, h, i_abs, i_pos, s->y + 3 * i, e[i], y, &dxde);
    if (it < 0) {
      if (i < bad) bad = i;
      continue;
    }
    if (it > imax) imax = it;
    if (sigma) sigma[i] = sigma_of(c, y[0], e[i]);
    if (dsigma) { /* the step's own tangent: e_c follows e1D by dxde */
      double w = 1 + 2 * y[0];
      dsigma[i] = c->Es / (w * w) * (1 - dxde) - 4 * c->Es * (e[i] - y[0]) / (w * w * w) * dxde;
    }
  }
  if (iters) *iters = imax;
  return bad < s->n ? bad : -1;
}

static int fail_step(csph_ctx *ctx, state *s, csph_index i, double t, double e) {
  return ctx->api->fail_at(ctx, CSPH_ERR_NUMERIC, i,
                           "a fibre strain outside the sarcomere's range (the mechanics "
                           "diverging), or Es, mu or sigma0 far from their usual ranges",
                           "the sarcomere's implicit step to t = %.6g s found no contractile "
                           "strain for the fibre strain e1D = %.4g (committed e_c = %.4g)",
                           t, e, s->y[3 * i]);
}

static int check_n(csph_ctx *ctx, const state *s, csph_index n) {
  if (n == s->n) return CSPH_OK;
  return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "asked for %d particles, has %d", (int)n,
                         (int)s->n);
}

static const double *active_state(void *st, double *t) {
  state *s = st;
  *t = s->t_c;
  return s->y;
}

/* The ODE form: de_c/dt from the series element, then k_c and tau_c. */
static int active_rates(csph_ctx *ctx, void *st, double t, csph_index n, const double *e1d,
                        const double *e1d_rate, const double *y, double *sigma, double *dydt,
                        double *dsigma, double *rate_max) {
  (void)e1d_rate;
  state *s = st;
  CSPH_TRY(check_n(ctx, s, n));
  const cfg *c = &s->c;
  double fastest = 0;
  csph_index bad = n;
#pragma omp parallel for reduction(max : fastest) reduction(min : bad) schedule(static)
  for (csph_index i = 0; i < n; i++) {
    const double *yi = y + 3 * i;
    double e = e1d[i], ec = yi[0], w = 1 + 2 * ec;
    if (!(w > 0.02) || !isfinite(e)) {
      if (i < bad) bad = i;
      continue;
    }
    double w2 = w * w, w3 = w2 * w, B = 1 + 2 * e;
    double u = control_at(s, i, t), up = u > 0 ? u : 0, n0 = starling(c, ec);
    double ed = (c->Es * (e - ec) * B / w3 - yi[2]) / c->mu;
    double a = fabs(u) + c->alpha * fabs(ed);
    double *d = dydt + 3 * i;
    d[0] = ed;
    d[1] = -a * yi[1] + n0 * c->k0 * up;
    d[2] = -a * yi[2] + yi[1] * ed + n0 * c->sigma0 * up;
    sigma[i] = c->Es * (e - ec) / w2;
    if (dsigma) dsigma[i] = c->Es / w2;
    /* -d(de_c/dt)/de_c, the series element's relaxation, and the chemical rates */
    double lam = c->Es * B * (1 + 6 * (e - ec) / w) / (w3 * c->mu);
    fastest = fmax(fastest, fabs(lam) + a);
  }
  if (bad < n)
    return ctx->api->fail_at(ctx, CSPH_ERR_NUMERIC, bad,
                             "the mechanics diverging, or Es, mu or sigma0 far from their usual "
                             "ranges",
                             "the sarcomere's contractile strain e_c = %.4g left its range "
                             "(1 + 2 e_c > 0.02) at t = %.6g s for e1D = %.4g",
                             y[3 * bad], t, e1d[bad]);
  if (rate_max) {
    CSPH_TRY(ctx->api->reduce(ctx, CSPH_MAX, &fastest, 1));
    *rate_max = fastest;
  }
  return CSPH_OK;
}

static int active_implicit(csph_ctx *ctx, void *st, double t, csph_index n, const double *e1d,
                           const double *rate, double *sigma, double *dsigma) {
  (void)rate;
  state *s = st;
  CSPH_TRY(check_n(ctx, s, n));
  if (t < s->t_c - 1e-12 * (1 + fabs(t)))
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL,
                           "asked for t = %.9g s, before its committed state at %.9g s", t, s->t_c);
  if (s->trial_e == NULL && (s->trial_e = malloc(sizeof *s->trial_e * (size_t)(n ? n : 1))) == NULL)
    return CSPH_ERR_NOMEM;
  t = fmax(t, s->t_c);
  int64_t it = 0;
  csph_index bad = advance_all(s, t, e1d, s->tmp, sigma, dsigma, &it);
  s->trial_valid = bad < 0;
  if (bad >= 0) return fail_step(ctx, s, bad, t, e1d[bad]);
  if (it > s->newton_max) s->newton_max = it;
  s->trial_t = t;
  memcpy(s->trial_e, e1d, sizeof *e1d * (size_t)n);
  return CSPH_OK;
}

static int active_commit(csph_ctx *ctx, void *st, double t, csph_index n, const double *e1d,
                         const double *rate, const double *y) {
  (void)rate;
  state *s = st;
  CSPH_TRY(check_n(ctx, s, n));
  t = fmax(t, s->t_c);
  if (y) {
    memcpy(s->tmp, y, sizeof *s->tmp * 3 * (size_t)n);
  } else if (!(s->trial_valid && s->trial_t == t &&
               memcmp(s->trial_e, e1d, sizeof *e1d * (size_t)n) == 0)) {
    int64_t it = 0;
    csph_index bad = advance_all(s, t, e1d, s->tmp, NULL, NULL, &it);
    if (bad >= 0) return fail_step(ctx, s, bad, t, e1d[bad]);
    if (it > s->newton_max) s->newton_max = it;
  }
  double *swap = s->y;
  s->y = s->tmp;
  s->tmp = swap;
  s->trial_valid = 0;
  s->t_c = t;
  s->commits++;
  double sums[3] = {0, 0, 0};
#pragma omp parallel for reduction(+ : sums[ : 3]) schedule(static)
  for (csph_index i = 0; i < n; i++) {
    const double *yi = s->y + 3 * i;
    s->sigma[i] = sigma_of(&s->c, yi[0], e1d[i]);
    sums[0] += s->V[i] * s->sigma[i];
    sums[1] += s->V[i];
    sums[2] += s->V[i] * energy_of(&s->c, yi, e1d[i]);
    if (s->out_ec) s->out_ec[i] = yi[0];
    if (s->out_kc) s->out_kc[i] = yi[1];
    if (s->out_tc) s->out_tc[i] = yi[2];
  }
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, sums, 3));
  *s->g_tension = sums[1] > 0 ? sums[0] / sums[1] : 0;
  *s->g_energy = sums[2];
  if (*s->g_tension > s->tension_max) {
    s->tension_max = *s->g_tension;
    s->tension_max_time = t;
  }
  s->energy_max = fmax(s->energy_max, sums[2]);
  return CSPH_OK;
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->c = *(const cfg *)config;
  csph_instance_view self;
  CSPH_TRY(ctx->api->self(ctx, &self));
  s->name = self.name;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, "sigma_1D", CSPH_READ | CSPH_WRITE, &v));
  s->sigma = v.data;
  s->n = v.n;
  s->X = csph_field_data(ctx, "X", 0, &rc);
  s->V = csph_field_data(ctx, "volume", 0, &rc);
  s->t_act = csph_field_data(ctx, "activation_time", 0, &rc);
  s->t_rep = csph_field_data(ctx, "repolarisation_time", 0, &rc);
  s->out_ec = csph_field_data(ctx, "e_c", 1, &rc);
  s->out_kc = csph_field_data(ctx, "k_c", 1, &rc);
  s->out_tc = csph_field_data(ctx, "tau_c", 1, &rc);
  s->g_tension = csph_field_data(ctx, "{instance}.tension", 1, &rc);
  s->g_energy = csph_field_data(ctx, "{instance}.energy", 1, &rc);
  if (rc != CSPH_OK) return rc;
  if (s->c.activation == ACT_EP && (s->t_act == NULL || s->t_rep == NULL))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "activation: ep needs the fields activation_time and "
                           "repolarisation_time: add an EP plug-in (ep/mitchell_schaeffer), or "
                           "use activation: prescribed");
  s->y = calloc(3 * (size_t)(s->n ? s->n : 1), sizeof *s->y);
  s->tmp = calloc(3 * (size_t)(s->n ? s->n : 1), sizeof *s->tmp);
  if (!s->y || !s->tmp) return CSPH_ERR_NOMEM;
  for (csph_index i = 0; i < s->n; i++) s->sigma[i] = 0;
  *s->g_tension = *s->g_energy = 0;
  return CSPH_OK;
}

/* The mechanics advances the state through the interface; a sarcomere left behind means
   no mechanics reads it that way. */
static int step(csph_ctx *ctx, void *st, double t, double dt) {
  (void)dt;
  state *s = st;
  if (t - s->t_c > 0.05)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "nothing has advanced the sarcomere since t = %g s: the mechanics "
                           "must read sigma_1D through the csph_active interface (mech/tlsph "
                           "does), at every step",
                           s->t_c);
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "tension_max", s->tension_max));
  CSPH_TRY(api->metric(ctx, "tension_max_time", s->tension_max_time));
  CSPH_TRY(api->metric(ctx, "tension", *s->g_tension));
  CSPH_TRY(api->metric(ctx, "energy_max", s->energy_max));
  CSPH_TRY(api->metric(ctx, "newton_iterations_max", (double)s->newton_max));
  return CSPH_OK;
}

static void destroy(void *st) {
  state *s = st;
  if (s) {
    free(s->y);
    free(s->tmp);
    free(s->trial_e);
  }
  free(s);
}

static const csph_active_fn fn = {3, active_state, active_rates, active_implicit, active_commit};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "sarcomere/bestel_clement_sorine",
    .kind = CSPH_KIND_SARCOMERE,
    .summary = "Hill-Maxwell (Bestel-Clement-Sorine) sarcomere per particle, driven by the EP "
               "or a prescribed activation, implicit at the mechanics' stages",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .finalize = finalize,
    .destroy = destroy,
    .iface_name = CSPH_ACTIVE_IFACE,
    .iface_version = CSPH_ACTIVE_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
