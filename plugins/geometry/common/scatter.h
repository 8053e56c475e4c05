/*
 * Relaxed random (blue-noise) clouds for the geometry plug-ins (on plugin_util.h's cell grid):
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

#include <cardiosph/plugin_util.h>

#include "geo.h"

/* A grid over the n points x (3 each), cells of `cell` or more and at most 8e6 of them (for
   csph_grid_near, csph_grid_nearest). CSPH_OK or CSPH_ERR_NOMEM. */
int geo_grid_build(csph_grid *g, const double *x, int n, double cell);

/* Fills the solid at spacing h with `sweeps` relaxation sweeps into c; *min_distance is the
   smallest particle distance over h. Returns CSPH_OK, CSPH_ERR_NOMEM, or CSPH_ERR_INPUT when
   volume/h^3 is below 1 or above 2e9, or random points of the box so rarely land inside
   that the solid seems empty. */
int geo_blue_noise(const geo_solid *s, double h, uint64_t seed, int sweeps, geo_cloud *c,
                   double *min_distance);

#endif
