/* The compiled-in Sobol' direction numbers (Joe and Kuo 2008). Private. */
#ifndef QMCGI_SOBOL_TABLE_H
#define QMCGI_SOBOL_TABLE_H

#include <stdint.h>

/* Dimensions in the table (the first is van der Corput, degree 0). */
#define QMC__SOBOL_TABLE_DIMS 1024

/* Degree s of each dimension's primitive polynomial. */
extern const uint8_t qmc__sobol_degree[QMC__SOBOL_TABLE_DIMS];
/* Inner coefficients a_1..a_(s-1) as the integer a of the file. */
extern const uint32_t qmc__sobol_poly[QMC__SOBOL_TABLE_DIMS];
/* Initial direction numbers m_1..m_s, dimension after dimension. */
extern const uint32_t qmc__sobol_m[];

#endif
