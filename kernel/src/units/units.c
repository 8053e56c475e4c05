/* Unit parsing and SI conversion; see units.h. */
#include "units/units.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct unit_def {
  const char *sym;
  double factor;
  signed char e[CSK_NDIM];
  int prefixable;
} unit_def;

#define PI 3.14159265358979323846

/* Exact match is tried first, so "min", "h" (hour) and "mmHg" win over prefix readings. */
static const unit_def units[] = {
    {"m", 1, {1, 0, 0, 0, 0}, 1},
    {"g", 1e-3, {0, 1, 0, 0, 0}, 1},
    {"s", 1, {0, 0, 1, 0, 0}, 1},
    {"A", 1, {0, 0, 0, 1, 0}, 1},
    {"K", 1, {0, 0, 0, 0, 1}, 0},
    {"Pa", 1, {-1, 1, -2, 0, 0}, 1},
    {"N", 1, {1, 1, -2, 0, 0}, 1},
    {"J", 1, {2, 1, -2, 0, 0}, 1},
    {"W", 1, {2, 1, -3, 0, 0}, 1},
    {"V", 1, {2, 1, -3, -1, 0}, 1},
    {"S", 1, {-2, -1, 3, 2, 0}, 1},
    {"F", 1, {-2, -1, 4, 2, 0}, 1},
    {"C", 1, {0, 0, 1, 1, 0}, 1},
    {"ohm", 1, {2, 1, -3, -2, 0}, 1},
    {"L", 1e-3, {3, 0, 0, 0, 0}, 1},
    {"l", 1e-3, {3, 0, 0, 0, 0}, 1},
    {"Hz", 1, {0, 0, -1, 0, 0}, 1},
    {"min", 60, {0, 0, 1, 0, 0}, 0},
    {"h", 3600, {0, 0, 1, 0, 0}, 0},
    {"bpm", 1.0 / 60.0, {0, 0, -1, 0, 0}, 0},
    {"mmHg", 133.322387415, {-1, 1, -2, 0, 0}, 0},
    {"cmH2O", 98.0665, {-1, 1, -2, 0, 0}, 0},
    {"bar", 1e5, {-1, 1, -2, 0, 0}, 1},
    {"rad", 1, {0, 0, 0, 0, 0}, 1},
    {"deg", PI / 180.0, {0, 0, 0, 0, 0}, 0},
    {"%", 0.01, {0, 0, 0, 0, 0}, 0},
};

typedef struct prefix_def {
  const char *sym;
  double factor;
} prefix_def;

static const prefix_def prefixes[] = {
    {"T", 1e12},        {"G", 1e9},  {"M", 1e6},   {"k", 1e3},  {"h", 1e2},
    {"d", 1e-1},        {"c", 1e-2}, {"m", 1e-3},  {"u", 1e-6}, {"\xc2\xb5", 1e-6},
    {"\xce\xbc", 1e-6}, {"n", 1e-9}, {"p", 1e-12},
};

typedef struct parser {
  const char *p;
  char *why;
  size_t why_size;
  int failed;
} parser;

static void fail(parser *ps, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void fail(parser *ps, const char *fmt, ...) {
  if (ps->failed) return;
  ps->failed = 1;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(ps->why, ps->why_size, fmt, ap);
  va_end(ap);
}

static void skip_space(parser *ps) {
  while (*ps->p == ' ' || *ps->p == '\t') ps->p++;
}

static int is_atom_start(unsigned char c) { return isalpha(c) || c == '%' || c >= 0x80; }
static int is_atom_char(unsigned char c) { return isalnum(c) || c >= 0x80; }

static int lookup_atom(const char *a, size_t n, csk_quantity *q) {
  for (size_t i = 0; i < sizeof units / sizeof units[0]; i++) {
    if (strlen(units[i].sym) == n && memcmp(units[i].sym, a, n) == 0) {
      q->factor = units[i].factor;
      memcpy(q->dim.e, units[i].e, sizeof q->dim.e);
      return 1;
    }
  }
  for (size_t k = 0; k < sizeof prefixes / sizeof prefixes[0]; k++) {
    size_t pl = strlen(prefixes[k].sym);
    if (n <= pl || memcmp(a, prefixes[k].sym, pl) != 0) continue;
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++) {
      if (!units[i].prefixable) continue;
      if (strlen(units[i].sym) == n - pl && memcmp(units[i].sym, a + pl, n - pl) == 0) {
        q->factor = prefixes[k].factor * units[i].factor;
        memcpy(q->dim.e, units[i].e, sizeof q->dim.e);
        return 1;
      }
    }
  }
  return 0;
}

static csk_quantity parse_expr(parser *ps, int depth);

static csk_quantity parse_primary(parser *ps, int depth) {
  csk_quantity q = {1, {{0}}};
  skip_space(ps);
  unsigned char c = (unsigned char)*ps->p;
  if (c == '(') {
    ps->p++;
    q = parse_expr(ps, depth + 1);
    skip_space(ps);
    if (*ps->p != ')') {
      fail(ps, "missing ')'");
      return q;
    }
    ps->p++;
  } else if (c == '1' && !isdigit((unsigned char)ps->p[1])) {
    ps->p++; /* the 1 of "1/s" */
  } else if (is_atom_start(c)) {
    const char *start = ps->p;
    ps->p++;
    while (is_atom_char((unsigned char)*ps->p)) ps->p++;
    size_t n = (size_t)(ps->p - start);
    if (!lookup_atom(start, n, &q)) {
      int has_digit = 0;
      for (size_t i = 0; i < n; i++) has_digit |= isdigit((unsigned char)start[i]);
      fail(ps, "unknown unit '%.*s'%s", (int)n, start,
           has_digit ? " (write powers with '^', as in m^2)" : "");
    }
  } else if (c == '\0') {
    fail(ps, "a unit is missing");
  } else {
    fail(ps, "unexpected '%c' in unit", c);
  }
  skip_space(ps);
  if (*ps->p == '^') {
    ps->p++;
    char *end;
    long k = strtol(ps->p, &end, 10);
    if (end == ps->p || k < -9 || k > 9) {
      fail(ps, "a power needs a small integer after '^'");
      return q;
    }
    ps->p = end;
    q.factor = pow(q.factor, (double)k);
    for (int i = 0; i < CSK_NDIM; i++) q.dim.e[i] = (signed char)(q.dim.e[i] * k);
  }
  return q;
}

static csk_quantity mul(csk_quantity a, csk_quantity b, int sign) {
  csk_quantity r;
  r.factor = sign > 0 ? a.factor * b.factor : a.factor / b.factor;
  for (int i = 0; i < CSK_NDIM; i++) r.dim.e[i] = (signed char)(a.dim.e[i] + sign * b.dim.e[i]);
  return r;
}

static csk_quantity parse_expr(parser *ps, int depth) {
  if (depth > 8) {
    fail(ps, "unit nested too deeply");
    return (csk_quantity){1, {{0}}};
  }
  csk_quantity q = parse_primary(ps, depth);
  for (;;) {
    if (ps->failed) return q;
    skip_space(ps);
    char c = *ps->p;
    if (c == '*' || c == '/') {
      ps->p++;
      q = mul(q, parse_primary(ps, depth), c == '*' ? 1 : -1);
    } else if (c != '\0' && c != ')' && is_atom_start((unsigned char)c)) {
      q = mul(q, parse_primary(ps, depth), 1); /* "N m" */
    } else if (c == '(') {
      q = mul(q, parse_primary(ps, depth), 1);
    } else {
      return q;
    }
  }
}

int csk_unit_parse(const char *expr, csk_quantity *out, char *why, size_t why_size) {
  parser ps = {expr, why, why_size, 0};
  csk_quantity q = parse_expr(&ps, 0);
  skip_space(&ps);
  if (!ps.failed && *ps.p != '\0') fail(&ps, "unexpected '%c' in unit", *ps.p);
  if (ps.failed) return -1;
  *out = q;
  return 0;
}

int csk_dim_equal(csk_dim a, csk_dim b) { return memcmp(a.e, b.e, sizeof a.e) == 0; }

static const struct {
  const char *name;
  signed char e[CSK_NDIM];
} named_dims[] = {
    {"dimensionless", {0, 0, 0, 0, 0}},
    {"length", {1, 0, 0, 0, 0}},
    {"area", {2, 0, 0, 0, 0}},
    {"volume", {3, 0, 0, 0, 0}},
    {"time", {0, 0, 1, 0, 0}},
    {"frequency", {0, 0, -1, 0, 0}},
    {"mass", {0, 1, 0, 0, 0}},
    {"pressure", {-1, 1, -2, 0, 0}},
    {"density", {-3, 1, 0, 0, 0}},
    {"velocity", {1, 0, -1, 0, 0}},
    {"diffusivity", {2, 0, -1, 0, 0}},
    {"force", {1, 1, -2, 0, 0}},
    {"flow", {3, 0, -1, 0, 0}},
    {"viscosity", {-1, 1, -1, 0, 0}},
    {"hydraulic resistance", {-4, 1, -1, 0, 0}},
    {"compliance", {4, -1, 2, 0, 0}},
    {"hydraulic conductance", {4, -1, 1, 0, 0}},
    {"inertance", {-4, 1, 0, 0, 0}},
    {"voltage", {2, 1, -3, -1, 0}},
};

const char *csk_dim_name(csk_dim d) {
  for (size_t i = 0; i < sizeof named_dims / sizeof named_dims[0]; i++)
    if (memcmp(named_dims[i].e, d.e, sizeof d.e) == 0) return named_dims[i].name;
  return NULL;
}

void csk_dim_format(csk_dim d, char *out, size_t size) {
  static const char *base[CSK_NDIM] = {"m", "kg", "s", "A", "K"};
  static const int order[CSK_NDIM] = {CSK_DIM_KG, CSK_DIM_M, CSK_DIM_S, CSK_DIM_A, CSK_DIM_K};
  size_t len = 0;
  out[0] = '\0';
  for (int k = 0; k < CSK_NDIM; k++) {
    int i = order[k];
    if (d.e[i] == 0 || len + 1 >= size) continue;
    int n = d.e[i] == 1
                ? snprintf(out + len, size - len, "%s%s", len ? " " : "", base[i])
                : snprintf(out + len, size - len, "%s%s^%d", len ? " " : "", base[i], d.e[i]);
    if (n > 0) len += (size_t)n;
    if (len >= size) len = size - 1;
  }
  if (len == 0) snprintf(out, size, "1");
}

static void describe_dim(csk_dim d, char *out, size_t size) {
  char base[64];
  csk_dim_format(d, base, sizeof base);
  const char *name = csk_dim_name(d);
  if (name)
    snprintf(out, size, "%s (%s)", name, base);
  else
    snprintf(out, size, "%s", base);
}

int csk_value_parse(const char *text, const char *si_unit, double *out, char *why,
                    size_t why_size) {
  const char *p = text;
  while (isspace((unsigned char)*p)) p++;
  char *end;
  double v = strtod(p, &end);
  if (end == p) {
    snprintf(why, why_size, "expected a number, found '%s'", text);
    return -1;
  }
  if (!isfinite(v)) {
    snprintf(why, why_size, "'%s' is not a finite number", text);
    return -1;
  }
  csk_quantity target = {1, {{0}}};
  if (si_unit && *si_unit && csk_unit_parse(si_unit, &target, why, why_size) != 0) return -1;
  while (isspace((unsigned char)*end)) end++;
  if (*end == '\0') {
    *out = v; /* a bare number is already in the parameter's unit */
    return 0;
  }
  csk_quantity given;
  char inner[160];
  if (csk_unit_parse(end, &given, inner, sizeof inner) != 0) {
    snprintf(why, why_size, "in '%s': %s", text, inner);
    return -1;
  }
  if (!csk_dim_equal(given.dim, target.dim)) {
    char a[96], b[96];
    describe_dim(given.dim, a, sizeof a);
    describe_dim(target.dim, b, sizeof b);
    snprintf(why, why_size, "'%s' is a %s, but this parameter takes a %s", text, a, b);
    return -1;
  }
  *out = v * given.factor / target.factor;
  return 0;
}
