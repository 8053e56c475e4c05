/* The base module: error records, arena, growable strings, JSON, names and suggestions,
   files. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/base.h"
#include "testutil.h"

START_TEST(errors_accumulate) {
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_err_set(&e, CSPH_ERR_INPUT, "first %d", 1), CSPH_ERR_INPUT);
  ck_assert_int_eq(csk_err_set(&e, CSPH_ERR_IO, "second"), CSPH_ERR_IO);
  ck_assert_int_eq(e.code, CSPH_ERR_INPUT); /* the first one's status is kept */
  ck_assert_int_eq(e.count, 2);
  ck_assert_str_eq(e.msg, "first 1\nsecond");
  csk_err_context(&e, "  at here");
  ck_assert_str_eq(e.msg, "first 1\nsecond\n  at here");
  char big[20000];
  memset(big, 'x', sizeof big - 1);
  big[sizeof big - 1] = '\0';
  csk_err_set(&e, CSPH_ERR_INPUT, "%s", big); /* truncated, never overflows */
  ck_assert_uint_lt(strlen(e.msg), sizeof e.msg);
}
END_TEST

START_TEST(arena_and_aligned) {
  csk_arena a = {0};
  char *s = csk_arena_strdup(&a, "hello");
  ck_assert_str_eq(s, "hello");
  ck_assert_str_eq(csk_arena_printf(&a, "%s-%d", s, 7), "hello-7");
  for (int k = 0; k < 1000; k++) {
    unsigned char *p = csk_arena_alloc(&a, (size_t)(k * 37 % 5000 + 1));
    ck_assert_ptr_nonnull(p);
    ck_assert_int_eq((uintptr_t)p % 16, 0);
    ck_assert_int_eq(p[0], 0);
  }
  ck_assert_ptr_nonnull(csk_arena_alloc(&a, 1 << 20)); /* larger than a block */
  csk_arena_free(&a);
  ck_assert_ptr_null(a.head);
  double *d = csk_aligned_calloc(1000, sizeof *d);
  ck_assert_int_eq((uintptr_t)d % 64, 0);
  ck_assert_double_eq(d[999], 0);
  csk_aligned_free(d);
  ck_assert_ptr_null(csk_aligned_calloc(SIZE_MAX / 2, 4)); /* overflow refused */
}
END_TEST

START_TEST(strings_and_json) {
  csk_buf b;
  csk_buf_init(&b);
  ck_assert_str_eq(csk_buf_str(&b), "");
  csk_json_string(&b, "a\"b\\c\n\t\x01");
  ck_assert_str_eq(csk_buf_str(&b), "\"a\\\"b\\\\c\\n\\t\\u0001\"");
  csk_buf_free(&b);
  const double values[] = {0.1, 1.0 / 3.0, 1e-300, -2.5e17, 4541};
  for (size_t k = 0; k < sizeof values / sizeof values[0]; k++) {
    csk_buf_init(&b);
    csk_json_number(&b, values[k]);
    ck_assert_double_eq(strtod(csk_buf_str(&b), NULL), values[k]); /* round trip */
    csk_buf_free(&b);
  }
  csk_buf_init(&b);
  csk_json_number(&b, NAN);
  csk_json_number(&b, INFINITY);
  ck_assert_str_eq(csk_buf_str(&b), "nullnull");
  for (int k = 0; k < 10000; k++) csk_buf_printf(&b, "%d,", k);
  ck_assert_uint_gt(b.len, 40000);
  csk_buf_free(&b);
  char t[48];
  csk_fmt_seconds(t, sizeof t, 1.5e-3);
  ck_assert_str_eq(t, "1.5 ms");
  csk_fmt_seconds(t, sizeof t, 2.0);
  ck_assert_str_eq(t, "2 s");
  csk_fmt_seconds(t, sizeof t, 3e-8);
  ck_assert_str_eq(t, "30 ns");
}
END_TEST

START_TEST(names_and_suggestions) {
  ck_assert(csk_valid_name("endo"));
  ck_assert(csk_valid_name("area.x0-b_2"));
  ck_assert(!csk_valid_name(""));
  ck_assert(!csk_valid_name(".hidden"));
  ck_assert(!csk_valid_name("a/b"));
  ck_assert(!csk_valid_name("a b"));
  ck_assert_uint_eq(csk_edit_distance("spacing", "spacng"), 1);
  ck_assert_uint_eq(csk_edit_distance("lenght", "length"), 1); /* a transposition */
  const char *c[] = {"resolution", "fill", "seed"};
  ck_assert_str_eq(csk_suggest("resolutin", c, 3), "resolution");
  ck_assert_ptr_null(csk_suggest("zzzzzz", c, 3));
}
END_TEST

START_TEST(files) {
  csk_err e;
  csk_err_clear(&e);
  char dir[512], path[600];
  snprintf(dir, sizeof dir, "%s/a/b/c", tu_tmpdir());
  ck_assert_int_eq(csk_mkdir_p(dir, &e), CSPH_OK);
  ck_assert_int_eq(csk_mkdir_p(dir, &e), CSPH_OK); /* already there */
  snprintf(path, sizeof path, "%s/f.txt", dir);
  ck_assert_int_eq(csk_write_file_atomic(path, "abc", 3, &e), CSPH_OK);
  size_t n;
  char *text = csk_read_file(path, &n, &e);
  ck_assert_str_eq(text, "abc");
  ck_assert_uint_eq(n, 3);
  free(text);
  ck_assert_int_eq(csk_mkdir_p(path, &e), CSPH_ERR_IO); /* a file, not a folder */
  ck_assert_ptr_null(csk_read_file("/nonexistent/x", &n, &e));
  ck_assert_ptr_nonnull(strstr(e.msg, "/nonexistent/x: cannot open"));
}
END_TEST

static Suite *base_suite(void) {
  Suite *s = suite_create("base");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, errors_accumulate);
  tcase_add_test(tc, arena_and_aligned);
  tcase_add_test(tc, strings_and_json);
  tcase_add_test(tc, names_and_suggestions);
  tcase_add_test(tc, files);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(base_suite(), NULL); }
