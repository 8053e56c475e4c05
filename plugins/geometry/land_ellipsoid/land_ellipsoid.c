/*
 * The truncated ellipsoid of Land et al. 2015 (problems 2 and 3), MODEL.md section 8:
 *   x = rs(t) sin u cos v,  y = rs(t) sin u sin v,  z = rl(t) cos u,   v in [-pi, pi],
 *   rs(t) = rs_endo + (rs_epi - rs_endo) t,  rl(t) likewise,  t in [0, 1] transmural,
 *   u from -pi (apex) up to the base plane z = base_z.
 * Land's values (mm): rs 7 -> 10, rl 17 -> 20, base at z = 5. `scale` multiplies every
 * length, so a realistic-size ventricle is the same plug-in. The base may instead be cut at
 * the angles u = base_angle_endo on the endocardium and base_angle_epi on the epicardium,
 * linear in t (the monoventricle of Arostica et al. 2025: -acos(5/17) and -acos(5/20) on
 * 25/90 and 35/97 mm radii), a ruled, not planar, base; lattice fill only. long_axis: x
 * turns the whole cloud so that the long axis is x (apex at -x): global (x, y, z) = local (z, x, y).
 *
 * lattice: layers t = l/Nt; on each layer, rings equally spaced in meridional arc length
 *   s (normalised to [0, 1]) and about 2 pi rho / resolution particles per ring (one at
 *   the apex). Each particle owns the cell [t +- dt/2] x [s +- ds/2] x [v +- pi/n];
 *   volumes and surface areas are Gauss quadratures of the exact map over that cell, so
 *   they partition the wall and its surfaces.
 * random: the thesis' method -- uniform random points in the bounding box at density
 *   1/resolution^3, kept when inside the wall; volumes and surface areas are the exact
 *   totals shared equally; surface sets are the particles within one resolution of the
 *   surface, with the exact normal of the surface point of the same (u, v).
 *
 * Sets: endo, epi, base (with outward normals and areas), apex (the particles on, or
 * within one resolution of, the long axis at the apex). On demand: transmural (t),
 * e_circ = d x/d v and e_long = d x/d u, normalised (the Land problem-3 fibre basis).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/geo.h"

typedef struct cfg {
  double scale, endo_short, endo_long, epi_short, epi_long, base_z, resolution;
  double angle_endo, angle_epi;
  int fill, axis;
  int64_t seed;
} cfg;

static const csph_param params[] = {
    {"scale", CSPH_P_REAL, offsetof(cfg, scale), "1", NULL, 0, 1e3, NULL,
     "Multiplies every length of the shape (not the resolution).", CSPH_PF_MIN_OPEN},
    {"endo_short", CSPH_P_REAL, offsetof(cfg, endo_short), "7 mm", "m", 0, INFINITY, NULL,
     "Endocardial short radius rs at t = 0.", CSPH_PF_MIN_OPEN},
    {"endo_long", CSPH_P_REAL, offsetof(cfg, endo_long), "17 mm", "m", 0, INFINITY, NULL,
     "Endocardial long radius rl at t = 0.", CSPH_PF_MIN_OPEN},
    {"epi_short", CSPH_P_REAL, offsetof(cfg, epi_short), "10 mm", "m", 0, INFINITY, NULL,
     "Epicardial short radius at t = 1.", CSPH_PF_MIN_OPEN},
    {"epi_long", CSPH_P_REAL, offsetof(cfg, epi_long), "20 mm", "m", 0, INFINITY, NULL,
     "Epicardial long radius at t = 1.", CSPH_PF_MIN_OPEN},
    {"base_z", CSPH_P_REAL, offsetof(cfg, base_z), "5 mm", "m", 0, 0, NULL,
     "Height of the base plane that truncates the ellipsoids."},
    {"resolution", CSPH_P_REAL, offsetof(cfg, resolution), "1 mm", "m", 0, INFINITY, NULL,
     "Particle spacing (after scaling).", CSPH_PF_MIN_OPEN},
    {"fill", CSPH_P_CHOICE, offsetof(cfg, fill), "lattice", NULL, 0, 0, "lattice|random",
     "lattice: layered, lattice-like cloud; random: the thesis' random cloud."},
    {"seed", CSPH_P_INT, offsetof(cfg, seed), "1", NULL, 0, 9.2e18, NULL,
     "Seed of the random fill."},
    CSPH_PARAM_REAL("base_angle_endo", cfg, angle_endo, "0 rad", "rad", -CSPH_PI, 0,
                    "With base_angle_epi: cut the base at this ellipsoidal angle u on the "
                    "endocardium (u = -pi at the apex) instead of the plane base_z."),
    CSPH_PARAM_REAL("base_angle_epi", cfg, angle_epi, "0 rad", "rad", -CSPH_PI, 0,
                    "The cut's angle on the epicardium; between them it is linear in t."),
    CSPH_PARAM_CHOICE("long_axis", cfg, axis, "z", "z|x",
                      "The long axis, apex at its negative end: z (Land), or x (Arostica et al. "
                      "2025: global (x, y, z) = local (z, x, y))."),
    {NULL},
};

static const csph_field_spec provides[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Transmural coordinate t: 0 at the endocardium, 1 at the epicardium.", CSPH_FF_OPTIONAL},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Circumferential unit vector (d x/d v normalised).", CSPH_FF_OPTIONAL},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Longitudinal unit vector, apex to base (d x/d u normalised).", CSPH_FF_OPTIONAL},
    {NULL},
};

enum { FILL_LATTICE = 0, FILL_RANDOM = 1 };

typedef struct shape {
  double rs0, rl0, rs1, rl1, zb;
  int angles; /* the base is cut at u = mu0 + (mu1 - mu0) t, not at z = zb */
  double mu0, mu1;
} shape;

typedef struct state {
  geo_cloud cloud;
  shape sh;
  double exact_volume, exact_cavity, exact_area[3]; /* endo, epi, base */
} state;

static double rs_of(const shape *s, double t) { return s->rs0 + (s->rs1 - s->rs0) * t; }
static double rl_of(const shape *s, double t) { return s->rl0 + (s->rl1 - s->rl0) * t; }
static double umax_of(const shape *s, double t) {
  return s->angles ? s->mu0 + (s->mu1 - s->mu0) * t : -acos(s->zb / rl_of(s, t));
}

/* ---- analytic values --------------------------------------------------------------- */

/* Volume of the spheroid (x^2+y^2)/a^2 + z^2/c^2 <= 1 below z = zb. */
static double cap_volume(double a, double c, double zb) {
  return CSPH_PI * a * a / (c * c) * (c * c * zb - zb * zb * zb / 3 + 2 * c * c * c / 3);
}

/* Area of that spheroid's surface below z = zb: 2 pi (a/c) int sqrt(c^2 - e2 z^2) dz. */
static double cap_area(double a, double c, double zb) {
  double e2 = 1 - a * a / (c * c);
  double lo = -c, hi = zb, F;
  if (fabs(e2) < 1e-12) return 2 * CSPH_PI * a * (zb + c);
  if (e2 > 0) {
    double e = sqrt(e2);
#define PRIM(z) (0.5 * ((z)*sqrt(c * c - e2 * (z) * (z)) + c * c / e * asin(e * (z) / c)))
    F = PRIM(hi) - PRIM(lo);
#undef PRIM
  } else {
    double k = sqrt(-e2);
#define PRIM(z) (0.5 * ((z)*sqrt(c * c + k * k * (z) * (z)) + c * c / k * asinh(k * (z) / c)))
    F = PRIM(hi) - PRIM(lo);
#undef PRIM
  }
  return 2 * CSPH_PI * (a / c) * F;
}

static double base_rho2(const shape *s, double t) {
  double rs = rs_of(s, t), rl = rl_of(s, t);
  return rs * rs * (1 - s->zb * s->zb / (rl * rl));
}

/* ---- meridional arc length --------------------------------------------------------- */

enum { ARC_SAMPLES = 4096 };

typedef struct arc {
  double t, u0, du, length;
  double cum[ARC_SAMPLES + 1];
} arc;

static double speed(const shape *s, double t, double u) {
  double rs = rs_of(s, t), rl = rl_of(s, t);
  return sqrt(rs * rs * cos(u) * cos(u) + rl * rl * sin(u) * sin(u));
}

static void arc_build(arc *a, const shape *s, double t) {
  a->t = t;
  a->u0 = -CSPH_PI;
  a->du = (umax_of(s, t) + CSPH_PI) / ARC_SAMPLES;
  a->cum[0] = 0;
  double prev = speed(s, t, a->u0);
  for (int k = 1; k <= ARC_SAMPLES; k++) {
    double mid = speed(s, t, a->u0 + (k - 0.5) * a->du);
    double next = speed(s, t, a->u0 + k * a->du);
    a->cum[k] = a->cum[k - 1] + a->du * (prev + 4 * mid + next) / 6; /* Simpson */
    prev = next;
  }
  a->length = a->cum[ARC_SAMPLES];
}

/* u at normalised arc length s in [0, 1]. */
static double arc_u(const arc *a, double s) {
  double target = s * a->length;
  int lo = 0, hi = ARC_SAMPLES;
  while (hi - lo > 1) {
    int mid = (lo + hi) / 2;
    if (a->cum[mid] <= target)
      lo = mid;
    else
      hi = mid;
  }
  double seg = a->cum[hi] - a->cum[lo];
  double f = seg > 0 ? (target - a->cum[lo]) / seg : 0;
  return a->u0 + (lo + f) * a->du;
}

static const double gauss_x[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                  0.8611363115940526};
static const double gauss_w[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                  0.3478548451374538};

/* |det d x / d(u, v, t)| */
static double jac_uvt(const shape *s, double t, double u) {
  double rs = rs_of(s, t), rl = rl_of(s, t), drs = s->rs1 - s->rs0, drl = s->rl1 - s->rl0;
  double su = sin(u), cu = cos(u);
  return fabs(rs * su * (rs * drl * cu * cu + rl * drs * su * su));
}

static void point(const shape *s, double t, double u, double v, double x[3]) {
  double rs = rs_of(s, t), rl = rl_of(s, t);
  x[0] = rs * sin(u) * cos(v);
  x[1] = rs * sin(u) * sin(v);
  x[2] = rl * cos(u);
}

static void frame(const shape *s, double t, double u, double v, double ec[3], double el[3]) {
  double rs = rs_of(s, t), rl = rl_of(s, t);
  ec[0] = sin(v); /* d x/d v / |d x/d v| for sin u < 0, also the limit on the axis */
  ec[1] = -cos(v);
  ec[2] = 0;
  double xu[3] = {rs * cos(u) * cos(v), rs * cos(u) * sin(v), -rl * sin(u)};
  double m = sqrt(xu[0] * xu[0] + xu[1] * xu[1] + xu[2] * xu[2]);
  for (int a = 0; a < 3; a++) el[a] = xu[a] / m;
}

/* Outward normal of the wall on layer t (t = 0: into the cavity; t = 1: outwards). */
static void surface_normal(const shape *s, double t, double u, double v, double n[3]) {
  double rs = rs_of(s, t), rl = rl_of(s, t), p[3];
  point(s, t, u, v, p);
  double g[3] = {p[0] / (rs * rs), p[1] / (rs * rs), p[2] / (rl * rl)};
  double m = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  double sign = t < 0.5 ? -1 : 1;
  for (int a = 0; a < 3; a++) n[a] = sign * g[a] / m;
}

/* The base surface u = umax(t): its area between ta and tb (2 pi int |x_t x x_v| dt, by
   Gauss with central differences) and its unit normal at (t, v), pointing to the base side. */
static void base_tangents(const shape *s, double t, double v, double n[3]) {
  const double h = 1e-6;
  double a[3], b[3], c[3], d[3], xt[3], xv[3];
  point(s, fmin(t + h, 1), umax_of(s, fmin(t + h, 1)), v, a);
  point(s, fmax(t - h, 0), umax_of(s, fmax(t - h, 0)), v, b);
  point(s, t, umax_of(s, t), v + h, c);
  point(s, t, umax_of(s, t), v - h, d);
  double ht = fmin(t + h, 1) - fmax(t - h, 0);
  for (int q = 0; q < 3; q++) {
    xt[q] = (a[q] - b[q]) / ht;
    xv[q] = (c[q] - d[q]) / (2 * h);
  }
  csph_v3_cross(xt, xv, n);
}

static double base_area(const shape *s, double ta, double tb) {
  if (!s->angles) return CSPH_PI * (base_rho2(s, tb) - base_rho2(s, ta)); /* an annulus */
  double sum = 0, n[3];
  for (int g = 0; g < 4; g++) {
    base_tangents(s, 0.5 * (ta + tb) + 0.5 * (tb - ta) * gauss_x[g], 0, n);
    sum += gauss_w[g] * csph_v3_norm(n);
  }
  return 2 * CSPH_PI * 0.5 * (tb - ta) * sum;
}

static void base_normal(const shape *s, double t, double v, double n[3]) {
  if (!s->angles) {
    n[0] = n[1] = 0;
    n[2] = 1;
    return;
  }
  base_tangents(s, t, v, n);
  double m = csph_v3_norm(n), sign = n[2] < 0 ? -1 : 1; /* the base faces +z */
  for (int q = 0; q < 3; q++) n[q] *= sign / m;
}

static void push_frame(geo_cloud *c, csph_index i, const shape *s, double t, double u, double v) {
  c->transmural[i] = t;
  frame(s, t, u, v, c->e_circ + 3 * i, c->e_long + 3 * i);
}

/* ---- fills ------------------------------------------------------------------------- */

static int fill_lattice(state *st, double res) {
  const shape *s = &st->sh;
  geo_cloud *c = &st->cloud;
  int Nt = (int)fmax(1, round((s->rs1 - s->rs0) / res));
  double dt = 1.0 / Nt;
  arc *a = malloc(sizeof *a * 5); /* the layer's arc and four Gauss layers of its slab */
  if (a == NULL) return -1;
  for (int l = 0; l <= Nt; l++) {
    double t = l * dt, ta = fmax(0, t - dt / 2), tb = fmin(1, t + dt / 2);
    arc_build(&a[0], s, t);
    for (int g = 0; g < 4; g++)
      arc_build(&a[1 + g], s, 0.5 * (ta + tb) + 0.5 * (tb - ta) * gauss_x[g]);
    int Ns = (int)fmax(2, round(a[0].length / res));
    double ds = 1.0 / Ns;
    for (int j = 0; j <= Ns; j++) {
      double sj = j * ds, sa = fmax(0, sj - ds / 2), sb = fmin(1, sj + ds / 2);
      double u = arc_u(&a[0], sj);
      double rho = rs_of(s, t) * fabs(sin(u));
      int n = j == 0 ? 1 : (int)fmax(3, round(2 * CSPH_PI * rho / res));
      /* Volume of the ring's cell: 2 pi int int |J_uvt| du/ds ds dt, du/ds = L / |x_u|. */
      double ring = 0;
      for (int gt = 0; gt < 4; gt++) {
        const arc *at = &a[1 + gt];
        for (int gs = 0; gs < 4; gs++) {
          double sq = 0.5 * (sa + sb) + 0.5 * (sb - sa) * gauss_x[gs];
          double uq = arc_u(at, sq);
          ring +=
              gauss_w[gt] * gauss_w[gs] * jac_uvt(s, at->t, uq) * at->length / speed(s, at->t, uq);
        }
      }
      ring *= 2 * CSPH_PI * 0.25 * (tb - ta) * (sb - sa);
      /* Surface area of the ring's cell on t = 0 or t = 1: 2 pi L rs int |sin u| ds. */
      double surf = 0;
      if (l == 0 || l == Nt) {
        for (int gs = 0; gs < 4; gs++) {
          double sq = 0.5 * (sa + sb) + 0.5 * (sb - sa) * gauss_x[gs];
          surf += gauss_w[gs] * fabs(sin(arc_u(&a[0], sq)));
        }
        surf *= 2 * CSPH_PI * a[0].length * rs_of(s, t) * 0.5 * (sb - sa);
      }
      double base = base_area(s, ta, tb);
      for (int k = 0; k < n; k++) {
        double v = n == 1 ? 0 : -CSPH_PI + (k + 0.5 + 0.5 * (j % 2)) * 2 * CSPH_PI / n;
        if (v >= CSPH_PI) v -= 2 * CSPH_PI;
        double x[3], nrm[3];
        point(s, t, u, v, x);
        csph_index i = geo_push(c, x, ring / n);
        if (i < 0) goto oom;
        push_frame(c, i, s, t, u, v);
        if (l == 0) {
          surface_normal(s, 0, u, v, nrm);
          if (geo_tag(c, "endo", i, nrm, surf / n)) goto oom;
        }
        if (l == Nt) {
          surface_normal(s, 1, u, v, nrm);
          if (geo_tag(c, "epi", i, nrm, surf / n)) goto oom;
        }
        if (j == Ns) {
          base_normal(s, t, v, nrm);
          if (geo_tag(c, "base", i, nrm, base / n)) goto oom;
        }
        if (j == 0 && geo_tag(c, "apex", i, NULL, 0)) goto oom;
      }
    }
  }
  free(a);
  return 0;
oom:
  free(a);
  return -1;
}

/* Transmural coordinate of a point inside the wall: F(t) = rho^2/rs^2 + z^2/rl^2 = 1. */
static double solve_t(const shape *s, double rho2, double z) {
  double lo = 0, hi = 1;
  for (int it = 0; it < 60; it++) {
    double mid = 0.5 * (lo + hi), rs = rs_of(s, mid), rl = rl_of(s, mid);
    if (rho2 / (rs * rs) + z * z / (rl * rl) > 1)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

static int fill_random(state *st, double res, uint64_t seed) {
  const shape *s = &st->sh;
  geo_cloud *c = &st->cloud;
  double lo[3] = {-s->rs1, -s->rs1, -s->rl1}, hi[3] = {s->rs1, s->rs1, s->zb};
  double box = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  double count = round(box / (res * res * res));
  if (count > 2e9) return -1;
  geo_rng r;
  geo_rng_seed(&r, seed);
  double *uvt = NULL;
  csph_index cap = 0;
  for (double q = 0; q < count; q++) {
    double x[3];
    for (int a = 0; a < 3; a++) x[a] = lo[a] + (hi[a] - lo[a]) * geo_rng_uniform(&r);
    double rho2 = x[0] * x[0] + x[1] * x[1];
    if (x[2] > s->zb) continue;
    if (rho2 / (s->rs1 * s->rs1) + x[2] * x[2] / (s->rl1 * s->rl1) > 1) continue;
    if (rho2 / (s->rs0 * s->rs0) + x[2] * x[2] / (s->rl0 * s->rl0) < 1) continue;
    csph_index i = geo_push(c, x, 0);
    if (i < 0) goto oom;
    if (i >= cap) {
      cap = cap ? 2 * cap : 4096;
      double *nu = realloc(uvt, sizeof *nu * 3 * (size_t)cap);
      if (nu == NULL) goto oom;
      uvt = nu;
    }
    double t = solve_t(s, rho2, x[2]);
    double cz = x[2] / rl_of(s, t);
    double u = -acos(cz > 1 ? 1 : cz < -1 ? -1 : cz);
    double v = atan2(x[1], x[0]) - CSPH_PI;
    if (v < -CSPH_PI) v += 2 * CSPH_PI;
    uvt[3 * i] = u;
    uvt[3 * i + 1] = v;
    uvt[3 * i + 2] = t;
    push_frame(c, i, s, t, u, v);
  }
  if (c->n == 0) goto oom;
  double w = s->rs1 - s->rs0;
  csph_index n_endo = 0, n_epi = 0, n_base = 0;
  for (csph_index i = 0; i < c->n; i++) {
    c->V[i] = st->exact_volume / c->n;
    double t = uvt[3 * i + 2];
    n_endo += t * w < res;
    n_epi += (1 - t) * w < res;
    n_base += s->zb - c->X[3 * i + 2] < res;
  }
  for (csph_index i = 0; i < c->n; i++) {
    double u = uvt[3 * i], v = uvt[3 * i + 1], t = uvt[3 * i + 2], nrm[3];
    const double *x = c->X + 3 * i;
    if (t * w < res) {
      surface_normal(s, 0, u, v, nrm);
      if (geo_tag(c, "endo", i, nrm, st->exact_area[0] / n_endo)) goto oom;
    }
    if ((1 - t) * w < res) {
      surface_normal(s, 1, u, v, nrm);
      if (geo_tag(c, "epi", i, nrm, st->exact_area[1] / n_epi)) goto oom;
    }
    if (s->zb - x[2] < res) {
      const double up[3] = {0, 0, 1};
      if (geo_tag(c, "base", i, up, st->exact_area[2] / n_base)) goto oom;
    }
    if (x[0] * x[0] + x[1] * x[1] < res * res && x[2] < -s->rl0 + res &&
        geo_tag(c, "apex", i, NULL, 0))
      goto oom;
  }
  free(uvt);
  return 0;
oom:
  free(uvt);
  return -1;
}

enum { AXIS_Z = 0, AXIS_X = 1 };

/* The wall's volume, 2 pi int_0^1 int_{-pi}^{umax(t)} |J_uvt| du dt, by Gauss-Legendre on
   16 x 16 panels of 4 points. */
static double wall_volume(const shape *s) {
  double sum = 0;
  for (int pt = 0; pt < 16; pt++)
    for (int gt = 0; gt < 4; gt++) {
      double t = (pt + 0.5 + 0.5 * gauss_x[gt]) / 16, wt = gauss_w[gt] / 32;
      double u0 = -CSPH_PI, u1 = umax_of(s, t), inner = 0;
      for (int pu = 0; pu < 16; pu++)
        for (int gu = 0; gu < 4; gu++) {
          double u = u0 + (u1 - u0) * (pu + 0.5 + 0.5 * gauss_x[gu]) / 16;
          inner += gauss_w[gu] / 32 * (u1 - u0) * jac_uvt(s, t, u);
        }
      sum += wt * inner;
    }
  return 2 * CSPH_PI * sum;
}

/* Global (x, y, z) = local (z, x, y): the long axis becomes x, a right-handed turn. */
static void turn3(double *a) {
  double x = a[0], y = a[1], z = a[2];
  a[0] = z, a[1] = x, a[2] = y;
}

static void turn_to_x(geo_cloud *c) {
  for (csph_index i = 0; i < c->n; i++) {
    turn3(c->X + 3 * i);
    turn3(c->e_circ + 3 * i);
    turn3(c->e_long + 3 * i);
  }
  for (int k = 0; k < c->n_sets; k++)
    if (c->sets[k].normal)
      for (csph_index j = 0; j < c->sets[k].n; j++) turn3(c->sets[k].normal + 3 * j);
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  const cfg *c = config;
  state *st = calloc(1, sizeof *st);
  if (st == NULL) return CSPH_ERR_NOMEM;
  *out = st;
  shape *s = &st->sh;
  s->rs0 = c->scale * c->endo_short;
  s->rl0 = c->scale * c->endo_long;
  s->rs1 = c->scale * c->epi_short;
  s->rl1 = c->scale * c->epi_long;
  s->zb = c->scale * c->base_z;
  s->angles = c->angle_endo != 0 || c->angle_epi != 0;
  s->mu0 = c->angle_endo;
  s->mu1 = c->angle_epi;
  if (s->angles) {
    if (!(c->angle_endo < 0 && c->angle_epi < 0 && c->angle_endo > -CSPH_PI &&
          c->angle_epi > -CSPH_PI))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "base_angle_endo and base_angle_epi must both lie in (-pi, 0)");
    if (c->fill == FILL_RANDOM)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "a base cut at angles needs fill: lattice (the random fill cuts a "
                             "plane base_z)");
    s->zb = s->rl0 * cos(s->mu0); /* the endocardial rim, where the cavity's lid lies */
  }
  if (!(s->rs1 > s->rs0) || !(s->rl1 > s->rl0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the epicardium must enclose the endocardium: epi_short > endo_short "
                           "and epi_long > endo_long");
  if (!(s->zb > -s->rl0 && s->zb < s->rl0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "base_z = %g m must cut the endocardium: -endo_long < base_z < "
                           "endo_long",
                           s->zb);
  double n_est = (cap_volume(s->rs1, s->rl1, s->zb) - cap_volume(s->rs0, s->rl0, s->zb)) /
                 (c->resolution * c->resolution * c->resolution);
  if (n_est > 5e8)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "resolution %g m would make about %.3g particles",
                           c->resolution, n_est);
  double zb1 = s->angles ? s->rl1 * cos(s->mu1) : s->zb; /* the epicardial rim */
  st->exact_cavity = cap_volume(s->rs0, s->rl0, s->zb);
  st->exact_volume =
      s->angles ? wall_volume(s) : cap_volume(s->rs1, s->rl1, s->zb) - st->exact_cavity;
  st->exact_area[0] = cap_area(s->rs0, s->rl0, s->zb);
  st->exact_area[1] = cap_area(s->rs1, s->rl1, zb1);
  st->exact_area[2] = base_area(s, 0, 1);
  st->cloud.has = GEO_TRANSMURAL | GEO_FRAME;
  int rc = c->fill == FILL_RANDOM ? fill_random(st, c->resolution, (uint64_t)c->seed)
                                  : fill_lattice(st, c->resolution);
  if (rc != 0)
    return ctx->api->error(ctx, CSPH_ERR_NOMEM,
                           "cannot fill the ellipsoid (out of memory, or "
                           "no particle inside the wall)");
  if (c->axis == AXIS_X) turn_to_x(&st->cloud);
  return ctx->api->particles_add(ctx, st->cloud.n);
}

static int init(csph_ctx *ctx, void *state_) {
  state *st = state_;
  return geo_write(ctx, &st->cloud);
}

static int finalize(csph_ctx *ctx, void *state_) {
  state *st = state_;
  CSPH_TRY(geo_metrics(ctx, &st->cloud, NULL, 0, NULL));
  CSPH_TRY(ctx->api->metric(ctx, "volume_exact", st->exact_volume));
  CSPH_TRY(ctx->api->metric(ctx, "cavity_volume_exact", st->exact_cavity));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.endo", st->exact_area[0]));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.epi", st->exact_area[1]));
  CSPH_TRY(ctx->api->metric(ctx, "area_exact.base", st->exact_area[2]));
  return CSPH_OK;
}

static void destroy(void *state_) {
  state *st = state_;
  if (st == NULL) return;
  geo_free(&st->cloud);
  free(st);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/land_ellipsoid",
    .kind = CSPH_KIND_GEOMETRY,
    .summary = "Land et al. 2015 truncated ellipsoid (scalable LV), lattice-like or random "
               "cloud; sets endo, epi, base, apex",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
