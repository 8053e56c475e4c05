/*
 * `cardiosph plugins`: every plug-in on the search path with its parameters (type,
 * default, unit, range, doc) and fields, as text or as the Markdown of docs/PLUGINS.md.
 * The kernel's own scene sections are described from their tables the same way.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "session/session.h"

static void allowed_text(const csph_param *p, char *out, size_t size) {
  if (p->type == CSPH_P_CHOICE) {
    snprintf(out, size, "%s", p->choices);
    for (char *c = out; *c; c++)
      if (*c == '|') *c = ',';
  } else if (p->type == CSPH_P_PLUGIN) {
    snprintf(out, size, "plug-ins under %s", p->choices);
  } else {
    csk_param_range_text(p, out, size);
  }
}

static const char *default_text(const csph_param *p) {
  if (p->flags & CSPH_PF_REQUIRED) return "(required)";
  return p->def ? p->def : "(none)";
}

static void md_escape(FILE *out, const char *s) {
  for (; s && *s; s++) {
    if (*s == '|')
      fputs("\\|", out);
    else
      fputc(*s, out);
  }
}

static void describe_params(FILE *out, const csph_param *table, int markdown, const char *indent) {
  if (table == NULL || table->name == NULL) {
    fprintf(out, markdown ? "No parameters.\n\n" : "%sno parameters\n", indent);
    return;
  }
  if (markdown)
    fprintf(out, "| parameter | type | default | unit | allowed | meaning |\n"
                 "|---|---|---|---|---|---|\n");
  for (const csph_param *p = table; p->name; p++) {
    char allowed[256];
    allowed_text(p, allowed, sizeof allowed);
    if (markdown) {
      fprintf(out, "| `%s` | %s | ", p->name, csk_param_type_name(p->type));
      md_escape(out, default_text(p));
      fprintf(out, " | %s | ", p->unit ? p->unit : "");
      md_escape(out, allowed);
      fputs(" | ", out);
      md_escape(out, p->doc ? p->doc : "");
      fputs(" |\n", out);
    } else {
      fprintf(out, "%s%-18s %-8s default %-14s%s%s%s%s\n%s    %s\n", indent, p->name,
              csk_param_type_name(p->type), default_text(p), p->unit ? " unit " : "",
              p->unit ? p->unit : "", *allowed ? "  allowed: " : "", allowed, indent,
              p->doc ? p->doc : "");
    }
    if (p->type == CSPH_P_LIST) {
      if (markdown) fprintf(out, "\nEach item of `%s`:\n\n", p->name);
      describe_params(out, p->items, markdown, "      ");
      if (markdown) fputc('\n', out);
    }
  }
  if (markdown) fputc('\n', out);
}

static void describe_fields(FILE *out, const char *title, const csph_field_spec *t, int markdown) {
  if (t == NULL || t->name == NULL) return;
  if (markdown)
    fprintf(out, "%s:\n\n| field | type | scope | unit | meaning |\n|---|---|---|---|---|\n",
            title);
  else
    fprintf(out, "  %s:\n", title);
  for (const csph_field_spec *f = t; f->name; f++) {
    const char *scope = f->scope == CSPH_GLOBAL ? "global" : "per particle";
    const char *opt = (f->flags & CSPH_FF_WANTED)     ? " (used when provided)"
                      : (f->flags & CSPH_FF_OPTIONAL) ? " (on demand)"
                      : (f->flags & CSPH_FF_IF_SET)   ? " (when its parameter is set)"
                                                      : "";
    if (markdown) {
      fprintf(out, "| `%s` | %s | %s%s | %s | ", f->name, csk_elem_name(f->elem), scope, opt,
              f->unit ? f->unit : "");
      md_escape(out, f->doc ? f->doc : "");
      fputs(" |\n", out);
    } else {
      fprintf(out, "    %-16s %-6s %s%s%s%s  %s\n", f->name, csk_elem_name(f->elem), scope, opt,
              f->unit ? ", " : "", f->unit ? f->unit : "", f->doc ? f->doc : "");
    }
  }
  if (markdown) fputc('\n', out);
}

static void describe_one(FILE *out, const csph_plugin *d, int markdown) {
  if (markdown) {
    fprintf(out, "### `%s`\n\n%s (kind: %s, version %s)\n\n", d->name, d->summary,
            csk_kind_name(d->kind), d->version);
    if (d->iface_name)
      fprintf(out, "Interface: `%s` version %u.\n\n", d->iface_name, (unsigned)d->iface_version);
  } else {
    fprintf(out, "%s  [%s, version %s]\n  %s\n", d->name, csk_kind_name(d->kind), d->version,
            d->summary);
    if (d->iface_name)
      fprintf(out, "  interface %s version %u\n", d->iface_name, (unsigned)d->iface_version);
  }
  describe_params(out, d->params, markdown, "    ");
  describe_fields(out, "Provides", d->provides, markdown);
  describe_fields(out, "Requires", d->requires, markdown);
  if (!markdown) fputc('\n', out);
}

static void describe_section(FILE *out, const char *name, const char *what, const csph_param *table,
                             int markdown) {
  if (markdown)
    fprintf(out, "### `%s`\n\n%s\n\n", name, what);
  else
    fprintf(out, "%s  [scene section]\n  %s\n", name, what);
  describe_params(out, table, markdown, "    ");
  if (!markdown) fputc('\n', out);
}

int csph_plugins_describe(csph_session *s, const char *name, int markdown, FILE *out) {
  if (!s->loader_ready) {
    CSK_TRY(&s->err,
            csk_loader_init(&s->loader, &s->arena, s->plugin_dirs, s->n_plugin_dirs, &s->err));
    s->loader_ready = 1;
  }
  if (name) {
    if (strcmp(name, "time") == 0 || strcmp(name, "output") == 0 || strcmp(name, "sph") == 0 ||
        strcmp(name, "kernel/sph") == 0) {
      if (name[0] == 't')
        describe_section(out, "time", "Simulated time and steps.", csk_time_params, markdown);
      else if (name[0] == 'o')
        describe_section(out, "output", "What is written, and how often.", csk_output_params,
                         markdown);
      else
        describe_one(out, &csk_builtin_sph, markdown);
      return CSPH_OK;
    }
    csk_lib *lib;
    CSK_TRY(&s->err, csk_loader_open(&s->loader, name, NULL, &lib, &s->err));
    describe_one(out, lib->desc, markdown);
    return CSPH_OK;
  }
  const char **names = NULL;
  int n = 0;
  csk_loader_scan(&s->loader, &names, &n);
  if (markdown) {
    fprintf(out, "# Plug-ins and scene sections\n\n"
                 "Generated by `cardiosph plugins --markdown` (run `make docs`); do not edit by "
                 "hand. Values are in SI; a parameter with a unit also takes a value with units "
                 "(\"15 kPa\", \"0.3 ms\", \"80 mmHg\", \"1 mm\", \"0.5 mL\").\n\n"
                 "## Scene sections of the kernel\n\n");
  }
  describe_section(out, "time", "Simulated time and steps.", csk_time_params, markdown);
  describe_section(out, "output", "What is written, and how often.", csk_output_params, markdown);
  describe_one(out, &csk_builtin_sph, markdown);
  if (markdown) fprintf(out, "## Plug-ins\n\n");
  int failed = 0;
  for (int i = 0; i < n; i++) {
    csk_lib *lib;
    csk_err e;
    csk_err_clear(&e);
    if (csk_loader_open(&s->loader, names[i], NULL, &lib, &e) != CSPH_OK) {
      fprintf(stderr, "warning: %s\n", e.msg);
      failed++;
      continue;
    }
    describe_one(out, lib->desc, markdown);
  }
  free(names);
  if (failed)
    return csk_err_set(&s->err, CSPH_ERR_ABI,
                       "%d plug-in file(s) on the path could not be "
                       "loaded (see the warnings)",
                       failed);
  return CSPH_OK;
}
