/*
 * A small YAML tree read with libyaml's document loader. Every node keeps the file, line
 * and column it came from so that validation errors can cite them. Mapping keys must be
 * scalars and unique (libyaml itself accepts duplicates; we refuse them).
 * All memory belongs to the arena passed in.
 */
#ifndef CSK_YDOM_H
#define CSK_YDOM_H

#include "base/base.h"

typedef enum csk_ytype { CSK_Y_SCALAR = 1, CSK_Y_SEQ, CSK_Y_MAP } csk_ytype;

typedef struct csk_ymark {
  const char *file; /* scene path, or a description such as "--set a.b=1" */
  int line, col;    /* 1-based; 0 when the node did not come from a file */
} csk_ymark;

typedef struct csk_ynode csk_ynode;
struct csk_ynode {
  csk_ytype type;
  csk_ymark mark;
  const char *scalar; /* SCALAR: the text */
  int quoted;         /* SCALAR: was quoted in the source */
  int n;              /* SEQ/MAP: entries */
  int cap;
  csk_ynode **items; /* SEQ: items; MAP: values */
  csk_ynode **keys;  /* MAP: keys (scalars) */
};

/* Parses YAML text (one document). An empty document gives an empty mapping. */
int csk_yaml_parse(csk_arena *a, const char *file, const char *text, size_t len, csk_ynode **out,
                   csk_err *e);

/* "file:line:col" or the description alone when line is 0. */
void csk_ymark_format(csk_ymark m, char *out, size_t size);

csk_ynode *csk_ymap_get(const csk_ynode *map, const char *key);
csk_ynode *csk_ymap_key(const csk_ynode *map, const char *key);
int csk_ymap_put(csk_arena *a, csk_ynode *map, csk_ynode *key, csk_ynode *value);
csk_ynode *csk_ynode_new(csk_arena *a, csk_ytype type, csk_ymark mark);

/* Applies "a.b.c=value": the value is parsed as YAML; missing maps are created, and a
   scalar on the path becomes {plugin: scalar} (the long form of a sub-plug-in choice). */
int csk_yaml_override(csk_arena *a, csk_ynode *root, const char *assignment, csk_err *e);

#endif
