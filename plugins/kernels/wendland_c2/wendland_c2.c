/*
 * Wendland C2 kernel in 3D, support radius h (the thesis' convention, eq 3.17):
 *   W(q) = 21 / (2 pi h^3) (1 - q)^4 (1 + 4 q),  q = r / h < 1.
 * The thesis used it for mechanics.
 */
#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

static void eval(size_t n, const double *r, const double *h, double *w, double *dwdr,
                 double *d2wdr2) {
  for (size_t k = 0; k < n; k++) {
    double hk = h[k], q = r[k] / hk, s = 21.0 / (2.0 * CSPH_PI * hk * hk * hk);
    double u = q < 1 ? 1 - q : 0;
    if (w) w[k] = s * u * u * u * u * (1 + 4 * q);
    if (dwdr) dwdr[k] = -20.0 * s / hk * q * u * u * u; /* -105/(pi h^4) q (1-q)^3 */
    if (d2wdr2) d2wdr2[k] = -20.0 * s / (hk * hk) * u * u * (1 - 4 * q);
  }
}

static const csph_kernel_fn fn = {
    .support = 1.0,
    .caps = CSPH_KCAP_W | CSPH_KCAP_W_ZERO | CSPH_KCAP_DW | CSPH_KCAP_D2W,
    .eval = eval,
};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "kernels/wendland_c2",
    .kind = CSPH_KIND_KERNEL,
    .summary = "Wendland C2 kernel, support h: 21/(2 pi h^3) (1-q)^4 (1+4q)",
    .version = "1.0",
    .iface_name = CSPH_KERNEL_IFACE,
    .iface_version = CSPH_KERNEL_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
