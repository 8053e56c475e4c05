/*
 * Total-Lagrangian SPH mechanics (MODEL.md section 2), private to the plug-in.
 *
 *   F_i = sum_j V_j (x_j - x_i) (x) L_i gradW_ij        (corrected gradients, MODEL 1.3)
 *   f_i = V_i sum_j V_j (P_i L_i + P_j L_j) gradW_ij    (variationally consistent: it is
 *         -d/dx_i of sum_k V_k psi(F_k), so linear momentum is conserved to round-off)
 *       + artificial viscosity + hourglass control + damping + follower pressure + body force
 *       + the forces of the scene's boundary conditions,
 *   m_i a_i = f_i,  m_i = rho0 V_i.
 */
#ifndef TLSPH_H
#define TLSPH_H

#include <cardiosph/plugin.h>

enum { TL_RK4 = 0, TL_VERLET = 1, TL_QUASI_STATIC = 2 };

typedef struct tl_cfg {
  csph_sub *law;
  double density;
  int integrator;
  double cfl;
  double av_alpha, av_beta;
  double hourglass;
  double damping;
  double pressure;
  const char *pressure_set;
  double ramp;
  double body_force[3];
  const char *cavity_set, *lid_set;
  int64_t recheck_every;
  double tolerance;
} tl_cfg;

typedef struct tl_state {
  csph_ctx *ctx;
  tl_cfg cfg;
  const csph_law_fn *law;
  const void *law_cfg;
  csph_index n;
  const double *X, *V;  /* reference positions and volumes */
  double *x, *v, *F;    /* fields: current position, velocity, deformation gradient */
  double *J, *u, *efib; /* on-demand fields, may be NULL */
  const double *fibre, *sheet, *sheet_normal, *sigma1d, *cavity_pressure; /* may be NULL */
  double *g_volume, *g_flow, *g_kinetic;                                  /* global fields */
  double *mass, *frame;
  /* neighbourhood: the kernel's lists, L_i, and V_j gradW_ij per pair */
  const csph_neighbours *nb;
  const double *L;
  double *vg, *spacing;
  double *vg_sum; /* sum_j V_j gradW_ij per particle (constant): the force's self term */
  /* work arrays */
  double *P, *A, *a, *x0, *v0, *kx, *kv, *xs, *vs;
  /* with viscosity or damping: their force per particle, then the static remainder (the
     residual must not count forces that vanish only because v does) */
  double *a_dyn;
  /* follower pressure on a set: outward normals and reference areas */
  csph_index n_press;
  const csph_index *press_idx;
  const double *press_N, *press_A;
  /* cavity: the wall's set and the ordered rim of its lid */
  csph_index n_cav, n_rim;
  const csph_index *cav_idx;
  const double *cav_N, *cav_A;
  csph_index *rim;
  double volume0, volume_prev;
  int volume_known;
  /* boundary conditions */
  int n_bc;
  csph_instance_view *bc;
  /* moduli and stability */
  double E0;        /* Young's modulus at rest, for damping and hourglass control */
  double c0;        /* wave speed at rest */
  double dt_limit;  /* the stable step from the last estimate */
  int64_t substeps; /* the most sub-steps a kernel step has needed */
  int64_t steps;    /* integrator steps (sub-steps included) */
  double ke_prev;
  int64_t ke_resets;
  /* equilibrium: |net force| / (|internal| + |external|), over the free particles */
  double residual;
  double res_net, res_scale;
} tl_state;

/* forces.c */
double tl_load_factor(const tl_state *s, double t);
/* Accelerations a for the state (x, v) at time t, with the boundary conditions applied;
   fills s->F (and J, efib when asked for). */
int tl_accel(tl_state *s, double t, double *x, double *v, double *a);
int tl_constrain(tl_state *s, double t, double *x, double *v, double *a);
/* The largest stable step at the current deformation. */
double tl_stable_step(tl_state *s);

/* cavity.c */
int tl_cavity_setup(tl_state *s);
double tl_cavity_volume(const tl_state *s, const double *x);

/* integrate.c */
int tl_advance(tl_state *s, double t, double dt);

#endif
