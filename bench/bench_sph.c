/*
 * Benchmark of the kernel's SPH services in the reference configuration: neighbour lists
 * (fixed support and target count) and corrected gradients, on a vertex lattice and on a
 * random cloud. Prints one Markdown row per case: wall seconds (best of `repeat`),
 * particles per second and pairs per second.
 *   bench_sph PLUGIN_DIR PARTICLES_PER_EDGE REPEAT
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "loader/loader.h"
#include "sph/sph.h"

static double best_of(int repeat, double (*fn)(void *), void *arg) {
  double best = INFINITY;
  for (int r = 0; r < repeat; r++) {
    double t = fn(arg);
    if (t < best) best = t;
  }
  return best;
}

typedef struct job {
  const double *X, *V;
  csph_index n;
  const csph_kernel_fn *k;
  double support;
  int target, correct;
  int64_t pairs;
} job;

static double run(void *arg) {
  job *j = arg;
  csk_err e;
  csk_err_clear(&e);
  csk_nbr *nb;
  double t0 = csk_wall_seconds();
  if (csk_nbr_build(j->X, j->n, j->k, "k", j->support, j->target, NULL, &nb, &e) != CSPH_OK) {
    fprintf(stderr, "%s\n", e.msg);
    exit(1);
  }
  if (j->correct && csk_nbr_correct(nb, j->X, j->V, NULL, 4, 1e12, 1, &e) != CSPH_OK) {
    fprintf(stderr, "%s\n", e.msg);
    exit(1);
  }
  double t = csk_wall_seconds() - t0;
  j->pairs = nb->pub.pairs;
  csk_nbr_free(nb);
  return t;
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: bench_sph PLUGIN_DIR PARTICLES_PER_EDGE REPEAT\n");
    return 1;
  }
  int m = atoi(argv[2]), repeat = atoi(argv[3]);
  csk_arena a = {0};
  csk_loader L;
  csk_err e;
  csk_err_clear(&e);
  const char *dirs[] = {argv[1]};
  csk_lib *lib;
  if (csk_loader_init(&L, &a, dirs, 1, &e) ||
      csk_loader_open(&L, "kernels/wendland_c2", NULL, &lib, &e)) {
    fprintf(stderr, "%s\n", e.msg);
    return 1;
  }
  csph_index n = (csph_index)m * m * m;
  double d = 1e-3;
  double *lat = malloc(sizeof(double) * 3 * (size_t)n),
         *rnd = malloc(sizeof(double) * 3 * (size_t)n);
  double *V = malloc(sizeof(double) * (size_t)n);
  unsigned seed = 1;
  for (csph_index i = 0; i < n; i++) {
    lat[3 * i] = (i % m) * d;
    lat[3 * i + 1] = ((i / m) % m) * d;
    lat[3 * i + 2] = (i / (m * m)) * d;
    for (int c = 0; c < 3; c++) rnd[3 * i + c] = m * d * (rand_r(&seed) / (RAND_MAX + 1.0));
    V[i] = d * d * d;
  }
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  struct {
    const char *name;
    const double *X;
    double support;
    int target, correct;
  } cases[] = {
      {"lattice, support 2.01 mm (~30 nbrs)", lat, 2.01e-3, 0, 0},
      {"lattice, support 2.01 mm + corrected gradients", lat, 2.01e-3, 0, 1},
      {"random, 40 target neighbours", rnd, 0, 40, 0},
      {"random, 40 target neighbours + corrected gradients", rnd, 0, 40, 1},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    job j = {cases[c].X,       V, n, lib->desc->iface, cases[c].support, cases[c].target,
             cases[c].correct, 0};
    double t = best_of(repeat, run, &j);
    printf("| %s | %d | %lld | %d | %.3f | %.3g | %.3g |\n", cases[c].name, (int)n,
           (long long)j.pairs, threads, t, n / t, j.pairs / t);
  }
  free(lat);
  free(rnd);
  free(V);
  csk_loader_close_all(&L);
  csk_arena_free(&a);
  return 0;
}
