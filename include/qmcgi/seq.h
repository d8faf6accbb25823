/*
 * libqmcgi: low-discrepancy sequences (paper section 2).
 *
 * A qmc_seq is a point sequence in [0,1)^dims: Halton, Hammersley, Faure and
 * Sobol' (low discrepancy, optionally scrambled), and two Monte Carlo
 * baselines, drand48 and an explicit inversive congruential generator.
 * Point i is available two ways that give bit-identical values:
 *
 *   - random access, qmc_seq_point(s, i, x): const, reentrant, safe to call
 *     from many threads on one handle;
 *   - a cursor, qmc_seq_next / qmc_seq_seek: fast incremental generation
 *     (Gray code for Sobol', digit-carry for Halton and Faure), one cursor
 *     per handle, so one thread at a time per handle.
 *
 * Every coordinate is strictly inside [0,1): never 1.0, never NaN.
 *
 * Lifecycle:
 *     qmc_seq *s;
 *     if (qmc_seq_create(&s, QMC_SEQ_SOBOL, 16, NULL) != QMC_OK) ...;
 *     double x[16];
 *     while (...) qmc_seq_next(s, x);
 *     qmc_seq_destroy(s);
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_SEQ_H
#define QMCGI_SEQ_H

#include "qmcgi/common.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A sequence (opaque). */
typedef struct qmc_seq qmc_seq;

/* The kinds of sequence. Values are pinned; more may be appended. */
typedef enum qmc_seq_kind {
    /* Radical inverses in the first `dims` primes. Infinite; any 64-bit
     * index. Point 0 is the origin. Up to 1024 dimensions. */
    QMC_SEQ_HALTON = 0,
    /* Finite set of N points (options.point_count): coordinate 0 is i/N,
     * the others are Halton's in bases 2, 3, 5, ... Indices >= N give
     * QMC_ERR_RANGE. Up to 1024 dimensions. */
    QMC_SEQ_HAMMERSLEY = 1,
    /* Faure's (0,s)-sequence in base b = the smallest prime >= dims (b >= 2),
     * generator matrices = powers of the Pascal matrix mod b. Every block
     * of b^m consecutive points starting at a multiple of b^m is a
     * (0,m,s)-net. Up to 1024 dimensions. */
    QMC_SEQ_FAURE = 2,
    /* Sobol' with Joe and Kuo's new-joe-kuo-6.21201 direction numbers, in
     * Gray-code order (as Joe and Kuo's sobol.cc and SciPy). 64-bit
     * direction numbers, so any 64-bit index; coordinates carry 52 bits.
     * Point 0 is the origin. Up to 1024 dimensions. */
    QMC_SEQ_SOBOL = 3,
    /* Monte Carlo baseline: glibc's drand48, bit-identical for the same
     * seed (srand48(seed), low 32 bits). Point i is the outputs
     * i*dims ... i*dims+dims-1 of that one stream. */
    QMC_SEQ_DRAND48 = 4,
    /* Monte Carlo baseline: Eichenauer-Herrmann's explicit inversive
     * congruential generator x_n = inv(a*n + b) mod p with the Mersenne
     * prime p = 2^61 - 1, one independent stream (own a, b) per
     * dimension, derived from the seed. The period is p: indices 0 .. p-1. */
    QMC_SEQ_EICG = 5
} qmc_seq_kind;

/* Randomisations of the digits (seeded by options.seed, reproducible). */
typedef enum qmc_scramble {
    /* The textbook sequence. */
    QMC_SCRAMBLE_NONE = 0,
    /* One random permutation of the digits 0..b-1 per dimension and digit
     * position (pbrt-v4's PermuteDigits). In base 2 a permutation of {0,1}
     * is a flip or not, so for Sobol' this is a random digital shift.
     * Halton, Hammersley (all coordinates but i/N), Faure, Sobol'. */
    QMC_SCRAMBLE_DIGIT_PERMUTATION = 1,
    /* Owen's nested uniform scrambling: the permutation of a digit depends
     * on all the digits before it. Hash-based (Burley 2020) in base 2 for
     * Sobol'; by hashed permutations of 0..b-1 in any base for Halton,
     * Hammersley and Faure. */
    QMC_SCRAMBLE_OWEN = 2
} qmc_scramble;

/* Options of qmc_seq_create. Fill with qmc_seq_options_default() first. */
typedef struct qmc_seq_options {
    size_t struct_size;       /* sizeof(qmc_seq_options), set by _default  */
    qmc_scramble scramble;    /* default QMC_SCRAMBLE_NONE                  */
    uint64_t seed;            /* scrambling seed / MC seed; default 0       */
    uint64_t point_count;     /* Hammersley's N (1 <= N <= 2^53); default 0
                                 which Hammersley refuses                  */
    const qmc_allocator *allocator; /* NULL: malloc/free                     */
} qmc_seq_options;

/* Fill *opt with the defaults. NULL is a no-op. Thread-safe. */
QMC_API void qmc_seq_options_default(qmc_seq_options *opt);

/* Create a sequence of `kind` in `dims` dimensions.
 * opt may be NULL (defaults). On success *out owns the sequence; free it
 * with qmc_seq_destroy. On failure *out is NULL.
 * Errors: QMC_ERR_INVALID_ARG (out NULL, unknown kind, dims 0 or above
 * qmc_seq_max_dims(kind), bad options, a scramble the kind does not have,
 * Hammersley without a valid point_count), QMC_ERR_OUT_OF_MEMORY. Thread-safe (no shared state). */
QMC_API qmc_status qmc_seq_create(qmc_seq **out, qmc_seq_kind kind,
                                  unsigned dims, const qmc_seq_options *opt);

/* Free a sequence. NULL is a no-op. */
QMC_API void qmc_seq_destroy(qmc_seq *s);

/* Largest dims qmc_seq_create accepts for kind; 0 for an unknown kind. */
QMC_API unsigned qmc_seq_max_dims(qmc_seq_kind kind);

/* Dimensions, kind, scramble and the largest valid index of a sequence.
 * Thread-safe. */
QMC_API unsigned qmc_seq_dims(const qmc_seq *s);
QMC_API qmc_seq_kind qmc_seq_get_kind(const qmc_seq *s);
QMC_API qmc_scramble qmc_seq_get_scramble(const qmc_seq *s);
QMC_API uint64_t qmc_seq_max_index(const qmc_seq *s);

/* Point `index` into x[0..dims-1] (random access).
 * Errors: QMC_ERR_INVALID_ARG (s or x NULL), QMC_ERR_RANGE (index above
 * qmc_seq_max_index; x is left untouched).
 * Thread-safe: const, reentrant, no allocation. */
QMC_API qmc_status qmc_seq_point(const qmc_seq *s, uint64_t index,
                                 double *x);

/* Coordinates first .. first+count-1 of point `index` into x[0..count-1]:
 * the same values as qmc_seq_point's x[first..first+count-1], at a cost
 * proportional to count (Halton, Sobol', Faure, EICG) or to first+count
 * jumps of the stream (drand48: one jump, then count steps). For a light
 * path that needs its coordinates a few at a time. count 0 is a no-op.
 * Errors: QMC_ERR_INVALID_ARG (s NULL, x NULL with count > 0, first +
 * count > dims), QMC_ERR_RANGE (index above qmc_seq_max_index; x
 * untouched). Thread-safe: const, reentrant, no allocation. */
QMC_API qmc_status qmc_seq_point_range(const qmc_seq *s, uint64_t index,
                                       unsigned first, unsigned count,
                                       double *x);

/* Points first .. first+count-1 into x (count*dims doubles, point after
 * point), generated incrementally; the values equal qmc_seq_point's.
 * Does not move the cursor. Allocates a scratch cursor of O(dims) bytes
 * with the sequence's allocator. count 0 is a no-op.
 * Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE (a point past
 * qmc_seq_max_index; nothing written), QMC_ERR_OUT_OF_MEMORY.
 * Thread-safe on one handle (const). */
QMC_API qmc_status qmc_seq_points(const qmc_seq *s, uint64_t first,
                                  size_t count, double *x);

/* Write the point at the cursor into x[0..dims-1] and advance the cursor.
 * A new sequence's cursor is at 0. After the point qmc_seq_max_index the
 * cursor is exhausted: QMC_ERR_RANGE, x untouched.
 * Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE.
 * Not thread-safe on one handle (it moves the cursor). */
QMC_API qmc_status qmc_seq_next(qmc_seq *s, double *x);

/* The next `count` points at the cursor into x (count*dims doubles,
 * point after point), and the cursor advanced past them: the same values
 * as `count` calls of qmc_seq_next, with no allocation and the cost of a
 * call paid once (for many points at a time from one cursor, this is the
 * fastest way through a sequence). count 0 is a no-op. If fewer than
 * count points remain before the cursor is exhausted: QMC_ERR_RANGE,
 * nothing written, cursor unchanged.
 * Errors: QMC_ERR_INVALID_ARG (s NULL, x NULL with count > 0),
 * QMC_ERR_RANGE. Not thread-safe on one handle (it moves the cursor). */
QMC_API qmc_status qmc_seq_next_n(qmc_seq *s, size_t count, double *x);

/* Move the cursor to `index` (cost: one random access).
 * Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE (index above
 * qmc_seq_max_index; cursor unchanged). Not thread-safe on one handle. */
QMC_API qmc_status qmc_seq_seek(qmc_seq *s, uint64_t index);

/* The index of the point the next qmc_seq_next writes (once the cursor is
 * exhausted: qmc_seq_max_index). 0 for NULL. */
QMC_API uint64_t qmc_seq_tell(const qmc_seq *s);

/* Name of a kind ("halton", "hammersley", "faure", "sobol", "drand48",
 * "eicg") or of a scramble ("none", "digit", "owen"); NULL if unknown.
 * And the reverse (QMC_ERR_INVALID_ARG for an unknown name). Thread-safe. */
QMC_API const char *qmc_seq_kind_name(qmc_seq_kind kind);
QMC_API qmc_status qmc_seq_kind_from_name(const char *name,
                                          qmc_seq_kind *kind);
QMC_API const char *qmc_scramble_name(qmc_scramble scramble);
QMC_API qmc_status qmc_scramble_from_name(const char *name,
                                          qmc_scramble *scramble);

/* The radical inverse of i in `base`: the base-b digits of i mirrored at
 * the radix point, always strictly inside [0,1). Any base >= 2, any 64-bit
 * i. For i < b^K, b^K the largest power of the base <= 2^52, the result
 * is the double nearest to the exact value (correctly rounded); beyond,
 * it is within one ulp of it. Halton and Hammersley coordinates are these
 * values, bit for bit. Returns NaN for base < 2 (use
 * qmc_radical_inverse_checked for a status). Thread-safe. */
QMC_API double qmc_radical_inverse(unsigned base, uint64_t i);

/* Same, with a status: QMC_ERR_INVALID_ARG for base < 2 or out NULL. */
QMC_API qmc_status qmc_radical_inverse_checked(unsigned base, uint64_t i,
                                               double *out);

/* L2-star discrepancy of n points x[n*dims] in [0,1]^dims, by Warnock's
 * formula: T = sqrt( 3^-d - 2^(1-d)/n sum_i prod_k (1 - x_ik^2)
 *                    + 1/n^2 sum_i sum_j prod_k (1 - max(x_ik, x_jk)) ).
 * O(n^2 dims) time, no allocation, compensated sums.
 * Errors: QMC_ERR_INVALID_ARG (NULL, n 0, dims 0, a coordinate outside
 * [0,1] or NaN). Thread-safe. */
QMC_API qmc_status qmc_discrepancy_l2_star(const double *x, size_t n,
                                           unsigned dims, double *out);

/* Exact star discrepancy D*_n = sup over boxes [0,a) of
 * |#(points in box)/n - vol(box)| for dims 1 (O(n log n)) and dims 2
 * (O(n^2)). Allocates O(n) scratch with malloc.
 * Errors: QMC_ERR_INVALID_ARG (as above), QMC_ERR_UNSUPPORTED (dims > 2),
 * QMC_ERR_OUT_OF_MEMORY. Thread-safe. */
QMC_API qmc_status qmc_discrepancy_star(const double *x, size_t n,
                                        unsigned dims, double *out);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_SEQ_H */
