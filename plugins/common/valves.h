/*
 * A cavity between an inlet and an outlet valve whose valves switch between steps, shared by
 * circulation/windkessel and circulation/closed_loop's 3D ventricles (header only). Q is the
 * cavity's dV/dt; up and down the pressures upstream of the inlet and downstream of the outlet.
 * While both are shut the cavity's pressure is a stiff spring of its volume (each plug-in's
 * own), bounded within a step by what the valve that would open allows.
 */
#ifndef CSPH_VALVES_H
#define CSPH_VALVES_H

#include <math.h>

enum { VALVES_FILLING, VALVES_SHUT, VALVES_EJECTING }; /* inlet open, both shut, outlet open */

/* The shut cavity's pressure p bounded by the open branches' pressures at this flow: an
   expanding wall draws no more suction than through the open inlet (p_filling), a contracting
   one no more pressure than ejecting through the outlet (p_ejecting). Without the bound, the
   steps until the valve opens (sub-steps, or a wall mode in phase with the switches) pump
   energy into the wall. */
static inline double valves_shut_bounded(double p, double up, double down, double Q,
                                         double p_filling, double p_ejecting) {
  if (p < up && Q > 0) p = fmax(p, p_filling);
  if (p > down && Q < 0) p = fmin(p, p_ejecting);
  return p;
}

/* The branch for the next step, from the state at the end of this one: p the pressure the
   wall carried (the cavity's `wall_pressure`: coupled implicitly, the one the mechanics' solve
   chose), Q the flow, outflow the outlet's flow at p (only its sign is read: a pressure
   difference of that sign will do). Pressure opens a valve while the wall moves that way; a
   reversed flow shuts it, read from the pressure (the inlet's flow reverses when p rises above
   up), since the flow of a wall held by a shut valve's pressure is round-off around zero. */
static inline int valves_next(int branch, double p, double up, double down, double Q,
                              double outflow) {
  if (branch == VALVES_SHUT && p >= down && Q < 0) return VALVES_EJECTING;
  if (branch == VALVES_SHUT && p <= up && Q > 0) return VALVES_FILLING;
  if (branch == VALVES_EJECTING && outflow <= 0) return VALVES_SHUT;
  if (branch == VALVES_FILLING && p > up) return VALVES_SHUT;
  return branch;
}

/* The phase field of a cavity's beat metrics: 0 filling, 1 isovolumetric contraction, 2
   ejection, 3 isovolumetric relaxation (shut after the outlet opened in this beat). */
static inline double valves_phase(int branch, int ejected) {
  return branch == VALVES_FILLING ? 0 : branch == VALVES_EJECTING ? 2 : ejected ? 3 : 1;
}

#endif
