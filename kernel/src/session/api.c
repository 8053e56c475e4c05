/*
 * The csph_api table handed to plug-ins. Each entry maps the calling instance (the ctx
 * is the first member of csk_inst) to the session and checks what the instance may do:
 * only declared fields, writes only to provided ones, particles only from a geometry's
 * create hook.
 */
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"

csk_inst *csk_inst_of(csph_ctx *ctx) { return (csk_inst *)(void *)ctx; }

static int running(const csk_inst *in) {
  return in->phase == CSK_PHASE_STEP || in->phase == CSK_PHASE_FINALIZE;
}

static void when(const csk_inst *in, char *out, size_t size) {
  if (running(in)) {
    char ts[48];
    csk_fmt_seconds(ts, sizeof ts, in->s->t);
    snprintf(out, size, "at t = %s (step %lld), ", ts, (long long)in->s->step);
  } else {
    out[0] = '\0';
  }
}

static int vinst_error(csk_inst *in, int code, const char *fmt, va_list ap) {
  char msg[2048], at[96];
  vsnprintf(msg, sizeof msg, fmt, ap);
  when(in, at, sizeof at);
  return csk_err_set(&in->s->err, code, "%splug-in %s: %s", at, in->label, msg);
}

int csk_inst_error(csk_inst *in, int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vinst_error(in, code, fmt, ap);
  va_end(ap);
  return code;
}

static int api_error(csph_ctx *ctx, int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vinst_error(csk_inst_of(ctx), code, fmt, ap);
  va_end(ap);
  return code;
}

static const double *position_of(csph_session *s, csph_index i, const char **which) {
  csk_field *x = csk_reg_find(&s->reg, "x");
  if (x && x->data && x->elem == CSPH_VEC3) {
    *which = "x";
    return (const double *)x->data + 3 * i;
  }
  csk_field *X = csk_reg_find(&s->reg, "X");
  if (X && X->data && X->elem == CSPH_VEC3) {
    *which = "X";
    return (const double *)X->data + 3 * i;
  }
  return NULL;
}

static int api_fail_at(csph_ctx *ctx, int code, csph_index i, const char *hint, const char *fmt,
                       ...) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  char msg[2048], at[96], where[256] = "";
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  when(in, at, sizeof at);
  if (i >= 0 && i < s->reg.n_total) {
    const char *which = NULL;
    const double *p = position_of(s, i, &which);
    csph_gid g = s->reg.gid ? s->reg.gid[i] : i;
    if (p)
      snprintf(where, sizeof where, " at particle %lld (%s = (%.6g, %.6g, %.6g) m)", (long long)g,
               which, p[0], p[1], p[2]);
    else
      snprintf(where, sizeof where, " at particle %lld", (long long)g);
  }
  return csk_err_set(&s->err, code, "%s%splug-in %s: %s%s%s%s",
                     code == CSPH_ERR_NUMERIC ? "numerical failure " : "", at, in->label, msg,
                     where, hint ? ". Hint: " : "", hint ? hint : "");
}

static void api_log(csph_ctx *ctx, int level, const char *fmt, ...) {
  csk_inst *in = csk_inst_of(ctx);
  if (level < CSPH_LOG_WARN && in->s->quiet) return;
  if (level == CSPH_LOG_DEBUG && getenv("CARDIOSPH_DEBUG") == NULL) return;
  char msg[2048];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  fprintf(stderr, "%s[%s] %s\n", level == CSPH_LOG_WARN ? "warning: " : "", in->name, msg);
}

static int api_particles_add(csph_ctx *ctx, csph_index n) {
  csk_inst *in = csk_inst_of(ctx);
  if (in->phase != CSK_PHASE_CREATE || in->desc->kind != CSPH_KIND_GEOMETRY)
    return csk_inst_error(in, CSPH_ERR_INTERNAL,
                          "particles_add is for geometry plug-ins, in their create hook");
  return csk_reg_add_particles(&in->s->reg, n, &in->s->err);
}

static int api_particles(csph_ctx *ctx, csph_particles *out) {
  csk_inst *in = csk_inst_of(ctx);
  csk_reg *r = &in->s->reg;
  out->n_owned = r->n_owned;
  out->n_total = r->n_total;
  out->n_global = r->n_global;
  out->gid = r->gid;
  return CSPH_OK;
}

int csk_field_name_expand(const csk_inst *in, const char *name, char *buf, size_t size,
                          const char **missing, size_t *missing_len) {
  size_t len = 0;
  for (const char *p = name; *p;) {
    const char *add = p;
    size_t n = 1;
    if (*p == '{') {
      const char *close = strchr(p, '}');
      if (close == NULL) return -2;
      const char *key = p + 1;
      size_t klen = (size_t)(close - key);
      add = NULL;
      if (klen == 8 && strncmp(key, "instance", 8) == 0) add = in->name;
      for (const csph_param *q = in->desc->params; add == NULL && q && q->name; q++)
        if (q->type == CSPH_P_STRING && strlen(q->name) == klen && strncmp(q->name, key, klen) == 0)
          add = *(const char *const *)(const void *)((const char *)in->config + q->offset);
      if (add == NULL || add[0] == '\0') {
        *missing = key;
        *missing_len = klen;
        return -1;
      }
      n = strlen(add);
      p = close + 1;
    } else {
      p++;
    }
    if (len + n + 1 > size) return -2;
    memcpy(buf + len, add, n);
    len += n;
  }
  buf[len] = '\0';
  return 0;
}

/* The field a plug-in names, in the template form of its table or already expanded. */
static csk_field *field_named(const csk_inst *in, const char *name) {
  char expanded[256];
  const char *missing;
  size_t mlen;
  if (strchr(name, '{') &&
      csk_field_name_expand(in, name, expanded, sizeof expanded, &missing, &mlen) == 0)
    name = expanded;
  return csk_reg_find(&in->s->reg, name);
}

static int api_field(csph_ctx *ctx, const char *name, int access, csph_view *out) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  memset(out, 0, sizeof *out);
  csk_field *f = field_named(in, name);
  const csk_decl *d = f ? csk_reg_decl_of(f, in) : NULL;
  if (d == NULL)
    return csk_inst_error(in, CSPH_ERR_INTERNAL,
                          "asked for field '%s', which it does not declare in its descriptor",
                          name);
  if ((access & CSPH_WRITE) && !d->provides)
    return csk_inst_error(in, CSPH_ERR_INTERNAL,
                          "asked to write field '%s', which it only requires", name);
  if (!s->reg.allocated_storage)
    return csk_inst_error(in, CSPH_ERR_INTERNAL,
                          "asked for field '%s' before fields exist (use init, not create)", name);
  out->elem = f->elem;
  out->scope = f->scope;
  out->ncomp = f->ncomp;
  out->n = f->scope == CSPH_GLOBAL ? 1 : s->reg.n_total;
  /* A provider that lost to another one, or an unneeded on-demand field, sees NULL. */
  int mine = !d->provides || f->provider == d;
  out->data = f->allocated && mine ? f->data : NULL;
  return CSPH_OK;
}

static int api_set_define(csph_ctx *ctx, const char *name, csph_index n, const csph_index *index,
                          const double *normal, const double *area) {
  csk_inst *in = csk_inst_of(ctx);
  if (!in->s->reg.allocated_storage)
    return csk_inst_error(in, CSPH_ERR_INTERNAL, "define sets in init, after create");
  return csk_reg_set_define(&in->s->reg, in->label, name, n, index, normal, area, &in->s->err);
}

static int api_set_get(csph_ctx *ctx, const char *name, unsigned need, csph_set *out) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  memset(out, 0, sizeof *out);
  csk_pset *set = csk_reg_set_find(&s->reg, name);
  if (set == NULL) {
    const char *names[256];
    size_t n = 0;
    csk_buf all;
    csk_buf_init(&all);
    for (int i = 0; i < s->reg.n_sets && n < 256; i++) {
      names[n++] = s->reg.sets[i]->name;
      csk_buf_printf(&all, "%s%s", i ? ", " : "", s->reg.sets[i]->name);
    }
    const char *sug = csk_suggest(name, names, n);
    int rc = sug ? csk_inst_error(in, CSPH_ERR_INPUT, "no particle set '%s'; did you mean '%s'?",
                                  name, sug)
                 : csk_inst_error(in, CSPH_ERR_INPUT, "no particle set '%s' (sets: %s)", name,
                                  all.len ? csk_buf_str(&all) : "none");
    csk_buf_free(&all);
    return rc;
  }
  if (need & CSPH_SET_SURFACE) CSPH_TRY(csk_sph_set_surface(s, in, set));
  out->name = set->name;
  out->n = set->n;
  out->index = set->index;
  out->normal = set->normal;
  out->area = set->area;
  return CSPH_OK;
}

static int api_neighbours(csph_ctx *ctx, const csph_nbr_request *req, const csph_neighbours **out) {
  csk_inst *in = csk_inst_of(ctx);
  csk_nbr *nb;
  CSPH_TRY(csk_sph_neighbours(in->s, in, req, &nb));
  *out = &nb->pub;
  return CSPH_OK;
}

static int api_corrected(csph_ctx *ctx, const csph_neighbours *pub, const csph_corrected **out) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  csk_nbr *nb = NULL;
  for (csk_nbr *q = s->nbrs; q; q = q->next)
    if (&q->pub == pub) nb = q;
  if (nb == NULL)
    return csk_inst_error(in, CSPH_ERR_INTERNAL, "corrected() needs a list from neighbours()");
  csk_field *X = csk_reg_find(&s->reg, "X"), *V = csk_reg_find(&s->reg, "volume");
  if (!X || !X->data || !V || !V->data)
    return csk_inst_error(in, CSPH_ERR_INPUT,
                          "corrected gradients need the fields X and volume from a geometry");
  int min_count = CSK_MIN_NEIGHBOURS, fallback = 0;
  double max_cond = CSK_MAX_CONDITION;
  if (s->sph) {
    const csk_sph_cfg *c = s->sph->config;
    min_count = (int)c->min_neighbours;
    max_cond = c->max_condition;
    fallback = c->ill_conditioned;
  }
  CSPH_TRY(
      csk_nbr_correct(nb, X->data, V->data, s->reg.gid, min_count, max_cond, fallback, &s->err));
  if (nb->n_uncorrected > 0)
    api_log(ctx, CSPH_LOG_WARN,
            "%d particle(s) keep the uncorrected kernel gradient (sph.ill_conditioned: "
            "uncorrected)",
            (int)nb->n_uncorrected);
  *out = &nb->corr;
  return CSPH_OK;
}

static int api_sub_open(csph_ctx *ctx, const csph_sub *sub, const char *iface, uint32_t version,
                        csph_sub_view *out) {
  csk_inst *in = csk_inst_of(ctx);
  memset(out, 0, sizeof *out);
  if (sub == NULL || sub->inst == NULL || sub->inst->parent != in)
    return csk_inst_error(in, CSPH_ERR_INTERNAL, "sub_open: not one of its sub-plug-ins");
  const csph_plugin *d = sub->inst->desc;
  if (d->iface_name == NULL || strcmp(d->iface_name, iface) != 0)
    return csk_inst_error(in, CSPH_ERR_INPUT, "%s is not a %s plug-in (it implements %s)", d->name,
                          iface, d->iface_name ? d->iface_name : "no interface");
  if (d->iface_version != version)
    return csk_inst_error(in, CSPH_ERR_ABI,
                          "%s implements %s version %u, but version %u is needed: rebuild it",
                          d->name, iface, (unsigned)d->iface_version, (unsigned)version);
  out->name = d->name;
  out->iface = d->iface;
  out->config = sub->inst->config;
  out->state = sub->inst->state;
  return CSPH_OK;
}

static int api_metric(csph_ctx *ctx, const char *name, double value) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  char *full = csk_arena_printf(&s->arena, "%s.%s", in->name, name);
  if (full == NULL) return CSPH_ERR_NOMEM;
  for (int i = 0; i < s->n_metrics; i++)
    if (strcmp(s->metrics[i].name, full) == 0) {
      s->metrics[i].value = value;
      return CSPH_OK;
    }
  if (s->n_metrics == s->cap_metrics) {
    int nc = s->cap_metrics ? 2 * s->cap_metrics : 16;
    csk_metric *nm = realloc(s->metrics, sizeof *nm * (size_t)nc);
    if (nm == NULL) return CSPH_ERR_NOMEM;
    s->metrics = nm;
    s->cap_metrics = nc;
  }
  s->metrics[s->n_metrics++] = (csk_metric){full, value};
  return CSPH_OK;
}

static int api_clock(csph_ctx *ctx, double *t, int64_t *step) {
  csk_inst *in = csk_inst_of(ctx);
  if (t) *t = in->s->t;
  if (step) *step = in->s->step;
  return CSPH_OK;
}

static int api_instances(csph_ctx *ctx, const char *iface, uint32_t version,
                         csph_instance_view *out, int max, int *n) {
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  int count = 0;
  for (int i = 0; i < s->n_inst; i++) {
    const csk_inst *q = s->inst[i];
    const csph_plugin *d = q->desc;
    if (q->parent || d->iface_name == NULL || strcmp(d->iface_name, iface) != 0) continue;
    if (d->iface_version != version)
      return csk_inst_error(in, CSPH_ERR_ABI,
                            "%s implements %s version %u, but version %u is needed: rebuild it",
                            q->label, iface, (unsigned)d->iface_version, (unsigned)version);
    if (count < max && out)
      out[count] = (csph_instance_view){q->name, d->name, d->iface, q->state, (csph_ctx *)&q->ctx};
    count++;
  }
  *n = count;
  return CSPH_OK;
}

static int api_stop(csph_ctx *ctx, const char *reason) {
  csk_inst *in = csk_inst_of(ctx);
  if (in->phase != CSK_PHASE_STEP)
    return csk_inst_error(in, CSPH_ERR_INTERNAL, "stop() is for the step hook");
  in->s->stop_reason = csk_arena_printf(&in->s->arena, "%s: %s", in->name, reason ? reason : "");
  return CSPH_OK;
}

static int api_reduce(csph_ctx *ctx, int op, double *values, int n) {
  if (op != CSPH_SUM && op != CSPH_MIN && op != CSPH_MAX)
    return csk_inst_error(csk_inst_of(ctx), CSPH_ERR_INTERNAL, "reduce: unknown operation %d", op);
  if (n < 0 || (n > 0 && values == NULL))
    return csk_inst_error(csk_inst_of(ctx), CSPH_ERR_INTERNAL, "reduce: %d values at %p", n,
                          (void *)values);
  /* One process owns every particle: the partial values are already the totals. A domain
     decomposition combines them across ranks here. */
  return CSPH_OK;
}

static int api_provider(csph_ctx *ctx, const char *field, const char *iface, uint32_t version,
                        csph_instance_view *out) {
  csk_inst *in = csk_inst_of(ctx);
  memset(out, 0, sizeof *out);
  csk_field *f = field_named(in, field);
  if (f == NULL || csk_reg_decl_of(f, in) == NULL)
    return csk_inst_error(in, CSPH_ERR_INTERNAL,
                          "asked for the provider of field '%s', which it does not declare", field);
  if (f->provider == NULL) return CSPH_OK;
  csk_inst *p = f->provider->owner;
  while (p->parent) p = p->parent;
  const csph_plugin *d = p->desc;
  *out = (csph_instance_view){p->name, d->name, NULL, p->state, &p->ctx};
  if (d->iface_name == NULL || iface == NULL || strcmp(d->iface_name, iface) != 0) return CSPH_OK;
  if (d->iface_version != version)
    return csk_inst_error(in, CSPH_ERR_ABI,
                          "%s implements %s version %u, but version %u is needed: rebuild it",
                          p->label, iface, (unsigned)d->iface_version, (unsigned)version);
  out->iface = d->iface;
  return CSPH_OK;
}

static int api_self(csph_ctx *ctx, csph_instance_view *out) {
  csk_inst *in = csk_inst_of(ctx);
  *out = (csph_instance_view){in->name, in->desc->name, in->desc->iface, in->state, ctx};
  return CSPH_OK;
}

static int api_step_limit(csph_ctx *ctx, double dt, const char *term) {
  csk_inst *in = csk_inst_of(ctx);
  if (!(dt > 0))
    return csk_inst_error(in, CSPH_ERR_INTERNAL, "step_limit: a step of %g s, not > 0", dt);
  if (dt < in->limit_dt) {
    in->limit_dt = dt;
    snprintf(in->limit_term, sizeof in->limit_term, "%s", term ? term : "");
  }
  return CSPH_OK;
}

const csph_api csk_api_table = {
    .abi_version = CSPH_ABI_VERSION,
    .size = sizeof(csph_api),
    .error = api_error,
    .fail_at = api_fail_at,
    .log = api_log,
    .particles_add = api_particles_add,
    .particles = api_particles,
    .field = api_field,
    .set_define = api_set_define,
    .set_get = api_set_get,
    .neighbours = api_neighbours,
    .corrected = api_corrected,
    .sub_open = api_sub_open,
    .metric = api_metric,
    .clock = api_clock,
    .instances = api_instances,
    .stop = api_stop,
    .reduce = api_reduce,
    .provider = api_provider,
    .self = api_self,
    .step_limit = api_step_limit,
};
