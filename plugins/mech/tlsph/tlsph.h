/*
 * Total-Lagrangian SPH mechanics (MODEL.md section 2), private to the plug-in.
 *
 *   F_i = sum_j V_j (x_j - x_i) (x) L_i gradW_ij        (corrected gradients, MODEL 1.3)
 *   f_i = V_i sum_j V_j (P_i L_i + P_j L_j) gradW_ij    (variationally consistent: it is
 *         -d/dx_i of sum_k V_k psi(F_k), so linear momentum is conserved to round-off)
 *       + the other force terms (forces.c): artificial viscosity, hourglass control,
 *         damping, follower pressure, body force, and the scene's boundary conditions and
 *         cavities (csph_bc instances),
 *   m_i a_i = f_i,  m_i = rho0 V_i.
 * P is the law's stress (times a per-particle scale when given), plus the tissue viscosity
 * F (eta dE/dt) and the active stress F (sigma_1D f0 (x) f0).
 */
#ifndef TLSPH_H
#define TLSPH_H

#include <cardiosph/plugin.h>

enum { TL_RK4 = 0, TL_VERLET = 1, TL_QUASI_STATIC = 2 };
/* How a sarcomere with a state (csph_active) is integrated: as an ODE with the mechanics'
   rule, or by its own implicit step to each stage's time with the stage's strain. */
enum { TL_ACTIVE_IMPLICIT = 0, TL_ACTIVE_EXPLICIT = 1 };
/* How a cavity's pressure is coupled to the wall: explicit at every stage, or implicit in its
   volume mode (Verlet); auto: implicit wherever it can be. */
enum { TL_CAVITY_AUTO = 0, TL_CAVITY_EXPLICIT = 1, TL_CAVITY_IMPLICIT = 2 };
/* How the tissue viscosity is integrated: with every other force, or split off and
   integrated by its own stabilised explicit method (viscous.c); auto: split where its
   explicit limit at rest is below the wave limit. */
enum { TL_VISCOUS_AUTO = 0, TL_VISCOUS_EXPLICIT = 1, TL_VISCOUS_SPLIT = 2 };
/* The most cavities (load modes) taken implicitly together. */
enum { TL_MAX_MODES = 8 };

typedef struct tl_cfg {
  csph_sub *law;
  double density;
  int integrator;
  int active_scheme;  /* TL_ACTIVE_* */
  int cavity_scheme;  /* TL_CAVITY_* */
  int viscous_scheme; /* TL_VISCOUS_* */
  double cfl;
  double av_alpha, av_beta;
  double hourglass;
  double damping;
  double eta; /* tissue viscosity (Pa s): S_v = eta dE/dt */
  double pressure;
  const char *pressure_set;
  double ramp;
  double body_force[3];
  const char *scale_field; /* per-particle material scale, or NULL */
  int64_t recheck_every;
  double tolerance, continuation;
  int64_t max_iterations;
  int64_t max_substeps;
  double j_band[2];        /* j_min, j_max */
  csph_sub *static_solver; /* quasi_static: a csph_static solver, or NULL: the relaxation */
  double min_increment;    /* its smallest load increment, a fraction of the step */
} tl_cfg;

/* The registry's fields (pointers stable from init). */
typedef struct tl_fields {
  const double *X, *V;                  /* reference positions and volumes */
  double *x, *v, *F;                    /* current position, velocity, deformation gradient */
  double *J, *u, *efib, *efib_rate;     /* on demand: NULL when nobody asked */
  double *dt_local;                     /* on demand: each particle's cfl * spacing / c */
  const double *fibre, *sheet, *normal; /* fibre frame, may be NULL */
  const double *sigma1d, *scale;        /* active stress and material scale, may be NULL */
  csph_instance_view active;            /* sigma_1D's provider; .iface set when it has a state
                                           to advance at every stage (csph_active) */
  double *kinetic;                      /* global: kinetic energy */
} tl_fields;

/* The fixed neighbourhood: the kernel's lists, L_i, and V_j gradW_ij per pair. */
typedef struct tl_nbr {
  const csph_neighbours *nb;
  const double *L;
  double *vg;      /* 3 per pair */
  double *vg_sum;  /* sum_j V_j gradW_ij per particle (constant): the force's self term */
  double *spacing; /* nearest neighbour's distance */
  double spacing_min;
} tl_nbr;

/* Work arrays, 3 (vectors) or 9 (tensors) doubles per particle. */
typedef struct tl_work {
  double *mass, *frame; /* m_i; rows f0, s0, n0 for fibre laws (else NULL) */
  double *P, *A;        /* stress and P_i L_i */
  double *Fdot;         /* dF/dt, with tissue viscosity or a fibre-strain rate */
  double *a;            /* accelerations of the stage */
  double *f_ext;        /* external forces of the stage: pressure, body, BCs, cavities */
  double *f_dyn;        /* velocity-dependent forces: viscosity, damping (or NULL) */
  double *x0, *v0, *kx, *kv, *xs, *vs; /* RK4 */
  double *psi;                         /* strain energy per particle, for the energy balance */
  /* with a csph_active provider: the stage's fibre strain and rate, its sigma_1D and
     d sigma_1D / d e1D */
  double *e1d, *e1d_rate, *sig, *dsig;
} tl_work;

/* The stage's power split, for the energy balance (W). */
typedef struct tl_power {
  double external, dissipated, active;
  double force[3]; /* net external force, for the momentum balance */
} tl_power;

/* What every run reports about its own accuracy. */
typedef struct tl_accuracy {
  double j_min, j_max;                       /* J over the committed states of the run */
  double w_external, w_dissipated, w_active; /* work integrals (J) */
  double psi0, ke0;                          /* stored and kinetic energy at the first step */
  double p0[3], impulse[3];                  /* momentum at the first step, external impulse */
  double momentum_drift, momentum_scale;
  int momentum_valid;        /* no constraint acts: momentum balance applies */
  double *f_prev, *x_prev;   /* quasi-static: the last converged load and state */
  double *e_prev, *sig_prev; /* quasi-static with active stress: e_fibre, sigma_1D */
  double ke_reset;           /* kinetic energy removed by kinetic damping */
} tl_accuracy;

/* Moduli and stability. */
typedef struct tl_stability {
  double E0;              /* Young's modulus at rest, for damping and hourglass control */
  double c0;              /* wave speed at rest */
  double dt_limit;        /* the tissue's stable step from the last estimate */
  double dt_wave;         /* its wave limit alone (times cfl) */
  double dt_viscous;      /* the explicit viscosity's limit (times cfl; INFINITY: none) */
  double dt_bc;           /* the boundary conditions' and cavities' limit, before each step */
  const char *limit_term; /* the tissue's limiting term: "wave", "viscosity", "sarcomere" */
  const char *bc_term;    /* the instance that sets dt_bc */
  double dt_bc_min;       /* its smallest value so far */
  double dt_limit0;       /* at rest */
  double mode_rate;       /* the implicit modes' explicit remainder (dp/dV, dp/dQ > 0): its
                             rate (1/s) at the last evaluation, 0 without one */
  double dt_modes_min;    /* the smallest step their explicit coupling would have needed */
  int64_t substeps;       /* the most sub-steps a kernel step has needed */
  int64_t steps;          /* integrator steps (sub-steps and relaxation iterates included) */
  int64_t iterations_max; /* quasi-static: the most iterates one kernel step needed */
  double ke_prev;
  int64_t ke_resets;
  /* equilibrium: |net force| / (|internal| + |external|), over the free particles */
  double residual;
  double res_net, res_scale;
  double res_floor; /* the scale below which there is no load */
} tl_stability;

/* The cavities whose load the mechanics takes implicitly (modes.c): the BCs with a mode
   hook, and per mode its wall's constrained a_i / m_i. */
typedef struct tl_modes {
  int n;                   /* the cavities taken implicitly */
  int loads;               /* the BCs with a load mode (csph_bc_fn.mode): cavities */
  int bc[TL_MAX_MODES];    /* index into tl_state.bc */
  double *w[TL_MAX_MODES]; /* 3 per wall particle, allocated at the first evaluation */
  csph_index n_w[TL_MAX_MODES];
  double *scratch; /* 3 per particle, zero outside a wall being constrained */
  double *fdot;    /* 9 per particle: dF/dt of a field, at the walls' particles */
  double h;        /* the step over which the next evaluation's accelerations act */
} tl_modes;

/* A sarcomere with a state (csph_active), integrated with the mechanics (explicit), or
   stepped by itself to each stage (implicit: y, dy, y0 and ky are then not allocated). */
typedef struct tl_active {
  const csph_active_fn *fn; /* NULL: none (sigma_1D, if any, read as a field) */
  int implicit;             /* the provider's implicit step at every stage */
  size_t m;                 /* n * n_state */
  double *y;                /* the stage's state, handed to `rates` */
  double *dy;               /* its rates at the last evaluated stage */
  double *y0, *ky;          /* RK4: the state at the step's start, the weighted rates */
  double rate_max;          /* the fastest relaxation at the last evaluated stage (1/s) */
} tl_active;

/* The tissue viscosity's operator K (viscous.c): the Lanczos iteration that estimates the
   largest eigenvalue of M^-1 K (with any tissue viscosity), and the split's RKL2 stages
   (viscosity_scheme split: on). */
typedef struct tl_viscous {
  int on;
  double *y0, *r0, *y1, *y2, *r; /* 3 per particle: the stages Y_0, Y_{j-1}, Y_{j-2} and rates */
  double *G, *A;                 /* 9 per particle: a stage's dF/dt, its viscous stress times L */
  double *probe;                 /* 3 per particle: the top Ritz vector of the last estimate */
  double *basis;                 /* 3 per particle per Lanczos step: the Krylov basis */
  double lambda;                 /* the largest Ritz value so far (1/s) */
  int64_t calls;                 /* estimates asked for (a Lanczos run every few) */
  double safety;                 /* the factor on lambda (grows after a retry) */
  int stages_max;
  int64_t stages_total, halves, applications, retries, gains;
} tl_viscous;

/* The quasi-static solve by a csph_static solver (newton.c). */
typedef struct tl_newton {
  const csph_static_fn *fn;
  void *solver;
  int64_t *row, *col; /* B (9 n x 3 n): F = B x, in compressed rows */
  double *val;
  size_t m2; /* E (3 per pair x 3 n): the pair errors, in compressed rows */
  int64_t *row2, *col2;
  double *val2, *w2;      /* E's values and its rows' weights */
  double *C;              /* 81 per particle: V_i dP/dF_i */
  double *d;              /* 3 per particle: k_held on the held components */
  unsigned char *fixed;   /* 3 per particle: held by the constraints */
  double *y, *g, *x_base; /* the iterate, a residual, the last converged state */
  double k_held;          /* the held components' stiffness (N/m) */
  double t, dt;           /* the time the loads are taken at, the kernel step */
  double dtheta;          /* the load increment that worked last (a fraction of the step) */
  int64_t solves, increments, cuts, iterations, linear, residuals;
} tl_newton;

typedef struct tl_term tl_term;

typedef struct tl_state {
  csph_ctx *ctx;
  const char *name; /* the instance's name, for the BCs */
  tl_cfg cfg;
  const csph_law_fn *law;
  const void *law_cfg;
  csph_index n;
  tl_fields fd;
  tl_nbr nbr;
  tl_work w;
  /* follower pressure on a set: outward normals and reference areas */
  csph_index n_press;
  const csph_index *press_idx;
  const double *press_N, *press_A;
  /* boundary conditions and cavities */
  int n_bc;
  csph_instance_view *bc;
  int has_constraints;
  tl_modes modes;
  tl_viscous visc;
  tl_newton newton; /* static_solver: on when fn is set */
  int quiet;        /* a failing law returns its code without a message (a solver's trial) */
  /* the force terms in use, in order */
  const tl_term *terms[8];
  int n_terms;
  int want_rate;    /* compute dF/dt at every stage */
  double continued; /* quasi-static: how far the loads moved from the step's start (0-1) */
  tl_active act;
  tl_stability st;
  tl_accuracy acc;
  tl_power power; /* of the last evaluated stage */
  int started;
} tl_state;

/* A force term: adds its forces for the stage (x, v at time t) into the force buckets. */
struct tl_term {
  const char *name;
  int (*add)(tl_state *s, const csph_mech_stage *st, double *f_int, tl_power *pw);
};

/* modes.c */
/* Picks the BCs whose load is taken implicitly (cavity_scheme); allocates their scratch. */
int tl_modes_setup(tl_state *s);
/* After the stage's accelerations a (constrained), the implicit correction of every mode's
   pressure: a linearly implicit (backward Euler) step of the mode over the kick s->modes.h. */
int tl_modes_apply(tl_state *s, const csph_mech_stage *st, double *x, double *v, double *a);
void tl_modes_free(tl_modes *m);
/* Whether BC b's load is taken implicitly. */
static inline int tl_mode_of(const tl_state *s, int b) {
  for (int c = 0; c < s->modes.n; c++)
    if (s->modes.bc[c] == b) return 1;
  return 0;
}

/* The static residual |net| / max(|internal| + |external|, floor). */
static inline double tl_residual(const tl_state *s) {
  double scale = s->st.res_scale > s->st.res_floor ? s->st.res_scale : s->st.res_floor;
  return scale > 0 ? s->st.res_net / scale : 0;
}

/* forces.c */
double tl_load_factor(const tl_state *s, double t);
/* Picks the force terms the configuration uses. */
void tl_terms_setup(tl_state *s);
/* Accelerations a for the stage (x, v) at time t, with the boundary conditions applied;
   fills F (and J, e_fibre, dF/dt where asked for) for x, and s->power. */
int tl_accel(tl_state *s, double t, double dt, double *x, double *v, double *a);
int tl_constrain(tl_state *s, double t, double dt, double *x, double *v, double *a);
/* F (and dF/dt, J, e_fibre, its rate when asked for) of the state (x, v). */
void tl_deformation(tl_state *s, const double *x, const double *v);
/* The rate dF/dt of a velocity field u, [sum_j (u_j - u_i) (x) V_j gradW_ij] L_i^T, into
   out (9 per particle) at the particles subset[0..m) (NULL: all, m = n); tl_deformation fuses
   it with F's sum. */
void tl_rate(const tl_state *s, const double *u, const csph_index *subset, csph_index m,
             double *out);
/* f_i += V_i sum_j (A_i + A_j) V_j gradW_ij for the stresses A_i = P_i L_i (9 per particle):
   the force of a stress field (the internal force's pair sum). */
void tl_divergence(const tl_state *s, const double *A, double *f);
/* e1D = f0 . E f0 and its rate of the current F (and dF/dt) into w.e1d, w.e1d_rate. */
void tl_fibre_strain(tl_state *s);
/* sigma_1D, its stiffness and the state's rates from a csph_active provider at time t for the
   current F and the state act.y. */
int tl_active_stress(tl_state *s, double t);
/* The largest stable step of the tissue at the current deformation. */
double tl_stable_step(tl_state *s);
/* The boundary conditions' own limit (their stable_step hooks) at the state at time t,
   into s->st.dt_bc; INFINITY when none sets one. */
int tl_bc_stable_step(tl_state *s, double t, double dt);
/* The step the integrator may take: the tissue's and the BCs' limits together (their
   frequencies add in quadrature). */
/* Reports the step dt to api->step_limit with the term that limits it: the BCs' (by name)
   when theirs is the smaller, else the tissue's. */
int tl_report_limit(tl_state *s, double dt);
double tl_step_limit(const tl_state *s);
/* Sum_i V_i psi(F_i) at the current F. */
int tl_stored_energy(tl_state *s, double *psi);
csph_mech_stage tl_stage(const tl_state *s, double t, double dt, const double *x, const double *v,
                         int with_F);

/* viscous.c */
/* Allocates the Lanczos iteration's work with any tissue viscosity (gid: the particles'
   global ids, for its start vector). */
int tl_viscous_setup(tl_state *s, const csph_gid *gid);
/* After the first stable-step estimate: picks the scheme (viscosity_scheme) and allocates the
   split's stages when it is chosen. */
int tl_viscous_choose(tl_state *s);
void tl_viscous_free(tl_viscous *vs);
/* The estimate of M^-1 K's largest eigenvalue at the current F (a Lanczos run at the first
   call and at every few later ones). */
int tl_viscous_estimate(tl_state *s);
/* That estimate times its safety factor (1/s); 0 before the first estimate. */
double tl_viscous_rate(const tl_state *s);
/* The viscous flow M dv/dt = -K v + M a over tau at the current x (a: a constant acceleration,
   or NULL), on s->fd.v, at time t; its work joins the dissipated energy. */
int tl_viscous_flow(tl_state *s, double t, double dt, double tau, const double *a);

/* newton.c */
/* Opens static_solver (create), then allocates its work and builds B (init). */
int tl_newton_open(tl_state *s);
int tl_newton_setup(tl_state *s);
/* The static state at t + dt by the solver, the loads stepped from their values at t. */
int tl_newton_solve(tl_state *s, double t, double dt);
int tl_newton_metrics(tl_state *s);
void tl_newton_free(tl_newton *nw);

/* integrate.c */
int tl_advance(tl_state *s, double t, double dt);
int tl_relax(tl_state *s, double t, double dt);
double tl_kinetic_energy(const tl_state *s);

#endif
