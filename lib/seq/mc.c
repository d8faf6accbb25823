/*
 * The Monte Carlo baselines: drand48 (glibc-compatible) and the explicit
 * inversive congruential generator of Eichenauer-Herrmann.
 *
 * SPDX-License-Identifier: MIT
 */
#include "seq/seq_internal.h"

/* ---- drand48 -------------------------------------------------------------
 * X_{n+1} = (a X_n + c) mod 2^48, a = 0x5DEECE66D, c = 0xB; srand48(seed)
 * sets X_0 = (seed mod 2^32) 2^16 + 0x330E, and drand48() returns
 * X_{n+1} 2^-48 (exactly: glibc puts the 48 bits into a mantissa). */
#define DRAND48_A UINT64_C(0x5DEECE66D)
#define DRAND48_C UINT64_C(0xB)
#define MASK48 ((UINT64_C(1) << 48) - 1)

static uint64_t drand48_seed_state(uint64_t seed)
{
    return (((seed & 0xffffffffu) << 16) | 0x330E) & MASK48;
}

/* X after k steps from X, by squaring the affine map X -> aX + c. */
static uint64_t drand48_jump(uint64_t X, uint64_t k)
{
    uint64_t A = 1, C = 0, a = DRAND48_A, c = DRAND48_C;
    while (k) {
        if (k & 1) {
            A = (A * a) & MASK48;
            C = (C * a + c) & MASK48;
        }
        c = (c * a + c) & MASK48;
        a = (a * a) & MASK48;
        k >>= 1;
    }
    return (A * X + C) & MASK48;
}

static inline uint64_t drand48_step(uint64_t X)
{
    return (DRAND48_A * X + DRAND48_C) & MASK48;
}

static void drand48_fill(unsigned count, uint64_t X, double *x)
{
    for (unsigned j = 0; j < count; j++) {
        X = drand48_step(X);
        x[j] = (double)X * 0x1p-48;
    }
}

static void drand48_point(const qmc_seq *s, uint64_t i, unsigned first,
                          unsigned count, double *x)
{
    drand48_fill(count,
                 drand48_jump(drand48_seed_state(s->seed),
                              i * s->dims + first),
                 x);
}

static size_t drand48_cursor_bytes(const qmc_seq *s)
{
    (void)s;
    return sizeof(uint64_t);
}

static void drand48_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    *(uint64_t *)c = drand48_jump(drand48_seed_state(s->seed), i * s->dims);
}

static void drand48_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                                int advance, double *x)
{
    (void)i;
    uint64_t X = *(uint64_t *)c;
    drand48_fill(s->dims, X, x);
    if (advance)
        *(uint64_t *)c = drand48_jump(X, s->dims);
}

static const qmc__seq_ops drand48_ops = {drand48_point, drand48_cursor_bytes,
                                         drand48_cursor_seek,
                                         drand48_cursor_next};

qmc_status qmc__drand48_init(qmc_seq *s)
{
    /* the last output of point i is number i*dims + dims - 1 */
    s->max_index = (UINT64_MAX - (s->dims - 1)) / s->dims;
    s->ops = &drand48_ops;
    return QMC_OK;
}

/* ---- explicit inversive congruential generator ---------------------------
 * x_n = inv(a n + b) mod p, inv(z) = z^(p-2) (so inv(0) = 0), with the
 * Mersenne prime p = 2^61 - 1; a in [1, p-1] and b in [0, p-1] per
 * dimension from the seed. The period is p, so indices run 0 .. p-1. */
#define EICG_P ((UINT64_C(1) << 61) - 1)

static inline uint64_t mulmod_p(uint64_t a, uint64_t b)
{
    uint64_t lo = a * b, hi = qmc__mulhi64(a, b);
    uint64_t r = (lo & EICG_P) + ((lo >> 61) | (hi << 3));
    return r >= EICG_P ? r - EICG_P : r;
}

static uint64_t inverse_p(uint64_t z)
{
    uint64_t result = 1, e = EICG_P - 2;
    while (e) {
        if (e & 1)
            result = mulmod_p(result, z);
        z = mulmod_p(z, z);
        e >>= 1;
    }
    return result;
}

static inline double eicg_output(uint64_t z)
{
    /* 61-bit value to 53 bits: strictly below 1 */
    return (double)(inverse_p(z) >> 8) * 0x1p-53;
}

static void eicg_point(const qmc_seq *s, uint64_t i, unsigned first,
                       unsigned count, double *x)
{
    for (unsigned j = first; j < first + count; j++) {
        uint64_t z = mulmod_p(s->eicg_a[j], i) + s->eicg_b[j];
        x[j - first] = eicg_output(z >= EICG_P ? z - EICG_P : z);
    }
}

static size_t eicg_cursor_bytes(const qmc_seq *s)
{
    return (size_t)s->dims * sizeof(uint64_t);
}

static void eicg_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    uint64_t *z = c;
    for (unsigned j = 0; j < s->dims; j++) {
        uint64_t v = mulmod_p(s->eicg_a[j], i) + s->eicg_b[j];
        z[j] = v >= EICG_P ? v - EICG_P : v;
    }
}

static void eicg_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                             int advance, double *x)
{
    (void)i;
    uint64_t *z = c;
    for (unsigned j = 0; j < s->dims; j++) {
        x[j] = eicg_output(z[j]);
        if (advance) {
            uint64_t v = z[j] + s->eicg_a[j];
            z[j] = v >= EICG_P ? v - EICG_P : v;
        }
    }
}

static const qmc__seq_ops eicg_ops = {eicg_point, eicg_cursor_bytes,
                                      eicg_cursor_seek, eicg_cursor_next};

qmc_status qmc__eicg_init(qmc_seq *s)
{
    s->eicg_a = qmc__calloc(&s->alloc, s->dims, sizeof *s->eicg_a);
    s->eicg_b = qmc__calloc(&s->alloc, s->dims, sizeof *s->eicg_b);
    if (!s->eicg_a || !s->eicg_b)
        return QMC_ERR_OUT_OF_MEMORY;
    for (unsigned j = 0; j < s->dims; j++) {
        s->eicg_a[j] = 1 + qmc__hash3(s->seed, j, 0x61) % (EICG_P - 1);
        s->eicg_b[j] = qmc__hash3(s->seed, j, 0x62) % EICG_P;
    }
    s->max_index = EICG_P - 1;
    s->ops = &eicg_ops;
    return QMC_OK;
}
