/*
 * Time curves for the plug-ins that prescribe a value over time (an active tension, a
 * cavity pressure): a linear ramp, a CSV table (t, value) interpolated linearly, or one of
 * the driver ODEs of the cardiac elastodynamics benchmark (Arostica et al. 2025), which are
 * integrated once, at init, into a table. Shared by plug-ins of several folders (compiled
 * into each, not a library). SI units.
 */
#ifndef CSPH_CURVE_H
#define CSPH_CURVE_H

#include <stddef.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h> /* CURVE_PARAMS rows */

enum { CURVE_RAMP = 0, CURVE_TABLE = 1, CURVE_AROSTICA_ACTIVE = 2, CURVE_AROSTICA_PRESSURE = 3 };

typedef struct curve_cfg {
  int kind;
  double value, start, ramp; /* ramp: value * min((t - start) / ramp, 1) from start */
  const char *table;         /* table: CSV file */
  double horizon;            /* ODEs: integrated over [0, horizon] */
} curve_cfg;

typedef struct curve {
  curve_cfg c;
  int n;
  double *t, *v; /* table or integrated ODE: n samples */
  double dt;     /* ODE: the uniform sample spacing; 0 for a table */
} curve;

/* Rows for a config struct `type` with a curve_cfg member `m`; `vkey` names the value
   (e.g. "tension"), `unit` its SI unit, `vdoc` its meaning. */
#define CURVE_PARAMS(type, m, vkey, unit, vdef, vdoc)                                              \
  CSPH_PARAM_CHOICE(                                                                               \
      "curve", type, m.kind, "ramp", "ramp|table|arostica_active|arostica_pressure",               \
      "The time curve: ramp (linear from `start` over `ramp`, then hold), table (a CSV file of t " \
      "in s and the value in SI, interpolated linearly, held beyond its ends), or a driver of "    \
      "the Arostica et al. 2025 benchmark: arostica_active (dtau/dt = -|a| tau + value "           \
      "max(a, 0)) or arostica_pressure (dp/dt = -|b| p + value max(b, 0) + 7 kPa/s g)."),          \
      CSPH_PARAM_REAL(vkey, type, m.value, vdef, unit, -INFINITY, INFINITY, vdoc),                 \
      CSPH_PARAM_REAL("start", type, m.start, "0 s", "s", 0, INFINITY,                             \
                      "ramp: the time it starts."),                                                \
      CSPH_PARAM_REAL("ramp", type, m.ramp, "0 s", "s", 0, INFINITY,                               \
                      "ramp: the time over which it grows linearly from zero; 0: a step."),        \
      CSPH_PARAM_PATH("table", type, m.table,                                                      \
                      "table: the CSV file (two columns, t and value; a header line and # "        \
                      "comments allowed).",                                                        \
                      0),                                                                          \
      CSPH_PARAM_REAL_F("horizon", type, m.horizon, "2 s", "s", 0, 1e4,                            \
                        "arostica_*: the ODE is integrated once over [0, horizon]; later times "   \
                        "are refused.",                                                            \
                        CSPH_PF_MIN_OPEN)

/* Reads the table or integrates the ODE; errors name the file and line. */
int curve_init(csph_ctx *ctx, const curve_cfg *c, const char *what, curve *out);
void curve_free(curve *cv);
/* The value at t; CSPH_ERR_INPUT past an ODE's horizon. */
int curve_eval(csph_ctx *ctx, const curve *cv, double t, double *value);

#endif
