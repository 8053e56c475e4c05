/* The motion of test/affine_motion, shared with the tests that check against it:
   x(t) = X + (t / T) (G X + b). */
#ifndef CSPH_TEST_AFFINE_MOTION_H
#define CSPH_TEST_AFFINE_MOTION_H

static const double affine_G[9] = {0.10, -0.05, 0.02, 0.03, 0.08, -0.04, -0.01, 0.06, -0.12};
static const double affine_b[3] = {2e-4, -1e-4, 3e-4};

static inline void affine_motion(const double *X, double s, double *x) {
  for (int a = 0; a < 3; a++)
    x[a] = X[a] + s * (affine_G[3 * a] * X[0] + affine_G[3 * a + 1] * X[1] +
                       affine_G[3 * a + 2] * X[2] + affine_b[a]);
}

#endif
