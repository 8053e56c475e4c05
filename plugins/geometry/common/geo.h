/*
 * Helpers shared by the geometry plug-ins (linked into each, not part of the kernel):
 * a cloud under construction (positions, volumes, optional local frames, tagged sets with
 * normals and areas), the box lattices (random numbers: common/rng.h), and writing a cloud
 * into the registry from an init hook.
 */
#ifndef CSPH_GEO_H
#define CSPH_GEO_H

#include <stdint.h>

#include <cardiosph/plugin.h>

#include "../../common/rng.h"

typedef struct geo_set {
  const char *name;
  csph_index n, cap;
  csph_index *idx;
  double *normal; /* 3 per member */
  double *area;
  int surface; /* members carry normals and areas (tagged with a normal) */
} geo_set;

enum {
  GEO_TRANSMURAL = 1u << 0, /* the cloud has a transmural coordinate per particle */
  GEO_FRAME = 1u << 1       /* ... and a local circumferential/longitudinal frame  */
};

/* A solid (to fill, or whose surface a cloud reports): its bounding box, exact volume, an inside
   test, and the distance from x to its surface when below `limit` (closest point into cp), else
   INFINITY. Optionally (else NULL) the crossings of the line (., y, z) with its surface, ascending,
   at most max of them (GEO_MAX_CROSSINGS): faster than inside tests along a line. */
enum { GEO_MAX_CROSSINGS = 4096 };
typedef struct geo_solid {
  void *ud;
  double lo[3], hi[3];
  double volume;
  int (*inside)(void *ud, const double x[3]);
  double (*surface)(void *ud, const double x[3], double limit, double cp[3]);
  int (*crossings)(void *ud, double y, double z, double *xs, int max);
} geo_solid;

typedef struct geo_cloud {
  csph_index n, cap;
  unsigned has;
  double *X, *V;
  double *transmural, *e_circ, *e_long;
  geo_set *sets;
  int n_sets;
  /* The body's surface, when the plug-in knows it (wall.surface != NULL; its ud must live
     until geo_write): geo_write then writes wall_distance and wall_normal where wanted. */
  geo_solid wall;
  int wall_unknown;   /* declared, but unknown for this body: NaN */
  double wall_box[6]; /* storage for a box's wall (geo_box_wall) */
  /* Totals kept after the arrays are freed, for the metrics. */
  double volume_sum;
  csph_index particles;
} geo_cloud;

/* Adds a particle; returns its index or -1 when out of memory. */
csph_index geo_push(geo_cloud *c, const double x[3], double volume);
/* Adds particle i to set `name` (created on first use) with an outward normal and area;
   a set tagged with normal == NULL is a plain set, not a surface. */
int geo_tag(geo_cloud *c, const char *name, csph_index i, const double normal[3], double area);
geo_set *geo_find_set(geo_cloud *c, const char *name);
void geo_free(geo_cloud *c);

/* Writes X and volume, then transmural/e_circ/e_long when the cloud has them (the
   plug-in must declare them then) and the kernel allocated them, and defines every set. With
   a wall, also wall_distance (to the nearest surface point; 0 outside the solid) and
   wall_normal (the outward unit normal there, from the particle to that point; zero for a
   particle on the surface, whose consumer takes the normal from its neighbourhood) when they
   are allocated (GEO_WALL_FIELDS in the plug-in's provides); NaN where the plug-in declares
   them but sets wall_unknown (a cloud read as points). Frees the arrays afterwards (totals
   stay). */
int geo_write(csph_ctx *ctx, geo_cloud *c);
/* The on-demand fields of a cloud with a wall, for a plug-in's provides[] table. */
/* clang-format off */
#define GEO_WALL_FIELDS                                                                    \
  {"wall_distance", CSPH_SCALAR, CSPH_PER_PARTICLE, "m",                                 \
   "Distance to the body's nearest surface point (for the EP's no-flux rows).",          \
   CSPH_FF_OPTIONAL},                                                                      \
  {"wall_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,                                    \
   "Outward unit normal at that point (zero on the surface itself).", CSPH_FF_OPTIONAL}
/* clang-format on */
/* Gives the cloud the wall of the box [lo, hi]. */
void geo_box_wall(geo_cloud *c, const double lo[3], const double hi[3]);
/* Reports particles, volume and the area of each set as metrics. */
int geo_metrics(csph_ctx *ctx, const geo_cloud *c, const char *const *set_names, int n_sets,
                double *areas);

/* Hooks for a plug-in whose state is a malloc'ed geo_cloud: write it, report its metrics,
   free it. */
int geo_hook_init(csph_ctx *ctx, void *cloud);
int geo_hook_finalize(csph_ctx *ctx, void *cloud);
void geo_hook_destroy(void *cloud);

/* Box [origin, origin + size] with faces tagged x0, x1, y0, y1, z0, z1 (exact normals and
   areas). fill: GEO_VERTEX puts particles on the nodes of cells[] cells per axis (faces
   included, dual-cell volumes); GEO_CENTRED at cell centres; GEO_RANDOM scatters about
   volume / spacing^3 particles uniformly and tags those within spacing/2 of a face;
   GEO_BLUE_NOISE relaxes such a cloud (scatter.h, GEO_BLUE_NOISE_SWEEPS sweeps) and tags
   those within 3/4 spacing. jitter > 0 moves lattice particles by a uniform random shift of
   up to jitter cells per axis (none across the face a vertex particle lies on), volumes
   and face areas kept as on the lattice. */
enum { GEO_VERTEX = 0, GEO_CENTRED = 1, GEO_RANDOM = 2, GEO_BLUE_NOISE = 3 };
enum { GEO_BLUE_NOISE_SWEEPS = 40 };
int geo_box(geo_cloud *c, const double origin[3], const double size[3], const int cells[3],
            int fill, double spacing, uint64_t seed, double jitter);

#endif
