/*
 * A box or slab [origin, origin + size], filled as a vertex lattice (particles on the cell
 * nodes, faces included), a cell-centred lattice, a uniform random cloud, or a relaxed random
 * (blue-noise) one. Faces are the sets x0, x1, y0, y1, z0, z1 with exact outward normals and
 * areas.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"

typedef struct cfg {
  double origin[3], size[3], spacing;
  int fill;
  int64_t seed;
  double jitter;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_VEC3("origin", cfg, origin, "[0, 0, 0]", "m", "Lower corner."),
    CSPH_PARAM_VEC3_F("size", cfg, size, "[10 mm, 10 mm, 10 mm]", "m", 0, INFINITY,
                      "Edge lengths along x, y and z.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F(
        "spacing", cfg, spacing, "0.5 mm", "m", 0, INFINITY,
        "Particle spacing. Lattices round the cell count per axis to fit the size exactly.",
        CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE(
        "fill", cfg, fill, "vertex", "vertex|centred|random|blue_noise",
        "vertex: particles on cell nodes, faces included; centred: at cell centres; random: "
        "uniform random, about size^3/spacing^3 particles (equal volumes); blue_noise: that "
        "random cloud relaxed by 40 sweeps of a short-range repulsion (Voronoi volumes)."),
    CSPH_PARAM_INT("seed", cfg, seed, "1", 0, 9.2e18, "Seed of the random fill and of the jitter."),
    CSPH_PARAM_REAL(
        "jitter", cfg, jitter, "0", NULL, 0, 0.5,
        "Lattices: move each particle by a uniform random shift of up to this many spacings per "
        "axis (not across the face a vertex particle lies on); volumes stay the lattice's."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3",
     "Reference volume (exact dual cells on lattices)."},
    GEO_WALL_FIELDS,
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **state) {
  const cfg *c = config;
  geo_cloud *g = calloc(1, sizeof *g);
  if (g == NULL) return CSPH_ERR_NOMEM;
  *state = g;
  int cells[3];
  for (int a = 0; a < 3; a++) {
    double n = round(c->size[a] / c->spacing);
    if (n > 1e6)
      return ctx->api->error(ctx, CSPH_ERR_INPUT, "spacing %g m gives %g cells along an axis",
                             c->spacing, n);
    cells[a] = n < 1 ? 1 : (int)n;
    double actual = c->size[a] / cells[a];
    if (c->fill < GEO_RANDOM && fabs(actual - c->spacing) > 1e-9 * c->spacing)
      ctx->api->log(ctx, CSPH_LOG_INFO, "spacing along %c is %g m (%d cells) to fit the size",
                    "xyz"[a], actual, cells[a]);
  }
  if (c->jitter > 0 && c->fill >= GEO_RANDOM)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "jitter applies to the lattices (fill vertex or centred)");
  if (geo_box(g, c->origin, c->size, cells, c->fill, c->spacing, (uint64_t)c->seed, c->jitter) != 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "cannot fill the box (out of memory or "
                           "spacing far too small)");
  double hi[3] = {c->origin[0] + c->size[0], c->origin[1] + c->size[1], c->origin[2] + c->size[2]};
  geo_box_wall(g, c->origin, hi);
  return ctx->api->particles_add(ctx, g->n);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/box",
    .kind = CSPH_KIND_GEOMETRY,
    .summary =
        "Box or slab as a vertex, cell-centred, random or blue-noise cloud; faces tagged x0..z1",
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
