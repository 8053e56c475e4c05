/* Helpers shared by the test suites: temporary folders and scenes, running a scene
   through the session API, reading small text files. */
#ifndef CSPH_TESTUTIL_H
#define CSPH_TESTUTIL_H

#include <check.h>

#include "cardiosph/cardiosph.h"

#define TU_PI 3.14159265358979323846

/* A fresh temporary folder for this test (removed by the OS's tmp cleaning, not by us:
   a failing test leaves its files for inspection). */
const char *tu_tmpdir(void);
/* Writes text to <tmpdir>/<name> and returns the path. */
const char *tu_write(const char *name, const char *text);
/* Reads a whole file (malloc'ed, NUL-terminated), or NULL. */
char *tu_read(const char *path);
/* dir/name in a static buffer (valid until the next call). */
const char *tu_join(const char *folder, const char *name);

typedef struct tu_run {
  csph_session *s;
  int status;        /* of the first failing stage, or CSPH_OK */
  const char *stage; /* "load", "prepare", "run" or "ok" */
  const char *out;   /* output folder of the run */
} tu_run;

/* Loads scene text (and overrides, NULL-terminated list, may be NULL), prepares it and,
   when `run` is set, runs it with output in a fresh folder. The session stays open in
   r.s for inspection; free it with tu_done. */
tu_run tu_scene(const char *yaml, const char *const *overrides, int run);
void tu_done(tu_run *r);
/* Asserts that the error message contains `needle`, printing it otherwise. */
#define tu_assert_error_has(session, needle)                                                       \
  ck_assert_msg(strstr(csph_session_error(session), (needle)) != NULL,                             \
                "expected '%s' in the error: %s", (needle), csph_session_error(session))

/* summary.json's smallest_step of a finished run: the step (s), the instance and the term
   that set it (aborts the test when absent). */
typedef struct tu_step {
  double dt;
  char instance[64], term[64];
} tu_step;
tu_step tu_smallest_step(const tu_run *r);

/* A metric reported by a finished run (aborts the test when absent). */
double tu_metric(csph_session *s, const char *name);
/* The data of an allocated field (aborts the test when absent). */
const double *tu_field(csph_session *s, const char *name);

/* One column of a run's series.csv: its times and values (aborts the test when absent). */
typedef struct tu_series {
  int n;
  double *t, *v;
} tu_series;
tu_series tu_series_read(const char *out, const char *column);
void tu_series_free(tu_series *s);
/* The value at time t, linear between rows, held beyond the ends. */
double tu_series_at(const tu_series *s, double t);

/* Runs the suites (NULL-terminated) and returns the process exit status. */
int tu_main(Suite *first, ...);

#endif
