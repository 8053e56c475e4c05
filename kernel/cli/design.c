/* Design files and their plans; see design.h. */
#define _POSIX_C_SOURCE 200809L
#include "design.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

typedef struct reader {
  const char *path;
  yaml_document_t doc;
  char *err;
  size_t err_size;
} reader;

static int fail_at(reader *r, const yaml_node_t *n, const char *fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (n)
    snprintf(r->err, r->err_size, "%s:%lu:%lu: %s", r->path, (unsigned long)n->start_mark.line + 1,
             (unsigned long)n->start_mark.column + 1, msg);
  else
    snprintf(r->err, r->err_size, "%s: %s", r->path, msg);
  return -1;
}

static const char *scalar(const yaml_node_t *n) {
  return n && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

static yaml_node_t *node(reader *r, int id) { return yaml_document_get_node(&r->doc, id); }

static yaml_node_t *map_get(reader *r, const yaml_node_t *map, const char *key) {
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    const char *k = scalar(node(r, p->key));
    if (k && strcmp(k, key) == 0) return node(r, p->value);
  }
  return NULL;
}

/* Refuses keys outside `allowed` (a NULL-terminated list). */
static int only_keys(reader *r, const yaml_node_t *map, const char *what,
                     const char *const *allowed) {
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *kn = node(r, p->key);
    const char *k = scalar(kn);
    int ok = 0;
    for (const char *const *a = allowed; k && *a; a++) ok |= strcmp(k, *a) == 0;
    if (!ok) {
      char list[256] = "";
      for (const char *const *a = allowed; *a; a++)
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", a == allowed ? "" : ", ",
                 *a);
      return fail_at(r, kn, "unknown key '%s' in %s (known: %s)", k ? k : "?", what, list);
    }
  }
  return 0;
}

static int number(reader *r, const yaml_node_t *n, const char *what, double *out) {
  const char *s = scalar(n);
  char *end;
  errno = 0;
  double v = s ? strtod(s, &end) : 0;
  if (s == NULL || end == s || *end != '\0' || errno || !isfinite(v))
    return fail_at(r, n, "%s must be a number (in the parameter's SI unit), not '%s'", what,
                   s ? s : "a list or map");
  *out = v;
  return 0;
}

static int strings(reader *r, const yaml_node_t *n, const char *what, char ***out, int *count) {
  if (n->type != YAML_SEQUENCE_NODE) return fail_at(r, n, "%s must be a list", what);
  int k = (int)(n->data.sequence.items.top - n->data.sequence.items.start);
  char **v = calloc((size_t)(k ? k : 1), sizeof *v);
  if (v == NULL) return fail_at(r, n, "out of memory");
  *out = v;
  *count = 0;
  for (yaml_node_item_t *it = n->data.sequence.items.start; it < n->data.sequence.items.top; it++) {
    const char *s = scalar(node(r, *it));
    if (s == NULL) return fail_at(r, node(r, *it), "%s: each entry must be a single value", what);
    if ((v[(*count)++] = strdup(s)) == NULL) return fail_at(r, n, "out of memory");
  }
  return 0;
}

static int read_factor(reader *r, design *d, const yaml_node_t *n, int f) {
  static const char *keys[] = {"key", "levels", "range", "scale", NULL};
  if (n->type != YAML_MAPPING_NODE)
    return fail_at(r, n, "a factor is a map: {key: SECTION.PARAM, levels: [...]}");
  if (only_keys(r, n, "a factor", keys)) return -1;
  design_factor *fa = &d->factor[f];
  const char *key = scalar(map_get(r, n, "key"));
  if (key == NULL || strchr(key, '.') == NULL || strchr(key, '=') != NULL)
    return fail_at(r, n, "factor %d needs `key: SECTION.PARAM` (a --set key, e.g. wk.R_p)", f + 1);
  for (int g = 0; g < f; g++)
    if (strcmp(d->factor[g].key, key) == 0)
      return fail_at(r, n, "factor '%s' is listed twice", key);
  if ((fa->key = strdup(key)) == NULL) return fail_at(r, n, "out of memory");
  yaml_node_t *lv = map_get(r, n, "levels"), *rg = map_get(r, n, "range");
  yaml_node_t *sc = map_get(r, n, "scale");
  if (d->kind == DESIGN_LHS) {
    if (lv || rg == NULL || rg->type != YAML_SEQUENCE_NODE ||
        rg->data.sequence.items.top - rg->data.sequence.items.start != 2)
      return fail_at(r, n, "a latin hypercube's factor '%s' needs `range: [low, high]`", key);
    if (number(r, node(r, rg->data.sequence.items.start[0]), "range", &fa->lo) ||
        number(r, node(r, rg->data.sequence.items.start[1]), "range", &fa->hi))
      return -1;
    if (!(fa->hi > fa->lo)) return fail_at(r, rg, "range of '%s': high must exceed low", key);
    const char *s = scalar(sc);
    if (sc && (s == NULL || (strcmp(s, "linear") && strcmp(s, "log"))))
      return fail_at(r, sc, "scale is linear or log, not '%s'", s ? s : "a list or map");
    fa->log_scale = s && strcmp(s, "log") == 0;
    if (fa->log_scale && !(fa->lo > 0))
      return fail_at(r, rg, "a log scale needs a positive range for '%s'", key);
    return 0;
  }
  if (rg || sc)
    return fail_at(r, rg ? rg : sc,
                   "`range` and `scale` belong to a latin hypercube; give "
                   "`levels` here");
  if (lv == NULL) return fail_at(r, n, "factor '%s' needs `levels: [...]`", key);
  if (strings(r, lv, "levels", &fa->levels, &fa->n_levels)) return -1;
  if (fa->n_levels < 2) return fail_at(r, lv, "factor '%s' needs at least two levels", key);
  if (d->kind == DESIGN_FRACTIONAL && fa->n_levels != 2)
    return fail_at(r, lv, "a two-level fractional design needs exactly two levels for '%s'", key);
  return 0;
}

/* "E = ABC": factor E is the product of the base factors A, B and C. */
static int read_generator(reader *r, design *d, const yaml_node_t *n, int base) {
  const char *s = scalar(n);
  if (s == NULL) return fail_at(r, n, "a generator is text, e.g. 'E = ABC'");
  const char *p = s;
  while (isspace((unsigned char)*p)) p++;
  int f = *p ? toupper((unsigned char)*p) - 'A' : -1; /* "" or blanks: no letter to read */
  if (*p) p++;
  while (isspace((unsigned char)*p)) p++;
  if (f < 0 || f >= d->n_factors || *p != '=')
    return fail_at(r, n,
                   "generator '%s': write 'LETTER = LETTERS', the letters A, B, ... "
                   "naming the factors in their order",
                   s);
  if (f < base)
    return fail_at(r, n,
                   "generator '%s': %c is one of the %d base factors; generators define "
                   "the factors after them",
                   s, 'A' + f, base);
  if (d->factor[f].generator)
    return fail_at(r, n, "generator '%s': factor %c is already generated", s, 'A' + f);
  int mask = 0;
  for (p++; *p; p++) {
    if (isspace((unsigned char)*p)) continue;
    int b = toupper((unsigned char)*p) - 'A';
    if (b < 0 || b >= base)
      return fail_at(r, n, "generator '%s': '%c' is not a base factor (A to %c)", s, *p,
                     'A' + base - 1);
    if (mask & (1 << b)) return fail_at(r, n, "generator '%s': '%c' appears twice", s, *p);
    mask |= 1 << b;
  }
  if ((mask & (mask - 1)) == 0)
    return fail_at(r, n,
                   "generator '%s': a product of at least two base factors (one would "
                   "alias the factor with it)",
                   s);
  for (int g = base; g < d->n_factors; g++)
    if (d->factor[g].generator == mask)
      return fail_at(r, n, "generator '%s' repeats the word of factor %c", s, 'A' + g);
  d->factor[f].generator = mask;
  return 0;
}

int design_load(const char *path, design *d, char *err, size_t err_size) {
  memset(d, 0, sizeof *d);
  if (err_size) err[0] = '\0';
  reader r;
  memset(&r, 0, sizeof r);
  r.path = path;
  r.err = err;
  r.err_size = err_size;
  FILE *fp = fopen(path, "rb");
  if (fp == NULL) {
    snprintf(err, err_size, "cannot read design file '%s': %s", path, strerror(errno));
    return -1;
  }
  yaml_parser_t parser;
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, fp);
  int ok = yaml_parser_load(&parser, &r.doc);
  fclose(fp);
  if (!ok) {
    snprintf(err, err_size, "%s:%lu:%lu: YAML syntax error: %s", path,
             (unsigned long)parser.problem_mark.line + 1,
             (unsigned long)parser.problem_mark.column + 1,
             parser.problem ? parser.problem : "unreadable");
    yaml_parser_delete(&parser);
    return -1;
  }
  yaml_parser_delete(&parser);
  int rc = -1;
  yaml_node_t *root = yaml_document_get_root_node(&r.doc);
  static const char *keys[] = {"design", "factors", "generators", "runs", "seed",
                               "set",    "metrics", "scene",      NULL};
  if (root == NULL || root->type != YAML_MAPPING_NODE) {
    fail_at(&r, root, "a design file is a map with `design:` and `factors:`");
    goto done;
  }
  if (only_keys(&r, root, "the design", keys)) goto done;
  yaml_node_t *kn = map_get(&r, root, "design");
  const char *kind = scalar(kn);
  if (kind == NULL || (strcmp(kind, "full") && strcmp(kind, "fractional") && strcmp(kind, "lhs"))) {
    fail_at(&r, kn ? kn : root, "`design:` is full, fractional or lhs");
    goto done;
  }
  d->kind = !strcmp(kind, "full")         ? DESIGN_FULL
            : !strcmp(kind, "fractional") ? DESIGN_FRACTIONAL
                                          : DESIGN_LHS;
  yaml_node_t *fs = map_get(&r, root, "factors");
  if (fs == NULL || fs->type != YAML_SEQUENCE_NODE ||
      fs->data.sequence.items.top == fs->data.sequence.items.start) {
    fail_at(&r, fs ? fs : root, "`factors:` is a list of at least one factor");
    goto done;
  }
  for (yaml_node_item_t *it = fs->data.sequence.items.start; it < fs->data.sequence.items.top;
       it++) {
    if (d->n_factors == DESIGN_MAX_FACTORS) {
      fail_at(&r, node(&r, *it), "at most %d factors", DESIGN_MAX_FACTORS);
      goto done;
    }
    if (read_factor(&r, d, node(&r, *it), d->n_factors++)) goto done;
  }
  yaml_node_t *gs = map_get(&r, root, "generators");
  if (d->kind == DESIGN_FRACTIONAL) {
    int p = gs && gs->type == YAML_SEQUENCE_NODE
                ? (int)(gs->data.sequence.items.top - gs->data.sequence.items.start)
                : 0;
    if (gs && gs->type != YAML_SEQUENCE_NODE) {
      fail_at(&r, gs, "`generators:` is a list, e.g. [E = ABC, F = BCD]");
      goto done;
    }
    int base = d->n_factors - p;
    if (base < 2) {
      fail_at(&r, gs ? gs : root,
              "%d generators for %d factors leave %d base factors: at least "
              "two are needed",
              p, d->n_factors, base);
      goto done;
    }
    for (int g = 0; g < p; g++)
      if (read_generator(&r, d, node(&r, gs->data.sequence.items.start[g]), base)) goto done;
  } else if (gs) {
    fail_at(&r, gs, "`generators:` belong to a fractional design");
    goto done;
  }
  yaml_node_t *rn = map_get(&r, root, "runs"), *sn = map_get(&r, root, "seed");
  if (d->kind == DESIGN_LHS) {
    double runs = 0, seed = 1;
    if (rn == NULL || number(&r, rn, "runs", &runs) || runs < 2 || runs > 1e6 ||
        runs != floor(runs)) {
      if (rn == NULL || r.err[0] == '\0')
        fail_at(&r, rn ? rn : root,
                "a latin hypercube needs "
                "`runs:` (2 to 1e6)");
      goto done;
    }
    /* 2^53: the largest integer a double holds exactly, which converts to uint64_t */
    if (sn && (number(&r, sn, "seed", &seed) || seed < 0 || seed > 9007199254740992.0 ||
               seed != floor(seed))) {
      if (r.err[0] == '\0') fail_at(&r, sn, "seed is an integer from 0 to 2^53");
      goto done;
    }
    d->runs = (int)runs;
    d->seed = (uint64_t)seed;
  } else if (rn || sn) {
    fail_at(&r, rn ? rn : sn, "`runs:` and `seed:` belong to a latin hypercube");
    goto done;
  }
  yaml_node_t *set = map_get(&r, root, "set"), *mn = map_get(&r, root, "metrics");
  if (set && strings(&r, set, "set", &d->sets, &d->n_sets)) goto done;
  for (int k = 0; k < d->n_sets; k++)
    if (strchr(d->sets[k], '=') == NULL) {
      fail_at(&r, set, "`set:` entries are SECTION.PARAM=VALUE, not '%s'", d->sets[k]);
      goto done;
    }
  if (mn && strings(&r, mn, "metrics", &d->metrics, &d->n_metrics)) goto done;
  yaml_node_t *scn = map_get(&r, root, "scene");
  if (scn) {
    const char *sc = scalar(scn);
    if (sc == NULL || sc[0] == '\0') {
      fail_at(&r, scn, "`scene:` is the path of a scene file, relative to the design's folder");
      goto done;
    }
    const char *slash = strrchr(path, '/');
    size_t dir = sc[0] == '/' || slash == NULL ? 0 : (size_t)(slash - path) + 1;
    d->scene = malloc(dir + strlen(sc) + 1);
    if (d->scene == NULL) {
      fail_at(&r, scn, "out of memory");
      goto done;
    }
    memcpy(d->scene, path, dir);
    strcpy(d->scene + dir, sc);
  }
  rc = design_plan(d, err, err_size);
done:
  yaml_document_delete(&r.doc);
  return rc;
}

/* splitmix64: a reproducible stream on every platform. */
static uint64_t next_u64(uint64_t *s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static double uniform(uint64_t *s) { return (double)(next_u64(s) >> 11) / 9007199254740992.0; }

int design_plan(design *d, char *err, size_t err_size) {
  int k = d->n_factors;
  double runs = 1;
  if (d->kind == DESIGN_FULL) {
    for (int f = 0; f < k; f++) runs *= d->factor[f].n_levels;
  } else if (d->kind == DESIGN_FRACTIONAL) {
    int base = 0;
    for (int f = 0; f < k; f++) base += d->factor[f].generator == 0;
    runs = ldexp(1, base);
  } else {
    runs = d->runs;
  }
  if (runs > 1e6) {
    snprintf(err, err_size, "the design has %.3g runs: at most 1e6", runs);
    return -1;
  }
  d->n_runs = (int)runs;
  size_t cells = (size_t)d->n_runs * (size_t)k;
  if (d->kind == DESIGN_LHS)
    d->value = malloc(sizeof *d->value * cells);
  else
    d->level = malloc(sizeof *d->level * cells);
  if ((d->kind == DESIGN_LHS && d->value == NULL) || (d->kind != DESIGN_LHS && d->level == NULL)) {
    snprintf(err, err_size, "out of memory for %d runs", d->n_runs);
    return -1;
  }
  int n = d->n_runs;
  if (d->kind == DESIGN_FULL) {
    for (int r = 0; r < n; r++) {
      int rest = r;
      for (int f = 0; f < k; f++) {
        d->level[r * k + f] = rest % d->factor[f].n_levels;
        rest /= d->factor[f].n_levels;
      }
    }
  } else if (d->kind == DESIGN_FRACTIONAL) {
    for (int r = 0; r < n; r++) {
      int b = 0;
      for (int f = 0; f < k; f++) {
        if (d->factor[f].generator == 0) {
          d->level[r * k + f] = (r >> b++) & 1;
          continue;
        }
        int sign = 1; /* the product of the coded (-1/+1) base columns */
        for (int g = 0; g < k; g++)
          if (d->factor[f].generator & (1 << g)) sign *= d->level[r * k + g] ? 1 : -1;
        d->level[r * k + f] = sign > 0;
      }
    }
  } else {
    uint64_t s = d->seed * 0x2545F4914F6CDD1Dull + 1;
    int *perm = malloc(sizeof *perm * (size_t)n);
    if (perm == NULL) {
      snprintf(err, err_size, "out of memory for %d runs", n);
      return -1;
    }
    for (int f = 0; f < k; f++) {
      const design_factor *fa = &d->factor[f];
      for (int q = 0; q < n; q++) perm[q] = q;
      for (int q = n - 1; q > 0; q--) { /* Fisher-Yates */
        int j = (int)(next_u64(&s) % (uint64_t)(q + 1));
        int t = perm[q];
        perm[q] = perm[j];
        perm[j] = t;
      }
      for (int r = 0; r < n; r++) {
        double u = (perm[r] + uniform(&s)) / n;
        d->value[r * k + f] = fa->log_scale ? exp(log(fa->lo) + u * (log(fa->hi) - log(fa->lo)))
                                            : fa->lo + u * (fa->hi - fa->lo);
      }
    }
    free(perm);
  }
  return 0;
}

const char *design_value_text(const design *d, int r, int f, char *buf, size_t size) {
  if (d->kind == DESIGN_LHS) {
    snprintf(buf, size, "%.17g", d->value[r * d->n_factors + f]);
    return buf;
  }
  snprintf(buf, size, "%s", d->factor[f].levels[d->level[r * d->n_factors + f]]);
  return buf;
}

double design_coded(const design *d, int r, int f) {
  if (d->kind == DESIGN_LHS) return d->value[r * d->n_factors + f];
  int l = d->level[r * d->n_factors + f];
  if (d->factor[f].n_levels == 2) return l ? 1 : -1;
  return l;
}

void design_free(design *d) {
  for (int f = 0; f < d->n_factors; f++) {
    free(d->factor[f].key);
    for (int l = 0; l < d->factor[f].n_levels; l++) free(d->factor[f].levels[l]);
    free(d->factor[f].levels);
  }
  for (int k = 0; k < d->n_sets; k++) free(d->sets[k]);
  free(d->sets);
  for (int k = 0; k < d->n_metrics; k++) free(d->metrics[k]);
  free(d->metrics);
  free(d->level);
  free(d->value);
  free(d->scene);
  memset(d, 0, sizeof *d);
}
