/*
 * The other structure of the module: an eight-wide bounding volume
 * hierarchy (qmc_bsp_options.structure = QMC_BSP_BVH8). A binary tree is
 * built top-down with the binned surface-area heuristic (the centroids
 * of the triangles' boxes in 32 bins on each axis, as in Wald 2007, "On
 * fast construction of SAH-based bounding volume hierarchies"), then
 * collapsed into nodes of up to eight children by opening, again and
 * again, the child of largest area. Where the best object split leaves
 * two overlapping children, a spatial split is tried too (best_spatial).
 * A node holds its children's boxes, so one ray tests all eight at once.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "bsp/bsp_internal.h"

#define BINS 32
/* Spatial splits may add 1/SPATIAL_BUDGET of the triangles as extra
 * references, and are tried where the two children of the best object
 * split overlap in more than SPATIAL_MIN_SHARE of the root's area. */
#ifndef SPATIAL_BUDGET
#define SPATIAL_BUDGET 4
#endif
#ifndef SPATIAL_MIN_SHARE
#define SPATIAL_MIN_SHARE 1e-3f
#endif
/* Past this depth of the binary tree, nodes are split at the median
 * of their longest axis, so the depth stays below 2 x this. */
#define SAH_DEPTH 40

/* a valid triangle, or a part of one cut by a spatial split, during the
 * build: its box and its index */
typedef struct item {
    float lo[3], hi[3];
    uint32_t prim;
} item;

/* a node of the binary tree: leaf (n > 0: the builder's out[first ..
 * first+n-1]) or inner (n = 0: children left, right) */
typedef struct bnode {
    float lo[3], hi[3];
    uint32_t first, n;
    uint32_t left, right;
} bnode;

typedef struct bvh_builder {
    const qmc__alloc *a;
    const float *xyz;
    const uint32_t *tri;
    item *items;
    item *out;       /* the leaves' items, in leaf order */
    size_t nout;
    size_t refs;     /* items in all lists (a spatial split adds some) */
    size_t cap;      /* most items: out's size */
    bnode *nodes;
    size_t nnodes;
    float spatial_limit; /* least overlap of an object split's children
                          * (half-area) that tries a spatial split */
    qmc_status status;
    float ct, ci;
    unsigned leaf_size;
    unsigned depth; /* of the deepest leaf of the wide tree */
    size_t leaves;
    unsigned max_leaf;
    double sah;
    double inv_root_area;
    qmc__bvh_node *wide; /* growing; copied aligned at the end */
    size_t nwide, cap_wide;
} bvh_builder;

/* The SAH counts a leaf's triangles in pairs: the traversal rules out
 * four at a time (bsp_query.c), but a test that passes the filter costs
 * a triangle each. Pairs gave the best of 1, 2, 3 and 4 over the three
 * meshes of docs/bsp.md (fours: the bunny's bounce rays 10 % faster,
 * the conference room's camera rays 25 % slower). */
#ifndef LEAF_BLOCK
#define LEAF_BLOCK 2u
#endif
static float blocks(uint32_t n)
{
    return (float)((n + LEAF_BLOCK - 1) / LEAF_BLOCK);
}

static float half_area(const float *lo, const float *hi)
{
    float d0 = hi[0] - lo[0], d1 = hi[1] - lo[1], d2 = hi[2] - lo[2];
    return d0 * d1 + d1 * d2 + d2 * d0;
}

static void box_empty(float *lo, float *hi)
{
    for (int k = 0; k < 3; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
}

static void box_grow(float *lo, float *hi, const float *blo, const float *bhi)
{
    for (int k = 0; k < 3; k++) {
        lo[k] = blo[k] < lo[k] ? blo[k] : lo[k];
        hi[k] = bhi[k] > hi[k] ? bhi[k] : hi[k];
    }
}

static float centroid(const item *it, int k)
{
    return 0.5f * (it->lo[k] + it->hi[k]);
}

static int bin_of(float c, float lo, float scale, int nb)
{
    int b = (int)((c - lo) * scale);
    return b < 0 ? 0 : (b >= nb ? nb - 1 : b);
}

/* Bins of a node of n items: BINS, or as many as the items (at least 4)
 * below that. Small nodes are half of all nodes; with 32 bins each, the
 * empty bins' sweeps took as long as the rest of the binning. */
static int bins_for(uint32_t n)
{
    return n < BINS ? (n > 4 ? (int)n : 4) : BINS;
}

/* The SAH sweep over nb bins (nb <= BINS) of one axis: a plane between
 * bins i-1 and i has left[0..i-1] items on its left and right[i..nb-1]
 * on its right, in the bins' boxes. Where its cost (areas times leaf
 * blocks) beats *best, sets *best, *at = i and *overlap, the half-area
 * of the two sides' common box (0 if none). Returns 1 if it did. */
static int sweep(const uint32_t *left, const uint32_t *right,
                 float (*blo)[3], float (*bhi)[3], int nb, float *best,
                 int *at, float *overlap)
{
    float rarea[BINS], rlo[BINS][3], rhi[BINS][3];
    uint32_t rcnt[BINS];
    float lo[3], hi[3];
    box_empty(lo, hi);
    uint32_t c = 0;
    for (int i = nb - 1; i > 0; i--) {
        c += right[i];
        box_grow(lo, hi, blo[i], bhi[i]);
        rcnt[i] = c;
        rarea[i] = c ? half_area(lo, hi) : 0.0f;
        memcpy(rlo[i], lo, sizeof lo);
        memcpy(rhi[i], hi, sizeof hi);
    }
    box_empty(lo, hi);
    c = 0;
    int found = 0;
    for (int i = 1; i < nb; i++) {
        c += left[i - 1];
        box_grow(lo, hi, blo[i - 1], bhi[i - 1]);
        if (c == 0 || rcnt[i] == 0)
            continue;
        float sc = half_area(lo, hi) * blocks(c) + rarea[i] * blocks(rcnt[i]);
        if (!(sc < *best))
            continue;
        *best = sc;
        *at = i;
        found = 1;
        float olo[3], ohi[3];
        int empty = 0;
        for (int j = 0; j < 3; j++) {
            olo[j] = lo[j] > rlo[i][j] ? lo[j] : rlo[i][j];
            ohi[j] = hi[j] < rhi[i][j] ? hi[j] : rhi[i][j];
            empty |= !(olo[j] <= ohi[j]);
        }
        *overlap = empty ? 0.0f : half_area(olo, ohi);
    }
    return found;
}

/* The best binned SAH split of items[first .. first+n-1]: its axis and
 * bin (items of bins below go left), or axis -1 when no split beats a
 * leaf; *cost the split's cost in units of the node's area. */
static int best_split(const bvh_builder *b, const item *v, uint32_t n,
                      const float *clo, const float *chi, float node_area,
                      int *bin, float *cost, float *overlap)
{
    *overlap = 0.0f;
    int best_axis = -1;
    float best = INFINITY;
    const int nb = bins_for(n);
    float scale[3];
    uint32_t cnt[3][BINS];
    float blo[3][BINS][3], bhi[3][BINS][3];
    int use[3];
    for (int k = 0; k < 3; k++) {
        float ext = chi[k] - clo[k];
        use[k] = ext > 0.0f;
        scale[k] = use[k] ? (float)nb / ext : 0.0f;
        for (int i = 0; i < nb; i++) {
            cnt[k][i] = 0;
            box_empty(blo[k][i], bhi[k][i]);
        }
    }
    /* one pass over the items for the three axes */
    for (uint32_t i = 0; i < n; i++) {
        const item *it = &v[i];
        for (int k = 0; k < 3; k++) {
            int j = bin_of(centroid(it, k), clo[k], scale[k], nb);
            cnt[k][j]++;
            box_grow(blo[k][j], bhi[k][j], it->lo, it->hi);
        }
    }
    for (int k = 0; k < 3; k++)
        if (use[k] && sweep(cnt[k], cnt[k], blo[k], bhi[k], nb, &best, bin,
                            overlap))
            best_axis = k;
    *cost = node_area > 0.0f ? b->ct + b->ci * best / node_area : INFINITY;
    return best_axis;
}

/* Items of bin < bin on axis k to the front; returns how many. */
static uint32_t partition_bins(item *items, uint32_t first, uint32_t n, int k,
                               float lo, float scale, int nb, int bin)
{
    uint32_t i = first, j = first + n;
    while (i < j) {
        if (bin_of(centroid(&items[i], k), lo, scale, nb) < bin) {
            i++;
        } else {
            item tmp = items[i];
            items[i] = items[--j];
            items[j] = tmp;
        }
    }
    return i - first;
}

/* The n/2 items of smallest centroid on axis k to the front: a
 * selection with three-way partitions, so that equal centroids (stacked
 * triangles) take one pass. */
static void partition_median(item *items, uint32_t first, uint32_t n, int k)
{
    uint32_t lo = first, hi = first + n, want = first + n / 2;
    while (hi - lo > 1) {
        float p = centroid(&items[lo + (hi - lo) / 2], k);
        uint32_t lt = lo, i = lo, gt = hi;
        while (i < gt) {
            float c = centroid(&items[i], k);
            item tmp = items[i];
            if (c < p) {
                items[i++] = items[lt];
                items[lt++] = tmp;
            } else if (c > p) {
                items[i] = items[--gt];
                items[gt] = tmp;
            } else {
                i++;
            }
        }
        /* [lo, lt) < p, [lt, gt) = p, [gt, hi) > p */
        if (want < lt)
            hi = lt;
        else if (want >= gt)
            lo = gt;
        else
            return;
    }
}

/* The vertices of triangle prim in double, for clipping. */
static void tri_double(const bvh_builder *b, uint32_t prim, double tv[3][3])
{
    for (int j = 0; j < 3; j++)
        for (int c = 0; c < 3; c++)
            tv[j][c] = b->xyz[3 * (size_t)b->tri[3 * (size_t)prim + j] + c];
}

/* Double to float, downwards and upwards. */
static float down_f(double d)
{
    float f = (float)d;
    return (double)f > d ? nextafterf(f, -INFINITY) : f;
}

static float up_f(double d)
{
    float f = (float)d;
    return (double)f < d ? nextafterf(f, INFINITY) : f;
}

/* Polygon P of n vertices cut at x_k = c: the part on x_k <= c into L
 * (*nl vertices), the part on x_k >= c into R (*nr). */
static void poly_cut(const double (*P)[3], int n, int k, double c,
                     double (*L)[3], int *nl, double (*R)[3], int *nr)
{
    int a = 0, r = 0;
    for (int i = 0; i < n; i++) {
        const double *p = P[i], *q = P[i + 1 < n ? i + 1 : 0];
        if (p[k] <= c)
            memcpy(L[a++], p, sizeof(double) * 3);
        if (p[k] >= c)
            memcpy(R[r++], p, sizeof(double) * 3);
        if ((p[k] < c && q[k] > c) || (p[k] > c && q[k] < c)) {
            double t = (c - p[k]) / (q[k] - p[k]);
            for (int j = 0; j < 3; j++)
                L[a][j] = p[j] + t * (q[j] - p[j]);
            L[a][k] = c;
            memcpy(R[r++], L[a++], sizeof(double) * 3);
        }
    }
    *nl = a;
    *nr = r;
}

/* The spatial bins ba .. bb (planes pos) of item it, a part of triangle
 * tv, on axis k: the triangle is cut at the planes one after the other,
 * left to right, and each bin grows by the box of its piece, clamped to
 * the item's box and the bin's slab. One cut a plane, where clipping
 * each piece to its whole box took six; the boxes may be a little
 * larger than the exact parts' (the item's box bounds them on the other
 * axes), which only the cost estimate sees: split_spatial clips
 * exactly. */
static void sweep_bins(double tv[3][3], const item *it, int k,
                       const float *pos, int ba, int bb, float (*blo)[3],
                       float (*bhi)[3])
{
    double buf[3][16][3];
    int n = 3, nl, nr;
    double(*cur)[3] = buf[0], (*piece)[3] = buf[1], (*rest)[3] = buf[2];
    memcpy(cur, tv, sizeof(double) * 9);
    /* the part of the triangle inside the item's slab on axis k */
    poly_cut((const double(*)[3])cur, n, k, it->lo[k], piece, &nl, rest, &nr);
    poly_cut((const double(*)[3])rest, nr, k, it->hi[k], cur, &n, piece, &nl);
    for (int j = ba; j <= bb && n > 0; j++) {
        double c = j < bb && pos[j + 1] < it->hi[k] ? pos[j + 1] : INFINITY;
        if (c < INFINITY) {
            poly_cut((const double(*)[3])cur, n, k, c, piece, &nl, rest, &nr);
            double(*sw)[3] = cur;
            cur = rest;
            rest = sw;
        } else {
            double(*sw)[3] = piece;
            piece = cur;
            cur = sw;
            nl = n;
            nr = 0;
        }
        n = nr;
        if (nl == 0)
            continue;
        double lo[3], hi[3];
        memcpy(lo, piece[0], sizeof lo);
        memcpy(hi, piece[0], sizeof hi);
        for (int i = 1; i < nl; i++)
            for (int m = 0; m < 3; m++) {
                lo[m] = piece[i][m] < lo[m] ? piece[i][m] : lo[m];
                hi[m] = piece[i][m] > hi[m] ? piece[i][m] : hi[m];
            }
        float part[6];
        int empty = 0;
        for (int m = 0; m < 3; m++) {
            float l = down_f(lo[m]), h = up_f(hi[m]);
            float bl = it->lo[m], bh = it->hi[m];
            if (m == k) {
                bl = pos[j] > bl ? pos[j] : bl;
                bh = pos[j + 1] < bh ? pos[j + 1] : bh;
            }
            part[m] = l < bl ? bl : l;
            part[3 + m] = h > bh ? bh : h;
            empty |= !(part[m] <= part[3 + m]);
        }
        if (!empty)
            box_grow(blo[j], bhi[j], part, part + 3);
    }
}

/* The best spatial split of v[0 .. n-1] (Stich, Friedrich & Dietrich
 * 2009, "Spatial splits in bounding volume hierarchies"): planes at SBINS
 * equal steps across the node's box; each item is clipped to the slabs it
 * spans, so a triangle across a plane counts on both sides with the boxes
 * of its two parts. Returns the axis (-1: none) and sets *plane and
 * *cost (as in best_split). */
#define SBINS 16
static int best_spatial(const bvh_builder *b, const item *v, uint32_t n,
                        const float *nlo, const float *nhi, float node_area,
                        float *plane, float *cost)
{
    int best_axis = -1;
    float best = INFINITY;
    for (int k = 0; k < 3; k++) {
        float ext = nhi[k] - nlo[k];
        if (!(ext > 0.0f))
            continue;
        float pos[SBINS + 1];
        for (int j = 0; j <= SBINS; j++)
            pos[j] = nlo[k] + ext * (float)j / (float)SBINS;
        pos[SBINS] = nhi[k];
        float scale = (float)SBINS / ext;
        uint32_t enter[SBINS] = {0}, leave[SBINS] = {0};
        float blo[SBINS][3], bhi[SBINS][3];
        for (int j = 0; j < SBINS; j++)
            box_empty(blo[j], bhi[j]);
        for (uint32_t i = 0; i < n; i++) {
            const item *it = &v[i];
            int ba = (int)((it->lo[k] - nlo[k]) * scale);
            int bb = (int)((it->hi[k] - nlo[k]) * scale);
            ba = ba < 0 ? 0 : (ba >= SBINS ? SBINS - 1 : ba);
            bb = bb < ba ? ba : (bb >= SBINS ? SBINS - 1 : bb);
            enter[ba]++;
            leave[bb]++;
            if (ba == bb) {
                box_grow(blo[ba], bhi[ba], it->lo, it->hi);
                continue;
            }
            double tv[3][3];
            tri_double(b, it->prim, tv);
            sweep_bins(tv, it, k, pos, ba, bb, blo, bhi);
        }
        int at;
        float overlap;
        if (sweep(enter, leave, blo, bhi, SBINS, &best, &at, &overlap)) {
            best_axis = k;
            *plane = pos[at];
        }
    }
    *cost = node_area > 0.0f ? b->ct + b->ci * best / node_area : INFINITY;
    return best_axis;
}

/* Items of v split at the plane x_k = p into a new array: those left of
 * it first (*nl of them), then those right of it; an item across it goes
 * to both sides, each with the box of its part there. NULL when out of
 * memory. */
static item *split_spatial(bvh_builder *b, const item *v, uint32_t n, int k,
                           float p, uint32_t *nl, uint32_t *nr)
{
    uint32_t cl = 0, cr = 0;
    for (uint32_t i = 0; i < n; i++) {
        cl += v[i].lo[k] < p || (v[i].lo[k] == p && v[i].hi[k] == p);
        cr += v[i].hi[k] > p;
    }
    item *w = (item *)qmc__malloc(b->a, (size_t)(cl + cr) * sizeof *w);
    if (!w)
        return NULL;
    uint32_t l = 0, r = cl;
    for (uint32_t i = 0; i < n; i++) {
        const item *it = &v[i];
        int left = it->lo[k] < p || (it->lo[k] == p && it->hi[k] == p);
        int right = it->hi[k] > p;
        if (left && right) {
            double tv[3][3];
            tri_double(b, it->prim, tv);
            float box[6], part[6];
            memcpy(box, it->lo, sizeof it->lo);
            memcpy(box + 3, it->hi, sizeof it->hi);
            box[3 + k] = p;
            left = qmc__bsp_clip_bounds(tv, box, part);
            if (left) {
                w[l] = *it;
                memcpy(w[l].lo, part, sizeof w[l].lo);
                memcpy(w[l].hi, part + 3, sizeof w[l].hi);
                l++;
            }
            box[3 + k] = it->hi[k];
            box[k] = p;
            right = qmc__bsp_clip_bounds(tv, box, part);
            if (right || !left) { /* the clip lost it: keep its box */
                w[r] = *it;
                if (right) {
                    memcpy(w[r].lo, part, sizeof w[r].lo);
                    memcpy(w[r].hi, part + 3, sizeof w[r].hi);
                }
                r++;
            }
        } else if (left) {
            w[l++] = *it;
        } else {
            w[r++] = *it;
        }
    }
    /* parts the clip lost leave holes at the end of the left side */
    if (l < cl) {
        memmove(w + l, w + cl, (size_t)(r - cl) * sizeof *w);
        r -= cl - l;
    }
    *nl = l;
    *nr = r - l;
    return w;
}

/* A leaf of v[0 .. n-1] at node id: its items go to the output. */
static void make_leaf(bvh_builder *b, bnode *nd, const item *v, uint32_t n)
{
    nd->first = (uint32_t)b->nout;
    nd->n = n;
    memcpy(b->out + b->nout, v, (size_t)n * sizeof *v);
    b->nout += n;
}

static int longest_axis(const float *lo, const float *hi)
{
    int axis = 0;
    for (int k = 1; k < 3; k++)
        if (hi[k] - lo[k] > hi[axis] - lo[axis])
            axis = k;
    return axis;
}

/* Build the binary subtree of v[0 .. n-1] into node id. */
static void build_binary(bvh_builder *b, uint32_t id, item *v, uint32_t n,
                         unsigned depth)
{
    if (b->status != QMC_OK)
        return;
    bnode *nd = &b->nodes[id];
    float clo[3], chi[3], lo[3], hi[3];
    box_empty(lo, hi);
    box_empty(clo, chi);
    for (uint32_t i = 0; i < n; i++) {
        const item *it = &v[i];
        box_grow(lo, hi, it->lo, it->hi);
        float c[3] = {centroid(it, 0), centroid(it, 1), centroid(it, 2)};
        box_grow(clo, chi, c, c);
    }
    memcpy(nd->lo, lo, sizeof lo);
    memcpy(nd->hi, hi, sizeof hi);
    if (n <= b->leaf_size || n == 1) {
        make_leaf(b, nd, v, n);
        return;
    }
    uint32_t nleft = 0, nright = 0;
    item *w = NULL; /* the children's items, when split spatially */
    int axis = longest_axis(clo, chi);
    if (depth >= SAH_DEPTH || !(chi[axis] - clo[axis] > 0.0f)) {
        /* all centroids in one point (identical or stacked triangles),
         * or deep enough: halve by count */
        if (n <= QMC__BVH_MAX_LEAF && !(chi[axis] - clo[axis] > 0.0f)) {
            make_leaf(b, nd, v, n);
            return;
        }
        partition_median(v, 0, n, axis);
        nleft = n / 2;
    } else {
        int bin = 0;
        float cost, scost = INFINITY, plane = 0.0f, overlap;
        float area = half_area(lo, hi);
        axis = best_split(b, v, n, clo, chi, area, &bin, &cost, &overlap);
        int saxis = -1;
        /* spatial splits where the object split's children overlap
         * (Stich et al.'s alpha criterion), while the budget lasts */
        if (overlap > b->spatial_limit && b->refs + n / 4 + 1 <= b->cap)
            saxis = best_spatial(b, v, n, lo, hi, area, &plane, &scost);
        if (saxis >= 0 && scost < cost) {
            if (n <= QMC__BVH_MAX_LEAF && scost >= b->ci * blocks(n)) {
                make_leaf(b, nd, v, n);
                return;
            }
            w = split_spatial(b, v, n, saxis, plane, &nleft, &nright);
            if (!w) {
                b->status = QMC_ERR_OUT_OF_MEMORY;
                return;
            }
            if (nleft == 0 || nright == 0 ||
                b->refs + nleft + nright - n > b->cap) {
                qmc__free(b->a, w); /* no use, or no room: split by objects */
                w = NULL;
            }
        }
        if (w) {
            b->refs += nleft + nright - n;
        } else if (axis >= 0 && n <= QMC__BVH_MAX_LEAF &&
                   cost >= b->ci * blocks(n)) {
            make_leaf(b, nd, v, n); /* a leaf is cheaper */
            return;
        } else if (axis < 0) {
            if (n <= QMC__BVH_MAX_LEAF) {
                make_leaf(b, nd, v, n);
                return;
            }
            axis = longest_axis(clo, chi);
            partition_median(v, 0, n, axis);
            nleft = n / 2;
        } else {
            const int nb = bins_for(n);
            float scale = (float)nb / (chi[axis] - clo[axis]);
            nleft = partition_bins(v, 0, n, axis, clo[axis], scale, nb, bin);
            if (nleft == 0 || nleft == n) { /* rounding at a bin edge */
                partition_median(v, 0, n, axis);
                nleft = n / 2;
            }
        }
    }
    if (!w)
        nright = n - nleft;
    uint32_t l = (uint32_t)b->nnodes, r = l + 1;
    b->nnodes += 2;
    nd->n = 0;
    nd->left = l;
    nd->right = r;
    item *base = w ? w : v;
    build_binary(b, l, base, nleft, depth + 1);
    build_binary(b, r, base + nleft, nright, depth + 1);
    qmc__free(b->a, w);
}

/* The wide node of binary node id, and its subtree after it; returns
 * its index. Boxes are stored as they are: the traversal widens its
 * decisions itself (bsp_query.c). */
static uint32_t collapse(bvh_builder *b, uint32_t id, unsigned depth)
{
    uint32_t kids[8], nk = 2;
    kids[0] = b->nodes[id].left;
    kids[1] = b->nodes[id].right;
    while (nk < 8) {
        int open = -1;
        float best = -1.0f;
        for (uint32_t i = 0; i < nk; i++) {
            const bnode *c = &b->nodes[kids[i]];
            float a = half_area(c->lo, c->hi);
            if (c->n == 0 && a > best) {
                best = a;
                open = (int)i;
            }
        }
        if (open < 0)
            break;
        const bnode *c = &b->nodes[kids[open]];
        kids[open] = c->left;
        kids[nk++] = c->right;
    }
    if (b->status != QMC_OK)
        return 0;
    if (b->nwide == b->cap_wide) {
        size_t cap = b->cap_wide ? 2 * b->cap_wide : 256;
        qmc__bvh_node *g = (qmc__bvh_node *)qmc__malloc(b->a, cap * sizeof *g);
        if (!g) {
            b->status = QMC_ERR_OUT_OF_MEMORY;
            return 0;
        }
        if (b->nwide)
            memcpy(g, b->wide, b->nwide * sizeof *g);
        qmc__free(b->a, b->wide);
        b->wide = g;
        b->cap_wide = cap;
    }
    uint32_t w = (uint32_t)b->nwide++;
    qmc__bvh_node *nd = &b->wide[w];
    b->sah += b->ct * half_area(b->nodes[id].lo, b->nodes[id].hi) *
              b->inv_root_area;
    if (depth > b->depth)
        b->depth = depth;
    for (uint32_t i = 0; i < 8; i++) {
        if (i >= nk) {
            for (int k = 0; k < 3; k++) {
                nd->lo[k][i] = INFINITY;
                nd->hi[k][i] = -INFINITY;
            }
            nd->child[i] = 0;
            nd->count[i] = 0;
            continue;
        }
        const bnode *c = &b->nodes[kids[i]];
        for (int k = 0; k < 3; k++) {
            nd->lo[k][i] = c->lo[k];
            nd->hi[k][i] = c->hi[k];
        }
        if (c->n > 0) {
            nd->child[i] = c->first;
            nd->count[i] = c->n;
            b->leaves++;
            if (c->n > b->max_leaf)
                b->max_leaf = c->n;
            b->sah += b->ci * (double)blocks(c->n) * half_area(c->lo, c->hi) *
                      b->inv_root_area;
        } else {
            nd->count[i] = 0;
        }
    }
    for (uint32_t i = 0; i < nk; i++) {
        const bnode *c = &b->nodes[kids[i]];
        if (c->n == 0) {
            uint32_t sub = collapse(b, kids[i], depth + 1);
            b->wide[w].child[i] = sub;
        }
    }
    return w;
}

/* A root node of empty lanes but lane 0, which gets the box lo, hi and
 * the leaf of n items from 0 (n = 0: no lane is used). */
static void root_of_one_leaf(qmc__bvh_node *nd, const float *lo,
                             const float *hi, uint32_t n)
{
    for (uint32_t i = 0; i < 8; i++) {
        for (int k = 0; k < 3; k++) {
            nd->lo[k][i] = i || !n ? INFINITY : lo[k];
            nd->hi[k][i] = i || !n ? -INFINITY : hi[k];
        }
        nd->child[i] = 0;
        nd->count[i] = i ? 0 : n;
    }
}

qmc_status qmc__bvh_build(qmc_bsp *t, const qmc_bsp_options *o,
                          const uint8_t *valid, size_t nvalid)
{
    const float *xyz = t->xyz;
    const uint32_t *tri = t->tri;
    bvh_builder b;
    memset(&b, 0, sizeof b);
    b.a = &t->alloc;
    b.xyz = xyz;
    b.tri = tri;
    b.ct = o->cost_traversal;
    b.ci = o->cost_intersect;
    b.leaf_size = o->leaf_size < QMC__BVH_MAX_LEAF ? o->leaf_size
                                                   : QMC__BVH_MAX_LEAF;
    b.status = QMC_OK;
    /* spatial splits may add a quarter to the references */
    b.cap = nvalid + nvalid / SPATIAL_BUDGET;
    b.refs = nvalid;
    const size_t n = b.cap ? b.cap : 1;
    b.items = (item *)qmc__malloc(b.a, (nvalid ? nvalid : 1) * sizeof *b.items);
    b.out = (item *)qmc__malloc(b.a, n * sizeof *b.out);
    b.nodes = (bnode *)qmc__malloc(b.a, 2 * n * sizeof *b.nodes);
    if (!b.items || !b.out || !b.nodes) {
        b.status = QMC_ERR_OUT_OF_MEMORY;
        goto done;
    }
    size_t m = 0;
    float lo[3], hi[3];
    box_empty(lo, hi);
    for (size_t i = 0; i < t->ntris; i++) {
        if (!valid[i])
            continue;
        item *it = &b.items[m++];
        it->prim = (uint32_t)i;
        box_empty(it->lo, it->hi);
        for (int j = 0; j < 3; j++) {
            const float *v = xyz + 3 * (size_t)tri[3 * i + j];
            box_grow(it->lo, it->hi, v, v);
        }
        box_grow(lo, hi, it->lo, it->hi);
    }
    {
        float ra = half_area(lo, hi);
        b.inv_root_area = ra > 0.0f ? 1.0 / ra : 0.0;
        b.spatial_limit = ra * SPATIAL_MIN_SHARE;
    }
    b.nnodes = 1;
    if (nvalid > 0)
        build_binary(&b, 0, b.items, (uint32_t)nvalid, 0);
    if (b.status != QMC_OK)
        goto done;
    if (nvalid > 0 && b.nodes[0].n == 0)
        collapse(&b, 0, 0);
    if (b.status != QMC_OK)
        goto done;

    /* the wide nodes, aligned to cache lines */
    size_t nwide = b.nwide ? b.nwide : 1;
    t->bvh_mem = qmc__malloc(b.a, nwide * sizeof(qmc__bvh_node) + 63);
    t->tris = (qmc__bsp_tri *)qmc__malloc(
        b.a, (b.nout ? b.nout : 1) * sizeof(qmc__bsp_tri));
    if (!t->bvh_mem || !t->tris) {
        b.status = QMC_ERR_OUT_OF_MEMORY;
        goto done;
    }
    t->bvh = (qmc__bvh_node *)(void *)(((uintptr_t)t->bvh_mem + 63) &
                                       ~(uintptr_t)63);
    if (b.nwide) {
        memcpy(t->bvh, b.wide, b.nwide * sizeof *b.wide);
    } else { /* no triangle, or all in one leaf */
        root_of_one_leaf(t->bvh, b.nodes[0].lo, b.nodes[0].hi,
                         nvalid ? b.nodes[0].n : 0);
        if (nvalid) {
            b.leaves = 1;
            b.max_leaf = b.nodes[0].n;
            b.sah = b.ci * (double)blocks(b.nodes[0].n);
        }
    }
    t->nbvh = nwide;
    for (size_t i = 0; i < b.nout; i++) {
        uint32_t q = b.out[i].prim;
        for (int j = 0; j < 3; j++)
            memcpy(t->tris[i].v + 3 * j, xyz + 3 * (size_t)tri[3 * (size_t)q + j],
                   3 * sizeof(float));
        t->tris[i].prim = q;
    }
    qmc_bsp_stats *sp = &t->stats;
    sp->nodes = nwide + b.leaves;
    sp->leaves = b.leaves;
    sp->empty_leaves = 0;
    sp->references = b.nout;
    sp->depth = nvalid ? b.depth + 1 : 0;
    sp->max_leaf = b.max_leaf;
    sp->sah_cost = b.sah;
    sp->bytes = sizeof *t + nwide * sizeof(qmc__bvh_node) + 63 +
                (b.nout ? b.nout : 1) * sizeof(qmc__bsp_tri);
done:
    qmc__free(b.a, b.items);
    qmc__free(b.a, b.out);
    qmc__free(b.a, b.nodes);
    qmc__free(b.a, b.wide);
    return b.status;
}
