/*
 * mech/sphere0d: the reduced ventricle of Caruel et al. 2014 (MODEL.md section 6), a thick
 * sphere of reference cavity radius R0 and wall thickness d0 whose one degree of freedom is
 * the radial displacement y of the cavity's wall:
 *
 *   rho d0 y'' + (d0 / R0) lam Sigma = p lam^2,           lam = 1 + y / R0
 *   Sigma = (1 / lam) dW/dlam + eta (2 lam + 4 lam^-11) lam' + sigma_1D
 *   V = 4/3 pi R0^3 lam^3,   Q = dV/dt = 4 pi R0^2 lam^2 y'
 *
 * It is a scene instance like mech/cavity, named after the cavity (`lv`): it provides
 * `<name>.volume` and `<name>.flow` and asks the provider of `<name>.pressure` (a circulation
 * model) for p(t, V, Q) at every stage, so that a scene swaps the 3D mechanics for it and keeps
 * its EP, sarcomere and circulation.
 *
 * The passive energy W is the law's (a sub-plug-in, as in mech/tlsph) at F = diag(lam, lam,
 * lam^-2) in the frame (fibre, cross-fibre, radial): the wall is incompressible by its
 * kinematics, and its fibres lie in its plane, where the stretch is the same in every
 * direction. dW/dlam = P : dF/dlam. The viscous term is that of the stress S_v = eta dE/dt
 * (tlsph's tissue_viscosity) along the same path. sigma_1D is the volume-weighted mean of the
 * sarcomere's stress over the scene's particles, each at the sphere's fibre strain
 * e1D = (lam^2 - 1) / 2: the cloud carries the EP's activation times, and with one activation
 * time this is the paper's sphere. The sarcomere takes its own implicit step at each
 * evaluation (tlsph's default scheme). The wall advances by one BDF2 step per kernel step
 * (implicit: the shut cavity's stiffness dp/dV limits nothing), or by RK4 sub-steps at `cfl`
 * times the stable step of its fastest mode (the wall against that stiffness, its damping).
 *
 * Published at the end of each step: the volume and flow, the particles' positions x under
 * the incompressible radial map r^3 = |X - c|^3 + R0^3 (lam^3 - 1) (so J = 1), e_fibre, and the
 * beat statistics of plugins/common/beat.h from the circulation's phase.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/beat.h"

enum { S0_BDF2 = 0, S0_RK4 = 1 };

typedef struct cfg {
  csph_sub *law;
  double radius, thickness, density, eta, cfl, damping;
  double centre[3];
  int integrator;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_PLUGIN_F(
        "law", cfg, law, NULL, "mech/law_",
        "Constitutive law of the wall (under mech/law_, e.g. guccione), with its parameters in the "
        "long form; evaluated at J = 1, so its volumetric part does not enter.",
        CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL_F("radius", cfg, radius, "24 mm", "m", 0, INFINITY,
                      "Reference radius R0 of the cavity (MODEL.md section 6: about 24 mm).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("thickness", cfg, thickness, "14.5 mm", "m", 0, INFINITY,
                      "Reference wall thickness d0.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("density", cfg, density, "1000 kg/m^3", "kg/m^3", 0, INFINITY,
                      "Density rho of the wall.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("tissue_viscosity", cfg, eta, "0 Pa*s", "Pa*s", 0, INFINITY,
                    "Viscosity eta of the wall: the viscous stress S_v = eta dE/dt (as "
                    "mech/tlsph's); 0: off (the paper has none)."),
    CSPH_PARAM_VEC3("centre", cfg, centre, "[0, 0, 0]", "m",
                    "Centre of the sphere, for the particles' positions x."),
    CSPH_PARAM_CHOICE("integrator", cfg, integrator, "bdf2", "bdf2|rk4",
                      "bdf2: one implicit second-order (L-stable) step per kernel step, Newton "
                      "on the wall's position; rk4: explicit sub-steps of the kernel's step at "
                      "`cfl` times the wall's stable step (the shut cavity makes them many: a "
                      "reference)."),
    CSPH_PARAM_REAL_F("cfl", cfg, cfl, "0.5", NULL, 0, 1,
                      "rk4: sub-step = cfl times RK4's stable step (2.8 over the fastest rate) "
                      "of the wall's mode.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("volume_damping", cfg, damping, "0.5", NULL, 0, 10,
                    "Damping ratio of the volume mode while the pressure is stiff in V "
                    "(dp/dV < 0: shut valves), as mech/cavity's: the wall's rebound off the "
                    "shut cavity's blood is absorbed, not reflected (0: none)."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{instance}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3",
     "Volume of the cavity, 4/3 pi R0^3 lam^3, at the end of each step."},
    {"{instance}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s",
     "dV/dt of the cavity (negative while ejecting)."},
    {"{instance}.stretch", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "The wall's in-plane stretch lam = 1 + y / R0.", CSPH_FF_OPTIONAL},
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m",
     "Current position: the incompressible radial map of the sphere, at the end of each step."},
    {"J", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Volume ratio: 1 (the wall is incompressible).",
     CSPH_FF_OPTIONAL},
    {"e_fibre", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "The sphere's fibre Green strain (lam^2 - 1) / 2, the sarcomere's e1D.", CSPH_FF_OPTIONAL},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume (the mean active stress)."},
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa",
     "Active second Piola-Kirchhoff stress along the fibre (a sarcomere).", CSPH_FF_OPTIONAL},
    {"{instance}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Pressure in the cavity, from a circulation model or a prescribed curve.", CSPH_FF_OPTIONAL},
    {"{instance}.phase", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "The phase from a circulation model's valves: with the beat, the beat metrics.",
     CSPH_FF_OPTIONAL},
    {"{instance}.beat", CSPH_SCALAR, CSPH_GLOBAL, NULL, "The beat in progress (0, 1, ...).",
     CSPH_FF_OPTIONAL},
    {NULL},
};

typedef struct state {
  cfg c;
  const char *name;
  const csph_law_fn *law;
  const void *law_cfg;
  csph_instance_view provider; /* of the pressure */
  csph_instance_view active;   /* of sigma_1D */
  const csph_active_fn *act;
  csph_index n;
  const double *X, *V;
  const double *sigma_field;
  double *x, *J, *efib, *g_volume, *g_flow, *g_stretch;
  const double *g_pressure, *g_phase, *g_beat;
  double *e1d, *erate, *sig; /* per particle, for the sarcomere */
  double volume_total;       /* sum V, for the mean active stress */
  double y, v;               /* the wall's displacement (m) and velocity (m/s) */
  double p_last, sigma_last, lam_min, lam_max, dt_last;
  int64_t substeps_max;
  double y_prev, v_prev; /* the step before, for BDF2 */
  int have_prev, newton_max;
  int evaluated; /* sigma_last holds an evaluation */
  int64_t newton_total, bdf_steps;
  beat_tracker beat;
} state;

static double cavity_volume(const state *s, double lam) {
  return 4.0 / 3.0 * CSPH_PI * s->c.radius * s->c.radius * s->c.radius * lam * lam * lam;
}

/* Q = dV/dt at the stretch lam and the wall's velocity v. */
static double cavity_flow(const state *s, double lam, double v) {
  return 4 * CSPH_PI * s->c.radius * s->c.radius * lam * lam * v;
}

/* The volume mode's mobility dV''/dp: the wall's acceleration per pressure, p lam^2 /
   (rho d0), times dV/dy = 4 pi R0^2 lam^2. */
static double mobility(const state *s, double lam) {
  return 4 * CSPH_PI * s->c.radius * s->c.radius * pow(lam, 4) / (s->c.density * s->c.thickness);
}

/* The damping (Pa s/m^3) of the volume mode while the pressure is stiff in V (dp/dV < 0):
   a fraction `volume_damping` of its critical 2 sqrt(|dp/dV| / mobility). */
static double volume_damping(const state *s, double lam, double dpdV) {
  return dpdV < 0 ? s->c.damping * 2 * sqrt(-dpdV / mobility(s, lam)) : 0;
}

/* The wall's passive dW/dlam (Pa) at lam, from the law. */
static int passive(csph_ctx *ctx, const state *s, double lam, double *dwdl) {
  const double F[9] = {lam, 0, 0, 0, lam, 0, 0, 0, 1 / (lam * lam)};
  const double frame[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double P[9];
  size_t bad = 0;
  int rc = s->law->stress(s->law_cfg, 1, F, frame, P, NULL, &bad);
  if (rc != CSPH_OK || !isfinite(P[0] + P[4] + P[8]))
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "the wall's law gives no stress at the stretch lam = %g (a "
                           "displacement of %g m): the sphere has collapsed or burst; lower the "
                           "loads or stiffen the law",
                           lam, (lam - 1) * s->c.radius);
  *dwdl = P[0] + P[4] - 2 / (lam * lam * lam) * P[8];
  return CSPH_OK;
}

/* The volume-weighted mean sarcomere stress at time t for the stretch lam and its rate: the
   sarcomere's implicit step from its committed state (nothing changes in it). */
static int active_mean(csph_ctx *ctx, state *s, double t, double lam, double lam_rate,
                       double *sigma) {
  *sigma = 0;
  if (s->act == NULL) {
    if (s->sigma_field == NULL) return CSPH_OK;
    double sv = 0; /* a provider without a state: its field after its last step */
    for (csph_index i = 0; i < s->n; i++) sv += s->V[i] * s->sigma_field[i];
    CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &sv, 1));
    *sigma = sv / s->volume_total;
    return CSPH_OK;
  }
  double e = 0.5 * (lam * lam - 1), er = lam * lam_rate;
  for (csph_index i = 0; i < s->n; i++) s->e1d[i] = e, s->erate[i] = er;
  CSPH_TRY(
      s->act->implicit(s->active.ctx, s->active.state, t, s->n, s->e1d, s->erate, s->sig, NULL));
  double sv = 0;
  for (csph_index i = 0; i < s->n; i++) sv += s->V[i] * s->sig[i];
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &sv, 1));
  *sigma = sv / s->volume_total;
  return CSPH_OK;
}

/* The pressure of the circulation at (t, V, Q), less the volume mode's damping while it is
   stiff; dpdV and dpdQ may be NULL. */
static int pressure(csph_ctx *ctx, state *s, double t, double V, double Q, double lam, double *p,
                    double *dpdV, double *dpdQ) {
  double dV = 0, dQ = 0;
  *p = s->g_pressure ? *s->g_pressure : 0;
  if (s->provider.iface) {
    const csph_pressure_fn *fn = s->provider.iface;
    CSPH_TRY(fn->pressure(s->provider.ctx, s->provider.state, s->name, t, V, Q, p, &dV, &dQ));
    *p -= volume_damping(s, lam, dV) * Q;
  }
  if (dpdV) *dpdV = dV;
  if (dpdQ) *dpdQ = dQ;
  if (!isfinite(*p))
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "the pressure provider %s returned %g at V = %g m^3, Q = %g m^3/s",
                           s->provider.name ? s->provider.name : "(none)", *p, V, Q);
  return CSPH_OK;
}

/* The wall's acceleration at time t for (y, v). */
static int accel(csph_ctx *ctx, state *s, double t, double y, double v, double *a) {
  const double R0 = s->c.radius, d0 = s->c.thickness;
  double lam = 1 + y / R0, lr = v / R0;
  if (!(lam > 0.05 && lam < 20)) {
    double tt;
    int64_t step;
    ctx->api->clock(ctx, &tt, &step);
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "at t = %g s (step %lld) the sphere's stretch is lam = %g: it has "
                           "collapsed or burst; check the circulation's pressures and the "
                           "sarcomere's sigma0, or lower cfl",
                           t, (long long)step, lam);
  }
  double dwdl, sig, p;
  CSPH_TRY(passive(ctx, s, lam, &dwdl));
  CSPH_TRY(active_mean(ctx, s, t, lam, lr, &sig));
  double Sigma = dwdl / lam + s->c.eta * (2 * lam + 4 * pow(lam, -11)) * lr + sig;
  double V = cavity_volume(s, lam), Q = cavity_flow(s, lam, v);
  CSPH_TRY(pressure(ctx, s, t, V, Q, lam, &p, NULL, NULL));
  *a = (p * lam * lam - d0 / R0 * lam * Sigma) / (s->c.density * d0);
  s->p_last = p;
  s->sigma_last = sig;
  s->evaluated = 1;
  return CSPH_OK;
}

static int publish(csph_ctx *ctx, state *s) {
  const double R0 = s->c.radius, lam = 1 + s->y / R0;
  *s->g_volume = cavity_volume(s, lam);
  *s->g_flow = cavity_flow(s, lam, s->v);
  if (s->g_stretch) *s->g_stretch = lam;
  const double *c = s->c.centre, grow = R0 * R0 * R0 * (lam * lam * lam - 1);
  for (csph_index i = 0; i < s->n; i++) {
    const double *X = s->X + 3 * i;
    double d[3] = {X[0] - c[0], X[1] - c[1], X[2] - c[2]}, R = csph_v3_norm(d);
    double r3 = R * R * R + grow, f = R > 0 && r3 > 0 ? cbrt(r3) / R : lam;
    for (int q = 0; q < 3; q++) s->x[3 * i + q] = c[q] + f * d[q];
    if (s->J) s->J[i] = 1;
    if (s->efib) s->efib[i] = 0.5 * (lam * lam - 1);
  }
  s->lam_min = fmin(s->lam_min, lam);
  s->lam_max = fmax(s->lam_max, lam);
  (void)ctx;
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
  csph_sub_view law;
  CSPH_TRY(ctx->api->sub_open(ctx, s->c.law, CSPH_LAW_IFACE, CSPH_LAW_IFACE_VERSION, &law));
  s->law = law.iface;
  s->law_cfg = law.config;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  csph_particles parts;
  CSPH_TRY(ctx->api->particles(ctx, &parts));
  s->n = parts.n_owned;
  int rc = CSPH_OK;
  s->X = csph_field_data(ctx, "X", 0, &rc);
  s->V = csph_field_data(ctx, "volume", 0, &rc);
  s->sigma_field = csph_field_data(ctx, "sigma_1D", 0, &rc);
  s->x = csph_field_data(ctx, "x", 1, &rc);
  s->J = csph_field_data(ctx, "J", 1, &rc);
  s->efib = csph_field_data(ctx, "e_fibre", 1, &rc);
  s->g_volume = csph_field_data(ctx, "{instance}.volume", 1, &rc);
  s->g_flow = csph_field_data(ctx, "{instance}.flow", 1, &rc);
  s->g_stretch = csph_field_data(ctx, "{instance}.stretch", 1, &rc);
  s->g_pressure = csph_field_data(ctx, "{instance}.pressure", 0, &rc);
  s->g_phase = csph_field_data(ctx, "{instance}.phase", 0, &rc);
  s->g_beat = csph_field_data(ctx, "{instance}.beat", 0, &rc);
  if (rc != CSPH_OK) return rc;
  if (s->c.thickness >= 10 * s->c.radius)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "thickness %g m against radius %g m: the thin-wall sphere needs a "
                           "wall thinner than ten radii",
                           s->c.thickness, s->c.radius);
  CSPH_TRY(ctx->api->provider(ctx, "{instance}.pressure", CSPH_PRESSURE_IFACE,
                              CSPH_PRESSURE_IFACE_VERSION, &s->provider));
  if (s->sigma_field) {
    CSPH_TRY(ctx->api->provider(ctx, "sigma_1D", CSPH_ACTIVE_IFACE, CSPH_ACTIVE_IFACE_VERSION,
                                &s->active));
    s->act = s->active.iface;
  }
  s->e1d = calloc((size_t)(s->n ? s->n : 1), sizeof(double));
  s->erate = calloc((size_t)(s->n ? s->n : 1), sizeof(double));
  s->sig = calloc((size_t)(s->n ? s->n : 1), sizeof(double));
  if (!s->e1d || !s->erate || !s->sig) return CSPH_ERR_NOMEM;
  s->volume_total = 0;
  for (csph_index i = 0; i < s->n; i++) s->volume_total += s->V[i];
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &s->volume_total, 1));
  if (s->sigma_field && !(s->volume_total > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the particles' volumes sum to %g m^3: the mean active stress needs "
                           "positive volumes",
                           s->volume_total);
  s->lam_min = INFINITY;
  s->lam_max = -INFINITY;
  CSPH_TRY(publish(ctx, s));
  if (s->g_phase && s->g_beat)
    beat_init(&s->beat, 1, (long)*s->g_beat, s->g_pressure ? *s->g_pressure : 0);
  return CSPH_OK;
}

/* RK4's stable step over the wall's fastest rate at time t: its oscillation against the law's,
   the active tension's and the cavity's stiffness, and its damping. */
static int wall_step(csph_ctx *ctx, state *s, double t, double *dt, double *a_y, double *a_v) {
  const double R0 = s->c.radius, d0 = s->c.thickness, m = s->c.density * d0;
  double lam = 1 + s->y / R0, h = 1e-6 * lam;
  double w1, w2, sig, p, dpdV, dpdQ;
  CSPH_TRY(passive(ctx, s, lam + h, &w1));
  CSPH_TRY(passive(ctx, s, lam - h, &w2));
  /* the active tension of the last evaluation: a step's bound needs no more */
  if (s->evaluated)
    sig = s->sigma_last;
  else
    CSPH_TRY(active_mean(ctx, s, t, lam, s->v / R0, &sig));
  double V = cavity_volume(s, lam), Q = cavity_flow(s, lam, s->v);
  CSPH_TRY(pressure(ctx, s, t, V, Q, lam, &p, &dpdV, &dpdQ));
  /* k = d/dy [(d0/R0) lam Sigma - p lam^2] per unit area; the active part as a string under
     the tension sigma (its own stiffness is the sarcomere's, which its implicit step bears) */
  double k_wall = d0 / (R0 * R0) * ((w1 - w2) / (2 * h) + fabs(sig));
  double mob = mobility(s, lam);
  double k_p = -dpdV * mob * m + fabs(2 * p * lam / R0);
  double omega = sqrt(fmax(k_wall + k_p, 0) / m);
  double rate_v = s->c.eta * (2 * lam + 4 * pow(lam, -11)) * d0 / (R0 * R0) / m;
  double rate_q = (fabs(dpdQ) + volume_damping(s, lam, dpdV)) * mob;
  double rate = fmax(omega, rate_v + rate_q);
  *dt = rate > 0 ? s->c.cfl * 2.8 / rate : INFINITY;
  if (a_y) *a_y = -(k_wall + k_p) / m; /* the acceleration's derivatives, for Newton */
  if (a_v) *a_v = -(rate_v + rate_q);
  return CSPH_OK;
}

/* Advice only (the sphere sub-steps, or steps implicitly): RK4's step at rest. */
static int stable_dt(csph_ctx *ctx, void *st, double *dt) {
  state *s = st;
  double t;
  int64_t step;
  CSPH_TRY(ctx->api->clock(ctx, &t, &step));
  return wall_step(ctx, s, t, dt, NULL, NULL);
}

/* One RK4 step of the wall from t by h, then the sarcomere's own implicit step to t + h at
   the final strain. */
static int rk4(csph_ctx *ctx, state *s, double t, double h) {
  double y0 = s->y, v0 = s->v, k1 = 0, k2 = 0, k3 = 0, k4 = 0;
  CSPH_TRY(accel(ctx, s, t, y0, v0, &k1));
  double v2 = v0 + h / 2 * k1;
  CSPH_TRY(accel(ctx, s, t + h / 2, y0 + h / 2 * v0, v2, &k2));
  double v3 = v0 + h / 2 * k2;
  CSPH_TRY(accel(ctx, s, t + h / 2, y0 + h / 2 * v2, v3, &k3));
  double v4 = v0 + h * k3;
  CSPH_TRY(accel(ctx, s, t + h, y0 + h * v3, v4, &k4));
  s->y = y0 + h / 6 * (v0 + 2 * v2 + 2 * v3 + v4);
  s->v = v0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  if (s->act) {
    const double R0 = s->c.radius, lam = 1 + s->y / R0;
    double e = 0.5 * (lam * lam - 1), er = lam * s->v / R0;
    for (csph_index i = 0; i < s->n; i++) s->e1d[i] = e, s->erate[i] = er;
    CSPH_TRY(s->act->commit(s->active.ctx, s->active.state, t + h, s->n, s->e1d, s->erate, NULL));
  }
  return CSPH_OK;
}

/* One BDF2 step of the wall from t by h (backward Euler on the first step): the position y1
   solves G(y1) = v1 - (4/3 v0 - 1/3 v_-1) - 2/3 h a(t + h, y1, v1) = 0 with
   v1 = 3 / (2h) (y1 - 4/3 y0 + 1/3 y_-1), by Newton on the derivatives of wall_step; each
   evaluation of a takes the sarcomere's implicit step to t + h at that strain, and the
   circulation's pressure at that volume and flow. L-stable: the shut cavity's stiffness
   limits nothing, and its unresolved ringing is damped. */
static int bdf2(csph_ctx *ctx, state *s, double t, double h) {
  double a_y, a_v, dt_rk;
  CSPH_TRY(wall_step(ctx, s, t, &dt_rk, &a_y, &a_v));
  int first = !s->have_prev;
  double cy = first ? 1 : 2.0 / 3.0, by = first ? s->y : (4 * s->y - s->y_prev) / 3;
  double bv = first ? s->v : (4 * s->v - s->v_prev) / 3;
  /* v1 = (y1 - by) / (cy h); G(y1) = v1 - bv - cy h a rises with y1 (the wall resists). A
     Newton step on the derivatives at the step's start, then secant steps inside a bracket of
     the root (the valve law's slopes change where a valve opens), bisection where a secant
     step would leave it. */
  double y1 = first ? s->y + h * s->v : 2 * s->y - s->y_prev, v1 = 0, a = 0;
  double dG = 1 / (cy * h) - cy * h * (a_y + a_v / (cy * h));
  double lo = -INFINITY, hi = INFINITY, y_old = NAN, G_old = NAN;
  int it;
  for (it = 0; it < 60; it++) {
    v1 = (y1 - by) / (cy * h);
    CSPH_TRY(accel(ctx, s, t + h, y1, v1, &a));
    double G = v1 - bv - cy * h * a;
    if (G == 0) break;
    if (G > 0)
      hi = fmin(hi, y1);
    else
      lo = fmax(lo, y1);
    if (it > 0 && G != G_old && y1 != y_old) {
      double sec = (G - G_old) / (y1 - y_old);
      if (sec > 0) dG = sec;
    }
    double next = y1 - G / dG;
    if (!(next > lo && next < hi) && isfinite(lo) && isfinite(hi)) next = 0.5 * (lo + hi);
    y_old = y1, G_old = G;
    if (fabs(next - y1) < 1e-11 * s->c.radius)
      break; /* keep the evaluated y1: the sarcomere
                 commits the step it just took */
    y1 = next;
  }
  s->newton_total += it + 1;
  if (it == 60)
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "at t = %g s the wall's implicit step did not converge in 60 "
                           "iterations (stretch %g): lower time.dt, or use integrator: rk4",
                           t, 1 + y1 / s->c.radius);
  s->newton_max = s->newton_max > it + 1 ? s->newton_max : it + 1;
  v1 = (y1 - by) / (cy * h);
  s->y_prev = s->y, s->v_prev = s->v, s->have_prev = 1;
  s->bdf_steps++;
  s->y = y1, s->v = v1;
  if (s->act) {
    const double R0 = s->c.radius, lam = 1 + s->y / R0;
    double e = 0.5 * (lam * lam - 1), er = lam * s->v / R0;
    for (csph_index i = 0; i < s->n; i++) s->e1d[i] = e, s->erate[i] = er;
    CSPH_TRY(s->act->commit(s->active.ctx, s->active.state, t + h, s->n, s->e1d, s->erate, NULL));
  }
  return CSPH_OK;
}

/* The kernel's step: one BDF2 step, or as many RK4 sub-steps as the wall's limit at its start
   asks (the circulation's valves switch between kernel steps, and with them the limit). */
static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  int64_t nk = 1;
  if (s->c.integrator == S0_BDF2) {
    CSPH_TRY(bdf2(ctx, s, t, dt));
  } else {
    double h;
    CSPH_TRY(wall_step(ctx, s, t, &h, NULL, NULL));
    double n = ceil(dt / h - 1e-9);
    if (!(n <= 1e6))
      return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                             "at t = %g s the wall's stable step %g s would need %.3g sub-steps "
                             "of the kernel's %g s: the cavity is far too stiff (raise the "
                             "circulation's isovolumic_compliance, or use integrator: bdf2)",
                             t, h, n, dt);
    nk = n < 1 ? 1 : (int64_t)n;
    for (int64_t k = 0; k < nk; k++) CSPH_TRY(rk4(ctx, s, t + dt * (double)k / nk, dt / nk));
  }
  s->substeps_max = s->substeps_max > nk ? s->substeps_max : nk;
  s->dt_last = dt / nk;
  CSPH_TRY(publish(ctx, s));
  if (s->g_phase && s->g_beat) { /* the valves' phase as the circulation last published it */
    double V = *s->g_volume, Q = *s->g_flow, p = s->p_last;
    if (s->provider.iface) {
      const csph_pressure_fn *fn = s->provider.iface;
      CSPH_TRY(
          fn->pressure(s->provider.ctx, s->provider.state, s->name, t + dt, V, Q, &p, NULL, NULL));
    }
    int phase = (int)*s->g_phase;
    beat_record(&s->beat, (long)*s->g_beat, dt, V, p, phase == 0, phase == 2);
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "volume", *s->g_volume));
  CSPH_TRY(api->metric(ctx, "volume_reference", cavity_volume(s, 1)));
  CSPH_TRY(api->metric(ctx, "pressure", s->p_last));
  CSPH_TRY(api->metric(ctx, "active_stress", s->sigma_last));
  CSPH_TRY(api->metric(ctx, "stretch_min", s->lam_min));
  CSPH_TRY(api->metric(ctx, "stretch_max", s->lam_max));
  if (s->c.integrator == S0_RK4) {
    CSPH_TRY(api->metric(ctx, "substeps_max", (double)s->substeps_max));
    CSPH_TRY(api->metric(ctx, "substep_last", s->dt_last));
  } else {
    CSPH_TRY(api->metric(ctx, "newton_max", (double)s->newton_max));
    if (s->bdf_steps > 0)
      CSPH_TRY(api->metric(ctx, "newton_mean", (double)s->newton_total / (double)s->bdf_steps));
  }
  if (s->g_phase && s->g_beat) {
    if (s->beat.complete > 1) CSPH_TRY(api->metric(ctx, "cycle_change", s->beat.cycle_change));
    CSPH_TRY(beat_metrics(ctx, &s->beat, NULL));
  }
  return CSPH_OK;
}

static void destroy(void *st) {
  state *s = st;
  if (s == NULL) return;
  free(s->e1d);
  free(s->erate);
  free(s->sig);
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/sphere0d",
    .kind = CSPH_KIND_MECH,
    .summary = "The reduced 0D ventricle (Caruel et al. 2014): a thick incompressible sphere "
               "with the scene's law, sarcomere and circulation",
    .version = "1.0",
    .flags = CSPH_PLUGIN_SUBSTEPS,
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .stable_dt = stable_dt,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
