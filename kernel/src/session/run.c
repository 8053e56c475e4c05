/*
 * The run: open the output, write the initial state, step every instance on its cadence,
 * scan changing fields for NaN/inf, write outputs and series on their cadence, finalize,
 * and write summary.json. A failure stops the run; what was written stays readable and
 * summary.json says why it stopped.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "session/session.h"

char *csk_plugins_json(csph_session *s);

static csk_inst *top_of(csk_inst *in) {
  while (in->parent) in = in->parent;
  return in;
}

/* A field changes during the run when its provider (or the provider's parent) steps. */
static int field_changes(const csk_field *f) {
  if (f->provider == NULL) return 0;
  csk_inst *p = top_of(f->provider->owner);
  return p->desc->step != NULL;
}

static const char *output_dir(csph_session *s) {
  if (s->out_dir_opt) return s->out_dir_opt;
  if (s->out.dir) return s->out.dir;
  return csk_arena_printf(&s->arena, "out/%s", s->scene_name);
}

const char *csph_session_output_dir(csph_session *s) {
  return s && s->state >= 1 ? output_dir(s) : NULL;
}

static int want_output_field(const csph_session *s, const csk_field *f) {
  if (!f->allocated || f->scope != CSPH_PER_PARTICLE) return 0;
  if (s->out.fields.n == 0) return 1;
  for (int i = 0; i < s->out.fields.n; i++)
    if (strcmp(s->out.fields.v[i], f->name) == 0) return 1;
  return 0;
}

static int open_output(csph_session *s) {
  int nf = 0;
  for (int f = 0; f < s->reg.n_fields; f++) nf += want_output_field(s, s->reg.fields[f]);
  csk_out_field *fields = csk_arena_alloc(&s->arena, sizeof *fields * (size_t)(nf + 1));
  csk_out_set *sets = csk_arena_alloc(&s->arena, sizeof *sets * (size_t)(s->reg.n_sets + 1));
  if (!fields || !sets) return CSPH_ERR_NOMEM;
  int k = 0;
  const char *position = NULL;
  for (int f = 0; f < s->reg.n_fields; f++) {
    const csk_field *fd = s->reg.fields[f];
    if (!want_output_field(s, fd)) continue;
    fields[k++] = (csk_out_field){fd->name,       fd->elem, fd->ncomp,         fd->data,
                                  s->reg.n_total, fd->unit, !field_changes(fd)};
    if (fd->elem == CSPH_VEC3 && strcmp(fd->name, "x") == 0) position = "x";
    if (fd->elem == CSPH_VEC3 && strcmp(fd->name, "X") == 0 && position == NULL) position = "X";
  }
  for (int i = 0; i < s->reg.n_sets; i++) {
    const csk_pset *p = s->reg.sets[i];
    sets[i] = (csk_out_set){p->name, p->n, p->index, p->normal, p->area};
  }
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  csk_out_config cfg = {
      .dir = output_dir(s),
      .compression = (int)s->out.compression,
      .n_particles = s->reg.n_total,
      .gid = s->reg.gid,
      .fields = fields,
      .n_fields = k,
      .position = position,
      .sets = sets,
      .n_sets = s->reg.n_sets,
      .series = s->series_names,
      .n_series = s->n_series,
      .scene_name = s->scene_name,
      .scene_file = s->scene_path,
      .scene_text = s->scene_text,
      .plugins_json = csk_plugins_json(s),
      .threads = threads,
  };
  return csk_out_open(&s->output, &cfg, &s->err);
}

static double value_at(const csk_field *f, csph_index i, int c) {
  switch (f->elem) {
  case CSPH_INT32:
    return ((const int32_t *)f->data)[(size_t)i * f->ncomp + c];
  case CSPH_FLAG8:
    return ((const uint8_t *)f->data)[(size_t)i * f->ncomp + c];
  default:
    return ((const double *)f->data)[(size_t)i * f->ncomp + c];
  }
}

/* A probe's value of component c: its nearest particle's, or the mls sum at its point. */
static double probe_value(const csk_probe *pr, const csk_field *f, int c) {
  if (pr->sample != CSK_PROBE_MLS) return value_at(f, pr->particle, c);
  double v = 0;
  for (int k = 0; k < pr->n_weights; k++) v += pr->weight[k] * value_at(f, pr->index[k], c);
  return v;
}

static int write_series(csph_session *s) {
  int k = 0;
  for (int f = 0; f < s->reg.n_fields; f++) {
    const csk_field *fd = s->reg.fields[f];
    if (!fd->allocated || fd->scope != CSPH_GLOBAL) continue;
    for (int c = 0; c < fd->ncomp; c++) s->series_row[k++] = value_at(fd, 0, c);
  }
  for (int p = 0; p < s->n_probes; p++)
    for (int q = 0; q < s->probes[p].n_cols; q++) {
      const csk_field *fd = s->probes[p].cols[q];
      for (int c = 0; c < fd->ncomp; c++)
        s->series_row[k++] = probe_value(&s->probes[p], fd, c);
    }
  return csk_out_write_series(s->output, s->t, s->series_row, &s->err);
}

static int write_state(csph_session *s) {
  CSK_TRY(&s->err, csk_out_write_step(s->output, s->step, s->t, &s->err));
  s->output_steps++;
  return CSPH_OK;
}

/* Scans the floating-point fields that change for NaN or infinity. */
static int check_finite(csph_session *s) {
  for (int f = 0; f < s->reg.n_fields; f++) {
    const csk_field *fd = s->reg.fields[f];
    if (!fd->allocated || fd->elem > CSPH_MAT3 || !field_changes(fd)) continue;
    const double *v = fd->data;
    int64_t n = (int64_t)(fd->scope == CSPH_GLOBAL ? 1 : s->reg.n_owned) * fd->ncomp;
    int64_t bad = -1;
#pragma omp parallel for reduction(max : bad) schedule(static)
    for (int64_t q = 0; q < n; q++)
      if (!isfinite(v[q]) && q > bad) bad = q;
    if (bad < 0) continue;
    csk_inst *p = fd->provider->owner;
    if (fd->scope == CSPH_GLOBAL) {
      char ts[48];
      csk_fmt_seconds(ts, sizeof ts, s->t);
      return csk_err_set(&s->err, CSPH_ERR_NUMERIC,
                         "numerical failure at t = %s (step %lld): global field '%s' is %g; "
                         "provided by plug-in %s. Hint: a smaller time step (time.dt), or "
                         "check that plug-in's parameters",
                         ts, (long long)s->step, fd->name, v[bad], p->label);
    }
    p->phase = CSK_PHASE_STEP;
    char what[160];
    snprintf(what, sizeof what, "field '%s' became %g", fd->name, v[bad]);
    int rc = p->ctx.api->fail_at(&p->ctx, CSPH_ERR_NUMERIC, (csph_index)(bad / fd->ncomp),
                                 "a smaller time step (time.dt), or check that plug-in's "
                                 "parameters",
                                 "%s", what);
    p->phase = CSK_PHASE_NONE;
    return rc;
  }
  return CSPH_OK;
}

static void progress(csph_session *s, double *last_print, int final) {
  if (!s->progress || s->n_steps == 0) return;
  double now = csk_wall_seconds();
  if (!final && now - *last_print < 0.5) return;
  *last_print = now;
  double el = now - s->wall_run;
  double rate = el > 0 ? (double)s->step / el : 0;
  double left = rate > 0 ? (double)(s->n_steps - s->step) / rate : 0;
  char t[48], end[48], eta[48];
  csk_fmt_seconds(t, sizeof t, s->t);
  csk_fmt_seconds(end, sizeof end, s->n_steps * s->dt);
  csk_fmt_seconds(eta, sizeof eta, left);
  fprintf(stderr, "\r  t = %s / %s  (%5.1f%%)  %.0f steps/s  %s left   %s", t, end,
          100.0 * (double)s->step / (double)s->n_steps, rate, final ? "0 s" : eta,
          final ? "\n" : "");
  fflush(stderr);
}

static int step_all(csph_session *s) {
  int64_t k = s->step; /* the step about to be taken: from t_k to t_k+1 */
  for (int q = 0; q < s->n_order; q++) {
    csk_inst *in = s->order[q];
    if (in->desc->step == NULL || k % in->cadence != 0) continue;
    int64_t span = in->cadence;
    if (k + span > s->n_steps) span = s->n_steps - k;
    in->phase = CSK_PHASE_STEP;
    int rc = in->desc->step(&in->ctx, in->state, (double)k * s->dt, (double)span * s->dt);
    in->phase = CSK_PHASE_NONE;
    in->n_calls++;
    if (rc != CSPH_OK) {
      if (s->err.count == 0) {
        char ts[48];
        csk_fmt_seconds(ts, sizeof ts, s->t);
        csk_err_set(&s->err, rc,
                    "at t = %s (step %lld), plug-in %s: its step hook failed "
                    "with status %d and no message",
                    ts, (long long)s->step, in->label, rc);
      }
      return rc;
    }
  }
  return CSPH_OK;
}

static int finalize_all(csph_session *s) {
  for (int q = 0; q < s->n_inst; q++) {
    csk_inst *in = s->inst[q];
    if (in->desc->finalize == NULL) continue;
    in->phase = CSK_PHASE_FINALIZE;
    int rc = in->desc->finalize(&in->ctx, in->state);
    in->phase = CSK_PHASE_NONE;
    if (rc != CSPH_OK) {
      if (s->err.count == 0)
        csk_inst_error(in, rc, "its finalize hook failed with status %d and no message", rc);
      return rc;
    }
  }
  return CSPH_OK;
}

int csk_run(csph_session *s) {
  s->wall_run = csk_wall_seconds();
  int rc = open_output(s);
  if (rc == CSPH_OK) rc = write_state(s);
  if (rc == CSPH_OK) rc = write_series(s);
  double last_print = s->wall_run;
  while (rc == CSPH_OK && s->step < s->n_steps && s->stop_reason == NULL) {
    rc = step_all(s);
    if (rc != CSPH_OK) break;
    s->step++;
    s->t = (double)s->step * s->dt;
    int last = s->step == s->n_steps || s->stop_reason != NULL;
    int state_due = (s->out_every && s->step % s->out_every == 0) || last;
    int series_due = (s->series_every && s->step % s->series_every == 0) || last;
    /* Scanned before anything is written, so that no output step holds a NaN. */
    if (s->step % s->time.check_every == 0 || state_due || series_due) rc = check_finite(s);
    if (rc == CSPH_OK && state_due) rc = write_state(s);
    if (rc == CSPH_OK && series_due) rc = write_series(s);
    progress(s, &last_print, 0);
  }
  if (rc == CSPH_OK) {
    progress(s, &last_print, 1);
    rc = finalize_all(s);
  } else if (s->progress) {
    fputc('\n', stderr);
  }
  csk_err close_err;
  csk_err_clear(&close_err);
  int crc = csk_out_close(&s->output, &close_err);
  if (rc == CSPH_OK && crc != CSPH_OK) rc = csk_err_set(&s->err, crc, "%s", close_err.msg);
  /* A failure keeps its own message; the summary's problem is reported only on success. */
  if (rc == CSPH_OK) return csk_write_summary(s, rc);
  csk_err saved = s->err;
  csk_write_summary(s, rc);
  s->err = saved;
  return rc;
}

static void json_probe_value(csk_buf *b, const csk_probe *pr, const csk_field *f) {
  if (f->ncomp == 1) {
    csk_json_number(b, probe_value(pr, f, 0));
    return;
  }
  csk_buf_puts(b, "[");
  for (int c = 0; c < f->ncomp; c++) {
    if (c) csk_buf_puts(b, ", ");
    csk_json_number(b, probe_value(pr, f, c));
  }
  csk_buf_puts(b, "]");
}

/* "smallest_step": the smallest step of the run, the scene's or one an instance reported
   through api->step_limit (a sub-step), with who and which term set it; "step_limits": each
   reporting instance's smallest. */
static void json_step_limits(const csph_session *s, csk_buf *b) {
  const csk_inst *best = NULL;
  for (int k = 0; k < s->n_order; k++)
    if (isfinite(s->order[k]->limit_dt) && (!best || s->order[k]->limit_dt < best->limit_dt))
      best = s->order[k];
  if (best == NULL && !(s->dt > 0)) return;
  csk_buf_puts(b, ",\n  \"smallest_step\": {\"dt\": ");
  if (best && !(s->dt > 0 && s->dt < best->limit_dt)) {
    csk_json_number(b, best->limit_dt);
    csk_buf_puts(b, ", \"instance\": ");
    csk_json_string(b, best->name);
    csk_buf_puts(b, ", \"term\": ");
    csk_json_string(b, best->limit_term);
  } else { /* the scene's step, from time.dt or an instance that named no term */
    csk_json_number(b, s->dt);
    csk_buf_puts(b, ", \"instance\": ");
    csk_json_string(b, s->dt_from ? s->dt_from : "");
    csk_buf_puts(b, ", \"term\": ");
    csk_json_string(b, s->dt_from && strcmp(s->dt_from, "time.dt") == 0 ? "time.dt" : "stable_dt");
  }
  csk_buf_puts(b, "}");
  if (best == NULL) return;
  csk_buf_puts(b, ",\n  \"step_limits\": {");
  int n = 0;
  for (int k = 0; k < s->n_order; k++) {
    const csk_inst *in = s->order[k];
    if (!isfinite(in->limit_dt)) continue;
    csk_buf_puts(b, n++ ? ", " : "");
    csk_json_string(b, in->name);
    csk_buf_puts(b, ": {\"dt\": ");
    csk_json_number(b, in->limit_dt);
    csk_buf_puts(b, ", \"term\": ");
    csk_json_string(b, in->limit_term);
    csk_buf_puts(b, "}");
  }
  csk_buf_puts(b, "}");
}

int csk_write_summary(csph_session *s, int status) {
  const char *dir = output_dir(s);
  csk_err e;
  csk_err_clear(&e);
  if (csk_mkdir_p(dir, &e) != CSPH_OK) return csk_err_set(&s->err, e.code, "%s", e.msg);
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  csk_buf b;
  csk_buf_init(&b);
  csk_buf_puts(&b, "{\n  \"scene\": ");
  csk_json_string(&b, s->scene_name);
  csk_buf_puts(&b, ",\n  \"status\": ");
  csk_json_string(&b, status == CSPH_OK ? "ok" : "failed");
  if (status != CSPH_OK) {
    csk_buf_puts(&b, ",\n  \"error\": ");
    csk_json_string(&b, s->err.msg);
    csk_buf_printf(&b, ",\n  \"exit_code\": %d", csph_exit_code(status));
  }
  if (s->stop_reason) {
    csk_buf_puts(&b, ",\n  \"stopped\": ");
    csk_json_string(&b, s->stop_reason);
  }
  csk_buf_printf(&b, ",\n  \"particles\": %lld", (long long)s->reg.n_global);
  csk_buf_printf(&b, ",\n  \"steps\": %lld", (long long)s->step);
  csk_buf_puts(&b, ",\n  \"simulated_time\": ");
  csk_json_number(&b, s->t);
  csk_buf_puts(&b, ",\n  \"dt\": ");
  csk_json_number(&b, s->dt);
  json_step_limits(s, &b);
  csk_buf_puts(&b, ",\n  \"wall_seconds\": ");
  csk_json_number(&b, csk_wall_seconds() - s->wall_start);
  csk_buf_puts(&b, ",\n  \"step_seconds\": ");
  csk_json_number(&b, s->wall_run > 0 ? csk_wall_seconds() - s->wall_run : 0);
  csk_buf_printf(&b, ",\n  \"threads\": %d", threads);
  csk_buf_puts(&b, ",\n  \"probes\": {");
  for (int p = 0; p < s->n_probes; p++) {
    const csk_probe *pr = &s->probes[p];
    csk_buf_puts(&b, p ? ",\n    " : "\n    ");
    csk_json_string(&b, pr->name);
    csk_buf_puts(&b, ": {\"reference\": [");
    for (int a = 0; a < 3; a++) {
      if (a) csk_buf_puts(&b, ", ");
      csk_json_number(&b, pr->ref[a]);
    }
    csk_buf_printf(&b, "], \"particle\": %lld, \"sample\": \"%s\", \"final\": {",
                   (long long)(s->reg.gid ? s->reg.gid[pr->particle] : pr->particle),
                   pr->sample == CSK_PROBE_MLS ? "mls" : "nearest");
    for (int c = 0; c < pr->n_cols; c++) {
      if (c) csk_buf_puts(&b, ", ");
      csk_json_string(&b, c == 0 ? "x" : pr->cols[c]->name);
      csk_buf_puts(&b, ": ");
      json_probe_value(&b, pr, pr->cols[c]);
    }
    csk_buf_puts(&b, "}}");
  }
  csk_buf_puts(&b, s->n_probes ? "\n  },\n  \"metrics\": {" : "},\n  \"metrics\": {");
  for (int m = 0; m < s->n_metrics; m++) {
    csk_buf_puts(&b, m ? ",\n    " : "\n    ");
    csk_json_string(&b, s->metrics[m].name);
    csk_buf_puts(&b, ": ");
    csk_json_number(&b, s->metrics[m].value);
  }
  csk_buf_puts(&b, s->n_metrics ? "\n  },\n  \"plugins\": [" : "},\n  \"plugins\": [");
  int first = 1;
  for (int i = 0; i < s->n_inst; i++) {
    const csk_inst *in = s->inst[i];
    csk_buf_puts(&b, first ? "\n    {\"instance\": " : ",\n    {\"instance\": ");
    first = 0;
    csk_json_string(&b, in->name);
    csk_buf_puts(&b, ", \"plugin\": ");
    csk_json_string(&b, in->desc->name);
    if (in->desc->step) {
      csk_buf_puts(&b, ", \"dt\": ");
      csk_json_number(&b, in->cadence * s->dt);
      csk_buf_printf(&b, ", \"cadence\": %lld, \"calls\": %d", (long long)in->cadence, in->n_calls);
    }
    csk_buf_puts(&b, "}");
  }
  csk_buf_puts(&b, first ? "],\n" : "\n  ],\n");
  csk_buf_printf(&b,
                 "  \"outputs\": {\"hdf5\": \"run.h5\", \"xdmf\": \"run.xdmf\", "
                 "\"series\": \"series.csv\", \"output_steps\": %lld}\n}\n",
                 (long long)s->output_steps);
  char *path = csk_arena_printf(&s->arena, "%s/summary.json", dir);
  int rc = b.failed ? CSPH_ERR_NOMEM : csk_write_file_atomic(path, csk_buf_str(&b), b.len, &e);
  csk_buf_free(&b);
  if (rc != CSPH_OK) return csk_err_set(&s->err, rc, "%s", e.msg);
  return CSPH_OK;
}
