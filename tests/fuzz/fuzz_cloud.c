/*
 * Fuzz target: a particle cloud's file as geometry/point_cloud reads it (plugins/geometry/
 * point_cloud/cloud_file.c and ply.c): CSV, or PLY, ascii or binary. The first byte picks the
 * reader (even: CSV, odd: PLY), the rest is the file. A refusal must say why (fuzz_util.h);
 * a read that succeeds must have kept only finite values. CSPH_FUZZ_VERBOSE=1 prints what
 * each read answers.
 */
#define _DEFAULT_SOURCE /* mkstemps */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cloud_file.h"
#include "fuzz_util.h"
#include "mesh.h"
#include "ply.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size == 0) return 0;
  int ply = data[0] % 2;
  char csv_path[] = "/tmp/csph-fuzz-XXXXXX.csv", ply_path[] = "/tmp/csph-fuzz-XXXXXX.ply";
  char *path = ply ? ply_path : csv_path;
  if (fuzz_write(data + 1, size - 1, path, 4) != 0) return 0;
  size_t n = 0;
  char *text = pc_read_file(path, &n);
  unlink(path);
  if (text == NULL) return 0;
  csph_ctx ctx = {fuzz_api()};
  pc_table t;
  memset(&t, 0, sizeof t);
  fuzz_message()[0] = 0;
  if (ply) (void)pc_ply_has_faces(text, n); /* the look that decides cloud or surface */
  int rc = pc_table_read(&ctx, path, text, n, ply, &t);
  if (getenv("CSPH_FUZZ_VERBOSE"))
    fprintf(stderr, "read: %s (%ld rows)\n", rc == CSPH_OK ? "ok" : fuzz_message(), (long)t.n);
  if (rc != CSPH_OK && fuzz_message()[0] == 0) abort(); /* a refusal says why */
  if (rc == CSPH_OK)
    for (csph_index i = 0; i < t.n; i++)
      for (int k = 0; k < PC_NCOL; k++) {
        double v = t.rows[(size_t)PC_NCOL * i + k];
        if (t.have[k] ? !isfinite(v) : !isnan(v)) abort(); /* kept values are numbers */
      }
  pc_table_free(&t);
  free(text);
  return 0;
}
