/*
 * mech/static_newton: a Jacobian-free Newton-Krylov solver for static problems (csph_static),
 * on PETSc's SNES. The Jacobian's action is the directional difference of the residual
 * (PETSc's MFFD, one residual per Krylov iteration); the preconditioner is built from the
 * problem's approximation H = B^T C B + diag(d) (assembled by PETSc's PtAP product) and
 * factored or smoothed by the method `preconditioner` names; a backtracking line search
 * keeps each step inside the problem's domain and decreasing |g|. Why PETSc and not
 * KINSOL: docs/ARCHITECTURE.md ("The static solver").
 *
 * PETSc (and MPI under it) is initialised at this plug-in's first create in a process and
 * never finalised: MPI cannot start twice in one process, and `cardiosph fit` runs many
 * sessions. The object is linked -z nodelete, so that neither it nor PETSc is unloaded with
 * a session.
 */
#include <math.h>
#include <petscsnes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

#ifdef CSPH_SANITIZED
#include <sanitizer/lsan_interface.h>
#endif

#ifndef PETSC_SUCCESS /* before PETSc 3.19 */
#define PETSC_SUCCESS 0
#endif

enum { PC_CHOLESKY = 0, PC_LU = 1, PC_GAMG = 2, PC_ILU = 3, PC_JACOBI = 4, PC_NONE = 5 };
enum { LS_BASIC = 0, LS_BT = 1, LS_L2 = 2 };

typedef struct cfg {
  int64_t max_iterations;
  int64_t max_linear;
  int64_t restart;
  int64_t rebuild_every;
  double linear_tolerance;
  double shift;
  int eisenstat_walker;
  int preconditioner;
  int line_search;
} cfg;

static const csph_param params[] = {
    CSPH_PARAM_INT("max_iterations", cfg, max_iterations, "25", 1, 10000,
                   "The most Newton iterations of one solve; a solve that has not converged by "
                   "then returns unconverged (the mechanics then cuts its load increment)."),
    CSPH_PARAM_INT("max_linear", cfg, max_linear, "400", 1, 1e7,
                   "The most Krylov (GMRES) iterations of one Newton iteration."),
    CSPH_PARAM_INT("restart", cfg, restart, "100", 1, 10000, "GMRES's restart length."),
    CSPH_PARAM_INT("rebuild_every", cfg, rebuild_every, "1", 1, 10000,
                   "Newton iterations between rebuilds of the preconditioner (its matrix and "
                   "factorisation); 1: every iteration."),
    CSPH_PARAM_REAL("linear_tolerance", cfg, linear_tolerance, "1e-2", NULL, 0, 1,
                    "The Krylov solve's relative tolerance (the first one's, with "
                    "eisenstat_walker)."),
    CSPH_PARAM_REAL("shift", cfg, shift, "1e-3", NULL, 0, 1,
                    "H's diagonal grows by this fraction of itself before it is factored: an "
                    "SPH cloud's B has zero-energy (hourglass) modes, on which B^T C B alone is "
                    "singular."),
    CSPH_PARAM_BOOL("eisenstat_walker", cfg, eisenstat_walker, "false",
                    "Loosen the Krylov tolerance far from the solution and tighten it near it "
                    "(Eisenstat and Walker 1996), so that early iterations cost few residuals."),
    CSPH_PARAM_CHOICE(
        "preconditioner", cfg, preconditioner, "gamg", "cholesky|lu|gamg|ilu|jacobi|none",
        "How H = B^T C B + E^T diag(w) E + diag(d) preconditions GMRES: lu (a sparse direct "
        "factorisation, "
        "MUMPS), cholesky (CHOLMOD; refused by it where H is not positive definite, as under "
        "compressive stress), gamg (PETSc's algebraic multigrid with the rigid modes), ilu "
        "(incomplete LU, no fill), jacobi (its diagonal), none. docs/BENCHMARKS.md compares "
        "them."),
    CSPH_PARAM_CHOICE("line_search", cfg, line_search, "basic", "basic|bt|l2",
                      "basic: the full Newton step (the mechanics' load increments are the "
                      "globalisation: a solve that fails is retried with a smaller one); bt: "
                      "backtracking on |g|^2, which stalls where the first step overshoots "
                      "along a cloud's zero-energy modes; l2: a secant on |g|^2."),
    CSPH_PARAM_END,
};

typedef struct solver {
  cfg c;
  double *history;
  int cap_history;
  PetscInt *rows, *cols; /* B's pattern in PETSc's index type */
  size_t cap_rows, cap_cols;
} solver;

/* What the PETSc callbacks need during one solve. */
typedef struct run {
  const csph_static_problem *p;
  solver *sv;
  Mat B, C, H;
  Mat K2;    /* E^T diag(w) E, or NULL */
  int built; /* B, C and K2 are built (once per solve) */
  Vec diag;
  double measure; /* of the last residual SNES asked for (not the MFFD's) */
  int h_current;  /* H is that of the iterate SNES asks for next (the initial guess's) */
  int n_history;
  int64_t residuals;
  int domain_failures;
} run;

static int create(csph_ctx *ctx, const void *config, void **out) {
  PetscBool started;
  if (PetscInitialized(&started) != 0)
    return ctx->api->error(ctx, CSPH_ERR_INTERNAL, "PetscInitialized failed");
  if (!started) {
#ifdef CSPH_SANITIZED /* what MPI allocates as it starts is kept for the process's life */
    __lsan_disable();
#endif
    int rc = PetscInitializeNoArguments();
#ifdef CSPH_SANITIZED
    __lsan_enable();
#endif
    if (rc != 0)
      return ctx->api->error(ctx, CSPH_ERR_INTERNAL,
                             "PETSc (and MPI under it) could not be initialised");
    /* The session handles its own signals and reports its own errors. */
    PetscPopSignalHandler();
    PetscPushErrorHandler(PetscReturnErrorHandler, NULL);
  }
  solver *sv = calloc(1, sizeof *sv);
  if (sv == NULL) return CSPH_ERR_NOMEM;
  sv->c = *(const cfg *)config;
  *out = sv;
  return CSPH_OK;
}

static void destroy(void *state) {
  solver *sv = state;
  if (sv == NULL) return;
  free(sv->history);
  free(sv->rows);
  free(sv->cols);
  free(sv);
}

static int push_history(run *r, double m) {
  solver *sv = r->sv;
  if (r->n_history == sv->cap_history) {
    int nc = sv->cap_history ? 2 * sv->cap_history : 32;
    double *h = realloc(sv->history, sizeof *h * (size_t)nc);
    if (h == NULL) return -1;
    sv->history = h;
    sv->cap_history = nc;
  }
  sv->history[r->n_history++] = m;
  return 0;
}

/* g(y) into g by the problem: its return code into *rc, its measure into *m. */
static PetscErrorCode evaluate(run *r, Vec y, Vec g, double *m, int *rc) {
  const PetscScalar *yy;
  PetscScalar *gg;
  PetscCall(VecGetArrayRead(y, &yy));
  PetscCall(VecGetArray(g, &gg));
  *rc = r->p->residual(r->p->user, yy, gg, m);
  r->residuals++;
  PetscCall(VecRestoreArrayRead(y, &yy));
  PetscCall(VecRestoreArray(g, &gg));
  return PETSC_SUCCESS;
}

/* g for SNES: records the measure, and marks a state outside the domain. */
static PetscErrorCode snes_residual(SNES snes, Vec y, Vec g, void *user) {
  run *r = user;
  double m = NAN;
  int rc = 0;
  PetscCall(evaluate(r, y, g, &m, &rc));
  if (rc != 0) {
    r->domain_failures++;
    PetscCall(SNESSetFunctionDomainError(snes));
    return PETSC_SUCCESS;
  }
  r->measure = m;
  return PETSC_SUCCESS;
}

/* g for the Jacobian's directional differences: the measure is not the iterate's. */
static PetscErrorCode mf_residual(void *user, Vec y, Vec g) {
  double m;
  int rc = 0;
  PetscCall(evaluate(user, y, g, &m, &rc));
  return rc == 0 ? PETSC_SUCCESS : PETSC_ERR_USER;
}

/* E^T diag(w) E, once per solve: E's rows scaled by sqrt(w), then its product with itself. */
static PetscErrorCode build_k2(run *r, const csph_static_hessian *h) {
  size_t n = r->p->n, m2 = h->m2, nnz = (size_t)h->row2[m2];
  PetscInt *rows, *cols;
  PetscScalar *vals;
  PetscCall(PetscMalloc3(m2 + 1, &rows, nnz + 1, &cols, nnz + 1, &vals));
  for (size_t k = 0; k <= m2; k++) rows[k] = (PetscInt)h->row2[k];
  for (size_t k = 0; k < m2; k++) {
    double sw = sqrt(h->w[k]);
    for (int64_t e = h->row2[k]; e < h->row2[k + 1]; e++) {
      cols[e] = (PetscInt)h->col2[e];
      vals[e] = sw * h->val2[e];
    }
  }
  Mat E;
  PetscCall(MatCreate(PETSC_COMM_SELF, &E));
  PetscCall(MatSetSizes(E, (PetscInt)m2, (PetscInt)n, (PetscInt)m2, (PetscInt)n));
  PetscCall(MatSetType(E, MATSEQAIJ));
  PetscCall(MatSeqAIJSetPreallocationCSR(E, rows, cols, vals));
  PetscCall(PetscFree3(rows, cols, vals));
  PetscCall(MatTransposeMatMult(E, E, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &r->K2));
  PetscCall(MatDestroy(&E));
  return PETSC_SUCCESS;
}

/* B's pattern and values into an AIJ matrix (its pattern never changes in a solve). */
static PetscErrorCode build_b(run *r, const csph_static_hessian *h) {
  solver *sv = r->sv;
  r->built = 1;
  if (h->m2 > 0) PetscCall(build_k2(r, h));
  if (h->m == 0) return PETSC_SUCCESS; /* H = E^T diag(w) E alone */
  size_t n = r->p->n, nnz = (size_t)h->row[h->m];
  if (sv->cap_rows < h->m + 1) {
    free(sv->rows);
    sv->rows = malloc(sizeof *sv->rows * (h->m + 1));
    sv->cap_rows = sv->rows ? h->m + 1 : 0;
  }
  if (sv->cap_cols < nnz + 1) {
    free(sv->cols);
    sv->cols = malloc(sizeof *sv->cols * (nnz + 1));
    sv->cap_cols = sv->cols ? nnz + 1 : 0;
  }
  PetscCheck(sv->rows && sv->cols, PETSC_COMM_SELF, PETSC_ERR_MEM, "out of memory");
  for (size_t k = 0; k <= h->m; k++) sv->rows[k] = (PetscInt)h->row[k];
  for (size_t k = 0; k < nnz; k++) sv->cols[k] = (PetscInt)h->col[k];
  PetscCall(MatCreate(PETSC_COMM_SELF, &r->B));
  PetscCall(MatSetSizes(r->B, (PetscInt)h->m, (PetscInt)n, (PetscInt)h->m, (PetscInt)n));
  PetscCall(MatSetType(r->B, MATSEQAIJ));
  PetscCall(MatSeqAIJSetPreallocationCSR(r->B, sv->rows, sv->cols, h->val));
  /* C: cb x cb dense blocks on the diagonal */
  PetscInt cb = h->cb;
  PetscCall(MatCreateSeqAIJ(PETSC_COMM_SELF, (PetscInt)h->m, (PetscInt)h->m, cb, NULL, &r->C));
  PetscCall(MatSetOption(r->C, MAT_ROW_ORIENTED, PETSC_TRUE));
  return PETSC_SUCCESS;
}

/* H = B^T C B + E^T diag(w) E + diag(d), the held rows replaced by d. */
static PetscErrorCode assemble_h(run *r, const csph_static_hessian *h) {
  PetscInt cb = h->cb, nb = (PetscInt)(h->m / (size_t)cb), n = (PetscInt)r->p->n;
  PetscInt idx[81];
  PetscCheck(cb <= 9, PETSC_COMM_SELF, PETSC_ERR_SUP, "blocks of C above 9 x 9");
  PetscCheck(h->m > 0 || r->K2, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "an empty H");
  if (h->m == 0 && r->H == NULL)
    PetscCall(MatDuplicate(r->K2, MAT_COPY_VALUES, &r->H));
  else if (h->m == 0)
    PetscCall(MatCopy(r->K2, r->H, SAME_NONZERO_PATTERN));
  for (PetscInt b = 0; h->m > 0 && b < nb; b++) {
    for (PetscInt k = 0; k < cb; k++) idx[k] = b * cb + k;
    PetscCall(MatSetValues(r->C, cb, idx, cb, idx, h->C + (size_t)b * cb * cb, INSERT_VALUES));
  }
  if (h->m > 0) {
    PetscCall(MatAssemblyBegin(r->C, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(r->C, MAT_FINAL_ASSEMBLY));
    if (r->H == NULL)
      PetscCall(MatPtAP(r->C, r->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &r->H));
    else
      PetscCall(MatPtAP(r->C, r->B, MAT_REUSE_MATRIX, PETSC_DEFAULT, &r->H));
    if (r->K2) PetscCall(MatAXPY(r->H, 1.0, r->K2, SUBSET_NONZERO_PATTERN));
  }
  if (r->diag == NULL) PetscCall(VecCreateSeq(PETSC_COMM_SELF, n, &r->diag));
  PetscCall(MatGetDiagonal(r->H, r->diag));
  PetscScalar *dd;
  PetscInt n_fixed = 0;
  PetscCall(VecGetArray(r->diag, &dd));
  for (PetscInt k = 0; k < n; k++) {
    double dk = h->d ? h->d[k] : 0;
    if (h->fixed && h->fixed[k]) {
      dd[k] = dk != 0 ? dk : dd[k]; /* without d: the row's own diagonal */
      n_fixed++;
    } else {
      dd[k] = dd[k] * (1 + r->sv->c.shift) + dk;
    }
  }
  PetscCall(VecRestoreArray(r->diag, &dd));
  if (n_fixed > 0) {
    PetscInt *rows;
    PetscCall(PetscMalloc1(n_fixed, &rows));
    n_fixed = 0;
    for (PetscInt k = 0; k < n; k++)
      if (h->fixed[k]) rows[n_fixed++] = k;
    PetscCall(MatZeroRowsColumns(r->H, n_fixed, rows, 1.0, NULL, NULL));
    PetscCall(PetscFree(rows));
  }
  PetscCall(MatDiagonalSet(r->H, r->diag, INSERT_VALUES));
  return PETSC_SUCCESS;
}

static PetscErrorCode jacobian(SNES snes, Vec y, Mat J, Mat P, void *user) {
  run *r = user;
  Vec g;
  PetscCall(SNESGetFunction(snes, &g, NULL, NULL));
  PetscCall(MatMFFDSetBase(J, y, g));
  PetscCall(MatAssemblyBegin(J, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(J, MAT_FINAL_ASSEMBLY));
  if (r->p->hessian == NULL || P == J) return PETSC_SUCCESS;
  if (r->h_current) { /* assembled at the initial guess, before the solve */
    r->h_current = 0;
    return PETSC_SUCCESS;
  }
  PetscInt it;
  PetscCall(SNESGetIterationNumber(snes, &it));
  if (it % (PetscInt)r->sv->c.rebuild_every != 0) return PETSC_SUCCESS; /* H kept (lagged) */
  const PetscScalar *yy;
  csph_static_hessian h = {0};
  PetscCall(VecGetArrayRead(y, &yy));
  int rc = r->p->hessian(r->p->user, yy, &h);
  PetscCall(VecRestoreArrayRead(y, &yy));
  PetscCheck(rc == 0, PETSC_COMM_SELF, PETSC_ERR_USER, "the problem's hessian failed");
  if (!r->built) PetscCall(build_b(r, &h));
  PetscCall(assemble_h(r, &h));
  (void)P; /* P is r->H: set up before the solve */
  return PETSC_SUCCESS;
}

static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal xnorm, PetscReal snorm,
                                PetscReal fnorm, SNESConvergedReason *reason, void *user) {
  run *r = user;
  (void)snes;
  (void)xnorm;
  (void)snorm;
  (void)fnorm;
  *reason = SNES_CONVERGED_ITERATING;
  if (push_history(r, r->measure) != 0) *reason = SNES_DIVERGED_FUNCTION_COUNT;
  if (r->measure < r->p->tolerance)
    *reason = SNES_CONVERGED_FNORM_ABS;
  else if (!(r->measure == r->measure))
    *reason = SNES_DIVERGED_FNORM_NAN;
  else if (it >= (PetscInt)r->sv->c.max_iterations)
    *reason = SNES_DIVERGED_MAX_IT;
  return PETSC_SUCCESS;
}

/* The rigid modes of the points, for the multigrid's coarse spaces. */
static PetscErrorCode rigid_modes(Mat H, const double *coords, size_t n) {
  Vec xy;
  MatNullSpace ns;
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, (PetscInt)n, &xy));
  PetscCall(VecSetBlockSize(xy, 3));
  PetscScalar *a;
  PetscCall(VecGetArray(xy, &a));
  memcpy(a, coords, sizeof *a * n);
  PetscCall(VecRestoreArray(xy, &a));
  PetscCall(MatNullSpaceCreateRigidBody(xy, &ns));
  PetscCall(MatSetNearNullSpace(H, ns));
  PetscCall(MatNullSpaceDestroy(&ns));
  PetscCall(VecDestroy(&xy));
  return PETSC_SUCCESS;
}

static PetscErrorCode configure(SNES snes, run *r) {
  const cfg *c = &r->sv->c;
  KSP ksp;
  PC pc;
  SNESLineSearch ls;
  PetscCall(SNESSetType(snes, SNESNEWTONLS));
  PetscCall(SNESGetLineSearch(snes, &ls));
  PetscCall(SNESLineSearchSetType(ls, c->line_search == LS_BT      ? SNESLINESEARCHBT
                                      : c->line_search == LS_BASIC ? SNESLINESEARCHBASIC
                                                                   : SNESLINESEARCHL2));
  PetscCall(SNESSetTolerances(snes, 0, 0, 0, (PetscInt)c->max_iterations, PETSC_MAX_INT));
  PetscCall(SNESSetConvergenceTest(snes, converged, r, NULL));
  if (c->rebuild_every > 1) PetscCall(SNESSetLagPreconditioner(snes, (PetscInt)c->rebuild_every));
  PetscCall(SNESSetMaxLinearSolveFailures(snes, PETSC_MAX_INT));
  PetscCall(SNESGetKSP(snes, &ksp));
  PetscCall(KSPSetType(ksp, KSPGMRES));
  PetscCall(KSPGMRESSetRestart(ksp, (PetscInt)c->restart));
  PetscCall(KSPSetPCSide(ksp, PC_RIGHT)); /* the true residual's norm */
  PetscCall(KSPSetTolerances(ksp, c->linear_tolerance, 0, PETSC_DEFAULT, (PetscInt)c->max_linear));
  if (c->eisenstat_walker) PetscCall(SNESKSPSetUseEW(snes, PETSC_TRUE));
  PetscCall(KSPGetPC(ksp, &pc));
  int pcs = r->p->hessian ? c->preconditioner : PC_NONE;
  switch (pcs) {
  case PC_CHOLESKY:
    PetscCall(PCSetType(pc, PCCHOLESKY));
    PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERCHOLMOD));
    break;
  case PC_LU:
    PetscCall(PCSetType(pc, PCLU));
    PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
    break;
  case PC_GAMG:
    PetscCall(PCSetType(pc, PCGAMG));
    /* the levels' smoothers on H, not on the directional differences (a residual each) */
    PetscCall(PCSetUseAmat(pc, PETSC_FALSE));
    break;
  case PC_ILU:
    PetscCall(PCSetType(pc, PCILU));
    break;
  case PC_JACOBI:
    PetscCall(PCSetType(pc, PCJACOBI));
    break;
  default:
    PetscCall(PCSetType(pc, PCNONE));
  }
  /* PETSC_OPTIONS (the environment) may refine any of it: -snes_monitor, -ksp_monitor, ... */
  PetscCall(SNESSetFromOptions(snes));
  return PETSC_SUCCESS;
}

static PetscErrorCode solve_petsc(run *r, double *y, csph_static_report *rep) {
  const csph_static_problem *p = r->p;
  PetscInt n = (PetscInt)p->n;
  SNES snes;
  Vec x, g;
  Mat J;
  PetscCall(SNESCreate(PETSC_COMM_SELF, &snes));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, n, &x));
  PetscCall(VecDuplicate(x, &g));
  PetscScalar *xx;
  PetscCall(VecGetArray(x, &xx));
  memcpy(xx, y, sizeof *xx * (size_t)n);
  PetscCall(VecRestoreArray(x, &xx));
  PetscCall(SNESSetFunction(snes, g, snes_residual, r));
  PetscCall(MatCreateMFFD(PETSC_COMM_SELF, n, n, n, n, &J));
  PetscCall(MatMFFDSetFunction(J, mf_residual, r));
  Mat P = J;
  if (p->hessian) { /* the preconditioner's matrix at y, so that SNES and the PC see it */
    csph_static_hessian h = {0};
    PetscCheck(p->hessian(p->user, y, &h) == 0, PETSC_COMM_SELF, PETSC_ERR_USER,
               "the problem's hessian failed");
    PetscCall(build_b(r, &h));
    PetscCall(assemble_h(r, &h));
    if (r->sv->c.preconditioner == PC_GAMG && h.coords)
      PetscCall(rigid_modes(r->H, h.coords, p->n));
    P = r->H;
    r->h_current = 1;
  }
  PetscCall(SNESSetJacobian(snes, J, P, jacobian, r));
  PetscCall(configure(snes, r));
  PetscCall(SNESSolve(snes, NULL, x));
  SNESConvergedReason why;
  PetscInt its, lits;
  PetscCall(SNESGetConvergedReason(snes, &why));
  PetscCall(SNESGetIterationNumber(snes, &its));
  PetscCall(SNESGetLinearSolveIterations(snes, &lits));
  PetscCall(VecGetArray(x, &xx));
  memcpy(y, xx, sizeof *xx * (size_t)n);
  PetscCall(VecRestoreArray(x, &xx));
  rep->converged = why > 0 && r->measure < p->tolerance;
  rep->iterations = (int)its;
  rep->linear_iterations = lits;
  rep->measure = r->measure;
  if (!rep->converged) {
    const char *what = SNESConvergedReasons[why];
    if (why == SNES_DIVERGED_LINE_SEARCH)
      what = "the line search found no decrease";
    else if (why == SNES_DIVERGED_MAX_IT)
      what = "max_iterations reached";
    else if (why == SNES_DIVERGED_FUNCTION_DOMAIN)
      what = "every trial step left the domain (inverted particles)";
    else if (why == SNES_DIVERGED_LINEAR_SOLVE)
      what = "the Krylov solve failed";
    if (r->domain_failures > 0 && why == SNES_DIVERGED_LINE_SEARCH) /* the full step's way */
      what = "the Newton step left the domain (inverted particles)";
    snprintf(rep->reason, sizeof rep->reason, "%s", what);
  }
  PetscCall(MatDestroy(&J));
  PetscCall(VecDestroy(&x));
  PetscCall(VecDestroy(&g));
  PetscCall(SNESDestroy(&snes));
  return PETSC_SUCCESS;
}

static int solve(csph_ctx *ctx, void *state, const csph_static_problem *p, double *y,
                 csph_static_report *rep) {
  solver *sv = state;
  run r = {.p = p, .sv = sv, .measure = NAN};
  memset(rep, 0, sizeof *rep);
  PetscErrorCode e = solve_petsc(&r, y, rep);
  MatDestroy(&r.B);
  MatDestroy(&r.C);
  MatDestroy(&r.H);
  MatDestroy(&r.K2);
  VecDestroy(&r.diag);
  rep->residuals = r.residuals;
  rep->history = sv->history;
  rep->n_history = r.n_history;
  if (e != PETSC_SUCCESS) {
    const char *text = NULL;
    PetscErrorMessage(e, &text, NULL);
    return ctx->api->error(ctx, e == PETSC_ERR_MEM ? CSPH_ERR_NOMEM : CSPH_ERR_NUMERIC,
                           "PETSc failed in the Newton solve (error %d: %s)", (int)e,
                           text ? text : "unknown");
  }
  return CSPH_OK;
}

static const csph_static_fn fn = {solve};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "mech/static_newton",
    .kind = CSPH_KIND_SOLVER,
    .summary = "Jacobian-free Newton-Krylov static solver (PETSc SNES): GMRES on directional "
               "differences, preconditioned by the problem's B^T C B",
    .version = "1.0",
    .config_size = sizeof(cfg),
    .params = params,
    .create = create,
    .destroy = destroy,
    .iface_name = CSPH_STATIC_IFACE,
    .iface_version = CSPH_STATIC_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
