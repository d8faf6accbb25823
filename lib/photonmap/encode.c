/*
 * The compact photon encodings: RGBE power and octahedral direction.
 *
 * SPDX-License-Identifier: MIT
 */
#include "photonmap/pm_internal.h"

/* Shared exponent after Ward ("Real pixels", Graphics Gems II), with a
 * rounding encoder: value = mantissa * 2^(E - 136), E = exponent + 128.
 * A zero largest channel (or one below 2^-128) gives all zero.
 *
 * The store path calls this once per photon, so it works on the bits:
 * the exponent is read from the double's exponent field, the scale 2^k is
 * built from bits, and floor(y + 0.5) for 0 <= y < 2^31 is a truncating
 * conversion. Every product is a power-of-two scaling of a float within
 * the double range, so it is exact, and so is y + 0.5 (y has at most 24
 * significant bits, all above 2^-44 once y >= 2^-20; below that, y + 0.5
 * truncates to 0 either way): the result is the exact rounding. */
static inline double pow2(int k) /* 2^k for -1022 <= k <= 1023 */
{
    uint64_t bits = (uint64_t)(k + 1023) << 52;
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

int qmc__rgbe_encode(const float rgb[3], uint32_t *out)
{
    float vf = rgb[0];
    if (rgb[1] > vf)
        vf = rgb[1];
    if (rgb[2] > vf)
        vf = rgb[2];
    if (!(vf > 0.0f)) {
        *out = 0;
        return 1;
    }
    double v = vf; /* a float: a normal double even when subnormal */
    uint64_t vb;
    memcpy(&vb, &v, sizeof vb);
    int e = (int)(vb >> 52 & 0x7ff) - 1022; /* v in [2^(e-1), 2^e) */
    if ((uint32_t)(v * pow2(8 - e) + 0.5) >= 256u)
        e++; /* the largest channel rounds up to the next power of two */
    if (e < -135) {
        *out = 0; /* tiny: rounds to zero */
        return 1;
    }
    if (e > 127)
        return 0;
    int ee = e < -127 ? -127 : e;
    double s = pow2(8 - ee);
    uint32_t m[3];
    for (int c = 0; c < 3; c++) {
        uint32_t q = (uint32_t)((double)rgb[c] * s + 0.5);
        m[c] = q > 255u ? 255u : q;
    }
    if ((m[0] | m[1] | m[2]) == 0) {
        *out = 0;
        return 1;
    }
    *out = m[0] | m[1] << 8 | m[2] << 16 | (uint32_t)(ee + 128) << 24;
    return 1;
}

/* Octahedral map (the unit sphere onto the octahedron |x|+|y|+|z| = 1,
 * the lower half folded out over the square), each of u, v quantised to
 * 2047 levels (-1023..1023)/1023 so that 0 and +-1 are exact: the axis
 * directions survive unchanged. */
#define OCT_LEVELS 1023.0f

static float sign_not_zero(float x) { return x < 0.0f ? -1.0f : 1.0f; }

/* floor(u * 1023 + 0.5), clamped to [-1023, 1023], plus 1023. The floor is
 * a truncation corrected by one for negative non-integers, so no library
 * call is made. */
static uint32_t quantise(float u)
{
    float f = u * OCT_LEVELS + 0.5f;
    int32_t t = (int32_t)f;
    t -= (float)t > f;
    if (t < -1023)
        t = -1023;
    if (t > 1023)
        t = 1023;
    return (uint32_t)(t + 1023);
}

uint32_t qmc__oct_encode(const float v[3])
{
    double n = fabs((double)v[0]) + fabs((double)v[1]) + fabs((double)v[2]);
    float x = (float)(v[0] / n), y = (float)(v[1] / n);
    if (v[2] < 0.0f) {
        float fx = (1.0f - fabsf(y)) * sign_not_zero(x);
        float fy = (1.0f - fabsf(x)) * sign_not_zero(y);
        x = fx;
        y = fy;
    }
    return quantise(x) | quantise(y) << 11;
}
