/*
 * circulation/windkessel: the thesis' circulation for one cavity (MODEL.md section 5; thesis
 * eq. 4.16-4.17): a valve law between the ventricle, an atrial pressure curve and the
 * arteries, and a four-element Windkessel for the arteries (L_ar = 0: the three-element
 * Westerhof model).
 *
 *   outflow q = -dV/dt of the cavity;
 *   valve law:   q = K_at (p_v - p_at)                         p_v <= p_at   (filling)
 *                q = K_p  (p_v - p_at)                         p_at < p_v <= p_ar (both shut)
 *                q = K_ar (p_v - p_ar) + K_p (p_ar - p_at)     p_v >= p_ar   (ejection);
 *   arteries:    p_ar = p_c + Z_c q_ao + L_ar dq_ao/dt,  C_ar dp_c/dt = q_ao - (p_c - p_ve) / R_p,
 *                fed only by the aortic flow q_ao = K_ar (p_v - p_ar) while ejecting, so that
 *                p_ar is continuous when the valve opens (eliminating p_ar:
 *                q_ao = (q - K_p (p_c - p_at)) / (1 + K_p Z_c));
 *   atria:       p_at(t) = atrial_low + (atrial_high - atrial_low) (1 - cos(2 pi s / D)) / 2 for
 *                s in [0, D], s the time since the atrial contraction began, which is
 *                av_delay before each ventricular activation (ventricular_onset + k period).
 *
 * The phase and beat fields let the cavity report its beat metrics (lv.edv, lv.ejection, ...).
 *
 * Shut valves. Read literally, the shut branch makes p_v = p_at + q / K_p: a damper of
 * 1/K_p = 2e10 Pa s/m^3 on the wall, whose rate (dp/dQ times the wall's mobility, 1e7-1e8 1/s)
 * no explicit step survives. Here the blood in the shut cavity has a small compliance
 * C = isovolumic_compliance (blood's own bulk modulus gives about 5e-14 m^3/Pa for 100 mL; the
 * default 1e-12 is 1e-4 of the wall's own compliance):
 *   C dp_v/dt = q - K_p (p_v - p_at),
 * which is the thesis' law for changes slower than C / K_p (20 ms at the defaults, while the
 * wall holds the pressure) and a stiff spring (dp/dV = -1/C) for faster ones, stable at the
 * mechanics' step (at 3 mm spacing in a human LV, 2 / sqrt(M / C) = 22 us); C -> 0 is the
 * thesis. Within a step the shut pressure is bounded by what the valve that would open
 * allows. The aortic valve opens when p_v reaches p_ar while the wall still contracts (the
 * volume the wall displaced while shut, beyond the leak, then goes on into the arteries), and
 * shuts when the aortic flow reverses; the mitral valve opens when p_v falls to p_at while the
 * wall relaxes, and shuts when the filling flow reverses. These switches happen between steps,
 * so a step's stages all see one branch; p_v is continuous across each. They read the pressure
 * the wall carried (the cavity's wall_pressure: coupled implicitly, the mechanics' solve's),
 * since the flow of a wall that a shut valve's pressure holds is round-off around zero.
 *
 * Coupling: the cavity asks p(t, V, Q) at every stage (csph_pressure) with dp/dQ (the open
 * branch's resistance) and dp/dV (-1/C while shut), from which the mechanics bounds its step;
 * the Windkessel's own state p_c is advanced in its step with the mean outflow of the step
 * (-delta V / dt, so that the volume that left the cavity is the volume that entered the
 * arteries), exactly for a constant inflow over the step. Between steps a stage sees p_c moved
 * on by the same rule.
 * Parameters are in SI; the defaults are human-sized (R_p 1 mmHg s/mL, Z_c 0.05 mmHg s/mL,
 * C_ar 1.5 mL/mmHg: tau = R_p C_ar = 1.5 s).
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/valves.h"

typedef struct cfg {
  const char *cavity;
  double period, onset, av_delay, atrial_duration, p_at_low, p_at_high;
  double K_at, K_p, K_ar, C_iso;
  double R_p, Z_c, C_ar, L_ar, p_ve, p_ar0;
} cfg;

#define CONDUCTANCE "m^3/(Pa*s)"
static const csph_param params[] = {
    CSPH_PARAM_STRING_F("cavity", cfg, cavity, NULL,
                        "The cavity instance (mech/cavity) whose pressure this is, e.g. lv.",
                        CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL_F("period", cfg, period, "0.8 s", "s", 0, INFINITY, "The beat's period.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("ventricular_onset", cfg, onset, "0.1 s", "s", 0, INFINITY,
                    "The ventricles' activation in the first beat (then every period): give the "
                    "EP's stimulus or the sarcomere's onset the same time."),
    CSPH_PARAM_REAL("av_delay", cfg, av_delay, "0.1 s", "s", 0, INFINITY,
                    "The atria contract this long before each ventricular activation (thesis "
                    "canine: 0.096 s; range 0.02-0.05 s in its Table 6.1)."),
    CSPH_PARAM_REAL_F("atrial_duration", cfg, atrial_duration, "0.19 s", "s", 0, INFINITY,
                      "Duration of the atrial contraction's pressure bump.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("atrial_low", cfg, p_at_low, "500 Pa", "Pa", 0, INFINITY,
                    "Atrial pressure at rest (the thesis' lower atrial pressure, 100-750 Pa)."),
    CSPH_PARAM_REAL("atrial_high", cfg, p_at_high, "1250 Pa", "Pa", 0, INFINITY,
                    "Peak atrial pressure of the atrial contraction."),
    CSPH_PARAM_REAL_F("K_at", cfg, K_at, "6e-7 m^3/(Pa*s)", CONDUCTANCE, 0, INFINITY,
                      "Conductance of the open atrioventricular valve (filling).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("K_p", cfg, K_p, "5e-11 m^3/(Pa*s)", CONDUCTANCE, 0, INFINITY,
                      "Leak conductance while both valves are shut; K_p << K_at, K_ar keeps the "
                      "isovolumetric phases nearly isovolumetric.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("isovolumic_compliance", cfg, C_iso, "1e-12 m^3/Pa", "m^3/Pa", 0, INFINITY,
                      "Compliance of the blood in the cavity while both valves are shut: "
                      "1e-12 lets the volume change by 0.013 mL per 100 mmHg, 1e-4 of a human "
                      "EDV. Smaller is stiffer: a mechanics that couples the cavity explicitly "
                      "(rk4) shortens its step if it must (its metric stable_step_bc_min); "
                      "Verlet's implicit coupling, the default, holds at any compliance.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("K_ar", cfg, K_ar, "1e-6 m^3/(Pa*s)", CONDUCTANCE, 0, INFINITY,
                      "Conductance of the open aortic valve (1e-7, the value of other "
                      "implementations, leaves a stenotic 25 mmHg gradient: MODEL.md).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("R_p", cfg, R_p, "1.3332e8 Pa*s/m^3", "Pa*s/m^3", 0, INFINITY,
                      "Peripheral resistance (thesis range 3e7-3e8; canine 3.1e8).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("Z_c", cfg, Z_c, "6.666e6 Pa*s/m^3", "Pa*s/m^3", 0, INFINITY,
                    "Characteristic impedance of the aorta (thesis range 1e6-1e7)."),
    CSPH_PARAM_REAL_F("C_ar", cfg, C_ar, "1.125e-8 m^3/Pa", "m^3/Pa", 0, INFINITY,
                      "Arterial compliance (R_p C_ar: 0.4-2 s in the thesis).", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("L_ar", cfg, L_ar, "0 Pa*s^2/m^3", "Pa*s^2/m^3", 0, INFINITY,
                    "Arterial inertance, in series with Z_c; 0: the three-element model."),
    CSPH_PARAM_REAL("p_ve", cfg, p_ve, "1 kPa", "Pa", 0, INFINITY,
                    "Pressure the arteries drain to through R_p (venous; MODEL.md reads the "
                    "thesis' lower aortic pressure as this)."),
    CSPH_PARAM_REAL("p_ar0", cfg, p_ar0, "10.666 kPa", "Pa", 0, INFINITY,
                    "Initial arterial pressure (80 mmHg)."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{cavity}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Pressure in the cavity from the valve law, at the end of each step."},
    {"{instance}.p_ar", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Arterial pressure, at the end of each step."},
    {"{instance}.p_at", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Atrial pressure, at the end of each step."},
    {"{instance}.q_ao", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s",
     "Aortic flow, the mean of the last step."},
    {"{cavity}.phase", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "The cavity's phase from its valves at the end of each step: 0 filling, 1 isovolumetric "
     "contraction, 2 ejection, 3 isovolumetric relaxation (the cavity's beat metrics)."},
    {"{cavity}.beat", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "The beat in progress: cycles begin with each atrial contraction, av_delay before "
     "each ventricular_onset."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"{cavity}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "The cavity's volume."},
    {"{cavity}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s", "The cavity's dV/dt."},
    {"{cavity}.wall_pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "The pressure the cavity's wall carried at the step's end, on which the valves switch "
     "(absent: the valve law's at the cavity's volume and flow).",
     CSPH_FF_OPTIONAL},
    {NULL},
};

typedef struct state {
  cfg c;
  const char *cavity;
  const double *V, *Q, *wall_pressure;
  double *p_v, *p_ar, *p_at, *q_ao, *phase, *beat;
  double t_n, pc, qao_n, qdot_n, V_n; /* the state at the last step's end */
  int branch_n;                        /* its valve branch (VALVES_*) */
  double pv_n;                         /* its ventricular pressure */
  double V_shut, leaked; /* shut: the volume when the valves shut, the leak since then */
  double p_ar_min, p_ar_max;
  int ejected; /* the aortic valve opened in this beat: shut valves are then relaxation */
} state;

static double atrial_pressure(const cfg *c, double t) {
  double s = fmod(t - (c->onset - c->av_delay), c->period);
  if (s < 0) s += c->period;
  double bump = s < c->atrial_duration ? 0.5 * (1 - cos(2 * CSPH_PI * s / c->atrial_duration)) : 0;
  return c->p_at_low + (c->p_at_high - c->p_at_low) * bump;
}

/* The valve law's result: the ventricle's pressure, its derivatives in the outflow q and in V,
   the aortic flow, the arterial and atrial pressures, and the branch (VALVES_*). */
typedef struct valve {
  double p_v, dpdq, dpdV, q_ao, p_ar, p_at;
  int branch;
} valve;

/* The shut branch at h after the last step, for the volume change dV since then: the
   exact solution of C dp/dt = -dV/dt - K_p (p - p_at) for a constant flow over h. */
static double shut_pressure(const cfg *c, double pv_n, double p_at, double h, double dV,
                            double *dpdV) {
  double x = c->K_p / c->C_iso * h, decay = exp(-x), phi = x > 1e-8 ? -expm1(-x) / x : 1 - x / 2;
  if (dpdV) *dpdV = -phi / c->C_iso;
  return p_at + (pv_n - p_at) * decay - dV / c->C_iso * phi;
}

/* The valve law in `branch` for outflow q at time t with the arterial state pc (and, with L_ar,
   the rate of the aortic flow qdot); the shut branch needs the pressure at the last step's end
   pv_n, the time since it h and the volume change since it dV. */
static valve valve_law(const cfg *c, int branch, double t, double q, double pc, double qdot,
                       double pv_n, double h, double dV) {
  valve v = {.branch = branch, .p_ar = pc};
  v.p_at = atrial_pressure(c, t);
  if (branch == VALVES_FILLING) {
    v.p_v = v.p_at + q / c->K_at;
    v.dpdq = 1 / c->K_at;
  } else if (branch == VALVES_SHUT) {
    double shut = shut_pressure(c, pv_n, v.p_at, h, dV, &v.dpdV), filling = v.p_at + q / c->K_at;
    valve ejecting = valve_law(c, VALVES_EJECTING, t, q, pc, qdot, 0, 0, 0);
    v.p_v = valves_shut_bounded(shut, v.p_at, pc, -q, filling, ejecting.p_v);
    if (v.p_v != shut) { /* held by the valve that would open: its law's derivatives */
      v.dpdV = 0;
      v.dpdq = v.p_v == filling ? 1 / c->K_at : ejecting.dpdq;
    }
  } else {
    double g = 1 + c->K_p * c->Z_c, q_leak = c->K_p * (pc - v.p_at);
    v.q_ao = (q - q_leak) / g;
    v.p_ar = pc + c->Z_c * v.q_ao + c->L_ar * qdot;
    v.p_v = v.p_ar + v.q_ao / c->K_ar;
    v.dpdq = (c->Z_c + 1 / c->K_ar) / g;
  }
  return v;
}

/* p_c moved on over h with a constant aortic inflow q_ao (exact). */
static double pc_after(const cfg *c, double pc, double q_ao, double h) {
  double tau = c->R_p * c->C_ar, target = c->p_ve + c->R_p * q_ao;
  return target + (pc - target) * exp(-h / tau);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->c = *(const cfg *)config;
  s->cavity = s->c.cavity;
  const cfg *c = &s->c;
  if (c->atrial_duration > c->period)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "atrial_duration %g s exceeds the period %g s", c->atrial_duration,
                           c->period);
  if (c->p_at_high < c->p_at_low)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "atrial_high (%g Pa) is below atrial_low (%g Pa)",
                           c->p_at_high, c->p_at_low);
  if (!(c->K_p < c->K_at && c->K_p < c->K_ar))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "K_p = %g must be below K_at = %g and K_ar = %g (the shut valves' leak)",
                           c->K_p, c->K_at, c->K_ar);
  return CSPH_OK;
}

/* The fields after a step ending at t, in the branch the valves are in now. */
static void publish(state *s, double t, double p_ar) {
  /* the cycle begins with the atrial contraction */
  double beat = floor((t - (s->c.onset - s->c.av_delay)) / s->c.period + 1e-9);
  if (beat != *s->beat) s->ejected = 0;
  if (s->branch_n == VALVES_EJECTING) s->ejected = 1;
  *s->p_v = s->pv_n;
  *s->p_ar = p_ar;
  *s->p_at = atrial_pressure(&s->c, t);
  *s->beat = beat;
  *s->phase = valves_phase(s->branch_n, s->ejected);
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  s->V = csph_field_data(ctx, "{cavity}.volume", 0, &rc);
  s->Q = csph_field_data(ctx, "{cavity}.flow", 0, &rc);
  s->wall_pressure = csph_field_data(ctx, "{cavity}.wall_pressure", 0, &rc);
  s->p_v = csph_field_data(ctx, "{cavity}.pressure", 1, &rc);
  s->p_ar = csph_field_data(ctx, "{instance}.p_ar", 1, &rc);
  s->p_at = csph_field_data(ctx, "{instance}.p_at", 1, &rc);
  s->q_ao = csph_field_data(ctx, "{instance}.q_ao", 1, &rc);
  s->phase = csph_field_data(ctx, "{cavity}.phase", 1, &rc);
  s->beat = csph_field_data(ctx, "{cavity}.beat", 1, &rc);
  if (rc != CSPH_OK) return rc;
  /* The run starts at rest, filling: the mitral valve open at the atrial pressure. */
  s->pc = s->c.p_ar0;
  s->V_n = *s->V;
  s->t_n = 0;
  s->branch_n = VALVES_FILLING;
  s->pv_n = atrial_pressure(&s->c, 0);
  if (!(s->pv_n < s->pc))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "p_ar0 = %g Pa must exceed the atrial pressure %g Pa at t = 0: the "
                           "arteries start above the atrium",
                           s->pc, s->pv_n);
  *s->q_ao = 0;
  *s->beat = floor(-(s->c.onset - s->c.av_delay) / s->c.period + 1e-9);
  publish(s, 0, s->pc);
  s->p_ar_min = s->p_ar_max = *s->p_ar;
  return CSPH_OK;
}

/* The valve law at time t after the last step, in its branch, for outflow q and volume V:
   p_c moved on to t by the inflow the branch implies. */
static valve evaluate(const state *s, double t, double q, double V) {
  const cfg *c = &s->c;
  double h = t - s->t_n, dV = V - s->V_n, qdot = s->qdot_n;
  double q_ao = 0;
  if (s->branch_n == VALVES_EJECTING) {
    q_ao = valve_law(c, VALVES_EJECTING, t, q, s->pc, qdot, 0, 0, 0).q_ao;
    if (c->L_ar > 0 && h > 1e-12) qdot = (q_ao - s->qao_n) / h;
  }
  double pc = h > 0 ? pc_after(c, s->pc, q_ao, h) : s->pc;
  return valve_law(c, s->branch_n, t, q, pc, qdot, s->pv_n, h, dV);
}

static int pressure(csph_ctx *ctx, void *st, const char *cavity, double t, double V, double Q,
                    double *p, double *dpdV, double *dpdQ) {
  const state *s = st;
  if (strcmp(cavity, s->cavity) != 0)
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "asked for cavity '%s', but it serves '%s'",
                           cavity, s->cavity);
  valve v = evaluate(s, t, -Q, V);
  *p = v.p_v;
  if (dpdV) *dpdV = v.dpdV;
  if (dpdQ) *dpdQ = -v.dpdq;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  const cfg *c = &s->c;
  double V = *s->V, q_mean = dt > 0 ? -(V - s->V_n) / dt : 0, q_now = -*s->Q;
  if (!(V > 0))
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "the cavity %s's volume is %g mL at t = %g s: the wall has collapsed; "
                           "hint: sigma0 too large for the afterload, or K_ar too small",
                           s->cavity, V * 1e6, t + dt);
  /* The arteries take the step's mean aortic flow, so that the volume that left the cavity is
     the volume that entered them. */
  double q_ao = 0, qdot = 0;
  if (s->branch_n == VALVES_EJECTING) {
    q_ao = valve_law(c, VALVES_EJECTING, t + dt, q_mean, s->pc, s->qdot_n, 0, 0, 0).q_ao;
    qdot = dt > 0 ? (q_ao - s->qao_n) / dt : 0;
  }
  double pc = pc_after(c, s->pc, q_ao, dt);
  valve v = valve_law(c, s->branch_n, t + dt, q_now, pc, c->L_ar > 0 ? qdot : 0, s->pv_n, dt,
                      V - s->V_n);
  /* The valves switch between steps, on the pressure the wall carried (the aortic flow's
     sign at that pressure: p_v - p_ar with p_ar at zero aortic flow, the inertance's
     included). */
  if (s->branch_n == VALVES_SHUT) s->leaked += c->K_p * (s->pv_n - v.p_at) * dt;
  double p_wall = s->wall_pressure ? *s->wall_pressure : v.p_v, outflow = v.q_ao;
  if (s->wall_pressure && s->branch_n == VALVES_EJECTING) /* of the aortic flow's sign */
    outflow = p_wall - pc + (c->L_ar > 0 && dt > 0 ? c->L_ar * s->qao_n / dt : 0);
  int branch = valves_next(s->branch_n, p_wall, v.p_at, pc, -q_now, outflow),
      stays = branch == s->branch_n;
  if (branch != s->branch_n && branch == VALVES_EJECTING) {
    /* The volume the wall displaced while shut (beyond the leak) goes on into the arteries. */
    pc += (s->V_shut - s->leaked - V) / c->C_ar;
    v = valve_law(c, branch, t + dt, q_now, pc, 0, 0, 0, 0); /* as the next step begins */
  } else if (branch != s->branch_n && branch == VALVES_FILLING) {
    v.p_v = v.p_at + q_now / c->K_at;
  } else if (branch != s->branch_n) { /* both shut */
    s->V_shut = V;
    s->leaked = 0;
  }
  s->pc = pc;
  s->qdot_n = c->L_ar > 0 && branch == VALVES_EJECTING ? qdot : 0;
  s->qao_n = q_ao;
  s->V_n = V;
  s->t_n = t + dt;
  s->pv_n = v.p_v;
  s->branch_n = branch;
  *s->q_ao = q_ao;
  publish(s, t + dt, s->branch_n == VALVES_EJECTING ? v.p_ar : pc);
  /* The field is the pressure the wall carried, where the valves stay: the law's value at the
     final state, which stays the shut spring's anchor (pv_n at V_n), magnifies the volume's
     round-off by 1 / (K_p dt) once the leak dominates the shut compliance. */
  if (s->wall_pressure && stays) *s->p_v = p_wall;
  if (!isfinite(*s->p_v) || !isfinite(s->pc))
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "the Windkessel's pressure is not finite at t = %g s (outflow %g "
                           "m^3/s); hint: check R_p, C_ar and the valve conductances",
                           t + dt, q_mean);
  s->p_ar_min = fmin(s->p_ar_min, *s->p_ar);
  s->p_ar_max = fmax(s->p_ar_max, *s->p_ar);
  return CSPH_OK;
}

/* The cavity reports its own beat metrics (lv.edv, ...) from the phase and beat fields. */
static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "p_ar", *s->p_ar));
  CSPH_TRY(api->metric(ctx, "p_ar_min", s->p_ar_min));
  CSPH_TRY(api->metric(ctx, "p_ar_max", s->p_ar_max));
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_pressure_fn fn = {pressure};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "circulation/windkessel",
    .kind = CSPH_KIND_CIRCULATION,
    .summary = "The thesis' circulation for one cavity: valve law, atrial pressure curve with "
               "the AV delay, and a four-element Windkessel",
    .version = "1.3",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .finalize = finalize,
    .destroy = destroy,
    .iface_name = CSPH_PRESSURE_IFACE,
    .iface_version = CSPH_PRESSURE_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
