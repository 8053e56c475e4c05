/*
 * The kernel's own scene sections. `time` and `output` are plain parameter tables; `sph`
 * is a built-in plug-in (it has parameters, requires fields and an init hook) that
 * builds the scene's default neighbourhood and, optionally, Shepard volumes.
 */
#include <math.h>
#include <stddef.h>

#include "cardiosph/plugin_util.h"
#include "session/session.h"

const csph_param csk_time_params[] = {
    CSPH_PARAM_REAL("end", csk_time_cfg, end, "0 s", "s", 0, INFINITY,
                    "Simulated time to reach; 0 runs no step (geometry-only scenes)."),
    CSPH_PARAM_REAL(
        "dt", csk_time_cfg, dt, "0 s", "s", 0, INFINITY,
        "Finest time step. 0 takes the smallest step the plug-ins ask for; a value above a "
        "plug-in's stability limit is refused."),
    CSPH_PARAM_INT("check_every", csk_time_cfg, check_every, "100", 1, 1e12,
                   "Steps between scans of the changing fields for NaN or infinity (they are also "
                   "scanned before every output)."),
    {NULL},
};

const csph_param csk_output_params[] = {
    CSPH_PARAM_STRING("dir", csk_output_cfg, dir, NULL,
                      "Output folder (created). Default out/<scene>; --out overrides it."),
    CSPH_PARAM_REAL("every", csk_output_cfg, every, "0 s", "s", 0, INFINITY,
                    "Interval between field outputs; 0 writes the first and the last state only."),
    CSPH_PARAM_REAL("series_every", csk_output_cfg, series_every, "0 s", "s", 0, INFINITY,
                    "Interval between rows of series.csv (globals and probes); 0 uses `every`."),
    CSPH_PARAM_STRINGS(
        "fields", csk_output_cfg, fields, NULL,
        "Per-particle fields to write; default all allocated ones. Naming an on-demand field "
        "makes its provider fill it."),
    CSPH_PARAM_INT("compression", csk_output_cfg, compression, "4", 0, 9,
                   "gzip level of the HDF5 datasets (0: none)."),
    {NULL},
};

static const csph_param sph_params[] = {
    CSPH_PARAM_PLUGIN("kernel", csk_sph_cfg, kernel, "wendland_c2", "kernels/",
                      "Smoothing kernel plug-in (under kernels/)."),
    CSPH_PARAM_REAL_F("smoothing_length", csk_sph_cfg, smoothing_length, NULL, "m", 0, INFINITY,
                      "Fixed smoothing length h; the support radius is the kernel's multiple of h.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("support_radius", csk_sph_cfg, support_radius, NULL, "m", 0, INFINITY,
                      "Fixed support radius (the thesis' \"kernel size\").", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_INT(
        "neighbours", csk_sph_cfg, neighbours, NULL, 1, 10000,
        "Target neighbour count: each particle's support encloses about this many particles."),
    CSPH_PARAM_CHOICE(
        "volumes", csk_sph_cfg, volumes, "geometry", "geometry|shepard",
        "Reference volumes: as the geometry gives them, or Shepard V_i = 1/sum_j W_ij."),
    CSPH_PARAM_CHOICE(
        "surfaces", csk_sph_cfg, surfaces, "geometry", "geometry|indicator",
        "Surface normals and areas: exact ones from the geometry where it has them, or always "
        "the SPH indicator-gradient estimate."),
    CSPH_PARAM_CHOICE(
        "ill_conditioned", csk_sph_cfg, ill_conditioned, "error", "error|uncorrected",
        "What to do where the gradient correction K_i is singular or ill-conditioned: stop, or "
        "keep the plain kernel gradient there (with a warning)."),
    CSPH_PARAM_INT("min_neighbours", csk_sph_cfg, min_neighbours, CSK_XSTR(CSK_MIN_NEIGHBOURS), 0,
                   1000, "Fewer neighbours than this makes K_i ill-conditioned."),
    CSPH_PARAM_REAL(
        "max_condition", csk_sph_cfg, max_condition, CSK_XSTR(CSK_MAX_CONDITION), NULL, 1, INFINITY,
        "A 1-norm condition number of K_i above this makes it ill-conditioned (sound clouds stay "
        "below a few hundred)."),
    CSPH_PARAM_STRINGS(
        "surface_sets", csk_sph_cfg, surface_sets, NULL,
        "Sets given normals and areas at the start (written to the output), estimated where "
        "the geometry has none; otherwise surfaces are made when a plug-in asks."),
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
