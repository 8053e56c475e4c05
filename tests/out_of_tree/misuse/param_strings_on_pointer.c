/* Misuse: a bare pointer for a list of strings. The build must stop with:
   expect: CSPH_PARAM_STRINGS: cfg.names must be csph_strings */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  const char **names;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_STRINGS("names", cfg, names, NULL, "Names."),
    CSPH_PARAM_END,
};
