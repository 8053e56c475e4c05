/* The scheduler: dependency order, multi-rate cadence, the cycle rule, refusal of steps
   above a plug-in's stability limit. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

static double global(csph_session *s, const char *name) { return *tu_field(s, name); }

START_TEST(cadence_follows_stable_steps) {
  tu_run r = tu_scene("time: {end: 10 ms}\n"
                      "a: {plugin: test/counter_a, stable: 1 ms}\n"
                      "b: {plugin: test/counter_b, stable: 3.5 ms}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq_tol(r.s->dt, 1e-3, 1e-15);
  ck_assert_int_eq(r.s->n_steps, 10);
  ck_assert_double_eq(tu_metric(r.s, "a.calls"), 10);
  ck_assert_double_eq(tu_metric(r.s, "b.calls"), 4); /* at steps 0, 3, 6, 9 */
  ck_assert_double_eq_tol(tu_metric(r.s, "b.reached"), 10e-3, 1e-15);
  ck_assert_double_eq_tol(tu_metric(r.s, "b.last_dt"), 1e-3, 1e-15); /* the last span is clipped */
  tu_done(&r);
}
END_TEST

START_TEST(fixed_finest_step) {
  tu_run r = tu_scene("time: {end: 10 ms, dt: 0.5 ms}\n"
                      "a: {plugin: test/counter_a, stable: 1 ms}\n"
                      "b: {plugin: test/counter_b, stable: 3.5 ms}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->n_steps, 20);
  ck_assert_double_eq(tu_metric(r.s, "a.calls"), 10); /* cadence 2 */
  ck_assert_double_eq(tu_metric(r.s, "b.calls"), 3);  /* cadence 7: steps 0, 7, 14 */
  ck_assert_double_eq_tol(tu_metric(r.s, "b.reached"), 10e-3, 1e-15);
  tu_done(&r);
}
END_TEST

START_TEST(instance_dt_sets_cadence) {
  tu_run r = tu_scene("time: {end: 4 ms, dt: 1 ms}\n"
                      "a: {plugin: test/counter_a, dt: 2 ms}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq(tu_metric(r.s, "a.calls"), 2);
  tu_done(&r);
}
END_TEST

START_TEST(fixed_step_above_stability_refused) {
  tu_run r = tu_scene("time: {end: 10 ms}\na: {plugin: test/counter_a, stable: 1 ms, dt: 1.5 ms}\n",
                      NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  ck_assert_str_eq(r.stage, "prepare");
  tu_assert_error_has(r.s, "a (test/counter_a): the fixed step 1.5 ms exceeds its stability "
                           "limit 1 ms by 50% (factor 1.5)");
  tu_done(&r);
}
END_TEST

START_TEST(time_dt_above_stability_refused) {
  tu_run r = tu_scene("time: {end: 10 ms, dt: 2 ms}\na: {plugin: test/counter_a, stable: 1 ms}\n",
                      NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "time.dt = 2 ms exceeds the stability limit 1 ms of a "
                           "(test/counter_a) by 100%");
  tu_done(&r);
}
END_TEST

START_TEST(substepping_plugin_not_refused) {
  tu_run r = tu_scene("time: {end: 6 ms, dt: 2 ms}\ns: {plugin: test/counter_sub, stable: 1 ms}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq(tu_metric(r.s, "s.calls"), 3);
  tu_done(&r);
}
END_TEST

START_TEST(no_step_known) {
  tu_run r = tu_scene("time: {end: 6 ms}\na: {plugin: test/counter_a}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "no plug-in sets a time step and time.dt is 0");
  tu_done(&r);
}
END_TEST

START_TEST(dt_on_non_stepping_plugin) {
  tu_run r = tu_scene("g: {plugin: geometry/box, dt: 1 ms}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "g.dt: geometry/box does not step, so it takes no dt");
  tu_done(&r);
}
END_TEST

START_TEST(order_follows_dependencies) {
  /* The consumer is listed first; the provider must still run (init) first. */
  tu_run r = tu_scene("act: {plugin: test/needs_activation}\n"
                      "ep: {plugin: test/fake_ep}\n"
                      "geometry: {plugin: geometry/box, spacing: 5 mm}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->n_order, 3);
  ck_assert_str_eq(r.s->order[0]->name, "geometry");
  ck_assert_str_eq(r.s->order[1]->name, "ep");
  ck_assert_str_eq(r.s->order[2]->name, "act");
  /* 27 particles with activation 0..26 ms: the consumer saw them filled. */
  ck_assert_double_eq_tol(tu_metric(r.s, "act.mean_activation"), 13e-3, 1e-12);
  tu_done(&r);
}
END_TEST

START_TEST(cycle_uses_previous_step) {
  tu_run r = tu_scene("time: {end: 3 ms, dt: 1 ms}\n"
                      "a: {plugin: test/cycle_a}\nb: {plugin: test/cycle_b}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  /* a runs first and reads b from the previous step; b reads this step's a. */
  ck_assert_double_eq(global(r.s, "a"), 5);
  ck_assert_double_eq(global(r.s, "b"), 6);
  tu_done(&r);
  r = tu_scene("time: {end: 3 ms, dt: 1 ms}\n"
               "b: {plugin: test/cycle_b}\na: {plugin: test/cycle_a}\n",
               NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq(global(r.s, "b"), 5);
  ck_assert_double_eq(global(r.s, "a"), 6);
  tu_done(&r);
}
END_TEST

START_TEST(cycle_broken_inside_the_cycle) {
  /* c reads a but is not in the cycle a <-> b; listed first, it must still wait for a. */
  tu_run r = tu_scene("time: {end: 3 ms, dt: 1 ms}\n"
                      "c: {plugin: test/cycle_c}\n"
                      "b: {plugin: test/cycle_b}\na: {plugin: test/cycle_a}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_str_eq(r.s->order[0]->name, "b"); /* the cycle breaks at its first in the scene */
  ck_assert_str_eq(r.s->order[1]->name, "a");
  ck_assert_str_eq(r.s->order[2]->name, "c");
  ck_assert_double_eq(global(r.s, "b"), 5);
  ck_assert_double_eq(global(r.s, "a"), 6);
  ck_assert_double_eq(global(r.s, "c"), 7); /* this step's a */
  tu_done(&r);
}
END_TEST

START_TEST(a_plugin_can_stop_the_run) {
  tu_run r = tu_scene("time: {end: 10 ms, dt: 1 ms}\n"
                      "a: {plugin: test/counter_a, stop_after: 4}\nb: {plugin: test/counter_b}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->step, 4);
  ck_assert_double_eq(tu_metric(r.s, "b.calls"), 4); /* the step it stopped in was completed */
  char path[600];
  snprintf(path, sizeof path, "%s/summary.json", r.out);
  char *js = tu_read(path);
  ck_assert_ptr_nonnull(strstr(js, "\"stopped\": \"a: enough\""));
  ck_assert_ptr_nonnull(strstr(js, "\"status\": \"ok\""));
  free(js);
  tu_done(&r);
}
END_TEST

START_TEST(steps_cover_end_time) {
  tu_run r = tu_scene("time: {end: 10.5 ms, dt: 1 ms}\na: {plugin: test/counter_a}\n", NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->n_steps, 11);
  ck_assert_double_eq_tol(r.s->t, 11e-3, 1e-15);
  tu_done(&r);
}
END_TEST

static Suite *scheduler_suite(void) {
  Suite *s = suite_create("scheduler");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, cadence_follows_stable_steps);
  tcase_add_test(tc, fixed_finest_step);
  tcase_add_test(tc, instance_dt_sets_cadence);
  tcase_add_test(tc, fixed_step_above_stability_refused);
  tcase_add_test(tc, time_dt_above_stability_refused);
  tcase_add_test(tc, substepping_plugin_not_refused);
  tcase_add_test(tc, no_step_known);
  tcase_add_test(tc, dt_on_non_stepping_plugin);
  tcase_add_test(tc, order_follows_dependencies);
  tcase_add_test(tc, cycle_uses_previous_step);
  tcase_add_test(tc, cycle_broken_inside_the_cycle);
  tcase_add_test(tc, a_plugin_can_stop_the_run);
  tcase_add_test(tc, steps_cover_end_time);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(scheduler_suite(), NULL); }
