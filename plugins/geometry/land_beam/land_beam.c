/*
 * The beam of Land et al. 2015, problem 1: [0, 10] x [0, 1] x [0, 1] mm, face x = 0 to be
 * clamped, pressure on face z = 0, fibres along x (MODEL.md section 8). As a vertex lattice
 * with `divisions` cells across the 1 mm side it has (10d + 1)(d + 1)^2 particles: the
 * thesis' 1025, 1836, 4544, 9100 and 15984 particles are d = 4, 5, 7, 9 and 11.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"

typedef struct cfg {
  int64_t divisions;
  int fill;
  int64_t seed;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_INT(
        "divisions", cfg, divisions, "4", 1, 200,
        "Cells across the 1 mm side (10x as many along the beam); spacing = 1 mm / divisions."),
    CSPH_PARAM_CHOICE(
        "fill", cfg, fill, "vertex", "vertex|centred|random",
        "Lattice on cell nodes (the thesis' clouds), at cell centres, or uniform random."),
    CSPH_PARAM_INT("seed", cfg, seed, "1", 0, 9.2e18, "Seed of the random fill."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3",
     "Reference volume (exact dual cells on lattices)."},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  const cfg *c = config;
  geo_cloud *g = calloc(1, sizeof *g);
  if (g == NULL) return CSPH_ERR_NOMEM;
  *state = g;
  const double origin[3] = {0, 0, 0}, size[3] = {10e-3, 1e-3, 1e-3};
  int d = (int)c->divisions;
  int cells[3] = {10 * d, d, d};
  if (geo_box(g, origin, size, cells, c->fill, 1e-3 / d, (uint64_t)c->seed, 0) != 0)
    return ctx->api->error(ctx, CSPH_ERR_NOMEM, "cannot fill the beam");
  return ctx->api->particles_add(ctx, g->n);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/land_beam",
    .kind = CSPH_KIND_GEOMETRY,
    .summary = "Land et al. 2015 problem-1 beam, 10 x 1 x 1 mm; faces tagged x0..z1",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = geo_hook_init,
    .finalize = geo_hook_finalize,
    .destroy = geo_hook_destroy,
};

CSPH_PLUGIN(desc)
