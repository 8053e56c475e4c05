/*
 * Reproducible random numbers for plug-ins (random clouds, synthetic data): xoshiro256**
 * seeded through splitmix64, the same sequence on every platform for a given seed. Header
 * only; each plug-in compiles its own copy.
 */
#ifndef CSPH_RNG_H
#define CSPH_RNG_H

#include <math.h>
#include <stdint.h>

typedef struct rng {
  uint64_t s[4];
} rng;

static inline uint64_t rng_splitmix64(uint64_t *x) {
  uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

static inline void rng_seed(rng *r, uint64_t seed) {
  for (int k = 0; k < 4; k++) r->s[k] = rng_splitmix64(&seed);
}

static inline uint64_t rng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* Uniform on [0, 1). */
static inline double rng_uniform(rng *r) {
  uint64_t *s = r->s;
  uint64_t result = rng_rotl(s[1] * 5, 7) * 9;
  uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rng_rotl(s[3], 45);
  return (double)(result >> 11) * 0x1.0p-53;
}

/* Standard normal, by the Box-Muller transform (one of the pair; clarity over speed). */
static inline double rng_normal(rng *r) {
  double u = 1 - rng_uniform(r), v = rng_uniform(r); /* u in (0, 1] */
  return sqrt(-2 * log(u)) * cos(2 * 3.14159265358979323846 * v);
}

#endif
