/*
 * The cardiosph command: run, check, sweep (sweep.c), fit (fit.c), plugins, version.
 * Exit codes: 0 ok, 1 bad input, 2 numerical failure, 3 internal error.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cardiosph/cardiosph.h"
#include "fit.h"
#include "sweep.h"

static void usage(FILE *out) {
  fputs("usage: cardiosph <command> [options]\n"
        "\n"
        "commands:\n"
        "  run SCENE      run a scene and write its output\n"
        "  check SCENE    parse, load plug-ins, resolve fields, build particles and\n"
        "                 neighbours, schedule; print what a run would do, run nothing\n"
        "  sweep SCENE --design DESIGN.yaml\n"
        "                 run a design of experiments over scene parameters in parallel\n"
        "                 worker processes, into one table (--out DIR, --jobs N; resumes)\n"
        "  fit SCENE --data TRACKS.csv --params C,bf,bt,bfs\n"
        "                 fit scene parameters to tracked points with NLopt (Nelder-Mead or\n"
        "                 BOBYQA; --bounds, --log, --max-evals; resumes): docs/SCENES.md\n"
        "  plugins [NAME] list plug-ins (or one) with parameters, defaults and units\n"
        "  version        print the version and plug-in ABI\n"
        "\n"
        "cardiosph COMMAND --help: the options of one command.\n"
        "\n"
        "options:\n"
        "  --set S.P=V       override a scene value (repeatable), e.g. --set time.end=2s\n"
        "  --out DIR         output folder (default: the scene's output.dir, else out/<scene>)\n"
        "  --threads N       OpenMP threads (default: OMP_NUM_THREADS or all cores; sweep: 1\n"
        "                    per run)\n"
        "  --jobs N          sweep: runs at once (default: the cores)\n"
        "  --quiet           no progress line and no informational messages\n"
        "  --plugin-dir DIR  also search DIR for plug-ins (CARDIOSPH_PLUGIN_PATH works too)\n"
        "  --markdown        with plugins: write the Markdown of docs/PLUGINS.md\n"
        "\n"
        "exit codes: 0 ok, 1 bad input, 2 numerical failure, 3 internal error\n",
        out);
}

/* The usage of one command: run, check, plugins or version. */
static void command_usage(const char *cmd, FILE *out) {
  if (strcmp(cmd, "plugins") == 0) {
    fputs("usage: cardiosph plugins [NAME] [--markdown] [--plugin-dir DIR]\n"
          "\n"
          "Lists the plug-ins found, or describes one: its parameters with defaults, ranges\n"
          "and units, and the fields it provides and requires.\n"
          "\n"
          "options:\n"
          "  --markdown        write the Markdown of docs/PLUGINS.md\n"
          "  --plugin-dir DIR  also search DIR for plug-ins (CARDIOSPH_PLUGIN_PATH works too)\n"
          "  --help, -h        this text\n",
          out);
  } else if (strcmp(cmd, "version") == 0) {
    fputs("usage: cardiosph version\n\nPrints the version and the plug-in ABI.\n", out);
  } else {
    fprintf(out,
            "usage: cardiosph %s SCENE [options]\n"
            "\n"
            "%s"
            "\n"
            "options:\n"
            "  --set S.P=V       override a scene value (repeatable), e.g. --set time.end=2s\n"
            "  --out DIR         output folder (default: the scene's output.dir, else\n"
            "                    out/<scene>)\n"
            "  --threads N       OpenMP threads (default: OMP_NUM_THREADS or all cores)\n"
            "  --quiet, -q       no progress line and no informational messages\n"
            "  --plugin-dir DIR  also search DIR for plug-ins (CARDIOSPH_PLUGIN_PATH works too)\n"
            "  --help, -h        this text\n"
            "\n"
            "exit codes: 0 ok, 1 bad input, 2 numerical failure, 3 internal error\n",
            cmd,
            strcmp(cmd, "run") == 0
                ? "Runs the scene and writes run.h5, run.xdmf, series.csv and summary.json.\n"
                : "Parses the scene, loads its plug-ins, resolves the fields, builds the\n"
                  "particles and neighbours and schedules the steps; prints what a run would\n"
                  "do, and runs nothing.\n");
  }
}

static int fail(csph_session *s, int status, const char *what) {
  const char *msg = csph_session_error(s);
  if (msg == NULL || *msg == '\0') msg = "failed";
  /* Several problems (one per line, each with its place) go below a header line. */
  fprintf(stderr, strchr(msg, '\n') ? "cardiosph %s:\n%s\n" : "cardiosph %s: %s\n", what, msg);
  return csph_exit_code(status);
}

int main(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return 1;
  }
  const char *cmd = argv[1];
  if (strcmp(cmd, "help") == 0 || strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) {
    usage(stdout);
    return 0;
  }
  if (strcmp(cmd, "version") == 0 && argc > 2 &&
      (strcmp(argv[2], "--help") == 0 || strcmp(argv[2], "-h") == 0)) {
    command_usage(cmd, stdout);
    return 0;
  }
  if (strcmp(cmd, "version") == 0 || strcmp(cmd, "--version") == 0) {
    printf("cardiosph %s (plug-in ABI %u)\n", csph_version(), csph_abi_version());
    return 0;
  }
  if (strcmp(cmd, "sweep") == 0) return sweep_main(argc, argv);
  if (strcmp(cmd, "fit") == 0) return fit_main(argc, argv);
  if (strcmp(cmd, "run") != 0 && strcmp(cmd, "check") != 0 && strcmp(cmd, "plugins") != 0) {
    fprintf(stderr, "cardiosph: unknown command '%s'\n\n", cmd);
    usage(stderr);
    return 1;
  }
  csph_session *s;
  if (csph_session_create(&s) != CSPH_OK) {
    fputs("cardiosph: out of memory\n", stderr);
    return 3;
  }
  const char *scene = NULL, *name = NULL;
  int quiet = 0, markdown = 0, rc = CSPH_OK;
  for (int i = 2; i < argc && rc == CSPH_OK; i++) {
    const char *a = argv[i];
    const char *next = i + 1 < argc ? argv[i + 1] : NULL;
    if ((strcmp(a, "--set") == 0 || strcmp(a, "--out") == 0 || strcmp(a, "--threads") == 0 ||
         strcmp(a, "--plugin-dir") == 0) &&
        next == NULL) {
      fprintf(stderr, "cardiosph: %s needs a value\n", a);
      csph_session_destroy(&s);
      return 1;
    }
    if (strcmp(a, "--set") == 0) {
      rc = csph_session_add_override(s, argv[++i]);
    } else if (strncmp(a, "--set=", 6) == 0) {
      rc = csph_session_add_override(s, a + 6);
    } else if (strcmp(a, "--out") == 0) {
      rc = csph_session_set_output_dir(s, argv[++i]);
    } else if (strcmp(a, "--threads") == 0) {
      char *end;
      long t = strtol(argv[++i], &end, 10);
      if (*end != '\0' || t < 1 || t > 4096) {
        fprintf(stderr, "cardiosph: --threads needs a positive integer, not '%s'\n", argv[i]);
        csph_session_destroy(&s);
        return 1;
      }
      rc = csph_session_set_threads(s, (int)t);
    } else if (strcmp(a, "--plugin-dir") == 0) {
      rc = csph_session_add_plugin_dir(s, argv[++i]);
    } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
      quiet = 1;
    } else if (strcmp(a, "--markdown") == 0) {
      markdown = 1;
    } else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      command_usage(cmd, stdout);
      csph_session_destroy(&s);
      return 0;
    } else if (a[0] == '-') {
      fprintf(stderr, "cardiosph: unknown option '%s'\n", a);
      csph_session_destroy(&s);
      return 1;
    } else if (scene == NULL && name == NULL) {
      if (strcmp(cmd, "plugins") == 0)
        name = a;
      else
        scene = a;
    } else {
      fprintf(stderr, "cardiosph: unexpected argument '%s'\n", a);
      csph_session_destroy(&s);
      return 1;
    }
  }
  if (rc != CSPH_OK) {
    int code = fail(s, rc, cmd);
    csph_session_destroy(&s);
    return code;
  }
  int code = 0;
  if (strcmp(cmd, "plugins") == 0) {
    rc = csph_plugins_describe(s, name, markdown, stdout);
    code = rc == CSPH_OK ? 0 : fail(s, rc, cmd);
  } else if (scene == NULL) {
    fprintf(stderr, "cardiosph %s: which scene? e.g. cardiosph %s scenes/default.yaml\n", cmd, cmd);
    code = 1;
  } else {
    csph_session_set_quiet(s, quiet);
    csph_session_set_progress(s, !quiet && strcmp(cmd, "run") == 0 && isatty(STDERR_FILENO));
    rc = csph_session_load(s, scene);
    if (rc == CSPH_OK) rc = csph_session_prepare(s);
    if (rc == CSPH_OK && strcmp(cmd, "check") == 0) {
      rc = csph_session_report(s, stdout);
    } else if (rc == CSPH_OK) {
      rc = csph_session_run(s);
      if (rc != CSPH_OK) {
        code = fail(s, rc, cmd);
        if (rc == CSPH_ERR_NUMERIC) /* the output was open: what it holds is valid */
          fprintf(stderr, "cardiosph run: what was written before the failure is in %s/\n",
                  csph_session_output_dir(s));
      } else if (!quiet) {
        fprintf(stderr, "cardiosph run: wrote %s/ (run.h5, run.xdmf, series.csv, summary.json)\n",
                csph_session_output_dir(s));
      }
    }
    if (rc != CSPH_OK && code == 0) code = fail(s, rc, cmd);
  }
  csph_session_destroy(&s);
  return code;
}
