/* A labelled image as a cloud; see image.h. */
#define _POSIX_C_SOURCE 200809L
#include "image.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The plug-in's build (plugins/geometry/CMakeLists.txt) requires libnifti2, puts its folder on
   the include path and defines CSPH_NIFTI. Compiled without them (a bare syntax check), the
   reader is left out and pc_image_read says so. */
#if defined(CSPH_NIFTI)
#define PC_HAVE_NIFTI 1
#elif defined(__has_include)
#if __has_include(<nifti2_io.h>)
#define PC_HAVE_NIFTI 1
#endif
#endif

#ifdef PC_HAVE_NIFTI
#include <nifti2_io.h>
#include <sys/stat.h>
#include <zlib.h>
#endif

void pc_image_free_names(pc_image_info *info) {
  for (int k = 0; k < info->n_names; k++) free(info->names[k]);
  free(info->names);
  info->names = NULL;
  info->n_names = 0;
}

#ifndef PC_HAVE_NIFTI
int pc_image_read(csph_ctx *ctx, const char *path, double unit, const csph_strings *tissue,
                  const csph_strings *label_tags, geo_cloud *c, pc_image_info *info,
                  pc_mesh *wall) {
  (void)unit, (void)tissue, (void)label_tags, (void)c;
  memset(info, 0, sizeof *info);
  memset(wall, 0, sizeof *wall);
  return ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "%s: this build of geometry/point_cloud has no NIfTI reader (build it "
                         "with libnifti2-dev, as CMake does)",
                         path);
}
#else

enum { MAX_LABELS = 64 };

static int parse_label(const char *s, long long *value, const char **rest) {
  char *end;
  long long v = strtoll(s, &end, 10);
  if (end == s) return -1;
  while (*end == ' ' || *end == ':' || *end == '\t') end++;
  *value = v;
  if (rest) *rest = end;
  return 0;
}

/* The raw value of voxel q. */
static double voxel(const nifti_image *im, int64_t q) {
  const void *d = im->data;
  switch (im->datatype) {
  case DT_UINT8:
    return ((const uint8_t *)d)[q];
  case DT_INT8:
    return ((const int8_t *)d)[q];
  case DT_INT16:
    return ((const int16_t *)d)[q];
  case DT_UINT16:
    return ((const uint16_t *)d)[q];
  case DT_INT32:
    return ((const int32_t *)d)[q];
  case DT_UINT32:
    return ((const uint32_t *)d)[q];
  case DT_INT64:
    return (double)((const int64_t *)d)[q];
  case DT_UINT64:
    return (double)((const uint64_t *)d)[q];
  case DT_FLOAT32:
    return ((const float *)d)[q];
  case DT_FLOAT64:
    return ((const double *)d)[q];
  default:
    return NAN;
  }
}

/* Adds to the wall the face of the voxel centred at x (edge vectors col) across `axis` on
   `side`, as two triangles. */
static int wall_face(pc_mesh *m, const double x[3], double col[3][3], int axis, int side) {
  if (m->nt == 0 || (m->nt >= 1024 && (m->nt & (m->nt - 1)) == 0)) { /* room: doubling */
    int cap = m->nt ? 2 * m->nt : 1024;
    double *v = realloc(m->v, sizeof *v * 3 * 2 * (size_t)cap); /* 4 corners per 2 triangles */
    if (v) m->v = v;
    int *tri = realloc(m->tri, sizeof *tri * 3 * (size_t)cap);
    if (tri) m->tri = tri;
    if (!v || !tri) return -1;
  }
  const double *u = col[(axis + 1) % 3], *w = col[(axis + 2) % 3];
  for (int c = 0; c < 4; c++) {
    double su = c == 1 || c == 2 ? 0.5 : -0.5, sw = c >= 2 ? 0.5 : -0.5;
    for (int r = 0; r < 3; r++)
      m->v[3 * (m->nv + c) + r] = x[r] + 0.5 * side * col[axis][r] + su * u[r] + sw * w[r];
  }
  int q[6] = {0, 1, 2, 0, 2, 3};
  for (int k = 0; k < 6; k++) m->tri[3 * m->nt + k] = m->nv + q[k];
  m->nv += 4;
  m->nt += 2;
  return 0;
}

/* ---- the header, checked before the library reads it ------------------------------- */

/* What the header says, read from its bytes (NIfTI-1 or -2, either byte order), so that each
   fault is named before the library, whose refusals all read alike, sees the file. */
typedef struct raw_header {
  int version;    /* 1 or 2 */
  int64_t dim[8]; /* dim[0] dimensions, then their sizes */
  int datatype;
  double pixdim[8]; /* pixdim[1..3]: the voxel size */
  double vox_offset;
} raw_header;

static uint64_t raw_uint(const unsigned char *p, int bytes, int swap) {
  uint64_t v = 0;
  for (int k = 0; k < bytes; k++) v |= (uint64_t)p[swap ? bytes - 1 - k : k] << (8 * k);
  return v;
}

static int64_t raw_int(const unsigned char *p, int bytes, int swap) {
  uint64_t u = raw_uint(p, bytes, swap);
  if (bytes < 8 && (u >> (8 * bytes - 1))) u |= ~(uint64_t)0 << (8 * bytes); /* sign */
  int64_t v;
  memcpy(&v, &u, sizeof v);
  return v;
}

static double raw_real(const unsigned char *p, int bytes, int swap) {
  uint64_t u = raw_uint(p, bytes, swap);
  if (bytes == 4) {
    uint32_t u32 = (uint32_t)u;
    float f;
    memcpy(&f, &u32, 4);
    return f;
  }
  double d;
  memcpy(&d, &u, 8);
  return d;
}

static int is_label_type(int datatype) {
  switch (datatype) {
  case DT_UINT8:
  case DT_INT8:
  case DT_INT16:
  case DT_UINT16:
  case DT_INT32:
  case DT_UINT32:
  case DT_INT64:
  case DT_UINT64:
  case DT_FLOAT32:
  case DT_FLOAT64:
    return 1;
  default:
    return 0;
  }
}

/* zlib's message of the stream's last error, without the path it puts in front. */
static const char *gz_message(gzFile f, const char *path, int *zerr) {
  const char *m = gzerror(f, zerr);
  size_t n = strlen(path);
  return strncmp(m, path, n) == 0 && strncmp(m + n, ": ", 2) == 0 ? m + n + 2 : m;
}

/* Reads and checks the header of path (gzip or not). Each fault gets its own message. */
static int check_header(csph_ctx *ctx, const char *path, raw_header *h) {
  memset(h, 0, sizeof *h);
  gzFile f = gzopen(path, "rb");
  if (f == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "cannot open the image '%s': %s", path,
                           strerror(errno));
  unsigned char b[540];
  int got = gzread(f, b, sizeof b), zerr = Z_OK;
  char zmsg[256] = ""; /* copied: gzclose frees the library's message (tests/fuzz/fuzz_image) */
  if (got < (int)sizeof b) snprintf(zmsg, sizeof zmsg, "%s", gz_message(f, path, &zerr));
  gzclose(f);
  if (got < 0 || (zerr != Z_OK && zerr != Z_BUF_ERROR))
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: a broken gzip stream (%s)", path, zmsg);
  if (got < 4)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: truncated: %d bytes, less than a NIfTI header's 348", path, got);
  int64_t size_le = raw_int(b, 4, 0), size_be = raw_int(b, 4, 1);
  int swap = size_le != 348 && size_le != 540;
  int64_t hsize = swap ? size_be : size_le;
  if (hsize != 348 && hsize != 540)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: not a NIfTI image: its first 4 bytes give a header size of %lld "
                           "(348 for NIfTI-1, 540 for NIfTI-2)",
                           path, (long long)size_le);
  if (got < hsize)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: truncated: the header needs %lld bytes, the file has %d", path,
                           (long long)hsize, got);
  h->version = hsize == 348 ? 1 : 2;
  const unsigned char *magic = b + (h->version == 1 ? 344 : 4);
  const char *want = h->version == 1 ? "n+1" : "n+2";
  if (memcmp(magic, want, 4) != 0) {
    char shown[16];
    for (int k = 0; k < 3; k++) shown[k] = magic[k] >= 32 && magic[k] < 127 ? (char)magic[k] : '?';
    shown[3] = '\0';
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: no valid NIfTI-%d magic: '%s' at byte %d, where a single-file "
                           "image has '%s'%s",
                           path, h->version, shown, h->version == 1 ? 344 : 4, want,
                           magic[0] == 'n' && magic[1] == 'i'
                               ? " (this one keeps its voxels in a separate .img file)"
                               : "");
  }
  int v1 = h->version == 1;
  for (int k = 0; k < 8; k++) {
    h->dim[k] = v1 ? raw_int(b + 40 + 2 * k, 2, swap) : raw_int(b + 16 + 8 * k, 8, swap);
    h->pixdim[k] = v1 ? raw_real(b + 76 + 4 * k, 4, swap) : raw_real(b + 104 + 8 * k, 8, swap);
  }
  h->datatype = (int)raw_int(b + (v1 ? 70 : 12), 2, swap);
  h->vox_offset = v1 ? raw_real(b + 108, 4, swap) : (double)raw_int(b + 168, 8, swap);
  if (h->dim[0] < 1 || h->dim[0] > 7)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: the header gives %lld dimensions (dim[0], 1 to 7)", path,
                           (long long)h->dim[0]);
  double voxels = 1;
  for (int k = 1; k <= h->dim[0]; k++) {
    if (h->dim[k] < 1)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: dimension %d has size %lld (dim[%d]: 1 or more)", path, k,
                             (long long)h->dim[k], k);
    voxels *= (double)h->dim[k];
  }
  if (voxels > 4e18)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the dimensions give %.3g voxels", path,
                           voxels);
  if (!is_label_type(h->datatype))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: voxel type %d is not a label type (an integer or floating "
                           "type: NIfTI codes 2, 4, 8, 16, 64, 256, 512, 768, 1024, 1280)",
                           path, h->datatype);
  for (int k = 1; k <= 3; k++)
    if (!(isfinite(h->pixdim[k]) && h->pixdim[k] > 0))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: the voxel size pixdim[%d] is %g: it must be finite and "
                             "positive",
                             path, k, h->pixdim[k]);
  if (!(isfinite(h->vox_offset) && h->vox_offset >= (double)hsize + 4))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: the voxels' offset %g lies inside the header (a single-file "
                           "image has its voxels from byte %lld on)",
                           path, h->vox_offset, (long long)hsize + 4);
  return CSPH_OK;
}

/* The header's promise against the file, before the library allocates the voxels it
   promises: an image whose header claims more voxels than its file holds is refused by name
   (found by tests/fuzz/fuzz_image: a 545 GB allocation). A gzip file holds at most about
   1032 times its size; within that, its stream is read through to find where it ends. */
static int check_size(csph_ctx *ctx, const char *path, const raw_header *h, int nbyper) {
  double nvox = 1;
  for (int k = 1; k <= h->dim[0]; k++) nvox *= (double)h->dim[k];
  double need = nvox * nbyper, end = h->vox_offset + need;
  struct stat sb;
  if (stat(path, &sb) != 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "cannot open the image '%s'", path);
  size_t n = strlen(path);
  int gz = n > 3 && strcmp(path + n - 3, ".gz") == 0;
  if (!gz && end > (double)sb.st_size)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: truncated: the header promises %.0f voxels of %d byte%s from "
                           "byte %.0f; the file ends at byte %lld",
                           path, nvox, nbyper, nbyper == 1 ? "" : "s", h->vox_offset,
                           (long long)sb.st_size);
  if (!gz) return CSPH_OK;
  if (need > 1100.0 * (double)sb.st_size)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: truncated: the header promises %.0f voxels of %d byte%s, more "
                           "than a gzip file of %lld bytes can hold",
                           path, nvox, nbyper, nbyper == 1 ? "" : "s", (long long)sb.st_size);
  gzFile f = gzopen(path, "rb");
  if (f == NULL) return ctx->api->error(ctx, CSPH_ERR_INPUT, "cannot open the image '%s'", path);
  static unsigned char chunk[1 << 16];
  double total = 0;
  int got, zerr = Z_OK;
  while (total < end && (got = gzread(f, chunk, sizeof chunk)) > 0) total += got;
  const char *zmsg = gz_message(f, path, &zerr);
  int rc = CSPH_OK;
  if (zerr != Z_OK && zerr != Z_BUF_ERROR)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: a broken gzip stream after %.0f bytes (%s)",
                         path, total, zmsg);
  else if (total < end)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "%s: truncated: the header promises %.0f voxels of %d byte%s from "
                         "byte %.0f; the uncompressed data ends at byte %.0f",
                         path, nvox, nbyper, nbyper == 1 ? "" : "s", h->vox_offset, total);
  gzclose(f);
  return rc;
}

int pc_image_read(csph_ctx *ctx, const char *path, double unit, const csph_strings *tissue,
                  const csph_strings *label_tags, geo_cloud *c, pc_image_info *info,
                  pc_mesh *wall) {
  memset(info, 0, sizeof *info);
  memset(wall, 0, sizeof *wall);
  long long tissue_v[MAX_LABELS], tag_v[MAX_LABELS];
  int nt = tissue->n, ng = label_tags->n;
  if (nt == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: tissue_labels names no label", path);
  if (nt > MAX_LABELS || ng > MAX_LABELS)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: at most %d labels", path, MAX_LABELS);
  for (int k = 0; k < nt; k++)
    if (parse_label(tissue->v[k], &tissue_v[k], NULL) != 0)
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "tissue_labels[%d] = '%s' is not an integer", k,
                             tissue->v[k]);
  info->names = calloc((size_t)(ng ? ng : 1), sizeof *info->names);
  if (info->names == NULL) return CSPH_ERR_NOMEM;
  for (int k = 0; k < ng; k++) {
    const char *rest;
    if (parse_label(label_tags->v[k], &tag_v[k], &rest) != 0 || *rest == '\0')
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "label_tags[%d] = '%s': expected 'VALUE NAME', e.g. '2 endo'", k,
                             label_tags->v[k]);
    for (int t = 0; t < nt; t++)
      if (tissue_v[t] == tag_v[k])
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "label %lld is both a tissue label and the tag '%s'", tag_v[k],
                               rest);
    info->names[k] = strdup(rest);
    if (info->names[k] == NULL) return CSPH_ERR_NOMEM;
    info->n_names = k + 1;
  }

  raw_header h;
  CSPH_TRY(check_header(ctx, path, &h));
  int nbyper = 0, swapsize = 0;
  nifti_datatype_sizes(h.datatype, &nbyper, &swapsize);
  CSPH_TRY(check_size(ctx, path, &h, nbyper));
  nifti_set_debug_level(0);
  nifti_image *im = nifti_image_read(path, 1);
  if (im == NULL || im->data == NULL) { /* a fault the checks above do not know */
    if (im) nifti_image_free(im);
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: libnifti cannot read this image, although its header looks "
                           "valid",
                           path);
  }
  int rc = CSPH_OK;
  int64_t nx = im->nx, ny = im->ny > 0 ? im->ny : 1, nz = im->nz > 0 ? im->nz : 1;
  if (im->nvox != nx * ny * nz)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "%s: a 3D label image is needed (%lld dimensions, %lld voxels)", path,
                         (long long)im->ndim, (long long)im->nvox);
  else if (isnan(voxel(im, 0)))
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: voxel type %d is not a label type", path,
                         im->datatype);
  if (rc != CSPH_OK) {
    nifti_image_free(im);
    return rc;
  }
  info->dims[0] = nx;
  info->dims[1] = ny;
  info->dims[2] = nz;
  /* Voxel (i, j, k) -> world: A (i, j, k) + b. */
  double A[3][3], b[3], s = unit;
  switch (XYZT_TO_SPACE(im->xyz_units)) {
  case NIFTI_UNITS_METER:
    s = 1;
    break;
  case NIFTI_UNITS_MM:
    s = 1e-3;
    break;
  case NIFTI_UNITS_MICRON:
    s = 1e-6;
    break;
  default:
    break;
  }
  const nifti_dmat44 *M = im->sform_code > 0   ? &im->sto_xyz
                          : im->qform_code > 0 ? &im->qto_xyz
                                               : NULL;
  for (int r = 0; r < 3; r++) {
    for (int q = 0; q < 3; q++)
      A[r][q] = s * (M ? M->m[r][q] : (r == q ? (q == 0 ? im->dx : q == 1 ? im->dy : im->dz) : 0));
    b[r] = M ? s * M->m[r][3] : 0;
  }
  double col[3][3]; /* the voxel's edge vectors */
  for (int q = 0; q < 3; q++)
    for (int r = 0; r < 3; r++) col[q][r] = A[r][q];
  double face_n[3][3], face_a[3];
  for (int q = 0; q < 3; q++) {
    const double *u = col[(q + 1) % 3], *v = col[(q + 2) % 3];
    double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    face_a[q] = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double sgn = n[0] * col[q][0] + n[1] * col[q][1] + n[2] * col[q][2] < 0 ? -1 : 1;
    for (int r = 0; r < 3; r++) face_n[q][r] = face_a[q] > 0 ? sgn * n[r] / face_a[q] : 0;
  }
  double vol = fabs(A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                    A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                    A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]));
  info->voxel_volume = vol;
  /* How far the image reaches from the origin along each axis: finite and within a kilometre,
     or the map (sform, qform or spacings, with their units) is wrong (tests/fuzz/fuzz_image:
     an sform of 1e38 put infinite vertices in the wall's index). */
  double reach = 0;
  const int64_t extent[3] = {nx, ny, nz};
  for (int r = 0; r < 3; r++) {
    double e = fabs(b[r]);
    for (int q = 0; q < 3; q++) e += fabs(A[r][q]) * (double)extent[q];
    reach = isfinite(e) && isfinite(reach) ? fmax(reach, e) : INFINITY;
  }
  if (!(reach <= 1e3)) {
    nifti_image_free(im);
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: the voxel-to-world map (%s) puts voxels %g m from the origin: "
                           "not an image of a heart (check its units and transform)",
                           path,
                           M == &im->sto_xyz ? "sform"
                           : M               ? "qform"
                                             : "voxel sizes",
                           reach);
  }
  if (!(vol > 0)) {
    nifti_image_free(im);
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the voxel-to-world map is singular", path);
  }
  int64_t count_t[MAX_LABELS] = {0}, count_g[MAX_LABELS] = {0};
  for (int64_t q = 0; q < im->nvox; q++) {
    double v = voxel(im, q);
    for (int t = 0; t < nt; t++) count_t[t] += v == (double)tissue_v[t];
    for (int g = 0; g < ng; g++) count_g[g] += v == (double)tag_v[g];
  }
  for (int t = 0; t < nt && rc == CSPH_OK; t++)
    if (count_t[t] == 0)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: tissue label %lld labels no voxel (an empty label)", path,
                           tissue_v[t]);
  for (int g = 0; g < ng && rc == CSPH_OK; g++)
    if (count_g[g] == 0 && tag_v[g] != 0) /* label 0 also lies all round the image */
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: label %lld of the tag '%s' labels no voxel (an empty label)", path,
                           tag_v[g], info->names[g]);
  for (int64_t k = 0; k < nz && rc == CSPH_OK; k++)
    for (int64_t j = 0; j < ny && rc == CSPH_OK; j++)
      for (int64_t i = 0; i < nx && rc == CSPH_OK; i++) {
        int64_t q = (k * ny + j) * nx + i;
        double v = voxel(im, q);
        int is_tissue = 0;
        for (int t = 0; t < nt; t++) is_tissue |= v == (double)tissue_v[t];
        if (!is_tissue) continue;
        double x[3];
        for (int r = 0; r < 3; r++) x[r] = A[r][0] * i + A[r][1] * j + A[r][2] * k + b[r];
        csph_index p = geo_push(c, x, vol);
        if (p < 0) {
          rc = CSPH_ERR_NOMEM;
          break;
        }
        double area[MAX_LABELS] = {0}, nrm[MAX_LABELS][3] = {{0}};
        for (int axis = 0; axis < 3; axis++)
          for (int side = -1; side <= 1; side += 2) {
            int64_t ijk[3] = {i, j, k}, dims[3] = {nx, ny, nz};
            ijk[axis] += side;
            double w = 0; /* outside the image: label 0 */
            if (ijk[axis] >= 0 && ijk[axis] < dims[axis])
              w = voxel(im, (ijk[2] * ny + ijk[1]) * nx + ijk[0]);
            int w_tissue = 0;
            for (int t = 0; t < nt; t++) w_tissue |= w == (double)tissue_v[t];
            if (!w_tissue && wall_face(wall, x, col, axis, side) != 0) rc = CSPH_ERR_NOMEM;
            for (int g = 0; g < ng; g++)
              if (w == (double)tag_v[g]) {
                area[g] += face_a[axis];
                for (int r = 0; r < 3; r++) nrm[g][r] += face_a[axis] * side * face_n[axis][r];
              }
          }
        for (int g = 0; g < ng; g++) {
          if (area[g] == 0) continue;
          double *n = nrm[g], len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
          double u[3] = {len > 0 ? n[0] / len : 0, len > 0 ? n[1] / len : 0,
                         len > 0 ? n[2] / len : 0};
          if (geo_tag(c, info->names[g], p, u, area[g]) != 0) rc = CSPH_ERR_NOMEM;
        }
      }
  nifti_image_free(im);
  if (rc == CSPH_OK && wall->nt == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the tissue has no boundary", path);
  if (rc == CSPH_OK) rc = pc_mesh_index(wall);
  for (int g = 0; g < ng && rc == CSPH_OK; g++)
    if (geo_find_set(c, info->names[g]) == NULL)
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s: label %lld of the tag '%s' touches no tissue voxel", path, tag_v[g],
                           info->names[g]);
  return rc;
}

#endif /* PC_HAVE_NIFTI */
