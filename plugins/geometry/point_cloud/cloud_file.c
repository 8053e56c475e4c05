/* The cloud file of geometry/point_cloud: CSV or PLY rows; see cloud_file.h. */
#define _POSIX_C_SOURCE 200809L
#include "cloud_file.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ply.h"

const char *const pc_col_name[PC_NCOL] = {"x",
                                          "y",
                                          "z",
                                          "volume",
                                          "transmural",
                                          "e_circ_x",
                                          "e_circ_y",
                                          "e_circ_z",
                                          "e_long_x",
                                          "e_long_y",
                                          "e_long_z",
                                          "fibre_x",
                                          "fibre_y",
                                          "fibre_z",
                                          "sheet_x",
                                          "sheet_y",
                                          "sheet_z",
                                          "sheet_normal_x",
                                          "sheet_normal_y",
                                          "sheet_normal_z",
                                          "tags"};

static int col_index(const char *name, size_t len) {
  for (int k = 0; k < PC_NCOL; k++)
    if (strlen(pc_col_name[k]) == len && strncmp(pc_col_name[k], name, len) == 0) return k;
  return -1;
}

static int push_row(pc_table *t, const double *row) {
  if (t->n == t->cap) {
    csph_index nc = t->cap ? 2 * t->cap : 4096;
    double *nr = realloc(t->rows, sizeof *nr * PC_NCOL * (size_t)nc);
    if (nr == NULL) return -1;
    t->rows = nr;
    t->cap = nc;
  }
  memcpy(t->rows + (size_t)PC_NCOL * t->n, row, sizeof *row * PC_NCOL);
  t->n++;
  return 0;
}

void pc_table_free(pc_table *t) {
  free(t->rows);
  t->rows = NULL;
  t->n = t->cap = 0;
}

/* ---- CSV --------------------------------------------------------------------------- */

typedef struct token {
  const char *p;
  size_t len;
  int col; /* 1-based */
} token;

static int split(const char *line, size_t len, char delim, token *out, int max) {
  int n = 0;
  size_t i = 0;
  while (i <= len && n < max) {
    while (i < len && (line[i] == ' ' || line[i] == '\t')) i++;
    size_t start = i;
    if (delim == ' ') {
      while (i < len && line[i] != ' ' && line[i] != '\t') i++;
      if (i == start) break;
    } else {
      while (i < len && line[i] != delim) i++;
    }
    size_t end = i;
    while (end > start && (line[end - 1] == ' ' || line[end - 1] == '\t' || line[end - 1] == '\r'))
      end--;
    out[n++] = (token){line + start, end - start, (int)start + 1};
    i++;
  }
  return n;
}

static int read_csv(csph_ctx *ctx, const char *path, const char *text, pc_table *t) {
  enum { MAXCOL = 128 };
  int map[MAXCOL];
  int ncols = 0, line_no = 0, header_done = 0;
  char delim = ',';
  token tok[MAXCOL];
  for (const char *p = text; *p;) {
    const char *eol = strchr(p, '\n');
    size_t len = eol ? (size_t)(eol - p) : strlen(p);
    line_no++;
    const char *q = p;
    while (q < p + len && isspace((unsigned char)*q)) q++;
    if (q < p + len && *q != '#') {
      if (!header_done) {
        delim = memchr(p, ',', len) ? ',' : memchr(p, ';', len) ? ';' : ' ';
        ncols = split(p, len, delim, tok, MAXCOL);
        for (int k = 0; k < ncols; k++) {
          map[k] = col_index(tok[k].p, tok[k].len);
          if (map[k] >= 0) {
            if (t->have[map[k]])
              return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: column '%.*s' appears twice",
                                     path, line_no, tok[k].col, (int)tok[k].len, tok[k].p);
            t->have[map[k]] = 1;
          }
        }
        header_done = 1;
      } else {
        int n = split(p, len, delim, tok, MAXCOL);
        if (n != ncols)
          return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                 "%s:%d:1: %d values, but the header names %d columns", path,
                                 line_no, n, ncols);
        double row[PC_NCOL];
        for (int k = 0; k < PC_NCOL; k++) row[k] = NAN;
        for (int k = 0; k < n; k++) {
          if (map[k] < 0) continue;
          char buf[64];
          if (tok[k].len == 0 || tok[k].len >= sizeof buf)
            return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                   "%s:%d:%d: expected a number in column '%s'", path, line_no,
                                   tok[k].col, pc_col_name[map[k]]);
          memcpy(buf, tok[k].p, tok[k].len);
          buf[tok[k].len] = '\0';
          char *end;
          errno = 0;
          double v = strtod(buf, &end);
          if (*end != '\0' || errno == ERANGE || !isfinite(v))
            return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                   "%s:%d:%d: expected a number in column '%s', found '%s'", path,
                                   line_no, tok[k].col, pc_col_name[map[k]], buf);
          row[map[k]] = v;
        }
        if (push_row(t, row) != 0) return CSPH_ERR_NOMEM;
      }
    }
    p = eol ? eol + 1 : p + len;
  }
  if (!header_done)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: empty file (expected a header line such as 'x,y,z')", path);
  return CSPH_OK;
}

/* ---- PLY --------------------------------------------------------------------------- */

static int read_ply_rows(csph_ctx *ctx, const char *path, const char *text, size_t size,
                         const pc_ply_header *h, pc_table *t) {
  if (h->ne == 0 || strcmp(h->el[0].name, "vertex") != 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%d:1: the vertex element must come first in the PLY file", path,
                           h->ne ? h->el[0].line : h->body_line - 1);
  const pc_ply_element *e = &h->el[0];
  int col[PC_PLY_MAXPROP];
  for (int k = 0; k < e->np; k++) {
    if (e->p[k].list)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: the vertex property '%s' is a list; a cloud's vertices have "
                             "scalars only",
                             path, e->p[k].name);
    col[k] = col_index(e->p[k].name, strlen(e->p[k].name));
    if (col[k] >= 0) {
      if (t->have[col[k]])
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the vertex property '%s' appears twice",
                               path, e->p[k].name);
      t->have[col[k]] = 1;
    }
  }
  pc_ply_cursor c = pc_ply_body(h, text, size);
  double row[PC_NCOL];
  for (long long v = 0; v < e->count; v++) {
    for (int k = 0; k < PC_NCOL; k++) row[k] = NAN;
    int at = c.line;
    const char *start = c.text;
    for (int k = 0; k < e->np; k++) {
      double x;
      if (pc_ply_next(&c, e->p[k].type, &x) != 0) {
        if (h->binary)
          return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                 "%s: the file ends in vertex %lld of %lld (property '%s')", path,
                                 v, e->count, e->p[k].name);
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "%s:%d:%d: expected %d numbers on this line (vertex %lld: "
                               "property '%s' is missing or not a number)",
                               path, at, (int)(c.text - start) + 1, e->np, v, e->p[k].name);
      }
      if (col[k] >= 0) {
        if (!isfinite(x))
          return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d: vertex %lld: '%s' is not finite",
                                 path, at, v, e->p[k].name);
        row[col[k]] = x;
      }
    }
    pc_ply_end_row(&c);
    if (push_row(t, row) != 0) return CSPH_ERR_NOMEM;
  }
  return CSPH_OK;
}

static int read_ply(csph_ctx *ctx, const char *path, const char *text, size_t size, pc_table *t) {
  pc_ply_header *h = malloc(sizeof *h); /* large: its elements and properties */
  if (h == NULL) return CSPH_ERR_NOMEM;
  int rc = pc_ply_read_header(ctx, path, text, size, h);
  if (rc == CSPH_OK) rc = read_ply_rows(ctx, path, text, size, h, t);
  free(h);
  return rc;
}

int pc_table_read(csph_ctx *ctx, const char *path, const char *text, size_t size, int ply,
                  pc_table *t) {
  return ply ? read_ply(ctx, path, text, size, t) : read_csv(ctx, path, text, t);
}
