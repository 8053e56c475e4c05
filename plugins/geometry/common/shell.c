/* The truncated prolate-spheroid shell; see shell.h. */
#include "shell.h"

#include <cardiosph/plugin_util.h>

#include <math.h>
#include <stdlib.h>

double geo_shell_rs(const geo_shell *s, double t) { return s->rs0 + (s->rs1 - s->rs0) * t; }
double geo_shell_rl(const geo_shell *s, double t) { return s->rl0 + (s->rl1 - s->rl0) * t; }
static double umax_of(const geo_shell *s, double t) {
  return s->angles ? s->mu0 + (s->mu1 - s->mu0) * t : -acos(s->zb / geo_shell_rl(s, t));
}

/* ---- analytic values --------------------------------------------------------------- */

/* Volume of the spheroid (x^2+y^2)/a^2 + z^2/c^2 <= 1 below z = zb. */
double geo_cap_volume(double a, double c, double zb) {
  return CSPH_PI * a * a / (c * c) * (c * c * zb - zb * zb * zb / 3 + 2 * c * c * c / 3);
}

/* Area of that spheroid's surface below z = zb: 2 pi (a/c) int sqrt(c^2 - e2 z^2) dz. */
double geo_cap_area(double a, double c, double zb) {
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

static double base_rho2(const geo_shell *s, double t) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t);
  return rs * rs * (1 - s->zb * s->zb / (rl * rl));
}

/* ---- meridional arc length --------------------------------------------------------- */

enum { ARC_SAMPLES = 4096 };

typedef struct arc {
  double t, u0, du, length;
  double cum[ARC_SAMPLES + 1];
} arc;

static double speed(const geo_shell *s, double t, double u) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t);
  return sqrt(rs * rs * cos(u) * cos(u) + rl * rl * sin(u) * sin(u));
}

static void arc_build(arc *a, const geo_shell *s, double t) {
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
static double jac_uvt(const geo_shell *s, double t, double u) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t), drs = s->rs1 - s->rs0,
         drl = s->rl1 - s->rl0;
  double su = sin(u), cu = cos(u);
  return fabs(rs * su * (rs * drl * cu * cu + rl * drs * su * su));
}

static void point(const geo_shell *s, double t, double u, double v, double x[3]) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t);
  x[0] = rs * sin(u) * cos(v);
  x[1] = rs * sin(u) * sin(v);
  x[2] = rl * cos(u);
}

void geo_shell_frame(const geo_shell *s, double t, double u, double v, double ec[3], double el[3]) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t);
  ec[0] = sin(v); /* d x/d v / |d x/d v| for sin u < 0, also the limit on the axis */
  ec[1] = -cos(v);
  ec[2] = 0;
  double xu[3] = {rs * cos(u) * cos(v), rs * cos(u) * sin(v), -rl * sin(u)};
  double m = sqrt(xu[0] * xu[0] + xu[1] * xu[1] + xu[2] * xu[2]);
  for (int a = 0; a < 3; a++) el[a] = xu[a] / m;
}

/* Outward normal of the wall on layer t (t = 0: into the cavity; t = 1: outwards). */
void geo_shell_normal(const geo_shell *s, double t, double u, double v, double n[3]) {
  double rs = geo_shell_rs(s, t), rl = geo_shell_rl(s, t), p[3];
  point(s, t, u, v, p);
  double g[3] = {p[0] / (rs * rs), p[1] / (rs * rs), p[2] / (rl * rl)};
  double m = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  double sign = t < 0.5 ? -1 : 1;
  for (int a = 0; a < 3; a++) n[a] = sign * g[a] / m;
}

/* The base surface u = umax(t): its area between ta and tb (2 pi int |x_t x x_v| dt, by
   Gauss with central differences) and its unit normal at (t, v), pointing to the base side. */
static void base_tangents(const geo_shell *s, double t, double v, double n[3]) {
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

double geo_shell_base_area(const geo_shell *s, double ta, double tb) {
  if (!s->angles) return CSPH_PI * (base_rho2(s, tb) - base_rho2(s, ta)); /* an annulus */
  double sum = 0, n[3];
  for (int g = 0; g < 4; g++) {
    base_tangents(s, 0.5 * (ta + tb) + 0.5 * (tb - ta) * gauss_x[g], 0, n);
    sum += gauss_w[g] * csph_v3_norm(n);
  }
  return 2 * CSPH_PI * 0.5 * (tb - ta) * sum;
}

static void base_normal(const geo_shell *s, double t, double v, double n[3]) {
  if (!s->angles) {
    n[0] = n[1] = 0;
    n[2] = 1;
    return;
  }
  base_tangents(s, t, v, n);
  double m = csph_v3_norm(n), sign = n[2] < 0 ? -1 : 1; /* the base faces +z */
  for (int q = 0; q < 3; q++) n[q] *= sign / m;
}

/* Transmural coordinate of a point inside the wall: F(t) = rho^2/rs^2 + z^2/rl^2 = 1. */
double geo_shell_solve_t(const geo_shell *s, double rho2, double z) {
  double lo = 0, hi = 1;
  for (int it = 0; it < 60; it++) {
    double mid = 0.5 * (lo + hi), rs = geo_shell_rs(s, mid), rl = geo_shell_rl(s, mid);
    if (rho2 / (rs * rs) + z * z / (rl * rl) > 1)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

/* The wall's volume, 2 pi int_0^1 int_{-pi}^{umax(t)} |J_uvt| du dt, by Gauss-Legendre on
   16 x 16 panels of 4 points. */
double geo_shell_wall_volume(const geo_shell *s) {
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

/* ---- the lattice ------------------------------------------------------------------- */

int geo_shell_lattice(const geo_shell *s, double res, geo_shell_emit emit, void *ud) {
  int Nt = (int)fmax(1, round((s->rs1 - s->rs0) / res));
  double dt = 1.0 / Nt;
  arc *a = malloc(sizeof *a * 5); /* the layer's arc and four Gauss layers of its slab */
  if (a == NULL) return -1;
  int rc = 0;
  for (int l = 0; l <= Nt && rc == 0; l++) {
    double t = l * dt, ta = fmax(0, t - dt / 2), tb = fmin(1, t + dt / 2);
    arc_build(&a[0], s, t);
    for (int g = 0; g < 4; g++)
      arc_build(&a[1 + g], s, 0.5 * (ta + tb) + 0.5 * (tb - ta) * gauss_x[g]);
    int Ns = (int)fmax(2, round(a[0].length / res));
    double ds = 1.0 / Ns;
    for (int j = 0; j <= Ns && rc == 0; j++) {
      double sj = j * ds, sa = fmax(0, sj - ds / 2), sb = fmin(1, sj + ds / 2);
      double u = arc_u(&a[0], sj);
      double rho = geo_shell_rs(s, t) * fabs(sin(u));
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
        surf *= 2 * CSPH_PI * a[0].length * geo_shell_rs(s, t) * 0.5 * (sb - sa);
      }
      double base = geo_shell_base_area(s, ta, tb);
      for (int k = 0; k < n && rc == 0; k++) {
        double v = n == 1 ? 0 : -CSPH_PI + (k + 0.5 + 0.5 * (j % 2)) * 2 * CSPH_PI / n;
        if (v >= CSPH_PI) v -= 2 * CSPH_PI;
        geo_shell_point p = {.volume = ring / n, .t = t, .u = u, .v = v};
        point(s, t, u, v, p.x);
        for (int q = 0; q < 3; q++) p.x[q] += s->centre[q];
        geo_shell_frame(s, t, u, v, p.e_circ, p.e_long);
        if (l == 0) {
          p.on |= GEO_SHELL_ENDO;
          geo_shell_normal(s, 0, u, v, p.normal[0]);
          p.area[0] = surf / n;
        }
        if (l == Nt) {
          p.on |= GEO_SHELL_EPI;
          geo_shell_normal(s, 1, u, v, p.normal[1]);
          p.area[1] = surf / n;
        }
        if (j == Ns) {
          p.on |= GEO_SHELL_BASE;
          base_normal(s, t, v, p.normal[2]);
          p.area[2] = base / n;
        }
        if (j == 0) p.on |= GEO_SHELL_APEX;
        rc = emit(ud, &p);
      }
    }
  }
  free(a);
  return rc;
}

csph_index geo_shell_push(geo_cloud *c, const geo_shell_point *p) {
  csph_index i = geo_push(c, p->x, p->volume);
  if (i < 0) return -1;
  c->transmural[i] = p->t;
  for (int q = 0; q < 3; q++) {
    c->e_circ[3 * i + q] = p->e_circ[q];
    c->e_long[3 * i + q] = p->e_long[q];
  }
  return i;
}
