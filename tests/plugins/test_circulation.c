/* Circulation plug-ins: the closed loop of Regazzoni et al. 2022 conserves its blood volume to
   round-off over many beats, reaches a periodic limit cycle with the four phases of each
   ventricle, and refuses inconsistent timings. (Its curves against an independent
   integration of the same equations: tests/circulation/closed_loop_reference.py.) */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

static tu_run loop_run(const char *extra, const char *end) {
  char yaml[1024];
  snprintf(yaml, sizeof yaml,
           "time: {end: %s, dt: 1 ms}\n"
           "output: {series_every: 10 ms}\n"
           "circulation: {plugin: circulation/closed_loop%s}\n",
           end, extra);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

START_TEST(closed_loop_conserves_volume) {
  /* 20 beats with sharp valves, then smooth ones: sum V + sum C p stays put to round-off,
     although the volumes swing by tens of mL in every beat. */
  const char *valves[2] = {"", ", valves: smooth"};
  for (int k = 0; k < 2; k++) {
    tu_run r = loop_run(valves[k], "20 s");
    double drift = tu_metric(r.s, "circulation.total_volume_drift");
    double sv = tu_metric(r.s, "circulation.lv.edv") - tu_metric(r.s, "circulation.lv.esv");
    fprintf(stderr, "closed loop (%s): volume drift %.3g over 20 beats, LV stroke %.2f mL\n",
            k ? "smooth" : "sharp", drift, sv * 1e6);
    ck_assert_msg(drift < 1e-12, "the blood volume drifted by %g", drift);
    ck_assert(sv > 20e-6);
    tu_done(&r);
  }
}
END_TEST

START_TEST(closed_loop_limit_cycle) {
  /* After 20 beats each chamber's volume at the beat's start repeats to 0.1%; the LV goes
     through filling, isovolumetric contraction, ejection and isovolumetric relaxation, whose
     durations make up the period. */
  tu_run r = loop_run("", "20 s");
  ck_assert_double_lt(tu_metric(r.s, "circulation.cycle_change"), 1e-3);
  const char *ph[4] = {"filling", "isovolumetric_contraction", "ejection",
                       "isovolumetric_relaxation"};
  const char *vent[2] = {"lv", "rv"};
  for (int v = 0; v < 2; v++) {
    double sum = 0;
    for (int k = 0; k < 4; k++) {
      char name[96];
      snprintf(name, sizeof name, "circulation.%s.%s", vent[v], ph[k]);
      double d = tu_metric(r.s, name);
      fprintf(stderr, "  %s %.3f s\n", name, d);
      ck_assert_msg(d > 0.01, "%s lasts %g s", name, d);
      sum += d;
    }
    ck_assert_double_eq_tol(sum, 1, 1.5e-3); /* one period, to a step */
  }
  /* the LV ejects more than it would without contraction, at a systolic pressure */
  double ef = tu_metric(r.s, "circulation.lv.ef"), pmax = tu_metric(r.s, "circulation.lv.p_max");
  ck_assert(ef > 0.3 && ef < 0.9);
  ck_assert(pmax > 60 * 133.322 && pmax < 250 * 133.322);
  tu_done(&r);
}
END_TEST

START_TEST(closed_loop_refuses_bad_timing) {
  tu_run r = tu_scene("circulation: {plugin: circulation/closed_loop, LV_TC: 0.9 s}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "lv: TC + TR = 1.07 s exceed the period 1 s");
  tu_done(&r);
  r = tu_scene("circulation: {plugin: circulation/closed_loop, R_max: 0.001 mmHg*s/mL}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "R_max");
  tu_done(&r);
}
END_TEST

/* The Windkessel on a cavity whose outflow is prescribed (test/cavity_driver). */
static tu_run windkessel_run(const char *wk, const char *drive, const char *end) {
  char yaml[2048];
  snprintf(yaml, sizeof yaml,
           "time: {end: %s, dt: 1 ms}\n"
           "output: {series_every: 1 ms}\n"
           "lv: {plugin: test/cavity_driver%s}\n"
           "wk: {plugin: circulation/windkessel, cavity: lv%s}\n",
           end, drive, wk);
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  return r;
}

START_TEST(windkessel_three_element_analytic) {
  /* No flow until 0.2 s, then a constant ejection of 300 mL/s until 0.5 s, then none: the
     arterial pressure relaxes towards p_ve, rises towards p_ve + R_p q + its Z_c q, and relaxes
     again, as the three-element model's exponentials say; the ventricle's pressure exceeds it
     by q / K_ar while ejecting and is the atrial pressure while filling. K_p is tiny, so that
     the aortic flow is q. */
  const double Rp = 1.3332e8, Zc = 6.666e6, C = 1.125e-8, pve = 1000, p0 = 10666, q = 300e-6;
  const double Kar = 1e-6, tau = Rp * C;
  tu_run r = windkessel_run(", K_p: 1e-15 m^3/(Pa*s)", ", q_mean: 300 mL/s, start: 0.2 s, stop: 0.5 s",
                            "1 s");
  tu_series par = tu_series_read(r.out, "wk.p_ar"), pv = tu_series_read(r.out, "lv.pressure"),
            pat = tu_series_read(r.out, "wk.p_at");
  double pc1 = pve + (p0 - pve) * exp(-0.2 / tau);
  double target = pve + Rp * q, pc2 = target + (pc1 - target) * exp(-0.3 / tau);
  double err = 0, err_v = 0;
  for (int i = 0; i < par.n; i++) {
    double t = par.t[i], ref, qq = 0;
    if (t <= 0.2)
      ref = pve + (p0 - pve) * exp(-t / tau);
    else if (t <= 0.5)
      ref = target + (pc1 - target) * exp(-(t - 0.2) / tau) + Zc * q, qq = q;
    else
      ref = pve + (pc2 - pve) * exp(-(t - 0.5) / tau);
    if (fabs(t - 0.2) < 1.5e-3 || fabs(t - 0.5) < 1.5e-3) continue; /* the switching steps */
    err = fmax(err, fabs(par.v[i] - ref) / ref);
    double pv_ref = qq > 0 ? par.v[i] + qq / Kar : pat.v[i];
    err_v = fmax(err_v, fabs(pv.v[i] - pv_ref) / pv_ref);
  }
  fprintf(stderr, "three-element Windkessel: p_ar within %.2g, p_v within %.2g of the analytic "
          "values; p_ar at 0.5 s %.1f Pa\n", err, err_v, tu_series_at(&par, 0.499));
  ck_assert(err < 1e-6);
  ck_assert(err_v < 1e-6);
  /* the atrial bump: atrial_high half its duration after av_delay before the ventricular onset */
  double pmax = 0, tmax = 0;
  for (int i = 0; i < pat.n; i++)
    if (pat.v[i] > pmax) pmax = pat.v[i], tmax = pat.t[i];
  ck_assert_double_eq_tol(pmax, 1250, 1e-9 * 1250);
  ck_assert_double_eq_tol(tmax, 0.1 - 0.1 + 0.095, 1.01e-3);
  tu_series_free(&par);
  tu_series_free(&pv);
  tu_series_free(&pat);
  tu_done(&r);
}
END_TEST

START_TEST(windkessel_four_element_impedance) {
  /* An outflow q = 200 + 100 sin(2 pi 2 t) mL/s keeps the aortic valve open; after the
     transient (R_p C_ar = 0.5 s, 6 s run) the arterial pressure is p_ve + (R_p + Z_c) q_mean plus the
     oscillation of the four-element input impedance Z = Z_c + i w L + R_p / (1 + i w R_p C),
     to 1% of its amplitude (the inertance sees a backward difference of the flow). */
  const double Rp = 1.3332e8, Zc = 6.666e6, C = 0.5 / Rp, L = 6.666e5, pve = 1000;
  const double qm = 200e-6, qa = 100e-6, w = 2 * TU_PI * 2;
  char wk[256];
  snprintf(wk, sizeof wk, ", C_ar: %.17g m^3/Pa, L_ar: %.17g Pa*s^2/m^3, K_p: 1e-15 m^3/(Pa*s)", C,
           L);
  tu_run r = windkessel_run(wk, ", V0: 10 L, q_mean: 200 mL/s, q_amp: 100 mL/s, f: 2 1/s", "6 s");
  tu_series par = tu_series_read(r.out, "wk.p_ar");
  /* Z(w) = Zc + i w L + Rp (1 - i w Rp C) / (1 + (w Rp C)^2) */
  double d = 1 + (w * Rp * C) * (w * Rp * C);
  double zr = Zc + Rp / d, zi = w * L - Rp * w * Rp * C / d;
  double amp = qa * sqrt(zr * zr + zi * zi), err = 0;
  for (int i = 0; i < par.n; i++) {
    double t = par.t[i];
    if (t < 5) continue;
    /* q_amp sin(w t) -> Re(Z q_amp e^{i w t} / i) = q_amp (zr sin w t + zi cos w t) */
    double ref = pve + (Rp + Zc) * qm + qa * (zr * sin(w * t) + zi * cos(w * t));
    err = fmax(err, fabs(par.v[i] - ref));
  }
  fprintf(stderr, "four-element Windkessel: oscillation %.1f Pa, largest difference %.2f Pa\n",
          amp, err);
  ck_assert(err < 0.01 * amp);
  tu_series_free(&par);
  tu_done(&r);
}
END_TEST

START_TEST(windkessel_refuses_bad_input) {
  tu_run r = tu_scene("lv: {plugin: test/cavity_driver}\n"
                      "wk: {plugin: circulation/windkessel, cavity: lv, K_p: 1e-5 m^3/(Pa*s)}\n",
                      NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "K_p = 1e-05 must be below K_at");
  tu_done(&r);
}
END_TEST

int main(void) {
  Suite *s = suite_create("plugins/circulation");
  TCase *tc = tcase_create("closed_loop");
  tcase_set_timeout(tc, 300);
  tcase_add_test(tc, closed_loop_conserves_volume);
  tcase_add_test(tc, closed_loop_limit_cycle);
  tcase_add_test(tc, closed_loop_refuses_bad_timing);
  suite_add_tcase(s, tc);
  TCase *wk = tcase_create("windkessel");
  tcase_add_test(wk, windkessel_three_element_analytic);
  tcase_add_test(wk, windkessel_four_element_impedance);
  tcase_add_test(wk, windkessel_refuses_bad_input);
  suite_add_tcase(s, wk);
  return tu_main(s, NULL);
}
