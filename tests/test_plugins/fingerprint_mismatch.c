/* A plug-in whose type sizes differ (it claims 8-byte particle indices). */
#include <cardiosph/plugin.h>

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION,
    .fingerprint = (CSPH_FINGERPRINT & ~(uint32_t)0xff00) | (8u << 8),
    .name = "test/fingerprint_mismatch",
    .kind = CSPH_KIND_OTHER,
    .summary = "built with other type sizes",
    .version = "0",
};

CSPH_PLUGIN(desc)
