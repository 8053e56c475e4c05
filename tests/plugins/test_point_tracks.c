/* mech/point_tracks, the objective of `cardiosph fit`: its RMSD against one computed here
   for a motion it must reproduce exactly (affine in space, linear in time, on an irregular
   cloud, with frames between steps and a missing pair); recorded tracks compared back (zero
   without noise, the expected RMSD with it); bad tracks files. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../test_plugins/affine_motion.h"
#include "testutil.h"

#define T_MOTION 0.1 /* s: test/affine_motion's T */

/* A random cloud in a 4 mm cube, moved by test/affine_motion, and a tracks instance. */
static tu_run tracks_scene(const char *tracks_yaml) {
  char yaml[4096];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [4 mm, 4 mm, 4 mm], spacing: 0.5 mm, "
           "fill: random, seed: 3}\n"
           "move: {plugin: test/affine_motion, T: %g s}\n"
           "tracks: {plugin: mech/point_tracks, %s}\n"
           "time: {end: 0.1 s, dt: 0.02 s}\n",
           T_MOTION, tracks_yaml);
  return tu_scene(yaml, NULL, 1);
}

/* The offset added to point m in frame f: known, so that the RMSD is known. */
static void offset(int m, int f, double *d) {
  d[0] = 1e-5 * sin(m + 2.0 * f);
  d[1] = 1e-5 * cos(3.0 * m);
  d[2] = 5e-6 * (f - 1.5);
}

START_TEST(rmsd_of_a_known_motion) {
  static const double times[4] = {0, 0.025, 0.05, 0.1}; /* 0.025: between two steps */
  char *text = malloc(1 << 16);
  size_t len = (size_t)sprintf(text, "# a test\npoint, frame, time_ms, x_mm, y_mm, z_mm\n");
  double sum = 0, frame_sum[4] = {0};
  int pairs = 0, frame_pairs[4] = {0};
  for (int f = 0; f < 4; f++)
    for (int m = 0; m < 30; m++) {
      if (f == 2 && m == 7) continue; /* a point lost in one frame */
      double P[3] = {(0.5 + 0.1 * m) * 1e-3, (3.5 - 0.09 * m) * 1e-3, (0.6 + 0.1 * (m % 7)) * 1e-3};
      double x[3], d[3] = {0, 0, 0};
      affine_motion(P, times[f] / T_MOTION, x);
      if (f > 0) {
        offset(m, f, d);
        double e2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        sum += e2;
        pairs++;
        frame_sum[f] += e2;
        frame_pairs[f]++;
      }
      len += (size_t)sprintf(text + len, "%d, %d, %.17g, %.17g, %.17g, %.17g\n", 100 + m, 2 * f,
                             times[f] * 1e3, (x[0] + d[0]) * 1e3, (x[1] + d[1]) * 1e3,
                             (x[2] + d[2]) * 1e3);
    }
  char cfg[512];
  snprintf(cfg, sizeof cfg, "data: %s", tu_write("known.csv", text));
  free(text);
  tu_run r = tracks_scene(cfg);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double want = sqrt(sum / pairs), got = tu_metric(r.s, "tracks.rmsd");
  fprintf(stderr, "point_tracks: rmsd %.15g m, expected %.15g m\n", got, want);
  ck_assert_double_eq_tol(got, want, 1e-9 * want);
  ck_assert_double_eq(tu_metric(r.s, "tracks.pairs"), pairs);
  ck_assert_double_eq(tu_metric(r.s, "tracks.frames"), 3);
  for (int f = 1; f < 4; f++) {
    char name[64];
    snprintf(name, sizeof name, "tracks.frame.%d.rmsd", 2 * f);
    ck_assert_double_eq_tol(tu_metric(r.s, name), sqrt(frame_sum[f] / frame_pairs[f]), 1e-9 * want);
    snprintf(name, sizeof name, "tracks.frame.%d.time", 2 * f);
    ck_assert_double_eq_tol(tu_metric(r.s, name), times[f], 1e-15);
  }
  tu_done(&r);
}
END_TEST

START_TEST(recorded_tracks_compare_back) {
  for (int noisy = 0; noisy < 2; noisy++) {
    double sigma = noisy ? 1e-5 : 0;
    const char *path = tu_join(tu_tmpdir(), noisy ? "noisy.csv" : "clean.csv");
    char cfg[1024];
    snprintf(cfg, sizeof cfg, "record: %s, points: 2000, every: 0.025 s, noise: %g m, seed: 5",
             path, sigma);
    tu_run r = tracks_scene(cfg);
    ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
    ck_assert_double_eq(tu_metric(r.s, "tracks.frames"), 5);
    tu_done(&r);
    char *p = strdup(path);
    snprintf(cfg, sizeof cfg, "data: %s", p);
    free(p);
    r = tracks_scene(cfg);
    ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
    double got = tu_metric(r.s, "tracks.rmsd");
    if (!noisy) { /* the file holds 9 digits of mm */
      fprintf(stderr, "point_tracks: recorded without noise, rmsd %.3g m\n", got);
      ck_assert_double_lt(got, 1e-11);
    } else {
      /* Frame 0's noise n0 moves the material point, so frame k compares F n0 with nk:
         E|F n0 - nk|^2 = sigma^2 (|F|^2 + 3), F = I + s G, averaged over the frames. */
      double e2 = 0;
      for (int k = 1; k <= 4; k++) {
        double s = 0.025 * k / T_MOTION, f2 = 0;
        for (int a = 0; a < 9; a++) {
          double Fa = (a % 4 == 0) + s * affine_G[a];
          f2 += Fa * Fa;
        }
        e2 += sigma * sigma * (f2 + 3) / 4;
      }
      fprintf(stderr, "point_tracks: noise %g m: rmsd %.4g m, expected %.4g m\n", sigma, got,
              sqrt(e2));
      ck_assert_double_lt(fabs(got - sqrt(e2)), 0.03 * sqrt(e2)); /* about 6 standard errors */
    }
    tu_done(&r);
  }
}
END_TEST

static void assert_refused(const char *name, const char *text, const char *needle) {
  char cfg[512];
  snprintf(cfg, sizeof cfg, "data: %s", tu_write(name, text));
  tu_run r = tracks_scene(cfg);
  ck_assert_msg(r.status == CSPH_ERR_INPUT, "%s: status %d", name, r.status);
  tu_assert_error_has(r.s, needle);
  tu_done(&r);
}

START_TEST(bad_tracks_are_refused) {
  static const char head[] = "point,frame,time_s,x_mm,y_mm,z_mm\n";
  char buf[1024];
  assert_refused("nocol.csv", "point,frame,time_s,x_mm,y_mm\n0,0,0,1,1,1\n",
                 "nocol.csv:1: no column for z");
  assert_refused("badunit.csv", "point,frame,time_s,x_in,y_mm,z_mm\n", "no column for x");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n0,1,0.05,1,1,oops\n", head);
  assert_refused("nan.csv", buf, "nan.csv:3:14: expected a number, found 'oops'");
  snprintf(buf, sizeof buf, "%s0,1,0.05,1,1,1\n", head);
  assert_refused("noref.csv", buf, "no frame 0");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n", head);
  assert_refused("onlyref.csv", buf, "only frame 0");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n0,1,0.05,1,1,1\n1,0,0,2,2,2\n1,1,0.06,2,2,2\n", head);
  assert_refused("time.csv", buf, "time.csv:5: frame 1 at time 0.06 s");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n0,1,0.05,1,1,1\n0,1,0.05,1,1,1\n", head);
  assert_refused("twice.csv", buf, "point 0 appears twice in frame 1");
  snprintf(buf, sizeof buf, "%s0,0,0.01,1,1,1\n0,1,0.05,1,1,1\n", head);
  assert_refused("late.csv", buf, "frame 0 is the reference configuration, at time 0");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n0,1,0.05,1,1,1\n1,1,0.05,2,2,2\n", head);
  assert_refused("lost.csv", buf, "point 1 has no frame 0");
  /* millimetres written as metres: every point far outside the 4 mm cube */
  snprintf(buf, sizeof buf, "point,frame,time_s,x_m,y_m,z_m\n0,0,0,1,1,1\n0,1,0.05,1,1,1\n");
  assert_refused("units.csv", buf, "outside the tissue? Check the units");
  snprintf(buf, sizeof buf, "%s0,0,0,1,1,1\n0,1,0.05,1,1,1\n0,2,0.5,1,1,1\n", head);
  assert_refused("after.csv", buf, "frame 2 at 0.5 s comes after the run's end at 0.1 s");
  assert_refused("empty.csv", "# nothing\n", "no tracks");
  tu_run r = tracks_scene("points: 10");
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "give either data");
  tu_done(&r);
}
END_TEST

static Suite *suite(void) {
  Suite *s = suite_create("point_tracks");
  TCase *tc = tcase_create("objective");
  tcase_add_test(tc, rmsd_of_a_known_motion);
  tcase_add_test(tc, recorded_tracks_compare_back);
  tcase_add_test(tc, bad_tracks_are_refused);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(suite(), NULL); }
