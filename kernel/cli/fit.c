/*
 * cardiosph fit SCENE --data TRACKS.csv --params C,bf,bt,bfs: fits scene parameters to
 * tracked material points (the thesis' passive personalisation, section 7.2.2.1).
 *
 * The objective is the RMS distance between the tracked points and the model's positions
 * of the same material points over the frames after the reference frame: the metric `rmsd`
 * of a mech/point_tracks instance (named fit_tracks) that the fit adds to the scene. Each
 * evaluation is one run of the scene with the parameters set as --set overrides; a name
 * without a dot is a parameter of the mechanics' law (C is mech.law.C). NLopt minimises it:
 * Nelder-Mead (the thesis' method) or BOBYQA, within bounds, optionally over the logarithm
 * of each parameter (the default: the parameters are positive and of mixed scales).
 * Nelder-Mead, which only ranks values, minimises the RMSD and stops when its simplex's values
 * spread less than --ftol; BOBYQA, which fits quadratic models, minimises the mean square
 * (smooth at a perfect fit, where the RMSD has a cone) and stops when its best RMSD has
 * improved by less than --ftol over 2(2n+1) simulations. The log and the messages give the
 * RMSD.
 *
 * The fit's folder (--out, default out/fit-<scene>):
 *   settings.txt  everything that defines the fit; a resumed fit must match it
 *   evals.csv     one line per evaluation, written (and synced) as soon as it is known:
 *                 eval, status, rmsd_m, the parameters (SI), wall_seconds, message
 *   last/         the output of the latest evaluation's run
 *   best/         the run at the best parameters, with the scene's full output
 *   result.txt    the outcome, and the --set lines of the best parameters
 * A fit started again on the same folder replays evals.csv: NLopt is deterministic, so it
 * asks for the same points in the same order, and each is answered from the log until the
 * log runs out; then the fit goes on. A line cut short by a kill is dropped. The stopping
 * rules may change between the two (a larger --max-evals goes on where the last one
 * stopped); anything that changes the path may not.
 */
#define _XOPEN_SOURCE 700 /* realpath */
#include "fit.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <nlopt.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cardiosph/cardiosph.h"
#include "cliutil.h"

#define FIT_TRACKS "fit_tracks" /* the instance the fit adds */
enum { FIT_MAX_PARAMS = 32 };

typedef struct fit_param {
  char name[128], key[256], unit[64]; /* unit: SI, "" when none */
  double start, lo, hi;
  int log, have_bounds;
} fit_param;

typedef struct fit_opts {
  const char *scene, *data, *out, *params, *bounds, *logs, *method;
  char data_abs[PATH_MAX];
  const char **plugin_dirs, **sets;
  int n_plugin_dirs, n_sets, threads, quiet, max_evals;
  double ftol, xtol_rel, step;
} fit_opts;

typedef struct logged {
  double *p;
  int ok;
  double rmsd;
} logged;

typedef struct fit_state {
  const fit_opts *o;
  nlopt_opt opt;
  fit_param *par;
  int n;
  FILE *log;
  logged *replay; /* from a resumed evals.csv */
  int n_replay;
  int evals, simulated;
  double best, worst, start_rmsd, *best_p;
  double *best_after; /* the best RMSD after each evaluation, for the stall rule */
  int best_eval, stalled;
  int bobyqa;     /* minimises the mean square, and stops by the stall rule */
  int fatal_code; /* a failure that stops the fit: its exit code, and the message */
  char fatal[2048];
} fit_state;

/* ---- options --------------------------------------------------------------------------- */

static void usage(FILE *out) {
  fputs("usage: cardiosph fit SCENE --data TRACKS.csv --params C,bf,bt,bfs [options]\n"
        "\n"
        "Fits scene parameters to tracked points (the RMSD of mech/point_tracks) with NLopt.\n"
        "Resumes: a second call with the same scene, data and parameters goes on.\n"
        "\n"
        "options:\n"
        "  --data FILE          the tracks to fit (point,frame,time_s,x_mm,y_mm,z_mm)\n"
        "  --params A,B         the parameters fitted, by name (e.g. C,bf,bt,bfs)\n"
        "  --method M           nelder-mead (default) or bobyqa\n"
        "  --bounds A=lo:hi,..  each parameter's range, with units (default: a decade either\n"
        "                       side of the start)\n"
        "  --log all|none|A,B   the parameters fitted as logarithms (default: all)\n"
        "  --step S             the initial step, of the logarithm or relative (default 0.1)\n"
        "  --max-evals N        the simulations allowed (default 300)\n"
        "  --ftol L             stop when the RMSD spreads less (default 1e-4 mm)\n"
        "  --xtol-rel X         stop when the parameters change relatively less (default 1e-4)\n"
        "  --out DIR            output folder (default: out/fit-<scene>)\n"
        "  --threads N          OpenMP threads of each simulation\n"
        "  --set S.P=V          override a scene value (repeatable)\n"
        "  --plugin-dir DIR     also search DIR for plug-ins\n"
        "  --quiet, -q          no progress\n"
        "  --help, -h           this text\n"
        "\n"
        "docs/SCENES.md has the details.\n",
        out);
}

/* 0 parsed, 1 the help was printed, -1 an error (reported). */
static int parse_args(int argc, char **argv, fit_opts *o) {
  memset(o, 0, sizeof *o);
  o->method = "nelder-mead";
  o->logs = "all";
  o->max_evals = 300;
  o->ftol = 1e-7; /* m: the thesis' 1e-4 mm */
  o->xtol_rel = 1e-4;
  o->step = 0.1;
  o->plugin_dirs = calloc((size_t)argc, sizeof *o->plugin_dirs);
  o->sets = calloc((size_t)argc, sizeof *o->sets);
  if (!o->plugin_dirs || !o->sets) return -1;
  static const char *valued[] = {"--data",    "--params", "--method",     "--bounds",    "--log",
                                 "--step",    "--ftol",   "--xtol-rel",   "--max-evals", "--out",
                                 "--threads", "--set",    "--plugin-dir", NULL};
  for (int i = 2; i < argc; i++) {
    const char *a = argv[i];
    int takes = 0;
    for (int k = 0; valued[k]; k++) takes |= !strcmp(a, valued[k]);
    if (takes && i + 1 >= argc) {
      fprintf(stderr, "cardiosph fit: %s needs a value\n", a);
      return -1;
    }
    const char *v = takes ? argv[++i] : NULL;
    char why[256];
    if (!strcmp(a, "--data")) {
      o->data = v;
    } else if (!strcmp(a, "--params")) {
      o->params = v;
    } else if (!strcmp(a, "--method")) {
      o->method = v;
    } else if (!strcmp(a, "--bounds")) {
      o->bounds = v;
    } else if (!strcmp(a, "--log")) {
      o->logs = v;
    } else if (!strcmp(a, "--out")) {
      o->out = v;
    } else if (!strcmp(a, "--set")) {
      o->sets[o->n_sets++] = v;
    } else if (!strcmp(a, "--plugin-dir")) {
      o->plugin_dirs[o->n_plugin_dirs++] = v;
    } else if (!strcmp(a, "--ftol")) {
      if (csph_value_parse(v, "m", &o->ftol, why, sizeof why) || !(o->ftol >= 0)) {
        fprintf(stderr, "cardiosph fit: --ftol '%s': %s\n", v, why);
        return -1;
      }
    } else if (!strcmp(a, "--step") || !strcmp(a, "--xtol-rel")) {
      double *dst = !strcmp(a, "--step") ? &o->step : &o->xtol_rel;
      char *end;
      *dst = strtod(v, &end);
      if (*end != '\0' || !(*dst >= 0) || (dst == &o->step && !(*dst > 0))) {
        fprintf(stderr, "cardiosph fit: %s needs a %s number, not '%s'\n", a,
                dst == &o->step ? "positive" : "non-negative", v);
        return -1;
      }
    } else if (!strcmp(a, "--max-evals") || !strcmp(a, "--threads")) {
      char *end;
      long n = strtol(v, &end, 10);
      if (*end != '\0' || n < 1 || n > 1000000) {
        fprintf(stderr, "cardiosph fit: %s needs a positive integer, not '%s'\n", a, v);
        return -1;
      }
      *(!strcmp(a, "--threads") ? &o->threads : &o->max_evals) = (int)n;
    } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
      o->quiet = 1;
    } else if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      usage(stdout);
      return 1;
    } else if (a[0] == '-') {
      fprintf(stderr, "cardiosph fit: unknown option '%s'\n", a);
      return -1;
    } else if (o->scene == NULL) {
      o->scene = a;
    } else {
      fprintf(stderr, "cardiosph fit: unexpected argument '%s'\n", a);
      return -1;
    }
  }
  if (o->scene == NULL || o->data == NULL || o->params == NULL) {
    usage(stderr);
    return -1;
  }
  if (strcmp(o->method, "nelder-mead") && strcmp(o->method, "bobyqa")) {
    fprintf(stderr, "cardiosph fit: --method is nelder-mead or bobyqa, not '%s'\n", o->method);
    return -1;
  }
  if (realpath(o->data, o->data_abs) == NULL) {
    fprintf(stderr, "cardiosph fit: --data %s: %s\n", o->data, strerror(errno));
    return -1;
  }
  return 0;
}

/* Copies the k-th comma-separated item of list into buf; 0 when there is none. */
static int list_item(const char *list, int k, char *buf, size_t size) {
  const char *p = list;
  for (int i = 0; i < k; i++) {
    p = strchr(p, ',');
    if (p == NULL) return 0;
    p++;
  }
  size_t len = strcspn(p, ",");
  if (len >= size) len = size - 1;
  memcpy(buf, p, len);
  buf[len] = '\0';
  return 1;
}

/* A session with the plug-in folders and overrides of every evaluation (not the
   parameters); NULL only when out of memory. */
static csph_session *base_session(const fit_opts *o, int *rc) {
  csph_session *s = NULL;
  *rc = csph_session_create(&s);
  if (*rc != CSPH_OK) return NULL;
  csph_session_set_quiet(s, 1);
  if (o->threads) csph_session_set_threads(s, o->threads);
  for (int k = 0; *rc == CSPH_OK && k < o->n_plugin_dirs; k++)
    *rc = csph_session_add_plugin_dir(s, o->plugin_dirs[k]);
  for (int k = 0; *rc == CSPH_OK && k < o->n_sets; k++)
    *rc = csph_session_add_override(s, o->sets[k]);
  return s;
}

/* The parameters: keys, units and starting values from the scene, bounds and logs from
   the options. Returns the count, or -1 after a message. */
static int setup_params(const fit_opts *o, fit_param **out) {
  int n = 0;
  char item[256];
  while (list_item(o->params, n, item, sizeof item)) n++;
  fit_param *par = calloc((size_t)(n ? n : 1), sizeof *par);
  if (par == NULL) return -1;
  int rc;
  csph_session *s = base_session(o, &rc);
  if (rc == CSPH_OK) rc = csph_session_load(s, o->scene);
  if (rc != CSPH_OK) {
    fprintf(stderr, "cardiosph fit: %s\n", s ? csph_session_error(s) : "out of memory");
    goto fail;
  }
  double dummy;
  if (csph_session_param_real(s, FIT_TRACKS ".neighbours", &dummy, NULL) == CSPH_OK ||
      strstr(csph_session_error(s), "no instance") == NULL) {
    fprintf(stderr, "cardiosph fit: the scene already has a section '%s', which the fit adds\n",
            FIT_TRACKS);
    goto fail;
  }
  for (int i = 0; i < n; i++) {
    fit_param *p = &par[i];
    list_item(o->params, i, p->name, sizeof p->name);
    if (p->name[0] == '\0') {
      fprintf(stderr, "cardiosph fit: --params '%s': an empty name\n", o->params);
      goto fail;
    }
    for (int j = 0; j < i; j++)
      if (!strcmp(par[j].name, p->name)) {
        fprintf(stderr, "cardiosph fit: --params names %s twice\n", p->name);
        goto fail;
      }
    snprintf(p->key, sizeof p->key, strchr(p->name, '.') ? "%s" : "mech.law.%s", p->name);
    const char *unit = NULL; /* owned by the plug-in, which the session unloads */
    if (csph_session_param_real(s, p->key, &p->start, &unit) != CSPH_OK) {
      fprintf(stderr, "cardiosph fit: --params %s: %s\n", p->name, csph_session_error(s));
      goto fail;
    }
    snprintf(p->unit, sizeof p->unit, "%s", unit ? unit : "");
    p->log = !strcmp(o->logs, "all");
    for (int k = 0; strcmp(o->logs, "all") && strcmp(o->logs, "none") &&
                    list_item(o->logs, k, item, sizeof item);
         k++)
      p->log |= !strcmp(item, p->name);
  }
  /* every name in --log and --bounds must be a fitted parameter */
  for (int k = 0; strcmp(o->logs, "all") && strcmp(o->logs, "none") &&
                  list_item(o->logs, k, item, sizeof item);
       k++) {
    int found = 0;
    for (int i = 0; i < n; i++) found |= !strcmp(item, par[i].name);
    if (!found) {
      fprintf(stderr, "cardiosph fit: --log %s: not one of --params %s\n", item, o->params);
      goto fail;
    }
  }
  for (int k = 0; o->bounds && list_item(o->bounds, k, item, sizeof item); k++) {
    char *eq = strchr(item, '='), *colon = eq ? strchr(eq, ':') : NULL;
    fit_param *p = NULL;
    if (eq) {
      *eq = '\0';
      for (int i = 0; i < n; i++)
        if (!strcmp(item, par[i].name)) p = &par[i];
    }
    if (p == NULL || colon == NULL) {
      fprintf(stderr, "cardiosph fit: --bounds: '%s' is not NAME=LOW:HIGH for one of --params %s\n",
              item, o->params);
      goto fail;
    }
    *colon = '\0';
    char why[256];
    if (csph_value_parse(eq + 1, p->unit, &p->lo, why, sizeof why) ||
        csph_value_parse(colon + 1, p->unit, &p->hi, why, sizeof why)) {
      fprintf(stderr, "cardiosph fit: --bounds %s=%s:%s: %s\n", p->name, eq + 1, colon + 1, why);
      goto fail;
    }
    p->have_bounds = 1;
  }
  for (int i = 0; i < n; i++) {
    fit_param *p = &par[i];
    if (!p->have_bounds) { /* a decade either side */
      if (!(p->start > 0)) {
        fprintf(stderr, "cardiosph fit: %s starts at %g: give its --bounds\n", p->name, p->start);
        goto fail;
      }
      p->lo = p->start / 10;
      p->hi = p->start * 10;
    }
    if (!(p->lo < p->hi) || p->start < p->lo || p->start > p->hi || (p->log && !(p->lo > 0))) {
      fprintf(stderr, "cardiosph fit: %s: the bounds [%g, %g] %s must hold its start %g%s\n",
              p->name, p->lo, p->hi, p->unit, p->start,
              p->log ? " and be positive (it is fitted as its logarithm)" : "");
      goto fail;
    }
  }
  csph_session_destroy(&s);
  *out = par;
  return n;
fail:
  csph_session_destroy(&s);
  free(par);
  return -1;
}

/* ---- one evaluation -------------------------------------------------------------------- */

static void physical(const fit_state *f, const double *x, double *p) {
  for (int i = 0; i < f->n; i++) p[i] = f->par[i].log ? exp(x[i]) : x[i];
}

/* Runs the scene at the parameters p into DIR/<sub>; the rmsd, or the failure's status and
   message (first line). */
static int simulate(const fit_state *f, const double *p, const char *sub, int full_output,
                    double *rmsd, char *msg, size_t msg_size) {
  const fit_opts *o = f->o;
  int rc;
  csph_session *s = base_session(o, &rc);
  char buf[PATH_MAX + 64];
  for (int i = 0; rc == CSPH_OK && i < f->n; i++) {
    snprintf(buf, sizeof buf, "%s=%.17g", f->par[i].key, p[i]);
    rc = csph_session_add_override(s, buf);
  }
  if (rc == CSPH_OK) rc = csph_session_add_override(s, FIT_TRACKS ".plugin=mech/point_tracks");
  snprintf(buf, sizeof buf, FIT_TRACKS ".data=%s", o->data_abs);
  if (rc == CSPH_OK) rc = csph_session_add_override(s, buf);
  if (rc == CSPH_OK && !full_output) rc = csph_session_add_override(s, "output.fields=[x]");
  snprintf(buf, sizeof buf, "%s/%s", o->out, sub);
  if (rc == CSPH_OK) rc = csph_session_set_output_dir(s, buf);
  if (rc == CSPH_OK) rc = csph_session_load(s, o->scene);
  if (rc == CSPH_OK) rc = csph_session_prepare(s);
  if (rc == CSPH_OK) rc = csph_session_run(s);
  *rmsd = NAN;
  msg[0] = '\0';
  if (rc == CSPH_OK) {
    for (int i = 0; i < csph_session_metric_count(s); i++)
      if (!strcmp(csph_session_metric_name(s, i), FIT_TRACKS ".rmsd"))
        *rmsd = csph_session_metric_value(s, i);
    if (!isfinite(*rmsd)) {
      snprintf(msg, msg_size, "the run reported no finite %s.rmsd", FIT_TRACKS);
      rc = CSPH_ERR_INTERNAL;
    }
  } else {
    const char *m = s ? csph_session_error(s) : "out of memory";
    snprintf(msg, msg_size, "%.*s", (int)strcspn(m, "\n"), m && *m ? m : "failed");
  }
  csph_session_destroy(&s);
  return rc;
}

static void log_line(fit_state *f, int eval, int ok, double rmsd, const double *p, double wall,
                     const char *msg) {
  cli_text t = {0};
  cli_printf(&t, "%d,%s,%.17g", eval, ok ? "ok" : "failed", rmsd);
  for (int i = 0; i < f->n; i++) cli_printf(&t, ",%.17g", p[i]);
  cli_printf(&t, ",%.4g,", wall);
  cli_csv_field(&t, msg);
  cli_printf(&t, "\n");
  if (t.s) fputs(t.s, f->log);
  fflush(f->log);
  fsync(fileno(f->log));
  free(t.s);
}

static double objective(unsigned n, const double *x, double *grad, void *data) {
  (void)grad; /* derivative-free methods only */
  fit_state *f = data;
  double p[FIT_MAX_PARAMS], rmsd = NAN, wall = 0;
  physical(f, x, p);
  int ok, k = f->evals, replayed = k < f->n_replay;
  char msg[1024] = "";
  if (replayed) {
    const logged *l = &f->replay[k];
    for (unsigned i = 0; i < n; i++)
      if (l->p[i] != p[i]) {
        snprintf(f->fatal, sizeof f->fatal,
                 "evaluation %d in %s/evals.csv is not the point this fit asks for (another "
                 "version of the program?): remove the folder or choose another --out",
                 k + 1, f->o->out);
        f->fatal_code = 1;
        nlopt_force_stop(f->opt);
        return HUGE_VAL;
      }
    ok = l->ok;
    rmsd = l->rmsd;
  } else {
    double t0 = cli_now();
    int rc = simulate(f, p, "last", 0, &rmsd, msg, sizeof msg);
    wall = cli_now() - t0;
    ok = rc == CSPH_OK;
    f->simulated++;
    if (!ok && k == 0) /* the start must run */
      f->fatal_code = csph_exit_code(rc);
    log_line(f, k + 1, ok, rmsd, p, wall, msg);
  }
  if (!ok && k == 0) {
    snprintf(f->fatal, sizeof f->fatal, "the run at the starting parameters failed: %s",
             replayed ? "(as logged in evals.csv)" : msg);
    if (!f->fatal_code) f->fatal_code = 2;
  }
  f->evals++;
  /* A failed run (e.g. an inverted element at extreme parameters) gets a penalty well above
     every value seen, so that the simplex or trust region moves away from it. */
  double value = ok ? rmsd : 10 * (f->worst > 0 ? f->worst : 1);
  if (f->bobyqa) value *= value; /* the mean square: smooth where the RMSD has a cone */
  if (ok) f->worst = fmax(f->worst, rmsd);
  if (k == 0) f->start_rmsd = rmsd;
  if (ok && rmsd < f->best) {
    f->best = rmsd;
    f->best_eval = k + 1;
    memcpy(f->best_p, p, sizeof *p * n);
  }
  /* BOBYQA's stall rule: stop when the best RMSD has improved by less than --ftol over the
     last 2(2n+1) simulations (each of its iterations is one simulation; 2n+1 of them make
     its interpolation set, and steps that only improve the model improve no value). */
  int window = 2 * (2 * (int)n + 1);
  f->best_after[k] = f->best;
  if (f->bobyqa && k >= window && f->best_after[k - window] - f->best < f->o->ftol) {
    f->stalled = window;
    nlopt_force_stop(f->opt);
  }
  if (!f->o->quiet) {
    fprintf(stderr, "fit: eval %d%s: ", k + 1, replayed ? " (from the log)" : "");
    if (ok)
      fprintf(stderr, "rmsd %.6g mm", rmsd * 1e3);
    else
      fprintf(stderr, "failed (%s)", replayed ? "logged" : msg);
    for (unsigned i = 0; i < n; i++) fprintf(stderr, " %s=%.6g", f->par[i].name, p[i]);
    fprintf(stderr, "; best %.6g mm at eval %d\n", f->best * 1e3, f->best_eval);
  }
  if (f->fatal_code) {
    nlopt_force_stop(f->opt);
    return HUGE_VAL;
  }
  return value;
}

/* ---- the folder ------------------------------------------------------------------------ */

/* 64-bit FNV-1a of a file's bytes: the settings record which data the fit used. */
static uint64_t file_hash(const char *path) {
  char *text = cli_read_all(path);
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char *c = text; c && *c; c++) h = (h ^ (unsigned char)*c) * 0x100000001b3ull;
  free(text);
  return h;
}

static void settings_text(const fit_opts *o, const fit_param *par, int n, cli_text *t) {
  cli_printf(t, "scene %s\ndata %s (hash %016llx)\nmethod %s\n", o->scene, o->data_abs,
             (unsigned long long)file_hash(o->data_abs), o->method);
  for (int i = 0; i < n; i++)
    cli_printf(t, "param %s key %s start %.17g bounds %.17g %.17g log %d\n", par[i].name,
               par[i].key, par[i].start, par[i].lo, par[i].hi, par[i].log);
  /* not the stopping rules (--max-evals, --ftol, --xtol-rel): they change where the path
     ends, not the path, so a fit may resume with a larger budget or a tighter tolerance */
  cli_printf(t, "step %.17g\n", o->step);
  for (int k = 0; k < o->n_sets; k++) cli_printf(t, "set %s\n", o->sets[k]);
}

/* Reads the whole lines of evals.csv into f->replay, and cuts a last line a kill left
   unfinished. 0, or -1 after a message. */
static int read_log(fit_state *f, const char *path) {
  char *text = cli_read_all(path);
  if (text == NULL) return 0;
  size_t whole = 0;
  int cap = 0, rc = 0, line_no = 0;
  for (char *line = text; *line;) {
    char *eol = strchr(line, '\n');
    if (eol == NULL) break; /* unfinished */
    *eol = '\0';
    line_no++;
    if (line_no > 1) { /* after the header */
      logged l = {calloc((size_t)f->n, sizeof(double)), 0, NAN};
      char *save = NULL, *tok = strtok_r(line, ",", &save);
      int field = 0, eval = tok ? atoi(tok) : 0;
      for (tok = strtok_r(NULL, ",", &save); tok && l.p && field < f->n + 2;
           tok = strtok_r(NULL, ",", &save), field++) {
        if (field == 0)
          l.ok = !strcmp(tok, "ok");
        else if (field == 1)
          l.rmsd = strtod(tok, NULL);
        else
          l.p[field - 2] = strtod(tok, NULL);
      }
      if (l.p == NULL || field < f->n + 2 || eval != f->n_replay + 1) {
        fprintf(stderr, "cardiosph fit: %s:%d: not an evaluation of this fit\n", path, line_no);
        free(l.p);
        rc = -1;
        break;
      }
      if (f->n_replay == cap) {
        cap = cap ? 2 * cap : 64;
        logged *nr = realloc(f->replay, sizeof *nr * (size_t)cap);
        if (nr == NULL) {
          free(l.p);
          rc = -1;
          break;
        }
        f->replay = nr;
      }
      f->replay[f->n_replay++] = l;
    }
    whole = (size_t)(eol + 1 - text);
    line = eol + 1;
  }
  free(text);
  if (rc == 0 && truncate(path, (off_t)whole) != 0) {
    fprintf(stderr, "cardiosph fit: cannot repair %s: %s\n", path, strerror(errno));
    rc = -1;
  }
  return rc;
}

static const char *stop_reason(nlopt_result r) {
  switch (r) {
  case NLOPT_SUCCESS:
    return "converged";
  case NLOPT_STOPVAL_REACHED:
    return "the objective reached its stop value";
  case NLOPT_FTOL_REACHED:
    return "the simplex's RMSD values spread less than --ftol";
  case NLOPT_XTOL_REACHED:
    return "the parameters changed by less than --xtol-rel";
  case NLOPT_MAXEVAL_REACHED:
    return "--max-evals reached";
  case NLOPT_MAXTIME_REACHED:
    return "the time limit reached";
  case NLOPT_ROUNDOFF_LIMITED:
    return "limited by round-off";
  case NLOPT_FORCED_STOP:
    return "stopped";
  case NLOPT_OUT_OF_MEMORY:
    return "out of memory";
  case NLOPT_INVALID_ARGS:
    return "NLopt refused the problem (invalid arguments)";
  default:
    return "NLopt failed";
  }
}

/* ---- the command ----------------------------------------------------------------------- */

int fit_main(int argc, char **argv) {
  fit_opts o;
  fit_param *par = NULL;
  fit_state f = {0};
  char *own_out = NULL, path[PATH_MAX + 64];
  int code = 1, n = -1;
  nlopt_opt opt = NULL;
  cli_text st = {0};
  int parsed = parse_args(argc, argv, &o);
  if (parsed) {
    code = parsed > 0 ? 0 : 1; /* > 0: the help was asked for */
    goto done;
  }
  if (o.out == NULL) o.out = own_out = cli_default_out("fit", o.scene);
  if ((n = setup_params(&o, &par)) < 0) goto done;
  if (n == 0 || n > FIT_MAX_PARAMS) {
    fprintf(stderr, "cardiosph fit: --params names %d parameters (1 to %d)\n", n, FIT_MAX_PARAMS);
    goto done;
  }
  if (cli_make_dirs(o.out)) {
    fprintf(stderr, "cardiosph fit: cannot create %s: %s\n", o.out, strerror(errno));
    goto done;
  }
  /* the same fit, or a new folder */
  settings_text(&o, par, n, &st);
  snprintf(path, sizeof path, "%s/settings.txt", o.out);
  char *old = cli_read_all(path);
  int had_old = old != NULL, differs = old && (st.s == NULL || strcmp(old, st.s) != 0);
  free(old);
  if (differs) {
    fprintf(stderr,
            "cardiosph fit: %s holds another fit (its settings.txt differs: scene, data, "
            "parameters, bounds or options): choose another --out, or remove that folder\n",
            o.out);
    goto done;
  }
  if (!had_old && (st.s == NULL || cli_write_atomic(path, st.s, st.len))) {
    fprintf(stderr, "cardiosph fit: cannot write %s\n", path);
    code = 3;
    goto done;
  }
  f.o = &o;
  f.par = par;
  f.n = n;
  f.best = INFINITY;
  f.best_p = calloc((size_t)n, sizeof *f.best_p);
  f.best_after = calloc((size_t)o.max_evals + 1, sizeof *f.best_after);
  double *x = calloc((size_t)n, sizeof *x), *lo = calloc((size_t)n, sizeof *lo),
         *hi = calloc((size_t)n, sizeof *hi), *dx = calloc((size_t)n, sizeof *dx);
  if (!f.best_p || !f.best_after || !x || !lo || !hi || !dx) {
    code = 3;
    goto free_vectors;
  }
  snprintf(path, sizeof path, "%s/evals.csv", o.out);
  if (read_log(&f, path)) goto free_vectors;
  f.log = fopen(path, "a");
  if (f.log == NULL) {
    fprintf(stderr, "cardiosph fit: cannot write %s: %s\n", path, strerror(errno));
    code = 3;
    goto free_vectors;
  }
  if (ftell(f.log) == 0) {
    fprintf(f.log, "eval,status,rmsd_m");
    for (int i = 0; i < n; i++) fprintf(f.log, ",%s", par[i].name);
    fprintf(f.log, ",wall_seconds,message\n");
  }
  if (f.n_replay && !o.quiet)
    fprintf(stderr, "cardiosph fit: resuming %s: replaying %d logged evaluations\n", o.out,
            f.n_replay);
  for (int i = 0; i < n; i++) {
    const fit_param *p = &par[i];
    x[i] = p->log ? log(p->start) : p->start;
    lo[i] = p->log ? log(p->lo) : p->lo;
    hi[i] = p->log ? log(p->hi) : p->hi;
    dx[i] = p->log ? o.step : o.step * fabs(p->start);
    if (!(dx[i] > 0)) dx[i] = o.step * (hi[i] - lo[i]);
  }
  opt =
      nlopt_create(strcmp(o.method, "bobyqa") ? NLOPT_LN_NELDERMEAD : NLOPT_LN_BOBYQA, (unsigned)n);
  if (opt == NULL) {
    code = 3;
    goto free_vectors;
  }
  f.opt = opt;
  nlopt_set_lower_bounds(opt, lo);
  nlopt_set_upper_bounds(opt, hi);
  nlopt_set_min_objective(opt, objective, &f);
  f.bobyqa = !strcmp(o.method, "bobyqa");
  /* Nelder-Mead: the RMSD values of the simplex's vertices spread less than --ftol (the
     thesis' rule, SciPy's fatol) */
  if (!f.bobyqa) nlopt_set_ftol_abs(opt, o.ftol);
  nlopt_set_xtol_rel(opt, o.xtol_rel);
  nlopt_set_maxeval(opt, o.max_evals);
  nlopt_set_initial_step(opt, dx);
  double t0 = cli_now(), minf = 0;
  nlopt_result r = nlopt_optimize(opt, x, &minf);
  fclose(f.log);
  f.log = NULL;
  if (f.fatal_code) {
    fprintf(stderr, "cardiosph fit: %s\n", f.fatal);
    code = f.fatal_code;
    goto free_vectors;
  }
  char why[256];
  snprintf(why, sizeof why, "%s", stop_reason(r));
  if (f.stalled)
    snprintf(why, sizeof why,
             "the best RMSD improved by less than --ftol over the last %d simulations", f.stalled);
  else if (r < 0 && r != NLOPT_ROUNDOFF_LIMITED) {
    fprintf(stderr, "cardiosph fit: %s\n", stop_reason(r));
    code = r == NLOPT_INVALID_ARGS ? 1 : 3;
    goto free_vectors;
  }
  /* the best run again, with the scene's own output */
  double rmsd;
  char msg[1024];
  int rc = simulate(&f, f.best_p, "best", 1, &rmsd, msg, sizeof msg);
  if (rc != CSPH_OK) fprintf(stderr, "cardiosph fit: the best run failed again: %s\n", msg);
  cli_text res = {0};
  cli_printf(&res,
             "method %s\nstop %s\nevaluations %d (simulated %d, from the log %d)\n"
             "wall_seconds %.4g\nrmsd_start %.17g m\nrmsd_best %.17g m\nbest_eval %d\n",
             o.method, why, f.evals, f.simulated, f.evals - f.simulated, cli_now() - t0,
             f.start_rmsd, f.best, f.best_eval);
  for (int i = 0; i < n; i++)
    cli_printf(&res, "param %s start %.17g best %.17g %s\n", par[i].name, par[i].start, f.best_p[i],
               par[i].unit);
  for (int i = 0; i < n; i++) cli_printf(&res, "set %s=%.17g\n", par[i].key, f.best_p[i]);
  snprintf(path, sizeof path, "%s/result.txt", o.out);
  if (res.s == NULL || cli_write_atomic(path, res.s, res.len)) {
    fprintf(stderr, "cardiosph fit: cannot write %s\n", path);
    code = 3;
  } else {
    code = rc == CSPH_OK ? 0 : csph_exit_code(rc);
  }
  if (!o.quiet) {
    fprintf(stderr, "cardiosph fit: %s stopped after %d evaluations (%s)\n", o.method, f.evals,
            why);
    fprintf(stderr, "  rmsd  %.6g mm -> %.6g mm (eval %d)\n", f.start_rmsd * 1e3, f.best * 1e3,
            f.best_eval);
    for (int i = 0; i < n; i++)
      fprintf(stderr, "  %-5s %.6g -> %.6g %s\n", par[i].name, par[i].start, f.best_p[i],
              par[i].unit);
    fprintf(stderr, "cardiosph fit: wrote %s/ (result.txt, evals.csv, best/)\n", o.out);
  }
  free(res.s);
free_vectors:
  if (f.log) fclose(f.log);
  free(x);
  free(lo);
  free(hi);
  free(dx);
done:
  if (opt) nlopt_destroy(opt);
  for (int k = 0; k < f.n_replay; k++) free(f.replay[k].p);
  free(f.replay);
  free(f.best_p);
  free(f.best_after);
  free(par);
  free(st.s);
  free(own_out);
  free(o.plugin_dirs);
  free(o.sets);
  return code;
}
