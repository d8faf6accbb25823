/*
 * Private to the photonmap module: the map's layout, the compact
 * encodings (RGBE power, octahedral direction) and helpers shared by its
 * source files. Not installed.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_PM_INTERNAL_H
#define QMCGI_PM_INTERNAL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "common/internal.h"
#include "qmcgi/photonmap.h"

/* One tree node: the position (all a traversal step reads) and a meta word
 *   bits 0-1   split axis (0, 1, 2) of the node once balanced
 *   bits 2-9   flags (compact mode)
 *   bits 10-31 octahedral direction code (compact mode), 11 + 11 bits.
 * 16 bytes, so four nodes share a cache line. */
typedef struct qmc__pm_node {
    float pos[3];
    uint32_t meta;
} qmc__pm_node;

/* The rest of a photon in full mode. */
typedef struct qmc__pm_full {
    float dir[3];
    float power[3];
    uint32_t flags;
} qmc__pm_full;

#define QMC__PM_AXIS_MASK 0x3u
#define QMC__PM_FLAGS_SHIFT 2
#define QMC__PM_DIR_SHIFT 10

struct qmc_photonmap {
    qmc__alloc alloc;
    qmc_photonmap_mode mode;
    int balanced;
    size_t count;
    size_t capacity;
    qmc__pm_node *nodes;  /* count nodes (heap order once balanced), see
                             qmc__pm_grow for their alignment            */
    void *nodes_mem;      /* the allocation holding nodes                */
    uint32_t *rgbe;       /* compact mode: count RGBE powers             */
    qmc__pm_full *full;   /* full mode: count payloads                   */
    float lo[3], hi[3];   /* bounds of the stored positions (count > 0)  */
};

/* Bytes per photon of each mode. */
static inline size_t qmc__pm_photon_size(qmc_photonmap_mode mode)
{
    return sizeof(qmc__pm_node) +
           (mode == QMC_PHOTONMAP_COMPACT ? sizeof(uint32_t)
                                          : sizeof(qmc__pm_full));
}

/* ---- Ward's RGBE shared exponent ------------------------------------- */

/* Encode non-negative finite RGB. Truncating encoder (as Ward's), so the
 * decoder's +0.5 centres the error: |decoded - x| <= 2^(e-9) where 2^e
 * bounds the largest channel, i.e. <= 0.4% of the largest channel. */
/* Returns 0 when the largest channel is too large (>= about 2^127). */
int qmc__rgbe_encode(const float rgb[3], uint32_t *out);
static inline void qmc__rgbe_decode(uint32_t rgbe, float rgb[3])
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

/* ---- octahedral unit-vector code, 11 + 11 bits ----------------------- */

/* Encode a finite non-zero vector (normalised here) as a 22-bit code. */
uint32_t qmc__oct_encode(const float v[3]);
/* Decode to a unit vector. Branch-free (the fold of the lower half is a
 * select): the queries decode every photon they hand to a visitor. */
static inline void qmc__oct_decode(uint32_t code, float v[3])
{
    const float step = 1.0f / 1023.0f;
    float x = (float)((int32_t)(code & 0x7ffu) - 1023) * step;
    float y = (float)((int32_t)(code >> 11 & 0x7ffu) - 1023) * step;
    float ax = fabsf(x), ay = fabsf(y);
    float z = 1.0f - ax - ay;
    float fx = copysignf(1.0f - ay, x), fy = copysignf(1.0f - ax, y);
    x = z < 0.0f ? fx : x;
    y = z < 0.0f ? fy : y;
    float inv = 1.0f / sqrtf(x * x + y * y + z * z);
    v[0] = x * inv;
    v[1] = y * inv;
    v[2] = z * inv;
}

/* Decode photon i of the map (any mode). */
static inline void qmc__pm_decode(const qmc_photonmap *m, size_t i,
                                  qmc_photon *p)
{
    const qmc__pm_node *nd = &m->nodes[i];
    memcpy(p->pos, nd->pos, sizeof p->pos);
    if (m->mode == QMC_PHOTONMAP_COMPACT) {
        qmc__oct_decode(nd->meta >> QMC__PM_DIR_SHIFT, p->dir);
        qmc__rgbe_decode(m->rgbe[i], p->power);
        p->flags = nd->meta >> QMC__PM_FLAGS_SHIFT & QMC_PHOTON_COMPACT_FLAGS;
    } else {
        const qmc__pm_full *f = &m->full[i];
        memcpy(p->dir, f->dir, sizeof p->dir);
        memcpy(p->power, f->power, sizeof p->power);
        p->flags = f->flags;
    }
}

/* Internal allocation of the arrays for `capacity` photons, keeping the
 * first `count`. On failure the map is unchanged. */
qmc_status qmc__pm_grow(qmc_photonmap *m, size_t capacity);

/* Recompute m->lo/m->hi from the nodes. */
void qmc__pm_update_bounds(qmc_photonmap *m);

static inline int qmc__pm_finite3(const float v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

#endif /* QMCGI_PM_INTERNAL_H */
