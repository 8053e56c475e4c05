/*
 * A closed triangulated surface for geometry/point_cloud: read from STL (ascii or binary) or
 * PLY (a face element), welded, checked (closed, manifold, consistently and outwards oriented,
 * not self-intersecting), and indexed for inside tests and nearest-triangle queries.
 * Triangles carry a patch (a tag name) from the STL solid or the PLY face `label`.
 */
#ifndef CSPH_PC_MESH_H
#define CSPH_PC_MESH_H

#include <stddef.h>
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct pc_mesh {
  int nv, nt;
  double *v;  /* 3 per vertex (m) */
  int *tri;   /* 3 vertex indices per triangle, counter-clockwise seen from outside */
  int *patch; /* per triangle: index into names */
  int *where; /* per triangle: its line in an ascii file, else its 1-based number */
  int ascii;  /* `where` holds lines */
  char **names;
  int n_names;
  double lo[3], hi[3]; /* bounding box */
  double volume;       /* enclosed volume (m^3), after pc_mesh_check */
  /* Index: the triangles whose bounding box meets a cell, on a grid one cell wider than the
     bounding box on every side (plugin_util.h). */
  csph_grid grid;
} pc_mesh;

/* Reads `path` (STL when it ends in .stl, else PLY), scaling coordinates by `unit`. For PLY,
   the face property `label` k names patch label_names[k] (every name must own a triangle);
   without it, or for an STL solid without a name, the patch is "surface". Errors cite the
   file and line. */
int pc_mesh_read(csph_ctx *ctx, const char *path, double unit, const csph_strings *label_names,
                 pc_mesh *m);
/* Checks that the surface bounds a solid, builds the index and the enclosed volume. */
int pc_mesh_check(csph_ctx *ctx, const char *path, pc_mesh *m);
/* Only the bounding box and the index, for nearest-triangle queries on triangles that need
   not close a solid (an image's voxel faces). */
int pc_mesh_index(pc_mesh *m);
/* 1 when x lies inside the closed surface (a ray cast along +x). */
int pc_mesh_inside(const pc_mesh *m, const double x[3]);
/* The crossings of the line (., y, z) with the surface, ascending, at most max: a point
   (x, y, z) is inside when an odd number of them lie beyond x. Returns their number. */
int pc_mesh_crossings(const pc_mesh *m, double y, double z, double *xs, int max);
/* Distance from x to the surface, *tri the nearest triangle and cp its closest point; when
   the surface is further than `limit` (INFINITY: no limit), INFINITY and *tri, cp unset. */
double pc_mesh_nearest(const pc_mesh *m, const double x[3], double limit, int *tri, double cp[3]);
/* A triangle's area and outward unit normal. */
double pc_mesh_triangle(const pc_mesh *m, int t, double n[3]);
void pc_mesh_free(pc_mesh *m);

/* A whole file, NUL-terminated (malloc'ed; the caller frees it), its length in *size; NULL
   with errno set when it cannot be read. Shared with the cloud reader. */
char *pc_read_file(const char *path, size_t *size);

#endif
