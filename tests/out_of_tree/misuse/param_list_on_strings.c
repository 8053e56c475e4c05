/* Misuse: a csph_strings member for a list of maps. The build must stop with:
   expect: CSPH_PARAM_LIST: cfg.regions must be csph_list */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  csph_strings regions;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_LIST("regions", cfg, regions, NULL, int, "Regions."),
    CSPH_PARAM_END,
};
