/* The control of the misuse cases: every row macro on a member of the right type compiles, and
   CSPH_API_HAS tells a slot the running kernel's api has from one it lacks. Built and run by
   check.sh. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cardiosph/plugin.h>
#include <cardiosph/plugin_util.h>

typedef struct item {
  double value;
} item;

typedef struct cfg {
  double tension;
  int64_t steps;
  int repeat, fill;
  const char *set, *file;
  double centre[3];
  csph_strings names;
  csph_sub *law;
  csph_list regions;
} cfg;

static const csph_param item_params[] = {
    CSPH_PARAM_REAL("value", item, value, "0", NULL, 0, 1, "A value."),
    CSPH_PARAM_END,
};

const csph_param correct_params[] = {
    CSPH_PARAM_REAL("tension", cfg, tension, "1 kPa", "Pa", 0, 1e9, "Tension."),
    CSPH_PARAM_INT("steps", cfg, steps, "10", 1, 100, "Steps."),
    CSPH_PARAM_BOOL("repeat", cfg, repeat, "true", "Repeat."),
    CSPH_PARAM_CHOICE("fill", cfg, fill, "a", "a|b", "Fill."),
    CSPH_PARAM_STRING("set", cfg, set, NULL, "Set."),
    CSPH_PARAM_PATH("file", cfg, file, "File.", 0),
    CSPH_PARAM_VEC3("centre", cfg, centre, "[0, 0, 0]", "m", "Centre."),
    CSPH_PARAM_STRINGS("names", cfg, names, NULL, "Names."),
    CSPH_PARAM_PLUGIN("law", cfg, law, "guccione", "mech/law_", "Law."),
    CSPH_PARAM_LIST("regions", cfg, regions, item_params, item, "Regions."),
    CSPH_PARAM_END,
};

static int say(csph_ctx *ctx, int code, const char *fmt, ...) {
  (void)ctx, (void)fmt;
  return code;
}

static int reduce(csph_ctx *ctx, int op, double *values, int n) {
  (void)ctx, (void)op, (void)values, (void)n;
  return CSPH_OK;
}

int main(void) {
  int failures = 0;
  /* the offsets are offsetof's, and the list's item size its struct's */
  failures += correct_params[1].offset != offsetof(cfg, steps);
  failures += correct_params[9].item_size != sizeof(item);
  csph_api api;
  memset(&api, 0, sizeof api);
  api.size = sizeof api;
  api.error = say;
  api.reduce = reduce;
  failures += !CSPH_API_HAS(&api, error) || !CSPH_API_HAS(&api, reduce);
  failures += CSPH_API_HAS(&api, self); /* in the table, but not filled */
  api.size = (uint32_t)offsetof(csph_api, reduce); /* an older kernel's, which ends before */
  failures += CSPH_API_HAS(&api, reduce) || !CSPH_API_HAS(&api, error);
  if (failures) fprintf(stderr, "correct_rows: %d checks failed\n", failures);
  return failures != 0;
}
