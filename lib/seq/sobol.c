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

/* The exponent bits of 1.0: a value v in the 52-bit form of the cursor
 * (below) is the double ((v ^ key) >> 12) | SOBOL_ONE_BITS in [1, 2);
 * shifted_to_unit takes it to [0, 1). */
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

/* The cursor. Owen: the raw values v of point i, stride words.
 *
 * Unscrambled and digit-shifted: point i is split by the bits of its Gray
 * code g = i ^ (i >> 1), the low L bits (L = sobol_low_bits) and the
 * others: x_i = H(i >> L) ^ T[g mod 2^L], where T[m] is the XOR of the
 * direction numbers of the bits of m (a table of 2^L rows made at
 * creation) and H the XOR of those of the bits of g from L on, which
 * depends on i >> L only. The cursor holds H, so a step reads H and a row
 * of T and writes the point; only one step in 2^L changes H (by the
 * direction number of bit ctz(i+1) >= L). The steps in between store
 * nothing but the point, and no step waits for a value the step before
 * it stored (but for the index).
 *
 * H is held in one of two forms:
 * - 32-bit, unscrambled below 2^32: there only v_1..v_32 are used, whose
 *   low 32 bits are 0, so a coordinate is its top 32 bits u times 2^-32,
 *   exactly. u sits in the low word of a double whose high word is that
 *   of 2^20 (one unpack): that double is 2^20 + u 2^-32, and subtracting
 *   2^20 is exact. The unpack takes words 0,1,4,5 and 2,3,6,7
 *   of eight, so the words of each eight coordinates are stored in that
 *   order (lane32). H32, T32 and the direction numbers D32 of the
 *   updates have dims rounded up to 8 words a row, padding 0.
 * - 52-bit, otherwise: the double bits of 1 + ((v ^ key) >> 12) 2^-52,
 *   that is ((v ^ key) >> 12) | 1.0's exponent (key applied to H), with
 *   T52 = T >> 12: a coordinate is then one subtraction of 1.0, the same
 *   bits as bits_to_unit(v ^ key). Rows of sobol_stride words.
 * The form is the 32-bit one exactly when i < sobol_limit32 (2^32
 * unscrambled, 0 digit-shifted); the step from 2^32 - 1 to 2^32 sets the
 * 52-bit H afresh. The 32-bit H is at the start of the cursor, the 52-bit
 * one on the first cache line after it. */
#define SOBOL_LIMIT32 (UINT64_C(1) << 32)

static inline size_t stride8(const qmc_seq *s) { return s->sobol_stride8; }

/* The word of coordinate d in a 32-bit row: bits 1 and 2 swapped. */
static inline size_t lane32(size_t d)
{
    return (d & ~(size_t)7) | (d & 1) | ((d & 2) << 1) | ((d & 4) >> 1);
}

static size_t h52_offset(const qmc_seq *s)
{
    return (stride8(s) * sizeof(uint32_t) + QMC__ALIGN - 1) &
           ~(size_t)(QMC__ALIGN - 1);
}

static size_t sobol_cursor_bytes(const qmc_seq *s)
{
    if (!cursor_is_shifted(s))
        return (size_t)s->sobol_stride * sizeof(uint64_t);
    return h52_offset(s) + (size_t)s->sobol_stride * sizeof(uint64_t);
}

static inline uint32_t *cursor_h32(void *c) { return c; }

static inline uint64_t *cursor_h52(const qmc_seq *s, void *c)
{
    return (uint64_t *)(void *)((unsigned char *)c + h52_offset(s));
}

/* The row of T for point i. */
static inline size_t low_row(const qmc_seq *s, uint64_t i)
{
    return (size_t)((i ^ (i >> 1)) & s->sobol_low_mask);
}

static void raw_point(const qmc_seq *s, uint64_t g, uint64_t *v)
{
    memset(v, 0, s->dims * sizeof *v);
    for (uint64_t bits = g; bits; bits &= bits - 1) {
        const uint64_t *row =
            s->sobol_dir + (size_t)__builtin_ctzll(bits) * s->sobol_stride;
        for (unsigned d = 0; d < s->dims; d++)
            v[d] ^= row[d];
    }
}

/* H of point i, in the form i takes. */
static void set_high(const qmc_seq *s, void *c, uint64_t i)
{
    const uint64_t g = (i ^ (i >> 1)) & ~(uint64_t)s->sobol_low_mask;
    if (i < s->sobol_limit32) {
        uint32_t *h = cursor_h32(c);
        memset(h, 0, stride8(s) * sizeof *h);
        for (uint64_t bits = g; bits; bits &= bits - 1) {
            const uint32_t *row =
                s->sobol_dir32 + (size_t)__builtin_ctzll(bits) * stride8(s);
            for (size_t d = 0; d < stride8(s); d++)
                h[d] ^= row[d];
        }
        return;
    }
    uint64_t *h = cursor_h52(s, c);
    raw_point(s, g, h);
    for (unsigned d = 0; d < s->dims; d++)
        h[d] = ((h[d] >> 12) | SOBOL_ONE_BITS) ^ s->sobol_key52[d];
}

static void sobol_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    if (!cursor_is_shifted(s)) {
        raw_point(s, i ^ (i >> 1), c);
        return;
    }
    set_high(s, c, i);
}

/* H from point i to point i+1, when i+1 starts a block of 2^L: bit
 * ctz(i+1) >= L of the Gray code flips. */
static void advance_high_generic(const qmc_seq *s, void *c, uint64_t i)
{
    const uint64_t j = i + 1;
    const unsigned b = (unsigned)__builtin_ctzll(j);
    if (j < s->sobol_limit32) {
        uint32_t *h = cursor_h32(c);
        const uint32_t *row = s->sobol_dir32 + (size_t)b * stride8(s);
        for (size_t d = 0; d < stride8(s); d++)
            h[d] ^= row[d];
    } else if (j == s->sobol_limit32) {
        set_high(s, c, j);
    } else {
        uint64_t *h = cursor_h52(s, c);
        const uint64_t *row = s->sobol_dir + (size_t)b * s->sobol_stride;
        for (unsigned d = 0; d < s->dims; d++)
            h[d] ^= row[d] >> 12;
    }
}

static void put_generic(const qmc_seq *s, void *c, uint64_t i, double *x)
{
    const size_t m = low_row(s, i);
    if (i < s->sobol_limit32) {
        const uint32_t *h = cursor_h32(c), *t = s->sobol_low32 + m * stride8(s);
        for (unsigned d = 0; d < s->dims; d++) {
            size_t l = lane32(d);
            x[d] = (double)(h[l] ^ t[l]) * 0x1p-32;
        }
        return;
    }
    const uint64_t *h = cursor_h52(s, c),
                   *t = s->sobol_low52 + m * s->sobol_stride;
    for (unsigned d = 0; d < s->dims; d++)
        x[d] = shifted_to_unit(h[d] ^ t[d]);
}

static const uint64_t *gray_row(const qmc_seq *s, uint64_t i)
{
    return s->sobol_dir + (size_t)__builtin_ctzll(i + 1) * s->sobol_stride;
}

/* Gray code: point i+1 differs from point i by the direction numbers of
 * the lowest set bit of i+1. This is the general step (any scrambling);
 * unscrambled and digit-shifted cursors take sobol_steps_* below. */
static void sobol_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                              int advance, double *x)
{
    if (cursor_is_shifted(s)) {
        put_generic(s, c, i, x);
        if (advance && ((i + 1) & s->sobol_low_mask) == 0)
            advance_high_generic(s, c, i);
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

/* The cursor steps, unscrambled or digit-shifted, portable. */
static void sobol_steps_generic(const qmc_seq *s, void *cursor, uint64_t i,
                                size_t count, double *restrict x)
{
    for (size_t k = 0; k < count; k++, i++, x += s->dims) {
        put_generic(s, cursor, i, x);
        if (((i + 1) & s->sobol_low_mask) == 0)
            advance_high_generic(s, cursor, i);
    }
}

#if QMC__X86_DISPATCH
/* The first rest (1..4) doubles of y to x. */
static inline __attribute__((target("avx2"), always_inline)) void
store_first(double *x, __m256d y, unsigned rest)
{
    if (rest == 4) {
        _mm256_storeu_pd(x, y);
        return;
    }
    __m128d lo = _mm256_castpd256_pd128(y);
    if (rest == 1) {
        _mm_store_sd(x, lo);
        return;
    }
    _mm_storeu_pd(x, lo);
    if (rest == 3)
        _mm_store_sd(x + 2, _mm256_extractf128_pd(y, 1));
}

#define QMC__LD(p) _mm256_loadu_si256((const __m256i *)(const void *)(p))

/* Eight coordinates d.. of the 32-bit form: two loads, an XOR, two
 * unpacks, two subtractions. */
#define QMC__PUT32(d)                                                        \
    do {                                                                     \
        __m256i a_ = _mm256_xor_si256(QMC__LD(h + (d)), QMC__LD(t + (d)));   \
        _mm256_storeu_pd(x + (d),                                            \
                         _mm256_sub_pd(_mm256_castsi256_pd(                  \
                                           _mm256_unpacklo_epi32(a_, hw)),   \
                                       two20));                              \
        _mm256_storeu_pd(x + (d) + 4,                                        \
                         _mm256_sub_pd(_mm256_castsi256_pd(                  \
                                           _mm256_unpackhi_epi32(a_, hw)),   \
                                       two20));                              \
    } while (0)

/* Point i from the 32-bit H and T row t, sixteen coordinates a turn. */
static inline __attribute__((target("avx2"), always_inline)) void
put32_avx2(const uint32_t *h, const uint32_t *t, unsigned n, double *x)
{
    const __m256i hw = _mm256_set1_epi32(0x41300000); /* 2^20's high word */
    const __m256d two20 = _mm256_set1_pd(0x1p20);
    size_t d = 0;
    for (; d + 16 <= n; d += 16) {
        QMC__PUT32(d);
        QMC__PUT32(d + 8);
    }
    if (n & 8) {
        QMC__PUT32(d);
        d += 8;
    }
    const unsigned rest = n & 7;
    if (!rest)
        return;
    __m256i a = _mm256_xor_si256(QMC__LD(h + d), QMC__LD(t + d));
    __m256d lo =
        _mm256_sub_pd(_mm256_castsi256_pd(_mm256_unpacklo_epi32(a, hw)), two20);
    if (rest <= 4) {
        store_first(x + d, lo, rest);
        return;
    }
    _mm256_storeu_pd(x + d, lo);
    store_first(
        x + d + 4,
        _mm256_sub_pd(_mm256_castsi256_pd(_mm256_unpackhi_epi32(a, hw)), two20),
        rest - 4);
}
#undef QMC__PUT32

/* Point i from the 52-bit H and T row t: per four coordinates two loads,
 * an XOR, a subtraction and a store. */
static inline __attribute__((target("avx2"), always_inline)) void
put52_avx2(const uint64_t *h, const uint64_t *t, unsigned n, double *x)
{
    const __m256d one = _mm256_set1_pd(1.0);
#define QMC__PUT52(d)                                                        \
    _mm256_storeu_pd(x + (d),                                                \
                     _mm256_sub_pd(_mm256_castsi256_pd(_mm256_xor_si256(     \
                                       QMC__LD(h + (d)), QMC__LD(t + (d)))), \
                                   one))
    size_t d = 0;
    for (; d + 8 <= n; d += 8) {
        QMC__PUT52(d);
        QMC__PUT52(d + 4);
    }
    if (n & 4) {
        QMC__PUT52(d);
        d += 4;
    }
#undef QMC__PUT52
    if (n & 3) {
        __m256i a = _mm256_xor_si256(QMC__LD(h + d), QMC__LD(t + d));
        store_first(x + d, _mm256_sub_pd(_mm256_castsi256_pd(a), one), n & 3);
    }
}

/* advance_high_generic with whole vectors: the next step loads H with
 * 256-bit loads, and a load that spans several smaller stores is not
 * forwarded from them (it waits until they reach the cache, many times
 * the cost of a step). */
__attribute__((target("avx2"), noinline)) static void
advance_high_avx2(const qmc_seq *s, void *c, uint64_t i)
{
    const uint64_t j = i + 1;
    const unsigned b = (unsigned)__builtin_ctzll(j);
    if (j < s->sobol_limit32) {
        uint32_t *h = cursor_h32(c);
        const uint32_t *row = s->sobol_dir32 + (size_t)b * stride8(s);
        for (size_t d = 0; d < stride8(s); d += 8)
            _mm256_storeu_si256((__m256i *)(void *)(h + d),
                                _mm256_xor_si256(QMC__LD(h + d),
                                                 QMC__LD(row + d)));
    } else if (j == s->sobol_limit32) {
        set_high(s, c, j); /* once */
    } else {
        uint64_t *h = cursor_h52(s, c);
        const uint64_t *row = s->sobol_dir + (size_t)b * s->sobol_stride;
        for (size_t d = 0; d < s->sobol_stride; d += 4)
            _mm256_storeu_si256(
                (__m256i *)(void *)(h + d),
                _mm256_xor_si256(QMC__LD(h + d),
                                 _mm256_srli_epi64(QMC__LD(row + d), 12)));
    }
}

static inline __attribute__((target("avx2,fma"), always_inline)) void
step_avx2(const qmc_seq *s, void *c, uint64_t i, double *x)
{
    const size_t m = low_row(s, i);
    if (i < s->sobol_limit32)
        put32_avx2(cursor_h32(c), s->sobol_low32 + m * stride8(s), s->dims,
                   x);
    else
        put52_avx2(cursor_h52(s, c), s->sobol_low52 + m * s->sobol_stride,
                   s->dims, x);
    if (__builtin_expect(((i + 1) & s->sobol_low_mask) == 0, 0))
        advance_high_avx2(s, c, i);
}

__attribute__((target("avx2,fma"))) static void
sobol_steps_avx2(const qmc_seq *s, void *cursor, uint64_t i, size_t count,
                 double *x)
{
    for (size_t k = 0; k < count; k++, i++, x += s->dims)
        step_avx2(s, cursor, i, x);
}

/* The end of a qmc_seq_next that ends a block, out of line and as a
 * tail call, so that the common steps save no registers. */
__attribute__((target("avx2"), noinline)) static qmc_status
next_advance_avx2(qmc_seq *s, uint64_t i)
{
    advance_high_avx2(s, s->cursor, i);
    return QMC_OK;
}

/* The whole of qmc_seq_next: one call, the step inlined; the fields it
 * reads sit side by side at the start of the handle. Digit-shifted, and
 * unscrambled from 2^32 on: the 52-bit form. */
__attribute__((target("avx2,fma"))) static qmc_status
sobol_next52_avx2(qmc_seq *s, double *x)
{
    const uint64_t i = s->cursor_index;
    if (i >= s->max_index)
        return qmc__seq_next_general(s, x);
    put52_avx2(cursor_h52(s, s->cursor),
               s->sobol_low52 + low_row(s, i) * s->sobol_stride, s->dims, x);
    s->cursor_index = i + 1;
    if (__builtin_expect(((i + 1) & s->sobol_low_mask) == 0, 0))
        return next_advance_avx2(s, i);
    return QMC_OK;
}

/* Unscrambled: the 32-bit form below 2^32 (i < 2^32 < max_index). */
__attribute__((target("avx2,fma"))) static qmc_status
sobol_next32_avx2(qmc_seq *s, double *x)
{
    const uint64_t i = s->cursor_index;
    if (i >= SOBOL_LIMIT32)
        return sobol_next52_avx2(s, x);
    put32_avx2(cursor_h32(s->cursor),
               s->sobol_low32 + low_row(s, i) * stride8(s), s->dims, x);
    s->cursor_index = i + 1;
    if (__builtin_expect(((i + 1) & s->sobol_low_mask) == 0, 0))
        return next_advance_avx2(s, i);
    return QMC_OK;
}
#undef QMC__LD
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
    s->next = qmc__seq_next_general;
    if (s->steps)
        s->steps = sobol_steps_generic;
}

/* Bits L of the table T: 2^L rows of the 52-bit form within
 * SOBOL_LOW_BYTES, 1 <= L <= SOBOL_LOW_BITS_MAX. */
#define SOBOL_LOW_BITS_MAX 5u
#define SOBOL_LOW_BYTES 16384u

static unsigned low_bits(const qmc_seq *s)
{
    const size_t row = (size_t)s->sobol_stride * sizeof(uint64_t);
    unsigned L = 1;
    while (L < SOBOL_LOW_BITS_MAX && (row << (L + 1)) <= SOBOL_LOW_BYTES)
        L++;
    return L;
}

/* T52, and for the unscrambled kind T32 and D32 (rows 0..31 of the
 * direction numbers' top words), in one block, each on a cache line. */
static qmc_status low_tables(qmc_seq *s)
{
    const unsigned L = low_bits(s);
    const size_t rows = (size_t)1 << L, st = s->sobol_stride, s8 = stride8(s);
    const int narrow = s->scramble == QMC_SCRAMBLE_NONE;
    const size_t bytes52 = rows * st * sizeof(uint64_t); /* 32-byte rows */
    const size_t bytes32 = (rows + 32) * s8 * sizeof(uint32_t);
    const size_t off32 = (bytes52 + QMC__ALIGN - 1) & ~(size_t)(QMC__ALIGN - 1);
    void *start;
    s->sobol_low_mem = qmc__aligned_calloc(
        &s->alloc, narrow ? off32 + bytes32 : bytes52, &start);
    if (!s->sobol_low_mem)
        return QMC_ERR_OUT_OF_MEMORY;
    s->sobol_low_bits = L;
    s->sobol_low_mask = (unsigned)rows - 1;
    s->sobol_low52 = start;
    for (size_t m = 1; m < rows; m++) { /* row m = row m & (m-1) ^ D_ctz(m) */
        const uint64_t *prev = s->sobol_low52 + (m & (m - 1)) * st;
        const uint64_t *dir =
            s->sobol_dir + (size_t)__builtin_ctzll(m) * st;
        for (size_t d = 0; d < st; d++)
            s->sobol_low52[m * st + d] = prev[d] ^ (dir[d] >> 12);
    }
    if (!narrow)
        return QMC_OK;
    s->sobol_limit32 = SOBOL_LIMIT32;
    s->sobol_low32 = (uint32_t *)(void *)((unsigned char *)start + off32);
    s->sobol_dir32 = s->sobol_low32 + rows * s8;
    for (size_t b = 0; b < 32; b++)
        for (size_t d = 0; d < s->dims; d++)
            s->sobol_dir32[b * s8 + lane32(d)] =
                (uint32_t)(s->sobol_dir[b * st + d] >> 32);
    for (size_t m = 0; m < rows; m++)
        for (size_t d = 0; d < s->dims; d++) /* the top word of T[m] */
            s->sobol_low32[m * s8 + lane32(d)] =
                (uint32_t)(s->sobol_low52[m * st + d] >> 20);
    return QMC_OK;
}

qmc_status qmc__sobol_init(qmc_seq *s)
{
    /* rows padded with zeros to whole vectors of 4 */
    s->sobol_stride = (s->dims + 3) & ~3u;
    s->sobol_stride8 = (s->dims + 7) & ~7u;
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
        s->sobol_key52 = qmc__malloc(
            &s->alloc, (size_t)s->sobol_stride * sizeof *s->sobol_key52);
        if (!s->sobol_key52)
            return QMC_ERR_OUT_OF_MEMORY;
        for (unsigned d = 0; d < s->sobol_stride; d++)
            s->sobol_key52[d] = s->sobol_key[d] >> 12;
        qmc_status st = low_tables(s);
        if (st != QMC_OK)
            return st;
        s->steps = sobol_steps_generic;
#if QMC__X86_DISPATCH
        if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
            s->steps = sobol_steps_avx2;
            s->next = s->sobol_limit32 ? sobol_next32_avx2 : sobol_next52_avx2;
        }
#endif
    }
    return QMC_OK;
}
