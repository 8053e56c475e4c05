/*
 * Everything up to the first step: create the instances (a geometry adds particles),
 * allocate the fields, order the instances by the provides/requires graph, init them,
 * ask their stable steps and build the multi-rate schedule.
 *
 * Order: an instance runs after every instance that provides a field it requires; among
 * those ready, geometries come first, then the built-in `sph` section, then scene order. Instances
 * in a dependency cycle (mechanics <-> circulation) run in scene order; a field flowing backwards
 * along that order is read as it was after the previous step (explicit, staggered coupling).
 *
 * Steps: each stepping instance asks for a step (its section's `dt`, else its stable_dt
 * estimate). A fixed step above the instance's stable estimate is refused. The kernel
 * advances on the finest step (time.dt, or the smallest asked) and calls each instance
 * every `cadence` = floor(asked / finest) steps, advancing it by cadence * finest.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "cardiosph/plugin_util.h"
#include "session/session.h"

static csk_inst *top_of(csk_inst *in) {
  while (in->parent) in = in->parent;
  return in;
}

static int hook_failed(csph_session *s, csk_inst *in, const char *hook, int rc) {
  if (s->err.count == 0)
    csk_inst_error(in, rc, "its %s hook failed with status %d and no message", hook, rc);
  return rc;
}

static int create_one(csph_session *s, csk_inst *in) {
  if (in->desc->create == NULL) {
    in->created = 1;
    return CSPH_OK;
  }
  in->phase = CSK_PHASE_CREATE;
  in->created = 1; /* destroy runs from now on, also when create fails halfway */
  int rc = in->desc->create(&in->ctx, in->config, &in->state);
  in->phase = CSK_PHASE_NONE;
  if (rc != CSPH_OK) return hook_failed(s, in, "create", rc);
  return CSPH_OK;
}

static int init_tree(csph_session *s, csk_inst *top) {
  /* Sub-plug-ins first (they precede their parent in s->inst), then the instance. */
  for (int i = 0; i < s->n_inst; i++) {
    csk_inst *in = s->inst[i];
    if (top_of(in) != top || in->desc->init == NULL) continue;
    in->phase = CSK_PHASE_INIT;
    int rc = in->desc->init(&in->ctx, in->state);
    in->phase = CSK_PHASE_NONE;
    if (rc != CSPH_OK) return hook_failed(s, in, "init", rc);
  }
  return CSPH_OK;
}

/* Whether `to` is reachable from `from` along edges between instances not yet placed. */
static int reaches(const unsigned char *edge, const unsigned char *done, int n, int from, int to,
                   unsigned char *seen) {
  memset(seen, 0, (size_t)n);
  int stack[256], top = 0;
  stack[top++] = from;
  while (top > 0) {
    int q = stack[--top];
    for (int r = 0; r < n; r++) {
      if (!edge[q * n + r] || done[r] || seen[r]) continue;
      if (r == to) return 1;
      seen[r] = 1;
      if (top < 256) stack[top++] = r;
    }
  }
  return 0;
}

static int build_order(csph_session *s) {
  int n = 0;
  for (int i = 0; i < s->n_inst; i++) n += s->inst[i]->parent == NULL;
  s->order = csk_arena_alloc(&s->arena, sizeof *s->order * (size_t)(n ? n : 1));
  csk_inst **nodes = csk_arena_alloc(&s->arena, sizeof *nodes * (size_t)(n ? n : 1));
  unsigned char *edge = csk_arena_alloc(&s->arena, (size_t)(n ? n : 1) * (size_t)(n ? n : 1));
  unsigned char *done = csk_arena_alloc(&s->arena, (size_t)(n ? n : 1));
  unsigned char *seen = csk_arena_alloc(&s->arena, (size_t)(n ? n : 1));
  if (!s->order || !nodes || !edge || !done || !seen) return CSPH_ERR_NOMEM;
  int k = 0;
  for (int i = 0; i < s->n_inst; i++)
    if (s->inst[i]->parent == NULL) nodes[k++] = s->inst[i];
  for (int f = 0; f < s->reg.n_fields; f++) {
    const csk_field *fd = s->reg.fields[f];
    if (!fd->allocated || !fd->provider) continue;
    csk_inst *from = top_of(fd->provider->owner);
    for (int d = 0; d < fd->n_decls; d++) {
      if (fd->decls[d].provides) continue;
      csk_inst *to = top_of(fd->decls[d].owner);
      if (to == from) continue;
      int a = -1, b = -1;
      for (int q = 0; q < n; q++) {
        if (nodes[q] == from) a = q;
        if (nodes[q] == to) b = q;
      }
      if (a >= 0 && b >= 0) edge[a * n + b] = 1;
    }
  }
  for (int placed = 0; placed < n; placed++) {
    int pick = -1, cycle = 0;
    for (int q = 0; q < n; q++) {
      if (done[q]) continue;
      int ready = 1;
      for (int p = 0; p < n && ready; p++) ready = !(edge[p * n + q] && !done[p]);
      if (ready && (pick < 0 || nodes[q]->order_key < nodes[pick]->order_key)) pick = q;
    }
    if (pick < 0) {
      /* Only cycles remain ahead: break one at its first instance in scene order. */
      cycle = 1;
      for (int q = 0; q < n; q++)
        if (!done[q] && (pick < 0 || nodes[q]->order_key < nodes[pick]->order_key) &&
            reaches(edge, done, n, q, q, seen))
          pick = q;
    }
    if (cycle && !s->quiet) {
      fprintf(stderr,
              "[kernel] dependency cycle: %s runs first and reads, as they were after "
              "the previous step, the fields of",
              nodes[pick]->name);
      for (int q = 0; q < n; q++)
        if (q != pick && !done[q] && reaches(edge, done, n, pick, q, seen) &&
            reaches(edge, done, n, q, pick, seen))
          fprintf(stderr, " %s", nodes[q]->name);
      fputc('\n', stderr);
    }
    done[pick] = 1;
    s->order[placed] = nodes[pick];
  }
  s->n_order = n;
  return CSPH_OK;
}

static int check_volumes(csph_session *s) {
  csk_field *V = csk_reg_find(&s->reg, "volume");
  if (V == NULL || V->data == NULL) return CSPH_OK;
  const double *v = V->data;
  for (csph_index i = 0; i < s->reg.n_owned; i++)
    if (!(v[i] > 0) || !isfinite(v[i]))
      return csk_err_set(&s->err, CSPH_ERR_INPUT,
                         "particle %lld has reference volume %g, provided by %s: a volume must "
                         "be positive. Hint: give volumes in the cloud file, or set "
                         "sph.volumes: shepard",
                         (long long)s->reg.gid[i], v[i],
                         V->provider ? V->provider->owner_name : "nothing");
  return CSPH_OK;
}

/* Did the geometry give no volume at all (every one NaN: a cloud file without volumes)? */
static int volumes_absent(const csph_session *s) {
  const csk_field *V = csk_reg_find(&s->reg, "volume");
  if (V == NULL || V->data == NULL || s->reg.n_owned == 0) return 0;
  const double *v = V->data;
  for (csph_index i = 0; i < s->reg.n_owned; i++)
    if (!isnan(v[i])) return 0;
  return 1;
}

static int schedule(csph_session *s) {
  char a[48], b[48];
  int steppers = 0;
  double finest = INFINITY;
  for (int k = 0; k < s->n_order; k++) {
    csk_inst *in = s->order[k];
    if (in->desc->step == NULL) continue;
    steppers++;
    if (in->desc->stable_dt) {
      double dt = INFINITY;
      in->phase = CSK_PHASE_STABLE;
      int rc = in->desc->stable_dt(&in->ctx, in->state, &dt);
      in->phase = CSK_PHASE_NONE;
      if (rc != CSPH_OK) return hook_failed(s, in, "stable_dt", rc);
      if (!(dt > 0))
        return csk_inst_error(in, CSPH_ERR_INTERNAL, "stable_dt returned %g, not > 0", dt);
      in->dt_stable = dt;
    }
    int substeps = (in->desc->flags & CSPH_PLUGIN_SUBSTEPS) != 0;
    if (in->dt_fixed > 0 && in->dt_fixed > in->dt_stable * (1 + 1e-12) && !substeps) {
      csk_fmt_seconds(a, sizeof a, in->dt_fixed);
      csk_fmt_seconds(b, sizeof b, in->dt_stable);
      return csk_err_set(&s->err, CSPH_ERR_INPUT,
                         "%s: the fixed step %s exceeds its stability limit %s by %.0f%% "
                         "(factor %.3g): lower %s.dt or remove it to use the stable step",
                         in->label, a, b, 100 * (in->dt_fixed / in->dt_stable - 1),
                         in->dt_fixed / in->dt_stable, in->name);
    }
    in->dt_chosen = in->dt_fixed > 0 ? in->dt_fixed : (substeps ? INFINITY : in->dt_stable);
    if (in->dt_chosen < finest) {
      finest = in->dt_chosen;
      s->dt_from = in->name;
    }
  }
  if (s->time.dt > 0) {
    for (int k = 0; k < s->n_order; k++) {
      csk_inst *in = s->order[k];
      if (in->desc->step == NULL || in->dt_fixed > 0 || (in->desc->flags & CSPH_PLUGIN_SUBSTEPS))
        continue;
      if (s->time.dt > in->dt_stable * (1 + 1e-12)) {
        csk_fmt_seconds(a, sizeof a, s->time.dt);
        csk_fmt_seconds(b, sizeof b, in->dt_stable);
        return csk_err_set(&s->err, CSPH_ERR_INPUT,
                           "time.dt = %s exceeds the stability limit %s of %s by %.0f%% "
                           "(factor %.3g): lower time.dt, or set 0 to use the stable step",
                           a, b, in->label, 100 * (s->time.dt / in->dt_stable - 1),
                           s->time.dt / in->dt_stable);
      }
    }
    finest = s->time.dt;
    s->dt_from = "time.dt";
  }
  if (steppers == 0 || s->time.end <= 0) {
    s->dt = isfinite(finest) ? finest : 0;
    s->n_steps = 0;
  } else {
    if (!isfinite(finest))
      return csk_err_set(&s->err, CSPH_ERR_INPUT,
                         "no plug-in sets a time step and time.dt is 0: set time.dt");
    s->dt = finest;
    double steps = ceil(s->time.end / s->dt - 1e-9);
    if (!(steps <= 1e15)) {
      csk_fmt_seconds(a, sizeof a, s->dt);
      return csk_err_set(&s->err, CSPH_ERR_INPUT,
                         "time.end / dt = %.3g steps of %s (from %s): too many; shorten "
                         "time.end or enlarge the step",
                         steps, a, s->dt_from);
    }
    s->n_steps = (int64_t)steps;
  }
  for (int k = 0; k < s->n_order; k++) {
    csk_inst *in = s->order[k];
    if (in->desc->step == NULL) continue;
    double c = isfinite(in->dt_chosen) && s->dt > 0 ? floor(in->dt_chosen / s->dt + 1e-9) : 1;
    in->cadence = c < 1 ? 1 : (int64_t)c;
  }
  s->out_every = s->out.every > 0 && s->dt > 0 ? llround(fmax(1, s->out.every / s->dt)) : 0;
  s->series_every = s->out.series_every > 0 && s->dt > 0
                        ? llround(fmax(1, s->out.series_every / s->dt))
                        : s->out_every;
  return CSPH_OK;
}

static const csk_field *position_field(csph_session *s) {
  csk_field *x = csk_reg_find(&s->reg, "x");
  if (x && x->allocated && x->elem == CSPH_VEC3) return x;
  csk_field *X = csk_reg_find(&s->reg, "X");
  if (X && X->allocated && X->elem == CSPH_VEC3) return X;
  return NULL;
}

/* Moving-least-squares weights of an mls probe over its CSK_PROBE_MLS_POINTS nearest
   particles in X (plugin_util.h): exact for fields linear in X. */
static int probe_weights(csph_session *s, csk_probe *pr, const csph_grid *g, const double *X,
                         csph_index n) {
  enum { K = CSK_PROBE_MLS_POINTS };
  if (n < 4)
    return csk_err_set(&s->err, CSPH_ERR_INPUT,
                       "probe '%s' (sample: mls) needs at least 4 particles", pr->name);
  csph_index best[K];
  double d2[K];
  int have = csph_grid_nearest(g, X, pr->ref, K, best, d2);
  pr->index = csk_arena_alloc(&s->arena, sizeof *pr->index * (size_t)have);
  pr->weight = csk_arena_alloc(&s->arena, sizeof *pr->weight * (size_t)have);
  if (pr->index == NULL || pr->weight == NULL) return CSPH_ERR_NOMEM;
  if (!csph_mls_weights(X, have, best, d2, pr->ref, pr->weight))
    return csk_err_set(&s->err, CSPH_ERR_INPUT,
                       "probe '%s' (sample: mls): its nearest particles lie on a plane or a "
                       "line, so no linear fit; use sample: nearest",
                       pr->name);
  for (int k = 0; k < have; k++) pr->index[k] = best[k];
  pr->n_weights = have;
  return CSPH_OK;
}

static int setup_probes(csph_session *s) {
  if (s->n_probes == 0) return CSPH_OK;
  const csk_field *X = csk_reg_find(&s->reg, "X");
  const csk_field *pos = position_field(s);
  if (X == NULL || !X->allocated || s->reg.n_owned == 0)
    return csk_err_set(&s->err, CSPH_ERR_INPUT,
                       "probes need particles with reference positions X: add a geometry");
  const double *Xd = X->data;
  csph_grid g;
  int rc = csph_grid_over(&g, Xd, s->reg.n_owned, 2.0);
  if (rc != CSPH_OK) return csk_err_set(&s->err, rc, "probes: no grid over the particles");
  for (int p = 0; p < s->n_probes && rc == CSPH_OK; p++) {
    csk_probe *pr = &s->probes[p];
    double best;
    csph_grid_nearest(&g, Xd, pr->ref, 1, &pr->particle, &best);
    if (pr->sample == CSK_PROBE_MLS) rc = probe_weights(s, pr, &g, Xd, s->reg.n_owned);
    if (rc != CSPH_OK) break;
    int cap = s->reg.n_fields + 1;
    pr->cols = csk_arena_alloc(&s->arena, sizeof *pr->cols * (size_t)cap);
    if (pr->cols == NULL) rc = CSPH_ERR_NOMEM;
    if (rc != CSPH_OK) break;
    pr->cols[pr->n_cols++] = pos;
    for (int f = 0; f < s->reg.n_fields; f++) {
      const csk_field *fd = s->reg.fields[f];
      if (!fd->allocated || fd->scope != CSPH_PER_PARTICLE || fd == pos) continue;
      int want = pr->fields.n == 0;
      for (int k = 0; k < pr->fields.n; k++) want |= strcmp(pr->fields.v[k], fd->name) == 0;
      if (want) pr->cols[pr->n_cols++] = fd;
    }
  }
  csph_grid_free(&g);
  return rc;
}

static const char *comp_suffix(int ncomp, int c) {
  static const char *v3[] = {"x", "y", "z"};
  static const char *m3[] = {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"};
  return ncomp == 3 ? v3[c] : ncomp == 9 ? m3[c] : "";
}

static int setup_series(csph_session *s) {
  int cap = 0;
  for (int f = 0; f < s->reg.n_fields; f++)
    if (s->reg.fields[f]->allocated && s->reg.fields[f]->scope == CSPH_GLOBAL)
      cap += s->reg.fields[f]->ncomp;
  for (int p = 0; p < s->n_probes; p++)
    for (int c = 0; c < s->probes[p].n_cols; c++) cap += s->probes[p].cols[c]->ncomp;
  s->series_names = csk_arena_alloc(&s->arena, sizeof *s->series_names * (size_t)(cap + 1));
  s->series_row = csk_arena_alloc(&s->arena, sizeof *s->series_row * (size_t)(cap + 1));
  if (!s->series_names || !s->series_row) return CSPH_ERR_NOMEM;
  for (int f = 0; f < s->reg.n_fields; f++) {
    const csk_field *fd = s->reg.fields[f];
    if (!fd->allocated || fd->scope != CSPH_GLOBAL) continue;
    for (int c = 0; c < fd->ncomp; c++)
      s->series_names[s->n_series++] =
          fd->ncomp == 1
              ? fd->name
              : csk_arena_printf(&s->arena, "%s.%s", fd->name, comp_suffix(fd->ncomp, c));
  }
  for (int p = 0; p < s->n_probes; p++)
    for (int k = 0; k < s->probes[p].n_cols; k++) {
      const csk_field *fd = s->probes[p].cols[k];
      const char *fname = k == 0 ? "x" : fd->name; /* the position reads as x */
      for (int c = 0; c < fd->ncomp; c++)
        s->series_names[s->n_series++] =
            fd->ncomp == 1 ? csk_arena_printf(&s->arena, "%s.%s", s->probes[p].name, fname)
                           : csk_arena_printf(&s->arena, "%s.%s.%s", s->probes[p].name, fname,
                                              comp_suffix(fd->ncomp, c));
    }
  return CSPH_OK;
}

int csk_prepare(csph_session *s) {
#ifdef _OPENMP
  if (s->threads > 0) omp_set_num_threads(s->threads);
#endif
  for (int i = 0; i < s->n_inst; i++) CSK_TRY(&s->err, create_one(s, s->inst[i]));
  CSK_TRY(&s->err, csk_reg_allocate(&s->reg, &s->err));
  CSK_TRY(&s->err, build_order(s));
  /* Volumes are checked once final: after the geometry, or after sph replaced them. A
     geometry that gives none (all NaN) gets Shepard volumes from sph, which comes after it. */
  s->volumes_shepard =
      s->sph && ((const csk_sph_cfg *)s->sph->config)->volumes == CSK_VOLUMES_SHEPARD;
  for (int k = 0; k < s->n_order; k++) {
    CSK_TRY(&s->err, init_tree(s, s->order[k]));
    int geometry = s->order[k]->desc->kind == CSPH_KIND_GEOMETRY;
    if (geometry && !s->volumes_shepard && s->sph && volumes_absent(s)) s->volumes_shepard = 2;
    if (s->volumes_shepard ? s->order[k] == s->sph : geometry) CSK_TRY(&s->err, check_volumes(s));
  }
  CSK_TRY(&s->err, schedule(s));
  CSK_TRY(&s->err, setup_probes(s));
  CSK_TRY(&s->err, setup_series(s));
  return CSPH_OK;
}

/* ---- SPH services for the API ------------------------------------------------------ */

int csk_sph_neighbours(csph_session *s, csk_inst *caller, const csph_nbr_request *req,
                       csk_nbr **out) {
  const csk_sph_cfg *c = s->sph ? s->sph->config : NULL;
  const csk_inst *kin = NULL;
  if (req && req->kernel) {
    kin = req->kernel->inst;
    if (kin->parent != caller)
      return csk_inst_error(caller, CSPH_ERR_INTERNAL,
                            "neighbours(): the kernel must be one of its own sub-plug-ins");
  } else if (c) {
    kin = c->kernel->inst;
  }
  double support = req && req->support_radius > 0 ? req->support_radius : 0;
  int target = req && req->target_neighbours > 0 ? req->target_neighbours : 0;
  if (support == 0 && target == 0 && c) {
    support = c->support_radius;
    target = (int)c->neighbours;
  }
  if (kin == NULL || (support == 0 && target == 0 && !(c && c->smoothing_length > 0)))
    return csk_inst_error(caller, CSPH_ERR_INPUT,
                          "needs SPH neighbours: add an 'sph' section to the scene (kernel and "
                          "smoothing_length, support_radius or neighbours)");
  if (kin->desc->iface_name == NULL || strcmp(kin->desc->iface_name, CSPH_KERNEL_IFACE) != 0 ||
      kin->desc->iface_version != CSPH_KERNEL_IFACE_VERSION)
    return csk_inst_error(caller, CSPH_ERR_ABI, "%s does not implement %s version %u",
                          kin->desc->name, CSPH_KERNEL_IFACE, CSPH_KERNEL_IFACE_VERSION);
  const csph_kernel_fn *kfn = kin->desc->iface;
  if (support == 0 && target == 0) support = c->smoothing_length * kfn->support;
  for (csk_nbr *q = s->nbrs; q; q = q->next)
    if (q->kernel_key == kin->desc && q->fixed_support == support && q->target == target) {
      *out = q;
      return CSPH_OK;
    }
  csk_field *X = csk_reg_find(&s->reg, "X");
  if (X == NULL || X->data == NULL)
    return csk_inst_error(caller, CSPH_ERR_INPUT,
                          "needs SPH neighbours, which need reference positions X from a "
                          "geometry");
  csk_nbr *nb;
  CSK_TRY(&s->err, csk_nbr_build(X->data, s->reg.n_owned, kfn, kin->desc->name, support, target,
                                 s->reg.gid, &nb, &s->err));
  nb->kernel_key = kin->desc;
  nb->next = s->nbrs;
  s->nbrs = nb;
  if (nb->pub.min_count == 0 && s->reg.n_owned > 1) {
    for (csph_index i = 0; i < nb->pub.n; i++)
      if (nb->offset[i + 1] == nb->offset[i]) {
        const double *x = (const double *)X->data + 3 * i;
        return csk_err_set(&s->err, CSPH_ERR_INPUT,
                           "particle %lld at (%g, %g, %g) m has no neighbour within the "
                           "support radius %g m: it is isolated. Hint: remove it from the "
                           "cloud or enlarge the support",
                           (long long)s->reg.gid[i], x[0], x[1], x[2], nb->support[i]);
      }
  }
  *out = nb;
  return CSPH_OK;
}

int csk_sph_set_surface(csph_session *s, csk_inst *caller, csk_pset *set) {
  const csk_sph_cfg *c = s->sph ? s->sph->config : NULL;
  int want_indicator = c && c->surfaces == CSK_SURFACES_INDICATOR;
  if (set->normal && set->area && (!want_indicator || set->estimated)) return CSPH_OK;
  csk_nbr *nb;
  CSPH_TRY(csk_sph_neighbours(s, caller, NULL, &nb));
  const csph_corrected *corr;
  CSPH_TRY(caller->ctx.api->corrected(&caller->ctx, &nb->pub, &corr));
  csk_field *V = csk_reg_find(&s->reg, "volume"), *X = csk_reg_find(&s->reg, "X");
  double *normal = malloc(sizeof *normal * 3 * (size_t)(set->n ? set->n : 1));
  double *area = malloc(sizeof *area * (size_t)(set->n ? set->n : 1));
  if (!normal || !area) {
    free(normal);
    free(area);
    return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
  }
  int rc = csk_sph_surface(nb, X->data, V->data, s->reg.n_total, set->index, set->n, normal, area,
                           &s->err);
  if (rc != CSPH_OK) {
    free(normal);
    free(area);
    return rc;
  }
  /* In place where the set had arrays, so that pointers plug-ins took earlier stay valid
     (plugin.h, csph_set): only their values change. */
  if (set->normal) {
    memcpy(set->normal, normal, sizeof *normal * 3 * (size_t)set->n);
    free(normal);
  } else {
    set->normal = normal;
  }
  if (set->area) {
    memcpy(set->area, area, sizeof *area * (size_t)set->n);
    free(area);
  } else {
    set->area = area;
  }
  set->estimated = 1;
  return CSPH_OK;
}
