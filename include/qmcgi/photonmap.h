/*
 * libqmcgi: quasi-Monte Carlo global illumination.
 *
 * photonmap.h: a photon map. Photons (position, direction of travel, RGB
 * power, flags) are stored, then balanced into a left-balanced kd-tree kept
 * in heap order in one array (no pointers: the children of node i are
 * 2i+1 and 2i+2). The balanced map answers ball range queries, k-nearest
 * queries and irradiance/radiance density estimates, and can be saved to
 * and loaded from a versioned, checksummed binary file.
 *
 * The module depends on common.h only: a host application may embed the
 * map on its own, with its own photons (see examples/photon_embed.c and
 * docs/photonmap.md).
 *
 * Thread contract. A map is either being filled (store, reserve, balance,
 * load: one thread at a time, no concurrent queries) or balanced. Once
 * balanced, every function taking a `const qmc_photonmap *` is reentrant
 * and may run from any number of threads at once; the queries never
 * allocate and never write to the map.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_PHOTONMAP_H
#define QMCGI_PHOTONMAP_H

#include <stddef.h>
#include <stdint.h>

#include "qmcgi/common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct qmc_photonmap qmc_photonmap;

/* A photon in decoded form (what queries hand back).
 * pos:   where it hit.
 * dir:   its direction of travel when it arrived, pointing INTO the
 *        surface (Jensen's convention). A photon lit the front of a surface
 *        with normal n when dot(dir, n) < 0. The BRDF's incident direction
 *        is wi = -dir.
 * power: its RGB flux (watts, or whatever unit the host uses), >= 0.
 * flags: user bits; QMC_PHOTON_CAUSTIC marks caustic photons. A compact
 *        map keeps the low 8 bits only (see qmc_photonmap_store_photon). */
typedef struct qmc_photon {
    float pos[3];
    float dir[3];
    float power[3];
    uint32_t flags;
} qmc_photon;

/* Flag bits with a meaning in the library; the other bits are the host's. */
#define QMC_PHOTON_CAUSTIC 0x1u
/* The flag bits a compact map keeps. */
#define QMC_PHOTON_COMPACT_FLAGS 0xffu

/* Called once per photon found by qmc_photonmap_range, with its squared
 * distance to the query centre. `p` is valid during the call only. The
 * visitor must not modify the map. */
typedef void (*qmc_photon_visit)(const qmc_photon *p, float dist2,
                                 void *user);

/* Storage modes.
 * COMPACT: 20 bytes per photon. Position as three floats (exact); power as
 *   Ward's RGBE shared exponent (4 bytes; every channel within 0.4% of
 *   the largest channel, values below about 1e-38 become 0); direction as
 *   a 22-bit octahedral code (11 + 11 bits, rounded to nearest; angular
 *   error at most sqrt(4.5)/1023 rad = 0.119 degrees, reached near the
 *   centres of the octahedron's faces, mean about 0.04 degrees; the six
 *   axis directions are exact); 8 flag bits; 2 bits of split axis.
 * FULL: 44 bytes per photon. Power, direction and 32 flag bits are kept
 *   exactly as stored. */
typedef enum qmc_photonmap_mode {
    QMC_PHOTONMAP_COMPACT = 0,
    QMC_PHOTONMAP_FULL = 1
} qmc_photonmap_mode;

typedef struct qmc_photonmap_options {
    size_t struct_size;        /* sizeof(qmc_photonmap_options)            */
    qmc_photonmap_mode mode;   /* default QMC_PHOTONMAP_COMPACT             */
    size_t initial_capacity;   /* photons to reserve at creation; default 0 */
    const qmc_allocator *allocator; /* NULL = malloc/free                   */
} qmc_photonmap_options;

/* Fill *opt with the defaults (struct_size included). NULL is a no-op.
 * Thread-safe. */
QMC_API void qmc_photonmap_options_default(qmc_photonmap_options *opt);

/* Create an empty map. opt NULL = defaults. The options (and the
 * allocator hooks they point to) are copied; allocator->user must outlive
 * the map. All memory of the map goes through that allocator.
 * Errors: QMC_ERR_INVALID_ARG (out NULL, bad struct_size, unknown mode,
 * half an allocator), QMC_ERR_RANGE (initial_capacity above
 * qmc_photonmap_max_count()), QMC_ERR_OUT_OF_MEMORY. *out is NULL on
 * failure. Thread-safe (for distinct out). */
QMC_API qmc_status qmc_photonmap_create(qmc_photonmap **out,
                                        const qmc_photonmap_options *opt);

/* Free the map and everything it owns. NULL is a no-op. */
QMC_API void qmc_photonmap_destroy(qmc_photonmap *m);

/* The largest number of photons one map can hold (2^32 - 1). */
QMC_API size_t qmc_photonmap_max_count(void);

/* Make room for `count` photons in total, so that the next stores do not
 * allocate. Errors: QMC_ERR_INVALID_ARG (m NULL), QMC_ERR_RANGE,
 * QMC_ERR_OUT_OF_MEMORY (the map is unchanged). Not thread-safe. */
QMC_API qmc_status qmc_photonmap_reserve(qmc_photonmap *m, size_t count);

/* Store one photon with flags 0 (see qmc_photonmap_store_photon).
 * pos must be finite; dir finite and not zero (it need not be normalised);
 * power finite and >= 0 per channel.
 * Storing into a balanced map is allowed: the map becomes unbalanced and
 * queries return QMC_ERR_STATE until qmc_photonmap_balance() rebuilds the
 * tree over all its photons.
 * Errors: QMC_ERR_INVALID_ARG (NULL, NaN, Inf, zero dir, negative power),
 * QMC_ERR_RANGE (map full), QMC_ERR_OUT_OF_MEMORY (the map is unchanged).
 * Not thread-safe. */
QMC_API qmc_status qmc_photonmap_store(qmc_photonmap *m, const float pos[3],
                                       const float dir[3],
                                       const float power[3]);

/* Store one photon given in decoded form, flags included. A compact map
 * refuses flags outside QMC_PHOTON_COMPACT_FLAGS (QMC_ERR_INVALID_ARG)
 * rather than drop them. Otherwise as qmc_photonmap_store. */
QMC_API qmc_status qmc_photonmap_store_photon(qmc_photonmap *m,
                                              const qmc_photon *p);

/* Build the kd-tree over all stored photons: left-balanced, heap order,
 * split dimension = largest extent of the photons of each subtree, median
 * found by selection (expected O(N log N) in total, also for many equal
 * points; no recursion; one sequential sweep of the photons per tree
 * level). Takes a temporary buffer of 20 bytes per photon plus 22 KB
 * (one allocation; full mode: plus a new payload array of 28 bytes per
 * photon of capacity); the tree is written over the map's own arrays.
 * An empty map balances fine. Balancing a balanced map is a no-op.
 * Errors: QMC_ERR_INVALID_ARG (m NULL), QMC_ERR_OUT_OF_MEMORY (the map is
 * unchanged and still unbalanced). Not thread-safe. */
QMC_API qmc_status qmc_photonmap_balance(qmc_photonmap *m);

/* Number of photons stored (0 for NULL). Thread-safe. */
QMC_API size_t qmc_photonmap_count(const qmc_photonmap *m);

/* 1 when the map is balanced (queries allowed), else 0. Thread-safe. */
QMC_API int qmc_photonmap_is_balanced(const qmc_photonmap *m);

/* The storage mode of the map. Thread-safe. */
QMC_API qmc_photonmap_mode qmc_photonmap_get_mode(const qmc_photonmap *m);

/* Bytes the map holds for its photons (count times the bytes per photon,
 * not counting spare capacity), and the heap bytes it holds in all
 * (capacity included). NULL gives 0. Thread-safe. */
QMC_API size_t qmc_photonmap_photon_bytes(const qmc_photonmap *m);
QMC_API size_t qmc_photonmap_memory_bytes(const qmc_photonmap *m);

/* Axis-aligned box of the stored positions. An empty map gives
 * QMC_ERR_STATE. Errors: QMC_ERR_INVALID_ARG (NULL). Thread-safe. */
QMC_API qmc_status qmc_photonmap_bounds(const qmc_photonmap *m,
                                        float lo[3], float hi[3]);

/* Decode photon `index` (0 <= index < count) into *out. Indices are those
 * of the map's current order: storage order before balancing, heap order
 * after (they are what qmc_photonmap_knn_index returns).
 * Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE (index >= count).
 * Thread-safe. */
QMC_API qmc_status qmc_photonmap_get(const qmc_photonmap *m, size_t index,
                                     qmc_photon *out);

/* Ball range search: call visit(p, dist2, user) for every photon with
 * squared distance dist2 <= r*r from c (a closed ball; dist2 computed in
 * float as dx*dx + dy*dy + dz*dz with dx = c[0] - pos[0] ...). The order of
 * the visits is unspecified. visit may be NULL: the photons are then only
 * counted (and not decoded). *count (may be NULL) receives the number of
 * photons found. r = 0 finds the photons exactly at c; r = INFINITY (or
 * FLT_MAX, or any r whose square overflows) finds every photon.
 * Errors: QMC_ERR_INVALID_ARG (m or c NULL, c NaN/Inf, r NaN, r < 0),
 * QMC_ERR_STATE (map not balanced). An empty balanced map finds nothing.
 * Reentrant, thread-safe, no allocation. */
QMC_API qmc_status qmc_photonmap_range(const qmc_photonmap *m,
                                       const float c[3], float r,
                                       qmc_photon_visit visit, void *user,
                                       size_t *count);

/* k nearest photons to c among those with dist2 <= max_r*max_r, written to
 * out[0..found) and dist2[0..found) in increasing distance (ties in any
 * order); found = min(k, photons in the ball). out and dist2 must hold k
 * entries. Nothing is allocated: for k <= 256 the search's candidates
 * live on the stack (5 KB), above it out and dist2 serve as its bounded
 * max-heap. k = 0 finds nothing. max_r = INFINITY is an unbounded
 * search, as qmc_ray.tfar = INFINITY is an unbounded ray (FLT_MAX, whose
 * square overflows to INFINITY, is one as well).
 * Errors: QMC_ERR_INVALID_ARG (NULL pointer with k > 0, c NaN/Inf, max_r
 * NaN, max_r < 0), QMC_ERR_STATE (not balanced).
 * Reentrant, thread-safe, no allocation. */
QMC_API qmc_status qmc_photonmap_knn(const qmc_photonmap *m, const float c[3],
                                     size_t k, float max_r, qmc_photon *out,
                                     float *dist2, size_t *found);

/* As qmc_photonmap_knn, but returns photon indices (for qmc_photonmap_get)
 * instead of decoded photons: the cheaper call when only a few of them
 * need decoding. */
QMC_API qmc_status qmc_photonmap_knn_index(const qmc_photonmap *m,
                                           const float c[3], size_t k,
                                           float max_r, uint32_t *index,
                                           float *dist2, size_t *found);

/* ------------------------------------------------------------------------
 * Density estimates at a surface point x with unit normal n.
 * A photon p in the ball counts when
 *   - it arrived on the front side: dot(p.dir, n) < 0,
 *   - it lies near the tangent plane: |dot(p.pos - x, n)| <= plane_tol * r,
 *   - (p.flags & flags_mask) == flags_value (e.g. caustic photons only).
 * Irradiance E = sum_p w(d_p) power_p / (c_K pi r^2), with the kernel w
 * and its normalisation c_K such that a uniform flux density is estimated
 * without bias:
 *   BOX           w = 1
 *   CONE          w = 1 - d/(cone_k r), c_K = 1 - 2/(3 cone_k)  (Jensen)
 *   EPANECHNIKOV  w = 2 (1 - d^2/r^2)                 (normalised, c_K = 1)
 *   GAUSSIAN      w = 1 - (1 - exp(-b d^2/(2r^2)))/(1 - exp(-b)), b = 1.953
 *                 (Pavicic's filter), with its exact normalisation.
 * The radiance estimate weights each photon with f_r(wi = -p.dir, wo).
 * ---------------------------------------------------------------------- */
typedef enum qmc_photon_kernel {
    QMC_KERNEL_BOX = 0,
    QMC_KERNEL_CONE = 1,
    QMC_KERNEL_EPANECHNIKOV = 2,
    QMC_KERNEL_GAUSSIAN = 3
} qmc_photon_kernel;

typedef struct qmc_photon_estimate_options {
    size_t struct_size;       /* sizeof(qmc_photon_estimate_options)         */
    qmc_photon_kernel kernel; /* default QMC_KERNEL_BOX                      */
    float radius;             /* ball radius r (> 0); default 0.1f; finite
                                 when k = 0, may be INFINITY when k > 0    */
    /* k = 0 (default): every photon in the ball of radius `radius`.
     * k > 0: the k nearest photons within `radius`; r becomes the distance
     * of the farthest of them when k were found (Jensen's adaptive
     * radius), else stays `radius` (also when the k-th distance is 0;
     * with radius = INFINITY the estimate is then 0).
     * The k are chosen among all photons, then filtered as above (as
     * Jensen does). Needs the two scratch arrays of k entries each (the
     * caller's: the estimate allocates nothing). */
    size_t k;
    qmc_photon *scratch;      /* k entries when k > 0                        */
    float *scratch_dist2;     /* k entries when k > 0                        */
    double cone_k;            /* >= 1; default 1.1                           */
    double plane_tol;         /* >= 0, relative to r; default 0.25           */
    uint32_t flags_mask;      /* default 0: every photon                     */
    uint32_t flags_value;     /* default 0                                   */
} qmc_photon_estimate_options;

/* Fill *opt with the defaults. NULL is a no-op. Thread-safe. */
QMC_API void qmc_photon_estimate_options_default(
    qmc_photon_estimate_options *opt);

/* BRDF for the radiance estimate: write f_r(wi, wo) (per sr, RGB) to f.
 * wi (towards where the photon came from), wo and n are unit vectors. */
typedef void (*qmc_photon_brdf)(const float wi[3], const float wo[3],
                                const float n[3], void *user, double f[3]);

/* Irradiance estimate at x with unit normal n (it is normalised here; it
 * must be finite and not zero). E[3] receives the estimate, *used (may be
 * NULL) the number of photons that contributed. opt NULL = defaults.
 * Errors: QMC_ERR_INVALID_ARG (NULL, NaN/Inf, zero normal, radius <= 0
 * or NaN, radius INFINITY with k = 0,
 * k > 0 without scratch, cone_k < 1, plane_tol < 0 or NaN, unknown
 * kernel, bad struct_size), QMC_ERR_STATE (not balanced).
 * Reentrant, thread-safe (distinct scratch per thread), no allocation. */
QMC_API qmc_status qmc_photonmap_irradiance(
    const qmc_photonmap *m, const float x[3], const float n[3],
    const qmc_photon_estimate_options *opt, double E[3], size_t *used);

/* Radiance leaving x towards wo (unit, front side) from the photons:
 * L = sum_p w(d_p) f_r(-p.dir, wo) power_p / (c_K pi r^2). brdf NULL means
 * a white Lambertian surface (f_r = 1/pi, so L = E/pi). Otherwise as
 * qmc_photonmap_irradiance; wo must be finite and not zero. */
QMC_API qmc_status qmc_photonmap_radiance(
    const qmc_photonmap *m, const float x[3], const float n[3],
    const float wo[3], const qmc_photon_estimate_options *opt,
    qmc_photon_brdf brdf, void *brdf_user, double L[3], size_t *used);

/* ------------------------------------------------------------------------
 * Files. Little-endian binary: magic "QMCPHMAP", format version, mode,
 * count, balanced flag, then the photons in the map's encoding, then a
 * CRC-32 of everything before it. docs/photonmap.md gives the layout.
 * ---------------------------------------------------------------------- */
#define QMC_PHOTONMAP_FILE_VERSION 1u

/* Write the map (balanced or not) to `path`, replacing the file.
 * Errors (also in *err when err is not NULL): QMC_ERR_INVALID_ARG (NULL),
 * QMC_ERR_IO (open/write/close failed). Thread-safe with respect to other
 * const calls on the map. */
QMC_API qmc_status qmc_photonmap_save(const qmc_photonmap *m,
                                      const char *path, qmc_error_info *err);

/* Read a map saved by qmc_photonmap_save into a new map (*out; NULL on
 * failure), in the file's mode, with the allocator of opt (opt NULL =
 * defaults; opt->mode and initial_capacity are ignored). A balanced file
 * is checked to be a valid kd-tree, so the loaded map answers queries at
 * once.
 * Errors (also in *err): QMC_ERR_INVALID_ARG (NULL), QMC_ERR_IO (cannot
 * open or read), QMC_ERR_PARSE (not a photon map file, truncated, bad
 * checksum, invalid content), QMC_ERR_UNSUPPORTED (a newer format
 * version), QMC_ERR_OUT_OF_MEMORY. Thread-safe (for distinct out). */
QMC_API qmc_status qmc_photonmap_load(qmc_photonmap **out, const char *path,
                                      const qmc_photonmap_options *opt,
                                      qmc_error_info *err);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_PHOTONMAP_H */
