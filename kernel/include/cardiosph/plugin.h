/*
 * cardiosph/plugin.h -- the one header a cardiosph plug-in includes.
 *
 * A plug-in is a shared object exporting one symbol, CSPH_ENTRY_SYMBOL, that returns a
 * static csph_plugin descriptor. The descriptor starts with the ABI version and a
 * fingerprint of the numeric type sizes; the kernel refuses any mismatch. Everything else
 * (parameters, fields, hooks) is declared in static, sentinel-terminated tables.
 *
 * A plug-in never links against the kernel: it calls the kernel only through the
 * csph_api function table reachable from the csph_ctx handed to every hook.
 *
 * ABI policy: any change to a type or structure in this header bumps CSPH_ABI_VERSION,
 * with one exception: new slots may be appended to csph_api, whose `size` a plug-in checks
 * before it uses a slot newer than the kernels it must run on.
 *
 * Units: every value crossing this interface is in SI (m, s, kg, Pa, m^3, ...).
 */
#ifndef CARDIOSPH_PLUGIN_H
#define CARDIOSPH_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CSPH_ABI_VERSION 3u

/* Local particle index: owned particles come first, then ghost copies (later, MPI). */
typedef int32_t csph_index;
/* Global particle id: stable for a particle whatever rank or run holds it. */
typedef int64_t csph_gid;

/* One byte each: sizeof(double), sizeof(csph_index), sizeof(csph_gid), sizeof(void *). */
#define CSPH_FINGERPRINT                                                                           \
  ((uint32_t)sizeof(double) | ((uint32_t)sizeof(csph_index) << 8) |                                \
   ((uint32_t)sizeof(csph_gid) << 16) | ((uint32_t)sizeof(void *) << 24))

#define CSPH_ENTRY_SYMBOL "csph_plugin_entry"

#if defined(__GNUC__)
#define CSPH_EXPORT __attribute__((visibility("default")))
#define CSPH_PRINTF(fmt, args) __attribute__((format(printf, fmt, args)))
#else
#define CSPH_EXPORT
#define CSPH_PRINTF(fmt, args)
#endif

/* Defines the plug-in's entry point; use once per shared object, at file scope. */
#define CSPH_PLUGIN(descriptor)                                                                    \
  CSPH_EXPORT const struct csph_plugin *csph_plugin_entry(void);                                   \
  CSPH_EXPORT const struct csph_plugin *csph_plugin_entry(void) { return &(descriptor); }

/* ------------------------------------------------------------------------------------ */
/* Status codes. Every kernel call returns one; hooks return one.                        */

typedef enum csph_status {
  CSPH_OK = 0,
  CSPH_ERR_INPUT = 1,    /* bad scene, parameter, file or request: the user can fix it */
  CSPH_ERR_NUMERIC = 2,  /* numerical failure during a run: NaN, inversion, instability */
  CSPH_ERR_INTERNAL = 3, /* a broken invariant: a bug */
  CSPH_ERR_IO = 4,       /* a file could not be read or written */
  CSPH_ERR_NOMEM = 5,    /* an allocation failed */
  CSPH_ERR_ABI = 6       /* a plug-in built for another ABI or type sizes */
} csph_status;

/* Propagates a non-zero status to the caller. */
#define CSPH_TRY(expr)                                                                             \
  do {                                                                                             \
    int csph_rc_ = (expr);                                                                         \
    if (csph_rc_ != CSPH_OK) return csph_rc_;                                                      \
  } while (0)

/* ------------------------------------------------------------------------------------ */
/* Parameters: a static table per plug-in, ended by an entry whose name is NULL.         */
/* The kernel parses the scene, checks each value against the table, converts it to SI   */
/* and writes it at `offset` into a config struct of `config_size` bytes that it owns.   */

typedef enum csph_param_type {
  CSPH_P_END = 0,
  CSPH_P_REAL,    /* double                                                          */
  CSPH_P_INT,     /* int64_t                                                         */
  CSPH_P_BOOL,    /* int, 0 or 1                                                     */
  CSPH_P_STRING,  /* const char *, owned by the kernel, valid until the run ends     */
  CSPH_P_CHOICE,  /* int: index into `choices`, a '|'-separated list              */
  CSPH_P_VEC3,    /* double[3]                                                       */
  CSPH_P_STRINGS, /* csph_strings                                                    */
  CSPH_P_PLUGIN,  /* csph_sub *: a sub-plug-in named by `choices` + the scene value  */
  CSPH_P_LIST,    /* csph_list of items described by `items`, each `item_size` bytes */
  CSPH_P_PATH     /* const char *: a file path; a relative one is taken from the folder of
                     the scene file. Owned by the kernel. */
} csph_param_type;

enum {
  CSPH_PF_REQUIRED = 1u << 0, /* no default: the scene must give a value      */
  CSPH_PF_MIN_OPEN = 1u << 1, /* the lower bound is exclusive (value > min)  */
  CSPH_PF_MAX_OPEN = 1u << 2  /* the upper bound is exclusive (value < max)  */
};

typedef struct csph_param {
  const char *name;
  csph_param_type type;
  size_t offset;       /* offsetof(config struct, member) */
  const char *def;     /* default, written as in a scene ("1 mm", "lattice"); NULL: the
                          value is required (CSPH_PF_REQUIRED) or may be absent (left zero) */
  const char *unit;    /* the stored value's unit, which must be SI ("m", "Pa", "m^2/s"): a
                          scene value is converted into it; NULL: none */
  double min, max;     /* allowed range in SI, inclusive unless flagged; min == max: none */
  const char *choices; /* CHOICE: "a|b|c"; PLUGIN: name prefix, e.g. "kernels/" */
  const char *doc;     /* one sentence for `cardiosph plugins` and docs/PLUGINS.md */
  unsigned flags;      /* CSPH_PF_* */
  const struct csph_param *items; /* LIST: table of one item's parameters */
  size_t item_size;               /* LIST: bytes of one item's struct */
} csph_param;

typedef struct csph_strings {
  int n;
  const char *const *v; /* owned by the kernel, valid until the run ends (destroy) */
} csph_strings;

typedef struct csph_list {
  int n;
  const void *items; /* n structs of item_size bytes, owned by the kernel, valid until the
                        run ends (destroy) */
} csph_list;

/* A sub-plug-in chosen by a parameter (e.g. `law: guccione` loads mech/law_guccione). */
typedef struct csph_sub csph_sub;

/* An instance's handle to the kernel, handed to every hook (defined at the end). */
typedef struct csph_ctx csph_ctx;

/* ------------------------------------------------------------------------------------ */
/* Fields: named typed arrays in the kernel's registry. Components of one particle are   */
/* contiguous (vec3: 3 doubles; mat3: 9 doubles, row-major). Pointers are stable from    */
/* allocation (before init) until destroy, so a plug-in may keep them.                   */

typedef enum csph_elem {
  CSPH_SCALAR = 1, /* double     */
  CSPH_VEC3 = 2,   /* double[3]  */
  CSPH_MAT3 = 3,   /* double[9]  */
  CSPH_INT32 = 4,  /* int32_t    */
  CSPH_FLAG8 = 5   /* uint8_t    */
} csph_elem;

typedef enum csph_scope {
  CSPH_PER_PARTICLE = 1, /* one element per particle (owned and ghost) */
  CSPH_GLOBAL = 2        /* one element, e.g. the ventricular pressure  */
} csph_scope;

enum {
  /* On a provided field: provided on demand only. It is allocated only when another
     plug-in requires it (an optional requirement asks only with CSPH_FF_WANTED), or
     output.fields or a probe's fields name it; otherwise the provider gets a NULL view and
     skips it. A regular provider of the same field takes precedence.
     On a required field: used when it exists (a regular provider, or an on-demand one
     that something else asked for); a NULL view otherwise. It asks for nothing itself. */
  CSPH_FF_OPTIONAL = 1u << 0,
  /* On a field named after a `{key}` parameter that may be absent: declared only when the
     parameter has a value, and then as a regular field (with CSPH_FF_OPTIONAL too: on
     demand). E.g. a circulation's `{LV_cavity}.pressure`, needed only with a 3D ventricle. */
  CSPH_FF_IF_SET = 1u << 1,
  /* With CSPH_FF_OPTIONAL on a required field: also asks an on-demand provider for it, so
     that the field exists whenever a loaded plug-in can provide it (a NULL view when none
     can). E.g. the EP's `wall_distance`, which only some geometries know. */
  CSPH_FF_WANTED = 1u << 2
};

/* A field's name may hold templates that the kernel expands per instance: `{instance}` is
   the instance's scene name, `{key}` the value of its string parameter `key`. A cavity `lv`
   provides `{instance}.volume`, that is `lv.volume`; a pressure curve with `cavity: lv`
   provides `{cavity}.pressure`. An optional (or CSPH_FF_IF_SET) field whose parameter is
   absent is not declared. api->field takes the template or the expanded name. */
typedef struct csph_field_spec {
  const char *name;
  csph_elem elem;
  csph_scope scope;
  const char *unit; /* SI unit, NULL for dimensionless */
  const char *doc;
  unsigned flags; /* CSPH_FF_* */
} csph_field_spec;

enum { CSPH_READ = 1, CSPH_WRITE = 2 };

/* A view of one field. `data` is NULL for a field that is not allocated: an optional one
   nobody asked for, or an on-demand provider's field that a regular provider supplies. */
typedef struct csph_view {
  void *data;
  csph_elem elem;
  csph_scope scope;
  int ncomp;    /* doubles or ints per element: 1, 3 or 9 */
  csph_index n; /* elements: particles (owned + ghost) or 1 for a global field */
} csph_view;

typedef struct csph_particles {
  csph_index n_owned;  /* particles this process advances: indices [0, n_owned) */
  csph_index n_total;  /* owned plus ghost copies: indices [n_owned, n_total) are ghosts */
  csph_gid n_global;   /* particles over all processes */
  const csph_gid *gid; /* n_total global ids, indexed by local index; owned by the kernel,
                          valid from init until destroy */
} csph_particles;

/* A named particle set (a tag). `normal` and `area` describe a surface when known.
   Ownership: the kernel owns every array; they stay at the same address until the run ends
   (destroy), so a plug-in may keep the pointers. Their values change at most once: on the
   first set_get with CSPH_SET_SURFACE (ask in init) when the set lacks exact normals or
   areas, or the scene says sph.surfaces: indicator, the estimate of both is written into
   the arrays in place. A set that had no normal or area array then gets one: a NULL taken
   before stays NULL for the one who took it, so ask with CSPH_SET_SURFACE when you need
   them. */
typedef struct csph_set {
  const char *name;
  csph_index n;
  const csph_index *index; /* n sorted local indices */
  const double *normal;    /* 3n outward unit normals of the body, or NULL */
  const double *area;      /* n reference areas (m^2), or NULL */
} csph_set;

enum {
  /* set_get: make normals and areas available, estimating them with the SPH
     indicator-gradient method when the set's definer gave none (this needs the scene's
     `sph` section; without it the call fails). */
  CSPH_SET_SURFACE = 1u << 0
};

/* ------------------------------------------------------------------------------------ */
/* SPH services. Neighbour lists are built once, in the reference configuration.         */

typedef struct csph_neighbours {
  csph_index n;          /* particles with a list: the owned ones */
  int64_t pairs;         /* total entries */
  const int64_t *offset; /* n + 1: the pairs of i are [offset[i], offset[i+1]) */
  const csph_index *j;   /* neighbour local index; the particle itself is excluded */
  const double *r;       /* |X_j - X_i| (m) */
  const double *w;       /* W(r, h_ij) (1/m^3), or NULL where the kernel has no W */
  const double *dwdr;    /* dW/dr (1/m^4) */
  const double *d2wdr2;  /* d2W/dr2 (1/m^5), or NULL where the kernel has none */
  const double *grad_w;  /* 3 per pair: dW/dr (X_i - X_j)/r, the gradient w.r.t. X_i */
  const double *h;       /* n smoothing lengths (m); pairs use h_ij = (h_i + h_j)/2 */
  const double *support; /* n support radii (m) */
  const double *w_self;  /* n values W(0, h_i), or NULL when W is singular at 0 */
  const char *kernel;    /* kernel plug-in name */
  csph_index min_count, max_count;
  double mean_count;
} csph_neighbours;

/* Corrected kernel gradients (MODEL.md 1.3): K_i = sum_j V_j gradW_ij (x) (X_j - X_i),
   L_i = K_i^-1, g_ij = L_i gradW_ij, so that sum_j V_j (u_j - u_i) (x) g_ij = A for any
   affine u = A X + b. */
typedef struct csph_corrected {
  const double *L;    /* 9 per particle, row-major */
  const double *g;    /* 3 per pair, in the pair order of the neighbour list */
  const double *cond; /* per particle: 1-norm condition number of K_i; INFINITY where K_i
                         was ill-conditioned (L_i = I there, under the fallback) */
} csph_corrected;

/* Which neighbourhood a plug-in wants. Zero fields take the scene's `sph` section. */
typedef struct csph_nbr_request {
  csph_sub *kernel;      /* a kernel sub-plug-in of the caller, or NULL */
  double support_radius; /* > 0: fixed support radius (m) */
  int target_neighbours; /* > 0: per-particle support from this neighbour count */
} csph_nbr_request;

/* Typed interface of an SPH kernel plug-in (kind CSPH_KIND_KERNEL), iface "csph_kernel". */
#define CSPH_KERNEL_IFACE "csph_kernel"
#define CSPH_KERNEL_IFACE_VERSION 1u

enum {
  CSPH_KCAP_W = 1u << 0,      /* W(r) for r > 0                            */
  CSPH_KCAP_W_ZERO = 1u << 1, /* W(0) is finite (needed by Shepard volumes) */
  CSPH_KCAP_DW = 1u << 2,     /* dW/dr                                      */
  CSPH_KCAP_D2W = 1u << 3     /* d2W/dr2, hence the Hessian and Laplacian   */
};

typedef struct csph_kernel_fn {
  double support; /* support radius in units of h: R = support * h */
  unsigned caps;  /* CSPH_KCAP_* */
  /* Evaluates n radii r[k] >= 0 with smoothing lengths h[k]; any output may be NULL.
     Values for unsupported quantities are left untouched. One call per particle,
     never per pair, so hot loops stay free of indirect calls. */
  void (*eval)(size_t n, const double *r, const double *h, double *w, double *dwdr, double *d2wdr2);
} csph_kernel_fn;

/* Typed interface of a constitutive law (kind CSPH_KIND_LAW), iface "csph_law". A
   mechanics plug-in picks one by name (`law: guccione` loads mech/law_guccione) and calls
   it once per batch of material points, never per pair. */
#define CSPH_LAW_IFACE "csph_law"
#define CSPH_LAW_IFACE_VERSION 1u

enum {
  CSPH_LAW_FIBRES = 1u << 0,       /* needs the fibre frame */
  CSPH_LAW_NOT_OBJECTIVE = 1u << 1 /* a small-strain law: not frame-indifferent */
};

typedef struct csph_law_fn {
  unsigned flags; /* CSPH_LAW_* */
  /* First Piola-Kirchhoff stress of n material points. F and P: 9 per point, row-major;
     frame: 9 per point, rows f0, s0, n0 (NULL for a law without CSPH_LAW_FIBRES); psi: the
     strain energy per reference volume (may be NULL). Returns CSPH_OK, or CSPH_ERR_NUMERIC
     with *bad the first point where the law is undefined (e.g. J <= 0). */
  int (*stress)(const void *config, size_t n, const double *F, const double *frame, double *P,
                double *psi, size_t *bad);
  /* Tangent bulk and shear moduli (Pa). F NULL: the linearised law's, for hourglass control
     and damping. At F: kappa + 4 mu / 3 estimates the largest eigenvalue of the reference
     acoustic tensor dP_iJ/dF_kL N_J N_L over unit N, rho0 c^2 of the fastest wave, which sets
     the explicit step (spacing / c); best an upper bound that is tight where one term
     dominates (law_holzapfel_ogden's, tests/plugins/test_laws.c). */
  void (*moduli)(const void *config, const double *F, const double *frame, double *kappa,
                 double *mu);
} csph_law_fn;

/* The state of one integrator stage, handed by a mechanics plug-in to the boundary
   conditions and cavities it applies (csph_bc version 4). Arrays have 3 (x, v) or 9 (F, Fdot)
   doubles per particle, indexed by local index, and belong to the mechanics: valid during
   the call only. F and Fdot are NULL in `constrain` (the stage's x is not final yet). */
typedef struct csph_mech_stage {
  const char *mech;   /* the mechanics instance's name in the scene */
  double t;           /* the stage's time (s) */
  double dt;          /* the kernel step in progress (s); 0 outside a step (init) */
  csph_index n;       /* particles the mechanics advances (owned) */
  const double *X;    /* reference positions (m) */
  const double *x;    /* the stage's positions (m) */
  const double *v;    /* the stage's velocities (m/s) */
  const double *F;    /* deformation gradients, row-major; NULL in constrain */
  int quasi_static;   /* 1: x is an iterate of a static solve at the fixed time t, v is a
                         pseudo-velocity, and dt the scene step the solve spans */
  const double *Fdot; /* dF/dt of (x, v), row-major, where F is given and the mechanics
                         computes it (it does with active stress or viscosity); else NULL */
} csph_mech_stage;

/* Typed interface of a boundary condition or load (kind CSPH_KIND_BC, or a cavity), iface
   "csph_bc". It is a scene instance; the mechanics finds it with api->instances and calls it
   at every integrator stage (every RK4 stage, every relaxation iterate). `ctx` is the BC's
   own context, for errors and its own fields. Any hook may be NULL. */
#define CSPH_BC_IFACE "csph_bc"
#define CSPH_BC_IFACE_VERSION 4u

/* One load mode of a stage (csph_bc_fn.mode). The arrays belong to the BC and stay valid until
   its next `forces`. The mechanics, having added the load -p a_i of `forces`, may add a
   correction -dp a_i to the same particles (from `mode_solve`) and then writes dp to
   *correction, so that the BC reports the pressure it applied. */
typedef struct csph_bc_mode {
  csph_index n;            /* particles the load acts on */
  const csph_index *index; /* their local indices */
  const double *area;      /* a_i (m^2, 3 per particle, in index order) */
  /* The flow Q(u) of a velocity field u (3 per particle) at the stage's x and F, with dF/dt of
     u (9 per particle; read at the `index` particles only): dV/dt, linear in u, the owned
     particles' part (the caller reduces it). The mode's response to a kick: a cloud's wall
     particles alone moving do not change V by -sum a_i . u_i. `flow_state` is its first
     argument. */
  int (*flow)(const void *flow_state, const csph_mech_stage *st, const double *u,
              const double *Fdot_u, double *Q);
  const void *flow_state;
  double p;           /* the pressure applied by forces (Pa) */
  double Q;           /* the stage's dV/dt (m^3/s) */
  double dpdV, dpdQ;  /* dp/dV (Pa/m^3), dp/dQ (Pa s/m^3), damping the BC adds included */
  double *correction; /* where the mechanics writes its dp (Pa); 0 until it does */
} csph_bc_mode;

typedef struct csph_bc_fn {
  /* Adds its external forces (N, 3 per particle) for the stage into f. */
  int (*forces)(csph_ctx *ctx, void *state, const csph_mech_stage *st, double *f);
  /* Imposes its constraints on the stage's state: sets x and v of the particles it holds,
     and zeroes their accelerations a along the held directions (a may be NULL; x and v are
     the stage's arrays, writable here). */
  int (*constrain)(csph_ctx *ctx, void *state, const csph_mech_stage *st, double *x, double *v,
                   double *a);
  /* After each completed kernel step, with the final state: publish fields and metrics
     that must belong to that state. */
  int (*commit)(csph_ctx *ctx, void *state, const csph_mech_stage *st);
  /* The largest step an explicit integrator may take for this BC's own forces at the
     stage's state: their stiffness and damping against the particles' masses `mass` (kg,
     local indices). INFINITY: no limit. The mechanics asks before every step (the limit may
     jump, e.g. when a cavity's valves shut) and combines it with the tissue's own. */
  int (*stable_step)(csph_ctx *ctx, void *state, const csph_mech_stage *st, const double *mass,
                     double *dt);
  /* For a load that is stiff through one collective mode only, a pressure p(t, V, Q) on a
     cavity's wall (f_i = -p a_i): after `forces` on the same stage, describes the load just
     added, so that an explicit mechanics may take the mode implicitly (see csph_bc_mode);
     `stable_step` then stays a diagnostic. NULL: no mode. */
  int (*mode)(csph_ctx *ctx, void *state, const csph_mech_stage *st, csph_bc_mode *out);
  /* With `mode`: the correction dp for which p + dp is the load's own pressure at the mode's
     state after a kick of h (s), Q' = Q + dQ + h M dp and V' = V + h Q', where dQ (m^3/s) is
     the kick's change of Q by the other forces and M (m^4/kg) the mode's mobility under the
     constraints: backward Euler in the mode. The BC solves it with its own, possibly
     piecewise, p(V, Q) (a valve's branches), never with a linearisation that crosses a kink. */
  int (*mode_solve)(csph_ctx *ctx, void *state, const csph_mech_stage *st, double h, double dQ,
                    double M, double *dp);
} csph_bc_fn;

/* Typed interface of a cavity-pressure provider (a circulation model, a prescribed curve),
   iface "csph_pressure". The provider of `<cavity>.pressure` implements it; the cavity asks
   it at every integrator stage for the pressure at the stage's time, volume and flow, with
   the derivatives a stiff coupling needs (isovolumic phases: dp/dV or dp/dQ large). */
#define CSPH_PRESSURE_IFACE "csph_pressure"
#define CSPH_PRESSURE_IFACE_VERSION 1u

typedef struct csph_pressure_fn {
  /* p (Pa) on cavity `cavity` (its instance name) at time t, for volume V (m^3) and flow
     Q = dV/dt (m^3/s); dpdV (Pa/m^3) and dpdQ (Pa s/m^3) may be NULL. It must not change
     the provider's state: the provider advances in its own step hook. */
  int (*pressure)(csph_ctx *ctx, void *state, const char *cavity, double t, double V, double Q,
                  double *p, double *dpdV, double *dpdQ);
} csph_pressure_fn;

/* Typed interface of an active-stress provider with an internal state (a sarcomere model),
   iface "csph_active". The provider of `sigma_1D` implements it, and the mechanics integrates
   the provider's state together with its own, so that the stiff series element and its
   viscosity are coupled at every integrator stage rather than one step late:
   * an explicit integrator asks `rates` at each stage for the stage's fibre strain and its
     own stage of the state y, integrates y by the same rule as x and v, and hands the result
     to `commit` after each of its steps;
   * a static solve asks `implicit` at each iterate (the provider's own implicit step from its
     committed state to the iterate's strain) and commits with y = NULL.
   Arrays hold one value (e1D, sigma) or n_state values (y) per particle the mechanics
   advances, local indices 0..n-1; units SI. */
#define CSPH_ACTIVE_IFACE "csph_active"
#define CSPH_ACTIVE_IFACE_VERSION 1u

typedef struct csph_active_fn {
  int n_state; /* internal state values per particle */
  /* The committed state (n * n_state values, owned by the provider, valid until the next
     commit), and its time in *t. */
  const double *(*state)(void *state, double *t);
  /* The model as an ODE at time t for the fibre Green strain e1D, its rate (1/s) and the
     state y: sigma_1D (Pa) and dy/dt; and, each may be NULL, d sigma_1D / d e1D at fixed y
     (Pa, the instantaneous stiffness, for the stable step) and the fastest relaxation rate
     of y over the particles (1/s; a step much above its inverse is inaccurate). It must not
     change the provider's state. */
  int (*rates)(csph_ctx *ctx, void *state, double t, csph_index n, const double *e1d,
               const double *e1d_rate, const double *y, double *sigma, double *dydt, double *dsigma,
               double *rate_max);
  /* sigma_1D (and d sigma_1D / d e1D of that step, may be NULL) at time t, at or after the
     committed time, from the provider's implicit step from its committed state with the
     strain e1D at t. It must not change the provider's state. */
  int (*implicit)(csph_ctx *ctx, void *state, double t, csph_index n, const double *e1d,
                  const double *e1d_rate, double *sigma, double *dsigma);
  /* Takes y as the state at time t (y NULL: its implicit step to t with e1D), and publishes
     its fields (sigma_1D among them) for that state and e1D. */
  int (*commit)(csph_ctx *ctx, void *state, double t, csph_index n, const double *e1d,
                const double *e1d_rate, const double *y);
} csph_active_fn;

/* Typed interface of a static (nonlinear) solver (kind CSPH_KIND_SOLVER), iface
   "csph_static". A mechanics plug-in opens one by name (`static_solver: newton` loads
   mech/static_newton) and hands it a problem: find y (n unknowns) with g(y) = 0, where g is
   the gradient of an energy-like function (a net force with its sign flipped) and
   H = B^T C B + diag(d) approximates its Jacobian, for the preconditioner. */
#define CSPH_STATIC_IFACE "csph_static"
#define CSPH_STATIC_IFACE_VERSION 1u

/* H at a state: B (m x n) in compressed rows, C block diagonal (m / cb blocks of cb x cb,
   row-major), d (n values) added on the diagonal; optionally plus E^T diag(w) E, E (m2 x n)
   in compressed rows (a stabilisation of modes B^T C B does not see). A row k with
   fixed[k] != 0 (a held unknown) becomes d[k] on the diagonal, its column zero. B's and E's
   patterns and values do not change between calls of one solve. Everything is owned by the
   problem and valid until its next call. */
typedef struct csph_static_hessian {
  size_t m;
  int cb;
  const int64_t *row; /* m + 1 offsets into col and val */
  const int64_t *col;
  const double *val;
  const double *C;
  size_t m2;                  /* 0: no E term */
  const int64_t *row2, *col2; /* E, as B */
  const double *val2, *w;     /* its values, and m2 weights */
  const double *d;            /* n, or NULL: none (a held row then keeps its diagonal) */
  const unsigned char *fixed; /* n, or NULL: none held */
  const double *coords;       /* 3 per point when n = 3 points (a near null space), or NULL */
} csph_static_hessian;

typedef struct csph_static_problem {
  size_t n;
  void *user; /* handed back to the callbacks */
  /* g(y) into g, and its convergence measure (converged below `tolerance`). A non-zero
     return marks y outside the problem's domain (an inverted particle): the solver shortens
     its step. The callback writes no error message for that. */
  int (*residual)(void *user, const double *y, double *g, double *measure);
  /* H's parts at y, for the preconditioner; NULL: the solver's own (none or diagonal). */
  int (*hessian)(void *user, const double *y, csph_static_hessian *out);
  double tolerance;
} csph_static_problem;

/* What a solve did. The history is owned by the solver, valid until its next solve. */
typedef struct csph_static_report {
  int converged;
  int iterations;            /* Newton iterations */
  int64_t linear_iterations; /* Krylov iterations, all together */
  int64_t residuals;         /* evaluations of g, the Jacobian's products included */
  double measure;            /* at the returned y */
  int n_history;
  const double *history; /* the measure at the start and after each iteration */
  char reason[160];      /* why it stopped, when it did not converge */
} csph_static_report;

typedef struct csph_static_fn {
  /* Solves from the initial guess y, in place: y is the last iterate, converged or not
     (rep->converged says). Returns CSPH_OK then; an error only for a failure of its own
     (memory, the library), with its message reported through ctx. */
  int (*solve)(csph_ctx *ctx, void *state, const csph_static_problem *p, double *y,
               csph_static_report *rep);
} csph_static_fn;

/* ------------------------------------------------------------------------------------ */
/* The descriptor.                                                                       */

typedef enum csph_kind {
  CSPH_KIND_KERNEL = 1,  /* SPH smoothing kernel (plugins/kernels)    */
  CSPH_KIND_GEOMETRY,    /* particle cloud       (plugins/geometry)   */
  CSPH_KIND_FIBRES,      /* fibre rule           (plugins/geometry)   */
  CSPH_KIND_EP,          /* electrophysiology    (plugins/ep)         */
  CSPH_KIND_MECH,        /* mechanics            (plugins/mech)       */
  CSPH_KIND_LAW,         /* constitutive law     (plugins/mech)       */
  CSPH_KIND_SARCOMERE,   /* active contraction   (plugins/sarcomere)  */
  CSPH_KIND_CIRCULATION, /* lumped circulation   (plugins/circulation)*/
  CSPH_KIND_BC,          /* boundary condition   (plugins/bc)         */
  CSPH_KIND_OTHER,       /* anything else, e.g. test plug-ins         */
  CSPH_KIND_SOLVER       /* static solver        (plugins/mech)       */
} csph_kind;

enum {
  /* The plug-in sub-steps internally: its stable_dt is reported only, and neither limits
     nor sets the kernel's step (a section `dt` still does). */
  CSPH_PLUGIN_SUBSTEPS = 1u << 0
};

typedef struct csph_plugin {
  uint32_t abi_version; /* CSPH_ABI_VERSION: must stay the first member */
  uint32_t fingerprint; /* CSPH_FINGERPRINT: must stay the second member */
  const char *name;     /* "<folder>/<plug-in>", e.g. "geometry/land_ellipsoid" */
  csph_kind kind;
  const char *summary; /* one line */
  const char *version; /* the plug-in's own version */
  unsigned flags;      /* CSPH_PLUGIN_* */

  size_t config_size;              /* bytes of the config struct the params fill */
  const csph_param *params;        /* ends with {NULL}; may be NULL for none */
  const csph_field_spec *provides; /* ends with {NULL}; may be NULL */
  const csph_field_spec *requires; /* ends with {NULL}; may be NULL */

  /* Hooks; any may be NULL. All but destroy return a csph_status.
     create:    config is filled and owned by the kernel; allocate *state. A geometry
                adds its particles here (api->particles_add).
     init:      fields are allocated; fill what you provide.
     step:      advance from t to t + dt (top-level instances only, in dependency order): dt
                is the instance's cadence times the kernel's finest step, the last call
                perhaps shorter. A sub-plug-in's step is never called.
     stable_dt: the largest stable step from your own estimate, > 0 (INFINITY: none); asked
                once, after every init, of the top-level instances that step.
     finalize:  after the last step of a run that succeeded (a stop included), for every
                instance, sub-plug-ins before their parent; report metrics. The last output
                is written before it.
     destroy:   free state (may be NULL); at session destroy, for every instance whose
                create was reached, after a failure too. */
  int (*create)(csph_ctx *ctx, const void *config, void **state);
  int (*init)(csph_ctx *ctx, void *state);
  int (*step)(csph_ctx *ctx, void *state, double t, double dt);
  int (*stable_dt)(csph_ctx *ctx, void *state, double *dt);
  int (*finalize)(csph_ctx *ctx, void *state);
  void (*destroy)(void *state);

  /* Typed function table for the plug-in that opens this one as a sub-plug-in. */
  const char *iface_name;
  uint32_t iface_version;
  const void *iface;
} csph_plugin;

/* ------------------------------------------------------------------------------------ */
/* The kernel's function table.                                                          */

enum { CSPH_LOG_DEBUG = 0, CSPH_LOG_INFO = 1, CSPH_LOG_WARN = 2 };

/* All of it is owned by the kernel and the sub-plug-in, valid until destroy. */
typedef struct csph_sub_view {
  const char *name;   /* plug-in name, e.g. "kernels/wendland_c2" */
  const void *iface;  /* the sub-plug-in's typed table, version checked */
  const void *config; /* its filled config struct */
  void *state;        /* its state after create/init */
} csph_sub_view;

/* A scene instance implementing an interface (see csph_api.instances). Everything it points
   to is owned by the kernel or by that instance, valid until destroy. */
typedef struct csph_instance_view {
  const char *name;   /* the instance's name in the scene */
  const char *plugin; /* its plug-in */
  const void *iface;  /* its typed table, version checked; NULL from `provider` when the
                         instance does not implement the interface asked for */
  void *state;        /* its state after create */
  csph_ctx *ctx;      /* its context, to hand to its interface's functions */
} csph_instance_view;

enum { CSPH_SUM = 1, CSPH_MIN = 2, CSPH_MAX = 3 };

typedef struct csph_api {
  uint32_t abi_version;
  uint32_t size; /* sizeof(csph_api) in the running kernel */

  /* Appends the message, prefixed with the calling instance, to the session's error (its
     first code is kept) and returns `code`:
     `return ctx->api->error(ctx, CSPH_ERR_INPUT, "...")`. */
  int (*error)(csph_ctx *ctx, int code, const char *fmt, ...) CSPH_PRINTF(3, 4);
  /* As error, for a failure at particle i: the kernel adds the plug-in, the global id, the
     position (where x or X exists) and, inside the caller's own step or finalize hook, the
     time and step; `hint` says what the user might change (may be NULL). */
  int (*fail_at)(csph_ctx *ctx, int code, csph_index i, const char *hint, const char *fmt, ...)
      CSPH_PRINTF(5, 6);
  void (*log)(csph_ctx *ctx, int level, const char *fmt, ...) CSPH_PRINTF(3, 4);

  /* Particles. particles_add is for geometry plug-ins, in create only. */
  int (*particles_add)(csph_ctx *ctx, csph_index n);
  int (*particles)(csph_ctx *ctx, csph_particles *out);

  /* Fields: access is CSPH_READ for a required field, CSPH_READ|CSPH_WRITE for a
     provided one. Only declared fields are reachable. */
  int (*field)(csph_ctx *ctx, const char *name, int access, csph_view *out);

  /* Sets. set_define (init or later) copies its arrays, sorting the indices (normals and
     areas follow them); a name is defined once, and its indices are distinct and in range;
     normal and area may be NULL. */
  int (*set_define)(csph_ctx *ctx, const char *name, csph_index n, const csph_index *index,
                    const double *normal, const double *area);
  int (*set_get)(csph_ctx *ctx, const char *name, unsigned need, csph_set *out);

  /* SPH: req NULL means the scene's `sph` section. Results are owned by the kernel,
     shared between plug-ins that ask for the same neighbourhood, and live until the
     run ends. */
  int (*neighbours)(csph_ctx *ctx, const csph_nbr_request *req, const csph_neighbours **out);
  int (*corrected)(csph_ctx *ctx, const csph_neighbours *nb, const csph_corrected **out);

  /* Opens a sub-plug-in from one of the caller's CSPH_P_PLUGIN parameters, checking that
     it implements `iface` at `version`. */
  int (*sub_open)(csph_ctx *ctx, const csph_sub *sub, const char *iface, uint32_t version,
                  csph_sub_view *out);

  /* Scalar result for summary.json, stored as "<instance>.<name>". */
  int (*metric)(csph_ctx *ctx, const char *name, double value);

  /* Current simulated time (s) and step number. */
  int (*clock)(csph_ctx *ctx, double *t, int64_t *step);

  /* The scene's top-level instances implementing `iface` at `version`, in scene order: up
     to max of them into out, and their number into *n. One of another version is an
     error. Call it from init or later (every instance is created by then). */
  int (*instances)(csph_ctx *ctx, const char *iface, uint32_t version, csph_instance_view *out,
                   int max, int *n);

  /* Ends the run cleanly after the current step (a quasi-static solve that converged, a
     steady state): outputs, finalize and summary as at time.end. `reason` goes into
     summary.json. Call it from your own step hook, not from an interface function that
     another instance calls; the other instances still finish this kernel step. */
  int (*stop)(csph_ctx *ctx, const char *reason);

  /* Combines, in place, n partial values computed over this process's owned particles
     into their totals over all processes (CSPH_SUM, CSPH_MIN or CSPH_MAX). Every sum over
     particles that a plug-in reports or acts on (volumes, energies, residuals) goes
     through it, so that a domain decomposition changes nothing in the plug-ins. In a
     single-process run the partial values are the totals. */
  int (*reduce)(csph_ctx *ctx, int op, double *values, int n);

  /* The top-level instance whose tree provides `field` (which the caller must declare),
     and its typed table when it implements `iface` at `version` (out->iface NULL when it
     implements another interface or none; the same interface at another version is an
     error). out->name is NULL when the field has no provider. Call it from init or
     later. */
  int (*provider)(csph_ctx *ctx, const char *field, const char *iface, uint32_t version,
                  csph_instance_view *out);

  /* The calling instance itself: its scene name, plug-in, state (NULL in create) and ctx. */
  int (*self)(csph_ctx *ctx, csph_instance_view *out);

  /* Reports a step the instance asked for or took (its stable_dt, or a sub-step inside its
     step), in s and > 0, and the term of its physics that set it ("wave", "viscosity",
     "bc base", ...; copied, at most 63 characters). The kernel keeps each top-level
     instance's smallest (a sub-plug-in reports through its parent's ctx), and summary.json
     names the smallest of the run, or the scene's step when that is smaller. */
  int (*step_limit)(csph_ctx *ctx, double dt, const char *term);
} csph_api;

/* Whether the running kernel's api has the member `slot` and fills it. Slots are only ever
   added at the end of csph_api within one ABI version, so a plug-in built against a newer
   plugin.h may run on a kernel whose api is shorter (api->size tells): check a slot that
   the oldest kernel you support lacks before calling it.
     if (!CSPH_API_HAS(ctx->api, reduce)) return ctx->api->error(ctx, ..., "too old");  */
#define CSPH_API_HAS(api, slot)                                                                    \
  ((api)->size >= offsetof(csph_api, slot) + sizeof((api)->slot) && (api)->slot != NULL)

/* Handed to every hook. The kernel's private part follows `api`; never copy a ctx. */
struct csph_ctx {
  const csph_api *api;
};

#ifdef __cplusplus
}
#endif
#endif /* CARDIOSPH_PLUGIN_H */
