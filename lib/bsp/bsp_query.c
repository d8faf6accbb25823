/*
 * Queries on a built kd-tree: front-to-back traversal with an explicit
 * stack (Havran's recursive ray traversal made iterative) and the
 * watertight ray/triangle test of Woop, Benthin & Wald, "Watertight
 * ray/triangle intersection" (JCGT 2013).
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "bsp/bsp_internal.h"

#if QMC__BSP_X86
#include <immintrin.h>
#endif

/* Relative slack of the plane decisions: a child is skipped only when the
 * ray clearly misses it, so float rounding of the plane distances never
 * skips a cell the exact ray enters (about 8 ulps). */
#define SLACK 1e-6f

typedef struct rayx {
    float org[3];
    float dir[3];
    float inv[3];
    uint32_t neg[3]; /* 1 where the direction's sign bit is set (-0 too) */
    int kx, ky, kz;
    float sx, sy, sz;
} rayx;

static int ray_setup(const qmc_ray *r, rayx *x)
{
    for (int k = 0; k < 3; k++) {
        if (!isfinite(r->org[k]) || !isfinite(r->dir[k]))
            return 0;
        x->org[k] = r->org[k];
        x->dir[k] = r->dir[k];
        x->inv[k] = 1.0f / r->dir[k];
        x->neg[k] = signbit(r->dir[k]) ? 1u : 0u;
    }
    if (isnan(r->tnear) || isnan(r->tfar) || !(r->tnear <= r->tfar) ||
        r->tnear == INFINITY)
        return 0;
    float ax = fabsf(r->dir[0]), ay = fabsf(r->dir[1]), az = fabsf(r->dir[2]);
    int kz = ax >= ay ? (ax >= az ? 0 : 2) : (ay >= az ? 1 : 2);
    float dz = r->dir[kz];
    if (dz == 0.0f)
        return 0;
    int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
    if (dz < 0.0f) { /* keep the winding */
        int s = kx;
        kx = ky;
        ky = s;
    }
    x->kx = kx;
    x->ky = ky;
    x->kz = kz;
    x->sz = x->inv[kz];
    x->sx = r->dir[kx] * x->sz;
    x->sy = r->dir[ky] * x->sz;
    return 1;
}

/* Clip the ray's [tnear, tfar] to the root box. 0 = misses the box. */
static int clip_root(const qmc_bsp *t, const rayx *x, float tnear, float tfar,
                     float *t0, float *t1)
{
    float lo = tnear, hi = tfar;
    for (int k = 0; k < 3; k++) {
        if (!(fabsf(x->inv[k]) < INFINITY)) {
            /* parallel to the slab (or nearly: 1/d overflows) */
            if (x->org[k] < t->bmin[k] || x->org[k] > t->bmax[k])
                return 0;
            continue;
        }
        float ta = (t->bmin[k] - x->org[k]) * x->inv[k];
        float tb = (t->bmax[k] - x->org[k]) * x->inv[k];
        float a = ta < tb ? ta : tb, b = ta < tb ? tb : ta;
        a -= SLACK * fabsf(a);
        b += SLACK * fabsf(b);
        lo = lo > a ? lo : a;
        hi = hi < b ? hi : b;
    }
    if (!(lo <= hi))
        return 0;
    *t0 = lo;
    *t1 = hi;
    return 1;
}

static inline void tri_get(const qmc_bsp *t, uint32_t prim, const float **a,
                           const float **b, const float **c)
{
    if (t->verts9) {
        const float *p = t->verts9 + 9 * (size_t)prim;
        *a = p;
        *b = p + 3;
        *c = p + 6;
    } else {
        const uint32_t *ix = t->tri + 3 * (size_t)prim;
        *a = t->xyz + 3 * (size_t)ix[0];
        *b = t->xyz + 3 * (size_t)ix[1];
        *c = t->xyz + 3 * (size_t)ix[2];
    }
}

/* The edge function p x q of two sheared vertices, in float; where that
 * is zero, again in double (the products are exact there). Each edge is
 * decided on its own, from its two vertices alone, so that the two
 * triangles sharing an edge always get opposite signs for it: the ray
 * cannot slip through between them. (Recomputing all three edges of a
 * triangle when one of them is zero, as in the paper, can give a shared
 * edge a float sign in one triangle and a double sign in the other.) */
static inline float edge_fn(float px, float py, float qx, float qy)
{
    float e = px * qy - py * qx;
    if (e == 0.0f)
        e = (float)((double)px * qy - (double)py * qx);
    return e;
}

/* Watertight test. On a hit with tmin <= t <= tmax returns 1 and t, u, v
 * (weights of the second and third vertex). */
static inline int tri_test(const rayx *x, const float *a, const float *b,
                           const float *c, float tmin, float tmax, float *tt,
                           float *uu, float *vv)
{
    const int kx = x->kx, ky = x->ky, kz = x->kz;
    float A[3], B[3], C[3];
    for (int k = 0; k < 3; k++) {
        A[k] = a[k] - x->org[k];
        B[k] = b[k] - x->org[k];
        C[k] = c[k] - x->org[k];
    }
    float ax = A[kx] - x->sx * A[kz], ay = A[ky] - x->sy * A[kz];
    float bx = B[kx] - x->sx * B[kz], by = B[ky] - x->sy * B[kz];
    float cx = C[kx] - x->sx * C[kz], cy = C[ky] - x->sy * C[kz];
    float U = edge_fn(cx, cy, bx, by);
    float V = edge_fn(ax, ay, cx, cy);
    float W = edge_fn(bx, by, ax, ay);
    if ((U < 0.0f || V < 0.0f || W < 0.0f) &&
        (U > 0.0f || V > 0.0f || W > 0.0f))
        return 0;
    float det = U + V + W;
    if (det == 0.0f)
        return 0;
    float rcp = 1.0f / det;
    /* The ray crosses the triangle; where, from its plane in double.
     * Woop's float t, sum_i U_i z_i / det, loses digits when the vertices
     * lie far apart along the ray around a near hit (slivers seen edge
     * on: 8e-5 relative on one of Sponza's), which would misorder hits
     * and misplace hit points. */
    double e1[3], e2[3], ad[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)b[k] - a[k];
        e2[k] = (double)c[k] - a[k];
        ad[k] = (double)a[k] - x->org[k];
    }
    double n0 = e1[1] * e2[2] - e1[2] * e2[1];
    double n1 = e1[2] * e2[0] - e1[0] * e2[2];
    double n2 = e1[0] * e2[1] - e1[1] * e2[0];
    double nd = n0 * x->dir[0] + n1 * x->dir[1] + n2 * x->dir[2];
    float t;
    if (nd != 0.0) {
        t = (float)((n0 * ad[0] + n1 * ad[1] + n2 * ad[2]) / nd);
    } else {
        float az = x->sz * A[kz], bz = x->sz * B[kz], cz = x->sz * C[kz];
        t = (U * az + V * bz + W * cz) * rcp;
    }
    if (!(t >= tmin && t <= tmax))
        return 0;
    *tt = t;
    *uu = V * rcp;
    *vv = W * rcp;
    return 1;
}

/* One triangle of a leaf against x in [tnear, *best_t]: on a hit, 1,
 * and the hit becomes the best one if it is nearer, or as near and of a
 * smaller triangle index (so the answer does not depend on the order
 * the leaves are visited in). */
static inline int leaf_hit(const rayx *x, const qmc__bsp_tri *r, float tnear,
                           float *best_t, float *best_u, float *best_v,
                           uint32_t *best, const float **best_tri)
{
    float tt, uu, vv;
    if (!tri_test(x, r->v, r->v + 3, r->v + 6, tnear, *best_t, &tt, &uu, &vv))
        return 0;
    if (tt < *best_t || r->prim < *best) {
        *best_t = tt;
        *best_u = uu;
        *best_v = vv;
        *best = r->prim;
        *best_tri = r->v;
    }
    return 1;
}

/* Which of the occluder list's triangles to try with tri_test: the
 * first QMC__BSP_BIG_SCALAR here; with AVX2, all of them but those whose
 * three float edge functions, computed exactly as in tri_test (no fused
 * multiply-add), have opposite signs with none of them zero: tri_test
 * rejects those too, whatever its double fallback and its t. Either way
 * the answer is the same as without the list. */
static uint64_t big_candidates(const qmc_bsp *t, const rayx *x)
{
    (void)x;
    uint32_t n = t->nbig < QMC__BSP_BIG_SCALAR ? t->nbig : QMC__BSP_BIG_SCALAR;
    return ((uint64_t)1 << n) - 1u;
}

#if QMC__BSP_X86
__attribute__((target("avx2"))) static uint64_t
big_candidates_avx2(const qmc_bsp *t, const rayx *x)
{
    const int kx = x->kx, ky = x->ky, kz = x->kz;
    const __m256 ox = _mm256_set1_ps(x->org[kx]), oy = _mm256_set1_ps(x->org[ky]),
                 oz = _mm256_set1_ps(x->org[kz]);
    const __m256 sx = _mm256_set1_ps(x->sx), sy = _mm256_set1_ps(x->sy);
    const __m256 zero = _mm256_setzero_ps();
    uint64_t mask = 0;
    for (uint32_t l = 0; l < t->nbig; l += 8) {
        __m256 px[3], py[3];
        for (int j = 0; j < 3; j++) {
            const __m256 X = _mm256_sub_ps(_mm256_loadu_ps(&t->bigsoa[3 * j + kx][l]), ox);
            const __m256 Y = _mm256_sub_ps(_mm256_loadu_ps(&t->bigsoa[3 * j + ky][l]), oy);
            const __m256 Z = _mm256_sub_ps(_mm256_loadu_ps(&t->bigsoa[3 * j + kz][l]), oz);
            px[j] = _mm256_sub_ps(X, _mm256_mul_ps(sx, Z));
            py[j] = _mm256_sub_ps(Y, _mm256_mul_ps(sy, Z));
        }
        /* U = c x b, V = a x c, W = b x a (p x q = px qy - py qx) */
        const __m256 U = _mm256_sub_ps(_mm256_mul_ps(px[2], py[1]), _mm256_mul_ps(py[2], px[1]));
        const __m256 V = _mm256_sub_ps(_mm256_mul_ps(px[0], py[2]), _mm256_mul_ps(py[0], px[2]));
        const __m256 W = _mm256_sub_ps(_mm256_mul_ps(px[1], py[0]), _mm256_mul_ps(py[1], px[0]));
        const __m256 neg = _mm256_or_ps(_mm256_or_ps(_mm256_cmp_ps(U, zero, _CMP_LT_OQ),
                                                     _mm256_cmp_ps(V, zero, _CMP_LT_OQ)),
                                        _mm256_cmp_ps(W, zero, _CMP_LT_OQ));
        const __m256 pos = _mm256_or_ps(_mm256_or_ps(_mm256_cmp_ps(U, zero, _CMP_GT_OQ),
                                                     _mm256_cmp_ps(V, zero, _CMP_GT_OQ)),
                                        _mm256_cmp_ps(W, zero, _CMP_GT_OQ));
        const __m256 nul = _mm256_or_ps(_mm256_or_ps(_mm256_cmp_ps(U, zero, _CMP_EQ_OQ),
                                                     _mm256_cmp_ps(V, zero, _CMP_EQ_OQ)),
                                        _mm256_cmp_ps(W, zero, _CMP_EQ_OQ));
        const uint32_t out = (uint32_t)_mm256_movemask_ps(
            _mm256_andnot_ps(nul, _mm256_and_ps(neg, pos)));
        mask |= (uint64_t)(~out & 0xffu) << l;
    }
    return t->nbig >= 64 ? mask : mask & (((uint64_t)1 << t->nbig) - 1u);
}
#endif

typedef struct stack_entry {
    uint32_t node;
    float t0, t1;
} stack_entry;

/* The closest (any = 0) or any (any = 1) hit of x in [tnear, tfar],
 * starting from the root clipped to [t0, t1]. Front to back: at each
 * inner node the child on the origin's side first, the other pushed with
 * its part of the interval. A zero direction component has an infinite
 * inverse, which sends the ray to the origin's side (or both sides when
 * the origin lies in the plane: the product is NaN, and NaN fails both
 * one-side tests). Inlined into its two callers with `any` constant. */
static inline uint32_t traverse(const qmc_bsp *t, const rayx *x, float tnear,
                                float tfar, float t0, float t1, const int any,
                                float *out_t, float *out_u, float *out_v,
                                const float **out_tri)
{
    const qmc__bsp_node *nodes = t->nodes;
    const qmc__bsp_tri *tris = t->tris;
    stack_entry stack[QMC_BSP_MAX_DEPTH + 2];
    int sp = 0;
    uint32_t node = 0;
    float best_t = tfar, best_u = 0.0f, best_v = 0.0f;
    uint32_t best = QMC_NO_HIT;

    for (;;) {
        qmc__bsp_node nd = nodes[node];
        /* the interval widened by the slack, for the one-side tests */
        float lo = t0 - SLACK * fabsf(t0), hi = t1 + SLACK * fabsf(t1);
        while ((nd.word & 3u) != QMC__BSP_LEAF) {
            const unsigned k = nd.word & 3u;
            const uint32_t c = nd.word >> 2;
            const float tp = (nd.u.split - x->org[k]) * x->inv[k];
            const uint32_t nearc = c + x->neg[k], farc = c + 1u - x->neg[k];
            if (tp > hi) {
                node = nearc;
            } else if (tp < lo) {
                node = farc;
            } else {
                /* tp clamped to [t0, t1]; NaN (the ray lies in the plane)
                 * gives each child the whole interval */
                float mf = tp > t0 ? tp : t0; /* NaN: t0 */
                mf = mf < t1 ? mf : t1;
                float mn = tp < t1 ? tp : t1; /* NaN: t1 */
                mn = mn > t0 ? mn : t0;
                stack[sp].node = farc;
                stack[sp].t0 = mf;
                stack[sp].t1 = t1;
                sp++;
                node = nearc;
                t1 = mn;
                hi = mn + SLACK * fabsf(mn);
            }
            nd = nodes[node];
        }
        const uint32_t n = nd.word >> 2;
        const qmc__bsp_tri *leaf = tris + nd.u.first;
        for (uint32_t i = 0; i < n; i++)
            if (leaf_hit(x, &leaf[i], tnear, &best_t, &best_u, &best_v, &best,
                         out_tri) &&
                any)
                return leaf[i].prim;
        /* pop the next cell; cells beyond the best hit are done */
        if (sp == 0)
            break;
        sp--;
        if (!any && best != QMC_NO_HIT &&
            stack[sp].t0 - SLACK * fabsf(stack[sp].t0) > best_t)
            break;
        node = stack[sp].node;
        t0 = stack[sp].t0;
        t1 = stack[sp].t1;
    }
    *out_t = best_t;
    *out_u = best_u;
    *out_v = best_v;
    return best;
}

/* ---- the BVH (QMC_BSP_BVH8) ----
 *
 * A node's eight boxes are tested at once: per axis the distances to the
 * near and far slab planes, (plane - org) / dir; the box's interval is
 * the largest near and the smallest far distance, clipped to the ray's
 * [tnear, best t]. A zero direction component gives infinite distances,
 * or NaN where the origin lies in the plane: NaN drops out of the max and
 * min (each takes the running value when the new one is NaN, in SIMD and
 * in the portable loop alike), so the box's slab along that axis does not
 * limit the ray, as in the kd-tree. The interval is widened by SLACK at
 * both ends, so that rounding never loses a box the ray enters, and a
 * box is entered when its widened near end is at most the far end:
 * triangles at exactly the best t are still tested (ties go to the
 * smaller index). */

typedef struct bvh_ray {
    float org[3], inv[3];
    /* inv times 1 - SLACK and 1 + SLACK, for rays with tnear >= 0 */
    float inv_lo[3], inv_hi[3];
    unsigned nearo[3], faro[3]; /* float offsets of the near/far planes */
} bvh_ray;

static void bvh_ray_setup(const rayx *x, bvh_ray *b)
{
    for (int k = 0; k < 3; k++) {
        b->org[k] = x->org[k];
        b->inv[k] = x->inv[k];
        b->inv_lo[k] = x->inv[k] * (1.0f - SLACK);
        b->inv_hi[k] = x->inv[k] * (1.0f + SLACK);
        /* lo[k] is at float offset 8 k, hi[k] at 24 + 8 k */
        b->nearo[k] = x->neg[k] ? 24u + 8u * (unsigned)k : 8u * (unsigned)k;
        b->faro[k] = x->neg[k] ? 8u * (unsigned)k : 24u + 8u * (unsigned)k;
    }
}

static inline float max_keep(float v, float acc)
{
    return v > acc ? v : acc; /* NaN: acc */
}

static inline float min_keep(float v, float acc)
{
    return v < acc ? v : acc; /* NaN: acc */
}

/* The lanes of nd the ray enters in [tmin, tmax], as a bit mask, and
 * their widened entry distances in dist. */
static inline unsigned bvh_test_portable(const qmc__bvh_node *nd,
                                         const bvh_ray *r, float tmin,
                                         float tmax, float *dist)
{
    const float *f = (const float *)(const void *)nd;
    unsigned mask = 0;
    for (int i = 0; i < 8; i++) {
        float lo = tmin, hi = tmax;
        for (int k = 2; k >= 0; k--) {
            lo = max_keep((f[r->nearo[k] + i] - r->org[k]) * r->inv[k], lo);
            hi = min_keep((f[r->faro[k] + i] - r->org[k]) * r->inv[k], hi);
        }
        lo -= SLACK * fabsf(lo);
        hi += SLACK * fabsf(hi);
        dist[i] = lo;
        mask |= (unsigned)(lo <= hi) << i;
    }
    return mask;
}

#if QMC__BSP_X86
__attribute__((target("avx2"))) static inline unsigned
bvh_test_avx2(const qmc__bvh_node *nd, const bvh_ray *r, float tmin,
              float tmax, float *dist)
{
    const float *f = (const float *)(const void *)nd;
    __m256 lo = _mm256_set1_ps(tmin), hi = _mm256_set1_ps(tmax);
    for (int k = 2; k >= 0; k--) {
        const __m256 o = _mm256_set1_ps(r->org[k]);
        const __m256 iv = _mm256_set1_ps(r->inv[k]);
        const __m256 a = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_load_ps(f + r->nearo[k]), o), iv);
        const __m256 b = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_load_ps(f + r->faro[k]), o), iv);
        /* max_ps / min_ps return their second operand when one is NaN */
        lo = _mm256_max_ps(a, lo);
        hi = _mm256_min_ps(b, hi);
    }
    const __m256 slack = _mm256_set1_ps(SLACK);
    const __m256 absmask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
    lo = _mm256_sub_ps(lo, _mm256_mul_ps(slack, _mm256_and_ps(lo, absmask)));
    hi = _mm256_add_ps(hi, _mm256_mul_ps(slack, _mm256_and_ps(hi, absmask)));
    _mm256_storeu_ps(dist, lo);
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(lo, hi, _CMP_LE_OQ));
}
#endif

#if QMC__BSP_X86
/* bvh_test_avx2 for a ray with tmin >= 0, which gives the same mask
 * with fewer steps: every entry distance that counts is then >= 0, so
 * widening by SLACK is a product by 1 - SLACK (entry) or 1 + SLACK
 * (exit), and is folded into the inverse direction (inv_lo, inv_hi) and
 * into the two ends. An entry distance below 0 only loses to tmin in the
 * max; an exit below 0 stays below 0 and the box is not entered either
 * way. The rounding of the folded products (half an ulp each) leaves
 * the slack about 7 ulps. */
__attribute__((target("avx2"))) static inline unsigned
bvh_test_avx2_pos(const qmc__bvh_node *nd, const bvh_ray *r, float tmin,
                  float tmax, float *dist)
{
    const float *f = (const float *)(const void *)nd;
    __m256 lo = _mm256_set1_ps(tmin * (1.0f - SLACK)),
           hi = _mm256_set1_ps(tmax * (1.0f + SLACK));
    for (int k = 2; k >= 0; k--) {
        const __m256 o = _mm256_set1_ps(r->org[k]);
        const __m256 a = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_load_ps(f + r->nearo[k]), o),
            _mm256_set1_ps(r->inv_lo[k]));
        const __m256 b = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_load_ps(f + r->faro[k]), o),
            _mm256_set1_ps(r->inv_hi[k]));
        lo = _mm256_max_ps(a, lo);
        hi = _mm256_min_ps(b, hi);
    }
    _mm256_storeu_ps(dist, lo);
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(lo, hi, _CMP_LE_OQ));
}
#endif

#if QMC__BSP_X86
/* The triangles of a BVH leaf (count <= 8) that tri_test might accept,
 * as a bit mask: four at a time, the same float edge functions as
 * tri_test (same operations, no fused multiply-add), and out only those
 * whose three edge functions are all nonzero with opposite signs, which
 * tri_test rejects too. The triangles are read in place (40-byte
 * records) and turned into lanes by transposes. */
__attribute__((target("avx2"))) static inline uint32_t
leaf_candidates_sse(const rayx *x, const qmc__bsp_tri *leaf, uint32_t count)
{
    const int kx = x->kx, ky = x->ky, kz = x->kz;
    const __m128 zero = _mm_setzero_ps();
    const __m128 sx = _mm_set1_ps(x->sx), sy = _mm_set1_ps(x->sy);
    const __m128 o[3] = {_mm_set1_ps(x->org[0]), _mm_set1_ps(x->org[1]),
                         _mm_set1_ps(x->org[2])};
    uint32_t mask = 0;
    for (uint32_t g = 0; g < count; g += 4) {
        /* lanes past the leaf repeat its last triangle */
        const float *p[4];
        for (uint32_t j = 0; j < 4; j++)
            p[j] = leaf[g + j < count ? g + j : count - 1].v;
        __m128 a0 = _mm_loadu_ps(p[0]), a1 = _mm_loadu_ps(p[1]),
               a2 = _mm_loadu_ps(p[2]), a3 = _mm_loadu_ps(p[3]);
        __m128 b0 = _mm_loadu_ps(p[0] + 4), b1 = _mm_loadu_ps(p[1] + 4),
               b2 = _mm_loadu_ps(p[2] + 4), b3 = _mm_loadu_ps(p[3] + 4);
        _MM_TRANSPOSE4_PS(a0, a1, a2, a3); /* v0x v0y v0z v1x */
        _MM_TRANSPOSE4_PS(b0, b1, b2, b3); /* v1y v1z v2x v2y */
        const __m128 c = _mm_setr_ps(p[0][8], p[1][8], p[2][8], p[3][8]);
        const __m128 V[3][3] = {{a0, a1, a2}, {a3, b0, b1}, {b2, b3, c}};
        __m128 px[3], py[3];
        for (int j = 0; j < 3; j++) {
            const __m128 X = _mm_sub_ps(V[j][kx], o[kx]);
            const __m128 Y = _mm_sub_ps(V[j][ky], o[ky]);
            const __m128 Z = _mm_sub_ps(V[j][kz], o[kz]);
            px[j] = _mm_sub_ps(X, _mm_mul_ps(sx, Z));
            py[j] = _mm_sub_ps(Y, _mm_mul_ps(sy, Z));
        }
        /* U = c x b, V = a x c, W = b x a (p x q = px qy - py qx) */
        const __m128 U = _mm_sub_ps(_mm_mul_ps(px[2], py[1]), _mm_mul_ps(py[2], px[1]));
        const __m128 W1 = _mm_sub_ps(_mm_mul_ps(px[0], py[2]), _mm_mul_ps(py[0], px[2]));
        const __m128 W2 = _mm_sub_ps(_mm_mul_ps(px[1], py[0]), _mm_mul_ps(py[1], px[0]));
        const __m128 neg = _mm_or_ps(_mm_or_ps(_mm_cmplt_ps(U, zero), _mm_cmplt_ps(W1, zero)),
                                     _mm_cmplt_ps(W2, zero));
        const __m128 pos = _mm_or_ps(_mm_or_ps(_mm_cmpgt_ps(U, zero), _mm_cmpgt_ps(W1, zero)),
                                     _mm_cmpgt_ps(W2, zero));
        const __m128 nul = _mm_or_ps(_mm_or_ps(_mm_cmpeq_ps(U, zero), _mm_cmpeq_ps(W1, zero)),
                                     _mm_cmpeq_ps(W2, zero));
        const uint32_t out = (uint32_t)_mm_movemask_ps(
            _mm_andnot_ps(nul, _mm_and_ps(neg, pos)));
        mask |= (~out & 0xfu) << g;
    }
    return mask & ((1u << count) - 1u);
}
#endif

typedef struct bvh_entry {
    uint32_t child, count;
    float dist;
} bvh_entry;

/* The closest (any = 0) or any (any = 1) hit of x in [tnear, tfar]:
 * nodes near to far, each node's entered children pushed farthest
 * first. Instantiated with avx2 constant. */
static inline __attribute__((always_inline)) uint32_t
bvh_traverse(const qmc_bsp *t, const rayx *x, float tnear, float tfar,
             const int any, const int avx2, float *out_t, float *out_u,
             float *out_v, const float **out_tri)
{
    bvh_ray r;
    bvh_ray_setup(x, &r);
    const int pos = tnear >= 0.0f;
    (void)pos;
    bvh_entry stack[7 * QMC__BVH_MAX_DEPTH + 8];
    int sp = 0;
    uint32_t node = 0, count = 0;
    float best_t = tfar, best_u = 0.0f, best_v = 0.0f;
    uint32_t best = QMC_NO_HIT;
    for (;;) {
        if (count == 0) {
            const qmc__bvh_node *nd = t->bvh + node;
            float dist[8];
            unsigned mask;
#if QMC__BSP_X86
            mask = avx2 ? (pos ? bvh_test_avx2_pos(nd, &r, tnear, best_t, dist)
                               : bvh_test_avx2(nd, &r, tnear, best_t, dist))
                        : bvh_test_portable(nd, &r, tnear, best_t, dist);
#else
            (void)avx2;
            mask = bvh_test_portable(nd, &r, tnear, best_t, dist);
#endif
            if (mask) {
                const unsigned rest = mask & (mask - 1);
                if (rest == 0) { /* one child: nothing to order or push */
                    const unsigned c = (unsigned)__builtin_ctz(mask);
                    node = nd->child[c];
                    count = nd->count[c];
                    continue;
                }
                /* ids: the entered lanes, nearest first for the closest
                 * hit, in lane order for any hit */
                unsigned ids[8], k;
                const unsigned rest2 = rest & (rest - 1);
                if (!any && rest2 == 0) {
                    const unsigned a = (unsigned)__builtin_ctz(mask),
                                   c = (unsigned)__builtin_ctz(rest);
                    const int swap = dist[c] < dist[a];
                    ids[0] = swap ? c : a;
                    ids[1] = swap ? a : c;
                    k = 2;
                } else if (!any && (rest2 & (rest2 - 1)) == 0) {
                    /* three: three compare-exchanges, without branches */
                    unsigned a = (unsigned)__builtin_ctz(mask),
                             c = (unsigned)__builtin_ctz(rest),
                             e = (unsigned)__builtin_ctz(rest2), w;
                    w = dist[c] < dist[a] ? c : a;
                    c = w == a ? c : a;
                    a = w;
                    w = dist[e] < dist[c] ? e : c;
                    e = w == c ? e : c;
                    c = w;
                    w = dist[c] < dist[a] ? c : a;
                    c = w == a ? c : a;
                    a = w;
                    ids[0] = a;
                    ids[1] = c;
                    ids[2] = e;
                    k = 3;
                } else {
                    /* four or more (rare): by insertion */
                    k = 0;
                    for (; mask; mask &= mask - 1)
                        ids[k++] = (unsigned)__builtin_ctz(mask);
                    if (!any)
                        for (unsigned i = 1; i < k; i++) {
                            unsigned v = ids[i], j = i;
                            for (; j > 0 && dist[ids[j - 1]] > dist[v]; j--)
                                ids[j] = ids[j - 1];
                            ids[j] = v;
                        }
                }
                /* the farthest deepest in the stack */
                for (unsigned i = k - 1; i > 0; i--) {
                    stack[sp].child = nd->child[ids[i]];
                    stack[sp].count = nd->count[ids[i]];
                    stack[sp].dist = dist[ids[i]];
                    sp++;
                }
                node = nd->child[ids[0]];
                count = nd->count[ids[0]];
                continue;
            }
        } else {
            const qmc__bsp_tri *leaf = t->tris + node;
            uint32_t cand = (1u << count) - 1u;
#if QMC__BSP_X86
            if (avx2 && count > 1)
                cand = leaf_candidates_sse(x, leaf, count);
#endif
            for (; cand; cand &= cand - 1) {
                const uint32_t i = (uint32_t)__builtin_ctz(cand);
                if (leaf_hit(x, &leaf[i], tnear, &best_t, &best_u, &best_v,
                             &best, out_tri) &&
                    any)
                    return leaf[i].prim;
            }
        }
        /* the next entry that begins before the best hit */
        for (;;) {
            if (sp == 0)
                goto done;
            sp--;
            if (any || stack[sp].dist <= best_t)
                break;
        }
        node = stack[sp].child;
        count = stack[sp].count;
    }
done:
    *out_t = best_t;
    *out_u = best_u;
    *out_v = best_v;
    return best;
}

static uint32_t bvh_traverse_portable(const qmc_bsp *t, const rayx *x,
                                      float tnear, float tfar, int any,
                                      float *out_t, float *out_u,
                                      float *out_v, const float **out_tri)
{
    return any ? bvh_traverse(t, x, tnear, tfar, 1, 0, out_t, out_u, out_v,
                              out_tri)
               : bvh_traverse(t, x, tnear, tfar, 0, 0, out_t, out_u, out_v,
                              out_tri);
}

#if QMC__BSP_X86
/* The traversal for AVX2, and the same code for CPUs with AVX-512VL:
 * the same instructions, and so the same answers and masks, but with 32
 * vector registers the ray's broadcast planes and inverses stay in
 * registers across the node loop instead of being spilled. */
#define BVH_TRAVERSE_SIMD(name, isa)                                           \
    __attribute__((target(isa))) static uint32_t name(                         \
        const qmc_bsp *t, const rayx *x, float tnear, float tfar, int any,     \
        float *out_t, float *out_u, float *out_v, const float **out_tri)       \
    {                                                                          \
        return any ? bvh_traverse(t, x, tnear, tfar, 1, 1, out_t, out_u,       \
                                  out_v, out_tri)                              \
                   : bvh_traverse(t, x, tnear, tfar, 0, 1, out_t, out_u,       \
                                  out_v, out_tri);                             \
    }
BVH_TRAVERSE_SIMD(bvh_traverse_avx2, "avx2")
BVH_TRAVERSE_SIMD(bvh_traverse_avx512, "avx2,avx512f,avx512vl")
#endif

/* The hit of x on a tree of either kind. */
static inline uint32_t traverse_any_kind(const qmc_bsp *t, const rayx *x,
                                         float tnear, float tfar, float t0,
                                         float t1, const int any,
                                         float *out_t, float *out_u,
                                         float *out_v, const float **out_tri)
{
    if (!t->bvh)
        return traverse(t, x, tnear, tfar, t0, t1, any, out_t, out_u, out_v,
                        out_tri);
#if QMC__BSP_X86
    if (t->avx512)
        return bvh_traverse_avx512(t, x, tnear, tfar, any, out_t, out_u, out_v,
                                   out_tri);
    if (t->avx2)
        return bvh_traverse_avx2(t, x, tnear, tfar, any, out_t, out_u, out_v,
                                 out_tri);
#endif
    return bvh_traverse_portable(t, x, tnear, tfar, any, out_t, out_u, out_v,
                                 out_tri);
}

/* The caller's record of a closest hit: the unit geometric normal from
 * the triangle's copy in the leaf, in double. */
static void fill_hit(uint32_t prim, float t, float u, float v,
                     const float *tri, qmc_hit *h)
{
    const float *a = tri, *b = tri + 3, *c = tri + 6;
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)b[k] - a[k];
        e2[k] = (double)c[k] - a[k];
    }
    double ng[3] = {e1[1] * e2[2] - e1[2] * e2[1],
                    e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0]};
    double len = sqrt(ng[0] * ng[0] + ng[1] * ng[1] + ng[2] * ng[2]);
    double il = len > 0.0 ? 1.0 / len : 0.0;
    h->t = t;
    h->u = u;
    h->v = v;
    h->ng[0] = (float)(ng[0] * il);
    h->ng[1] = (float)(ng[1] * il);
    h->ng[2] = (float)(ng[2] * il);
    h->prim = prim;
}

/* The occluder list (see bsp_internal.h): 1 when one of the scene's
 * largest triangles ends the ray in [tnear, tfar]. */
static int occluder_list_hit(const qmc_bsp *t, const rayx *x, float tnear,
                             float tfar)
{
    if (t->nbig == 0)
        return 0;
    uint64_t m;
#if QMC__BSP_X86
    m = t->avx2 ? big_candidates_avx2(t, x) : big_candidates(t, x);
#else
    m = big_candidates(t, x);
#endif
    float bt, bu, bv;
    for (uint32_t i = 0; m; i++, m >>= 1) {
        const float *g = t->big[i].v;
        if ((m & 1u) && tri_test(x, g, g + 3, g + 6, tnear, tfar, &bt, &bu, &bv))
            return 1;
    }
    return 0;
}

/* Set up the ray and clip it to the root box: 0 when it cannot hit. */
static inline int begin(const qmc_bsp *t, const qmc_ray *r, rayx *x,
                        float *t0, float *t1)
{
    if (t->bvh) { /* the root's node test clips the ray */
        *t0 = r->tnear;
        *t1 = r->tfar;
        return t->stats.references > 0 && ray_setup(r, x);
    }
    return t->stats.references > 0 && ray_setup(r, x) &&
           clip_root(t, x, r->tnear, r->tfar, t0, t1);
}

int qmc_bsp_intersect(const qmc_bsp *t, const qmc_ray *r, qmc_hit *h)
{
    if (h)
        h->prim = QMC_NO_HIT;
    if (!t || !r || !h)
        return 0;
    rayx x;
    float t0, t1;
    if (!begin(t, r, &x, &t0, &t1))
        return 0;
    float bt, bu, bv;
    const float *v = NULL;
    uint32_t best = traverse_any_kind(t, &x, r->tnear, r->tfar, t0, t1, 0,
                                      &bt, &bu, &bv, &v);
    if (best == QMC_NO_HIT)
        return 0;
    fill_hit(best, bt, bu, bv, v, h);
    return 1;
}

int qmc_bsp_occluded(const qmc_bsp *t, const qmc_ray *r)
{
    if (!t || !r)
        return 0;
    rayx x;
    float t0, t1;
    if (!begin(t, r, &x, &t0, &t1))
        return 0;
    if (occluder_list_hit(t, &x, r->tnear, r->tfar))
        return 1;
    float bt, bu, bv;
    const float *v = NULL;
    return traverse_any_kind(t, &x, r->tnear, r->tfar, t0, t1, 1, &bt, &bu,
                             &bv, &v) != QMC_NO_HIT;
}

size_t qmc_bsp_intersect_stream(const qmc_bsp *t, const qmc_ray *rays,
                                size_t n, qmc_hit *hits)
{
    if (!t || !rays || !hits)
        return 0;
    size_t count = 0;
    for (size_t i = 0; i < n; i++)
        count += (size_t)qmc_bsp_intersect(t, rays + i, hits + i);
    return count;
}

size_t qmc_bsp_occluded_stream(const qmc_bsp *t, const qmc_ray *rays,
                               size_t n, unsigned char *occluded)
{
    if (!t || !rays || !occluded)
        return 0;
    size_t count = 0;
    for (size_t i = 0; i < n; i++) {
        occluded[i] = (unsigned char)qmc_bsp_occluded(t, rays + i);
        count += occluded[i];
    }
    return count;
}

qmc_status qmc_bsp_hit_point(const qmc_bsp *t, const qmc_hit *h, float p[3])
{
    if (!t || !h || !p || h->prim == QMC_NO_HIT || h->prim >= t->ntris ||
        !isfinite(h->u) || !isfinite(h->v))
        return QMC_ERR_INVALID_ARG;
    const float *a, *b, *c;
    tri_get(t, h->prim, &a, &b, &c);
    double u = h->u, v = h->v, w = 1.0 - u - v;
    for (int k = 0; k < 3; k++)
        p[k] = (float)(w * a[k] + u * b[k] + v * c[k]);
    return QMC_OK;
}

void qmc_ray_offset(const float p[3], const float n[3], float out[3])
{
    const float origin = 1.0f / 32.0f;
    const float float_scale = 1.0f / 65536.0f;
    const float int_scale = 256.0f;
    float res[3];
    for (int k = 0; k < 3; k++) {
        float nk = isfinite(n[k]) ? fmaxf(-1.0f, fminf(1.0f, n[k])) : 0.0f;
        if (fabsf(p[k]) < origin || !isfinite(p[k])) {
            res[k] = p[k] + float_scale * nk;
            continue;
        }
        int32_t of = (int32_t)(int_scale * nk);
        uint32_t bits;
        memcpy(&bits, &p[k], sizeof bits);
        bits += (uint32_t)(p[k] < 0.0f ? -of : of);
        float f;
        memcpy(&f, &bits, sizeof f);
        res[k] = isfinite(f) ? f : p[k];
    }
    memcpy(out, res, sizeof res);
}
