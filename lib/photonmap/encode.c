/*
 * The compact photon encodings: RGBE power and octahedral direction.
 *
 * SPDX-License-Identifier: MIT
 */
#include "photonmap/pm_internal.h"

/* Shared exponent after Ward ("Real pixels", Graphics Gems II), with a
 * rounding encoder: value = mantissa * 2^(E - 136), E = exponent + 128.
 * A zero largest channel (or one below 2^-128) gives all zero. */
int qmc__rgbe_encode(const float rgb[3], uint32_t *out)
{
    double v = rgb[0];
    if (rgb[1] > v)
        v = rgb[1];
    if (rgb[2] > v)
        v = rgb[2];
    if (!(v > 0.0)) {
        *out = 0;
        return 1;
    }
    int e;
    (void)frexp(v, &e); /* v in [2^(e-1), 2^e) */
    if (floor(ldexp(v, 8 - e) + 0.5) >= 256.0)
        e++; /* the largest channel rounds up to the next power of two */
    if (e < -127) {
        /* tiny: rounds to zero or to the smallest step */
        if (e < -135) {
            *out = 0;
            return 1;
        }
    }
    if (e > 127)
        return 0;
    int ee = e < -127 ? -127 : e;
    uint32_t m[3];
    for (int c = 0; c < 3; c++) {
        double q = floor(ldexp((double)rgb[c], 8 - ee) + 0.5);
        if (q > 255.0)
            q = 255.0;
        m[c] = (uint32_t)q;
    }
    if ((m[0] | m[1] | m[2]) == 0) {
        *out = 0;
        return 1;
    }
    *out = m[0] | m[1] << 8 | m[2] << 16 | (uint32_t)(ee + 128) << 24;
    return 1;
}

void qmc__rgbe_decode(uint32_t rgbe, float rgb[3])
{
    uint32_t E = rgbe >> 24;
    if (E == 0) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return;
    }
    float f;
    int ex = (int)E - 136; /* in [-135, 119] */
    if (ex >= -126) {
        /* a normal float: build 2^ex from its bits */
        uint32_t bits = (uint32_t)(ex + 127) << 23;
        memcpy(&f, &bits, sizeof f);
    } else {
        f = ldexpf(1.0f, ex);
    }
    rgb[0] = (float)(rgbe & 0xffu) * f;
    rgb[1] = (float)(rgbe >> 8 & 0xffu) * f;
    rgb[2] = (float)(rgbe >> 16 & 0xffu) * f;
}

/* Octahedral map (the unit sphere onto the octahedron |x|+|y|+|z| = 1,
 * the lower half folded out over the square), each of u, v quantised to
 * 2047 levels (-1023..1023)/1023 so that 0 and +-1 are exact: the axis
 * directions survive unchanged. */
#define OCT_LEVELS 1023.0f

static float sign_not_zero(float x) { return x < 0.0f ? -1.0f : 1.0f; }

static uint32_t quantise(float u)
{
    float q = floorf(u * OCT_LEVELS + 0.5f);
    if (q < -OCT_LEVELS)
        q = -OCT_LEVELS;
    if (q > OCT_LEVELS)
        q = OCT_LEVELS;
    return (uint32_t)(int32_t)(q + OCT_LEVELS);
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

void qmc__oct_decode(uint32_t code, float v[3])
{
    float x = ((float)(int32_t)(code & 0x7ffu) - OCT_LEVELS) / OCT_LEVELS;
    float y = ((float)(int32_t)(code >> 11 & 0x7ffu) - OCT_LEVELS) / OCT_LEVELS;
    float z = 1.0f - fabsf(x) - fabsf(y);
    if (z < 0.0f) {
        float fx = (1.0f - fabsf(y)) * sign_not_zero(x);
        float fy = (1.0f - fabsf(x)) * sign_not_zero(y);
        x = fx;
        y = fy;
    }
    float inv = 1.0f / sqrtf(x * x + y * y + z * z);
    v[0] = x * inv;
    v[1] = y * inv;
    v[2] = z * inv;
}
