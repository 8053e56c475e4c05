/* Helpers of the cardiosph command: see cliutil.h. */
#define _POSIX_C_SOURCE 200809L
#include "cliutil.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double cli_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int make_dir(const char *path) {
  if (mkdir(path, 0777) == 0 || errno == EEXIST) return 0;
  return -1;
}

/* mkdir -p */
int cli_make_dirs(const char *path) {
  char buf[4096];
  snprintf(buf, sizeof buf, "%s", path);
  for (char *p = buf + 1; *p; p++)
    if (*p == '/') {
      *p = '\0';
      if (make_dir(buf)) return -1;
      *p = '/';
    }
  return make_dir(buf);
}

char *cli_read_all(const char *path) {
  FILE *f = fopen(path, "rb");
  if (f == NULL) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  if (buf) buf[n] = '\0';
  fclose(f);
  return buf;
}

int cli_write_atomic(const char *path, const char *text, size_t len) {
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  FILE *f = fopen(tmp, "wb");
  if (f == NULL) return -1;
  int ok = fwrite(text, 1, len, f) == len;
  ok &= fflush(f) == 0;
  ok &= fsync(fileno(f)) == 0;
  ok &= fclose(f) == 0;
  if (!ok || rename(tmp, path) != 0) {
    unlink(tmp);
    return -1;
  }
  return 0;
}

void cli_printf(cli_text *t, const char *fmt, ...) {
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(t->s ? t->s + t->len : NULL, t->s ? t->cap - t->len : 0, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    if (t->s && t->len + (size_t)n < t->cap) {
      t->len += (size_t)n;
      return;
    }
    size_t cap = (t->cap ? 2 * t->cap : 4096) + (size_t)n;
    char *s = realloc(t->s, cap);
    if (s == NULL) return;
    t->s = s;
    t->cap = cap;
  }
}

void cli_csv_field(cli_text *t, const char *s) {
  if (strpbrk(s, ",\"\n\r") == NULL) {
    cli_printf(t, "%s", s);
    return;
  }
  cli_printf(t, "\"");
  for (const char *p = s; *p; p++) cli_printf(t, *p == '"' ? "\"\"" : "%c", *p);
  cli_printf(t, "\"");
}

char *cli_default_out(const char *prefix, const char *path) {
  const char *base = strrchr(path, '/');
  base = base ? base + 1 : path;
  const char *dot = strrchr(base, '.');
  size_t n = dot && dot != base ? (size_t)(dot - base) : strlen(base),
         size = n + strlen(prefix) + 8;
  char *out = malloc(size);
  if (out) snprintf(out, size, "out/%s-%.*s", prefix, (int)n, base);
  return out;
}
