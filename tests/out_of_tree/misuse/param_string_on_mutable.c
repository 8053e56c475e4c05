/* Misuse: a char * member for a string the kernel owns. The build must stop with:
   expect: CSPH_PARAM_STRING: cfg.set must be const char * */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  char *set;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_STRING("set", cfg, set, NULL, "Set."),
    CSPH_PARAM_END,
};
