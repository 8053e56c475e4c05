/* YAML tree with source marks; see ydom.h. */
#define _POSIX_C_SOURCE 200809L /* strtok_r */
#include "scene/ydom.h"

#include <stdlib.h>
#include <string.h>
#include <yaml.h>

csk_ynode *csk_ynode_new(csk_arena *a, csk_ytype type, csk_ymark mark) {
  csk_ynode *n = csk_arena_alloc(a, sizeof *n);
  if (n) {
    n->type = type;
    n->mark = mark;
  }
  return n;
}

void csk_ymark_format(csk_ymark m, char *out, size_t size) {
  if (m.line > 0)
    snprintf(out, size, "%s:%d:%d", m.file ? m.file : "?", m.line, m.col);
  else
    snprintf(out, size, "%s", m.file ? m.file : "?");
}

static int grow(csk_arena *a, csk_ynode *n, int with_keys) {
  if (n->n < n->cap) return 0;
  int cap = n->cap ? n->cap * 2 : 8;
  csk_ynode **items = csk_arena_alloc(a, sizeof *items * (size_t)cap);
  csk_ynode **keys = with_keys ? csk_arena_alloc(a, sizeof *keys * (size_t)cap) : NULL;
  if (items == NULL || (with_keys && keys == NULL)) return -1;
  if (n->n) {
    memcpy(items, n->items, sizeof *items * (size_t)n->n);
    if (with_keys) memcpy(keys, n->keys, sizeof *keys * (size_t)n->n);
  }
  n->items = items;
  n->keys = keys;
  n->cap = cap;
  return 0;
}

int csk_ymap_put(csk_arena *a, csk_ynode *map, csk_ynode *key, csk_ynode *value) {
  if (grow(a, map, 1) != 0) return CSPH_ERR_NOMEM;
  map->keys[map->n] = key;
  map->items[map->n] = value;
  map->n++;
  return CSPH_OK;
}

static int seq_push(csk_arena *a, csk_ynode *seq, csk_ynode *item) {
  if (grow(a, seq, 0) != 0) return CSPH_ERR_NOMEM;
  seq->items[seq->n++] = item;
  return CSPH_OK;
}

csk_ynode *csk_ymap_key(const csk_ynode *map, const char *key) {
  if (map == NULL || map->type != CSK_Y_MAP) return NULL;
  for (int i = 0; i < map->n; i++)
    if (strcmp(map->keys[i]->scalar, key) == 0) return map->keys[i];
  return NULL;
}

csk_ynode *csk_ymap_get(const csk_ynode *map, const char *key) {
  if (map == NULL || map->type != CSK_Y_MAP) return NULL;
  for (int i = 0; i < map->n; i++)
    if (strcmp(map->keys[i]->scalar, key) == 0) return map->items[i];
  return NULL;
}

typedef struct conv {
  csk_arena *a;
  yaml_document_t *doc;
  const char *file;
  csk_err *e;
} conv;

static csk_ymark mark_of(conv *c, yaml_mark_t m) {
  return (csk_ymark){c->file, (int)m.line + 1, (int)m.column + 1};
}

static int convert(conv *c, yaml_node_t *y, int depth, csk_ynode **out) {
  csk_ymark mk = mark_of(c, y->start_mark);
  if (depth > 64)
    return csk_err_set(c->e, CSPH_ERR_INPUT, "%s:%d:%d: YAML nested too deeply", mk.file, mk.line,
                       mk.col);
  csk_ynode *n;
  switch (y->type) {
  case YAML_SCALAR_NODE:
    n = csk_ynode_new(c->a, CSK_Y_SCALAR, mk);
    if (n == NULL) return CSPH_ERR_NOMEM;
    n->scalar = csk_arena_strndup(c->a, (const char *)y->data.scalar.value, y->data.scalar.length);
    if (n->scalar == NULL) return CSPH_ERR_NOMEM;
    n->quoted = y->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
                y->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
    break;
  case YAML_SEQUENCE_NODE:
    n = csk_ynode_new(c->a, CSK_Y_SEQ, mk);
    if (n == NULL) return CSPH_ERR_NOMEM;
    for (yaml_node_item_t *it = y->data.sequence.items.start; it < y->data.sequence.items.top;
         it++) {
      csk_ynode *child;
      CSK_TRY(c->e, convert(c, yaml_document_get_node(c->doc, *it), depth + 1, &child));
      CSK_TRY(c->e, seq_push(c->a, n, child));
    }
    break;
  case YAML_MAPPING_NODE:
    n = csk_ynode_new(c->a, CSK_Y_MAP, mk);
    if (n == NULL) return CSPH_ERR_NOMEM;
    for (yaml_node_pair_t *p = y->data.mapping.pairs.start; p < y->data.mapping.pairs.top; p++) {
      csk_ynode *k, *v;
      CSK_TRY(c->e, convert(c, yaml_document_get_node(c->doc, p->key), depth + 1, &k));
      if (k->type != CSK_Y_SCALAR)
        return csk_err_set(c->e, CSPH_ERR_INPUT, "%s:%d:%d: a mapping key must be a plain name",
                           k->mark.file, k->mark.line, k->mark.col);
      csk_ynode *first = csk_ymap_key(n, k->scalar);
      if (first)
        return csk_err_set(c->e, CSPH_ERR_INPUT,
                           "%s:%d:%d: duplicate key '%s' (first given at line %d, column %d)",
                           k->mark.file, k->mark.line, k->mark.col, k->scalar, first->mark.line,
                           first->mark.col);
      CSK_TRY(c->e, convert(c, yaml_document_get_node(c->doc, p->value), depth + 1, &v));
      CSK_TRY(c->e, csk_ymap_put(c->a, n, k, v));
    }
    break;
  default:
    return csk_err_set(c->e, CSPH_ERR_INPUT, "%s:%d:%d: empty YAML node", mk.file, mk.line, mk.col);
  }
  *out = n;
  return CSPH_OK;
}

int csk_yaml_parse(csk_arena *a, const char *file, const char *text, size_t len, csk_ynode **out,
                   csk_err *e) {
  yaml_parser_t parser;
  yaml_document_t doc;
  if (!yaml_parser_initialize(&parser)) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
  yaml_parser_set_input_string(&parser, (const unsigned char *)text, len);
  if (!yaml_parser_load(&parser, &doc)) {
    const char *ctx = parser.context ? parser.context : NULL;
    int rc = csk_err_set(e, CSPH_ERR_INPUT, "%s:%d:%d: YAML syntax error: %s%s%s", file,
                         (int)parser.problem_mark.line + 1, (int)parser.problem_mark.column + 1,
                         parser.problem ? parser.problem : "malformed document", ctx ? " " : "",
                         ctx ? ctx : "");
    yaml_parser_delete(&parser);
    return rc;
  }
  int rc = CSPH_OK;
  yaml_node_t *root = yaml_document_get_root_node(&doc);
  if (root == NULL) {
    *out = csk_ynode_new(a, CSK_Y_MAP, (csk_ymark){file, 1, 1});
    if (*out == NULL) rc = CSPH_ERR_NOMEM;
  } else {
    conv c = {a, &doc, file, e};
    rc = convert(&c, root, 0, out);
  }
  /* A second document would be silently ignored: refuse it. */
  if (rc == CSPH_OK) {
    yaml_document_t extra;
    if (yaml_parser_load(&parser, &extra)) {
      if (yaml_document_get_root_node(&extra) != NULL)
        rc = csk_err_set(e, CSPH_ERR_INPUT, "%s:%d:%d: only one YAML document is allowed", file,
                         (int)extra.start_mark.line + 1, (int)extra.start_mark.column + 1);
      yaml_document_delete(&extra);
    }
  }
  yaml_document_delete(&doc);
  yaml_parser_delete(&parser);
  return rc;
}

static void remark(csk_ynode *n, csk_ymark m, int depth) {
  n->mark = m;
  if (n->type == CSK_Y_SCALAR || depth > 64) return;
  for (int i = 0; i < n->n; i++) {
    remark(n->items[i], m, depth + 1);
    if (n->keys) remark(n->keys[i], m, depth + 1);
  }
}

int csk_yaml_override(csk_arena *a, csk_ynode *root, const char *assignment, csk_err *e) {
  const char *eq = strchr(assignment, '=');
  if (eq == NULL || eq == assignment)
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "--set '%s': expected section.param=value, e.g. geometry.resolution=0.5mm",
                       assignment);
  char *desc = csk_arena_printf(a, "--set '%s'", assignment);
  char *path = csk_arena_strndup(a, assignment, (size_t)(eq - assignment));
  const char *value_text = eq + 1;
  if (desc == NULL || path == NULL) return CSPH_ERR_NOMEM;
  if (strchr(path, '.') == NULL)
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "%s: the name must be section.param (e.g. time.end), not '%s'", desc, path);

  csk_ynode *value;
  if (*value_text == '\0') {
    value = csk_ynode_new(a, CSK_Y_SCALAR, (csk_ymark){desc, 0, 0});
    if (value == NULL) return CSPH_ERR_NOMEM;
    value->scalar = "";
  } else {
    CSK_TRY(e, csk_yaml_parse(a, desc, value_text, strlen(value_text), &value, e));
  }
  /* Errors about the value point at the command line, not at a line of a file. */
  csk_ymark cmd = {desc, 0, 0};
  remark(value, cmd, 0);

  if (root->type != CSK_Y_MAP)
    return csk_err_set(e, CSPH_ERR_INPUT, "%s: the scene is not a mapping", desc);
  csk_ynode *node = root;
  char *save = NULL;
  char *part = strtok_r(path, ".", &save);
  while (part) {
    char *next = strtok_r(NULL, ".", &save);
    if (node->type == CSK_Y_SCALAR) {
      /* `law: guccione` plus `--set mech.law.C=...` means {plugin: guccione, C: ...}. */
      csk_ynode *name = node;
      csk_ynode *pk = csk_ynode_new(a, CSK_Y_SCALAR, cmd);
      if (pk == NULL) return CSPH_ERR_NOMEM;
      pk->scalar = "plugin";
      csk_ynode *copy = csk_ynode_new(a, CSK_Y_SCALAR, name->mark);
      if (copy == NULL) return CSPH_ERR_NOMEM;
      copy->scalar = name->scalar;
      copy->quoted = name->quoted;
      name->type = CSK_Y_MAP;
      name->scalar = NULL;
      CSK_TRY(e, csk_ymap_put(a, name, pk, copy));
    }
    if (node->type == CSK_Y_SEQ) {
      /* A list item by its 0-based index: `--set ep.stimuli.0.amplitude=2/ms`. */
      char *end;
      long k = strtol(part, &end, 10);
      if (end == part || *end != '\0' || k < 0 || k >= node->n)
        return csk_err_set(e, CSPH_ERR_INPUT,
                           "%s: '%s' is not an index of that list of %d item(s) (0 to %d)", desc,
                           part, node->n, node->n - 1);
      if (next == NULL) {
        node->items[k] = value;
        return CSPH_OK;
      }
      node = node->items[k];
      part = next;
      continue;
    }
    if (node->type != CSK_Y_MAP)
      return csk_err_set(e, CSPH_ERR_INPUT, "%s: '%s' is not a section that takes parameters", desc,
                         part);
    int found = -1;
    for (int i = 0; i < node->n; i++)
      if (strcmp(node->keys[i]->scalar, part) == 0) found = i;
    if (next == NULL) {
      if (found >= 0) {
        node->items[found] = value;
      } else {
        csk_ynode *k = csk_ynode_new(a, CSK_Y_SCALAR, cmd);
        if (k == NULL) return CSPH_ERR_NOMEM;
        k->scalar = csk_arena_strdup(a, part);
        CSK_TRY(e, csk_ymap_put(a, node, k, value));
      }
      return CSPH_OK;
    }
    if (found < 0) {
      csk_ynode *k = csk_ynode_new(a, CSK_Y_SCALAR, cmd);
      csk_ynode *m = csk_ynode_new(a, CSK_Y_MAP, cmd);
      if (k == NULL || m == NULL) return CSPH_ERR_NOMEM;
      k->scalar = csk_arena_strdup(a, part);
      CSK_TRY(e, csk_ymap_put(a, node, k, m));
      node = m;
    } else {
      node = node->items[found];
    }
    part = next;
  }
  return CSPH_OK;
}
