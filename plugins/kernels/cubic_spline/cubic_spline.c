/*
 * Cubic B-spline kernel in 3D, support radius 2h (Monaghan & Lattanzio 1985):
 *   W = 1/(pi h^3) * { 1 - 1.5 q^2 + 0.75 q^3   for q < 1
 *                    { 0.25 (2 - q)^3           for 1 <= q < 2
 */
#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

static void eval(size_t n, const double *r, const double *h, double *w, double *dwdr,
                 double *d2wdr2) {
  for (size_t k = 0; k < n; k++) {
    double hk = h[k], q = r[k] / hk, s = 1.0 / (CSPH_PI * hk * hk * hk);
    double W = 0, dW = 0, d2W = 0; /* derivatives with respect to q */
    if (q < 1) {
      W = 1 - 1.5 * q * q + 0.75 * q * q * q;
      dW = -3 * q + 2.25 * q * q;
      d2W = -3 + 4.5 * q;
    } else if (q < 2) {
      double u = 2 - q;
      W = 0.25 * u * u * u;
      dW = -0.75 * u * u;
      d2W = 1.5 * u;
    }
    if (w) w[k] = s * W;
    if (dwdr) dwdr[k] = s * dW / hk;
    if (d2wdr2) d2wdr2[k] = s * d2W / (hk * hk);
  }
}

static const csph_kernel_fn fn = {
    .support = 2.0,
    .caps = CSPH_KCAP_W | CSPH_KCAP_W_ZERO | CSPH_KCAP_DW | CSPH_KCAP_D2W,
    .eval = eval,
};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "kernels/cubic_spline",
    .kind = CSPH_KIND_KERNEL,
    .summary = "Cubic B-spline kernel, support 2h",
    .version = "1.0",
    .iface_name = CSPH_KERNEL_IFACE,
    .iface_version = CSPH_KERNEL_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
