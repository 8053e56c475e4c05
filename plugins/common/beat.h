/*
 * Beat statistics of one chamber or cavity over the last complete beat, shared by the
 * circulation models and the cavities (compiled into each): end-diastolic and end-systolic volumes, ejection
 * fraction, peak and end-diastolic pressures, the extremes of dp/dt and, for a ventricle, the
 * durations of its four phases from its valves. SI units.
 */
#ifndef CSPH_BEAT_H
#define CSPH_BEAT_H

#include <cardiosph/plugin.h>

typedef struct beat_stats {
  double v_max, v_min, p_max, p_at_vmax, p_at_vmin, dpdt_max, dpdt_min;
  double v_ed, p_ed; /* a ventricle: at its inlet valve's closing; otherwise at v_max */
  double p_es;       /* a ventricle: at its outlet valve's closing; otherwise at v_min */
  double phase[4];   /* filling, isovolumetric contraction, ejection, isovolumetric relaxation */
} beat_stats;

typedef struct beat_tracker {
  int ventricle;         /* track the phases from the valves */
  long index;            /* the beat in progress */
  beat_stats now, last;  /* the beat in progress, the last complete one */
  int complete, started; /* complete beats seen; `now` holds data */
  int after_ejection;    /* the outlet valve opened in this beat */
  int last_phase;
  double p_prev;
  double v_start, v_start_prev; /* volumes at the last two beat starts */
  double cycle_change;          /* |V(start) - V(previous start)| / EDV, after two beats */
} beat_tracker;

/* A tracker from beat `index` with pressure p0. */
void beat_init(beat_tracker *b, int ventricle, long index, double p0);
/* Folds the state at the end of a step dt of beat `index` into the statistics: volume V,
   pressure p, and for a ventricle whether its inlet and outlet valves are open. A new index
   completes the beat before. */
void beat_record(beat_tracker *b, long index, double dt, double V, double p, int inlet_open,
                 int outlet_open);
/* The metrics <prefix>.edv .esv .ef .v_max .p_max .p_ed .p_es .dpdt_max .dpdt_min (prefix
   NULL: without it), and for a ventricle the phase durations, of the last complete beat (none
   before one). */
int beat_metrics(csph_ctx *ctx, const beat_tracker *b, const char *prefix);

#endif
