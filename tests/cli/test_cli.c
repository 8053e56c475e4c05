/* The cardiosph command: exit codes, check, run, --set, --threads, plugins, and the
   generated docs/PLUGINS.md staying in sync. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "testutil.h"

/* Runs a shell command; returns its exit code and sets *out (malloc'ed) to what it printed. */
static int sh(const char *cmd, char **out) {
  FILE *p = popen(cmd, "r");
  ck_assert_ptr_nonnull(p);
  size_t len = 0, cap = 4096;
  char *buf = malloc(cap);
  size_t n;
  while ((n = fread(buf + len, 1, cap - len - 1, p)) > 0) {
    len += n;
    if (cap - len < 2048) buf = realloc(buf, cap *= 2);
  }
  buf[len] = '\0';
  int st = pclose(p);
  if (out)
    *out = buf;
  else
    free(buf);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int cli(const char *args, char **out) {
  char cmd[4096];
  snprintf(cmd, sizeof cmd, "CARDIOSPH_PLUGIN_PATH=%s %s %s 2>&1", CSPH_TEST_PLUGIN_DIR, CSPH_CLI,
           args);
  return sh(cmd, out);
}

START_TEST(version_and_usage) {
  char *out;
  ck_assert_int_eq(cli("version", &out), 0);
  char want[32];
  snprintf(want, sizeof want, "(plug-in ABI %u)", CSPH_ABI_VERSION);
  ck_assert_ptr_nonnull(strstr(out, want));
  free(out);
  ck_assert_int_eq(cli("", &out), 1);
  ck_assert_ptr_nonnull(strstr(out, "usage: cardiosph"));
  free(out);
  ck_assert_int_eq(cli("frobnicate", &out), 1);
  ck_assert_ptr_nonnull(strstr(out, "unknown command 'frobnicate'"));
  free(out);
  ck_assert_int_eq(cli("run " CSPH_SOURCE_DIR "/scenes/default.yaml --threads abc", &out), 1);
  free(out);
}
END_TEST

/* Every command takes --help and -h: its usage on standard output (standard error stays
   empty), exit 0, and nothing run. */
START_TEST(every_command_has_help) {
  static const char *const commands[] = {"run",     "check",   "sweep", "fit",
                                         "plugins", "version", "help"};
  static const char *const flags[] = {"--help", "-h"};
  for (size_t c = 0; c < sizeof commands / sizeof *commands; c++)
    for (int f = 0; f < 2; f++) {
      char cmd[4096], *out, *err;
      snprintf(cmd, sizeof cmd, "CARDIOSPH_PLUGIN_PATH=%s %s %s %s 2>/dev/null",
               CSPH_TEST_PLUGIN_DIR, CSPH_CLI, commands[c], flags[f]);
      ck_assert_msg(sh(cmd, &out) == 0, "%s %s exits 0", commands[c], flags[f]);
      char want[64];
      snprintf(want, sizeof want, "usage: cardiosph %s", commands[c]);
      ck_assert_msg(strstr(out, strcmp(commands[c], "help") ? want : "usage: cardiosph <command>"),
                    "%s %s prints its usage on stdout, not:\n%s", commands[c], flags[f], out);
      snprintf(cmd, sizeof cmd, "CARDIOSPH_PLUGIN_PATH=%s %s %s %s 2>&1 >/dev/null",
               CSPH_TEST_PLUGIN_DIR, CSPH_CLI, commands[c], flags[f]);
      sh(cmd, &err);
      ck_assert_msg(err[0] == '\0', "%s %s writes to stderr: %s", commands[c], flags[f], err);
      free(out);
      free(err);
    }
}
END_TEST

START_TEST(check_prints_the_plan) {
  char *out;
  ck_assert_int_eq(cli("check " CSPH_SOURCE_DIR "/scenes/default.yaml", &out), 0);
  const char *want[] = {"particles",
                        "neighbours   kernel kernels/wendland_c2",
                        "finest step",
                        "steps",
                        "memory",
                        "order",
                        "probe        endo_apex"};
  for (size_t k = 0; k < sizeof want / sizeof want[0]; k++)
    ck_assert_msg(strstr(out, want[k]), "check output lacks '%s':\n%s", want[k], out);
  free(out);
}
END_TEST

START_TEST(run_writes_outputs) {
  char args[1024], *out, path[600];
  snprintf(args, sizeof args,
           "run " CSPH_SOURCE_DIR "/scenes/default.yaml --out %s/cli --threads 1 "
           "--set geometry.resolution=2mm",
           tu_tmpdir());
  ck_assert_int_eq(cli(args, &out), 0);
  ck_assert_ptr_null(strchr(out, '\r')); /* no progress line when not on a terminal */
  free(out);
  snprintf(path, sizeof path, "%s/cli/summary.json", tu_tmpdir());
  char *js = tu_read(path);
  ck_assert_ptr_nonnull(js);
  ck_assert_ptr_nonnull(strstr(js, "\"threads\": 1"));
  ck_assert_ptr_nonnull(strstr(js, "\"resolution\"") == NULL ? "ok" : NULL);
  char *h5 = malloc(700);
  snprintf(h5, 700, "%s/cli/run.h5", tu_tmpdir());
  FILE *f = fopen(h5, "rb");
  ck_assert_ptr_nonnull(f);
  fclose(f);
  free(h5);
  free(js);
}
END_TEST

START_TEST(exit_codes) {
  char *out;
  const char *bad = tu_write("bad.yaml", "geometry:\n  plugin: geometry/box\n  spacing: -1 mm\n");
  char args[1024];
  snprintf(args, sizeof args, "run %s --out %s/bad", bad, tu_tmpdir());
  ck_assert_int_eq(cli(args, &out), 1);
  ck_assert_msg(strstr(out, "bad.yaml:3:12: geometry.spacing: -0.001 m is out of range"), "%s",
                out);
  free(out);
  const char *num = tu_write("num.yaml", "time: {end: 10 ms, check_every: 1}\n"
                                         "geometry: {plugin: geometry/box, spacing: 5 mm}\n"
                                         "boom: {plugin: test/failer, at_step: 2}\n");
  snprintf(args, sizeof args, "run %s --out %s/num --quiet", num, tu_tmpdir());
  ck_assert_int_eq(cli(args, &out), 2);
  ck_assert_ptr_nonnull(strstr(out, "numerical failure at t = 3 ms (step 3)"));
  free(out);
  const char *bug = tu_write("bug.yaml", "geometry: {plugin: geometry/box, spacing: 5 mm}\n"
                                         "bad: {plugin: test/misbehave}\n");
  snprintf(args, sizeof args, "check %s", bug);
  ck_assert_int_eq(cli(args, &out), 3); /* a plug-in breaking the rules is an internal error */
  free(out);
  ck_assert_int_eq(cli("check /nonexistent/scene.yaml", &out), 1);
  ck_assert_ptr_nonnull(strstr(out, "/nonexistent/scene.yaml: cannot open"));
  free(out);
}
END_TEST

START_TEST(plugins_listed) {
  char *out;
  ck_assert_int_eq(cli("plugins", &out), 0);
  const char *names[] = {"kernels/wendland_c2",
                         "kernels/cubic_spline",
                         "kernels/gaussian",
                         "kernels/mueller_viscosity",
                         "geometry/land_beam",
                         "geometry/land_ellipsoid",
                         "geometry/box",
                         "geometry/point_cloud",
                         "geometry/fibres_constant",
                         "geometry/fibres_helix",
                         "geometry/fibres_land_p3",
                         "kernel/sph"};
  for (size_t k = 0; k < sizeof names / sizeof names[0]; k++)
    ck_assert_msg(strstr(out, names[k]), "plugins does not list %s", names[k]);
  free(out);
  ck_assert_int_eq(cli("plugins geometry/box", &out), 0);
  ck_assert_ptr_nonnull(strstr(out, "spacing"));
  ck_assert_ptr_nonnull(strstr(out, "default 0.5 mm"));
  ck_assert_ptr_nonnull(strstr(out, "unit m"));
  free(out);
  ck_assert_int_eq(cli("plugins geometry/nope", &out), 1);
  free(out);
}
END_TEST

START_TEST(plugins_doc_in_sync) {
  char cmd[2048], *out;
  snprintf(cmd, sizeof cmd, "env -u CARDIOSPH_PLUGIN_PATH %s plugins --markdown", CSPH_CLI);
  ck_assert_int_eq(sh(cmd, &out), 0);
  char *doc = tu_read(CSPH_SOURCE_DIR "/docs/PLUGINS.md");
  ck_assert_msg(doc != NULL, "docs/PLUGINS.md is missing: run make docs");
  ck_assert_msg(strcmp(doc, out) == 0,
                "docs/PLUGINS.md is out of date with the plug-ins: run `make docs` and commit it");
  free(doc);
  free(out);
}
END_TEST

static Suite *cli_suite(void) {
  Suite *s = suite_create("cli");
  TCase *tc = tcase_create("command");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, version_and_usage);
  tcase_add_test(tc, every_command_has_help);
  tcase_add_test(tc, check_prints_the_plan);
  tcase_add_test(tc, run_writes_outputs);
  tcase_add_test(tc, exit_codes);
  tcase_add_test(tc, plugins_listed);
  tcase_add_test(tc, plugins_doc_in_sync);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(cli_suite(), NULL); }
