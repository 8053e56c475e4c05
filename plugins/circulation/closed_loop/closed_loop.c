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
 *
 * A 3D ventricle. `LV_cavity: lv` (or `RV_cavity`) makes that ventricle the scene's cavity `lv`
 * (mech/cavity): its volume is the cavity's, and the loop provides `lv.pressure` through
 * csph_pressure, asked at every stage of the mechanics, with `lv.phase` and `lv.beat` for the
 * cavity's beat metrics. Its valves are sharp and switch between steps, as in
 * circulation/windkessel: with the inlet open p = p_up - R_min Q, with the outlet open
 * p = p_down - R_min Q (Q = dV/dt), and with both shut the blood has the compliance
 * `isovolumic_compliance`, p = p_shut + (V_shut - V) / C (the 0D law's closed-valve resistance
 * R_max would damp the wall at a rate no explicit step survives). The loop takes the step's mean
 * flow dV/dt through the open valve, so that the volume the wall moves is the volume the loop
 * receives; the volume the shut cavity's blood was compressed by goes on through the valve that
 * opens next. A 3D atrium is not supported: its inflow has no valve to switch.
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
#include "../../common/valves.h"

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

enum { N_3D = 2 }; /* the ventricles that may be 3D: LV, RV */

typedef struct cfg {
  double period;
  const char *cavity[N_3D];
  double C_iso;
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
    CSPH_PARAM_STRING("LV_cavity", cfg, cavity[0], NULL,
                      "A cavity instance (mech/cavity) that is the left ventricle instead of its "
                      "0D elastance; the LV_ parameters and V_LV are then unused."),
    CSPH_PARAM_STRING("RV_cavity", cfg, cavity[1], NULL,
                      "A cavity instance that is the right ventricle instead of its 0D "
                      "elastance; the RV_ parameters and V_RV are then unused."),
    CSPH_PARAM_REAL_F("isovolumic_compliance", cfg, C_iso, "1e-12 m^3/Pa", "m^3/Pa", 0, INFINITY,
                      "A 3D ventricle: the compliance of its blood while both its valves are "
                      "shut (as circulation/windkessel's).",
                      CSPH_PF_MIN_OPEN),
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
    {"{LV_cavity}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "A 3D left ventricle: its pressure, at the end of each step.", CSPH_FF_IF_SET},
    {"{LV_cavity}.phase", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "A 3D left ventricle: its valves' phase (0 filling, 1 isovolumetric contraction, 2 "
     "ejection, 3 isovolumetric relaxation).",
     CSPH_FF_IF_SET},
    {"{LV_cavity}.beat", CSPH_SCALAR, CSPH_GLOBAL, NULL, "A 3D left ventricle: the beat.",
     CSPH_FF_IF_SET},
    {"{RV_cavity}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "A 3D right ventricle: its pressure, at the end of each step.", CSPH_FF_IF_SET},
    {"{RV_cavity}.phase", CSPH_SCALAR, CSPH_GLOBAL, NULL, "A 3D right ventricle: its phase.",
     CSPH_FF_IF_SET},
    {"{RV_cavity}.beat", CSPH_SCALAR, CSPH_GLOBAL, NULL, "A 3D right ventricle: the beat.",
     CSPH_FF_IF_SET},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"{LV_cavity}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "A 3D left ventricle's volume.",
     CSPH_FF_IF_SET},
    {"{LV_cavity}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s", "Its dV/dt.", CSPH_FF_IF_SET},
    {"{RV_cavity}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "A 3D right ventricle's volume.",
     CSPH_FF_IF_SET},
    {"{RV_cavity}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s", "Its dV/dt.", CSPH_FF_IF_SET},
    {"{LV_cavity}.wall_pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "The pressure its wall carried at the step's end, on which its valves switch (absent: its "
     "law's at its volume and flow).",
     CSPH_FF_IF_SET | CSPH_FF_OPTIONAL},
    {"{RV_cavity}.wall_pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa", "The same for the RV.",
     CSPH_FF_IF_SET | CSPH_FF_OPTIONAL},
    {NULL},
};
/* the provided fields in that order: 4 volumes, 4 chamber pressures, 4 compartments, total */
enum { N_FIELDS = 13 };

/* A ventricle that is a 3D cavity: its valves switch between steps (common/valves.h). */
typedef struct ventricle3d {
  const char *name; /* the cavity instance; NULL: the ventricle is 0D */
  int x, up, in, out, down; /* chamber, upstream chamber, inlet and outlet valves, the
                               compartment downstream (a state index) */
  const double *V, *Q, *wall_pressure;
  double *p, *phase, *beat;
  double V_n, pv_n, V_shut; /* at the last step's end; V_shut: where both valves shut */
  int branch, ejected; /* VALVES_*; the outlet opened in this beat */
  double q_in, q_out; /* the step's mean flows through its valves */
} ventricle3d;

typedef struct state {
  cfg c;
  double y[N_STATE], total0, drift;
  double *out[N_FIELDS];
  beat_tracker beat[N_CHAMBERS];
  ventricle3d v3[N_3D];
  int any3d;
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

/* The chamber pressures and the valve flows of state y at time t; the valves of a 3D ventricle
   (s->v3) carry the flows of the mechanics' step instead. */
static void pressures_and_valves(const state *s, double t, const double *y, double *p,
                                 double *q) {
  const cfg *c = &s->c;
  for (int x = 0; x < N_CHAMBERS; x++) p[x] = chamber_pressure(c, x, t, y[V_LA + x]);
  q[MV] = valve_flow(c, p[LA], p[LV]);
  q[AV] = valve_flow(c, p[LV], y[P_AR_SYS]);
  q[TV] = valve_flow(c, p[RA], p[RV]);
  q[PV] = valve_flow(c, p[RV], y[P_AR_PUL]);
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name) {
      q[s->v3[k].in] = s->v3[k].q_in;
      q[s->v3[k].out] = s->v3[k].q_out;
    }
}

static void rhs(const state *s, double t, const double *y, double *dy) {
  const cfg *c = &s->c;
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(s, t, y, p, q);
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

/* The blood volume: chambers and compartments, and what a shut 3D ventricle's blood is
   compressed by (it goes on when a valve opens). */
static double total_volume(const state *s, const double *y) {
  const cfg *c = &s->c;
  double v = y[V_LA] + y[V_LV] + y[V_RA] + y[V_RV] + c->sys.C_AR * y[P_AR_SYS] +
             c->sys.C_VEN * y[P_VEN_SYS] + c->pul.C_AR * y[P_AR_PUL] + c->pul.C_VEN * y[P_VEN_PUL];
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name && s->v3[k].branch == VALVES_SHUT)
      v += s->v3[k].V_shut - y[V_LA + s->v3[k].x];
  return v;
}

static void rk4(const state *s, double t, double h, double *y) {
  double k[4][N_STATE], tmp[N_STATE];
  rhs(s, t, y, k[0]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + 0.5 * h * k[0][i];
  rhs(s, t + 0.5 * h, tmp, k[1]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + 0.5 * h * k[1][i];
  rhs(s, t + 0.5 * h, tmp, k[2]);
  for (int i = 0; i < N_STATE; i++) tmp[i] = y[i] + h * k[2][i];
  rhs(s, t + h, tmp, k[3]);
  for (int i = 0; i < N_STATE; i++)
    y[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
}

/* Writes the fields from the state and its chamber pressures p (a 3D ventricle's: its own). */
static void publish(state *s, const double *p) {
  for (int x = 0; x < N_CHAMBERS; x++) {
    *s->out[x] = s->y[V_LA + x];
    *s->out[4 + x] = p[x];
  }
  for (int k = 0; k < 4; k++) *s->out[8 + k] = s->y[P_AR_SYS + k];
  *s->out[12] = total_volume(s, s->y);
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
  const ventricle3d shape[N_3D] = {{.x = LV, .up = LA, .in = MV, .out = AV, .down = P_AR_SYS},
                                   {.x = RV, .up = RA, .in = TV, .out = PV, .down = P_AR_PUL}};
  for (int k = 0; k < N_3D; k++) {
    s->v3[k] = shape[k];
    s->v3[k].name = s->c.cavity[k];
    s->any3d |= s->v3[k].name != NULL;
  }
  if (s->v3[0].name && s->v3[1].name && strcmp(s->v3[0].name, s->v3[1].name) == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "LV_cavity and RV_cavity are both '%s'",
                           s->v3[0].name);
  return CSPH_OK;
}

/* A 3D ventricle's pressure in its branch at time t (the loop's state is the last step's end)
   for volume V and flow Q = dV/dt, with dp/dV and dp/dQ. */
static double v3_pressure(const state *s, const ventricle3d *v, double t, double V, double Q,
                          double *dpdV, double *dpdQ) {
  const cfg *c = &s->c;
  *dpdV = *dpdQ = 0;
  double up = chamber_pressure(c, v->up, t, s->y[V_LA + v->up]), down = s->y[v->down];
  if (v->branch == VALVES_SHUT) {
    double shut = v->pv_n + (v->V_n - V) / c->C_iso;
    double p = valves_shut_bounded(shut, up, down, Q, up - c->R_min * Q, down - c->R_min * Q);
    if (p == shut)
      *dpdV = -1 / c->C_iso;
    else /* held by the valve that would open: its law */
      *dpdQ = -c->R_min;
    return p;
  }
  *dpdQ = -c->R_min;
  return (v->branch == VALVES_FILLING ? up : down) - c->R_min * Q;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  for (int k = 0; k < N_FIELDS; k++) s->out[k] = csph_field_data(ctx, provides[k].name, 1, &rc);
  if (rc != CSPH_OK) return rc;
  double t0;
  int64_t step0;
  CSPH_TRY(ctx->api->clock(ctx, &t0, &step0));
  for (int k = 0; k < N_3D; k++) {
    ventricle3d *v = &s->v3[k];
    if (!v->name) continue;
    const char *key = k == 0 ? "LV" : "RV";
    char f[6][160];
    const char *what[6] = {"volume", "flow", "pressure", "phase", "beat", "wall_pressure"};
    for (int q = 0; q < 6; q++) snprintf(f[q], sizeof f[q], "{%s_cavity}.%s", key, what[q]);
    v->V = csph_field_data(ctx, f[0], 0, &rc);
    v->Q = csph_field_data(ctx, f[1], 0, &rc);
    v->wall_pressure = csph_field_data(ctx, f[5], 0, &rc);
    v->p = csph_field_data(ctx, f[2], 1, &rc);
    v->phase = csph_field_data(ctx, f[3], 1, &rc);
    v->beat = csph_field_data(ctx, f[4], 1, &rc);
    if (rc != CSPH_OK) return rc;
    if (!v->V || !v->Q)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s_cavity: no cavity '%s' provides %s.volume and %s.flow (add "
                             "'%s: {plugin: mech/cavity, wall: ..., lid: ...}')",
                             key, v->name, v->name, v->name, v->name);
    /* it starts filling, at its inlet's pressure */
    v->V_n = s->y[V_LA + v->x] = *v->V;
    v->branch = VALVES_FILLING;
    v->pv_n = chamber_pressure(&s->c, v->up, t0, s->y[V_LA + v->up]);
    if (!(v->pv_n < s->y[v->down]))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s_cavity: the initial pressure downstream (%g Pa) must exceed "
                             "the one upstream (%g Pa)",
                             key, s->y[v->down], v->pv_n);
    *v->p = v->pv_n;
    *v->phase = 0;
    *v->beat = floor(t0 / s->c.period + 1e-9);
  }
  for (int k = 0; k < N_STATE; k++)
    if (!isfinite(s->y[k]))
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "an initial value is not finite");
  s->total0 = total_volume(s, s->y);
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(s, t0, s->y, p, q);
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name) p[s->v3[k].x] = *s->v3[k].p; /* as published */
  publish(s, p);
  for (int x = 0; x < N_CHAMBERS; x++)
    beat_init(&s->beat[x], x == LV || x == RV, (long)floor(t0 / s->c.period + 1e-9), p[x]);
  return CSPH_OK;
}

/* Folds the state at time t (after a step of length dt), with its chamber pressures p, into
   the beat statistics; a ventricle's valves are open when the pressure drop across them is
   positive (a 3D one's: as they switched). */
static void record(state *s, double t, double dt, const double *p) {
  double in_up[N_CHAMBERS] = {0, p[LA], 0, p[RA]};
  double out_down[N_CHAMBERS] = {0, s->y[P_AR_SYS], 0, s->y[P_AR_PUL]};
  long beat = (long)floor(t / s->c.period + 1e-9);
  for (int x = 0; x < N_CHAMBERS; x++) {
    int in_open = in_up[x] > p[x], out_open = p[x] > out_down[x];
    for (int k = 0; k < N_3D; k++)
      if (s->v3[k].name && s->v3[k].x == x)
        in_open = s->v3[k].branch == VALVES_FILLING, out_open = s->v3[k].branch == VALVES_EJECTING;
    beat_record(&s->beat[x], beat, dt, s->y[V_LA + x], p[x], in_open, out_open);
  }
}

/* A 3D ventricle after the loop's step to t: its pressure at the step's end, and its valves
   switched for the next step on the pressure its wall carried (pressure opens them, a
   reversed flow shuts them). */
static void v3_commit(state *s, ventricle3d *v, double t) {
  const cfg *c = &s->c;
  double V = *v->V, Q = *v->Q, dpdV, dpdQ;
  double p = v3_pressure(s, v, t, V, Q, &dpdV, &dpdQ);
  double up = chamber_pressure(c, v->up, t, s->y[V_LA + v->up]), down = s->y[v->down];
  double C_down = v->down == P_AR_SYS ? c->sys.C_AR : c->pul.C_AR;
  double p_wall = v->wall_pressure ? *v->wall_pressure : p;
  int b = valves_next(v->branch, p_wall, up, down, Q, p_wall - down);
  if (b != v->branch && b == VALVES_EJECTING) { /* the volume displaced while shut goes on */
    s->y[v->down] += (v->V_shut - V) / C_down;
    p = s->y[v->down] - c->R_min * Q; /* as the next step begins */
  } else if (b != v->branch && b == VALVES_FILLING) {
    s->y[V_LA + v->up] += v->V_shut - V;
    p = up - c->R_min * Q;
  } else if (b != v->branch) { /* the flow reversed: both shut */
    v->V_shut = V;
  }
  int stays = b == v->branch;
  long beat = (long)floor(t / c->period + 1e-9);
  if (beat != (long)*v->beat) v->ejected = 0;
  if (b == VALVES_EJECTING) v->ejected = 1;
  v->branch = b;
  v->pv_n = p;
  v->V_n = V;
  s->y[V_LA + v->x] = V;
  /* the field: the pressure the wall carried where the valves stay (the law's value at the
     final state stays the shut spring's anchor, as circulation/windkessel's) */
  *v->p = stays ? p_wall : p;
  *v->beat = (double)beat;
  *v->phase = valves_phase(b, v->ejected);
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  for (int k = 0; k < N_3D; k++) { /* the mechanics' step, through the open valve */
    ventricle3d *v = &s->v3[k];
    if (!v->name) continue;
    double mean = dt > 0 ? (*v->V - v->V_n) / dt : 0;
    v->q_in = v->branch == VALVES_FILLING ? mean : 0;
    v->q_out = v->branch == VALVES_EJECTING ? -mean : 0;
  }
  int n = (int)ceil(dt / s->c.max_substep - 1e-9);
  if (n < 1) n = 1;
  double h = dt / n;
  for (int k = 0; k < n; k++) rk4(s, t + k * h, h, s->y);
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name) v3_commit(s, &s->v3[k], t + dt);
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
  double tot = total_volume(s, s->y);
  s->drift = fmax(s->drift, fabs(tot - s->total0) / fabs(s->total0));
  double p[N_CHAMBERS], q[N_VALVES];
  pressures_and_valves(s, t + dt, s->y, p, q);
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name) p[s->v3[k].x] = *s->v3[k].p; /* as published */
  publish(s, p);
  record(s, t + dt, dt, p);
  return CSPH_OK;
}

static int pressure(csph_ctx *ctx, void *st, const char *cavity, double t, double V, double Q,
                    double *p, double *dpdV, double *dpdQ) {
  const state *s = st;
  for (int k = 0; k < N_3D; k++)
    if (s->v3[k].name && strcmp(s->v3[k].name, cavity) == 0) {
      double a, b;
      *p = v3_pressure(s, &s->v3[k], t, V, Q, &a, &b);
      if (dpdV) *dpdV = a;
      if (dpdQ) *dpdQ = b;
      return CSPH_OK;
    }
  return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "asked for cavity '%s', which is not one of its "
                         "ventricles", cavity);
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

static const csph_pressure_fn fn = {pressure};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "circulation/closed_loop",
    .kind = CSPH_KIND_CIRCULATION,
    .summary = "Closed-loop lumped circulation (Regazzoni et al. 2022): four 0D chambers, four "
               "valves, systemic and pulmonary R-C-L",
    .version = "1.3",
    .flags = CSPH_PLUGIN_SUBSTEPS,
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
