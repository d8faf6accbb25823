/*
 * SAH kd-tree construction in O(N log N) after Wald & Havran, "On building
 * fast kd-trees for ray tracing, and on doing that in O(N log N)" (2006):
 * split events sorted once at the root and kept sorted by splitting and
 * merging the lists, perfect splits by clipping the triangles that
 * straddle a plane to the child boxes, the empty-space bonus, and
 * termination where no split beats the cost of a leaf.
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bsp/bsp_internal.h"

#ifndef BIG_SHARE
#define BIG_SHARE (1.0 / 256.0)
#endif

/* Event types in their sort order at equal position. */
enum { EV_END = 0, EV_PLANAR = 1, EV_START = 2 };
/* Classification of a triangle against the chosen plane. */
enum { SIDE_BOTH = 0, SIDE_LEFT = 1, SIDE_RIGHT = 2 };

/* One split candidate: position and (triangle << 2 | type). The axis is
 * implied by the section of the list the event is in. */
typedef struct ev {
    float pos;
    uint32_t pt;
} ev;

#define EV_PRIM(e) ((e).pt >> 2)
#define EV_TYPE(e) ((e).pt & 3u)

/* The events of one node: n[0] events of axis 0, then n[1] of axis 1,
 * then n[2] of axis 2, each section sorted by (pos, type). */
typedef struct evlist {
    ev *e;
    size_t n[3];
} evlist;

typedef struct builder {
    const qmc__alloc *a;
    const float *xyz;
    const uint32_t *tri;
    double ct, ci, lambda;
    double dup_cost; /* SAH-scale cost of one more reference, see below */
    size_t nvalid;
    unsigned max_depth, leaf_size;
    int perfect;
    uint8_t *side;   /* per triangle, valid for the node being split */
    float *pbox;     /* per triangle 6 floats, for straddling ones     */
    ev *tmp;         /* new events of the node being split             */
    size_t tmp_cap;
    qmc__bsp_node *nodes;
    size_t nnodes, cap_nodes;
    uint32_t *refs;
    size_t nrefs, cap_refs;
    double inv_root_sa;
    double sah;
    unsigned depth, max_leaf;
    size_t leaves, empty_leaves;
} builder;

static int ev_cmp(const void *pa, const void *pb)
{
    const ev *a = (const ev *)pa, *b = (const ev *)pb;
    if (a->pos < b->pos)
        return -1;
    if (a->pos > b->pos)
        return 1;
    return (int)EV_TYPE(*a) - (int)EV_TYPE(*b);
}

static inline int ev_less(const ev *a, const ev *b)
{
    return a->pos < b->pos || (a->pos == b->pos && EV_TYPE(*a) < EV_TYPE(*b));
}

/* ---- sorting: LSD radix sort on (pos, type) for the big root lists ---- */

static inline uint64_t ev_key(const ev *e)
{
    uint32_t u;
    float f = e->pos + 0.0f; /* -0 -> +0 */
    memcpy(&u, &f, sizeof u);
    u = (u & 0x80000000u) ? ~u : (u | 0x80000000u);
    return ((uint64_t)u << 2) | EV_TYPE(*e);
}

/* Sort e[0..n-1]; tmp has room for n events. 3 passes of 12 bits over the
 * 34-bit key. */
static void ev_radix_sort(ev *e, ev *tmp, size_t n)
{
    enum { BITS = 12, BUCKETS = 1 << BITS };
    size_t count[BUCKETS];
    ev *src = e, *dst = tmp;
    for (unsigned pass = 0; pass < 3; pass++) {
        unsigned shift = pass * BITS;
        memset(count, 0, sizeof count);
        for (size_t i = 0; i < n; i++)
            count[(ev_key(&src[i]) >> shift) & (BUCKETS - 1)]++;
        size_t sum = 0;
        for (size_t b = 0; b < BUCKETS; b++) {
            size_t c = count[b];
            count[b] = sum;
            sum += c;
        }
        for (size_t i = 0; i < n; i++)
            dst[count[(ev_key(&src[i]) >> shift) & (BUCKETS - 1)]++] = src[i];
        ev *t = src;
        src = dst;
        dst = t;
    }
    /* three passes: the result is in tmp */
    memcpy(e, src, n * sizeof *e);
}

static void ev_sort(ev *e, ev *tmp, size_t n)
{
    if (n < 256 || tmp == NULL)
        qsort(e, n, sizeof *e, ev_cmp);
    else
        ev_radix_sort(e, tmp, n);
}

/* ---- geometry helpers ---- */

static inline void tri_verts(const builder *b, uint32_t prim, double v[3][3])
{
    const uint32_t *ix = b->tri + 3 * (size_t)prim;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            v[i][k] = b->xyz[3 * (size_t)ix[i] + k];
}

static inline double box_area(const float bx[6])
{
    double dx = (double)bx[3] - bx[0], dy = (double)bx[4] - bx[1],
           dz = (double)bx[5] - bx[2];
    return 2.0 * (dx * dy + dy * dz + dz * dx);
}

static inline float round_down(double d)
{
    float f = (float)d;
    if ((double)f > d)
        f = nextafterf(f, -INFINITY);
    return f;
}

static inline float round_up(double d)
{
    float f = (float)d;
    if ((double)f < d)
        f = nextafterf(f, INFINITY);
    return f;
}

/* Bounds of triangle v clipped to the box bx (Sutherland-Hodgman in
 * double), rounded outwards to float and intersected with bx. Returns 0
 * when nothing is left. */
int qmc__bsp_clip_bounds(double v[3][3], const float bx[6], float out[6])
{
    double buf[2][16][3];
    int n = 3;
    memcpy(buf[0], v, sizeof(double) * 9);
    int cur = 0;
    for (int k = 0; k < 3 && n > 0; k++) {
        for (int s = 0; s < 2 && n > 0; s++) {
            double c = bx[k + 3 * s];
            double(*P)[3] = buf[cur];
            double(*Q)[3] = buf[cur ^ 1];
            int m = 0;
            for (int i = 0; i < n; i++) {
                const double *p = P[i], *q = P[(i + 1) % n];
                int inp = s ? p[k] <= c : p[k] >= c;
                int inq = s ? q[k] <= c : q[k] >= c;
                if (inp)
                    memcpy(Q[m++], p, sizeof(double) * 3);
                if (inp != inq) {
                    double t = (c - p[k]) / (q[k] - p[k]);
                    for (int j = 0; j < 3; j++)
                        Q[m][j] = p[j] + t * (q[j] - p[j]);
                    Q[m][k] = c;
                    m++;
                }
            }
            n = m;
            cur ^= 1;
        }
    }
    if (n == 0)
        return 0;
    double lo[3], hi[3];
    for (int k = 0; k < 3; k++)
        lo[k] = hi[k] = buf[cur][0][k];
    for (int i = 1; i < n; i++)
        for (int k = 0; k < 3; k++) {
            double x = buf[cur][i][k];
            lo[k] = x < lo[k] ? x : lo[k];
            hi[k] = x > hi[k] ? x : hi[k];
        }
    for (int k = 0; k < 3; k++) {
        float l = round_down(lo[k]), h = round_up(hi[k]);
        l = l < bx[k] ? bx[k] : l;
        h = h > bx[k + 3] ? bx[k + 3] : h;
        if (!(l <= h))
            return 0;
        out[k] = l;
        out[k + 3] = h;
    }
    return 1;
}

/* ---- output arrays ---- */

static int grow(const qmc__alloc *a, void **p, size_t *cap, size_t need,
                size_t elem)
{
    if (need <= *cap)
        return 1;
    size_t nc = *cap ? *cap : 64;
    while (nc < need) {
        if (nc > SIZE_MAX / 2 / elem)
            return 0;
        nc *= 2;
    }
    void *q = qmc__malloc(a, nc * elem);
    if (!q)
        return 0;
    if (*p)
        memcpy(q, *p, *cap * elem);
    qmc__free(a, *p);
    *p = q;
    *cap = nc;
    return 1;
}

/* ---- the recursive build ---- */

typedef struct split {
    int axis;
    float pos;
    int planar_left;
    double cost;
} split;

static void consider(const float bx[6], double sa, int k, float p,
                     size_t nl, size_t np, size_t nr, size_t n, double dup,
                     const builder *b, split *best)
{
    int a1 = (k + 1) % 3, a2 = (k + 2) % 3;
    double d1 = (double)bx[a1 + 3] - bx[a1], d2 = (double)bx[a2 + 3] - bx[a2];
    double dl = (double)p - bx[k], dr = (double)bx[k + 3] - p;
    double face = d1 * d2, ring = d1 + d2;
    double pl = 2.0 * (face + dl * ring) / sa;
    double pr = 2.0 * (face + dr * ring) / sa;
    if (p <= bx[k] || p >= bx[k + 3]) {
        /* A plane on the box face only makes sense to cut the planar
         * triangles lying in it off into a flat child. */
        if (np == 0)
            return;
        int left = p <= bx[k];
        double c = b->ct + b->ci * (left ? pl * (double)np + pr * (double)nr
                                         : pl * (double)nl + pr * (double)np);
        if (c < best->cost) {
            best->axis = k;
            best->pos = p;
            best->planar_left = left;
            best->cost = c;
        }
        return;
    }
    for (int left = 1; left >= 0; left--) {
        size_t L = nl + (left ? np : 0), R = nr + (left ? 0 : np);
        double c = b->ct + b->ci * (pl * (double)L + pr * (double)R);
        if (L == 0 || R == 0)
            c *= b->lambda;
        if (L + R > n)
            c += dup * (double)(L + R - n);
        if (c < best->cost) {
            best->axis = k;
            best->pos = p;
            best->planar_left = left;
            best->cost = c;
        }
        if (np == 0)
            break;
    }
}

static split find_split(const builder *b, const evlist *E, const float bx[6],
                        size_t n)
{
    split best = {-1, 0.0f, 1, INFINITY};
    double sa = box_area(bx);
    if (!(sa > 0.0))
        return best;
    double dup = b->dup_cost / ((double)b->nvalid * sa * b->inv_root_sa);
    const ev *e = E->e;
    for (int k = 0; k < 3; k++) {
        size_t m = E->n[k], i = 0;
        size_t nl = 0, nr = n;
        while (i < m) {
            float p = e[i].pos;
            size_t pe = 0, pp = 0, ps = 0;
            while (i < m && e[i].pos == p && EV_TYPE(e[i]) == EV_END)
                pe++, i++;
            while (i < m && e[i].pos == p && EV_TYPE(e[i]) == EV_PLANAR)
                pp++, i++;
            while (i < m && e[i].pos == p && EV_TYPE(e[i]) == EV_START)
                ps++, i++;
            nr -= pp + pe;
            consider(bx, sa, k, p, nl, pp, nr, n, dup, b, &best);
            nl += ps + pp;
        }
        e += m;
    }
    return best;
}

static qmc_status make_leaf(builder *b, uint32_t node, const evlist *E,
                            size_t n, const float bx[6], unsigned depth)
{
    if (n >= QMC__BSP_MAX_LEAF || b->nrefs + n > UINT32_MAX)
        return QMC_ERR_RANGE;
    if (!grow(b->a, (void **)&b->refs, &b->cap_refs, b->nrefs + n,
              sizeof *b->refs))
        return QMC_ERR_OUT_OF_MEMORY;
    size_t first = b->nrefs;
    for (size_t i = 0; i < E->n[0]; i++)
        if (EV_TYPE(E->e[i]) != EV_END)
            b->refs[b->nrefs++] = EV_PRIM(E->e[i]);
    b->nodes[node].word = ((uint32_t)n << 2) | QMC__BSP_LEAF;
    b->nodes[node].u.first = (uint32_t)first;
    b->leaves++;
    if (n == 0)
        b->empty_leaves++;
    if (n > b->max_leaf)
        b->max_leaf = (unsigned)n;
    if (depth > b->depth)
        b->depth = depth;
    b->sah += b->ci * (double)n * box_area(bx) * b->inv_root_sa;
    return QMC_OK;
}

/* Append the events of the box c of triangle q to the per-axis sections
 * of the scratch array (section k starts at base[k], count cnt[k]). */
static inline void emit_box(ev *const base[3], size_t cnt[3], uint32_t q,
                            const float c[6])
{
    for (int k = 0; k < 3; k++) {
        if (c[k] == c[k + 3]) {
            base[k][cnt[k]].pos = c[k] + 0.0f;
            base[k][cnt[k]++].pt = (q << 2) | EV_PLANAR;
        } else {
            base[k][cnt[k]].pos = c[k] + 0.0f;
            base[k][cnt[k]++].pt = (q << 2) | EV_START;
            base[k][cnt[k]].pos = c[k + 3] + 0.0f;
            base[k][cnt[k]++].pt = (q << 2) | EV_END;
        }
    }
}

/* Merge the events of E's axis section k that belong to `want` with the
 * sorted new events nw[0..nn-1] into out; returns the count. */
static size_t merge_side(const ev *old, size_t no, const uint8_t *side,
                         uint8_t want, const ev *nw, size_t nn, ev *out)
{
    size_t i = 0, j = 0, m = 0;
    for (;;) {
        while (i < no && side[EV_PRIM(old[i])] != want)
            i++;
        if (i == no)
            break;
        if (j < nn && ev_less(&nw[j], &old[i]))
            out[m++] = nw[j++];
        else
            out[m++] = old[i++];
    }
    while (j < nn)
        out[m++] = nw[j++];
    return m;
}

static qmc_status build_node(builder *b, uint32_t node, evlist *E, size_t n,
                             const float bx[6], unsigned depth)
{
    split s = {-1, 0.0f, 1, INFINITY};
    if (n > b->leaf_size && depth < b->max_depth)
        s = find_split(b, E, bx, n);
    if (s.axis < 0 || !(s.cost < b->ci * (double)n) ||
        b->nnodes + 2 > QMC__BSP_MAX_NODES) {
        qmc_status st = make_leaf(b, node, E, n, bx, depth);
        qmc__free(b->a, E->e);
        E->e = NULL;
        return st;
    }

    const int k = s.axis;
    const float p = s.pos;
    const ev *ek = E->e + (k >= 1 ? E->n[0] : 0) + (k >= 2 ? E->n[1] : 0);

    /* classify */
    for (size_t i = 0; i < E->n[0]; i++)
        b->side[EV_PRIM(E->e[i])] = SIDE_BOTH;
    for (size_t i = 0; i < E->n[k]; i++) {
        ev e = ek[i];
        uint32_t q = EV_PRIM(e);
        switch (EV_TYPE(e)) {
        case EV_END:
            if (e.pos <= p)
                b->side[q] = SIDE_LEFT;
            break;
        case EV_START:
            if (e.pos >= p)
                b->side[q] = SIDE_RIGHT;
            break;
        default:
            if (e.pos < p || (e.pos == p && s.planar_left))
                b->side[q] = SIDE_LEFT;
            else
                b->side[q] = SIDE_RIGHT;
            break;
        }
    }

    /* straddling triangles: their boxes in this node, from the events */
    size_t nboth = 0, nleft = 0, nright = 0;
    for (size_t i = 0; i < E->n[0]; i++) {
        if (EV_TYPE(E->e[i]) == EV_END)
            continue;
        uint8_t sd = b->side[EV_PRIM(E->e[i])];
        nboth += sd == SIDE_BOTH;
        nleft += sd == SIDE_LEFT;
        nright += sd == SIDE_RIGHT;
    }
    {
        const ev *e = E->e;
        for (int a = 0; a < 3; a++) {
            for (size_t i = 0; i < E->n[a]; i++) {
                uint32_t q = EV_PRIM(e[i]);
                if (b->side[q] != SIDE_BOTH)
                    continue;
                unsigned t = EV_TYPE(e[i]);
                if (t != EV_END)
                    b->pbox[6 * (size_t)q + a] = e[i].pos;
                if (t != EV_START)
                    b->pbox[6 * (size_t)q + 3 + a] = e[i].pos;
            }
            e += E->n[a];
        }
    }

    /* new events of the straddling triangles, clipped to each child */
    float lbx[6], rbx[6];
    memcpy(lbx, bx, sizeof lbx);
    memcpy(rbx, bx, sizeof rbx);
    lbx[k + 3] = p;
    rbx[k] = p;
    if (!grow(b->a, (void **)&b->tmp, &b->tmp_cap, 12 * nboth + 1,
              sizeof *b->tmp)) {
        qmc__free(b->a, E->e);
        E->e = NULL;
        return QMC_ERR_OUT_OF_MEMORY;
    }
    ev *lb[3], *rb[3];
    size_t lc[3] = {0, 0, 0}, rc[3] = {0, 0, 0};
    for (int a = 0; a < 3; a++) {
        lb[a] = b->tmp + (size_t)a * 2 * nboth;
        rb[a] = b->tmp + (size_t)(3 + a) * 2 * nboth;
    }
    for (size_t i = 0; i < E->n[k]; i++) {
        ev e = ek[i];
        uint32_t q = EV_PRIM(e);
        if (EV_TYPE(e) != EV_START || b->side[q] != SIDE_BOTH)
            continue;
        const float *pb = b->pbox + 6 * (size_t)q;
        float cl[6], cr[6];
        int okl = 0, okr = 0;
        if (b->perfect) {
            double v[3][3];
            tri_verts(b, q, v);
            okl = qmc__bsp_clip_bounds(v, lbx, cl);
            okr = qmc__bsp_clip_bounds(v, rbx, cr);
        }
        if (!okl) { /* fall back on the (conservative) box */
            memcpy(cl, pb, sizeof cl);
            cl[k + 3] = p;
        }
        if (!okr) {
            memcpy(cr, pb, sizeof cr);
            cr[k] = p;
        }
        emit_box(lb, lc, q, cl);
        emit_box(rb, rc, q, cr);
    }

    /* child event lists */
    evlist L = {NULL, {0, 0, 0}}, R = {NULL, {0, 0, 0}};
    size_t oldl[3] = {0, 0, 0}, oldr[3] = {0, 0, 0};
    {
        const ev *e = E->e;
        for (int a = 0; a < 3; a++) {
            for (size_t i = 0; i < E->n[a]; i++) {
                uint8_t sd = b->side[EV_PRIM(e[i])];
                oldl[a] += sd == SIDE_LEFT;
                oldr[a] += sd == SIDE_RIGHT;
            }
            e += E->n[a];
        }
    }
    size_t totl = oldl[0] + oldl[1] + oldl[2] + lc[0] + lc[1] + lc[2];
    size_t totr = oldr[0] + oldr[1] + oldr[2] + rc[0] + rc[1] + rc[2];
    L.e = (ev *)qmc__malloc(b->a, (totl ? totl : 1) * sizeof(ev));
    R.e = (ev *)qmc__malloc(b->a, (totr ? totr : 1) * sizeof(ev));
    if (!L.e || !R.e) {
        qmc__free(b->a, L.e);
        qmc__free(b->a, R.e);
        qmc__free(b->a, E->e);
        E->e = NULL;
        return QMC_ERR_OUT_OF_MEMORY;
    }
    {
        const ev *e = E->e;
        ev *ol = L.e, *orr = R.e;
        for (int a = 0; a < 3; a++) {
            qsort(lb[a], lc[a], sizeof(ev), ev_cmp);
            qsort(rb[a], rc[a], sizeof(ev), ev_cmp);
            L.n[a] = merge_side(e, E->n[a], b->side, SIDE_LEFT, lb[a], lc[a],
                                ol);
            R.n[a] = merge_side(e, E->n[a], b->side, SIDE_RIGHT, rb[a], rc[a],
                                orr);
            ol += L.n[a];
            orr += R.n[a];
            e += E->n[a];
        }
    }
    qmc__free(b->a, E->e);
    E->e = NULL;

    /* the inner node and its two children */
    if (!grow(b->a, (void **)&b->nodes, &b->cap_nodes, b->nnodes + 2,
              sizeof *b->nodes)) {
        qmc__free(b->a, L.e);
        qmc__free(b->a, R.e);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    uint32_t child = (uint32_t)b->nnodes;
    b->nnodes += 2;
    b->nodes[node].word = (child << 2) | (uint32_t)k;
    b->nodes[node].u.split = p;
    b->sah += b->ct * box_area(bx) * b->inv_root_sa;

    /* build_node frees the list it is given on every path */
    qmc_status st = build_node(b, child, &L, nleft + nboth, lbx, depth + 1);
    if (st != QMC_OK) {
        qmc__free(b->a, R.e);
        return st;
    }
    return build_node(b, child + 1, &R, nright + nboth, rbx, depth + 1);
}

/* ---- public entry points ---- */

void qmc_bsp_options_default(qmc_bsp_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->cost_traversal = 1.0f;
    opt->cost_intersect = 1.5f;
    opt->empty_bonus = 0.8f;
    opt->reference_cost = 0.2f;
    opt->max_depth = 0;
    opt->leaf_size = 1;
    opt->perfect_splits = 1;
    opt->copy_vertices = 0;
    opt->allocator = NULL;
    opt->structure = QMC_BSP_BVH8;
}

void qmc_bsp_destroy(qmc_bsp *t)
{
    if (!t)
        return;
    qmc__alloc a = t->alloc;
    qmc__free(&a, t->nodes);
    qmc__free(&a, t->bvh_mem);
    qmc__free(&a, t->tris);
    qmc__free(&a, t->verts9);
    qmc__free(&a, t);
}

static int tri_valid(const float *xyz, const uint32_t *ix)
{
    float v[3][3];
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) {
            v[i][k] = xyz[3 * (size_t)ix[i] + k];
            if (!isfinite(v[i][k]))
                return 0;
        }
    float e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = v[1][k] - v[0][k];
        e2[k] = v[2][k] - v[0][k];
    }
    float c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                  e1[0] * e2[1] - e1[1] * e2[0]};
    if (!isfinite(c[0]) || !isfinite(c[1]) || !isfinite(c[2]))
        return 0;
    return c[0] != 0.0f || c[1] != 0.0f || c[2] != 0.0f;
}

/* Twice the area of a valid triangle, in double. */
static double tri_area2(const float *xyz, const uint32_t *ix)
{
    double v[3][3];
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            v[i][k] = xyz[3 * (size_t)ix[i] + k];
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = v[1][k] - v[0][k];
        e2[k] = v[2][k] - v[0][k];
    }
    double c0 = e1[1] * e2[2] - e1[2] * e2[1], c1 = e1[2] * e2[0] - e1[0] * e2[2],
           c2 = e1[0] * e2[1] - e1[1] * e2[0];
    return sqrt(c0 * c0 + c1 * c1 + c2 * c2);
}

static void *shrink(const qmc__alloc *a, void *p, size_t n, size_t elem)
{
    void *q = qmc__malloc(a, (n ? n : 1) * elem);
    if (!q)
        return NULL;
    if (n)
        memcpy(q, p, n * elem);
    qmc__free(a, p);
    return q;
}

qmc_status qmc_bsp_create(qmc_bsp **out, const float *xyz, size_t nverts,
                          const uint32_t *tri, size_t ntris,
                          const qmc_bsp_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    if (ntris > 0 && (!xyz || !tri))
        return QMC_ERR_INVALID_ARG;
    qmc_bsp_options o;
    qmc_bsp_options_default(&o);
    qmc_status st = qmc__options_copy(&o, sizeof o, opt);
    if (st != QMC_OK)
        return st;
    if (!(o.cost_traversal > 0.0f) || !(o.cost_intersect > 0.0f) ||
        !isfinite(o.cost_traversal) || !isfinite(o.cost_intersect) ||
        !(o.empty_bonus > 0.0f && o.empty_bonus <= 1.0f) ||
        !(o.reference_cost >= 0.0f) || !isfinite(o.reference_cost) ||
        o.max_depth > QMC_BSP_MAX_DEPTH ||
        (o.structure != QMC_BSP_KDTREE && o.structure != QMC_BSP_BVH8))
        return QMC_ERR_INVALID_ARG;
    if (ntris >= (size_t)1 << 30 || nverts >= UINT32_MAX)
        return QMC_ERR_RANGE;
    for (size_t i = 0; i < 3 * ntris; i++)
        if (tri[i] >= nverts)
            return QMC_ERR_INVALID_ARG;

    qmc__alloc a;
    st = qmc__alloc_init(&a, o.allocator);
    if (st != QMC_OK)
        return st;
    qmc_bsp *t = (qmc_bsp *)qmc__calloc(&a, 1, sizeof *t);
    if (!t)
        return QMC_ERR_OUT_OF_MEMORY;
    t->alloc = a;
    t->xyz = xyz;
    t->tri = tri;
    t->ntris = ntris;
    t->nverts = nverts;

    builder b;
    memset(&b, 0, sizeof b);
    b.a = &t->alloc;
    b.xyz = xyz;
    b.tri = tri;
    b.ct = o.cost_traversal;
    b.ci = o.cost_intersect;
    b.lambda = o.empty_bonus;
    b.leaf_size = o.leaf_size;
    b.perfect = o.perfect_splits != 0;

    evlist E = {NULL, {0, 0, 0}};
    ev *sorttmp = NULL;
    size_t nvalid = 0, degenerate = 0;
    float bx[6] = {0, 0, 0, 0, 0, 0};

    /* validity and root box */
    uint8_t *valid = NULL;
    if (ntris > 0) {
        valid = (uint8_t *)qmc__malloc(&t->alloc, ntris);
        if (!valid) {
            st = QMC_ERR_OUT_OF_MEMORY;
            goto fail;
        }
    }
    /* the largest triangles, by twice their area, largest first */
    double big_area[QMC__BSP_BIG];
    uint32_t big_prim[QMC__BSP_BIG], nbig = 0;
    for (size_t i = 0; i < ntris; i++) {
        valid[i] = (uint8_t)tri_valid(xyz, tri + 3 * i);
        if (!valid[i]) {
            degenerate++;
            continue;
        }
        double a2 = tri_area2(xyz, tri + 3 * i);
        if (nbig < QMC__BSP_BIG || a2 > big_area[nbig - 1]) {
            uint32_t j = nbig < QMC__BSP_BIG ? nbig++ : nbig - 1;
            for (; j > 0 && big_area[j - 1] < a2; j--) {
                big_area[j] = big_area[j - 1];
                big_prim[j] = big_prim[j - 1];
            }
            big_area[j] = a2;
            big_prim[j] = (uint32_t)i;
        }
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++) {
                float x = xyz[3 * (size_t)tri[3 * i + j] + k];
                if (nvalid == 0 && j == 0) {
                    bx[k] = bx[k + 3] = x;
                } else {
                    bx[k] = x < bx[k] ? x : bx[k];
                    bx[k + 3] = x > bx[k + 3] ? x : bx[k + 3];
                }
            }
        nvalid++;
    }

    if (o.structure == QMC_BSP_BVH8) {
        st = qmc__bvh_build(t, &o, valid, nvalid);
        qmc__free(&t->alloc, valid);
        valid = NULL;
        if (st != QMC_OK)
            goto fail;
        goto finish;
    }

    if (o.max_depth == 0) {
        double d = nvalid > 1 ? 8.0 + 1.3 * log2((double)nvalid) : 1.0;
        b.max_depth = d > QMC_BSP_MAX_DEPTH ? QMC_BSP_MAX_DEPTH : (unsigned)d;
    } else {
        b.max_depth = o.max_depth;
    }

    /* root events */
    size_t nev = 0;
    E.e = (ev *)qmc__malloc(&t->alloc, (6 * nvalid + 1) * sizeof(ev));
    if (!E.e) {
        st = QMC_ERR_OUT_OF_MEMORY;
        goto fail;
    }
    if (nvalid >= 256) {
        sorttmp = (ev *)qmc__malloc(&t->alloc, 2 * nvalid * sizeof(ev));
        if (!sorttmp) {
            st = QMC_ERR_OUT_OF_MEMORY;
            goto fail;
        }
    }
    for (int k = 0; k < 3; k++) {
        size_t start = nev;
        for (size_t i = 0; i < ntris; i++) {
            if (!valid[i])
                continue;
            const uint32_t *ix = tri + 3 * i;
            float x0 = xyz[3 * (size_t)ix[0] + k],
                  x1 = xyz[3 * (size_t)ix[1] + k],
                  x2 = xyz[3 * (size_t)ix[2] + k];
            float lo = fminf(x0, fminf(x1, x2)) + 0.0f;
            float hi = fmaxf(x0, fmaxf(x1, x2)) + 0.0f;
            uint32_t q = (uint32_t)i << 2;
            if (lo == hi) {
                E.e[nev].pos = lo;
                E.e[nev++].pt = q | EV_PLANAR;
            } else {
                E.e[nev].pos = lo;
                E.e[nev++].pt = q | EV_START;
                E.e[nev].pos = hi;
                E.e[nev++].pt = q | EV_END;
            }
        }
        E.n[k] = nev - start;
        ev_sort(E.e + start, sorttmp, E.n[k]);
    }
    qmc__free(&t->alloc, sorttmp);
    sorttmp = NULL;
    qmc__free(&t->alloc, valid);
    valid = NULL;

    if (ntris > 0) {
        b.side = (uint8_t *)qmc__malloc(&t->alloc, ntris);
        b.pbox = (float *)qmc__malloc(&t->alloc, 6 * ntris * sizeof(float));
        if (!b.side || !b.pbox) {
            st = QMC_ERR_OUT_OF_MEMORY;
            goto fail;
        }
    }
    if (!grow(b.a, (void **)&b.nodes, &b.cap_nodes, 1, sizeof *b.nodes)) {
        st = QMC_ERR_OUT_OF_MEMORY;
        goto fail;
    }
    b.nnodes = 1;
    {
        double sa = box_area(bx);
        b.inv_root_sa = sa > 0.0 ? 1.0 / sa : 0.0;
    }
    b.nvalid = nvalid;
    /* A reference costs memory the SAH does not see: in a flat node (all
     * triangles in one plane, or a thin slab) the two children's areas
     * add up to the parent's, so copying a straddling triangle into both
     * is free for the SAH and the tree keeps splitting until references
     * explode. Charge each extra reference reference_cost intersections,
     * spread over the N a rays-through-node units of the node (a = its
     * area over the root's): negligible near the root, dominant in tiny
     * nodes full of overlapping triangles. */
    b.dup_cost = (double)o.reference_cost * b.ci;
    st = build_node(&b, 0, &E, nvalid, bx, 0);
    E.e = NULL; /* freed by build_node on every path */
    if (st != QMC_OK)
        goto fail;

    qmc__free(b.a, b.side);
    qmc__free(b.a, b.pbox);
    qmc__free(b.a, b.tmp);
    b.side = NULL;
    b.pbox = NULL;
    b.tmp = NULL;

    t->nodes = (qmc__bsp_node *)shrink(b.a, b.nodes, b.nnodes, sizeof *b.nodes);
    if (!t->nodes) {
        st = QMC_ERR_OUT_OF_MEMORY;
        goto fail;
    }
    b.nodes = NULL;
    t->tris = (qmc__bsp_tri *)qmc__malloc(
        b.a, (b.nrefs ? b.nrefs : 1) * sizeof(qmc__bsp_tri));
    if (!t->tris) {
        st = QMC_ERR_OUT_OF_MEMORY;
        goto fail;
    }
    for (size_t i = 0; i < b.nrefs; i++) {
        uint32_t q = b.refs[i];
        for (int j = 0; j < 3; j++)
            memcpy(t->tris[i].v + 3 * j, xyz + 3 * (size_t)tri[3 * (size_t)q + j],
                   3 * sizeof(float));
        t->tris[i].prim = q;
    }
    qmc__free(b.a, b.refs);
    b.refs = NULL;
    t->stats.nodes = b.nnodes;
    t->stats.leaves = b.leaves;
    t->stats.empty_leaves = b.empty_leaves;
    t->stats.references = b.nrefs;
    t->stats.depth = b.depth;
    t->stats.max_leaf = b.max_leaf;
    t->stats.sah_cost = b.sah;
    t->stats.bytes = sizeof *t + b.nnodes * sizeof(qmc__bsp_node) +
                     (b.nrefs ? b.nrefs : 1) * sizeof(qmc__bsp_tri);

finish:
    if (o.copy_vertices && ntris > 0) {
        t->verts9 = (float *)qmc__malloc(b.a, 9 * ntris * sizeof(float));
        if (!t->verts9) {
            st = QMC_ERR_OUT_OF_MEMORY;
            goto fail;
        }
        for (size_t i = 0; i < ntris; i++)
            for (int j = 0; j < 3; j++)
                memcpy(t->verts9 + 9 * i + 3 * j,
                       xyz + 3 * (size_t)tri[3 * i + j], 3 * sizeof(float));
        t->xyz = NULL;
        t->tri = NULL;
    }

    memcpy(t->bmin, bx, sizeof t->bmin);
    memcpy(t->bmax, bx + 3, sizeof t->bmax);
    /* A random line through the root box meets a triangle with a
     * probability of twice its area over the box's surface (Cauchy-
     * Crofton): the occluder list keeps those above BIG_SHARE. */
    {
        double sa = box_area(bx);
        for (uint32_t i = 0; i < nbig; i++) {
            if (!(big_area[i] >= BIG_SHARE * sa))
                break;
            qmc__bsp_tri *g = &t->big[t->nbig++];
            for (int j = 0; j < 3; j++)
                memcpy(g->v + 3 * j,
                       xyz + 3 * (size_t)tri[3 * (size_t)big_prim[i] + j],
                       3 * sizeof(float));
            g->prim = big_prim[i];
            for (int r = 0; r < 9; r++)
                t->bigsoa[r][i] = g->v[r];
        }
#if QMC__BSP_X86
        t->avx2 = __builtin_cpu_supports("avx2") != 0;
        t->avx512 = t->avx2 && __builtin_cpu_supports("avx512f") &&
                    __builtin_cpu_supports("avx512vl");
#endif
    }
    qmc_bsp_stats *sp = &t->stats;
    sp->struct_size = sizeof *sp;
    sp->triangles = ntris;
    sp->degenerate = degenerate;
    sp->bytes += t->verts9 ? 9 * ntris * sizeof(float) : 0;
    memcpy(sp->bounds_min, bx, sizeof sp->bounds_min);
    memcpy(sp->bounds_max, bx + 3, sizeof sp->bounds_max);
    *out = t;
    return QMC_OK;

fail:
    qmc__free(&t->alloc, valid);
    qmc__free(&t->alloc, sorttmp);
    qmc__free(&t->alloc, E.e);
    qmc__free(&t->alloc, b.side);
    qmc__free(&t->alloc, b.pbox);
    qmc__free(&t->alloc, b.tmp);
    qmc__free(&t->alloc, b.nodes);
    qmc__free(&t->alloc, b.refs);
    qmc_bsp_destroy(t);
    return st;
}

qmc_status qmc_bsp_stats_get(const qmc_bsp *t, qmc_bsp_stats *st)
{
    if (!t || !st || st->struct_size < sizeof(size_t) * 2 ||
        st->struct_size > sizeof(qmc_bsp_stats))
        return QMC_ERR_INVALID_ARG;
    size_t n = st->struct_size;
    memcpy(st, &t->stats, n);
    st->struct_size = n;
    return QMC_OK;
}
