/* Output: HDF5 round trip, XDMF naming the right datasets, series.csv, summary.json, and
   a failed run keeping its output readable. */
#define _POSIX_C_SOURCE 200809L
#include <hdf5.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"
#include "testutil.h"

static const char *scene =
    "scene: out_test\n"
    "time: {end: 4 ms, dt: 1 ms}\n"
    "output: {every: 2 ms, series_every: 1 ms}\n"
    "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 1 mm], spacing: 1 mm}\n"
    "a: {plugin: test/counter_a}\n"
    "probes:\n  corner: [3 mm, 2 mm, 1 mm]\n";

static char *path_in(const char *dir, const char *name) {
  char *p = malloc(strlen(dir) + strlen(name) + 2);
  sprintf(p, "%s/%s", dir, name);
  return p;
}

static hsize_t dataset_rows(hid_t f, const char *name, int *rank_out, hsize_t *cols) {
  hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  ck_assert_msg(d >= 0, "no dataset %s", name);
  hid_t sp = H5Dget_space(d);
  hsize_t dims[2] = {0, 1};
  int rank = H5Sget_simple_extent_dims(sp, dims, NULL);
  H5Sclose(sp);
  H5Dclose(d);
  if (rank_out) *rank_out = rank;
  if (cols) *cols = rank == 2 ? dims[1] : 1;
  return dims[0];
}

START_TEST(hdf5_round_trip) {
  tu_run r = tu_scene(scene, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  char *h5 = path_in(r.out, "run.h5");
  hid_t f = H5Fopen(h5, H5F_ACC_RDONLY, H5P_DEFAULT);
  ck_assert(f >= 0);
  /* 4 x 3 x 2 vertex lattice; positions equal the registry's. */
  ck_assert_int_eq(dataset_rows(f, "/static/X", NULL, NULL), 24);
  double X[72];
  hid_t d = H5Dopen2(f, "/static/X", H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, X);
  H5Dclose(d);
  const double *reg = csk_reg_find(&r.s->reg, "X")->data;
  for (int k = 0; k < 72; k++) ck_assert_double_eq(X[k], reg[k]);
  /* Output steps 0, 2, 4 with their times; global series every step. */
  ck_assert(H5Lexists(f, "/steps/000000", H5P_DEFAULT) > 0);
  ck_assert(H5Lexists(f, "/steps/000002", H5P_DEFAULT) > 0);
  ck_assert(H5Lexists(f, "/steps/000004", H5P_DEFAULT) > 0);
  ck_assert(H5Lexists(f, "/steps/000001", H5P_DEFAULT) == 0);
  hid_t g = H5Gopen2(f, "/steps/000004", H5P_DEFAULT);
  double t = 0;
  hid_t a = H5Aopen(g, "time", H5P_DEFAULT);
  H5Aread(a, H5T_NATIVE_DOUBLE, &t);
  H5Aclose(a);
  H5Gclose(g);
  ck_assert_double_eq_tol(t, 4e-3, 1e-15);
  ck_assert_int_eq(dataset_rows(f, "/series/time", NULL, NULL), 5);
  double calls[5];
  d = H5Dopen2(f, "/series/calls_a", H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, calls);
  H5Dclose(d);
  for (int k = 0; k < 5; k++) ck_assert_double_eq(calls[k], k);
  ck_assert_int_eq(dataset_rows(f, "/sets/x0/index", NULL, NULL), 6);
  ck_assert_int_eq(dataset_rows(f, "/sets/x0/area", NULL, NULL), 6);
  /* Metadata: the scene text and the plug-in list with parameters after defaults. */
  hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, H5T_VARIABLE);
  H5Tset_cset(str, H5T_CSET_UTF8);
  char *text = NULL;
  d = H5Dopen2(f, "/meta/plugins", H5P_DEFAULT);
  H5Dread(d, str, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
  ck_assert_ptr_nonnull(strstr(text, "\"plugin\": \"geometry/box\""));
  ck_assert_ptr_nonnull(strstr(text, "\"fill\": \"vertex\"")); /* a default, written out */
  H5free_memory(text);
  H5Dclose(d);
  d = H5Dopen2(f, "/meta/scene_text", H5P_DEFAULT);
  H5Dread(d, str, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
  ck_assert_str_eq(text, scene);
  H5free_memory(text);
  H5Dclose(d);
  H5Tclose(str);
  H5Fclose(f);
  free(h5);
  tu_done(&r);
}
END_TEST

START_TEST(xdmf_names_existing_datasets) {
  tu_run r = tu_scene(scene, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  char *xp = path_in(r.out, "run.xdmf"), *h5 = path_in(r.out, "run.h5");
  char *x = tu_read(xp);
  ck_assert_ptr_nonnull(x);
  ck_assert_ptr_nonnull(strstr(x, "TopologyType=\"Polyvertex\" NumberOfElements=\"24\""));
  ck_assert_ptr_nonnull(strstr(x, "<Geometry GeometryType=\"XYZ\">"));
  int grids = 0;
  for (const char *p = x; (p = strstr(p, "<Time Value=")); p++) grids++;
  ck_assert_int_eq(grids, 3);
  hid_t f = H5Fopen(h5, H5F_ACC_RDONLY, H5P_DEFAULT);
  int items = 0;
  for (const char *p = x; (p = strstr(p, "<DataItem Dimensions=\"")); p++) {
    long long rows = 0, cols = 1;
    int n = sscanf(p, "<DataItem Dimensions=\"%lld %lld\"", &rows, &cols);
    if (n < 2) cols = 1;
    const char *ref = strstr(p, ">run.h5:");
    ck_assert_ptr_nonnull(ref);
    char path[256];
    ck_assert_int_eq(sscanf(ref, ">run.h5:%255[^<]", path), 1);
    ck_assert_msg(H5Lexists(f, path, H5P_DEFAULT) > 0, "XDMF names %s, which is missing", path);
    hsize_t got_cols;
    ck_assert_int_eq(dataset_rows(f, path, NULL, &got_cols), rows);
    ck_assert_int_eq(got_cols, cols);
    items++;
  }
  ck_assert_int_gt(items, 3 * 3);
  H5Fclose(f);
  free(x);
  free(xp);
  free(h5);
  tu_done(&r);
}
END_TEST

START_TEST(series_csv_and_summary) {
  tu_run r = tu_scene(scene, NULL, 1);
  ck_assert_msg(r.status == CSPH_OK, "%s", csph_session_error(r.s));
  char *cp = path_in(r.out, "series.csv"), *sp = path_in(r.out, "summary.json");
  char *csv = tu_read(cp), *js = tu_read(sp);
  ck_assert_ptr_nonnull(csv);
  ck_assert_ptr_nonnull(js);
  ck_assert_msg(strncmp(csv,
                        "time,calls_a,reached_a,corner.x.x,corner.x.y,corner.x.z,corner.volume\n",
                        70) == 0,
                "%s", csv);
  int lines = 0;
  for (const char *p = csv; *p; p++) lines += *p == '\n';
  ck_assert_int_eq(lines, 6);
  const char *keys[] = {"\"scene\": \"out_test\"",
                        "\"particles\": 24",
                        "\"steps\": 4",
                        "\"simulated_time\": 0.004",
                        "\"wall_seconds\": ",
                        "\"threads\": ",
                        "\"probes\": {",
                        "\"corner\": {\"reference\": [0.003, 0.002, 0.001]",
                        "\"final\": {\"x\": [0.003, 0.002, 0.001]",
                        "\"metrics\": {",
                        "\"a.calls\": 4",
                        "\"status\": \"ok\""};
  for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++)
    ck_assert_msg(strstr(js, keys[k]), "summary.json lacks %s:\n%s", keys[k], js);
  free(csv);
  free(js);
  free(cp);
  free(sp);
  tu_done(&r);
}
END_TEST

START_TEST(failed_run_keeps_output) {
  const char *failing =
      "time: {end: 20 ms, check_every: 1}\n"
      "output: {every: 1 ms}\n"
      "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 1 mm], spacing: 1 mm}\n"
      "boom: {plugin: test/failer, mode: nan, at_step: 5}\n";
  tu_run r = tu_scene(failing, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  ck_assert_int_eq(csph_exit_code(r.status), 2);
  tu_assert_error_has(r.s, "numerical failure at t = 6 ms (step 6), plug-in boom (test/failer): "
                           "field 'junk' became nan at particle 3 (X = (0.003, 0, 0) m). Hint: ");
  char *h5 = path_in(r.out, "run.h5"), *sp = path_in(r.out, "summary.json");
  hid_t f = H5Fopen(h5, H5F_ACC_RDONLY, H5P_DEFAULT);
  ck_assert_msg(f >= 0, "a failed run's HDF5 file must stay readable");
  ck_assert(H5Lexists(f, "/steps/000005", H5P_DEFAULT) > 0); /* the last good step */
  ck_assert(H5Lexists(f, "/steps/000006", H5P_DEFAULT) == 0);
  ck_assert_int_eq(dataset_rows(f, "/series/time", NULL, NULL), 6);
  H5Fclose(f);
  char *js = tu_read(sp);
  ck_assert_ptr_nonnull(strstr(js, "\"status\": \"failed\""));
  ck_assert_ptr_nonnull(strstr(js, "\"exit_code\": 2"));
  ck_assert_ptr_nonnull(strstr(js, "became nan"));
  free(js);
  free(h5);
  free(sp);
  tu_done(&r);
}
END_TEST

START_TEST(failure_at_particle_reports_context) {
  const char *failing =
      "time: {end: 20 ms}\n"
      "geometry: {plugin: geometry/box, size: [3 mm, 2 mm, 1 mm], spacing: 1 mm}\n"
      "boom: {plugin: test/failer, mode: error, at_step: 5, particle: 7}\n";
  tu_run r = tu_scene(failing, NULL, 1);
  ck_assert_int_eq(r.status, CSPH_ERR_NUMERIC);
  tu_assert_error_has(r.s, "numerical failure at t = 5 ms (step 5), plug-in boom (test/failer): "
                           "J = -0.5 <= 0 (inverted particle) at particle 7 (X = (0.003, 0.001, 0) "
                           "m). Hint: reduce the load ramp");
  char *sp = path_in(r.out, "summary.json");
  char *js = tu_read(sp);
  ck_assert_ptr_nonnull(strstr(js, "\"steps\": 5"));
  free(js);
  free(sp);
  tu_done(&r);
}
END_TEST

static Suite *output_suite(void) {
  Suite *s = suite_create("output");
  TCase *tc = tcase_create("files");
  tcase_add_test(tc, hdf5_round_trip);
  tcase_add_test(tc, xdmf_names_existing_datasets);
  tcase_add_test(tc, series_csv_and_summary);
  tcase_add_test(tc, failed_run_keeps_output);
  tcase_add_test(tc, failure_at_particle_reports_context);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(output_suite(), NULL); }
