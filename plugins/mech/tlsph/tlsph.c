/*
 * mech/tlsph: Total-Lagrangian SPH mechanics with a constitutive law chosen by name, active
 * fibre stress, artificial viscosity, hourglass control, damping, follower pressure, body
 * force, boundary-condition instances, and the volume and flow of a lid-closed cavity.
 * See tlsph.h for the discretisation.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

static const csph_param params[] = {
    {"law", CSPH_P_PLUGIN, offsetof(tl_cfg, law), NULL, NULL, 0, 0, "mech/law_",
     "Constitutive law (under mech/law_, e.g. guccione), with its parameters in the long form.",
     CSPH_PF_REQUIRED},
    {"density", CSPH_P_REAL, offsetof(tl_cfg, density), "1000 kg/m^3", "kg/m^3", 0, INFINITY, NULL,
     "Reference density rho0.", CSPH_PF_MIN_OPEN},
    {"integrator", CSPH_P_CHOICE, offsetof(tl_cfg, integrator), "rk4", NULL, 0, 0,
     "rk4|verlet|quasi_static",
     "rk4 (the thesis), velocity Verlet, or quasi_static: Verlet with kinetic damping, which "
     "relaxes to the static state of the current load."},
    {"cfl", CSPH_P_REAL, offsetof(tl_cfg, cfl), "0", NULL, 0, 4, NULL,
     "Stable step = cfl * min_i(spacing_i / c_i), c the tangent wave speed, spacing the nearest "
     "neighbour's distance. 0: 1.0 for rk4, 0.7 for verlet and quasi_static (on the Land beam "
     "they blow up from about 1.5-2.0 and 1.0-1.2)."},
    {"viscosity_alpha", CSPH_P_REAL, offsetof(tl_cfg, av_alpha), "0", NULL, 0, 10, NULL,
     "Artificial viscosity, linear term (the thesis: 0.04); 0 with beta 0: off."},
    {"viscosity_beta", CSPH_P_REAL, offsetof(tl_cfg, av_beta), "0", NULL, 0, 10, NULL,
     "Artificial viscosity, quadratic term (the thesis: 0.08)."},
    {"hourglass", CSPH_P_REAL, offsetof(tl_cfg, hourglass), "0", NULL, 0, 1000, NULL,
     "Hourglass control strength xi (Ganzenmueller 2015; 1-20 typical); 0: off."},
    {"damping", CSPH_P_REAL, offsetof(tl_cfg, damping), "0", NULL, 0, 100, NULL,
     "Damping xi_d: f = -m c_d v, c_d = xi_d sqrt(E / (rho0 h^2)) (0.01-0.25 typical); 0: off."},
    {"pressure", CSPH_P_REAL, offsetof(tl_cfg, pressure), "0 Pa", "Pa", -INFINITY, INFINITY, NULL,
     "Follower pressure on pressure_set, ramped over `ramp` (a global field cavity_pressure, "
     "from a circulation model, takes its place when present)."},
    {"pressure_set", CSPH_P_STRING, offsetof(tl_cfg, pressure_set), NULL, NULL, 0, 0, NULL,
     "Surface set the pressure acts on (e.g. endo, z0)."},
    {"ramp", CSPH_P_REAL, offsetof(tl_cfg, ramp), "0 s", "s", 0, INFINITY, NULL,
     "Loads (pressure, body force) grow linearly from 0 to full over this time, then hold."},
    {"body_force", CSPH_P_VEC3, offsetof(tl_cfg, body_force), "[0, 0, 0]", "m/s^2", 0, 0, NULL,
     "Body force per unit mass (an acceleration), ramped like the pressure."},
    {"cavity", CSPH_P_STRING, offsetof(tl_cfg, cavity_set), NULL, NULL, 0, 0, NULL,
     "Surface set enclosing a cavity (e.g. endo): its volume and flow become global fields."},
    {"cavity_lid", CSPH_P_STRING, offsetof(tl_cfg, lid_set), NULL, NULL, 0, 0, NULL,
     "Set whose common particles with `cavity` form the rim of the cavity's lid (e.g. base)."},
    {"tolerance", CSPH_P_REAL, offsetof(tl_cfg, tolerance), "1e-6", NULL, 0, 1, NULL,
     "quasi_static: the run stops once the load is fully applied and |net static force| / "
     "(|internal| + |external|) over the free particles falls below this (viscosity and "
     "damping, which vanish with v, are left out); 0: run to time.end."},
    {"recheck_every", CSPH_P_INT, offsetof(tl_cfg, recheck_every), "20", NULL, 1, 1e9, NULL,
     "Steps between re-estimates of the stable step as the material stiffens; below the "
     "kernel's step, each step is then split into sub-steps."},
    {NULL},
};

static const csph_field_spec provides[] = {
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Current position."},
    {"v", CSPH_VEC3, CSPH_PER_PARTICLE, "m/s", "Velocity."},
    {"F", CSPH_MAT3, CSPH_PER_PARTICLE, NULL, "Deformation gradient."},
    {"u", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Displacement x - X.", CSPH_FF_OPTIONAL},
    {"J", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Volume ratio det F.", CSPH_FF_OPTIONAL},
    {"e_fibre", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Green strain along the fibre, f0 . E f0 (the sarcomere's e1D).", CSPH_FF_OPTIONAL},
    {"cavity_volume", CSPH_SCALAR, CSPH_GLOBAL, "m^3", "Volume of the cavity.", CSPH_FF_OPTIONAL},
    {"cavity_flow", CSPH_SCALAR, CSPH_GLOBAL, "m^3/s", "Flow out of the cavity, -dV/dt.",
     CSPH_FF_OPTIONAL},
    {"kinetic_energy", CSPH_SCALAR, CSPH_GLOBAL, "J", "Kinetic energy."},
    {NULL},
};

static const csph_field_spec requires[] = {
    {"X", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Reference position."},
    {"volume", CSPH_SCALAR, CSPH_PER_PARTICLE, "m^3", "Reference volume."},
    {"fibre", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Fibre direction (fibre laws, active stress).",
     CSPH_FF_OPTIONAL},
    {"sheet", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet direction (fibre laws).",
     CSPH_FF_OPTIONAL},
    {"sheet_normal", CSPH_VEC3, CSPH_PER_PARTICLE, NULL, "Sheet normal (fibre laws).",
     CSPH_FF_OPTIONAL},
    {"sigma_1D", CSPH_SCALAR, CSPH_PER_PARTICLE, "Pa",
     "Active second Piola-Kirchhoff stress along the fibre.", CSPH_FF_OPTIONAL},
    {"cavity_pressure", CSPH_SCALAR, CSPH_GLOBAL, "Pa",
     "Pressure on pressure_set from a circulation model.", CSPH_FF_OPTIONAL},
    {NULL},
};

static double *field(csph_ctx *ctx, const char *name, int write, int *rc) {
  csph_view v;
  int r = ctx->api->field(ctx, name, write ? CSPH_READ | CSPH_WRITE : CSPH_READ, &v);
  if (r != CSPH_OK) *rc = r;
  return v.data;
}

static int create(csph_ctx *ctx, const void *config, void **out) {
  tl_state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->ctx = ctx;
  s->cfg = *(const tl_cfg *)config;
  if (s->cfg.cfl == 0) s->cfg.cfl = s->cfg.integrator == TL_RK4 ? 1.0 : 0.7;
  csph_sub_view law;
  CSPH_TRY(ctx->api->sub_open(ctx, s->cfg.law, CSPH_LAW_IFACE, CSPH_LAW_IFACE_VERSION, &law));
  s->law = law.iface;
  s->law_cfg = law.config;
  if (s->cfg.cavity_set == NULL && s->cfg.lid_set)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "cavity_lid needs a cavity set");
  return CSPH_OK;
}

static double *alloc3(csph_index n, int k) {
  return calloc((size_t)(n ? n : 1) * (size_t)k, sizeof(double));
}

static int init(csph_ctx *ctx, void *state) {
  tl_state *s = state;
  const csph_api *api = ctx->api;
  int rc = CSPH_OK;
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  s->n = parts.n_owned;
  s->X = field(ctx, "X", 0, &rc);
  s->V = field(ctx, "volume", 0, &rc);
  s->x = field(ctx, "x", 1, &rc);
  s->v = field(ctx, "v", 1, &rc);
  s->F = field(ctx, "F", 1, &rc);
  s->u = field(ctx, "u", 1, &rc);
  s->J = field(ctx, "J", 1, &rc);
  s->efib = field(ctx, "e_fibre", 1, &rc);
  s->fibre = field(ctx, "fibre", 0, &rc);
  s->sheet = field(ctx, "sheet", 0, &rc);
  s->sheet_normal = field(ctx, "sheet_normal", 0, &rc);
  s->sigma1d = field(ctx, "sigma_1D", 0, &rc);
  s->cavity_pressure = field(ctx, "cavity_pressure", 0, &rc);
  s->g_volume = field(ctx, "cavity_volume", 1, &rc);
  s->g_flow = field(ctx, "cavity_flow", 1, &rc);
  s->g_kinetic = field(ctx, "kinetic_energy", 1, &rc);
  if (rc != CSPH_OK) return rc;
  if (s->sigma1d && s->fibre == NULL)
    return api->error(ctx, CSPH_ERR_INPUT, "active stress sigma_1D needs fibres: add a fibre rule");
  if (s->efib && s->fibre == NULL)
    return api->error(ctx, CSPH_ERR_INPUT, "e_fibre needs fibres: add a fibre rule");

  /* Neighbours and corrected gradients from the scene's sph section; V_j gradW_ij per pair. */
  const csph_corrected *corr;
  CSPH_TRY(api->neighbours(ctx, NULL, &s->nb));
  CSPH_TRY(api->corrected(ctx, s->nb, &corr));
  s->L = corr->L;
  const csph_neighbours *nb = s->nb;
  s->vg = malloc(sizeof *s->vg * 3 * (size_t)(nb->pairs ? nb->pairs : 1));
  s->spacing = malloc(sizeof *s->spacing * (size_t)(s->n ? s->n : 1));
  s->vg_sum = alloc3(s->n, 3);
  s->mass = malloc(sizeof *s->mass * (size_t)(s->n ? s->n : 1));
  s->P = alloc3(s->n, 9);
  s->A = alloc3(s->n, 9);
  s->a = alloc3(s->n, 3);
  if (s->cfg.integrator == TL_RK4) {
    s->x0 = alloc3(s->n, 3);
    s->v0 = alloc3(s->n, 3);
    s->kx = alloc3(s->n, 3);
    s->kv = alloc3(s->n, 3);
    s->xs = alloc3(s->n, 3);
    s->vs = alloc3(s->n, 3);
    if (!s->x0 || !s->v0 || !s->kx || !s->kv || !s->xs || !s->vs) return CSPH_ERR_NOMEM;
  }
  if (s->cfg.damping > 0 || s->cfg.av_alpha > 0 || s->cfg.av_beta > 0) {
    s->a_dyn = alloc3(s->n, 3);
    if (!s->a_dyn) return CSPH_ERR_NOMEM;
  }
  if (!s->vg || !s->vg_sum || !s->spacing || !s->mass || !s->P || !s->A || !s->a)
    return CSPH_ERR_NOMEM;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double dmin = INFINITY;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      double Vj = s->V[nb->j[p]];
      for (int q = 0; q < 3; q++) {
        s->vg[3 * p + q] = Vj * nb->grad_w[3 * p + q];
        s->vg_sum[3 * i + q] += s->vg[3 * p + q];
      }
      if (nb->r[p] < dmin) dmin = nb->r[p];
    }
    s->spacing[i] = dmin;
    s->mass[i] = s->cfg.density * s->V[i];
  }

  /* The fibre frame of fibre laws: rows f0, s0, n0. */
  const csph_law_fn *law = s->law;
  if (law->flags & CSPH_LAW_FIBRES) {
    if (!s->fibre || !s->sheet || !s->sheet_normal)
      return api->error(ctx, CSPH_ERR_INTERNAL, "the law needs the fibre frame");
    s->frame = alloc3(s->n, 9);
    if (s->frame == NULL) return CSPH_ERR_NOMEM;
    for (csph_index i = 0; i < s->n; i++) {
      memcpy(s->frame + 9 * i, s->fibre + 3 * i, 3 * sizeof(double));
      memcpy(s->frame + 9 * i + 3, s->sheet + 3 * i, 3 * sizeof(double));
      memcpy(s->frame + 9 * i + 6, s->sheet_normal + 3 * i, 3 * sizeof(double));
    }
  }
  double kappa, mu;
  law->moduli(s->law_cfg, NULL, s->frame, &kappa, &mu);
  s->E0 = 9 * kappa * mu / (3 * kappa + mu);
  s->c0 = sqrt((kappa + 4 * mu / 3) / s->cfg.density);

  /* The reference state. */
  memcpy(s->x, s->X, sizeof(double) * 3 * (size_t)s->n);
  memset(s->v, 0, sizeof(double) * 3 * (size_t)s->n);
  for (csph_index i = 0; i < s->n; i++)
    for (int k = 0; k < 9; k++) s->F[9 * i + k] = (k % 4 == 0);
  if (s->J)
    for (csph_index i = 0; i < s->n; i++) s->J[i] = 1;

  if (s->cfg.pressure_set) {
    csph_set set;
    CSPH_TRY(api->set_get(ctx, s->cfg.pressure_set, CSPH_SET_SURFACE, &set));
    s->n_press = set.n;
    s->press_idx = set.index;
    s->press_N = set.normal;
    s->press_A = set.area;
  } else if (s->cfg.pressure != 0) {
    return api->error(ctx, CSPH_ERR_INPUT, "pressure needs a pressure_set to act on");
  }
  if (s->cfg.cavity_set) {
    CSPH_TRY(tl_cavity_setup(s));
    s->volume0 = tl_cavity_volume(s, s->x);
    s->volume_prev = s->volume0;
    if (s->g_volume) *s->g_volume = s->volume0;
  }

  int nbc;
  CSPH_TRY(api->instances(ctx, CSPH_BC_IFACE, CSPH_BC_IFACE_VERSION, NULL, 0, &nbc));
  if (nbc > 0) {
    s->bc = calloc((size_t)nbc, sizeof *s->bc);
    if (s->bc == NULL) return CSPH_ERR_NOMEM;
    CSPH_TRY(api->instances(ctx, CSPH_BC_IFACE, CSPH_BC_IFACE_VERSION, s->bc, nbc, &s->n_bc));
  }
  s->dt_limit = tl_stable_step(s);
  return CSPH_OK;
}

static int stable_dt(csph_ctx *ctx, void *state, double *dt) {
  (void)ctx;
  *dt = ((tl_state *)state)->dt_limit;
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *state, double t, double dt) {
  tl_state *s = state;
  if (s->steps == 0) CSPH_TRY(tl_constrain(s, t, s->x, s->v, NULL));
  /* The material may stiffen (exponential laws): sub-step when the stable step, re-estimated
     every recheck_every steps, falls below the kernel's. */
  int64_t sub = dt > s->dt_limit ? (int64_t)ceil(dt / s->dt_limit) : 1;
  if (sub > 1 && sub > s->substeps) {
    ctx->api->log(ctx, CSPH_LOG_INFO,
                  "the material stiffened: the stable step is %.3g s, so each step of %.3g s "
                  "takes %lld sub-steps",
                  s->dt_limit, dt, (long long)sub);
    s->substeps = sub;
  }
  for (int64_t k = 0; k < sub; k++) {
    CSPH_TRY(tl_advance(s, t + k * dt / sub, dt / sub));
    if (s->steps % s->cfg.recheck_every == 0) s->dt_limit = tl_stable_step(s);
  }
  s->residual = s->res_scale > 0 ? s->res_net / s->res_scale : 0;
  if (s->cfg.integrator == TL_QUASI_STATIC && s->cfg.tolerance > 0 &&
      tl_load_factor(s, t + dt) >= 1 && s->residual < s->cfg.tolerance) {
    char why[160];
    snprintf(why, sizeof why, "static equilibrium: residual %.3g < tolerance %.3g after %lld steps",
             s->residual, s->cfg.tolerance, (long long)s->steps);
    CSPH_TRY(ctx->api->stop(ctx, why));
  }
  if (s->u)
    for (csph_index i = 0; i < 3 * s->n; i++) s->u[i] = s->x[i] - s->X[i];
  if (s->n_cav) {
    double vol = tl_cavity_volume(s, s->x);
    if (s->g_flow) *s->g_flow = -(vol - s->volume_prev) / dt;
    if (s->g_volume) *s->g_volume = vol;
    s->volume_prev = vol;
  }
  return CSPH_OK;
}

static int finalize(csph_ctx *ctx, void *state) {
  tl_state *s = state;
  const csph_api *api = ctx->api;
  double umax = 0;
  for (csph_index i = 0; i < s->n; i++) {
    double d = 0;
    for (int q = 0; q < 3; q++)
      d += (s->x[3 * i + q] - s->X[3 * i + q]) * (s->x[3 * i + q] - s->X[3 * i + q]);
    if (d > umax) umax = d;
  }
  CSPH_TRY(api->metric(ctx, "max_displacement", sqrt(umax)));
  CSPH_TRY(api->metric(ctx, "kinetic_energy", s->ke_prev));
  CSPH_TRY(api->metric(ctx, "stable_step", s->dt_limit));
  CSPH_TRY(api->metric(ctx, "substeps", (double)(s->substeps > 1 ? s->substeps : 1)));
  CSPH_TRY(api->metric(ctx, "residual", s->residual));
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    CSPH_TRY(api->metric(ctx, "kinetic_resets", (double)s->ke_resets));
    /* Resets every few steps: high-frequency ringing keeps tripping the kinetic damping,
       and the slow modes barely move between resets. */
    if (s->steps > 1000 && s->ke_resets > s->steps / 10)
      api->log(ctx, CSPH_LOG_WARN,
               "the relaxation was slow: the kinetic energy peaked %lld times in %lld steps "
               "(high-frequency ringing); viscosity_alpha: 0.1 damps it without changing the "
               "static state",
               (long long)s->ke_resets, (long long)s->steps);
  }
  if (s->n_cav) {
    CSPH_TRY(api->metric(ctx, "cavity_volume", s->volume_prev));
    CSPH_TRY(api->metric(ctx, "cavity_volume_reference", s->volume0));
  }
  return CSPH_OK;
}

static void destroy(void *state) {
  tl_state *s = state;
  if (s == NULL) return;
  double *arrays[] = {s->vg, s->vg_sum, s->spacing, s->mass, s->frame, s->P,  s->A,    s->a,
                      s->x0, s->v0,     s->kx,      s->kv,   s->xs,    s->vs, s->a_dyn};
  for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++) free(arrays[k]);
  free(s->rim);
  free(s->bc);
  free(s);
}

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/tlsph",
    .kind = CSPH_KIND_MECH,
    .summary = "Total-Lagrangian SPH solid mechanics with corrected gradients (RK4, Verlet, "
               "quasi-static)",
    .version = "1.0",
    .config_size = sizeof(tl_cfg),
    .params = params,
    .provides = provides,
    .requires = requires,
    .create = create,
    .init = init,
    .step = step,
    .stable_dt = stable_dt,
    .finalize = finalize,
    .destroy = destroy,
};

CSPH_PLUGIN(desc)
