/* The PLY header and body cursor of geometry/point_cloud; see ply.h. */
#define _POSIX_C_SOURCE 200809L
#include "ply.h"

#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int pc_ply_type(const char *s) {
  static const char *names[][2] = {{"char", "int8"},     {"uchar", "uint8"},   {"short", "int16"},
                                   {"ushort", "uint16"}, {"int", "int32"},     {"uint", "uint32"},
                                   {"float", "float32"}, {"double", "float64"}};
  for (int k = 0; k < 8; k++)
    if (strcmp(s, names[k][0]) == 0 || strcmp(s, names[k][1]) == 0) return k;
  return -1;
}

const int pc_ply_size[8] = {1, 1, 2, 2, 4, 4, 4, 8};

double pc_ply_value(const unsigned char *p, int type) {
  int8_t i8;
  uint8_t u8;
  int16_t i16;
  uint16_t u16;
  int32_t i32;
  uint32_t u32;
  float f;
  double d;
  switch (type) {
  case 0:
    memcpy(&i8, p, 1);
    return i8;
  case 1:
    memcpy(&u8, p, 1);
    return u8;
  case 2:
    memcpy(&i16, p, 2);
    return i16;
  case 3:
    memcpy(&u16, p, 2);
    return u16;
  case 4:
    memcpy(&i32, p, 4);
    return i32;
  case 5:
    memcpy(&u32, p, 4);
    return u32;
  case 6:
    memcpy(&f, p, 4);
    return f;
  default:
    memcpy(&d, p, 8);
    return d;
  }
}

/* An error through ctx, or only its code when ctx is NULL (a quiet look at the header). */
static int fail(csph_ctx *ctx, const char *fmt, ...) {
  if (ctx == NULL) return CSPH_ERR_INPUT;
  char msg[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s", msg);
}

int pc_ply_read_header(csph_ctx *ctx, const char *path, const char *text, size_t size,
                       pc_ply_header *h) {
  memset(h, 0, sizeof *h);
  int format = -1, line = 0;
  const char *p = text;
  while (p < text + size) {
    const char *eol = memchr(p, '\n', (size_t)(text + size - p));
    if (eol == NULL) break;
    line++;
    char buf[512];
    size_t len = (size_t)(eol - p);
    if (len >= sizeof buf) len = sizeof buf - 1;
    memcpy(buf, p, len);
    buf[len] = '\0';
    p = eol + 1;
    char w[5][64] = {"", "", "", "", ""};
    int nw = sscanf(buf, "%63s %63s %63s %63s %63s", w[0], w[1], w[2], w[3], w[4]);
    if (line == 1) {
      if (strcmp(w[0], "ply") != 0)
        return fail(ctx, "%s:1:1: not a PLY file (no 'ply' line)", path);
      continue;
    }
    if (nw <= 0 || strcmp(w[0], "comment") == 0 || strcmp(w[0], "obj_info") == 0) continue;
    if (strcmp(w[0], "format") == 0) {
      format = strcmp(w[1], "ascii") == 0 ? 0 : strcmp(w[1], "binary_little_endian") == 0 ? 1 : -2;
      if (format == -2)
        return fail(ctx,
                    "%s:%d:8: PLY format '%s' is not supported (ascii or "
                    "binary_little_endian)",
                    path, line, w[1]);
    } else if (strcmp(w[0], "element") == 0) {
      if (h->ne == PC_PLY_MAXELEM)
        return fail(ctx, "%s:%d:1: more than %d elements", path, line, PC_PLY_MAXELEM);
      pc_ply_element *e = &h->el[h->ne++];
      snprintf(e->name, sizeof e->name, "%s", w[1]);
      e->line = line;
      char *end;
      errno = 0;
      e->count = strtoll(w[2], &end, 10);
      if (nw < 3 || end == w[2] || *end != '\0' || errno == ERANGE)
        return fail(ctx, "%s:%d:9: 'element NAME COUNT' needs a whole number COUNT", path, line);
      if (e->count < 0) return fail(ctx, "%s:%d:9: a negative element count", path, line);
      /* every row takes a byte at least (rows without properties: none, so a count beyond
         the file's size would spin through nothing) */
      if ((unsigned long long)e->count > size)
        return fail(ctx,
                    "%s:%d:9: the element '%s' declares %lld rows, more than the "
                    "file's %zu bytes can hold",
                    path, line, e->name, e->count, size);
    } else if (strcmp(w[0], "property") == 0) {
      if (h->ne == 0) return fail(ctx, "%s:%d:1: a property outside an element", path, line);
      pc_ply_element *e = &h->el[h->ne - 1];
      if (e->np == PC_PLY_MAXPROP)
        return fail(ctx, "%s:%d:1: more than %d properties in '%s'", path, line, PC_PLY_MAXPROP,
                    e->name);
      pc_ply_property *q = &e->p[e->np++];
      if (strcmp(w[1], "list") == 0) {
        q->list = 1;
        q->count_type = pc_ply_type(w[2]);
        q->type = pc_ply_type(w[3]);
        snprintf(q->name, sizeof q->name, "%s", w[4]);
      } else {
        q->type = pc_ply_type(w[1]);
        snprintf(q->name, sizeof q->name, "%s", w[2]);
      }
      if (q->type < 0 || q->count_type < 0)
        return fail(ctx, "%s:%d:10: unknown PLY type '%s'", path, line,
                    q->type < 0 && !q->list ? w[1]
                    : q->count_type < 0     ? w[2]
                                            : w[3]);
    } else if (strcmp(w[0], "end_header") == 0) {
      h->body = p;
      h->body_line = line + 1;
      break;
    }
  }
  if (h->body == NULL || format < 0)
    return fail(ctx, "%s: incomplete PLY header (needs format and end_header)", path);
  h->binary = format == 1;
  if (h->binary) {
    const uint16_t probe = 1;
    if (*(const unsigned char *)&probe != 1)
      return fail(ctx, "%s: binary PLY needs a little-endian host", path);
  }
  return CSPH_OK;
}

int pc_ply_has_faces(const char *text, size_t size) {
  pc_ply_header *h = malloc(sizeof *h);
  int faces = 0;
  if (h && pc_ply_read_header(NULL, "", text, size, h) == CSPH_OK)
    for (int e = 0; e < h->ne; e++)
      faces |= strcmp(h->el[e].name, "face") == 0 && h->el[e].count > 0;
  free(h);
  return faces;
}

pc_ply_cursor pc_ply_body(const pc_ply_header *h, const char *text, size_t size) {
  return (pc_ply_cursor){h->body, text + size, h->binary, h->body_line};
}

int pc_ply_next(pc_ply_cursor *c, int type, double *out) {
  if (c->binary) {
    if (c->end - c->text < pc_ply_size[type]) return -1;
    *out = pc_ply_value((const unsigned char *)c->text, type);
    c->text += pc_ply_size[type];
    return 0;
  }
  while (c->text < c->end && (*c->text == ' ' || *c->text == '\t' || *c->text == '\r')) c->text++;
  if (c->text < c->end && *c->text == '\n') return -2; /* the line ended early */
  if (c->text >= c->end) return -1;
  char *e;
  double x = strtod(c->text, &e);
  if (e == c->text) return -1;
  c->text = e;
  *out = x;
  return 0;
}

void pc_ply_end_row(pc_ply_cursor *c) {
  if (c->binary) return;
  while (c->text < c->end && *c->text != '\n') c->text++;
  if (c->text < c->end) c->text++;
  c->line++;
}
