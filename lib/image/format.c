/*
 * Writing by the file name's extension, and the Radiance header lines
 * that say how a picture was made (VIEW=, SOFTWARE=).
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdio.h>

#include "image/image_internal.h"

#define PI 3.14159265358979323846

static int ends_with_ci(const char *s, const char *ext)
{
    size_t n = strlen(s), m = strlen(ext);
    if (n < m)
        return 0;
    for (size_t i = 0; i < m; i++) {
        char c = s[n - m + i];
        if (c >= 'A' && c <= 'Z')
            c = (char)(c - 'A' + 'a');
        if (c != ext[i])
            return 0;
    }
    return 1;
}

qmc_status qmc_image_write(const qmc_image *img, const char *path,
                           qmc_error_info *err)
{
    if (!img || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    if (ends_with_ci(path, ".hdr") || ends_with_ci(path, ".pic"))
        return qmc_image_write_hdr(img, path, err);
    if (ends_with_ci(path, ".pfm"))
        return qmc_image_write_pfm(img, path, err);
    if (ends_with_ci(path, ".exr"))
        return qmc_image_write_exr(img, path, QMC_IMAGE_FLOAT, err);
    return qmc__error_set(err, QMC_ERR_UNSUPPORTED, path, 0, 0,
                          "unknown picture format: the name must end in "
                          ".hdr, .pic, .pfm or .exr");
}

/* Whether line [s, e) starts with key. */
static int line_is(const char *s, const char *e, const char *key)
{
    size_t k = strlen(key);
    return (size_t)(e - s) >= k && memcmp(s, key, k) == 0;
}

qmc_status qmc_image_set_view(qmc_image *img, const double vp[3],
                              const double vd[3], const double vu[3], double vh,
                              double vv)
{
    if (!img || !vp || !vd || !vu)
        return QMC_ERR_INVALID_ARG;
    for (int k = 0; k < 3; k++)
        if (!isfinite(vp[k]) || !isfinite(vd[k]) || !isfinite(vu[k]))
            return QMC_ERR_INVALID_ARG;
    if (!(vh > 0 && vh < 180) || !(vv >= 0 && vv < 180))
        return QMC_ERR_INVALID_ARG;
    if (vv == 0) /* square pixels, as rpict derives it */
        vv = 2 * atan(tan(vh * PI / 360) * img->height / img->width) * 180 / PI;
    char view[600];
    int n = snprintf(view, sizeof view,
                     "VIEW= -vtv -vp %.9g %.9g %.9g -vd %.9g %.9g %.9g "
                     "-vu %.9g %.9g %.9g -vh %.9g -vv %.9g -vo 0 -va 0 "
                     "-vs 0 -vl 0\nSOFTWARE= libqmcgi %s\n",
                     vp[0], vp[1], vp[2], vd[0], vd[1], vd[2], vu[0], vu[1],
                     vu[2], vh, vv, qmc_version_string());
    if (n < 0 || (size_t)n >= sizeof view)
        return QMC_ERR_INVALID_ARG;
    /* the old lines less VIEW= and SOFTWARE=, then the new ones */
    size_t old = img->header_len;
    char *h = qmc__malloc(&img->alloc, old + (size_t)n + 1);
    if (!h)
        return QMC_ERR_OUT_OF_MEMORY;
    size_t w = 0;
    for (const char *s = img->header ? img->header : "", *e; *s; s = e) {
        e = strchr(s, '\n');
        e = e ? e + 1 : s + strlen(s);
        if (line_is(s, e, "VIEW=") || line_is(s, e, "SOFTWARE="))
            continue;
        memcpy(h + w, s, (size_t)(e - s));
        w += (size_t)(e - s);
    }
    memcpy(h + w, view, (size_t)n + 1);
    qmc_status st = qmc_image_set_header(img, h);
    qmc__free(&img->alloc, h);
    return st;
}
