/*
 * The other structure of the module: an eight-wide bounding volume
 * hierarchy (qmc_bsp_options.structure = QMC_BSP_BVH8). A binary tree is
 * built top-down with the binned surface-area heuristic (the centroids
 * of the triangles' boxes in 32 bins on each axis, as in Wald 2007, "On
 * fast construction of SAH-based bounding volume hierarchies"), then
 * collapsed into nodes of up to eight children by opening, again and
 * again, the child of largest area. A node holds its children's boxes,
 * so one ray tests all eight at once.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "bsp/bsp_internal.h"

#define BINS 32
/* Past this depth of the binary tree, nodes are split at the median
 * of their longest axis, so the depth stays below 2 x this. */
#define SAH_DEPTH 40

/* a valid triangle during the build: its box and its index */
typedef struct item {
    float lo[3], hi[3];
    uint32_t prim;
} item;

/* a node of the binary tree: leaf (n > 0: items first .. first+n-1)
 * or inner (n = 0: children left, right) */
typedef struct bnode {
    float lo[3], hi[3];
    uint32_t first, n;
    uint32_t left, right;
} bnode;

typedef struct bvh_builder {
    const qmc__alloc *a;
    item *items;
    bnode *nodes;
    size_t nnodes;
    float ct, ci;
    unsigned leaf_size;
    unsigned depth; /* of the deepest leaf of the wide tree */
    size_t leaves;
    unsigned max_leaf;
    double sah;
    double inv_root_area;
    qmc__bvh_node *wide;
    size_t nwide;
} bvh_builder;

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

static int bin_of(float c, float lo, float scale)
{
    int b = (int)((c - lo) * scale);
    return b < 0 ? 0 : (b >= BINS ? BINS - 1 : b);
}

/* The best binned SAH split of items[first .. first+n-1]: its axis and
 * bin (items of bins below go left), or axis -1 when no split beats a
 * leaf; *cost the split's cost in units of the node's area. */
static int best_split(const bvh_builder *b, uint32_t first, uint32_t n,
                      const float *clo, const float *chi, float node_area,
                      int *bin, float *cost)
{
    int best_axis = -1;
    float best = INFINITY;
    for (int k = 0; k < 3; k++) {
        float ext = chi[k] - clo[k];
        if (!(ext > 0.0f))
            continue;
        float scale = (float)BINS / ext;
        uint32_t cnt[BINS] = {0};
        float blo[BINS][3], bhi[BINS][3];
        for (int i = 0; i < BINS; i++)
            box_empty(blo[i], bhi[i]);
        for (uint32_t i = first; i < first + n; i++) {
            const item *it = &b->items[i];
            int j = bin_of(centroid(it, k), clo[k], scale);
            cnt[j]++;
            box_grow(blo[j], bhi[j], it->lo, it->hi);
        }
        /* areas and counts of the right sides, then sweep from the left */
        float rarea[BINS];
        uint32_t rcnt[BINS];
        float lo[3], hi[3];
        box_empty(lo, hi);
        uint32_t c = 0;
        for (int i = BINS - 1; i > 0; i--) {
            c += cnt[i];
            box_grow(lo, hi, blo[i], bhi[i]);
            rcnt[i] = c;
            rarea[i] = c ? half_area(lo, hi) : 0.0f;
        }
        box_empty(lo, hi);
        c = 0;
        for (int i = 1; i < BINS; i++) {
            c += cnt[i - 1];
            box_grow(lo, hi, blo[i - 1], bhi[i - 1]);
            if (c == 0 || rcnt[i] == 0)
                continue;
            float s = half_area(lo, hi) * (float)c + rarea[i] * (float)rcnt[i];
            if (s < best) {
                best = s;
                best_axis = k;
                *bin = i;
            }
        }
    }
    *cost = node_area > 0.0f ? b->ct + b->ci * best / node_area : INFINITY;
    return best_axis;
}

/* Items of bin < bin on axis k to the front; returns how many. */
static uint32_t partition_bins(item *items, uint32_t first, uint32_t n, int k,
                               float lo, float scale, int bin)
{
    uint32_t i = first, j = first + n;
    while (i < j) {
        if (bin_of(centroid(&items[i], k), lo, scale) < bin) {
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

/* Build the binary subtree of items[first .. first+n-1] into node id. */
static void build_binary(bvh_builder *b, uint32_t id, uint32_t first,
                         uint32_t n, unsigned depth)
{
    bnode *nd = &b->nodes[id];
    float clo[3], chi[3];
    box_empty(nd->lo, nd->hi);
    box_empty(clo, chi);
    for (uint32_t i = first; i < first + n; i++) {
        const item *it = &b->items[i];
        box_grow(nd->lo, nd->hi, it->lo, it->hi);
        float c[3] = {centroid(it, 0), centroid(it, 1), centroid(it, 2)};
        box_grow(clo, chi, c, c);
    }
    nd->first = first;
    nd->n = n;
    if (n <= b->leaf_size || n == 1)
        return;
    uint32_t nleft;
    int axis = 0;
    for (int k = 1; k < 3; k++)
        if (chi[k] - clo[k] > chi[axis] - clo[axis])
            axis = k;
    if (depth >= SAH_DEPTH || !(chi[axis] - clo[axis] > 0.0f)) {
        /* all centroids in one point (identical or stacked triangles),
         * or deep enough: halve by count */
        if (n <= QMC__BVH_MAX_LEAF && !(chi[axis] - clo[axis] > 0.0f))
            return;
        partition_median(b->items, first, n, axis);
        nleft = n / 2;
    } else {
        int bin = 0;
        float cost;
        float area = half_area(nd->lo, nd->hi);
        axis = best_split(b, first, n, clo, chi, area, &bin, &cost);
        if (axis >= 0 && n <= QMC__BVH_MAX_LEAF && cost >= b->ci * (float)n)
            return; /* a leaf is cheaper */
        if (axis < 0) {
            if (n <= QMC__BVH_MAX_LEAF)
                return;
            axis = 0;
            for (int k = 1; k < 3; k++)
                if (chi[k] - clo[k] > chi[axis] - clo[axis])
                    axis = k;
            partition_median(b->items, first, n, axis);
            nleft = n / 2;
        } else {
            float scale = (float)BINS / (chi[axis] - clo[axis]);
            nleft = partition_bins(b->items, first, n, axis, clo[axis], scale,
                                   bin);
            if (nleft == 0 || nleft == n) { /* rounding at a bin edge */
                partition_median(b->items, first, n, axis);
                nleft = n / 2;
            }
        }
    }
    uint32_t l = (uint32_t)b->nnodes, r = l + 1;
    b->nnodes += 2;
    nd->n = 0;
    nd->left = l;
    nd->right = r;
    build_binary(b, l, first, nleft, depth + 1);
    build_binary(b, r, first + nleft, n - nleft, depth + 1);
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
            b->sah += b->ci * (double)c->n * half_area(c->lo, c->hi) *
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

qmc_status qmc__bvh_build(qmc_bsp *t, const qmc_bsp_options *o,
                          const uint8_t *valid, size_t nvalid)
{
    const float *xyz = t->xyz;
    const uint32_t *tri = t->tri;
    bvh_builder b;
    memset(&b, 0, sizeof b);
    b.a = &t->alloc;
    b.ct = o->cost_traversal;
    b.ci = o->cost_intersect;
    b.leaf_size = o->leaf_size < QMC__BVH_MAX_LEAF ? o->leaf_size
                                                   : QMC__BVH_MAX_LEAF;
    qmc_status st = QMC_OK;
    size_t n = nvalid ? nvalid : 1;
    b.items = (item *)qmc__malloc(b.a, n * sizeof *b.items);
    b.nodes = (bnode *)qmc__malloc(b.a, 2 * n * sizeof *b.nodes);
    /* a wide node has at least two children, or is the root */
    t->bvh_mem = qmc__malloc(b.a, n * sizeof *b.wide + 63);
    t->tris = (qmc__bsp_tri *)qmc__malloc(b.a, n * sizeof(qmc__bsp_tri));
    if (!b.items || !b.nodes || !t->bvh_mem || !t->tris) {
        st = QMC_ERR_OUT_OF_MEMORY;
        goto done;
    }
    b.wide = (qmc__bvh_node *)(void *)(((uintptr_t)t->bvh_mem + 63) &
                                       ~(uintptr_t)63);
    size_t m = 0;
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
    }
    b.nnodes = 1;
    if (nvalid > 0) {
        build_binary(&b, 0, 0, (uint32_t)nvalid, 0);
        float ra = half_area(b.nodes[0].lo, b.nodes[0].hi);
        b.inv_root_area = ra > 0.0f ? 1.0 / ra : 0.0;
    }
    if (nvalid > 0 && b.nodes[0].n > 0) {
        /* one leaf: a root whose only child it is */
        qmc__bvh_node *nd = &b.wide[b.nwide++];
        for (uint32_t i = 0; i < 8; i++) {
            for (int k = 0; k < 3; k++) {
                nd->lo[k][i] = i ? INFINITY : b.nodes[0].lo[k];
                nd->hi[k][i] = i ? -INFINITY : b.nodes[0].hi[k];
            }
            nd->child[i] = 0;
            nd->count[i] = i ? 0 : b.nodes[0].n;
        }
        b.leaves = 1;
        b.max_leaf = b.nodes[0].n;
        b.sah = b.ci * (double)b.nodes[0].n;
    } else if (nvalid > 0) {
        collapse(&b, 0, 0);
    } else {
        /* no triangle: a root of empty lanes */
        qmc__bvh_node *nd = &b.wide[b.nwide++];
        for (uint32_t i = 0; i < 8; i++) {
            for (int k = 0; k < 3; k++) {
                nd->lo[k][i] = INFINITY;
                nd->hi[k][i] = -INFINITY;
            }
            nd->child[i] = 0;
            nd->count[i] = 0;
        }
    }
    /* keep only the wide nodes used */
    {
        size_t bytes = (b.nwide ? b.nwide : 1) * sizeof *b.wide;
        void *mem = qmc__malloc(b.a, bytes + 63);
        if (!mem) {
            st = QMC_ERR_OUT_OF_MEMORY;
            goto done;
        }
        qmc__bvh_node *w = (qmc__bvh_node *)(void *)(((uintptr_t)mem + 63) &
                                                     ~(uintptr_t)63);
        if (b.nwide)
            memcpy(w, b.wide, b.nwide * sizeof *b.wide);
        qmc__free(b.a, t->bvh_mem);
        t->bvh_mem = mem;
        b.wide = w;
    }
    for (size_t i = 0; i < nvalid; i++) {
        uint32_t q = b.items[i].prim;
        for (int j = 0; j < 3; j++)
            memcpy(t->tris[i].v + 3 * j, xyz + 3 * (size_t)tri[3 * (size_t)q + j],
                   3 * sizeof(float));
        t->tris[i].prim = q;
    }
    t->bvh = b.wide;
    t->nbvh = b.nwide;
    qmc_bsp_stats *sp = &t->stats;
    sp->nodes = b.nwide + b.leaves;
    sp->leaves = b.leaves;
    sp->empty_leaves = 0;
    sp->references = nvalid;
    sp->depth = nvalid ? b.depth + 1 : 0;
    sp->max_leaf = b.max_leaf;
    sp->sah_cost = b.sah;
    sp->bytes = sizeof *t + (b.nwide ? b.nwide : 1) * sizeof *b.wide + 63 +
                n * sizeof(qmc__bsp_tri);
done:
    qmc__free(b.a, b.items);
    qmc__free(b.a, b.nodes);
    return st;
}
