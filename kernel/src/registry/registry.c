/* The registry; see registry.h. */
#include "registry/registry.h"

#include <stdlib.h>
#include <string.h>

const char *csk_elem_name(csph_elem e) {
  switch (e) {
  case CSPH_SCALAR:
    return "scalar";
  case CSPH_VEC3:
    return "vec3";
  case CSPH_MAT3:
    return "mat3";
  case CSPH_INT32:
    return "int32";
  case CSPH_FLAG8:
    return "flag8";
  default:
    return "?";
  }
}

int csk_elem_ncomp(csph_elem e) { return e == CSPH_VEC3 ? 3 : e == CSPH_MAT3 ? 9 : 1; }

size_t csk_elem_size(csph_elem e) {
  switch (e) {
  case CSPH_SCALAR:
    return sizeof(double);
  case CSPH_VEC3:
    return 3 * sizeof(double);
  case CSPH_MAT3:
    return 9 * sizeof(double);
  case CSPH_INT32:
    return sizeof(int32_t);
  case CSPH_FLAG8:
    return sizeof(uint8_t);
  default:
    return 0;
  }
}

void csk_reg_init(csk_reg *r, csk_arena *a) {
  memset(r, 0, sizeof *r);
  r->arena = a;
}

void csk_reg_free(csk_reg *r) {
  for (int i = 0; i < r->n_fields; i++) {
    csk_aligned_free(r->fields[i]->data);
    free(r->fields[i]->decls);
  }
  for (int i = 0; i < r->n_sets; i++) {
    free(r->sets[i]->index);
    free(r->sets[i]->normal);
    free(r->sets[i]->area);
  }
  free(r->fields);
  free(r->sets);
  csk_aligned_free(r->gid);
  memset(r, 0, sizeof *r);
}

csk_field *csk_reg_find(const csk_reg *r, const char *name) {
  for (int i = 0; i < r->n_fields; i++)
    if (strcmp(r->fields[i]->name, name) == 0) return r->fields[i];
  return NULL;
}

static const char *scope_name(csph_scope s) { return s == CSPH_GLOBAL ? "global" : "per particle"; }

int csk_reg_declare(csk_reg *r, void *owner, const char *owner_name, const csph_field_spec *table,
                    int provides, csk_err *e) {
  for (const csph_field_spec *s = table; s && s->name; s++) {
    csk_field *f = csk_reg_find(r, s->name);
    if (f == NULL) {
      if (r->n_fields == r->cap_fields) {
        int nc = r->cap_fields ? r->cap_fields * 2 : 32;
        csk_field **nf = realloc(r->fields, sizeof *nf * (size_t)nc);
        if (nf == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
        r->fields = nf;
        r->cap_fields = nc;
      }
      f = csk_arena_alloc(r->arena, sizeof *f);
      if (f == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
      f->name = s->name;
      f->elem = s->elem;
      f->scope = s->scope;
      f->ncomp = csk_elem_ncomp(s->elem);
      f->elem_size = csk_elem_size(s->elem);
      f->unit = s->unit;
      f->doc = s->doc;
      r->fields[r->n_fields++] = f;
    } else if (f->elem != s->elem || f->scope != s->scope) {
      return csk_err_set(e, CSPH_ERR_INPUT,
                         "field '%s': %s declares it %s %s, but %s declares it %s %s", s->name,
                         f->decls[0].owner_name, csk_elem_name(f->elem), scope_name(f->scope),
                         owner_name, csk_elem_name(s->elem), scope_name(s->scope));
    }
    if (provides && f->provider == NULL && f->unit == NULL) f->unit = s->unit;
    if (provides && s->doc) f->doc = s->doc;
    if (f->n_decls == f->cap_decls) {
      int nc = f->cap_decls ? f->cap_decls * 2 : 4;
      csk_decl *nd = realloc(f->decls, sizeof *nd * (size_t)nc);
      if (nd == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
      f->decls = nd;
      f->cap_decls = nc;
    }
    f->decls[f->n_decls++] = (csk_decl){owner, owner_name, s, provides};
  }
  return CSPH_OK;
}

int csk_reg_demand(csk_reg *r, const char *name, const char *who, csk_err *e) {
  csk_field *f = csk_reg_find(r, name);
  if (f == NULL) {
    const char **names = malloc(sizeof *names * (size_t)(r->n_fields + 1));
    if (names == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
    for (int i = 0; i < r->n_fields; i++) names[i] = r->fields[i]->name;
    const char *s = csk_suggest(name, names, (size_t)r->n_fields);
    csk_buf all;
    csk_buf_init(&all);
    for (int i = 0; i < r->n_fields; i++) csk_buf_printf(&all, "%s%s", i ? ", " : "", names[i]);
    int rc = s ? csk_err_set(e, CSPH_ERR_INPUT,
                             "%s: no field '%s' in this scene; did you mean "
                             "'%s'?",
                             who, name, s)
               : csk_err_set(e, CSPH_ERR_INPUT,
                             "%s: no field '%s' in this scene (its plug-ins declare: %s)", who,
                             name, csk_buf_str(&all));
    csk_buf_free(&all);
    free(names);
    return rc;
  }
  f->needed = 1;
  f->demanded_by_output = 1;
  return CSPH_OK;
}

int csk_reg_resolve(csk_reg *r, void (*hint)(void *user, const char *field, csk_buf *out),
                    void *user, csk_err *e) {
  int errors = 0;
  for (int i = 0; i < r->n_fields; i++) {
    csk_field *f = r->fields[i];
    const csk_decl *regular = NULL, *ondemand = NULL;
    int n_regular = 0, n_ondemand = 0, wanted = 0;
    for (int k = 0; k < f->n_decls; k++) {
      const csk_decl *d = &f->decls[k];
      if (d->provides) {
        if (d->spec->flags & CSPH_FF_OPTIONAL) {
          if (!ondemand) ondemand = d;
          n_ondemand++;
        } else {
          if (regular) {
            csk_err_set(e, CSPH_ERR_INPUT,
                        "field '%s' is provided by both %s and %s: a field needs exactly one "
                        "provider; remove one of them from the scene",
                        f->name, regular->owner_name, d->owner_name);
            errors++;
          }
          if (!regular) regular = d;
          n_regular++;
        }
      } else if (!(d->spec->flags & CSPH_FF_OPTIONAL)) {
        f->needed = 1;
      } else if (d->spec->flags & CSPH_FF_WANTED) {
        wanted = 1;
      }
    }
    f->provider = regular ? regular : ondemand;
    if (wanted && f->provider) f->needed = 1;
    if (!regular && n_ondemand > 1 && f->needed) {
      csk_err_set(e, CSPH_ERR_INPUT,
                  "field '%s' could come from %d plug-ins (%s, ...): choose one, e.g. by adding "
                  "a plug-in that provides it",
                  f->name, n_ondemand, ondemand->owner_name);
      errors++;
    }
    if (f->provider == NULL && f->needed) {
      int reported = 0;
      for (int k = 0; k < f->n_decls; k++) {
        const csk_decl *d = &f->decls[k];
        if (d->provides || (d->spec->flags & CSPH_FF_OPTIONAL)) continue;
        csk_buf h;
        csk_buf_init(&h);
        if (hint) hint(user, f->name, &h);
        if (h.len)
          csk_err_set(e, CSPH_ERR_INPUT,
                      "plug-in %s requires field '%s'; no loaded plug-in provides it; %s would",
                      d->owner_name, f->name, csk_buf_str(&h));
        else
          csk_err_set(e, CSPH_ERR_INPUT,
                      "plug-in %s requires field '%s'; no loaded plug-in provides it, and none "
                      "on the plug-in path would",
                      d->owner_name, f->name);
        csk_buf_free(&h);
        errors++;
        reported++;
      }
      if (f->demanded_by_output && reported == 0) {
        csk_err_set(e, CSPH_ERR_INPUT, "the output asks for field '%s', which nothing provides",
                    f->name);
        errors++;
      }
    }
    f->allocated = f->provider && (regular || f->needed);
  }
  r->resolved = errors == 0;
  return errors ? CSPH_ERR_INPUT : CSPH_OK;
}

const csk_decl *csk_reg_decl_of(const csk_field *f, const void *owner) {
  for (int k = 0; k < f->n_decls; k++)
    if (f->decls[k].owner == owner) return &f->decls[k];
  return NULL;
}

int csk_reg_add_particles(csk_reg *r, csph_index n, csk_err *e) {
  if (r->allocated_storage)
    return csk_err_set(e, CSPH_ERR_INTERNAL, "particles added after field allocation");
  if (n < 0 || (int64_t)r->n_owned + n > INT32_MAX)
    return csk_err_set(e, CSPH_ERR_INPUT, "particle count %d is out of range", (int)n);
  r->n_owned += n;
  r->n_total = r->n_owned; /* no ghosts until the MPI decomposition */
  r->n_global = r->n_owned;
  return CSPH_OK;
}

int csk_reg_allocate(csk_reg *r, csk_err *e) {
  r->gid = csk_aligned_calloc((size_t)(r->n_total ? r->n_total : 1), sizeof *r->gid);
  if (r->gid == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for particle ids");
  for (csph_index i = 0; i < r->n_total; i++) r->gid[i] = (csph_gid)i;
  r->field_bytes = (size_t)r->n_total * sizeof *r->gid;
  for (int i = 0; i < r->n_fields; i++) {
    csk_field *f = r->fields[i];
    if (!f->allocated) continue;
    size_t count = f->scope == CSPH_GLOBAL ? 1 : (size_t)r->n_total;
    f->data = csk_aligned_calloc(count ? count : 1, f->elem_size);
    if (f->data == NULL)
      return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory for field '%s' (%zu bytes)", f->name,
                         count * f->elem_size);
    r->field_bytes += count * f->elem_size;
  }
  r->allocated_storage = 1;
  return CSPH_OK;
}

csk_pset *csk_reg_set_find(const csk_reg *r, const char *name) {
  for (int i = 0; i < r->n_sets; i++)
    if (strcmp(r->sets[i]->name, name) == 0) return r->sets[i];
  return NULL;
}

typedef struct sort_item {
  csph_index idx;
  int from;
} sort_item;

static int cmp_item(const void *a, const void *b) {
  const sort_item *x = a, *y = b;
  return (x->idx > y->idx) - (x->idx < y->idx);
}

int csk_reg_set_define(csk_reg *r, const char *owner_name, const char *name, csph_index n,
                       const csph_index *index, const double *normal, const double *area,
                       csk_err *e) {
  if (!csk_valid_name(name))
    return csk_err_set(e, CSPH_ERR_INPUT,
                       "%s: particle set name '%s' must use letters, digits, '_', '-' or '.'",
                       owner_name, name ? name : "");
  csk_pset *old = csk_reg_set_find(r, name);
  if (old)
    return csk_err_set(e, CSPH_ERR_INPUT, "particle set '%s' is defined by both %s and %s", name,
                       old->owner_name, owner_name);
  if (n < 0 || (n > 0 && index == NULL))
    return csk_err_set(e, CSPH_ERR_INPUT, "%s: set '%s' has no indices", owner_name, name);
  sort_item *items = malloc(sizeof *items * (size_t)(n ? n : 1));
  csk_pset *s = csk_arena_alloc(r->arena, sizeof *s);
  if (items == NULL || s == NULL) {
    free(items);
    return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
  }
  for (csph_index k = 0; k < n; k++) {
    if (index[k] < 0 || index[k] >= r->n_total) {
      free(items);
      return csk_err_set(e, CSPH_ERR_INPUT, "%s: set '%s' holds index %d, outside 0..%d",
                         owner_name, name, (int)index[k], (int)r->n_total - 1);
    }
    items[k] = (sort_item){index[k], (int)k};
  }
  qsort(items, (size_t)n, sizeof *items, cmp_item);
  for (csph_index k = 1; k < n; k++)
    if (items[k].idx == items[k - 1].idx) {
      int twice = (int)items[k].idx;
      free(items);
      return csk_err_set(e, CSPH_ERR_INPUT, "%s: set '%s' lists particle %d twice", owner_name,
                         name, twice);
    }
  s->name = csk_arena_strdup(r->arena, name);
  s->owner_name = owner_name;
  s->n = n;
  s->index = malloc(sizeof *s->index * (size_t)(n ? n : 1));
  s->normal = normal ? malloc(sizeof *s->normal * 3 * (size_t)(n ? n : 1)) : NULL;
  s->area = area ? malloc(sizeof *s->area * (size_t)(n ? n : 1)) : NULL;
  if (s->index == NULL || (normal && !s->normal) || (area && !s->area)) {
    free(items);
    free(s->index);
    free(s->normal);
    free(s->area);
    return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
  }
  for (csph_index k = 0; k < n; k++) {
    int from = items[k].from;
    s->index[k] = items[k].idx;
    if (normal) memcpy(s->normal + 3 * k, normal + 3 * from, 3 * sizeof *normal);
    if (area) s->area[k] = area[from];
  }
  free(items);
  if (r->n_sets == r->cap_sets) {
    int nc = r->cap_sets ? r->cap_sets * 2 : 16;
    csk_pset **ns = realloc(r->sets, sizeof *ns * (size_t)nc);
    if (ns == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
    r->sets = ns;
    r->cap_sets = nc;
  }
  r->sets[r->n_sets++] = s;
  return CSPH_OK;
}
