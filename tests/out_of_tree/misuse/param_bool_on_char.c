/* Misuse: a char member for a boolean. The build must stop with:
   expect: CSPH_PARAM_BOOL: cfg.repeat must be int */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  char repeat;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_BOOL("repeat", cfg, repeat, "true", "Repeat."),
    CSPH_PARAM_END,
};
