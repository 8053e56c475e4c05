/* Misuse: a pointer member for a vector (the kernel writes three doubles). The build must stop
   with:
   expect: CSPH_PARAM_VEC3: cfg.centre must be double[3] */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  double *centre;
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_VEC3("centre", cfg, centre, "[0, 0, 0]", "m", "Centre."),
    CSPH_PARAM_END,
};
