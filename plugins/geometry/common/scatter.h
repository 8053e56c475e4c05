/*
 * Relaxed random (blue-noise) clouds for the geometry plug-ins, and the particle grid they use:
 * volume/h^3 uniform random particles inside a solid, relaxed by a short-range repulsion
 * (R = 1.5 h, weight (1 - r/R)^2, steps of at most h/4, Jacobi sweeps so that the cloud does
 * not depend on the threads); the solid's surface repels like the particle's mirror image, so
 * that the outer layer settles about h/2 inside; a move that would leave the solid is halved,
 * then not made. Volumes: the particles' Voronoi cells, counted on a lattice of spacing h/4 and
 * scaled to the solid's exact volume.
 */
#ifndef CSPH_GEO_SCATTER_H
#define CSPH_GEO_SCATTER_H

#include <stdint.h>

#include "geo.h"

/* A uniform grid over points, for nearest-point and neighbour queries. */
typedef struct geo_grid {
  double lo[3], cell;
  int dims[3];
  int64_t *first; /* the points of cell c: list[first[c] .. first[c + 1]) */
  int *list;
} geo_grid;

int geo_grid_build(geo_grid *g, const double *x, int n, double cell);
int geo_grid_cell(const geo_grid *g, double x, int a);
/* The cells around p's own (the 27 of its 3 x 3 x 3 block inside the grid) into cells;
   returns their number. With cell >= R, they hold every point within R of p. */
int geo_grid_near(const geo_grid *g, const double p[3], int64_t cells[27]);
/* The point of x (3 per point) nearest to p; ties go to the lower index, except that `hint`
   (a guess, or -1), when as near as any, is kept. */
int geo_grid_nearest(const geo_grid *g, const double *x, const double *p, int hint);
void geo_grid_free(geo_grid *g);

/* Fills the solid at spacing h with `sweeps` relaxation sweeps into c; *min_distance is the
   smallest particle distance over h. Returns CSPH_OK, CSPH_ERR_NOMEM, or CSPH_ERR_INPUT when
   volume/h^3 is below 1 or above 2e9, or random points of the box so rarely land inside
   that the solid seems empty. */
int geo_blue_noise(const geo_solid *s, double h, uint64_t seed, int sweeps, geo_cloud *c,
                   double *min_distance);

#endif
