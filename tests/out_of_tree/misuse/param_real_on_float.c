/* Misuse: a float member for a real parameter. The build must stop with:
   expect: CSPH_PARAM_REAL: cfg.tension must be double */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  float tension;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_REAL("tension", cfg, tension, "1 kPa", "Pa", 0, 1e9, "Tension."),
    CSPH_PARAM_END,
};
