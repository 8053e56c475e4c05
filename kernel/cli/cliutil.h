/* Small helpers of the cardiosph command's subcommands (sweep, fit): files written whole or
   not at all, a growing text buffer, CSV fields. */
#ifndef CSPH_CLI_UTIL_H
#define CSPH_CLI_UTIL_H

#include <stddef.h>

/* Monotonic wall-clock seconds. */
double cli_now(void);
/* mkdir -p; 0 or -1 (errno set). */
int cli_make_dirs(const char *path);
/* The whole file, NUL-terminated (the caller frees it), or NULL. */
char *cli_read_all(const char *path);
/* Writes len bytes of text to path through path.tmp, fsync and a rename: the file is whole
   or absent. 0 or -1. */
int cli_write_atomic(const char *path, const char *text, size_t len);

/* "out/<prefix>-<the file's name without its extension>" (the caller frees it), or NULL. */
char *cli_default_out(const char *prefix, const char *path);

/* A growing text buffer: start from {0}, free s. On out of memory it stops growing. */
typedef struct cli_text {
  char *s;
  size_t len, cap;
} cli_text;
void cli_printf(cli_text *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* A CSV field: quoted when it holds a separator, a quote or a line break. */
void cli_csv_field(cli_text *t, const char *s);

#endif
