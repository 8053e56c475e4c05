/*
 * The local frame of a ventricular wall on any cloud, by the Laplace-Dirichlet rule (Bayer et
 * al., Ann Biomed Eng 40 (2012) 2243), for the rule-based fibres of geometry/fibres_helix:
 *   transmural  phi: Laplace's equation with phi = 0 on the `endo` set, 1 on `epi`;
 *   apico-basal psi: Laplace's equation with psi = 1 on `base`, 0 on the apex (the `apex` set,
 *               else the epicardial particle deepest below the base along the base's mean
 *               outward normal, nearest its axis, with its neighbours);
 *   e_t = grad phi / |grad phi|, e_long = grad psi without its e_t part (normalised; where
 *   grad psi is within 3 deg of e_t, as about the apex, the mean of grad psi over the wall
 *   instead, counted in the metric axis_fallback), and e_circ = e_long x e_t, so that
 *   e_circ x e_long = e_t points outwards.
 * No-flux elsewhere. The Laplacian is the EP's positive operator (ep/mitchell_schaeffer,
 * correction positive, isotropic): non-negative weights exact for quadratic fields, so that
 * phi and psi stay within [0, 1] (a maximum principle). The systems are solved by BiCGSTAB with
 * a Jacobi preconditioner; gradients are the corrected SPH gradients.
 * One rule for one ventricle: for two, the LV and RV potentials of Bayer et al. would be
 * needed, which this plug-in does not do.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/diffusion.h"

typedef struct cfg {
  const char *endo, *epi, *base, *apex;
  double tolerance;
  int64_t max_iterations;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING("endo", cfg, endo, "endo", "Set where the transmural potential is 0."),
    CSPH_PARAM_STRING("epi", cfg, epi, "epi", "Set where the transmural potential is 1."),
    CSPH_PARAM_STRING("base", cfg, base, "base", "Set where the apico-basal potential is 1."),
    CSPH_PARAM_STRING("apex", cfg, apex, NULL,
                      "Set where the apico-basal potential is 0 (default: the epicardial "
                      "particle deepest below the base along its normal, nearest its axis, and its "
                      "neighbours)."),
    CSPH_PARAM_REAL_F("tolerance", cfg, tolerance, "1e-10", NULL, 0, 1,
                      "Relative residual at which the linear solves stop.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_INT("max_iterations", cfg, max_iterations, "20000", 1, 1e9,
                   "BiCGSTAB iterations allowed per solve; more is an error."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"transmural", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Transmural potential phi: 0 on the endocardium, 1 on the epicardium."},
    {"e_circ", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Circumferential unit vector e_long x e_t."},
    {"e_long", CSPH_VEC3, CSPH_PER_PARTICLE, NULL,
     "Longitudinal unit vector (apex to base), normal to e_t."},
    {"apicobasal", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Apico-basal potential psi: 0 at the apex, 1 on the base.", CSPH_FF_OPTIONAL},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {NULL},
};

typedef struct state {
  const cfg *c;
  csph_index fallback; /* particles whose e_long came from the long axis */
  int iterations[2];
  double residual[2];
} state;

static int create(csph_ctx *ctx, const void *config, void **out) {
  (void)ctx;
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  s->c = config;
  *out = s;
  return CSPH_OK;
}

/* Solves L u = 0 on the free rows, u given on the fixed ones, from u. Returns the
   iterations, or -1 when it did not reach tol; *res_out is the relative residual. */
static int solve_laplace(const diff_matrix *m, const unsigned char *fixed, double *u, double tol,
                         int max_it, double *res_out, double *work, double *b) {
  double bn = 0;
  for (csph_index i = 0; i < m->n; i++) {
    b[i] = fixed[i] ? u[i] : 0;
    bn += b[i] * b[i];
  }
  bn = bn > 0 ? sqrt(bn) : 1;
  diff_solve_report rep;
  diff_solve(m, 0, 1, fixed, b, u, 0, tol, max_it, work, &rep);
  *res_out = rep.residual / bn;
  return rep.converged ? rep.iterations : -1;
}

static int get_set(csph_ctx *ctx, const char *name, const char *what, unsigned need,
                   csph_set *out) {
  int rc = ctx->api->set_get(ctx, name, need, out);
  if (rc != CSPH_OK || out->n == 0)
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the %s set '%s' %s (the geometry must tag it, e.g. a surface patch)",
                           what, name, rc != CSPH_OK ? "does not exist" : "is empty");
  return CSPH_OK;
}

static void gradient(const csph_neighbours *nb, const csph_corrected *cg, const double *V,
                     const double *u, double *g) {
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < nb->n; i++) {
    double s[3] = {0, 0, 0};
    for (int64_t q = nb->offset[i]; q < nb->offset[i + 1]; q++) {
      double w = V[nb->j[q]] * (u[nb->j[q]] - u[i]);
      for (int a = 0; a < 3; a++) s[a] += w * cg->g[3 * q + a];
    }
    memcpy(g + 3 * i, s, sizeof s);
  }
}

static int init(csph_ctx *ctx, void *state_) {
  state *s = state_;
  const cfg *c = s->c;
  const csph_api *api = ctx->api;
  csph_view X, V, T, EC, EL, PSI;
  CSPH_TRY(api->field(ctx, "X", CSPH_READ, &X));
  CSPH_TRY(api->field(ctx, "volume", CSPH_READ, &V));
  CSPH_TRY(api->field(ctx, "transmural", CSPH_READ | CSPH_WRITE, &T));
  CSPH_TRY(api->field(ctx, "e_circ", CSPH_READ | CSPH_WRITE, &EC));
  CSPH_TRY(api->field(ctx, "e_long", CSPH_READ | CSPH_WRITE, &EL));
  CSPH_TRY(api->field(ctx, "apicobasal", CSPH_READ | CSPH_WRITE, &PSI));
  csph_set endo, epi, base, apex = {0};
  CSPH_TRY(get_set(ctx, c->endo, "endo", 0, &endo));
  CSPH_TRY(get_set(ctx, c->epi, "epi", 0, &epi));
  CSPH_TRY(get_set(ctx, c->base, "base", CSPH_SET_SURFACE, &base));
  if (c->apex) CSPH_TRY(get_set(ctx, c->apex, "apex", 0, &apex));
  const csph_neighbours *nb;
  const csph_corrected *cg;
  CSPH_TRY(api->neighbours(ctx, NULL, &nb));
  CSPH_TRY(api->corrected(ctx, nb, &cg));
  const double *x = X.data, *vol = V.data;
  csph_index n = nb->n;

  diff_matrix m = {0};
  csph_index bad = -1;
  double *D = malloc(sizeof *D * 6 * (size_t)(n ? n : 1)); /* the Laplacian: D = I */
  if (D == NULL) return CSPH_ERR_NOMEM;
  for (csph_index i = 0; i < n; i++)
    for (int k = 0; k < 6; k++) D[6 * i + k] = k < 3 ? 1.0 : 0.0;
  int rc =
      diff_assemble(&m, DIFF_PAIR, DIFF_CORRECT_POSITIVE, nb, x, vol, D, NULL, NULL, 0, 1, &bad);
  free(D);
  if (rc != CSPH_OK) diff_free(&m);
  if (rc == CSPH_ERR_INPUT)
    return api->fail_at(ctx, rc, bad, "check the cloud and the support radius",
                        "a particle has no neighbours");
  if (rc != CSPH_OK) return rc;
  unsigned char *fixed = calloc((size_t)n, 1);
  double *phi = malloc(sizeof(double) * (size_t)n), *psi = malloc(sizeof(double) * (size_t)n);
  double *work = malloc(sizeof(double) * 10 * (size_t)n); /* the solver's 9 n, and b */
  double *gphi = malloc(sizeof(double) * 3 * (size_t)n),
         *gpsi = malloc(sizeof(double) * 3 * (size_t)n);
  if (!fixed || !phi || !psi || !work || !gphi || !gpsi) rc = CSPH_ERR_NOMEM;

  /* Transmural. */
  for (csph_index i = 0; rc == CSPH_OK && i < n; i++) phi[i] = 0.5;
  for (csph_index k = 0; rc == CSPH_OK && k < endo.n; k++) {
    fixed[endo.index[k]] = 1;
    phi[endo.index[k]] = 0;
  }
  for (csph_index k = 0; rc == CSPH_OK && k < epi.n; k++) {
    csph_index i = epi.index[k];
    if (fixed[i]) {
      rc = api->fail_at(ctx, CSPH_ERR_INPUT, i,
                        "the wall is thinner than the particle spacing here: refine the cloud",
                        "particle in both the '%s' and the '%s' set", c->endo, c->epi);
      break;
    }
    fixed[i] = 1;
    phi[i] = 1;
  }
  if (rc == CSPH_OK) {
    s->iterations[0] = solve_laplace(&m, fixed, phi, c->tolerance, (int)c->max_iterations,
                                     &s->residual[0], work, work + 9 * (size_t)n);
    if (s->iterations[0] < 0)
      rc = api->error(ctx, CSPH_ERR_NUMERIC,
                      "the transmural solve did not converge: relative residual %g after %lld "
                      "iterations (raise max_iterations, or check that the sets '%s' and '%s' "
                      "bound the wall)",
                      s->residual[0], (long long)c->max_iterations, c->endo, c->epi);
  }
  /* Apico-basal. */
  if (rc == CSPH_OK) {
    memset(fixed, 0, (size_t)n);
    double cb[3] = {0, 0, 0};
    for (csph_index k = 0; k < base.n; k++)
      for (int a = 0; a < 3; a++) cb[a] += x[3 * base.index[k] + a] / base.n;
    for (csph_index i = 0; i < n; i++) psi[i] = 0.5;
    for (csph_index k = 0; k < base.n; k++) {
      fixed[base.index[k]] = 1;
      psi[base.index[k]] = 1;
    }
    csph_index ia = -1;
    if (c->apex) {
      for (csph_index k = 0; k < apex.n; k++) {
        csph_index i = apex.index[k];
        if (fixed[i]) {
          rc = api->fail_at(ctx, CSPH_ERR_INPUT, i, NULL, "particle in both the apex and the base");
          break;
        }
        fixed[i] = 1;
        psi[i] = 0;
      }
    } else {
      /* The apex: of the epicardial particles within half a smoothing length of the deepest
         below the base (along the base's mean normal), the one nearest the axis through the
         base's centroid. */
      double nb_[3] = {0, 0, 0};
      for (csph_index k = 0; k < base.n; k++)
        for (int a = 0; a < 3; a++) nb_[a] += base.area[k] * base.normal[3 * k + a];
      double nn = csph_v3_norm(nb_), far = -INFINITY, lateral = INFINITY;
      for (int a = 0; a < 3; a++) nb_[a] = nn > 0 ? nb_[a] / nn : 0;
      for (int pass = 0; pass < 2; pass++)
        for (csph_index k = 0; k < epi.n; k++) {
          csph_index i = epi.index[k];
          double rel[3] = {x[3 * i] - cb[0], x[3 * i + 1] - cb[1], x[3 * i + 2] - cb[2]};
          double depth = -csph_v3_dot(rel, nb_);
          if (pass == 0) {
            far = fmax(far, depth);
            continue;
          }
          if (depth < far - 0.5 * nb->h[i]) continue;
          for (int a = 0; a < 3; a++) rel[a] += depth * nb_[a];
          double l = csph_v3_norm(rel);
          if (l < lateral) {
            lateral = l;
            ia = i;
          }
        }
      if (fixed[ia])
        rc = api->fail_at(ctx, CSPH_ERR_INPUT, ia, "name an `apex` set",
                          "the apex found lies on the base");
      fixed[ia] = 1;
      psi[ia] = 0;
      for (int64_t q = nb->offset[ia]; q < nb->offset[ia + 1]; q++)
        if (!fixed[nb->j[q]]) {
          fixed[nb->j[q]] = 1;
          psi[nb->j[q]] = 0;
        }
    }
    if (rc == CSPH_OK) {
      s->iterations[1] = solve_laplace(&m, fixed, psi, c->tolerance, (int)c->max_iterations,
                                       &s->residual[1], work, work + 9 * (size_t)n);
      if (s->iterations[1] < 0)
        rc = api->error(ctx, CSPH_ERR_NUMERIC,
                        "the apico-basal solve did not converge: relative residual %g after "
                        "%lld iterations (raise max_iterations)",
                        s->residual[1], (long long)c->max_iterations);
    }
  }
  /* The frame. */
  if (rc == CSPH_OK) {
    gradient(nb, cg, vol, phi, gphi);
    gradient(nb, cg, vol, psi, gpsi);
    double *t = T.data, *ec = EC.data, *el = EL.data;
    csph_index degenerate = -1, fallback = 0;
    double axis[3] = {0, 0, 0}; /* the mean apico-basal gradient */
    for (csph_index i = 0; i < n; i++)
      for (int a = 0; a < 3; a++) axis[a] += vol[i] * gpsi[3 * i + a];
#pragma omp parallel for schedule(static)
    for (csph_index i = 0; i < n; i++) {
      double et[3], k[3], l[3];
      memcpy(et, gphi + 3 * i, sizeof et);
      memcpy(k, gpsi + 3 * i, sizeof k);
      double ne = csph_v3_norm(et);
      if (!(ne > 0)) {
#pragma omp atomic write
        degenerate = i;
        continue;
      }
      for (int a = 0; a < 3; a++) et[a] /= ne;
      /* Where grad psi is (nearly) along e_t, as about the apex, the long axis stands in for
         it, and where that too is along e_t, any direction normal to e_t. */
      for (int pass = 0; pass < 3; pass++) {
        const double unit_x[3] = {1, 0, 0}, unit_y[3] = {0, 1, 0};
        const double *dir = pass == 0 ? k : pass == 1 ? axis : fabs(et[0]) < 0.9 ? unit_x : unit_y;
        double d = csph_v3_dot(dir, et);
        for (int a = 0; a < 3; a++) l[a] = dir[a] - d * et[a];
        double nl = csph_v3_norm(l);
        if (nl > 0.05 * csph_v3_norm(dir)) {
          for (int a = 0; a < 3; a++) l[a] /= nl;
          if (pass > 0) {
#pragma omp atomic
            fallback++;
          }
          break;
        }
      }
      double cc[3];
      csph_v3_cross(l, et, cc);
      t[i] = fmin(1, fmax(0, phi[i]));
      memcpy(ec + 3 * i, cc, sizeof cc);
      memcpy(el + 3 * i, l, sizeof l);
      if (PSI.data) ((double *)PSI.data)[i] = psi[i];
    }
    if (degenerate >= 0)
      rc = api->fail_at(ctx, CSPH_ERR_NUMERIC, degenerate,
                        "the transmural potential is flat here; check the endo and epi sets",
                        "no local frame");
    s->fallback = fallback;
  }
  if (rc == CSPH_OK)
    api->log(ctx, CSPH_LOG_INFO,
             "Laplace-Dirichlet frame: transmural solve %d iterations (residual %.1e), "
             "apico-basal %d (%.1e); %lld of %d rows without a positive stencil",
             s->iterations[0], s->residual[0], s->iterations[1], s->residual[1],
             (long long)m.infeasible, (int)n);
  free(fixed);
  free(phi);
  free(psi);
  free(work);
  free(gphi);
  free(gpsi);
  diff_free(&m);
  return rc;
}

static int finalize(csph_ctx *ctx, void *state_) {
  const state *s = state_;
  CSPH_TRY(ctx->api->metric(ctx, "transmural_iterations", s->iterations[0]));
  CSPH_TRY(ctx->api->metric(ctx, "apicobasal_iterations", s->iterations[1]));
  CSPH_TRY(ctx->api->metric(ctx, "axis_fallback", (double)s->fallback));
  return CSPH_OK;
}

static void destroy(void *state_) { free(state_); }

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "geometry/laplace_frame",
    .kind = CSPH_KIND_FIBRES,
    .summary = "The wall's local frame on any cloud by the Laplace-Dirichlet rule (transmural "
               "and apico-basal potentials), for geometry/fibres_helix",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
