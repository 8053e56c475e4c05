/*
 * The truncated prolate-spheroid shell of the ventricle plug-ins (MODEL.md section 8):
 *   x = c + (rs(t) sin u cos v, rs(t) sin u sin v, rl(t) cos u),   v in [-pi, pi],
 *   rs(t) = rs0 + (rs1 - rs0) t,  rl(t) likewise,  t in [0, 1] from the inner to the outer
 *   surface, u from -pi (apex) up to the base: the plane z = c_z + zb, or (angles) the ruled
 *   surface u = mu0 + (mu1 - mu0) t.
 * Its lattice: layers t = l/Nt; on each layer, rings equally spaced in meridional arc length
 * and about 2 pi rho / resolution particles per ring (one at the apex). Each particle owns the
 * cell [t +- dt/2] x [s +- ds/2] x [v +- pi/n]; volumes and surface areas are Gauss
 * quadratures of the exact map over that cell, so they partition the wall and its surfaces.
 */
#ifndef CSPH_GEO_SHELL_H
#define CSPH_GEO_SHELL_H

#include <cardiosph/plugin.h>

#include "geo.h"

typedef struct geo_shell {
  double rs0, rl0, rs1, rl1, zb; /* radii of the inner (0) and outer (1) surfaces; the base */
  int angles;                    /* the base is cut at u = mu0 + (mu1 - mu0) t, not at zb */
  double mu0, mu1;
  double centre[3]; /* c: where the spheroids' centre lies (zb is above it) */
} geo_shell;

double geo_shell_rs(const geo_shell *s, double t);
double geo_shell_rl(const geo_shell *s, double t);
/* Volume and lateral area of the spheroid (x^2+y^2)/a^2 + z^2/c^2 <= 1 below z = zb. */
double geo_cap_volume(double a, double c, double zb);
double geo_cap_area(double a, double c, double zb);
/* The base surface's area between the layers ta and tb. */
double geo_shell_base_area(const geo_shell *s, double ta, double tb);
/* The wall's volume, by quadrature (exact to round-off for the planar base too). */
double geo_shell_wall_volume(const geo_shell *s);
/* The layer t through a point at rho^2 = x^2 + y^2 and z, relative to the centre. */
double geo_shell_solve_t(const geo_shell *s, double rho2, double z);
/* The local frame e_circ = d x/d v and e_long = d x/d u, normalised, at (t, u, v). */
void geo_shell_frame(const geo_shell *s, double t, double u, double v, double ec[3], double el[3]);
/* The wall's outward unit normal on the layer t = 0 (into the cavity) or t = 1 (outwards). */
void geo_shell_normal(const geo_shell *s, double t, double u, double v, double n[3]);

enum { GEO_SHELL_ENDO = 1, GEO_SHELL_EPI = 2, GEO_SHELL_BASE = 4, GEO_SHELL_APEX = 8 };

/* One lattice particle: where it lies, its cell's volume, its coordinates and frame, and on
   which surfaces (`on`) its cell lies, with their outward normals and its share of their
   area: [0] inner (t = 0), [1] outer (t = 1), [2] base. APEX: the particle on the axis. */
typedef struct geo_shell_point {
  double x[3], volume, t, u, v, e_circ[3], e_long[3];
  unsigned on;
  double normal[3][3], area[3];
} geo_shell_point;

/* Adds a lattice particle to a cloud that has a transmural coordinate and a frame: its
   position, volume, t, e_circ and e_long (no sets). Returns its index, or -1 out of memory. */
csph_index geo_shell_push(geo_cloud *c, const geo_shell_point *p);

/* Called for every lattice particle, in a fixed order; a non-zero return stops the fill. */
typedef int (*geo_shell_emit)(void *ud, const geo_shell_point *p);
/* Fills the shell at spacing res; returns the first non-zero emit result, or -1 when out of
   memory, else 0. */
int geo_shell_lattice(const geo_shell *s, double res, geo_shell_emit emit, void *ud);

#endif
