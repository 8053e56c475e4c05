/* A one-line "constitutive law" sub-plug-in, built as test/law_linear (interface version 1)
   and test/law_future (version 2, which the parent must refuse). */
#include <stddef.h>

#include <cardiosph/plugin.h>

#include "test_law.h"

#ifdef LAW_FUTURE
#define NAME "test/law_future"
#define IFACE_VERSION 2u
#else
#define NAME "test/law_linear"
#define IFACE_VERSION 1u
#endif

typedef struct cfg {
  double modulus;
} cfg;

static const csph_param params[] = {
    {"modulus", CSPH_P_REAL, offsetof(cfg, modulus), "1 kPa", "Pa", 0, 1e12, NULL, "stiffness"},
    {NULL},
};

static double stress(const void *config, double strain) {
  return ((const cfg *)config)->modulus * strain;
}

static const test_law_iface iface = {stress};

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = CSPH_FINGERPRINT,
    .name = NAME,
    .kind = CSPH_KIND_LAW,
    .summary = "linear test law",
    .version = "0",
    .config_size = sizeof(cfg),
    .params = params,
    .iface_name = TEST_LAW_IFACE,
    .iface_version = IFACE_VERSION,
    .iface = &iface,
};

CSPH_PLUGIN(desc)
