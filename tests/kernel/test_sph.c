/* SPH services: neighbour lists against brute force, target counts, corrected gradients
   (affine exactness at every particle, ill-conditioning), Shepard volumes, surfaces. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cardiosph/plugin_util.h"
#include "loader/loader.h"
#include "sph/sph.h"
#include "testutil.h"

static csk_arena arena;
static csk_loader loader;

static const csph_kernel_fn *kernel(const char *name) {
  csk_err e;
  csk_err_clear(&e);
  if (loader.arena == NULL) {
    const char *dirs[] = {CSPH_BUILD_PLUGIN_DIR};
    ck_assert_int_eq(csk_loader_init(&loader, &arena, dirs, 1, &e), CSPH_OK);
  }
  csk_lib *lib;
  ck_assert_msg(csk_loader_open(&loader, name, NULL, &lib, &e) == CSPH_OK, "%s", e.msg);
  return lib->desc->iface;
}

typedef struct cloud {
  csph_index n;
  double *X, *V;
} cloud;

/* Vertex lattice of nx*ny*nz points, spacing d, dual-cell volumes. */
static cloud lattice(int nx, int ny, int nz, double d) {
  cloud c = {nx * ny * nz, malloc(sizeof(double) * 3 * nx * ny * nz),
             malloc(sizeof(double) * nx * ny * nz)};
  int k = 0;
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++, k++) {
        c.X[3 * k] = x * d;
        c.X[3 * k + 1] = y * d;
        c.X[3 * k + 2] = z * d;
        double w = (x == 0 || x == nx - 1 ? 0.5 : 1) * (y == 0 || y == ny - 1 ? 0.5 : 1) *
                   (nz == 1 ? 1 : (z == 0 || z == nz - 1 ? 0.5 : 1));
        c.V[k] = w * d * d * d;
      }
  return c;
}

/* Uniform random points in [0, L]^3 (rand_r for reproducibility), volumes L^3/n. */
static cloud random_cloud(int n, double L, unsigned seed) {
  cloud c = {n, malloc(sizeof(double) * 3 * n), malloc(sizeof(double) * n)};
  for (int k = 0; k < 3 * n; k++) c.X[k] = L * (rand_r(&seed) / (RAND_MAX + 1.0));
  for (int k = 0; k < n; k++) c.V[k] = L * L * L / n;
  return c;
}

static void cloud_free(cloud *c) {
  free(c->X);
  free(c->V);
}

static csk_nbr *build(const cloud *c, const char *kname, double support, int target) {
  csk_err e;
  csk_err_clear(&e);
  csk_nbr *nb = NULL;
  ck_assert_msg(csk_nbr_build(c->X, c->n, kernel(kname), kname, support, target, NULL, &nb, &e) ==
                    CSPH_OK,
                "%s", e.msg);
  return nb;
}

static double dist(const double *X, csph_index i, csph_index j) {
  double d = 0;
  for (int a = 0; a < 3; a++) d += (X[3 * i + a] - X[3 * j + a]) * (X[3 * i + a] - X[3 * j + a]);
  return sqrt(d);
}

static void check_against_brute_force(const cloud *c, const csk_nbr *nb) {
  for (csph_index i = 0; i < c->n; i++) {
    int64_t p = nb->offset[i];
    for (csph_index j = 0; j < c->n; j++) {
      if (j == i) continue;
      double r = dist(c->X, i, j), R = 0.5 * (nb->support[i] + nb->support[j]);
      if (r < R) {
        ck_assert_msg(p < nb->offset[i + 1] && nb->j[p] == j, "particle %d misses neighbour %d", i,
                      j);
        ck_assert_double_eq_tol(nb->r[p], r, 1e-15);
        /* gradient with respect to X_i points towards j for a decreasing kernel */
        double dot = 0;
        for (int a = 0; a < 3; a++)
          dot += nb->grad_w[3 * p + a] * (c->X[3 * j + a] - c->X[3 * i + a]);
        ck_assert(dot >= 0);
        p++;
      }
    }
    ck_assert_int_eq(p, nb->offset[i + 1]);
  }
}

START_TEST(fixed_support_matches_brute_force) {
  cloud c = random_cloud(600, 1e-2, 7);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 2.5e-3, 0);
  check_against_brute_force(&c, nb);
  ck_assert_int_gt(nb->pub.pairs, 0);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(target_count_matches_brute_force) {
  cloud c = random_cloud(600, 1e-2, 11);
  csk_nbr *nb = build(&c, "kernels/cubic_spline", 0, 30);
  check_against_brute_force(&c, nb);
  /* Lists are symmetric, and counts are near the target. */
  for (csph_index i = 0; i < c.n; i++)
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      int found = 0;
      for (int64_t q = nb->offset[j]; q < nb->offset[j + 1]; q++) found |= nb->j[q] == i;
      ck_assert(found);
    }
  ck_assert_msg(fabs(nb->pub.mean_count - 30) < 3, "mean count %g", nb->pub.mean_count);
  ck_assert_double_eq_tol(nb->h[0], nb->support[0] / 2.0, 1e-18);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(coincident_particles_refused) {
  cloud c = lattice(3, 3, 3, 1e-3);
  memcpy(c.X + 3 * 5, c.X + 3 * 4, 3 * sizeof(double));
  csk_err e;
  csk_err_clear(&e);
  csk_nbr *nb;
  ck_assert_int_eq(
      csk_nbr_build(c.X, c.n, kernel("kernels/wendland_c2"), "w", 2e-3, 0, NULL, &nb, &e),
      CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(e.msg, "coincide"));
  cloud_free(&c);
}
END_TEST

static void check_affine_exact(const cloud *c, const csk_nbr *nb, double tol) {
  const double A[9] = {0.3, -1.2, 0.7, 2.1, 0.4, -0.5, -0.9, 1.6, 1.1}, b[3] = {1, -2, 0.5};
  double *u = malloc(sizeof(double) * 3 * c->n);
  for (csph_index i = 0; i < c->n; i++)
    for (int a = 0; a < 3; a++)
      u[3 * i + a] = b[a] + A[3 * a] * c->X[3 * i] + A[3 * a + 1] * c->X[3 * i + 1] +
                     A[3 * a + 2] * c->X[3 * i + 2];
  double worst = 0;
  for (csph_index i = 0; i < c->n; i++) {
    double G[9] = {0};
    for (int64_t p = nb->offset[i]; p < nb->offset[i + 1]; p++) {
      csph_index j = nb->j[p];
      for (int a = 0; a < 3; a++)
        for (int k = 0; k < 3; k++)
          G[3 * a + k] += c->V[j] * (u[3 * j + a] - u[3 * i + a]) * nb->g[3 * p + k];
    }
    for (int k = 0; k < 9; k++) worst = fmax(worst, fabs(G[k] - A[k]));
  }
  ck_assert_msg(worst < tol, "worst error of the affine gradient: %g", worst);
  free(u);
}

START_TEST(corrected_gradient_exact_on_lattice) {
  cloud c = lattice(7, 6, 5, 1e-3);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 2.2e-3, 0);
  csk_err e;
  csk_err_clear(&e);
  ck_assert_msg(csk_nbr_correct(nb, c.X, c.V, NULL, 4, 1e6, 0, &e) == CSPH_OK, "%s", e.msg);
  check_affine_exact(&c, nb, 1e-10);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(corrected_gradient_exact_on_random_cloud) {
  cloud c = random_cloud(1500, 1e-2, 3);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 0, 40);
  csk_err e;
  csk_err_clear(&e);
  ck_assert_msg(csk_nbr_correct(nb, c.X, c.V, NULL, 4, 1e8, 0, &e) == CSPH_OK, "%s", e.msg);
  check_affine_exact(&c, nb, 1e-10);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(ill_conditioned_detected) {
  cloud c = lattice(8, 8, 1, 1e-3); /* a plane: K_i is singular everywhere */
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 2.2e-3, 0);
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_nbr_correct(nb, c.X, c.V, NULL, 4, 1e6, 0, &e), CSPH_ERR_INPUT);
  ck_assert_msg(strstr(e.msg, "K_i is singular or ill-conditioned at 64 particles") &&
                    strstr(e.msg, "particle 0 at (0, 0, 0) m"),
                "%s", e.msg);
  ck_assert(!nb->corrected_ready);
  ck_assert_int_eq(csk_nbr_correct(nb, c.X, c.V, NULL, 4, 1e6, 1, &e), CSPH_OK);
  ck_assert_int_eq(nb->n_uncorrected, 64);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(too_few_neighbours_detected) {
  cloud c = lattice(5, 5, 5, 1e-3);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 1.5e-3, 0); /* 6..18 neighbours */
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_nbr_correct(nb, c.X, c.V, NULL, 10, 1e6, 0, &e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(e.msg, "particle 0 at (0, 0, 0) m with 6 neighbours"));
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(shepard_volumes_on_lattice) {
  double d = 1e-3;
  cloud c = lattice(9, 9, 9, d);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 2.5 * d, 0);
  double *V = malloc(sizeof(double) * c.n);
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_sph_shepard(nb, V, &e), CSPH_OK);
  double worst = 0;
  for (int z = 3; z < 6; z++)
    for (int y = 3; y < 6; y++)
      for (int x = 3; x < 6; x++)
        worst = fmax(worst, fabs(V[x + 9 * (y + 9 * z)] / (d * d * d) - 1));
  ck_assert_msg(worst < 0.02, "interior Shepard volume off by %g", worst);
  free(V);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(shepard_needs_finite_w0) {
  cloud c = lattice(4, 4, 4, 1e-3);
  csk_nbr *nb = build(&c, "kernels/mueller_viscosity", 2.5e-3, 0);
  double V[64];
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_sph_shepard(nb, V, &e), CSPH_ERR_INPUT);
  ck_assert_ptr_nonnull(strstr(e.msg, "W(0)"));
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

START_TEST(indicator_surface_of_a_face) {
  /* The face x = xmax of a vertex lattice: normals along +x, total area = the face's. */
  double d = 0.5e-3;
  int n = 13;
  cloud c = lattice(n, n, n, d);
  csk_nbr *nb = build(&c, "kernels/wendland_c2", 2.2 * d, 0);
  csk_err e;
  csk_err_clear(&e);
  ck_assert_int_eq(csk_nbr_correct(nb, c.X, c.V, NULL, 4, 1e6, 0, &e), CSPH_OK);
  csph_index idx[13 * 13];
  int k = 0;
  for (int z = 0; z < n; z++)
    for (int y = 0; y < n; y++) idx[k++] = (n - 1) + n * (y + n * z);
  double normal[3 * 13 * 13], area[13 * 13];
  ck_assert_int_eq(csk_sph_surface(nb, c.X, c.V, c.n, idx, k, normal, area, &e), CSPH_OK);
  double total = 0, worst_cos = 1;
  for (int q = 0; q < k; q++) {
    total += area[q];
    int y = (idx[q] / n) % n, z = idx[q] / (n * n);
    if (y >= 3 && y <= n - 4 && z >= 3 && z <= n - 4) worst_cos = fmin(worst_cos, normal[3 * q]);
  }
  double exact = (n - 1) * d * (n - 1) * d;
  ck_assert_msg(worst_cos > 0.9999, "interior face normal off by %g rad", acos(worst_cos));
  ck_assert_msg(fabs(total / exact - 1) < 1e-6, "face area %.12g, exact %.12g", total, exact);
  csk_nbr_free(nb);
  cloud_free(&c);
}
END_TEST

/* plugin_util.h's cell grid: its k nearest points against a brute-force search in (squared
   distance, index) order, on a lattice (many ties) and a random cloud, for query points
   inside the cloud, on particles and far outside it (where the rings must not stop early). */
START_TEST(grid_nearest_matches_brute_force) {
  enum { N = 1000, K = 12 };
  static double X[3 * N];
  srand(7);
  for (int kind = 0; kind < 2; kind++) {
    for (int i = 0; i < N; i++)
      for (int a = 0; a < 3; a++)
        X[3 * i + a] = kind == 0 ? (double)((i / (a == 0   ? 1
                                                  : a == 1 ? 10
                                                           : 100)) %
                                            10)
                                 : rand() / (double)RAND_MAX;
    csph_grid g;
    ck_assert_int_eq(csph_grid_over(&g, X, N, 2.0), CSPH_OK);
    for (int q = 0; q < 300; q++) {
      double p[3];
      for (int a = 0; a < 3; a++) {
        double u = rand() / (double)RAND_MAX;
        p[a] = q < 100 ? X[3 * (q * 7) + a] : q < 200 ? 10 * u : -30 + 60 * u;
      }
      csph_index idx[K], want[K];
      double d2[K], wd2[K];
      int have = csph_grid_nearest(&g, X, p, K, idx, d2), n = 0;
      for (int i = 0; i < N; i++) { /* insertion into the K best, ties to the lower index */
        double d = 0;
        for (int a = 0; a < 3; a++) d += (X[3 * i + a] - p[a]) * (X[3 * i + a] - p[a]);
        if (n == K && d >= wd2[K - 1]) continue;
        int at = n < K ? n++ : K - 1;
        while (at > 0 && wd2[at - 1] > d) {
          wd2[at] = wd2[at - 1];
          want[at] = want[at - 1];
          at--;
        }
        wd2[at] = d;
        want[at] = i;
      }
      ck_assert_int_eq(have, K);
      for (int k = 0; k < K; k++)
        ck_assert_msg(idx[k] == want[k] && d2[k] == wd2[k],
                      "cloud %d, query %d: neighbour %d is %d (d2 %g), brute force %d (%g)", kind,
                      q, k, (int)idx[k], d2[k], (int)want[k], wd2[k]);
    }
    csph_grid_free(&g);
  }
  csph_grid empty;
  ck_assert_int_eq(csph_grid_over(&empty, X, 0, 2.0), CSPH_OK);
  csph_index i0;
  double d0;
  ck_assert_int_eq(csph_grid_nearest(&empty, X, X, 1, &i0, &d0), 0);
  csph_grid_free(&empty);
}
END_TEST

static Suite *sph_suite(void) {
  Suite *s = suite_create("sph");
  TCase *tc = tcase_create("neighbours");
  tcase_add_test(tc, fixed_support_matches_brute_force);
  tcase_add_test(tc, grid_nearest_matches_brute_force);
  tcase_add_test(tc, target_count_matches_brute_force);
  tcase_add_test(tc, coincident_particles_refused);
  suite_add_tcase(s, tc);
  tc = tcase_create("gradients");
  tcase_add_test(tc, corrected_gradient_exact_on_lattice);
  tcase_add_test(tc, corrected_gradient_exact_on_random_cloud);
  tcase_add_test(tc, ill_conditioned_detected);
  tcase_add_test(tc, too_few_neighbours_detected);
  suite_add_tcase(s, tc);
  tc = tcase_create("volumes_surfaces");
  tcase_add_test(tc, shepard_volumes_on_lattice);
  tcase_add_test(tc, shepard_needs_finite_w0);
  tcase_add_test(tc, indicator_surface_of_a_face);
  suite_add_tcase(s, tc);
  return s;
}

int main(void) { return tu_main(sph_suite(), NULL); }
