/* Geometry plug-ins, one suite each: counts, bounds, tags, exact normals and areas against
   formulas written here independently of the plug-ins, random fills, file readers. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h> /* ftruncate */

#include <zlib.h>

#include <cardiosph/plugin_util.h>

#include "session/session.h"
#include "testutil.h"

static const csk_pset *set(tu_run *r, const char *name) {
  const csk_pset *s = csk_reg_set_find(&r->s->reg, name);
  ck_assert_msg(s != NULL, "no set %s", name);
  return s;
}

static double sum(const double *v, csph_index n) {
  double s = 0;
  for (csph_index i = 0; i < n; i++) s += v[i];
  return s;
}

static tu_run ok_scene(const char *yaml) {
  tu_run r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

/* ---- geometry/land_beam -------------------------------------------------------------- */

START_TEST(beam_counts_match_the_thesis) {
  const int d[5] = {4, 5, 7, 9, 11}, count[5] = {1025, 1836, 4544, 9100, 15984};
  for (int k = 0; k < 3; k++) { /* the two largest are slow under sanitizers; same code */
    char yaml[128];
    snprintf(yaml, sizeof yaml, "beam: {plugin: geometry/land_beam, divisions: %d}\n", d[k]);
    tu_run r = ok_scene(yaml);
    ck_assert_int_eq(r.s->reg.n_owned, count[k]);
    tu_done(&r);
  }
}
END_TEST

START_TEST(beam_faces_exact) {
  tu_run r = ok_scene("beam: {plugin: geometry/land_beam, divisions: 4}\n");
  csph_index n = r.s->reg.n_owned;
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  ck_assert_double_eq_tol(sum(V, n), 10e-9, 1e-20);
  for (csph_index i = 0; i < n; i++) {
    ck_assert(X[3 * i] >= 0 && X[3 * i] <= 10e-3 + 1e-15);
    ck_assert(X[3 * i + 1] >= 0 && X[3 * i + 1] <= 1e-3 + 1e-15);
  }
  const char *faces[6] = {"x0", "x1", "y0", "y1", "z0", "z1"};
  const double area[6] = {1e-6, 1e-6, 1e-5, 1e-5, 1e-5, 1e-5};
  for (int f = 0; f < 6; f++) {
    const csk_pset *s = set(&r, faces[f]);
    int axis = f / 2;
    double plane = (f % 2) ? (axis == 0 ? 10e-3 : 1e-3) : 0;
    ck_assert_double_eq_tol(sum(s->area, s->n), area[f], 1e-12 * area[f]);
    for (csph_index k = 0; k < s->n; k++) {
      ck_assert_double_eq_tol(X[3 * s->index[k] + axis], plane, 1e-15);
      for (int a = 0; a < 3; a++)
        ck_assert_double_eq(s->normal[3 * k + a], a == axis ? (f % 2 ? 1 : -1) : 0);
    }
  }
  ck_assert_int_eq(set(&r, "x0")->n, 25); /* 5 x 5 nodes on the clamped face */
  tu_done(&r);
}
END_TEST

/* ---- geometry/box ------------------------------------------------------------------ */

START_TEST(box_vertex_and_centred) {
  tu_run r = ok_scene("g: {plugin: geometry/box, origin: [1 mm, 0, 0], size: [2 mm, 3 mm, 4 mm], "
                      "spacing: 1 mm}\n");
  ck_assert_int_eq(r.s->reg.n_owned, 3 * 4 * 5);
  ck_assert_double_eq_tol(sum(tu_field(r.s, "volume"), r.s->reg.n_owned), 24e-9, 1e-21);
  ck_assert_double_eq_tol(sum(set(&r, "z1")->area, set(&r, "z1")->n), 6e-6, 1e-18);
  tu_done(&r);
  r = ok_scene(
      "g: {plugin: geometry/box, size: [2 mm, 3 mm, 4 mm], spacing: 1 mm, fill: centred}\n");
  ck_assert_int_eq(r.s->reg.n_owned, 24);
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  for (csph_index i = 0; i < 24; i++) {
    ck_assert_double_eq_tol(V[i], 1e-9, 1e-21);
    ck_assert_double_eq_tol(fmod(X[3 * i] * 1e3, 1.0), 0.5, 1e-9);
  }
  ck_assert_int_eq(set(&r, "x0")->n, 12);
  ck_assert_double_eq_tol(sum(set(&r, "x0")->area, 12), 12e-6, 1e-18);
  tu_done(&r);
}
END_TEST

START_TEST(box_random) {
  tu_run r = ok_scene("g: {plugin: geometry/box, size: [10 mm, 5 mm, 4 mm], spacing: 0.5 mm, "
                      "fill: random, seed: 3}\n");
  csph_index n = r.s->reg.n_owned;
  ck_assert_int_eq(n, 1600);
  ck_assert_double_eq_tol(sum(tu_field(r.s, "volume"), n), 200e-9, 1e-18);
  const csk_pset *s = set(&r, "y1");
  ck_assert_int_gt(s->n, 10);
  ck_assert_double_eq_tol(sum(s->area, s->n), 40e-6, 1e-15);
  const double *X = tu_field(r.s, "X");
  for (csph_index k = 0; k < s->n; k++) {
    ck_assert(X[3 * s->index[k] + 1] > 4.75e-3);
    ck_assert_double_eq(s->normal[3 * k + 1], 1);
  }
  double first = X[0];
  tu_done(&r);
  r = ok_scene("g: {plugin: geometry/box, size: [10 mm, 5 mm, 4 mm], spacing: 0.5 mm, "
               "fill: random, seed: 3}\n");
  ck_assert_double_eq(tu_field(r.s, "X")[0], first); /* the seed reproduces the cloud */
  tu_done(&r);
  /* Relaxed: the same count, Voronoi volumes that fill the box, no pair closer than 0.7
     spacings (the uniform random cloud above has a pair 0.023 spacings apart), faces
     tagged. */
  r = ok_scene("g: {plugin: geometry/box, size: [10 mm, 5 mm, 4 mm], spacing: 0.5 mm, "
               "fill: blue_noise, seed: 3}\n");
  n = r.s->reg.n_owned;
  ck_assert_int_eq(n, 1600);
  const double *V = tu_field(r.s, "volume");
  ck_assert_double_eq_tol(sum(V, n), 200e-9, 1e-18);
  X = tu_field(r.s, "X");
  double dmin = INFINITY;
  for (csph_index i = 0; i < n; i++) {
    ck_assert(V[i] > 0);
    for (int a = 0; a < 3; a++)
      ck_assert(X[3 * i + a] > 0 && X[3 * i + a] < (a ? a == 1 ? 5e-3 : 4e-3 : 10e-3));
    for (csph_index j = 0; j < i; j++) {
      double d[3] = {X[3 * i] - X[3 * j], X[3 * i + 1] - X[3 * j + 1], X[3 * i + 2] - X[3 * j + 2]};
      dmin = fmin(dmin, csph_v3_norm(d));
    }
  }
  fprintf(stderr, "box, blue noise: smallest distance %.3f spacings\n", dmin / 0.5e-3);
  ck_assert_double_gt(dmin, 0.7 * 0.5e-3);
  s = set(&r, "x0");
  ck_assert_int_gt(s->n, 40);
  ck_assert_double_eq_tol(sum(s->area, s->n), 20e-6, 1e-15);
  tu_done(&r);
}
END_TEST

/* ---- geometry/land_ellipsoid ------------------------------------------------------- */

/* Independent of the plug-in: the truncated spheroid (x^2+y^2)/a^2 + z^2/c^2 = 1, z <= zb. */
static double spheroid_volume(double a, double c, double zb) {
  return TU_PI * a * a * (zb + c) - TU_PI * a * a / (3 * c * c) * (zb * zb * zb + c * c * c);
}

static double spheroid_area(double a, double c, double zb) {
  /* 2 pi int rho sqrt(1 + rho'^2) dz, Gauss-Legendre on many panels. */
  static const double x[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                              0.8611363115940526},
                      w[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                              0.3478548451374538};
  double s = 0;
  int panels = 20000;
  for (int p = 0; p < panels; p++) {
    double lo = -c + (zb + c) * p / panels, hi = -c + (zb + c) * (p + 1) / panels;
    for (int q = 0; q < 4; q++) {
      double z = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x[q];
      s += 0.5 * (hi - lo) * w[q] * 2 * TU_PI * (a / c) *
           sqrt(c * c - (1 - a * a / (c * c)) * z * z);
    }
  }
  return s;
}

static void check_land_ellipsoid(tu_run *r, double scale, int lattice, double res) {
  double rs0 = 7e-3 * scale, rl0 = 17e-3 * scale, rs1 = 10e-3 * scale, rl1 = 20e-3 * scale,
         zb = 5e-3 * scale;
  csph_index n = r->s->reg.n_owned;
  const double *X = tu_field(r->s, "X"), *V = tu_field(r->s, "volume");
  double wall = spheroid_volume(rs1, rl1, zb) - spheroid_volume(rs0, rl0, zb);
  ck_assert_msg(fabs(sum(V, n) / wall - 1) < 1e-6, "volume %g, exact %g", sum(V, n), wall);
  double tol = 1e-9;
  for (csph_index i = 0; i < n; i++) {
    const double *x = X + 3 * i;
    double rho2 = x[0] * x[0] + x[1] * x[1];
    ck_assert(x[2] <= zb * (1 + tol));
    ck_assert(rho2 / (rs0 * rs0) + x[2] * x[2] / (rl0 * rl0) >= 1 - tol);
    ck_assert(rho2 / (rs1 * rs1) + x[2] * x[2] / (rl1 * rl1) <= 1 + tol);
  }
  double endo_area = spheroid_area(rs0, rl0, zb), epi_area = spheroid_area(rs1, rl1, zb);
  double base_area =
      TU_PI * (rs1 * rs1 * (1 - zb * zb / (rl1 * rl1)) - rs0 * rs0 * (1 - zb * zb / (rl0 * rl0)));
  const char *names[3] = {"endo", "epi", "base"};
  double want[3] = {endo_area, epi_area, base_area};
  for (int k = 0; k < 3; k++) {
    const csk_pset *s = set(r, names[k]);
    double got = sum(s->area, s->n);
    ck_assert_msg(fabs(got / want[k] - 1) < 1e-6, "%s area %g, exact %g (the issue asks 1%%)",
                  names[k], got, want[k]);
    for (csph_index q = 0; q < s->n; q++) {
      const double *nq = s->normal + 3 * q, *x = X + 3 * s->index[q];
      ck_assert_double_eq_tol(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2], 1, 1e-12);
      if (k == 2) {
        ck_assert_double_eq(nq[2], 1);
        if (lattice) ck_assert_double_eq_tol(x[2], zb, 1e-15);
      } else if (lattice) {
        /* On the surface, with the outward normal of the wall. */
        double a = k ? rs1 : rs0, c = k ? rl1 : rl0, sign = k ? 1 : -1;
        double F = (x[0] * x[0] + x[1] * x[1]) / (a * a) + x[2] * x[2] / (c * c);
        ck_assert_double_eq_tol(F, 1, 1e-12);
        double g[3] = {x[0] / (a * a), x[1] / (a * a), x[2] / (c * c)};
        double m = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        for (int b = 0; b < 3; b++) ck_assert_double_eq_tol(nq[b], sign * g[b] / m, 1e-12);
      }
    }
  }
  const csk_pset *apex = set(r, "apex");
  ck_assert_int_gt(apex->n, 0);
  ck_assert_ptr_null(apex->normal);
  for (csph_index q = 0; q < apex->n; q++) {
    const double *x = X + 3 * apex->index[q];
    ck_assert(sqrt(x[0] * x[0] + x[1] * x[1]) < res * (1 + 1e-9) && x[2] < 0);
  }
}

START_TEST(ellipsoid_lattice) {
  tu_run r = ok_scene(
      "g: {plugin: geometry/land_ellipsoid}\noutput: {fields: [transmural, e_circ, e_long]}\n");
  check_land_ellipsoid(&r, 1, 1, 1e-3);
  const double *t = tu_field(r.s, "transmural"), *ec = tu_field(r.s, "e_circ"),
               *el = tu_field(r.s, "e_long");
  const csk_pset *endo = set(&r, "endo"), *epi = set(&r, "epi");
  for (csph_index q = 0; q < endo->n; q++) ck_assert_double_eq(t[endo->index[q]], 0);
  for (csph_index q = 0; q < epi->n; q++) ck_assert_double_eq(t[epi->index[q]], 1);
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    const double *c = ec + 3 * i, *l = el + 3 * i;
    ck_assert_double_eq_tol(c[0] * l[0] + c[1] * l[1] + c[2] * l[2], 0, 1e-12);
    ck_assert_double_eq_tol(l[0] * l[0] + l[1] * l[1] + l[2] * l[2], 1, 1e-12);
    ck_assert(t[i] >= 0 && t[i] <= 1);
  }
  csph_index n1 = r.s->reg.n_owned;
  tu_done(&r);
  r = ok_scene("g: {plugin: geometry/land_ellipsoid, resolution: 0.5 mm}\n");
  double ratio = (double)r.s->reg.n_owned / n1;
  ck_assert_msg(ratio > 6 && ratio < 9, "halving the spacing multiplied the count by %g", ratio);
  check_land_ellipsoid(&r, 1, 1, 0.5e-3);
  tu_done(&r);
}
END_TEST

START_TEST(ellipsoid_scaled) {
  tu_run r = ok_scene("g: {plugin: geometry/land_ellipsoid, scale: 3, resolution: 3 mm}\n");
  check_land_ellipsoid(&r, 3, 1, 3e-3);
  tu_done(&r);
}
END_TEST

START_TEST(ellipsoid_random) {
  tu_run r = ok_scene("g: {plugin: geometry/land_ellipsoid, fill: random, seed: 5}\n");
  double wall = spheroid_volume(10e-3, 20e-3, 5e-3) - spheroid_volume(7e-3, 17e-3, 5e-3);
  double expect = wall / 1e-9; /* particles at density 1 / resolution^3 */
  ck_assert_msg(fabs(r.s->reg.n_owned / expect - 1) < 0.05, "%d particles, expected about %g",
                (int)r.s->reg.n_owned, expect);
  check_land_ellipsoid(&r, 1, 0, 1e-3);
  tu_done(&r);
  /* relaxed: the wall's volume / resolution^3 particles, and no pair closer than 0.7 of it */
  r = ok_scene("g: {plugin: geometry/land_ellipsoid, fill: blue_noise, seed: 5}\n");
  csph_index n = r.s->reg.n_owned;
  ck_assert_int_eq(n, (csph_index)round(expect));
  check_land_ellipsoid(&r, 1, 0, 1e-3);
  const double *X = tu_field(r.s, "X");
  double dmin = INFINITY;
  for (csph_index i = 0; i < n; i++)
    for (csph_index j = 0; j < i; j++) {
      double d[3] = {X[3 * i] - X[3 * j], X[3 * i + 1] - X[3 * j + 1], X[3 * i + 2] - X[3 * j + 2]};
      dmin = fmin(dmin, csph_v3_norm(d));
    }
  fprintf(stderr, "ellipsoid, blue noise: %d particles, smallest distance %.3f mm\n", (int)n,
          1e3 * dmin);
  ck_assert_double_gt(dmin, 0.7e-3);
  tu_done(&r);
}
END_TEST

START_TEST(ellipsoid_bad_shape) {
  tu_run r = tu_scene("g: {plugin: geometry/land_ellipsoid, epi_short: 6 mm}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "the epicardium must enclose the endocardium");
  tu_done(&r);
  r = tu_scene("g: {plugin: geometry/land_ellipsoid, base_z: 18 mm}\n", NULL, 0);
  tu_assert_error_has(r.s, "must cut the endocardium");
  tu_done(&r);
}
END_TEST

START_TEST(ellipsoid_indicator_surfaces) {
  /* The SPH indicator-gradient estimate against the exact surfaces of the same cloud. */
  const char *yaml = "g: {plugin: geometry/land_ellipsoid, resolution: 0.75 mm}\n"
                     "sph: {neighbours: 40, surfaces: %s}\n"
                     "probe: {plugin: test/surface_probe, set: %s}\n";
  const char *sets[3] = {"endo", "epi", "base"};
  for (int k = 0; k < 3; k++) {
    char a[512], b[512];
    snprintf(a, sizeof a, yaml, "geometry", sets[k]);
    snprintf(b, sizeof b, yaml, "indicator", sets[k]);
    tu_run exact = ok_scene(a), est = ok_scene(b);
    const double *n0 = tu_field(exact.s, "set_normal"), *n1 = tu_field(est.s, "set_normal");
    const double *a0 = tu_field(exact.s, "set_area"), *a1 = tu_field(est.s, "set_area");
    const csk_pset *s = set(&exact, sets[k]);
    double worst = 0, mean = 0, A0 = 0, A1 = 0;
    for (csph_index q = 0; q < s->n; q++) {
      csph_index i = s->index[q];
      double c =
          n0[3 * i] * n1[3 * i] + n0[3 * i + 1] * n1[3 * i + 1] + n0[3 * i + 2] * n1[3 * i + 2];
      double ang = acos(fmin(1, c)) * 180 / TU_PI;
      worst = fmax(worst, ang);
      mean += ang / s->n;
      A0 += a0[i];
      A1 += a1[i];
    }
    fprintf(stderr, "indicator %s: normals mean %.2f deg, worst %.2f deg; area %.4f of exact\n",
            sets[k], mean, worst, A1 / A0);
    /* Measured at 0.75 mm: mean 0.1-0.8 deg, worst 0.8-3.6 deg, areas within 0.3%. */
    ck_assert_msg(mean < 1.5 && worst < 6, "%s: normal error mean %g, worst %g deg", sets[k], mean,
                  worst);
    ck_assert_msg(fabs(A1 / A0 - 1) < 0.01, "%s: area ratio %g", sets[k], A1 / A0);
    /* the estimate went into the exact surface's arrays: a pointer taken before stays valid */
    ck_assert_double_eq(tu_metric(est.s, "probe.kept_address"), 1);
    tu_done(&exact);
    tu_done(&est);
  }
}
END_TEST

/* ---- geometry/point_cloud ---------------------------------------------------------- */

static tu_run cloud_scene(const char *file, const char *extra) {
  char yaml[1024];
  snprintf(
      yaml, sizeof yaml,
      "g: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm, tag_names: [endo, base]}\n%s",
      file, extra ? extra : "");
  return tu_scene(yaml, NULL, 0);
}

START_TEST(cloud_csv) {
  const char *f = tu_write("c.csv", "# a comment\n"
                                    "x, y, z, volume, tags, unused\n"
                                    "0, 0, 0, 1, 1, 9\n"
                                    "\n"
                                    "1, 0, 0, 1, 3, 9\n"
                                    "0, 2, 0, 0.5, 0, 9\n"
                                    "0, 0, 3, 2, 2, 9\n");
  tu_run r = cloud_scene(f, NULL);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 4);
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  ck_assert_double_eq_tol(X[3 * 2 + 1], 2e-3, 1e-18);
  ck_assert_double_eq_tol(V[3], 2e-9, 1e-24);
  ck_assert_int_eq(set(&r, "endo")->n, 2);
  ck_assert_int_eq(set(&r, "base")->n, 2);
  ck_assert_int_eq(set(&r, "base")->index[1], 3);
  ck_assert_ptr_null(set(&r, "endo")->normal);
  tu_done(&r);
  f = tu_write("s.csv", "x;y;z;volume\n0;0;0;1\n1;1;1;1\n");
  r = cloud_scene(f, NULL);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 2);
  tu_done(&r);
}
END_TEST

START_TEST(cloud_csv_errors) {
  const char *f = tu_write("bad.csv", "x,y,z\n0,0,0\n1,0\n");
  tu_run r = cloud_scene(f, NULL);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "bad.csv:3:1: 2 values, but the header names 3 columns");
  tu_done(&r);
  f = tu_write("bad2.csv", "x,y,z\n0,0,0\n1,abc,0\n");
  r = cloud_scene(f, NULL);
  tu_assert_error_has(r.s, "bad2.csv:3:3: expected a number in column 'y', found 'abc'");
  tu_done(&r);
  f = tu_write("bad3.csv", "x,z\n0,0\n");
  r = cloud_scene(f, NULL);
  tu_assert_error_has(r.s, "columns x, y and z are required");
  tu_done(&r);
  f = tu_write("bad4.csv", "x,y,z,volume,tags\n0,0,0,1,4\n");
  r = cloud_scene(f, NULL);
  tu_assert_error_has(r.s, "has tag bit 2, but tag_names names only 2 bits");
  tu_done(&r);
  r = cloud_scene("/nonexistent/cloud.csv", NULL);
  tu_assert_error_has(r.s, "cannot read cloud file '/nonexistent/cloud.csv'");
  tu_done(&r);
}
END_TEST

START_TEST(cloud_fibres_on_demand) {
  const char *f =
      tu_write("f.csv", "x,y,z,volume,fibre_x,fibre_y,fibre_z\n0,0,0,1,2,0,0\n1,0,0,1,0,3,4\n");
  tu_run r = cloud_scene(f, "output: {fields: [fibre]}\n");
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *fib = tu_field(r.s, "fibre");
  ck_assert_double_eq(fib[0], 1);
  ck_assert_double_eq_tol(fib[4], 0.6, 1e-15);
  ck_assert_double_eq_tol(fib[5], 0.8, 1e-15);
  tu_done(&r);
  f = tu_write("nf.csv", "x,y,z,volume\n0,0,0,1\n");
  r = cloud_scene(f, "output: {fields: [fibre]}\n");
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "field 'fibre' is needed, but");
  tu_assert_error_has(r.s, "has no fibre_x columns");
  tu_done(&r);
}
END_TEST

START_TEST(cloud_ply) {
  const char *f =
      tu_write("a.ply", "ply\nformat ascii 1.0\ncomment made by hand\n"
                        "element vertex 3\nproperty float x\nproperty float y\n"
                        "property float z\nproperty double volume\nproperty uchar tags\n"
                        "element face 1\nproperty list uchar int vertex_indices\n"
                        "end_header\n0 0 0 1 1\n1 0 0 1 0\n0 1 0 1 2\n3 0 1 2\n");
  tu_run r = cloud_scene(f, NULL);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 3);
  ck_assert_int_eq(set(&r, "base")->index[0], 2);
  tu_done(&r);
  /* The same cloud as binary little-endian. */
  char path[512];
  snprintf(path, sizeof path, "%s/b.ply", tu_tmpdir());
  FILE *fp = fopen(path, "wb");
  fputs("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nproperty double volume\nproperty uchar tags\n"
        "end_header\n",
        fp);
  float xyz[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  unsigned char tags[3] = {1, 0, 2};
  for (int k = 0; k < 3; k++) {
    double v = 1;
    fwrite(xyz[k], sizeof(float), 3, fp);
    fwrite(&v, sizeof v, 1, fp);
    fwrite(&tags[k], 1, 1, fp);
  }
  fclose(fp);
  r = cloud_scene(path, NULL);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 3);
  ck_assert_double_eq_tol(tu_field(r.s, "X")[3], 1e-3, 1e-18);
  ck_assert_int_eq(set(&r, "endo")->index[0], 0);
  tu_done(&r);
  f = tu_write("t.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty "
                        "float y\nproperty float z\nend_header\n0 0 0\n1 1\n");
  r = cloud_scene(f, NULL);
  tu_assert_error_has(r.s, "t.ply:9:4: expected 3 numbers on this line");
  tu_done(&r);
}
END_TEST

/* ---- geometry/biventricle ------------------------------------------------------------ */

static double spheroid_F(const double x[3], double cx, double a, double c) {
  return ((x[0] - cx) * (x[0] - cx) + x[1] * x[1]) / (a * a) + x[2] * x[2] / (c * c);
}

START_TEST(biventricle_cloud) {
  /* Every particle in the tissue: in the LV's shell, or in the RV's outside the LV's
     epicardium; the volumes sum to the tissue's (a grid count here); the surface sets lie on
     their spheroids with unit normals; the septum's RV side is LV particles; the LV's
     endocardial area is the spheroid cap's. */
  tu_run r = ok_scene("g: {plugin: geometry/biventricle}\n"
                      "output: {fields: [transmural]}\n");
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume"),
               *t = tu_field(r.s, "transmural");
  csph_index n = r.s->reg.n_owned;
  const double d = 25e-3, zb = 17.5e-3, tol = 1e-9;
  for (csph_index i = 0; i < n; i++) {
    const double *x = X + 3 * i;
    int in_lv = spheroid_F(x, 0, 24.5e-3, 59.5e-3) >= 1 - tol &&
                spheroid_F(x, 0, 35e-3, 70e-3) <= 1 + tol;
    int in_rv = spheroid_F(x, d, 40e-3, 55e-3) >= 1 - tol &&
                spheroid_F(x, d, 44e-3, 59e-3) <= 1 + tol && spheroid_F(x, 0, 35e-3, 70e-3) > 1;
    ck_assert_msg(in_lv || in_rv, "particle %d at (%g, %g, %g) outside the tissue", (int)i, x[0],
                  x[1], x[2]);
    ck_assert(x[2] <= zb + tol && t[i] >= 0 && t[i] <= 1);
  }
  double tissue = 0, h = 0.25e-3, hz = (zb + 70e-3) / ceil((zb + 70e-3) / h);
  for (double z = -70e-3 + hz / 2; z < zb; z += hz)
    for (double y = -44e-3 + h / 2; y < 44e-3; y += h)
      for (double x = -35e-3 + h / 2; x < d + 44e-3; x += h) {
        double p[3] = {x, y, z};
        int lv = spheroid_F(p, 0, 24.5e-3, 59.5e-3) > 1 && spheroid_F(p, 0, 35e-3, 70e-3) < 1;
        int rv = spheroid_F(p, d, 40e-3, 55e-3) > 1 && spheroid_F(p, d, 44e-3, 59e-3) < 1 &&
                 spheroid_F(p, 0, 35e-3, 70e-3) > 1;
        if (lv || rv) tissue += h * h * hz;
      }
  double vsum = sum(V, n);
  fprintf(stderr, "biventricle: %d particles, volume %.4g mL against %.4g (%+.2f%%)\n", (int)n,
          1e6 * vsum, 1e6 * tissue, 100 * (vsum / tissue - 1));
  ck_assert_msg(fabs(vsum / tissue - 1) < 0.03, "volume %g, tissue %g", vsum, tissue);
  const char *names[3] = {"lv_endo", "rv_endo", "epi"};
  int septum = 0;
  for (int k = 0; k < 3; k++) {
    const csk_pset *s = set(&r, names[k]);
    ck_assert_int_gt(s->n, 10);
    for (csph_index q = 0; q < s->n; q++) {
      const double *nq = s->normal + 3 * q, *x = X + 3 * s->index[q];
      ck_assert_double_eq_tol(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2], 1, 1e-12);
      double on_lv = k == 0 ? spheroid_F(x, 0, 24.5e-3, 59.5e-3) : spheroid_F(x, 0, 35e-3, 70e-3);
      double on_rv = k == 1 ? spheroid_F(x, d, 40e-3, 55e-3) : spheroid_F(x, d, 44e-3, 59e-3);
      ck_assert(fabs(on_lv - 1) < 1e-9 || (k > 0 && fabs(on_rv - 1) < 1e-9));
      if (k == 1 && fabs(on_lv - 1) < 1e-9) septum++;
    }
  }
  ck_assert_int_gt(septum, 10);
  double lv_area = sum(set(&r, "lv_endo")->area, set(&r, "lv_endo")->n);
  ck_assert_double_eq_tol(lv_area, spheroid_area(24.5e-3, 59.5e-3, zb), 1e-6 * lv_area);
  ck_assert_int_gt(set(&r, "rv")->n, 100);
  ck_assert_int_eq(set(&r, "lv")->n + set(&r, "rv")->n, n);
  tu_done(&r);
  r = tu_scene("g: {plugin: geometry/biventricle, rv_offset: 80 mm}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "must cross the LV's epicardium");
  tu_done(&r);
}
END_TEST

START_TEST(ellipsoid_angle_base_along_x) {
  /* The monoventricle of Arostica et al. 2025: 25/90 and 35/97 mm, the base cut at
     u = -acos(5/17) on the endocardium and -acos(5/20) on the epicardium, long axis x. The
     cell volumes and surface areas partition the exact wall and surfaces; the particles lie
     on the turned surfaces (x the long axis, apex at -x); the ruled base faces +x. */
  tu_run r = tu_scene("g: {plugin: geometry/land_ellipsoid, endo_short: 25 mm, endo_long: 90 mm, "
                      "epi_short: 35 mm, epi_long: 97 mm, base_angle_endo: -1.2722641 rad, "
                      "base_angle_epi: -1.3181161 rad, long_axis: x, resolution: 4 mm}\n",
                      NULL, 1); /* run (no steps): the metrics come from finalize */
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  csph_index n = r.s->reg.n_owned;
  double vol = sum(V, n), vexact = tu_metric(r.s, "g.volume_exact");
  ck_assert_msg(fabs(vol / vexact - 1) < 1e-6, "volume %g, exact %g", vol, vexact);
  /* The exact wall volume against an independent one: 177.936 mL from a 3000 x 3000 midpoint
     grid in (x, r) over the wall's definition (inside the epicardium, outside the
     endocardium, below the cut u <= umax(t) with t solved pointwise), done in numpy. */
  ck_assert_msg(fabs(vexact / 177.936e-6 - 1) < 1e-4, "wall %g m^3", vexact);
  const char *names[3] = {"endo", "epi", "base"};
  double xmin = 0;
  for (csph_index i = 0; i < n; i++) xmin = fmin(xmin, X[3 * i]);
  ck_assert_double_eq_tol(xmin, -97e-3, 1e-12); /* the epicardial apex */
  for (int k = 0; k < 3; k++) {
    const csk_pset *st = set(&r, names[k]);
    char key[64];
    snprintf(key, sizeof key, "g.area_exact.%s", names[k]);
    double got = sum(st->area, st->n), want = tu_metric(r.s, key);
    ck_assert_msg(fabs(got / want - 1) < 1e-6, "%s area %g, exact %g", names[k], got, want);
    for (csph_index q = 0; q < st->n; q++) {
      const double *nq = st->normal + 3 * q, *x = X + 3 * st->index[q];
      ck_assert_double_eq_tol(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2], 1, 1e-9);
      if (k == 2) {
        ck_assert_msg(nq[0] > 0.9, "base normal %g %g %g", nq[0], nq[1], nq[2]);
        continue;
      }
      double a = k ? 35e-3 : 25e-3, c = k ? 97e-3 : 90e-3;
      double F = (x[1] * x[1] + x[2] * x[2]) / (a * a) + x[0] * x[0] / (c * c);
      ck_assert_double_eq_tol(F, 1, 1e-12);
    }
  }
  /* the exact endocardial area is that of the cap below its rim */
  double cap = spheroid_area(25e-3, 90e-3, 90e-3 * 5 / 17);
  ck_assert_double_eq_tol(tu_metric(r.s, "g.area_exact.endo"), cap, 1e-6 * cap);
  tu_done(&r);
}
END_TEST

/* ---- geometry/point_cloud: closed surfaces ------------------------------------------ */

/* An ASCII STL writer for the surface tests: triangles appended to a text buffer. */
typedef struct stl_buf {
  char *text;
  size_t len, cap;
} stl_buf;

static void stl_printf(stl_buf *b, const char *fmt, ...) {
  va_list ap;
  for (;;) {
    va_start(ap, fmt);
    int n = vsnprintf(b->text ? b->text + b->len : NULL, b->text ? b->cap - b->len : 0, fmt, ap);
    va_end(ap);
    if (b->text && (size_t)n < b->cap - b->len) {
      b->len += (size_t)n;
      return;
    }
    b->cap = 2 * (b->cap + (size_t)n + 1024);
    b->text = realloc(b->text, b->cap);
    ck_assert_ptr_nonnull(b->text);
  }
}

static void stl_tri(stl_buf *b, const double *p, const double *q, const double *r) {
  stl_printf(b, "facet normal 0 0 0\nouter loop\n");
  const double *v[3] = {p, q, r};
  for (int k = 0; k < 3; k++)
    stl_printf(b, "vertex %.17g %.17g %.17g\n", v[k][0], v[k][1], v[k][2]);
  stl_printf(b, "endloop\nendfacet\n");
}

/* The cube [0, a]^3 rotated about (1, 1, 1) by `turn` rad and shifted by `off`: 12 triangles
   counter-clockwise from outside; `skip` >= 0 leaves that one out, `flip` reverses one. */
static void cube_stl(stl_buf *b, const char *solid, double a, double turn, double off, int skip,
                     int flip) {
  static const int quad[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  double v[8][3], ax = 1 / sqrt(3.0), c = cos(turn), sn = sin(turn);
  for (int k = 0; k < 8; k++) {
    double p[3] = {a * (k & 1), a * ((k >> 1) & 1), a * ((k >> 2) & 1)};
    double d = ax * (p[0] + p[1] + p[2]);
    double cr[3] = {ax * (p[2] - p[1]), ax * (p[0] - p[2]), ax * (p[1] - p[0])};
    for (int i = 0; i < 3; i++) v[k][i] = p[i] * c + cr[i] * sn + ax * d * (1 - c) + off;
  }
  stl_printf(b, "solid %s\n", solid);
  int t = 0;
  for (int f = 0; f < 6; f++)
    for (int h = 0; h < 2; h++, t++) {
      const double *p = v[quad[f][0]], *q = v[quad[f][1 + h]], *r = v[quad[f][2 + h]];
      if (t == skip) continue;
      if (t == flip)
        stl_tri(b, p, r, q);
      else
        stl_tri(b, p, q, r);
    }
  stl_printf(b, "endsolid %s\n", solid);
}

/* The hemispherical shell r0 <= r <= r1, z <= 0: solids endo (r0, facing the axis), epi (r1)
   and base (z = 0, facing +z); nu rings from the pole to the equator, nv sectors. */
static void shell_stl(stl_buf *b, double r0, double r1, int nu, int nv) {
  const char *names[2] = {"endo", "epi"};
  for (int s = 0; s < 2; s++) {
    double r = s ? r1 : r0;
    stl_printf(b, "solid %s\n", names[s]);
    for (int k = 0; k < nu; k++)
      for (int j = 0; j < nv; j++) {
        double u0 = TU_PI - TU_PI / 2 * k / nu, u1 = TU_PI - TU_PI / 2 * (k + 1) / nu;
        double v0 = 2 * TU_PI * j / nv, v1 = 2 * TU_PI * ((j + 1) % nv) / nv;
        double A[3] = {r * sin(u0) * cos(v0), r * sin(u0) * sin(v0), r * cos(u0)};
        if (k == 0) A[0] = A[1] = 0; /* the pole, one vertex */
        double B[3] = {r * sin(u0) * cos(v1), r * sin(u0) * sin(v1), r * cos(u0)};
        double C[3] = {r * sin(u1) * cos(v0), r * sin(u1) * sin(v0), k + 1 == nu ? 0 : r * cos(u1)};
        double D[3] = {r * sin(u1) * cos(v1), r * sin(u1) * sin(v1), k + 1 == nu ? 0 : r * cos(u1)};
        /* C lies towards the equator: A, D, C then A, B, D face away from the centre (the
           epicardium); the endocardium's face the centre */
        if (k > 0) s ? stl_tri(b, A, B, D) : stl_tri(b, A, D, B);
        s ? stl_tri(b, A, D, C) : stl_tri(b, A, C, D);
      }
    stl_printf(b, "endsolid %s\n", names[s]);
  }
  stl_printf(b, "solid base\n");
  for (int j = 0; j < nv; j++) {
    double v0 = 2 * TU_PI * j / nv, v1 = 2 * TU_PI * ((j + 1) % nv) / nv;
    double A[3] = {r0 * cos(v0), r0 * sin(v0), 0}, B[3] = {r0 * cos(v1), r0 * sin(v1), 0};
    double C[3] = {r1 * cos(v0), r1 * sin(v0), 0}, D[3] = {r1 * cos(v1), r1 * sin(v1), 0};
    stl_tri(b, A, C, D);
    stl_tri(b, A, D, B);
  }
  stl_printf(b, "endsolid base\n");
}

static const char *write_buf(const char *name, stl_buf *b) {
  const char *path = tu_write(name, b->text);
  free(b->text);
  memset(b, 0, sizeof *b);
  return path;
}

static tu_run surface_scene(const char *file, const char *extra, int run) {
  char yaml[1024];
  snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm%s}\n",
           file, extra ? extra : "");
  return tu_scene(yaml, NULL, run);
}

START_TEST(surface_fill_partitions_the_solid) {
  /* A turned cube (10 mm, no face along the lattice): its volume 1000 mm^3 and its 6 faces'
     area 600 mm^2, against the particles' volumes and the patch's areas; both fills. */
  stl_buf b = {0};
  cube_stl(&b, "skin", 10, 0.4, 1.0, -1, -1);
  const char *f = write_buf("cube.stl", &b);
  for (int fill = 0; fill < 2; fill++) {
    tu_run r =
        surface_scene(f, fill ? ", resolution: 1 mm, fill: blue_noise" : ", resolution: 1 mm", 1);
    ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
    csph_index n = r.s->reg.n_owned;
    const double *V = tu_field(r.s, "volume");
    double vol = sum(V, n), area = sum(set(&r, "skin")->area, set(&r, "skin")->n);
    fprintf(stderr, "cube, %s: %d particles, volume %.6g mm^3, area %.10g mm^2\n",
            fill ? "blue noise" : "lattice", (int)n, vol * 1e9, area * 1e6);
    ck_assert_double_eq_tol(tu_metric(r.s, "g.volume_exact"), 1e-6, 1e-15);
    /* lattice: cut cells sampled 4^3 (an O(h/4) error on the cut cells only) */
    ck_assert_msg(fabs(vol / 1e-6 - 1) < (fill ? 1e-12 : 5e-3), "volume %g", vol);
    ck_assert_double_eq_tol(area, 600e-6, 1e-12 * 600e-6);
    ck_assert_int_gt(n, fill ? 990 : 900);
    for (csph_index i = 0; i < n; i++) ck_assert(V[i] > 0);
    if (fill) ck_assert_double_gt(tu_metric(r.s, "g.min_distance"), 0.6);
    const csk_pset *sk = set(&r, "skin");
    for (csph_index q = 0; q < sk->n; q++) {
      const double *nq = sk->normal + 3 * q;
      ck_assert_double_eq_tol(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2], 1, 1e-9);
    }
    tu_done(&r);
  }
}
END_TEST

START_TEST(surface_errors) {
  struct {
    const char *name, *needle;
    int skip, flip, inward, second;
  } bad[] = {
      {"open.stl", "open.stl:line 16: an open surface", 2, -1, 0, 0},
      {"flip.stl", "flipped normal: this triangle is oriented against", -1, 3, 0, 0},
      {"inward.stl", "flipped normals: the triangles face inwards", -1, -1, 1, 0},
      {"cross.stl", "the surface intersects itself", -1, -1, 0, 1},
  };
  for (int k = 0; k < 4; k++) {
    stl_buf b = {0};
    if (bad[k].inward) {
      cube_stl(&b, "skin", -10, 0.4, 1.0, -1, -1); /* mirrored: every triangle faces inwards */
    } else {
      cube_stl(&b, "skin", 10, 0.4, 1.0, bad[k].skip, bad[k].flip);
    }
    if (bad[k].second) cube_stl(&b, "other", 10, 0.3, 4.0, -1, -1);
    const char *f = write_buf(bad[k].name, &b);
    tu_run r = surface_scene(f, ", resolution: 1 mm", 0);
    ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
    tu_assert_error_has(r.s, bad[k].needle);
    tu_done(&r);
  }
  /* A facet whose stored normal opposes its vertex order, and a PLY label without a face. */
  const char *f = tu_write("normal.stl", "solid s\nfacet normal 0 0 1\nouter loop\n"
                                         "vertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\n"
                                         "endloop\nendfacet\nendsolid s\n");
  tu_run r = surface_scene(f, ", resolution: 1 mm", 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "normal.stl:2: flipped normal: the facet's normal points against");
  tu_done(&r);
  f = tu_write("tet.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                          "property float y\nproperty float z\nelement face 4\n"
                          "property list uchar int vertex_indices\nproperty int label\n"
                          "end_header\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n"
                          "3 0 2 1 0\n3 0 1 3 0\n3 0 3 2 0\n3 1 2 3 1\n");
  r = surface_scene(f, ", resolution: 1 mm, tag_names: [sides, slant, lid]", 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "tag_names[2] = 'lid' labels no face (an empty label)");
  tu_done(&r);
  /* Found by tests/fuzz/fuzz_surface: an element of rows without properties, counted past
     the file's size, spun for ever; a count that is not a whole number was read as one.
     (`element face N` with N > 0 sends a PLY file to the surface reader.) */
  const char *spin = tu_write("spin.ply", "ply\nformat binary_little_endian 1.0\n"
                                          "element junk 99999999999\nelement face 1\n"
                                          "end_header\n");
  r = surface_scene(spin, ", resolution: 1 mm", 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "spin.ply:3:9: the element 'junk' declares 99999999999 rows, more "
                           "than the file's");
  tu_done(&r);
  r = surface_scene(tu_write("half.ply", "ply\nformat ascii 1.0\nelement vertex 2.5\n"
                                         "element face 1\nend_header\n"),
                    ", resolution: 1 mm", 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "half.ply:3:9: 'element NAME COUNT' needs a whole number COUNT");
  tu_done(&r);
  stl_buf b = {0};
  cube_stl(&b, "skin", 10, 0.4, 1.0, -1, -1);
  r = surface_scene(write_buf("nores.stl", &b), NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "set `resolution`");
  tu_done(&r);
  r = surface_scene(f, ", resolution: 1 mm, tag_names: [sides, slant]", 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq_tol(sum(set(&r, "slant")->area, set(&r, "slant")->n),
                          0.25 * sqrt(3.0) * 200e-6, 1e-15);
  tu_done(&r);
}
END_TEST

/* ---- geometry/point_cloud: labelled images ------------------------------------------- */

/* A NIfTI-1 file written byte by byte from the format's specification (348-byte header, 4
   bytes of extension flag, then the voxels), uint8 labels, voxels dx x dy x dz mm, no
   qform/sform (the voxel spacings scale the indices). */
static unsigned char *nifti_bytes(const uint8_t *lab, const int n[3], const double d[3],
                                  size_t *len) {
  size_t nvox = (size_t)n[0] * n[1] * n[2];
  unsigned char *buf = calloc(352 + nvox, 1);
  ck_assert_ptr_nonnull(buf);
  int32_t hdr = 348;
  memcpy(buf, &hdr, 4);
  int16_t dim[8] = {3, (int16_t)n[0], (int16_t)n[1], (int16_t)n[2], 1, 1, 1, 1};
  memcpy(buf + 40, dim, sizeof dim);
  int16_t datatype = 2, bitpix = 8; /* DT_UINT8 */
  memcpy(buf + 70, &datatype, 2);
  memcpy(buf + 72, &bitpix, 2);
  float pixdim[8] = {1, (float)d[0], (float)d[1], (float)d[2], 1, 1, 1, 1};
  memcpy(buf + 76, pixdim, sizeof pixdim);
  float vox_offset = 352;
  memcpy(buf + 108, &vox_offset, 4);
  buf[123] = 2; /* xyzt_units: NIFTI_UNITS_MM */
  memcpy(buf + 344, "n+1", 4);
  memcpy(buf + 352, lab, nvox);
  *len = 352 + nvox;
  return buf;
}

static const char *write_bytes(const char *name, const void *buf, size_t len) {
  const char *path = tu_join(tu_tmpdir(), name);
  FILE *f = fopen(path, "wb");
  ck_assert_ptr_nonnull(f);
  ck_assert_uint_eq(fwrite(buf, 1, len, f), len);
  fclose(f);
  return path;
}

static const char *write_nifti(const char *name, const uint8_t *lab, const int n[3],
                               const double d[3]) {
  size_t len;
  unsigned char *buf = nifti_bytes(lab, n, d, &len);
  const char *path = write_bytes(name, buf, len);
  free(buf);
  return path;
}

START_TEST(image_labels) {
  /* A 12 x 10 x 8 image of 0.5 x 0.4 x 0.25 mm voxels: tissue (1) in the box of voxels
     [2, 9] x [2, 7] x [1, 6], a cavity (2) of [4, 6] x [4, 5] x [3, 4] inside it. Tissue:
     8 x 6 x 6 - 3 x 2 x 2 = 276 voxels of 0.05 mm^3; the cavity's wall 1.5 x 0.8 x 0.5 mm has
     4.7 mm^2, the tissue's outside 4 x 2.4 x 1.5 mm 38.4 mm^2. */
  const int n[3] = {12, 10, 8};
  const double d[3] = {0.5, 0.4, 0.25};
  uint8_t lab[12 * 10 * 8];
  for (int k = 0; k < n[2]; k++)
    for (int j = 0; j < n[1]; j++)
      for (int i = 0; i < n[0]; i++) {
        int t = i >= 2 && i <= 9 && j >= 2 && j <= 7 && k >= 1 && k <= 6;
        int c = i >= 4 && i <= 6 && j >= 4 && j <= 5 && k >= 3 && k <= 4;
        lab[(k * n[1] + j) * n[0] + i] = (uint8_t)(c ? 2 : t ? 1 : 0);
      }
  char f[256]; /* tu_join (in write_nifti) returns a buffer that later calls reuse */
  snprintf(f, sizeof f, "%s", write_nifti("labels.nii", lab, n, d));
  char yaml[512];
  snprintf(yaml, sizeof yaml,
           "g: {plugin: geometry/point_cloud, file: %s, label_tags: ['2 endo', '0 epi']}\n"
           "output: {fields: [X, wall_distance, wall_normal]}\n",
           f);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  csph_index np = r.s->reg.n_owned;
  ck_assert_int_eq(np, 276);
  const double *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  /* (the header holds the spacings as float: 1e-7 relative) */
  ck_assert_double_eq_tol(sum(V, np), 276 * 0.05e-9, 1e-7 * 276 * 0.05e-9);
  ck_assert_double_eq_tol(X[0], 2 * 0.5e-3, 1e-10); /* the first tissue voxel's centre */
  ck_assert_double_eq_tol(X[1], 2 * 0.4e-3, 1e-10);
  ck_assert_double_eq_tol(X[2], 1 * 0.25e-3, 1e-10);
  const csk_pset *endo = set(&r, "endo"), *epi = set(&r, "epi");
  ck_assert_double_eq_tol(sum(endo->area, endo->n), 4.7e-6, 1e-7 * 4.7e-6);
  ck_assert_double_eq_tol(sum(epi->area, epi->n), 38.4e-6, 1e-7 * 38.4e-6);
  for (csph_index q = 0; q < endo->n; q++) {
    /* an endocardial normal points into the cavity, whose centre is (2.5, 1.8, 0.875) mm */
    const double *x = X + 3 * endo->index[q], *nq = endo->normal + 3 * q;
    double c[3] = {2.5e-3 - x[0], 1.8e-3 - x[1], 0.875e-3 - x[2]};
    ck_assert_double_gt(csph_v3_dot(nq, c), 0);
  }
  /* The wall: each voxel centre's distance to the nearest voxel that is not tissue (the
     cavity, the background, or beyond the image), a box of the voxel's size, and the outward
     normal towards it, found here by brute force over those boxes. */
  const double *wd = tu_field(r.s, "wall_distance"), *wn = tu_field(r.s, "wall_normal");
  for (csph_index q = 0; q < np; q++) {
    const double *x = X + 3 * q;
    double best = INFINITY, dir[3] = {0, 0, 0};
    for (int k = -1; k <= n[2]; k++)
      for (int j = -1; j <= n[1]; j++)
        for (int i = -1; i <= n[0]; i++) {
          int in = i >= 0 && i < n[0] && j >= 0 && j < n[1] && k >= 0 && k < n[2];
          if (in && lab[(k * n[1] + j) * n[0] + i] == 1) continue;
          int ijk[3] = {i, j, k};
          double gap[3], g2 = 0;
          for (int a = 0; a < 3; a++) {
            double c = ijk[a] * d[a] * 1e-3, off = x[a] - c;
            gap[a] = fmax(0, fabs(off) - 0.5 * d[a] * 1e-3) * (off > 0 ? -1 : 1);
            g2 += gap[a] * gap[a];
          }
          if (sqrt(g2) < best - 1e-12) {
            best = sqrt(g2);
            for (int a = 0; a < 3; a++) dir[a] = gap[a] / best;
          }
        }
    ck_assert_msg(fabs(wd[q] - best) < 1e-6 * best, "particle %d: wall %.12g, expected %.12g m",
                  (int)q, wd[q], best); /* the header holds the spacings as float */
    ck_assert_double_gt(csph_v3_dot(wn + 3 * q, dir), 1 - 1e-6); /* ties: the same face */
  }
  tu_done(&r);
  struct {
    const char *extra, *needle;
  } bad[] = {
      {", label_tags: ['3 base']", "label 3 of the tag 'base' labels no voxel (an empty label)"},
      {", tissue_labels: ['1', '4']", "tissue label 4 labels no voxel"},
      {", label_tags: ['two endo']", "expected 'VALUE NAME'"},
      {", resolution: 1 mm", "its particles are its voxels"},
  };
  for (int k = 0; k < 4; k++) {
    snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s%s}\n", f, bad[k].extra);
    r = tu_scene(yaml, NULL, 0);
    ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
    tu_assert_error_has(r.s, bad[k].needle);
    tu_done(&r);
  }
  /* Each fault of an image file is named. The image above, broken one way at a time. */
  size_t len;
  unsigned char *good = nifti_bytes(lab, n, d, &len);
  struct {
    int at, bytes; /* what changes: `bytes` bytes at offset `at` (-1: the file is cut) */
    const char *value, *needle;
  } fault[] = {
      {0, 0, "", "not a NIfTI image: its first 4 bytes give a header size of"},
      {344, 4, "abc", "no valid NIfTI-1 magic: 'abc' at byte 344, where a single-file image has "
                      "'n+1'"},
      {344, 4, "ni1", "keeps its voxels in a separate .img file"},
      {80, 4, "\0\0\0\0", "the voxel size pixdim[1] is 0: it must be finite and positive"},
      {80, 4, "\0\0\xc0\x7f", "the voxel size pixdim[1] is nan"},
      {84, 4, "\0\0\x80\xbf", "the voxel size pixdim[2] is -1"},
      {42, 2, "\xfe\xff", "dimension 1 has size -2"},
      {40, 2, "\0\0", "the header gives 0 dimensions"},
      {70, 2, "\x20\0", "voxel type 32 is not a label type"},
      {108, 4, "\0\0\x80\x43", "the voxels' offset 256 lies inside the header"},
      {108, 4, "\0\0\x80\x4b", "truncated: the header promises 960 voxels of 1 byte from byte "
                                  "16777216; the file ends at byte 1312"},
      {-1, 100, "", "truncated: the header needs 348 bytes, the file has 100"},
      /* tests/fuzz/fuzz_image: a huge map put infinite vertices in the wall's index */
      {80, 4, "\xca\xf2\x49\x71", "the voxel-to-world map (voxel sizes) puts voxels 1.2e+28 m "
                                    "from the origin"},
  };
  for (size_t k = 0; k < sizeof fault / sizeof *fault; k++) {
    unsigned char *b = malloc(len);
    memcpy(b, good, len);
    size_t blen = len;
    if (fault[k].at < 0)
      blen = (size_t)fault[k].bytes;
    else if (fault[k].bytes == 0)
      memcpy(b, "junk", 4);
    else
      memcpy(b + fault[k].at, fault[k].value, (size_t)fault[k].bytes);
    snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s}\n",
             write_bytes("fault.nii", b, blen));
    free(b);
    r = tu_scene(yaml, NULL, 0);
    ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
    tu_assert_error_has(r.s, fault[k].needle);
    tu_done(&r);
  }
  /* A gzip image: whole (read), cut short, and with a damaged stream. */
  char gz[256];
  snprintf(gz, sizeof gz, "%s", tu_join(tu_tmpdir(), "labels.nii.gz"));
  gzFile zf = gzopen(gz, "wb");
  ck_assert_ptr_nonnull(zf);
  ck_assert_int_eq(gzwrite(zf, good, (unsigned)len), (int)len);
  gzclose(zf);
  FILE *zr = fopen(gz, "rb");
  unsigned char zbuf[4096];
  size_t zlen = fread(zbuf, 1, sizeof zbuf, zr);
  fclose(zr);
  ck_assert_uint_lt(zlen, sizeof zbuf);
  free(good);
  snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s}\n", gz);
  r = tu_scene(yaml, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 276);
  tu_done(&r);
  write_bytes("labels.nii.gz", zbuf, zlen - 20); /* the end of the stream and its check */
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "labels.nii.gz: truncated: the header promises 960 voxels of 1 byte "
                           "from byte 352; the uncompressed data ends at byte");
  tu_done(&r);
  zbuf[zlen / 2] ^= 0xff;
  write_bytes("labels.nii.gz", zbuf, zlen);
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "labels.nii.gz: a broken gzip stream");
  tu_done(&r);
  /* broken within the header (tests/fuzz/fuzz_image: the message was read after the stream
     that owned it was closed) */
  write_bytes("labels.nii.gz", "\x1f\x8b\x08\0\0\0\0\0\0\x03\xff\xff\xff\xff\xff\xff", 16);
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "labels.nii.gz: a broken gzip stream (");
  tu_done(&r);
  snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s}\n",
           tu_join(tu_tmpdir(), "absent.nii"));
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "absent.nii': No such file or directory");
  tu_done(&r);
  /* Found by tests/fuzz/fuzz_image: a header that promises more voxels than the file holds
     made the library allocate them all first. The image above, cut to 400 bytes. */
  FILE *cut = fopen(f, "r+b");
  ck_assert_ptr_nonnull(cut);
  ck_assert_int_eq(ftruncate(fileno(cut), 400), 0);
  fclose(cut);
  snprintf(yaml, sizeof yaml, "g: {plugin: geometry/point_cloud, file: %s}\n", f);
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "labels.nii: truncated: the header promises 960 voxels of 1 byte "
                           "from byte 352; the file ends at byte 400");
  tu_done(&r);
}
END_TEST

/* ---- geometry/laplace_frame ----------------------------------------------------------- */

START_TEST(laplace_frame_on_a_spherical_shell) {
  /* The hemispherical shell 6 <= r <= 10 mm, z <= 0, filled from its surface. With no flux
     through z = 0 (a symmetry plane of the whole shell) the transmural potential is the
     spherical one, phi = (1/a - 1/r) / (1/a - 1/b); a and b are the mean radii of the endo and
     epi particles, where the Dirichlet values sit (about half a spacing inside the surfaces).
     The frame: e_t radial, e_long meridional (apex to base), e_circ = e_long x e_t azimuthal.
     Lattice fills at two resolutions (the error falls) and a blue-noise fill. */
  stl_buf b = {0};
  shell_stl(&b, 6, 10, 24, 96);
  const char *f = write_buf("shell.stl", &b);
  const double res[3] = {0.5, 0.35, 0.5};
  double rms_at[3];
  for (int run = 0; run < 3; run++) {
    int fill = run == 2;
    char yaml[1024];
    snprintf(yaml, sizeof yaml,
             "g: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm, resolution: %g mm, "
             "fill: %s}\n"
             "frame: {plugin: geometry/laplace_frame}\n"
             "fibres: {plugin: geometry/fibres_helix}\n"
             "sph: {kernel: wendland_c2, support_radius: %g mm}\n",
             f, res[run], fill ? "blue_noise" : "lattice", 2.5 * res[run]);
    tu_run r = tu_scene(yaml, NULL, 1);
    ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
    csph_index n = r.s->reg.n_owned;
    const double *X = tu_field(r.s, "X"), *T = tu_field(r.s, "transmural");
    const double *EC = tu_field(r.s, "e_circ"), *EL = tu_field(r.s, "e_long");
    const double *F = tu_field(r.s, "fibre");
    double a = 0, bb = 0;
    const csk_pset *endo = set(&r, "endo"), *epi = set(&r, "epi");
    for (csph_index q = 0; q < endo->n; q++) a += csph_v3_norm(X + 3 * endo->index[q]) / endo->n;
    for (csph_index q = 0; q < epi->n; q++) bb += csph_v3_norm(X + 3 * epi->index[q]) / epi->n;
    double e2 = 0, emax = 0, radial = 1, merid = 0, helix = 0;
    int count = 0;
    for (csph_index i = 0; i < n; i++) {
      const double *x = X + 3 * i;
      double r_ = csph_v3_norm(x), rho = hypot(x[0], x[1]);
      double exact = fmin(1, fmax(0, (1 / a - 1 / r_) / (1 / a - 1 / bb)));
      ck_assert(T[i] >= 0 && T[i] <= 1);
      double e = fabs(T[i] - exact);
      e2 += e * e;
      emax = fmax(emax, e);
      if (rho < 3e-3 || x[2] > -1e-3) continue; /* away from the axis and the base */
      double et[3];
      csph_v3_cross(EC + 3 * i, EL + 3 * i, et);
      radial = fmin(radial, csph_v3_dot(et, x) / r_);
      double az[3] = {-x[1] / rho, x[0] / rho, 0};
      merid = fmax(merid, fabs(csph_v3_dot(EL + 3 * i, az)));
      ck_assert_double_gt(EL[3 * i + 2], 0); /* towards the base */
      /* fibres_helix on this frame: +60 deg at t = 0 to -60 deg at t = 1 from e_circ */
      double want = (60 - 120 * T[i]) * TU_PI / 180;
      double got = atan2(csph_v3_dot(F + 3 * i, EL + 3 * i), csph_v3_dot(F + 3 * i, EC + 3 * i));
      helix = fmax(helix, fabs(got - want));
      count++;
    }
    double rms = sqrt(e2 / n);
    rms_at[run] = rms;
    fprintf(stderr,
            "laplace_frame, %s %g mm: %d particles, a %.3f b %.3f mm; phi error rms %.4f max %.4f; "
            "min e_t.r %.5f, max |e_long.e_phi| %.4f over %d; helix %.1e rad; iterations %g, "
            "%g\n",
            fill ? "blue noise" : "lattice", res[run], (int)n, 1e3 * a, 1e3 * bb, rms, emax, radial,
            merid, count, helix, tu_metric(r.s, "frame.transmural_iterations"),
            tu_metric(r.s, "frame.apicobasal_iterations"));
    /* Measured (lattice 0.5, 0.35 mm; blue noise 0.5 mm): phi rms 0.018, 0.0094, 0.0075, max
       0.16, 0.085, 0.11 (the staircase corner at the base); e_t.r >= 0.928, 0.929, 0.993;
       |e_long.e_phi| <= 0.22, 0.15, 0.083. The Dirichlet values sit on the surface layer's
       particles, so the error is first order at best: here 1.9 between the lattices. */
    const double rms_max[3] = {0.025, 0.6 * rms_at[0], 0.012}, e_max[3] = {0.2, 0.12, 0.15};
    const double radial_min[3] = {0.9, 0.9, 0.98}, merid_max[3] = {0.3, 0.2, 0.12};
    ck_assert_double_lt(rms, rms_max[run]);
    ck_assert_double_lt(emax, e_max[run]);
    ck_assert_double_gt(radial, radial_min[run]);
    ck_assert_double_lt(merid, merid_max[run]);
    ck_assert_double_lt(helix, 1e-9);
    tu_done(&r);
  }
}
END_TEST

static Suite *suite(const char *name, const TTest *const *tests, int n) {
  Suite *s = suite_create(name);
  TCase *tc = tcase_create("geometry");
  tcase_set_timeout(tc, 300);
  for (int k = 0; k < n; k++) tcase_add_test(tc, tests[k]);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) {
  const TTest *beam[] = {beam_counts_match_the_thesis, beam_faces_exact};
  const TTest *box[] = {box_vertex_and_centred, box_random};
  const TTest *ell[] = {ellipsoid_lattice,
                        ellipsoid_scaled,
                        ellipsoid_random,
                        ellipsoid_bad_shape,
                        ellipsoid_indicator_surfaces,
                        ellipsoid_angle_base_along_x};
  const TTest *cloud[] = {cloud_csv,
                          cloud_csv_errors,
                          cloud_fibres_on_demand,
                          cloud_ply,
                          surface_fill_partitions_the_solid,
                          surface_errors,
                          image_labels};
  const TTest *frame[] = {laplace_frame_on_a_spherical_shell};
  const TTest *biv[] = {biventricle_cloud};
  return tu_main(suite("geometry/land_beam", beam, 2), suite("geometry/box", box, 2),
                 suite("geometry/land_ellipsoid", ell, 6), suite("geometry/point_cloud", cloud, 7),
                 suite("geometry/biventricle", biv, 1), suite("geometry/laplace_frame", frame, 1),
                 NULL);
}
