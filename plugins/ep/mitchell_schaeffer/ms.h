/*
 * ep/mitchell_schaeffer: the monodomain Mitchell-Schaeffer model (MODEL.md section 3),
 *
 *   dv/dt = div(D grad v) + w v^2 (1 - v) / tau_in - v / tau_out + J_stim
 *   dw/dt = (1 - w) / tau_open   if v < v_gate,   -w / tau_close   otherwise
 *   D     = s d_f [ ar I + (1 - ar) f (x) f ],
 *
 * with s the per-particle conductivity scale of the scene's regions (1 outside them).
 *
 * Spatial operator. Both choices are linear and fixed in the reference configuration, so they
 * are assembled once into a sparse matrix: (L v)_i = sum_j a_ij (v_j - v_i). With the pair
 * mean Dbar_ij = s_ij d_f [ar I + (1 - ar)(f_i f_i + f_j f_j)/2], s_ij the harmonic mean of the
 * scales (0 when either is 0: a scar conducts nothing, in or out; `interface_mean`: arithmetic
 * as an option), e = (X_i - X_j)/r, W' and
 * W'' the kernel's radial derivatives:
 *   pair    (Espanol & Revenga 2003; Brookshaw when D is isotropic)
 *           a_ij = -V_j (W'/r) [ (d + 2) e.Dbar e - tr Dbar ],   d = 3
 *   hessian (the thesis' eq 4.18-4.19, D : sum_j V_j (v_j - v_i) Hess W_ij + div(D) . grad v)
 *           a_ij =  V_j Dbar : Hess W_ij = V_j [ W'' e.Dbar e + (W'/r)(tr Dbar - e.Dbar e) ].
 *           Taking D at the pair mean folds the thesis' div(D) . grad v term into the Hessian
 *           term: in the continuum limit sum_j V_j (D_j - D_i)/2 : Hess W_ij (v_j - v_i)
 *           tends to div(D) . grad v.
 * In both V_i a_ij is symmetric in i, j, so sum_i V_i (L v)_i = 0 to round-off (no flux
 * leaves the body: the natural no-flux boundary of SPH). The corrections that make them exact
 * for quadratic fields (`correction: tensor` on lattices, `weights` on any cloud) keep that
 * symmetry; `positive` and `entropic` instead give each particle its own row of non-negative
 * weights exact for quadratic fields (a maximum principle; not symmetric); operator.c
 * describes them.
 *
 * Stability (the same rule as everywhere in cardiosph: a limit is either sub-stepped by the
 * plug-in or the kernel refuses a step above it, with the number):
 *   diffusion, explicit: dt <= 1 / max_i sum_j |a_ij| (the Gershgorin bound; exact for
 *                        non-negative weights). Refused above.
 *   reaction, explicit:  dt <= 2 / ((3 v_s^2 - 2 v_s)/tau_in + 1/tau_out), the forward-Euler
 *                        bound of the stiffest rate |df/dv| at w = 1 and v up to v_s: 1, or
 *                        the plateau v_s^2 (v_s - 1) = J tau_in to which the strongest
 *                        stimulus J can hold an undrained cell. Refused above with
 *                        `scheme: euler`; sub-stepped inside the step with `scheme: split`.
 * stable_dt reports cfl times the smaller of the limits that apply.
 */
#ifndef CSPH_EP_MS_H
#define CSPH_EP_MS_H

#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

enum { MS_PAIR = 0, MS_HESSIAN = 1 };
enum { MS_SPLIT = 0, MS_EULER = 1 };
enum { MS_HARMONIC = 0, MS_ARITHMETIC = 1 };
enum {
  MS_CORRECT_NONE = 0,
  MS_CORRECT_TENSOR = 1,
  MS_CORRECT_WEIGHTS = 2,
  MS_CORRECT_POSITIVE = 3,
  MS_CORRECT_ENTROPIC = 4
};
enum { MS_SET = 0, MS_SPHERE = 1, MS_BOX = 2, MS_APEX = 3 };

/* A region of particles: a tag set, a sphere, a box, or a sphere around the apex (the
   particle furthest along -axis). Used by the conductivity regions and the stimuli. */
typedef struct ms_zone {
  int shape;
  const char *set;
  double centre[3], radius, lo[3], hi[3], axis[3];
  double scale;                      /* regions: conductivity factor */
  double tau_close_scale;            /* regions: factor on tau_close (the APD) */
  double amplitude, duration, start; /* stimuli (1/s, s, s) */
  int repeat;                        /* stimuli: repeat at the cycle length */
} ms_zone;

typedef struct ms_cfg {
  double tau_in, tau_out, tau_open, tau_close, v_gate, v_threshold;
  double d_f, ar;
  double v_rest, v_peak; /* V for the V_m output */
  double v0, w0;         /* initial state */
  int op, scheme, correct, interface_mean;
  double cfl;
  csph_sub *kernel;
  double support_radius;
  int64_t neighbours;
  csph_list regions, stimuli;
  double cycle_length;
} ms_cfg;

/* The assembled operator: (L v)_i = sum_p a[p] (v[col[p]] - v[i]), p in [row[i], row[i+1]). */
typedef struct ms_matrix {
  csph_index n;
  const int64_t *row;     /* the neighbour list's offsets (owned by the kernel) */
  const csph_index *col;  /* its neighbour indices (owned by the kernel) */
  double *a;              /* one weight per pair (1/s), owned here */
  double gersh;           /* max_i sum_j |a_ij| (1/s) */
  int64_t negative;       /* entries below zero (anti-diffusive pairs; allowed, counted) */
  csph_index corrected;   /* particles whose moments were corrected */
  csph_index constrained; /* correction weights: particles whose moments were imposed */
  int cg_iterations;      /* correction weights: conjugate-gradient iterations */
  double cg_residual;     /* and the final relative residual */
  csph_index positive;    /* correction positive: rows replaced by a positive stencil */
  csph_index infeasible;  /* and rows for which none exists (kept as they were) */
  csph_index boundary;    /* of the positive rows, those with the no-flux conditions */
} ms_matrix;

/* The body's surface as its geometry knows it, per particle: the distance (m) to the nearest
   surface point and the outward unit normal there. Borrowed from the registry. */
typedef struct ms_wall {
  const double *distance, *normal;
} ms_wall;

/* Assembles the operator from the neighbour list, the reference positions and volumes,
   fibres (NULL: isotropic, which needs ar = 1) and conductivity scales s (NULL: all 1), with
   the moment correction of operator.c when `correct` is set; `wall` (NULL: unknown) places the
   positive corrections' no-flux conditions on the surface rather than at the particle.
   Returns CSPH_OK, CSPH_ERR_NOMEM, or CSPH_ERR_INPUT with *bad the first particle without
   neighbours. */
int ms_assemble(ms_matrix *m, int op, int correct, const csph_neighbours *nb, const double *X,
                const double *V, const double *fibre, const double *scale, const ms_wall *wall,
                int arithmetic, double d_f, double ar, csph_index *bad);
/* The operator's graph, over the conducting particles (scale > 0; all without scales): its
   connected components through positive weights, and the weakest row's sum of positive
   weights relative to the mean row's (a particle that barely exchanges current). */
int ms_structure(const ms_matrix *m, const double *scale, csph_index *components, double *weakest);
/* out_i = (L v)_i for all rows. */
void ms_apply(const ms_matrix *m, const double *v, double *out);
void ms_matrix_free(ms_matrix *m);

#endif
