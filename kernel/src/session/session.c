/* The public session API (cardiosph.h) on top of scene, prepare and run. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "session/session.h"
#include "units/units.h"

const char *csph_version(void) { return CARDIOSPH_VERSION; }
unsigned csph_abi_version(void) { return CSPH_ABI_VERSION; }

int csph_exit_code(int status) {
  switch (status) {
  case CSPH_OK:
    return 0;
  case CSPH_ERR_INPUT:
  case CSPH_ERR_IO:
  case CSPH_ERR_ABI:
    return 1;
  case CSPH_ERR_NUMERIC:
    return 2;
  default:
    return 3;
  }
}

int csph_session_create(csph_session **out) {
  csph_session *s = calloc(1, sizeof *s);
  *out = s;
  if (s == NULL) return CSPH_ERR_NOMEM;
  csk_err_clear(&s->err);
  csk_reg_init(&s->reg, &s->arena);
  s->wall_start = csk_wall_seconds();
  return CSPH_OK;
}

void csph_session_destroy(csph_session **sp) {
  csph_session *s = sp ? *sp : NULL;
  if (s == NULL) return;
  if (s->output) {
    csk_err e;
    csk_err_clear(&e);
    csk_out_close(&s->output, &e);
  }
  /* Instances go before the libraries holding their code, parents before their subs. */
  for (int i = s->n_inst - 1; i >= 0; i--) {
    csk_inst *in = s->inst[i];
    if (in->created && in->desc->destroy) in->desc->destroy(in->state);
    if (in->lib) csk_loader_release(&s->loader, in->lib);
  }
  for (csk_nbr *nb = s->nbrs; nb;) {
    csk_nbr *next = nb->next;
    csk_nbr_free(nb);
    nb = next;
  }
  if (s->loader_ready) csk_loader_close_all(&s->loader);
  csk_reg_free(&s->reg);
  free(s->inst);
  free(s->metrics);
  free(s->overrides);
  free(s->plugin_dirs);
  free(s->scene_text);
  csk_arena_free(&s->arena);
  free(s);
  *sp = NULL;
}

static int before_load(csph_session *s, const char *what) {
  if (s->state == 0) return CSPH_OK;
  return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "%s must come before csph_session_load", what);
}

int csph_session_set_threads(csph_session *s, int threads) {
  if (threads < 0) return csk_err_set(&s->err, CSPH_ERR_INPUT, "--threads must be >= 1");
  s->threads = threads;
  return CSPH_OK;
}

int csph_session_set_quiet(csph_session *s, int quiet) {
  s->quiet = quiet;
  return CSPH_OK;
}

int csph_session_set_progress(csph_session *s, int progress) {
  s->progress = progress;
  return CSPH_OK;
}

int csph_session_set_output_dir(csph_session *s, const char *dir) {
  s->out_dir_opt = dir ? csk_arena_strdup(&s->arena, dir) : NULL;
  return CSPH_OK;
}

static int push_str(csph_session *s, const char ***v, int *n, int *cap, const char *x) {
  if (*n == *cap) {
    int nc = *cap ? *cap * 2 : 8;
    const char **nv = realloc(*v, sizeof *nv * (size_t)nc);
    if (nv == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
    *v = nv;
    *cap = nc;
  }
  (*v)[(*n)++] = csk_arena_strdup(&s->arena, x);
  return CSPH_OK;
}

int csph_session_add_override(csph_session *s, const char *assignment) {
  CSK_TRY(&s->err, before_load(s, "--set"));
  return push_str(s, &s->overrides, &s->n_overrides, &s->cap_overrides, assignment);
}

int csph_session_add_plugin_dir(csph_session *s, const char *dir) {
  CSK_TRY(&s->err, before_load(s, "a plug-in folder"));
  return push_str(s, &s->plugin_dirs, &s->n_plugin_dirs, &s->cap_plugin_dirs, dir);
}

int csph_session_load(csph_session *s, const char *scene_path) {
  if (s->state != 0)
    return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "a session loads one scene only");
  csk_err_clear(&s->err);
  int rc = csk_scene_load(s, scene_path);
  if (rc == CSPH_OK) s->state = 1;
  return rc;
}

int csph_session_prepare(csph_session *s) {
  if (s->state != 1)
    return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "prepare needs a loaded, unprepared scene");
  int rc = csk_prepare(s);
  if (rc == CSPH_OK) s->state = 2;
  return rc;
}

int csph_session_run(csph_session *s) {
  if (s->state == 1) CSK_TRY(&s->err, csph_session_prepare(s));
  if (s->state != 2) return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "run needs a prepared scene");
  s->state = 3;
  return csk_run(s);
}

const char *csph_session_error(const csph_session *s) { return s ? s->err.msg : ""; }

int csph_session_plugin_count(const csph_session *s) {
  int n = 0;
  for (csk_lib *l = s->loader.libs; l; l = l->next) n++;
  return n;
}

const char *csph_session_plugin_name(const csph_session *s, int i) {
  for (csk_lib *l = s->loader.libs; l; l = l->next, i--)
    if (i == 0) return l->desc->name;
  return NULL;
}

int csph_session_field_count(const csph_session *s) {
  int n = 0;
  for (int i = 0; i < s->reg.n_fields; i++) n += s->reg.fields[i]->allocated;
  return n;
}

const char *csph_session_field_name(const csph_session *s, int i) {
  for (int k = 0; k < s->reg.n_fields; k++)
    if (s->reg.fields[k]->allocated && i-- == 0) return s->reg.fields[k]->name;
  return NULL;
}

int csph_session_metric_count(const csph_session *s) { return s->n_metrics; }

const char *csph_session_metric_name(const csph_session *s, int i) {
  return i >= 0 && i < s->n_metrics ? s->metrics[i].name : NULL;
}

double csph_session_metric_value(const csph_session *s, int i) {
  return i >= 0 && i < s->n_metrics ? s->metrics[i].value : NAN;
}

int csph_session_param_real(csph_session *s, const char *key, double *value, const char **unit) {
  if (s->state < 1) return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "no scene is loaded");
  const char *dot = strrchr(key, '.');
  if (dot == NULL || dot == key || dot[1] == '\0')
    return csk_err_set(&s->err, CSPH_ERR_INPUT,
                       "'%s' is not a parameter key: expected instance.param, e.g. mech.law.C",
                       key);
  size_t n = (size_t)(dot - key);
  for (int i = 0; i < s->n_inst; i++) {
    const csk_inst *in = s->inst[i];
    if (strlen(in->name) != n || strncmp(in->name, key, n) != 0) continue;
    for (const csph_param *p = in->desc->params; p && p->name; p++) {
      if (strcmp(p->name, dot + 1) != 0) continue;
      if (p->type != CSPH_P_REAL) break;
      *value = *(const double *)((const char *)in->config + p->offset);
      if (unit) *unit = p->unit;
      return CSPH_OK;
    }
    return csk_err_set(&s->err, CSPH_ERR_INPUT,
                       "'%s': %s (%s) has no real parameter '%s' (see cardiosph plugins %s)", key,
                       in->name, in->desc->name, dot + 1, in->desc->name);
  }
  return csk_err_set(&s->err, CSPH_ERR_INPUT, "'%s': the scene has no instance '%.*s'", key, (int)n,
                     key);
}

int csph_session_report(csph_session *s, FILE *out) {
  if (s->state < 2) return csk_err_set(&s->err, CSPH_ERR_INTERNAL, "report needs a prepared scene");
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  fprintf(out, "scene        %s (%s)\n", s->scene_name, s->scene_path);
  if (s->description && *s->description) fprintf(out, "description  %s\n", s->description);
  fprintf(out, "particles    %lld\n", (long long)s->reg.n_global);
  fprintf(out, "plug-ins    ");
  for (int i = 0; i < s->n_inst; i++)
    fprintf(out, " %s=%s", s->inst[i]->name, s->inst[i]->desc->name);
  fprintf(out, "\nfields      ");
  for (int i = 0; i < s->reg.n_fields; i++) {
    const csk_field *f = s->reg.fields[i];
    if (f->allocated) fprintf(out, " %s", f->name);
  }
  fprintf(out, "\nsets        ");
  for (int i = 0; i < s->reg.n_sets; i++)
    fprintf(out, " %s(%d)", s->reg.sets[i]->name, (int)s->reg.sets[i]->n);
  fprintf(out, "\n");
  size_t nbr_bytes = 0;
  for (csk_nbr *nb = s->nbrs; nb; nb = nb->next) {
    nbr_bytes += nb->bytes;
    double hmin = 1e300, hmax = 0;
    for (csph_index i = 0; i < nb->pub.n; i++) {
      if (nb->support[i] < hmin) hmin = nb->support[i];
      if (nb->support[i] > hmax) hmax = nb->support[i];
    }
    fprintf(out,
            "neighbours   kernel %s, support %.4g..%.4g m: min %d, mean %.1f, max %d per "
            "particle, %lld pairs\n",
            nb->pub.kernel, nb->pub.n ? hmin : 0, hmax, (int)nb->pub.min_count, nb->pub.mean_count,
            (int)nb->pub.max_count, (long long)nb->pub.pairs);
  }
  char a[48], b[48];
  csk_fmt_seconds(a, sizeof a, s->dt);
  csk_fmt_seconds(b, sizeof b, s->time.end);
  fprintf(out, "time         end %s, finest step %s (from %s), %lld steps\n", b, a,
          s->dt_from ? s->dt_from : "none", (long long)s->n_steps);
  for (int k = 0; k < s->n_order; k++) {
    const csk_inst *in = s->order[k];
    if (in->desc->step == NULL) continue;
    char st[48], us[48];
    csk_fmt_seconds(st, sizeof st, in->dt_stable);
    csk_fmt_seconds(us, sizeof us, in->cadence * s->dt);
    fprintf(out, "  %-10s step %s every %lld finest step(s); stable limit %s%s\n", in->name, us,
            (long long)in->cadence, isfinite(in->dt_stable) ? st : "none",
            in->dt_fixed > 0 ? " (fixed dt)" : "");
  }
  fprintf(out, "order       ");
  for (int k = 0; k < s->n_order; k++) fprintf(out, " %s", s->order[k]->name);
  fprintf(out, "\nmemory       %.3g MB fields, %.3g MB neighbour data, %.3g MB other\n",
          (double)s->reg.field_bytes / 1e6, (double)nbr_bytes / 1e6, (double)s->arena.bytes / 1e6);
  fprintf(out, "threads      %d\n", threads);
  for (int p = 0; p < s->n_probes; p++) {
    const csk_probe *pr = &s->probes[p];
    const double *X = csk_reg_find(&s->reg, "X")->data;
    if (pr->sample == CSK_PROBE_MLS) {
      fprintf(out, "probe        %s at (%g, %g, %g) m -> mls over %d particles\n", pr->name,
              pr->ref[0], pr->ref[1], pr->ref[2], pr->n_weights);
      continue;
    }
    fprintf(out, "probe        %s at (%g, %g, %g) m -> particle %lld at (%g, %g, %g) m\n", pr->name,
            pr->ref[0], pr->ref[1], pr->ref[2], (long long)s->reg.gid[pr->particle],
            X[3 * pr->particle], X[3 * pr->particle + 1], X[3 * pr->particle + 2]);
  }
  return CSPH_OK;
}

int csph_value_parse(const char *text, const char *si_unit, double *value, char *why,
                     size_t why_size) {
  return csk_value_parse(text, si_unit, value, why, why_size);
}
