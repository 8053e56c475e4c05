/* Plug-in loading; see loader.h. */
#define _GNU_SOURCE
#include "loader/loader.h"

#include <dirent.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "scene/params.h"

void *csk_dl_open(const char *path, char *why, size_t why_size) {
  void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (h == NULL) {
    const char *m = dlerror();
    snprintf(why, why_size, "%s", m ? m : "unknown dlopen error");
  }
  return h;
}

void *csk_dl_sym(void *handle, const char *symbol) { return dlsym(handle, symbol); }

void csk_dl_close(void *handle) {
  if (handle) dlclose(handle);
}

const char *csk_kind_name(csph_kind k) {
  switch (k) {
  case CSPH_KIND_KERNEL:
    return "kernel";
  case CSPH_KIND_GEOMETRY:
    return "geometry";
  case CSPH_KIND_FIBRES:
    return "fibres";
  case CSPH_KIND_EP:
    return "ep";
  case CSPH_KIND_MECH:
    return "mech";
  case CSPH_KIND_LAW:
    return "law";
  case CSPH_KIND_SARCOMERE:
    return "sarcomere";
  case CSPH_KIND_CIRCULATION:
    return "circulation";
  case CSPH_KIND_BC:
    return "bc";
  case CSPH_KIND_OTHER:
    return "other";
  case CSPH_KIND_SOLVER:
    return "solver";
  default:
    return NULL;
  }
}

static int is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int is_file(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static int add_dir(csk_loader *L, const char *d, int *cap) {
  if (d == NULL || *d == '\0') return CSPH_OK;
  for (int i = 0; i < L->n_dirs; i++)
    if (strcmp(L->dirs[i], d) == 0) return CSPH_OK;
  if (L->n_dirs == *cap) {
    int nc = *cap ? *cap * 2 : 8;
    const char **nd = csk_arena_alloc(L->arena, sizeof *nd * (size_t)nc);
    if (nd == NULL) return CSPH_ERR_NOMEM;
    if (L->n_dirs) memcpy(nd, L->dirs, sizeof *nd * (size_t)L->n_dirs);
    L->dirs = nd;
    *cap = nc;
  }
  L->dirs[L->n_dirs] = csk_arena_strdup(L->arena, d);
  if (L->dirs[L->n_dirs] == NULL) return CSPH_ERR_NOMEM;
  L->n_dirs++;
  return CSPH_OK;
}

int csk_loader_init(csk_loader *L, csk_arena *a, const char *const *extra, int n_extra,
                    csk_err *e) {
  memset(L, 0, sizeof *L);
  L->arena = a;
  int cap = 0;
  for (int i = 0; i < n_extra; i++) CSK_TRY(e, add_dir(L, extra[i], &cap));
  const char *env = getenv("CARDIOSPH_PLUGIN_PATH");
  if (env) {
    char *copy = csk_arena_strdup(a, env), *save = NULL;
    if (copy == NULL) return CSPH_ERR_NOMEM;
    for (char *t = strtok_r(copy, ":", &save); t; t = strtok_r(NULL, ":", &save))
      CSK_TRY(e, add_dir(L, t, &cap));
  }
  /* The library's own plug-in folder: <dir of libcardiosph>/cardiosph/plugins. */
  Dl_info info;
  if (dladdr((void *)&csk_loader_init, &info) && info.dli_fname) {
    char self[PATH_MAX];
    if (realpath(info.dli_fname, self)) {
      char *slash = strrchr(self, '/');
      if (slash) {
        *slash = '\0';
        char *d = csk_arena_printf(a, "%s/cardiosph/plugins", self);
        if (d && is_dir(d)) CSK_TRY(e, add_dir(L, d, &cap));
      }
    }
  }
  return CSPH_OK;
}

int csk_loader_is_path(const char *ref) {
  size_t n = strlen(ref);
  return ref[0] == '/' || strncmp(ref, "./", 2) == 0 || strncmp(ref, "../", 3) == 0 ||
         (n > 3 && strcmp(ref + n - 3, ".so") == 0);
}

/* A field name with its templates ({instance}, {key} of a string parameter) replaced by a
   letter must be a valid name. */
static int valid_field_name(const char *name, const csph_param *params) {
  char buf[256];
  size_t n = 0;
  for (const char *p = name; *p && n + 2 < sizeof buf; p++) {
    if (*p != '{') {
      buf[n++] = *p;
      continue;
    }
    const char *close = strchr(p, '}');
    if (close == NULL || close == p + 1) return 0;
    size_t klen = (size_t)(close - p - 1);
    int known = klen == 8 && strncmp(p + 1, "instance", 8) == 0;
    for (const csph_param *q = params; !known && q && q->name; q++)
      known =
          q->type == CSPH_P_STRING && strlen(q->name) == klen && strncmp(q->name, p + 1, klen) == 0;
    if (!known) return 0;
    buf[n++] = 'k';
    p = close;
  }
  buf[n] = '\0';
  return n > 0 && csk_valid_name(buf);
}

static int check_fields(const csph_field_spec *t, const csph_param *params, const char *what,
                        const char *file, csk_err *e) {
  for (const csph_field_spec *f = t; f && f->name; f++) {
    if (!valid_field_name(f->name, params))
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in file '%s': %s field name '%s' must use letters, digits, '_', "
                         "'-' or '.', and templates {instance} or {key} of a string parameter",
                         file, what, f->name);
    if (f->elem < CSPH_SCALAR || f->elem > CSPH_FLAG8)
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in file '%s': %s field '%s' has an unknown element type %d", file,
                         what, f->name, (int)f->elem);
    if (f->scope != CSPH_PER_PARTICLE && f->scope != CSPH_GLOBAL)
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in file '%s': %s field '%s' is neither per particle nor global",
                         file, what, f->name);
    for (const csph_field_spec *g = t; g != f; g++)
      if (strcmp(g->name, f->name) == 0)
        return csk_err_set(e, CSPH_ERR_ABI, "plug-in file '%s': %s field '%s' is listed twice",
                           file, what, f->name);
  }
  return CSPH_OK;
}

int csk_loader_check_desc(const csph_plugin *d, const char *file, csk_err *e) {
  if (d->abi_version != CSPH_ABI_VERSION)
    return csk_err_set(e, CSPH_ERR_ABI,
                       "plug-in file '%s' was built for cardiosph plug-in ABI %u, but this "
                       "kernel speaks ABI %u: rebuild it against this kernel's headers",
                       file, (unsigned)d->abi_version, (unsigned)CSPH_ABI_VERSION);
  if (d->fingerprint != CSPH_FINGERPRINT) {
    uint32_t f = d->fingerprint, k = CSPH_FINGERPRINT;
    return csk_err_set(e, CSPH_ERR_ABI,
                       "plug-in file '%s' was built with other type sizes (double %u, index %u, "
                       "gid %u, pointer %u bytes) than this kernel (double %u, index %u, gid %u, "
                       "pointer %u bytes): rebuild it against this kernel's headers",
                       file, f & 0xff, (f >> 8) & 0xff, (f >> 16) & 0xff, f >> 24, k & 0xff,
                       (k >> 8) & 0xff, (k >> 16) & 0xff, k >> 24);
  }
  if (d->name == NULL || strchr(d->name, '/') == NULL)
    return csk_err_set(e, CSPH_ERR_ABI,
                       "plug-in file '%s' has no valid name (expected 'folder/name')", file);
  if (csk_kind_name(d->kind) == NULL)
    return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s (%s) declares an unknown kind %d", d->name,
                       file, (int)d->kind);
  if (d->summary == NULL || d->version == NULL)
    return csk_err_set(e, CSPH_ERR_ABI, "plug-in %s (%s) lacks a summary or version", d->name,
                       file);
  if ((d->iface == NULL) != (d->iface_name == NULL))
    return csk_err_set(e, CSPH_ERR_ABI,
                       "plug-in %s (%s): iface and iface_name must be set together", d->name, file);
  CSK_TRY(e, check_fields(d->provides, d->params, "provided", file, e));
  CSK_TRY(e, check_fields(d->requires, d->params, "required", file, e));
  for (const csph_param *p = d->params; p && p->name; p++)
    if (strcmp(p->name, "plugin") == 0 || strcmp(p->name, "dt") == 0)
      return csk_err_set(e, CSPH_ERR_ABI,
                         "plug-in %s (%s): parameter name '%s' is reserved by the kernel", d->name,
                         file, p->name);
  CSK_TRY(e, csk_params_check_table(d->params, d->config_size, d->name, e));
  return CSPH_OK;
}

/* Opens `path` as a plug-in file; `want` is the name it must declare, or NULL. */
static int open_file(csk_loader *L, const char *path, const char *want, csk_lib **out, csk_err *e) {
  char real[PATH_MAX];
  if (realpath(path, real) == NULL)
    return csk_err_set(e, CSPH_ERR_INPUT, "plug-in file '%s' does not exist", path);
  for (csk_lib *l = L->libs; l; l = l->next) {
    if (strcmp(l->path, real) == 0) {
      l->refs++;
      *out = l;
      return CSPH_OK;
    }
  }
  char why[1024];
  void *h = csk_dl_open(real, why, sizeof why);
  if (h == NULL)
    return csk_err_set(e, CSPH_ERR_INPUT, "cannot load plug-in file '%s': %s", path, why);
  typedef const csph_plugin *(*entry_fn)(void);
  entry_fn entry;
  void *sym = csk_dl_sym(h, CSPH_ENTRY_SYMBOL);
  memcpy(&entry, &sym, sizeof entry);
  if (entry == NULL) {
    csk_dl_close(h);
    return csk_err_set(e, CSPH_ERR_ABI,
                       "'%s' is not a cardiosph plug-in: it exports no %s() (use CSPH_PLUGIN)",
                       path, CSPH_ENTRY_SYMBOL);
  }
  const csph_plugin *d = entry();
  int rc = d ? csk_loader_check_desc(d, path, e)
             : csk_err_set(e, CSPH_ERR_ABI, "plug-in file '%s': %s() returned NULL", path,
                           CSPH_ENTRY_SYMBOL);
  if (rc == CSPH_OK && want && strcmp(d->name, want) != 0)
    rc = csk_err_set(e, CSPH_ERR_ABI, "plug-in file '%s' declares itself '%s', not '%s'", path,
                     d->name, want);
  for (csk_lib *l = L->libs; rc == CSPH_OK && l; l = l->next)
    if (strcmp(l->desc->name, d->name) == 0)
      rc = csk_err_set(e, CSPH_ERR_INPUT,
                       "two files declare plug-in '%s': '%s' and '%s'; keep one on the path",
                       d->name, l->path, path);
  if (rc != CSPH_OK) {
    csk_dl_close(h);
    return rc;
  }
  csk_lib *lib = csk_arena_alloc(L->arena, sizeof *lib);
  if (lib == NULL) {
    csk_dl_close(h);
    return CSPH_ERR_NOMEM;
  }
  lib->path = csk_arena_strdup(L->arena, real);
  lib->handle = h;
  lib->desc = d;
  lib->refs = 1;
  lib->next = L->libs;
  L->libs = lib;
  *out = lib;
  return CSPH_OK;
}

int csk_loader_open(csk_loader *L, const char *ref, const char *base_dir, csk_lib **out,
                    csk_err *e) {
  if (csk_loader_is_path(ref)) {
    char path[PATH_MAX];
    if (ref[0] != '/' && base_dir && *base_dir)
      snprintf(path, sizeof path, "%s/%s", base_dir, ref);
    else
      snprintf(path, sizeof path, "%s", ref);
    return open_file(L, path, NULL, out, e);
  }
  for (csk_lib *l = L->libs; l; l = l->next) {
    if (strcmp(l->desc->name, ref) == 0) {
      l->refs++;
      *out = l;
      return CSPH_OK;
    }
  }
  if (strstr(ref, "..") != NULL)
    return csk_err_set(e, CSPH_ERR_INPUT, "invalid plug-in name '%s'", ref);
  for (int i = 0; i < L->n_dirs; i++) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/%s.so", L->dirs[i], ref);
    if (is_file(path)) return open_file(L, path, ref, out, e);
  }
  /* Not found: suggest the closest name on the path. */
  const char **names = NULL;
  int n = 0;
  csk_loader_scan(L, &names, &n);
  const char *s = csk_suggest(ref, names, (size_t)n);
  csk_buf dirs;
  csk_buf_init(&dirs);
  for (int i = 0; i < L->n_dirs; i++) csk_buf_printf(&dirs, "%s%s", i ? ":" : "", L->dirs[i]);
  int rc;
  if (s)
    rc = csk_err_set(e, CSPH_ERR_INPUT, "no plug-in '%s'; did you mean '%s'?", ref, s);
  else
    rc = csk_err_set(e, CSPH_ERR_INPUT,
                     "no plug-in '%s' on the search path (%s); `cardiosph plugins` lists them, "
                     "CARDIOSPH_PLUGIN_PATH adds folders",
                     ref, L->n_dirs ? csk_buf_str(&dirs) : "empty");
  csk_buf_free(&dirs);
  free(names);
  return rc;
}

void csk_loader_release(csk_loader *L, csk_lib *lib) {
  CSK_UNUSED(L);
  if (lib && lib->refs > 0) lib->refs--;
}

void csk_loader_close_all(csk_loader *L) {
  /* Instances are destroyed before this runs, so no plug-in code is still in use. */
  for (csk_lib *l = L->libs; l; l = l->next) {
    csk_dl_close(l->handle);
    l->handle = NULL;
  }
  L->libs = NULL;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static void scan_dir(csk_loader *L, const char *root, const char *rel, int depth,
                     const char ***names, int *n, int *cap) {
  char path[PATH_MAX];
  if (snprintf(path, sizeof path, "%s%s%s", root, rel[0] ? "/" : "", rel) >= (int)sizeof path)
    return;
  DIR *d = opendir(path);
  if (d == NULL) return;
  struct dirent *ent;
  while ((ent = readdir(d)) != NULL) {
    if (ent->d_name[0] == '.') continue;
    char sub[PATH_MAX], full[2 * PATH_MAX];
    if (snprintf(sub, sizeof sub, "%s%s%s", rel, rel[0] ? "/" : "", ent->d_name) >=
            (int)sizeof sub ||
        snprintf(full, sizeof full, "%s/%s", root, sub) >= (int)sizeof full)
      continue;
    if (is_dir(full)) {
      if (depth < 2) scan_dir(L, root, sub, depth + 1, names, n, cap);
      continue;
    }
    size_t len = strlen(sub);
    if (len < 4 || strcmp(sub + len - 3, ".so") != 0 || strchr(sub, '/') == NULL) continue;
    sub[len - 3] = '\0';
    int dup = 0;
    for (int i = 0; i < *n; i++) dup |= strcmp((*names)[i], sub) == 0;
    if (dup) continue;
    if (*n == *cap) {
      int nc = *cap ? *cap * 2 : 32;
      const char **nn = realloc(*names, sizeof *nn * (size_t)nc);
      if (nn == NULL) break;
      *names = nn;
      *cap = nc;
    }
    (*names)[(*n)++] = csk_arena_strdup(L->arena, sub);
  }
  closedir(d);
}

int csk_loader_scan(csk_loader *L, const char ***names, int *n) {
  int cap = 0;
  *names = NULL;
  *n = 0;
  for (int i = 0; i < L->n_dirs; i++) scan_dir(L, L->dirs[i], "", 0, names, n, &cap);
  if (*n) qsort(*names, (size_t)*n, sizeof **names, cmp_str);
  return CSPH_OK;
}
