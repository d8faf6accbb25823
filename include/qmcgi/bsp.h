/*
 * libqmcgi: quasi-Monte Carlo global illumination.
 *
 * bsp.h: the library's own ray caster. An eight-wide bounding volume
 * hierarchy over triangles (the default), or the paper's binary space
 * partition, a surface-area-heuristic kd-tree built in O(N log N) after
 * Wald & Havran (2006); both with the watertight ray/triangle test of
 * Woop, Benthin & Wald (2013). Closest hit and any hit (shadow rays), one
 * ray at a time or in streams.
 *
 * The module depends on common only and may be used on its own by a host
 * renderer on its own triangles. See docs/bsp.md.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_BSP_H
#define QMCGI_BSP_H

#include <stddef.h>
#include <stdint.h>

#include "qmcgi/common.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Opaque handle of a built tree. Immutable after qmc_bsp_create. */
typedef struct qmc_bsp qmc_bsp;

/* qmc_hit.prim of a ray that hit nothing. */
#define QMC_NO_HIT UINT32_MAX

/* A ray: the points org + t*dir for tnear <= t <= tfar. dir need not be
 * normalised (t is then in units of |dir|) but must be finite and not
 * zero; org finite; tnear and tfar not NaN, tnear <= tfar (tfar may be
 * +INFINITY). A ray that breaks these rules hits nothing. */
typedef struct qmc_ray {
    float org[3];
    float dir[3];
    float tnear;
    float tfar;
} qmc_ray;

/* The result of a closest-hit query. On a hit: t is the ray parameter,
 * prim the index of the triangle in the caller's index array, (u, v) the
 * barycentric coordinates of the hit point p = (1-u-v)*v0 + u*v1 + v*v2,
 * ng the unit geometric normal (v1-v0) x (v2-v0) / |...| (right-hand rule,
 * not flipped towards the ray). On a miss prim = QMC_NO_HIT and the other
 * fields are unspecified. */
typedef struct qmc_hit {
    float t;
    float u;
    float v;
    float ng[3];
    uint32_t prim;
} qmc_hit;

/* The two structures a tree can be built as. Both answer every query
 * the same way (the same closest triangle, t, u, v and normal, the same
 * any-hit answer); they differ in speed and memory:
 *
 * QMC_BSP_KDTREE: the SAH kd-tree described below (Wald & Havran 2006),
 *   the paper's BSP, with perfect splits: 8-byte nodes, a triangle
 *   referenced in every leaf it crosses. Half the BVH's speed or less on
 *   incoherent rays of large meshes (docs/bsp.md gives the figures).
 * QMC_BSP_BVH8: the default. An eight-wide bounding volume hierarchy
 *   built with the binned SAH and spatial splits, whose nodes test a ray
 *   against eight boxes at once (AVX2 or AVX-512 where the processor
 *   has it, chosen at run time, with the same answers). A
 *   triangle has at most 1.25 references on average. About twice as fast
 *   as the kd-tree on incoherent rays from surfaces (bounces, shadow
 *   rays) of large meshes, and faster on their camera rays too
 *   (docs/bsp.md). Of the options below it uses cost_traversal,
 *   cost_intersect, leaf_size (at most 8: nodes of up to this many
 *   triangles become leaves without a split), copy_vertices and
 *   allocator; the others are kd-tree options. */
typedef enum qmc_bsp_structure {
    QMC_BSP_KDTREE = 0,
    QMC_BSP_BVH8 = 1
} qmc_bsp_structure;

/* Build options. Fill with qmc_bsp_options_default() and change what you
 * need; struct_size lets the struct grow without breaking the ABI. */
typedef struct qmc_bsp_options {
    size_t struct_size;
    /* SAH cost of one traversal step and of one ray/triangle test
     * (defaults 1 and 1.5). Only their ratio matters. Must be > 0. */
    float cost_traversal;
    float cost_intersect;
    /* Factor (0, 1] applied to the cost of a split that cuts off empty
     * space (Wald & Havran's lambda; default 0.8; 1 = no bonus). */
    float empty_bonus;
    /* Memory weight of the SAH (default 0.2; 0 = pure SAH). Each
     * reference a split adds, by copying a triangle into both children,
     * costs this many intersection costs spread over N rays (N = valid
     * triangles): that is, doubling the references is worth
     * reference_cost intersections per ray. It barely changes trees of
     * ordinary meshes but keeps flat or overlapping clusters (many
     * coplanar triangles, where the pure SAH sees duplication as free)
     * from exploding. Must be >= 0 and finite. */
    float reference_cost;
    /* Deepest allowed node (root = 0). 0 = automatic,
     * 8 + 1.3 log2(N) (Havran). At most QMC_BSP_MAX_DEPTH. */
    unsigned max_depth;
    /* A node with at most this many triangles becomes a leaf without
     * trying to split it (default 1; 0 = let the SAH alone decide). */
    unsigned leaf_size;
    /* 1 (default): clip triangles to the node box when splitting
     * ("perfect splits", tighter tree); 0: use triangle bounding boxes. */
    int perfect_splits;
    /* The leaves hold their own copy of their triangles' vertices (40
     * bytes per reference), so traversal never reads the caller's arrays;
     * qmc_bsp_hit_point needs the triangles by index, though.
     * 1: keep a private copy of them (36 bytes per triangle), so the
     * caller's arrays may be freed after the build;
     * 0 (default): keep pointers to the caller's arrays, which must then
     * stay alive and unchanged as long as the tree is used. */
    int copy_vertices;
    /* Memory hooks for everything the tree allocates (NULL = malloc). */
    const qmc_allocator *allocator;
    /* Which structure to build: a qmc_bsp_structure (default
     * QMC_BSP_BVH8, also for callers whose older, smaller struct ends
     * before this field). */
    int structure;
} qmc_bsp_options;

/* The deepest tree the traversal supports (its stack size). */
#define QMC_BSP_MAX_DEPTH 64

/* Fill *opt with the defaults above. NULL is a no-op. Thread-safe. */
QMC_API void qmc_bsp_options_default(qmc_bsp_options *opt);

/* Build a tree over the triangles tri[3i], tri[3i+1], tri[3i+2]
 * (i < ntris), which index the vertices xyz[3j..3j+2] (j < nverts).
 * Triangles of zero area (in float), with repeated or collinear vertices,
 * or with a NaN/Inf coordinate are skipped (counted in
 * qmc_bsp_stats.degenerate); they are never hit. ntris = 0 (xyz, tri may
 * then be NULL) builds an empty tree that hits nothing.
 *
 * Memory: the handle owns all it allocates (through opt->allocator).
 * Unless opt->copy_vertices is set, it keeps xyz and tri by pointer: they
 * must outlive the handle and not change.
 *
 * Errors: QMC_ERR_INVALID_ARG (out NULL; xyz or tri NULL with ntris > 0;
 * an index >= nverts; bad options, including an allocator with only one
 * hook and a structure other than QMC_BSP_KDTREE or QMC_BSP_BVH8);
 * QMC_ERR_RANGE (ntris or nverts >= 2^32 - 1, or the tree would be
 * larger than its 32-bit node and reference indices allow);
 * QMC_ERR_OUT_OF_MEMORY. On failure *out = NULL and nothing is leaked.
 *
 * Thread-safe (builds of different trees may run concurrently). */
QMC_API qmc_status qmc_bsp_create(qmc_bsp **out, const float *xyz,
                                  size_t nverts, const uint32_t *tri,
                                  size_t ntris, const qmc_bsp_options *opt);

/* Free a tree. NULL is a no-op. Not to be called while queries run. */
QMC_API void qmc_bsp_destroy(qmc_bsp *t);

/* Build statistics. */
typedef struct qmc_bsp_stats {
    size_t struct_size;     /* set by the caller: sizeof(qmc_bsp_stats) */
    size_t triangles;       /* ntris given to the build                 */
    size_t degenerate;      /* of which skipped as degenerate           */
    size_t nodes;           /* inner nodes + leaves                     */
    size_t leaves;          /* leaves, empty ones included              */
    size_t empty_leaves;    /* leaves without triangles                 */
    size_t references;      /* triangle references in all leaves        */
    unsigned depth;         /* depth of the deepest leaf (root = 0)     */
    unsigned max_leaf;      /* most triangles in one leaf               */
    double sah_cost;        /* expected cost of a ray through the root  */
    size_t bytes;           /* memory the handle holds                  */
    float bounds_min[3];    /* box of the valid triangles (0 if none)   */
    float bounds_max[3];
} qmc_bsp_stats;

/* Copy the statistics of t into *st. st->struct_size must be set by the
 * caller (an older, smaller struct receives its known prefix).
 * Errors: QMC_ERR_INVALID_ARG (NULL, bad struct_size). Thread-safe. */
QMC_API qmc_status qmc_bsp_stats_get(const qmc_bsp *t, qmc_bsp_stats *st);

/* Closest hit of r in [r->tnear, r->tfar]. Returns 1 and fills *h on a
 * hit, returns 0 and sets h->prim = QMC_NO_HIT on a miss (also for a NULL
 * tree or ray, or an invalid ray; h may be NULL only then). Ties in t go
 * to the smaller triangle index. No allocation. Const and safe to call
 * from any number of threads at once on the same tree. */
QMC_API int qmc_bsp_intersect(const qmc_bsp *t, const qmc_ray *r,
                              qmc_hit *h);

/* Any hit: 1 if some triangle is hit in [r->tnear, r->tfar], else 0 (also
 * for NULL or invalid input). For shadow rays: it tries the scene's
 * largest triangles first (walls, floors), then the tree, and stops at the
 * first hit found. No allocation. Thread-safe like qmc_bsp_intersect. */
QMC_API int qmc_bsp_occluded(const qmc_bsp *t, const qmc_ray *r);

/* Streams: the closest hits of rays[0..n-1] into hits[0..n-1], or the
 * any-hit answers into occluded[0..n-1] (1/0). Same results as the single
 * calls, ray by ray. Return the number of rays that hit, or 0 when t,
 * rays or the output is NULL (n = 0 is fine). Thread-safe; for several
 * threads, give each its own slice of the stream. */
QMC_API size_t qmc_bsp_intersect_stream(const qmc_bsp *t,
                                        const qmc_ray *rays, size_t n,
                                        qmc_hit *hits);
QMC_API size_t qmc_bsp_occluded_stream(const qmc_bsp *t, const qmc_ray *rays,
                                       size_t n, unsigned char *occluded);

/* The hit point of a closest hit computed from the triangle and the
 * barycentrics (more accurate than org + t*dir), into p. Returns
 * QMC_ERR_INVALID_ARG for NULL, a miss or a prim out of range.
 * Thread-safe. */
QMC_API qmc_status qmc_bsp_hit_point(const qmc_bsp *t, const qmc_hit *h,
                                     float p[3]);

/* Offset a point p on a surface along the normal n so that a ray starting
 * at out does not hit the surface again (Waechter & Binder 2019, "A fast
 * and robust method for avoiding self-intersection"): by a fixed number of
 * float ulps of each coordinate of p, or by a small fixed distance near
 * the origin where ulps vanish. n should be the unit geometric normal
 * pointing to the side the new ray leaves towards (flip ng when the ray
 * goes to the back side). p should be the accurate hit point
 * (qmc_bsp_hit_point). The offset is below 2^-15 relative to |p| plus
 * 2^-16 absolute, so scenes whose features are smaller than that
 * (e.g. 1e-6 wide at the origin) need their own epsilon. out may alias p.
 * Pure function, thread-safe. */
QMC_API void qmc_ray_offset(const float p[3], const float n[3], float out[3]);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_BSP_H */
