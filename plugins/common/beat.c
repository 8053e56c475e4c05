/* Beat statistics of a chamber or cavity; see beat.h. */
#include "beat.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void beat_init(beat_tracker *b, int ventricle, long index, double p0) {
  memset(b, 0, sizeof *b);
  b->ventricle = ventricle;
  b->index = index;
  b->p_prev = p0;
}

void beat_record(beat_tracker *b, long k, double dt, double V, double p, int inlet_open,
                 int outlet_open) {
  if (k != b->index) { /* a beat completed */
    if (b->started) {
      b->last = b->now;
      b->v_start_prev = b->v_start;
      b->v_start = V;
      if (b->complete)
        b->cycle_change = fabs(b->v_start - b->v_start_prev) /
                          (b->last.v_ed > 0 ? b->last.v_ed : b->last.v_max);
      b->complete++;
    }
    b->index = k;
    b->started = 0;
    b->after_ejection = 0;
  }
  beat_stats *s = &b->now;
  double dpdt = dt > 0 ? (p - b->p_prev) / dt : 0;
  b->p_prev = p;
  if (!b->started) {
    memset(s, 0, sizeof *s);
    s->v_max = s->v_min = V;
    s->p_max = s->p_at_vmax = p;
    s->dpdt_max = s->dpdt_min = dpdt;
  }
  if (V > s->v_max) s->v_max = V, s->p_at_vmax = p;
  if (V < s->v_min || !b->started) s->v_min = V, s->p_at_vmin = p;
  s->p_max = fmax(s->p_max, p);
  s->dpdt_max = fmax(s->dpdt_max, dpdt);
  s->dpdt_min = fmin(s->dpdt_min, dpdt);
  if (!b->ventricle) {
    s->v_ed = s->v_max, s->p_ed = s->p_at_vmax;
  } else { /* the phases from the valves: inlet open, both shut, outlet open */
    int phase = inlet_open ? 0 : outlet_open ? 2 : b->after_ejection ? 3 : 1;
    if (outlet_open) b->after_ejection = 1;
    if (phase == 3 && b->last_phase == 2) s->p_es = p;      /* the outlet valve's closing */
    if (phase == 1 && (b->last_phase == 0 || s->v_ed == 0)) /* the end of filling */
      s->v_ed = V, s->p_ed = p;
    b->last_phase = phase;
    s->phase[phase] += dt;
  }
  b->started = 1;
}

int beat_metrics(csph_ctx *ctx, const beat_tracker *b, const char *prefix) {
  if (!b->complete) return CSPH_OK;
  static const char *phase_name[4] = {"filling", "isovolumetric_contraction", "ejection",
                                      "isovolumetric_relaxation"};
  const beat_stats *s = &b->last;
  char name[160];
#define METRIC(suffix, value)                                                                    \
  do {                                                                                           \
    snprintf(name, sizeof name, "%s%s%s", prefix ? prefix : "", prefix ? "." : "", suffix);     \
    CSPH_TRY(ctx->api->metric(ctx, name, value));                                                \
  } while (0)
  double edv = s->v_ed > 0 ? s->v_ed : s->v_max;
  METRIC("edv", edv);
  METRIC("esv", s->v_min);
  METRIC("ef", edv > 0 ? (edv - s->v_min) / edv : 0);
  METRIC("p_max", s->p_max);
  METRIC("p_ed", s->v_ed > 0 ? s->p_ed : s->p_at_vmax);
  METRIC("v_max", s->v_max);
  METRIC("p_es", b->ventricle && s->p_es > 0 ? s->p_es : s->p_at_vmin);
  METRIC("dpdt_max", s->dpdt_max);
  METRIC("dpdt_min", s->dpdt_min);
  if (b->ventricle)
    for (int k = 0; k < 4; k++) METRIC(phase_name[k], s->phase[k]);
#undef METRIC
  return CSPH_OK;
}
