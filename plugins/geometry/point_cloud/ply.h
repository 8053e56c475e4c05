/*
 * The PLY format as geometry/point_cloud reads it, for both of its readers (a particle cloud's
 * vertex element, a surface's vertices and faces): the header, and a cursor over the body.
 * ascii and binary_little_endian; elements of scalar and list properties.
 */
#ifndef CSPH_PC_PLY_H
#define CSPH_PC_PLY_H

#include <stddef.h>

#include <cardiosph/plugin.h>

enum { PC_PLY_MAXPROP = 64, PC_PLY_MAXELEM = 16, PC_PLY_NAME = 64 };

typedef struct pc_ply_property {
  char name[PC_PLY_NAME];
  int type; /* a scalar type (pc_ply_type) */
  int list; /* a list: a count of count_type, then that many items of type */
  int count_type;
} pc_ply_property;

typedef struct pc_ply_element {
  char name[PC_PLY_NAME];
  long long count; /* rows; no more than the file has bytes */
  int line;        /* the header line that declares it */
  int np;
  pc_ply_property p[PC_PLY_MAXPROP];
} pc_ply_element;

typedef struct pc_ply_header {
  int binary; /* 0 ascii, 1 binary_little_endian */
  int ne;
  pc_ply_element el[PC_PLY_MAXELEM];
  const char *body; /* the first byte after end_header */
  int body_line;    /* the line on which the body starts (ascii) */
} pc_ply_header;

/* Reads the header of the PLY text (size bytes) into *h. Errors cite the file and line; with
   ctx NULL, only their code. */
int pc_ply_read_header(csph_ctx *ctx, const char *path, const char *text, size_t size,
                       pc_ply_header *h);

/* Does the PLY text declare a non-empty face element (a surface, rather than a cloud)? 0 also
   when its header is broken. */
int pc_ply_has_faces(const char *text, size_t size);

/* The index of a scalar type name (char/int8 ... double/float64), -1 when unknown; its size in
   bytes; a little-endian value as a double. */
int pc_ply_type(const char *s);
extern const int pc_ply_size[8];
double pc_ply_value(const unsigned char *p, int type);

/* A reader of an element's values, row after row, ascii or binary. */
typedef struct pc_ply_cursor {
  const char *text, *end;
  int binary, line;
} pc_ply_cursor;

pc_ply_cursor pc_ply_body(const pc_ply_header *h, const char *text, size_t size);
/* The next value of type into *out: 0, -1 when the file or the field is not a number, -2 when
   an ascii line ends first. */
int pc_ply_next(pc_ply_cursor *c, int type, double *out);
/* Past the rest of an ascii row (nothing for binary). */
void pc_ply_end_row(pc_ply_cursor *c);

#endif
