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

/* The string value of "key": "..." within [from, end), into out. */
static void json_string(const char *from, const char *end, const char *key, char *out,
                        size_t size) {
  char pattern[80];
  snprintf(pattern, sizeof pattern, "\"%s\": \"", key);
  const char *v = strstr(from, pattern);
  ck_assert_msg(v && v < end, "no %s in %.*s", key, (int)(end - from), from);
  v += strlen(pattern);
  size_t n = strcspn(v, "\"");
  snprintf(out, size, "%.*s", (int)(n < size ? n : size - 1), v);
}

tu_step tu_smallest_step(const tu_run *r) {
  char *js = tu_read(tu_join(r->out, "summary.json"));
  ck_assert_ptr_nonnull(js);
  const char *small = strstr(js, "\"smallest_step\": {"), *end = small ? strchr(small, '}') : NULL;
  ck_assert_msg(small && end, "no smallest_step in %s", js);
  tu_step st = {0};
  const char *dt = strstr(small, "\"dt\": ");
  ck_assert_msg(dt && dt < end, "no dt in the smallest_step of %s", js);
  st.dt = strtod(dt + strlen("\"dt\": "), NULL);
  json_string(small, end, "instance", st.instance, sizeof st.instance);
  json_string(small, end, "term", st.term, sizeof st.term);
  free(js);
  return st;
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

tu_series tu_series_read(const char *out, const char *name) {
  char *csv = tu_read(tu_join(out, "series.csv"));
  ck_assert_msg(csv != NULL, "no series.csv in %s", out);
  tu_series s = {0, NULL, NULL};
  char *save = NULL, *line = strtok_r(csv, "\n", &save);
  int col = -1, k = 0;
  for (char *p = line; p; k++) {
    char *comma = strchr(p, ',');
    size_t len = comma ? (size_t)(comma - p) : strlen(p);
    if (len == strlen(name) && strncmp(p, name, len) == 0) col = k;
    p = comma ? comma + 1 : NULL;
  }
  ck_assert_msg(col > 0, "no column %s in series.csv", name);
  int cap = 1024;
  s.t = malloc(sizeof *s.t * (size_t)cap);
  s.v = malloc(sizeof *s.v * (size_t)cap);
  ck_assert(s.t && s.v);
  while ((line = strtok_r(NULL, "\n", &save)) != NULL) {
    if (s.n == cap) {
      cap *= 2;
      s.t = realloc(s.t, sizeof *s.t * (size_t)cap);
      s.v = realloc(s.v, sizeof *s.v * (size_t)cap);
      ck_assert(s.t && s.v);
    }
    char *p = line;
    s.t[s.n] = strtod(p, NULL);
    for (k = 0; k < col && p; k++) {
      p = strchr(p, ',');
      if (p) p++;
    }
    ck_assert_msg(p != NULL, "a short row in series.csv");
    s.v[s.n++] = strtod(p, NULL);
  }
  free(csv);
  return s;
}

void tu_series_free(tu_series *s) {
  free(s->t);
  free(s->v);
  s->t = s->v = NULL;
  s->n = 0;
}

double tu_series_at(const tu_series *s, double t) {
  if (s->n == 0) return NAN;
  if (t <= s->t[0]) return s->v[0];
  for (int i = 1; i < s->n; i++)
    if (s->t[i] >= t) {
      double w = (t - s->t[i - 1]) / (s->t[i] - s->t[i - 1]);
      return s->v[i - 1] + w * (s->v[i] - s->v[i - 1]);
    }
  return s->v[s->n - 1];
}
