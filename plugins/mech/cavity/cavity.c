/*
 * mech/cavity: a lid-closed cavity (an LV, an RV) of the mechanics, as its own scene
 * instance `<name>` with the global fields `<name>.volume` and `<name>.flow` (dV/dt), and
 * the follower load of `<name>.pressure` on its wall.
 *
 * Volume (MODEL.md 2.4), by the divergence theorem over the wall and the lid:
 *   V = 1/3 [ sum_{i in wall} x_i . (-J F^-T N_i A0_i)  +  flux of x through the lid ],
 * with N the wall's outward normals (so -N points out of the cavity). The lid is the fan of
 * triangles from the centroid of the rim (the wall particles that are also in the lid set,
 * ordered as a closed tour along the lid's edge, rim_tour) to consecutive rim particles; the
 * flux of x through the fan does not depend on where in the rim's plane its centre lies, so a
 * crescent (an RV's lid), whose centroid may lie outside it, is closed as well. The flow Q = dV/dt
 * is the time derivative of that formula (with dF/dt where the mechanics gives it; else the
 * flux of v through the same surface); in a quasi-static solve, whose velocities are
 * pseudo-velocities, it is (V - V_last) / dt over the scene step instead.
 *
 * Pressure: at every integrator stage the cavity asks the provider of `<name>.pressure` for
 * p(t, V, Q) through its csph_pressure interface (a circulation model, a prescribed curve),
 * so that the load follows the stage's volume; a provider without that interface is read
 * as the field's value after its last step; no provider: no load. The load on the wall is
 * f_i = -p cof(F_i) N_i A0_i (Nanson). While the provider's pressure is stiff in V (shut
 * valves), the cavity's volume mode gets a fraction `volume_damping` of its critical damping,
 * -eta Q, eta = 2 zeta sqrt(|dp/dV| / M), M = sum_i |a_i|^2 / m_i: a closing valve stops the
 * blood, and a stiff spring alone would throw the wall back.
 *
 * For a mechanics that takes the load implicitly (csph_bc_fn.mode, mech/tlsph's cavity_scheme
 * implicit) the cavity describes each stage's load (the area vectors, p, Q, its flow as a
 * functional of a velocity field) and solves the backward-Euler pressure of its volume mode
 * with the provider's own law (mode_solve).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#include "../../common/beat.h"

typedef struct cfg {
  const char *wall, *lid;
  double damping;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_STRING_F("wall", cfg, wall, NULL,
                        "Surface set of the cavity's wall (e.g. endo); its normals point out of "
                        "the tissue, into the cavity.",
                        CSPH_PF_REQUIRED),
    CSPH_PARAM_STRING("lid", cfg, lid, NULL,
                      "Set whose common particles with the wall form the rim of the lid that "
                      "closes the cavity (e.g. base); absent: the wall is closed."),
    CSPH_PARAM_REAL("volume_damping", cfg, damping, "0.5", NULL, 0, 10,
                    "Damping ratio of the cavity's volume mode while its pressure is stiff in V "
                    "(dp/dV < 0: shut valves): the wall's rebound off the shut cavity's blood "
                    "is absorbed like a closing valve's, not reflected (0.5 absorbs 84% of it; "
                    "0: none). It costs no step: its rate stays at the mode's frequency."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"{instance}.volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3",
     "Volume of the cavity, of the mechanics' state at the end of each step."},
    {"{instance}.flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s",
     "dV/dt of the cavity (negative while ejecting), of the same state."},
    {"{instance}.wall_pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "The pressure the wall carried at the end of each step: coupled implicitly, the one the "
     "mechanics' solve chose; explicitly, the provider's at the step's final volume and flow. "
     "A circulation switches its valves on it."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"{instance}.pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Pressure in the cavity, from a circulation model or a prescribed curve.", CSPH_FF_OPTIONAL},
    {"{instance}.phase", CSPH_SCALAR, CSPH_GLOBAL, NULL,
     "The phase from a circulation model's valves (0 filling, 1 isovolumetric contraction, 2 "
     "ejection, 3 isovolumetric relaxation): with the beat, the cavity's beat metrics.",
     CSPH_FF_OPTIONAL},
    {"{instance}.beat", CSPH_SCALAR, CSPH_GLOBAL, NULL, "The beat in progress (0, 1, ...).",
     CSPH_FF_OPTIONAL},
    {NULL},
};

typedef struct state {
  cfg c;
  const char *name;
  const double *X;
  csph_index n_wall, n_rim;
  const csph_index *idx;
  const double *N, *A;
  csph_index *rim;
  double *g_volume, *g_flow, *g_wall_pressure;
  const double *g_pressure, *g_phase, *g_beat;
  csph_instance_view provider;
  double volume0, volume_last, v_min, v_max, p_last;
  double mobility; /* sum_i |a_i|^2 / m_i of the wall (m^4/kg), from the last stable_step, which
                      the mechanics asks before every step: the step limit and volume_damping */
  /* The last stage's load, for a mechanics that takes it implicitly (mode): the wall's area
     vectors a_i = cof(F_i) N_i A0_i, p, Q, dp/dV and dp/dQ (volume damping included), and the
     mechanics' correction of p. Only with a provider that gives the derivatives. */
  double *area;
  csph_bc_mode last;
  double V_stage; /* the last stage's volume */
  double correction;
  int implicit;      /* the mechanics takes the load implicitly (it asked for the mode) */
  beat_tracker beat; /* with a circulation's phase and beat */
} state;

typedef struct rim_key {
  double angle;
  double p[2]; /* in the lid's plane, about the rim's centroid */
  csph_index i;
} rim_key;

static int cmp_key(const void *a, const void *b) {
  double x = ((const rim_key *)a)->angle, y = ((const rim_key *)b)->angle;
  return (x > y) - (x < y);
}

static double rim_dist(const rim_key *a, const rim_key *b) {
  return hypot(a->p[0] - b->p[0], a->p[1] - b->p[1]);
}

/* The rim as a closed tour along the lid's edge. Sorted by angle about the centroid it is
   right for a rim that is star-shaped about it (an LV's), not for a crescent (an RV's, which
   wraps around the septum): there the angle order zigzags between the two arcs. 2-opt moves
   (reverse a stretch wherever that shortens the tour) untangle it: a tour along a densely
   sampled closed curve is the shortest through its points, and shortening removes every
   crossing. Then counter-clockwise seen from the lid's normal. */
static void rim_tour(rim_key *k, csph_index m) {
  qsort(k, (size_t)m, sizeof *k, cmp_key);
  for (int pass = 0; pass < 100; pass++) {
    int moved = 0;
    for (csph_index a = 0; a + 2 < m; a++)
      for (csph_index b = a + 2; b < m; b++) {
        csph_index b1 = (b + 1) % m;
        if (b1 == a) continue;
        double now = rim_dist(&k[a], &k[a + 1]) + rim_dist(&k[b], &k[b1]);
        double swapped = rim_dist(&k[a], &k[b]) + rim_dist(&k[a + 1], &k[b1]);
        if (swapped < now * (1 - 1e-12)) {
          for (csph_index x = a + 1, y = b; x < y; x++, y--) {
            rim_key t = k[x];
            k[x] = k[y];
            k[y] = t;
          }
          moved = 1;
        }
      }
    if (!moved) break;
  }
  double area2 = 0;
  for (csph_index a = 0; a < m; a++) {
    const double *p = k[a].p, *q = k[(a + 1) % m].p;
    area2 += p[0] * q[1] - p[1] * q[0];
  }
  if (area2 < 0)
    for (csph_index x = 0, y = m - 1; x < y; x++, y--) {
      rim_key t = k[x];
      k[x] = k[y];
      k[y] = t;
    }
}

static int setup(csph_ctx *ctx, state *s) {
  const csph_api *api = ctx->api;
  csph_set wall;
  CSPH_TRY(api->set_get(ctx, s->c.wall, CSPH_SET_SURFACE, &wall));
  s->n_wall = wall.n;
  s->idx = wall.index;
  s->N = wall.normal;
  s->A = wall.area;
  if (s->c.lid == NULL) return CSPH_OK;
  csph_set lid;
  CSPH_TRY(api->set_get(ctx, s->c.lid, 0, &lid));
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
    return api->error(
        ctx, CSPH_ERR_INPUT,
        "the lid: sets '%s' (wall) and '%s' (lid) share %d particle(s); a rim needs 3 "
        "or more",
        s->c.wall, s->c.lid, (int)m);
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
    keys[k].p[0] = r[0] * t1[0] + r[1] * t1[1] + r[2] * t1[2];
    keys[k].p[1] = r[0] * t2[0] + r[1] * t2[1] + r[2] * t2[2];
    keys[k].angle = atan2(keys[k].p[1], keys[k].p[0]);
  }
  rim_tour(keys, m); /* counter-clockwise seen from +nrm */
  for (csph_index k = 0; k < m; k++) s->rim[k] = keys[k].i;
  s->n_rim = m;
  free(keys);
  return CSPH_OK;
}

/* The flux of a (x for the volume, v for the flow) through the wall and the lid. */
static double flux(const state *s, const double *a, const double *x, const double *F) {
  double sum = 0;
#pragma omp parallel for reduction(+ : sum) schedule(static)
  for (csph_index k = 0; k < s->n_wall; k++) {
    csph_index i = s->idx[k];
    double cof[9], an[3];
    if (F)
      csph_m3_cof(F + 9 * i, cof);
    else
      csph_m3_identity(cof);
    csph_m3_apply(cof, s->N + 3 * k, an);
    sum -= s->A[k] * csph_v3_dot(a + 3 * i, an);
  }
  if (s->n_rim >= 3) {
    double c[3] = {0, 0, 0}, ac[3] = {0, 0, 0};
    for (csph_index k = 0; k < s->n_rim; k++)
      for (int q = 0; q < 3; q++) {
        c[q] += x[3 * s->rim[k] + q] / s->n_rim;
        ac[q] += a[3 * s->rim[k] + q] / s->n_rim;
      }
    for (csph_index k = 0; k < s->n_rim; k++) {
      csph_index i = s->rim[k], j = s->rim[(k + 1) % s->n_rim];
      const double *p = x + 3 * i, *q = x + 3 * j;
      double u[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]},
             w[3] = {q[0] - c[0], q[1] - c[1], q[2] - c[2]}, area[3];
      csph_v3_cross(u, w, area);
      double mean[3];
      for (int r = 0; r < 3; r++) mean[r] = (ac[r] + a[3 * i + r] + a[3 * j + r]) / 3;
      sum += 0.5 * csph_v3_dot(mean, area);
    }
  }
  return sum;
}

/* dV/dt of the volume formula itself (with dF/dt): the wall's areas change too, so that the
   flow is the rate of the published volume. The flux of v alone differs from it on a cloud
   (its area vectors do not close exactly): by 10 mL/s at 4 mm spacing in a human LV. */
static double volume_rate(const state *s, const double *x, const double *v, const double *F,
                          const double *Fdot) {
  double sum = 0;
#pragma omp parallel for reduction(+ : sum) schedule(static)
  for (csph_index k = 0; k < s->n_wall; k++) {
    csph_index i = s->idx[k];
    /* cof is quadratic in F: its derivative along Fdot is cof(F + Fdot) - cof(F) - cof(Fdot) */
    double cof[9], sum_c[9], dot_c[9], FF[9], an[3], dan[3];
    for (int q = 0; q < 9; q++) FF[q] = F[9 * i + q] + Fdot[9 * i + q];
    csph_m3_cof(F + 9 * i, cof);
    csph_m3_cof(FF, sum_c);
    csph_m3_cof(Fdot + 9 * i, dot_c);
    for (int q = 0; q < 9; q++) sum_c[q] -= cof[q] + dot_c[q];
    csph_m3_apply(cof, s->N + 3 * k, an);
    csph_m3_apply(sum_c, s->N + 3 * k, dan);
    sum -= s->A[k] * (csph_v3_dot(v + 3 * i, an) + csph_v3_dot(x + 3 * i, dan));
  }
  if (s->n_rim >= 3) {
    double c[3] = {0, 0, 0}, cv[3] = {0, 0, 0};
    for (csph_index k = 0; k < s->n_rim; k++)
      for (int q = 0; q < 3; q++) {
        c[q] += x[3 * s->rim[k] + q] / s->n_rim;
        cv[q] += v[3 * s->rim[k] + q] / s->n_rim;
      }
    for (csph_index k = 0; k < s->n_rim; k++) {
      csph_index i = s->rim[k], j = s->rim[(k + 1) % s->n_rim];
      double u[3], w[3], du[3], dw[3], area[3], d1[3], d2[3], mx[3], mv[3];
      for (int q = 0; q < 3; q++) {
        u[q] = x[3 * i + q] - c[q], w[q] = x[3 * j + q] - c[q];
        du[q] = v[3 * i + q] - cv[q], dw[q] = v[3 * j + q] - cv[q];
        mx[q] = (c[q] + x[3 * i + q] + x[3 * j + q]) / 3;
        mv[q] = (cv[q] + v[3 * i + q] + v[3 * j + q]) / 3;
      }
      csph_v3_cross(u, w, area);
      csph_v3_cross(du, w, d1);
      csph_v3_cross(u, dw, d2);
      for (int q = 0; q < 3; q++) d1[q] += d2[q];
      sum += 0.5 * (csph_v3_dot(mv, area) + csph_v3_dot(mx, d1));
    }
  }
  return sum / 3;
}

static int volume_flow(csph_ctx *ctx, const state *s, const csph_mech_stage *st, double *V,
                       double *Q) {
  double vq[2] = {flux(s, st->x, st->x, st->F) / 3,
                  st->quasi_static ? 0
                  : st->Fdot       ? volume_rate(s, st->x, st->v, st->F, st->Fdot)
                                   : flux(s, st->v, st->x, st->F)};
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, vq, 2));
  *V = vq[0];
  *Q = st->quasi_static ? (st->dt > 0 ? (vq[0] - s->volume_last) / st->dt : 0) : vq[1];
  return CSPH_OK;
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->c = *(const cfg *)config;
  csph_instance_view self;
  CSPH_TRY(ctx->api->self(ctx, &self));
  s->name = self.name;
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *st) {
  state *s = st;
  int rc = CSPH_OK;
  s->X = csph_field_data(ctx, "X", 0, &rc);
  s->g_volume = csph_field_data(ctx, "{instance}.volume", 1, &rc);
  s->g_flow = csph_field_data(ctx, "{instance}.flow", 1, &rc);
  s->g_wall_pressure = csph_field_data(ctx, "{instance}.wall_pressure", 1, &rc);
  s->g_pressure = csph_field_data(ctx, "{instance}.pressure", 0, &rc);
  s->g_phase = csph_field_data(ctx, "{instance}.phase", 0, &rc);
  s->g_beat = csph_field_data(ctx, "{instance}.beat", 0, &rc);
  if (rc != CSPH_OK) return rc;
  CSPH_TRY(setup(ctx, s));
  CSPH_TRY(ctx->api->provider(ctx, "{instance}.pressure", CSPH_PRESSURE_IFACE,
                              CSPH_PRESSURE_IFACE_VERSION, &s->provider));
  if (s->provider.iface &&
      (s->area = malloc(sizeof *s->area * 3 * (size_t)(s->n_wall ? s->n_wall : 1))) == NULL)
    return CSPH_ERR_NOMEM;
  csph_mech_stage ref = {.X = s->X, .x = s->X, .quasi_static = 1}; /* at rest: F = I, Q = 0 */
  double V, Q;
  CSPH_TRY(volume_flow(ctx, s, &ref, &V, &Q));
  s->volume0 = s->volume_last = s->v_min = s->v_max = V;
  *s->g_volume = V;
  *s->g_flow = 0;
  *s->g_wall_pressure = s->g_pressure ? *s->g_pressure : 0;
  if (s->g_phase && s->g_beat)
    beat_init(&s->beat, 1, (long)*s->g_beat, s->g_pressure ? *s->g_pressure : 0);
  if (!(V > 0))
    return ctx->api->error(ctx, CSPH_ERR_INPUT,
                           "the cavity enclosed by '%s'%s%s has volume %g m^3 at rest: check that "
                           "the wall's normals point into the cavity (out of the tissue) and "
                           "that the lid closes it",
                           s->c.wall, s->c.lid ? " and the lid on " : "", s->c.lid ? s->c.lid : "",
                           V);
  return CSPH_OK;
}

/* The damping of the volume mode for the provider's stiffness dp/dV < 0 (Pa s/m^3): a
   fraction `damping` of critical, 2 sqrt(|dp/dV| / M) for the mode's mobility M. */
static double volume_damping(const state *s, double dpdV) {
  if (!(dpdV < 0) || !(s->mobility > 0)) return 0;
  return s->c.damping * 2 * sqrt(-dpdV / s->mobility);
}

/* The flow of a velocity field u (dV/dt, linear in u), the owned particles' part. */
static int mode_flow(const void *st, const csph_mech_stage *stage, const double *u,
                     const double *Fdot_u, double *Q) {
  *Q = volume_rate(st, stage->x, u, stage->F, Fdot_u);
  return CSPH_OK;
}

static int forces(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double *f) {
  state *s = st;
  double V = NAN, Q = NAN, p = s->g_pressure ? *s->g_pressure : 0, dpdV = 0, dpdQ = 0;
  if (s->provider.iface) { /* p of the stage's own volume and flow */
    const csph_pressure_fn *fn = s->provider.iface;
    CSPH_TRY(volume_flow(ctx, s, stage, &V, &Q));
    CSPH_TRY(fn->pressure(s->provider.ctx, s->provider.state, s->name, stage->t, V, Q, &p, &dpdV,
                          &dpdQ));
    if (!stage->quasi_static) {
      double eta = volume_damping(s, dpdV);
      p -= eta * Q;
      dpdQ -= eta;
    }
  }
  if (!isfinite(p))
    return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                           "the pressure provider %s returned %g at V = %g m^3, Q = %g m^3/s",
                           s->provider.name ? s->provider.name : "(none)", p, V, Q);
  s->p_last = p;
  s->V_stage = V;
  s->correction = 0;
  double *area = s->area && !stage->quasi_static ? s->area : NULL;
  s->last = (csph_bc_mode){.n = area ? s->n_wall : 0,
                           .index = s->idx,
                           .area = area,
                           .p = p,
                           .Q = Q,
                           .dpdV = dpdV,
                           .dpdQ = dpdQ,
                           .flow = mode_flow,
                           .flow_state = s,
                           .correction = &s->correction};
  if (p == 0 && area == NULL) return CSPH_OK;
  for (csph_index k = 0; k < s->n_wall; k++) {
    csph_index i = s->idx[k];
    double cof[9], an[3];
    csph_m3_cof(stage->F + 9 * i, cof);
    csph_m3_apply(cof, s->N + 3 * k, an);
    for (int q = 0; q < 3; q++) f[3 * i + q] -= p * s->A[k] * an[q];
    if (area)
      for (int q = 0; q < 3; q++) area[3 * k + q] = s->A[k] * an[q];
  }
  return CSPH_OK;
}

/* The load of the last `forces` as one mode, for a mechanics that takes it implicitly. */
static int mode(csph_ctx *ctx, void *st, const csph_mech_stage *stage, csph_bc_mode *out) {
  (void)ctx;
  (void)stage;
  state *s = st;
  s->implicit = 1;
  *out = s->last;
  return CSPH_OK;
}

/* The residual F(dp) = dp - (P(V', Q') - p) of the implicit pressure, Q' = Q + dQ + h M dp,
   V' = V + h Q', P the provider's pressure with the volume damping, and its slope. */
static int implicit_residual(const state *s, double t, double h, double dQ, double M, double x,
                             double *F, double *slope, double *P) {
  const csph_pressure_fn *fn = s->provider.iface;
  double Qn = s->last.Q + dQ + h * M * x, Vn = s->V_stage + h * Qn, dPdV = 0, dPdQ = 0;
  CSPH_TRY(fn->pressure(s->provider.ctx, s->provider.state, s->name, t, Vn, Qn, P, &dPdV, &dPdQ));
  double eta = volume_damping(s, dPdV);
  *P -= eta * Qn;
  *F = x - (*P - s->last.p);
  *slope = 1 - (dPdV * h + dPdQ - eta) * h * M;
  return CSPH_OK;
}

/* p + dp = P(V', Q'). P is piecewise smooth: a valve's branches, and its shut pressure bounded
   by the valve that would open, which jumps where the flow changes sign. Newton's steps from
   dp = 0 until F changes sign, then inside that bracket, bisecting whenever a step leaves it;
   a bracket that shrinks to round-off without |F| falling holds a jump of P (a valve holding
   the wall at Q' = 0): its midpoint is the answer. */
static int mode_solve(csph_ctx *ctx, void *st, const csph_mech_stage *stage, double h, double dQ,
                      double M, double *dp) {
  state *s = st;
  double t = stage->t, tol = 1e-10 * fabs(s->last.p) + 1e-8; /* Pa */
  double a = 0, Fa, slope, P, b = NAN, x, F;
  CSPH_TRY(implicit_residual(s, t, h, dQ, M, a, &Fa, &slope, &P));
  x = a, F = Fa;
  for (int it = 0; it < 60 && isfinite(Fa) && isnan(b); it++) { /* a bracket */
    if (fabs(Fa) <= tol) {
      *dp = a;
      return CSPH_OK;
    }
    double step = (slope > 0 ? -Fa / slope : -Fa) * (it < 8 ? 1 : ldexp(1, it - 7));
    x = a + step;
    CSPH_TRY(implicit_residual(s, t, h, dQ, M, x, &F, &slope, &P));
    if ((F > 0) != (Fa > 0))
      b = x;
    else
      a = x, Fa = F;
  }
  for (int it = 0; it < 200 && isfinite(F) && isfinite(b); it++) { /* inside it */
    if (fabs(F) <= tol) {
      *dp = x;
      return CSPH_OK;
    }
    double lo = fmin(a, b), hi = fmax(a, b);
    if (hi - lo <= 1e-12 * (fabs(s->last.p) + fabs(hi)) + 1e-10) {
      *dp = 0.5 * (a + b); /* a jump of P */
      return CSPH_OK;
    }
    double next = slope > 0 ? x - F / slope : NAN;
    if (!(next > lo && next < hi)) next = 0.5 * (a + b);
    x = next;
    CSPH_TRY(implicit_residual(s, t, h, dQ, M, x, &F, &slope, &P));
    if ((F > 0) == (Fa > 0))
      a = x, Fa = F;
    else
      b = x;
  }
  return ctx->api->error(ctx, CSPH_ERR_NUMERIC,
                         "the implicit pressure of %s at t = %.6g s did not converge: p = %g Pa, "
                         "its provider %s gives %g Pa at the predicted state (residual %g Pa). "
                         "Hint: cavity_scheme: explicit, or a provider whose pressure falls with "
                         "V and Q",
                         s->name, t, s->last.p + x, s->provider.name, P, F);
}

static int commit(csph_ctx *ctx, void *st, const csph_mech_stage *stage) {
  state *s = st;
  double V, Q;
  CSPH_TRY(volume_flow(ctx, s, stage, &V, &Q));
  *s->g_volume = V;
  *s->g_flow = Q;
  s->volume_last = V;
  s->v_min = fmin(s->v_min, V);
  s->v_max = fmax(s->v_max, V);
  /* The pressure the wall carried: taken implicitly, the solve's; else the provider's at the
     step's final state. */
  double p = s->p_last + s->correction;
  if (s->provider.iface && !s->implicit) {
    const csph_pressure_fn *fn = s->provider.iface;
    CSPH_TRY(
        fn->pressure(s->provider.ctx, s->provider.state, s->name, stage->t, V, Q, &p, NULL, NULL));
  }
  *s->g_wall_pressure = p;
  if (s->g_phase && s->g_beat) { /* the valves' phase as the circulation last published it */
    int phase = (int)*s->g_phase;
    beat_record(&s->beat, (long)*s->g_beat, stage->dt, V, p, phase == 0, phase == 2);
  }
  return CSPH_OK;
}

/* The pressure's stiffness dp/dV and damping dp/dQ act on the wall through the area vectors
   a_i = cof(F_i) N_i A0_i: a rank-one term whose frequency is sqrt(|dp/dV| M) and whose
   damping rate is |dp/dQ| M, M = sum_i |a_i|^2 / m_i. An explicit step stays below
   2 / (the larger): RK4 is stable to 2.8 for either. */
static int stable_step(csph_ctx *ctx, void *st, const csph_mech_stage *stage, const double *mass,
                       double *dt) {
  state *s = st;
  *dt = INFINITY;
  if (!s->provider.iface || stage->quasi_static) return CSPH_OK;
  double M = 0;
#pragma omp parallel for reduction(+ : M) schedule(static)
  for (csph_index k = 0; k < s->n_wall; k++) {
    csph_index i = s->idx[k];
    double cof[9], an[3];
    csph_m3_cof(stage->F + 9 * i, cof);
    csph_m3_apply(cof, s->N + 3 * k, an);
    M += s->A[k] * s->A[k] * csph_v3_dot(an, an) / mass[i];
  }
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, &M, 1));
  double V, Q;
  CSPH_TRY(volume_flow(ctx, s, stage, &V, &Q));
  const csph_pressure_fn *fn = s->provider.iface;
  double p, dpdV = 0, dpdQ = 0;
  CSPH_TRY(
      fn->pressure(s->provider.ctx, s->provider.state, s->name, stage->t, V, Q, &p, &dpdV, &dpdQ));
  s->mobility = M;
  double rate = fmax(sqrt(fabs(dpdV) * M), (fabs(dpdQ) + volume_damping(s, dpdV)) * M);
  if (rate > 0) *dt = 2 / rate;
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *st) {
  state *s = st;
  const csph_api *api = ctx->api;
  CSPH_TRY(api->metric(ctx, "volume", s->volume_last));
  CSPH_TRY(api->metric(ctx, "volume_reference", s->volume0));
  CSPH_TRY(api->metric(ctx, "volume_min", s->v_min));
  CSPH_TRY(api->metric(ctx, "volume_max", s->v_max));
  CSPH_TRY(api->metric(ctx, "pressure", s->p_last + s->correction));
  if (s->mobility > 0) CSPH_TRY(api->metric(ctx, "wall_mobility", s->mobility));
  /* the last complete beat: edv, esv, ef, p_max, p_ed, dp/dt, the phases */
  if (s->g_phase && s->g_beat) {
    if (s->beat.complete > 1) CSPH_TRY(api->metric(ctx, "cycle_change", s->beat.cycle_change));
    CSPH_TRY(beat_metrics(ctx, &s->beat, NULL));
  }
  return CSPH_OK;
}

static void destroy(void *st) {
  state *s = st;
  if (s) {
    free(s->rim);
    free(s->area);
  }
  free(s);
}

static const csph_bc_fn fn = {forces, NULL, commit, stable_step, mode, mode_solve};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/cavity",
    .kind = CSPH_KIND_BC,
    .summary = "A lid-closed cavity: volume and flow fields, and the pressure of its provider "
               "on the wall at every stage",
    .version = "1.3",
    .config_size = sizeof(cfg),
    .params = params,
    .provides = provides,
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
