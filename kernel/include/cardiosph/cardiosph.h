/*
 * cardiosph/cardiosph.h -- the kernel's own API, for programs that drive a run
 * (the `cardiosph` command, tests, scripting hosts). Plug-ins include plugin.h only.
 *
 * A session goes through: create -> options -> load (parse, load plug-ins, validate,
 * resolve fields) -> prepare (create plug-ins, allocate, init, schedule) -> run -> destroy.
 * Every call returns a csph_status; csph_session_error() then holds the message.
 */
#ifndef CARDIOSPH_H
#define CARDIOSPH_H

#include <stdio.h>

#include "cardiosph/plugin.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CARDIOSPH_VERSION "0.1.0"

#if defined(__GNUC__)
#define CSPH_PUBLIC __attribute__((visibility("default")))
#else
#define CSPH_PUBLIC
#endif

typedef struct csph_session csph_session;

/* Version of the running library, e.g. "0.1.0", and its plug-in ABI. */
CSPH_PUBLIC const char *csph_version(void);
CSPH_PUBLIC unsigned csph_abi_version(void);

CSPH_PUBLIC int csph_session_create(csph_session **out);
/* Frees everything and sets *s to NULL; safe on NULL. */
CSPH_PUBLIC void csph_session_destroy(csph_session **s);

/* Options, before load. */
CSPH_PUBLIC int csph_session_set_threads(csph_session *s, int threads); /* 0: default */
CSPH_PUBLIC int csph_session_set_quiet(csph_session *s, int quiet);
CSPH_PUBLIC int csph_session_set_progress(csph_session *s, int progress); /* 0: none */
CSPH_PUBLIC int csph_session_set_output_dir(csph_session *s, const char *dir);
/* "section.param=value" or "section.sub.param=value"; checked at load like the scene. */
CSPH_PUBLIC int csph_session_add_override(csph_session *s, const char *assignment);
/* Extra plug-in folder searched before CARDIOSPH_PLUGIN_PATH and the built-in one. */
CSPH_PUBLIC int csph_session_add_plugin_dir(csph_session *s, const char *dir);

CSPH_PUBLIC int csph_session_load(csph_session *s, const char *scene_path);
CSPH_PUBLIC int csph_session_prepare(csph_session *s);
CSPH_PUBLIC int csph_session_run(csph_session *s);

/* What `cardiosph check` prints: particles, neighbours, steps, memory. */
CSPH_PUBLIC int csph_session_report(csph_session *s, FILE *out);

/* The folder a run writes to (after load), or NULL before. */
CSPH_PUBLIC const char *csph_session_output_dir(csph_session *s);

/* The last error's message (with file, line and column for scene errors), or "". */
CSPH_PUBLIC const char *csph_session_error(const csph_session *s);
/* 0 ok, 1 bad input, 2 numerical failure, 3 internal error: the command's exit code. */
CSPH_PUBLIC int csph_exit_code(int status);

/* Introspection, valid after load. */
CSPH_PUBLIC int csph_session_plugin_count(const csph_session *s);
CSPH_PUBLIC const char *csph_session_plugin_name(const csph_session *s, int i);
CSPH_PUBLIC int csph_session_field_count(const csph_session *s);
CSPH_PUBLIC const char *csph_session_field_name(const csph_session *s, int i);
/* The run's metrics (summary.json's "metrics", "<instance>.<name>"), valid after a run;
   the name is owned by the session. */
CSPH_PUBLIC int csph_session_metric_count(const csph_session *s);
CSPH_PUBLIC const char *csph_session_metric_name(const csph_session *s, int i);
CSPH_PUBLIC double csph_session_metric_value(const csph_session *s, int i);
/* The value (SI) of a real parameter of a loaded scene's instance, by its --set key
   ("mech.law.C": instance mech.law, parameter C), and its SI unit (NULL: none; may be NULL).
   CSPH_ERR_INPUT, with the message, for a key that names no real parameter. */
CSPH_PUBLIC int csph_session_param_real(csph_session *s, const char *key, double *value,
                                        const char **unit);

/* Parses "number [unit]" (e.g. "0.5 kPa", "1e-4 mm") into si_unit (NULL or "" for
   dimensionless; a bare number is already in si_unit): 0, or -1 with the reason in why. */
CSPH_PUBLIC int csph_value_parse(const char *text, const char *si_unit, double *value, char *why,
                                 size_t why_size);

/* Lists plug-ins found on the search path (all, or the one named), with parameters,
   defaults and units; markdown != 0 writes docs/PLUGINS.md's format. */
CSPH_PUBLIC int csph_plugins_describe(csph_session *s, const char *name, int markdown, FILE *out);

#ifdef __cplusplus
}
#endif
#endif /* CARDIOSPH_H */
