/*
 * The session: one scene, its plug-in instances, the registry, the schedule and the
 * output. Private to the kernel. Life cycle (each step refuses to run out of order):
 *
 *   load     parse the YAML, apply --set, read the kernel sections, load every plug-in the
 *            scene names (and their sub-plug-ins), fill configs, declare and resolve fields
 *   prepare  create instances (a geometry adds particles), allocate fields, init in
 *            dependency order, ask stable steps, build the schedule
 *   run      open the output, step, check fields, finalize, write the summary
 */
#ifndef CSK_SESSION_H
#define CSK_SESSION_H

#include "cardiosph/cardiosph.h"

#include "base/base.h"
#include "loader/loader.h"
#include "output/output.h"
#include "registry/registry.h"
#include "scene/params.h"
#include "scene/ydom.h"
#include "sph/sph.h"

typedef struct csk_inst csk_inst;

struct csph_sub {
  csk_inst *inst;
};

typedef enum csk_phase {
  CSK_PHASE_NONE = 0,
  CSK_PHASE_CREATE,
  CSK_PHASE_INIT,
  CSK_PHASE_STABLE,
  CSK_PHASE_STEP,
  CSK_PHASE_FINALIZE
} csk_phase;

struct csk_inst {
  struct csph_ctx ctx; /* first: hooks get &ctx and the kernel maps it back */
  csph_session *s;
  const char *name;  /* "geometry", "sph.kernel" */
  const char *label; /* "geometry (geometry/land_ellipsoid)" for messages */
  csk_lib *lib;      /* NULL for the kernel's built-in sections */
  const csph_plugin *desc;
  void *config;
  void *state;
  csk_inst *parent;
  const csk_ynode *section; /* the scene mapping, for marks; may be NULL */
  int order_key;            /* tie-break in the dependency order (scene position) */
  double dt_fixed;          /* the section's `dt`, 0 when absent */
  double dt_stable;         /* from the stable_dt hook; INFINITY when none */
  double dt_chosen;         /* the step the instance asked for */
  double limit_dt;          /* the smallest step it reported through api->step_limit */
  char limit_term[64];      /* and the term that set it */
  int64_t cadence;          /* steps of the finest step between calls; 0: never stepped */
  int created;              /* create was called: destroy must be too */
  csk_phase phase;
  struct csph_sub handle;
  int n_calls; /* step calls made */
};

typedef struct csk_time_cfg {
  double end, dt;
  int64_t check_every;
} csk_time_cfg;

typedef struct csk_output_cfg {
  const char *dir;
  double every, series_every;
  csph_strings fields;
  int64_t compression;
} csk_output_cfg;

typedef struct csk_probe {
  const char *name;
  double ref[3];
  csph_strings fields; /* n == 0: the default set */
  int sample;          /* CSK_PROBE_NEAREST or CSK_PROBE_MLS */
  const csk_ynode *where;
  csph_index particle; /* the nearest particle */
  /* sample: mls: the value at ref is sum_k weight[k] f(index[k]), exact for fields linear
     in X (weights from the arena) */
  int n_weights;
  csph_index *index;
  double *weight;
  const csk_field **cols; /* fields reported, position first */
  int n_cols;
} csk_probe;

enum { CSK_PROBE_NEAREST = 0, CSK_PROBE_MLS = 1 };
#define CSK_PROBE_MLS_POINTS 24 /* the nearest particles an mls probe weighs */

typedef struct csk_metric {
  const char *name;
  double value;
} csk_metric;

struct csph_session {
  csk_err err;
  csk_arena arena;
  int state; /* 0 new, 1 loaded, 2 prepared, 3 ran */

  /* options */
  int threads, quiet, progress;
  const char *out_dir_opt;
  const char **overrides;
  int n_overrides, cap_overrides;
  const char **plugin_dirs;
  int n_plugin_dirs, cap_plugin_dirs;

  /* scene */
  const char *scene_path, *scene_dir, *scene_name, *description;
  char *scene_text;
  csk_ynode *root;
  csk_time_cfg time;
  csk_output_cfg out;
  csk_loader loader;
  int loader_ready;
  csk_inst **inst; /* every instance; sub-plug-ins precede their parent */
  int n_inst, cap_inst;
  csk_inst *sph; /* the built-in `sph` section, or NULL */
  int volumes_shepard; /* sph replaces the volumes (asked for, or the geometry gave none) */
  csk_probe *probes;
  int n_probes;

  /* registry and SPH */
  csk_reg reg;
  csk_nbr *nbrs;

  /* schedule */
  csk_inst **order; /* top-level instances in dependency order */
  int n_order;
  double dt, t;
  int64_t n_steps, step;
  int64_t out_every, series_every; /* in steps; 0: first and last only */
  const char *stop_reason;         /* set by api->stop: the run ends after this step */
  const char *dt_from;             /* who set the finest step */

  /* results */
  csk_metric *metrics;
  int n_metrics, cap_metrics;
  csk_output *output;
  double wall_start, wall_run;
  int64_t output_steps;
  double *series_row;
  const char **series_names;
  int n_series;
};

/* api.c */
extern const csph_api csk_api_table;
/* Expands the templates of a field name for an instance (plugin.h: `{instance}`, `{key}`)
   into buf. Returns 0, or -1 naming in *missing (a static part of `name`, `missing_len`
   bytes) the parameter that has no string value, or -2 when buf is too small. */
int csk_field_name_expand(const csk_inst *in, const char *name, char *buf, size_t size,
                          const char **missing, size_t *missing_len);
csk_inst *csk_inst_of(csph_ctx *ctx);
/* Records an error on the session, prefixed with the instance and, when running, the
   simulated time and step. */
int csk_inst_error(csk_inst *in, int code, const char *fmt, ...) CSPH_PRINTF(3, 4);

/* scene.c */
int csk_scene_load(csph_session *s, const char *path);

/* prepare.c */
int csk_prepare(csph_session *s);
int csk_sph_neighbours(csph_session *s, csk_inst *caller, const csph_nbr_request *req,
                       csk_nbr **out);
int csk_sph_set_surface(csph_session *s, csk_inst *caller, csk_pset *set);

/* run.c */
int csk_run(csph_session *s);
int csk_write_summary(csph_session *s, int status);

/* builtin.c: the kernel's own sections, described like plug-ins. */
extern const csph_plugin csk_builtin_sph;
extern const csph_param csk_time_params[];
extern const csph_param csk_output_params[];

typedef struct csk_sph_cfg {
  csph_sub *kernel;
  double smoothing_length, support_radius;
  int64_t neighbours;
  int volumes;         /* 0 geometry, 1 shepard */
  int surfaces;        /* 0 geometry, 1 indicator */
  int ill_conditioned; /* 0 error, 1 uncorrected */
  int64_t min_neighbours;
  double max_condition;
  csph_strings surface_sets;
} csk_sph_cfg;

/* Defaults of the corrected-gradient checks, also used without an `sph` section. The
   worst K_i on the example clouds has a condition number of about 400 (random fill, 15
   neighbours); coplanar or too few neighbours give infinity. */
#define CSK_MIN_NEIGHBOURS 4
#define CSK_MAX_CONDITION 1e4
#define CSK_XSTR(x) CSK_STR(x)
#define CSK_STR(x) #x

enum { CSK_VOLUMES_GEOMETRY = 0, CSK_VOLUMES_SHEPARD = 1 };
enum { CSK_SURFACES_GEOMETRY = 0, CSK_SURFACES_INDICATOR = 1 };

#endif
