/* bc/tagged's reader for fuzz_tracks; see tracks_readers.h. */
#define _POSIX_C_SOURCE 200809L /* as the plug-in's source asks, before any header */
#include <cardiosph/plugin.h>

#include "tracks_readers.h"

#include "../../plugins/bc/tagged/tagged.c"

int fuzz_tagged_read(csph_ctx *ctx, const char *path) {
  const cfg c = {.file = path, .group = "tracks"};
  void *s = NULL;
  int rc = create(ctx, &c, &s);
  if (rc == CSPH_OK) rc = read_file(ctx, s);
  destroy(s);
  return rc;
}
