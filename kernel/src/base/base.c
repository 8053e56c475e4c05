/* Kernel-private basics; see base.h. */
#define _POSIX_C_SOURCE 200809L
#include "base/base.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ---- errors ------------------------------------------------------------------------ */

void csk_err_clear(csk_err *e) {
  e->code = CSPH_OK;
  e->count = 0;
  e->len = 0;
  e->msg[0] = '\0';
}

int csk_err_vset(csk_err *e, int code, const char *fmt, va_list ap) {
  if (e->code == CSPH_OK) e->code = code;
  e->count++;
  if (e->len > 0 && e->len + 1 < sizeof e->msg) e->msg[e->len++] = '\n';
  if (e->len + 1 < sizeof e->msg) {
    int n = vsnprintf(e->msg + e->len, sizeof e->msg - e->len, fmt, ap);
    if (n > 0) e->len += (size_t)n;
    if (e->len >= sizeof e->msg) e->len = sizeof e->msg - 1;
  }
  return code;
}

int csk_err_set(csk_err *e, int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  csk_err_vset(e, code, fmt, ap);
  va_end(ap);
  return code;
}

void csk_err_context(csk_err *e, const char *fmt, ...) {
  if (e->len + 2 >= sizeof e->msg) return;
  e->msg[e->len++] = '\n';
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(e->msg + e->len, sizeof e->msg - e->len, fmt, ap);
  va_end(ap);
  if (n > 0) e->len += (size_t)n;
  if (e->len >= sizeof e->msg) e->len = sizeof e->msg - 1;
}

/* ---- arena ------------------------------------------------------------------------- */

struct csk_arena_block {
  csk_arena_block *next;
  size_t used, cap;
  _Alignas(16) unsigned char data[];
};

void *csk_arena_alloc(csk_arena *a, size_t size) {
  size = (size + 15u) & ~(size_t)15u;
  if (size == 0) size = 16;
  csk_arena_block *b = a->head;
  if (b == NULL || b->used + size > b->cap) {
    size_t cap = size > 16384 ? size : 16384;
    b = malloc(sizeof *b + cap);
    if (b == NULL) return NULL;
    b->next = a->head;
    b->used = 0;
    b->cap = cap;
    a->head = b;
  }
  void *p = b->data + b->used;
  b->used += size;
  a->bytes += size;
  memset(p, 0, size);
  return p;
}

char *csk_arena_strndup(csk_arena *a, const char *s, size_t n) {
  char *p = csk_arena_alloc(a, n + 1);
  if (p == NULL) return NULL;
  memcpy(p, s, n);
  p[n] = '\0';
  return p;
}

char *csk_arena_strdup(csk_arena *a, const char *s) {
  return s ? csk_arena_strndup(a, s, strlen(s)) : NULL;
}

char *csk_arena_printf(csk_arena *a, const char *fmt, ...) {
  va_list ap, ap2;
  va_start(ap, fmt);
  va_copy(ap2, ap);
  int n = vsnprintf(NULL, 0, fmt, ap);
  va_end(ap);
  char *p = n < 0 ? NULL : csk_arena_alloc(a, (size_t)n + 1);
  if (p) vsnprintf(p, (size_t)n + 1, fmt, ap2);
  va_end(ap2);
  return p;
}

void csk_arena_free(csk_arena *a) {
  csk_arena_block *b = a->head;
  while (b) {
    csk_arena_block *next = b->next;
    free(b);
    b = next;
  }
  a->head = NULL;
  a->bytes = 0;
}

void *csk_aligned_calloc(size_t count, size_t size) {
  if (count != 0 && size > SIZE_MAX / count) return NULL;
  size_t bytes = count * size;
  if (bytes == 0) bytes = 64;
  bytes = (bytes + 63u) & ~(size_t)63u;
  void *p = NULL;
  if (posix_memalign(&p, 64, bytes) != 0) return NULL;
  memset(p, 0, bytes);
  return p;
}

void csk_aligned_free(void *p) { free(p); }

/* ---- growable strings -------------------------------------------------------------- */

void csk_buf_init(csk_buf *b) { memset(b, 0, sizeof *b); }

void csk_buf_free(csk_buf *b) {
  free(b->data);
  csk_buf_init(b);
}

static int buf_reserve(csk_buf *b, size_t extra) {
  if (b->failed) return 0;
  if (b->len + extra + 1 <= b->cap) return 1;
  size_t cap = b->cap ? b->cap : 256;
  while (cap < b->len + extra + 1) cap *= 2;
  char *p = realloc(b->data, cap);
  if (p == NULL) {
    b->failed = 1;
    return 0;
  }
  b->data = p;
  b->cap = cap;
  return 1;
}

void csk_buf_put(csk_buf *b, const char *s, size_t n) {
  if (!buf_reserve(b, n)) return;
  memcpy(b->data + b->len, s, n);
  b->len += n;
  b->data[b->len] = '\0';
}

void csk_buf_puts(csk_buf *b, const char *s) { csk_buf_put(b, s, strlen(s)); }

void csk_buf_vprintf(csk_buf *b, const char *fmt, va_list ap) {
  va_list ap2;
  va_copy(ap2, ap);
  int n = vsnprintf(NULL, 0, fmt, ap);
  if (n > 0 && buf_reserve(b, (size_t)n)) {
    vsnprintf(b->data + b->len, (size_t)n + 1, fmt, ap2);
    b->len += (size_t)n;
  }
  va_end(ap2);
}

void csk_buf_printf(csk_buf *b, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  csk_buf_vprintf(b, fmt, ap);
  va_end(ap);
}

const char *csk_buf_str(const csk_buf *b) { return b->data ? b->data : ""; }

/* ---- JSON -------------------------------------------------------------------------- */

void csk_json_string(csk_buf *b, const char *s) {
  csk_buf_put(b, "\"", 1);
  for (const unsigned char *p = (const unsigned char *)(s ? s : ""); *p; p++) {
    switch (*p) {
    case '"':
      csk_buf_puts(b, "\\\"");
      break;
    case '\\':
      csk_buf_puts(b, "\\\\");
      break;
    case '\n':
      csk_buf_puts(b, "\\n");
      break;
    case '\r':
      csk_buf_puts(b, "\\r");
      break;
    case '\t':
      csk_buf_puts(b, "\\t");
      break;
    default:
      if (*p < 0x20)
        csk_buf_printf(b, "\\u%04x", *p);
      else
        csk_buf_put(b, (const char *)p, 1);
    }
  }
  csk_buf_put(b, "\"", 1);
}

void csk_fmt_double(char *out, size_t size, double v) {
  for (int prec = 6; prec <= 17; prec++) {
    snprintf(out, size, "%.*g", prec, v);
    if (strtod(out, NULL) == v) return;
  }
}

void csk_json_number(csk_buf *b, double v) {
  if (!isfinite(v)) {
    csk_buf_puts(b, "null");
    return;
  }
  char tmp[40];
  csk_fmt_double(tmp, sizeof tmp, v);
  csk_buf_puts(b, tmp);
}

/* ---- text -------------------------------------------------------------------------- */

int csk_valid_name(const char *s) {
  if (s == NULL || *s == '\0' || *s == '.' || strlen(s) > 128) return 0;
  for (const char *p = s; *p; p++)
    if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '-' || *p == '.')) return 0;
  return 1;
}

size_t csk_edit_distance(const char *a, const char *b) {
  /* Damerau-Levenshtein (optimal string alignment) on short names. */
  size_t n = strlen(a), m = strlen(b);
  if (n > 63 || m > 63) return n > m ? n : m;
  size_t d[64][64];
  for (size_t i = 0; i <= n; i++) d[i][0] = i;
  for (size_t j = 0; j <= m; j++) d[0][j] = j;
  for (size_t i = 1; i <= n; i++) {
    for (size_t j = 1; j <= m; j++) {
      size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      size_t best = d[i - 1][j] + 1;
      if (d[i][j - 1] + 1 < best) best = d[i][j - 1] + 1;
      if (d[i - 1][j - 1] + cost < best) best = d[i - 1][j - 1] + cost;
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] &&
          d[i - 2][j - 2] + 1 < best)
        best = d[i - 2][j - 2] + 1;
      d[i][j] = best;
    }
  }
  return d[n][m];
}

const char *csk_suggest(const char *word, const char *const *candidates, size_t n) {
  const char *best = NULL;
  size_t best_d = (size_t)-1;
  size_t len = strlen(word);
  size_t limit = len < 4 ? 1 : len < 8 ? 2 : 3;
  for (size_t i = 0; i < n; i++) {
    if (candidates[i] == NULL) continue;
    size_t d = csk_edit_distance(word, candidates[i]);
    if (d < best_d) {
      best_d = d;
      best = candidates[i];
    }
  }
  return best_d <= limit ? best : NULL;
}

void csk_fmt_seconds(char *out, size_t size, double s) {
  double a = fabs(s);
  if (a == 0)
    snprintf(out, size, "0 s");
  else if (a < 1e-6)
    snprintf(out, size, "%.4g ns", s * 1e9);
  else if (a < 1e-3)
    snprintf(out, size, "%.4g us", s * 1e6);
  else if (a < 1)
    snprintf(out, size, "%.4g ms", s * 1e3);
  else
    snprintf(out, size, "%.4g s", s);
}

char *csk_read_file(const char *path, size_t *len, csk_err *e) {
  FILE *f = fopen(path, "rb");
  if (f == NULL) {
    csk_err_set(e, CSPH_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
    return NULL;
  }
  csk_buf b;
  csk_buf_init(&b);
  char chunk[65536];
  size_t n;
  while ((n = fread(chunk, 1, sizeof chunk, f)) > 0) csk_buf_put(&b, chunk, n);
  int bad = ferror(f) || b.failed;
  fclose(f);
  if (bad) {
    csk_buf_free(&b);
    csk_err_set(e, CSPH_ERR_IO, "%s: read failed", path);
    return NULL;
  }
  if (b.data == NULL) csk_buf_put(&b, "", 0);
  if (len) *len = b.len;
  return b.data ? b.data : calloc(1, 1);
}

int csk_write_file_atomic(const char *path, const char *data, size_t len, csk_err *e) {
  size_t plen = strlen(path);
  char *tmp = malloc(plen + 8);
  if (tmp == NULL) return csk_err_set(e, CSPH_ERR_NOMEM, "out of memory");
  memcpy(tmp, path, plen);
  memcpy(tmp + plen, ".tmp", 5);
  FILE *f = fopen(tmp, "wb");
  if (f == NULL) {
    int rc = csk_err_set(e, CSPH_ERR_IO, "%s: cannot write: %s", tmp, strerror(errno));
    free(tmp);
    return rc;
  }
  int bad = fwrite(data, 1, len, f) != len;
  bad |= fflush(f) != 0;
  bad |= fclose(f) != 0;
  if (bad || rename(tmp, path) != 0) {
    int rc = csk_err_set(e, CSPH_ERR_IO, "%s: write failed: %s", path, strerror(errno));
    remove(tmp);
    free(tmp);
    return rc;
  }
  free(tmp);
  return CSPH_OK;
}

int csk_mkdir_p(const char *path, csk_err *e) {
  char buf[4096];
  size_t n = strlen(path);
  if (n == 0) return CSPH_OK;
  if (n >= sizeof buf) return csk_err_set(e, CSPH_ERR_INPUT, "path too long: %s", path);
  memcpy(buf, path, n + 1);
  for (size_t i = 1; i <= n; i++) {
    if (buf[i] == '/' || buf[i] == '\0') {
      char c = buf[i];
      buf[i] = '\0';
      if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return csk_err_set(e, CSPH_ERR_IO, "cannot create directory %s: %s", buf, strerror(errno));
      buf[i] = c;
    }
  }
  struct stat st;
  if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
    return csk_err_set(e, CSPH_ERR_IO, "%s exists and is not a directory", path);
  return CSPH_OK;
}

double csk_wall_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
