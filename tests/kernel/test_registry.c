/* The registry: declarations, provider resolution, on-demand fields, allocation, sets. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "registry/registry.h"
#include "testutil.h"

typedef struct fx {
  csk_arena a;
  csk_reg r;
  csk_err e;
} fx;

static void setup(fx *f) {
  memset(f, 0, sizeof *f);
  csk_err_clear(&f->e);
  csk_reg_init(&f->r, &f->a);
}

static void teardown(fx *f) {
  csk_reg_free(&f->r);
  csk_arena_free(&f->a);
}

static int owner_a, owner_b, owner_c;
static const csph_field_spec geo[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m"},
    {"t", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, NULL, CSPH_FF_OPTIONAL},
    {NULL}};
static const csph_field_spec needs_t[] = {{"t", CSPH_SCALAR, CSPH_PER_PARTICLE}, {NULL}};
static const csph_field_spec needs_x[] = {{"X", CSPH_VEC3, CSPH_PER_PARTICLE}, {NULL}};
static const csph_field_spec gives_t[] = {{"t", CSPH_SCALAR, CSPH_PER_PARTICLE}, {NULL}};
static const csph_field_spec needs_p[] = {{"pressure", CSPH_SCALAR, CSPH_GLOBAL}, {NULL}};
static const csph_field_spec x_as_scalar[] = {{"X", CSPH_SCALAR, CSPH_PER_PARTICLE}, {NULL}};
static const csph_field_spec maybe_p[] = {
    {"pressure", CSPH_SCALAR, CSPH_GLOBAL, NULL, NULL, CSPH_FF_OPTIONAL}, {NULL}};

static const csph_field_spec wants_t[] = {
    {"t", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, NULL, CSPH_FF_OPTIONAL | CSPH_FF_WANTED}, {NULL}};
static const csph_field_spec maybe_t[] = {
    {"t", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, NULL, CSPH_FF_OPTIONAL}, {NULL}};

static void hint(void *user, const char *field, csk_buf *out) {
  (void)user;
  if (strcmp(field, "pressure") == 0) csk_buf_puts(out, "circulation/windkessel");
}

START_TEST(regular_provider_allocated) {
  fx f;
  setup(&f);
  ck_assert_int_eq(csk_reg_declare(&f.r, &owner_a, "geo", geo, 1, &f.e), CSPH_OK);
  ck_assert_int_eq(csk_reg_declare(&f.r, &owner_b, "user", needs_x, 0, &f.e), CSPH_OK);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert_int_eq(csk_reg_add_particles(&f.r, 100, &f.e), CSPH_OK);
  ck_assert_int_eq(csk_reg_allocate(&f.r, &f.e), CSPH_OK);
  csk_field *X = csk_reg_find(&f.r, "X"), *t = csk_reg_find(&f.r, "t");
  ck_assert(X->allocated && X->data != NULL);
  ck_assert_int_eq((uintptr_t)X->data % 64, 0);
  ck_assert_ptr_eq(X->provider->owner, &owner_a);
  ck_assert(!t->allocated && t->data == NULL); /* on demand, nobody asked */
  ck_assert_uint_eq(f.r.field_bytes, 100 * (24 + 8));
  ck_assert_int_eq(f.r.gid[99], 99);
  teardown(&f);
}
END_TEST

START_TEST(on_demand_field_allocated_when_required) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geo", geo, 1, &f.e);
  csk_reg_declare(&f.r, &owner_b, "fibres", needs_t, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(csk_reg_find(&f.r, "t")->allocated);
  teardown(&f);
}
END_TEST

START_TEST(on_demand_yields_to_regular) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geo", geo, 1, &f.e);
  csk_reg_declare(&f.r, &owner_b, "rule", gives_t, 1, &f.e);
  csk_reg_declare(&f.r, &owner_c, "fibres", needs_t, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert_ptr_eq(csk_reg_find(&f.r, "t")->provider->owner, &owner_b);
  teardown(&f);
}
END_TEST

START_TEST(missing_provider_names_who_would) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "mech (mech/tlsph)", needs_p, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(f.e.msg, "plug-in mech (mech/tlsph) requires field 'pressure'; no loaded "
                                "plug-in provides it; circulation/windkessel would"),
                "%s", f.e.msg);
  teardown(&f);
}
END_TEST

START_TEST(optional_requirement_may_stay_missing) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "probe", maybe_p, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(!csk_reg_find(&f.r, "pressure")->allocated);
  teardown(&f);
}
END_TEST

/* An optional requirement asks an on-demand provider for nothing; a wanted one does, and
   stays missing without error where nobody can provide it. */
START_TEST(wanted_requirement_asks_on_demand_provider) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geo", geo, 1, &f.e);
  csk_reg_declare(&f.r, &owner_b, "ep", maybe_t, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(!csk_reg_find(&f.r, "t")->allocated);
  teardown(&f);
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geo", geo, 1, &f.e);
  csk_reg_declare(&f.r, &owner_b, "ep", wants_t, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(csk_reg_find(&f.r, "t")->allocated);
  teardown(&f);
  setup(&f);
  csk_reg_declare(&f.r, &owner_b, "ep", wants_t, 0, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(!csk_reg_find(&f.r, "t")->allocated);
  teardown(&f);
}
END_TEST

START_TEST(two_providers_conflict) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geometry", geo, 1, &f.e);
  csk_reg_declare(&f.r, &owner_b, "second", geo, 1, &f.e);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "field 'X' is provided by both geometry and second"));
  teardown(&f);
}
END_TEST

START_TEST(type_conflict) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geometry", geo, 1, &f.e);
  ck_assert_int_eq(csk_reg_declare(&f.r, &owner_b, "odd", x_as_scalar, 0, &f.e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "geometry declares it vec3 per particle, but odd declares "
                                        "it scalar per particle"));
  teardown(&f);
}
END_TEST

START_TEST(demand_unknown_suggests) {
  fx f;
  setup(&f);
  csk_reg_declare(&f.r, &owner_a, "geometry", geo, 1, &f.e);
  ck_assert_int_eq(csk_reg_demand(&f.r, "x", "output.fields", &f.e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(f.e.msg, "did you mean 'X'?"));
  ck_assert_int_eq(csk_reg_demand(&f.r, "t", "output.fields", &f.e), CSPH_OK);
  ck_assert_int_eq(csk_reg_resolve(&f.r, hint, NULL, &f.e), CSPH_OK);
  ck_assert(csk_reg_find(&f.r, "t")->allocated);
  teardown(&f);
}
END_TEST

START_TEST(sets_sorted_with_surface_data) {
  fx f;
  setup(&f);
  csk_reg_add_particles(&f.r, 10, &f.e);
  csk_reg_allocate(&f.r, &f.e);
  csph_index idx[3] = {7, 2, 5};
  double normal[9] = {7, 0, 0, 2, 0, 0, 5, 0, 0}, area[3] = {0.7, 0.2, 0.5};
  ck_assert_int_eq(csk_reg_set_define(&f.r, "geo", "endo", 3, idx, normal, area, &f.e), CSPH_OK);
  csk_pset *s = csk_reg_set_find(&f.r, "endo");
  ck_assert_int_eq(s->index[0], 2);
  ck_assert_int_eq(s->index[2], 7);
  ck_assert_double_eq(s->normal[3 * 1], 5);
  ck_assert_double_eq(s->area[2], 0.7);
  ck_assert_int_eq(csk_reg_set_define(&f.r, "other", "endo", 1, idx, NULL, NULL, &f.e),
                   CSPH_ERR_INPUT);
  csph_index dup[2] = {1, 1}, out[1] = {10};
  ck_assert_int_eq(csk_reg_set_define(&f.r, "geo", "dup", 2, dup, NULL, NULL, &f.e),
                   CSPH_ERR_INPUT);
  ck_assert_int_eq(csk_reg_set_define(&f.r, "geo", "out", 1, out, NULL, NULL, &f.e),
                   CSPH_ERR_INPUT);
  teardown(&f);
}
END_TEST

static Suite *registry_suite(void) {
  Suite *s = suite_create("registry");
  TCase *tc = tcase_create("fields");
  tcase_add_test(tc, regular_provider_allocated);
  tcase_add_test(tc, on_demand_field_allocated_when_required);
  tcase_add_test(tc, on_demand_yields_to_regular);
  tcase_add_test(tc, missing_provider_names_who_would);
  tcase_add_test(tc, optional_requirement_may_stay_missing);
  tcase_add_test(tc, wanted_requirement_asks_on_demand_provider);
  tcase_add_test(tc, two_providers_conflict);
  tcase_add_test(tc, type_conflict);
  tcase_add_test(tc, demand_unknown_suggests);
  tcase_add_test(tc, sets_sorted_with_surface_data);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(registry_suite(), NULL); }
