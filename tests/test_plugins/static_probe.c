/* Drives a static solver (a csph_static sub-plug-in) on a problem whose answer is known:
   g_k(y) = y_k^3 + y_k - b_k, b_k = 10 (k + 1) / n, from y = 0, with H = diag(3 y^2 + 1)
   in the factored form B^T C B (B the identity). Its metrics: converged, iterations,
   residuals, error (the largest distance to the roots), and whether the reason names the
   domain or max_iterations. With domain_limit > 0, a y_k above it is outside the domain: the
   first full Newton step (y = b) leaves it. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  csph_sub *solver;
  int64_t n;
  double domain_limit;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_PLUGIN_F("solver", cfg, solver, NULL, "mech/static_", "the solver",
                        CSPH_PF_REQUIRED),
    CSPH_PARAM_INT("n", cfg, n, "30", 1, 1e6, "unknowns"),
    CSPH_PARAM_REAL("domain_limit", cfg, domain_limit, "0", NULL, 0, INFINITY,
                    "y above this is outside the domain; 0: none"),
    {NULL},
};

typedef struct state {
  cfg c;
  csph_sub_view solver;
  double *b, *C, *val;
  int64_t *row, *col;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->c = *(const cfg *)config;
  return ctx->api->sub_open(ctx, s->c.solver, CSPH_STATIC_IFACE, CSPH_STATIC_IFACE_VERSION,
                            &s->solver);
}

static int residual(void *user, const double *y, double *g, double *measure) {
  state *s = user;
  double worst = 0, scale = 0;
  for (int64_t k = 0; k < s->c.n; k++) {
    if (s->c.domain_limit > 0 && y[k] > s->c.domain_limit) return 1;
    g[k] = y[k] * y[k] * y[k] + y[k] - s->b[k];
    worst = fmax(worst, fabs(g[k]));
    scale = fmax(scale, fabs(s->b[k]));
  }
  *measure = worst / scale;
  return 0;
}

static int hessian(void *user, const double *y, csph_static_hessian *h) {
  state *s = user;
  for (int64_t k = 0; k < s->c.n; k++) s->C[k] = 3 * y[k] * y[k] + 1;
  *h = (csph_static_hessian){
      .m = (size_t)s->c.n, .cb = 1, .row = s->row, .col = s->col, .val = s->val, .C = s->C};
  return 0;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  size_t n = (size_t)s->c.n;
  s->b = malloc(sizeof *s->b * n);
  s->C = malloc(sizeof *s->C * n);
  s->val = malloc(sizeof *s->val * n);
  s->row = malloc(sizeof *s->row * (n + 1));
  s->col = malloc(sizeof *s->col * n);
  double *y = calloc(n, sizeof *y), *d = calloc(n, sizeof *d);
  if (!s->b || !s->C || !s->val || !s->row || !s->col || !y || !d) {
    free(y);
    free(d);
    return CSPH_ERR_NOMEM;
  }
  for (size_t k = 0; k < n; k++) {
    s->b[k] = 10.0 * (double)(k + 1) / (double)n;
    s->row[k] = (int64_t)k;
    s->col[k] = (int64_t)k;
    s->val[k] = 1;
  }
  s->row[n] = (int64_t)n;
  csph_static_problem p = {
      .n = n, .user = s, .residual = residual, .hessian = hessian, .tolerance = 1e-12};
  csph_static_report rep;
  const csph_static_fn *fn = s->solver.iface;
  int rc = fn->solve(ctx, s->solver.state, &p, y, &rep);
  double error = 0;
  for (size_t k = 0; k < n && rc == CSPH_OK; k++) {
    double lo = 0, hi = 10; /* the root of y^3 + y = b, by bisection */
    for (int it = 0; it < 200; it++) {
      double mid = 0.5 * (lo + hi);
      if (mid * mid * mid + mid > s->b[k])
        hi = mid;
      else
        lo = mid;
    }
    error = fmax(error, fabs(y[k] - 0.5 * (lo + hi)));
  }
  free(y);
  free(d);
  CSPH_TRY(rc);
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "converged", rep.converged));
  CSPH_TRY(api->metric(ctx, "iterations", rep.iterations));
  CSPH_TRY(api->metric(ctx, "residuals", (double)rep.residuals));
  CSPH_TRY(api->metric(ctx, "history", rep.n_history));
  CSPH_TRY(api->metric(ctx, "measure", rep.measure));
  CSPH_TRY(api->metric(ctx, "error", error));
  CSPH_TRY(api->metric(ctx, "reason_domain", strstr(rep.reason, "domain") != NULL));
  return api->metric(ctx, "reason_max_iterations", strstr(rep.reason, "max_iterations") != NULL);
}

static void destroy(void *st) {
  state *s = st;
  if (s == NULL) return;
  free(s->b);
  free(s->C);
  free(s->val);
  free(s->row);
  free(s->col);
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/static_probe",
    .kind = CSPH_KIND_OTHER,
    .summary = "drives a static solver on a problem with a known answer",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .create = create,
    .init = init,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
