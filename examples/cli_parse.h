/*
 * cli_parse.h: the number parsers the example programs' command lines
 * share. Included by examples only; everything here is static.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_EXAMPLES_CLI_PARSE_H
#define QMCGI_EXAMPLES_CLI_PARSE_H

#include <errno.h>
#include <math.h>
#include <stdlib.h>

/* A finite double filling all of s: 1 and *out, else 0. */
static int parse_double(const char *s, double *out)
{
    if (!s)
        return 0;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

/* A decimal unsigned integer filling all of s (no sign): 1 and *out,
 * else 0. */
static int parse_uint(const char *s, unsigned long long *out)
{
    if (!s || !*s || *s == '-')
        return 0;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end)
        return 0;
    *out = v;
    return 1;
}

#endif
