/*
 * Ward's shared-exponent pixels and the adaptive run-length encoding of
 * scanlines (the encoding itself is in docs/image.md).
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>

#include "image/image_internal.h"

/* The largest encodable value: mantissa 255 at exponent byte 255. */
#define RGBE_MAX (255.0f * 0x1p119f) /* about 1.6948e38 */

static float sanitize(float v)
{
    if (!(v > 0.0f)) /* NaN, zero, negatives, -Inf */
        return 0.0f;
    return v > RGBE_MAX ? RGBE_MAX : v; /* +Inf and the top octave */
}

static float from_bits(uint32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

/* The arithmetic is in float and exact: with M the largest channel, a
 * normal float (M > 1e-32), frexp's exponent e is the biased exponent
 * field minus 126, and 2^(8-e) (8-e in -119 .. 114) is a normal float, so
 * c * 2^(8-e) is exact and the conversion truncates the true value. */
void qmc_rgbe_encode(const float rgb[3], unsigned char rgbe[4])
{
    float r = sanitize(rgb[0]), g = sanitize(rgb[1]), b = sanitize(rgb[2]);
    float m = r > g ? r : g;
    if (b > m)
        m = b;
    if ((double)m <= 1e-32) {
        rgbe[0] = rgbe[1] = rgbe[2] = rgbe[3] = 0;
        return;
    }
    uint32_t bits;
    memcpy(&bits, &m, sizeof bits);
    int e = (int)(bits >> 23) - 126; /* m = f 2^e, f in [0.5, 1) */
    float scale = from_bits((uint32_t)(8 - e + 127) << 23);
    rgbe[0] = (unsigned char)(r * scale);
    rgbe[1] = (unsigned char)(g * scale);
    rgbe[2] = (unsigned char)(b * scale);
    rgbe[3] = (unsigned char)(e + 128);
}

/* (q + 1/2) 2^(E-136) = (2q + 1) 2^(E-137): a 9-bit integer times a power
 * of two, exact in float. 2^(E-137) is a normal float for E >= 11; below,
 * ldexp makes the denormal. */
void qmc_rgbe_decode(const unsigned char rgbe[4], float rgb[3])
{
    unsigned E = rgbe[3];
    if (E == 0) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return;
    }
    float f = E >= 11 ? from_bits((uint32_t)(E - 10) << 23)
                      : ldexpf(1.0f, (int)E - 137);
    rgb[0] = (float)(2 * rgbe[0] + 1) * f;
    rgb[1] = (float)(2 * rgbe[1] + 1) * f;
    rgb[2] = (float)(2 * rgbe[2] + 1) * f;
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
