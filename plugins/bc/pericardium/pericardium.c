/*
 * bc/pericardium: the thesis' ellipsoid pericardium (Appendix A, MODEL.md section 7) in its
 * well-posed form. An axis-aligned ellipsoid is fitted to the epicardium (the `set`, less
 * the `exclude` set, e.g. the base) by algebraic least squares,
 *   A x^2 + B y^2 + C z^2 + D x + E y + F z = 1,
 * then scaled about its centre until it holds every particle of the set, times 1 + margin
 * (or it is given by `center` and `semi_axes`). At every stage a particle of the set that
 * is outside is put back on the surface (along its normal), and the outward normal
 * components of its velocity and acceleration are removed: it slides freely along the
 * ellipsoid and never leaves it.
 *
 * With `alpha` > 0 the ellipsoid is a sliding elastic support instead: each particle of the
 * set gets the traction t = -(alpha (g - g0) + beta v.n) n per unit reference area, with g the
 * particle's first-order signed distance to the ellipsoid, (q - 1) / |grad q|, g0 its value
 * in the reference configuration and n = grad q / |grad q|. Unlike a spring along the fixed
 * reference normal, the gap does not change when the tissue slides or turns along the
 * ellipsoid, so a support that carries a load does not lose stiffness when it turns (see
 * bc/robin). It is not the epicardial condition of the cardiac elastodynamics benchmark of
 * Arostica et al. 2025, whose springs act along the fixed reference normal (bc/robin,
 * components: normal): there the turn that those springs allow is part of the answer.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../common/bc.h"

typedef struct cfg {
  const char *set, *exclude;
  double margin;
  double center[3], semi_axes[3];
  double alpha, beta; /* alpha > 0: a sliding elastic support instead of the contact */
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING_F("set", cfg, set, NULL,
                        "The epicardial set held inside the ellipsoid (and fitted by it).",
                        CSPH_PF_REQUIRED),
    CSPH_PARAM_STRING("exclude", cfg, exclude, NULL,
                      "Particles of this set (e.g. base) are neither fitted nor held."),
    CSPH_PARAM_REAL("margin", cfg, margin, "0.05", NULL, 0, 10,
                    "The fitted ellipsoid, scaled to hold the whole set, grows by this fraction."),
    CSPH_PARAM_VEC3("center", cfg, center, "[0, 0, 0]", "m",
                    "With semi_axes: the ellipsoid's centre instead of a fit."),
    CSPH_PARAM_VEC3("semi_axes", cfg, semi_axes, "[0, 0, 0]", "m",
                    "Semi-axes along x, y, z instead of a fit (zeros: fit; the margin still "
                    "applies)."),
    CSPH_PARAM_REAL("alpha", cfg, alpha, "0 Pa/m", "Pa/m", 0, INFINITY,
                    "0: the contact (particles never leave the ellipsoid); > 0: springs on "
                    "the change of each particle's distance to the ellipsoid, traction "
                    "-alpha (g - g0) n per reference area, both ways."),
    CSPH_PARAM_REAL("beta", cfg, beta, "0 Pa*s/m", "Pa*s/m", 0, INFINITY,
                    "With alpha > 0: dashpots on the normal velocity, traction -beta (v.n) n."),
    CSPH_PARAM_END,
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {NULL},
};

typedef struct state {
  cfg c;
  csph_index n;
  csph_index *idx;
  double *area, *gap0; /* spring mode: reference area and rest gap per held particle */
  double centre[3], axes[3];
  int64_t projections;
  int contacts;
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = *(const cfg *)config;
  *out = s;
  return CSPH_OK;
}

/* The axis-aligned ellipsoid through the points in the least-squares sense. */
static int fit(csph_ctx *ctx, state *s, const double *X) {
  double M[36] = {0}, b[6] = {0};
  for (csph_index k = 0; k < s->n; k++) {
    const double *x = X + 3 * s->idx[k];
    double r[6] = {x[0] * x[0], x[1] * x[1], x[2] * x[2], x[0], x[1], x[2]};
    for (int i = 0; i < 6; i++) {
      b[i] += r[i];
      for (int j = 0; j < 6; j++) M[6 * i + j] += r[i] * r[j];
    }
  }
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, M, 36));
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, b, 6));
  if (!csph_dense_solve(6, M, b, 1e-300) || !(b[0] > 0 && b[1] > 0 && b[2] > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the set '%s' is not ellipsoid-like: the least-squares quadric is not "
                           "an ellipsoid; give center and semi_axes",
                           s->c.set);
  double G = 1;
  for (int q = 0; q < 3; q++) {
    s->centre[q] = -b[3 + q] / (2 * b[q]);
    G += b[q] * s->centre[q] * s->centre[q];
  }
  for (int q = 0; q < 3; q++) s->axes[q] = sqrt(G / b[q]);
  return CSPH_OK;
}

/* A particle within this of the surface (in the level q) is in contact: a projected one
   lands on q = 1 only to round-off, and must keep its outward motion removed. */
#define CONTACT 1e-10

static double level(const state *s, const double *x) {
  double q = 0;
  for (int k = 0; k < 3; k++) {
    double d = (x[k] - s->centre[k]) / s->axes[k];
    q += d * d;
  }
  return q;
}

/* First-order signed distance to the ellipsoid, (q - 1) / |grad q|, and the unit normal. */
static double gap(const state *s, const double *x, double *n) {
  double g2 = 0;
  for (int d = 0; d < 3; d++) {
    n[d] = 2 * (x[d] - s->centre[d]) / (s->axes[d] * s->axes[d]);
    g2 += n[d] * n[d];
  }
  double gn = sqrt(g2);
  if (!(gn > 0)) { /* the centre: no normal (never on a support) */
    n[0] = n[1] = n[2] = 0;
    return 0;
  }
  for (int d = 0; d < 3; d++) n[d] /= gn;
  return (level(s, x) - 1) / gn;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  csph_view Xv;
  CSPH_TRY(api->field(ctx, "X", CSPH_READ, &Xv));
  const double *X = Xv.data;
  csph_set set, ex = {0};
  int spring = s->c.alpha > 0 || s->c.beta > 0;
  CSPH_TRY(api->set_get(ctx, s->c.set, spring ? CSPH_SET_SURFACE : 0, &set));
  if (s->c.exclude) CSPH_TRY(api->set_get(ctx, s->c.exclude, 0, &ex));
  size_t cap = (size_t)(set.n ? set.n : 1);
  s->idx = malloc(sizeof *s->idx * cap);
  if (s->idx == NULL) return CSPH_ERR_NOMEM;
  if (spring) {
    s->area = malloc(sizeof *s->area * cap);
    s->gap0 = malloc(sizeof *s->gap0 * cap);
    if (s->area == NULL || s->gap0 == NULL) return CSPH_ERR_NOMEM;
  }
  csph_index b = 0;
  for (csph_index a = 0; a < set.n; a++) { /* set minus exclude, both sorted */
    while (b < ex.n && ex.index[b] < set.index[a]) b++;
    if (b < ex.n && ex.index[b] == set.index[a]) continue;
    if (spring) s->area[s->n] = set.area[a];
    s->idx[s->n++] = set.index[a];
  }
  if (s->n < 9)
    return api->error(ctx, CSPH_ERR_INPUT, "the set '%s'%s%s leaves %d particle(s): too few",
                      s->c.set, s->c.exclude ? " less " : "", s->c.exclude ? s->c.exclude : "",
                      (int)s->n);
  const double *ax = s->c.semi_axes;
  if (ax[0] > 0 || ax[1] > 0 || ax[2] > 0) {
    if (!(ax[0] > 0 && ax[1] > 0 && ax[2] > 0))
      return api->error(ctx, CSPH_ERR_INPUT, "semi_axes must all be positive, or all zero (fit)");
    memcpy(s->centre, s->c.center, sizeof s->centre);
    memcpy(s->axes, ax, sizeof s->axes);
  } else {
    CSPH_TRY(fit(ctx, s, X));
  }
  double qmax = 0;
  for (csph_index k = 0; k < s->n; k++) qmax = fmax(qmax, level(s, X + 3 * s->idx[k]));
  CSPH_TRY(api->reduce(ctx, CSPH_MAX, &qmax, 1));
  double grow = fmax(sqrt(qmax), 1) * (1 + s->c.margin);
  for (int q = 0; q < 3; q++) s->axes[q] *= grow;
  if (spring) {
    double n[3];
    for (csph_index k = 0; k < s->n; k++) s->gap0[k] = gap(s, X + 3 * s->idx[k], n);
  }
  api->log(ctx, CSPH_LOG_INFO,
           "ellipsoid centre (%.4g, %.4g, %.4g) m, semi-axes (%.4g, %.4g, %.4g) m", s->centre[0],
           s->centre[1], s->centre[2], s->axes[0], s->axes[1], s->axes[2]);
  return CSPH_OK;
}

static int forces(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *f) {
  (void)ctx;
  const state *s = st;
  if (s->gap0 == NULL) return CSPH_OK; /* the contact acts in constrain */
  for (csph_index k = 0; k < s->n; k++) {
    csph_index i = s->idx[k];
    double n[3], g = gap(s, stage->x + 3 * i, n) - s->gap0[k];
    double t = -(s->c.alpha * g + s->c.beta * csph_v3_dot(stage->v + 3 * i, n)) * s->area[k];
    for (int d = 0; d < 3; d++) f[3 * i + d] += t * n[d];
  }
  return CSPH_OK;
}

static int constrain(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *x, double *v,
                     double *a) {
  (void)ctx;
  (void)stage;
  state *s = st;
  if (s->gap0) return CSPH_OK; /* spring mode: forces only */
  for (csph_index k = 0; k < s->n; k++) {
    csph_index i = s->idx[k];
    double *xi = x + 3 * i, q = level(s, xi);
    if (q < 1 - CONTACT) continue; /* inside: free */
    /* Back onto the surface along its normal: Newton steps on q(x) = 1 along grad q (a
       radial projection would push particles along the surface as well). */
    double nrm[3];
    for (int it = 0; it < 8 && q > 1; it++) {
      double g2 = 0;
      for (int d = 0; d < 3; d++) {
        nrm[d] = 2 * (xi[d] - s->centre[d]) / (s->axes[d] * s->axes[d]);
        g2 += nrm[d] * nrm[d];
      }
      for (int d = 0; d < 3; d++) xi[d] -= (q - 1) * nrm[d] / g2;
      q = level(s, xi);
    }
    for (int d = 0; d < 3; d++) nrm[d] = (xi[d] - s->centre[d]) / (s->axes[d] * s->axes[d]);
    double nn = csph_v3_norm(nrm);
    for (int d = 0; d < 3; d++) nrm[d] /= nn;
    double *w[2] = {v ? v + 3 * i : NULL, a ? a + 3 * i : NULL};
    for (int m = 0; m < 2; m++) {
      if (w[m] == NULL) continue;
      double out = csph_v3_dot(w[m], nrm);
      if (out > 0)
        for (int d = 0; d < 3; d++) w[m][d] -= out * nrm[d];
    }
    s->projections++;
  }
  return CSPH_OK;
}

static int commit(csph_ctx *ctx, void *st, const csph_mech_stage *stage) {
  (void)ctx;
  state *s = st;
  s->contacts = 0;
  if (s->gap0) return CSPH_OK;
  for (csph_index k = 0; k < s->n; k++)
    s->contacts += level(s, stage->x + 3 * s->idx[k]) > 1 - CONTACT;
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  const state *s = st;
  const csph_api *api = ctx->api;
  static const char *cn[3] = {"center.x", "center.y", "center.z"},
                    *an[3] = {"semi_axis.x", "semi_axis.y", "semi_axis.z"};
  for (int q = 0; q < 3; q++) {
    CSPH_TRY(api->metric(ctx, cn[q], s->centre[q]));
    CSPH_TRY(api->metric(ctx, an[q], s->axes[q]));
  }
  CSPH_TRY(api->metric(ctx, "held", (double)s->n));
  if (s->gap0) return CSPH_OK; /* springs: no contact to count */
  CSPH_TRY(api->metric(ctx, "contacts", (double)s->contacts));
  return api->metric(ctx, "projections", (double)s->projections);
}

static void destroy(void *st) {
  state *s = st;
  if (s) {
    free(s->idx);
    free(s->area);
    free(s->gap0);
  }
  free(s);
}

/* The sliding support's springs and dashpots, along the ellipsoid's normal (the contact,
   alpha = 0, sets no limit: it projects). */
static int stable_step(csph_ctx *ctx, void *st, const csph_mech_stage *stage, const double *mass,
                       double *dt) {
  const state *s = st;
  *dt = s->gap0 ? bc_spring_step(stage, s->idx, s->area, s->n, s->c.alpha, s->c.beta, mass)
                : INFINITY;
  return ctx->api->reduce(ctx, CSPH_MIN, dt, 1);
}

static const csph_bc_fn fn = {forces, constrain, commit, stable_step};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "bc/pericardium",
    .kind = CSPH_KIND_BC,
    .summary = "Ellipsoid pericardium: epicardial particles slide along a fitted bounding "
               "ellipsoid and never leave it",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .requires = requires,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
    .iface_name = CSPH_BC_IFACE,
    .iface_version = CSPH_BC_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
