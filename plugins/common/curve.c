/* Time curves; see curve.h. */
#define _POSIX_C_SOURCE 200809L
#include "curve.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* S+(x) = (1 + tanh(x / 5 ms)) / 2 and S- = 1 - S+ (Arostica et al. 2025). */
static double s_plus(double x) { return 0.5 * (1 + tanh(x / 0.005)); }

/* The benchmark's right-hand sides, in SI: the active tension tau and the pressure p. */
static double rhs(int kind, double scale, double t, double y) {
  if (kind == CURVE_AROSTICA_ACTIVE) {
    double f = s_plus(t - 0.16) * (1 - s_plus(t - 0.484));
    double a = 5 * f - 30 * (1 - f);
    return -fabs(a) * y + scale * fmax(a, 0);
  }
  double fp = s_plus(t - 0.17) * (1 - s_plus(t - 0.484));
  double ap = 5 * fp - 30 * (1 - fp);
  double g = 1 - s_plus(t - 0.484);
  double b = ap + 5 * g + 1;
  return -fabs(b) * y + scale * fmax(b, 0) + 7e3 * g;
}

static int integrate(csph_ctx *ctx, curve *cv) {
  /* RK4 at 10 us (the switches are 5 ms wide, the rates at most 36 1/s), kept every 100 us. */
  const double h = 1e-5;
  const int keep = 10;
  cv->dt = h * keep;
  cv->n = (int)ceil(cv->c.horizon / cv->dt) + 1;
  cv->t = malloc(sizeof *cv->t * (size_t)cv->n);
  cv->v = malloc(sizeof *cv->v * (size_t)cv->n);
  if (!cv->t || !cv->v) return ctx->api->error(ctx, CSPH_ERR_NOMEM, "out of memory");
  double y = 0, t = 0, a = cv->c.value;
  int k = cv->c.kind;
  for (int i = 0; i < cv->n; i++) {
    cv->t[i] = i * cv->dt;
    cv->v[i] = y;
    for (int s = 0; s < keep; s++) {
      t = (double)(i * keep + s) * h;
      double k1 = rhs(k, a, t, y), k2 = rhs(k, a, t + h / 2, y + h / 2 * k1);
      double k3 = rhs(k, a, t + h / 2, y + h / 2 * k2), k4 = rhs(k, a, t + h, y + h * k3);
      y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
  return CSPH_OK;
}

static int read_table(csph_ctx *ctx, curve *cv, const char *what) {
  const char *path = cv->c.table;
  if (path == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: curve: table needs a `table` file", what);
  FILE *f = fopen(path, "r");
  if (f == NULL)
    return ctx->api->error(ctx, CSPH_ERR_IO, "%s: cannot open the table %s: %s", what, path,
                           strerror(errno));
  char line[512];
  int cap = 0, lineno = 0, rc = CSPH_OK;
  while (fgets(line, sizeof line, f)) {
    lineno++;
    char *p = line;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0') continue;
    char *end;
    double t = strtod(p, &end);
    if (end == p) {
      if (cv->n == 0 && lineno == 1) continue; /* a header */
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:1: expected a time in s, got '%.40s'", path,
                           lineno, p);
      break;
    }
    p = end;
    while (*p == ' ' || *p == '\t' || *p == ',' || *p == ';') p++;
    double v = strtod(p, &end);
    if (end == p || !isfinite(t) || !isfinite(v)) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:%d: expected 't, value' with finite numbers",
                           path, lineno, (int)(p - line) + 1);
      break;
    }
    if (cv->n > 0 && !(t > cv->t[cv->n - 1])) {
      rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s:%d:1: times must increase (%g after %g)", path,
                           lineno, t, cv->t[cv->n - 1]);
      break;
    }
    if (cv->n == cap) {
      cap = cap ? 2 * cap : 64;
      double *nt = realloc(cv->t, sizeof *nt * (size_t)cap), *nv = NULL;
      if (nt) cv->t = nt;
      nv = nt ? realloc(cv->v, sizeof *nv * (size_t)cap) : NULL;
      if (nv == NULL) {
        rc = ctx->api->error(ctx, CSPH_ERR_NOMEM, "out of memory");
        break;
      }
      cv->v = nv;
    }
    cv->t[cv->n] = t;
    cv->v[cv->n++] = v;
  }
  fclose(f);
  if (rc == CSPH_OK && cv->n == 0)
    rc = ctx->api->error(ctx, CSPH_ERR_INPUT, "%s: the table %s holds no row", what, path);
  return rc;
}

int curve_init(csph_ctx *ctx, const curve_cfg *c, const char *what, curve *out) {
  memset(out, 0, sizeof *out);
  out->c = *c;
  switch (c->kind) {
  case CURVE_TABLE:
    return read_table(ctx, out, what);
  case CURVE_AROSTICA_ACTIVE:
  case CURVE_AROSTICA_PRESSURE:
    return integrate(ctx, out);
  default:
    return CSPH_OK;
  }
}

void curve_free(curve *cv) {
  free(cv->t);
  free(cv->v);
  cv->t = cv->v = NULL;
}

int curve_eval(csph_ctx *ctx, const curve *cv, double t, double *value) {
  const curve_cfg *c = &cv->c;
  if (c->kind == CURVE_RAMP) {
    double f = t < c->start ? 0 : !(c->ramp > 0) ? 1 : fmin((t - c->start) / c->ramp, 1);
    *value = c->value * f;
    return CSPH_OK;
  }
  if (t <= cv->t[0]) {
    *value = cv->v[0];
    return CSPH_OK;
  }
  if (t >= cv->t[cv->n - 1]) {
    if (cv->dt > 0 && t > cv->t[cv->n - 1] * (1 + 1e-12))
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "the curve is integrated up to its horizon %g s, and t = %g s was "
                             "asked: raise `horizon`",
                             c->horizon, t);
    *value = cv->v[cv->n - 1];
    return CSPH_OK;
  }
  int k;
  if (cv->dt > 0) {
    k = (int)(t / cv->dt);
    if (k > cv->n - 2) k = cv->n - 2;
  } else { /* bisection: t[lo] <= t < t[hi] */
    int lo = 0, hi = cv->n - 1;
    while (hi - lo > 1) {
      int mid = (lo + hi) / 2;
      if (cv->t[mid] <= t)
        lo = mid;
      else
        hi = mid;
    }
    k = lo;
  }
  double w = (t - cv->t[k]) / (cv->t[k + 1] - cv->t[k]);
  *value = (1 - w) * cv->v[k] + w * cv->v[k + 1];
  return CSPH_OK;
}
