/*
 * Scene input: the YAML tree (marks, duplicate keys, overrides) and the validation of
 * parameters against plug-in tables. Every error class is checked with its file, line
 * and column.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "scene/params.h"
#include "scene/ydom.h"
#include "testutil.h"

/* ---- yaml -------------------------------------------------------------------------- */

START_TEST(marks_are_one_based) {
  csk_arena a = {0};
  csk_err e;
  csk_err_clear(&e);
  const char *text = "a: 1\nb:\n  c: [1, 2]\n";
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&a, "f.yaml", text, strlen(text), &root, &e), CSPH_OK);
  const csk_ynode *b = csk_ymap_get(root, "b");
  ck_assert_ptr_nonnull(b);
  const csk_ynode *c = csk_ymap_get(b, "c");
  ck_assert_int_eq(c->type, CSK_Y_SEQ);
  ck_assert_int_eq(c->mark.line, 3);
  ck_assert_int_eq(c->mark.col, 6);
  ck_assert_int_eq(c->items[1]->mark.col, 10);
  ck_assert_int_eq(csk_ymap_key(b, "c")->mark.col, 3);
  csk_arena_free(&a);
}
END_TEST

START_TEST(duplicate_key) {
  csk_arena a = {0};
  csk_err e;
  csk_err_clear(&e);
  const char *text = "geometry:\n  spacing: 1\n  spacing: 2\n";
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&a, "f.yaml", text, strlen(text), &root, &e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(e.msg, "f.yaml:3:3: duplicate key 'spacing' (first given at line 2, "
                              "column 3)"),
                "%s", e.msg);
  csk_arena_free(&a);
}
END_TEST

START_TEST(syntax_error_position) {
  csk_arena a = {0};
  csk_err e;
  csk_err_clear(&e);
  const char *text = "a: 1\nb: [1, 2\nc: 3\n";
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&a, "f.yaml", text, strlen(text), &root, &e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(e.msg, "f.yaml:3:") && strstr(e.msg, "YAML syntax error"), "%s", e.msg);
  csk_arena_free(&a);
}
END_TEST

START_TEST(override_paths) {
  csk_arena a = {0};
  csk_err e;
  csk_err_clear(&e);
  const char *text = "mech:\n  plugin: x\n  law: guccione\n";
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&a, "f.yaml", text, strlen(text), &root, &e), CSPH_OK);
  ck_assert_int_eq(csk_yaml_override(&a, root, "mech.law.C=3 kPa", &e), CSPH_OK);
  ck_assert_int_eq(csk_yaml_override(&a, root, "time.end=[1, 2]", &e), CSPH_OK);
  const csk_ynode *law = csk_ymap_get(csk_ymap_get(root, "mech"), "law");
  ck_assert_int_eq(law->type, CSK_Y_MAP);
  ck_assert_str_eq(csk_ymap_get(law, "plugin")->scalar, "guccione");
  ck_assert_str_eq(csk_ymap_get(law, "C")->scalar, "3 kPa");
  const csk_ynode *end = csk_ymap_get(csk_ymap_get(root, "time"), "end");
  ck_assert_int_eq(end->type, CSK_Y_SEQ);
  ck_assert_int_eq(end->mark.line, 0);
  ck_assert_int_ne(csk_yaml_override(&a, root, "noequals", &e), CSPH_OK);
  ck_assert_int_ne(csk_yaml_override(&a, root, "nodot=1", &e), CSPH_OK);
  csk_arena_free(&a);
}
END_TEST

/* List items by index: a parameter of an item, or the whole item. */
START_TEST(override_list_items) {
  csk_arena a = {0};
  csk_err e;
  csk_err_clear(&e);
  const char *text = "ep:\n  stimuli:\n    - {set: x0, amplitude: 1}\n    - {set: x1}\n";
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&a, "f.yaml", text, strlen(text), &root, &e), CSPH_OK);
  ck_assert_int_eq(csk_yaml_override(&a, root, "ep.stimuli.0.amplitude=2/ms", &e), CSPH_OK);
  ck_assert_int_eq(csk_yaml_override(&a, root, "ep.stimuli.1.start=5 ms", &e), CSPH_OK);
  const csk_ynode *list = csk_ymap_get(csk_ymap_get(root, "ep"), "stimuli");
  ck_assert_str_eq(csk_ymap_get(list->items[0], "amplitude")->scalar, "2/ms");
  ck_assert_str_eq(csk_ymap_get(list->items[1], "start")->scalar, "5 ms");
  ck_assert_str_eq(csk_ymap_get(list->items[1], "set")->scalar, "x1");
  ck_assert_int_eq(csk_yaml_override(&a, root, "ep.stimuli.1={set: y0}", &e), CSPH_OK);
  ck_assert_str_eq(csk_ymap_get(list->items[1], "set")->scalar, "y0");
  csk_err_clear(&e);
  ck_assert_int_eq(csk_yaml_override(&a, root, "ep.stimuli.2.start=1 ms", &e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(e.msg, "'2' is not an index of that list of 2 item(s) (0 to 1)"), "%s",
                e.msg);
  csk_arena_free(&a);
}
END_TEST

/* ---- params ------------------------------------------------------------------------ */

typedef struct cfg {
  double length;
  int64_t count;
  int flag, choice;
  const char *name;
  double point[3];
  csph_strings tags;
} cfg;

static const csph_param table[] = {
    {"length", CSPH_P_REAL, offsetof(cfg, length), "1 mm", "m", 0, 1, NULL, "a length",
     CSPH_PF_MIN_OPEN},
    {"count", CSPH_P_INT, offsetof(cfg, count), NULL, NULL, 1, 100, NULL, "a count",
     CSPH_PF_REQUIRED},
    {"flag", CSPH_P_BOOL, offsetof(cfg, flag), "false", NULL, 0, 0, NULL, "a flag"},
    {"choice", CSPH_P_CHOICE, offsetof(cfg, choice), "lattice", NULL, 0, 0, "lattice|random",
     "a choice"},
    {"name", CSPH_P_STRING, offsetof(cfg, name), "x", NULL, 0, 0, NULL, "a name"},
    {"point", CSPH_P_VEC3, offsetof(cfg, point), "[0, 0, 0]", "m", 0, 0, NULL, "a point"},
    {"tags", CSPH_P_STRINGS, offsetof(cfg, tags), NULL, NULL, 0, 0, NULL, "tags"},
    {NULL},
};

typedef struct fixture {
  csk_arena a;
  csk_err e;
  cfg c;
  int rc;
} fixture;

static void fill(fixture *f, const char *yaml) {
  memset(f, 0, sizeof *f);
  csk_err_clear(&f->e);
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(&f->a, "s.yaml", yaml, strlen(yaml), &root, &f->e), CSPH_OK);
  csk_params_env env = {&f->a, &f->e, NULL, NULL, NULL, NULL};
  f->rc = csk_params_fill(&env, "sec", "test/table", table, csk_ymap_get(root, "sec"), NULL, &f->c);
}

#define assert_error(f, text)                                                                      \
  do {                                                                                             \
    ck_assert_int_eq((f)->rc, CSPH_ERR_INPUT);                                                     \
    ck_assert_msg(strstr((f)->e.msg, (text)) != NULL, "expected '%s' in: %s", (text), (f)->e.msg); \
  } while (0)

START_TEST(values_and_defaults) {
  fixture f;
  fill(&f, "sec:\n  count: 7\n  length: 2.5 mm\n  flag: yes\n  choice: random\n"
           "  point: [1 mm, 2 mm, 0]\n  tags: [endo, base]\n");
  ck_assert_msg(f.rc == CSPH_OK, "%s", f.e.msg);
  ck_assert_double_eq_tol(f.c.length, 2.5e-3, 1e-15);
  ck_assert_int_eq(f.c.count, 7);
  ck_assert_int_eq(f.c.flag, 1);
  ck_assert_int_eq(f.c.choice, 1);
  ck_assert_str_eq(f.c.name, "x");
  ck_assert_double_eq_tol(f.c.point[1], 2e-3, 1e-15);
  ck_assert_int_eq(f.c.tags.n, 2);
  ck_assert_str_eq(f.c.tags.v[1], "base");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(unknown_key_suggests) {
  fixture f;
  fill(&f, "sec:\n  count: 7\n  lenght: 2 mm\n");
  assert_error(&f, "s.yaml:3:3: sec: unknown parameter 'lenght' for test/table; did you mean "
                   "'length'?");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(wrong_type) {
  fixture f;
  fill(&f, "sec:\n  count: 7\n  length: [1, 2]\n");
  assert_error(&f,
               "s.yaml:3:11: sec.length: expected a number with an optional unit, found a list");
  csk_arena_free(&f.a);
  fill(&f, "sec:\n  count: seven\n");
  assert_error(&f, "s.yaml:2:10: sec.count: expected an integer, found 'seven'");
  csk_arena_free(&f.a);
  fill(&f, "sec:\n  count: 1\n  flag: maybe\n");
  assert_error(&f, "s.yaml:3:9: sec.flag: expected true or false, found 'maybe'");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(out_of_range) {
  fixture f;
  fill(&f, "sec:\n  count: 7\n  length: -1 mm\n");
  assert_error(&f,
               "s.yaml:3:11: sec.length: -0.001 m is out of range: it must be > 0 m and <= 1 m");
  csk_arena_free(&f.a);
  fill(&f, "sec:\n  count: 1000\n");
  assert_error(&f, "s.yaml:2:10: sec.count: 1000 is out of range");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(missing_required) {
  fixture f;
  fill(&f, "sec:\n  length: 1 mm\n");
  assert_error(&f, "s.yaml:2:3: sec.count: missing required value (integer)");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(wrong_unit_dimension) {
  fixture f;
  fill(&f, "sec:\n  count: 1\n  length: 15 kPa\n");
  assert_error(&f, "s.yaml:3:11: sec.length: '15 kPa' is a pressure (kg m^-1 s^-2), but this "
                   "parameter takes a length (m)");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(choice_suggests) {
  fixture f;
  fill(&f, "sec:\n  count: 1\n  choice: latice\n");
  assert_error(&f, "s.yaml:3:11: sec.choice: 'latice' is not one of lattice|random; did you mean "
                   "'lattice'?");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(vec3_mixed_units) {
  fixture f;
  fill(&f, "sec:\n  count: 1\n  point: [10, 0.5, 1 mm]\n");
  assert_error(&f, "s.yaml:3:10: sec.point: some components have a unit and others not");
  csk_arena_free(&f.a);
  fill(&f, "sec:\n  count: 1\n  point: [1, 2]\n");
  assert_error(&f, "sec.point: expected a list of 3 numbers");
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(every_problem_reported) {
  fixture f;
  fill(&f, "sec:\n  lenght: 1 mm\n  flag: 3\n  choice: x\n");
  ck_assert_int_eq(f.rc, CSPH_ERR_INPUT);
  ck_assert_int_eq(f.e.count, 4); /* unknown key, missing count, bad flag, bad choice */
  csk_arena_free(&f.a);
}
END_TEST

START_TEST(table_checks) {
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_params_check_table(table, sizeof(cfg), "test/table", &e), CSPH_OK);
  const csph_param outside[] = {{"x", CSPH_P_REAL, 64, "1", NULL}, {NULL}};
  ck_assert_int_eq(csk_params_check_table(outside, 16, "test/t", &e), CSPH_ERR_ABI);
  ck_assert_ptr_nonnull(strstr(e.msg, "outside its config struct"));
  csk_err_clear(&e);
  const csph_param badunit[] = {{"x", CSPH_P_REAL, 0, "1", "furlong"}, {NULL}};
  ck_assert_int_eq(csk_params_check_table(badunit, 16, "test/t", &e), CSPH_ERR_ABI);
  csk_err_clear(&e);
  const csph_param baddef[] = {{"x", CSPH_P_REAL, 0, "1 s", "m"}, {NULL}};
  ck_assert_int_eq(csk_params_check_table(baddef, 16, "test/t", &e), CSPH_ERR_ABI);
  ck_assert_ptr_nonnull(strstr(e.msg, "default of 'x' is invalid"));
}
END_TEST

typedef struct region {
  double centre[3], radius;
} region;

typedef struct list_cfg {
  csph_list regions;
} list_cfg;

static const csph_param region_table[] = {
    {"centre", CSPH_P_VEC3, offsetof(region, centre), NULL, "m", 0, 0, NULL, "centre",
     CSPH_PF_REQUIRED},
    {"radius", CSPH_P_REAL, offsetof(region, radius), "1 mm", "m", 0, 1, NULL, "radius",
     CSPH_PF_MIN_OPEN},
    {NULL},
};

static const csph_param list_table[] = {
    {"regions", CSPH_P_LIST, offsetof(list_cfg, regions), "[]", NULL, 0, 0, NULL, "regions", 0,
     region_table, sizeof(region)},
    {NULL},
};

static int fill_list(const char *yaml, list_cfg *c, csk_arena *a, csk_err *e) {
  csk_err_clear(e);
  csk_ynode *root;
  ck_assert_int_eq(csk_yaml_parse(a, "l.yaml", yaml, strlen(yaml), &root, e), CSPH_OK);
  csk_params_env env = {a, e, NULL, NULL, NULL, NULL};
  memset(c, 0, sizeof *c);
  return csk_params_fill(&env, "ep", "test/list", list_table, csk_ymap_get(root, "ep"), NULL, c);
}

START_TEST(list_of_tables) {
  csk_arena a = {0};
  csk_err e;
  list_cfg c;
  ck_assert_int_eq(csk_params_check_table(list_table, sizeof c, "test/list", &e), CSPH_OK);
  ck_assert_int_eq(fill_list("ep:\n  regions:\n    - {centre: [1 mm, 0, 0]}\n"
                             "    - {centre: [0, 2 mm, 0], radius: 3 mm}\n",
                             &c, &a, &e),
                   CSPH_OK);
  ck_assert_int_eq(c.regions.n, 2);
  const region *r = c.regions.items;
  ck_assert_double_eq_tol(r[0].centre[0], 1e-3, 1e-18);
  ck_assert_double_eq_tol(r[0].radius, 1e-3, 1e-18); /* the item's default */
  ck_assert_double_eq_tol(r[1].radius, 3e-3, 1e-18);
  ck_assert_int_eq(fill_list("ep: {}\n", &c, &a, &e), CSPH_OK); /* default: empty */
  ck_assert_int_eq(c.regions.n, 0);
  ck_assert_int_eq(
      fill_list("ep:\n  regions:\n    - {centre: [0, 0, 0]}\n    - {radius: 2 m}\n", &c, &a, &e),
      CSPH_ERR_INPUT);
  ck_assert_msg(strstr(e.msg, "l.yaml:4:16: ep.regions[1].radius: 2 m is out of range") &&
                    strstr(e.msg, "ep.regions[1].centre: missing required value"),
                "%s", e.msg);
  ck_assert_int_eq(fill_list("ep:\n  regions: {centre: [0, 0, 0]}\n", &c, &a, &e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(e.msg, "expected a list of mappings"));
  csk_arena_free(&a);
}
END_TEST

static Suite *yaml_suite(void) {
  Suite *s = suite_create("yaml");
  TCase *tc = tcase_create("tree");
  tcase_add_test(tc, marks_are_one_based);
  tcase_add_test(tc, duplicate_key);
  tcase_add_test(tc, syntax_error_position);
  tcase_add_test(tc, override_paths);
  tcase_add_test(tc, override_list_items);
  suite_add_tcase(s, tc);
  return s;
}

static Suite *params_suite(void) {
  Suite *s = suite_create("params");
  TCase *tc = tcase_create("validation");
  tcase_add_test(tc, values_and_defaults);
  tcase_add_test(tc, unknown_key_suggests);
  tcase_add_test(tc, wrong_type);
  tcase_add_test(tc, out_of_range);
  tcase_add_test(tc, missing_required);
  tcase_add_test(tc, wrong_unit_dimension);
  tcase_add_test(tc, choice_suggests);
  tcase_add_test(tc, vec3_mixed_units);
  tcase_add_test(tc, every_problem_reported);
  tcase_add_test(tc, table_checks);
  tcase_add_test(tc, list_of_tables);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(yaml_suite(), params_suite(), NULL); }
