/* Misuse: an int64_t member for a choice (the kernel writes an int). The build must stop with:
   expect: CSPH_PARAM_CHOICE: cfg.fill must be int */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  int64_t fill;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_CHOICE("fill", cfg, fill, "a", "a|b", "Fill."),
    CSPH_PARAM_END,
};
