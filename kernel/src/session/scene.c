/*
 * Scene loading: YAML -> overrides -> kernel sections -> plug-in instances (with their
 * sub-plug-ins) -> probes -> field declarations and resolution. Problems are collected
 * rather than stopping at the first one, so a broken scene reports them all.
 *
 * Top-level keys: `scene` (name), `description`, `time`, `output`, `sph`, `probes`; every
 * other key is a plug-in instance whose name is the key and whose mapping names the
 * plug-in with `plugin:` and may fix its step with `dt:`.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cardiosph/plugin_util.h"
#include "session/session.h"

static const char *const kernel_sections[] = {"scene", "description", "time", "output",
                                              "sph",   "probes",      NULL};
static const char *const instance_reserved[] = {"plugin", "dt", NULL};
static const char *const sub_reserved[] = {"plugin", NULL};

typedef struct loading {
  csph_session *s;
  csk_inst *current; /* the instance whose parameters are being filled */
} loading;

static int mark_error(csph_session *s, const csk_ynode *at, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int mark_error(csph_session *s, const csk_ynode *at, const char *fmt, ...) {
  char where[512], msg[2048];
  csk_ymark_format(at ? at->mark : (csk_ymark){s->scene_path, 0, 0}, where, sizeof where);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return csk_err_set(&s->err, CSPH_ERR_INPUT, "%s: %s", where, msg);
}

static csk_inst *new_inst(csph_session *s, const char *name, csk_lib *lib, const csph_plugin *desc,
                          const csk_ynode *section, csk_inst *parent) {
  csk_inst *in = csk_arena_alloc(&s->arena, sizeof *in);
  if (in == NULL) return NULL;
  in->ctx.api = &csk_api_table;
  in->s = s;
  in->name = csk_arena_strdup(&s->arena, name);
  in->label = csk_arena_printf(&s->arena, "%s (%s)", name, desc->name);
  in->lib = lib;
  in->desc = desc;
  in->section = section;
  in->parent = parent;
  in->dt_stable = INFINITY;
  in->limit_dt = INFINITY;
  in->handle.inst = in;
  in->config = csk_arena_alloc(&s->arena, desc->config_size ? desc->config_size : 1);
  if (!in->name || !in->label || !in->config) return NULL;
  return in;
}

static int push_inst(csph_session *s, csk_inst *in) {
  if (s->n_inst == s->cap_inst) {
    int nc = s->cap_inst ? 2 * s->cap_inst : 16;
    csk_inst **ni = realloc(s->inst, sizeof *ni * (size_t)nc);
    if (ni == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
    s->inst = ni;
    s->cap_inst = nc;
  }
  in->order_key = s->n_inst;
  s->inst[s->n_inst++] = in;
  return CSPH_OK;
}

static void sub_json(void *user, csk_buf *b, const csph_sub *sub);

static int open_sub(void *user, const char *path, const csph_param *p, const char *name,
                    const csk_ynode *where, const csk_ynode *map, csph_sub **out);

static csk_params_env params_env(loading *ld) {
  return (csk_params_env){&ld->s->arena, &ld->s->err, ld->s->scene_dir, open_sub, sub_json, ld};
}

static int open_sub(void *user, const char *path, const csph_param *p, const char *name,
                    const csk_ynode *where, const csk_ynode *map, csph_sub **out) {
  loading *ld = user;
  csph_session *s = ld->s;
  csk_lib *lib;
  csk_err tmp;
  csk_err_clear(&tmp);
  if (csk_loader_open(&s->loader, name, s->scene_dir, &lib, &tmp) != CSPH_OK)
    return mark_error(s, where, "%s: %s", path, tmp.msg);
  if (strncmp(lib->desc->name, p->choices, strlen(p->choices)) != 0)
    return mark_error(s, where, "%s: %s is not a plug-in under %s", path, lib->desc->name,
                      p->choices);
  csk_inst *in = new_inst(s, path, lib, lib->desc, map, ld->current);
  if (in == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
  csk_inst *saved = ld->current;
  ld->current = in;
  csk_params_env env = params_env(ld);
  int rc = csk_params_fill(&env, path, lib->desc->name, lib->desc->params, map, sub_reserved,
                           in->config);
  ld->current = saved;
  if (rc != CSPH_OK) return rc;
  CSK_TRY(&s->err, push_inst(s, in)); /* after its own subs, before its parent */
  *out = &in->handle;
  return CSPH_OK;
}

static void sub_json(void *user, csk_buf *b, const csph_sub *sub) {
  const csk_inst *in = sub->inst;
  csk_buf_puts(b, "{\"plugin\": ");
  csk_json_string(b, in->desc->name);
  csk_buf_puts(b, ", \"parameters\": ");
  csk_params_json((csk_params_env *)user, b, in->desc->params, in->config);
  csk_buf_puts(b, "}");
}

/* The JSON list of instances and their parameters after defaults (run metadata). */
char *csk_plugins_json(csph_session *s);
char *csk_plugins_json(csph_session *s) {
  loading ld = {s, NULL};
  csk_params_env env = params_env(&ld);
  csk_buf b;
  csk_buf_init(&b);
  csk_buf_puts(&b, "[");
  int first = 1;
  for (int i = 0; i < s->n_inst; i++) {
    const csk_inst *in = s->inst[i];
    if (in->parent) continue; /* printed inside their parent */
    csk_buf_puts(&b, first ? "\n  {" : ",\n  {");
    first = 0;
    csk_buf_puts(&b, "\"instance\": ");
    csk_json_string(&b, in->name);
    csk_buf_puts(&b, ", \"plugin\": ");
    csk_json_string(&b, in->desc->name);
    csk_buf_puts(&b, ", \"version\": ");
    csk_json_string(&b, in->desc->version);
    csk_buf_puts(&b, ", \"file\": ");
    csk_json_string(&b, in->lib ? in->lib->path : "(built in)");
    if (in->dt_fixed > 0) {
      csk_buf_puts(&b, ", \"dt\": ");
      csk_json_number(&b, in->dt_fixed);
    }
    csk_buf_puts(&b, ", \"parameters\": ");
    csk_params_json(&env, &b, in->desc->params, in->config);
    csk_buf_puts(&b, "}");
  }
  csk_buf_puts(&b, "\n]\n");
  char *out = csk_arena_strdup(&s->arena, csk_buf_str(&b));
  csk_buf_free(&b);
  return out;
}

static int load_instance(csph_session *s, loading *ld, const csk_ynode *key, const csk_ynode *map) {
  const char *name = key->scalar;
  if (!csk_valid_name(name))
    return mark_error(s, key, "section name '%s' must use letters, digits, '_', '-' or '.'", name);
  if (map->type != CSK_Y_MAP) {
    const char *sug = csk_suggest(name, (const char *const *)kernel_sections, 6);
    if (sug) return mark_error(s, key, "unknown section '%s'; did you mean '%s'?", name, sug);
    return mark_error(s, key,
                      "section '%s' must be a mapping with a 'plugin' key, e.g. "
                      "'%s: {plugin: geometry/land_ellipsoid}'",
                      name, name);
  }
  const csk_ynode *pn = csk_ymap_get(map, "plugin");
  if (pn == NULL) {
    const char *sug = csk_suggest(name, (const char *const *)kernel_sections, 6);
    if (sug) return mark_error(s, key, "unknown section '%s'; did you mean '%s'?", name, sug);
    return mark_error(s, key, "section '%s' needs a 'plugin' key naming its plug-in", name);
  }
  if (pn->type != CSK_Y_SCALAR)
    return mark_error(s, pn, "%s.plugin: expected a plug-in name such as geometry/box", name);
  csk_lib *lib;
  csk_err tmp;
  csk_err_clear(&tmp);
  if (csk_loader_open(&s->loader, pn->scalar, s->scene_dir, &lib, &tmp) != CSPH_OK)
    return mark_error(s, pn, "%s: %s", name, tmp.msg);
  if (lib->desc->kind == CSPH_KIND_KERNEL || lib->desc->kind == CSPH_KIND_LAW ||
      lib->desc->kind == CSPH_KIND_SOLVER)
    return mark_error(s, pn,
                      "%s: %s is a %s plug-in, used through a parameter of another "
                      "(e.g. sph.kernel or a mechanics law), not as a section",
                      name, lib->desc->name, csk_kind_name(lib->desc->kind));
  for (int i = 0; i < s->n_inst; i++)
    if (strcmp(s->inst[i]->name, name) == 0)
      return mark_error(s, key, "instance name '%s' is used twice", name);
  csk_inst *in = new_inst(s, name, lib, lib->desc, map, NULL);
  if (in == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
  const csk_ynode *dtn = csk_ymap_get(map, "dt");
  int rc = CSPH_OK;
  if (dtn) {
    static const csph_param dt_param[] = {
        {"dt", CSPH_P_REAL, 0, NULL, "s", 0, INFINITY, NULL, "fixed step", CSPH_PF_MIN_OPEN},
        {NULL}};
    csk_ynode *one = csk_ynode_new(&s->arena, CSK_Y_MAP, map->mark);
    if (one == NULL) return CSPH_ERR_NOMEM;
    csk_ymap_put(&s->arena, one, csk_ymap_key(map, "dt"), (csk_ynode *)dtn);
    csk_params_env env = params_env(ld);
    rc = csk_params_fill(&env, name, lib->desc->name, dt_param, one, NULL, &in->dt_fixed);
    if (rc == CSPH_OK && lib->desc->step == NULL)
      rc = mark_error(s, dtn, "%s.dt: %s does not step, so it takes no dt", name, lib->desc->name);
  }
  ld->current = in;
  csk_params_env env = params_env(ld);
  int prc = csk_params_fill(&env, name, lib->desc->name, lib->desc->params, map, instance_reserved,
                            in->config);
  ld->current = NULL;
  if (rc == CSPH_OK) rc = prc;
  if (rc != CSPH_OK) return rc;
  CSK_TRY(&s->err, push_inst(s, in));
  /* Geometries init first: others read their particles and sets. */
  if (lib->desc->kind == CSPH_KIND_GEOMETRY) in->order_key -= 1000000;
  return CSPH_OK;
}

static int load_probes(csph_session *s, loading *ld, const csk_ynode *node) {
  if (node->type != CSK_Y_MAP)
    return mark_error(s, node,
                      "probes: expected a mapping of names to points, e.g. "
                      "'tip: [10 mm, 0.5 mm, 1 mm]'");
  static const csph_param probe_params[] = {
      CSPH_PARAM_VEC3_F(
          "at", csk_probe, ref, NULL, "m", 0, 0,
          "Reference point; the nearest particle in the reference configuration is probed.",
          CSPH_PF_REQUIRED),
      CSPH_PARAM_STRINGS("fields", csk_probe, fields, NULL,
                         "Fields to report; default every allocated per-particle field."),
      CSPH_PARAM_CHOICE(
          "sample", csk_probe, sample, "nearest", "nearest|mls",
          "nearest: the values of the particle nearest to `at`; mls: the values at `at` itself, "
          "a moving-least-squares fit (linear in X) over its nearest particles in the reference "
          "configuration, for comparing with a solution at that material point."),
      {NULL}};
  s->probes = csk_arena_alloc(&s->arena, sizeof *s->probes * (size_t)(node->n ? node->n : 1));
  if (s->probes == NULL) return CSPH_ERR_NOMEM;
  int rc = CSPH_OK;
  for (int i = 0; i < node->n; i++) {
    csk_probe *p = &s->probes[s->n_probes];
    p->name = node->keys[i]->scalar;
    p->where = node->keys[i];
    if (!csk_valid_name(p->name)) {
      rc = mark_error(s, p->where, "probe name '%s' must use letters, digits, '_', '-' or '.'",
                      p->name);
      continue;
    }
    const csk_ynode *v = node->items[i];
    const csk_ynode *map = v;
    if (v->type == CSK_Y_SEQ) {
      csk_ynode *wrap = csk_ynode_new(&s->arena, CSK_Y_MAP, v->mark);
      csk_ynode *k = csk_ynode_new(&s->arena, CSK_Y_SCALAR, v->mark);
      if (!wrap || !k) return CSPH_ERR_NOMEM;
      k->scalar = "at";
      csk_ymap_put(&s->arena, wrap, k, (csk_ynode *)v);
      map = wrap;
    }
    char *path = csk_arena_printf(&s->arena, "probes.%s", p->name);
    csk_params_env env = params_env(ld);
    if (csk_params_fill(&env, path, "probes", probe_params, map, NULL, p) != CSPH_OK)
      rc = CSPH_ERR_INPUT;
    else
      s->n_probes++;
  }
  return rc;
}

static void collect_hints(void *user, const char *field, csk_buf *out) {
  /* Which plug-ins on the path provide `field`: loaded into a separate loader so that the
     scene's own loader keeps only what the scene names. Runs on the error path only. */
  csph_session *s = user;
  csk_arena a = {0};
  csk_loader L;
  csk_err e;
  csk_err_clear(&e);
  if (csk_loader_init(&L, &a, s->plugin_dirs, s->n_plugin_dirs, &e) == CSPH_OK) {
    const char **names = NULL;
    int n = 0;
    csk_loader_scan(&L, &names, &n);
    int found = 0;
    for (int i = 0; i < n; i++) {
      csk_lib *lib;
      csk_err_clear(&e);
      if (csk_loader_open(&L, names[i], NULL, &lib, &e) != CSPH_OK) continue;
      for (const csph_field_spec *f = lib->desc->provides; f && f->name; f++)
        if (strcmp(f->name, field) == 0) {
          csk_buf_printf(out, "%s%s", found ? " or " : "", lib->desc->name);
          found++;
        }
    }
    free(names);
    csk_loader_close_all(&L);
  }
  csk_arena_free(&a);
}

/* The field table of an instance with its name templates expanded (the plug-in's own
   table when it has none). An optional or if-set field whose parameter is absent is left
   out. */
static int expand_fields(csph_session *s, const csk_inst *in, const csph_field_spec *table,
                         const csph_field_spec **out) {
  *out = table;
  int n = 0, templated = 0;
  for (const csph_field_spec *f = table; f && f->name; f++, n++)
    templated |= strchr(f->name, '{') != NULL;
  if (!templated) return CSPH_OK;
  csph_field_spec *copy = csk_arena_alloc(&s->arena, sizeof *copy * (size_t)(n + 1));
  if (copy == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
  int k = 0;
  for (const csph_field_spec *f = table; f->name; f++) {
    char buf[256];
    const char *missing = NULL;
    size_t mlen = 0;
    int rc = csk_field_name_expand(in, f->name, buf, sizeof buf, &missing, &mlen);
    if (rc == -1 && (f->flags & (CSPH_FF_OPTIONAL | CSPH_FF_IF_SET))) continue;
    if (rc == -1)
      return mark_error(s, in->section,
                        "%s: field '%s' is named after the parameter '%.*s', which has no "
                        "value: set %s.%.*s",
                        in->label, f->name, (int)mlen, missing, in->name, (int)mlen, missing);
    if (rc != 0 || !csk_valid_name(buf))
      return mark_error(s, in->section, "%s: field '%s' expands to an invalid name '%s'", in->label,
                        f->name, buf);
    copy[k] = *f;
    copy[k].name = csk_arena_strdup(&s->arena, buf);
    if (copy[k].name == NULL) return csk_err_set(&s->err, CSPH_ERR_NOMEM, "out of memory");
    k++;
  }
  memset(&copy[k], 0, sizeof copy[k]);
  *out = copy;
  return CSPH_OK;
}

static char *dir_of(csk_arena *a, const char *path) {
  const char *slash = strrchr(path, '/');
  if (slash == NULL) return csk_arena_strdup(a, ".");
  if (slash == path) return csk_arena_strdup(a, "/");
  return csk_arena_strndup(a, path, (size_t)(slash - path));
}

static char *stem_of(csk_arena *a, const char *path) {
  const char *base = strrchr(path, '/');
  base = base ? base + 1 : path;
  const char *dot = strrchr(base, '.');
  return csk_arena_strndup(a, base, dot && dot != base ? (size_t)(dot - base) : strlen(base));
}

int csk_scene_load(csph_session *s, const char *path) {
  s->scene_path = csk_arena_strdup(&s->arena, path);
  s->scene_dir = dir_of(&s->arena, path);
  size_t len;
  s->scene_text = csk_read_file(path, &len, &s->err);
  if (s->scene_text == NULL) return s->err.code;
  CSK_TRY(&s->err, csk_yaml_parse(&s->arena, s->scene_path, s->scene_text, len, &s->root, &s->err));
  if (s->root->type != CSK_Y_MAP)
    return mark_error(s, s->root, "a scene is a mapping of sections (time, geometry, ...)");
  for (int i = 0; i < s->n_overrides; i++)
    CSK_TRY(&s->err, csk_yaml_override(&s->arena, s->root, s->overrides[i], &s->err));

  const csk_ynode *name = csk_ymap_get(s->root, "scene");
  if (name && name->type != CSK_Y_SCALAR) mark_error(s, name, "scene: expected a name");
  s->scene_name = name && name->type == CSK_Y_SCALAR ? name->scalar : stem_of(&s->arena, path);
  if (!csk_valid_name(s->scene_name))
    mark_error(s, name,
               "the scene name '%s' must use letters, digits, '_', '-' or '.' (it names "
               "the output folder); set `scene:`",
               s->scene_name);
  const csk_ynode *desc = csk_ymap_get(s->root, "description");
  if (desc && desc->type != CSK_Y_SCALAR) mark_error(s, desc, "description: expected text");
  s->description = desc && desc->type == CSK_Y_SCALAR ? desc->scalar : "";

  loading ld = {s, NULL};
  csk_params_env env = params_env(&ld);
  csk_params_fill(&env, "time", "time", csk_time_params, csk_ymap_get(s->root, "time"), NULL,
                  &s->time);
  csk_params_fill(&env, "output", "output", csk_output_params, csk_ymap_get(s->root, "output"),
                  NULL, &s->out);

  CSK_TRY(&s->err,
          csk_loader_init(&s->loader, &s->arena, s->plugin_dirs, s->n_plugin_dirs, &s->err));
  s->loader_ready = 1;

  const csk_ynode *sph = csk_ymap_get(s->root, "sph");
  if (sph) {
    csk_inst *in = new_inst(s, "sph", NULL, &csk_builtin_sph, sph, NULL);
    if (in == NULL) return CSPH_ERR_NOMEM;
    ld.current = in;
    env = params_env(&ld);
    int rc = csk_params_fill(&env, "sph", csk_builtin_sph.name, csk_builtin_sph.params, sph, NULL,
                             in->config);
    ld.current = NULL;
    if (rc == CSPH_OK) {
      CSK_TRY(&s->err, push_inst(s, in));
      in->order_key = -1; /* right after the geometry, before every consumer */
      s->sph = in;
    }
  }
  for (int i = 0; i < s->root->n; i++) {
    const csk_ynode *key = s->root->keys[i];
    int reserved = 0;
    for (const char *const *r = kernel_sections; *r; r++) reserved |= strcmp(*r, key->scalar) == 0;
    if (!reserved) load_instance(s, &ld, key, s->root->items[i]);
  }
  const csk_ynode *probes = csk_ymap_get(s->root, "probes");
  if (probes) load_probes(s, &ld, probes);
  if (s->err.count) return CSPH_ERR_INPUT;

  /* Fields. */
  for (int i = 0; i < s->n_inst; i++) {
    csk_inst *in = s->inst[i];
    const csph_field_spec *prov, *req;
    CSK_TRY(&s->err, expand_fields(s, in, in->desc->provides, &prov));
    CSK_TRY(&s->err, expand_fields(s, in, in->desc->requires, &req));
    CSK_TRY(&s->err, csk_reg_declare(&s->reg, in, in->label, prov, 1, &s->err));
    CSK_TRY(&s->err, csk_reg_declare(&s->reg, in, in->label, req, 0, &s->err));
  }
  const csk_ynode *outn = csk_ymap_get(s->root, "output");
  const csk_ynode *fields_node = csk_ymap_get(outn, "fields");
  for (int i = 0; i < s->out.fields.n; i++) {
    csk_err tmp;
    csk_err_clear(&tmp);
    if (csk_reg_demand(&s->reg, s->out.fields.v[i], "output.fields", &tmp) != CSPH_OK)
      mark_error(s, fields_node, "%s", tmp.msg);
  }
  for (int p = 0; p < s->n_probes; p++) {
    for (int i = 0; i < s->probes[p].fields.n; i++) {
      const char *f = s->probes[p].fields.v[i];
      if (strcmp(f, "x") == 0 && csk_reg_find(&s->reg, "x") == NULL) continue; /* position */
      csk_err tmp;
      csk_err_clear(&tmp);
      char who[256];
      snprintf(who, sizeof who, "probes.%s.fields", s->probes[p].name);
      if (csk_reg_demand(&s->reg, f, who, &tmp) != CSPH_OK)
        mark_error(s, s->probes[p].where, "%s", tmp.msg);
    }
  }
  if (s->err.count) return CSPH_ERR_INPUT;
  return csk_reg_resolve(&s->reg, collect_hints, s, &s->err);
}
