/*
 * Units: parses values such as "15 kPa", "0.3 ms", "80 mmHg", "0.5 mL", "60 deg" and
 * converts them to the SI unit a parameter declares, refusing a wrong dimension.
 * Unit expressions: products and quotients of unit symbols with optional SI prefixes and
 * integer powers, e.g. "m^2/s", "Pa*s/m^3", "m^3/(Pa s)", "1/s".
 */
#ifndef CSK_UNITS_H
#define CSK_UNITS_H

#include <stddef.h>

enum { CSK_DIM_M, CSK_DIM_KG, CSK_DIM_S, CSK_DIM_A, CSK_DIM_K, CSK_NDIM };

typedef struct csk_dim {
  signed char e[CSK_NDIM]; /* exponents of m, kg, s, A, K */
} csk_dim;

typedef struct csk_quantity {
  double factor; /* value of one of this unit in SI */
  csk_dim dim;
} csk_quantity;

/* Parses a unit expression; on failure writes a reason to why and returns -1. */
int csk_unit_parse(const char *expr, csk_quantity *out, char *why, size_t why_size);

/* Parses "number [unit]" and converts it to si_unit (NULL or "" for dimensionless).
   A bare number is taken as already in si_unit. Returns 0, or -1 with a reason. */
int csk_value_parse(const char *text, const char *si_unit, double *out, char *why, size_t why_size);

int csk_dim_equal(csk_dim a, csk_dim b);
/* "pressure", "length", ... or NULL when the dimension has no common name. */
const char *csk_dim_name(csk_dim d);
/* Writes the dimension as base units, e.g. "kg m^-1 s^-2", or "1". */
void csk_dim_format(csk_dim d, char *out, size_t size);

#endif
