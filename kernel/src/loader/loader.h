/*
 * Plug-in loading: finds a plug-in by name on the search path (or by explicit path),
 * dlopens it, calls its one entry symbol and checks the descriptor hard: ABI version,
 * type-size fingerprint, name, kind, parameter and field tables. A shared object is
 * loaded once and reference-counted by the instances that use it.
 *
 * Search path, in order: folders added to the session, CARDIOSPH_PLUGIN_PATH (':'-
 * separated), then the library's own folder <libdir>/cardiosph/plugins. The name
 * "geometry/land_ellipsoid" is the file <dir>/geometry/land_ellipsoid.so.
 */
#ifndef CSK_LOADER_H
#define CSK_LOADER_H

#include "base/base.h"

typedef struct csk_lib {
  char *path; /* the file, as opened */
  void *handle;
  const csph_plugin *desc;
  int refs;
  struct csk_lib *next;
} csk_lib;

typedef struct csk_loader {
  csk_arena *arena;
  const char **dirs;
  int n_dirs;
  csk_lib *libs;
} csk_loader;

/* The three OS calls, kept out of the rest of the kernel. */
void *csk_dl_open(const char *path, char *why, size_t why_size);
void *csk_dl_sym(void *handle, const char *symbol);
void csk_dl_close(void *handle);

int csk_loader_init(csk_loader *L, csk_arena *a, const char *const *extra, int n_extra, csk_err *e);
/* True when `ref` names a file rather than a plug-in ("./x.so", "/abs/x.so", "x.so"). */
int csk_loader_is_path(const char *ref);
/* Opens a plug-in by name, or by path (relative paths against base_dir, may be NULL). */
int csk_loader_open(csk_loader *L, const char *ref, const char *base_dir, csk_lib **out,
                    csk_err *e);
void csk_loader_release(csk_loader *L, csk_lib *lib);
void csk_loader_close_all(csk_loader *L);

/* Names of every plug-in file on the search path (first one wins), sorted. */
int csk_loader_scan(csk_loader *L, const char ***names, int *n);
/* Checks a descriptor as loading does; `file` is used in messages. */
int csk_loader_check_desc(const csph_plugin *d, const char *file, csk_err *e);
const char *csk_kind_name(csph_kind k);

#endif
