/*
 * What the text loaders (MGF, OBJ/MTL, PLY) share: a whole file into
 * memory, and numbers read with '.' as the decimal point whatever the C
 * locale says.
 *
 * SPDX-License-Identifier: MIT
 */
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

int qmc__num_chars(const char *s)
{
    if (!*s)
        return 0;
    for (const char *p = s; *p; p++)
        if (!((*p >= '0' && *p <= '9') || *p == '.' || *p == '-' || *p == '+' ||
              *p == 'e' || *p == 'E'))
            return 0;
    return 1;
}

/* The files' '.' is swapped for the locale's decimal point, since a host
 * may have called setlocale and strtod follows it. */
double qmc__c_strtod(const char *s, int *ok)
{
    const char *dp = localeconv()->decimal_point;
    char buf[128];
    const char *src = s;
    if (dp && (dp[0] != '.' || dp[1]) && strchr(s, '.')) {
        size_t dl = strlen(dp), w = 0;
        for (const char *p = s; *p; p++) {
            if (w + dl + 1 >= sizeof buf) {
                *ok = 0;
                return 0.0;
            }
            if (*p == '.') {
                memcpy(buf + w, dp, dl);
                w += dl;
            } else {
                buf[w++] = *p;
            }
        }
        buf[w] = 0;
        src = buf;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(src, &end);
    *ok = end != src && !*end && isfinite(v) &&
          !(errno == ERANGE && fabs(v) > 1.0);
    return v;
}

qmc_status qmc__read_file(const qmc__alloc *a, const char *path, size_t max,
                          char **buf, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return QMC_ERR_IO;
    size_t cap = 0, n = 0;
    char *b = NULL;
    for (;;) {
        if (n == cap) {
            if (cap >= max) {
                qmc__free(a, b);
                fclose(f);
                return QMC_ERR_RANGE;
            }
            size_t c = cap;
            if (qmc__grow(a, (void **)&b, &c, cap ? cap * 2 : 65536, 1, n)) {
                qmc__free(a, b);
                fclose(f);
                return QMC_ERR_OUT_OF_MEMORY;
            }
            cap = c;
        }
        size_t got = fread(b + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            int bad = ferror(f);
            fclose(f);
            if (bad) {
                qmc__free(a, b);
                return QMC_ERR_IO;
            }
            break;
        }
    }
    *buf = b;
    *len = n;
    return QMC_OK;
}

qmc_status qmc__load_begin(qmc_scene **out, const char *path,
                           const qmc_scene_options *opt, qmc_error_info *err,
                           qmc_scene **s)
{
    if (err) {
        memset(err, 0, sizeof *err);
        err->status = QMC_OK;
    }
    if (!out)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "out is NULL");
    *out = NULL;
    /* the member at fault, for the message (qmc_scene_create checks the
     * same and says only QMC_ERR_INVALID_ARG) */
    qmc_scene_options o;
    const char *why = NULL;
    if (qmc__scene_options_get(&o, opt, &why) != QMC_OK)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0, "%s",
                              why);
    qmc_status st = qmc_scene_create(s, opt);
    if (st != QMC_OK)
        return qmc__error_set(err, st, path, 0, 0, "%s",
                              qmc_status_string(st));
    return QMC_OK;
}

qmc_status qmc__load_end(qmc_scene *s, qmc_status st, const char *path,
                         qmc_error_info *err, qmc_scene **out)
{
    if (st == QMC_OK) {
        st = qmc_scene_finish(s);
        if (st != QMC_OK)
            qmc__error_set(err, st, path, 0, 0, "%s",
                           st == QMC_ERR_RANGE
                               ? "meshing makes too many elements"
                               : qmc_status_string(st));
    }
    if (st != QMC_OK) {
        qmc_scene_destroy(s);
        return st;
    }
    *out = s;
    return QMC_OK;
}
