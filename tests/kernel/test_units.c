/* Units: parsing, conversion to SI, dimension errors. */
#include <math.h>
#include <string.h>

#include "testutil.h"
#include "units/units.h"

static double conv(const char *text, const char *unit) {
  double v = NAN;
  char why[256];
  ck_assert_msg(csk_value_parse(text, unit, &v, why, sizeof why) == 0, "'%s' in %s: %s", text,
                unit ? unit : "1", why);
  return v;
}

static void rel(double got, double want) {
  ck_assert_msg(fabs(got - want) <= 1e-12 * fabs(want), "got %.17g, want %.17g", got, want);
}

START_TEST(issue_examples) {
  rel(conv("15 kPa", "Pa"), 15e3);
  rel(conv("0.3 ms", "s"), 3e-4);
  rel(conv("80 mmHg", "Pa"), 80 * 133.322387415);
  rel(conv("1 mm", "m"), 1e-3);
  rel(conv("0.5 mL", "m^3"), 0.5e-6);
}
END_TEST

START_TEST(compound_units) {
  rel(conv("1e-4 m^2/s", "m^2/s"), 1e-4);
  rel(conv("1 cm^2/s", "m^2/s"), 1e-4);
  rel(conv("310 MPa*s/m^3", "Pa*s/m^3"), 310e6);
  rel(conv("6e-7 m^3/(Pa s)", "m^3/(Pa*s)"), 6e-7);
  rel(conv("75 bpm", "1/s"), 1.25);
  rel(conv("2 Hz", "s^-1"), 2);
  rel(conv("1 g/cm^3", "kg/m^3"), 1000);
  rel(conv("60 deg", "rad"), TU_PI / 3);
  rel(conv("50 %", NULL), 0.5);
  rel(conv("1 min", "s"), 60);
  rel(conv("10 cmH2O", "Pa"), 980.665);
  rel(conv("3 kg m^-1 s^-2", "Pa"), 3);
  rel(conv("20 mV", "V"), 0.02);
  rel(conv("2um", "m"), 2e-6);
}
END_TEST

START_TEST(bare_number_is_si) {
  rel(conv("0.001", "m"), 1e-3);
  rel(conv("  7.5e3 ", "Pa"), 7.5e3);
}
END_TEST

START_TEST(wrong_dimension) {
  double v;
  char why[256];
  ck_assert_int_ne(csk_value_parse("15 kPa", "m", &v, why, sizeof why), 0);
  ck_assert_msg(strstr(why, "pressure") && strstr(why, "length"), "%s", why);
  ck_assert_int_ne(csk_value_parse("1 mm", NULL, &v, why, sizeof why), 0);
}
END_TEST

START_TEST(bad_text) {
  double v;
  char why[256];
  ck_assert_int_ne(csk_value_parse("abc", "m", &v, why, sizeof why), 0);
  ck_assert_ptr_nonnull(strstr(why, "expected a number"));
  ck_assert_int_ne(csk_value_parse("1 furlong", "m", &v, why, sizeof why), 0);
  ck_assert_ptr_nonnull(strstr(why, "unknown unit 'furlong'"));
  ck_assert_int_ne(csk_value_parse("1 m2", "m^2", &v, why, sizeof why), 0);
  ck_assert_ptr_nonnull(strstr(why, "m^2"));
  ck_assert_int_ne(csk_value_parse("nan", NULL, &v, why, sizeof why), 0);
  ck_assert_int_ne(csk_value_parse("1 (m", "m", &v, why, sizeof why), 0);
}
END_TEST

START_TEST(dimension_names) {
  csk_quantity q;
  char why[128], txt[64];
  ck_assert_int_eq(csk_unit_parse("Pa*s/m^3", &q, why, sizeof why), 0);
  ck_assert_str_eq(csk_dim_name(q.dim), "hydraulic resistance");
  csk_dim_format(q.dim, txt, sizeof txt);
  ck_assert_str_eq(txt, "kg m^-4 s^-1");
}
END_TEST

static Suite *units_suite(void) {
  Suite *s = suite_create("units");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, issue_examples);
  tcase_add_test(tc, compound_units);
  tcase_add_test(tc, bare_number_is_si);
  tcase_add_test(tc, wrong_dimension);
  tcase_add_test(tc, bad_text);
  tcase_add_test(tc, dimension_names);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(units_suite(), NULL); }
