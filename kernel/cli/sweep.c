/*
 * cardiosph sweep SCENE --design FILE: the runs of a design of experiments (design.h), by a
 * pool of worker processes, into one table.
 *
 * The sweep folder (--out, default out/sweep-<design>):
 *   design.yaml      a copy of the design
 *   settings.txt     the scene and the overrides of every run
 *   plan.csv         the runs and their factor values: a resumed sweep must have the same
 *                    plan and settings
 *   runs/NNNN/       each run's output folder, with log.txt (its messages)
 *   runs/NNNN.result the run's outcome: status, exit code, wall time, message and metrics;
 *                    written to a temporary file and renamed, so that it is whole or absent
 *   table.csv, table.h5  every finished run (rewritten, by rename, after each one)
 * A sweep started again on the same folder skips the runs that have a result, the failed
 * ones included (a failure is a result); a killed sweep leaves no half-written row.
 *
 * Each worker is a forked copy of this process that runs its scene through the library
 * (nothing of the scene is loaded in the parent, so no OpenMP or plug-in state crosses the
 * fork) with --threads threads (default 1), and --jobs workers run at once (default: the
 * cores).
 */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <errno.h>
#include <fcntl.h>
#include <hdf5.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cardiosph/cardiosph.h"
#include "cliutil.h"
#include "design.h"

typedef struct options {
  const char *scene, *design, *out;
  const char **plugin_dirs;
  int n_plugin_dirs;
  const char **sets;
  int n_sets;
  int jobs, threads, quiet, check;
} options;

/* One run's outcome, as read back from its result file. */
typedef struct result {
  int done, ok, exit_code;
  double wall;
  char *message;
  char **names;
  double *values;
  int n;
} result;

static void run_dir(const char *out, int r, char *buf, size_t size) {
  snprintf(buf, size, "%s/runs/%04d", out, r);
}

static void result_path(const char *out, int r, char *buf, size_t size) {
  snprintf(buf, size, "%s/runs/%04d.result", out, r);
}

/* The plan as CSV: run, then each factor's value as given to --set. */
static void plan_text(const design *d, cli_text *t) {
  cli_printf(t, "run");
  for (int f = 0; f < d->n_factors; f++) {
    cli_printf(t, ",");
    cli_csv_field(t, d->factor[f].key);
  }
  cli_printf(t, "\n");
  for (int r = 0; r < d->n_runs; r++) {
    char v[256];
    cli_printf(t, "%d", r);
    for (int f = 0; f < d->n_factors; f++) {
      cli_printf(t, ",");
      cli_csv_field(t, design_value_text(d, r, f, v, sizeof v));
    }
    cli_printf(t, "\n");
  }
}

/* A quiet session for design run r: the plug-in folders, the design's and the command's
   overrides, then the run's factor values; loaded, not yet prepared. Returns the status; *out
   is NULL only when out of memory. */
static int session_for(const options *o, const design *d, int r, csph_session **out) {
  char v[256], set[4400];
  int rc = csph_session_create(out);
  csph_session *s = *out;
  if (rc == CSPH_OK) csph_session_set_quiet(s, 1);
  for (int k = 0; rc == CSPH_OK && k < o->n_plugin_dirs; k++)
    rc = csph_session_add_plugin_dir(s, o->plugin_dirs[k]);
  for (int k = 0; rc == CSPH_OK && k < d->n_sets; k++)
    rc = csph_session_add_override(s, d->sets[k]);
  for (int k = 0; rc == CSPH_OK && k < o->n_sets; k++)
    rc = csph_session_add_override(s, o->sets[k]);
  for (int f = 0; rc == CSPH_OK && f < d->n_factors; f++) {
    snprintf(set, sizeof set, "%s=%s", d->factor[f].key, design_value_text(d, r, f, v, sizeof v));
    rc = csph_session_add_override(s, set);
  }
  return rc;
}

/* ---- a worker ------------------------------------------------------------------------- */

/* Runs design run r in this (forked) process and writes its result file; returns the exit
   code of `cardiosph run`. */
static int worker(const options *o, const design *d, int r) {
  char dir[4096], path[4200];
  run_dir(o->out, r, dir, sizeof dir);
  cli_make_dirs(dir);
  snprintf(path, sizeof path, "%s/log.txt", dir);
  int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd >= 0) {
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    close(fd);
  }
  double t0 = cli_now();
  csph_session *s = NULL;
  int rc = session_for(o, d, r, &s);
  if (rc == CSPH_OK) rc = csph_session_set_threads(s, o->threads);
  if (rc == CSPH_OK) rc = csph_session_set_output_dir(s, dir);
  if (rc == CSPH_OK) rc = csph_session_load(s, o->scene);
  if (rc == CSPH_OK) rc = csph_session_prepare(s);
  if (rc == CSPH_OK) rc = csph_session_run(s);
  int code = csph_exit_code(rc);
  cli_text t = {0};
  cli_printf(&t, "status %s\nexit %d\nwall %.17g\n", rc == CSPH_OK ? "ok" : "failed", code,
             cli_now() - t0);
  const char *msg = s ? csph_session_error(s) : "out of memory";
  if (rc != CSPH_OK) { /* one line: the first of the message */
    cli_printf(&t, "message ");
    for (const char *p = msg && *msg ? msg : "failed"; *p && *p != '\n'; p++)
      cli_printf(&t, "%c", *p);
    cli_printf(&t, "\n");
    fprintf(stderr, "cardiosph run: %s\n", msg);
  }
  for (int i = 0; s && i < csph_session_metric_count(s); i++)
    cli_printf(&t, "metric %s %.17g\n", csph_session_metric_name(s, i),
               csph_session_metric_value(s, i));
  csph_session_destroy(&s);
  result_path(o->out, r, path, sizeof path);
  if (t.s == NULL || cli_write_atomic(path, t.s, t.len)) code = 3;
  free(t.s);
  return code;
}

/* Loads run 0 (no set-up, no run) in a child; its exit code, and its message in err. */
static int check_first(const options *o, const design *d, char *err, size_t size) {
  int fds[2];
  if (pipe(fds)) return 0; /* no check possible: the runs will tell */
  fflush(NULL);
  pid_t p = fork();
  if (p < 0) {
    close(fds[0]);
    close(fds[1]);
    return 0;
  }
  if (p == 0) {
    close(fds[0]);
    csph_session *s = NULL;
    int rc = session_for(o, d, 0, &s);
    if (rc == CSPH_OK) rc = csph_session_load(s, o->scene);
    const char *msg = rc != CSPH_OK && s ? csph_session_error(s) : "";
    ssize_t w = write(fds[1], msg, strlen(msg));
    (void)w;
    close(fds[1]);
    _exit(csph_exit_code(rc));
  }
  close(fds[1]);
  size_t n = 0;
  ssize_t got;
  while (n + 1 < size && (got = read(fds[0], err + n, size - 1 - n)) > 0) n += (size_t)got;
  err[n] = '\0';
  close(fds[0]);
  int status = 0;
  while (waitpid(p, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 3;
}

/* --check: every run loads (parse, plug-ins, parameter values and units), in this process. */
static int check_all(const options *o, const design *d) {
  for (int r = 0; r < d->n_runs; r++) {
    csph_session *s = NULL;
    int rc = session_for(o, d, r, &s);
    if (rc == CSPH_OK) rc = csph_session_load(s, o->scene);
    if (rc != CSPH_OK) {
      char v[256];
      fprintf(stderr, "cardiosph sweep: %s, run %d (", o->design, r);
      for (int f = 0; f < d->n_factors; f++)
        fprintf(stderr, "%s%s=%s", f ? ", " : "", d->factor[f].key,
                design_value_text(d, r, f, v, sizeof v));
      fprintf(stderr, ") does not load %s: %s\n", o->scene,
              s ? csph_session_error(s) : "out of memory");
      csph_session_destroy(&s);
      return csph_exit_code(rc);
    }
    csph_session_destroy(&s);
  }
  printf("%s: the %d runs of this design load %s\n", o->design, d->n_runs, o->scene);
  return 0;
}

/* ---- results and the table ------------------------------------------------------------ */

static void result_free(result *x) {
  free(x->message);
  for (int i = 0; i < x->n; i++) free(x->names[i]);
  free(x->names);
  free(x->values);
  memset(x, 0, sizeof *x);
}

static int result_read(const char *out, int r, result *x) {
  char path[4200];
  result_path(out, r, path, sizeof path);
  char *buf = cli_read_all(path);
  memset(x, 0, sizeof *x);
  if (buf == NULL) return 0;
  int cap = 0;
  for (char *line = strtok(buf, "\n"); line; line = strtok(NULL, "\n")) {
    if (strncmp(line, "status ", 7) == 0) {
      x->ok = strcmp(line + 7, "ok") == 0;
    } else if (strncmp(line, "exit ", 5) == 0) {
      x->exit_code = atoi(line + 5);
    } else if (strncmp(line, "wall ", 5) == 0) {
      x->wall = strtod(line + 5, NULL);
    } else if (strncmp(line, "message ", 8) == 0) {
      free(x->message);
      x->message = strdup(line + 8);
    } else if (strncmp(line, "metric ", 7) == 0) {
      char *name = line + 7, *sp = strrchr(name, ' ');
      if (sp == NULL) continue;
      *sp = '\0';
      if (x->n == cap) {
        cap = cap ? 2 * cap : 64;
        char **nn = realloc(x->names, sizeof *nn * (size_t)cap);
        double *nv = realloc(x->values, sizeof *nv * (size_t)cap);
        if (nn) x->names = nn;
        if (nv) x->values = nv;
        if (nn == NULL || nv == NULL) break;
      }
      x->names[x->n] = strdup(name);
      x->values[x->n++] = strtod(sp + 1, NULL);
    }
  }
  free(buf);
  x->done = 1;
  return 1;
}

static double result_metric(const result *x, const char *name) {
  for (int i = 0; i < x->n; i++)
    if (strcmp(x->names[i], name) == 0) return x->values[i];
  return NAN;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* The metric columns: the design's, or the sorted union over the finished runs. */
static char **metric_columns(const design *d, const result *res, int *count) {
  if (d->metrics) {
    char **c = malloc(sizeof *c * (size_t)d->n_metrics);
    for (int k = 0; c && k < d->n_metrics; k++) c[k] = d->metrics[k];
    *count = c ? d->n_metrics : 0;
    return c;
  }
  int n = 0, cap = 0;
  char **c = NULL;
  for (int r = 0; r < d->n_runs; r++)
    for (int i = 0; i < res[r].n; i++) {
      int seen = 0;
      for (int k = 0; k < n && !seen; k++) seen = strcmp(c[k], res[r].names[i]) == 0;
      if (seen) continue;
      if (n == cap) {
        cap = cap ? 2 * cap : 64;
        char **nc = realloc(c, sizeof *nc * (size_t)cap);
        if (nc == NULL) break;
        c = nc;
      }
      c[n++] = res[r].names[i];
    }
  if (n) qsort(c, (size_t)n, sizeof *c, cmp_str);
  *count = n;
  return c;
}

static int write_h5(const char *path, const design *d, const result *res, char **cols, int nc) {
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  hid_t file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) return -1;
  int n = 0;
  for (int r = 0; r < d->n_runs; r++) n += res[r].done;
  hsize_t dim = (hsize_t)n;
  hid_t space = H5Screate_simple(1, &dim, NULL);
  double *col = malloc(sizeof *col * (size_t)(n ? n : 1));
  int ok = col != NULL && space >= 0;
  hid_t g_lev = H5Gcreate2(file, "coded", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t g_met = H5Gcreate2(file, "metrics", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ok &= g_lev >= 0 && g_met >= 0;
  /* run, exit code, wall; the factors' coded levels; the metrics (NaN where missing) */
  for (int c = -3; ok && c < d->n_factors + nc; c++) {
    int q = 0;
    for (int r = 0; r < d->n_runs; r++) {
      if (!res[r].done) continue;
      col[q++] = c == -3            ? r
                 : c == -2          ? res[r].exit_code
                 : c == -1          ? res[r].wall
                 : c < d->n_factors ? design_coded(d, r, c)
                                    : result_metric(&res[r], cols[c - d->n_factors]);
    }
    hid_t where = c < 0 ? file : c < d->n_factors ? g_lev : g_met;
    const char *name = c == -3            ? "run"
                       : c == -2          ? "exit_code"
                       : c == -1          ? "wall_seconds"
                       : c < d->n_factors ? d->factor[c].key
                                          : cols[c - d->n_factors];
    hid_t ds =
        H5Dcreate2(where, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok &= ds >= 0 &&
          (n == 0 || H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, col) >= 0);
    if (ds >= 0) H5Dclose(ds);
  }
  free(col);
  /* the factors' values as given to --set, the status and the message: strings */
  hid_t g_val = H5Gcreate2(file, "values", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t str = H5Tcopy(H5T_C_S1);
  ok &= g_val >= 0 && str >= 0 && H5Tset_size(str, H5T_VARIABLE) >= 0;
  char **sv = calloc((size_t)(n ? n : 1), sizeof *sv);
  char(*buf)[256] = calloc((size_t)(n ? n : 1), sizeof *buf);
  ok &= sv != NULL && buf != NULL;
  for (int c = -2; ok && c < d->n_factors; c++) {
    int q = 0;
    for (int r = 0; r < d->n_runs; r++) {
      if (!res[r].done) continue;
      sv[q] = c == -2   ? (char *)(res[r].ok ? "ok" : "failed")
              : c == -1 ? (res[r].message ? res[r].message : (char *)"")
                        : (char *)design_value_text(d, r, c, buf[q], sizeof buf[q]);
      q++;
    }
    const char *name = c == -2 ? "status" : c == -1 ? "message" : d->factor[c].key;
    hid_t ds =
        H5Dcreate2(c < 0 ? file : g_val, name, str, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok &= ds >= 0 && (n == 0 || H5Dwrite(ds, str, H5S_ALL, H5S_ALL, H5P_DEFAULT, sv) >= 0);
    if (ds >= 0) H5Dclose(ds);
  }
  free(sv);
  free(buf);
  if (str >= 0) H5Tclose(str);
  if (g_val >= 0) H5Gclose(g_val);
  if (g_lev >= 0) H5Gclose(g_lev);
  if (g_met >= 0) H5Gclose(g_met);
  if (space >= 0) H5Sclose(space);
  ok &= H5Fclose(file) >= 0;
  if (!ok || rename(tmp, path) != 0) {
    unlink(tmp);
    return -1;
  }
  return 0;
}

/* table.csv and table.h5 from every finished run. */
static int write_table(const options *o, const design *d, const result *res) {
  int nc = 0;
  char **cols = metric_columns(d, res, &nc);
  cli_text t = {0};
  cli_printf(&t, "run,status,exit_code,wall_seconds");
  for (int f = 0; f < d->n_factors; f++) {
    cli_printf(&t, ",");
    cli_csv_field(&t, d->factor[f].key);
    cli_printf(&t, ",");
    char h[512];
    snprintf(h, sizeof h, "coded:%s", d->factor[f].key);
    cli_csv_field(&t, h);
  }
  for (int k = 0; k < nc; k++) {
    cli_printf(&t, ",");
    cli_csv_field(&t, cols[k]);
  }
  cli_printf(&t, ",message\n");
  for (int r = 0; r < d->n_runs; r++) {
    const result *x = &res[r];
    if (!x->done) continue;
    cli_printf(&t, "%d,%s,%d,%.4g", r, x->ok ? "ok" : "failed", x->exit_code, x->wall);
    for (int f = 0; f < d->n_factors; f++) {
      char v[256];
      cli_printf(&t, ",");
      cli_csv_field(&t, design_value_text(d, r, f, v, sizeof v));
      cli_printf(&t, ",%.17g", design_coded(d, r, f));
    }
    for (int k = 0; k < nc; k++) {
      double m = result_metric(x, cols[k]);
      if (isnan(m))
        cli_printf(&t, ",");
      else
        cli_printf(&t, ",%.17g", m);
    }
    cli_printf(&t, ",");
    cli_csv_field(&t, x->message ? x->message : "");
    cli_printf(&t, "\n");
  }
  char path[4200];
  snprintf(path, sizeof path, "%s/table.csv", o->out);
  int rc = t.s == NULL || cli_write_atomic(path, t.s, t.len);
  free(t.s);
  snprintf(path, sizeof path, "%s/table.h5", o->out);
  rc |= write_h5(path, d, res, cols, nc);
  free(cols);
  return rc ? -1 : 0;
}

/* ---- the pool ------------------------------------------------------------------------- */

static void fmt_time(double s, char *buf, size_t size) {
  long t = (long)(s + 0.5);
  if (t >= 3600)
    snprintf(buf, size, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    snprintf(buf, size, "%ld:%02ld", t / 60, t % 60);
}

static void progress(const options *o, int done, int failed, int running, int total, int resumed,
                     double t0, int final) {
  if (o->quiet) return;
  double el = cli_now() - t0;
  char e[32], l[32] = "";
  fmt_time(el, e, sizeof e);
  int fresh = done - resumed;
  if (fresh > 0 && done < total) {
    fmt_time(el / fresh * (total - done), l, sizeof l);
  }
  int tty = isatty(STDERR_FILENO);
  fprintf(stderr, "%ssweep: %d/%d runs done, %d failed, %d running; %s elapsed%s%s%s",
          tty ? "\r" : "", done, total, failed, running, e, l[0] ? ", about " : "", l,
          l[0] ? " left" : "");
  fprintf(stderr, tty && !final ? "   " : "\n");
}

static void usage(FILE *out) {
  fputs("usage: cardiosph sweep [SCENE] --design DESIGN.yaml [options]\n"
        "\n"
        "Runs a design of experiments over scene parameters (full or fractional factorial,\n"
        "Latin hypercube) in parallel worker processes, into one table. Resumes: runs already\n"
        "done are kept. SCENE defaults to the design's `scene:`.\n"
        "\n"
        "options:\n"
        "  --design FILE        the design (docs/SCENES.md, scenes/designs/)\n"
        "  --check              load every run's scene with its values, run nothing, write\n"
        "                       nothing: the design is valid when each loads\n"
        "  --out DIR            output folder (default: out/sweep-<design>)\n"
        "  --jobs N             runs at once (default: the cores)\n"
        "  --threads N          OpenMP threads per run (default 1)\n"
        "  --set S.P=V          override a scene value in every run (repeatable)\n"
        "  --plugin-dir DIR     also search DIR for plug-ins\n"
        "  --quiet, -q          no progress\n"
        "  --help, -h           this text\n",
        out);
}

/* 0 parsed, 1 the help was printed, -1 an error (reported). */
static int parse_args(int argc, char **argv, options *o) {
  memset(o, 0, sizeof *o);
  o->threads = 1;
  long cores = sysconf(_SC_NPROCESSORS_ONLN);
  o->jobs = cores > 0 ? (int)cores : 1;
  o->plugin_dirs = calloc((size_t)argc, sizeof *o->plugin_dirs);
  o->sets = calloc((size_t)argc, sizeof *o->sets);
  if (!o->plugin_dirs || !o->sets) return -1;
  for (int i = 2; i < argc; i++) {
    const char *a = argv[i], *next = i + 1 < argc ? argv[i + 1] : NULL;
    int valued = !strcmp(a, "--design") || !strcmp(a, "--out") || !strcmp(a, "--jobs") ||
                 !strcmp(a, "--threads") || !strcmp(a, "--plugin-dir") || !strcmp(a, "--set");
    if (valued && next == NULL) {
      fprintf(stderr, "cardiosph sweep: %s needs a value\n", a);
      return -1;
    }
    if (!strcmp(a, "--design")) {
      o->design = argv[++i];
    } else if (!strcmp(a, "--out")) {
      o->out = argv[++i];
    } else if (!strcmp(a, "--plugin-dir")) {
      o->plugin_dirs[o->n_plugin_dirs++] = argv[++i];
    } else if (!strcmp(a, "--set")) {
      o->sets[o->n_sets++] = argv[++i];
    } else if (!strcmp(a, "--jobs") || !strcmp(a, "--threads")) {
      char *end;
      long v = strtol(argv[++i], &end, 10);
      if (*end != '\0' || v < 1 || v > 4096) {
        fprintf(stderr, "cardiosph sweep: %s needs a positive integer, not '%s'\n", a, argv[i]);
        return -1;
      }
      *(!strcmp(a, "--jobs") ? &o->jobs : &o->threads) = (int)v;
    } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
      o->quiet = 1;
    } else if (!strcmp(a, "--check")) {
      o->check = 1;
    } else if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      usage(stdout);
      return 1;
    } else if (a[0] == '-') {
      fprintf(stderr, "cardiosph sweep: unknown option '%s'\n", a);
      return -1;
    } else if (o->scene == NULL) {
      o->scene = a;
    } else {
      fprintf(stderr, "cardiosph sweep: unexpected argument '%s'\n", a);
      return -1;
    }
  }
  if (o->design == NULL) {
    usage(stderr);
    return -1;
  }
  return 0;
}

int sweep_main(int argc, char **argv) {
  options o;
  int parsed = parse_args(argc, argv, &o);
  if (parsed) {
    free(o.plugin_dirs);
    free(o.sets);
    return parsed > 0 ? 0 : 1;
  }
  char *own_out = o.out ? NULL : cli_default_out("sweep", o.design);
  if (own_out) o.out = own_out;
  design d;
  char err[1024];
  int code = 0;
  result *res = NULL;
  if (design_load(o.design, &d, err, sizeof err)) {
    fprintf(stderr, "cardiosph sweep: %s\n", err);
    code = 1;
    goto done;
  }
  if (o.scene == NULL) o.scene = d.scene;
  if (o.scene == NULL) {
    fprintf(stderr, "cardiosph sweep: which scene? Give SCENE, or `scene:` in %s\n", o.design);
    code = 1;
    goto done;
  }
  if (o.check) {
    code = check_all(&o, &d);
    goto done;
  }
  char path[4200];
  snprintf(path, sizeof path, "%s/runs", o.out);
  if (cli_make_dirs(path)) {
    fprintf(stderr, "cardiosph sweep: cannot create %s: %s\n", path, strerror(errno));
    code = 1;
    goto done;
  }
  /* the plan, and whether this folder holds the same sweep */
  cli_text plan = {0};
  plan_text(&d, &plan);
  snprintf(path, sizeof path, "%s/plan.csv", o.out);
  char *old = cli_read_all(path);
  if (old && strcmp(old, plan.s) != 0) {
    fprintf(stderr,
            "cardiosph sweep: %s holds another sweep (its plan.csv differs from this design's "
            "plan): choose another --out, or remove that folder\n",
            o.out);
    free(old);
    free(plan.s);
    code = 1;
    goto done;
  }
  /* and the same scene and overrides for every run */
  cli_text settings = {0};
  cli_printf(&settings, "scene %s\n", o.scene);
  for (int k = 0; k < d.n_sets; k++) cli_printf(&settings, "set %s\n", d.sets[k]);
  for (int k = 0; k < o.n_sets; k++) cli_printf(&settings, "set %s\n", o.sets[k]);
  snprintf(path, sizeof path, "%s/settings.txt", o.out);
  char *old_settings = cli_read_all(path);
  int differs = old && (old_settings == NULL || strcmp(old_settings, settings.s) != 0);
  free(old_settings);
  if (differs) {
    fprintf(stderr,
            "cardiosph sweep: %s holds the same plan for another scene or other overrides "
            "(settings.txt): choose another --out, or remove that folder\n",
            o.out);
    free(old);
    free(plan.s);
    free(settings.s);
    code = 1;
    goto done;
  }
  if (old == NULL && cli_write_atomic(path, settings.s, settings.len)) {
    fprintf(stderr, "cardiosph sweep: cannot write %s\n", path);
    free(plan.s);
    free(settings.s);
    code = 1;
    goto done;
  }
  free(settings.s);
  snprintf(path, sizeof path, "%s/plan.csv", o.out);
  if (old == NULL && cli_write_atomic(path, plan.s, plan.len)) {
    fprintf(stderr, "cardiosph sweep: cannot write %s\n", path);
    free(plan.s);
    code = 1;
    goto done;
  }
  free(old);
  free(plan.s);
  char *dtext = cli_read_all(o.design);
  snprintf(path, sizeof path, "%s/design.yaml", o.out);
  if (dtext) cli_write_atomic(path, dtext, strlen(dtext));
  free(dtext);

  /* The first run loaded in a worker before anything starts: a key the scene does not have
     stops the sweep here, not in every run. */
  int check = check_first(&o, &d, err, sizeof err);
  if (check != 0) {
    fprintf(stderr, "cardiosph sweep: the design's first run does not load: %s\n", err);
    code = check;
    goto done;
  }
  res = calloc((size_t)d.n_runs, sizeof *res);
  pid_t *pid_of = calloc((size_t)d.n_runs, sizeof *pid_of);
  if (res == NULL || pid_of == NULL) {
    fputs("cardiosph sweep: out of memory\n", stderr);
    free(pid_of);
    code = 3;
    goto done;
  }
  int done_n = 0, failed = 0, running = 0, resumed = 0, next = 0;
  for (int r = 0; r < d.n_runs; r++)
    if (result_read(o.out, r, &res[r])) {
      done_n++;
      resumed++;
      failed += !res[r].ok;
    }
  if (resumed && !o.quiet)
    fprintf(stderr, "cardiosph sweep: resuming %s: %d of %d runs already done\n", o.out, resumed,
            d.n_runs);
  double t0 = cli_now();
  fflush(NULL);
  while (done_n < d.n_runs) {
    while (running < o.jobs && next < d.n_runs) {
      int r = next++;
      if (res[r].done) continue;
      pid_t p = fork();
      if (p < 0) {
        fprintf(stderr, "cardiosph sweep: cannot start a worker: %s\n", strerror(errno));
        code = 3;
        break;
      }
      if (p == 0) _exit(worker(&o, &d, r));
      pid_of[r] = p;
      running++;
    }
    if (running == 0) break;
    int status;
    pid_t p = waitpid(-1, &status, 0);
    if (p < 0) {
      if (errno == EINTR) continue;
      break;
    }
    int r = -1;
    for (int q = 0; q < d.n_runs && r < 0; q++)
      if (pid_of[q] == p) r = q;
    if (r < 0) continue;
    pid_of[r] = 0;
    running--;
    if (!result_read(o.out, r, &res[r])) { /* it died before writing its result */
      char msg[256], rp[4200];
      if (WIFSIGNALED(status))
        snprintf(msg, sizeof msg, "status failed\nexit 3\nwall 0\nmessage killed by signal %d\n",
                 WTERMSIG(status));
      else
        snprintf(msg, sizeof msg,
                 "status failed\nexit %d\nwall 0\nmessage exited without a result\n",
                 WIFEXITED(status) ? WEXITSTATUS(status) : 3);
      result_path(o.out, r, rp, sizeof rp);
      cli_write_atomic(rp, msg, strlen(msg));
      result_read(o.out, r, &res[r]);
    }
    done_n++;
    failed += !res[r].ok;
    if (write_table(&o, &d, res)) {
      fprintf(stderr, "cardiosph sweep: cannot write the table in %s\n", o.out);
      code = 3;
    }
    progress(&o, done_n, failed, running, d.n_runs, resumed, t0, done_n == d.n_runs);
  }
  if (resumed == d.n_runs && write_table(&o, &d, res)) code = 3;
  free(pid_of);
  if (!o.quiet)
    fprintf(stderr, "cardiosph sweep: wrote %s/table.csv and table.h5 (%d runs, %d failed)\n",
            o.out, done_n, failed);
done:
  if (res)
    for (int r = 0; r < d.n_runs; r++) result_free(&res[r]);
  free(res);
  design_free(&d);
  free(own_out);
  free(o.plugin_dirs);
  free(o.sets);
  return code;
}
