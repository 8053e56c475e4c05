/* mech/sphere0d, the reduced 0D ventricle: its static equilibrium against the Guccione energy
   written out here, with and without an active stress; the coupled beat of
   scenes/lv_beat_0d.yaml (metrics, the step's error, what it loads); bad input. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

/* dW/dlam of the Guccione law on the sphere's path F = diag(lam, lam, lam^-2) in the frame
   (fibre, cross-fibre, radial): W = C/2 (exp Q - 1), Q = bf e^2 + bt (e^2 + en^2), with
   e = (lam^2 - 1)/2 in the plane and en = (lam^-4 - 1)/2 across it. */
static double guccione_dwdl(double lam, double C, double bf, double bt) {
  double e = 0.5 * (lam * lam - 1), en = 0.5 * (pow(lam, -4) - 1);
  double Q = bf * e * e + bt * (e * e + en * en);
  double dQ = 2 * bf * e * lam + 2 * bt * (e * lam + en * (-2 * pow(lam, -5)));
  return 0.5 * C * exp(Q) * dQ;
}

/* The stretch at which (d0/R0) (dW/dlam + lam sigma) = p lam^2, by bisection. */
static double equilibrium(double p, double sigma, double R0, double d0) {
  double lo = 0.5, hi = 3;
  for (int it = 0; it < 200; it++) {
    double mid = 0.5 * (lo + hi);
    double g = d0 / R0 * (guccione_dwdl(mid, 1e3, 8, 2) + mid * sigma) - p * mid * mid;
    if (g > 0)
      hi = mid;
    else
      lo = mid;
  }
  return 0.5 * (lo + hi);
}

/* A sphere under a pressure ramped to p and held, damped by its tissue viscosity, with an
   optional prescribed active stress; returns its final stretch. */
static double settled_stretch(double p, double sigma) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 1 mm}\n"
           "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
           "%s"
           "lv: {plugin: mech/sphere0d, law: {plugin: guccione, C: 1 kPa, bf: 8, bt: 2, bfs: 4},"
           " radius: 30 mm, thickness: 10 mm, tissue_viscosity: 50 Pa*s}\n"
           "pv: {plugin: circulation/prescribed, cavity: lv, pressure: %.17g Pa, ramp: 0.2 s}\n"
           "time: {end: 3 s, dt: 1 ms}\n",
           sigma > 0 ? "act: {plugin: sarcomere/prescribed, tension: 5 kPa, ramp: 0.2 s}\n" : "",
           p);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double lam = tu_metric(r.s, "lv.volume") / tu_metric(r.s, "lv.volume_reference");
  ck_assert_double_eq_tol(tu_metric(r.s, "lv.volume_reference"), 4.0 / 3.0 * TU_PI * 27e-6, 1e-15);
  /* the particles follow the incompressible radial map */
  csph_index last = r.s->reg.n_owned - 1; /* the corner (2, 2, 2) mm */
  const double *X = tu_field(r.s, "X") + 3 * last, *x = tu_field(r.s, "x") + 3 * last;
  double l = cbrt(lam), R = sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2]);
  double rr = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  ck_assert_double_gt(R, 3e-3);
  ck_assert_double_eq_tol(rr * rr * rr, R * R * R + 27e-6 * (l * l * l - 1), 1e-12 * 27e-6);
  tu_done(&r);
  return l;
}

START_TEST(static_inflation) {
  for (int k = 0; k < 2; k++) {
    double p = k ? 2e3 : 500, lam = settled_stretch(p, 0), ref = equilibrium(p, 0, 0.03, 0.01);
    fprintf(stderr, "sphere0d: p = %g Pa, passive: lam %.8f, equilibrium %.8f\n", p, lam, ref);
    ck_assert_double_lt(fabs(lam - ref), 1e-6 * (ref - 1));
    ck_assert_double_gt(lam, 1.05);
  }
}
END_TEST

START_TEST(static_with_active_stress) {
  double p = 2e3, lam = settled_stretch(p, 5e3), ref = equilibrium(p, 5e3, 0.03, 0.01);
  double passive = equilibrium(p, 0, 0.03, 0.01);
  fprintf(stderr, "sphere0d: p = %g Pa, sigma 5 kPa: lam %.8f, equilibrium %.8f (passive %.6f)\n",
          p, lam, ref, passive);
  ck_assert_double_lt(fabs(lam - ref), 1e-6 * (ref - 1));
  ck_assert_double_lt(lam, passive - 0.01); /* the active stress holds the wall in */
}
END_TEST

typedef struct beat_metrics {
  double edv, esv, ef, p_max;
} beat_metrics;

/* scenes/lv_beat_0d.yaml with one override (or none), its output reduced to the summary. */
static beat_metrics beat(const char *set, int check) {
  char *text = tu_read(CSPH_SOURCE_DIR "/scenes/lv_beat_0d.yaml");
  ck_assert_ptr_nonnull(text);
  const char *over[] = {"output.every=1.61s", "output.series_every=0", set, NULL};
  tu_run r = tu_scene(text, over, 1);
  free(text);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  beat_metrics m = {tu_metric(r.s, "lv.edv"), tu_metric(r.s, "lv.esv"), tu_metric(r.s, "lv.ef"),
                    tu_metric(r.s, "lv.p_max")};
  fprintf(stderr,
          "lv_beat_0d%s%s: EDV %.3f mL, ESV %.3f mL, EF %.3f%%, p_max %.2f mmHg, %lld steps\n",
          set ? ", " : "", set ? set : "", 1e6 * m.edv, 1e6 * m.esv, 100 * m.ef, m.p_max / 133.322,
          (long long)r.s->step);
  if (check) { /* every particle activated, and no 3D mechanics loaded */
    ck_assert_double_eq(tu_metric(r.s, "ep.not_activated"), 0);
    for (int i = 0; i < csph_session_plugin_count(r.s); i++) {
      const char *name = csph_session_plugin_name(r.s, i);
      ck_assert_msg(strcmp(name, "mech/tlsph") && strcmp(name, "mech/cavity"), "loaded %s", name);
    }
  }
  tu_done(&r);
  return m;
}

/* The coupled beat at the defaults (BDF2 at the kernel's 1.5 ms step): a physiological loop,
   against the same at half the step and against explicit RK4 sub-steps (at a quarter of the
   step the EF is 58.46% against 58.40%, the peak pressure 0.2% lower: docs/RESULTS.md). */
START_TEST(coupled_beat) {
  beat_metrics m = beat(NULL, 1), q = beat("time.dt=0.75ms", 0), k = beat("lv.integrator=rk4", 0);
  ck_assert_double_gt(m.ef, 0.3);
  ck_assert_double_lt(m.ef, 0.8);
  ck_assert_double_gt(m.p_max / 133.322, 60);
  ck_assert_double_lt(m.p_max / 133.322, 200);
  const beat_metrics *ref[2] = {&q, &k};
  for (int j = 0; j < 2; j++) {
    ck_assert_double_lt(fabs(m.ef - ref[j]->ef), 0.002);
    ck_assert_double_lt(fabs(m.p_max - ref[j]->p_max), 0.005 * ref[j]->p_max);
    ck_assert_double_lt(fabs(m.edv - ref[j]->edv), 0.005 * ref[j]->edv);
    ck_assert_double_lt(fabs(m.esv - ref[j]->esv), 0.005 * ref[j]->esv);
  }
}
END_TEST

START_TEST(bad_input) {
  const char *base = "geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 1 mm}\n"
                     "fibres: {plugin: geometry/fibres_constant, direction: [1, 0, 0]}\n"
                     "time: {end: 0.1 s, dt: 1 ms}\n";
  char yaml[1024];
  snprintf(yaml, sizeof yaml, "%slv: {plugin: mech/sphere0d, radius: 30 mm}\n", base);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "law");
  tu_done(&r);
  snprintf(yaml, sizeof yaml,
           "%slv: {plugin: mech/sphere0d, law: {plugin: guccione}, thickness: 0 mm}\n", base);
  r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "thickness");
  tu_done(&r);
  /* a step load far beyond what the wall bears stops the run with the time and a hint */
  snprintf(yaml, sizeof yaml,
           "%slv: {plugin: mech/sphere0d, law: {plugin: guccione, C: 1 kPa}, radius: 30 mm, "
           "thickness: 1 mm}\npv: {plugin: circulation/prescribed, cavity: lv, pressure: 1 MPa}\n",
           base);
  r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "plug-in lv (mech/sphere0d)");
  tu_assert_error_has(r.s, "lower time.dt");
  tu_done(&r);
}
END_TEST

int main(void) {
  Suite *s = suite_create("sphere0d");
  TCase *t = tcase_create("sphere0d");
  tcase_set_timeout(t, 300);
  tcase_add_test(t, static_inflation);
  tcase_add_test(t, static_with_active_stress);
  tcase_add_test(t, coupled_beat);
  tcase_add_test(t, bad_input);
  suite_add_tcase(s, t);
  return tu_main(s, NULL);
}
