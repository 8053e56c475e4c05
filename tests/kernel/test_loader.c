/* Plug-in loading: search path, explicit paths, ABI and fingerprint refusal, descriptor
   checks, suggestions for unknown names. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "loader/loader.h"
#include "testutil.h"

typedef struct fx {
  csk_arena a;
  csk_loader L;
  csk_err e;
} fx;

static void setup(fx *f) {
  memset(f, 0, sizeof *f);
  csk_err_clear(&f->e);
  const char *dirs[] = {CSPH_TEST_PLUGIN_DIR, CSPH_BUILD_PLUGIN_DIR};
  unsetenv("CARDIOSPH_PLUGIN_PATH");
  ck_assert_int_eq(csk_loader_init(&f->L, &f->a, dirs, 2, &f->e), CSPH_OK);
}

static void teardown(fx *f) {
  csk_loader_close_all(&f->L);
  csk_arena_free(&f->a);
}

START_TEST(by_name_on_search_path) {
  fx f;
  setup(&f);
  csk_lib *a, *b;
  ck_assert_int_eq(csk_loader_open(&f.L, "test/counter_a", NULL, &a, &f.e), CSPH_OK);
  ck_assert_str_eq(a->desc->name, "test/counter_a");
  ck_assert_int_eq(csk_loader_open(&f.L, "test/counter_a", NULL, &b, &f.e), CSPH_OK);
  ck_assert_ptr_eq(a, b); /* loaded once, counted twice */
  ck_assert_int_eq(a->refs, 2);
  ck_assert_int_eq(csk_loader_open(&f.L, "kernels/wendland_c2", NULL, &b, &f.e), CSPH_OK);
  ck_assert_int_eq(b->desc->kind, CSPH_KIND_KERNEL);
  teardown(&f);
}
END_TEST

START_TEST(environment_path) {
  fx f;
  memset(&f, 0, sizeof f);
  csk_err_clear(&f.e);
  setenv("CARDIOSPH_PLUGIN_PATH", "/nonexistent:" CSPH_TEST_PLUGIN_DIR, 1);
  ck_assert_int_eq(csk_loader_init(&f.L, &f.a, NULL, 0, &f.e), CSPH_OK);
  csk_lib *l;
  ck_assert_int_eq(csk_loader_open(&f.L, "test/fake_ep", NULL, &l, &f.e), CSPH_OK);
  teardown(&f);
}
END_TEST

START_TEST(explicit_path) {
  fx f;
  setup(&f);
  csk_lib *l;
  ck_assert_int_eq(csk_loader_open(&f.L, "test/cycle_b.so", CSPH_TEST_PLUGIN_DIR, &l, &f.e),
                   CSPH_OK);
  ck_assert_str_eq(l->desc->name, "test/cycle_b");
  ck_assert_int_eq(csk_loader_open(&f.L, CSPH_TEST_PLUGIN_DIR "/test/cycle_a.so", NULL, &l, &f.e),
                   CSPH_OK);
  ck_assert_int_eq(csk_loader_open(&f.L, "./missing.so", "/tmp", &l, &f.e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "does not exist"));
  teardown(&f);
}
END_TEST

START_TEST(abi_version_refused) {
  fx f;
  setup(&f);
  csk_lib *l;
  const char *path = CSPH_TEST_BAD_PLUGIN_DIR "/test/abi_mismatch.so";
  ck_assert_int_eq(csk_loader_open(&f.L, path, NULL, &l, &f.e), CSPH_ERR_ABI);
  char want[160];
  snprintf(want, sizeof want,
           "abi_mismatch.so' was built for cardiosph plug-in ABI %u, but this kernel speaks ABI %u",
           CSPH_ABI_VERSION + 98, CSPH_ABI_VERSION);
  ck_assert_msg(strstr(f.e.msg, want), "%s", f.e.msg);
  ck_assert_ptr_null(f.L.libs); /* nothing stays loaded */
  teardown(&f);
}
END_TEST

START_TEST(fingerprint_refused) {
  fx f;
  setup(&f);
  csk_lib *l;
  const char *path = CSPH_TEST_BAD_PLUGIN_DIR "/test/fingerprint_mismatch.so";
  ck_assert_int_eq(csk_loader_open(&f.L, path, NULL, &l, &f.e), CSPH_ERR_ABI);
  ck_assert_msg(strstr(f.e.msg, "other type sizes (double 8, index 8, gid 8") &&
                    strstr(f.e.msg, "than this kernel (double 8, index 4, gid 8"),
                "%s", f.e.msg);
  teardown(&f);
}
END_TEST

START_TEST(not_a_plugin) {
  fx f;
  setup(&f);
  csk_lib *l;
  ck_assert_int_eq(csk_loader_open(&f.L, CSPH_LIB_FILE, NULL, &l, &f.e), CSPH_ERR_ABI);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "is not a cardiosph plug-in"));
  teardown(&f);
}
END_TEST

START_TEST(unknown_name_suggests) {
  fx f;
  setup(&f);
  csk_lib *l;
  ck_assert_int_eq(csk_loader_open(&f.L, "geometry/land_elipsoid", NULL, &l, &f.e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(f.e.msg, "did you mean 'geometry/land_ellipsoid'?"), "%s", f.e.msg);
  csk_err_clear(&f.e);
  ck_assert_int_eq(csk_loader_open(&f.L, "nothing/like_this_at_all", NULL, &l, &f.e),
                   CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "CARDIOSPH_PLUGIN_PATH"));
  teardown(&f);
}
END_TEST

START_TEST(scan_lists_plugins) {
  fx f;
  setup(&f);
  const char **names;
  int n;
  csk_loader_scan(&f.L, &names, &n);
  int box = 0, counter = 0;
  for (int i = 0; i < n; i++) {
    box |= strcmp(names[i], "geometry/box") == 0;
    counter |= strcmp(names[i], "test/counter_a") == 0;
    if (i) ck_assert_int_lt(strcmp(names[i - 1], names[i]), 0);
  }
  ck_assert(box && counter);
  free(names);
  teardown(&f);
}
END_TEST

static const csph_field_spec dup_fields[] = {
    {"a", CSPH_SCALAR, CSPH_PER_PARTICLE}, {"a", CSPH_SCALAR, CSPH_PER_PARTICLE}, {NULL}};
static const csph_field_spec bad_elem[] = {{"a", (csph_elem)42, CSPH_PER_PARTICLE}, {NULL}};

START_TEST(descriptor_checks) {
  csk_err e;
  csph_plugin d = {CSPH_ABI_VERSION, CSPH_FINGERPRINT, "test/x", CSPH_KIND_OTHER, "s", "1"};
  csk_err_clear(&e);
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_OK);
  d.name = "noslash";
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  d.name = "test/x";
  d.kind = (csph_kind)77;
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  d.kind = CSPH_KIND_OTHER;
  d.provides = dup_fields;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  ck_assert_ptr_nonnull(strstr(e.msg, "listed twice"));
  d.provides = bad_elem;
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  d.provides = NULL;
  d.iface = &d;
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  d.iface = NULL;
  static const csph_param reserved[] = {{"dt", CSPH_P_REAL, 0, "1 s", "s"}, {NULL}};
  d.params = reserved;
  d.config_size = sizeof(double);
  csk_err_clear(&e);
  ck_assert_int_eq(csk_loader_check_desc(&d, "x.so", &e), CSPH_ERR_ABI);
  ck_assert_ptr_nonnull(strstr(e.msg, "parameter name 'dt' is reserved"));
}
END_TEST

START_TEST(abi_refused_from_scene) {
  tu_run r =
      tu_scene("bad:\n  plugin: " CSPH_TEST_BAD_PLUGIN_DIR "/test/abi_mismatch.so\n", NULL, 0);
  ck_assert_int_eq(r.status, CSPH_ERR_INPUT);
  tu_assert_error_has(r.s, ".yaml:2:11: bad: plug-in file");
  char want[64];
  snprintf(want, sizeof want, "this kernel speaks ABI %u", CSPH_ABI_VERSION);
  tu_assert_error_has(r.s, want);
  tu_done(&r);
}
END_TEST

static Suite *loader_suite(void) {
  Suite *s = suite_create("loader");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, by_name_on_search_path);
  tcase_add_test(tc, environment_path);
  tcase_add_test(tc, explicit_path);
  tcase_add_test(tc, abi_version_refused);
  tcase_add_test(tc, fingerprint_refused);
  tcase_add_test(tc, not_a_plugin);
  tcase_add_test(tc, unknown_name_suggests);
  tcase_add_test(tc, scan_lists_plugins);
  tcase_add_test(tc, descriptor_checks);
  tcase_add_test(tc, abi_refused_from_scene);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(loader_suite(), NULL); }
