/*
 * Ward's shared-exponent pixels and the adaptive run-length encoding of
 * scanlines (the encoding itself is in docs/image.md).
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>

#include "image/image_internal.h"

/* The largest encodable value: mantissa 255 at exponent byte 255. */
#define RGBE_MAX (255.0 * 0x1p119) /* about 1.6948e38 */

static double sanitize(float v)
{
    double d = (double)v;
    if (!(d > 0.0)) /* NaN, zero, negatives, -Inf */
        return 0.0;
    return d > RGBE_MAX ? RGBE_MAX : d; /* +Inf and the top octave */
}

void qmc_rgbe_encode(const float rgb[3], unsigned char rgbe[4])
{
    double r = sanitize(rgb[0]), g = sanitize(rgb[1]), b = sanitize(rgb[2]);
    double m = r > g ? r : g;
    if (b > m)
        m = b;
    if (m <= 1e-32) {
        rgbe[0] = rgbe[1] = rgbe[2] = rgbe[3] = 0;
        return;
    }
    int e;
    (void)frexp(m, &e); /* m = f * 2^e, f in [0.5, 1); e in -106 .. 127 */
    /* Scaling by a power of two is exact, so floor() sees the true value
     * and the largest channel lands in 128 .. 255. */
    rgbe[0] = (unsigned char)ldexp(r, 8 - e);
    rgbe[1] = (unsigned char)ldexp(g, 8 - e);
    rgbe[2] = (unsigned char)ldexp(b, 8 - e);
    rgbe[3] = (unsigned char)(e + 128);
}

void qmc_rgbe_decode(const unsigned char rgbe[4], float rgb[3])
{
    if (rgbe[3] == 0) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return;
    }
    double f = ldexp(1.0, (int)rgbe[3] - 136);
    rgb[0] = (float)((rgbe[0] + 0.5) * f);
    rgb[1] = (float)((rgbe[1] + 0.5) * f);
    rgb[2] = (float)((rgbe[2] + 0.5) * f);
}

/* One channel (bytes src[0], src[4], ... src[4(n-1)]): runs of 3 to 127
 * equal bytes as (128 + count, byte), everything else as literals of up
 * to 128 bytes (count, bytes...). A run costs 2 bytes for at least 3, a
 * literal count byte at most 1 per 128, so the output never exceeds
 * n + ceil(n / 128) bytes. */
static size_t encode_channel(const unsigned char *src, size_t n,
                             unsigned char *out)
{
    size_t i = 0, o = 0;
    while (i < n) {
        /* find where the next run of 3 or more starts */
        size_t at = i, run = 0;
        while (at < n) {
            run = 1;
            while (run < 127 && at + run < n &&
                   src[4 * (at + run)] == src[4 * at])
                run++;
            if (run >= 3)
                break;
            at += run; /* a maximal run under 3: nothing inside it */
        }
        while (i < at) {
            size_t k = at - i < 128 ? at - i : 128;
            out[o++] = (unsigned char)k;
            for (size_t j = 0; j < k; j++)
                out[o++] = src[4 * (i + j)];
            i += k;
        }
        if (at < n) {
            out[o++] = (unsigned char)(128 + run);
            out[o++] = src[4 * at];
            i = at + run;
        }
    }
    return o;
}

size_t qmc__rgbe_encode_scanline(const unsigned char *rgbe, size_t n,
                                 unsigned char *out)
{
    if (!qmc__rgbe_rle_width(n)) {
        memcpy(out, rgbe, 4 * n);
        return 4 * n;
    }
    size_t o = 0;
    out[o++] = 2;
    out[o++] = 2;
    out[o++] = (unsigned char)(n >> 8);
    out[o++] = (unsigned char)(n & 255);
    for (int c = 0; c < 4; c++)
        o += encode_channel(rgbe + c, n, out + o);
    return o;
}
