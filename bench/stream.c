/* Memory bandwidth of this machine, STREAM-style triad a = b + s c on arrays far larger
   than the caches, best of several passes, with the threads OMP_NUM_THREADS gives. Prints
   GB/s counting 3 x 8 bytes per element (read b, read c, write a). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(void) {
  const long n = 20 * 1000 * 1000; /* 3 x 160 MB */
  double *a = malloc(sizeof *a * n), *b = malloc(sizeof *b * n), *c = malloc(sizeof *c * n);
  if (!a || !b || !c) return 1;
#pragma omp parallel for schedule(static)
  for (long i = 0; i < n; i++) {
    a[i] = 0;
    b[i] = 1;
    c[i] = 2;
  }
  double best = 1e30;
  for (int pass = 0; pass < 6; pass++) {
    double t0 = now();
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; i++) a[i] = b[i] + 3.0 * c[i];
    double t = now() - t0;
    if (t < best) best = t;
  }
  printf("%.2f\n", 3.0 * 8 * n / best / 1e9);
  return a[n / 2] == 7.0 ? 0 : 1;
}
