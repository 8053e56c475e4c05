/*
 * The registry: particles (global ids apart from local indices), typed fields and named
 * particle sets. Plug-ins declare fields in their descriptors; the registry resolves one
 * provider per field, allocates only fields some loaded plug-in provides or needs, and
 * answers who may read or write what.
 *
 * Resolution rules:
 *  - a field has at most one regular provider; an on-demand (CSPH_FF_OPTIONAL) provider
 *    yields to a regular one, and two on-demand providers of a needed field conflict;
 *  - a field is allocated when its provider is regular, or when it is needed: required
 *    (not optionally, or optionally but CSPH_FF_WANTED) by a plug-in, or asked for by the
 *    output;
 *  - a required field without provider is an error that names who would provide it.
 */
#ifndef CSK_REGISTRY_H
#define CSK_REGISTRY_H

#include "base/base.h"

typedef struct csk_decl {
  void *owner;            /* the declaring instance */
  const char *owner_name; /* "geometry (geometry/land_ellipsoid)" */
  const csph_field_spec *spec;
  int provides;
} csk_decl;

typedef struct csk_field {
  const char *name;
  csph_elem elem;
  csph_scope scope;
  int ncomp;
  size_t elem_size; /* bytes of one element (all components) */
  const char *unit, *doc;
  csk_decl *decls;
  int n_decls, cap_decls;
  const csk_decl *provider; /* after resolve; NULL if none */
  int needed;               /* demanded by a requirement or the output */
  int allocated;            /* storage exists (after allocate) */
  int demanded_by_output;
  void *data;
} csk_field;

typedef struct csk_pset {
  const char *name;
  const char *owner_name;
  csph_index n;
  csph_index *index;
  double *normal; /* 3n, or NULL */
  double *area;   /* n, or NULL */
  int estimated;  /* normals/areas come from the SPH indicator method */
} csk_pset;

typedef struct csk_reg {
  csk_arena *arena;
  csph_index n_owned, n_total;
  csph_gid n_global;
  csph_gid *gid;
  csk_field **fields;
  int n_fields, cap_fields;
  csk_pset **sets;
  int n_sets, cap_sets;
  int resolved, allocated_storage;
  size_t field_bytes;
} csk_reg;

void csk_reg_init(csk_reg *r, csk_arena *a);
void csk_reg_free(csk_reg *r);

/* Declares every field in `table` for `owner`; conflicting element types are refused. */
int csk_reg_declare(csk_reg *r, void *owner, const char *owner_name, const csph_field_spec *table,
                    int provides, csk_err *e);
csk_field *csk_reg_find(const csk_reg *r, const char *name);
/* Marks a field as wanted by the output (or a probe); unknown names are refused. */
int csk_reg_demand(csk_reg *r, const char *name, const char *who, csk_err *e);
/* Picks providers. `hint` fills in who could provide a missing field (may be NULL). */
int csk_reg_resolve(csk_reg *r, void (*hint)(void *user, const char *field, csk_buf *out),
                    void *user, csk_err *e);

/* Particles are added before allocation; ids are 0..n-1 in this single-process build. */
int csk_reg_add_particles(csk_reg *r, csph_index n, csk_err *e);
int csk_reg_allocate(csk_reg *r, csk_err *e);

/* The declaration of `name` by `owner`, or NULL. */
const csk_decl *csk_reg_decl_of(const csk_field *f, const void *owner);

int csk_reg_set_define(csk_reg *r, const char *owner_name, const char *name, csph_index n,
                       const csph_index *index, const double *normal, const double *area,
                       csk_err *e);
csk_pset *csk_reg_set_find(const csk_reg *r, const char *name);

const char *csk_elem_name(csph_elem e);
int csk_elem_ncomp(csph_elem e);
size_t csk_elem_size(csph_elem e); /* bytes of one element */

#endif
