/*
 * Parameter tables: checking a plug-in's static table at load, filling its config struct
 * from a scene mapping (with units, ranges, choices, sub-plug-ins and lists), and writing
 * the values back as JSON for the run metadata.
 */
#ifndef CSK_PARAMS_H
#define CSK_PARAMS_H

#include "base/base.h"
#include "scene/ydom.h"

typedef struct csk_params_env {
  csk_arena *arena;
  csk_err *err;
  const char *base_dir; /* relative CSPH_P_PATH values are taken from here (may be NULL) */
  /* Opens the sub-plug-in `name` (prefix already applied) for parameter `p` of section
     `path`; `map` is the long form's mapping ({plugin: ..., params}) or NULL. */
  int (*open_sub)(void *user, const char *path, const csph_param *p, const char *name,
                  const csk_ynode *where, const csk_ynode *map, csph_sub **out);
  /* Writes a sub-plug-in's name and parameters as a JSON object. */
  void (*sub_json)(void *user, csk_buf *b, const csph_sub *sub);
  void *user;
} csk_params_env;

/* Fills `config` from `map` (NULL: defaults only). `path` names the section in messages
   ("geometry", "mech.law"), `owner` the plug-in. Keys listed in `reserved` (NULL-ended)
   are the caller's. Every problem is reported; returns CSPH_ERR_INPUT if any. */
int csk_params_fill(csk_params_env *env, const char *path, const char *owner,
                    const csph_param *table, const csk_ynode *map, const char *const *reserved,
                    void *config);

/* Checks a table: names, types, offsets within config_size, units, ranges and defaults.
   Returns CSPH_ERR_ABI with a message naming `owner` when the table is malformed. */
int csk_params_check_table(const csph_param *table, size_t config_size, const char *owner,
                           csk_err *e);

void csk_params_json(csk_params_env *env, csk_buf *b, const csph_param *table, const void *config);

/* The parameter called `name`, or NULL. */
const csph_param *csk_params_find(const csph_param *table, const char *name);
/* "real", "vec3", ... for messages and docs. */
const char *csk_param_type_name(csph_param_type t);
/* Human-readable allowed range, e.g. "> 0", "0 to 1", or "" when unbounded. */
void csk_param_range_text(const csph_param *p, char *out, size_t size);

#endif
