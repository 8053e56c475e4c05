/* Sarcomere plug-ins, driven by a prescribed fibre strain (test/fibre_driver, a stand-in for
   the mechanics): the Bestel-Clement-Sorine model's isometric twitch, a quick release against
   an independent explicit integration of the same equations, its stability at steps far
   above the tu_series element's time scale, and the energy it stores, which only decreases once
   the activation ends. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

/* The model's default parameters (sarcomere/bestel_clement_sorine), with n0 = 1. */
static const double SIGMA0 = 125e3, K0 = 1e5, ES = 1e7, MU = 70, ALPHA = 1.5, KATP = 35,
                    KRS = 20;

static tu_run run(const char *dt, const char *end, const char *every, const char *sarc,
                  const char *drive) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "time: {end: %s, dt: %s}\n"
           "output: {series_every: %s, fields: [e_c]}\n"
           "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
           "sarc: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed, "
           "starling: none%s}\n"
           "drive: {plugin: test/fibre_driver%s}\n",
           end, dt, every, sarc, drive);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

/* An independent reference: the model as an ODE system in (e_c, k_c, tau_c), with de_c/dt
   from the tu_series element, (tau_c + mu de_c/dt)(1 + 2 e_c)^3 = Es (e1D - e_c)(1 + 2 e1D),
   integrated by classical RK4 at a step far below mu / Es; n0 = 1. */
typedef struct ref_case {
  double onset, apd;                    /* sharp activation */
  double e0, rate, r_start, r_duration; /* e1D(t) as test/fibre_driver */
} ref_case;

static double ref_e1d(const ref_case *c, double t, double *rate) {
  double s = t - c->r_start;
  *rate = s > 0 && s < c->r_duration ? c->rate : 0;
  s = s < 0 ? 0 : s > c->r_duration ? c->r_duration : s;
  return c->e0 + c->rate * s;
}

static void ref_rhs(const ref_case *c, double t, const double *y, double *dy) {
  double rate, e = ref_e1d(c, t, &rate);
  double u = t >= c->onset && t <= c->onset + c->apd ? KATP : -KRS, up = u > 0 ? u : 0;
  double w = 1 + 2 * y[0];
  double ed = (ES * (e - y[0]) * (1 + 2 * e) / (w * w * w) - y[2]) / MU;
  double a = fabs(u) + ALPHA * fabs(ed);
  dy[0] = ed;
  dy[1] = -a * y[1] + K0 * up;
  dy[2] = -a * y[2] + y[1] * ed + SIGMA0 * up;
}

/* sigma_1D of the reference at the times ts (sorted). */
static void ref_solve(const ref_case *c, int m, const double *ts, double *sig) {
  double y[3] = {0, 0, 0}, t = 0, h = 2e-7;
  for (int k = 0; k < m; k++) {
    while (t < ts[k] - 1e-15) {
      double hh = fmin(h, ts[k] - t), k1[3], k2[3], k3[3], k4[3], yt[3];
      ref_rhs(c, t, y, k1);
      for (int q = 0; q < 3; q++) yt[q] = y[q] + 0.5 * hh * k1[q];
      ref_rhs(c, t + 0.5 * hh, yt, k2);
      for (int q = 0; q < 3; q++) yt[q] = y[q] + 0.5 * hh * k2[q];
      ref_rhs(c, t + 0.5 * hh, yt, k3);
      for (int q = 0; q < 3; q++) yt[q] = y[q] + hh * k3[q];
      ref_rhs(c, t + hh, yt, k4);
      for (int q = 0; q < 3; q++) y[q] += hh / 6 * (k1[q] + 2 * k2[q] + 2 * k3[q] + k4[q]);
      t += hh;
    }
    double rate, e = ref_e1d(c, t, &rate), w = 1 + 2 * y[0];
    sig[k] = ES * (e - y[0]) / (w * w);
  }
}

START_TEST(isometric_twitch) {
  /* e1D = 0; activation from 50 to 350 ms. The tension stays 0 before, rises monotonically
     towards its plateau below sigma0, falls monotonically after repolarisation and returns to
     rest; the plateau is the model's isometric steady state. At the step of 1 ms (140 times
     the tu_series element's time scale mu/Es) it agrees with a step of 0.05 ms to 1% of the
     peak. */
  const double onset = 0.05, apd = 0.3;
  tu_run r = run("1 ms", "900 ms", "1 ms", ", onset: 50 ms, apd: 300 ms", "");
  tu_series T = tu_series_read(r.out, "sarc.tension");
  double peak = 0, t_peak = 0;
  for (int i = 0; i < T.n; i++) {
    if (T.v[i] > peak) peak = T.v[i], t_peak = T.t[i];
    if (T.t[i] < onset - 1e-9) ck_assert_double_eq_tol(T.v[i], 0, 1e-9);
    if (i == 0) continue;
    double d = T.v[i] - T.v[i - 1];
    if (T.t[i] > onset + 1e-9 && T.t[i] < onset + apd - 1e-6)
      ck_assert_msg(d >= -1e-9 * peak, "the rise is not monotone at t = %g s", T.t[i]);
    if (T.t[i - 1] >= onset + apd + 1e-9)
      ck_assert_msg(d <= 1e-9 * peak, "the decay is not monotone at t = %g s", T.t[i]);
  }
  /* the isometric plateau: tau_c = sigma0, sigma = sigma0 (1 + 2 e_c) with
     Es (-e_c) = sigma (1 + 2 e_c)^2 */
  double ec = 0;
  for (int k = 0; k < 50; k++) {
    double sg = SIGMA0 * (1 + 2 * ec);
    ec = -sg * (1 + 2 * ec) * (1 + 2 * ec) / ES;
  }
  double plateau = SIGMA0 * (1 + 2 * ec);
  fprintf(stderr, "isometric twitch: peak %.1f Pa at %.3f s, plateau %.1f Pa, at rest %.3g Pa\n",
          peak, t_peak, plateau, T.v[T.n - 1]);
  ck_assert(peak < SIGMA0);
  ck_assert_double_eq_tol(peak, plateau, 1e-3 * plateau);
  ck_assert(t_peak > onset && t_peak < onset + apd + 0.002);
  ck_assert(T.v[T.n - 1] < 1e-3 * peak);
  ck_assert_double_eq_tol(tu_metric(r.s, "sarc.tension_max"), peak, 1e-6 * peak);

  tu_run f = run("0.05 ms", "900 ms", "1 ms", ", onset: 50 ms, apd: 300 ms", "");
  tu_series Tf = tu_series_read(f.out, "sarc.tension");
  double err = 0;
  for (int i = 0; i < T.n; i++) err = fmax(err, fabs(T.v[i] - tu_series_at(&Tf, T.t[i])));
  fprintf(stderr, "  largest difference between the steps 1 ms and 0.05 ms: %.3g Pa (%.2f%%)\n",
          err, 100 * err / peak);
  ck_assert(err < 0.01 * peak);
  tu_series_free(&T);
  tu_series_free(&Tf);
  tu_done(&r);
  tu_done(&f);
}
END_TEST

START_TEST(quick_release) {
  /* Active from 0 to 1 s; at 300 ms the fibre shortens by 1% in 0.2 ms. The tension drops
     (viscosity, the contractile element's stiffness, cross-bridges broken by the fast
     shortening) and redevelops. The plug-in's curve follows the independent explicit
     integration to 0.5% of sigma0 at steps of 10 us and 50 us (20 and 4 steps over the
     release; the mechanics' steps are of this order), and so does its ODE form, integrated
     by RK4 at 5 us as an explicit mechanics does. */
  ref_case c = {0, 1, 0, -50, 0.3, 2e-4};
  const char *sarc = ", onset: 0 s, apd: 1 s";
  const char *drive = ", rate: -50 1/s, start: 300 ms, duration: 0.2 ms";
  const char *steps[3] = {"0.01 ms", "0.05 ms", "0.005 ms"};
  const char *schemes[3] = {"", "", ", scheme: rk4"};
  const double tol[3] = {0.005, 0.005, 0.005};
  for (int k = 0; k < 3; k++) {
    char dr[256];
    snprintf(dr, sizeof dr, "%s%s", drive, schemes[k]);
    tu_run r = run(steps[k], "360 ms", "0.1 ms", sarc, dr);
    tu_series T = tu_series_read(r.out, "sarc.tension");
    double *ref = malloc(sizeof *ref * (size_t)T.n);
    ref_solve(&c, T.n, T.t, ref);
    double err = 0, before = tu_series_at(&T, 0.3), low = INFINITY, low_ref = INFINITY;
    for (int i = 0; i < T.n; i++) {
      err = fmax(err, fabs(T.v[i] - ref[i]));
      if (T.t[i] >= 0.3 && T.t[i] <= 0.31) {
        low = fmin(low, T.v[i]);
        low_ref = fmin(low_ref, ref[i]);
      }
    }
    fprintf(stderr,
            "quick release, step %s%s: %.1f Pa before, lowest %.1f Pa (reference %.1f), %.1f Pa "
            "50 ms later; largest difference to the reference %.3g Pa (%.2f%% of sigma0)\n",
            steps[k], k == 2 ? " (its ODE form by RK4)" : "", before, low, low_ref, tu_series_at(&T, 0.35), err,
            100 * err / SIGMA0);
    ck_assert(low_ref < before - 3e3); /* the release is felt */
    ck_assert(low < before - 3e3);
    ck_assert(tu_series_at(&T, 0.35) > 0.98 * before); /* and the tension redevelops */
    ck_assert_msg(err < tol[k] * SIGMA0, "step %s: %.3g Pa off the reference", steps[k], err);
    free(ref);
    tu_series_free(&T);
    tu_done(&r);
  }
}
END_TEST

START_TEST(stable_at_large_steps) {
  /* Steps of 2.5 and 5 ms are 350 and 700 times mu / Es: the implicit step stays in
     [0, sigma0] with monotone phases, and its error against a step of 0.05 ms is first order
     (halves with the step). */
  const char *steps[2] = {"5 ms", "2.5 ms"};
  double err[2] = {0, 0};
  tu_run f = run("0.05 ms", "900 ms", "2.5 ms", ", onset: 50 ms, apd: 300 ms", "");
  tu_series Tf = tu_series_read(f.out, "sarc.tension");
  for (int k = 0; k < 2; k++) {
    tu_run r = run(steps[k], "900 ms", steps[k], ", onset: 50 ms, apd: 300 ms", "");
    tu_series T = tu_series_read(r.out, "sarc.tension");
    for (int i = 0; i < T.n; i++) {
      ck_assert(T.v[i] >= -1e-9 && T.v[i] < SIGMA0);
      if (i > 0 && T.t[i] > 0.05 && T.t[i] < 0.35 - 1e-6) ck_assert(T.v[i] >= T.v[i - 1] - 1e-6);
      if (i > 0 && T.t[i - 1] >= 0.35) ck_assert(T.v[i] <= T.v[i - 1] + 1e-6);
      err[k] = fmax(err[k], fabs(T.v[i] - tu_series_at(&Tf, T.t[i])));
    }
    tu_series_free(&T);
    tu_done(&r);
  }
  fprintf(stderr, "largest difference to a step of 0.05 ms: step 5 ms %.3g Pa, 2.5 ms %.3g Pa\n",
          err[0], err[1]);
  ck_assert(err[0] < 0.1 * SIGMA0);
  ck_assert(err[0] / err[1] > 1.6 && err[0] / err[1] < 2.4);
  tu_series_free(&Tf);
  tu_done(&f);
}
END_TEST

START_TEST(energy_decreases_without_activation) {
  /* Active from 0 to 200 ms, isometric at e1D = 0.05: once u < 0 the stored energy
     sum V (W_s + tau_c^2 / 2 k_c) never rises, at a small step or a large one, and decays to
     nothing. */
  const char *steps[2] = {"0.1 ms", "5 ms"};
  for (int k = 0; k < 2; k++) {
    tu_run r = run(steps[k], "700 ms", steps[k], ", onset: 0 s, apd: 200 ms", ", e0: 0.05");
    tu_series E = tu_series_read(r.out, "sarc.energy");
    double emax = 0;
    int checked = 0;
    for (int i = 1; i < E.n; i++) {
      emax = fmax(emax, E.v[i]);
      if (E.t[i - 1] >= 0.2 - 1e-9) {
        ck_assert_msg(E.v[i] <= E.v[i - 1] * (1 + 1e-12),
                      "step %s: the energy rose from %.9g to %.9g J at t = %g s", steps[k],
                      E.v[i - 1], E.v[i], E.t[i]);
        checked++;
      }
    }
    fprintf(stderr, "energy (step %s): %.4g J at its peak, %.3g J at the end\n", steps[k], emax,
            E.v[E.n - 1]);
    ck_assert(emax > 0 && checked > 10);
    ck_assert(E.v[E.n - 1] < 1e-3 * emax);
    tu_series_free(&E);
    tu_done(&r);
  }
}
END_TEST

START_TEST(driven_by_ep) {
  /* Mitchell-Schaeffer on a uniformly stimulated cube: the sarcomere follows the EP's own
     activation and repolarisation times; its tension is the one a prescribed activation with
     the same onset and duration gives. */
  tu_run r = tu_scene(
      "time: {end: 700 ms, dt: 0.05 ms}\n"
      "output: {series_every: 1 ms}\n"
      "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
      "sph: {kernel: wendland_c2, support_radius: 1.2 mm}\n"
      "ep:\n  plugin: ep/mitchell_schaeffer\n  ar: 1\n"
      "  stimuli: [{shape: box, min: [-1 mm, -1 mm, -1 mm], max: [2 mm, 2 mm, 2 mm], "
      "amplitude: 1 1/ms, duration: 2 ms, start: 20 ms}]\n"
      "sarc: {plugin: sarcomere/bestel_clement_sorine, starling: none}\n"
      "drive: {plugin: test/fibre_driver}\n",
      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double ta = tu_field(r.s, "activation_time")[0], tr = tu_field(r.s, "repolarisation_time")[0];
  ck_assert(ta > 0.02 && tr > ta + 0.1);
  tu_series T = tu_series_read(r.out, "sarc.tension");
  char sarc[256];
  snprintf(sarc, sizeof sarc, ", onset: %.17g s, apd: %.17g s", ta, tr - ta);
  tu_run p = run("0.05 ms", "700 ms", "1 ms", sarc, "");
  tu_series P = tu_series_read(p.out, "sarc.tension");
  double err = 0, peak = 0;
  for (int i = 0; i < T.n; i++) {
    err = fmax(err, fabs(T.v[i] - tu_series_at(&P, T.t[i])));
    peak = fmax(peak, T.v[i]);
  }
  fprintf(stderr, "driven by the EP: activation %.2f ms, APD %.1f ms, peak %.1f Pa, %.3g Pa "
          "from the prescribed activation\n", 1e3 * ta, 1e3 * (tr - ta), peak, err);
  ck_assert(peak > 0.5 * SIGMA0);
  ck_assert(err < 1e-3 * peak);
  tu_series_free(&T);
  tu_series_free(&P);
  tu_done(&r);
  tu_done(&p);
}
END_TEST

#ifndef CSPH_SANITIZED
/* The sarcomere driving mech/tlsph: a beam clamped at x = 0, fibres along it, contracting
   freely. */
static tu_run beam_run_with(const char *mech, const char *time, const char *sarc) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "time: {%s}\n"
           "geometry: {plugin: geometry/land_beam, divisions: 2}\n"
           "fibres: {plugin: geometry/fibres_constant}\n"
           "sph: {kernel: wendland_c2, support_radius: 1.01 mm}\n"
           "sarc: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed, onset: 5 ms, "
           "apd: 150 ms, sigma0: 40 kPa, Es: 2 MPa%s%s}\n"
           "mech: {plugin: mech/tlsph, law: {plugin: guccione, poisson_ratio: 0.45}, %s}\n"
           "clamp: {plugin: bc/fixed, set: x0}\n"
           "probes:\n  tip: {at: [10 mm, 0.5 mm, 0.5 mm], fields: [x, e_fibre, sigma_1D]}\n",
           time, sarc ? ", " : "", sarc ? sarc : "", mech);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

static tu_run beam_run(const char *mech, const char *time) {
  return beam_run_with(mech, time, NULL);
}

static double tip_x(const tu_run *r) {
  tu_series x = tu_series_read(r->out, "tip.x.x");
  double v = x.v[x.n - 1];
  tu_series_free(&x);
  return v;
}

START_TEST(drives_the_mechanics) {
  /* RK4 with the sarcomere integrated explicitly, at its default step (the series element's
     stiffness sets it) and at half of it: the tip's shortening agrees to 0.1%, the energy
     balance closes to 1e-8, and the fibre shortens under a positive tension. */
  double tip[2], mis[2];
  const char *mech[2] = {"integrator: rk4, damping: 0.2, sarcomere_scheme: explicit",
                         "integrator: rk4, damping: 0.2, sarcomere_scheme: explicit, cfl: 0.5"};
  for (int k = 0; k < 2; k++) {
    tu_run r = beam_run(mech[k], "end: 20 ms");
    tip[k] = tip_x(&r);
    mis[k] = tu_metric(r.s, "mech.energy.mismatch");
    ck_assert(tu_metric(r.s, "sarc.tension") > 1e3);
    tu_done(&r);
  }
  double short0 = 10e-3 - tip[0], short1 = 10e-3 - tip[1];
  fprintf(stderr,
          "beam: tip shortening %.5f / %.5f mm (cfl 1 / 0.5), energy mismatch %.2g / %.2g\n",
          1e3 * short0, 1e3 * short1, mis[0], mis[1]);
  ck_assert(short0 > 0.1e-3);
  ck_assert_double_eq_tol(short0, short1, 1e-3 * short1);
  ck_assert(mis[0] < 1e-8 && mis[1] < 1e-8);

  /* sarcomere_scheme implicit: a fast series element (mu 10 Pa s, Es / mu = 2e5 1/s) limits
     the explicit scheme's step; the implicit one steps at the tissue's limit and gives the
     same shortening as the explicit one at its step. */
  const char *schemes[2] = {"integrator: verlet, damping: 0.2, sarcomere_scheme: explicit",
                            "integrator: verlet, damping: 0.2, sarcomere_scheme: implicit"};
  double step[2];
  for (int k = 0; k < 2; k++) {
    tu_run r = beam_run_with(schemes[k], "end: 20 ms", "mu: 10 Pa*s");
    tip[k] = tip_x(&r);
    step[k] = tu_metric(r.s, "mech.stable_step");
    tu_done(&r);
  }
  short0 = 10e-3 - tip[0], short1 = 10e-3 - tip[1];
  fprintf(stderr, "beam, mu 10 Pa s: tip shortening %.5f / %.5f mm, stable step %.3g / %.3g s "
          "(explicit / implicit)\n", 1e3 * short0, 1e3 * short1, step[0], step[1]);
  ck_assert(short0 > 0.1e-3);
  ck_assert_double_eq_tol(short1, short0, 5e-3 * short0);
  ck_assert(step[1] > 1.5 * step[0]);

  /* The quasi-static solve cannot drive it yet, and says so. */
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "geometry: {plugin: geometry/land_beam, divisions: 2}\n"
           "fibres: {plugin: geometry/fibres_constant}\n"
           "sph: {kernel: wendland_c2, support_radius: 1.01 mm}\n"
           "sarc: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed}\n"
           "mech: {plugin: mech/tlsph, law: guccione, integrator: quasi_static}\n");
  tu_run q = tu_scene(yaml, NULL, 0);
  ck_assert_int_eq(q.status, CSPH_ERR_INPUT);
  tu_assert_error_has(q.s, "quasi_static cannot yet drive the sarcomere sarc");
  tu_done(&q);
}
END_TEST
#endif

START_TEST(needs_a_driver) {
  /* activation: ep without an EP, and a sarcomere nothing advances, are refused */
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
               "sarc: {plugin: sarcomere/bestel_clement_sorine}\n",
               NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "activation: ep needs the fields activation_time");
  tu_done(&r);
  r = tu_scene("time: {end: 100 ms, dt: 1 ms}\n"
               "geometry: {plugin: geometry/box, size: [1 mm, 1 mm, 1 mm], spacing: 0.5 mm}\n"
               "sarc: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed}\n",
               NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "nothing has advanced the sarcomere");
  tu_done(&r);
}
END_TEST

static Suite *sarcomere_suite(void) {
  Suite *s = suite_create("sarcomere");
  TCase *tc = tcase_create("bestel_clement_sorine");
  tcase_set_timeout(tc, 300);
  tcase_add_test(tc, isometric_twitch);
  tcase_add_test(tc, quick_release);
  tcase_add_test(tc, stable_at_large_steps);
  tcase_add_test(tc, energy_decreases_without_activation);
  tcase_add_test(tc, driven_by_ep);
#ifndef CSPH_SANITIZED /* its coupled path also runs in test_circulation's coupled LV */
  tcase_add_test(tc, drives_the_mechanics);
#endif
  tcase_add_test(tc, needs_a_driver);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(sarcomere_suite(), NULL); }
