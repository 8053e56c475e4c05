/*
 * A particle cloud read from a file: CSV (header line of column names; ',' ';' or blank
 * separated; '#' comments) or PLY (ascii or binary_little_endian; the vertex element);
 * or a closed triangulated surface (STL, or a PLY with a face element and `resolution` set),
 * filled with particles at `resolution` (fill.h), its patches (STL solids, PLY face labels)
 * as tagged surfaces; or a labelled NIfTI image, a particle per tissue voxel (image.h).
 *
 * Columns (PLY properties) by name; x, y, z are required, the rest optional:
 *   x y z                      position, in `length_unit`
 *   volume                     reference volume, in length_unit^3 (else: Shepard volumes)
 *   transmural                 transmural coordinate t in [0, 1]
 *   e_circ_x e_circ_y e_circ_z / e_long_x ...   local circumferential / longitudinal frame
 *   fibre_x ... / sheet_x ... / sheet_normal_x ...   fibre frame (normalised on reading)
 *   tags                       integer bit mask; bit b puts the particle in set tag_names[b]
 * Other columns are ignored. Errors cite the file, line and column.
 */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"
#include "cloud_file.h"
#include "fill.h"
#include "image.h"
#include "mesh.h"
#include "ply.h"

typedef struct cfg {
  const char *file;
  int format;
  double length_unit;
  csph_strings tag_names;
  double resolution;
  int fill;
  int64_t seed, relax;
  csph_strings tissue_labels, label_tags;
} cfg;

enum { FMT_AUTO = 0, FMT_CSV = 1, FMT_PLY = 2, FMT_STL = 3, FMT_NIFTI = 4 };

static const csph_param params[] = {
    CSPH_PARAM_PATH(
        "file", cfg, file,
        "Cloud file (.csv or .ply), a closed surface to fill (.stl, or a .ply with faces), or "
        "a labelled image (.nii, .nii.gz); relative to the scene's folder.",
        CSPH_PF_REQUIRED),
    CSPH_PARAM_CHOICE("format", cfg, format, "auto", "auto|csv|ply|stl|nifti",
                      "File format; auto picks it from the extension."),
    CSPH_PARAM_REAL_F("length_unit", cfg, length_unit, "1 m", "m", 0, INFINITY,
                      "Length of one coordinate unit of the file, e.g. 1 mm.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_STRINGS(
        "tag_names", cfg, tag_names, NULL,
        "Set names of the bits of the tags column: bit 0 first (e.g. [endo, epi, base]); for a "
        "PLY surface, the names of its face labels 0, 1, ... (every name must label a face)."),
    CSPH_PARAM_REAL_F(
        "resolution", cfg, resolution, "0 m", "m", 0, INFINITY,
        "The particle spacing of a surface's fill: required for an STL file; for a PLY with a "
        "face element, set it to fill the surface (else the vertices are the "
        "particles).",
        0),
    CSPH_PARAM_CHOICE("fill", cfg, fill, "lattice", "lattice|blue_noise",
                      "Surfaces: a cubic lattice cut by the surface (cut cells' volumes by "
                      "sampling), or a relaxed random (blue-noise) cloud with Voronoi volumes."),
    CSPH_PARAM_INT("seed", cfg, seed, "1", 0, 9.2e18, "Surfaces, blue_noise: the random seed."),
    CSPH_PARAM_INT("relax", cfg, relax, "40", 0, 1e6,
                   "Surfaces, blue_noise: sweeps of the repulsion that relaxes the random cloud."),
    CSPH_PARAM_STRINGS(
        "tissue_labels", cfg, tissue_labels, "[1]",
        "Images (.nii, .nii.gz): the labels of the tissue's voxels, one particle each."),
    CSPH_PARAM_STRINGS(
        "label_tags", cfg, label_tags, NULL,
        "Images: 'VALUE NAME' items; a tissue voxel facing a voxel of label VALUE (0 also "
        "outside the image) is in the set NAME, e.g. ['2 endo', '0 epi', '3 base']."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3",
     "Reference volume from the file (NaN without a volume column, and then Shepard volumes "
     "from sph)."},
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Transmural coordinate.",
     CSPH_FF_OPTIONAL},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Circumferential unit vector.",
     CSPH_FF_OPTIONAL},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Longitudinal unit vector.", CSPH_FF_OPTIONAL},
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction.", CSPH_FF_OPTIONAL},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet direction.", CSPH_FF_OPTIONAL},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal.", CSPH_FF_OPTIONAL},
    GEO_WALL_FIELDS, /* from a filled surface or an image's voxel faces; NaN for clouds */
    {NULL},
};

typedef struct state {
  geo_cloud cloud;
  const cfg *c;
  pc_table table;    /* the file's rows while reading; its `have` for the run */
  double *frames[3]; /* fibre, sheet, sheet_normal: 3 per particle, when in the file */
  csph_index n;
  int surface;  /* filled from a closed surface */
  pc_mesh mesh; /* its names live as long as the cloud's sets; the rest is freed early */
  pc_fill_stats fill;
  int image;         /* the voxels of a labelled image */
  pc_image_info img; /* its tag names live as long as the cloud's sets */
} state;

/* ---- plug-in ----------------------------------------------------------------------- */

static int group_complete(const state *st, int first, const char *what, csph_ctx *ctx,
                          const char *path) {
  int n = st->table.have[first] + st->table.have[first + 1] + st->table.have[first + 2];
  if (n != 0 && n != 3)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: %s needs all three columns %s, %s, %s", path,
                           what, pc_col_name[first], pc_col_name[first + 1],
                           pc_col_name[first + 2]);
  return CSPH_OK;
}

static int wall_inside(void *ud, const double x[3]) { return pc_mesh_inside(ud, x); }

static double wall_nearest(void *ud, const double x[3], double limit, double cp[3]) {
  return pc_mesh_nearest(ud, x, limit, NULL, cp);
}

static int create_from_surface(csph_ctx *ctx, state *st, const cfg *c) {
  if (!(c->resolution > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s is a surface: set `resolution`, the particle spacing of its fill",
                           c->file);
  st->surface = 1;
  pc_mesh *m = &st->mesh;
  CSPH_TRY(pc_mesh_read(ctx, c->file, c->length_unit, &c->tag_names, m));
  CSPH_TRY(pc_mesh_check(ctx, c->file, m));
  CSPH_TRY(pc_fill(ctx, m, c->fill, c->resolution, (uint64_t)c->seed, (int)c->relax, m->names,
                   &st->cloud, &st->fill));
  st->n = st->cloud.n;
  for (int k = 0; k < m->n_names; k++)
    if (geo_find_set(&st->cloud, m->names[k]) == NULL)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "%s: patch '%s' received no particle (resolution %g m is coarser "
                             "than the patch)",
                             c->file, m->names[k], c->resolution);
  ctx->api->log(ctx, CSPH_LOG_INFO,
                "%s: %d triangles, %d patches, enclosed volume %g m^3; filled with %d "
                "particles (%s, spacing %g m)",
                c->file, m->nt, m->n_names, m->volume, (int)st->n,
                c->fill == PC_FILL_LATTICE ? "lattice" : "blue noise", c->resolution);
  /* The surface stays until init, for wall_distance and wall_normal. */
  geo_solid wall = {m,
                    {m->lo[0], m->lo[1], m->lo[2]},
                    {m->hi[0], m->hi[1], m->hi[2]},
                    m->volume,
                    wall_inside,
                    wall_nearest,
                    NULL};
  st->cloud.wall = wall;
  return ctx->api->particles_add(ctx, st->n);
}

/* Frees the surface but for what the sets' names need. */
static void drop_surface(state *st) {
  pc_mesh *m = &st->mesh;
  char **names = m->names;
  int n_names = m->n_names;
  double volume = m->volume;
  m->names = NULL;
  m->n_names = 0;
  pc_mesh_free(m);
  m->names = names;
  m->n_names = n_names;
  m->volume = volume;
  st->cloud.wall.surface = NULL;
}

static int create_from_image(csph_ctx *ctx, state *st, const cfg *c) {
  if (c->resolution > 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "%s is an image: its particles are its voxels, so `resolution` does "
                           "not apply (resample the image instead)",
                           c->file);
  st->image = 1;
  pc_mesh *m = &st->mesh;
  CSPH_TRY(pc_image_read(ctx, c->file, c->length_unit, &c->tissue_labels, &c->label_tags,
                         &st->cloud, &st->img, m));
  st->n = st->cloud.n;
  /* The voxel faces stay until init, for wall_distance and wall_normal; every particle is a
     tissue voxel's centre, so inside. */
  geo_solid wall = {m,
                    {m->lo[0], m->lo[1], m->lo[2]},
                    {m->hi[0], m->hi[1], m->hi[2]},
                    (double)st->n * st->img.voxel_volume,
                    NULL,
                    wall_nearest,
                    NULL};
  st->cloud.wall = wall;
  ctx->api->log(ctx, CSPH_LOG_INFO,
                "%s: %lld x %lld x %lld voxels of %g m^3; %d tissue voxels, %d tags", c->file,
                st->img.dims[0], st->img.dims[1], st->img.dims[2], st->img.voxel_volume, (int)st->n,
                st->img.n_names);
  return ctx->api->particles_add(ctx, st->n);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  state *st = calloc(1, sizeof *st);
  if (st == NULL) return CSPH_ERR_NOMEM;
  *out = st;
  st->c = c;
  st->cloud.wall_unknown = 1; /* surface fills and images know their wall; clouds do not */
  size_t size = 0;
  int fmt = c->format;
  size_t flen = strlen(c->file);
  if (fmt == FMT_AUTO && ((flen > 4 && strcmp(c->file + flen - 4, ".nii") == 0) ||
                          (flen > 7 && strcmp(c->file + flen - 7, ".nii.gz") == 0)))
    fmt = FMT_NIFTI;
  if (fmt == FMT_NIFTI) return create_from_image(ctx, st, c);
  char *text = pc_read_file(c->file, &size);
  if (text == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "cannot read cloud file '%s': %s", c->file,
                           strerror(errno));
  if (fmt == FMT_AUTO) {
    size_t n = flen;
    fmt = n > 4 && strcmp(c->file + n - 4, ".ply") == 0 ? FMT_PLY
          : n > 4 && (strcmp(c->file + n - 4, ".stl") == 0 || strcmp(c->file + n - 4, ".STL") == 0)
              ? FMT_STL
              : FMT_CSV;
  }
  if (fmt == FMT_STL || (fmt == FMT_PLY && c->resolution > 0 && pc_ply_has_faces(text, size))) {
    free(text);
    return create_from_surface(ctx, st, c);
  }
  int rc = pc_table_read(ctx, c->file, text, size, fmt == FMT_PLY, &st->table);
  free(text);
  if (rc != CSPH_OK) return rc;
  st->n = st->table.n;
  const int *have = st->table.have;
  if (!have[PC_COL_X] || !have[PC_COL_Y] || !have[PC_COL_Z])
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: columns x, y and z are required", c->file);
  CSPH_TRY(group_complete(st, PC_COL_ECX, "e_circ", ctx, c->file));
  CSPH_TRY(group_complete(st, PC_COL_ELX, "e_long", ctx, c->file));
  CSPH_TRY(group_complete(st, PC_COL_FX, "fibre", ctx, c->file));
  CSPH_TRY(group_complete(st, PC_COL_SX, "sheet", ctx, c->file));
  CSPH_TRY(group_complete(st, PC_COL_NX, "sheet_normal", ctx, c->file));
  if (st->n == 0) return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s holds no particle", c->file);

  geo_cloud *g = &st->cloud;
  if (have[PC_COL_TRANSMURAL]) g->has |= GEO_TRANSMURAL;
  if (have[PC_COL_ECX] && have[PC_COL_ELX]) g->has |= GEO_FRAME | GEO_TRANSMURAL;
  for (int k = 0; k < 3; k++)
    if (have[PC_COL_FX + 3 * k]) {
      st->frames[k] = malloc(sizeof(double) * 3 * (size_t)st->n);
      if (st->frames[k] == NULL) return CSPH_ERR_NOMEM;
    }
  double L = c->length_unit, L3 = L * L * L;
  for (csph_index i = 0; i < st->n; i++) {
    const double *r = st->table.rows + (size_t)PC_NCOL * i;
    double x[3] = {r[PC_COL_X] * L, r[PC_COL_Y] * L, r[PC_COL_Z] * L};
    if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2]))
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: particle %d has no valid position", c->file,
                             (int)i);
    if (geo_push(g, x, have[PC_COL_VOLUME] ? r[PC_COL_VOLUME] * L3 : NAN) < 0)
      return CSPH_ERR_NOMEM;
    if (g->has & GEO_TRANSMURAL)
      g->transmural[i] = have[PC_COL_TRANSMURAL] ? r[PC_COL_TRANSMURAL] : NAN;
    if (g->has & GEO_FRAME)
      for (int a = 0; a < 3; a++) {
        g->e_circ[3 * i + a] = r[PC_COL_ECX + a];
        g->e_long[3 * i + a] = r[PC_COL_ELX + a];
      }
    for (int k = 0; k < 3; k++) {
      if (st->frames[k] == NULL) continue;
      const double *v = r + PC_COL_FX + 3 * k;
      double m = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      if (!(m > 0))
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: particle %d has a zero %s vector", c->file,
                               (int)i,
                               k == 0   ? "fibre"
                               : k == 1 ? "sheet"
                                        : "sheet_normal");
      for (int a = 0; a < 3; a++) st->frames[k][3 * i + a] = v[a] / m;
    }
    if (have[PC_COL_TAGS]) {
      double tv = r[PC_COL_TAGS];
      if (!(tv >= 0 && tv < 2147483648.0) || tv != floor(tv))
        return ctx->api->error(ctx, CSPH_ERR_INPUT,
                               "%s: particle %d: tags must be a non-negative integer bit mask",
                               c->file, (int)i);
      unsigned long mask = (unsigned long)tv;
      for (int b = 0; b < 31; b++) {
        if (!(mask & (1ul << b))) continue;
        if (b >= c->tag_names.n)
          return ctx->api->error(ctx, CSPH_ERR_INPUT,
                                 "%s: particle %d has tag bit %d, but tag_names names only %d "
                                 "bits",
                                 c->file, (int)i, b, c->tag_names.n);
        if (geo_tag(g, c->tag_names.v[b], i, NULL, 0) != 0) return CSPH_ERR_NOMEM;
      }
    }
  }
  pc_table_free(&st->table);
  if (!have[PC_COL_VOLUME])
    ctx->api->log(ctx, CSPH_LOG_INFO,
                  "%s has no volume column: the particles get Shepard volumes from sph", c->file);
  return ctx->api->particles_add(ctx, st->n);
}

static int need_columns(csph_ctx *ctx, state *st, const char *field, int first, int count) {
  csph_view v;
  CSPH_TRY(ctx->api->field(ctx, field, CSPH_READ, &v));
  if (v.data == NULL || st->table.have[first]) return CSPH_OK;
  return ctx->api->error(ctx, CSPH_ERR_INPUT,
                         "field '%s' is needed, but %s has no %s column%s (add %s%s)", field,
                         st->c->file, pc_col_name[first], count > 1 ? "s" : "", pc_col_name[first],
                         count > 1 ? " and its two companions" : "");
}

static int init(csph_ctx *ctx, void *state_) {
  state *st = state_;
  CSPH_TRY(need_columns(ctx, st, "transmural", PC_COL_TRANSMURAL, 1));
  CSPH_TRY(need_columns(ctx, st, "e_circ", PC_COL_ECX, 3));
  CSPH_TRY(need_columns(ctx, st, "e_long", PC_COL_ELX, 3));
  static const char *names[3] = {"fibre", "sheet", "sheet_normal"};
  for (int k = 0; k < 3; k++) {
    CSPH_TRY(need_columns(ctx, st, names[k], PC_COL_FX + 3 * k, 3));
    csph_view v;
    CSPH_TRY(ctx->api->field(ctx, names[k], CSPH_READ | CSPH_WRITE, &v));
    if (v.data && st->frames[k]) memcpy(v.data, st->frames[k], sizeof(double) * 3 * (size_t)st->n);
    free(st->frames[k]);
    st->frames[k] = NULL;
  }
  int rc = geo_write(ctx, &st->cloud);
  if (st->surface || st->image) drop_surface(st);
  return rc;
}

static int finalize(csph_ctx *ctx, void *state_) {
  state *st = state_;
  if (st->surface) {
    CSPH_TRY(ctx->api->metric(ctx, "volume_exact", st->mesh.volume));
    if (st->c->fill == PC_FILL_LATTICE)
      CSPH_TRY(ctx->api->metric(ctx, "lost_volume", st->fill.lost_volume));
    else
      CSPH_TRY(ctx->api->metric(ctx, "min_distance", st->fill.min_distance));
  }
  return geo_metrics(ctx, &st->cloud, NULL, 0, NULL);
}

static void destroy(void *state_) {
  state *st = state_;
  if (st == NULL) return;
  geo_free(&st->cloud);
  pc_mesh_free(&st->mesh);
  pc_image_free_names(&st->img);
  for (int k = 0; k < 3; k++) free(st->frames[k]);
  pc_table_free(&st->table);
  free(st);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/point_cloud",
    .kind = CSPH_KIND_GEOMETRY,
    .summary = "Particle cloud read from a CSV or PLY file (positions; optional volumes, tags, "
               "frames and fibres), a closed STL/PLY surface filled with particles, or a "
               "labelled NIfTI image",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
