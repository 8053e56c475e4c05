/*
 * Gaussian kernel in 3D truncated at r = 3h and renormalised so that its integral over
 * the support is exactly 1:  W = C exp(-q^2),  C = 1 / (pi^1.5 h^3 (erf 3 - 6 e^-9/sqrt(pi))).
 * It drops by exp(-9) ~ 1.2e-4 of its peak at the cut.
 */
#include <math.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

static void eval(size_t n, const double *r, const double *h, double *w, double *dwdr,
                 double *d2wdr2) {
  const double norm = 1.0 / (pow(CSPH_PI, 1.5) * (erf(3.0) - 6.0 * exp(-9.0) / sqrt(CSPH_PI)));
  for (size_t k = 0; k < n; k++) {
    double hk = h[k], q = r[k] / hk;
    double W = q < 3 ? norm / (hk * hk * hk) * exp(-q * q) : 0;
    if (w) w[k] = W;
    if (dwdr) dwdr[k] = -2 * q * W / hk;
    if (d2wdr2) d2wdr2[k] = (4 * q * q - 2) * W / (hk * hk);
  }
}

static const csph_kernel_fn fn = {
    .support = 3.0,
    .caps = CSPH_KCAP_W | CSPH_KCAP_W_ZERO | CSPH_KCAP_DW | CSPH_KCAP_D2W,
    .eval = eval,
};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "kernels/gaussian",
    .kind = CSPH_KIND_KERNEL,
    .summary = "Gaussian kernel truncated at 3h and renormalised",
    .version = "1.0",
    .iface_name = CSPH_KERNEL_IFACE,
    .iface_version = CSPH_KERNEL_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
