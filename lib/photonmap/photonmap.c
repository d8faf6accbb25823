/*
 * Photon map: storage, balancing into a left-balanced heap-order kd-tree,
 * ball and k-nearest queries.
 *
 * SPDX-License-Identifier: MIT
 */
#include "photonmap/pm_internal.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

#define PM_MAX_COUNT ((size_t)UINT32_MAX)

/* Deepest tree: 2^32 - 1 photons give 32 levels; the traversal stacks hold
 * one entry per level. */
#define PM_STACK 64

void qmc_photonmap_options_default(qmc_photonmap_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->mode = QMC_PHOTONMAP_COMPACT;
    opt->initial_capacity = 0;
    opt->allocator = NULL;
}

size_t qmc_photonmap_max_count(void) { return PM_MAX_COUNT; }

/* An array of n elements, not zeroed (every use writes before it reads);
 * NULL on overflow or failure. */
static void *pm_array(const qmc__alloc *a, size_t n, size_t size)
{
    if (n == 0 || size > SIZE_MAX / n)
        return NULL;
    return qmc__malloc(a, n * size);
}

/* The node array is placed so that node 1 starts a 64-byte line: then the
 * two children 2i+1, 2i+2 of any node share a line, its four
 * grandchildren 4i+3 .. 4i+6 fill one line, and every run of nodes that a
 * search reads at one depth of a subtree starts on a line once it is four
 * nodes wide. 64 spare bytes make room for the shift. */
#define PM_LINE 64

static qmc__pm_node *pm_align_nodes(void *mem)
{
    uintptr_t a = (uintptr_t)mem + sizeof(qmc__pm_node);
    size_t shift = (size_t)((PM_LINE - a % PM_LINE) % PM_LINE);
    return (qmc__pm_node *)(void *)((char *)mem + shift);
}

qmc_status qmc__pm_grow(qmc_photonmap *m, size_t capacity)
{
    if (capacity <= m->capacity)
        return QMC_OK;
    if (capacity > PM_MAX_COUNT)
        return QMC_ERR_RANGE;
    if (capacity > SIZE_MAX / sizeof(qmc__pm_node) - PM_LINE)
        return QMC_ERR_OUT_OF_MEMORY; /* 32-bit size_t */
    void *mem = pm_array(&m->alloc, capacity + PM_LINE / sizeof(qmc__pm_node),
                         sizeof(qmc__pm_node));
    if (!mem)
        return QMC_ERR_OUT_OF_MEMORY;
    qmc__pm_node *nodes = pm_align_nodes(mem);
    uint32_t *rgbe = NULL;
    qmc__pm_full *full = NULL;
    if (m->mode == QMC_PHOTONMAP_COMPACT)
        rgbe = pm_array(&m->alloc, capacity, sizeof *rgbe);
    else
        full = pm_array(&m->alloc, capacity, sizeof *full);
    if (!rgbe && !full) {
        qmc__free(&m->alloc, mem);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    if (m->count) {
        memcpy(nodes, m->nodes, m->count * sizeof *nodes);
        if (rgbe)
            memcpy(rgbe, m->rgbe, m->count * sizeof *rgbe);
        else
            memcpy(full, m->full, m->count * sizeof *full);
    }
    qmc__free(&m->alloc, m->nodes_mem);
    qmc__free(&m->alloc, m->rgbe);
    qmc__free(&m->alloc, m->full);
    m->nodes_mem = mem;
    m->nodes = nodes;
    m->rgbe = rgbe;
    m->full = full;
    m->capacity = capacity;
    return QMC_OK;
}

qmc_status qmc_photonmap_create(qmc_photonmap **out,
                                const qmc_photonmap_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    qmc_status st = qmc__options_copy(&o, sizeof o, opt);
    if (st != QMC_OK)
        return st;
    if (o.mode != QMC_PHOTONMAP_COMPACT && o.mode != QMC_PHOTONMAP_FULL)
        return QMC_ERR_INVALID_ARG;
    if (o.initial_capacity > PM_MAX_COUNT)
        return QMC_ERR_RANGE;
    qmc__alloc a;
    st = qmc__alloc_init(&a, o.allocator);
    if (st != QMC_OK)
        return st;
    qmc_photonmap *m = qmc__calloc(&a, 1, sizeof *m);
    if (!m)
        return QMC_ERR_OUT_OF_MEMORY;
    m->alloc = a;
    m->mode = o.mode;
    m->balanced = 1; /* an empty map is a valid (empty) tree */
    if (o.initial_capacity) {
        st = qmc__pm_grow(m, o.initial_capacity);
        if (st != QMC_OK) {
            qmc_photonmap_destroy(m);
            return st;
        }
    }
    *out = m;
    return QMC_OK;
}

void qmc_photonmap_destroy(qmc_photonmap *m)
{
    if (!m)
        return;
    qmc__alloc a = m->alloc;
    qmc__free(&a, m->nodes_mem);
    qmc__free(&a, m->rgbe);
    qmc__free(&a, m->full);
    qmc__free(&a, m);
}

qmc_status qmc_photonmap_reserve(qmc_photonmap *m, size_t count)
{
    if (!m)
        return QMC_ERR_INVALID_ARG;
    return qmc__pm_grow(m, count);
}

static int nonneg_finite3(const float v[3])
{
    return qmc__pm_finite3(v) && v[0] >= 0.0f && v[1] >= 0.0f &&
           v[2] >= 0.0f;
}

static void bounds_add(qmc_photonmap *m, const float p[3])
{
    if (m->count == 0) {
        for (int a = 0; a < 3; a++)
            m->lo[a] = m->hi[a] = p[a];
        return;
    }
    for (int a = 0; a < 3; a++) {
        if (p[a] < m->lo[a])
            m->lo[a] = p[a];
        if (p[a] > m->hi[a])
            m->hi[a] = p[a];
    }
}

void qmc__pm_update_bounds(qmc_photonmap *m)
{
    size_t n = m->count;
    m->count = 0;
    for (size_t i = 0; i < n; i++) {
        bounds_add(m, m->nodes[i].pos);
        m->count = i + 1;
    }
}

qmc_status qmc_photonmap_store_photon(qmc_photonmap *m, const qmc_photon *p)
{
    if (!m || !p)
        return QMC_ERR_INVALID_ARG;
    if (!qmc__pm_finite3(p->pos) || !qmc__pm_finite3(p->dir) ||
        !nonneg_finite3(p->power))
        return QMC_ERR_INVALID_ARG;
    if (p->dir[0] == 0.0f && p->dir[1] == 0.0f && p->dir[2] == 0.0f)
        return QMC_ERR_INVALID_ARG;
    uint32_t rgbe = 0, meta = 0;
    if (m->mode == QMC_PHOTONMAP_COMPACT) {
        if (p->flags & ~QMC_PHOTON_COMPACT_FLAGS)
            return QMC_ERR_INVALID_ARG;
        if (!qmc__rgbe_encode(p->power, &rgbe))
            return QMC_ERR_RANGE;
        meta = p->flags << QMC__PM_FLAGS_SHIFT |
               qmc__oct_encode(p->dir) << QMC__PM_DIR_SHIFT;
    }
    if (m->count == m->capacity) {
        if (m->count == PM_MAX_COUNT)
            return QMC_ERR_RANGE;
        size_t cap = m->capacity < 64 ? 64 : m->capacity * 2;
        if (cap > PM_MAX_COUNT || cap < m->capacity)
            cap = PM_MAX_COUNT;
        qmc_status st = qmc__pm_grow(m, cap);
        if (st != QMC_OK)
            return st;
    }
    size_t i = m->count;
    qmc__pm_node *nd = &m->nodes[i];
    memcpy(nd->pos, p->pos, sizeof nd->pos);
    nd->meta = meta;
    if (m->mode == QMC_PHOTONMAP_COMPACT) {
        m->rgbe[i] = rgbe;
    } else {
        memcpy(m->full[i].dir, p->dir, sizeof p->dir);
        memcpy(m->full[i].power, p->power, sizeof p->power);
        m->full[i].flags = p->flags;
    }
    bounds_add(m, p->pos);
    m->count = i + 1;
    m->balanced = 0;
    return QMC_OK;
}

qmc_status qmc_photonmap_store(qmc_photonmap *m, const float pos[3],
                               const float dir[3], const float power[3])
{
    if (!m || !pos || !dir || !power)
        return QMC_ERR_INVALID_ARG;
    qmc_photon p;
    memcpy(p.pos, pos, sizeof p.pos);
    memcpy(p.dir, dir, sizeof p.dir);
    memcpy(p.power, power, sizeof p.power);
    p.flags = 0;
    return qmc_photonmap_store_photon(m, &p);
}

size_t qmc_photonmap_count(const qmc_photonmap *m) { return m ? m->count : 0; }

int qmc_photonmap_is_balanced(const qmc_photonmap *m)
{
    return m ? m->balanced : 0;
}

qmc_photonmap_mode qmc_photonmap_get_mode(const qmc_photonmap *m)
{
    return m ? m->mode : QMC_PHOTONMAP_COMPACT;
}

size_t qmc_photonmap_photon_bytes(const qmc_photonmap *m)
{
    return m ? m->count * qmc__pm_photon_size(m->mode) : 0;
}

size_t qmc_photonmap_memory_bytes(const qmc_photonmap *m)
{
    if (!m)
        return 0;
    return sizeof *m + m->capacity * qmc__pm_photon_size(m->mode) +
           (m->nodes_mem ? PM_LINE : 0);
}

qmc_status qmc_photonmap_bounds(const qmc_photonmap *m, float lo[3],
                                float hi[3])
{
    if (!m || !lo || !hi)
        return QMC_ERR_INVALID_ARG;
    if (m->count == 0)
        return QMC_ERR_STATE;
    memcpy(lo, m->lo, sizeof m->lo);
    memcpy(hi, m->hi, sizeof m->hi);
    return QMC_OK;
}

qmc_status qmc_photonmap_get(const qmc_photonmap *m, size_t index,
                             qmc_photon *out)
{
    if (!m || !out)
        return QMC_ERR_INVALID_ARG;
    if (index >= m->count)
        return QMC_ERR_RANGE;
    qmc__pm_decode(m, index, out);
    return QMC_OK;
}

/* ---- balancing ------------------------------------------------------- */

/* A photon during balancing: its node (position and meta word) and, in
 * compact mode, its RGBE power, else its index in storage order. Carrying
 * the payload lets the balance write the tree without a random gather. */
typedef struct pm_key {
    float p[3];
    uint32_t meta;
    uint32_t extra;
} pm_key;

/* The shape of a left-balanced (complete) tree of n nodes: its levels
 * and the nodes of its bottom level. The subtrees at one depth d are
 * complete too; with h = levels - d their bottom levels have room for
 * cap = 2^(h-1) nodes each, filled from the left, so the j-th of them
 * holds cap - 1 + clamp(bottom - j cap, 0, cap) nodes: O(1) per subtree. */
typedef struct pm_shape {
    int levels;
    size_t bottom;
} pm_shape;

static pm_shape pm_shape_of(size_t n)
{
    pm_shape sh = {0, 0};
    for (size_t t = n; t; t >>= 1)
        sh.levels++;
    if (n)
        sh.bottom = n - (((size_t)1 << (sh.levels - 1)) - 1);
    return sh;
}

/* Nodes of the j-th subtree whose bottom level has room for cap. */
static inline size_t pm_subtree_nodes(const pm_shape *sh, size_t cap, size_t j)
{
    size_t b = sh->bottom > j * cap ? sh->bottom - j * cap : 0;
    return cap - 1 + (b < cap ? b : cap);
}

/* Nodes of the left subtree of the j-th subtree of room cap >= 2. */
static inline size_t pm_left_nodes(const pm_shape *sh, size_t cap, size_t j)
{
    return pm_subtree_nodes(sh, cap / 2, 2 * j);
}

static void key_swap(pm_key *a, pm_key *b)
{
    pm_key t = *a;
    *a = *b;
    *b = t;
}

#define PM_BLOCK 64

/* Partition k[lo, hi) around the value piv along axis a: returns s with
 * every element of [lo, s) <= piv <= every element of [s, hi). Hoare's
 * scheme (elements equal to piv stop both scans, so runs of equal values
 * split evenly), done in blocks as in Edelkamp and Weiss's BlockQuicksort:
 * the comparisons of a block only record offsets, without branches, and
 * the swaps follow, so random data costs no mispredictions. */
static size_t partition(pm_key *k, size_t lo, size_t hi, int a, float piv)
{
    unsigned char offl[PM_BLOCK], offr[PM_BLOCK];
    size_t l = lo, r = hi; /* [lo, l) <= piv, [r, hi) >= piv */
    int nl = 0, nr = 0, sl = 0, sr = 0;
    while (r - l >= 2 * PM_BLOCK) {
        if (nl == 0) {
            sl = 0;
            for (int t = 0; t < PM_BLOCK; t++) {
                offl[nl] = (unsigned char)t;
                nl += !(k[l + (size_t)t].p[a] < piv);
            }
        }
        if (nr == 0) {
            sr = 0;
            for (int t = 0; t < PM_BLOCK; t++) {
                offr[nr] = (unsigned char)t;
                nr += !(k[r - 1 - (size_t)t].p[a] > piv);
            }
        }
        int mn = nl < nr ? nl : nr;
        for (int t = 0; t < mn; t++)
            key_swap(&k[l + offl[sl + t]], &k[r - 1 - offr[sr + t]]);
        nl -= mn;
        nr -= mn;
        sl += mn;
        sr += mn;
        if (nl == 0)
            l += PM_BLOCK;
        if (nr == 0)
            r -= PM_BLOCK;
    }
    /* A block left half done still holds unswapped elements >= piv (or,
     * on the right, <= piv): those blocks go back to the plain scan. */
    size_t i = l, j = r;
    while (i < j) {
        while (i < j && k[i].p[a] < piv)
            i++;
        while (i < j && k[j - 1].p[a] > piv)
            j--;
        if (j - i < 2)
            break;
        key_swap(&k[i], &k[j - 1]);
        i++;
        j--;
    }
    return i; /* when j == i + 1, k[i] == piv: it may stay right */
}

/* Rearrange k[0..n) so that k[t] holds the element of rank t along axis
 * a, smaller-or-equal ones before it and greater-or-equal after it.
 * Quickselect around the median of three samples, one drawn
 * pseudo-randomly from each third of the range: expected linear time,
 * iterative. Should a partition leave one side empty (it cannot for a
 * median of three, but cheaply guarded), a three-way pass that puts the
 * elements equal to the pivot in the middle takes its place: with many
 * equal points the work stays linear too. */
static void select_nth(pm_key *k, size_t n, size_t t, int a, uint64_t seed)
{
    size_t lo = 0, hi = n; /* the rank-t element lies in [lo, hi) */
    uint64_t h = seed;
    while (hi - lo > 16) {
        size_t len = hi - lo, third = len / 3;
        h = qmc__mix64(h + 0x9e3779b97f4a7c15ULL);
        float s0 = k[lo + (size_t)(h % third)].p[a];
        float s1 = k[lo + third + (size_t)((h >> 21) % third)].p[a];
        float s2 = k[lo + 2 * third + (size_t)((h >> 42) % third)].p[a];
        float piv = s0 < s1 ? (s1 < s2 ? s1 : (s0 < s2 ? s2 : s0))
                            : (s0 < s2 ? s0 : (s1 < s2 ? s2 : s1));
        size_t sp = partition(k, lo, hi, a, piv);
        if (sp > lo && sp < hi) {
            if (t < sp)
                hi = sp;
            else
                lo = sp;
            continue;
        }
        /* Dijkstra: [lo,lt) < piv, [lt,i) == piv, (gt,hi) > piv */
        size_t lt = lo, i = lo, gt = hi;
        while (i < gt) {
            float v = k[i].p[a];
            if (v < piv)
                key_swap(&k[lt++], &k[i++]);
            else if (v > piv)
                key_swap(&k[i], &k[--gt]);
            else
                i++;
        }
        if (t < lt)
            hi = lt;
        else if (t >= gt)
            lo = gt;
        else
            return;
    }
    /* insertion sort of the small rest */
    for (size_t i = lo + 1; i < hi; i++) {
        pm_key x = k[i];
        size_t j = i;
        while (j > lo && k[j - 1].p[a] > x.p[a]) {
            k[j] = k[j - 1];
            j--;
        }
        k[j] = x;
    }
}

/* Axis of largest extent of the box [lo, hi]. */
static inline int pm_box_axis(const float lo[3], const float hi[3])
{
    float e0 = hi[0] - lo[0], e1 = hi[1] - lo[1], e2 = hi[2] - lo[2];
    return e1 > e0 ? (e2 > e1 ? 2 : 1) : (e2 > e0 ? 2 : 0);
}

static inline void pm_box_add(float lo[3], float hi[3], const float p[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = p[a] < lo[a] ? p[a] : lo[a];
        hi[a] = p[a] > hi[a] ? p[a] : hi[a];
    }
}

/* Largest-extent axis of k[0..cnt). */
static int split_axis(const pm_key *k, size_t cnt)
{
    float lo[3], hi[3];
    memcpy(lo, k[0].p, sizeof lo);
    memcpy(hi, k[0].p, sizeof hi);
    for (size_t i = 1; i < cnt; i++)
        pm_box_add(lo, hi, k[i].p);
    return pm_box_axis(lo, hi);
}

/* ---- small subtrees ---------------------------------------------------

   A subtree of at most PM_SMALL nodes (its keys fit the first-level
   caches) is built all at once, depth by depth inside it, without moving
   its 20-byte keys: it selects on 8-byte words, the coordinate's bits made
   orderable above the key's local index (so all words differ and the
   order refines the coordinates' order), with an out-of-place branch-free
   partition; the boxes of both children come out of the same pass that
   writes the order back, so the next depth knows its axes. Its nodes go
   straight to their heap slots (consecutive at each depth). */
#define PM_SMALL 1023

typedef struct pm_scratch {
    uint64_t word[PM_SMALL];
    uint64_t tmp[PM_SMALL];
    uint32_t order[PM_SMALL]; /* local key indices, subtree by subtree */
    unsigned char axis[2][PM_SMALL + 1];
} pm_scratch;

/* A uint32 that orders as the float f does (f not NaN; -0 before +0). */
static inline uint32_t pm_orderable(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u ^ ((uint32_t)-(int32_t)(u >> 31) | 0x80000000u);
}

/* Rearrange the distinct a[0..n) so that a[t] is the one of rank t, the
 * smaller ones before it, the greater after. Quickselect around the
 * median of three; each partition writes every element to both ends of
 * tmp and moves one cursor (no branch), then copies back. The last four
 * or fewer are sorted by a network of compare-exchanges. */
static void pm_select_words(uint64_t *a, uint64_t *tmp, size_t n, size_t t)
{
    size_t lo = 0, hi = n;
    while (hi - lo > 4) {
        size_t len = hi - lo;
        uint64_t x = a[lo + len / 4], y = a[lo + len / 2];
        uint64_t z = a[lo + 3 * len / 4];
        uint64_t piv = x < y ? (y < z ? y : (x < z ? z : x))
                             : (x < z ? x : (y < z ? z : y));
        size_t l = lo, r = hi - 1; /* a median of three: both sides grow */
        for (size_t i = lo; i < hi; i++) {
            uint64_t v = a[i];
            size_t c = v < piv;
            tmp[l] = v;
            tmp[r] = v;
            l += c;
            r -= 1 - c;
        }
        memcpy(a + lo, tmp + lo, len * sizeof *a);
        if (t < l)
            hi = l;
        else
            lo = l;
    }
#define PM_CX(i, j)                                                          \
    do {                                                                     \
        uint64_t u_ = a[lo + (i)], v_ = a[lo + (j)];                         \
        a[lo + (i)] = u_ < v_ ? u_ : v_;                                     \
        a[lo + (j)] = u_ < v_ ? v_ : u_;                                     \
    } while (0)
    switch (hi - lo) {
    case 4:
        PM_CX(0, 1);
        PM_CX(2, 3);
        PM_CX(0, 2);
        PM_CX(1, 3);
        PM_CX(1, 2);
        break;
    case 3:
        PM_CX(0, 1);
        PM_CX(1, 2);
        PM_CX(0, 1);
        break;
    case 2:
        PM_CX(0, 1);
        break;
    default:
        break;
    }
#undef PM_CX
}

/* Write the median key k as the node of heap slot `slot`. */
static inline void pm_put(qmc_photonmap *m, qmc__pm_full *full, size_t slot,
                          const pm_key *k, int axis)
{
    qmc__pm_node *nd = &m->nodes[slot];
    memcpy(nd->pos, k->p, sizeof nd->pos);
    nd->meta = k->meta | (uint32_t)axis;
    if (m->mode == QMC_PHOTONMAP_COMPACT)
        m->rgbe[slot] = k->extra;
    else
        full[slot] = m->full[k->extra];
}

/* Build the subtree of cnt <= PM_SMALL nodes rooted at heap slot s from
 * its keys k[0..cnt). */
static void pm_build_small(qmc_photonmap *m, qmc__pm_full *full,
                           const pm_key *k, size_t cnt, size_t s,
                           pm_scratch *w)
{
    pm_shape sh = pm_shape_of(cnt);
    unsigned char *ax = w->axis[0], *next = w->axis[1];
    for (size_t i = 0; i < cnt; i++)
        w->order[i] = (uint32_t)i;
    ax[0] = (unsigned char)split_axis(k, cnt);
    for (int e = 0; e < sh.levels; e++) {
        size_t width = (size_t)1 << e, slots = width;
        if (slots > cnt - (width - 1))
            slots = cnt - (width - 1);
        size_t cap = (size_t)1 << (sh.levels - e - 1), lo = 0;
        size_t first = (s + 1) * width - 1; /* heap slots of this depth */
        for (size_t j = 0; j < slots; j++) {
            size_t c = pm_subtree_nodes(&sh, cap, j), nl = 0;
            uint32_t *ord = w->order + lo;
            int axis = 0;
            if (c > 1) {
                nl = pm_left_nodes(&sh, cap, j);
                axis = ax[j];
                for (size_t i = 0; i < c; i++)
                    w->word[i] = (uint64_t)pm_orderable(k[ord[i]].p[axis])
                                     << 32 |
                                 ord[i];
                pm_select_words(w->word, w->tmp, c, nl);
                float l0[3] = {INFINITY, INFINITY, INFINITY};
                float h0[3] = {-INFINITY, -INFINITY, -INFINITY};
                float l1[3] = {INFINITY, INFINITY, INFINITY};
                float h1[3] = {-INFINITY, -INFINITY, -INFINITY};
                for (size_t i = 0; i < nl; i++) {
                    ord[i] = (uint32_t)w->word[i];
                    pm_box_add(l0, h0, k[ord[i]].p);
                }
                ord[nl] = (uint32_t)w->word[nl];
                for (size_t i = nl + 1; i < c; i++) {
                    ord[i] = (uint32_t)w->word[i];
                    pm_box_add(l1, h1, k[ord[i]].p);
                }
                next[2 * j] = (unsigned char)pm_box_axis(l0, h0);
                next[2 * j + 1] = (unsigned char)pm_box_axis(l1, h1);
            }
            pm_put(m, full, first + j, &k[ord[nl]], axis);
            lo += c + 1;
        }
        unsigned char *t = ax;
        ax = next;
        next = t;
    }
}

qmc_status qmc_photonmap_balance(qmc_photonmap *m)
{
    if (!m)
        return QMC_ERR_INVALID_ARG;
    if (m->balanced)
        return QMC_OK;
    size_t n = m->count;
    if (n == 0) {
        m->balanced = 1;
        return QMC_OK;
    }
    int compact = m->mode == QMC_PHOTONMAP_COMPACT;
    /* one block: the scratch of the small subtrees, then the keys */
    pm_key *keys = NULL;
    pm_scratch *w = NULL;
    if (n <= (SIZE_MAX - sizeof *w) / sizeof *keys) {
        w = qmc__malloc(&m->alloc, sizeof *w + n * sizeof *keys);
        keys = w ? (pm_key *)(void *)(w + 1) : NULL;
    }
    qmc__pm_full *full = NULL;
    if (!compact)
        full = pm_array(&m->alloc, m->capacity, sizeof *full);
    if (!w || (!compact && !full)) {
        qmc__free(&m->alloc, w);
        qmc__free(&m->alloc, full);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    for (size_t i = 0; i < n; i++) {
        memcpy(keys[i].p, m->nodes[i].pos, sizeof keys[i].p);
        keys[i].meta = m->nodes[i].meta & ~QMC__PM_AXIS_MASK;
        keys[i].extra = compact ? m->rgbe[i] : (uint32_t)i;
    }
    /* Level by level: the subtrees of one depth cover consecutive key
     * ranges, left to right, one ancestor's median between neighbours, and
     * their heap slots are consecutive too. So each level is one
     * sequential sweep over the keys with sequential writes, and nothing
     * needs a stack or recursion. Once the subtrees are small, each is
     * finished on its own (pm_build_small). From here on nothing can fail,
     * so the tree is written over the map's own arrays. */
    pm_shape sh = pm_shape_of(n);
    for (int d = 0; d < sh.levels; d++) {
        size_t first = ((size_t)1 << d) - 1; /* heap slots of this depth */
        size_t slots = (size_t)1 << d;
        if (slots > n - first)
            slots = n - first;
        size_t cap = (size_t)1 << (sh.levels - d - 1), lo = 0;
        int small = 2 * cap - 1 <= PM_SMALL;
        for (size_t j = 0; j < slots; j++) {
            size_t cnt = pm_subtree_nodes(&sh, cap, j);
            pm_key *k = keys + lo;
            lo += cnt + 1;
            if (small) {
                pm_build_small(m, full, k, cnt, first + j, w);
                continue;
            }
            /* cap >= 512 here: both children exist */
            size_t nl = pm_left_nodes(&sh, cap, j);
            int axis = d == 0 ? pm_box_axis(m->lo, m->hi) : split_axis(k, cnt);
            select_nth(k, cnt, nl, axis, (uint64_t)(first + j));
            pm_put(m, full, first + j, &k[nl], axis);
        }
        if (small)
            break;
    }
    qmc__free(&m->alloc, w);
    if (!compact) {
        qmc__free(&m->alloc, m->full);
        m->full = full;
    }
    m->balanced = 1;
    return QMC_OK;
}

/* ---- queries --------------------------------------------------------- */

/* A radius is a bound: INFINITY (as qmc_ray.tfar) or FLT_MAX means
 * none. Its square overflows to INFINITY from about 1.8e19 on, which
 * every finite squared distance, and an overflowed one, passes. */
static int query_args_ok(const float c[3], float r)
{
    return qmc__pm_finite3(c) && r >= 0.0f; /* NaN fails the comparison */
}

static inline float dist2_of(const float c[3], const float p[3])
{
    float dx = c[0] - p[0], dy = c[1] - p[1], dz = c[2] - p[2];
    return dx * dx + dy * dy + dz * dz;
}

/* The traversals wait for memory: one cache miss per level below the
 * cached top of the tree. While a node is examined, the line of its four
 * grandchildren (4i+3 .. 4i+6: one line, see pm_align_nodes) is fetched,
 * so the next level but one is on its way. */
#if defined(__GNUC__) || defined(__clang__)
#define PM_PREFETCH(p) __builtin_prefetch(p)
#else
#define PM_PREFETCH(p) ((void)0)
#endif
#define PM_PREFETCH_GRANDCHILDREN(nd, i, n)                                  \
    do {                                                                     \
        size_t g_ = 4 * (i) + 3;                                             \
        if (g_ < (n))                                                        \
            PM_PREFETCH(&(nd)[g_]);                                          \
    } while (0)

/* A pending subtree of a traversal: its root and the per-axis offsets
 * from the query to its cell (0 where the query lies inside the cell's
 * slab), so that its squared distance to the query is their sum of
 * squares (Arya and Mount's incremental distance). */
typedef struct pm_pending {
    uint32_t node;
    float off[3];
    float dist2; /* sum of the squared offsets */
} pm_pending;

/* Fill *e with the far child `far` of a node split along a at signed
 * distance d = q[a] - plane from the query, whose parent cell has the
 * offsets off: the offset along a grows to |d|, the others stay. */
static inline void far_cell(pm_pending *e, size_t far, const float off[3],
                            int a, float d)
{
    e->node = (uint32_t)far;
    e->off[0] = a == 0 ? d : off[0];
    e->off[1] = a == 1 ? d : off[1];
    e->off[2] = a == 2 ? d : off[2];
    e->dist2 = e->off[0] * e->off[0] + e->off[1] * e->off[1] +
               e->off[2] * e->off[2];
}

/* ---- ball search ---------------------------------------------------- */

/* Subtrees of at most PM_SWEEP_LEVELS levels (63 nodes) are not traversed
 * but swept: every node tested, depth by depth, each depth one run of
 * consecutive nodes (heap order), with no decision per node but the
 * branch-free test. Near the bottom of the tree, where most nodes are,
 * testing a few more photons is cheaper than deciding which to skip. The
 * sweep first prefetches all the lines of the subtree, so their misses
 * overlap. */
#define PM_SWEEP_LEVELS 6
#if PM_SWEEP_LEVELS < 2
#error "the traversals need two children above the swept subtrees"
#endif
#define PM_SWEEP_WIDTH ((size_t)1 << (PM_SWEEP_LEVELS - 1))

/* Decode the photons idx[0..n) into ph[0..n). With SSE2 (every x86-64),
 * compact photons go four at a time through the same operations as
 * qmc__oct_decode and qmc__rgbe_decode, in the same order and without
 * fused multiply-adds, so they give the same bits (the test
 * batch_decode_is_exact checks it); the rare group of four with a power
 * whose scale 2^(E - 136) is not a normal float (channels below 2^-118)
 * is decoded one by one.
 * Measured: the decode took most of a ball query's time once the photons
 * were found. */
static void pm_decode_batch(const qmc_photonmap *m, const uint32_t *idx,
                            size_t n, qmc_photon *ph)
{
    size_t t = 0;
#if defined(__SSE2__)
    if (m->rgbe) {
        const __m128 step = _mm_set1_ps(1.0f / 1023.0f);
        const __m128 one = _mm_set1_ps(1.0f), sign = _mm_set1_ps(-0.0f);
        const __m128i c1023 = _mm_set1_epi32(1023);
        const __m128i m11 = _mm_set1_epi32(0x7ff), m8 = _mm_set1_epi32(0xff);
        const __m128i c9 = _mm_set1_epi32(9), c10 = _mm_set1_epi32(10);
        for (; t + 4 <= n; t += 4) {
            const qmc__pm_node *nd[4];
            uint32_t meta[4], rg[4];
            for (int l = 0; l < 4; l++) {
                nd[l] = &m->nodes[idx[t + (size_t)l]];
                meta[l] = nd[l]->meta;
                rg[l] = m->rgbe[idx[t + (size_t)l]];
            }
            __m128i code = _mm_srli_epi32(
                _mm_loadu_si128((const __m128i *)(const void *)meta),
                QMC__PM_DIR_SHIFT);
            __m128 x = _mm_mul_ps(
                _mm_cvtepi32_ps(_mm_sub_epi32(_mm_and_si128(code, m11), c1023)),
                step);
            __m128 y = _mm_mul_ps(
                _mm_cvtepi32_ps(_mm_sub_epi32(
                    _mm_and_si128(_mm_srli_epi32(code, 11), m11), c1023)),
                step);
            __m128 ax = _mm_andnot_ps(sign, x), ay = _mm_andnot_ps(sign, y);
            __m128 z = _mm_sub_ps(_mm_sub_ps(one, ax), ay);
            __m128 fx = _mm_or_ps(_mm_sub_ps(one, ay), _mm_and_ps(sign, x));
            __m128 fy = _mm_or_ps(_mm_sub_ps(one, ax), _mm_and_ps(sign, y));
            __m128 low = _mm_cmplt_ps(z, _mm_setzero_ps());
            x = _mm_or_ps(_mm_and_ps(low, fx), _mm_andnot_ps(low, x));
            y = _mm_or_ps(_mm_and_ps(low, fy), _mm_andnot_ps(low, y));
            __m128 len2 = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)),
                _mm_mul_ps(z, z));
            __m128 inv = _mm_div_ps(one, _mm_sqrt_ps(len2));
            float dx[4], dy[4], dz[4], pr[4], pg[4], pb[4];
            _mm_storeu_ps(dx, _mm_mul_ps(x, inv));
            _mm_storeu_ps(dy, _mm_mul_ps(y, inv));
            _mm_storeu_ps(dz, _mm_mul_ps(z, inv));
            __m128i rgbe = _mm_loadu_si128((const __m128i *)(const void *)rg);
            __m128i e = _mm_srli_epi32(rgbe, 24);
            __m128i zero = _mm_cmpeq_epi32(e, _mm_setzero_si128());
            /* 0 < E < 10: a scale below the normal floats */
            __m128i tiny = _mm_andnot_si128(zero, _mm_cmplt_epi32(e, c10));
            if (_mm_movemask_epi8(tiny)) {
                for (int l = 0; l < 4; l++) {
                    float rgb[3];
                    qmc__rgbe_decode(rg[l], rgb);
                    pr[l] = rgb[0];
                    pg[l] = rgb[1];
                    pb[l] = rgb[2];
                }
            } else {
                /* 2^(E - 136) from its bits; E = 0 gives 0 */
                __m128 f = _mm_andnot_ps(
                    _mm_castsi128_ps(zero),
                    _mm_castsi128_ps(_mm_slli_epi32(_mm_sub_epi32(e, c9), 23)));
                _mm_storeu_ps(pr, _mm_mul_ps(
                    _mm_cvtepi32_ps(_mm_and_si128(rgbe, m8)), f));
                _mm_storeu_ps(pg, _mm_mul_ps(
                    _mm_cvtepi32_ps(_mm_and_si128(_mm_srli_epi32(rgbe, 8), m8)),
                    f));
                _mm_storeu_ps(pb, _mm_mul_ps(
                    _mm_cvtepi32_ps(_mm_and_si128(_mm_srli_epi32(rgbe, 16), m8)),
                    f));
            }
            for (int l = 0; l < 4; l++) {
                qmc_photon *p = &ph[t + (size_t)l];
                memcpy(p->pos, nd[l]->pos, sizeof p->pos);
                p->dir[0] = dx[l];
                p->dir[1] = dy[l];
                p->dir[2] = dz[l];
                p->power[0] = pr[l];
                p->power[1] = pg[l];
                p->power[2] = pb[l];
                p->flags = meta[l] >> QMC__PM_FLAGS_SHIFT &
                           QMC_PHOTON_COMPACT_FLAGS;
            }
        }
    }
#endif
    for (; t < n; t++)
        qmc__pm_decode(m, idx[t], &ph[t]);
}

/* Photons found are collected in a batch, decoded together and handed to
 * the visitor when it fills up. */
#define PM_BATCH 64
#define PM_BATCH_ROOM (PM_BATCH + PM_SWEEP_WIDTH)

typedef struct pm_found {
    const qmc_photonmap *m;
    qmc_photon_visit visit;
    void *user;
    float q[3], r2;
    size_t n;     /* entries held */
    size_t total; /* entries handed on */
    uint32_t idx[PM_BATCH_ROOM];
    float d2[PM_BATCH_ROOM];
} pm_found;

static void pm_flush(pm_found *f)
{
    size_t n = f->n;
    f->total += n;
    f->n = 0;
    if (!f->visit)
        return;
    qmc_photon ph[PM_BATCH_ROOM];
    for (size_t t = 0; t < n; t++) {
        if (f->m->rgbe)
            PM_PREFETCH(&f->m->rgbe[f->idx[t]]);
        else
            PM_PREFETCH(&f->m->full[f->idx[t]]);
    }
    pm_decode_batch(f->m, f->idx, n, ph);
    for (size_t t = 0; t < n; t++)
        f->visit(&ph[t], f->d2[t], f->user);
}

/* Test node j: kept when its squared distance is <= r2 (branch-free). */
static inline void pm_test(pm_found *f, const qmc__pm_node *p, size_t j)
{
    float d2 = dist2_of(f->q, p->pos);
    f->idx[f->n] = (uint32_t)j;
    f->d2[f->n] = d2;
    f->n += d2 <= f->r2;
}

/* Prefetch the lines of [p, p + bytes). */
static inline void pm_prefetch_bytes(const void *p, size_t bytes)
{
    const char *c = p;
    for (size_t o = 0; o < bytes; o += PM_LINE)
        PM_PREFETCH(c + o);
    PM_PREFETCH(c + bytes - 1);
}

/* Prefetch the lines of the subtree at s (at most PM_SWEEP_LEVELS deep).
 * Its photons' payloads are not: most of its photons are not found, and
 * pm_flush prefetches those of the ones that are (measured faster). */
static void pm_prefetch_subtree(const qmc__pm_node *nd, size_t n, size_t s)
{
    for (size_t first = s, w = 1; first < n; first = 2 * first + 1, w *= 2) {
        size_t last = first + w < n ? first + w : n;
        pm_prefetch_bytes(&nd[first], (last - first) * sizeof *nd);
        if (first > (SIZE_MAX - 1) / 2)
            break;
    }
}

/* Every node of the subtree at s (at most PM_SWEEP_LEVELS deep). */
static void pm_sweep(pm_found *f, const qmc__pm_node *nd, size_t n, size_t s)
{
    pm_prefetch_subtree(nd, n, s);
    size_t first, w;
    for (first = s, w = 1; first < n; first = 2 * first + 1, w *= 2) {
        size_t last = first + w < n ? first + w : n;
        for (size_t j = first; j < last; j++)
            pm_test(f, &nd[j], j);
        if (f->n >= PM_BATCH)
            pm_flush(f);
        if (first > (SIZE_MAX - 1) / 2)
            break;
    }
}

/* First node whose subtree has at most PM_SWEEP_LEVELS levels: the nodes
 * of depth >= levels - PM_SWEEP_LEVELS. */
static size_t pm_sweep_from(size_t n)
{
    int levels = 0;
    for (size_t t = n; t; t >>= 1)
        levels++;
    if (levels <= PM_SWEEP_LEVELS)
        return 0;
    return ((size_t)1 << (levels - PM_SWEEP_LEVELS)) - 1;
}

qmc_status qmc_photonmap_range(const qmc_photonmap *m, const float c[3],
                               float r, qmc_photon_visit visit, void *user,
                               size_t *count)
{
    if (count)
        *count = 0;
    if (!m || !c || !query_args_ok(c, r))
        return QMC_ERR_INVALID_ARG;
    if (!m->balanced)
        return QMC_ERR_STATE;
    size_t n = m->count;
    if (n == 0)
        return QMC_OK;
    const qmc__pm_node *nd = m->nodes;
    pm_found f;
    f.m = m;
    f.visit = visit;
    f.user = user;
    f.q[0] = c[0];
    f.q[1] = c[1];
    f.q[2] = c[2];
    f.r2 = r * r;
    f.n = 0;
    f.total = 0;
    const float r2 = f.r2;
    const size_t sweep_from = pm_sweep_from(n);
    pm_pending stack[PM_STACK];
    int sp = 0;
    size_t i = 0;
    float off[3] = {0.0f, 0.0f, 0.0f}; /* offsets of the current cell */
    for (;;) {
        if (i >= sweep_from) {
            pm_sweep(&f, nd, n, i);
        } else {
            /* above the swept subtrees every node has two children */
            const qmc__pm_node *p = &nd[i];
            PM_PREFETCH_GRANDCHILDREN(nd, i, n);
            pm_test(&f, p, i);
            if (f.n >= PM_BATCH)
                pm_flush(&f);
            size_t l = 2 * i + 1;
            int a = (int)(p->meta & QMC__PM_AXIS_MASK);
            float d = f.q[a] - p->pos[a];
            size_t near = d < 0.0f ? l : l + 1, far = d < 0.0f ? l + 1 : l;
            far_cell(&stack[sp], far, off, a, d);
            sp += stack[sp].dist2 <= r2;
            i = near; /* the near cell keeps the offsets */
            continue;
        }
        if (sp == 0)
            break;
        sp--;
        i = stack[sp].node;
        off[0] = stack[sp].off[0];
        off[1] = stack[sp].off[1];
        off[2] = stack[sp].off[2];
    }
    pm_flush(&f);
    if (count)
        *count = f.total;
    return QMC_OK;
}

/* Bounded max-heap over (dist2, index) with the index of entry j stored at
 * idx + j * stride bytes: so a caller's qmc_photon array can hold it in its
 * flags fields. */
#define HIDX(j) (*(uint32_t *)(void *)(idx + (size_t)(j) * stride))

/* Put (d2, index) at the top of the max-heap hd[0..len) and sift it down
 * to its place. */
static inline void sift_down(float *hd, char *idx, size_t stride, size_t len,
                             float d2, uint32_t index)
{
    size_t j = 0;
    for (;;) {
        size_t ch = 2 * j + 1;
        if (ch >= len)
            break;
        if (ch + 1 < len && hd[ch + 1] > hd[ch])
            ch++;
        if (hd[ch] <= d2)
            break;
        hd[j] = hd[ch];
        HIDX(j) = HIDX(ch);
        j = ch;
    }
    hd[j] = d2;
    HIDX(j) = index;
}

/* The k-nearest search's bounded max-heap: hd[0..cnt) with the indices
 * at idx (stride bytes apart); bound is the squared radius a photon must
 * not exceed (<= while the heap fills, < once it is full: ties keep the
 * earlier photon), the heap top once it is full. */
typedef struct pm_heap {
    float *hd;
    char *idx;
    size_t stride, k, cnt;
    float bound;
} pm_heap;

static inline void pm_offer(pm_heap *h, float d2, size_t i)
{
    float *hd = h->hd;
    char *idx = h->idx;
    size_t stride = h->stride;
    if (h->cnt < h->k) {
        if (d2 <= h->bound) {
            /* sift up */
            size_t j = h->cnt++;
            while (j > 0) {
                size_t par = (j - 1) / 2;
                if (hd[par] >= d2)
                    break;
                hd[j] = hd[par];
                HIDX(j) = HIDX(par);
                j = par;
            }
            hd[j] = d2;
            HIDX(j) = (uint32_t)i;
            if (h->cnt == h->k)
                h->bound = hd[0];
        }
    } else if (d2 < h->bound) {
        /* replace the top */
        sift_down(hd, idx, stride, h->k, d2, (uint32_t)i);
        h->bound = hd[0];
    }
}

/* Is a cell at squared distance cd still worth a look? */
static inline int pm_heap_wants(const pm_heap *h, float cd)
{
    return h->cnt < h->k ? cd <= h->bound : cd < h->bound;
}

/* As the ball search, the k-nearest search sweeps the subtrees of the
 * bottom PM_SWEEP_LEVELS levels, offering each of their photons to the
 * heap (measured: a quarter faster than traversing them, for k = 50 and
 * 200 alike). */

static size_t knn_heap(const qmc_photonmap *m, const float c[3], size_t k,
                       float max_r, float *hd, char *idx, size_t stride)
{
    size_t n = m->count;
    if (n == 0 || k == 0)
        return 0;
    const qmc__pm_node *nd = m->nodes;
    const float q[3] = {c[0], c[1], c[2]};
    pm_heap h = {hd, idx, stride, k, 0, max_r * max_r};
    const size_t sweep_from = pm_sweep_from(n);
    pm_pending stack[PM_STACK];
    int sp = 0;
    size_t i = 0;
    float off[3] = {0.0f, 0.0f, 0.0f}; /* offsets of the current cell */
    for (;;) {
        if (i >= sweep_from) {
            pm_prefetch_subtree(nd, n, i);
            size_t first, w;
            for (first = i, w = 1; first < n; first = 2 * first + 1, w *= 2) {
                size_t last = first + w < n ? first + w : n;
                for (size_t j = first; j < last; j++)
                    pm_offer(&h, dist2_of(q, nd[j].pos), j);
                if (first > (SIZE_MAX - 1) / 2)
                    break;
            }
        } else {
            /* above the swept subtrees every node has two children */
            const qmc__pm_node *p = &nd[i];
            PM_PREFETCH_GRANDCHILDREN(nd, i, n);
            pm_offer(&h, dist2_of(q, p->pos), i);
            size_t l = 2 * i + 1;
            int a = (int)(p->meta & QMC__PM_AXIS_MASK);
            float d = q[a] - p->pos[a];
            size_t near = d < 0.0f ? l : l + 1, far = d < 0.0f ? l + 1 : l;
            far_cell(&stack[sp], far, off, a, d);
            sp += pm_heap_wants(&h, stack[sp].dist2);
            i = near; /* the near cell keeps the offsets */
            continue;
        }
        /* pop the next subtree whose cell is still close enough (the bound
         * may have shrunk since it was pushed) */
        for (;;) {
            if (sp == 0)
                goto done;
            sp--;
            if (pm_heap_wants(&h, stack[sp].dist2)) {
                i = stack[sp].node;
                off[0] = stack[sp].off[0];
                off[1] = stack[sp].off[1];
                off[2] = stack[sp].off[2];
                break;
            }
        }
    }
done:;
    size_t cnt = h.cnt;
    /* heap sort in place: increasing distance */
    for (size_t end = cnt; end > 1; end--) {
        float td = hd[0];
        uint32_t ti = HIDX(0);
        sift_down(hd, idx, stride, end - 1, hd[end - 1], HIDX(end - 1));
        hd[end - 1] = td;
        HIDX(end - 1) = ti;
    }
    return cnt;
}

/* ---- k nearest: a buffer of candidates ------------------------------

   For k up to PM_KBUF_MAXK the search keeps no heap. It appends every
   photon closer than its bound to a buffer of PM_KBUF candidates on the
   stack, without a branch, and only now and then (when the buffer fills,
   or first as soon as k are in) selects the k nearest of them, whose
   farthest becomes the new bound. A heap pays a sift of log k steps with
   unpredictable branches for every photon that beats its top, and in the
   heap order of a sweep (depth by depth, not by distance) many do.

   A candidate is one 64-bit word: the bits of its squared distance (a
   float >= 0, so its bits order as the float does) above the photon's
   index; so words are distinct, compare as (distance, index) and move as
   one. The bound is kept as the bits of a squared distance too, and is
   strict: a photon (or a cell) must be closer. Before k candidates are
   in, it is one more than the bits of max_r^2 (max_r^2 itself passes;
   INFINITY's bits plus one exceed every finite distance's and its own). */
#define PM_KBUF 640
#define PM_KBUF_MAXK 256
/* The candidates a sweep or a node may add at most. */
#define PM_SWEEP_NODES ((size_t)2 * PM_SWEEP_WIDTH - 1)

static inline uint32_t pm_fbits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static inline void pm_word_swap(uint64_t *a, uint64_t *b)
{
    uint64_t t = *a;
    *a = *b;
    *b = t;
}

/* Partition the distinct a[lo, hi) (hi - lo >= 3) around the median of
 * its first, middle and last words: returns s with a[s] that median,
 * smaller words before it and greater after. Lomuto's scheme with the
 * swap done whatever the comparison (no branch). */
static size_t pm_partition_words(uint64_t *a, size_t lo, size_t hi)
{
    size_t mid = lo + (hi - lo) / 2, last = hi - 1;
    if (a[mid] < a[lo])
        pm_word_swap(&a[mid], &a[lo]);
    if (a[last] < a[mid])
        pm_word_swap(&a[last], &a[mid]);
    if (a[mid] < a[lo])
        pm_word_swap(&a[mid], &a[lo]);
    pm_word_swap(&a[mid], &a[last]); /* the median waits at the end */
    uint64_t piv = a[last];
    size_t sp = lo;
    for (size_t i = lo; i < last; i++) {
        uint64_t v = a[i];
        size_t lt = v < piv;
        a[i] = a[sp];
        a[sp] = v;
        sp += lt;
    }
    a[last] = a[sp];
    a[sp] = piv;
    return sp;
}

static void pm_insertion_words(uint64_t *a, size_t lo, size_t hi)
{
    for (size_t i = lo + 1; i < hi; i++) {
        uint64_t x = a[i];
        size_t j = i;
        while (j > lo && a[j - 1] > x) {
            a[j] = a[j - 1];
            j--;
        }
        a[j] = x;
    }
}

/* Rearrange the distinct a[0..n) (t < n) so that a[t] is the word of rank
 * t, the smaller before it, the greater after: quickselect, in place. */
static void pm_nth_words(uint64_t *a, size_t n, size_t t)
{
    size_t lo = 0, hi = n;
    while (hi - lo > 12) {
        size_t sp = pm_partition_words(a, lo, hi);
        if (t == sp)
            return;
        if (t < sp)
            hi = sp;
        else
            lo = sp + 1;
    }
    pm_insertion_words(a, lo, hi);
}

/* Sort the distinct a[lo, hi): quicksort, the smaller side first, so the
 * recursion is at most log2(n) deep. */
static void pm_sort_words(uint64_t *a, size_t lo, size_t hi)
{
    while (hi - lo > 12) {
        size_t sp = pm_partition_words(a, lo, hi);
        if (sp - lo < hi - sp) {
            pm_sort_words(a, lo, sp);
            lo = sp + 1;
        } else {
            pm_sort_words(a, sp + 1, hi);
            hi = sp;
        }
    }
    pm_insertion_words(a, lo, hi);
}

static inline void pm_cand(uint64_t *buf, size_t *cnt, uint32_t lim,
                           const float q[3], const qmc__pm_node *nd, size_t j)
{
    uint32_t u = pm_fbits(dist2_of(q, nd[j].pos));
    buf[*cnt] = (uint64_t)u << 32 | (uint32_t)j;
    *cnt += u < lim;
}

#if defined(__SSE2__)
/* pm_cand for the four nodes nd[j .. j+3]: their distances four at a
 * time, in the same operations as dist2_of (so the same bits). */
static inline size_t pm_cand4(uint64_t *buf, size_t cnt, __m128i lim,
                              __m128 qx, __m128 qy, __m128 qz,
                              const qmc__pm_node *nd, size_t j)
{
    /* each node is 16 bytes: x, y, z and the meta word (ignored) */
    const float *f = (const float *)(const void *)&nd[j];
    __m128 r0 = _mm_loadu_ps(f), r1 = _mm_loadu_ps(f + 4);
    __m128 r2 = _mm_loadu_ps(f + 8), r3 = _mm_loadu_ps(f + 12);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    __m128 dx = _mm_sub_ps(qx, r0), dy = _mm_sub_ps(qy, r1);
    __m128 dz = _mm_sub_ps(qz, r2);
    __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                           _mm_mul_ps(dz, dz));
    __m128i u = _mm_castps_si128(d2);
    int mask = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmplt_epi32(u, lim)));
    if (!mask)
        return cnt;
    uint32_t b[4];
    _mm_storeu_si128((__m128i *)(void *)b, u);
    for (int l = 0; l < 4; l++) {
        buf[cnt] = (uint64_t)b[l] << 32 | (uint32_t)(j + (size_t)l);
        cnt += (size_t)(mask >> l & 1);
    }
    return cnt;
}
#endif

/* Keep the k nearest of the cnt >= k candidates; returns the new bound. */
static inline uint32_t pm_keep_k(uint64_t *buf, size_t *cnt, size_t k)
{
    pm_nth_words(buf, *cnt, k - 1); /* also for cnt = k: the farthest */
    *cnt = k;
    /* buf[k - 1] is the farthest of the k: only closer ones can replace
     * one of them */
    return (uint32_t)(buf[k - 1] >> 32);
}

static size_t knn_buffered(const qmc_photonmap *m, const float c[3],
                           size_t k, float max_r, float *dist2, char *idx,
                           size_t stride)
{
    size_t n = m->count;
    const qmc__pm_node *nd = m->nodes;
    const float q[3] = {c[0], c[1], c[2]};
    uint64_t buf[PM_KBUF];
    size_t cnt = 0;
    int full = 0; /* k candidates were in: lim is the k-th distance */
    uint32_t lim = pm_fbits(max_r * max_r) + 1u;
    const size_t sweep_from = pm_sweep_from(n);
    pm_pending stack[PM_STACK];
    int sp = 0;
    size_t i = 0;
    float off[3] = {0.0f, 0.0f, 0.0f}; /* offsets of the current cell */
    for (;;) {
        /* room for what this step may add (PM_KBUF - PM_SWEEP_NODES >= k) */
        if (cnt > PM_KBUF - PM_SWEEP_NODES) {
            lim = pm_keep_k(buf, &cnt, k);
            full = 1;
        }
        if (i >= sweep_from) {
            pm_prefetch_subtree(nd, n, i);
            size_t first, w;
#if defined(__SSE2__)
            /* the bound's bits as a signed int: every distance's bits and
             * the bound (at most INFINITY's + 1) are below 2^31 */
            const __m128i lim4 = _mm_set1_epi32((int32_t)lim);
            const __m128 qx = _mm_set1_ps(q[0]), qy = _mm_set1_ps(q[1]);
            const __m128 qz = _mm_set1_ps(q[2]);
#endif
            for (first = i, w = 1; first < n; first = 2 * first + 1, w *= 2) {
                size_t last = first + w < n ? first + w : n;
                size_t j = first;
#if defined(__SSE2__)
                for (; j + 4 <= last; j += 4)
                    cnt = pm_cand4(buf, cnt, lim4, qx, qy, qz, nd, j);
#endif
                for (; j < last; j++)
                    pm_cand(buf, &cnt, lim, q, nd, j);
                if (first > (SIZE_MAX - 1) / 2)
                    break;
            }
        } else {
            /* above the swept subtrees every node has two children */
            const qmc__pm_node *p = &nd[i];
            PM_PREFETCH_GRANDCHILDREN(nd, i, n);
            pm_cand(buf, &cnt, lim, q, nd, i);
            size_t l = 2 * i + 1;
            int a = (int)(p->meta & QMC__PM_AXIS_MASK);
            float d = q[a] - p->pos[a];
            size_t near = d < 0.0f ? l : l + 1, far = d < 0.0f ? l + 1 : l;
            far_cell(&stack[sp], far, off, a, d);
            sp += pm_fbits(stack[sp].dist2) < lim;
            i = near; /* the near cell keeps the offsets */
            continue;
        }
        /* a subtree swept: a bound as soon as k are in, and a tighter one
         * once the candidates have doubled */
        if (cnt >= k && (!full || cnt >= 2 * k)) {
            lim = pm_keep_k(buf, &cnt, k);
            full = 1;
        }
        /* pop the next subtree whose cell is still close enough (the bound
         * may have shrunk since it was pushed) */
        for (;;) {
            if (sp == 0)
                goto done;
            sp--;
            if (pm_fbits(stack[sp].dist2) < lim) {
                i = stack[sp].node;
                off[0] = stack[sp].off[0];
                off[1] = stack[sp].off[1];
                off[2] = stack[sp].off[2];
                break;
            }
        }
    }
done:
    if (cnt > k)
        pm_nth_words(buf, cnt, k - 1);
    cnt = cnt < k ? cnt : k;
    pm_sort_words(buf, 0, cnt);
    for (size_t j = 0; j < cnt; j++) {
        uint32_t u = (uint32_t)(buf[j] >> 32);
        memcpy(&dist2[j], &u, sizeof u);
        HIDX(j) = (uint32_t)buf[j];
    }
    return cnt;
}

static size_t knn_core(const qmc_photonmap *m, const float c[3], size_t k,
                       float max_r, float *dist2, char *idx, size_t stride)
{
    if (m->count == 0 || k == 0)
        return 0;
    if (k <= PM_KBUF_MAXK)
        return knn_buffered(m, c, k, max_r, dist2, idx, stride);
    return knn_heap(m, c, k, max_r, dist2, idx, stride);
}

static qmc_status knn_check(const qmc_photonmap *m, const float c[3],
                            size_t k, float max_r, const void *a,
                            const void *b)
{
    if (!m || !c || !query_args_ok(c, max_r))
        return QMC_ERR_INVALID_ARG;
    if (k > 0 && (!a || !b))
        return QMC_ERR_INVALID_ARG;
    if (!m->balanced)
        return QMC_ERR_STATE;
    return QMC_OK;
}

qmc_status qmc_photonmap_knn_index(const qmc_photonmap *m, const float c[3],
                                   size_t k, float max_r, uint32_t *index,
                                   float *dist2, size_t *found)
{
    if (found)
        *found = 0;
    qmc_status st = knn_check(m, c, k, max_r, index, dist2);
    if (st != QMC_OK)
        return st;
    size_t cnt = knn_core(m, c, k, max_r, dist2, (char *)index,
                          sizeof *index);
    if (found)
        *found = cnt;
    return QMC_OK;
}

qmc_status qmc_photonmap_knn(const qmc_photonmap *m, const float c[3],
                             size_t k, float max_r, qmc_photon *out,
                             float *dist2, size_t *found)
{
    if (found)
        *found = 0;
    qmc_status st = knn_check(m, c, k, max_r, out, dist2);
    if (st != QMC_OK)
        return st;
    size_t cnt = 0;
    if (k > 0)
        cnt = knn_core(m, c, k, max_r, dist2, (char *)&out[0].flags,
                       sizeof *out);
    /* decode in place: entry j's index sits in out[j].flags until then.
     * The payloads lie apart from the nodes the search read: their lines
     * are all asked for first, so that their misses overlap. */
    for (size_t j = 0; j < cnt; j++) {
        uint32_t src = out[j].flags;
        if (m->rgbe)
            PM_PREFETCH(&m->rgbe[src]);
        else
            PM_PREFETCH(&m->full[src]);
    }
    for (size_t j = 0; j < cnt; j += PM_BATCH) {
        uint32_t src[PM_BATCH];
        size_t len = cnt - j < PM_BATCH ? cnt - j : PM_BATCH;
        for (size_t t = 0; t < len; t++)
            src[t] = out[j + t].flags;
        pm_decode_batch(m, src, len, &out[j]);
    }
    if (found)
        *found = cnt;
    return QMC_OK;
}
