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
    qmc__pm_node *nodes;  /* count nodes (heap order once balanced)      */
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
void qmc__rgbe_decode(uint32_t rgbe, float rgb[3]);

/* ---- octahedral unit-vector code, 11 + 11 bits ----------------------- */

/* Encode a finite non-zero vector (normalised here) as a 22-bit code. */
uint32_t qmc__oct_encode(const float v[3]);
/* Decode to a unit vector. */
void qmc__oct_decode(uint32_t code, float v[3]);

/* Decode photon i of the map (any mode). */
void qmc__pm_decode(const qmc_photonmap *m, size_t i, qmc_photon *p);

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
