/* The boundary conditions of plugins/bc: the Robin springs' force balance and their
   normal-only form (along the reference or the current normal), the ellipsoid pericardium
   under a large inflation and as sliding springs that carry a load, tagged points
   followed exactly, the fixed base's normal-only (sliding) variant, and the elastodynamics
   benchmark's normal springs, which leave a turn about the long axis free. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hdf5.h>

#include "session/session.h"
#include "testutil.h"

static tu_run run_ok(const char *yaml) {
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

static const char *block = "geometry: {plugin: geometry/box, size: [4 mm, 2 mm, 2 mm], "
                           "spacing: 0.5 mm}\n"
                           "sph: {support_radius: 1.01 mm}\n";

START_TEST(robin_springs_balance_the_load) {
  /* A block hanging on springs at x0 under a body force along -x: in static equilibrium the
     springs carry the whole weight, sum_i alpha A_i u_i = -M g, whatever the block's own
     deformation; the normal-only springs (N = -x there) carry it the same way. */
  const char *comp[3] = {"all", "normal", "normal, normal: current"};
  for (int k = 0; k < 3; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 1 s, dt: 1 s}\n"
             "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, tolerance: 1e-9, "
             "body_force: [-1000 m/s^2, 0, 0], law: {plugin: neo_hookean, mu: 100 kPa}}\n"
             "spring: {plugin: bc/robin, set: x0, alpha: 1e8 Pa/m, components: %s}\n",
             block, comp[k]);
    tu_run r = run_ok(yaml);
    ck_assert_double_eq_tol(tu_metric(r.s, "spring.area"), 4e-6, 1e-12);
    const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X"), *F = tu_field(r.s, "F");
    const csk_pset *x0 = csk_reg_set_find(&r.s->reg, "x0");
    double carried = 0;
    for (csph_index j = 0; j < x0->n; j++) {
      csph_index i = x0->index[j];
      double u[3] = {x[3 * i] - X[3 * i], x[3 * i + 1] - X[3 * i + 1], x[3 * i + 2] - X[3 * i + 2]};
      if (k < 2) { /* along x: every component, or the fixed normal -x */
        carried += 1e8 * x0->area[j] * u[0];
        continue;
      }
      /* the current normal F^-T N with N = -x: minus the first column of cof(F) */
      const double *Fi = F + 9 * i;
      double n[3] = {-(Fi[4] * Fi[8] - Fi[5] * Fi[7]), -(Fi[2] * Fi[7] - Fi[1] * Fi[8]),
                     -(Fi[1] * Fi[5] - Fi[2] * Fi[4])};
      double m = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      double un = (u[0] * n[0] + u[1] * n[1] + u[2] * n[2]) / m;
      carried += 1e8 * x0->area[j] * un * n[0] / m; /* -f_x, as above */
    }
    double weight = -1000 * 1000 * 16e-9; /* rho g V */
    fprintf(stderr, "robin %s: the springs carry %.6g N of %.6g N\n", comp[k], carried, weight);
    ck_assert_msg(fabs(carried / weight - 1) < 1e-4, "%s: springs %g N, weight %g N", comp[k],
                  carried, weight);
    tu_done(&r);
  }
}
END_TEST

START_TEST(robin_normal_leaves_the_tangent_free) {
  /* Normal-only springs and dashpots at x0 exert no force along y: a body force along y
     accelerates the block's momentum exactly as if nothing held it. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 2 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: verlet, body_force: [-5 m/s^2, 7 m/s^2, 0], "
           "law: {plugin: neo_hookean, mu: 10 kPa}}\n"
           "spring: {plugin: bc/robin, set: x0, alpha: 1e7 Pa/m, beta: 1e3 Pa*s/m, "
           "components: normal}\n",
           block);
  tu_run r = run_ok(yaml);
  const double *v = tu_field(r.s, "v"), *V = tu_field(r.s, "volume");
  double py = 0, vol = 0;
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) {
    py += V[i] * v[3 * i + 1];
    vol += V[i];
  }
  double expect = 7 * r.s->t; /* mean v_y = g_y t */
  ck_assert_msg(fabs(py / vol - expect) < 1e-9 * expect, "mean v_y %g, expected %g", py / vol,
                expect);
  /* and the momentum balance the run reports counts the springs as external forces */
  ck_assert(tu_metric(r.s, "mech.momentum_drift") < 1e-10);
  tu_done(&r);
}
END_TEST

START_TEST(stiff_springs_set_the_step) {
  /* Springs far stiffer than the tissue (alpha 1e12 Pa/m: a particle's spring frequency is
     about 40 times the block's wave limit's) would blow an explicit step up. Their
     stable_step lowers the mechanics' step instead: the run stays finite, and summary.json
     names the springs as the term that set the smallest step. */
  const char *bcs[2] = {"spring: {plugin: bc/robin, set: x0, alpha: 1e12 Pa/m, beta: 1 Pa*s/m}\n",
                        "spring: {plugin: bc/pericardium, set: x0, alpha: 1e12 Pa/m, "
                        "center: [5 mm, 1 mm, 1 mm], semi_axes: [5.5 mm, 5.5 mm, 5.5 mm]}\n"};
  for (int k = 0; k < 2; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%stime: {end: 0.2 ms}\n"
             "mech: {plugin: mech/tlsph, integrator: rk4, body_force: [-1000 m/s^2, 0, 0], "
             "law: {plugin: neo_hookean, mu: 10 kPa}}\n%s",
             block, bcs[k]);
    tu_run r = run_ok(yaml);
    tu_step step = tu_smallest_step(&r);
    ck_assert_msg(strcmp(step.term, "bc spring") == 0, "%s: the step was set by '%s'", bcs[k],
                  step.term);
    const double *x = tu_field(r.s, "x");
    for (csph_index i = 0; i < 3 * r.s->reg.n_owned; i++) ck_assert(isfinite(x[i]));
    tu_done(&r);
  }
}
END_TEST

static const char *inflated =
    "geometry: {plugin: geometry/land_ellipsoid, resolution: 1.5 mm}\n"
    "fibres: {plugin: geometry/fibres_land_p3}\n"
    "sph: {neighbours: 20}\n"
    "time: {end: 1 s, dt: 1 s}\n"
    "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, tolerance: 1e-5, "
    "law: {plugin: guccione, C: 10 kPa, bf: 1, bt: 1, bfs: 1}, pressure_set: endo, "
    "pressure: 10 kPa}\n"
    "base: {plugin: bc/fixed, set: base}\n%s";

START_TEST(pericardium_holds_a_large_inflation) {
  /* Land problem 2 (10 kPa) takes the epicardial apex 8 mm past the epicardium's bounding
     ellipsoid (2% margin): with the pericardium, no epicardial particle leaves it, they
     press on it, and the apex stays on the axis. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml, inflated, "");
  tu_run r = run_ok(yaml);
  const double *x = tu_field(r.s, "x");
  double free_apex = x[2]; /* particle 0: the endocardial apex */
  tu_done(&r);
  snprintf(yaml, sizeof yaml, inflated,
           "peri: {plugin: bc/pericardium, set: epi, exclude: base, margin: 0.02}\n");
  r = run_ok(yaml);
  double c[3], a[3];
  const char *cn[3] = {"peri.center.x", "peri.center.y", "peri.center.z"},
             *an[3] = {"peri.semi_axis.x", "peri.semi_axis.y", "peri.semi_axis.z"};
  for (int q = 0; q < 3; q++) {
    c[q] = tu_metric(r.s, cn[q]);
    a[q] = tu_metric(r.s, an[q]);
  }
  fprintf(stderr, "pericardium: centre (%.3g, %.3g, %.3g) mm, semi-axes (%.4g, %.4g, %.4g) mm\n",
          c[0] * 1e3, c[1] * 1e3, c[2] * 1e3, a[0] * 1e3, a[1] * 1e3, a[2] * 1e3);
  /* the epicardium is the ellipsoid rs = 10 mm, rl = 20 mm about the origin */
  for (int q = 0; q < 3; q++) ck_assert_msg(fabs(c[q]) < 3e-4, "centre %d at %g m", q, c[q]);
  ck_assert_msg(fabs(a[0] / 10.2e-3 - 1) < 0.03 && fabs(a[1] / 10.2e-3 - 1) < 0.03 &&
                    fabs(a[2] / 20.4e-3 - 1) < 0.03,
                "semi-axes %g %g %g", a[0], a[1], a[2]);
  x = tu_field(r.s, "x");
  const csk_pset *epi = csk_reg_set_find(&r.s->reg, "epi"),
                 *base = csk_reg_set_find(&r.s->reg, "base");
  double worst = 0;
  for (csph_index k = 0; k < epi->n; k++) {
    csph_index i = epi->index[k];
    int in_base = 0;
    for (csph_index b = 0; b < base->n; b++) in_base |= base->index[b] == i;
    if (in_base) continue;
    double q = 0;
    for (int d = 0; d < 3; d++) q += pow((x[3 * i + d] - c[d]) / a[d], 2);
    worst = fmax(worst, q);
  }
  double contacts = tu_metric(r.s, "peri.contacts");
  fprintf(stderr,
          "pericardium: %g particles on the ellipsoid, largest level %.12g; apex z "
          "%.4g mm free, %.4g mm held\n",
          contacts, worst, free_apex * 1e3, x[2] * 1e3);
  ck_assert_msg(worst <= 1 + 1e-12, "a particle left the ellipsoid: level %.15g", worst);
  ck_assert_msg(contacts >= 10, "the inflation should press particles onto the ellipsoid");
  ck_assert_msg(x[2] > free_apex, "the pericardium should hold the apex back");
  ck_assert_msg(fabs(x[0]) < 2e-4 && fabs(x[1]) < 2e-4, "the apex left the axis: (%g, %g) m", x[0],
                x[1]);
  tu_done(&r);
}
END_TEST

START_TEST(pericardium_springs_carry_the_load) {
  /* The sliding elastic support: the Land ellipsoid (epicardium rs 10 mm, rl 20 mm) hangs in
     its epicardial ellipsoid on springs alone, under a body force along its axis. In static
     equilibrium the springs, t = -alpha (g - g0) n with g the distance to the ellipsoid,
     carry the whole weight, whatever the tissue's own deformation. */
  const char *yaml =
      "geometry: {plugin: geometry/land_ellipsoid, resolution: 2 mm}\n"
      "sph: {neighbours: 20}\n"
      "time: {end: 1 s, dt: 1 s}\n"
      "mech: {plugin: mech/tlsph, integrator: quasi_static, ramp: 1 s, tolerance: 1e-9, "
      "body_force: [0, 0, -1000 m/s^2], law: {plugin: neo_hookean, mu: 100 kPa}}\n"
      "peri: {plugin: bc/pericardium, set: epi, margin: 0, alpha: 1e8 Pa/m}\n";
  tu_run r = run_ok(yaml);
  double c[3], a[3];
  const char *cn[3] = {"peri.center.x", "peri.center.y", "peri.center.z"},
             *an[3] = {"peri.semi_axis.x", "peri.semi_axis.y", "peri.semi_axis.z"};
  for (int q = 0; q < 3; q++) {
    c[q] = tu_metric(r.s, cn[q]);
    a[q] = tu_metric(r.s, an[q]);
  }
  const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X"), *V = tu_field(r.s, "volume");
  const csk_pset *epi = csk_reg_set_find(&r.s->reg, "epi");
  double carried[3] = {0, 0, 0}, vol = 0, moved = 0;
  for (csph_index k = 0; k < epi->n; k++) {
    csph_index i = epi->index[k];
    double g[2], n[3] = {0, 0, 0};
    for (int pass = 0; pass < 2; pass++) { /* the gap now (x) and at rest (X) */
      const double *p = pass == 0 ? x + 3 * i : X + 3 * i;
      double q = 0, gn = 0, gr[3];
      for (int d = 0; d < 3; d++) {
        q += pow((p[d] - c[d]) / a[d], 2);
        gr[d] = 2 * (p[d] - c[d]) / (a[d] * a[d]);
        gn += gr[d] * gr[d];
      }
      gn = sqrt(gn);
      g[pass] = (q - 1) / gn;
      if (pass == 0)
        for (int d = 0; d < 3; d++) n[d] = gr[d] / gn;
    }
    for (int d = 0; d < 3; d++) carried[d] -= 1e8 * (g[0] - g[1]) * epi->area[k] * n[d];
    moved = fmax(moved, fabs(x[3 * i + 2] - X[3 * i + 2]));
  }
  for (csph_index i = 0; i < r.s->reg.n_owned; i++) vol += V[i];
  double weight = 1000 * 1000 * vol; /* rho |g| V, the springs push along +z */
  fprintf(stderr, "pericardium springs: carry (%.3g, %.3g, %.6g) N of %.6g N; epi moved %.3g um\n",
          carried[0], carried[1], carried[2], weight, moved * 1e6);
  ck_assert_msg(moved > 1e-7, "the load should move the epicardium (%g m)", moved);
  ck_assert_msg(fabs(carried[2] / weight - 1) < 1e-4, "springs %g N, weight %g N", carried[2],
                weight);
  ck_assert(fabs(carried[0]) < 1e-6 * weight && fabs(carried[1]) < 1e-6 * weight);
  tu_done(&r);
}
END_TEST

/* The Land beam at 0.5 mm, where a particle sits at the tip (10, 0.5, 1) mm. */
static const char *beam = "geometry: {plugin: geometry/land_beam, divisions: 2}\n"
                          "fibres: {plugin: geometry/fibres_constant}\n"
                          "sph: {kernel: wendland_c2, support_radius: 1.01 mm}\n";

START_TEST(tagged_points_are_followed) {
  /* The beam's tip follows a tracked point: piecewise-linear frames are followed exactly at
     every step; cubic Hermite reproduces a quadratic motion exactly between interior frames. */
  const char *frames_linear = "point,t,x,y,z\n"
                              "7, 0, 0.01, 0.0005, 0.001\n"
                              "7, 0.5, 0.01, 0.0005, 0.0015\n"
                              "7, 1, 0.01, 0.0005, 0.0025\n";
  char quad[1024] = "# z = 1 mm + 2 mm (t / s)^2: a header may follow comments\npoint,t,x,y,z\n";
  for (int k = 0; k <= 4; k++) {
    double t = 0.25 * k;
    char row[128];
    snprintf(row, sizeof row, "3, %.17g, 0.01, 0.0005, %.17g\n", t, 1e-3 + 2e-3 * t * t);
    strcat(quad, row);
  }
  const char *files[2] = {frames_linear, quad}, *interp[2] = {"linear", "cubic"};
  for (int k = 0; k < 2; k++) {
    const char *path = tu_write(k ? "quadratic.csv" : "linear.csv", files[k]);
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%s"
             "time: {end: 1 s, dt: 0.125 s}\n"
             "output: {series_every: 0.125 s}\n"
             "mech: {plugin: mech/tlsph, integrator: quasi_static, tolerance: 1e-5, "
             "law: guccione}\n"
             "clamp: {plugin: bc/fixed, set: x0}\n"
             "track: {plugin: bc/tagged, file: %s, interpolation: %s}\n"
             "probes: {tip: {at: [10 mm, 0.5 mm, 1 mm], fields: [x]}}\n",
             beam, path, interp[k]);
    tu_run r = run_ok(yaml);
    ck_assert_double_eq(tu_metric(r.s, "track.points"), 1);
    ck_assert(tu_metric(r.s, "track.max_distance") < 1e-12); /* a particle sits at the tip */
    char *csv = tu_read(tu_join(r.out, "series.csv"));
    ck_assert_ptr_nonnull(csv);
    int rows = 0;
    for (char *line = strchr(csv, '\n'); line && line[1]; line = strchr(line + 1, '\n')) {
      double t, ke, xx, xy, xz; /* time, kinetic_energy, tip.x.{x,y,z} */
      if (sscanf(line + 1, "%lf,%lf,%lf,%lf,%lf", &t, &ke, &xx, &xy, &xz) != 5) continue;
      double want =
          k == 0 ? (t <= 0.5 ? 1e-3 + t * 1e-3 : 1.5e-3 + (t - 0.5) * 2e-3) : 1e-3 + 2e-3 * t * t;
      int interior = k == 0 || (t > 0.25 && t < 0.75); /* where the cubic slopes are exact */
      if (interior) {
        ck_assert_msg(fabs(xz - want) < 1e-15, "%s at t = %g: z %.17g, wanted %.17g", interp[k], t,
                      xz, want);
        rows++;
      }
      ck_assert_double_eq_tol(xx, 0.01, 1e-15);
    }
    free(csv);
    ck_assert_int_ge(rows, k == 0 ? 9 : 3);
    tu_done(&r);
  }
}
END_TEST

/* The same as frames in HDF5: time (F), position (F x P x 3), id (P); a NaN frame is one
   where the point was not tracked. Point 7 (the tip) follows its three frames; point 9 (the
   tip's lower edge), untracked in the middle frame, follows the line between the other two. */
START_TEST(tagged_points_from_hdf5) {
  char path[1024];
  snprintf(path, sizeof path, "%s", tu_join(tu_tmpdir(), "tracked.h5"));
  double time[3] = {0, 0.5, 1}, nan = NAN;
  double pos[3][2][3] = {{{0.01, 0.0005, 0.001}, {0.01, 0.0005, 0}},
                         {{0.01, 0.0005, 0.0015}, {nan, nan, nan}},
                         {{0.01, 0.0005, 0.0025}, {0.01, 0.0005, 0.0015}}};
  long long id[2] = {7, 9};
  hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  hid_t g = H5Gcreate2(f, "tracks", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hsize_t d1[1] = {3}, d3[3] = {3, 2, 3}, di[1] = {2};
  hid_t s1 = H5Screate_simple(1, d1, NULL), s3 = H5Screate_simple(3, d3, NULL),
        si = H5Screate_simple(1, di, NULL);
  hid_t a = H5Dcreate2(g, "time", H5T_NATIVE_DOUBLE, s1, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t b = H5Dcreate2(g, "position", H5T_NATIVE_DOUBLE, s3, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t c = H5Dcreate2(g, "id", H5T_NATIVE_LLONG, si, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ck_assert(H5Dwrite(a, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time) >= 0);
  ck_assert(H5Dwrite(b, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, pos) >= 0);
  ck_assert(H5Dwrite(c, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, id) >= 0);
  H5Dclose(a), H5Dclose(b), H5Dclose(c), H5Sclose(s1), H5Sclose(s3), H5Sclose(si);
  H5Gclose(g), H5Fclose(f);
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%s"
           "time: {end: 1 s, dt: 0.125 s}\n"
           "output: {series_every: 0.125 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, tolerance: 1e-5, law: guccione}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n"
           "track: {plugin: bc/tagged, file: %s, group: tracks}\n"
           "probes: {tip: {at: [10 mm, 0.5 mm, 1 mm], fields: [x]}, "
           "low: {at: [10 mm, 0.5 mm, 0], fields: [x]}}\n",
           beam, path);
  tu_run r = run_ok(yaml);
  ck_assert_double_eq(tu_metric(r.s, "track.points"), 2);
  char *csv = tu_read(tu_join(r.out, "series.csv"));
  ck_assert_ptr_nonnull(csv);
  int rows = 0;
  for (char *line = strchr(csv, '\n'); line && line[1]; line = strchr(line + 1, '\n')) {
    double t, ke, tx, ty, tz, lx, ly, lz;
    if (sscanf(line + 1, "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &t, &ke, &tx, &ty, &tz, &lx, &ly,
               &lz) != 8)
      continue;
    double tip = t <= 0.5 ? 1e-3 + t * 1e-3 : 1.5e-3 + (t - 0.5) * 2e-3, low = 1.5e-3 * t;
    ck_assert_msg(fabs(tz - tip) < 1e-15, "t = %g: tip z %.17g, wanted %.17g", t, tz, tip);
    ck_assert_msg(fabs(lz - low) < 1e-15, "t = %g: low z %.17g, wanted %.17g", t, lz, low);
    rows++;
  }
  free(csv);
  ck_assert_int_ge(rows, 9);
  tu_done(&r);
  /* a position of the wrong shape is refused with the file */
  f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  s1 = H5Screate_simple(1, d1, NULL);
  hsize_t bad[3] = {2, 2, 3};
  s3 = H5Screate_simple(3, bad, NULL);
  a = H5Dcreate2(f, "time", H5T_NATIVE_DOUBLE, s1, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  b = H5Dcreate2(f, "position", H5T_NATIVE_DOUBLE, s3, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ck_assert(H5Dwrite(a, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time) >= 0);
  ck_assert(H5Dwrite(b, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, pos) >= 0);
  H5Dclose(a), H5Dclose(b), H5Sclose(s1), H5Sclose(s3), H5Fclose(f);
  snprintf(yaml, sizeof yaml,
           "%s"
           "time: {end: 1 s, dt: 1 s}\n"
           "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione}\n"
           "track: {plugin: bc/tagged, file: %s}\n",
           beam, path);
  r = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "tracked.h5: position is 2 x 2 x 3; with 3 frame times");
  tu_done(&r);
}
END_TEST

START_TEST(tagged_points_refused) {
  /* Two points nearest to one particle, a malformed row and an id too large are refused with
     the file. */
  const char *two = tu_write("two.csv", "1, 0, 0.01, 0.0005, 0.001\n2, 0, 0.01, 0.0005, 0.00101\n");
  const char *bad = tu_write("bad.csv", "1, 0, 0.01, 0.0005, 0.001\n1, 0.5, 0.01, oops\n");
  /* found by tests/fuzz/fuzz_tracks: an id past 2^53 is "whole", and did not fit a long */
  const char *huge = tu_write("huge.csv", "111111111111111111111111.3 0 1 0 1\n");
  static const char huge_says[] =
      "huge.csv:1:1: the point id 1.11111e+23 is not an integer from -2^53 to 2^53";
  const char *paths[3] = {two, bad, huge},
             *needle[3] = {"share their nearest particle", "bad.csv:2:", huge_says};
  for (int k = 0; k < 3; k++) {
    char yaml[2048];
    snprintf(yaml, sizeof yaml,
             "%s"
             "time: {end: 1 s, dt: 1 s}\n"
             "mech: {plugin: mech/tlsph, integrator: quasi_static, law: guccione}\n"
             "track: {plugin: bc/tagged, file: %s}\n",
             beam, paths[k]);
    tu_run r = tu_scene(yaml, NULL, 0);
    ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
    tu_assert_error_has(r.s, needle[k]);
    tu_done(&r);
  }
}
END_TEST

START_TEST(fixed_normal_slides) {
  /* bc/fixed with components: normal holds z0 along its normal only: it slides in x. */
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "%stime: {end: 3 ms}\n"
           "mech: {plugin: mech/tlsph, integrator: verlet, law: {plugin: neo_hookean, mu: 5 kPa}, "
           "body_force: [3 m/s^2, 0, -9 m/s^2], damping: 0.2}\n"
           "floor: {plugin: bc/fixed, set: z0, components: normal}\n",
           block);
  tu_run r = run_ok(yaml);
  const double *x = tu_field(r.s, "x"), *X = tu_field(r.s, "X");
  const csk_pset *z0 = csk_reg_set_find(&r.s->reg, "z0");
  double slid = 0;
  for (csph_index k = 0; k < z0->n; k++) {
    csph_index i = z0->index[k];
    ck_assert_double_eq_tol(x[3 * i + 2], X[3 * i + 2], 1e-18);
    slid = fmax(slid, fabs(x[3 * i] - X[3 * i]));
  }
  ck_assert_msg(slid > 1e-7, "z0 particles should slide in x (max %g)", slid);
  tu_done(&r);
}
END_TEST

START_TEST(normal_springs_do_not_resist_a_turn_about_the_axis) {
  /* The cardiac elastodynamics benchmark's supports (scenes/elastodynamics_step0b.yaml at
     10 mm, prepared): against a small rigid turn about the long axis x, u = theta e_x x X,
     the epicardial springs along the reference normal have the stiffness
     alpha sum ((e_x x X).N)^2 A. With the ellipsoid's own normals the turn is tangent and it
     vanishes, as in the benchmark's continuum problem; the base's springs, alpha_base
     sum |e_x x X|^2 A, are then the only resistance: on the exact base, the conical band
     between the rims (r0, x0) and (r1, x1), alpha_base 2 pi L (r1^4 - r0^4) / (4 (r1 - r0))
     with L its slant, 0.1598 N m/rad. Normals estimated from the cloud, or a finite-element
     mesh's flat facets (10 N m/rad at 10 mm: docs/VERIFICATION.md, the part fem), would add
     a spurious stiffness that delays the turn. */
  const char *overrides[] = {"geometry.resolution=10mm", NULL};
  char *yaml = tu_read(CSPH_SOURCE_DIR "/scenes/elastodynamics_step0b.yaml");
  tu_run r = tu_scene(yaml, overrides, 0);
  free(yaml);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = tu_field(r.s, "X");
  double k[2] = {0, 0}, scale = 0;
  const char *sets[2] = {"epi", "base"};
  const double alpha[2] = {1e8, 1e5};
  for (int m = 0; m < 2; m++) {
    const csk_pset *set = csk_reg_set_find(&r.s->reg, sets[m]);
    ck_assert_ptr_nonnull(set);
    for (csph_index j = 0; j < set->n; j++) {
      const double *P = X + 3 * set->index[j], *N = set->normal + 3 * j;
      double rot[3] = {0, -P[2], P[1]}; /* e_x x X */
      double rn = rot[1] * N[1] + rot[2] * N[2], rr = rot[1] * rot[1] + rot[2] * rot[2];
      if (m == 0) {
        k[0] += alpha[0] * rn * rn * set->area[j];
        scale += alpha[0] * rr * set->area[j];
      } else {
        k[1] += alpha[1] * rr * set->area[j];
      }
    }
  }
  /* the rims of the scene's geometry: endocardium 25 x 90 mm and epicardium 35 x 97 mm, cut
     where cos(mu) = 5/17 and 5/20 */
  double r0 = 25e-3 * sqrt(1 - 25.0 / 289), x0 = 90e-3 * 5 / 17;
  double r1 = 35e-3 * sqrt(1 - 25.0 / 400), x1 = 97e-3 * 5 / 20;
  double slant = hypot(x1 - x0, r1 - r0);
  double exact = alpha[1] * 2 * acos(-1.0) * slant * (pow(r1, 4) - pow(r0, 4)) / (4 * (r1 - r0));
  fprintf(stderr,
          "turn about x: epicardial springs %.3g N m/rad (of a scale %.3g), base %.4f (exact "
          "%.4f)\n",
          k[0], scale, k[1], exact);
  ck_assert_msg(k[0] < 1e-12 * scale, "the epicardial springs resist the turn: %g N m/rad", k[0]);
  ck_assert_msg(fabs(k[1] / exact - 1) < 0.1, "the base's springs: %g N m/rad, exact %g", k[1],
                exact);
  tu_done(&r);
}
END_TEST

int main(void) {
  Suite *s = suite_create("plugins/bc");
  TCase *tc = tcase_create("bc");
  tcase_set_timeout(tc, 600);
  tcase_add_test(tc, robin_springs_balance_the_load);
  tcase_add_test(tc, robin_normal_leaves_the_tangent_free);
  tcase_add_test(tc, stiff_springs_set_the_step);
  tcase_add_test(tc, pericardium_holds_a_large_inflation);
  tcase_add_test(tc, pericardium_springs_carry_the_load);
  tcase_add_test(tc, tagged_points_are_followed);
  tcase_add_test(tc, tagged_points_from_hdf5);
  tcase_add_test(tc, tagged_points_refused);
  tcase_add_test(tc, fixed_normal_slides);
  tcase_add_test(tc, normal_springs_do_not_resist_a_turn_about_the_axis);
  suite_add_tcase(s, tc);
  return tu_main(s, NULL);
}
