/* Misuse: an int member for an integer parameter (the kernel writes 8 bytes, over 'next'). The
   build must stop with:
   expect: CSPH_PARAM_INT: cfg.steps must be int64_t */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  int steps;
  int next;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_INT("steps", cfg, steps, "10", 1, 100, "Steps."),
    CSPH_PARAM_END,
};
