/* mech/point_tracks' reader for fuzz_tracks; see tracks_readers.h. */
#define _POSIX_C_SOURCE 200809L /* as the plug-in's source asks, before any header */
#include <cardiosph/plugin.h>

#include "tracks_readers.h"

#include "../../plugins/mech/point_tracks/point_tracks.c"

int fuzz_point_tracks_read(csph_ctx *ctx, const char *path) {
  const cfg c = {.data = path};
  void *s = NULL;
  int rc = create(ctx, &c, &s); /* reads and checks the tracks */
  destroy(s);
  return rc;
}
