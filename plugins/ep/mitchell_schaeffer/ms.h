/*
 * ep/mitchell_schaeffer: the monodomain Mitchell-Schaeffer model (MODEL.md section 3),
 *
 *   dv/dt = div(D grad v) + w v^2 (1 - v) / tau_in - v / tau_out + J_stim
 *   dw/dt = (1 - w) / tau_open   if v < v_gate,   -w / tau_close   otherwise
 *   D     = s d_f [ ar I + (1 - ar) f (x) f ],
 *
 * with s the per-particle conductivity scale of the scene's regions (1 outside them).
 *
 * Spatial operator: the SPH diffusion operator of plugins/common/diffusion.h, assembled once in
 * the reference configuration from each particle's tensor D_i = d_f [ar I + (1 - ar) f (x) f]
 * and the regions' scales s_i (harmonic pair means: a scar conducts nothing).
 *
 * Stability (the same rule as everywhere in cardiosph: a limit is either sub-stepped by the
 * plug-in or the kernel refuses a step above it, with the number):
 *   diffusion, explicit: dt <= 1 / max_i sum_j |a_ij| (the Gershgorin bound; exact for
 *                        non-negative weights). Refused above.
 *   reaction, explicit:  dt <= 2 / ((3 v_s^2 - 2 v_s)/tau_in + 1/tau_out), the forward-Euler
 *                        bound of the stiffest rate |df/dv| at w = 1 and v up to v_s: 1, or
 *                        the plateau v_s^2 (v_s - 1) = J tau_in to which the strongest
 *                        stimulus J can hold an undrained cell. Refused above with
 *                        `scheme: euler`; sub-stepped inside the step with `scheme: split`
 *                        and `imex`.
 *   diffusion, imex:     the pairs that make a row stiffer than MS_STIFF_ROW times the median
 *                        row (the largest weights of each such row, and their reverse pairs)
 *                        by backward Euler after the explicit rest: stable at the rest's limit,
 *                        which the typical particle sets, not a close pair of the cloud.
 * stable_dt reports cfl times the smaller of the limits that apply. `auto` takes `imex` where
 * that gains a factor MS_AUTO_RATIO in the step, and `split` elsewhere.
 */
#ifndef CSPH_EP_MS_H
#define CSPH_EP_MS_H

#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/diffusion.h"

/* The schemes, in the order of the `scheme` choice. */
enum { MS_AUTO = 0, MS_SPLIT = 1, MS_EULER = 2, MS_IMEX = 3 };
enum { MS_HARMONIC = 0, MS_ARITHMETIC = 1 };
enum { MS_LIE = 0, MS_STRANG = 1 }; /* the `splitting` choice */
/* The operator and correction choices are the diffusion's: DIFF_PAIR, DIFF_CORRECT_... */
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

/* imex: each row's explicit part is at most this many times the median row's sum of
   weights; auto takes imex where that gains this factor in the step (docs/VERIFICATION.md,
   "The implicit diffusion", measures both). */
#define MS_STIFF_ROW 1.0
#define MS_AUTO_RATIO 8.0

typedef struct ms_cfg {
  double tau_in, tau_out, tau_open, tau_close, v_gate, v_threshold;
  double d_f, ar;
  double v_rest, v_peak; /* V for the V_m output */
  double v0, w0;         /* initial state */
  int op, scheme, correct, interface_mean, splitting;
  double cfl, widen;
  double implicit_tolerance;
  int64_t implicit_max_iterations;
  csph_sub *kernel;
  double support_radius;
  int64_t neighbours;
  csph_list regions, stimuli;
  double cycle_length;
} ms_cfg;

#endif
