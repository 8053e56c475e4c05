/* The session as a whole: a scene loads and allocates only what it names; dependency
   errors name who would provide; sub-plug-ins; --set; rules the kernel enforces on
   plug-ins; probes. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

/* Asserts the loaded plug-ins are exactly `want` (NULL-terminated), in any order. */
static void assert_loaded(csph_session *s, const char *const *want) {
  int n = 0;
  while (want[n]) n++;
  ck_assert_int_eq(csph_session_plugin_count(s), n);
  for (int i = 0; i < n; i++) {
    int found = 0;
    for (int k = 0; k < n; k++) found |= strcmp(csph_session_plugin_name(s, k), want[i]) == 0;
    ck_assert_msg(found, "%s is not loaded", want[i]);
  }
}

static void assert_fields(csph_session *s, const char *const *want) {
  int n = 0;
  while (want[n]) n++;
  ck_assert_int_eq(csph_session_field_count(s), n);
  for (int i = 0; i < n; i++) {
    int found = 0;
    for (int k = 0; k < n; k++) found |= strcmp(csph_session_field_name(s, k), want[i]) == 0;
    ck_assert_msg(found, "field %s is not allocated", want[i]);
  }
}

START_TEST(geometry_only_loads_nothing_else) {
  tu_run r = tu_scene("geometry: {plugin: geometry/box}\n", NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  assert_loaded(r.s, (const char *[]){"geometry/box", NULL});
  assert_fields(r.s, (const char *[]){"X", "volume", NULL});
  ck_assert_ptr_null(r.s->nbrs); /* no sph section, no neighbour lists */
  tu_done(&r);
}
END_TEST

START_TEST(on_demand_fields_only_when_needed) {
  tu_run r = tu_scene("geometry: {plugin: geometry/land_ellipsoid, resolution: 2 mm}\n", NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  assert_fields(r.s, (const char *[]){"X", "volume", NULL});
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/land_ellipsoid, resolution: 2 mm}\n"
               "fibres: {plugin: geometry/fibres_land_p3}\n",
               NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  assert_loaded(r.s, (const char *[]){"geometry/land_ellipsoid", "geometry/fibres_land_p3", NULL});
  assert_fields(r.s, (const char *[]){"X", "volume", "transmural", "e_circ", "e_long", "fibre",
                                      "sheet", "sheet_normal", NULL});
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/land_ellipsoid, resolution: 2 mm}\n"
               "output: {fields: [X, transmural]}\n",
               NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  assert_fields(r.s, (const char *[]){"X", "volume", "transmural", NULL});
  tu_done(&r);
}
END_TEST

START_TEST(sph_section_loads_its_kernel) {
  tu_run r = tu_scene("geometry: {plugin: geometry/box, spacing: 2 mm}\n"
                      "sph: {kernel: cubic_spline, smoothing_length: 2.4 mm}\n",
                      NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  assert_loaded(r.s, (const char *[]){"geometry/box", "kernels/cubic_spline", NULL});
  ck_assert_ptr_nonnull(r.s->nbrs);
  ck_assert_double_eq_tol(r.s->nbrs->support[0], 4.8e-3, 1e-15);
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/box}\nsph: {kernel: cubic_spline}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "give exactly one of smoothing_length, support_radius or neighbours");
  tu_done(&r);
}
END_TEST

START_TEST(missing_provider_names_who_would) {
  tu_run r =
      tu_scene("geometry: {plugin: geometry/box}\nact: {plugin: test/needs_activation}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  ck_assert_str_eq(r.stage, "load");
  tu_assert_error_has(r.s, "plug-in act (test/needs_activation) requires field 'activation_time'; "
                           "no loaded plug-in provides it; ep/mitchell_schaeffer or test/fake_ep would");
  assert_loaded(r.s, (const char *[]){"geometry/box", "test/needs_activation", NULL});
  tu_done(&r);
}
END_TEST

START_TEST(two_providers_refused) {
  tu_run r = tu_scene("one: {plugin: geometry/box}\ntwo: {plugin: geometry/land_beam}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "field 'X' is provided by both one (geometry/box) and two "
                           "(geometry/land_beam)");
  tu_done(&r);
}
END_TEST

START_TEST(sub_plugin_by_name) {
  tu_run r = tu_scene("user: {plugin: test/sub_user}\n", NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq_tol(tu_metric(r.s, "user.stress"), 500, 1e-9);
  assert_loaded(r.s, (const char *[]){"test/sub_user", "test/law_linear", NULL});
  tu_done(&r);
  r = tu_scene("user:\n  plugin: test/sub_user\n  law: {plugin: linear, modulus: 4 kPa}\n", NULL,
               1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq_tol(tu_metric(r.s, "user.stress"), 2000, 1e-9);
  tu_done(&r);
  const char *const set[] = {"user.law.modulus=2kPa", "user.strain=0.25", NULL};
  r = tu_scene("user: {plugin: test/sub_user, law: linear}\n", set, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_double_eq_tol(tu_metric(r.s, "user.stress"), 500, 1e-9);
  tu_done(&r);
}
END_TEST

START_TEST(sub_plugin_errors) {
  tu_run r = tu_scene("user: {plugin: test/sub_user, law: linera}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, ".yaml:1:36: user.law: no plug-in 'test/law_linera'; did you mean "
                           "'test/law_linear'?");
  tu_done(&r);
  r = tu_scene("user:\n  plugin: test/sub_user\n  law: {plugin: linear, modulos: 1 Pa}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, ":3:25: user.law: unknown parameter 'modulos' for test/law_linear; did "
                           "you mean 'modulus'?");
  tu_done(&r);
  r = tu_scene("user: {plugin: test/sub_user, law: future}\n", NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_ABI);
  tu_assert_error_has(r.s,
                      "test/law_future implements test_law version 2, but version 1 is needed");
  tu_done(&r);
  r = tu_scene("k: {plugin: kernels/gaussian}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "k: kernels/gaussian is a kernel plug-in, used through a parameter");
  tu_done(&r);
}
END_TEST

START_TEST(overrides_checked_like_the_scene) {
  const char *const bad[] = {"geometry.spacing=abc", NULL};
  tu_run r = tu_scene("geometry: {plugin: geometry/box}\n", bad, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "--set 'geometry.spacing=abc': geometry.spacing: expected a number, "
                           "found 'abc'");
  tu_done(&r);
  const char *const typo[] = {"geometry.spacng=1mm", NULL};
  r = tu_scene("geometry: {plugin: geometry/box}\n", typo, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "--set 'geometry.spacng=1mm': geometry: unknown parameter 'spacng' for "
                           "geometry/box; did you mean 'spacing'?");
  tu_done(&r);
  const char *const good[] = {"geometry.spacing=5mm", "time.end=0 s", NULL};
  r = tu_scene("geometry: {plugin: geometry/box, spacing: 1 mm}\n", good, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  ck_assert_int_eq(r.s->reg.n_owned, 27);
  tu_done(&r);
}
END_TEST

START_TEST(unknown_section_suggests) {
  tu_run r = tu_scene("tme: {end: 1 s}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, ".yaml:1:1: unknown section 'tme'; did you mean 'time'?");
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/bx}\n", NULL, 0);
  tu_assert_error_has(r.s, ".yaml:1:20: geometry: no plug-in 'geometry/bx'; did you mean "
                           "'geometry/box'?");
  tu_done(&r);
  r = tu_scene("geometry: {spacing: 1 mm}\n", NULL, 0);
  tu_assert_error_has(r.s, ".yaml:1:1: section 'geometry' needs a 'plugin' key");
  tu_done(&r);
}
END_TEST

START_TEST(kernel_rules_enforced) {
  static const char *cases[][2] = {
      {"write_required", "asked to write field 'X', which it only requires"},
      {"add_particles", "particles_add is for geometry plug-ins, in their create hook"},
      {"undeclared_field", "asked for field 'volume', which it does not declare"},
      {"silent_failure", "its init hook failed with status 2 and no message"},
  };
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    char scene[256];
    snprintf(scene, sizeof scene,
             "geometry: {plugin: geometry/box, spacing: 5 mm}\nbad: {plugin: test/misbehave, what: "
             "%s}\n",
             cases[k][0]);
    tu_run r = tu_scene(scene, NULL, 0);
    ck_assert_int_ne(r.status, CSPH_OK);
    ck_assert_str_eq(r.stage, "prepare");
    tu_assert_error_has(r.s, cases[k][1]);
    tu_assert_error_has(r.s, "bad (test/misbehave)");
    tu_done(&r);
  }
}
END_TEST

START_TEST(probes_pick_nearest_particle) {
  tu_run r = tu_scene("geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 1 mm}\n"
                      "probes:\n  near: [1.9 mm, 0.1 mm, 1.2 mm]\n"
                      "  pick: {at: [0, 0, 0], fields: [volume]}\n",
                      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = csk_reg_find(&r.s->reg, "X")->data;
  csph_index i = r.s->probes[0].particle;
  ck_assert_double_eq_tol(X[3 * i], 2e-3, 1e-15);
  ck_assert_double_eq_tol(X[3 * i + 1], 0, 1e-15);
  ck_assert_double_eq_tol(X[3 * i + 2], 1e-3, 1e-15);
  ck_assert_int_eq(r.s->probes[1].n_cols, 2); /* position, volume */
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/box}\nprobes:\n  p: {at: [0, 0, 0], fields: [volme]}\n",
               NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "did you mean 'volume'?");
  tu_done(&r);
}
END_TEST

/* sample: mls weighs the nearest particles so that linear fields in X are exact at the point:
   sum w = 1 and sum w X = the point, inside and at a corner of a cloud. */
START_TEST(probes_mls_exact_for_linear_fields) {
  tu_run r = tu_scene(
      "geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 0.5 mm}\n"
      "probes:\n  in: {at: [0.73 mm, 1.21 mm, 0.37 mm], sample: mls}\n"
      "  corner: {at: [0.02 mm, 1.98 mm, 0.01 mm], fields: [X], sample: mls}\n",
      NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *X = csk_reg_find(&r.s->reg, "X")->data;
  for (int p = 0; p < 2; p++) {
    const csk_probe *pr = &r.s->probes[p];
    ck_assert_int_eq(pr->n_weights, CSK_PROBE_MLS_POINTS);
    double sw = 0, sx[3] = {0, 0, 0};
    for (int k = 0; k < pr->n_weights; k++) {
      sw += pr->weight[k];
      for (int a = 0; a < 3; a++) sx[a] += pr->weight[k] * X[3 * pr->index[k] + a];
    }
    ck_assert_double_eq_tol(sw, 1, 1e-12);
    for (int a = 0; a < 3; a++) ck_assert_double_eq_tol(sx[a], pr->ref[a], 1e-15);
  }
  tu_done(&r);
}
END_TEST

START_TEST(volumes_given_or_shepard) {
  const char *csv =
      tu_write("novol.csv", "x,y,z\n0,0,0\n1,0,0\n0,1,0\n0,0,1\n1,1,0\n1,0,1\n0,1,1\n1,1,1\n");
  char scene[512];
  snprintf(scene, sizeof scene,
           "geometry: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm}\n", csv);
  tu_run r = tu_scene(scene, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "particle 0 has reference volume nan");
  tu_assert_error_has(r.s, "sph.volumes: shepard");
  tu_done(&r);
  snprintf(scene, sizeof scene,
           "geometry: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm}\n"
           "sph: {volumes: shepard, support_radius: 2 mm}\n",
           csv);
  r = tu_scene(scene, NULL, 0);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  const double *V = csk_reg_find(&r.s->reg, "volume")->data;
  ck_assert(V[0] > 0 && V[0] < 1e-8); /* Shepard on 8 points: of order 1 mm^3 */
  double shepard0 = V[0];
  tu_done(&r);
  /* With an sph section, a cloud without volumes (CSV or PLY) gets Shepard volumes unasked. */
  const char *ply = tu_write("novol.ply", "ply\nformat ascii 1.0\nelement vertex 8\n"
                                          "property float x\nproperty float y\nproperty float z\n"
                                          "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 0\n"
                                          "1 0 1\n0 1 1\n1 1 1\n");
  const char *files[2] = {csv, ply};
  for (int k = 0; k < 2; k++) {
    snprintf(scene, sizeof scene,
             "geometry: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm}\n"
             "sph: {support_radius: 2 mm}\n",
             files[k]);
    r = tu_scene(scene, NULL, 0);
    ck_assert_msg(r.status == CSPH_OK, "%s: %s", files[k], csph_session_error(r.s));
    V = csk_reg_find(&r.s->reg, "volume")->data;
    ck_assert_double_eq(V[0], shepard0);
    tu_done(&r);
  }
}
END_TEST

START_TEST(isolated_particle_named) {
  const char *csv = tu_write("isolated.csv", "x,y,z,volume\n0,0,0,1\n1,0,0,1\n0,1,0,1\n1,1,0,1\n"
                                             "0,0,1,1\n1,0,1,1\n0,1,1,1\n1,1,1,1\n9,9,9,1\n");
  char scene[512];
  snprintf(scene, sizeof scene,
           "geometry: {plugin: geometry/point_cloud, file: %s, length_unit: 1 mm}\n"
           "sph: {support_radius: 2 mm}\n",
           csv);
  tu_run r = tu_scene(scene, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "particle 8 at (0.009, 0.009, 0.009) m has no neighbour within the "
                           "support radius 0.002 m: it is isolated");
  tu_done(&r);
}
END_TEST

START_TEST(names_are_checked) {
  tu_run r = tu_scene("scene: ../up\ngeometry: {plugin: geometry/box}\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "the scene name '../up' must use letters, digits");
  tu_done(&r);
  r = tu_scene("geometry: {plugin: geometry/box}\nprobes:\n  'a b': [0, 0, 0]\n", NULL, 0);
  tu_assert_error_has(r.s, "probe name 'a b' must use letters, digits");
  tu_done(&r);
  const char *csv = tu_write("tags.csv", "x,y,z,volume,tags\n0,0,0,1,1\n");
  char scene[512];
  snprintf(scene, sizeof scene,
           "geometry: {plugin: geometry/point_cloud, file: %s, tag_names: ['left/side']}\n", csv);
  r = tu_scene(scene, NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, "particle set name 'left/side' must use letters, digits");
  tu_done(&r);
}
END_TEST

static Suite *session_suite(void) {
  Suite *s = suite_create("session");
  TCase *tc = tcase_create("scenes");
  tcase_add_test(tc, geometry_only_loads_nothing_else);
  tcase_add_test(tc, on_demand_fields_only_when_needed);
  tcase_add_test(tc, sph_section_loads_its_kernel);
  tcase_add_test(tc, missing_provider_names_who_would);
  tcase_add_test(tc, two_providers_refused);
  tcase_add_test(tc, sub_plugin_by_name);
  tcase_add_test(tc, sub_plugin_errors);
  tcase_add_test(tc, overrides_checked_like_the_scene);
  tcase_add_test(tc, unknown_section_suggests);
  tcase_add_test(tc, kernel_rules_enforced);
  tcase_add_test(tc, probes_pick_nearest_particle);
  tcase_add_test(tc, probes_mls_exact_for_linear_fields);
  tcase_add_test(tc, volumes_given_or_shepard);
  tcase_add_test(tc, isolated_particle_named);
  tcase_add_test(tc, names_are_checked);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(session_suite(), NULL); }
