/* Parameter tables; see params.h. */
#define _POSIX_C_SOURCE 200809L /* strtok_r */
#include "scene/params.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "units/units.h"

const char *csk_param_type_name(csph_param_type t) {
  switch (t) {
  case CSPH_P_REAL:
    return "real";
  case CSPH_P_INT:
    return "integer";
  case CSPH_P_BOOL:
    return "bool";
  case CSPH_P_STRING:
    return "string";
  case CSPH_P_CHOICE:
    return "choice";
  case CSPH_P_VEC3:
    return "vec3";
  case CSPH_P_STRINGS:
    return "list of names";
  case CSPH_P_PLUGIN:
    return "plug-in";
  case CSPH_P_LIST:
    return "list";
  case CSPH_P_PATH:
    return "path";
  default:
    return "?";
  }
}

const csph_param *csk_params_find(const csph_param *table, const char *name) {
  for (const csph_param *p = table; p && p->name; p++)
    if (strcmp(p->name, name) == 0) return p;
  return NULL;
}

static size_t value_size(csph_param_type t) {
  switch (t) {
  case CSPH_P_REAL:
    return sizeof(double);
  case CSPH_P_INT:
    return sizeof(int64_t);
  case CSPH_P_BOOL:
  case CSPH_P_CHOICE:
    return sizeof(int);
  case CSPH_P_STRING:
  case CSPH_P_PATH:
    return sizeof(const char *);
  case CSPH_P_VEC3:
    return 3 * sizeof(double);
  case CSPH_P_STRINGS:
    return sizeof(csph_strings);
  case CSPH_P_PLUGIN:
    return sizeof(csph_sub *);
  case CSPH_P_LIST:
    return sizeof(csph_list);
  default:
    return 0;
  }
}

static void fmt_bound(char *out, size_t size, double v, const char *unit) {
  char num[40];
  csk_fmt_double(num, sizeof num, v);
  snprintf(out, size, "%s%s%s", num, unit && *unit ? " " : "", unit && *unit ? unit : "");
}

void csk_param_range_text(const csph_param *p, char *out, size_t size) {
  out[0] = '\0';
  if (!(p->min < p->max)) return;
  char lo[64], hi[64];
  fmt_bound(lo, sizeof lo, p->min, p->unit);
  fmt_bound(hi, sizeof hi, p->max, p->unit);
  int has_lo = isfinite(p->min), has_hi = isfinite(p->max);
  const char *gl = (p->flags & CSPH_PF_MIN_OPEN) ? ">" : ">=";
  const char *gh = (p->flags & CSPH_PF_MAX_OPEN) ? "<" : "<=";
  if (has_lo && has_hi)
    snprintf(out, size, "%s %s and %s %s", gl, lo, gh, hi);
  else if (has_lo)
    snprintf(out, size, "%s %s", gl, lo);
  else if (has_hi)
    snprintf(out, size, "%s %s", gh, hi);
}

static int in_range(const csph_param *p, double v) {
  if (!(p->min < p->max)) return 1;
  if (p->flags & CSPH_PF_MIN_OPEN ? !(v > p->min) : !(v >= p->min)) return 0;
  if (p->flags & CSPH_PF_MAX_OPEN ? !(v < p->max) : !(v <= p->max)) return 0;
  return 1;
}

/* Index of `word` among the '|'-separated `choices`, or -1. */
static int choice_index(const char *choices, const char *word) {
  int k = 0;
  size_t wl = strlen(word);
  for (const char *p = choices; p && *p; k++) {
    const char *bar = strchr(p, '|');
    size_t n = bar ? (size_t)(bar - p) : strlen(p);
    if (n == wl && strncmp(p, word, n) == 0) return k;
    if (!bar) break;
    p = bar + 1;
  }
  return -1;
}

static void choices_suggest(const char *choices, const char *word, char *out, size_t size) {
  char buf[512];
  const char *items[32];
  size_t n = 0;
  snprintf(buf, sizeof buf, "%s", choices ? choices : "");
  char *save = NULL;
  for (char *t = strtok_r(buf, "|", &save); t && n < 32; t = strtok_r(NULL, "|", &save))
    items[n++] = t;
  const char *s = csk_suggest(word, items, n);
  if (s)
    snprintf(out, size, "; did you mean '%s'?", s);
  else
    out[0] = '\0';
}

typedef struct filler {
  csk_params_env *env;
  const char *path, *owner;
  int errors;
} filler;

static void report(filler *f, const csk_ynode *at, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void report(filler *f, const csk_ynode *at, const char *key, const char *fmt, ...) {
  char where[512], msg[1024];
  csk_ymark m = at ? at->mark : (csk_ymark){"(scene)", 0, 0};
  csk_ymark_format(m, where, sizeof where);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (key)
    csk_err_set(f->env->err, CSPH_ERR_INPUT, "%s: %s.%s: %s", where, f->path, key, msg);
  else
    csk_err_set(f->env->err, CSPH_ERR_INPUT, "%s: %s: %s", where, f->path, msg);
  f->errors++;
}

static int has_unit_text(const char *s) {
  char *end;
  strtod(s, &end);
  while (isspace((unsigned char)*end)) end++;
  return *end != '\0';
}

static int is_zero_text(const char *s) {
  char *end;
  double v = strtod(s, &end);
  return end != s && v == 0.0;
}

static const char *node_kind(const csk_ynode *n) {
  return n->type == CSK_Y_SCALAR ? "a value" : n->type == CSK_Y_SEQ ? "a list" : "a mapping";
}

static int parse_real(filler *f, const csph_param *p, const char *key, const csk_ynode *n,
                      double *out) {
  if (n->type != CSK_Y_SCALAR) {
    report(f, n, key, "expected a number%s, found %s", p->unit ? " with an optional unit" : "",
           node_kind(n));
    return -1;
  }
  char why[256];
  if (csk_value_parse(n->scalar, p->unit, out, why, sizeof why) != 0) {
    report(f, n, key, "%s", why);
    return -1;
  }
  return 0;
}

static int fill_one(filler *f, const csph_param *p, const csk_ynode *n, void *config);

static int fill_list(filler *f, const csph_param *p, const csk_ynode *n, csph_list *out) {
  if (n->type != CSK_Y_SEQ) {
    report(f, n, p->name, "expected a list of mappings, found %s", node_kind(n));
    return -1;
  }
  unsigned char *items = csk_arena_alloc(f->env->arena, p->item_size * (size_t)(n->n ? n->n : 1));
  if (items == NULL) return -1;
  int bad = 0;
  for (int i = 0; i < n->n; i++) {
    char *sub = csk_arena_printf(f->env->arena, "%s.%s[%d]", f->path, p->name, i);
    const csk_ynode *item = n->items[i];
    if (item->type != CSK_Y_MAP) {
      report(f, item, p->name, "item %d: expected a mapping, found %s", i, node_kind(item));
      bad = 1;
      continue;
    }
    if (csk_params_fill(f->env, sub, f->owner, p->items, item, NULL,
                        items + p->item_size * (size_t)i) != CSPH_OK) {
      f->errors++;
      bad = 1;
    }
  }
  out->n = n->n;
  out->items = items;
  return bad ? -1 : 0;
}

static int fill_one(filler *f, const csph_param *p, const csk_ynode *n, void *config) {
  unsigned char *dst = (unsigned char *)config + p->offset;
  const char *key = p->name;
  char range[160];
  switch (p->type) {
  case CSPH_P_REAL: {
    double v;
    if (parse_real(f, p, key, n, &v) != 0) return -1;
    if (!in_range(p, v)) {
      csk_param_range_text(p, range, sizeof range);
      char num[40];
      csk_fmt_double(num, sizeof num, v);
      report(f, n, key, "%s%s%s is out of range: it must be %s", num, p->unit ? " " : "",
             p->unit ? p->unit : "", range);
      return -1;
    }
    memcpy(dst, &v, sizeof v);
    return 0;
  }
  case CSPH_P_INT: {
    if (n->type != CSK_Y_SCALAR) {
      report(f, n, key, "expected an integer, found %s", node_kind(n));
      return -1;
    }
    char *end;
    errno = 0;
    long long v = strtoll(n->scalar, &end, 10);
    while (isspace((unsigned char)*end)) end++;
    if (end == n->scalar || *end != '\0' || errno != 0) {
      report(f, n, key, "expected an integer, found '%s'", n->scalar);
      return -1;
    }
    if (!in_range(p, (double)v)) {
      csk_param_range_text(p, range, sizeof range);
      report(f, n, key, "%lld is out of range: it must be %s", v, range);
      return -1;
    }
    int64_t w = (int64_t)v;
    memcpy(dst, &w, sizeof w);
    return 0;
  }
  case CSPH_P_BOOL: {
    static const char *yes[] = {"true", "yes", "on", "1"}, *no[] = {"false", "no", "off", "0"};
    int v = -1;
    if (n->type == CSK_Y_SCALAR)
      for (int i = 0; i < 4; i++) {
        if (strcasecmp(n->scalar, yes[i]) == 0) v = 1;
        if (strcasecmp(n->scalar, no[i]) == 0) v = 0;
      }
    if (v < 0) {
      report(f, n, key, "expected true or false, found %s%s%s", n->type == CSK_Y_SCALAR ? "'" : "",
             n->type == CSK_Y_SCALAR ? n->scalar : node_kind(n),
             n->type == CSK_Y_SCALAR ? "'" : "");
      return -1;
    }
    memcpy(dst, &v, sizeof v);
    return 0;
  }
  case CSPH_P_STRING: {
    if (n->type != CSK_Y_SCALAR) {
      report(f, n, key, "expected a string, found %s", node_kind(n));
      return -1;
    }
    const char *s = n->scalar;
    memcpy(dst, &s, sizeof s);
    return 0;
  }
  case CSPH_P_PATH: {
    if (n->type != CSK_Y_SCALAR || !*n->scalar) {
      report(f, n, key, "expected a file path, found %s",
             n->type == CSK_Y_SCALAR ? "nothing" : node_kind(n));
      return -1;
    }
    const char *s = n->scalar;
    if (s[0] != '/' && f->env->base_dir && *f->env->base_dir && strcmp(f->env->base_dir, ".") != 0)
      s = csk_arena_printf(f->env->arena, "%s/%s", f->env->base_dir, s);
    memcpy(dst, &s, sizeof s);
    return 0;
  }
  case CSPH_P_CHOICE: {
    if (n->type != CSK_Y_SCALAR) {
      report(f, n, key, "expected one of %s, found %s", p->choices, node_kind(n));
      return -1;
    }
    int k = choice_index(p->choices, n->scalar);
    if (k < 0) {
      char hint[128];
      choices_suggest(p->choices, n->scalar, hint, sizeof hint);
      report(f, n, key, "'%s' is not one of %s%s", n->scalar, p->choices, hint);
      return -1;
    }
    memcpy(dst, &k, sizeof k);
    return 0;
  }
  case CSPH_P_VEC3: {
    if (n->type != CSK_Y_SEQ || n->n != 3) {
      report(f, n, key, "expected a list of 3 numbers such as [1 mm, 0 mm, 2 mm], found %s",
             n->type == CSK_Y_SEQ ? "a list of another length" : node_kind(n));
      return -1;
    }
    int with_unit = 0, without_unit = 0;
    for (int i = 0; i < 3; i++) {
      const csk_ynode *c = n->items[i];
      if (c->type != CSK_Y_SCALAR) continue;
      if (has_unit_text(c->scalar))
        with_unit++;
      else if (!is_zero_text(c->scalar))
        without_unit++;
    }
    if (with_unit && without_unit) {
      report(f, n, key,
             "some components have a unit and others not: give each non-zero "
             "component its unit, e.g. [10 mm, 0.5 mm, 1 mm]");
      return -1;
    }
    double v[3];
    for (int i = 0; i < 3; i++)
      if (parse_real(f, p, key, n->items[i], &v[i]) != 0) return -1;
    for (int i = 0; i < 3; i++)
      if (!in_range(p, v[i])) {
        csk_param_range_text(p, range, sizeof range);
        report(f, n->items[i], key, "component %d is out of range: it must be %s", i, range);
        return -1;
      }
    memcpy(dst, v, sizeof v);
    return 0;
  }
  case CSPH_P_STRINGS: {
    csph_strings out = {0, NULL};
    if (n->type == CSK_Y_SCALAR) {
      const char **v = csk_arena_alloc(f->env->arena, sizeof *v);
      if (v == NULL) return -1;
      v[0] = n->scalar;
      out.n = 1;
      out.v = v;
    } else if (n->type == CSK_Y_SEQ) {
      const char **v = csk_arena_alloc(f->env->arena, sizeof *v * (size_t)(n->n ? n->n : 1));
      if (v == NULL) return -1;
      for (int i = 0; i < n->n; i++) {
        if (n->items[i]->type != CSK_Y_SCALAR) {
          report(f, n->items[i], key, "expected a name, found %s", node_kind(n->items[i]));
          return -1;
        }
        v[i] = n->items[i]->scalar;
      }
      out.n = n->n;
      out.v = v;
    } else {
      report(f, n, key, "expected a list of names, found a mapping");
      return -1;
    }
    memcpy(dst, &out, sizeof out);
    return 0;
  }
  case CSPH_P_PLUGIN: {
    const csk_ynode *name_node = n, *map = NULL;
    if (n->type == CSK_Y_MAP) {
      map = n;
      name_node = csk_ymap_get(n, "plugin");
      if (name_node == NULL) {
        report(f, n, key, "the mapping needs a 'plugin' key naming a plug-in under %s", p->choices);
        return -1;
      }
    }
    if (name_node->type != CSK_Y_SCALAR) {
      report(f, name_node, key, "expected a plug-in name under %s, found %s", p->choices,
             node_kind(name_node));
      return -1;
    }
    const char *given = name_node->scalar;
    const char *full = given;
    size_t pl = strlen(p->choices);
    if (strstr(given, ".so") == NULL && strncmp(given, p->choices, pl) != 0) {
      if (strchr(given, '/')) {
        report(f, name_node, key, "'%s' is not a plug-in under %s", given, p->choices);
        return -1;
      }
      full = csk_arena_printf(f->env->arena, "%s%s", p->choices, given);
    }
    csph_sub *sub = NULL;
    char *sub_path = csk_arena_printf(f->env->arena, "%s.%s", f->path, key);
    if (f->env->open_sub == NULL ||
        f->env->open_sub(f->env->user, sub_path, p, full, name_node, map, &sub) != CSPH_OK) {
      f->errors++;
      return -1;
    }
    memcpy(dst, &sub, sizeof sub);
    return 0;
  }
  case CSPH_P_LIST:
    return fill_list(f, p, n, (csph_list *)(void *)dst);
  default:
    report(f, n, key, "unsupported parameter type %d", (int)p->type);
    return -1;
  }
}

static int is_reserved(const char *key, const char *const *reserved) {
  for (const char *const *r = reserved; r && *r; r++)
    if (strcmp(*r, key) == 0) return 1;
  return 0;
}

int csk_params_fill(csk_params_env *env, const char *path, const char *owner,
                    const csph_param *table, const csk_ynode *map, const char *const *reserved,
                    void *config) {
  filler f = {env, path, owner, 0};
  if (map && map->type != CSK_Y_MAP) {
    report(&f, map, NULL, "expected a mapping of parameters, found %s", node_kind(map));
    return CSPH_ERR_INPUT;
  }
  /* Unknown keys first, with the nearest known name. */
  for (int i = 0; map && i < map->n; i++) {
    const char *k = map->keys[i]->scalar;
    if (csk_params_find(table, k) || is_reserved(k, reserved)) continue;
    const char *names[256];
    size_t nn = 0;
    for (const csph_param *p = table; p && p->name && nn < 240; p++) names[nn++] = p->name;
    for (const char *const *r = reserved; r && *r && nn < 256; r++) names[nn++] = *r;
    const char *s = csk_suggest(k, names, nn);
    if (s)
      report(&f, map->keys[i], NULL, "unknown parameter '%s' for %s; did you mean '%s'?", k, owner,
             s);
    else
      report(&f, map->keys[i], NULL, "unknown parameter '%s' for %s (see: cardiosph plugins %s)", k,
             owner, owner);
  }
  for (const csph_param *p = table; p && p->name; p++) {
    const csk_ynode *v = map ? csk_ymap_get(map, p->name) : NULL;
    if (v) {
      fill_one(&f, p, v, config);
      continue;
    }
    if (p->flags & CSPH_PF_REQUIRED) {
      report(&f, map, p->name, "missing required value (%s%s%s): %s", csk_param_type_name(p->type),
             p->unit ? ", in " : "", p->unit ? p->unit : "", p->doc ? p->doc : "");
      continue;
    }
    if (p->def == NULL) continue; /* optional, stays zero */
    char *desc = csk_arena_printf(env->arena, "default of %s.%s (%s)", path, p->name, owner);
    csk_ynode *dn;
    if (csk_yaml_parse(env->arena, desc, p->def, strlen(p->def), &dn, env->err) != CSPH_OK) {
      f.errors++;
      continue;
    }
    dn->mark = (csk_ymark){desc, 0, 0};
    fill_one(&f, p, dn, config);
  }
  return f.errors ? CSPH_ERR_INPUT : CSPH_OK;
}

int csk_params_check_table(const csph_param *table, size_t config_size, const char *owner,
                           csk_err *e) {
  for (const csph_param *p = table; p && p->name; p++) {
    size_t sz = value_size(p->type);
    if (sz == 0)
      return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: parameter '%s' has an unknown type %d",
                         owner, p->name, (int)p->type);
    if (p->offset + sz > config_size)
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in %s: parameter '%s' lies outside its config struct "
                         "(offset %zu + %zu > config_size %zu)",
                         owner, p->name, p->offset, sz, config_size);
    if (p->unit) {
      csk_quantity q;
      char why[160];
      if (csk_unit_parse(p->unit, &q, why, sizeof why) != 0)
        return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: parameter '%s': unit '%s': %s", owner,
                           p->name, p->unit, why);
    }
    if ((p->type == CSPH_P_CHOICE || p->type == CSPH_P_PLUGIN) &&
        (p->choices == NULL || !*p->choices))
      return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: parameter '%s' needs `choices`", owner,
                         p->name);
    if (p->type == CSPH_P_LIST) {
      if (p->items == NULL || p->item_size == 0)
        return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: list parameter '%s' needs items", owner,
                           p->name);
      char sub[256];
      snprintf(sub, sizeof sub, "%s (items of %s)", owner, p->name);
      CSK_TRY(e, csk_params_check_table(p->items, p->item_size, sub, e));
    }
    for (const csph_param *q = table; q != p; q++)
      if (strcmp(q->name, p->name) == 0)
        return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: parameter '%s' is declared twice", owner,
                           p->name);
    if ((p->flags & CSPH_PF_REQUIRED) && p->def)
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in %s: parameter '%s' is required but has a "
                         "default",
                         owner, p->name);
  }
  /* Defaults are checked by filling a scratch config from them. */
  csk_arena a = {0};
  csk_err scratch;
  csk_err_clear(&scratch);
  void *cfg = csk_arena_alloc(&a, config_size ? config_size : 1);
  csk_params_env env = {&a, &scratch, NULL, NULL, NULL, NULL};
  int rc = CSPH_OK;
  if (cfg) {
    for (const csph_param *p = table; p && p->name; p++) {
      if (p->def == NULL || p->type == CSPH_P_PLUGIN) continue;
      csph_param one[2] = {*p, {0}};
      if (csk_params_fill(&env, "", owner, one, NULL, NULL, cfg) != CSPH_OK) {
        rc = csk_err_set(e, CSPH_ERR_ABI, "plug-in %s: the default of '%s' is invalid: %s", owner,
                         p->name, scratch.msg);
        break;
      }
    }
  }
  csk_arena_free(&a);
  return rc;
}

void csk_params_json(csk_params_env *env, csk_buf *b, const csph_param *table, const void *config) {
  csk_buf_puts(b, "{");
  int first = 1;
  for (const csph_param *p = table; p && p->name; p++) {
    const unsigned char *src = (const unsigned char *)config + p->offset;
    if (!first) csk_buf_puts(b, ", ");
    first = 0;
    csk_json_string(b, p->name);
    csk_buf_puts(b, ": ");
    switch (p->type) {
    case CSPH_P_REAL: {
      double v;
      memcpy(&v, src, sizeof v);
      csk_json_number(b, v);
      break;
    }
    case CSPH_P_INT: {
      int64_t v;
      memcpy(&v, src, sizeof v);
      csk_buf_printf(b, "%lld", (long long)v);
      break;
    }
    case CSPH_P_BOOL: {
      int v;
      memcpy(&v, src, sizeof v);
      csk_buf_puts(b, v ? "true" : "false");
      break;
    }
    case CSPH_P_STRING:
    case CSPH_P_PATH: {
      const char *s;
      memcpy(&s, src, sizeof s);
      if (s)
        csk_json_string(b, s);
      else
        csk_buf_puts(b, "null");
      break;
    }
    case CSPH_P_CHOICE: {
      int k;
      memcpy(&k, src, sizeof k);
      const char *c = p->choices;
      for (int i = 0; i < k && c; i++) {
        c = strchr(c, '|');
        if (c) c++;
      }
      size_t n = c ? strcspn(c, "|") : 0;
      char tmp[128];
      snprintf(tmp, sizeof tmp, "%.*s", (int)n, c ? c : "");
      csk_json_string(b, tmp);
      break;
    }
    case CSPH_P_VEC3: {
      double v[3];
      memcpy(v, src, sizeof v);
      csk_buf_puts(b, "[");
      for (int i = 0; i < 3; i++) {
        if (i) csk_buf_puts(b, ", ");
        csk_json_number(b, v[i]);
      }
      csk_buf_puts(b, "]");
      break;
    }
    case CSPH_P_STRINGS: {
      csph_strings s;
      memcpy(&s, src, sizeof s);
      csk_buf_puts(b, "[");
      for (int i = 0; i < s.n; i++) {
        if (i) csk_buf_puts(b, ", ");
        csk_json_string(b, s.v[i]);
      }
      csk_buf_puts(b, "]");
      break;
    }
    case CSPH_P_PLUGIN: {
      const csph_sub *sub;
      memcpy(&sub, src, sizeof sub);
      if (sub && env->sub_json)
        env->sub_json(env->user, b, sub);
      else
        csk_buf_puts(b, "null");
      break;
    }
    case CSPH_P_LIST: {
      csph_list l;
      memcpy(&l, src, sizeof l);
      csk_buf_puts(b, "[");
      for (int i = 0; i < l.n; i++) {
        if (i) csk_buf_puts(b, ", ");
        csk_params_json(env, b, p->items,
                        (const unsigned char *)l.items + p->item_size * (size_t)i);
      }
      csk_buf_puts(b, "]");
      break;
    }
    default:
      csk_buf_puts(b, "null");
    }
  }
  csk_buf_puts(b, "}");
}
