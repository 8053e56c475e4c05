/* Misuse: a char array for a path (the kernel writes a pointer). The build must stop with:
   expect: CSPH_PARAM_PATH: cfg.file must be const char * */
#include <stdint.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct cfg {
  char file[256];
} cfg;

const csph_param misuse_params[] = {
    CSPH_PARAM_PATH("file", cfg, file, "File.", 0),
    CSPH_PARAM_END,
};
