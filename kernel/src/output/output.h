/*
 * Run output: one compressed HDF5 file (run.h5) with per-particle fields at the output
 * times, global series and run metadata; an XDMF file (run.xdmf) beside it, rewritten
 * after every output step, so that ParaView opens the particle cloud directly; and
 * series.csv with every global and probe time series. Every output step is flushed, so
 * a run that fails later keeps what it wrote.
 *
 * HDF5 layout:
 *   /meta            attributes (scene, versions, threads, created) and datasets
 *                    scene_text, plugins (JSON: instances and parameters after defaults)
 *   /particles/gid   global ids; /particles/vertex 0..N-1 (XDMF Polyvertex topology)
 *   /static/<field>  fields that never change during the run (written once)
 *   /static/set_<s>  uint8 membership of each particle set (for viewing)
 *   /sets/<s>/index, gid, normal, area
 *   /steps/<000000>/<field>   changing fields, with attributes time and step
 *   /series/<column>          one extendible dataset per series.csv column
 */
#ifndef CSK_OUTPUT_H
#define CSK_OUTPUT_H

#include "base/base.h"

typedef struct csk_out_field {
  const char *name;
  csph_elem elem;
  int ncomp;
  const void *data; /* rows x ncomp, read at each write */
  int64_t rows;
  const char *unit;
  int is_static; /* never changes: written once under /static */
} csk_out_field;

typedef struct csk_out_set {
  const char *name;
  csph_index n;
  const csph_index *index;
  const double *normal; /* may be NULL */
  const double *area;   /* may be NULL */
} csk_out_set;

typedef struct csk_out_config {
  const char *dir;
  int compression; /* 0..9 */
  csph_index n_particles;
  const csph_gid *gid;
  const csk_out_field *fields;
  int n_fields;
  const char *position; /* field used as the XDMF geometry, or NULL */
  const csk_out_set *sets;
  int n_sets;
  const char *const *series; /* column names after "time" */
  int n_series;
  const char *scene_name, *scene_file, *scene_text, *plugins_json;
  int threads;
} csk_out_config;

typedef struct csk_output csk_output;

/* Creates the folder and the files. The config's arrays must outlive the output. */
int csk_out_open(csk_output **out, const csk_out_config *cfg, csk_err *e);
/* Writes the changing fields at one output time, then flushes and rewrites the XDMF. */
int csk_out_write_step(csk_output *o, int64_t step, double t, csk_err *e);
/* Appends one row of n_series values to series.csv and /series, then flushes. */
int csk_out_write_series(csk_output *o, double t, const double *values, csk_err *e);
/* Closes everything; safe on NULL. Returns the first error met while closing. */
int csk_out_close(csk_output **o, csk_err *e);
const char *csk_out_path(const csk_output *o, const char *which); /* "h5", "xdmf", "csv" */

#endif
