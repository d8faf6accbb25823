/*
 * Sobol' sequence: 64-bit direction numbers from Joe and Kuo's table,
 * Gray-code order, digital shift and hash-based Owen scrambling.
 *
 * SPDX-License-Identifier: MIT
 */
#include "seq/seq_internal.h"
#include "seq/sobol_table.h"

/* 52 bits of x as a double in [0,1), exactly: the top 52 bits become the
 * mantissa of a number in [1,2), and subtracting 1 is exact. */
static inline double bits_to_unit(uint64_t x)
{
    uint64_t b = (x >> 12) | UINT64_C(0x3ff0000000000000);
    double y;
    memcpy(&y, &b, sizeof y);
    return y - 1.0;
}

/* Nested uniform (Owen) scrambling in base 2, after Burley (2020): on the
 * bit-reversed value, every step changes bit k only as a function of the
 * bits below it (adding, multiplying by an odd number, xor with a product
 * by an even number), which in the original order means: each digit is
 * flipped or not according to all the digits before it. */
static inline uint64_t owen_scramble(uint64_t x, uint64_t seed)
{
    uint64_t r = qmc__reverse_bits64(x);
    r ^= r * UINT64_C(0x9e3779b97f4a7c14);
    r += seed;
    r *= qmc__mix64(seed) | 1;
    r ^= r * UINT64_C(0xbf58476d1ce4e5b8);
    r ^= r * UINT64_C(0x94d049bb133111ea);
    return qmc__reverse_bits64(r);
}

static inline double sobol_output(const qmc_seq *s, unsigned d, uint64_t v)
{
    switch (s->scramble) {
    case QMC_SCRAMBLE_NONE: break;
    case QMC_SCRAMBLE_DIGIT_PERMUTATION: v ^= s->sobol_key[d]; break;
    case QMC_SCRAMBLE_OWEN: v = owen_scramble(v, s->sobol_key[d]); break;
    }
    return bits_to_unit(v);
}

/* Unscrambled and digit-shifted cursors keep each coordinate, key
 * applied, as the double bits of 1 + ((v ^ key) >> 12) 2^-52, that is
 * ((v ^ key) >> 12) | 1.0's exponent, and step it with direction numbers
 * shifted alike (their top 12 bits are 0, so the exponent stays): a point
 * is then one subtraction of 1.0 per coordinate, the same bits as
 * bits_to_unit(v ^ key). */
#define SOBOL_ONE_BITS UINT64_C(0x3ff0000000000000)

static inline double shifted_to_unit(uint64_t w)
{
    double y;
    memcpy(&y, &w, sizeof y);
    return y - 1.0;
}

static int cursor_is_shifted(const qmc_seq *s)
{
    return s->scramble != QMC_SCRAMBLE_OWEN;
}

static void write_point(const qmc_seq *s, const uint64_t *v, unsigned first,
                        unsigned n, double *x)
{
    if (s->scramble == QMC_SCRAMBLE_NONE) {
        for (unsigned d = 0; d < n; d++)
            x[d] = bits_to_unit(v[d]);
    } else {
        for (unsigned d = 0; d < n; d++)
            x[d] = sobol_output(s, first + d, v[d]);
    }
}

static void sobol_point(const qmc_seq *s, uint64_t i, unsigned first,
                        unsigned count, double *x)
{
    enum { CHUNK = 256 };
    uint64_t v[CHUNK];
    const uint64_t g = i ^ (i >> 1);
    for (unsigned d0 = first; d0 < first + count; d0 += CHUNK) {
        unsigned n = first + count - d0 < CHUNK ? first + count - d0 : CHUNK;
        memset(v, 0, n * sizeof *v);
        for (uint64_t bits = g; bits; bits &= bits - 1) {
            const uint64_t *row =
                s->sobol_dir +
                (size_t)__builtin_ctzll(bits) * s->sobol_stride + d0;
            for (unsigned d = 0; d < n; d++)
                v[d] ^= row[d];
        }
        write_point(s, v, d0, n, x + (d0 - first));
    }
}

/* The cursor. Owen: the raw values v of point i, stride words. Shifted
 * (unscrambled, digit-shifted): two slots of stride words, slot i & 1
 * holding point i and the other point i+1, so that a step writes point
 * i and turns its slot into point i+2 = point i ^ D_ctz(i+1) ^ D_ctz(i+2):
 * the chain of a coordinate through memory then spans two calls, not
 * one (a store forwarded to the next call's load is the slow part of a
 * step). One of i+1, i+2 is odd, its row is D_0, so the two rows are one
 * row of sobol_pair52 (see pair_row). The padding lanes stay 0 and are
 * never written out. */
static size_t sobol_cursor_bytes(const qmc_seq *s)
{
    return (size_t)(cursor_is_shifted(s) ? 2 : 1) * s->sobol_stride *
           sizeof(uint64_t);
}

static uint64_t *slot(const qmc_seq *s, void *c, uint64_t i)
{
    return (uint64_t *)c + (size_t)(i & 1) * s->sobol_stride;
}

static void raw_point(const qmc_seq *s, uint64_t i, uint64_t *v)
{
    const uint64_t g = i ^ (i >> 1);
    memset(v, 0, s->dims * sizeof *v);
    for (uint64_t bits = g; bits; bits &= bits - 1) {
        const uint64_t *row =
            s->sobol_dir + (size_t)__builtin_ctzll(bits) * s->sobol_stride;
        for (unsigned d = 0; d < s->dims; d++)
            v[d] ^= row[d];
    }
}

static const uint64_t *gray_row(const qmc_seq *s, uint64_t i)
{
    return s->sobol_dir + (size_t)__builtin_ctzll(i + 1) * s->sobol_stride;
}

static void sobol_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    if (!cursor_is_shifted(s)) {
        raw_point(s, i, c);
        return;
    }
    uint64_t *a = slot(s, c, i), *b = slot(s, c, i + 1);
    raw_point(s, i, a);
    const uint64_t *row = i != UINT64_MAX ? gray_row(s, i) : NULL;
    for (unsigned d = 0; d < s->dims; d++) {
        uint64_t next = row ? a[d] ^ row[d] : 0; /* no point 2^64 */
        a[d] = ((a[d] >> 12) | SOBOL_ONE_BITS) ^ s->sobol_key52[d];
        b[d] = ((next >> 12) | SOBOL_ONE_BITS) ^ s->sobol_key52[d];
    }
}

/* The row taking point i to point i+2 in a shifted cursor:
 * D_ctz(e) ^ D_0 (shifted), e = the even one of i+1 and i+2, that is
 * (i+2) with bit 0 cleared. e = 0 (i >= 2^64 - 2: there is no point
 * i+2) reads row 63, and the slot it steps is never written out. */
static inline const uint64_t *pair_row(const qmc_seq *s, uint64_t i)
{
    uint64_t e = ((i + 2) & ~UINT64_C(1)) | (UINT64_C(1) << 63);
    return s->sobol_pair52 + (size_t)__builtin_ctzll(e) * s->sobol_stride;
}

/* Gray code: point i+1 differs from point i by the direction numbers of
 * the lowest set bit of i+1. This is the general step (any scrambling);
 * unscrambled and digit-shifted cursors take sobol_steps_* below. */
static void sobol_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                              int advance, double *x)
{
    if (cursor_is_shifted(s)) {
        uint64_t *w = slot(s, c, i);
        for (unsigned d = 0; d < s->dims; d++)
            x[d] = shifted_to_unit(w[d]);
        if (advance) {
            const uint64_t *row = pair_row(s, i);
            for (unsigned d = 0; d < s->dims; d++)
                w[d] ^= row[d];
        }
        return;
    }
    uint64_t *v = c;
    write_point(s, v, 0, s->dims, x);
    if (!advance)
        return;
    const uint64_t *row = gray_row(s, i);
    for (unsigned d = 0; d < s->dims; d++)
        v[d] ^= row[d];
}

/* The cursor step, unscrambled or digit-shifted: one pass over the
 * coordinates that writes the point and steps the Gray code. */
static void sobol_steps_generic(const qmc_seq *s, void *cursor, uint64_t i,
                                size_t count, double *restrict x)
{
    const unsigned n = s->dims;
    for (size_t k = 0; k < count; k++, i++, x += n) {
        uint64_t *restrict w = slot(s, cursor, i);
        const uint64_t *restrict row = pair_row(s, i);
        for (unsigned d = 0; d < n; d++) {
            x[d] = shifted_to_unit(w[d]);
            w[d] ^= row[d];
        }
    }
}

#if QMC__X86_DISPATCH
/* The same, four coordinates at a time over the padded rows: per group a
 * load, a subtraction, two stores and an XOR with the row. The last
 * partial group steps its padding lanes too (they exist in the cursor and
 * the rows) but writes only the coordinates that exist, with plain
 * 128- and 64-bit stores. */
static inline __attribute__((target("avx2"), always_inline)) void
sobol_group_avx2(uint64_t *w, const uint64_t *row, double *x, size_t d)
{
    const __m256d one = _mm256_set1_pd(1.0);
    __m256i a = _mm256_loadu_si256((const __m256i *)(const void *)(w + d));
    _mm256_storeu_pd(x + d, _mm256_sub_pd(_mm256_castsi256_pd(a), one));
    _mm256_storeu_si256(
        (__m256i *)(void *)(w + d),
        _mm256_xor_si256(
            a, _mm256_loadu_si256((const __m256i *)(const void *)(row + d))));
}

static inline __attribute__((target("avx2"), always_inline)) void
sobol_step_avx2(uint64_t *w, const uint64_t *row, unsigned n, double *x)
{
    const size_t full = n & ~(size_t)3;
    size_t d = 0;
    if (full & 4) {
        sobol_group_avx2(w, row, x, 0);
        d = 4;
    }
    for (; d < full; d += 8) { /* two groups a turn: less loop overhead */
        sobol_group_avx2(w, row, x, d);
        sobol_group_avx2(w, row, x, d + 4);
    }
    const unsigned rest = n - (unsigned)full;
    if (!rest)
        return;
    const __m256d one = _mm256_set1_pd(1.0);
    __m256i a = _mm256_loadu_si256((const __m256i *)(const void *)(w + full));
    __m256d y = _mm256_sub_pd(_mm256_castsi256_pd(a), one);
    _mm256_storeu_si256(
        (__m256i *)(void *)(w + full),
        _mm256_xor_si256(
            a, _mm256_loadu_si256((const __m256i *)(const void *)(row + full))));
    __m128d lo = _mm256_castpd256_pd128(y);
    if (rest == 1) {
        _mm_store_sd(x + full, lo);
        return;
    }
    _mm_storeu_pd(x + full, lo);
    if (rest == 3)
        _mm_store_sd(x + full + 2, _mm256_extractf128_pd(y, 1));
}

__attribute__((target("avx2"))) static void
sobol_steps_avx2(const qmc_seq *s, void *cursor, uint64_t i, size_t count,
                 double *x)
{
    for (size_t k = 0; k < count; k++, i++, x += s->dims)
        sobol_step_avx2(slot(s, cursor, i), pair_row(s, i), s->dims, x);
}

/* The whole of qmc_seq_next: one call, the step inlined; the fields it
 * reads sit side by side at the start of the handle. */
__attribute__((target("avx2"))) static qmc_status
sobol_next_avx2(qmc_seq *s, double *x)
{
    uint64_t i = s->cursor_index;
    if (i >= s->max_index)
        return qmc__seq_next_general(s, x);
    sobol_step_avx2(slot(s, s->cursor, i), pair_row(s, i), s->dims, x);
    s->cursor_index = i + 1;
    return QMC_OK;
}
#endif

static const qmc__seq_ops sobol_ops = {sobol_point, sobol_cursor_bytes,
                                       sobol_cursor_seek, sobol_cursor_next};

/* Direction numbers v_1..v_64 of one dimension, v_k = m_k 2^(64-k), the
 * m_k beyond the table's from the recurrence of the primitive polynomial
 * x^s + a_1 x^(s-1) + ... + a_(s-1) x + 1. */
static void direction_numbers(unsigned dim, const uint32_t *m, uint64_t *v)
{
    unsigned s = qmc__sobol_degree[dim];
    uint32_t a = qmc__sobol_poly[dim];
    if (s == 0) {
        for (unsigned k = 1; k <= 64; k++)
            v[k - 1] = UINT64_C(1) << (64 - k);
        return;
    }
    for (unsigned k = 1; k <= s; k++)
        v[k - 1] = (uint64_t)m[k - 1] << (64 - k);
    for (unsigned k = s + 1; k <= 64; k++) {
        uint64_t x = v[k - s - 1] ^ (v[k - s - 1] >> s);
        for (unsigned j = 1; j < s; j++)
            if ((a >> (s - 1 - j)) & 1u)
                x ^= v[k - j - 1];
        v[k - 1] = x;
    }
}

void qmc__sobol_use_portable(qmc_seq *s)
{
    s->next = NULL;
    if (s->steps)
        s->steps = sobol_steps_generic;
}

qmc_status qmc__sobol_init(qmc_seq *s)
{
    /* rows padded with zeros to whole vectors of 4 */
    s->sobol_stride = (s->dims + 3) & ~3u;
    s->sobol_dir = qmc__calloc(&s->alloc, (size_t)64 * s->sobol_stride,
                               sizeof *s->sobol_dir);
    s->sobol_key = qmc__calloc(&s->alloc, s->sobol_stride,
                               sizeof *s->sobol_key);
    if (!s->sobol_dir || !s->sobol_key)
        return QMC_ERR_OUT_OF_MEMORY;
    const uint32_t *m = qmc__sobol_m;
    for (unsigned d = 0; d < s->dims; d++) {
        uint64_t v[64];
        direction_numbers(d, m, v);
        m += qmc__sobol_degree[d];
        for (unsigned k = 0; k < 64; k++)
            s->sobol_dir[(size_t)k * s->sobol_stride + d] = v[k];
        s->sobol_key[d] = s->scramble == QMC_SCRAMBLE_NONE
                              ? 0
                              : qmc__hash3(s->seed, d, 0x534f42);
    }
    s->max_index = UINT64_MAX;
    s->ops = &sobol_ops;
    if (cursor_is_shifted(s)) {
        const size_t stride = s->sobol_stride, cells = (size_t)64 * stride;
        void *pair;
        s->sobol_pair52_mem = qmc__aligned_calloc(
            &s->alloc, cells * sizeof *s->sobol_pair52, &pair);
        s->sobol_pair52 = pair;
        s->sobol_key52 =
            qmc__malloc(&s->alloc, stride * sizeof *s->sobol_key52);
        if (!s->sobol_pair52_mem || !s->sobol_key52)
            return QMC_ERR_OUT_OF_MEMORY;
        /* row c >= 1: (D_0 ^ D_c) >> 12; row 0 is never read */
        for (size_t c = 1; c < 64; c++)
            for (size_t d = 0; d < stride; d++)
                s->sobol_pair52[c * stride + d] =
                    (s->sobol_dir[d] ^ s->sobol_dir[c * stride + d]) >> 12;
        for (unsigned d = 0; d < stride; d++)
            s->sobol_key52[d] = s->sobol_key[d] >> 12;
    }
    if (s->scramble != QMC_SCRAMBLE_OWEN) {
        s->steps = sobol_steps_generic;
#if QMC__X86_DISPATCH
        if (__builtin_cpu_supports("avx2")) {
            s->steps = sobol_steps_avx2;
            s->next = sobol_next_avx2;
        }
#endif
    }
    return QMC_OK;
}
