/*
 * Private parts of the sequence module.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_SEQ_INTERNAL_H
#define QMCGI_SEQ_INTERNAL_H

#include <stdint.h>
#include <string.h>

#include "common/internal.h"
#include "qmcgi/seq.h"

#define QMC__SEQ_MAX_DIMS_DIGITS 1024u  /* Halton, Hammersley, Faure      */
#define QMC__SEQ_MAX_DIMS_MC 65536u     /* drand48, EICG                  */
#define QMC__ONE_MINUS_EPS 0x1.fffffffffffffp-1

/* ---- 64-bit multiply, high half ---------------------------------------- */
#if defined(__SIZEOF_INT128__)
__extension__ typedef unsigned __int128 qmc__u128;
static inline uint64_t qmc__mulhi64(uint64_t a, uint64_t b)
{
    return (uint64_t)(((qmc__u128)a * b) >> 64);
}
#else
static inline uint64_t qmc__mulhi64(uint64_t a, uint64_t b)
{
    uint64_t a0 = (uint32_t)a, a1 = a >> 32, b0 = (uint32_t)b, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (uint32_t)p01 + (uint32_t)p10;
    return p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}
#endif

/* Division by a run-time constant d >= 2 without a divide instruction:
 * m = floor((2^64-1)/d) underestimates n/d by less than 1, so one
 * correction step gives the exact quotient for every 64-bit n. */
typedef struct qmc__divider {
    uint64_t d, m;
} qmc__divider;

static inline qmc__divider qmc__divider_make(uint64_t d)
{
    qmc__divider v = {d, UINT64_MAX / d};
    return v;
}

static inline uint64_t qmc__divmod(const qmc__divider *v, uint64_t n,
                                   uint64_t *rem)
{
    uint64_t q = qmc__mulhi64(n, v->m);
    uint64_t r = n - q * v->d;
    if (r >= v->d) { /* rare: a predictable branch keeps the chain short */
        q++;
        r -= v->d;
    }
    *rem = r;
    return q;
}

/* ---- coordinates made of base-b digits (Halton, Hammersley, Faure) ----
 *
 * A coordinate with digits d_0, d_1, ... (d_0 weighs 1/b) is assembled as
 *     (R + t) / b^K,   R = sum_{k<K} d_k b^(K-1-k)  (an exact integer),
 *                      t = sum_{k>=K} d_k b^(K-1-k) (< 1, Horner in double),
 * where b^K <= 2^52 is the largest such power. For indices below b^K this
 * is one correctly rounded division, so unscrambled values are the doubles
 * nearest to the exact radical inverses. The result is clamped below 1.
 * Scrambling replaces d_k by a permutation of it. R < 2^52 converts to
 * double with two vectorisable operations (qmc__u52_to_double).
 *
 * Unscrambled random access reads c digits at a time (b^c <= 4096) from a
 * table of their mirrored values, when c >= 2.
 */
#define QMC__MAX_DIGITS 64

typedef struct qmc__digit_dim {
    uint32_t base;
    uint32_t ndigits;   /* P: base-b digits of UINT64_MAX                  */
    uint32_t nlow;      /* K                                               */
    uint32_t perm_bits; /* bits of the permutation domain 2^bits >= base   */
    uint64_t bK_int;    /* b^K                                             */
    double bK;          /* b^K, exact                                      */
    double tail0;       /* t when all digits >= K are 0 (after scrambling) */
    uint64_t key;       /* scrambling key of this coordinate               */
    /* random digit permutations: the permutation of digit k < nlow at
     * perm[k * base ..], or NULL (then hashed on each call) */
    const uint16_t *perm;
    /* with perm: sum over k' >= k, k' < nlow of perm(k', 0) weight[k'],
     * the part of R of the digits above an index's highest */
    uint64_t perm_zero[QMC__MAX_DIGITS];
    qmc__divider div;
    uint32_t chunk;            /* c digits per table lookup, 0 = no table */
    qmc__divider chunk_div;    /* division by b^c                         */
    const uint16_t *chunk_rev; /* b^c entries: c digits of n, mirrored    */
    uint64_t weight[QMC__MAX_DIGITS]; /* b^(K-1-k) for k < K               */
} qmc__digit_dim;

#define QMC__CHUNK_TABLE_MAX 4096u

/* x86-64 with GCC or Clang: hot loops get an AVX2+FMA variant chosen at
 * run time; elsewhere the portable loop is the only one. */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define QMC__X86_DISPATCH 1
#include <immintrin.h>
#else
#define QMC__X86_DISPATCH 0
#endif

void qmc__digit_dim_init(qmc__digit_dim *dd, uint32_t base, uint64_t key,
                         qmc_scramble scramble);
/* The digits of n (all ndigits of them, leading zeros included). */
void qmc__digits_of(const qmc__digit_dim *dd, uint64_t n, uint32_t *digits);
/* Permuted digit k (digit-permutation scrambling). */
uint32_t qmc__permute_digit(const qmc__digit_dim *dd, uint32_t k,
                            uint32_t digit);
/* Tabulate the digit permutations of dd[0..n-1] (digit-permutation
 * scrambling only; the first coordinates up to a fixed budget, the rest
 * stay hashed) in s->perm_mem. */
qmc_status qmc__digit_perm_tables(qmc_seq *s, qmc__digit_dim *dd, unsigned n);
/* Assemble a coordinate from all its digits, applying the scramble. */
double qmc__digits_value(const qmc__digit_dim *dd, qmc_scramble scramble,
                         const uint32_t *digits);
/* The tail t of the assembly formula for the given digits (k >= K). */
double qmc__digits_tail(const qmc__digit_dim *dd, qmc_scramble scramble,
                        const uint32_t *digits);

/* The high twelve bits of the double 2^52 + R, R < 2^52. */
#define QMC__R_HIGH UINT64_C(0x4330000000000000)

/* R < 2^52 as a double, exactly: R becomes the mantissa of 2^52 + R
 * (R may carry the bits QMC__R_HIGH already). */
static inline double qmc__u52_to_double(uint64_t R)
{
    uint64_t b = R | QMC__R_HIGH;
    double y;
    memcpy(&y, &b, sizeof y);
    return y - 0x1p52;
}

static inline uint64_t qmc__reverse_bits64(uint64_t x)
{
    x = ((x >> 1) & UINT64_C(0x5555555555555555)) |
        ((x & UINT64_C(0x5555555555555555)) << 1);
    x = ((x >> 2) & UINT64_C(0x3333333333333333)) |
        ((x & UINT64_C(0x3333333333333333)) << 2);
    x = ((x >> 4) & UINT64_C(0x0f0f0f0f0f0f0f0f)) |
        ((x & UINT64_C(0x0f0f0f0f0f0f0f0f)) << 4);
    x = ((x >> 8) & UINT64_C(0x00ff00ff00ff00ff)) |
        ((x & UINT64_C(0x00ff00ff00ff00ff)) << 8);
    x = ((x >> 16) & UINT64_C(0x0000ffff0000ffff)) |
        ((x & UINT64_C(0x0000ffff0000ffff)) << 16);
    return (x >> 32) | (x << 32);
}

static inline double qmc__assemble(uint64_t R, double t, double bK)
{
    double v = (qmc__u52_to_double(R) + t) / bK;
    return v < QMC__ONE_MINUS_EPS ? v : QMC__ONE_MINUS_EPS;
}

/* ---- the handle -------------------------------------------------------- */

/* Unscrambled random access of a coordinate with a chunk table, for
 * indices below B^2 = b^(2c): R = rev[i mod B] w_(c-1) + rev[i / B]
 * w_(2c-1). rev NULL: no table (or base 2). */
typedef struct qmc__halton_ra {
    const uint16_t *rev;
    uint64_t B, w1, w2;
} qmc__halton_ra;

/* The constants of the unscrambled Halton cursor step of coordinates
 * 4g .. 4g+3 side by side (w_k = b^(K-1-k)), so that the vector loop walks
 * one pointer. Coordinate 0 (base 2) is stepped apart: its w0, d0, c1 and
 * c2 are 0 and its wraps are INT64_MAX, so the loop leaves it alone. 288
 * bytes, every array on a 32-byte boundary. */
typedef struct qmc__halton_group {
    double inv_bK[4];  /* RN(1/b^K)                                     */
    double bK[4];      /* b^K                                           */
    /* in the cursor's form of R, 2^52 + R (see digits.c) */
    uint64_t wrap0[4]; /* b^K - w_0 - 1: R above it, digit 0 wraps      */
    uint64_t wrap1[4]; /* b^K - w_1 - 1: R above it, digits 0, 1 wrap   */
    uint64_t wrap2[4]; /* b^K - w_2 - 1: R above it, digits 0 .. 2 wrap */
    uint64_t w0[4];    /* w_0, added when digit 0 does not wrap         */
    uint64_t d0[4];    /* w_1 - (b-1) w_0, added when it wraps          */
    uint64_t c1[4];    /* w_2 - b w_1, added too when digit 1 wraps     */
    uint64_t c2[4];    /* w_3 - b w_2, added too when digit 2 wraps     */
} qmc__halton_group;

/* Unscrambled random access of four coordinates at once (AVX2), for
 * indices below every lane's B^3: i = r_0 + B r_1 + B^2 q_2 (r_0, r_1 <
 * B, q_2 < B), R = rev[r_0] w1 + rev[r_1] w2 + rev[q_2] w3 (w_k the
 * weights of the last digit of each chunk), and the quotient R / b^K.
 * Base 2 has a 12-bit table of its own here, and a base without a chunk
 * table (c = 1, B = b) reads a shared table of m -> m. 256 bytes. */
typedef struct qmc__halton_ra4 {
    double B[4];      /* b^c                                          */
    double invB[4];   /* the smallest double >= 1/B                   */
    double off[4];    /* where the lane's table starts in halton_rev  */
    double w1[4];     /* b^(K-c)                                      */
    double w2[4];     /* b^(K-2c)                                     */
    double w3[4];     /* b^(K-3c)                                     */
    double inv_bK[4]; /* RN(1/b^K)                                    */
    double bK[4];     /* b^K                                          */
} qmc__halton_ra4;

#define QMC__ALIGN 64 /* cache line: cursors and tables start on one */

/* bytes zeroed bytes starting on a QMC__ALIGN boundary: *aligned gets the
 * start, the return value is the block to free (NULL: out of memory). */
void *qmc__aligned_calloc(const qmc__alloc *a, size_t bytes, void **aligned);

typedef struct qmc__seq_ops {
    /* coordinates first .. first+count-1 of point i into x[0..count-1]
     * (index and range already checked) */
    void (*point)(const qmc_seq *s, uint64_t i, unsigned first,
                  unsigned count, double *x);
    /* bytes of a cursor */
    size_t (*cursor_bytes)(const qmc_seq *s);
    /* set a cursor to point i */
    void (*cursor_seek)(const qmc_seq *s, void *cursor, uint64_t i);
    /* write point i (the cursor's) to x; then, if advance, move to i+1 */
    void (*cursor_next)(const qmc_seq *s, void *cursor, uint64_t i,
                        int advance, double *x);
} qmc__seq_ops;

struct qmc_seq {
    /* the fields qmc_seq_next reads on every call, side by side */
    /* the whole of qmc_seq_next, called with s and x checked: the kind's
     * fast path, or qmc__seq_next_general (set by qmc_seq_create when
     * the kind's init leaves it NULL) */
    qmc_status (*next)(struct qmc_seq *s, double *x);
    void *cursor;         /* QMC__ALIGN-aligned inside cursor_mem        */
    uint64_t cursor_index;
    uint64_t max_index;
    unsigned dims;
    unsigned sobol_stride; /* dims rounded up to a multiple of 4         */
    /* Sobol', unscrambled and digit-shifted (see sobol.c): the table T of
     * the low sobol_low_bits bits of the Gray code, 52- and 32-bit */
    uint64_t *sobol_low52;
    uint32_t *sobol_low32;
    unsigned sobol_low_mask;  /* 2^sobol_low_bits - 1                    */
    unsigned sobol_stride8;   /* dims rounded up to a multiple of 8      */
    unsigned sobol_low_bits;
    uint64_t sobol_limit32;   /* the 32-bit form below it: 2^32 or 0     */
    uint32_t *sobol_dir32;    /* 32 rows: top words of D_0..D_31         */

    qmc__alloc alloc;
    const qmc__seq_ops *ops;
    qmc_seq_kind kind;
    qmc_scramble scramble;
    uint64_t seed;

    /* Halton, Hammersley, Faure: coordinates first_digit_coord.. dims-1 */
    qmc__digit_dim *dd;
    /* Halton, Hammersley: the hot fields of dd[] side by side, so that the
     * cursor's loops run over plain arrays; and the chunk tables */
    void *halton_mem;
    double *halton_bK, *halton_inv_bK; /* b^K and its rounded reciprocal */
    /* B = b^c, the first divisor of unscrambled random access (c digits
     * of a chunk table, or 1), and RN(1/B) */
    double *halton_sB, *halton_sinv;
    struct qmc__halton_ra *halton_ra; /* per digit coordinate            */
    /* the constants of the unscrambled cursor step, four coordinates a
     * group (see qmc__halton_group) */
    struct qmc__halton_group *halton_grp;
    uint64_t *halton_bK_int; /* b^K                                      */
    uint64_t halton_min_bK;  /* the smallest b^K of the coordinates      */
    uint64_t halton_fast_limit; /* halton_min_bK - 1: the fast cursor
                                 * step below it (see digits.c)          */
    /* the unscrambled cursor step, chosen for the CPU at creation */
    void (*halton_step)(const struct qmc_seq *s, void *cursor, uint64_t i,
                        double *y);
    /* q[k], r[k] = i / B and i mod B of digit coordinates j0.. */
    void (*halton_split)(const struct qmc_seq *s, uint64_t i, unsigned j0,
                         unsigned n, uint64_t *q, uint64_t *r);
    /* random access of the groups of four digit coordinates g.. < ng
     * (qmc__halton_ra4) into y + 4g, up to the first whose lanes' B^3
     * is not above i: returns that group (or ng); NULL without AVX2 */
    unsigned (*halton_ra4_run)(const struct qmc_seq *s, uint64_t i,
                               unsigned g, unsigned ng, double *y);
    struct qmc__halton_ra4 *halton_ra4;
    const uint16_t *halton_rev; /* every chunk table, one after another */
    unsigned halton_ra4_groups;
    uint64_t *halton_ra4_lim; /* per group: the smallest B^2, B^3        */
    /* y[k] = R[k] / b^K of digit coordinates j0.. (random access) */
    void (*halton_assemble)(const struct qmc_seq *s, const uint64_t *R,
                            unsigned j0, unsigned n, double *y);
    unsigned first_digit_coord;
    uint64_t point_count; /* Hammersley's N */
    double inv_count;
    uint32_t *faure_c;    /* dims matrices P x P: C_j(k,l) at [j][k][l]  */
    uint16_t *perm_mem;   /* the digit permutations of dd[] (perm)       */

    /* Sobol' */
    uint64_t *sobol_dir;  /* 64 x stride, [bit][dim]                     */
    uint64_t *sobol_key;  /* per dim: XOR mask or Owen seed              */
    uint64_t *sobol_key52; /* the same >> 12 (not Owen)                  */
    void *sobol_low_mem;   /* the block of low52, low32 and dir32        */

    /* EICG */
    uint64_t *eicg_a, *eicg_b;

    /* write points i..i+count-1 of the cursor (at i) to x and advance it
     * to i+count (<= max_index): the fast path of qmc_seq_next and
     * qmc_seq_points when the kind has one, else NULL */
    void (*steps)(const struct qmc_seq *s, void *cursor, uint64_t i,
                  size_t count, double *x);

    /* the cursor of qmc_seq_next (s->cursor, s->cursor_index) */
    void *cursor_mem;
    int cursor_done;
};

/* Switch s to the portable loops (for the tests: the CPU-specific ones
 * must give the same bits). */
void qmc__seq_use_portable(qmc_seq *s);
void qmc__halton_use_portable(qmc_seq *s);
void qmc__sobol_use_portable(qmc_seq *s);

/* qmc_seq_next without the kind's fast path (s and x already checked). */
qmc_status qmc__seq_next_general(qmc_seq *s, double *x);

/* Per-kind set-up, called by qmc_seq_create after the common fields. */
qmc_status qmc__halton_init(qmc_seq *s);
qmc_status qmc__faure_init(qmc_seq *s);
qmc_status qmc__sobol_init(qmc_seq *s);
qmc_status qmc__drand48_init(qmc_seq *s);
qmc_status qmc__eicg_init(qmc_seq *s);

/* The n-th prime (n >= 0: 2, 3, 5, ...) for n < QMC__SEQ_MAX_DIMS_DIGITS. */
uint32_t qmc__prime(unsigned n);
/* The smallest prime >= n (n >= 1). */
uint32_t qmc__next_prime(uint32_t n);

#endif
