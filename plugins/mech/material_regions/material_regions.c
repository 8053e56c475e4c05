/*
 * mech/material_regions: a per-particle material scale for the mechanics' `material_scale`
 * (a stiffer scar, a softer region): `value` everywhere, then each region in order sets its
 * `scale` on its particles: a set, or a sphere (centre, radius). The field is named by
 * `field` (default material_scale), so several can coexist.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct region {
  const char *set;
  double centre[3], radius, scale;
} region;

typedef struct cfg {
  const char *field;
  double value;
  csph_list regions;
} cfg;

static const csph_param region_params[] = {
    CSPH_PARAM_STRING("set", region, set, NULL, "The region's particles: a set, or the sphere."),
    CSPH_PARAM_VEC3("centre", region, centre, "[0, 0, 0]", "m", "The sphere's centre."),
    CSPH_PARAM_REAL("radius", region, radius, "0 m", "m", 0, INFINITY,
                    "The sphere's radius (reference positions within it)."),
    CSPH_PARAM_REAL_F("scale", region, scale, NULL, NULL, 0, INFINITY,
                      "The material scale in the region.", CSPH_PF_REQUIRED | CSPH_PF_MIN_OPEN),
    CSPH_PARAM_END,
};

static const csph_param params[] = {
    CSPH_PARAM_STRING("field", cfg, field, "material_scale", "Name of the field it provides."),
    CSPH_PARAM_REAL_F("value", cfg, value, "1", NULL, 0, INFINITY, "The scale outside the regions.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_LIST("regions", cfg, regions, region_params, region,
                    "Regions and their scales, applied in order."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{field}", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Per-particle material scale."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  *out = (void *)config; /* the kernel's config outlives the instance; nothing to own */
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  const cfg *c = st;
  const csph_api *api = ctx->api;
  int rc = CSPH_OK;
  double *scale = csph_field_data(ctx, "{field}", 1, &rc);
  const double *X = csph_field_data(ctx, "X", 0, &rc);
  if (rc != CSPH_OK) return rc;
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  for (csph_index i = 0; i < parts.n_total; i++) scale[i] = c->value;
  const region *r = c->regions.items;
  for (int k = 0; k < c->regions.n; k++) {
    csph_index held = 0;
    if (r[k].set) {
      csph_set set;
      CSPH_TRY(api->set_get(ctx, r[k].set, 0, &set));
      for (csph_index j = 0; j < set.n; j++) scale[set.index[j]] = r[k].scale;
      held = set.n;
    } else if (r[k].radius > 0) {
      for (csph_index i = 0; i < parts.n_total; i++) {
        const double *x = X + 3 * i;
        double d[3] = {x[0] - r[k].centre[0], x[1] - r[k].centre[1], x[2] - r[k].centre[2]};
        if (csph_v3_dot(d, d) <= r[k].radius * r[k].radius) scale[i] = r[k].scale, held++;
      }
    } else {
      return api->error(ctx, CSPH_ERR_INPUT, "regions[%d]: give a set, or a sphere's radius", k);
    }
    if (held == 0)
      return api->error(ctx, CSPH_ERR_INPUT, "regions[%d] holds no particle: check its %s", k,
                        r[k].set ? "set" : "centre and radius");
  }
  return CSPH_OK;
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/material_regions",
    .kind = CSPH_KIND_OTHER,
    .summary = "A per-particle material scale from regions (sets, spheres), for material_scale",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
};

CSPH_PLUGIN(desc)
