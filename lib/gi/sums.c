/*
 * Exact, order-independent sums of the particle pass: the 128-bit
 * fixed-point numbers that L_Ak is summed in, the sets of lamps an
 * element saw, and the public calls that let a driver add up the sums of
 * several processes (qmc_gi_sums, qmc_gi_sums_add).
 *
 * Why fixed point: floating-point addition is not associative, so a sum
 * of the same deposits in another order (other threads, other ranks)
 * rounds differently. Integers add exactly in any order. Each deposit is
 * rounded once, to the nearest multiple of the unit, before it is added;
 * that rounding depends on the deposit alone.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

/* ---- 128-bit saturating fixed point (the additions: gi_internal.h) ---- */

/* The bits of x (x > 0). */
static int bit_length(uint64_t x)
{
#if defined(__GNUC__) || defined(__clang__)
    return 64 - __builtin_clzll(x);
#else
    int n = 0;
    while (x) {
        x >>= 1;
        n++;
    }
    return n;
#endif
}

double qmc__gi_fixed_value(const qmc__gi_fixed *a, double unit)
{
    /* scaling by a power of two is exact: one rounding, of the integer */
    if (a->hi == 0)
        return (double)a->lo * unit;
    /* the top 64 bits, with the bits below them as a sticky bit: one
     * correct rounding to double */
    int n = bit_length(a->hi);
    uint64_t t, rest;
    if (n == 64) {
        t = a->hi;
        rest = a->lo;
    } else {
        t = a->hi << (64 - n) | a->lo >> n;
        rest = a->lo << (64 - n);
    }
    t |= rest != 0;
    return (double)t * ((double)(UINT64_C(1) << (n - 1)) * 2.0) * unit;
}

int qmc__gi_sum_scale(double largest)
{
    int e = 0;
    if (largest > 0 && isfinite(largest))
        frexp(largest, &e); /* largest < 2^e */
    return e;
}

/* ---- the lamps an element saw ------------------------------------------ */

/* The canonical full set: QMC__GI_LAMPS keys or more were seen, which
 * are then of no use (the render does not guide such an element), so
 * none is kept and every full set is the same. */
static void lamp_set_fill(qmc__gi_lamp_set *s)
{
    uint32_t hits = s->first_hits;
    memset(s, 0, sizeof *s);
    s->first_hits = hits;
    s->n = QMC__GI_LAMPS;
}

static uint32_t sat_add32(uint32_t a, uint32_t b)
{
    return a > UINT32_MAX - b ? UINT32_MAX : a + b;
}

void qmc__gi_lamp_set_clear(qmc__gi_lamp_set *s)
{
    memset(s, 0, sizeof *s);
    for (int i = 0; i < QMC__GI_LAMPS; i++)
        s->key[i] = UINT32_MAX;
}

void qmc__gi_lamp_set_note(qmc__gi_lamp_set *s, uint32_t key)
{
    s->first_hits = sat_add32(s->first_hits, 1);
    if (s->n >= QMC__GI_LAMPS)
        return;
    uint32_t i = 0;
    while (i < s->n && s->key[i] < key)
        i++;
    if (i < s->n && s->key[i] == key) {
        s->hits[i] = sat_add32(s->hits[i], 1);
        return;
    }
    if (s->n + 1 >= QMC__GI_LAMPS) {
        lamp_set_fill(s);
        return;
    }
    for (uint32_t j = s->n; j > i; j--) { /* at most 7: no call */
        s->key[j] = s->key[j - 1];
        s->hits[j] = s->hits[j - 1];
    }
    s->key[i] = key;
    s->hits[i] = 1;
    s->n++;
}

void qmc__gi_lamp_set_merge(qmc__gi_lamp_set *a, const qmc__gi_lamp_set *b)
{
    uint32_t hits = sat_add32(a->first_hits, b->first_hits);
    if (a->n >= QMC__GI_LAMPS || b->n >= QMC__GI_LAMPS) {
        a->first_hits = hits;
        lamp_set_fill(a);
        return;
    }
    qmc__gi_lamp_set m;
    qmc__gi_lamp_set_clear(&m);
    m.first_hits = hits;
    uint32_t i = 0, j = 0;
    while (i < a->n || j < b->n) { /* the union of two ascending lists */
        uint32_t key;
        uint32_t h = 0;
        if (j >= b->n || (i < a->n && a->key[i] < b->key[j])) {
            key = a->key[i];
            h = a->hits[i++];
        } else if (i >= a->n || b->key[j] < a->key[i]) {
            key = b->key[j];
            h = b->hits[j++];
        } else {
            key = a->key[i];
            h = sat_add32(a->hits[i++], b->hits[j++]);
        }
        if (m.n + 1 >= QMC__GI_LAMPS) {
            lamp_set_fill(&m);
            break;
        }
        m.key[m.n] = key;
        m.hits[m.n++] = h;
    }
    *a = m;
}

/* ---- the solver's sums --------------------------------------------------- */

qmc_status qmc__gi_sums_create(qmc_gi *g)
{
    uint32_t slots = 0;
    size_t ne1 = g->nelements ? g->nelements : 1;
    g->slot = qmc__malloc(&g->alloc, ne1 * sizeof *g->slot);
    if (!g->slot)
        return QMC_ERR_OUT_OF_MEMORY;
    for (size_t k = 0; k < g->nelements; k++) {
        const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, (uint32_t)k)];
        g->slot[k] = m->diffuse ? slots : UINT32_MAX;
        if (m->diffuse)
            slots += (uint32_t)m->sides;
    }
    g->nsums = 3 * (size_t)slots + QMC__GI_COUNTERS;
    /* worker 0 adds into the step's sums and the pass's lamps directly,
     * the others into their own */
    g->nworkers = g->threads < 256 ? g->threads : 256;
    if (g->nworkers < 1)
        g->nworkers = 1;
    size_t n = g->nsums * (1 + (size_t)g->nworkers);
    g->total = qmc__calloc(&g->alloc, n, sizeof *g->total);
    g->wused = qmc__calloc(&g->alloc, g->nworkers, sizeof *g->wused);
    if (!g->total || !g->wused)
        return QMC_ERR_OUT_OF_MEMORY;
    g->step = g->total + g->nsums;
    g->wsum = g->step + g->nsums;
    g->nwords = (slots + 63) / 64;
    g->reached = qmc__calloc(&g->alloc, (g->nwords ? g->nwords : 1) *
                                            (size_t)g->nworkers,
                             sizeof *g->reached);
    g->total_d = qmc__calloc(&g->alloc, g->nsums, sizeof *g->total_d);
    if (!g->reached || !g->total_d)
        return QMC_ERR_OUT_OF_MEMORY;
    if (g->lamp_entry) {
        size_t nl = g->nelements * (size_t)g->nworkers;
        g->lamps = qmc__malloc(&g->alloc, nl * sizeof *g->lamps);
        if (!g->lamps)
            return QMC_ERR_OUT_OF_MEMORY;
        g->wlamps = g->lamps + g->nelements;
    }
    /* the unit: the largest power a path starts with (every path starts
     * with about the emitted power, the emission CDF being by power) */
    double largest = 0;
    for (size_t i = 0; i < g->nemit; i++)
        for (int c = 0; c < 3; c++) {
            const qmc__gi_emitter *e = &g->emit[i];
            double p = QMC__GI_PI * e->area * e->radiance[c] / e->prob;
            if (p > largest && isfinite(p))
                largest = p;
        }
    g->sum_scale = qmc__gi_sum_scale(largest);
    g->sum_unit = ldexp(1.0, g->sum_scale - QMC__GI_FIXED_FRAC);
    return QMC_OK;
}

void qmc__gi_sums_free(qmc_gi *g)
{
    qmc__free(&g->alloc, g->slot);
    qmc__free(&g->alloc, g->total);
    qmc__free(&g->alloc, g->lamps);
    qmc__free(&g->alloc, g->wused);
    qmc__free(&g->alloc, g->reached);
    qmc__free(&g->alloc, g->total_d);
    g->wused = NULL;
    g->reached = NULL;
    g->total_d = NULL;
    qmc__gi_compact_free(g);
    g->slot = NULL;
    g->total = g->step = g->wsum = NULL;
    g->lamps = g->wlamps = NULL;
}

void qmc__gi_sums_reset(qmc_gi *g)
{
    memset(g->total, 0, g->nsums * (1 + (size_t)g->nworkers) * sizeof *g->total);
    memset(g->wused, 0, g->nworkers * sizeof *g->wused);
    memset(g->reached, 0, g->nwords * g->nworkers * sizeof *g->reached);
    memset(g->total_d, 0, g->nsums * sizeof *g->total_d);
    g->step_dense = 0;
    for (size_t i = 0; g->lamps && i < g->nelements * (size_t)g->nworkers; i++)
        qmc__gi_lamp_set_clear(&g->lamps[i]);
}

/* The lowest set bit of x (x > 0). */
static int lowest_bit(uint64_t x)
{
#if defined(__GNUC__) || defined(__clang__)
    return __builtin_ctzll(x);
#else
    int n = 0;
    while (!(x & 1)) {
        x >>= 1;
        n++;
    }
    return n;
#endif
}

void qmc__gi_each_slot(qmc_gi *g, const uint64_t *bits,
                       void (*fn)(qmc_gi *g, size_t slot, void *arg), void *arg)
{
    for (size_t i = 0; i < g->nwords; i++)
        for (uint64_t m = bits[i]; m; m &= m - 1)
            fn(g, 64 * i + (size_t)lowest_bit(m), arg);
}

/* A worker's sums of one side into the step's, and zeroed. */
static void gather_slot(qmc_gi *g, size_t slot, void *arg)
{
    qmc__gi_fixed *s = (qmc__gi_fixed *)arg + 3 * slot;
    for (int c = 0; c < 3; c++)
        qmc__gi_fixed_add(&g->step[3 * slot + c], &s[c]);
    memset(s, 0, 3 * sizeof *s);
    g->reached[slot / 64] |= UINT64_C(1) << (slot % 64);
}

void qmc__gi_sums_gather_workers(qmc_gi *g)
{
    for (unsigned w = 1; w < g->nworkers; w++) {
        if (!(g->wused[w] & 1))
            continue; /* it traced nothing since */
        uint64_t *bits = qmc__gi_worker_reached(g, w);
        qmc__gi_each_slot(g, bits, gather_slot, qmc__gi_worker_sums(g, w));
        memset(bits, 0, g->nwords * sizeof *bits);
        g->wused[w] &= (unsigned char)~1u;
    }
}

uint64_t *qmc__gi_worker_reached(qmc_gi *g, unsigned w)
{
    return g->reached + (size_t)w * g->nwords;
}

qmc__gi_fixed *qmc__gi_worker_sums(qmc_gi *g, unsigned w)
{
    return w ? g->wsum + (size_t)(w - 1) * g->nsums : g->step;
}

qmc__gi_lamp_set *qmc__gi_worker_lamps(qmc_gi *g, unsigned w)
{
    if (!g->lamps)
        return NULL;
    return w ? g->wlamps + (size_t)(w - 1) * g->nelements : g->lamps;
}

void qmc__gi_lamps_gather_workers(qmc_gi *g)
{
    if (!g->lamps)
        return;
    for (unsigned w = 1; w < g->nworkers; w++) {
        if (!(g->wused[w] & 2))
            continue;
        g->wused[w] &= (unsigned char)~2u;
        qmc__gi_lamp_set *s = qmc__gi_worker_lamps(g, w);
        for (size_t k = 0; k < g->nelements; k++)
            if (s[k].first_hits) {
                qmc__gi_lamp_set_merge(&g->lamps[k], &s[k]);
                qmc__gi_lamp_set_clear(&s[k]);
            }
    }
}

/* A lamp set as a merge can make it from sets the pass made: keys
 * ascending, of emitting element sides. */
static int lamp_set_valid(const qmc_gi *g, const qmc__gi_lamp_set *s)
{
    if (s->n > QMC__GI_LAMPS)
        return 0;
    if (s->n == QMC__GI_LAMPS)
        return 1;
    for (uint32_t i = 0; i < s->n; i++)
        if (s->key[i] >= 2 * g->nelements || (i && s->key[i] <= s->key[i - 1]))
            return 0;
    return 1;
}

qmc_status qmc__gi_lamps_publish(qmc_gi *g)
{
    if (!g->lamps)
        return QMC_OK;
    qmc__gi_lamps_gather_workers(g);
    for (size_t k = 0; k < g->nelements; k++)
        if (!lamp_set_valid(g, &g->lamps[k]))
            return QMC_ERR_PARSE;
    for (size_t k = 0; k < g->nelements; k++) {
        const qmc__gi_lamp_set *s = &g->lamps[k];
        uint32_t *entry = g->lamp_entry + (size_t)QMC__GI_LAMPS * k;
        float *power = g->lamp_power + (size_t)QMC__GI_LAMPS * k;
        g->lamp_hits[k] = s->first_hits;
        for (int i = 0; i < QMC__GI_LAMPS; i++) {
            /* a full set: every entry taken, which the render reads as
             * "too many lamps to guide" */
            int full = s->n >= QMC__GI_LAMPS;
            entry[i] = full ? 0 : (uint32_t)i < s->n ? s->key[i] : UINT32_MAX;
            /* in units of a path's power: the first hits all carry it */
            power[i] = full || (uint32_t)i >= s->n ? 0.0f : (float)s->hits[i];
        }
    }
    return QMC_OK;
}

/* ---- the public calls ----------------------------------------------------- */

size_t qmc_gi_sums_item_size(qmc_gi_sums_kind kind)
{
    return kind == QMC_GI_SUMS_STEP   ? sizeof(qmc__gi_fixed)
           : kind == QMC_GI_SUMS_PASS ? sizeof(qmc__gi_lamp_set)
                                      : 0;
}

qmc_status qmc_gi_sums(qmc_gi *g, qmc_gi_sums_kind kind, void **items,
                       size_t *count)
{
    if (items)
        *items = NULL;
    if (count)
        *count = 0;
    if (!g || !items || !count || !qmc_gi_sums_item_size(kind))
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    if (kind == QMC_GI_SUMS_STEP) {
        qmc__gi_sums_gather_workers(g);
        g->step_dense = 1; /* the caller may write any of them */
        *items = g->step;
        *count = g->nsums;
        return QMC_OK;
    }
    qmc__gi_lamps_gather_workers(g);
    *items = g->lamps ? (void *)g->lamps : (void *)g->step;
    *count = g->lamps ? g->nelements : 0;
    return QMC_OK;
}

qmc_status qmc_gi_sums_add(qmc_gi_sums_kind kind, void *inout, const void *in,
                           size_t count)
{
    size_t size = qmc_gi_sums_item_size(kind);
    if (!size || (count && (!inout || !in)))
        return QMC_ERR_INVALID_ARG;
    unsigned char *a = inout;
    const unsigned char *b = in;
    /* items may come unaligned from a message library's buffers */
    for (size_t i = 0; i < count; i++, a += size, b += size) {
        if (kind == QMC_GI_SUMS_STEP) {
            qmc__gi_fixed x, y;
            memcpy(&x, a, sizeof x);
            memcpy(&y, b, sizeof y);
            qmc__gi_fixed_add(&x, &y);
            memcpy(a, &x, sizeof x);
        } else {
            qmc__gi_lamp_set x, y;
            memcpy(&x, a, sizeof x);
            memcpy(&y, b, sizeof y);
            if (x.n > QMC__GI_LAMPS)
                x.n = QMC__GI_LAMPS; /* not from a pass: made full */
            if (y.n > QMC__GI_LAMPS)
                y.n = QMC__GI_LAMPS;
            qmc__gi_lamp_set_merge(&x, &y);
            memcpy(a, &x, sizeof x);
        }
    }
    return QMC_OK;
}

/* ---- the step's sums in compact form -------------------------------------- */

/* Slots (element sides) of the sums, and words of a mask of them. */
static size_t slots_of(const qmc_gi *g) { return (g->nsums - QMC__GI_COUNTERS) / 3; }
static size_t mask_words(const qmc_gi *g) { return (slots_of(g) + 63) / 64; }

/* Room for the mask and the packed sums, kept between steps. */
static qmc_status compact_room(qmc_gi *g)
{
    if (g->mask)
        return QMC_OK;
    size_t w = mask_words(g);
    g->mask = qmc__calloc(&g->alloc, w ? w : 1, sizeof *g->mask);
    g->packed = qmc__malloc(&g->alloc, g->nsums * sizeof *g->packed);
    if (g->mask && g->packed)
        return QMC_OK;
    qmc__gi_compact_free(g);
    return QMC_ERR_OUT_OF_MEMORY;
}

void qmc__gi_compact_free(qmc_gi *g)
{
    qmc__free(&g->alloc, g->mask);
    qmc__free(&g->alloc, g->packed);
    g->mask = NULL;
    g->packed = NULL;
}

static int slot_used(const qmc__gi_fixed *s)
{
    return (s[0].lo | s[0].hi | s[1].lo | s[1].hi | s[2].lo | s[2].hi) != 0;
}

qmc_status qmc_gi_sums_mask(qmc_gi *g, uint64_t **mask, size_t *words)
{
    if (mask)
        *mask = NULL;
    if (words)
        *words = 0;
    if (!g || !mask || !words)
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    qmc_status st = compact_room(g);
    if (st != QMC_OK)
        return st;
    size_t n = slots_of(g), w = mask_words(g);
    memcpy(g->mask, g->reached, w * sizeof *g->mask);
    for (size_t i = 0; g->step_dense && i < n; i++)
        if (slot_used(g->step + 3 * i))
            g->mask[i / 64] |= UINT64_C(1) << (i % 64);
    *mask = g->mask;
    *words = w;
    return QMC_OK;
}

/* Slots set in mask (its bits past the slots must be clear). */
static int mask_count(const qmc_gi *g, const uint64_t *mask, size_t words,
                      size_t *slots)
{
    if (words != mask_words(g))
        return 0;
    size_t n = 0, total = slots_of(g);
    for (size_t i = 0; i < words; i++) {
        uint64_t m = mask[i];
        if (i + 1 == words && total % 64)
            if (m >> (total % 64))
                return 0;
        while (m) {
            m &= m - 1;
            n++;
        }
    }
    *slots = n;
    return 1;
}

qmc_status qmc_gi_sums_pack(qmc_gi *g, const uint64_t *mask, size_t words,
                            void **items, size_t *count)
{
    if (items)
        *items = NULL;
    if (count)
        *count = 0;
    size_t used;
    if (!g || !items || !count || (!mask && words))
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    if (!mask_count(g, mask, words, &used))
        return QMC_ERR_INVALID_ARG;
    qmc_status st = compact_room(g);
    if (st != QMC_OK)
        return st;
    size_t at = 0, n = slots_of(g);
    for (size_t i = 0; i < n; i++)
        if (mask[i / 64] >> (i % 64) & 1) {
            memcpy(g->packed + at, g->step + 3 * i, 3 * sizeof *g->packed);
            at += 3;
        }
    memcpy(g->packed + at, g->step + 3 * n,
           QMC__GI_COUNTERS * sizeof *g->packed);
    *items = g->packed;
    *count = at + QMC__GI_COUNTERS;
    return QMC_OK;
}

qmc_status qmc_gi_sums_unpack(qmc_gi *g, const uint64_t *mask, size_t words,
                              const void *items, size_t count)
{
    size_t used;
    if (!g || !items || (!mask && words))
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    if (!mask_count(g, mask, words, &used) ||
        count != 3 * used + QMC__GI_COUNTERS)
        return QMC_ERR_INVALID_ARG;
    const unsigned char *p = items;
    size_t n = slots_of(g);
    /* a slot outside the mask keeps its sums: the mask is the union over
     * the processes, so they are 0 on every one */
    for (size_t i = 0; i < n; i++)
        if (mask[i / 64] >> (i % 64) & 1) {
            memcpy(g->step + 3 * i, p, 3 * sizeof *g->step);
            p += 3 * sizeof *g->step;
        }
    memcpy(g->step + 3 * n, p, QMC__GI_COUNTERS * sizeof *g->step);
    for (size_t i = 0; i < words; i++)
        g->reached[i] |= mask[i]; /* where the step's sums are now */
    return QMC_OK;
}
