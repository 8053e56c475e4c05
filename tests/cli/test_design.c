/* The sweep's designs of experiments (kernel/cli/design.c): the full factorial's order, the
   fractional designs' balance and orthogonality, the Latin hypercube's strata, and the errors
   a bad design file gets. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../kernel/cli/design.h"
#include "testutil.h"

static design load(const char *yaml) {
  design d;
  char err[1024];
  int rc = design_load(tu_write("design.yaml", yaml), &d, err, sizeof err);
  ck_assert_msg(rc == 0, "%s", err);
  return d;
}

static void load_fails(const char *yaml, const char *needle) {
  design d;
  char err[1024];
  int rc = design_load(tu_write("bad.yaml", yaml), &d, err, sizeof err);
  ck_assert_msg(rc != 0, "accepted: %s", yaml);
  ck_assert_msg(strstr(err, needle) != NULL, "expected '%s' in: %s", needle, err);
  ck_assert_msg(strstr(err, "bad.yaml:") != NULL, "no file in: %s", err);
  design_free(&d);
}

/* `scene:` names the design's scene, relative to the design's folder. */
START_TEST(design_scene) {
  design d = load("design: full\nscene: ../lv.yaml\nfactors: [{key: a.b, levels: [1, 2]}]\n");
  const char *path = tu_join(tu_tmpdir(), "../lv.yaml");
  ck_assert_str_eq(d.scene, path);
  design_free(&d);
  load_fails("design: full\nscene: [a]\nfactors: [{key: a.b, levels: [1, 2]}]\n",
             "`scene:` is the path of a scene file");
}
END_TEST

START_TEST(full_factorial) {
  design d = load("design: full\n"
                  "factors:\n"
                  "  - {key: wk.R_p, levels: [1e7, 2e7, 3e7]}\n"
                  "  - {key: sarcomere.sigma0, levels: [300 kPa, 600 kPa]}\n"
                  "set: [output.every=1s]\n");
  ck_assert_int_eq(d.n_runs, 6);
  char v[64];
  /* the first factor changes fastest */
  ck_assert_str_eq(design_value_text(&d, 0, 0, v, sizeof v), "1e7");
  ck_assert_str_eq(design_value_text(&d, 1, 0, v, sizeof v), "2e7");
  ck_assert_str_eq(design_value_text(&d, 3, 0, v, sizeof v), "1e7");
  ck_assert_str_eq(design_value_text(&d, 3, 1, v, sizeof v), "600 kPa");
  ck_assert_double_eq(design_coded(&d, 2, 0), 2); /* three levels: the index */
  ck_assert_double_eq(design_coded(&d, 4, 1), 1); /* two levels: -1 / +1 */
  ck_assert_double_eq(design_coded(&d, 0, 1), -1);
  ck_assert_int_eq(d.n_sets, 1);
  ck_assert_ptr_null(d.scene); /* no scene: of its own */
  int seen[3][2] = {{0}};
  for (int r = 0; r < 6; r++) seen[d.level[2 * r]][d.level[2 * r + 1]]++;
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 2; b++) ck_assert_int_eq(seen[a][b], 1);
  design_free(&d);
}
END_TEST

/* 2^(7-4) with generators D = AB, E = AC, F = BC, G = ABC: 8 runs; every column balanced,
   every pair of columns orthogonal (resolution III: mains clear of each other). And the
   thesis' 2^(13-6) = 128 runs, checked the same way. */
static void check_orthogonal(const design *d) {
  int k = d->n_factors, n = d->n_runs;
  for (int f = 0; f < k; f++) {
    double sum = 0;
    for (int r = 0; r < n; r++) sum += design_coded(d, r, f);
    ck_assert_double_eq(sum, 0);
    for (int g = f + 1; g < k; g++) {
      double dot = 0;
      for (int r = 0; r < n; r++) dot += design_coded(d, r, f) * design_coded(d, r, g);
      ck_assert_msg(dot == 0, "columns %c and %c are not orthogonal", 'A' + f, 'A' + g);
    }
  }
}

START_TEST(fractional_orthogonal) {
  char yaml[4096] = "design: fractional\nfactors:\n";
  for (int f = 0; f < 7; f++)
    snprintf(yaml + strlen(yaml), sizeof yaml - strlen(yaml), "  - {key: s.p%d, levels: [1, 2]}\n",
             f);
  strcat(yaml, "generators: [D = AB, E = AC, F = BC, G = ABC]\n");
  design d = load(yaml);
  ck_assert_int_eq(d.n_runs, 8);
  check_orthogonal(&d);
  for (int r = 0; r < 8; r++) /* G is the product of A, B and C */
    ck_assert_double_eq(design_coded(&d, r, 6),
                        design_coded(&d, r, 0) * design_coded(&d, r, 1) * design_coded(&d, r, 2));
  design_free(&d);

  char big[8192] = "design: fractional\nfactors:\n";
  for (int f = 0; f < 13; f++)
    snprintf(big + strlen(big), sizeof big - strlen(big), "  - {key: s.q%d, levels: [lo, hi]}\n",
             f);
  /* base A..G (2^7 = 128 runs); H..M generated so that the defining relation has no word
     shorter than four letters (resolution IV, the most 13 factors allow in 128 runs) */
  strcat(big, "generators: [H = ABCDF, I = CDE, J = BDEG, K = BCD, L = CDG, M = ABEG]\n");
  d = load(big);
  ck_assert_int_eq(d.n_runs, 128);
  check_orthogonal(&d);
  /* and every two-factor interaction column orthogonal to every main effect (resolution IV
     or more: no word of three letters) */
  for (int a = 0; a < 13; a++)
    for (int b = a + 1; b < 13; b++)
      for (int c = 0; c < 13; c++) {
        if (c == a || c == b) continue;
        double dot = 0;
        for (int r = 0; r < 128; r++)
          dot += design_coded(&d, r, a) * design_coded(&d, r, b) * design_coded(&d, r, c);
        ck_assert_msg(dot == 0, "%c%c aliases %c", 'A' + a, 'A' + b, 'A' + c);
      }
  design_free(&d);
}
END_TEST

START_TEST(latin_hypercube) {
  design d = load("design: lhs\nruns: 20\nseed: 7\nfactors:\n"
                  "  - {key: wk.R_p, range: [1e7, 1e8], scale: log}\n"
                  "  - {key: sarcomere.sigma0, range: [3e5, 6e5]}\n");
  ck_assert_int_eq(d.n_runs, 20);
  for (int f = 0; f < 2; f++) { /* one point in each of the 20 strata */
    int hit[20] = {0};
    for (int r = 0; r < 20; r++) {
      double v = design_coded(&d, r, f), u;
      if (f == 0) {
        u = (log(v) - log(1e7)) / (log(1e8) - log(1e7));
      } else {
        u = (v - 3e5) / 3e5;
      }
      ck_assert(u >= 0 && u < 1);
      hit[(int)(u * 20)]++;
    }
    for (int q = 0; q < 20; q++) ck_assert_int_eq(hit[q], 1);
  }
  design e = load("design: lhs\nruns: 20\nseed: 7\nfactors:\n"
                  "  - {key: wk.R_p, range: [1e7, 1e8], scale: log}\n"
                  "  - {key: sarcomere.sigma0, range: [3e5, 6e5]}\n");
  for (int q = 0; q < 40; q++) ck_assert_double_eq(d.value[q], e.value[q]); /* reproducible */
  design_free(&d);
  design_free(&e);
}
END_TEST

START_TEST(bad_designs) {
  load_fails("design: halton\nfactors: [{key: a.b, levels: [1, 2]}]\n", "full, fractional or lhs");
  load_fails("design: full\nfactors: [{key: ab, levels: [1, 2]}]\n", "SECTION.PARAM");
  load_fails("design: full\nfactors: [{key: a.b, levels: [1]}]\n", "at least two levels");
  load_fails("design: full\nfactors: [{key: a.b, level: [1, 2]}]\n", "unknown key 'level'");
  load_fails("design: fractional\nfactors:\n  - {key: a.b, levels: [1, 2]}\n"
             "  - {key: a.c, levels: [1, 2]}\n  - {key: a.d, levels: [1, 2, 3]}\n",
             "exactly two levels");
  load_fails("design: fractional\nfactors:\n  - {key: a.b, levels: [1, 2]}\n"
             "  - {key: a.c, levels: [1, 2]}\n  - {key: a.d, levels: [1, 2]}\n"
             "generators: [C = AX]\n",
             "not a base factor");
  load_fails("design: fractional\nfactors:\n  - {key: a.b, levels: [1, 2]}\n"
             "  - {key: a.c, levels: [1, 2]}\n  - {key: a.d, levels: [1, 2]}\n"
             "generators: [C = A]\n",
             "at least two base factors");
  /* found by tests/fuzz/fuzz_design: an empty generator (`[ &ge]`, an anchor of nothing) was
     read past its end */
  const char *three = "design: fractional\nfactors:\n  - {key: a.b, levels: [1, 2]}\n"
                      "  - {key: a.c, levels: [1, 2]}\n  - {key: a.d, levels: [1, 2]}\n";
  const char *empty[] = {"generators: [ &ge]\n", "generators: ['']\n", "generators: ['  ']\n"};
  for (int k = 0; k < 3; k++) {
    char text[512];
    snprintf(text, sizeof text, "%s%s", three, empty[k]);
    load_fails(text, "write 'LETTER = LETTERS'");
  }
  load_fails("design: lhs\nruns: 10\nfactors: [{key: a.b, range: [2, 1]}]\n", "high must exceed");
  load_fails("design: lhs\nfactors: [{key: a.b, range: [1, 2]}]\n", "runs");
  /* found by tests/fuzz/fuzz_design: a seed past 2^64 overflowed its conversion */
  load_fails("design: lhs\nruns: 3\nseed: 4e92\nfactors: [{key: a.b, range: [1, 2]}]\n",
             "seed is an integer from 0 to 2^53");
  load_fails("design: lhs\nruns: 3\nseed: -1\nfactors: [{key: a.b, range: [1, 2]}]\n",
             "seed is an integer");
  load_fails("design: full\nfactors: [{key: a.b, levels: [1, 2]}]\nset: [nothing]\n",
             "SECTION.PARAM=VALUE");
  load_fails("design: full\nfactors: [{key: a.b, levels: [1, 2]\n", "YAML syntax error");
  /* the place of the offending node: line 4, column 5 */
  load_fails("design: full\nfactors:\n  - {key: a.b, levels: [1, 2]}\n  - {key: a.b, levels: "
             "[1, 2]}\n",
             "bad.yaml:4:5: factor 'a.b' is listed twice");
}
END_TEST

int main(void) {
  Suite *s = suite_create("design");
  TCase *t = tcase_create("design");
  tcase_add_test(t, full_factorial);
  tcase_add_test(t, design_scene);
  tcase_add_test(t, fractional_orthogonal);
  tcase_add_test(t, latin_hypercube);
  tcase_add_test(t, bad_designs);
  suite_add_tcase(s, t);
  return tu_main(s, NULL);
}
