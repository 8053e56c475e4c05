/* The closed surface of geometry/point_cloud; see mesh.h. */
#define _POSIX_C_SOURCE 200809L
#include "mesh.h"

#include "ply.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- building ---------------------------------------------------------------------- */

typedef struct builder {
  double *v; /* raw vertices, 3 per entry */
  int nv, cv;
  int *tri, *patch, *where;
  int nt, ct;
} builder;

static int grow(void **p, size_t elem, int *cap, int need) {
  if (need <= *cap) return 0;
  int nc = *cap ? *cap : 1024;
  while (nc < need) nc *= 2;
  void *q = realloc(*p, elem * (size_t)nc);
  if (q == NULL) return -1;
  *p = q;
  *cap = nc;
  return 0;
}

static int add_vertex(builder *b, const double x[3]) {
  if (grow((void **)&b->v, 3 * sizeof(double), &b->cv, b->nv + 1)) return -1;
  memcpy(b->v + 3 * b->nv, x, 3 * sizeof(double));
  return b->nv++;
}

static int add_triangle(builder *b, int i, int j, int k, int patch, int where) {
  int cap = b->ct;
  if (grow((void **)&b->tri, 3 * sizeof(int), &cap, b->nt + 1)) return -1;
  cap = b->ct;
  if (grow((void **)&b->patch, sizeof(int), &cap, b->nt + 1)) return -1;
  cap = b->ct;
  if (grow((void **)&b->where, sizeof(int), &cap, b->nt + 1)) return -1;
  b->ct = cap;
  b->tri[3 * b->nt] = i;
  b->tri[3 * b->nt + 1] = j;
  b->tri[3 * b->nt + 2] = k;
  b->patch[b->nt] = patch;
  b->where[b->nt] = where;
  b->nt++;
  return 0;
}

static int patch_index(pc_mesh *m, const char *name, size_t len) {
  for (int k = 0; k < m->n_names; k++)
    if (strlen(m->names[k]) == len && strncmp(m->names[k], name, len) == 0) return k;
  char **nn = realloc(m->names, sizeof *nn * (size_t)(m->n_names + 1));
  if (nn == NULL) return -1;
  m->names = nn;
  char *s = malloc(len + 1);
  if (s == NULL) return -1;
  memcpy(s, name, len);
  s[len] = '\0';
  m->names[m->n_names] = s;
  return m->n_names++;
}

static void cross(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void tri_normal(const double *a, const double *b, const double *c, double n[3]) {
  double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  cross(e1, e2, n);
}

/* A facet's stored normal must not oppose the one of its vertex order. */
static int check_stored_normal(csph_ctx *ctx, const char *path, const char *where, int at,
                               const double *v, const double stored[3]) {
  double n[3];
  tri_normal(v, v + 3, v + 6, n);
  if (dot(stored, stored) > 0 && dot(n, stored) < 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%s%d: flipped normal: the facet's normal points against its "
                           "vertex order (counter-clockwise seen from outside); fix the "
                           "surface's orientation",
                           path, where, at);
  return CSPH_OK;
}

static int read_stl_ascii(csph_ctx *ctx, const char *path, const char *text, builder *b,
                          pc_mesh *m) {
  int line = 0, patch = -1, nvx = 0, facet_line = 0;
  double fv[9], normal[3] = {0, 0, 0};
  for (const char *p = text; *p;) {
    const char *eol = strchr(p, '\n');
    size_t len = eol ? (size_t)(eol - p) : strlen(p);
    line++;
    const char *q = p, *end = p + len;
    while (q < end && isspace((unsigned char)*q)) q++;
    const char *w = q;
    while (q < end && !isspace((unsigned char)*q)) q++;
    size_t wl = (size_t)(q - w);
    int col = (int)(w - p) + 1;
#define IS(s) (wl == strlen(s) && strncmp(w, s, wl) == 0)
    if (wl == 0 || IS("outer") || IS("endloop")) {
    } else if (IS("solid")) {
      while (q < end && isspace((unsigned char)*q)) q++;
      const char *ne = end;
      while (ne > q && isspace((unsigned char)ne[-1])) ne--;
      patch = ne > q ? patch_index(m, q, (size_t)(ne - q)) : patch_index(m, "surface", 7);
      if (patch < 0) return CSPH_ERR_NOMEM;
    } else if (IS("endsolid")) {
      patch = -1;
    } else if (IS("facet") || IS("vertex")) {
      int is_vertex = IS("vertex");
      if (patch < 0)
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: '%.*s' outside a solid", path, line,
                               col, (int)wl, w);
      if (!is_vertex) {
        while (q < end && isspace((unsigned char)*q)) q++;
        if ((size_t)(end - q) < 6 || strncmp(q, "normal", 6) != 0)
          return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: expected 'facet normal'", path,
                                 line, (int)(q - p) + 1);
        q += 6;
        facet_line = line;
        nvx = 0;
      } else if (nvx == 3) {
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "%s:%d:%d: a fourth vertex in the facet of line %d (triangles "
                               "only)",
                               path, line, col, facet_line);
      }
      double *dst = is_vertex ? fv + 3 * nvx : normal;
      for (int a = 0; a < 3; a++) {
        char *e;
        errno = 0;
        double x = strtod(q, &e);
        if (e == q || errno == ERANGE || !isfinite(x) || e > end)
          return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: expected three numbers", path,
                                 line, (int)(q - p) + 1);
        dst[a] = x;
        q = e;
      }
      if (is_vertex) nvx++;
    } else if (IS("endfacet")) {
      if (nvx != 3)
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "%s:%d:%d: the facet of line %d has %d vertices (3 needed)", path,
                               line, col, facet_line, nvx);
      CSPH_TRY(check_stored_normal(ctx, path, "", facet_line, fv, normal));
      int i = add_vertex(b, fv), j = add_vertex(b, fv + 3), k = add_vertex(b, fv + 6);
      if (i < 0 || j < 0 || k < 0 || add_triangle(b, i, j, k, patch, facet_line))
        return CSPH_ERR_NOMEM;
      nvx = 0;
    } else {
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: unknown STL keyword '%.*s'", path,
                             line, col, (int)wl, w);
    }
#undef IS
    p = eol ? eol + 1 : p + len;
  }
  m->ascii = 1;
  return CSPH_OK;
}

static int read_stl_binary(csph_ctx *ctx, const char *path, const unsigned char *d, size_t size,
                           builder *b, pc_mesh *m) {
  uint32_t n;
  memcpy(&n, d + 80, 4);
  if (size != 84 + 50 * (size_t)n)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: a binary STL of %u triangles has %zu bytes, not %zu (truncated?)",
                           path, n, size, 84 + 50 * (size_t)n);
  int patch = patch_index(m, "surface", 7);
  if (patch < 0) return CSPH_ERR_NOMEM;
  for (uint32_t t = 0; t < n; t++) {
    const unsigned char *r = d + 84 + 50 * (size_t)t;
    float f[12];
    memcpy(f, r, sizeof f);
    double nv[3] = {f[0], f[1], f[2]}, fv[9];
    for (int a = 0; a < 9; a++) fv[a] = f[3 + a];
    for (int a = 0; a < 9; a++)
      if (!isfinite(fv[a]))
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: triangle %u has a non-finite vertex", path,
                               t + 1);
    CSPH_TRY(check_stored_normal(ctx, path, " triangle ", (int)t + 1, fv, nv));
    int i = add_vertex(b, fv), j = add_vertex(b, fv + 3), k = add_vertex(b, fv + 6);
    if (i < 0 || j < 0 || k < 0 || add_triangle(b, i, j, k, patch, (int)t + 1))
      return CSPH_ERR_NOMEM;
  }
  return CSPH_OK;
}

/* ---- PLY ----------------------------------------------------------------------------- */

static int read_ply_body(csph_ctx *ctx, const char *path, const char *text, size_t size,
                         const csph_strings *labels, builder *b, pc_mesh *m, pc_ply_header *h) {
  CSPH_TRY(pc_ply_read_header(ctx, path, text, size, h));
  const pc_ply_element *el = h->el;
  int ne = h->ne;
  m->ascii = !h->binary;
  pc_ply_cursor c = pc_ply_body(h, text, size);
  int have_vertices = 0, default_patch = -1, any_label = 0;
  for (int e = 0; e < ne; e++) {
    int is_v = strcmp(el[e].name, "vertex") == 0, is_f = strcmp(el[e].name, "face") == 0;
    int ix[3] = {-1, -1, -1}, iface = -1, ilabel = -1;
    for (int k = 0; k < el[e].np; k++) {
      const char *n = el[e].p[k].name;
      if (is_v && !el[e].p[k].list && strlen(n) == 1 && n[0] >= 'x' && n[0] <= 'z')
        ix[n[0] - 'x'] = k;
      if (is_f && el[e].p[k].list && (!strcmp(n, "vertex_indices") || !strcmp(n, "vertex_index")))
        iface = k;
      if (is_f && !el[e].p[k].list && !strcmp(n, "label")) ilabel = k;
    }
    if (is_v && (ix[0] < 0 || ix[1] < 0 || ix[2] < 0))
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the vertex element needs x, y and z", path);
    if (is_f && ilabel >= 0) any_label = 1;
    if (is_f && iface < 0)
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the face element needs vertex_indices",
                             path);
    if (is_f && !have_vertices)
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the vertex element must precede the faces",
                             path);
    for (long long r = 0; r < el[e].count; r++) {
      double x[3] = {0, 0, 0}, label = 0;
      int poly[64], np = 0, at = c.line;
      for (int k = 0; k < el[e].np; k++) {
        const pc_ply_property *q = &el[e].p[k];
        double val;
        int n = 1;
        if (q->list) {
          if (pc_ply_next(&c, q->count_type, &val) || !(val >= 0 && val <= 64))
            return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d: a bad list count (0 to 64)", path,
                                   at);
          n = (int)val;
        }
        for (int i = 0; i < n; i++) {
          if (pc_ply_next(&c, q->type, &val))
            return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                   "%s:%d: the %s element ends early (expected property '%s')",
                                   path, at, el[e].name, q->name);
          if (k == iface) poly[np++] = val >= 0 && val < b->nv && val == floor(val) ? (int)val : -1;
          for (int a = 0; a < 3; a++)
            if (k == ix[a]) x[a] = val;
          if (k == ilabel) label = val;
        }
      }
      pc_ply_end_row(&c);
      if (is_v) {
        if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2]))
          return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d: a non-finite vertex", path, at);
        if (add_vertex(b, x) < 0) return CSPH_ERR_NOMEM;
      } else if (is_f) {
        int patch;
        if (ilabel >= 0) {
          if (!(label >= 0 && label == floor(label) && label < (labels ? labels->n : 0)))
            return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                   "%s:%d: face label %g has no name in tag_names (%d given)", path,
                                   at, label, labels ? labels->n : 0);
          const char *nm = labels->v[(int)label];
          patch = patch_index(m, nm, strlen(nm));
        } else {
          if (default_patch < 0) default_patch = patch_index(m, "surface", 7);
          patch = default_patch;
        }
        if (patch < 0) return CSPH_ERR_NOMEM;
        if (np < 3)
          return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d: a face needs 3 vertices or more",
                                 path, at);
        for (int i = 0; i < np; i++)
          if (poly[i] < 0)
            return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                   "%s:%d: a face refers to a vertex that does not exist", path,
                                   at);
        for (int i = 1; i + 1 < np; i++)
          if (add_triangle(b, poly[0], poly[i], poly[i + 1], patch, m->ascii ? at : b->nt + 1))
            return CSPH_ERR_NOMEM;
      }
    }
    if (is_v) have_vertices = 1;
  }
  if (b->nt == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: no face element (a surface has triangles)",
                           path);
  if (any_label && labels) {
    for (int k = 0; k < labels->n; k++) {
      int used = 0;
      for (int t = 0; t < b->nt && !used; t++) used = !strcmp(m->names[b->patch[t]], labels->v[k]);
      if (!used)
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "%s: tag_names[%d] = '%s' labels no face (an empty label)", path, k,
                               labels->v[k]);
    }
  }
  return CSPH_OK;
}

/* The header is large (its elements and properties): on the heap. */
static int read_ply_mesh(csph_ctx *ctx, const char *path, const char *text, size_t size,
                         const csph_strings *labels, builder *b, pc_mesh *m) {
  pc_ply_header *h = malloc(sizeof *h);
  if (h == NULL) return CSPH_ERR_NOMEM;
  int rc = read_ply_body(ctx, path, text, size, labels, b, m, h);
  free(h);
  return rc;
}

char *pc_read_file(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (f == NULL) return NULL;
  char *buf = NULL;
  size_t len = 0, cap = 0, n;
  char chunk[65536];
  while ((n = fread(chunk, 1, sizeof chunk, f)) > 0) {
    if (len + n + 1 > cap) {
      cap = (len + n + 1) * 2;
      char *nb = realloc(buf, cap);
      if (nb == NULL) {
        free(buf);
        fclose(f);
        errno = ENOMEM;
        return NULL;
      }
      buf = nb;
    }
    memcpy(buf + len, chunk, n);
    len += n;
  }
  fclose(f);
  if (buf == NULL) buf = calloc(1, 1);
  if (buf) buf[len] = '\0';
  *size = len;
  return buf;
}

/* ---- welding ---------------------------------------------------------------------------- */

static const double *weld_base;
static int weld_cmp(const void *a, const void *b) {
  const double *p = weld_base + 3 * *(const int *)a, *q = weld_base + 3 * *(const int *)b;
  for (int k = 0; k < 3; k++)
    if (p[k] != q[k]) return p[k] < q[k] ? -1 : 1;
  return *(const int *)a - *(const int *)b;
}

/* Merges vertices with equal coordinates (an STL repeats them per facet). */
static int weld(builder *b, pc_mesh *m) {
  int *order = malloc(sizeof(int) * (size_t)b->nv), *map = malloc(sizeof(int) * (size_t)b->nv);
  m->v = malloc(3 * sizeof(double) * (size_t)(b->nv ? b->nv : 1));
  if (order == NULL || map == NULL || m->v == NULL) {
    free(order);
    free(map);
    return CSPH_ERR_NOMEM;
  }
  for (int i = 0; i < b->nv; i++) order[i] = i;
  weld_base = b->v;
  qsort(order, (size_t)b->nv, sizeof(int), weld_cmp);
  m->nv = 0;
  for (int k = 0; k < b->nv; k++) {
    const double *x = b->v + 3 * order[k];
    if (k == 0 || memcmp(x, b->v + 3 * order[k - 1], 3 * sizeof(double)) != 0) {
      memcpy(m->v + 3 * m->nv, x, 3 * sizeof(double));
      m->nv++;
    }
    map[order[k]] = m->nv - 1;
  }
  for (int t = 0; t < 3 * b->nt; t++) b->tri[t] = map[b->tri[t]];
  free(order);
  free(map);
  return CSPH_OK;
}

static void bounding_box(pc_mesh *m) {
  for (int a = 0; a < 3; a++) {
    m->lo[a] = INFINITY;
    m->hi[a] = -INFINITY;
  }
  for (int i = 0; i < m->nv; i++)
    for (int a = 0; a < 3; a++) {
      m->lo[a] = fmin(m->lo[a], m->v[3 * i + a]);
      m->hi[a] = fmax(m->hi[a], m->v[3 * i + a]);
    }
}

int pc_mesh_read(csph_ctx *ctx, const char *path, double unit, const csph_strings *label_names,
                 pc_mesh *m) {
  memset(m, 0, sizeof *m);
  size_t size = 0;
  char *text = pc_read_file(path, &size);
  if (text == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "cannot read surface file '%s': %s", path,
                           strerror(errno));
  if (size == 0) {
    free(text);
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: an empty file", path);
  }
  builder b = {0};
  size_t pl = strlen(path);
  int stl = pl > 4 && (strcmp(path + pl - 4, ".stl") == 0 || strcmp(path + pl - 4, ".STL") == 0);
  int rc;
  if (stl) {
    uint32_t nt = 0;
    if (size >= 84) memcpy(&nt, text + 80, 4);
    int binary = size >= 84 && size == 84 + 50 * (size_t)nt;
    if (!binary && strncmp(text, "solid", 5) != 0 && size >= 84) binary = 1; /* size error */
    rc = binary ? read_stl_binary(ctx, path, (const unsigned char *)text, size, &b, m)
                : read_stl_ascii(ctx, path, text, &b, m);
  } else {
    rc = read_ply_mesh(ctx, path, text, size, label_names, &b, m);
  }
  free(text);
  if (rc == CSPH_OK && b.nt == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: no triangle", path);
  if (rc == CSPH_OK) rc = stl ? weld(&b, m) : CSPH_OK;
  if (rc == CSPH_OK && !stl) {
    m->v = b.v;
    m->nv = b.nv;
    b.v = NULL;
  }
  free(b.v);
  m->tri = b.tri;
  m->patch = b.patch;
  m->where = b.where;
  m->nt = b.nt;
  if (rc != CSPH_OK) return rc;
  for (int i = 0; i < 3 * m->nv; i++) m->v[i] *= unit;
  bounding_box(m);
  return CSPH_OK;
}

/* ---- index ------------------------------------------------------------------------------ */

static void tri_box(const pc_mesh *m, int t, double lo[3], double hi[3]) {
  for (int a = 0; a < 3; a++) {
    lo[a] = INFINITY;
    hi[a] = -INFINITY;
    for (int k = 0; k < 3; k++) {
      double x = m->v[3 * m->tri[3 * t + k] + a];
      lo[a] = fmin(lo[a], x);
      hi[a] = fmax(hi[a], x);
    }
  }
}

static int cell_of(const pc_mesh *m, double x, int a) { return csph_grid_axis(&m->grid, x, a); }

static int build_index(pc_mesh *m) {
  csph_grid *g = &m->grid;
  double size[3], vol = 1;
  for (int a = 0; a < 3; a++) {
    size[a] = m->hi[a] - m->lo[a];
    vol *= fmax(size[a], 1e-30);
  }
  double diag = sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2]);
  g->cell = fmax(2 * cbrt(vol / m->nt), 1e-3 * diag);
  for (;;) {
    g->ncell = 1;
    for (int a = 0; a < 3; a++) {
      g->dims[a] = (int)ceil(size[a] / g->cell) + 2;
      g->ncell *= g->dims[a];
    }
    if (g->ncell <= 4000000) break;
    g->cell *= 1.5;
  }
  for (int a = 0; a < 3; a++) g->lo[a] = m->lo[a] - g->cell;
  double *lo = malloc(sizeof *lo * 3 * (size_t)m->nt), *hi = malloc(sizeof *hi * 3 * (size_t)m->nt);
  int rc = lo && hi ? CSPH_OK : CSPH_ERR_NOMEM;
  for (int t = 0; rc == CSPH_OK && t < m->nt; t++) tri_box(m, t, lo + 3 * t, hi + 3 * t);
  if (rc == CSPH_OK) rc = csph_grid_boxes(g, lo, hi, m->nt);
  free(lo);
  free(hi);
  return rc;
}

int pc_mesh_index(pc_mesh *m) {
  bounding_box(m);
  return m->nt > 0 ? build_index(m) : CSPH_OK;
}

/* ---- queries ---------------------------------------------------------------------------- */

double pc_mesh_triangle(const pc_mesh *m, int t, double n[3]) {
  const int *v = m->tri + 3 * t;
  tri_normal(m->v + 3 * v[0], m->v + 3 * v[1], m->v + 3 * v[2], n);
  double len = sqrt(dot(n, n));
  for (int a = 0; a < 3; a++) n[a] = len > 0 ? n[a] / len : 0;
  return 0.5 * len;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* The lines along x of the inside test and of the crossings: moved off any edge or vertex
   they might project onto, so that every crossing is a clean one. */
static void generic_line(const pc_mesh *m, double y, double z, double p[3]) {
  p[1] = y + 0.7071067811865476e-7 * m->grid.cell;
  p[2] = z + 0.3183098861837907e-7 * m->grid.cell;
}

/* Where the line (., p[1], p[2]) crosses triangle t, if it does (its yz projection). */
static int line_hit(const pc_mesh *m, int t, const double p[3], double *xh) {
  const int *v = m->tri + 3 * t;
  const double *A = m->v + 3 * v[0], *B = m->v + 3 * v[1], *C = m->v + 3 * v[2];
  double det = (B[1] - A[1]) * (C[2] - A[2]) - (B[2] - A[2]) * (C[1] - A[1]);
  if (det == 0) return 0;
  double s = ((p[1] - A[1]) * (C[2] - A[2]) - (p[2] - A[2]) * (C[1] - A[1])) / det;
  double u = ((B[1] - A[1]) * (p[2] - A[2]) - (B[2] - A[2]) * (p[1] - A[1])) / det;
  if (s < 0 || u < 0 || s + u > 1) return 0;
  *xh = A[0] + s * (B[0] - A[0]) + u * (C[0] - A[0]);
  return 1;
}

int pc_mesh_crossings(const pc_mesh *m, double y, double z, double *xs, int max) {
  double p[3] = {0, 0, 0};
  generic_line(m, y, z, p);
  if (p[1] < m->lo[1] || p[1] > m->hi[1] || p[2] < m->lo[2] || p[2] > m->hi[2]) return 0;
  int j = cell_of(m, p[1], 1), k = cell_of(m, p[2], 2), n = 0;
  for (int i = 0; i < m->grid.dims[0]; i++) {
    int64_t c = csph_grid_id(&m->grid, i, j, k);
    for (int64_t q = m->grid.start[c]; q < m->grid.start[c + 1]; q++) {
      double xh;
      /* each crossing is kept in the one cell that holds it */
      if (line_hit(m, m->grid.items[q], p, &xh) && cell_of(m, xh, 0) == i && n < max) xs[n++] = xh;
    }
  }
  qsort(xs, (size_t)n, sizeof *xs, cmp_double);
  return n;
}

int pc_mesh_inside(const pc_mesh *m, const double x[3]) {
  double p[3] = {x[0], 0, 0};
  generic_line(m, x[1], x[2], p);
  for (int a = 0; a < 3; a++)
    if (p[a] < m->lo[a] || p[a] > m->hi[a]) return 0;
  int j = cell_of(m, p[1], 1), k = cell_of(m, p[2], 2);
  int crossings = 0;
  for (int i = cell_of(m, p[0], 0); i < m->grid.dims[0]; i++) { /* the ray from x along +x */
    int64_t c = csph_grid_id(&m->grid, i, j, k);
    for (int64_t q = m->grid.start[c]; q < m->grid.start[c + 1]; q++) {
      double xh;
      if (line_hit(m, m->grid.items[q], p, &xh) && xh > p[0] && cell_of(m, xh, 0) == i) crossings++;
    }
  }
  return crossings & 1;
}

/* The point of triangle abc closest to p (Ericson, Real-Time Collision Detection, 5.1.5). */
static void closest_on_triangle(const double *p, const double *a, const double *b, const double *c,
                                double out[3]) {
  double ab[3], ac[3], ap[3];
  for (int k = 0; k < 3; k++) {
    ab[k] = b[k] - a[k];
    ac[k] = c[k] - a[k];
    ap[k] = p[k] - a[k];
  }
  double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    memcpy(out, a, 3 * sizeof(double));
    return;
  }
  double bp[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
  double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    memcpy(out, b, 3 * sizeof(double));
    return;
  }
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    double v = d1 / (d1 - d3);
    for (int k = 0; k < 3; k++) out[k] = a[k] + v * ab[k];
    return;
  }
  double cp[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
  double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    memcpy(out, c, 3 * sizeof(double));
    return;
  }
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    double w = d2 / (d2 - d6);
    for (int k = 0; k < 3; k++) out[k] = a[k] + w * ac[k];
    return;
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    for (int k = 0; k < 3; k++) out[k] = b[k] + w * (c[k] - b[k]);
    return;
  }
  double den = 1 / (va + vb + vc), v = vb * den, w = vc * den;
  for (int k = 0; k < 3; k++) out[k] = a[k] + ab[k] * v + ac[k] * w;
}

double pc_mesh_nearest(const pc_mesh *m, const double x[3], double limit, int *tri, double cp[3]) {
  int c0[3];
  for (int a = 0; a < 3; a++) c0[a] = cell_of(m, x[a], a);
  double best = INFINITY;
  int bt = -1;
  int rmax = m->grid.dims[0] + m->grid.dims[1] + m->grid.dims[2];
  double outside = csph_grid_outside(&m->grid, x);
  for (int r = 0; r <= rmax; r++) {
    for (int k = c0[2] - r; k <= c0[2] + r; k++) {
      if (k < 0 || k >= m->grid.dims[2]) continue;
      for (int j = c0[1] - r; j <= c0[1] + r; j++) {
        if (j < 0 || j >= m->grid.dims[1]) continue;
        for (int i = c0[0] - r; i <= c0[0] + r; i++) {
          if (i < 0 || i >= m->grid.dims[0]) continue;
          if (abs(i - c0[0]) != r && abs(j - c0[1]) != r && abs(k - c0[2]) != r) continue;
          double gap2 = csph_grid_gap2(&m->grid, x, i, j, k);
          if (gap2 > best || gap2 > limit * limit) continue;
          int64_t c = csph_grid_id(&m->grid, i, j, k);
          for (int64_t q = m->grid.start[c]; q < m->grid.start[c + 1]; q++) {
            int t = m->grid.items[q];
            const int *v = m->tri + 3 * t;
            double y[3];
            closest_on_triangle(x, m->v + 3 * v[0], m->v + 3 * v[1], m->v + 3 * v[2], y);
            double d2 = (y[0] - x[0]) * (y[0] - x[0]) + (y[1] - x[1]) * (y[1] - x[1]) +
                        (y[2] - x[2]) * (y[2] - x[2]);
            if (d2 < best) {
              best = d2;
              bt = t;
              if (cp) memcpy(cp, y, sizeof y);
            }
          }
        }
      }
    }
    /* nothing nearer is left beyond this ring: r cells away along one axis, and `outside`
       away from the grid's box */
    double bound = sqrt(outside * outside + (r * m->grid.cell) * (r * m->grid.cell));
    if ((bt >= 0 && sqrt(best) <= bound) || bound > limit) break;
  }
  if (tri) *tri = bt;
  return sqrt(best) <= limit ? sqrt(best) : INFINITY;
}

/* ---- checks ----------------------------------------------------------------------------- */

typedef struct edge {
  int a, b, t, forward; /* a < b; forward: the triangle runs a -> b */
} edge;

static int edge_cmp(const void *x, const void *y) {
  const edge *p = x, *q = y;
  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  if (p->b != q->b) return p->b < q->b ? -1 : 1;
  return p->t - q->t;
}

static const char *at_word(const pc_mesh *m) { return m->ascii ? "line" : "triangle"; }

/* Does segment pq cross the interior of triangle abc (not at its ends or edges)? */
static int segment_crosses(const double *p, const double *q, const double *a, const double *b,
                           const double *c) {
  double e1[3], e2[3], d[3], h[3], s[3], qv[3];
  for (int k = 0; k < 3; k++) {
    e1[k] = b[k] - a[k];
    e2[k] = c[k] - a[k];
    d[k] = q[k] - p[k];
  }
  cross(d, e2, h);
  double det = dot(e1, h);
  double scale = sqrt(dot(e1, e1) * dot(e2, e2) * dot(d, d));
  if (fabs(det) <= 1e-12 * scale) return 0; /* parallel (coplanar overlaps are not sought) */
  double inv = 1 / det;
  for (int k = 0; k < 3; k++) s[k] = p[k] - a[k];
  double u = inv * dot(s, h);
  if (u <= 1e-9 || u >= 1 - 1e-9) return 0;
  cross(s, e1, qv);
  double v = inv * dot(d, qv);
  if (v <= 1e-9 || u + v >= 1 - 1e-9) return 0;
  double t = inv * dot(e2, qv);
  return t > 1e-9 && t < 1 - 1e-9;
}

int pc_mesh_check(csph_ctx *ctx, const char *path, pc_mesh *m) {
  double diag = 0;
  for (int a = 0; a < 3; a++) diag += (m->hi[a] - m->lo[a]) * (m->hi[a] - m->lo[a]);
  diag = sqrt(diag);
  if (m->nt < 4 || !(diag > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: %d triangles cannot close a solid", path,
                           m->nt);
  for (int t = 0; t < m->nt; t++) {
    const int *v = m->tri + 3 * t;
    double n[3];
    double area = pc_mesh_triangle(m, t, n);
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || !(area > 1e-14 * diag * diag))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s:%s %d: a degenerate triangle (zero area or a repeated vertex)",
                             path, at_word(m), m->where[t]);
  }
  edge *e = malloc(sizeof *e * 3 * (size_t)m->nt);
  if (e == NULL) return CSPH_ERR_NOMEM;
  for (int t = 0; t < m->nt; t++)
    for (int k = 0; k < 3; k++) {
      int a = m->tri[3 * t + k], b = m->tri[3 * t + (k + 1) % 3];
      e[3 * t + k] = (edge){a < b ? a : b, a < b ? b : a, t, a < b};
    }
  qsort(e, 3 * (size_t)m->nt, sizeof *e, edge_cmp);
  int rc = CSPH_OK;
  for (size_t i = 0; i < 3 * (size_t)m->nt && rc == CSPH_OK;) {
    size_t j = i;
    while (j < 3 * (size_t)m->nt && e[j].a == e[i].a && e[j].b == e[i].b) j++;
    const double *x = m->v + 3 * e[i].a;
    if (j - i == 1)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%s %d: an open surface: the edge from (%g, %g, %g) m belongs to "
                           "this triangle only (a surface must be closed: every edge shared by "
                           "two triangles)",
                           path, at_word(m), m->where[e[i].t], x[0], x[1], x[2]);
    else if (j - i > 2)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%s %d: a non-manifold edge from (%g, %g, %g) m, shared by %zu "
                           "triangles",
                           path, at_word(m), m->where[e[i].t], x[0], x[1], x[2], j - i);
    else if (e[i].forward == e[i + 1].forward)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%s %d: flipped normal: this triangle is oriented against its "
                           "neighbour at %s %d (their shared edge runs the same way in both)",
                           path, at_word(m), m->where[e[i + 1].t], at_word(m), m->where[e[i].t]);
    i = j;
  }
  free(e);
  if (rc != CSPH_OK) return rc;
  double vol = 0;
  for (int t = 0; t < m->nt; t++) {
    const int *v = m->tri + 3 * t;
    double c[3];
    cross(m->v + 3 * v[1], m->v + 3 * v[2], c);
    vol += dot(m->v + 3 * v[0], c) / 6;
  }
  if (!(vol > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: flipped normals: the triangles face inwards (the enclosed volume "
                           "comes out as %g m^3); reverse every triangle's vertex order",
                           path, vol);
  m->volume = vol;
  CSPH_TRY(build_index(m));
  /* Self-intersection: an edge of one triangle through the interior of another that shares
     no vertex with it. Each undirected edge once (from the triangle that runs it a -> b). */
  int bad_t = -1, bad_s = -1;
#pragma omp parallel for schedule(dynamic, 64)
  for (int t = 0; t < m->nt; t++) {
    int found;
#pragma omp atomic read
    found = bad_t;
    if (found >= 0) continue;
    for (int k = 0; k < 3; k++) {
      int a = m->tri[3 * t + k], b = m->tri[3 * t + (k + 1) % 3];
      if (a > b) continue;
      const double *p = m->v + 3 * a, *q = m->v + 3 * b;
      int i0[3], i1[3];
      for (int d = 0; d < 3; d++) {
        i0[d] = cell_of(m, fmin(p[d], q[d]), d);
        i1[d] = cell_of(m, fmax(p[d], q[d]), d);
      }
      for (int z = i0[2]; z <= i1[2]; z++)
        for (int y = i0[1]; y <= i1[1]; y++)
          for (int x = i0[0]; x <= i1[0]; x++) {
            int64_t c = ((int64_t)z * m->grid.dims[1] + y) * m->grid.dims[0] + x;
            for (int64_t r = m->grid.start[c]; r < m->grid.start[c + 1]; r++) {
              int s = m->grid.items[r];
              const int *w = m->tri + 3 * s;
              if (w[0] == a || w[1] == a || w[2] == a || w[0] == b || w[1] == b || w[2] == b)
                continue;
              if (segment_crosses(p, q, m->v + 3 * w[0], m->v + 3 * w[1], m->v + 3 * w[2])) {
#pragma omp critical
                if (bad_t < 0 || t < bad_t) {
                  bad_t = t;
                  bad_s = s;
                }
              }
            }
          }
    }
  }
  if (bad_t >= 0) {
    const double *x = m->v + 3 * m->tri[3 * bad_t];
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s:%s %d: the surface intersects itself: an edge of this triangle "
                           "(near (%g, %g, %g) m) passes through the triangle at %s %d",
                           path, at_word(m), m->where[bad_t], x[0], x[1], x[2], at_word(m),
                           m->where[bad_s]);
  }
  return CSPH_OK;
}

void pc_mesh_free(pc_mesh *m) {
  free(m->v);
  free(m->tri);
  free(m->patch);
  free(m->where);
  for (int k = 0; k < m->n_names; k++) free(m->names[k]);
  free(m->names);
  csph_grid_free(&m->grid);
  memset(m, 0, sizeof *m);
}
