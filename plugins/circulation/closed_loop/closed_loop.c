/*
 * circulation/closed_loop: the lumped closed-loop circulation of Regazzoni et al. 2022
 * (J. Comput. Phys. 457, 111083): four chambers (LA, LV, RA, RV), four valves, and the
 * systemic and pulmonary arteries and veins, each an R-C-L compartment.
 *
 *   chamber X:  p_X = (EB_X + EA_X e_X(t)) (V_X - V0_X),
 *               e(s) = (1 - cos(pi s / TC)) / 2 on [0, TC], (1 + cos(pi (s - TC) / TR)) / 2 on
 *               [TC, TC + TR], 0 after, with s = (t - tC) modulo the period;
 *   valve:      Q = (p_up - p_down) / R, R = R_min open (p_up > p_down), R_max closed, sharp or
 *               smoothed in log R over `valve_dp`;
 *   volumes:    dV_LA/dt = Q_VEN_PUL - Q_MV,  dV_LV/dt = Q_MV - Q_AV,
 *               dV_RA/dt = Q_VEN_SYS - Q_TV,  dV_RV/dt = Q_TV - Q_PV;
 *   arteries, veins (C dp/dt = inflow - outflow, L/R dQ/dt = -Q - (p_down - p_up)/R):
 *               C_AR_SYS dp_AR_SYS/dt = Q_AV - Q_AR_SYS,   C_VEN_SYS dp_VEN_SYS/dt = Q_AR_SYS - Q_VEN_SYS,
 *               C_AR_PUL dp_AR_PUL/dt = Q_PV - Q_AR_PUL,   C_VEN_PUL dp_VEN_PUL/dt = Q_AR_PUL - Q_VEN_PUL,
 *               L_AR_SYS dQ_AR_SYS/dt = -R_AR_SYS Q_AR_SYS - (p_VEN_SYS - p_AR_SYS),
 *               L_VEN_SYS dQ_VEN_SYS/dt = -R_VEN_SYS Q_VEN_SYS - (p_RA - p_VEN_SYS),
 *               and the same for the pulmonary side into the left atrium.
 * The stressed blood volume sum V_X + sum C p is a linear invariant of these equations, so the
 * classical RK4 the plug-in sub-steps with keeps it to round-off (`total_volume_drift`).
 * Every chamber is 0D here; coupling a chamber to a 3D cavity of the scene is the next step.
 * Defaults: the paper's values (mmHg, mL, s), converted to SI inside.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/beat.h"

enum { LA, LV, RA, RV, N_CHAMBERS };
/* state vector: the four chamber volumes, then the four compartment pressures, then the four
   compartment flows */
enum { V_LA, V_LV, V_RA, V_RV, P_AR_SYS, P_VEN_SYS, P_AR_PUL, P_VEN_PUL,
       Q_AR_SYS, Q_VEN_SYS, Q_AR_PUL, Q_VEN_PUL, N_STATE };
enum { MV, AV, TV, PV, N_VALVES };

typedef struct chamber_cfg {
  double EA, EB, TC, TR, tC, V0;
} chamber_cfg;

typedef struct circuit_cfg {
  double R_AR, C_AR, L_AR, R_VEN, C_VEN, L_VEN;
} circuit_cfg;

typedef struct cfg {
  double period;
  chamber_cfg ch[N_CHAMBERS];
  circuit_cfg sys, pul;
  double R_min, R_max, valve_dp;
  int smooth;
  double y0[N_STATE];
  double max_substep;
} cfg;

#define ELASTANCE "Pa/m^3"
#define CHAMBER_ROWS(X, x, ea, eb, tc, tr, tcs, v0)                                              \
  CSPH_PARAM_REAL(#X "_EA", cfg, ch[x].EA, ea, ELASTANCE, 0, INFINITY,                           \
                  "Active elastance of the " #X " (the amplitude of e(t))."),                    \
      CSPH_PARAM_REAL(#X "_EB", cfg, ch[x].EB, eb, ELASTANCE, 0, INFINITY,                       \
                      "Passive (baseline) elastance of the " #X "."),                            \
      CSPH_PARAM_REAL_F(#X "_TC", cfg, ch[x].TC, tc, "s", 0, INFINITY,                           \
                        "Duration of the " #X "'s contraction (e rises from 0 to 1).",           \
                        CSPH_PF_MIN_OPEN),                                                       \
      CSPH_PARAM_REAL_F(#X "_TR", cfg, ch[x].TR, tr, "s", 0, INFINITY,                           \
                        "Duration of the " #X "'s relaxation (e falls from 1 to 0).",            \
                        CSPH_PF_MIN_OPEN),                                                       \
      CSPH_PARAM_REAL(#X "_tC", cfg, ch[x].tC, tcs, "s", 0, INFINITY,                            \
                      "Time in the period when the " #X "'s contraction starts."),               \
      CSPH_PARAM_REAL(#X "_V0", cfg, ch[x].V0, v0, "m^3", 0, INFINITY,                           \
                      "Unstressed volume of the " #X ".")
#define CIRCUIT_ROWS(S, m, r, c, l, rv, cv, lv)                                                  \
  CSPH_PARAM_REAL_F(#S "_R_AR", cfg, m.R_AR, r, "Pa*s/m^3", 0, INFINITY,                          \
                    "Resistance of the " #S " arteries.", CSPH_PF_MIN_OPEN),                     \
      CSPH_PARAM_REAL_F(#S "_C_AR", cfg, m.C_AR, c, "m^3/Pa", 0, INFINITY,                        \
                        "Compliance of the " #S " arteries.", CSPH_PF_MIN_OPEN),                 \
      CSPH_PARAM_REAL_F(#S "_L_AR", cfg, m.L_AR, l, "Pa*s^2/m^3", 0, INFINITY,                    \
                        "Inertance of the " #S " arteries.", CSPH_PF_MIN_OPEN),                  \
      CSPH_PARAM_REAL_F(#S "_R_VEN", cfg, m.R_VEN, rv, "Pa*s/m^3", 0, INFINITY,                   \
                        "Resistance of the " #S " veins.", CSPH_PF_MIN_OPEN),                    \
      CSPH_PARAM_REAL_F(#S "_C_VEN", cfg, m.C_VEN, cv, "m^3/Pa", 0, INFINITY,                     \
                        "Compliance of the " #S " veins.", CSPH_PF_MIN_OPEN),                    \
      CSPH_PARAM_REAL_F(#S "_L_VEN", cfg, m.L_VEN, lv, "Pa*s^2/m^3", 0, INFINITY,                 \
                        "Inertance of the " #S " veins.", CSPH_PF_MIN_OPEN)
#define INIT_ROW(key, k, def, unit, what)                                                        \
  CSPH_PARAM_REAL(key, cfg, y0[k], def, unit, -INFINITY, INFINITY, "Initial " what ".")

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("period", cfg, period, "1 s", "s", 0, INFINITY,
                      "Heart period: every chamber's e(t) repeats with it.", CSPH_PF_MIN_OPEN),
    CHAMBER_ROWS(LA, LA, "0.07 mmHg/mL", "0.09 mmHg/mL", "0.17 s", "0.17 s", "0.8 s", "4 mL"),
    CHAMBER_ROWS(LV, LV, "2.75 mmHg/mL", "0.08 mmHg/mL", "0.34 s", "0.17 s", "0 s", "5 mL"),
    CHAMBER_ROWS(RA, RA, "0.06 mmHg/mL", "0.07 mmHg/mL", "0.17 s", "0.17 s", "0.8 s", "4 mL"),
    CHAMBER_ROWS(RV, RV, "0.55 mmHg/mL", "0.05 mmHg/mL", "0.34 s", "0.17 s", "0 s", "10 mL"),
    CIRCUIT_ROWS(sys, sys, "0.8 mmHg*s/mL", "1.2 mL/mmHg", "5e-3 mmHg*s^2/mL", "0.26 mmHg*s/mL",
                 "130 mL/mmHg", "5e-4 mmHg*s^2/mL"),
    CIRCUIT_ROWS(pul, pul, "0.1625 mmHg*s/mL", "10 mL/mmHg", "5e-4 mmHg*s^2/mL",
                 "0.1625 mmHg*s/mL", "16 mL/mmHg", "5e-4 mmHg*s^2/mL"),
    CSPH_PARAM_REAL_F("R_min", cfg, R_min, "0.0075 mmHg*s/mL", "Pa*s/m^3", 0, INFINITY,
                      "Resistance of an open valve (all four).", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("R_max", cfg, R_max, "75006.2 mmHg*s/mL", "Pa*s/m^3", 0, INFINITY,
                      "Resistance of a closed valve (all four).", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE("valves", cfg, smooth, "sharp", "sharp|smooth",
                      "sharp: R switches between R_min and R_max where the pressure difference "
                      "changes sign; smooth: log R goes over from one to the other across "
                      "valve_dp."),
    CSPH_PARAM_REAL_F("valve_dp", cfg, valve_dp, "0.1 mmHg", "Pa", 0, INFINITY,
                      "valves: smooth: the pressure difference over which log R changes "
                      "(a logistic in dp / valve_dp).",
                      CSPH_PF_MIN_OPEN),
    INIT_ROW("V_LA", V_LA, "65 mL", "m^3", "left atrial volume"),
    INIT_ROW("V_LV", V_LV, "120 mL", "m^3", "left ventricular volume"),
    INIT_ROW("V_RA", V_RA, "65 mL", "m^3", "right atrial volume"),
    INIT_ROW("V_RV", V_RV, "145 mL", "m^3", "right ventricular volume"),
    INIT_ROW("p_AR_SYS", P_AR_SYS, "80 mmHg", "Pa", "systemic arterial pressure"),
    INIT_ROW("p_VEN_SYS", P_VEN_SYS, "30 mmHg", "Pa", "systemic venous pressure"),
    INIT_ROW("p_AR_PUL", P_AR_PUL, "35 mmHg", "Pa", "pulmonary arterial pressure"),
    INIT_ROW("p_VEN_PUL", P_VEN_PUL, "24 mmHg", "Pa", "pulmonary venous pressure"),
    INIT_ROW("Q_AR_SYS", Q_AR_SYS, "0 mL/s", "m^3/s", "systemic arterial flow"),
    INIT_ROW("Q_VEN_SYS", Q_VEN_SYS, "0 mL/s", "m^3/s", "systemic venous flow"),
    INIT_ROW("Q_AR_PUL", Q_AR_PUL, "0 mL/s", "m^3/s", "pulmonary arterial flow"),
    INIT_ROW("Q_VEN_PUL", Q_VEN_PUL, "0 mL/s", "m^3/s", "pulmonary venous flow"),
    CSPH_PARAM_REAL_F("max_substep", cfg, max_substep, "0.25 ms", "s", 0, INFINITY,
                      "The RK4 sub-steps within a kernel step are at most this long (the "
                      "fastest time constant, R_min over the ventricular elastance, is about "
                      "2.5 ms with the defaults).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_END,
};

static const char *const chamber_name[N_CHAMBERS] = {"la", "lv", "ra", "rv"};

static const csph_field_spec provides[] = {
    {"{instance}.la.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "Left atrial volume."},
    {"{instance}.lv.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "Left ventricular volume."},
    {"{instance}.ra.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "Right atrial volume."},
    {"{instance}.rv.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "Right ventricular volume."},
    {"{instance}.la.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Left atrial pressure."},
    {"{instance}.lv.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Left ventricular pressure."},
    {"{instance}.ra.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Right atrial pressure."},
    {"{instance}.rv.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Right ventricular pressure."},
    {"{instance}.p_ar_sys", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Systemic arterial pressure."},
    {"{instance}.p_ven_sys", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Systemic venous pressure."},
    {"{instance}.p_ar_pul", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Pulmonary arterial pressure."},
    {"{instance}.p_ven_pul", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "Pulmonary venous pressure."},
    {"{instance}.total_volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3",
     "Stressed blood volume, sum V + sum C p: constant to round-off."},
    {NULL},
};
/* the provided fields in that order: 4 volumes, 4 chamber pressures, 4 compartments, total */
enum { N_FIELDS = 13 };

typedef struct state {
  cfg c;
  double y[N_STATE], total0, drift;
  double *out[N_FIELDS];
  beat_tracker beat[N_CHAMBERS];
} state;

static double activation(const chamber_cfg *ch, double period, double t) {
  double s = fmod(t - ch->tC, period);
  if (s < 0) s += period;
  if (s <= ch->TC) return 0.5 * (1 - cos(CSPH_PI * s / ch->TC));
  if (s <= ch->TC + ch->TR) return 0.5 * (1 + cos(CSPH_PI * (s - ch->TC) / ch->TR));
  return 0;
}

static double chamber_pressure(const cfg *c, int x, double t, double V) {
  const chamber_cfg *ch = &c->ch[x];
  return (ch->EB + ch->EA * activation(ch, c->period, t)) * (V - ch->V0);
}

static double valve_flow(const cfg *c, double up, double down) {
  double dp = up - down, R;
  if (!c->smooth) {
    R = dp > 0 ? c->R_min : c->R_max;
  } else { /* log R from log R_max (closed) to log R_min (open) across valve_dp */
    double open = 1 / (1 + exp(-dp / c->valve_dp));
    R = exp(log(c->R_max) + (log(c->R_min) - log(c->R_max)) * open);
  }
  return dp / R;
}

/* The chamber pressures and the valve flows of state y at time t. */
static void pressures_and_valves(const cfg *c, double t, const double *y, double *p, double *q) {
  for (int x = 0; x < N_CHAMBERS; x++) p[x] = chamber_pressure(c, x, t, y[V_LA + x]);
  q[MV] = valve_flow(c, p[LA], p[LV]);
  q[AV] = valve_flow(c, p[LV], y[P_AR_SYS]);
  q[TV] = valve_flow(c, p[RA], p[RV]);
  q[PV] = valve_flow(c, p[RV], y[P_AR_PUL]);
}

static void rhs(const cfg *c, double t, const double *y, double *dy) {
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(c, t, y, p, q);
  dy[V_LA] = y[Q_VEN_PUL] - q[MV];
  dy[V_LV] = q[MV] - q[AV];
  dy[V_RA] = y[Q_VEN_SYS] - q[TV];
  dy[V_RV] = q[TV] - q[PV];
  dy[P_AR_SYS] = (q[AV] - y[Q_AR_SYS]) / c->sys.C_AR;
  dy[P_VEN_SYS] = (y[Q_AR_SYS] - y[Q_VEN_SYS]) / c->sys.C_VEN;
  dy[P_AR_PUL] = (q[PV] - y[Q_AR_PUL]) / c->pul.C_AR;
  dy[P_VEN_PUL] = (y[Q_AR_PUL] - y[Q_VEN_PUL]) / c->pul.C_VEN;
  dy[Q_AR_SYS] = (y[P_AR_SYS] - y[P_VEN_SYS] - c->sys.R_AR * y[Q_AR_SYS]) / c->sys.L_AR;
  dy[Q_VEN_SYS] = (y[P_VEN_SYS] - p[RA] - c->sys.R_VEN * y[Q_VEN_SYS]) / c->sys.L_VEN;
  dy[Q_AR_PUL] = (y[P_AR_PUL] - y[P_VEN_PUL] - c->pul.R_AR * y[Q_AR_PUL]) / c->pul.L_AR;
  dy[Q_VEN_PUL] = (y[P_VEN_PUL] - p[LA] - c->pul.R_VEN * y[Q_VEN_PUL]) / c->pul.L_VEN;
}

static double total_volume(const cfg *c, const double *y) {
  return y[V_LA] + y[V_LV] + y[V_RA] + y[V_RV] + c->sys.C_AR * y[P_AR_SYS] +
         c->sys.C_VEN * y[P_VEN_SYS] + c->pul.C_AR * y[P_AR_PUL] + c->pul.C_VEN * y[P_VEN_PUL];
}

static void rk4(const cfg *c, double t, double h, double *y) {
  double k[4][N_STATE], tmp[N_STATE];
  rhs(c, t, y, k[0]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + 0.5 * h * k[0][i];
  rhs(c, t + 0.5 * h, tmp, k[1]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + 0.5 * h * k[1][i];
  rhs(c, t + 0.5 * h, tmp, k[2]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + h * k[2][i];
  rhs(c, t + h, tmp, k[3]);
  for (int i = 0; i < N_STATE; i++)
    y[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
}

/* Writes the fields from the state and its chamber pressures p. */
static void publish(state *s, const double *p) {
  for (int x = 0; x < N_CHAMBERS; x++) {
    *s->out[x] = s->y[V_LA + x];
    *s->out[4 + x] = p[x];
  }
  for (int k = 0; k < 4; k++) *s->out[8 + k] = s->y[P_AR_SYS + k];
  *s->out[12] = total_volume(&s->c, s->y);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->c = *(const cfg *)config;
  if (!(s->c.R_max > s->c.R_min))
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "R_max (%g) must exceed R_min (%g)", s->c.R_max,
                           s->c.R_min);
  for (int x = 0; x < N_CHAMBERS; x++)
    if (s->c.ch[x].TC + s->c.ch[x].TR > s->c.period)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: TC + TR = %g s exceed the period %g s", chamber_name[x],
                             s->c.ch[x].TC + s->c.ch[x].TR, s->c.period);
  memcpy(s->y, s->c.y0, sizeof s->y);
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  for (int k = 0; k < N_FIELDS; k++) s->out[k] = csph_field_data(ctx, provides[k].name, 1, &rc);
  if (rc != CSPH_OK) return rc;
  for (int k = 0; k < N_STATE; k++)
    if (!isfinite(s->y[k]))
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "an initial value is not finite");
  s->total0 = total_volume(&s->c, s->y);
  double t0;
  int64_t step0;
  CSPH_TRY(ctx->api->clock(ctx, &t0, &step0));
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(&s->c, t0, s->y, p, q);
  publish(s, p);
  for (int x = 0; x < N_CHAMBERS; x++)
    beat_init(&s->beat[x], x == LV || x == RV, (long)floor(t0 / s->c.period + 1e-9), p[x]);
  return CSPH_OK;
}

/* Folds the state at time t (after a step of length dt), with its chamber pressures p, into
   the beat statistics; a ventricle's valves are open when the pressure drop across them is
   positive. */
static void record(state *s, double t, double dt, const double *p) {
  double in_up[N_CHAMBERS] = {0, p[LA], 0, p[RA]};
  double out_down[N_CHAMBERS] = {0, s->y[P_AR_SYS], 0, s->y[P_AR_PUL]};
  long beat = (long)floor(t / s->c.period + 1e-9);
  for (int x = 0; x < N_CHAMBERS; x++)
    beat_record(&s->beat[x], beat, dt, s->y[V_LA + x], p[x], in_up[x] > p[x], p[x] > out_down[x]);
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  int n = (int)ceil(dt / s->c.max_substep - 1e-9);
  if (n < 1) n = 1;
  double h = dt / n;
  for (int k = 0; k < n; k++) rk4(&s->c, t + k * h, h, s->y);
  for (int k = 0; k < N_STATE; k++)
    if (!isfinite(s->y[k]))
      return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                             "the circulation's state is not finite after t = %g s; hint: a "
                             "smaller max_substep, or check R, C and L",
                             t + dt);
  for (int x = 0; x < N_CHAMBERS; x++)
    if (!(s->y[V_LA + x] > 0))
      return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                             "the %s's volume fell to %g mL at t = %g s; hint: check its "
                             "elastances and V0, and the initial volumes",
                             chamber_name[x], s->y[V_LA + x] * 1e6, t + dt);
  double tot = total_volume(&s->c, s->y);
  s->drift = fmax(s->drift, fabs(tot - s->total0) / fabs(s->total0));
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(&s->c, t + dt, s->y, p, q);
  publish(s, p);
  record(s, t + dt, dt, p);
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "total_volume_drift", s->drift));
  double change = 0;
  for (int x = 0; x < N_CHAMBERS; x++) change = fmax(change, s->beat[x].cycle_change);
  if (s->beat[LV].complete > 1) CSPH_TRY(api->metric(ctx, "cycle_change", change));
  if (!s->beat[LV].complete) {
    api->log(ctx, CSPH_LOG_WARN, "no complete beat: run at least one period (%g s) for the beat "
             "metrics", s->c.period);
    return CSPH_OK;
  }
  for (int x = 0; x < N_CHAMBERS; x++) CSPH_TRY(beat_metrics(ctx, &s->beat[x], chamber_name[x]));
  return CSPH_OK;
}

static void destroy(void *st) { free(st); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "circulation/closed_loop",
    .kind = CSPH_KIND_CIRCULATION,
    .summary = "Closed-loop lumped circulation (Regazzoni et al. 2022): four 0D chambers, four "
               "valves, systemic and pulmonary R-C-L",
    .version = "1.0",
    .flags = CSPH_PLUGIN_SUBSTEPS,
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .step = step,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
