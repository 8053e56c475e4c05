/* Misuse: a void * member for a sub-plug-in. The build must stop with:
   expect: CSPH_PARAM_PLUGIN: cfg.law must be csph_sub * */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  void *law;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_PLUGIN("law", cfg, law, "guccione", "mech/law_", "Law."),
    CSPH_PARAM_END,
};
