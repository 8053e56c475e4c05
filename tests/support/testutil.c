/* Test helpers; see testutil.h. */
#define _POSIX_C_SOURCE 200809L
#include "testutil.h"

#include <math.h>

#include "session/session.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[256];

const char *tu_tmpdir(void) {
  if (dir[0] == '\0') {
    const char *base = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/csph-test-XXXXXX", base && *base ? base : "/tmp");
    if (mkdtemp(dir) == NULL) ck_abort_msg("mkdtemp failed");
  }
  return dir;
}

const char *tu_write(const char *name, const char *text) {
  static char paths[8][512];
  static int next;
  char *p = paths[next++ % 8];
  snprintf(p, 512, "%s/%s", tu_tmpdir(), name);
  FILE *f = fopen(p, "w");
  ck_assert_ptr_nonnull(f);
  fputs(text, f);
  fclose(f);
  return p;
}

const char *tu_join(const char *folder, const char *name) {
  static char buf[4096];
  snprintf(buf, sizeof buf, "%s/%s", folder, name);
  return buf;
}

char *tu_read(const char *path) {
  FILE *f = fopen(path, "rb");
  if (f == NULL) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *buf = malloc((size_t)n + 1);
  if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  if (buf) buf[n] = '\0';
  fclose(f);
  return buf;
}

tu_run tu_scene(const char *yaml, const char *const *overrides, int run) {
  static int counter;
  tu_run r = {NULL, CSPH_OK, "ok", NULL};
  char name[64], out[512];
  snprintf(name, sizeof name, "scene%d.yaml", counter);
  snprintf(out, sizeof out, "%s/out%d", tu_tmpdir(), counter);
  counter++;
  const char *path = tu_write(name, yaml);
  ck_assert_int_eq(csph_session_create(&r.s), CSPH_OK);
  csph_session_set_quiet(r.s, 1);
  /* The test and built-in plug-ins, also when the test runs outside ctest. */
  csph_session_add_plugin_dir(r.s, CSPH_TEST_PLUGIN_DIR);
  csph_session_add_plugin_dir(r.s, CSPH_BUILD_PLUGIN_DIR);
  csph_session_set_output_dir(r.s, out);
  r.out = strdup(out);
  for (const char *const *o = overrides; o && *o; o++)
    ck_assert_int_eq(csph_session_add_override(r.s, *o), CSPH_OK);
  r.status = csph_session_load(r.s, path);
  if (r.status != CSPH_OK) {
    r.stage = "load";
    return r;
  }
  r.status = csph_session_prepare(r.s);
  if (r.status != CSPH_OK) {
    r.stage = "prepare";
    return r;
  }
  if (run) {
    r.status = csph_session_run(r.s);
    if (r.status != CSPH_OK) r.stage = "run";
  }
  return r;
}

void tu_done(tu_run *r) {
  csph_session_destroy(&r->s);
  free((void *)r->out);
  r->out = NULL;
}

double tu_metric(csph_session *s, const char *name) {
  for (int i = 0; i < s->n_metrics; i++)
    if (strcmp(s->metrics[i].name, name) == 0) return s->metrics[i].value;
  ck_abort_msg("no metric %s", name);
  return NAN;
}

const double *tu_field(csph_session *s, const char *name) {
  csk_field *f = csk_reg_find(&s->reg, name);
  ck_assert_msg(f && f->data, "no allocated field %s", name);
  return f->data;
}

int tu_main(Suite *first, ...) {
  SRunner *sr = srunner_create(first);
  va_list ap;
  va_start(ap, first);
  for (Suite *s = va_arg(ap, Suite *); s; s = va_arg(ap, Suite *)) srunner_add_suite(sr, s);
  va_end(ap);
  srunner_run_all(sr, CK_NORMAL);
  int failed = srunner_ntests_failed(sr);
  srunner_free(sr);
  return failed == 0 ? 0 : 1;
}
