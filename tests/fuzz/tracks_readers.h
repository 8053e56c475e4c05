/*
 * The tracked-points readers, for fuzz_tracks. They are static functions of their plug-ins
 * (bc/tagged, mech/point_tracks); tracks_tagged.c and tracks_point_tracks.c compile each
 * plug-in's own source into the target, so that the fuzzer runs exactly the code a scene runs,
 * and expose its reader here. Each returns the reader's status; messages go to ctx's api.
 */
#ifndef CSPH_FUZZ_TRACKS_READERS_H
#define CSPH_FUZZ_TRACKS_READERS_H

#include <cardiosph/plugin.h>

/* bc/tagged's CSV: `point, t, x, y, z` rows. */
int fuzz_tagged_read(csph_ctx *ctx, const char *path);
/* mech/point_tracks' data file: a header of named columns with units, then rows. */
int fuzz_point_tracks_read(csph_ctx *ctx, const char *path);

/* A plug-in source compiled into a fuzz target exports no entry point (two would clash). */
#undef CSPH_PLUGIN
#define CSPH_PLUGIN(descriptor)                                                                    \
  __attribute__((unused)) static const struct csph_plugin *const csph_fuzz_entry = &(descriptor);

#endif
