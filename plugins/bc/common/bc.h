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

#endif
