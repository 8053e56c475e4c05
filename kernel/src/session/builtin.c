/*
 * The kernel's own scene sections. `time` and `output` are plain parameter tables; `sph`
 * is a built-in plug-in (it has parameters, requires fields and an init hook) that
 * builds the scene's default neighbourhood and, optionally, Shepard volumes.
 */
#include <math.h>
#include <stddef.h>

#include "session/session.h"

const csph_param csk_time_params[] = {
    {"end", CSPH_P_REAL, offsetof(csk_time_cfg, end), "0 s", "s", 0, INFINITY, NULL,
     "Simulated time to reach; 0 runs no step (geometry-only scenes)."},
    {"dt", CSPH_P_REAL, offsetof(csk_time_cfg, dt), "0 s", "s", 0, INFINITY, NULL,
     "Finest time step. 0 takes the smallest step the plug-ins ask for; a value above a "
     "plug-in's stability limit is refused."},
    {"check_every", CSPH_P_INT, offsetof(csk_time_cfg, check_every), "100", NULL, 1, 1e12, NULL,
     "Steps between scans of the changing fields for NaN or infinity (they are also "
     "scanned before every output)."},
    {NULL},
};

const csph_param csk_output_params[] = {
    {"dir", CSPH_P_STRING, offsetof(csk_output_cfg, dir), NULL, NULL, 0, 0, NULL,
     "Output folder (created). Default out/<scene>; --out overrides it."},
    {"every", CSPH_P_REAL, offsetof(csk_output_cfg, every), "0 s", "s", 0, INFINITY, NULL,
     "Interval between field outputs; 0 writes the first and the last state only."},
    {"series_every", CSPH_P_REAL, offsetof(csk_output_cfg, series_every), "0 s", "s", 0, INFINITY,
     NULL, "Interval between rows of series.csv (globals and probes); 0 uses `every`."},
    {"fields", CSPH_P_STRINGS, offsetof(csk_output_cfg, fields), NULL, NULL, 0, 0, NULL,
     "Per-particle fields to write; default all allocated ones. Naming an on-demand field "
     "makes its provider fill it."},
    {"compression", CSPH_P_INT, offsetof(csk_output_cfg, compression), "4", NULL, 0, 9, NULL,
     "gzip level of the HDF5 datasets (0: none)."},
    {NULL},
};

static const csph_param sph_params[] = {
    {"kernel", CSPH_P_PLUGIN, offsetof(csk_sph_cfg, kernel), "wendland_c2", NULL, 0, 0, "kernels/",
     "Smoothing kernel plug-in (under kernels/)."},
    {"smoothing_length", CSPH_P_REAL, offsetof(csk_sph_cfg, smoothing_length), NULL, "m", 0,
     INFINITY, NULL, "Fixed smoothing length h; the support radius is the kernel's multiple of h.",
     CSPH_PF_MIN_OPEN},
    {"support_radius", CSPH_P_REAL, offsetof(csk_sph_cfg, support_radius), NULL, "m", 0, INFINITY,
     NULL, "Fixed support radius (the thesis' \"kernel size\").", CSPH_PF_MIN_OPEN},
    {"neighbours", CSPH_P_INT, offsetof(csk_sph_cfg, neighbours), NULL, NULL, 1, 10000, NULL,
     "Target neighbour count: each particle's support encloses about this many particles."},
    {"volumes", CSPH_P_CHOICE, offsetof(csk_sph_cfg, volumes), "geometry", NULL, 0, 0,
     "geometry|shepard",
     "Reference volumes: as the geometry gives them, or Shepard V_i = 1/sum_j W_ij."},
    {"surfaces", CSPH_P_CHOICE, offsetof(csk_sph_cfg, surfaces), "geometry", NULL, 0, 0,
     "geometry|indicator",
     "Surface normals and areas: exact ones from the geometry where it has them, or always "
     "the SPH indicator-gradient estimate."},
    {"ill_conditioned", CSPH_P_CHOICE, offsetof(csk_sph_cfg, ill_conditioned), "error", NULL, 0, 0,
     "error|uncorrected",
     "What to do where the gradient correction K_i is singular or ill-conditioned: stop, or "
     "keep the plain kernel gradient there (with a warning)."},
    {"min_neighbours", CSPH_P_INT, offsetof(csk_sph_cfg, min_neighbours),
     CSK_XSTR(CSK_MIN_NEIGHBOURS), NULL, 0, 1000, NULL,
     "Fewer neighbours than this makes K_i ill-conditioned."},
    {"max_condition", CSPH_P_REAL, offsetof(csk_sph_cfg, max_condition),
     CSK_XSTR(CSK_MAX_CONDITION), NULL, 1, INFINITY, NULL,
     "A 1-norm condition number of K_i above this makes it ill-conditioned (sound clouds stay "
     "below a few hundred)."},
    {"surface_sets", CSPH_P_STRINGS, offsetof(csk_sph_cfg, surface_sets), NULL, NULL, 0, 0, NULL,
     "Sets given normals and areas at the start (written to the output), estimated where "
     "the geometry has none; otherwise surfaces are made when a plug-in asks."},
    {NULL},
};

static const csph_field_spec sph_requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {NULL},
};

static int sph_create(csph_ctx *ctx, const void *config, void **state) {
  const csk_sph_cfg *c = config;
  int given = (c->smoothing_length > 0) + (c->support_radius > 0) + (c->neighbours > 0);
  if (given != 1)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "give exactly one of smoothing_length, support_radius or neighbours "
                           "(found %d)",
                           given);
  *state = NULL;
  return CSPH_OK;
}

static int sph_init(csph_ctx *ctx, void *state) {
  CSK_UNUSED(state);
  csk_inst *in = csk_inst_of(ctx);
  csph_session *s = in->s;
  const csk_sph_cfg *c = in->config;
  csk_nbr *nb;
  CSPH_TRY(csk_sph_neighbours(s, in, NULL, &nb));
  csk_field *V = csk_reg_find(&s->reg, "volume");
  if (s->volumes_shepard && V && V->data) {
    CSPH_TRY(csk_sph_shepard(nb, V->data, &s->err));
    ctx->api->log(ctx, CSPH_LOG_INFO,
                  c->volumes == CSK_VOLUMES_SHEPARD
                      ? "reference volumes replaced by Shepard volumes"
                      : "the geometry gives no volumes: Shepard volumes V_i = 1/sum_j W_ij");
  }
  for (int k = 0; k < c->surface_sets.n; k++) {
    csph_set set;
    CSPH_TRY(ctx->api->set_get(ctx, c->surface_sets.v[k], CSPH_SET_SURFACE, &set));
  }
  return CSPH_OK;
}

const csph_plugin csk_builtin_sph = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "kernel/sph",
    .kind = CSPH_KIND_OTHER,
    .summary = "The scene's SPH discretisation: kernel, smoothing length, neighbour lists, "
               "volumes and surfaces",
    .version = CARDIOSPH_VERSION,
    .config_size = sizeof(csk_sph_cfg),
    .params = sph_params,
    .requires = sph_requires,
    .create = sph_create,
    .init = sph_init,
};
