/*
 * ep/mitchell_schaeffer: monodomain Mitchell-Schaeffer electrophysiology with an SPH
 * diffusion operator of plugins/common/diffusion.h assembled once, conductivity regions (scar, grey
 * zone), stimulus protocols, and activation / repolarisation tracking.
 *
 * Activation: the first upward crossing of v_threshold since the particle last repolarised,
 * its time interpolated linearly inside the step; repolarisation: the next downward
 * crossing; APD: their difference. A re-activation is an activation of a particle that had
 * already activated since the latest stimulus pulse began (a wave that comes back before the
 * next beat: re-entry).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ms.h"

/* The entries that place a zone (shared by the regions and the stimuli); `set_doc` names what
   the tag set is for. */
#define ZONE_PARAMS(set_doc)                                                                       \
  CSPH_PARAM_CHOICE(                                                                               \
      "shape", ms_zone, shape, "set", "set|sphere|box|apex",                                       \
      "set: the tag set `set`; sphere: `centre`, `radius`; box: `min`, `max`; apex: "              \
      "the particles within `radius` of the one furthest along -`axis`."),                         \
      CSPH_PARAM_STRING("set", ms_zone, set, NULL, set_doc),                                       \
      CSPH_PARAM_VEC3("centre", ms_zone, centre, "[0, 0, 0]", "m", "Centre of the sphere."),       \
      CSPH_PARAM_REAL("radius", ms_zone, radius, "0 m", "m", 0, INFINITY,                          \
                      "Radius of the sphere (shapes sphere and apex)."),                           \
      CSPH_PARAM_VEC3("min", ms_zone, lo, "[0, 0, 0]", "m", "Box: lower corner."),                 \
      CSPH_PARAM_VEC3("max", ms_zone, hi, "[0, 0, 0]", "m", "Box: upper corner."),                 \
      CSPH_PARAM_VEC3("axis", ms_zone, axis, "[0, 0, 1]", NULL,                                    \
                      "Apex: the long axis, pointing from the apex to the base.")

static const csph_param region_params[] = {
    ZONE_PARAMS("Tag set of the region (shape: set)."),
    CSPH_PARAM_REAL_F(
        "scale", ms_zone, scale, NULL, NULL, 0, 1e6,
        "Conductivity factor inside the region (0: a scar that conducts nothing). A later region "
        "overrides an earlier one where they overlap.",
        CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL_F(
        "tau_close_scale", ms_zone, tau_close_scale, "1", NULL, 0, 100,
        "Factor on tau_close inside the region: remodelled tissue's shorter (below 1) or longer "
        "action potential.",
        CSPH_PF_MIN_OPEN),
    {NULL},
};

static const csph_param stimulus_params[] = {
    ZONE_PARAMS("Tag set stimulated (shape: set)."),
    CSPH_PARAM_REAL("amplitude", ms_zone, amplitude, "5 1/ms", "1/s", 0, INFINITY,
                    "Stimulus current J_stim (dimensionless potential per time)."),
    CSPH_PARAM_REAL_F("duration", ms_zone, duration, "2 ms", "s", 0, INFINITY, "Pulse length.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("start", ms_zone, start, "0 s", "s", 0, INFINITY, "Start of the first pulse."),
    CSPH_PARAM_BOOL("repeat", ms_zone, repeat, "true",
                    "Repeat the pulse every cycle_length (when that is above 0)."),
    {NULL},
};

static const csph_param params[] = {
    CSPH_PARAM_REAL_F("tau_in", ms_cfg, tau_in, "0.3 ms", "s", 0, INFINITY,
                      "Time constant of the inward (depolarising) current.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("tau_out", ms_cfg, tau_out, "6 ms", "s", 0, INFINITY,
                      "Time constant of the outward (repolarising) current.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("tau_open", ms_cfg, tau_open, "120 ms", "s", 0, INFINITY,
                      "Time constant of the gate's recovery (v < v_gate).", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F("tau_close", ms_cfg, tau_close, "150 ms", "s", 0, INFINITY,
                      "Time constant of the gate's closing (v >= v_gate); sets the APD.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("v_gate", ms_cfg, v_gate, "0.13", NULL, 0, 1,
                    "Potential at which the gate switches."),
    CSPH_PARAM_REAL_F("v_threshold", ms_cfg, v_threshold, "0.5", NULL, 0, 1,
                      "Activation threshold: activation and repolarisation are crossings of it.",
                      CSPH_PF_MIN_OPEN | CSPH_PF_MAX_OPEN),
    CSPH_PARAM_REAL(
        "d_f", ms_cfg, d_f, "3e-4 m^2/s", "m^2/s", 0, INFINITY,
        "Diffusivity along the fibre (gives about 0.6 m/s along and 0.25 m/s across the fibres "
        "with ar = 0.16)."),
    CSPH_PARAM_REAL_F(
        "ar", ms_cfg, ar, "0.16", NULL, 0, 1,
        "Anisotropy ratio: transverse over fibre diffusivity (1: isotropic, needs no fibres).",
        CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE(
        "operator", ms_cfg, op, "pair", "pair|hessian",
        "Discrete div(D grad v): pair (Espanol-Revenga; any kernel) or hessian (the thesis' "
        "Hessian form; a kernel with second derivatives). Both conserve sum V v."),
    CSPH_PARAM_CHOICE(
        "correction", ms_cfg, correct, "tensor", "none|tensor|weights|positive|entropic",
        "none: the kernel's analytic weights (a lattice keeps an error of a few percent whatever "
        "the resolution); tensor: each particle's kernel moments corrected, exact for quadratic "
        "fields on lattices away from the surface; weights: also the least change of the "
        "symmetric pair weights that makes them exact for quadratic fields on any cloud (a "
        "global solve at the start); positive: each particle's own row replaced, where one "
        "exists, by non-negative weights exact for quadratic fields (a minimal positive stencil, "
        "by non-negative least squares: a maximum principle on any cloud; rows not symmetric); "
        "surface rows exact for the quadratics that meet the no-flux condition; a row with no "
        "such stencil among its neighbours looks further (widen); one with none at all keeps "
        "its non-negative weights (counted: ep.operator_infeasible_rows); "
        "region interfaces keep their tensor-corrected weights; entropic: the same "
        "conditions met by the positive weights nearest the kernel's own (an entropic "
        "projection: dense, smooth weights instead of a sparse stencil)."),
    CSPH_PARAM_REAL(
        "widen", ms_cfg, widen, "2", NULL, 1, 4,
        "Corrections positive and entropic: an interior row (further than its support from the "
        "wall, where the geometry knows it) without a positive stencil among its neighbours "
        "takes the first minimal one found among the particles within 1.25, 1.5, ... up to "
        "widen times its support (the nearest 256; counted: ep.operator_widened_rows); below "
        "1.25: never. Irregular clouds (a random fill, a cloud from a file) have such rows "
        "inside."),
    CSPH_PARAM_CHOICE(
        "scheme", ms_cfg, scheme, "auto", "auto|split|euler|imex",
        "split: diffusion by forward Euler, then the reaction and stimulus sub-stepped below the "
        "reaction's limit, the gate by Rush-Larsen (the step is limited by diffusion only); "
        "euler: forward Euler for v and w at one step (the thesis); imex: as split, but the "
        "stiffest pairs (a close pair of an irregular cloud) diffuse by backward Euler "
        "(BiCGSTAB, warm-started), so that the step is set by the typical particle's rate: the "
        "largest positive weights of each row whose sum of |weights| exceeds the median row's; "
        "auto: imex where that allows a step 8 times split's, split elsewhere (the choice: "
        "ep.implicit_diffusion)."),
    CSPH_PARAM_CHOICE(
        "splitting", ms_cfg, splitting, "lie", "lie|strang",
        "split and imex: how the diffusion and the reaction share a step. lie: the diffusion "
        "over the step, then the reaction over it (first order; the fronts lag with the "
        "step); strang: the reaction over half the step on each side of the diffusion, for the "
        "same one operator application a step (its step error is a third of lie's on the "
        "random-cloud slab, docs/VERIFICATION.md). euler ignores it."),
    CSPH_PARAM_REAL_F(
        "cfl", ms_cfg, cfl, "0.5", NULL, 0, 1,
        "Stable step = cfl * the smallest limit (diffusion, of its explicit part with imex; "
        "reaction with euler). A fixed step above it is refused.",
        CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL_F(
        "implicit_tolerance", ms_cfg, implicit_tolerance, "1e-5", NULL, 0, 1,
        "imex: the implicit diffusion's solve stops at |residual|_2 <= this (in v, over all "
        "particles; so every particle's residual is below it).",
        CSPH_PF_MIN_OPEN),
    CSPH_PARAM_INT("implicit_max_iterations", ms_cfg, implicit_max_iterations, "200", 1, 1e6,
                   "imex: BiCGSTAB iterations allowed per step; more stops the run."),
    CSPH_PARAM_PLUGIN(
        "kernel", ms_cfg, kernel, NULL, "kernels/",
        "Kernel of the diffusion operator (the thesis: mueller_viscosity); default the sph "
        "section's."),
    CSPH_PARAM_REAL(
        "support_radius", ms_cfg, support_radius, "0 m", "m", 0, INFINITY,
        "Support radius of the operator (the thesis' kernel size, 3 mm); 0: the sph section's."),
    CSPH_PARAM_INT("neighbours", ms_cfg, neighbours, "0", 0, 10000,
                   "Target neighbour count of the operator instead of a support radius; 0: the sph "
                   "section's."),
    CSPH_PARAM_CHOICE(
        "interface_mean", ms_cfg, interface_mean, "harmonic", "harmonic|arithmetic",
        "How two particles' conductivity scales combine in their pair: harmonic (series "
        "resistances: the weaker side dominates) or arithmetic (as the thesis' D_i form couples "
        "a slow zone to healthy tissue); a zero scale always insulates."),
    CSPH_PARAM_LIST("regions", ms_cfg, regions, region_params, ms_zone,
                    "Conductivity regions (scar, grey zone), applied in order."),
    CSPH_PARAM_LIST("stimuli", ms_cfg, stimuli, stimulus_params, ms_zone,
                    "Stimulus regions with their pulses."),
    CSPH_PARAM_REAL(
        "cycle_length", ms_cfg, cycle_length, "0 s", "s", 0, INFINITY,
        "Basic cycle length of repeated beats (0.8 s: 75 bpm); 0: one pulse per stimulus."),
    CSPH_PARAM_REAL("v_rest", ms_cfg, v_rest, "-80 mV", "V", -INFINITY, INFINITY,
                    "Transmembrane potential at v = 0 (for V_m)."),
    CSPH_PARAM_REAL("v_peak", ms_cfg, v_peak, "20 mV", "V", -INFINITY, INFINITY,
                    "Transmembrane potential at v = 1 (for V_m)."),
    CSPH_PARAM_REAL("v0", ms_cfg, v0, "0", NULL, 0, 1,
                    "Initial v (a provider of v_initial overrides it)."),
    CSPH_PARAM_REAL("w0", ms_cfg, w0, "1", NULL, 0, 1, "Initial gate w (1: rest)."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"ep_v", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Dimensionless potential v in [0, 1]."},
    {"ep_w", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Gate variable w."},
    {"V_m", CSPH_SCALAR, CSPH_PER_PARTICLE, "V",
     "Transmembrane potential v_rest + v (v_peak - v_rest).", CSPH_FF_OPTIONAL},
    {"activation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "Time of the latest activation; -1 before the first."},
    {"repolarisation_time", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "Time of the latest repolarisation; -1 before the first."},
    {"apd", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "Latest action potential duration (repolarisation - activation); 0 before the first."},
    {"activations", CSPH_INT32, CSPH_PER_PARTICLE, NULL, "Number of activations so far."},
    {"diffusion", CSPH_SCALAR, CSPH_PER_PARTICLE, "1/s",
     "div(D grad v) of the latest step: at its start (split, euler; with imex, the explicit "
     "part at the start and the stiff pairs at the end); at init, of the initial v.",
     CSPH_FF_OPTIONAL},
    {"conductivity_scale", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Conductivity factor of the regions (1 outside them).", CSPH_FF_OPTIONAL},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction (needed unless ar = 1).",
     CSPH_FF_OPTIONAL},
    {"v_initial", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Initial potential from another plug-in (a restart, a test), in place of v0.",
     CSPH_FF_OPTIONAL},
    {"wall_distance", CSPH_SCALAR, CSPH_PER_PARTICLE, "m",
     "Distance to the body's nearest surface point, from a geometry that knows its surface: "
     "correction positive and entropic impose the no-flux condition there, not at the "
     "particle.",
     CSPH_FF_OPTIONAL | CSPH_FF_WANTED},
    {"wall_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Outward unit normal at that point (with wall_distance).", CSPH_FF_OPTIONAL | CSPH_FF_WANTED},
    {NULL},
};

/* A stimulus or region resolved to particles. */
typedef struct zone {
  const ms_zone *z;
  csph_index n;
  csph_index *idx;
} zone;

typedef struct state {
  csph_ctx *ctx;
  ms_cfg c;
  csph_index n;
  const double *X, *V, *fibre;
  double *v, *w, *vm, *t_act, *t_rep, *apd, *diff, *scale_field;
  int32_t *count;
  double *lv, *v_old, *t_first, *apd_first; /* owned work and statistics */
  double *jstim;     /* stimulus current of the step per particle (1/s); NULL without stimuli */
  double *scale;     /* owned unless it is the field */
  double *tau_close; /* per particle, only when a region changes it; NULL: c.tau_close */
  diff_matrix m;
  zone *stim;
  int n_stim;
  double dt_diffusion, dt_reaction;
  int imex;             /* the scheme in use is imex (chosen, or by auto) */
  diff_stiff stiff;     /* imex: the stiff pairs, split off m (which keeps the rest) */
  double dt_full;       /* imex: the whole operator's explicit limit, for the report */
  double *b;            /* imex: v after the explicit rest (all rows); on the stiff rows: */
  double *inc, *bs, *u; /* the latest increment (the warm start), b, the solution, */
  double *work;         /* and BiCGSTAB's work */
  int64_t solves, solve_iterations;
  int solve_iterations_max;
  double solve_seconds;
  csph_index components; /* the operator's connected parts (diff_structure) */
  double weakest;        /* and its weakest row, relative to the mean */
  int64_t reactivations;
  double first_reactivation;
  double last_pulse;    /* start of the latest pulse so far; -INFINITY before the first */
  double op_seconds;    /* wall time in the operator's application, for the bandwidth */
  double setup_seconds; /* wall time of the operator's assembly and its structure check */
  int64_t op_applies;
} state;

static void *alloc_n(csph_index n, size_t size) { return calloc((size_t)(n ? n : 1), size); }

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->ctx = ctx;
  s->c = *(const ms_cfg *)config;
  s->first_reactivation = -1;
  s->last_pulse = -INFINITY;
  const ms_cfg *c = &s->c;
  if (c->support_radius > 0 && c->neighbours > 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "give support_radius or neighbours, not both");
  const csph_list *lists[2] = {&c->regions, &c->stimuli};
  for (int l = 0; l < 2; l++) {
    const ms_zone *z = lists[l]->items;
    const char *what = l ? "stimuli" : "regions";
    for (int k = 0; k < lists[l]->n; k++) {
      if (z[k].shape == MS_SET && z[k].set == NULL)
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s[%d]: shape set needs `set`", what, k);
      if ((z[k].shape == MS_SPHERE || z[k].shape == MS_APEX) && !(z[k].radius > 0))
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s[%d]: shape %s needs a radius above 0", what,
                               k, z[k].shape == MS_APEX ? "apex" : "sphere");
      if (z[k].shape == MS_BOX)
        for (int q = 0; q < 3; q++)
          if (!(z[k].lo[q] < z[k].hi[q]))
            return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s[%d]: box min must be below max", what,
                                   k);
      if (z[k].shape == MS_APEX && z[k].axis[0] == 0 && z[k].axis[1] == 0 && z[k].axis[2] == 0)
        return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s[%d]: the apex axis is zero", what, k);
    }
  }
  return CSPH_OK;
}

/* The particles of a zone, as a sorted index list (malloc'ed into *idx). */
static int zone_resolve(state *s, const ms_zone *z, const char *what, int k, csph_index *n_out,
                        csph_index **idx) {
  csph_ctx *ctx = s->ctx;
  const double *X = s->X;
  *idx = malloc(sizeof **idx * (size_t)(s->n ? s->n : 1));
  if (*idx == NULL) return CSPH_ERR_NOMEM;
  csph_index n = 0;
  if (z->shape == MS_SET) {
    csph_set set;
    int rc = ctx->api->set_get(ctx, z->set, 0, &set);
    if (rc != CSPH_OK) return rc;
    for (csph_index q = 0; q < set.n; q++)
      if (set.index[q] < s->n) (*idx)[n++] = set.index[q];
  } else {
    double centre[3];
    memcpy(centre, z->centre, sizeof centre);
    if (z->shape == MS_APEX) {
      double an = sqrt(z->axis[0] * z->axis[0] + z->axis[1] * z->axis[1] + z->axis[2] * z->axis[2]);
      double best = INFINITY;
      for (csph_index i = 0; i < s->n; i++) {
        double h =
            (X[3 * i] * z->axis[0] + X[3 * i + 1] * z->axis[1] + X[3 * i + 2] * z->axis[2]) / an;
        if (h < best) {
          best = h;
          memcpy(centre, X + 3 * i, sizeof centre);
        }
      }
    }
    for (csph_index i = 0; i < s->n; i++) {
      const double *x = X + 3 * i;
      int in;
      if (z->shape == MS_BOX) {
        in = 1;
        for (int q = 0; q < 3; q++) in &= x[q] >= z->lo[q] && x[q] <= z->hi[q];
      } else {
        double d2 = 0;
        for (int q = 0; q < 3; q++) d2 += (x[q] - centre[q]) * (x[q] - centre[q]);
        in = d2 <= z->radius * z->radius;
      }
      if (in) (*idx)[n++] = i;
    }
  }
  if (n == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s[%d] holds no particle: check its %s", what, k,
                           z->shape == MS_SET ? "set" : "position and size");
  *n_out = n;
  return CSPH_OK;
}

static void write_vm(state *s) {
  if (s->vm == NULL) return;
  double a = s->c.v_rest, b = s->c.v_peak - s->c.v_rest;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) s->vm[i] = a + b * s->v[i];
}

/* The particle's diffusivity tensor D = d_f [ar I + (1 - ar) f (x) f] (xx, yy, zz, xy, yz,
   xz; isotropic without a fibre), before the regions' scales. */
static void d_tensor(const double *f, double d_f, double ar, double t[6]) {
  if (f == NULL) {
    t[0] = t[1] = t[2] = d_f;
    t[3] = t[4] = t[5] = 0;
    return;
  }
  double b = d_f * (1 - ar);
  t[0] = d_f * ar + b * f[0] * f[0];
  t[1] = d_f * ar + b * f[1] * f[1];
  t[2] = d_f * ar + b * f[2] * f[2];
  t[3] = b * f[0] * f[1];
  t[4] = b * f[1] * f[2];
  t[5] = b * f[0] * f[2];
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* The median over the conducting rows (those that exchange anything; a scar's do not) of
   sum_j |a_ij|: the typical particle's diffusion rate (1/s); 0 when none conducts. */
static int median_rate(const diff_matrix *m, double *out) {
  double *sum = alloc_n(m->n, sizeof(double));
  if (sum == NULL) return CSPH_ERR_NOMEM;
  csph_index k = 0;
  for (csph_index i = 0; i < m->n; i++) {
    double r = 0;
    for (int64_t p = m->row[i]; p < m->row[i + 1]; p++) r += fabs(m->a[p]);
    if (r > 0) sum[k++] = r;
  }
  qsort(sum, (size_t)k, sizeof *sum, cmp_double);
  *out = k ? sum[k / 2] : 0;
  free(sum);
  return CSPH_OK;
}

static double wall_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  const ms_cfg *c = &s->c;
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  s->n = parts.n_owned;
  int rc = CSPH_OK;
  s->X = csph_field_data(ctx, "X", 0, &rc);
  s->V = csph_field_data(ctx, "volume", 0, &rc);
  s->fibre = csph_field_data(ctx, "fibre", 0, &rc);
  const double *v_init = csph_field_data(ctx, "v_initial", 0, &rc);
  s->v = csph_field_data(ctx, "ep_v", 1, &rc);
  s->w = csph_field_data(ctx, "ep_w", 1, &rc);
  s->vm = csph_field_data(ctx, "V_m", 1, &rc);
  s->t_act = csph_field_data(ctx, "activation_time", 1, &rc);
  s->t_rep = csph_field_data(ctx, "repolarisation_time", 1, &rc);
  s->apd = csph_field_data(ctx, "apd", 1, &rc);
  s->diff = csph_field_data(ctx, "diffusion", 1, &rc);
  s->scale_field = csph_field_data(ctx, "conductivity_scale", 1, &rc);
  csph_view cv;
  rc = rc ? rc : api->field(ctx, "activations", CSPH_READ | CSPH_WRITE, &cv);
  if (rc != CSPH_OK) return rc;
  s->count = cv.data;
  if (c->ar < 1 && s->fibre == NULL)
    return api->error(ctx, CSPH_ERR_INPUT,
                      "anisotropic conduction (ar = %g) needs fibres: add a fibre rule, or set "
                      "ar: 1 for isotropic conduction",
                      c->ar);

  s->v_old = alloc_n(s->n, sizeof(double));
  s->t_first = alloc_n(s->n, sizeof(double));
  s->apd_first = alloc_n(s->n, sizeof(double));
  if (s->diff == NULL) s->lv = alloc_n(s->n, sizeof(double));
  if (!s->v_old || !s->t_first || !s->apd_first || (s->diff == NULL && !s->lv))
    return CSPH_ERR_NOMEM;
  if (s->diff) s->lv = s->diff;
  for (csph_index i = 0; i < s->n; i++) {
    s->v[i] = v_init ? v_init[i] : c->v0;
    s->w[i] = c->w0;
    s->t_act[i] = s->t_rep[i] = s->t_first[i] = -1;
    s->apd[i] = s->apd_first[i] = 0;
    s->count[i] = 0;
  }
  write_vm(s);

  /* Conductivity scales: only when a region exists or someone asked for the field. */
  const ms_zone *regions = c->regions.items;
  if (c->regions.n > 0 || s->scale_field) {
    s->scale = s->scale_field ? s->scale_field : alloc_n(s->n, sizeof(double));
    if (s->scale == NULL) return CSPH_ERR_NOMEM;
    for (csph_index i = 0; i < s->n; i++) s->scale[i] = 1;
    for (int k = 0; k < c->regions.n; k++) {
      csph_index nz, *idx;
      rc = zone_resolve(s, &regions[k], "regions", k, &nz, &idx);
      if (rc == CSPH_OK) {
        for (csph_index q = 0; q < nz; q++) s->scale[idx[q]] = regions[k].scale;
        if (regions[k].tau_close_scale != 1 && s->tau_close == NULL) {
          s->tau_close = alloc_n(s->n, sizeof(double));
          if (s->tau_close == NULL) rc = CSPH_ERR_NOMEM;
          for (csph_index i = 0; s->tau_close && i < s->n; i++) s->tau_close[i] = c->tau_close;
        }
        for (csph_index q = 0; s->tau_close && q < nz; q++)
          s->tau_close[idx[q]] = c->tau_close * regions[k].tau_close_scale;
        api->log(ctx, CSPH_LOG_INFO, "region %d: %lld particles, conductivity x %g, tau_close x %g",
                 k, (long long)nz, regions[k].scale, regions[k].tau_close_scale);
      }
      free(idx);
      if (rc != CSPH_OK) return rc;
    }
  }
  const ms_zone *stimuli = c->stimuli.items;
  s->stim = calloc((size_t)(c->stimuli.n ? c->stimuli.n : 1), sizeof *s->stim);
  if (s->stim == NULL) return CSPH_ERR_NOMEM;
  double j_max = 0;
  if (c->stimuli.n > 0) {
    s->jstim = alloc_n(s->n, sizeof(double));
    if (s->jstim == NULL) return CSPH_ERR_NOMEM;
  }
  for (int k = 0; k < c->stimuli.n; k++) {
    s->stim[k].z = &stimuli[k];
    s->n_stim = k + 1;
    CSPH_TRY(zone_resolve(s, &stimuli[k], "stimuli", k, &s->stim[k].n, &s->stim[k].idx));
    j_max += stimuli[k].amplitude; /* overlapping stimuli add up */
  }

  /* The operator, assembled once. */
  csph_nbr_request req = {c->kernel, c->support_radius, (int)c->neighbours};
  const csph_neighbours *nb;
  int own = c->kernel || c->support_radius > 0 || c->neighbours > 0;
  CSPH_TRY(api->neighbours(ctx, own ? &req : NULL, &nb));
  if (c->op == DIFF_HESSIAN && nb->d2wdr2 == NULL)
    return api->error(ctx, CSPH_ERR_INPUT,
                      "operator hessian needs a kernel with second derivatives; kernel %s has "
                      "none (use operator: pair, or another kernel)",
                      nb->kernel);
  csph_index bad = -1;
  double t_setup = wall_seconds();
  diff_wall wall = {csph_field_data(ctx, "wall_distance", 0, &rc),
                    csph_field_data(ctx, "wall_normal", 0, &rc)};
  if (rc != CSPH_OK) return rc;
  double *D = malloc(sizeof *D * 6 * (size_t)(nb->n ? nb->n : 1)); /* until assembled */
  if (D == NULL) return CSPH_ERR_NOMEM;
  const double *fibre = c->ar < 1 ? s->fibre : NULL;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++)
    d_tensor(fibre ? fibre + 3 * i : NULL, c->d_f, c->ar, D + 6 * i);
  rc = diff_assemble(&s->m, c->op, c->correct, nb, s->X, s->V, D, s->scale,
                     wall.distance && wall.normal ? &wall : NULL,
                     c->interface_mean == MS_ARITHMETIC, c->widen, &bad);
  free(D);
  if (rc == CSPH_ERR_INPUT)
    return api->fail_at(ctx, CSPH_ERR_INPUT, bad,
                        "a larger support_radius or neighbours, or remove the stray point from "
                        "the cloud",
                        "particle is isolated: no neighbour within the operator's support");
  if (rc != CSPH_OK) return rc;
  CSPH_TRY(diff_structure(&s->m, s->scale, &s->components, &s->weakest));
  s->setup_seconds = wall_seconds() - t_setup;
  if (s->components > 1)
    api->log(ctx, CSPH_LOG_WARN,
             "the operator splits the tissue into %lld parts that exchange no current: a front "
             "cannot cross between them (a larger support_radius joins them)",
             (long long)s->components);
  s->dt_diffusion = s->m.gersh > 0 ? 1.0 / s->m.gersh : INFINITY;
  s->dt_full = s->dt_diffusion;
  double median;
  CSPH_TRY(median_rate(&s->m, &median));
  /* The explicit limit that imex would leave: every row at most MS_STIFF_ROW medians. */
  double row_limit = MS_STIFF_ROW * median;
  int gain = row_limit > 0 && s->m.gersh > MS_AUTO_RATIO * row_limit;
  s->imex = row_limit > 0 && (c->scheme == MS_IMEX || (c->scheme == MS_AUTO && gain));
  if (c->scheme == MS_IMEX && !s->imex)
    api->log(ctx, CSPH_LOG_WARN, "scheme imex: no row conducts, so the scheme is split");
  /* The reaction's stiffest rate |df/dv| = w (3 v^2 - 2 v) / tau_in + 1 / tau_out grows with
     v: up to 1 without stimulus, up to the plateau v_s^2 (v_s - 1) = J tau_in where the
     strongest stimulus holds a cell that no neighbour drains. */
  double v_s = 1, jt = j_max * c->tau_in;
  if (jt > 0) { /* Newton on g(v) = v^2 (v - 1) - jt from above: g is convex for v > 1/3 */
    v_s = 1 + cbrt(jt) + jt;
    for (int it = 0; it < 100; it++) {
      double step = (v_s * v_s * (v_s - 1) - jt) / (3 * v_s * v_s - 2 * v_s);
      v_s -= step;
      if (fabs(step) < 1e-12 * v_s) break;
    }
  }
  s->dt_reaction = 2.0 / ((3 * v_s * v_s - 2 * v_s) / c->tau_in + 1.0 / c->tau_out);
  api->log(ctx, CSPH_LOG_INFO,
           "operator %s, kernel %s: %lld pairs (%.1f per particle, %.1f%% negative weights, "
           "%lld of %lld particles moment-corrected, %lld constrained in %d iterations to %.1e, "
           "%lld positive rows (%lld at the surface, %lld widened), %lld without one; %lld "
           "connected part%s, "
           "weakest row %.2f of the mean); limits: diffusion %.4g ms, reaction %.4g ms%s; "
           "diffusion %s",
           c->op == DIFF_HESSIAN ? "hessian" : "pair", nb->kernel, (long long)s->m.row[s->n],
           nb->mean_count,
           s->m.row[s->n] ? 100.0 * (double)s->m.negative / (double)s->m.row[s->n] : 0.0,
           (long long)s->m.corrected, (long long)s->n, (long long)s->m.constrained,
           s->m.cg_iterations, s->m.cg_residual, (long long)s->m.positive, (long long)s->m.boundary,
           (long long)s->m.widened, (long long)s->m.infeasible, (long long)s->components,
           s->components == 1 ? "" : "s", s->weakest, 1e3 * s->dt_full, 1e3 * s->dt_reaction,
           c->scheme == MS_EULER ? "" : " (sub-stepped)", s->imex ? "imex" : "explicit");
  diff_apply(&s->m, s->v, s->lv); /* with the whole operator, before imex splits it */
  if (s->imex) {
    CSPH_TRY(diff_split_stiff(&s->m, row_limit, &s->stiff));
    s->dt_diffusion = s->m.gersh > 0 ? 1.0 / s->m.gersh : INFINITY;
    csph_index ns = s->stiff.n;
    s->b = alloc_n(s->n, sizeof(double));
    s->inc = alloc_n(ns, sizeof(double));
    s->bs = alloc_n(ns, sizeof(double));
    s->u = alloc_n(ns, sizeof(double));
    s->work = alloc_n(ns, 9 * sizeof(double));
    if (!s->b || !s->inc || !s->bs || !s->u || !s->work) return CSPH_ERR_NOMEM;
    api->log(ctx, CSPH_LOG_INFO,
             "imex: %lld stiff pairs (%.2f%%, on %lld particles) by backward Euler; the explicit "
             "rest's limit %.4g ms",
             (long long)s->stiff.pairs,
             s->m.row[s->n] ? 100.0 * (double)s->stiff.pairs / (double)s->m.row[s->n] : 0.0,
             (long long)s->stiff.n, 1e3 * s->dt_diffusion);
  }
  /* the steps read only the weights that act: positive rows use a few of their neighbours,
     and imex zeroed the stiff pairs */
  CSPH_TRY(diff_compact(&s->m));
  return CSPH_OK;
}

/* The largest step allowed: the explicit limits that apply (with imex, the explicit part's
   diffusion limit). */
static double limit(const state *s) {
  double d = s->dt_diffusion;
  if (s->c.scheme == MS_EULER && s->dt_reaction < d) d = s->dt_reaction;
  return d;
}

static int stable_dt(csph_ctx *ctx, void *st, double *dt) {
  state *s = st;
  *dt = s->c.cfl * limit(s);
  if (!CSPH_API_HAS(ctx->api, step_limit)) return CSPH_OK;
  int reaction = s->c.scheme == MS_EULER && s->dt_reaction < s->dt_diffusion;
  return ctx->api->step_limit(ctx, *dt,
                              reaction  ? "reaction"
                              : s->imex ? "diffusion (imex: its explicit part)"
                                        : "diffusion");
}

/* Overlap of [a, b] with [c, d]. */
static double overlap(double a, double b, double c, double d) {
  double lo = a > c ? a : c, hi = b < d ? b : d;
  return hi > lo ? hi - lo : 0;
}

/* The stimulus current of each particle over [t, t + dt]: each pulse's exact overlap with
   the step, so that the delivered charge does not depend on the step. Tracks the latest
   pulse start. */
static void stimulate(state *s, double t, double dt) {
  if (s->jstim == NULL) return;
  double bcl = s->c.cycle_length;
  for (int k = 0; k < s->n_stim; k++) {
    const csph_index *idx = s->stim[k].idx;
    for (csph_index m = 0; m < s->stim[k].n; m++) s->jstim[idx[m]] = 0;
  }
  for (int k = 0; k < s->n_stim; k++) {
    const ms_zone *z = s->stim[k].z;
    double q = 0; /* amplitude x time in the step */
    if (z->repeat && bcl > 0) {
      double k0 = floor((t - z->start) / bcl);
      if (k0 < 0) k0 = 0;
      for (double p = k0; z->start + p * bcl < t + dt; p++) {
        double a = z->start + p * bcl;
        q += z->amplitude * overlap(t, t + dt, a, a + z->duration);
        if (a > s->last_pulse) s->last_pulse = a;
      }
    } else {
      q = z->amplitude * overlap(t, t + dt, z->start, z->start + z->duration);
      if (z->start < t + dt && z->start > s->last_pulse) s->last_pulse = z->start;
    }
    if (q == 0) continue;
    const csph_index *idx = s->stim[k].idx;
    for (csph_index m = 0; m < s->stim[k].n; m++) s->jstim[idx[m]] += q / dt;
  }
}

/* The reaction and the stimulus (s->jstim, over the whole step) over a time h, in sub-steps
   below the reaction's limit, the gate by Rush-Larsen (exact for v frozen over a sub-step),
   after v += dt lv when lv is given (the diffusion's step, in the same pass). first: this
   starts the step (v_old gets v). */
static int react(csph_ctx *ctx, state *s, double h, int first, const double *lv, double dt) {
  const ms_cfg *c = &s->c;
  double *v = s->v, *w = s->w, *v_old = s->v_old;
  const double ti = c->tau_in, to = c->tau_out, tc = c->tau_close, top = c->tau_open;
  const double vg = c->v_gate;
  const double *js = s->jstim, *tcl = s->tau_close;
  int sub = (int)ceil(h / (c->cfl * s->dt_reaction) - 1e-9);
  if (sub < 1) sub = 1;
  double hs = h / sub, eo = exp(-hs / top), ec = exp(-hs / tc);
  if (sub > 1 && CSPH_API_HAS(ctx->api, step_limit))
    CSPH_TRY(ctx->api->step_limit(ctx, hs, "reaction (sub-steps of the split)"));
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double vi = v[i], wi = w[i], ji = js ? js[i] : 0, eci = tcl ? exp(-hs / tcl[i]) : ec;
    if (first) v_old[i] = vi;
    if (lv) vi += dt * lv[i];
    for (int k = 0; k < sub; k++) {
      double wn = vi < vg ? 1 + (wi - 1) * eo : wi * eci;
      vi += hs * (wi * vi * vi * (1 - vi) / ti - vi / to + ji);
      wi = wn;
    }
    v[i] = vi;
    w[i] = wi;
  }
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *st, double t, double dt) {
  state *s = st;
  const ms_cfg *c = &s->c;
  if (dt > limit(s) * (1 + 1e-9))
    return ctx->api->error(
        ctx, CSPH_ERR_NUMERIC, "step %g s is above the stability limit %g s (%s)", dt, limit(s),
        dt > s->dt_diffusion ? (s->imex ? "diffusion, its explicit part" : "diffusion")
                             : "reaction");
  double *v = s->v, *w = s->w, *lv = s->lv, *v_old = s->v_old;
  const double ti = c->tau_in, to = c->tau_out, tc = c->tau_close, top = c->tau_open;
  const double vg = c->v_gate;
  const double *js = s->jstim, *tcl = s->tau_close;
  const int strang = c->splitting == MS_STRANG && c->scheme != MS_EULER;
  stimulate(s, t, dt);
  if (strang) CSPH_TRY(react(ctx, s, 0.5 * dt, 1, NULL, 0));
  double t0 = wall_seconds();
  diff_apply(&s->m, v, lv);
  s->op_seconds += wall_seconds() - t0;
  s->op_applies++;
  if (s->imex) {
    /* The stiff pairs by backward Euler after the explicit rest: b = v + dt L_rest v, then
       (I - dt L_stiff) u = b on the rows they touch (the others keep u = b), from u = b +
       their latest increment. lv becomes the whole diffusion applied, (u - v) / dt. */
    const csph_index ns = s->stiff.n, *rows = s->stiff.rows;
    double *b = s->b, *bs = s->bs, *u = s->u, *inc = s->inc;
    t0 = wall_seconds();
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < s->n; i++) b[i] = v[i] + dt * lv[i];
#pragma omp parallel for schedule(static)
    for (csph_index k = 0; k < ns; k++) {
      bs[k] = b[rows[k]];
      u[k] = bs[k] + inc[k];
    }
    diff_solve_report rep;
    if (!diff_solve(&s->stiff.m, 1, -dt, NULL, bs, u, c->implicit_tolerance, 0,
                    (int)c->implicit_max_iterations, s->work, &rep))
      return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                             "the implicit diffusion did not converge: residual %g after %d "
                             "BiCGSTAB iterations%s (%s)",
                             rep.residual, rep.iterations, rep.breakdown ? ", on a breakdown" : "",
                             rep.breakdown ? "lower cfl, or use scheme: split"
                                           : "raise implicit_max_iterations or "
                                             "implicit_tolerance");
    int it = rep.iterations;
#pragma omp parallel for schedule(static)
    for (csph_index k = 0; k < ns; k++) {
      inc[k] = u[k] - bs[k];
      b[rows[k]] = u[k];
    }
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < s->n; i++) lv[i] = (b[i] - v[i]) / dt;
    s->solves++;
    s->solve_iterations += it;
    if (it > s->solve_iterations_max) s->solve_iterations_max = it;
    s->solve_seconds += wall_seconds() - t0;
  }
  if (c->scheme == MS_EULER) {
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < s->n; i++) {
      double vi = v[i], wi = w[i];
      v_old[i] = vi;
      v[i] = vi + dt * (lv[i] + wi * vi * vi * (1 - vi) / ti - vi / to + (js ? js[i] : 0));
      double tci = tcl ? tcl[i] : tc;
      w[i] = wi + dt * (vi < vg ? (1 - wi) / top : -wi / tci);
    }
  } else {
    /* The diffusion over the step, then (lie) the reaction over it or (strang) over the
       step's second half, its first half before the diffusion */
    CSPH_TRY(react(ctx, s, strang ? 0.5 * dt : dt, !strang, lv, dt));
  }

  /* Crossings of the threshold inside [t, t + dt]. */
  const double thr = c->v_threshold, last_pulse = s->last_pulse;
  int64_t react = 0;
  double first_react = INFINITY;
#pragma omp parallel for schedule(static) reduction(+ : react) reduction(min : first_react)
  for (csph_index i = 0; i < s->n; i++) {
    double a = v_old[i], b = v[i];
    if (a < thr && b >= thr && s->t_rep[i] >= s->t_act[i]) {
      double tc_ = t + dt * (thr - a) / (b - a);
      if (s->t_act[i] >= 0 && s->t_act[i] >= last_pulse) {
        react++;
        if (tc_ < first_react) first_react = tc_;
      }
      s->t_act[i] = tc_;
      if (s->t_first[i] < 0) s->t_first[i] = tc_;
      s->count[i]++;
    } else if (a >= thr && b < thr && s->t_act[i] >= 0 && s->t_rep[i] < s->t_act[i]) {
      double tr = t + dt * (a - thr) / (a - b);
      s->t_rep[i] = tr;
      s->apd[i] = tr - s->t_act[i];
      if (s->apd_first[i] == 0) s->apd_first[i] = s->apd[i];
    }
  }
  s->reactivations += react;
  if (react > 0 && (s->first_reactivation < 0 || first_react < s->first_reactivation))
    s->first_reactivation = first_react;
  write_vm(s);
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  csph_index activated = 0, apds = 0;
  double tmin = INFINITY, tmax = -INFINITY, amin = INFINITY, amax = -INFINITY, asum = 0;
  for (csph_index i = 0; i < s->n; i++) {
    if (s->t_first[i] >= 0) {
      activated++;
      tmin = fmin(tmin, s->t_first[i]);
      tmax = fmax(tmax, s->t_first[i]);
    }
    if (s->apd_first[i] > 0) {
      apds++;
      amin = fmin(amin, s->apd_first[i]);
      amax = fmax(amax, s->apd_first[i]);
      asum += s->apd_first[i];
    }
  }
  CSPH_TRY(api->metric(ctx, "activated", (double)activated));
  CSPH_TRY(api->metric(ctx, "not_activated", (double)(s->n - activated)));
  if (activated > 0) {
    CSPH_TRY(api->metric(ctx, "activation_first", tmin));
    CSPH_TRY(api->metric(ctx, "activation_latest", tmax));
    CSPH_TRY(api->metric(ctx, "activation_range", tmax - tmin));
  }
  CSPH_TRY(api->metric(ctx, "apd_count", (double)apds));
  if (apds > 0) {
    CSPH_TRY(api->metric(ctx, "apd_mean", asum / apds));
    CSPH_TRY(api->metric(ctx, "apd_min", amin));
    CSPH_TRY(api->metric(ctx, "apd_max", amax));
  }
  CSPH_TRY(api->metric(ctx, "reactivations", (double)s->reactivations));
  CSPH_TRY(api->metric(ctx, "first_reactivation", s->first_reactivation));
  CSPH_TRY(api->metric(ctx, "dt_diffusion_limit", s->dt_diffusion));
  CSPH_TRY(api->metric(ctx, "dt_reaction_limit", s->dt_reaction));
  CSPH_TRY(api->metric(ctx, "implicit_diffusion", s->imex));
  if (s->imex) {
    CSPH_TRY(api->metric(ctx, "dt_diffusion_full_limit", s->dt_full));
    CSPH_TRY(api->metric(ctx, "implicit_pairs", (double)s->stiff.pairs));
    CSPH_TRY(api->metric(ctx, "implicit_rows", (double)s->stiff.n));
    CSPH_TRY(api->metric(ctx, "implicit_solves", (double)s->solves));
    CSPH_TRY(api->metric(ctx, "implicit_iterations_mean",
                         s->solves ? (double)s->solve_iterations / (double)s->solves : 0.0));
    CSPH_TRY(api->metric(ctx, "implicit_iterations_max", s->solve_iterations_max));
    CSPH_TRY(api->metric(ctx, "implicit_seconds", s->solve_seconds));
  }
  /* The operator's traffic per application: per weight that acts (diff_compact) the weight (8
     bytes), the column (4) and the gathered v_j (8); per row its offset (8), v_i and the result
     (16). */
  double bytes = 20.0 * (double)s->m.row[s->m.n] + 24.0 * (double)s->m.n;
  if (s->c.correct == DIFF_CORRECT_POSITIVE || s->c.correct == DIFF_CORRECT_ENTROPIC) {
    CSPH_TRY(api->metric(ctx, "operator_positive_rows", (double)s->m.positive));
    CSPH_TRY(api->metric(ctx, "operator_infeasible_rows", (double)s->m.infeasible));
    CSPH_TRY(api->metric(ctx, "operator_widened_rows", (double)s->m.widened));
  }
  CSPH_TRY(api->metric(ctx, "operator_components", (double)s->components));
  CSPH_TRY(api->metric(ctx, "operator_weakest_row", s->weakest));
  CSPH_TRY(api->metric(ctx, "operator_applies", (double)s->op_applies));
  CSPH_TRY(api->metric(ctx, "operator_seconds", s->op_seconds));
  CSPH_TRY(api->metric(ctx, "operator_setup_seconds", s->setup_seconds));
  CSPH_TRY(api->metric(ctx, "operator_bytes", bytes));
  return CSPH_OK;
}

static void destroy(void *st) {
  state *s = st;
  if (s == NULL) return;
  diff_free(&s->m);
  for (int k = 0; k < s->n_stim; k++) free(s->stim[k].idx);
  free(s->stim);
  if (s->scale != s->scale_field) free(s->scale);
  if (s->lv != s->diff) free(s->lv);
  free(s->v_old);
  free(s->jstim);
  free(s->tau_close);
  free(s->t_first);
  free(s->apd_first);
  diff_stiff_free(&s->stiff);
  free(s->inc);
  free(s->bs);
  free(s->b);
  free(s->u);
  free(s->work);
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "ep/mitchell_schaeffer",
    .kind = CSPH_KIND_EP,
    .summary = "Monodomain Mitchell-Schaeffer EP with an assembled SPH diffusion operator",
    .version = "1.2",
    .config_size = sizeof(ms_cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .stable_dt = stable_dt,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
