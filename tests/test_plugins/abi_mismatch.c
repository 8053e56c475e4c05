/* A plug-in that claims another ABI version: the kernel must refuse it. */
#include <cardiosph/plugin.h>

static const csph_plugin desc = {
    .abi_version = CSPH_ABI_VERSION + 98,
    .fingerprint = CSPH_FINGERPRINT,
    .name = "test/abi_mismatch",
    .kind = CSPH_KIND_OTHER,
    .summary = "built for another ABI",
    .version = "0",
};

CSPH_PLUGIN(desc)
