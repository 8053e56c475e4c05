/*
 * Cavity volume of a lid-closed cavity (MODEL.md 2.4), by the divergence theorem:
 *   V = 1/3 [ sum_{i in wall} x_i . (-J F^-T N_i A0_i)  +  flux of x through the lid ],
 * with N the wall's outward normals (so -N points out of the cavity). The lid is the fan of
 * triangles from the centroid of the rim (the wall particles that are also in the lid set,
 * ordered by angle around the lid's normal) to consecutive rim particles.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

typedef struct rim_key {
  double angle;
  csph_index i;
} rim_key;

static int cmp_key(const void *a, const void *b) {
  double x = ((const rim_key *)a)->angle, y = ((const rim_key *)b)->angle;
  return (x > y) - (x < y);
}

int tl_cavity_setup(tl_state *s) {
  const csph_api *api = s->ctx->api;
  csph_set wall;
  CSPH_TRY(api->set_get(s->ctx, s->cfg.cavity_set, CSPH_SET_SURFACE, &wall));
  s->n_cav = wall.n;
  s->cav_idx = wall.index;
  s->cav_N = wall.normal;
  s->cav_A = wall.area;
  if (s->cfg.lid_set == NULL) return CSPH_OK;
  csph_set lid;
  CSPH_TRY(api->set_get(s->ctx, s->cfg.lid_set, 0, &lid));
  /* The rim: members of both sets (both lists are sorted). */
  rim_key *keys = malloc(sizeof *keys * (size_t)(wall.n ? wall.n : 1));
  s->rim = malloc(sizeof *s->rim * (size_t)(wall.n ? wall.n : 1));
  if (!keys || !s->rim) {
    free(keys);
    return CSPH_ERR_NOMEM;
  }
  csph_index a = 0, b = 0, m = 0;
  while (a < wall.n && b < lid.n) {
    if (wall.index[a] < lid.index[b])
      a++;
    else if (wall.index[a] > lid.index[b])
      b++;
    else {
      keys[m++].i = wall.index[a];
      a++;
      b++;
    }
  }
  if (m < 3) {
    free(keys);
    return api->error(s->ctx, CSPH_ERR_INPUT,
                      "the cavity's lid: sets '%s' and '%s' share %d particle(s); a rim needs 3 "
                      "or more",
                      s->cfg.cavity_set, s->cfg.lid_set, (int)m);
  }
  /* The lid's normal: its set's mean normal if it has normals, else the rim plane's normal
     oriented away from the wall's centroid. */
  double c[3] = {0, 0, 0}, nrm[3] = {0, 0, 0};
  for (csph_index k = 0; k < m; k++)
    for (int q = 0; q < 3; q++) c[q] += s->X[3 * keys[k].i + q] / m;
  if (lid.normal) {
    for (csph_index k = 0; k < lid.n; k++)
      for (int q = 0; q < 3; q++) nrm[q] += lid.normal[3 * k + q];
  } else { /* away from the wall's centroid */
    double w[3] = {0, 0, 0};
    for (csph_index k = 0; k < wall.n; k++)
      for (int q = 0; q < 3; q++) w[q] += s->X[3 * wall.index[k] + q] / wall.n;
    for (int q = 0; q < 3; q++) nrm[q] = c[q] - w[q];
  }
  double nn = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
  for (int q = 0; q < 3; q++) nrm[q] /= nn;
  double t1[3] = {fabs(nrm[0]) < 0.9 ? 1 : 0, fabs(nrm[0]) < 0.9 ? 0 : 1, 0}, t2[3];
  double d = t1[0] * nrm[0] + t1[1] * nrm[1] + t1[2] * nrm[2];
  for (int q = 0; q < 3; q++) t1[q] -= d * nrm[q];
  double m1 = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
  for (int q = 0; q < 3; q++) t1[q] /= m1;
  t2[0] = nrm[1] * t1[2] - nrm[2] * t1[1];
  t2[1] = nrm[2] * t1[0] - nrm[0] * t1[2];
  t2[2] = nrm[0] * t1[1] - nrm[1] * t1[0];
  for (csph_index k = 0; k < m; k++) {
    const double *x = s->X + 3 * keys[k].i;
    double r[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};
    keys[k].angle = atan2(r[0] * t2[0] + r[1] * t2[1] + r[2] * t2[2],
                          r[0] * t1[0] + r[1] * t1[1] + r[2] * t1[2]);
  }
  qsort(keys, (size_t)m, sizeof *keys, cmp_key); /* counter-clockwise seen from +nrm */
  for (csph_index k = 0; k < m; k++) s->rim[k] = keys[k].i;
  s->n_rim = m;
  free(keys);
  return CSPH_OK;
}

double tl_cavity_volume(const tl_state *s, const double *x) {
  double v = 0;
#pragma omp parallel for reduction(+ : v) schedule(static)
  for (csph_index k = 0; k < s->n_cav; k++) {
    csph_index i = s->cav_idx[k];
    double cof[9];
    m3_cof(s->F + 9 * i, cof); /* J F^-T */
    const double *N = s->cav_N + 3 * k, *xi = x + 3 * i;
    for (int q = 0; q < 3; q++)
      v -=
          xi[q] * s->cav_A[k] * (cof[3 * q] * N[0] + cof[3 * q + 1] * N[1] + cof[3 * q + 2] * N[2]);
  }
  if (s->n_rim >= 3) {
    double c[3] = {0, 0, 0};
    for (csph_index k = 0; k < s->n_rim; k++)
      for (int q = 0; q < 3; q++) c[q] += x[3 * s->rim[k] + q] / s->n_rim;
    for (csph_index k = 0; k < s->n_rim; k++) {
      const double *a = x + 3 * s->rim[k], *b = x + 3 * s->rim[(k + 1) % s->n_rim];
      double u[3] = {a[0] - c[0], a[1] - c[1], a[2] - c[2]},
             w[3] = {b[0] - c[0], b[1] - c[1], b[2] - c[2]};
      double area[3] = {0.5 * (u[1] * w[2] - u[2] * w[1]), 0.5 * (u[2] * w[0] - u[0] * w[2]),
                        0.5 * (u[0] * w[1] - u[1] * w[0])};
      for (int q = 0; q < 3; q++) v += (c[q] + a[q] + b[q]) / 3 * area[q];
    }
  }
  return v / 3;
}
