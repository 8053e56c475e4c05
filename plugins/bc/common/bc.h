/*
 * Shared by the boundary-condition plug-ins: which particles a BC holds (a set, or the
 * particles within a tolerance of a plane) and along which directions (all three, the
 * plane's or the set's normal, or one axis), and imposing a prescribed displacement u(t).
 */
#ifndef CSPH_BC_COMMON_H
#define CSPH_BC_COMMON_H

#include <math.h>
#include <stddef.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h> /* BC_SELECT_PARAMS rows */

typedef struct bc_select_cfg {
  const char *set;
  double plane_point[3], plane_normal[3], tolerance;
  int components; /* BC_ALL, BC_NORMAL, BC_X, BC_Y, BC_Z */
} bc_select_cfg;

enum { BC_ALL = 0, BC_NORMAL = 1, BC_X = 2, BC_Y = 3, BC_Z = 4 };

#define BC_SELECT_PARAMS(type, m)                                                                  \
  CSPH_PARAM_STRING("set", type, m.set, NULL,                                                      \
                    "Set of particles held (e.g. base, x0); without it, the plane below selects "  \
                    "them."),                                                                      \
      CSPH_PARAM_VEC3("plane_point", type, m.plane_point, "[0, 0, 0]", "m",                        \
                      "A point of the selecting plane."),                                          \
      CSPH_PARAM_VEC3("plane_normal", type, m.plane_normal, "[0, 0, 0]", NULL,                     \
                      "Normal of the selecting plane; zero: select by set."),                      \
      CSPH_PARAM_REAL("tolerance", type, m.tolerance, "0 m", "m", 0, INFINITY,                     \
                      "Particles within this distance of the plane are held (needed with a "       \
                      "plane)."),                                                                  \
      CSPH_PARAM_CHOICE("components", type, m.components, "all", "all|normal|x|y|z",               \
                        "Held directions: all, the normal only (the plane's, or the set's "        \
                        "surface normals: sliding), or one axis.")

typedef struct bc_held {
  csph_ctx *ctx;
  csph_index n;
  csph_index *idx;
  double *dir; /* 3 per held particle for a single held direction; NULL: all directions */
  const double *X;
} bc_held;

/* Selects the held particles in init; errors name the BC's parameters. */
int bc_select(csph_ctx *ctx, const bc_select_cfg *c, bc_held *h);
void bc_held_free(bc_held *h);
/* Holds x = X + u, v = du, a = 0 along the held directions. */
void bc_impose(const bc_held *h, const double u[3], const double du[3], double *x, double *v,
               double *a);

/* The stable step of springs and dashpots of stiffness alpha A_k and damping beta A_k on the
   particles idx[k] (areas A_k) of masses m: 2 / max_k max(sqrt(alpha A_k / m), beta A_k / m),
   the bound of an explicit step on the stiffest particle's oscillator (RK4 is stable to 2.8
   for either); INFINITY without springs or dashpots. A stage of a quasi-static solve has no
   limit. */
double bc_spring_step(const csph_mech_stage *st, const csph_index *idx, const double *area,
                      csph_index n, double alpha, double beta, const double *mass);

#endif
