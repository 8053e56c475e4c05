/*
 * Designs of experiments for `cardiosph sweep`: a design file names scene parameters (the
 * --set keys) and how they vary; the plan is the list of runs, each a value per factor.
 *
 *   design: full | fractional | lhs
 *   factors:
 *     - {key: sarcomere.sigma0, levels: [300 kPa, 450 kPa, 600 kPa]}   # full, fractional
 *     - {key: wk.R_p, range: [3e7, 3e8], scale: log}                   # lhs (SI numbers)
 *   generators: [E = ABC, F = BCD]   # fractional: the factors after the first k - p, as
 *                                    # products of the base factors' letters A, B, C, ...
 *   runs: 50                         # lhs
 *   seed: 1                          # lhs
 *   set: [output.every=1.61s]        # overrides for every run
 *   metrics: [lv.edv, lv.ef]         # the table's columns (default: every metric)
 *   scene: ../lv_beat_0d.yaml        # the scene it was written for, relative to this file
 *                                    # (`cardiosph sweep` takes it when no SCENE is given)
 *
 * Full factorial: every combination of the levels, the first factor changing fastest (Yates'
 * standard order). Fractional 2^(k-p): two levels per factor, coded -1 and +1; the first k - p
 * factors form the full design, each generated factor is the product of its generator's
 * columns. Latin hypercube: `runs` strata per factor, one point in each, strata paired by
 * independent random permutations (seeded, reproducible).
 */
#ifndef CSPH_CLI_DESIGN_H
#define CSPH_CLI_DESIGN_H

#include <stddef.h>
#include <stdint.h>

enum { DESIGN_FULL = 0, DESIGN_FRACTIONAL = 1, DESIGN_LHS = 2 };
enum { DESIGN_MAX_FACTORS = 26 };

typedef struct design_factor {
  char *key;
  char **levels; /* full, fractional: the values as written (units allowed) */
  int n_levels;
  double lo, hi; /* lhs: the range, in the parameter's SI unit */
  int log_scale;
  int generator; /* fractional: bit mask of the base factors whose product it is; 0: base */
} design_factor;

typedef struct design {
  int kind;
  design_factor factor[DESIGN_MAX_FACTORS];
  int n_factors;
  int runs; /* lhs */
  uint64_t seed;
  char **sets; /* overrides for every run */
  int n_sets;
  char **metrics; /* NULL: every metric */
  int n_metrics;
  char *scene; /* the design's own scene (its path as given, joined to the design's folder), or
                  NULL */
  /* The plan: n_runs x n_factors level indices (full, fractional; fractional: 0 = low,
     1 = high) or values (lhs), row-major. */
  int n_runs;
  int *level;
  double *value;
} design;

/* Reads and checks a design file and builds its plan. On error returns nonzero with a
   message naming the file, line and column in err. */
int design_load(const char *path, design *d, char *err, size_t err_size);
/* Builds the plan of a design whose factors are set (design_load calls it). */
int design_plan(design *d, char *err, size_t err_size);
/* The value of factor f in run r, as the text given to --set (into buf). */
const char *design_value_text(const design *d, int r, int f, char *buf, size_t size);
/* The coded level of factor f in run r: -1/+1 (fractional, two-level full), the level index
   (full), or the value (lhs). */
double design_coded(const design *d, int r, int f);
void design_free(design *d);

#endif
