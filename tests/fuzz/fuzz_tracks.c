/*
 * Fuzz target: tracked points as the plug-ins read them. The first byte picks the reader
 * (even: bc/tagged's `point, t, x, y, z` rows; odd: mech/point_tracks' data file, a header
 * of columns with units), the rest is the file (CSV). A refusal must say why (fuzz_util.h).
 * CSPH_FUZZ_VERBOSE=1 prints what each read answers.
 */
#define _DEFAULT_SOURCE /* mkstemps */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fuzz_util.h"
#include "tracks_readers.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size == 0) return 0;
  char path[] = "/tmp/csph-fuzz-XXXXXX.csv";
  if (fuzz_write(data + 1, size - 1, path, 4) != 0) return 0;
  csph_ctx ctx = {fuzz_api()};
  fuzz_message()[0] = 0;
  int rc = data[0] % 2 ? fuzz_point_tracks_read(&ctx, path) : fuzz_tagged_read(&ctx, path);
  if (getenv("CSPH_FUZZ_VERBOSE"))
    fprintf(stderr, "read: %s\n", rc == CSPH_OK ? "ok" : fuzz_message());
  if (rc != CSPH_OK && fuzz_message()[0] == 0) abort(); /* a refusal says why */
  unlink(path);
  return 0;
}
