/*
 * A particle cloud's file for geometry/point_cloud: CSV (a header line of column names; ',',
 * ';' or blank separated; '#' comments) or PLY (the vertex element; ascii or
 * binary_little_endian). Columns (PLY properties) by name; the reader keeps those it knows and
 * ignores the rest. Errors cite the file, line and column.
 */
#ifndef CSPH_PC_CLOUD_FILE_H
#define CSPH_PC_CLOUD_FILE_H

#include <stddef.h>

#include <cardiosph/plugin.h>

enum {
  PC_COL_X,
  PC_COL_Y,
  PC_COL_Z,
  PC_COL_VOLUME,
  PC_COL_TRANSMURAL,
  PC_COL_ECX,
  PC_COL_ECY,
  PC_COL_ECZ, /* e_circ */
  PC_COL_ELX,
  PC_COL_ELY,
  PC_COL_ELZ, /* e_long */
  PC_COL_FX,
  PC_COL_FY,
  PC_COL_FZ, /* fibre */
  PC_COL_SX,
  PC_COL_SY,
  PC_COL_SZ, /* sheet */
  PC_COL_NX,
  PC_COL_NY,
  PC_COL_NZ, /* sheet_normal */
  PC_COL_TAGS,
  PC_NCOL
};

/* The column names, PC_NCOL of them: x, y, z, volume, ..., tags. */
extern const char *const pc_col_name[PC_NCOL];

/* The rows of a cloud file: PC_NCOL values per row, NaN where the file has no such column. */
typedef struct pc_table {
  int have[PC_NCOL]; /* the file has this column */
  double *rows;      /* malloc'ed; pc_table_free frees it */
  csph_index n, cap;
} pc_table;

/* Reads the cloud file's text (NUL-terminated, size bytes) into *t, which starts zeroed: as
   PLY when ply is set, else as CSV. Checks the syntax only; what a column must hold (x, y, z,
   complete vectors) is the caller's. */
int pc_table_read(csph_ctx *ctx, const char *path, const char *text, size_t size, int ply,
                  pc_table *t);
void pc_table_free(pc_table *t);

#endif
