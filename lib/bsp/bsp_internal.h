/*
 * Private layout of the kd-tree shared by the builder and the queries.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_BSP_INTERNAL_H
#define QMCGI_BSP_INTERNAL_H

#include <stdint.h>

#include "common/internal.h"
#include "qmcgi/bsp.h"

/* One 8-byte node. Inner: word = (first child << 2) | axis (0..2), the two
 * children are adjacent (left = first child, right = first child + 1), and
 * split is the plane position. Leaf: word = (count << 2) | 3 and first is
 * the offset of its triangles in qmc_bsp.tris. */
typedef struct qmc__bsp_node {
    uint32_t word;
    union {
        float split;
        uint32_t first;
    } u;
} qmc__bsp_node;

/* One triangle reference of a leaf: the three vertices, copied in leaf
 * order so that a leaf's triangles are read from one place, and the
 * triangle's index in the caller's array. */
typedef struct qmc__bsp_tri {
    float v[9];
    uint32_t prim;
} qmc__bsp_tri;

#define QMC__BSP_LEAF 3u
/* Nodes, leaf sizes and references are indexed by 30 or 32 bits. */
#define QMC__BSP_MAX_NODES ((size_t)1 << 30)
#define QMC__BSP_MAX_LEAF ((size_t)1 << 30)

struct qmc_bsp {
    qmc__alloc alloc;
    qmc__bsp_node *nodes;
    qmc__bsp_tri *tris;
    /* Triangle data for qmc_bsp_hit_point: either a private copy (9
     * floats per triangle) or the caller's arrays. */
    float *verts9;
    const float *xyz;
    const uint32_t *tri;
    size_t ntris;
    size_t nverts;
    float bmin[3];
    float bmax[3];
    qmc_bsp_stats stats;
};

#endif /* QMCGI_BSP_INTERNAL_H */
