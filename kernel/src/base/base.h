/*
 * Kernel-private basics: error records, an arena for session-lifetime memory, growable
 * strings, JSON writing and small text helpers. Nothing here is exported from the
 * library (the kernel builds with hidden visibility); the csk_ prefix marks internals.
 */
#ifndef CSK_BASE_H
#define CSK_BASE_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "cardiosph/plugin.h"

#define CSK_UNUSED(x) ((void)(x))
#define CSK_ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))
#define CSK_PI 3.14159265358979323846

/* ---- errors ------------------------------------------------------------------------ */
/* An error record collects one or more messages (scene validation reports every problem
   it finds, one per line) and the status of the first one. */
typedef struct csk_err {
  int code;  /* csph_status of the first error, CSPH_OK if none */
  int count; /* messages recorded */
  size_t len;
  char msg[8192];
} csk_err;

void csk_err_clear(csk_err *e);
/* Records a message; returns `code` so that `return csk_err_set(...)` reads well. */
int csk_err_set(csk_err *e, int code, const char *fmt, ...) CSPH_PRINTF(3, 4);
int csk_err_vset(csk_err *e, int code, const char *fmt, va_list ap);
/* Adds context to the last message, e.g. the calling function for internal errors. */
void csk_err_context(csk_err *e, const char *fmt, ...) CSPH_PRINTF(2, 3);

/* Propagates a failing status; an internal error also records where it passed. */
#define CSK_TRY(err, expr)                                                                         \
  do {                                                                                             \
    int csk_rc_ = (expr);                                                                          \
    if (csk_rc_ != CSPH_OK) {                                                                      \
      if (csk_rc_ == CSPH_ERR_INTERNAL)                                                            \
        csk_err_context((err), "  at %s:%d (%s)", __FILE__, __LINE__, __func__);                   \
      return csk_rc_;                                                                              \
    }                                                                                              \
  } while (0)

/* ---- memory ------------------------------------------------------------------------ */
/* Session-lifetime allocations (strings, configs, tables) go to an arena, freed at once. */
typedef struct csk_arena_block csk_arena_block;
typedef struct csk_arena {
  csk_arena_block *head;
  size_t bytes; /* total requested, for the memory estimate */
} csk_arena;

void *csk_arena_alloc(csk_arena *a, size_t size); /* zeroed, 16-byte aligned; NULL: OOM */
char *csk_arena_strdup(csk_arena *a, const char *s);
char *csk_arena_strndup(csk_arena *a, const char *s, size_t n);
char *csk_arena_printf(csk_arena *a, const char *fmt, ...) CSPH_PRINTF(2, 3);
void csk_arena_free(csk_arena *a);

/* Cache-line aligned, zeroed storage for particle arrays; free with csk_aligned_free. */
void *csk_aligned_calloc(size_t count, size_t size);
void csk_aligned_free(void *p);

/* ---- growable strings -------------------------------------------------------------- */
typedef struct csk_buf {
  char *data;
  size_t len, cap;
  int failed; /* an allocation failed: the content is truncated */
} csk_buf;

void csk_buf_init(csk_buf *b);
void csk_buf_free(csk_buf *b);
void csk_buf_put(csk_buf *b, const char *s, size_t n);
void csk_buf_puts(csk_buf *b, const char *s);
void csk_buf_printf(csk_buf *b, const char *fmt, ...) CSPH_PRINTF(2, 3);
void csk_buf_vprintf(csk_buf *b, const char *fmt, va_list ap);
const char *csk_buf_str(const csk_buf *b); /* never NULL */

/* ---- JSON output ------------------------------------------------------------------- */
void csk_json_string(csk_buf *b, const char *s);
void csk_json_number(csk_buf *b, double v); /* shortest round-trip form; NaN/inf: null */

/* ---- text -------------------------------------------------------------------------- */
/* Names that become HDF5 paths, XDMF attributes, CSV columns or folders (fields, sets,
   probes, instances, scenes): letters, digits, '_', '-' and '.', not starting with '.'. */
int csk_valid_name(const char *s);
size_t csk_edit_distance(const char *a, const char *b);
/* The candidate closest to `word`, or NULL when none is close enough to suggest. */
const char *csk_suggest(const char *word, const char *const *candidates, size_t n);
/* Formats seconds as "12 ms", "3.5 s", ... for messages. */
void csk_fmt_seconds(char *out, size_t size, double seconds);
/* Shortest "%.*g" form of v that reads back exactly. */
void csk_fmt_double(char *out, size_t size, double v);
int csk_write_file_atomic(const char *path, const char *data, size_t len, csk_err *e);
int csk_mkdir_p(const char *path, csk_err *e);
char *csk_read_file(const char *path, size_t *len, csk_err *e); /* malloc'ed; free() it */
double csk_wall_seconds(void);

#endif
