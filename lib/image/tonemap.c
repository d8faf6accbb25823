/*
 * Tone mapping to 8-bit sRGB: exposure (fixed or Reinhard's key), clamp
 * or Reinhard's global operator, the sRGB curve or a power.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>

#include "image/image_internal.h"

void qmc_tonemap_options_default(qmc_tonemap_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->op = QMC_TONEMAP_CLAMP;
    opt->exposure = 1.0;
    opt->key = 0.0;
    opt->white = 0.0;
    opt->gamma = 0.0;
}

static int good(double v) { return isfinite(v) && v >= 0.0; }

static double luminance(const double c[3])
{
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
}

/* A channel as the operator sees it: NaN and negatives are 0, +Inf stays
 * and saturates. */
static double channel(float v)
{
    return v > 0.0f ? (double)v : 0.0;
}

/* The 8-bit code of v is round(255 curve(v)), so it is k exactly when v
 * lies between the thresholds curve^-1((k - 1/2) / 255) and the next: 255
 * thresholds from the inverse curve, then 8 comparisons a channel instead
 * of a pow. thr[0] is unused. */
static void thresholds(double gamma, double thr[256])
{
    thr[0] = -INFINITY;
    for (int k = 1; k < 256; k++) {
        double s = (k - 0.5) / 255.0;
        if (gamma == 0.0)
            thr[k] = s <= 0.04045 ? s / 12.92
                                  : pow((s + 0.055) / 1.055, 2.4);
        else
            thr[k] = pow(s, gamma);
    }
}

static unsigned char encode8(double v, const double thr[256])
{
    unsigned k = 0;
    for (unsigned step = 128; step; step >>= 1) /* no branches */
        k += step & (0u - (unsigned)(v >= thr[k + step])); /* NaN: 0 */
    return (unsigned char)k;
}

/* Reinhard's key: the geometric mean of 1e-6 + L over the finite pixels. */
static double log_mean(const qmc_image *img)
{
    size_t n = (size_t)img->width * img->height, used = 0;
    double sum = 0.0;
    for (size_t i = 0; i < n; i++) {
        double c[3] = {channel(img->data[3 * i]),
                       channel(img->data[3 * i + 1]),
                       channel(img->data[3 * i + 2])};
        double L = luminance(c);
        if (isfinite(L)) {
            sum += log(1e-6 + L);
            used++;
        }
    }
    return used ? exp(sum / (double)used) : 1.0;
}

qmc_status qmc_image_tonemap(const qmc_image *img,
                             const qmc_tonemap_options *opt,
                             unsigned char *out, size_t stride)
{
    if (!img || !out)
        return QMC_ERR_INVALID_ARG;
    qmc_tonemap_options o;
    qmc_tonemap_options_default(&o);
    if (qmc__options_copy(&o, sizeof o, opt) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    if ((o.op != QMC_TONEMAP_CLAMP && o.op != QMC_TONEMAP_REINHARD) ||
        !good(o.exposure) || !good(o.key) || !good(o.white) ||
        !good(o.gamma))
        return QMC_ERR_INVALID_ARG;
    size_t W = img->width;
    if (stride == 0)
        stride = 3 * W;
    if (stride < 3 * W)
        return QMC_ERR_INVALID_ARG;
    double scale = o.exposure;
    if (o.key > 0.0)
        scale = o.key / log_mean(img);
    double inv_w2 = o.white > 0.0 ? 1.0 / (o.white * o.white) : 0.0;
    double thr[256];
    thresholds(o.gamma, thr);
    for (uint32_t y = 0; y < img->height; y++) {
        const float *px = img->data + 3 * (size_t)y * W;
        unsigned char *dst = out + (size_t)y * stride;
        for (size_t x = 0; x < W; x++, px += 3, dst += 3) {
            double c[3];
            for (int k = 0; k < 3; k++)
                c[k] = channel(px[k]) * scale;
            if (o.op == QMC_TONEMAP_REINHARD) {
                double L = luminance(c);
                if (isinf(L)) {
                    for (int k = 0; k < 3; k++)
                        c[k] = isinf(c[k]) ? 1.0 : 0.0;
                } else if (L > 0.0) {
                    double f = (1.0 + L * inv_w2) / (1.0 + L);
                    for (int k = 0; k < 3; k++)
                        c[k] *= f;
                }
            }
            for (int k = 0; k < 3; k++)
                dst[k] = encode8(c[k], thr);
        }
    }
    return QMC_OK;
}
