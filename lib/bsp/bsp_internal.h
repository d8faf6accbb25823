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

/* One node of the eight-wide BVH (QMC_BSP_BVH8), 256 bytes, aligned to
 * cache lines: the boxes of its children by axis (lo[k][i], hi[k][i] of
 * child i), and for each child either a node (count = 0: child is its
 * index) or a leaf (count > 0 triangles from child in qmc_bsp.tris).
 * Unused lanes have an empty box (lo = +inf, hi = -inf), which no ray
 * enters. */
typedef struct qmc__bvh_node {
    float lo[3][8];
    float hi[3][8];
    uint32_t child[8];
    uint32_t count[8];
} qmc__bvh_node;

/* Most triangles in one BVH leaf, and a bound on the BVH's depth (the
 * build's median splits keep it below). */
#define QMC__BVH_MAX_LEAF 8u
#define QMC__BVH_MAX_DEPTH 72

#define QMC__BSP_LEAF 3u
#define QMC__BSP_BIG_SCALAR 8u
#ifndef QMC__BSP_BIG
#define QMC__BSP_BIG 32u /* a multiple of 8, at most 64 */
#endif

/* x86-64 with GCC or Clang: the occluder filter gets an AVX2 variant
 * chosen at run time; elsewhere the portable loop is the only one. */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define QMC__BSP_X86 1
#else
#define QMC__BSP_X86 0
#endif
/* Nodes, leaf sizes and references are indexed by 30 or 32 bits. */
#define QMC__BSP_MAX_NODES ((size_t)1 << 30)
#define QMC__BSP_MAX_LEAF ((size_t)1 << 30)

struct qmc_bsp {
    qmc__alloc alloc;
    qmc__bsp_node *nodes; /* the kd-tree, or NULL */
    qmc__bvh_node *bvh;   /* the BVH (nbvh nodes, root 0), or NULL   */
    size_t nbvh;
    void *bvh_mem;        /* the block bvh is aligned in             */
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
    /* The largest triangles (at most QMC__BSP_BIG, each a sizeable
     * share of the root box's area, largest first): the any-hit query
     * tries them before the traversal, where they end most shadow rays
     * of a room at once (walls, floors). Copies; they stay in the leaves
     * too. Without AVX2 only the first QMC__BSP_BIG_SCALAR are tried. */
    qmc__bsp_tri big[QMC__BSP_BIG];
    uint32_t nbig;
    int avx2; /* AVX2 may be used: the filter below, the BVH's tests */
    int avx512; /* AVX-512F and VL too: the BVH's traversal compiled for
                 * them (same instructions, 32 vector registers) */
    /* the same vertices laid out by coordinate (row 3 j + k: coordinate
     * k of vertex j), lanes past nbig zero, for a filter that rules out
     * eight of them at once */
    float bigsoa[9][QMC__BSP_BIG];
    qmc_bsp_stats stats;
};

/* The box (lo[3], hi[3] in out) of the part of triangle v inside box bx
 * (same layout), rounded outwards to float and clamped to bx; 0 when the
 * triangle misses bx. */
int qmc__bsp_clip_bounds(double v[3][3], const float bx[6], float out[6]);

/* Build the BVH over the triangles marked in valid (nvalid of them):
 * t->bvh, t->tris and the tree's fields of t->stats. t->xyz, t->tri and
 * t->ntris must be set. On failure what it allocated is in t (freed by
 * qmc_bsp_destroy). */
qmc_status qmc__bvh_build(qmc_bsp *t, const qmc_bsp_options *o,
                          const uint8_t *valid, size_t nvalid);

#endif /* QMCGI_BSP_INTERNAL_H */
