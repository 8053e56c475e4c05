/* Shared by the boundary-condition plug-ins; see bc.h. */
#include "bc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int bc_select(csph_ctx *ctx, const bc_select_cfg *c, bc_held *h) {
  const csph_api *api = ctx->api;
  h->ctx = ctx;
  csph_view X;
  CSPH_TRY(api->field(ctx, "X", CSPH_READ, &X));
  h->X = X.data;
  double nrm[3] = {c->plane_normal[0], c->plane_normal[1], c->plane_normal[2]};
  double nn = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
  const double *set_normals = NULL;
  if (c->set) {
    csph_set s;
    CSPH_TRY(api->set_get(ctx, c->set, c->components == BC_NORMAL && nn == 0 ? CSPH_SET_SURFACE : 0,
                          &s));
    h->n = s.n;
    h->idx = malloc(sizeof *h->idx * (size_t)(s.n ? s.n : 1));
    if (h->idx == NULL) return CSPH_ERR_NOMEM;
    memcpy(h->idx, s.index, sizeof *h->idx * (size_t)s.n);
    set_normals = s.normal;
  } else {
    if (nn == 0)
      return api->error(ctx, CSPH_ERR_INPUT,
                        "give a set, or a plane_normal (and plane_point, "
                        "tolerance) selecting the held particles");
    if (!(c->tolerance > 0))
      return api->error(ctx, CSPH_ERR_INPUT, "selecting by plane needs a tolerance > 0");
    h->idx = malloc(sizeof *h->idx * (size_t)(X.n ? X.n : 1));
    if (h->idx == NULL) return CSPH_ERR_NOMEM;
    for (csph_index i = 0; i < X.n; i++) {
      const double *x = h->X + 3 * i;
      double d = ((x[0] - c->plane_point[0]) * nrm[0] + (x[1] - c->plane_point[1]) * nrm[1] +
                  (x[2] - c->plane_point[2]) * nrm[2]) /
                 nn;
      if (fabs(d) <= c->tolerance) h->idx[h->n++] = i;
    }
  }
  if (h->n == 0) return api->error(ctx, CSPH_ERR_INPUT, "the selection holds no particle");
  if (c->components != BC_ALL) {
    h->dir = malloc(sizeof *h->dir * 3 * (size_t)h->n);
    if (h->dir == NULL) return CSPH_ERR_NOMEM;
    for (csph_index k = 0; k < h->n; k++) {
      double *d = h->dir + 3 * k;
      d[0] = d[1] = d[2] = 0;
      if (c->components >= BC_X) {
        d[c->components - BC_X] = 1;
      } else if (nn > 0) {
        for (int q = 0; q < 3; q++) d[q] = nrm[q] / nn;
      } else if (set_normals) {
        memcpy(d, set_normals + 3 * k, 3 * sizeof *d);
      } else {
        return api->error(ctx, CSPH_ERR_INPUT,
                          "components: normal needs a plane_normal or a "
                          "surface set");
      }
    }
  }
  return CSPH_OK;
}

void bc_held_free(bc_held *h) {
  free(h->idx);
  free(h->dir);
  h->idx = NULL;
  h->dir = NULL;
}

void bc_impose(const bc_held *h, const double u[3], const double du[3], double *x, double *v,
               double *a) {
  for (csph_index k = 0; k < h->n; k++) {
    csph_index i = h->idx[k];
    const double *X = h->X + 3 * i;
    if (h->dir == NULL) {
      for (int q = 0; q < 3; q++) {
        if (x) x[3 * i + q] = X[q] + u[q];
        if (v) v[3 * i + q] = du[q];
        if (a) a[3 * i + q] = 0;
      }
      continue;
    }
    const double *d = h->dir + 3 * k;
    double ex = 0, ev = 0, ea = 0;
    for (int q = 0; q < 3; q++) {
      if (x) ex += (x[3 * i + q] - X[q] - u[q]) * d[q];
      if (v) ev += (v[3 * i + q] - du[q]) * d[q];
      if (a) ea += a[3 * i + q] * d[q];
    }
    for (int q = 0; q < 3; q++) {
      if (x) x[3 * i + q] -= ex * d[q];
      if (v) v[3 * i + q] -= ev * d[q];
      if (a) a[3 * i + q] -= ea * d[q];
    }
  }
}

double bc_spring_step(const csph_mech_stage *st, const csph_index *idx, const double *area,
                      csph_index n, double alpha, double beta, const double *mass) {
  if (st->quasi_static || !(alpha > 0 || beta > 0)) return INFINITY;
  double rate = 0;
  for (csph_index k = 0; k < n; k++) {
    double m = mass[idx[k]];
    rate = fmax(rate, fmax(sqrt(alpha * area[k] / m), beta * area[k] / m));
  }
  return rate > 0 ? 2 / rate : INFINITY;
}
