/*
 * "Viscosity" kernel of Mueller, Charypar & Gross 2003, support radius h:
 *   W = 15/(2 pi h^3) (-q^3/2 + q^2 + 1/(2q) - 1),  Laplacian = 45/(pi h^6) (h - r) > 0.
 * The thesis used it for electrophysiology because its Laplacian is positive. W and its
 * derivatives are singular at r = 0, so it cannot give Shepard volumes (no W(0)).
 */
#include <math.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

static void eval(size_t n, const double *r, const double *h, double *w, double *dwdr,
                 double *d2wdr2) {
  for (size_t k = 0; k < n; k++) {
    double hk = h[k], q = r[k] / hk, s = 15.0 / (2.0 * CSPH_PI * hk * hk * hk);
    double W = 0, dW = 0, d2W = 0; /* with respect to q */
    if (q <= 0) {
      W = INFINITY;
      dW = -INFINITY;
      d2W = INFINITY;
    } else if (q < 1) {
      W = -0.5 * q * q * q + q * q + 0.5 / q - 1;
      dW = -1.5 * q * q + 2 * q - 0.5 / (q * q);
      d2W = -3 * q + 2 + 1 / (q * q * q);
    }
    if (w) w[k] = s * W;
    if (dwdr) dwdr[k] = s * dW / hk;
    if (d2wdr2) d2wdr2[k] = s * d2W / (hk * hk);
  }
}

static const csph_kernel_fn fn = {
    .support = 1.0,
    .caps = CSPH_KCAP_W | CSPH_KCAP_DW | CSPH_KCAP_D2W,
    .eval = eval,
};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "kernels/mueller_viscosity",
    .kind = CSPH_KIND_KERNEL,
    .summary = "Mueller et al. 2003 viscosity kernel, support h; positive Laplacian, "
               "singular at r = 0",
    .version = "1.0",
    .iface_name = CSPH_KERNEL_IFACE,
    .iface_version = CSPH_KERNEL_IFACE_VERSION,
    .iface = &fn,
};

CSPH_PLUGIN(desc)
