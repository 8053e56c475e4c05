/* Circulation plug-ins: the closed loop of Regazzoni et al. 2022 conserves its blood volume to
   round-off over many beats, reaches a periodic limit cycle with the four phases of each
   ventricle, and refuses inconsistent timings. (Its curves against an independent
   integration of the same equations: tests/circulation/closed_loop_reference.py.) */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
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
     the aortic flow is q. Once the flow stops the aortic valve shuts at p_ar(0.5 s), and the
     rigid cavity's pressure leaks towards the atrial one at the rate K_p / C_iso. C_iso is
     100 times below its default, so that the blood it compresses before the aortic valve opens
     (C_iso (p_ar - p_at), 0.76 Pa of p_ar at the default) is negligible here. The valves
     switch between steps, so the first step's ejected volume reaches the arteries as one lump
     at its end. */
  const double Rp = 1.3332e8, Zc = 6.666e6, C = 1.125e-8, pve = 1000, p0 = 10666, q = 300e-6;
  const double Kar = 1e-6, tau = Rp * C, C_iso = 1e-14;
  tu_run r = windkessel_run(", K_p: 1e-15 m^3/(Pa*s), isovolumic_compliance: 1e-14 m^3/Pa",
                            ", q_mean: 300 mL/s, start: 0.2 s, stop: 0.5 s", "1 s");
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
    if (t > 0.8) break; /* the next atrial contraction */
    if (t > 0.5)        /* shut: p_at + (p_ar(0.5 s) - p_at) exp(-K_p (t - 0.5 s) / C_iso) */
      pv_ref = pat.v[i] + (pc2 - pat.v[i]) * exp(-1e-15 * (t - 0.5) / C_iso);
    err_v = fmax(err_v, fabs(pv.v[i] - pv_ref) / pv_ref);
  }
  fprintf(stderr,
          "three-element Windkessel: p_ar within %.2g, p_v within %.2g of the analytic "
          "values; p_ar at 0.5 s %.1f Pa\n",
          err, err_v, tu_series_at(&par, 0.499));
  ck_assert(err < 1e-5);
  ck_assert(err_v < 1e-5);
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
     transient (R_p C_ar = 0.5 s, 6 s run) the arterial pressure is p_ve + (R_p + Z_c) q_mean plus
     the oscillation of the four-element input impedance Z = Z_c + i w L + R_p / (1 + i w R_p C), to
     1% of its amplitude (the inertance sees a backward difference of the flow). */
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
  fprintf(stderr, "four-element Windkessel: oscillation %.1f Pa, largest difference %.2f Pa\n", amp,
          err);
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

/* A human-sized LV (the Land ellipsoid scaled by 3.5, 107 mL at rest) at a coarse 7 mm, its
   sarcomeres activated at once at 50 ms for 200 ms, on the Windkessel: one filling, both
   isovolumetric phases, one ejection. */
static const char *const coupled_lv =
    "time: {end: 0.36 s}\n"
    "output: {series_every: 0.5 ms}\n"
    "geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 7 mm}\n"
    "fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}\n"
    "sph: {kernel: wendland_c2, neighbours: 30}\n"
    "sarcomere: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed, onset: 0.05 s, "
    "apd: 0.2 s, Es: 1 MPa, sigma0: 300 kPa}\n"
    "mech: {plugin: mech/tlsph, viscosity_alpha: 1, law: {plugin: guccione, C: 1 kPa, "
    "poisson_ratio: 0.499}%s}\n"
    "lv: {plugin: mech/cavity, wall: endo, lid: base}\n"
    "wk: {plugin: circulation/windkessel, cavity: lv, ventricular_onset: 0.05 s%s}\n"
    "base: {plugin: bc/fixed, set: base}\n"
    "pericardium: {plugin: bc/pericardium, set: epi, exclude: base}\n";

/* One coupled beat's checks, for the scheme that mech_extra picks: through both isovolumetric
   phases the pressure moves one way only (no reversal above 1 mmHg at 0.5 ms sampling), the
   volume stays positive and nearly constant, the valves switch once each (no chatter), and
   the cavity's flow is the rate of its volume, to q_tol of the stroke. Returns the run, for the
   caller's checks. */
static tu_run isovolumetric_phases(const char *label, const char *mech_extra, const char *wk_extra,
                                   double q_tol) {
  char yaml[4096];
  snprintf(yaml, sizeof yaml, coupled_lv, mech_extra, wk_extra);
#ifdef CSPH_SANITIZED /* the same paths up to the ejection: 4x shorter */
  const char *const span[] = {"time.end=0.09s", NULL};
  const int switches_expected = 2;
#else
  const char *const *span = NULL;
  const int switches_expected = 3;
#endif
  tu_run r = tu_scene(yaml, span, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s: %s", label, csph_session_error(r.s));
  tu_series p = tu_series_read(r.out, "lv.pressure"), V = tu_series_read(r.out, "lv.volume"),
            Q = tu_series_read(r.out, "lv.flow"), ph = tu_series_read(r.out, "lv.phase");
  ck_assert_int_gt(p.n, 100);
  int switches = 0, seen[4] = {0};
  double reversal[4] = {0}, extreme = p.v[0], vmin = INFINITY, vmax = 0, qerr = 0;
  double q_integral = 0;
  double v_shut[4][2] = {{0}};
  for (int i = 0; i < p.n; i++) {
    int k = (int)ph.v[i];
    ck_assert(k >= 0 && k <= 3);
    vmin = fmin(vmin, V.v[i]);
    vmax = fmax(vmax, V.v[i]);
    if (i > 0 && k != (int)ph.v[i - 1]) {
      switches++;
      ck_assert_int_eq(k, (int)ph.v[i - 1] + 1); /* filling, contraction, ejection, relaxation */
      extreme = p.v[i];
      v_shut[k][0] = V.v[i];
    }
    if (!seen[k]) v_shut[k][0] = V.v[i];
    seen[k] = 1;
    v_shut[k][1] = V.v[i];
    /* isovolumetric contraction: p rises; relaxation: p falls */
    if (k == 1) extreme = fmax(extreme, p.v[i]), reversal[1] = fmax(reversal[1], extreme - p.v[i]);
    if (k == 3) extreme = fmin(extreme, p.v[i]), reversal[3] = fmax(reversal[3], p.v[i] - extreme);
    if (i > 0) { /* V - V(0) against the trapezoidal integral of Q */
      q_integral += 0.5 * (Q.v[i] + Q.v[i - 1]) * (Q.t[i] - Q.t[i - 1]);
      qerr = fmax(qerr, fabs(V.v[i] - V.v[0] - q_integral));
    }
  }
  fprintf(stderr,
          "coupled LV, %s: %d valve switches; largest pressure reversal %.3g Pa (contraction), "
          "%.3g Pa (relaxation); volume change while shut %.3g / %.3g mL; smallest volume %.1f "
          "mL; V - V0 - int Q dt within %.3g of the stroke; scene step %.3g s, mechanics' "
          "smallest %.3g s\n",
          label, switches, reversal[1], reversal[3], (v_shut[1][1] - v_shut[1][0]) * 1e6,
          (v_shut[3][1] - v_shut[3][0]) * 1e6, vmin * 1e6, qerr / (vmax - vmin), r.s->dt,
          r.s->dt / tu_metric(r.s, "mech.substeps"));
  ck_assert_int_eq(switches, switches_expected);
  ck_assert(seen[1] && seen[2]);
  ck_assert_double_lt(reversal[1], 133.322);
  ck_assert_double_lt(reversal[3], 133.322);
  ck_assert_double_gt(vmin, 0);
  /* shut means shut: under 0.5 mL of a 100 mL cavity leaks or compresses in either phase */
  ck_assert_double_lt(fabs(v_shut[1][1] - v_shut[1][0]), 0.5e-6);
  ck_assert_double_lt(fabs(v_shut[3][1] - v_shut[3][0]), 0.5e-6);
  /* the flow is the rate of the volume: its integral follows it, to the trapezoid's error */
  ck_assert_double_lt(qerr / (vmax - vmin), q_tol);
#ifndef CSPH_SANITIZED
  /* it ejected: the cavity emptied by more than a fifth, and relaxed */
  ck_assert(seen[3]);
  ck_assert_double_lt(tu_metric(r.s, "lv.volume_min") / tu_metric(r.s, "lv.volume_max"), 0.8);
#endif
  tu_series_free(&p);
  tu_series_free(&V);
  tu_series_free(&Q);
  tu_series_free(&ph);
  return r;
}

START_TEST(implicit_cavity_refusals) {
  /* The implicit cavity is Verlet's alone (RK4 couples its cavities at every stage), and its
     kick model assumes plain kicks, so the split tissue viscosity is refused with it; auto then
     keeps the viscosity explicit. Each refusal says why, before the run starts. */
  struct {
    const char *mech, *expect;
  } c[] = {{", integrator: rk4, cavity_scheme: implicit", "needs integrator verlet"},
           {", integrator: verlet, cavity_scheme: implicit, tissue_viscosity: 1e5 Pa*s, "
            "viscosity_scheme: split",
            "cannot be combined with cavity_scheme implicit"}};
  for (int k = 0; k < 2; k++) {
    char yaml[4096];
    snprintf(yaml, sizeof yaml, coupled_lv, c[k].mech, "");
    tu_run r = tu_scene(yaml, NULL, 0);
    ck_assert_msg(r.status == CSPH_ERR_INPUT, "%s: status %d", c[k].mech, r.status);
    tu_assert_error_has(r.s, c[k].expect);
    tu_done(&r);
  }
  char yaml[4096];
  snprintf(yaml, sizeof yaml, coupled_lv,
           ", integrator: verlet, cavity_scheme: implicit, tissue_viscosity: 1e5 Pa*s", "");
  const char *const brief[] = {"time.end=0.1ms", NULL};
  tu_run r = tu_scene(yaml, brief, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  tu_step step = tu_smallest_step(&r);
  ck_assert_str_eq(step.term, "viscosity"); /* auto: explicit, although the split would pay */
  tu_done(&r);
}
END_TEST

START_TEST(windkessel_coupled_isovolumetric_phases) {
  /* RK4 couples the cavity explicitly, at the step its stable_step allows. */
  tu_run r = isovolumetric_phases("rk4, explicit", "", "", 2e-3);
  tu_done(&r);
}
END_TEST

START_TEST(windkessel_coupled_implicitly) {
  /* cavity_scheme implicit: Verlet takes the cavity's volume mode implicitly, the tissue sets
     the step (the cavity's explicit limit is below it), the same phases pass, and the beat is
     the explicit coupling's at its own smaller step: the end-systolic volume, the largest volume
     and the arteries' peak pressure within 0.5% (measured: 0.04%, 0.01%, 0.02%). */
  tu_run imp =
      isovolumetric_phases("verlet, implicit", ", integrator: verlet, cavity_scheme: implicit", "",
                           3e-3 /* as the valves shut, backward Euler snaps the wall's rebound back
                                   within one step: a one-step spike of Q that the 0.5 ms samples'
                                   trapezoid may catch (2.1e-3 in the sanitized run to 0.09 s) */);
  tu_step step = tu_smallest_step(&imp);
  ck_assert_msg(strncmp(step.term, "wave", 4) == 0, "the step was set by '%s'", step.term);
  double explicit_need = tu_metric(imp.s, "mech.stable_step_cavities_explicit");
  ck_assert_double_lt(explicit_need, imp.s->dt);
  tu_run exp = isovolumetric_phases("verlet, explicit",
                                    ", integrator: verlet, cavity_scheme: explicit", "", 2e-3);
  step = tu_smallest_step(&exp);
  ck_assert_msg(strcmp(step.term, "bc lv") == 0, "the explicit step was set by '%s'", step.term);
#ifndef CSPH_SANITIZED
  const char *const idx[] = {"lv.volume_min", "lv.volume_max", "wk.p_ar_max"};
  for (int k = 0; k < 3; k++) {
    double a = tu_metric(imp.s, idx[k]), b = tu_metric(exp.s, idx[k]);
    fprintf(stderr, "coupled LV, %s: implicit %.6g, explicit %.6g (%.3g%%)\n", idx[k], a, b,
            100 * (a - b) / b);
    ck_assert_double_lt(fabs(a - b), 5e-3 * fabs(b));
  }
#endif
  tu_done(&exp);
  tu_done(&imp);
}
END_TEST

START_TEST(implicit_cavity_at_stiff_shut_valves) {
  /* Shut valves 1e5 times stiffer than the default compliance, the thesis' leak law in effect
     (C / K_p = 0.2 us, far below the step). The valves switch on the pressure the wall carried
     (lv.wall_pressure, the implicit solve's), so that they pass through the phases once each,
     as at the default, and shut means shut. Before, when they switched on the sign of the
     committed flow, they chattered between filling and contraction every step, and the wall
     leaked through the mitral valve. auto takes the implicit coupling with Verlet, and the
     tissue sets the step. */
  tu_run r = isovolumetric_phases("verlet, auto, compliance 1e-17", ", integrator: verlet",
                                  ", isovolumic_compliance: 1e-17 m^3/Pa", 3e-3);
  ck_assert_double_eq(tu_metric(r.s, "mech.cavities_implicit"), 1);
  tu_step step = tu_smallest_step(&r);
  ck_assert_msg(strncmp(step.term, "wave", 4) == 0, "the step was set by '%s'", step.term);
  tu_done(&r);
}
END_TEST

#ifndef CSPH_SANITIZED /* release only: see main */
START_TEST(windkessel_too_stiff_shut_valves_are_diagnosed) {
  /* A shut-valve compliance far below what the wall's step allows, coupled explicitly (RK4):
     the mechanics refuses to sub-step without end and names the cause. */
  char yaml[4096];
  snprintf(yaml, sizeof yaml, coupled_lv, ", max_substeps: 8",
           ", isovolumic_compliance: 1e-17 m^3/Pa");
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "raise its isovolumic_compliance");
  tu_done(&r);
}
END_TEST

/* The stiff and extreme cases of the coupled beat: each completes, or stops with a
   numerical error that gives a hint, and the series written until then stay readable. */
static void extreme_case(const char *label, const char *mech_extra, const char *wk_extra,
                         const char *override) {
  char yaml[4096];
  snprintf(yaml, sizeof yaml, coupled_lv, mech_extra, wk_extra);
  const char *const set[] = {override, "time.end=0.12s", NULL}; /* into the ejection */
  tu_run r = tu_scene(yaml, override ? set : set + 1, 1);
  const char *err = r.status == CSPH_OK ? "" : csph_session_error(r.s);
  fprintf(stderr, "extreme case %s: %s%s\n", label,
          r.status == CSPH_OK ? "completed" : "stopped: ", err);
  ck_assert_msg(r.status == CSPH_OK || r.status == CSPH_ERR_NUMERIC, "%s: %s", label, err);
  if (r.status != CSPH_OK)
    ck_assert_msg(strstr(err, "hint") || strstr(err, "Hint"), "%s: no hint in '%s'", label, err);
  tu_series V = tu_series_read(r.out, "lv.volume"), p = tu_series_read(r.out, "lv.pressure");
  ck_assert_int_gt(V.n, 10);
  for (int i = 0; i < V.n; i++) {
    ck_assert(V.v[i] > 0);
    ck_assert(isfinite(p.v[i]));
  }
  tu_series_free(&V);
  tu_series_free(&p);
  tu_done(&r);
}

START_TEST(windkessel_coupled_extreme_cases) {
  extreme_case("sigma0 doubled", "", "", "sarcomere.sigma0=600kPa");
  extreme_case("K_p 100x smaller", "", ", K_p: 5e-13 m^3/(Pa*s)", NULL);
  extreme_case("Guccione C 5x larger", "", "", "mech.law.C=5kPa");
  /* the implicit cavity at shut valves 1e5 times stiffer than the default: its solve holds
     the wall (implicit_cavity_at_stiff_shut_valves checks its phases) */
  extreme_case("implicit cavity, compliance 1e-17 m^3/Pa",
               ", integrator: verlet, cavity_scheme: implicit",
               ", isovolumic_compliance: 1e-17 m^3/Pa", NULL);
}
END_TEST
#endif

START_TEST(closed_loop_with_a_3d_ventricle) {
  /* The coupled LV as the closed loop's left ventricle (the other chambers 0D): the loop's
     blood volume, the 3D cavity's included, is conserved to round-off while the wall fills,
     contracts against shut valves and ejects into the systemic arteries. */
  const char *yaml =
      "time: {end: 0.12 s}\n"
      "output: {series_every: 1 ms}\n"
      "geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 7 mm}\n"
      "fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}\n"
      "sph: {kernel: wendland_c2, neighbours: 30}\n"
      "sarcomere: {plugin: sarcomere/bestel_clement_sorine, activation: prescribed, onset: "
      "0.05 s, apd: 0.25 s, period: 1 s, Es: 1 MPa, sigma0: 300 kPa}\n"
      "mech: {plugin: mech/tlsph, viscosity_alpha: 1, law: {plugin: guccione, C: 1 kPa, "
      "poisson_ratio: 0.499}}\n"
      "lv: {plugin: mech/cavity, wall: endo, lid: base}\n"
      "circulation: {plugin: circulation/closed_loop, LV_cavity: lv}\n"
      "base: {plugin: bc/fixed, set: base}\n"
      "pericardium: {plugin: bc/pericardium, set: epi, exclude: base}\n";
#ifdef CSPH_SANITIZED /* through the shut valves' first step */
  const char *const span[] = {"time.end=0.06s", NULL};
#else
  const char *const span[] = {"time.end=0.12s", NULL};
#endif
  tu_run r = tu_scene(yaml, span, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  double drift = tu_metric(r.s, "circulation.total_volume_drift");
  tu_series ph = tu_series_read(r.out, "lv.phase"), V = tu_series_read(r.out, "lv.volume"),
            Vl = tu_series_read(r.out, "circulation.lv.volume"),
            par = tu_series_read(r.out, "circulation.p_ar_sys");
  int seen[4] = {0};
  double gap = 0;
  for (int i = 0; i < ph.n; i++) {
    seen[(int)ph.v[i]] = 1;
    gap = fmax(gap, fabs(V.v[i] - Vl.v[i]));
  }
  fprintf(stderr,
          "closed loop with a 3D LV: volume drift %.3g; phases seen %d%d%d%d; arterial "
          "pressure %.1f to %.1f mmHg\n",
          drift, seen[0], seen[1], seen[2], seen[3], par.v[0] / 133.322,
          par.v[par.n - 1] / 133.322);
  ck_assert_double_lt(drift, 1e-12);
#ifdef CSPH_SANITIZED
  ck_assert(seen[0] && seen[1]);
#else
  ck_assert(seen[0] && seen[1] && seen[2]);
#endif
  ck_assert_double_eq(gap, 0); /* the loop's LV is the cavity */
#ifndef CSPH_SANITIZED
  ck_assert_double_gt(par.v[par.n - 1], par.v[0]); /* the ejection filled the arteries */
#endif
  tu_series_free(&ph);
  tu_series_free(&V);
  tu_series_free(&Vl);
  tu_series_free(&par);
  tu_done(&r);
  /* a cavity that does not exist is named */
  r = tu_scene("circulation: {plugin: circulation/closed_loop, LV_cavity: lv}\n", NULL, 0);
  ck_assert_int_ne(r.status, CSPH_OK);
  tu_assert_error_has(r.s, "lv");
  tu_done(&r);
}
END_TEST

#ifndef CSPH_SANITIZED
START_TEST(ep_drives_the_coupled_beat) {
  /* The whole chain of scenes/lv_beat.yaml on a 7 mm LV: the EP's activation times drive the
     sarcomere, whose stress contracts the wall against the Windkessel. Every particle
     activates; at each probe the active stress stays at its passive level until the EP
     activates the particle there, then rises; the base activates after the apex; and the
     cavity shuts and ejects. The EP's d_f and ar are tools/tune_cv.py's for 7 mm. */
  const char *yaml =
      "time: {end: 0.19 s}\n"
      "output: {series_every: 0.5 ms}\n"
      "geometry: {plugin: geometry/land_ellipsoid, scale: 3.5, resolution: 7 mm}\n"
      "fibres: {plugin: geometry/fibres_helix, endo_angle: 60 deg, epi_angle: -60 deg}\n"
      "sph: {kernel: wendland_c2, neighbours: 30}\n"
      "ep: {plugin: ep/mitchell_schaeffer, d_f: 6.9e-4 m^2/s, ar: 0.378, regions: [{shape: "
      "set, set: endo, scale: 10}], stimuli: [{shape: apex, radius: 14 mm, start: 0.01 s}]}\n"
      "sarcomere: {plugin: sarcomere/bestel_clement_sorine, activation: ep, Es: 1 MPa, "
      "sigma0: 300 kPa}\n"
      "mech: {plugin: mech/tlsph, viscosity_alpha: 1, law: {plugin: guccione, C: 1 kPa, "
      "poisson_ratio: 0.499}}\n"
      "lv: {plugin: mech/cavity, wall: endo, lid: base}\n"
      "wk: {plugin: circulation/windkessel, cavity: lv, ventricular_onset: 0.01 s}\n"
      "base: {plugin: bc/fixed, set: base}\n"
      "pericardium: {plugin: bc/pericardium, set: epi, exclude: base}\n"
      "probes:\n"
      "  apex: {at: [0 mm, 0 mm, -64 mm], fields: [ep_v, sigma_1D]}\n"
      "  base: {at: [29.5 mm, 0 mm, 12 mm], fields: [ep_v, sigma_1D]}\n";
  tu_run r = tu_scene(yaml, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq(tu_metric(r.s, "ep.not_activated"), 0);
  const char *where[2] = {"apex", "base"};
  double t_act[2];
  for (int k = 0; k < 2; k++) {
    char col[64];
    snprintf(col, sizeof col, "%s.ep_v", where[k]);
    tu_series v = tu_series_read(r.out, col);
    snprintf(col, sizeof col, "%s.sigma_1D", where[k]);
    tu_series sg = tu_series_read(r.out, col);
    t_act[k] = -1;
    double before = 0, after = 0;
    for (int i = 0; i < v.n; i++) {
      if (t_act[k] < 0 && v.v[i] >= 0.5) t_act[k] = v.t[i];
      if (t_act[k] < 0)
        before = fmax(before, fabs(sg.v[i]));
      else if (sg.t[i] < t_act[k] + 0.05)
        after = fmax(after, sg.v[i]);
    }
    fprintf(stderr,
            "EP-driven LV, %s: activated at %.4f s; |sigma_1D| up to %.3g Pa before, "
            "%.3g Pa within 50 ms after\n",
            where[k], t_act[k], before, after);
    /* the stimulus starts at 0.01 s; the EP's 2.2 ms step may place the crossing before it */
    ck_assert_double_gt(t_act[k], 0.01 - 2.5e-3);
    ck_assert_double_lt(before, 1e3);     /* passive: the series spring's viscous share only */
    ck_assert_double_gt(after, 20 * 1e3); /* active */
    tu_series_free(&v);
    tu_series_free(&sg);
  }
  ck_assert_double_gt(t_act[1], t_act[0] + 0.01); /* apex to base */
  tu_series ph = tu_series_read(r.out, "lv.phase");
  int seen[4] = {0};
  for (int i = 0; i < ph.n; i++) seen[(int)ph.v[i]] = 1;
  ck_assert(seen[0] && seen[1] && seen[2]); /* it shut and ejected */
  ck_assert_double_lt(tu_metric(r.s, "lv.volume") / tu_metric(r.s, "lv.volume_max"), 0.9);
  tu_series_free(&ph);
  tu_done(&r);
}
END_TEST
#endif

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
  TCase *refused = tcase_create("refused");
  tcase_add_test(refused, implicit_cavity_refusals);
  suite_add_tcase(s, refused);
  TCase *coupled = tcase_create("coupled");
  tcase_set_timeout(coupled, 600);
  tcase_add_test(coupled, windkessel_coupled_isovolumetric_phases);
  tcase_add_test(coupled, windkessel_coupled_implicitly);
  tcase_add_test(coupled, implicit_cavity_at_stiff_shut_valves);
  tcase_add_test(coupled, closed_loop_with_a_3d_ventricle);
#ifndef CSPH_SANITIZED /* the same code paths as above, each a coupled run: release only */
  tcase_add_test(coupled, windkessel_too_stiff_shut_valves_are_diagnosed);
  tcase_add_test(coupled, windkessel_coupled_extreme_cases);
  tcase_add_test(coupled, ep_drives_the_coupled_beat); /* its parts: test_sarcomere, test_ep */
#endif
  suite_add_tcase(s, coupled);
  return tu_main(s, NULL);
}
