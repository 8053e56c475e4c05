/*
 * mech/tlsph: Total-Lagrangian SPH mechanics with a constitutive law chosen by name, tissue
 * viscosity, active fibre stress, artificial viscosity, hourglass control, damping, follower
 * pressure, body force, and the scene's boundary-condition and cavity instances. Every run
 * reports its own accuracy (J's range, the energy balance, the momentum balance, the static
 * residual) and stops, with a diagnosis, when J leaves its band or the material stiffens
 * beyond a bound. See tlsph.h for the discretisation.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../common/law_util.h"
#include "tlsph.h"

static const csph_param params[] = {
    CSPH_PARAM_PLUGIN_F(
        "law", tl_cfg, law, NULL, "mech/law_",
        "Constitutive law (under mech/law_, e.g. guccione), with its parameters in the long form.",
        CSPH_PF_REQUIRED),
    CSPH_PARAM_REAL_F("density", tl_cfg, density, "1000 kg/m^3", "kg/m^3", 0, INFINITY,
                      "Reference density rho0.", CSPH_PF_MIN_OPEN),
    CSPH_PARAM_CHOICE("integrator", tl_cfg, integrator, "rk4", "rk4|verlet|quasi_static",
                      "rk4 (the thesis), velocity Verlet, or quasi_static: at the end of each "
                      "kernel step, dynamic relaxation (Verlet in pseudo-time with kinetic "
                      "damping) to the static state of that time's loads, within the step."),
    CSPH_PARAM_CHOICE("sarcomere_scheme", tl_cfg, active_scheme, "implicit", "implicit|explicit",
                      "rk4 and verlet with a sarcomere that has a state (bestel_clement_sorine): "
                      "implicit takes the sarcomere's own backward-Euler step from its committed "
                      "state to every stage's time with that stage's fibre strain (first order, "
                      "stable at any step), so that only the tissue's wave limit sets the step; "
                      "explicit integrates its ODE with the mechanics' own rule at every stage "
                      "and keeps the step below the inverse of its fastest relaxation (the "
                      "series element's, Es / mu at rest and up to 30 times that when the "
                      "contractile element shortens). On lv_beat they agree to 0.02% in the "
                      "ESV, and implicit is 1.6 times faster (docs/RESULTS.md)."),
    CSPH_PARAM_CHOICE("cavity_scheme", tl_cfg, cavity_scheme, "auto", "auto|explicit|implicit",
                      "How a cavity's pressure p(V, Q) from a circulation is coupled to its wall. "
                      "explicit: the pressure of each stage's own volume and flow, with the step "
                      "kept below 2 / max(sqrt(|dp/dV| M), |dp/dQ| M), M the wall's mobility; "
                      "implicit (verlet only): each step's kick takes the pressure of the "
                      "cavity's volume mode after the kick (backward Euler in the mode, one "
                      "scalar equation per cavity with the provider's own p; the valves switch "
                      "on the pressure it chose, the cavity's wall_pressure), so that the tissue "
                      "sets the step at any shut-valve stiffness (docs/ARCHITECTURE.md). auto: "
                      "implicit with verlet, except with viscosity_scheme split; explicit with "
                      "rk4 and quasi_static. summary.json: mech.cavities_implicit."),
    CSPH_PARAM_REAL("cfl", tl_cfg, cfl, "0", NULL, 0, 4,
                    "Stable step = cfl * min_i(spacing_i / c_i), c the tangent wave speed, "
                    "spacing the nearest neighbour's distance. 0: 1.0 for rk4, 0.7 for verlet "
                    "(on the Land beam they blow up from about 1.5-2.0 and 1.0-1.2), 0.4 for "
                    "the quasi_static relaxation (Land problem 3 at 1.5 mm inverts at 0.5)."),
    CSPH_PARAM_REAL("tissue_viscosity", tl_cfg, eta, "0 Pa*s", "Pa*s", 0, INFINITY,
                    "Viscosity eta of the tissue, with any law: the viscous second Piola-"
                    "Kirchhoff stress S_v = eta dE/dt (Arostica et al. 2025: 100 Pa s); 0: off."),
    CSPH_PARAM_CHOICE(
        "viscosity_scheme", tl_cfg, viscous_scheme, "auto", "auto|explicit|split",
        "rk4 and verlet with tissue_viscosity. explicit: the viscous stress with the other "
        "forces, the step kept within the integrator's stability on the viscous operator's "
        "largest rate lambda (estimated by Lanczos iterations; 2.785 / lambda for rk4, 2 / lambda "
        "for verlet, times cfl). split: the viscosity integrated apart by a Runge-Kutta-Legendre "
        "method whose stages grow as the square root of the step over that limit, so that it "
        "never limits the step (verlet: each kick a viscous flow driven by the kick's "
        "acceleration, second order even where viscosity dominates; rk4: half a viscous step "
        "before and after, which loses accuracy there: docs/ARCHITECTURE.md). auto: split where, "
        "at rest, the explicit steps it saves cost more than its stages, else explicit."),
    CSPH_PARAM_REAL("viscosity_alpha", tl_cfg, av_alpha, "0", NULL, 0, 10,
                    "Artificial viscosity, linear term (the thesis: 0.04); 0 with beta 0: off."),
    CSPH_PARAM_REAL("viscosity_beta", tl_cfg, av_beta, "0", NULL, 0, 10,
                    "Artificial viscosity, quadratic term (the thesis: 0.08)."),
    CSPH_PARAM_REAL("hourglass", tl_cfg, hourglass, "0", NULL, 0, 1000,
                    "Hourglass control strength xi (Ganzenmueller 2015; 1-20 typical); 0: off."),
    CSPH_PARAM_REAL("damping", tl_cfg, damping, "0", NULL, 0, 100,
                    "Damping xi_d: f = -m c_d v, c_d = xi_d sqrt(E / (rho0 h^2)) (0.01-0.25 "
                    "typical); 0: off."),
    CSPH_PARAM_REAL("pressure", tl_cfg, pressure, "0 Pa", "Pa", -INFINITY, INFINITY,
                    "Follower pressure on pressure_set, ramped over `ramp`. A cavity instance "
                    "(mech/cavity) takes its pressure from a provider instead."),
    CSPH_PARAM_STRING("pressure_set", tl_cfg, pressure_set, NULL,
                      "Surface set the pressure acts on (e.g. endo, z0)."),
    CSPH_PARAM_REAL("ramp", tl_cfg, ramp, "0 s", "s", 0, INFINITY,
                    "Loads (pressure, body force) grow linearly from 0 to full over this "
                    "scene time, then hold."),
    CSPH_PARAM_VEC3("body_force", tl_cfg, body_force, "[0, 0, 0]", "m/s^2",
                    "Body force per unit mass (an acceleration), ramped like the pressure."),
    CSPH_PARAM_STRING("material_scale", tl_cfg, scale_field, NULL,
                      "A per-particle scalar field that multiplies the law's stress and "
                      "energy (a stiffer scar, a softer region), from whichever plug-in provides "
                      "it; absent: 1."),
    CSPH_PARAM_REAL_F("tolerance", tl_cfg, tolerance, "1e-6", NULL, 0, 1,
                      "quasi_static: each step relaxes until |net static force| / (|internal| "
                      "+ |external|) over the free particles falls below this (viscosity and "
                      "damping, which vanish with v, are left out; forces below those of a "
                      "strain of 1e-8 count as no load).",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_PLUGIN(
        "static_solver", tl_cfg, static_solver, NULL, "mech/static_",
        "quasi_static: the solver of each step's static state, e.g. newton (mech/static_newton: "
        "Newton-Krylov on PETSc, preconditioned by the internal force's exact tangent, with "
        "the loads stepped in adaptive increments); absent: dynamic relaxation (continuation, "
        "max_iterations, recheck_every). Both stop at `tolerance`."),
    CSPH_PARAM_REAL_F("min_increment", tl_cfg, min_increment, "1e-3", NULL, 0, 1,
                      "static_solver: the smallest load increment (a fraction of the kernel "
                      "step) the solver may cut to before the run stops with its residual "
                      "history.",
                      CSPH_PF_MIN_OPEN),
    CSPH_PARAM_REAL("continuation", tl_cfg, continuation, "20 ms", "s", 0, INFINITY,
                    "quasi_static: the loads move from their values at the step's start to "
                    "those at its end over this much pseudo-time, then hold while the state "
                    "relaxes (a sudden load rings; kinetic damping removes ringing slowly); 0: "
                    "at once."),
    CSPH_PARAM_INT("max_iterations", tl_cfg, max_iterations, "1000000", 1, 1e12,
                   "quasi_static: the most relaxation iterates one step may take; more stops "
                   "the run with the residual reached."),
    CSPH_PARAM_INT("max_substeps", tl_cfg, max_substeps, "64", 1, 1e9,
                   "As the material stiffens the stable step shrinks: a kernel step that needs "
                   "more sub-steps than this (quasi_static: a stable pseudo-step this many "
                   "times below the one at rest) stops the run with a diagnosis."),
    CSPH_PARAM_INT("recheck_every", tl_cfg, recheck_every, "20", 1, 1e9,
                   "Steps between re-estimates of the stable step as the material stiffens; "
                   "below the kernel's step, each step is then split into sub-steps."),
    CSPH_PARAM_REAL("j_min", tl_cfg, j_band[0], "0.5", NULL, 0, 1,
                    "A committed state with J = det F below this at any particle stops the run "
                    "with a diagnosis (a near-incompressible tissue never comes close)."),
    CSPH_PARAM_REAL("j_max", tl_cfg, j_band[1], "2", NULL, 1, INFINITY,
                    "The same above: J beyond this stops the run."),
    CSPH_PARAM_END,
};

static const csph_field_spec provides[] = {
    {"x", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Current position, at the end of each step."},
    {"v", CSPH_VEC3, CSPH_PER_PARTICLE, "m/s", "Velocity, at the end of each step."},
    {"F", CSPH_MAT3, CSPH_PER_PARTICLE, NULL,
     "Deformation gradient of x, at the end of each step."},
    {"u", CSPH_VEC3, CSPH_PER_PARTICLE, "m", "Displacement x - X, at the end of each step.",
     CSPH_FF_OPTIONAL},
    {"J", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL, "Volume ratio det F, at the end of each step.",
     CSPH_FF_OPTIONAL},
    {"e_fibre", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Green strain along the fibre, f0 . E f0 (the sarcomere's e1D), at the end of each step.",
     CSPH_FF_OPTIONAL},
    {"e_fibre_rate", CSPH_SCALAR, CSPH_PER_PARTICLE, "1/s",
     "Its rate f0 . (dE/dt) f0, of the same state (x, v).", CSPH_FF_OPTIONAL},
    {"stable_step", CSPH_SCALAR, CSPH_PER_PARTICLE, "s",
     "Each particle's own limit of the tissue's step (spacing over its wave speed, times cfl), "
     "at the latest step: where the step is limited.",
     CSPH_FF_OPTIONAL},
    {"kinetic_energy", CSPH_SCALAR, CSPH_GLOBAL, "J", "Kinetic energy, at the end of each step."},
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
    {"{material_scale}", CSPH_SCALAR, CSPH_PER_PARTICLE, NULL,
     "Per-particle material scale named by material_scale.", CSPH_FF_OPTIONAL},
    {NULL},
};

static int create(csph_ctx *ctx, const void *config, void **out) {
  tl_state *s = calloc(1, sizeof *s);
  if (s == NULL) return CSPH_ERR_NOMEM;
  *out = s;
  s->ctx = ctx;
  s->cfg = *(const tl_cfg *)config;
  if (s->cfg.cfl == 0)
    s->cfg.cfl = s->cfg.integrator == TL_RK4 ? 1.0 : s->cfg.integrator == TL_VERLET ? 0.7 : 0.4;
  csph_sub_view law;
  CSPH_TRY(ctx->api->sub_open(ctx, s->cfg.law, CSPH_LAW_IFACE, CSPH_LAW_IFACE_VERSION, &law));
  s->law = law.iface;
  s->law_cfg = law.config;
  if (s->cfg.static_solver) CSPH_TRY(tl_newton_open(s));
  csph_instance_view self;
  CSPH_TRY(ctx->api->self(ctx, &self));
  s->name = self.name;
  return CSPH_OK;
}

static double *alloc_n(csph_index n, int k) {
  return calloc((size_t)(n ? n : 1) * (size_t)k, sizeof(double));
}

static int fetch_fields(csph_ctx *ctx, tl_state *s) {
  int rc = CSPH_OK;
  tl_fields *f = &s->fd;
  f->X = csph_field_data(ctx, "X", 0, &rc);
  f->V = csph_field_data(ctx, "volume", 0, &rc);
  f->x = csph_field_data(ctx, "x", 1, &rc);
  f->v = csph_field_data(ctx, "v", 1, &rc);
  f->F = csph_field_data(ctx, "F", 1, &rc);
  f->u = csph_field_data(ctx, "u", 1, &rc);
  f->J = csph_field_data(ctx, "J", 1, &rc);
  f->efib = csph_field_data(ctx, "e_fibre", 1, &rc);
  f->efib_rate = csph_field_data(ctx, "e_fibre_rate", 1, &rc);
  f->dt_local = csph_field_data(ctx, "stable_step", 1, &rc);
  f->fibre = csph_field_data(ctx, "fibre", 0, &rc);
  f->sheet = csph_field_data(ctx, "sheet", 0, &rc);
  f->normal = csph_field_data(ctx, "sheet_normal", 0, &rc);
  f->sigma1d = csph_field_data(ctx, "sigma_1D", 0, &rc);
  f->kinetic = csph_field_data(ctx, "kinetic_energy", 1, &rc);
  if (s->cfg.scale_field) {
    f->scale = csph_field_data(ctx, "{material_scale}", 0, &rc);
    if (rc == CSPH_OK && f->scale == NULL)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "material_scale: nothing provides the field '%s' (add a plug-in "
                             "that does)",
                             s->cfg.scale_field);
  }
  if (rc != CSPH_OK) return rc;
  if ((f->sigma1d || f->efib || f->efib_rate) && f->fibre == NULL)
    return ctx->api->error(ctx, CSPH_ERR_INPUT, "%s needs fibres: add a fibre rule",
                           f->sigma1d ? "active stress sigma_1D" : "the fibre strain");
  if (f->sigma1d) {
    CSPH_TRY(ctx->api->provider(ctx, "sigma_1D", CSPH_ACTIVE_IFACE, CSPH_ACTIVE_IFACE_VERSION,
                                &f->active));
    s->act.fn = f->active.iface;
    s->act.implicit = s->cfg.active_scheme == TL_ACTIVE_IMPLICIT;
    if (s->act.fn && !(s->act.fn->n_state > 0))
      return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "%s: a csph_active provider without state",
                             f->active.name);
    /* Dynamic relaxation stalls on the implicit sarcomere (its iterates wander about a
       non-uniform state even in an isometric beam): refused until a solver that converges
       on it exists. */
    if (s->act.fn && s->cfg.integrator == TL_QUASI_STATIC)
      return ctx->api->error(ctx, CSPH_ERR_INPUT,
                             "integrator quasi_static cannot yet drive the sarcomere %s (%s): "
                             "use rk4, or a prescribed active stress (sarcomere/prescribed)",
                             f->active.name, f->active.plugin);
  }
  return CSPH_OK;
}

static int alloc_work(tl_state *s) {
  csph_index n = s->n;
  tl_work *w = &s->w;
  const csph_neighbours *nb = s->nbr.nb;
  s->nbr.vg = malloc(sizeof *s->nbr.vg * 3 * (size_t)(nb->pairs ? nb->pairs : 1));
  s->nbr.spacing = alloc_n(n, 1);
  s->nbr.vg_sum = alloc_n(n, 3);
  w->mass = alloc_n(n, 1);
  w->P = alloc_n(n, 9);
  w->A = alloc_n(n, 9);
  w->a = alloc_n(n, 3);
  w->f_ext = alloc_n(n, 3);
  w->psi = alloc_n(n, 1);
  if (!s->nbr.vg || !s->nbr.vg_sum || !s->nbr.spacing || !w->mass || !w->P || !w->A || !w->a ||
      !w->f_ext || !w->psi)
    return CSPH_ERR_NOMEM;
  if (s->cfg.integrator == TL_RK4) {
    double **rk[] = {&w->x0, &w->v0, &w->kx, &w->kv, &w->xs, &w->vs};
    for (size_t k = 0; k < sizeof rk / sizeof rk[0]; k++)
      if ((*rk[k] = alloc_n(n, 3)) == NULL) return CSPH_ERR_NOMEM;
  }
  if (s->cfg.damping > 0 || s->cfg.av_alpha > 0 || s->cfg.av_beta > 0)
    if ((w->f_dyn = alloc_n(n, 3)) == NULL) return CSPH_ERR_NOMEM;
  s->want_rate = s->cfg.eta > 0 || s->fd.sigma1d != NULL || s->fd.efib_rate != NULL;
  if (s->want_rate && (w->Fdot = alloc_n(n, 9)) == NULL) return CSPH_ERR_NOMEM;
  if (s->act.fn) {
    double **act[] = {&w->e1d, &w->e1d_rate, &w->sig, &w->dsig};
    for (size_t k = 0; k < sizeof act / sizeof act[0]; k++)
      if ((*act[k] = alloc_n(n, 1)) == NULL) return CSPH_ERR_NOMEM;
    int m = s->act.fn->n_state;
    s->act.m = (size_t)n * (size_t)m;
    if (!s->act.implicit) { /* the state integrated here */
      if ((s->act.y = alloc_n(n, m)) == NULL || (s->act.dy = alloc_n(n, m)) == NULL)
        return CSPH_ERR_NOMEM;
      if (s->cfg.integrator == TL_RK4 &&
          ((s->act.y0 = alloc_n(n, m)) == NULL || (s->act.ky = alloc_n(n, m)) == NULL))
        return CSPH_ERR_NOMEM;
    }
  }
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    if ((s->acc.f_prev = alloc_n(n, 3)) == NULL || (s->acc.x_prev = alloc_n(n, 3)) == NULL)
      return CSPH_ERR_NOMEM;
    if (s->fd.sigma1d &&
        ((s->acc.e_prev = alloc_n(n, 1)) == NULL || (s->acc.sig_prev = alloc_n(n, 1)) == NULL))
      return CSPH_ERR_NOMEM;
  }
  return CSPH_OK;
}

static int init(csph_ctx *ctx, void *state) {
  tl_state *s = state;
  const csph_api *api = ctx->api;
  csph_particles parts;
  CSPH_TRY(api->particles(ctx, &parts));
  s->n = parts.n_owned;
  CSPH_TRY(fetch_fields(ctx, s));

  /* Neighbours and corrected gradients from the scene's sph section; V_j gradW_ij per pair. */
  const csph_corrected *corr;
  CSPH_TRY(api->neighbours(ctx, NULL, &s->nbr.nb));
  CSPH_TRY(api->corrected(ctx, s->nbr.nb, &corr));
  s->nbr.L = corr->L;
  CSPH_TRY(alloc_work(s));
  const csph_neighbours *nb = s->nbr.nb;
#pragma omp parallel for schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    double dmin = INFINITY;
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      double Vj = s->fd.V[nb->j[p]];
      for (int q = 0; q < 3; q++) {
        s->nbr.vg[3 * p + q] = Vj * nb->grad_w[3 * p + q];
        s->nbr.vg_sum[3 * i + q] += s->nbr.vg[3 * p + q];
      }
      if (nb->r[p] < dmin) dmin = nb->r[p];
    }
    s->nbr.spacing[i] = dmin;
    s->w.mass[i] = s->cfg.density * s->fd.V[i];
  }
  s->nbr.spacing_min = INFINITY;
  for (csph_index i = 0; i < s->n; i++)
    s->nbr.spacing_min = fmin(s->nbr.spacing_min, s->nbr.spacing[i]);
  CSPH_TRY(api->reduce(ctx, CSPH_MIN, &s->nbr.spacing_min, 1));

  /* The fibre frame of fibre laws: rows f0, s0, n0. */
  const csph_law_fn *law = s->law;
  if (law->flags & CSPH_LAW_FIBRES) {
    if (!s->fd.fibre || !s->fd.sheet || !s->fd.normal)
      return api->error(ctx, CSPH_ERR_INTERNAL, "the law needs the fibre frame");
    s->w.frame = alloc_n(s->n, 9);
    if (s->w.frame == NULL) return CSPH_ERR_NOMEM;
    for (csph_index i = 0; i < s->n; i++) {
      memcpy(s->w.frame + 9 * i, s->fd.fibre + 3 * i, 3 * sizeof(double));
      memcpy(s->w.frame + 9 * i + 3, s->fd.sheet + 3 * i, 3 * sizeof(double));
      memcpy(s->w.frame + 9 * i + 6, s->fd.normal + 3 * i, 3 * sizeof(double));
    }
  }
  double kappa, mu;
  law->moduli(s->law_cfg, NULL, s->w.frame, &kappa, &mu);
  s->st.E0 = 9 * kappa * mu / (3 * kappa + mu);
  /* The residual's floor: the force a strain of 1e-8 would put on every particle, so that a
     solve without load (before an activation) is converged rather than 0/0. */
  double nt = (double)s->n;
  CSPH_TRY(api->reduce(ctx, CSPH_SUM, &nt, 1));
  s->st.res_floor = 1e-8 * s->st.E0 * s->nbr.spacing_min * s->nbr.spacing_min * sqrt(nt);
  s->st.c0 = sqrt((kappa + 4 * mu / 3) / s->cfg.density);

  /* The reference state. */
  memcpy(s->fd.x, s->fd.X, sizeof(double) * 3 * (size_t)s->n);
  memset(s->fd.v, 0, sizeof(double) * 3 * (size_t)s->n);
  for (csph_index i = 0; i < s->n; i++) csph_m3_identity(s->fd.F + 9 * i);
  if (s->fd.J)
    for (csph_index i = 0; i < s->n; i++) s->fd.J[i] = 1;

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

  int nbc;
  CSPH_TRY(api->instances(ctx, CSPH_BC_IFACE, CSPH_BC_IFACE_VERSION, NULL, 0, &nbc));
  if (nbc > 0) {
    s->bc = calloc((size_t)nbc, sizeof *s->bc);
    if (s->bc == NULL) return CSPH_ERR_NOMEM;
    CSPH_TRY(api->instances(ctx, CSPH_BC_IFACE, CSPH_BC_IFACE_VERSION, s->bc, nbc, &s->n_bc));
  }
  for (int b = 0; b < s->n_bc; b++)
    s->has_constraints |= ((const csph_bc_fn *)s->bc[b].iface)->constrain != NULL;
  CSPH_TRY(tl_modes_setup(s));
  tl_terms_setup(s);
  if (s->act.fn) { /* the sarcomere's state, and its stiffness at rest for the stable step */
    double tc;
    const double *y = s->act.fn->state(s->fd.active.state, &tc);
    if (s->act.y) memcpy(s->act.y, y, sizeof(double) * s->act.m);
    CSPH_TRY(tl_active_stress(s, tc));
  }
  CSPH_TRY(tl_viscous_setup(s, parts.gid));
  s->st.dt_limit = s->st.dt_limit0 = tl_stable_step(s);
  CSPH_TRY(tl_viscous_choose(s));
  if (s->visc.on) { /* the split: the viscosity leaves the stresses and the step limit */
    s->want_rate = s->fd.sigma1d != NULL || s->fd.efib_rate != NULL;
    if (!s->want_rate) {
      free(s->w.Fdot);
      s->w.Fdot = NULL;
    }
    s->st.dt_limit = s->st.dt_limit0 = tl_stable_step(s);
  }
  if (s->newton.fn) CSPH_TRY(tl_newton_setup(s));
  s->st.dt_bc = s->st.dt_bc_min = s->st.dt_modes_min = INFINITY;
  s->acc.j_min = INFINITY;
  s->acc.j_max = -INFINITY;
  s->continued = 1;
  /* The active stress the first quasi-static step continues from: its provider's value at
     init (by the first step it has already moved to the step's end). */
  if (s->acc.sig_prev) memcpy(s->acc.sig_prev, s->fd.sigma1d, sizeof(double) * (size_t)s->n);
  return CSPH_OK;
}

static int stable_dt(csph_ctx *ctx, void *state, double *dt) {
  (void)ctx;
  tl_state *s = state;
  /* A quasi-static solve relaxes within each step: it sets no limit on the scene's step. */
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    *dt = INFINITY;
    return CSPH_OK;
  }
  CSPH_TRY(tl_bc_stable_step(s, 0, 0));
  *dt = tl_step_limit(s);
  return tl_report_limit(s, *dt);
}

static void momentum(const tl_state *s, double p[4]) {
  double px = 0, py = 0, pz = 0, pm = 0;
#pragma omp parallel for reduction(+ : px, py, pz, pm) schedule(static)
  for (csph_index i = 0; i < s->n; i++) {
    const double *v = s->fd.v + 3 * i;
    double m = s->w.mass[i];
    px += m * v[0], py += m * v[1], pz += m * v[2];
    pm += m * csph_v3_norm(v);
  }
  p[0] = px, p[1] = py, p[2] = pz, p[3] = pm;
  s->ctx->api->reduce(s->ctx, CSPH_SUM, p, 4);
}

/* The state the first step starts from (after the constraints' first say): the baseline of
   the energy and momentum balances. */
static int start(tl_state *s, double t) {
  CSPH_TRY(tl_constrain(s, t, 0, s->fd.x, s->fd.v, NULL));
  tl_deformation(s, s->fd.x, s->fd.v);
  CSPH_TRY(tl_stored_energy(s, &s->acc.psi0));
  s->acc.ke0 = tl_kinetic_energy(s);
  double p[4];
  momentum(s, p);
  for (int q = 0; q < 3; q++) s->acc.p0[q] = p[q];
  s->acc.momentum_valid = !s->has_constraints && s->cfg.integrator != TL_QUASI_STATIC;
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    memcpy(s->acc.x_prev, s->fd.x, sizeof(double) * 3 * (size_t)s->n);
    if (s->acc.e_prev)
      for (csph_index i = 0; i < s->n; i++) {
        double Ff[3];
        csph_m3_apply(s->fd.F + 9 * i, s->fd.fibre + 3 * i, Ff);
        s->acc.e_prev[i] = 0.5 * (csph_v3_dot(Ff, Ff) - 1);
      }
  }
  s->started = 1;
  return CSPH_OK;
}

/* After a step: F, J, the fibre strain and its rate, u and the cavities of one state (x, v);
   J's band; the balances. */
static int commit(csph_ctx *ctx, tl_state *s, double t, double dt) {
  tl_fields *f = &s->fd;
  /* Verlet and the relaxation end on an evaluation at the final x, so F is current and only
     the rate needs the final v; RK4's last evaluation is at stage 4's x. */
  if (s->cfg.integrator == TL_RK4)
    tl_deformation(s, f->x, f->v);
  else if (s->want_rate)
    tl_rate(s, f->v, NULL, s->n, s->w.Fdot);
  double jmin = INFINITY, jmax = -INFINITY, w_act = 0;
  csph_index imin = -1, imax = -1;
  int qs = s->cfg.integrator == TL_QUASI_STATIC;
#pragma omp parallel
  {
    double lmin = INFINITY, lmax = -INFINITY;
    csph_index li = -1, la = -1;
#pragma omp for reduction(+ : w_act) schedule(static)
    for (csph_index i = 0; i < s->n; i++) {
      const double *Fi = f->F + 9 * i;
      double J = csph_m3_det(Fi);
      if (f->J) f->J[i] = J;
      if (J < lmin) lmin = J, li = i;
      if (J > lmax) lmax = J, la = i;
      if (f->u)
        for (int q = 0; q < 3; q++) f->u[3 * i + q] = f->x[3 * i + q] - f->X[3 * i + q];
      if (f->efib || f->efib_rate || (qs && s->acc.e_prev)) {
        double Ff[3];
        csph_m3_apply(Fi, f->fibre + 3 * i, Ff);
        double e = 0.5 * (csph_v3_dot(Ff, Ff) - 1);
        if (f->efib) f->efib[i] = e;
        if (f->efib_rate) {
          double Fdf[3];
          csph_m3_apply(s->w.Fdot + 9 * i, f->fibre + 3 * i, Fdf);
          f->efib_rate[i] = csph_v3_dot(Ff, Fdf);
        }
        if (qs && s->acc.e_prev) { /* the active work of the increment, by the trapezoid */
          w_act -= f->V[i] * 0.5 * (s->acc.sig_prev[i] + f->sigma1d[i]) * (e - s->acc.e_prev[i]);
          s->acc.e_prev[i] = e;
          s->acc.sig_prev[i] = f->sigma1d[i];
        }
      }
    }
#pragma omp critical
    {
      if (lmin < jmin || (lmin == jmin && li < imin)) jmin = lmin, imin = li;
      if (lmax > jmax || (lmax == jmax && la < imax)) jmax = lmax, imax = la;
    }
  }
  double ext[3] = {jmin, -jmax, 0};
  CSPH_TRY(ctx->api->reduce(ctx, CSPH_MIN, ext, 2));
  s->acc.j_min = fmin(s->acc.j_min, ext[0]);
  s->acc.j_max = fmax(s->acc.j_max, -ext[1]);
  if (qs) {
    /* The loads' work over the increment, by the trapezoid between converged states. */
    double w = 0;
    const double *fe = s->w.f_ext;
#pragma omp parallel for reduction(+ : w) schedule(static)
    for (csph_index i = 0; i < 3 * s->n; i++) {
      w += 0.5 * (s->acc.f_prev[i] + fe[i]) * (f->x[i] - s->acc.x_prev[i]);
      s->acc.f_prev[i] = fe[i];
      s->acc.x_prev[i] = f->x[i];
    }
    double sums[2] = {w, w_act};
    CSPH_TRY(ctx->api->reduce(ctx, CSPH_SUM, sums, 2));
    s->acc.w_external += sums[0];
    s->acc.w_active += sums[1];
  }
  double ke = s->st.ke_prev;
  if (f->kinetic) *f->kinetic = ke;
  if (s->acc.momentum_valid) {
    double p[4];
    momentum(s, p);
    double d = 0;
    for (int q = 0; q < 3; q++) {
      double e = p[q] - s->acc.p0[q] - s->acc.impulse[q];
      d += e * e;
    }
    s->acc.momentum_drift = fmax(s->acc.momentum_drift, sqrt(d));
    s->acc.momentum_scale = fmax(s->acc.momentum_scale, p[3]);
  }
  csph_mech_stage st = tl_stage(s, t + dt, dt, f->x, f->v, 1);
  for (int b = 0; b < s->n_bc; b++) {
    const csph_bc_fn *fn = s->bc[b].iface;
    if (fn->commit) CSPH_TRY(fn->commit(s->bc[b].ctx, s->bc[b].state, &st));
  }
  const double *band = s->cfg.j_band;
  if (ext[0] < band[0] || -ext[1] > band[1]) {
    int low = ext[0] < band[0];
    return ctx->api->fail_at(
        ctx, CSPH_ERR_NUMERIC, low ? imin : imax,
        low ? "the load (active tension, pressure) is too large for the material, the bulk "
              "modulus (kappa, poisson_ratio) too small for a near-incompressible tissue, or "
              "the cloud too coarse there; widen j_min only if the material is meant to "
              "change volume this much"
            : "the tissue is torn apart there: a load far too large, a boundary condition "
              "pulling against another, or too large a step",
        "the volume ratio J = det F reached %.4g, outside [j_min, j_max] = [%g, %g]",
        low ? ext[0] : -ext[1], band[0], band[1]);
  }
  return CSPH_OK;
}

static int step(csph_ctx *ctx, void *state, double t, double dt) {
  tl_state *s = state;
  if (!s->started) CSPH_TRY(start(s, t));
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    CSPH_TRY(s->newton.fn ? tl_newton_solve(s, t, dt) : tl_relax(s, t, dt));
    return commit(ctx, s, t, dt);
  }
  /* The material may stiffen (exponential laws): sub-step when the stable step, re-estimated
     every recheck_every steps, falls below the kernel's. */
  CSPH_TRY(tl_bc_stable_step(s, t, dt));
  double limit = tl_step_limit(s);
  int64_t sub = dt > limit ? (int64_t)ceil(dt / limit) : 1;
  if (sub > 1) CSPH_TRY(tl_report_limit(s, dt / (double)sub)); /* the sub-step taken */
  if (sub > s->cfg.max_substeps) {
    if (s->st.dt_bc < s->st.dt_limit)
      return ctx->api->error(
          ctx, CSPH_ERR_NUMERIC,
          "at t = %.6g s a step of %.3g s needs %lld sub-steps of the stable step %.3g s "
          "(max_substeps %lld): the boundary conditions' and cavities' limit %.3g s is below "
          "the tissue's %.3g s. Hint: a circulation's shut-valve stiffness is too large for "
          "the wall (raise its isovolumic_compliance), or a spring BC is too stiff",
          t, dt, (long long)sub, limit, (long long)s->cfg.max_substeps, s->st.dt_bc,
          s->st.dt_limit);
    return ctx->api->error(
        ctx, CSPH_ERR_NUMERIC,
        "at t = %.6g s the material stiffened until a step of %.3g s needs %lld sub-steps of "
        "its stable step %.3g s (max_substeps %lld). Hint: the load is probably far beyond "
        "what the tissue bears (an exponential law stiffens without bound); lower it, or "
        "raise max_substeps if the stiffening is real",
        t, dt, (long long)sub, limit, (long long)s->cfg.max_substeps);
  }
  if (sub > 1 && sub > s->st.substeps)
    ctx->api->log(ctx, CSPH_LOG_INFO,
                  "the stable step fell to %.3g s (the tissue's limit %.3g s, the boundary "
                  "conditions' and cavities' %.3g s), so each step of %.3g s takes %lld "
                  "sub-steps",
                  limit, s->st.dt_limit, s->st.dt_bc, dt, (long long)sub);
  if (sub > s->st.substeps) s->st.substeps = sub;
  for (int64_t k = 0; k < sub; k++) {
    CSPH_TRY(tl_advance(s, t + k * dt / sub, dt / sub));
    if (s->st.steps % s->cfg.recheck_every == 0) s->st.dt_limit = tl_stable_step(s);
  }
  s->st.residual = tl_residual(s);
  return commit(ctx, s, t, dt);
}

static int finalize(csph_ctx *ctx, void *state) {
  tl_state *s = state;
  const csph_api *api = ctx->api;
  double umax = 0;
  for (csph_index i = 0; i < s->n; i++) {
    double d[3] = {s->fd.x[3 * i] - s->fd.X[3 * i], s->fd.x[3 * i + 1] - s->fd.X[3 * i + 1],
                   s->fd.x[3 * i + 2] - s->fd.X[3 * i + 2]};
    umax = fmax(umax, csph_v3_dot(d, d));
  }
  CSPH_TRY(api->reduce(ctx, CSPH_MAX, &umax, 1));
  CSPH_TRY(api->metric(ctx, "max_displacement", sqrt(umax)));
  CSPH_TRY(api->metric(ctx, "kinetic_energy", s->st.ke_prev));
  CSPH_TRY(api->metric(ctx, "stable_step", s->st.dt_limit));
  CSPH_TRY(api->metric(ctx, "stable_step_reference", s->st.dt_limit0));
  if (isfinite(s->st.dt_bc_min)) CSPH_TRY(api->metric(ctx, "stable_step_bc_min", s->st.dt_bc_min));
  if (isfinite(s->st.dt_modes_min)) /* what the cavities' explicit coupling would have needed */
    CSPH_TRY(api->metric(ctx, "stable_step_cavities_explicit", s->st.dt_modes_min));
  if (s->modes.loads > 0 && s->cfg.integrator != TL_QUASI_STATIC) /* how they were coupled */
    CSPH_TRY(api->metric(ctx, "cavities_implicit", (double)s->modes.n));
  CSPH_TRY(api->metric(ctx, "substeps", (double)(s->st.substeps > 1 ? s->st.substeps : 1)));
  CSPH_TRY(api->metric(ctx, "residual", s->st.residual));
  const tl_viscous *vs = &s->visc;
  if (vs->lambda > 0) /* the largest rate of the viscous operator M^-1 K, estimated */
    CSPH_TRY(api->metric(ctx, "viscous.rate", vs->lambda));
  if (vs->on && vs->lambda > 0) { /* the split's cost */
    CSPH_TRY(api->metric(ctx, "viscous.stages_max", vs->stages_max));
    CSPH_TRY(api->metric(ctx, "viscous.stages_mean",
                         vs->halves ? (double)vs->stages_total / (double)vs->halves : 0));
    CSPH_TRY(api->metric(ctx, "viscous.operator_applications", (double)vs->applications));
    CSPH_TRY(api->metric(ctx, "viscous.retries", (double)vs->retries));
    CSPH_TRY(api->metric(ctx, "viscous.energy_gains", (double)vs->gains));
  }
  if (!s->started) return CSPH_OK;
  CSPH_TRY(api->metric(ctx, "j_min", s->acc.j_min));
  CSPH_TRY(api->metric(ctx, "j_max", s->acc.j_max));
  if (s->cfg.integrator == TL_QUASI_STATIC) {
    CSPH_TRY(api->metric(ctx, "kinetic_resets", (double)s->st.ke_resets));
    CSPH_TRY(api->metric(ctx, "iterations_max", (double)s->st.iterations_max));
    if (s->newton.fn) CSPH_TRY(tl_newton_metrics(s));
  }
  /* The energy balance: external + active work = stored + kinetic + dissipated. */
  double psi;
  CSPH_TRY(tl_stored_energy(s, &psi));
  const tl_accuracy *a = &s->acc;
  int qs = s->cfg.integrator == TL_QUASI_STATIC;
  double stored = psi - a->psi0, kinetic = qs ? 0 : s->st.ke_prev - a->ke0;
  double dissipated = qs ? 0 : a->w_dissipated;
  double in = a->w_external + a->w_active, out = stored + kinetic + dissipated;
  double scale =
      fabs(a->w_external) + fabs(a->w_active) + fabs(stored) + fabs(kinetic) + fabs(dissipated);
  CSPH_TRY(api->metric(ctx, "energy.external", a->w_external));
  CSPH_TRY(api->metric(ctx, "energy.active", a->w_active));
  CSPH_TRY(api->metric(ctx, "energy.stored", stored));
  CSPH_TRY(api->metric(ctx, "energy.kinetic", kinetic));
  CSPH_TRY(api->metric(ctx, "energy.dissipated", dissipated));
  CSPH_TRY(api->metric(ctx, "energy.mismatch", scale > 0 ? fabs(in - out) / scale : 0));
  if (a->momentum_valid)
    CSPH_TRY(api->metric(ctx, "momentum_drift",
                         a->momentum_scale > 0 ? a->momentum_drift / a->momentum_scale : 0));
  return CSPH_OK;
}

static void destroy(void *state) {
  tl_state *s = state;
  if (s == NULL) return;
  tl_work *w = &s->w;
  double *arrays[] = {
      s->nbr.vg,     s->nbr.vg_sum, s->nbr.spacing, w->mass,         w->frame,  w->P,
      w->A,          w->Fdot,       w->a,           w->f_ext,        w->f_dyn,  w->x0,
      w->v0,         w->kx,         w->kv,          w->xs,           w->vs,     w->psi,
      s->acc.f_prev, s->acc.x_prev, s->acc.e_prev,  s->acc.sig_prev, w->e1d,    w->e1d_rate,
      w->sig,        w->dsig,       s->act.y,       s->act.dy,       s->act.y0, s->act.ky};
  for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++) free(arrays[k]);
  tl_modes_free(&s->modes);
  tl_viscous_free(&s->visc);
  tl_newton_free(&s->newton);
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
    .version = "1.4",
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
