/*
 * Sequences built from base-b digits: the radical inverse, Halton,
 * Hammersley and Faure, with their scramblings.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>

#include "seq/seq_internal.h"

/* ---- primes ------------------------------------------------------------ */

static int is_prime(uint32_t n)
{
    if (n < 2)
        return 0;
    for (uint32_t d = 2; d <= n / d; d++)
        if (n % d == 0)
            return 0;
    return 1;
}

uint32_t qmc__next_prime(uint32_t n)
{
    while (!is_prime(n))
        n++;
    return n;
}

uint32_t qmc__prime(unsigned n)
{
    /* The 1024th prime is 8161: a small sieve, built on each call, is
     * cheap next to a sequence's set-up and keeps no global state. */
    enum { LIMIT = 8192 };
    unsigned char composite[LIMIT] = {0};
    unsigned count = 0;
    for (uint32_t p = 2; p < LIMIT; p++) {
        if (composite[p])
            continue;
        if (count++ == n)
            return p;
        for (uint32_t q = p * p; q < LIMIT; q += p)
            composite[q] = 1;
    }
    return 0;
}

/* ---- hashed digit permutations ----------------------------------------
 * A bijection of [0, 2^bits) made of steps that are each invertible
 * (xor with a key, multiply by an odd number, xorshift right), walked
 * until it lands below the base: a permutation of 0..base-1 chosen by key.
 */
static uint32_t permute_bits(uint32_t a, uint32_t bits, uint64_t key)
{
    uint32_t mask = bits >= 32 ? 0xffffffffu : (1u << bits) - 1u;
    uint32_t shift = bits / 2 + 1;
    for (int r = 0; r < 3; r++) {
        uint64_t k = qmc__mix64(key + (uint64_t)r * 0x9e3779b97f4a7c15ULL);
        a = (a ^ (uint32_t)k) & mask;
        a = (a * ((uint32_t)(k >> 32) | 1u)) & mask;
        a ^= a >> shift;
    }
    return a;
}

static uint32_t permute_in_base(uint32_t digit, uint32_t base, uint32_t bits,
                                uint64_t key)
{
    do
        digit = permute_bits(digit, bits, key);
    while (digit >= base);
    return digit;
}

static uint32_t hashed_permute_digit(const qmc__digit_dim *dd, uint32_t k,
                                     uint32_t digit)
{
    return permute_in_base(digit, dd->base, dd->perm_bits,
                           qmc__hash3(dd->key, k, 0));
}

uint32_t qmc__permute_digit(const qmc__digit_dim *dd, uint32_t k,
                            uint32_t digit)
{
    if (dd->perm && k < dd->nlow)
        return dd->perm[(size_t)k * dd->base + digit];
    return hashed_permute_digit(dd, k, digit);
}

/* The hashed permutation costs some twenty multiplications a digit, and
 * a scrambled point reads every low digit of every coordinate: a table
 * makes it one load. 2^18 entries (512 KiB) cover the first hundred or
 * so coordinates (b K entries each, K = 52 / log2 b); the higher ones,
 * whose tables would be larger and are rarely all read, stay hashed. */
#define PERM_TABLE_BUDGET (UINT64_C(1) << 18)

qmc_status qmc__digit_perm_tables(qmc_seq *s, qmc__digit_dim *dd, unsigned n)
{
    if (s->scramble != QMC_SCRAMBLE_DIGIT_PERMUTATION || !n)
        return QMC_OK;
    uint64_t total = 0;
    unsigned m = 0;
    for (; m < n; m++) {
        uint64_t size = (uint64_t)dd[m].nlow * dd[m].base;
        if (dd[m].base > 65536u || total + size > PERM_TABLE_BUDGET)
            break;
        total += size;
    }
    if (!m)
        return QMC_OK;
    s->perm_mem = qmc__calloc(&s->alloc, (size_t)total, sizeof *s->perm_mem);
    if (!s->perm_mem)
        return QMC_ERR_OUT_OF_MEMORY;
    uint16_t *t = s->perm_mem;
    for (unsigned j = 0; j < m; j++) {
        for (uint32_t k = 0; k < dd[j].nlow; k++)
            for (uint32_t d = 0; d < dd[j].base; d++)
                *t++ = (uint16_t)hashed_permute_digit(&dd[j], k, d);
        dd[j].perm = t - (size_t)dd[j].nlow * dd[j].base;
        uint64_t zero = 0;
        for (uint32_t k = dd[j].nlow; k-- > 0;) {
            zero += dd[j].perm[(size_t)k * dd[j].base] * dd[j].weight[k];
            dd[j].perm_zero[k] = zero;
        }
        dd[j].perm_zero[dd[j].nlow] = 0;
    }
    return QMC_OK;
}

/* Owen: the permutation of digit k depends on digits 0..k-1 through the
 * running prefix hash h. */
static uint64_t owen_next_prefix(uint64_t h, uint32_t digit)
{
    return qmc__mix64(h ^ (0x2545f4914f6cdd1dULL * ((uint64_t)digit + 1)));
}

static void permuted_digits(const qmc__digit_dim *dd, qmc_scramble scramble,
                            const uint32_t *digits, uint32_t *out)
{
    uint32_t P = dd->ndigits;
    if (scramble == QMC_SCRAMBLE_NONE) {
        memcpy(out, digits, P * sizeof *out);
    } else if (scramble == QMC_SCRAMBLE_DIGIT_PERMUTATION) {
        for (uint32_t k = 0; k < P; k++)
            out[k] = qmc__permute_digit(dd, k, digits[k]);
    } else {
        uint64_t h = dd->key;
        for (uint32_t k = 0; k < P; k++) {
            out[k] = permute_in_base(digits[k], dd->base, dd->perm_bits, h);
            h = owen_next_prefix(h, digits[k]);
        }
    }
}

static double tail_of_permuted(const qmc__digit_dim *dd, const uint32_t *pd)
{
    double t = 0.0;
    for (uint32_t k = dd->ndigits; k-- > dd->nlow;)
        t = (t + (double)pd[k]) / (double)dd->base;
    return t;
}

double qmc__digits_tail(const qmc__digit_dim *dd, qmc_scramble scramble,
                        const uint32_t *digits)
{
    uint32_t pd[QMC__MAX_DIGITS];
    permuted_digits(dd, scramble, digits, pd);
    return tail_of_permuted(dd, pd);
}

double qmc__digits_value(const qmc__digit_dim *dd, qmc_scramble scramble,
                         const uint32_t *digits)
{
    uint32_t pd[QMC__MAX_DIGITS];
    permuted_digits(dd, scramble, digits, pd);
    uint64_t R = 0;
    for (uint32_t k = 0; k < dd->nlow; k++)
        R = R * dd->base + pd[k];
    return qmc__assemble(R, tail_of_permuted(dd, pd), dd->bK);
}

void qmc__digits_of(const qmc__digit_dim *dd, uint64_t n, uint32_t *digits)
{
    uint32_t k = 0;
    while (n && k < dd->ndigits) {
        uint64_t r;
        n = qmc__divmod(&dd->div, n, &r);
        digits[k++] = (uint32_t)r;
    }
    while (k < dd->ndigits)
        digits[k++] = 0;
}

void qmc__digit_dim_init(qmc__digit_dim *dd, uint32_t base, uint64_t key,
                         qmc_scramble scramble)
{
    memset(dd, 0, sizeof *dd);
    dd->base = base;
    dd->key = key;
    dd->div = qmc__divider_make(base);
    uint32_t P = 0;
    for (uint64_t n = UINT64_MAX; n; n /= base)
        P++;
    dd->ndigits = P;
    uint32_t K = 0;
    uint64_t bK = 1;
    while (bK <= (UINT64_C(1) << 52) / base) {
        bK *= base;
        K++;
    }
    dd->nlow = K;
    dd->bK_int = bK;
    dd->bK = (double)bK;
    uint64_t w = bK;
    for (uint32_t k = 0; k < K; k++) {
        w /= base;
        dd->weight[k] = w;
    }
    uint32_t bits = 1;
    while (bits < 32 && (UINT64_C(1) << bits) < base)
        bits++;
    dd->perm_bits = bits;
    uint32_t zeros[QMC__MAX_DIGITS] = {0};
    dd->tail0 = scramble == QMC_SCRAMBLE_OWEN
                    ? 0.0 /* depends on all digits: never used */
                    : qmc__digits_tail(dd, scramble, zeros);
}

/* ---- radical inverse ---------------------------------------------------- */

qmc_status qmc_radical_inverse_checked(unsigned base, uint64_t i,
                                       double *out)
{
    if (base < 2 || !out)
        return QMC_ERR_INVALID_ARG;
    qmc__digit_dim dd;
    qmc__digit_dim_init(&dd, base, 0, QMC_SCRAMBLE_NONE);
    uint32_t digits[QMC__MAX_DIGITS];
    qmc__digits_of(&dd, i, digits);
    *out = qmc__digits_value(&dd, QMC_SCRAMBLE_NONE, digits);
    return QMC_OK;
}

double qmc_radical_inverse(unsigned base, uint64_t i)
{
    double v;
    if (qmc_radical_inverse_checked(base, i, &v) != QMC_OK)
        return NAN;
    return v;
}

/* ---- Halton and Hammersley ---------------------------------------------
 * Coordinates first_digit_coord.. are radical inverses in the primes
 * 2, 3, 5, ...; Hammersley's coordinate 0 is i/N.
 *
 * The cursor keeps, per coordinate, the digits of the index, the integer
 * R and the tail t of the assembly formula, so that a step costs one digit
 * increment (rarely a carry) and one division. Scrambled, digits[] holds
 * every digit. Unscrambled, the three lowest digits are read off R, so
 * that the common step, carries of digits 0 and 1 included, is one
 * branch-free pass over plain arrays: digits 0 .. k are all b-1 exactly
 * when R >= b^K - w_k (w_k = b^(K-1-k), the weight of digit k in R);
 * only digits 3.. are kept in digits[] (see halton_coord_step).
 */
/* R is kept as the bits of the double 2^52 + R (R < 2^52, so the high
 * twelve bits are QMC__R_HIGH and sums of digit weights leave them
 * alone): the vector step converts it with one subtraction, and
 * qmc__u52_to_double reads it as it reads plain R. */

typedef struct halton_lanes { /* coordinates 4g .. 4g+3, 64 bytes */
    uint64_t R[4]; /* QMC__R_HIGH | R */
    double t[4];
} halton_lanes;

/* The coordinates that halton_next_fast_avx2 steps in full, digits 0 .. 2
 * without a branch: bases 2 to 19, whose digit 1 wraps too often for a
 * branch on it (in base 3 every ninth step). */
#define HALTON_FULL 8

typedef struct halton_cursor {
    halton_lanes *L;  /* one per group of four coordinates            */
    uint32_t *digits; /* QMC__MAX_DIGITS per coordinate */
    /* Unscrambled: events[j], j >= HALTON_FULL (bases >= 23), is an
     * index at which digit 1 of coordinate j wraps (a multiple of b^2;
     * UINT64_MAX when the next one is past it), and events[n] the
     * smallest; no such wrap lies between the cursor and events[n].
     * Set by seek and by halton_events_past; a step that does not set
     * them leaves them behind the cursor, never ahead of a wrap. */
    uint64_t *events;
} halton_cursor;

/* R and t of coordinate j, and a constant of its step */
#define HR(v, j) ((v)->L[(j) >> 2].R[(j) & 3])
#define HT(v, j) ((v)->L[(j) >> 2].t[(j) & 3])
#define HG(s, j, field) ((s)->halton_grp[(j) >> 2].field[(j) & 3])

static unsigned digit_coords(const qmc_seq *s)
{
    return s->dims - s->first_digit_coord;
}

/* The digits k.. of an unscrambled coordinate added to R, n = the index
 * without its k lowest digits, i < b^K: c at a time through the table
 * when there is one, then one by one. */
static inline __attribute__((always_inline)) uint64_t
unscrambled_R_from(const qmc__digit_dim *dd, uint64_t n, uint32_t k,
                   uint64_t R)
{
    const uint32_t K = dd->nlow;
    if (dd->chunk) {
        const uint32_t c = dd->chunk;
        while (n && k + c <= K) {
            uint64_t r;
            if (n < dd->chunk_div.d) { /* the last chunk: no division */
                r = n;
                n = 0;
            } else {
                n = qmc__divmod(&dd->chunk_div, n, &r);
            }
            R += (uint64_t)dd->chunk_rev[r] * dd->weight[k + c - 1];
            k += c;
        }
    }
    while (n) {
        uint64_t r;
        if (n < dd->base) { /* the last digit: no division */
            r = n;
            n = 0;
        } else {
            n = qmc__divmod(&dd->div, n, &r);
        }
        R += r * dd->weight[k++];
    }
    return R;
}

/* R of an unscrambled coordinate for i < b^K; base 2 by reversing the
 * bits. */
static inline __attribute__((always_inline)) uint64_t
unscrambled_R(const qmc__digit_dim *dd, uint64_t n)
{
    if (dd->base == 2)
        return qmc__reverse_bits64(n) >> (64 - dd->nlow);
    return unscrambled_R_from(dd, n, 0, 0);
}

/* The first division of unscrambled_R, by B = b^c (c the chunk's digits,
 * or 1 without a table): for random access it is done for many
 * coordinates at once (halton_split_*), the rest digit by digit. */
static inline const qmc__divider *split_divider(const qmc__digit_dim *dd)
{
    return dd->chunk ? &dd->chunk_div : &dd->div;
}

static inline __attribute__((always_inline)) uint64_t
unscrambled_R_split(const qmc__digit_dim *dd, uint64_t i, uint64_t q,
                    uint64_t r)
{
    if (dd->base == 2)
        return qmc__reverse_bits64(i) >> (64 - dd->nlow);
    if (!dd->chunk)
        return unscrambled_R_from(dd, q, 1, r * dd->weight[0]);
    const uint32_t c = dd->chunk;
    return unscrambled_R_from(dd, q, c,
                              (uint64_t)dd->chunk_rev[r] * dd->weight[c - 1]);
}

/* q[k], r[k] = i divided by the B of digit coordinate j0+k, k < n. */
static void halton_split_generic(const qmc_seq *s, uint64_t i, unsigned j0,
                                 unsigned n, uint64_t *q, uint64_t *r)
{
    for (unsigned k = 0; k < n; k++)
        q[k] = qmc__divmod(split_divider(&s->dd[j0 + k]), i, &r[k]);
}

#if QMC__X86_DISPATCH
/* The same four coordinates at a time in double (i < 2^52): q = the
 * floor of i RN(1/B), within one of the quotient (the product's relative
 * error is below 2^-52 and i/B < 2^52/B), r = i - qB exactly by a fused
 * multiply-add (a small integer), then one correction either way. q and
 * r (< 2^52) come back to integers as the mantissas of 2^52 + q. */
__attribute__((target("avx2,fma"))) static void
halton_split_avx2(const qmc_seq *s, uint64_t i, unsigned j0, unsigned n,
                  uint64_t *restrict q, uint64_t *restrict r)
{
    const __m256d nd = _mm256_set1_pd((double)i), zero = _mm256_setzero_pd();
    const __m256d one = _mm256_set1_pd(1.0), two52 = _mm256_set1_pd(0x1p52);
    const __m256i magic = _mm256_set1_epi64x((long long)QMC__R_HIGH);
    const double *restrict B = s->halton_sB + j0;
    const double *restrict inv = s->halton_sinv + j0;
    unsigned k = 0;
    for (; k + 4 <= n; k += 4) {
        __m256d b = _mm256_loadu_pd(B + k);
        __m256d qq =
            _mm256_floor_pd(_mm256_mul_pd(nd, _mm256_loadu_pd(inv + k)));
        __m256d rr = _mm256_fnmadd_pd(qq, b, nd);
        __m256d lo = _mm256_cmp_pd(rr, zero, _CMP_LT_OQ);
        rr = _mm256_add_pd(rr, _mm256_and_pd(lo, b));
        qq = _mm256_sub_pd(qq, _mm256_and_pd(lo, one));
        __m256d hi = _mm256_cmp_pd(rr, b, _CMP_GE_OQ);
        rr = _mm256_sub_pd(rr, _mm256_and_pd(hi, b));
        qq = _mm256_add_pd(qq, _mm256_and_pd(hi, one));
        __m256i qi = _mm256_castpd_si256(_mm256_add_pd(qq, two52));
        __m256i ri = _mm256_castpd_si256(_mm256_add_pd(rr, two52));
        _mm256_storeu_si256((__m256i *)(void *)(q + k),
                            _mm256_xor_si256(qi, magic));
        _mm256_storeu_si256((__m256i *)(void *)(r + k),
                            _mm256_xor_si256(ri, magic));
    }
    for (; k < n; k++)
        q[k] = qmc__divmod(split_divider(&s->dd[j0 + k]), i, &r[k]);
}
#endif

/* A digit-permuted coordinate from its table, index i < b^K: only the
 * index's own digits are divided out and looked up; the zeros above them
 * come summed from perm_zero. The same R and t as the general path. */
static double halton_coord_tabulated(const qmc__digit_dim *dd, uint64_t i)
{
    const uint16_t *p = dd->perm;
    uint64_t R = 0;
    uint32_t k = 0;
    for (; i; k++, p += dd->base) {
        uint64_t r;
        i = qmc__divmod(&dd->div, i, &r);
        R += p[r] * dd->weight[k];
    }
    return qmc__assemble(R + dd->perm_zero[k], dd->tail0, dd->bK);
}

static double halton_coord(const qmc_seq *s, const qmc__digit_dim *dd,
                           uint64_t i)
{
    if (s->scramble == QMC_SCRAMBLE_NONE && i < dd->bK_int)
        return qmc__assemble(unscrambled_R(dd, i), 0.0, dd->bK);
    if (dd->perm && i < dd->bK_int)
        return halton_coord_tabulated(dd, i);
    uint32_t digits[QMC__MAX_DIGITS];
    qmc__digits_of(dd, i, digits);
    if (s->scramble == QMC_SCRAMBLE_OWEN)
        return qmc__digits_value(dd, s->scramble, digits);
    uint64_t R = 0;
    if (s->scramble == QMC_SCRAMBLE_NONE) {
        for (uint32_t k = 0; k < dd->nlow; k++)
            R = R * dd->base + digits[k];
    } else {
        for (uint32_t k = 0; k < dd->nlow; k++)
            R = R * dd->base + qmc__permute_digit(dd, k, digits[k]);
    }
    double t = i < dd->bK_int ? dd->tail0
                              : qmc__digits_tail(dd, s->scramble, digits);
    return qmc__assemble(R, t, dd->bK);
}

static void hammersley_first(const qmc_seq *s, uint64_t i, double *x)
{
    if (s->first_digit_coord)
        x[0] = (double)i / (double)s->point_count;
}

/* y[k] = RN(R[k] / b^K) for the digit coordinates j0 .. j0+n-1, every
 * tail 0: one division each, or the FMA form of halton_coord_scalar. */
static void halton_assemble_generic(const qmc_seq *s, const uint64_t *R,
                                    unsigned j0, unsigned n, double *y)
{
    for (unsigned k = 0; k < n; k++)
        y[k] = qmc__u52_to_double(R[k]) / s->halton_bK[j0 + k];
}

#if QMC__X86_DISPATCH
__attribute__((target("avx2,fma"))) static void
halton_assemble_avx2(const qmc_seq *s, const uint64_t *restrict R,
                     unsigned j0, unsigned n, double *restrict y)
{
    const double *restrict inv = s->halton_inv_bK + j0;
    const double *restrict bK = s->halton_bK + j0;
    for (unsigned k = 0; k < n; k++) {
        double a = qmc__u52_to_double(R[k]);
        double q = a * inv[k];
        y[k] = fma(fma(-q, bK[k], a), inv[k], q);
    }
}
#endif

#if QMC__X86_DISPATCH
/* Random access of group g of four coordinates (qmc__halton_ra4) into
 * y + 4g, i below every lane's B^3 (B^2 when !three, r_1 = i / B). The
 * divisions in double: with invB >= 1/B within 2^-52 relative, the
 * product is above i/B by less than (i/B) 2^-51 < 1/B (i < 2^51), and
 * never below it, so its floor is the quotient, without a correction
 * (every r_k, q_k an integer below 2^40). The table indices are the
 * low words of 2^52 + index (read through a union); the reads go into
 * the 32-bit lanes of a vector as they come, and R is summed in double
 * (exact integers below b^K <= 2^52). */
static inline __attribute__((target("avx2,fma"), always_inline)) void
halton_ra4_body(const qmc_seq *s, uint64_t i, unsigned g,
                double *restrict y, int three)
{
    const __m256d nd = _mm256_set1_pd((double)(int64_t)i); /* < 2^51 */
    const __m256d two52 = _mm256_set1_pd(0x1p52);
    const uint16_t *restrict tab = s->halton_rev;
    const qmc__halton_ra4 *restrict G = s->halton_ra4 + g;
    y += 4 * (size_t)g;
    const __m256d B = _mm256_loadu_pd(G->B);
    const __m256d inv = _mm256_loadu_pd(G->invB);
    const __m256d off = _mm256_add_pd(_mm256_loadu_pd(G->off), two52);
    __m256d q1 = _mm256_floor_pd(_mm256_mul_pd(nd, inv));
    __m256d r0 = _mm256_fnmadd_pd(q1, B, nd), r1 = q1, q2 = q1;
    if (three) {
        q2 = _mm256_floor_pd(_mm256_mul_pd(q1, inv));
        r1 = _mm256_fnmadd_pd(q2, B, q1);
    }
    union {
        __m256d v[3];
        uint32_t w[24];
    } k;
    k.v[0] = _mm256_add_pd(r0, off);
    k.v[1] = _mm256_add_pd(r1, off);
    if (three)
        k.v[2] = _mm256_add_pd(q2, off);
    __m128i v0 = _mm_cvtsi32_si128(tab[k.w[0]]);
    __m128i v1 = _mm_cvtsi32_si128(tab[k.w[8]]);
    v0 = _mm_insert_epi16(v0, tab[k.w[2]], 2);
    v1 = _mm_insert_epi16(v1, tab[k.w[10]], 2);
    v0 = _mm_insert_epi16(v0, tab[k.w[4]], 4);
    v1 = _mm_insert_epi16(v1, tab[k.w[12]], 4);
    v0 = _mm_insert_epi16(v0, tab[k.w[6]], 6);
    v1 = _mm_insert_epi16(v1, tab[k.w[14]], 6);
    __m256d a = _mm256_mul_pd(_mm256_cvtepi32_pd(v1),
                              _mm256_loadu_pd(G->w2));
    a = _mm256_fmadd_pd(_mm256_cvtepi32_pd(v0), _mm256_loadu_pd(G->w1),
                        a);
    if (three) {
        __m128i v2 = _mm_cvtsi32_si128(tab[k.w[16]]);
        v2 = _mm_insert_epi16(v2, tab[k.w[18]], 2);
        v2 = _mm_insert_epi16(v2, tab[k.w[20]], 4);
        v2 = _mm_insert_epi16(v2, tab[k.w[22]], 6);
        a = _mm256_fmadd_pd(_mm256_cvtepi32_pd(v2),
                            _mm256_loadu_pd(G->w3), a);
    }
    /* as halton_assemble_avx2: RN(a / b^K) */
    const __m256d ib = _mm256_loadu_pd(G->inv_bK);
    __m256d q = _mm256_mul_pd(a, ib);
    __m256d e = _mm256_fnmadd_pd(q, _mm256_loadu_pd(G->bK), a);
    _mm256_storeu_pd(y, _mm256_fmadd_pd(e, ib, q));
}

__attribute__((target("avx2,fma"))) static unsigned
halton_ra4_avx2(const qmc_seq *s, uint64_t i, unsigned g, unsigned ng,
                double *y)
{
    const uint64_t *lim = s->halton_ra4_lim;
    for (; g < ng; g++) {
        if (i < lim[2 * g])
            halton_ra4_body(s, i, g, y, 0);
        else if (i < lim[2 * g + 1])
            halton_ra4_body(s, i, g, y, 1);
        else
            break;
    }
    return g;
}
#endif

/* Digit coordinates jd .. jd+n-1 of point i (unscrambled, i below every
 * b^K) into y: the digits first, the quotients after, side by side. */
static void halton_digits_exact(const qmc_seq *s, uint64_t i, unsigned jd,
                                unsigned n, double *y)
{
    enum { CHUNK = 64 };
    uint64_t R[CHUNK], q[CHUNK], r[CHUNK];
    while (n) {
        unsigned m = n < CHUNK ? n : CHUNK;
        if (m < 4) { /* too few to share the divisions */
            for (unsigned k = 0; k < m; k++)
                R[k] = unscrambled_R(&s->dd[jd + k], i);
        } else {
            s->halton_split(s, i, jd, m, q, r);
            for (unsigned k = 0; k < m; k++) {
                const qmc__halton_ra *a = &s->halton_ra[jd + k];
                if (a->rev && q[k] < a->B) /* two chunks: no division */
                    R[k] = a->rev[r[k]] * a->w1 + a->rev[q[k]] * a->w2;
                else
                    R[k] = unscrambled_R_split(&s->dd[jd + k], i, q[k],
                                               r[k]);
            }
        }
        s->halton_assemble(s, R, jd, m, y);
        jd += m;
        y += m;
        n -= m;
    }
}

static void halton_point(const qmc_seq *s, uint64_t i, unsigned first,
                         unsigned count, double *x)
{
    if (s->scramble == QMC_SCRAMBLE_NONE && i < s->halton_min_bK) {
        const unsigned f = s->first_digit_coord;
        unsigned j = first;
        for (; j < first + count && j < f; j++)
            hammersley_first(s, i, x + (j - first));
        if (s->halton_ra4_run && j == f) {
            /* whole groups four at a time, a group past its B^3 apart */
            double *y = x + (f - first);
            unsigned ng = (first + count - f) / 4;
            if (ng > s->halton_ra4_groups)
                ng = s->halton_ra4_groups;
            for (unsigned g = 0; g < ng; g++) {
                g = s->halton_ra4_run(s, i, g, ng, y);
                if (g < ng)
                    halton_digits_exact(s, i, 4 * g, 4, y + 4 * g);
            }
            j += 4 * ng;
        }
        if (j < first + count)
            halton_digits_exact(s, i, j - f, first + count - j,
                                x + (j - first));
        return;
    }
    for (unsigned j = first; j < first + count; j++) {
        if (j < s->first_digit_coord)
            hammersley_first(s, i, x + (j - first));
        else
            x[j - first] =
                halton_coord(s, &s->dd[j - s->first_digit_coord], i);
    }
}

/* Groups of four coordinates; entries of an array rounded up so that
 * the next array starts on a cache line too. */
static size_t groups4(size_t n) { return (n + 3) / 4; }
static size_t lanes8(size_t n) { return (n + 7) & ~(size_t)7; }

/* The cursor (on a cache line): the groups, the digits, the events. */
static size_t halton_cursor_bytes(const qmc_seq *s)
{
    size_t n = digit_coords(s);
    return groups4(n) * sizeof(halton_lanes) +
           n * QMC__MAX_DIGITS * sizeof(uint32_t) +
           (n + 1) * sizeof(uint64_t);
}

static halton_cursor halton_cursor_view(const qmc_seq *s, void *c)
{
    halton_cursor v;
    const unsigned n = digit_coords(s);
    v.L = c;
    v.digits = (uint32_t *)(void *)(v.L + groups4(n));
    v.events = (uint64_t *)(void *)(v.digits + (size_t)n * QMC__MAX_DIGITS);
    return v;
}

/* The cursor at index i: every event not above i moves to the next wrap
 * of its digit 1 above i (one division, about once in b^2 steps), and
 * events[n] to the smallest. */
static void halton_events_past(const qmc_seq *s, uint64_t *events,
                               uint64_t i)
{
    const unsigned n = digit_coords(s);
    uint64_t first = UINT64_MAX;
    for (unsigned j = HALTON_FULL; j < n; j++) {
        if (events[j] <= i) {
            const uint64_t b2 = (uint64_t)s->dd[j].base * s->dd[j].base;
            const uint64_t q = i / b2 + 1;
            events[j] = q > UINT64_MAX / b2 ? UINT64_MAX : q * b2;
        }
        if (events[j] < first)
            first = events[j];
    }
    events[n] = first;
}

static void halton_seek_coord(const qmc_seq *s, halton_cursor *v, unsigned j,
                              uint64_t i)
{
    const qmc__digit_dim *dd = &s->dd[j];
    uint32_t *digits = v->digits + (size_t)j * QMC__MAX_DIGITS;
    qmc__digits_of(dd, i, digits);
    uint64_t R = 0;
    for (uint32_t k = 0; k < dd->nlow; k++)
        R = R * dd->base + (s->scramble == QMC_SCRAMBLE_NONE
                                ? digits[k]
                                : qmc__permute_digit(dd, k, digits[k]));
    HR(v, j) = QMC__R_HIGH | R;
    HT(v, j) = i < dd->bK_int ? dd->tail0
                             : qmc__digits_tail(dd, s->scramble, digits);
}

static void halton_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    halton_cursor v = halton_cursor_view(s, c);
    unsigned n = digit_coords(s);
    for (unsigned j = 0; j < n; j++)
        halton_seek_coord(s, &v, j, i);
    for (unsigned j = 0; j <= n; j++)
        v.events[j] = 0;
    halton_events_past(s, v.events, i);
}

/* Add one to the digits k0.. of coordinate j (digits below k0 have just
 * wrapped to 0, or k0 = 0), keeping R and t in step. */
static void halton_increment_from(const qmc_seq *s, halton_cursor *v,
                                  unsigned j, uint32_t k0)
{
    const qmc__digit_dim *dd = &s->dd[j];
    uint32_t *digits = v->digits + (size_t)j * QMC__MAX_DIGITS;
    const uint32_t b = dd->base;
    int high_changed = 0;
    for (uint32_t k = k0; k < dd->ndigits; k++) {
        uint32_t old = digits[k];
        uint32_t next = old + 1 == b ? 0 : old + 1;
        digits[k] = next;
        if (k < dd->nlow) {
            if (s->scramble == QMC_SCRAMBLE_NONE)
                HR(v, j) += next ? dd->weight[k]
                                : -(uint64_t)(b - 1) * dd->weight[k];
            else
                HR(v, j) += ((uint64_t)qmc__permute_digit(dd, k, next) -
                            qmc__permute_digit(dd, k, old)) *
                           dd->weight[k];
        } else {
            high_changed = 1;
        }
        if (next)
            break;
    }
    if (high_changed)
        HT(v, j) = qmc__digits_tail(dd, s->scramble, digits);
}

/* The rare end of an unscrambled carry: digit 2 of coordinate j has
 * just wrapped and R already counts digit 3 as incremented (see
 * halton_coord_step); digits 3, 4, ... */
static void halton_carry_high(const qmc_seq *s, halton_cursor *v, unsigned j)
{
    const qmc__digit_dim *dd = &s->dd[j];
    uint32_t *digits = v->digits + (size_t)j * QMC__MAX_DIGITS;
    const uint32_t b = dd->base;
    for (uint32_t k = 3; k < dd->nlow; k++) {
        if (++digits[k] < b)
            return;
        digits[k] = 0; /* b-1 -> 0: -(b-1) w_k, and +w_k was counted */
        HR(v, j) -= (uint64_t)b * dd->weight[k];
        if (k + 1 < dd->nlow)
            HR(v, j) += dd->weight[k + 1];
    }
    halton_increment_from(s, v, j, dd->nlow);
}

/* The unscrambled step of coordinate j, without a branch, in the form
 * the vector loop takes four at a time (w_k = b^(K-1-k)):
 *     m0 = digit 0 wraps (R >= b^K - w_0):
 *          R += w_1 - (b-1) w_0                     (else R += w_0)
 *     m1 = digit 1 wraps too (R >= b^K - w_1):  R += w_2 - b w_1
 *     m2 = digit 2 wraps too (R >= b^K - w_2):  R += w_3 - b w_2
 * Returns m2, which happens in 1/b^3 of the steps; then
 * halton_carry_high goes on with digit 3 (R counts it as incremented).
 * K >= 4 for every prime base up to the 1024th (8161^4 < 2^52), so
 * w_0 .. w_3 exist. Coordinate 0 (base 2) has all constants 0 and its
 * wrap tests never fire: halton_base2_flip steps it. */
static inline __attribute__((always_inline)) int
halton_coord_step(const qmc_seq *s, halton_cursor *v, unsigned j)
{
    const uint64_t r = HR(v, j);
    const uint64_t m1 = -(uint64_t)(r > HG(s, j, wrap1));
    const uint64_t m2 = -(uint64_t)(r > HG(s, j, wrap2));
    HR(v, j) = r + (r > HG(s, j, wrap0) ? HG(s, j, d0) : HG(s, j, w0)) +
               (HG(s, j, c1) & m1) + (HG(s, j, c2) & m2);
    return (int)(m2 & 1);
}

/* The carries past digit 2 of the coordinates j0 + the set bits of
 * bits (rare: out of line). */
static __attribute__((noinline)) void
halton_carry_bits(const qmc_seq *s, void *cursor, unsigned j0,
                  unsigned bits)
{
    halton_cursor v = halton_cursor_view(s, cursor);
    for (; bits; bits &= bits - 1)
        halton_carry_high(s, &v, j0 + (unsigned)__builtin_ctz(bits));
}

/* The top ctz(i+1) + 1 of base 2's 52 bits (i + 1 < 2^52). */
static inline uint64_t halton_base2_mask(uint64_t i)
{
    const unsigned c = (unsigned)__builtin_ctzll(i + 1);
    return (UINT64_C(1) << 52) - (UINT64_C(1) << (51 - c));
}

/* Coordinate 0 is base 2; below 2^52 (its b^K) its R is the index with
 * its bits reversed, so going from i to i+1 flips the top c+1 of its 52
 * bits, c = ctz(i+1): the mask returned, to XOR into R; from 2^52 on it
 * is 0 and the coordinate is set afresh by halton_base2_far. */
static inline __attribute__((always_inline)) uint64_t
halton_base2_flip(const qmc_seq *s, uint64_t i)
{
    return i + 1 < s->halton_bK_int[0] ? halton_base2_mask(i) : 0;
}

static inline __attribute__((always_inline)) void
halton_base2_far(const qmc_seq *s, halton_cursor *v, uint64_t i)
{
    if (i + 1 >= s->halton_bK_int[0])
        halton_seek_coord(s, v, 0, i + 1);
}

/* The unscrambled step of coordinate j: write it to y[j], step it, and
 * carry past digit 2 when needed. The value RN(a/b^K) is one division,
 * or, with a fused multiply-add, the product q = RN(a y) by the rounded
 * reciprocal y = RN(1/B), B = b^K, and Markstein's correction
 * RN(q + (a - B q) y): the same correctly rounded quotient. q is not
 * always within one ulp of a/B (Markstein's hypothesis), but within
 * (2^53 |By - 1| + 1/2) ulp; the remainder is then exact, and the
 * corrected value is within |a/B - q| |By - 1| of a/B, while a/B (B odd)
 * lies at least ulp / (2B) from any midpoint. That settles every B = b^K
 * of the first 1024 primes but 401, 1327, 8053 and 8093, where only
 * quotients one unit of ulp / (2B) from a midpoint could round wrongly;
 * all of those were checked in exact arithmetic (test_seq checks such
 * quotients for every base). */
static inline __attribute__((always_inline)) void
halton_coord_scalar(const qmc_seq *s, halton_cursor *v, unsigned j,
                    double *restrict y, int use_fma)
{
    double a = qmc__u52_to_double(HR(v, j)) + HT(v, j), x;
    if (use_fma) {
        double q = a * HG(s, j, inv_bK);
        x = fma(fma(-q, HG(s, j, bK), a), HG(s, j, inv_bK), q);
    } else {
        x = a / HG(s, j, bK);
    }
    y[j] = x < QMC__ONE_MINUS_EPS ? x : QMC__ONE_MINUS_EPS;
    if (halton_coord_step(s, v, j))
        halton_carry_bits(s, v->L, j, 1);
}

static void halton_step_generic(const qmc_seq *s, void *cursor, uint64_t i,
                                double *y)
{
    halton_cursor v = halton_cursor_view(s, cursor);
    const unsigned n = digit_coords(s);
    for (unsigned j = 0; j < n; j++)
        halton_coord_scalar(s, &v, j, y, 0);
    if (n) {
        HR(&v, 0) ^= halton_base2_flip(s, i);
        halton_base2_far(s, &v, i);
    }
}

#if QMC__X86_DISPATCH
#define QMC__LD(p) _mm256_loadu_si256((const __m256i *)(const void *)(p))

/* A group's constants (qmc__halton_group) in registers. */
typedef struct halton_consts {
    __m256d inv_bK, bK;
    __m256i wrap0, wrap1, wrap2, w0, d0, c1, c2;
} halton_consts;

static inline __attribute__((target("avx2,fma"), always_inline)) halton_consts
halton_consts_load(const qmc__halton_group *G)
{
    halton_consts c = {_mm256_loadu_pd(G->inv_bK), _mm256_loadu_pd(G->bK),
                       QMC__LD(G->wrap0),          QMC__LD(G->wrap1),
                       QMC__LD(G->wrap2),          QMC__LD(G->w0),
                       QMC__LD(G->d0),             QMC__LD(G->c1),
                       QMC__LD(G->c2)};
    return c;
}

/* halton_coord_step for the four coordinates of R (constants G, tails
 * t): writes them to y[0..3], steps R, XORs flip into it (coordinate 0's
 * base-2 step, see halton_groups_avx2) and returns the mask of the
 * coordinates whose digit 2 wrapped (their carry past it is the
 * caller's). t NULL when every tail is 0 (all indices below every b^K):
 * then a < b^K - 1/2 and the quotient rounds below 1 without the clamp. */
static inline __attribute__((target("avx2,fma"), always_inline)) unsigned
halton_group_regs(__m256i *restrict R, const halton_consts *restrict G,
                  const double *t, double *y, __m256i flip)
{
    const __m256d two52 = _mm256_set1_pd(0x1p52);
    const __m256d below1 = _mm256_set1_pd(QMC__ONE_MINUS_EPS);
    __m256i r = *R;
    __m256d a = _mm256_sub_pd(_mm256_castsi256_pd(r), two52);
    if (t)
        a = _mm256_add_pd(a, _mm256_loadu_pd(t));
    __m256d inv = G->inv_bK;
    __m256d q = _mm256_mul_pd(a, inv);
    __m256d e = _mm256_fnmadd_pd(q, G->bK, a);
    __m256d x = _mm256_fmadd_pd(e, inv, q);
    if (t)
        x = _mm256_min_pd(x, below1);
    _mm256_storeu_pd(y, x);
    /* 2^52 + R < 2^63, so the signed compares are right */
    const __m256i m0 = _mm256_cmpgt_epi64(r, G->wrap0);
    const __m256i m1 = _mm256_cmpgt_epi64(r, G->wrap1);
    const __m256i m2 = _mm256_cmpgt_epi64(r, G->wrap2);
    const __m256i step0 = _mm256_castpd_si256(_mm256_blendv_pd(
        _mm256_castsi256_pd(G->w0), _mm256_castsi256_pd(G->d0),
        _mm256_castsi256_pd(m0)));
    const __m256i carry = _mm256_add_epi64(_mm256_and_si256(m1, G->c1),
                                           _mm256_and_si256(m2, G->c2));
    r = _mm256_add_epi64(_mm256_add_epi64(r, step0), carry);
    *R = _mm256_xor_si256(r, flip);
    return (unsigned)_mm256_movemask_pd(_mm256_castsi256_pd(m2));
}

/* halton_group_regs, no tails and no flip, for a group of bases >= 11,
 * whose digit 1 wraps in at most one step in 121: the common step tests
 * digit 0 alone. Returns 0 with R stepped, or, when some digit 1 wraps
 * (tested only if test_digit1: the caller may know that none does), 1
 * with R as it was, for halton_group_regs to step. */
static inline __attribute__((target("avx2,fma"), always_inline)) unsigned
halton_group_digit0(__m256i *restrict R, const halton_consts *restrict G,
                    double *y, int test_digit1)
{
    const __m256d two52 = _mm256_set1_pd(0x1p52);
    const __m256i r = *R;
    const __m256d a = _mm256_sub_pd(_mm256_castsi256_pd(r), two52);
    const __m256d q = _mm256_mul_pd(a, G->inv_bK);
    const __m256d e = _mm256_fnmadd_pd(q, G->bK, a);
    _mm256_storeu_pd(y, _mm256_fmadd_pd(e, G->inv_bK, q));
    if (test_digit1 &&
        __builtin_expect(_mm256_movemask_pd(_mm256_castsi256_pd(
                             _mm256_cmpgt_epi64(r, G->wrap1))) != 0,
                         0))
        return 1;
    const __m256i m0 = _mm256_cmpgt_epi64(r, G->wrap0);
    *R = _mm256_add_epi64(
        r, _mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(G->w0),
                                                _mm256_castsi256_pd(G->d0),
                                                _mm256_castsi256_pd(m0))));
    return 0;
}

/* halton_group_regs on the group L, through memory. */
static inline __attribute__((target("avx2,fma"), always_inline)) unsigned
halton_group_avx2(halton_lanes *restrict L,
                  const qmc__halton_group *restrict G, double *y,
                  int with_tail, __m256i flip)
{
    __m256i R = QMC__LD(L->R);
    const halton_consts C = halton_consts_load(G);
    unsigned bits = halton_group_regs(&R, &C, with_tail ? L->t : NULL, y, flip);
    _mm256_storeu_si256((__m256i *)(void *)L->R, R);
    return bits;
}

/* halton_coord_step four coordinates at a time from coordinate j0 (a
 * multiple of 4), then the last n % 4 one by one. */
static inline __attribute__((target("avx2,fma"), always_inline)) void
halton_groups_avx2(const qmc_seq *s, halton_cursor *v, unsigned j0,
                   unsigned n, double *y, int with_tail, uint64_t flip0)
{
    /* coordinate 0's base-2 flip goes into the first group's vector:
     * a 64-bit store into the 256-bit group just stored would keep the
     * next call's load of it from being forwarded (a stall every step) */
    __m256i flip = _mm256_set_epi64x(0, 0, 0, (long long)flip0);
    /* pointers walked in locals: the stores could otherwise alias the
     * handle's fields and force reloads every group (not restrict: the
     * carries go on through v->L) */
    halton_lanes *L = v->L + j0 / 4;
    const qmc__halton_group *G = s->halton_grp + j0 / 4;
    const unsigned full = n & ~3u;
    for (unsigned j = j0; j < full; j += 4, L++, G++) {
        unsigned bits = halton_group_avx2(L, G, y + j, with_tail, flip);
        flip = _mm256_setzero_si256();
        if (__builtin_expect(bits != 0, 0))
            halton_carry_bits(s, v->L, j, bits);
    }
    for (unsigned j = full > j0 ? full : j0; j < n; j++)
        halton_coord_scalar(s, v, j, y, 1);
    if (!full)
        HR(v, 0) ^= flip0;
}

static inline __attribute__((target("avx2,fma"), always_inline)) void
halton_step_avx2_body(const qmc_seq *s, void *cursor, uint64_t i, double *y)
{
    halton_cursor v = halton_cursor_view(s, cursor);
    const unsigned n = digit_coords(s);
    if (!n)
        return;
    const uint64_t flip0 = halton_base2_flip(s, i);
    if (i < s->halton_min_bK)
        halton_groups_avx2(s, &v, 0, n, y, 0, flip0);
    else
        halton_groups_avx2(s, &v, 0, n, y, 1, flip0);
    halton_base2_far(s, &v, i);
}

__attribute__((target("avx2,fma"))) static void
halton_step_avx2(const qmc_seq *s, void *cursor, uint64_t i, double *y)
{
    halton_step_avx2_body(s, cursor, i, y);
}

/* The whole of qmc_seq_next in one call. */
__attribute__((target("avx2,fma"))) static qmc_status
halton_next_avx2(qmc_seq *s, double *x)
{
    uint64_t i = s->cursor_index;
    if (i >= s->max_index)
        return qmc__seq_next_general(s, x);
    hammersley_first(s, i, x);
    halton_step_avx2_body(s, s->cursor, i, x + s->first_digit_coord);
    s->cursor_index = i + 1;
    return QMC_OK;
}

/* halton_base2_mask(i) in lane 0, for halton_group_avx2 to XOR into base
 * 2's R going from i to i + 1 (i + 1 < 2^52). */
static inline __attribute__((target("avx2,fma"), always_inline)) __m256i
halton_base2_lane(uint64_t i)
{
    return _mm256_set_epi64x(0, 0, 0, (long long)halton_base2_mask(i));
}

/* The rest of halton_next_fast_avx2's step when groups 0 and 1 carried
 * past digit 2 in the coordinates of bits or a digit 1 of groups 2.. may
 * wrap (an event): the carries, groups 2.. in full, and the events past
 * i + 1. Out of line. */
__attribute__((target("avx2,fma"), noinline)) static qmc_status
halton_next_events_avx2(qmc_seq *s, double *x, uint64_t i, unsigned bits)
{
    halton_cursor v = halton_cursor_view(s, s->cursor);
    if (bits)
        halton_carry_bits(s, v.L, 0, bits);
    if (s->dims > HALTON_FULL)
        halton_groups_avx2(s, &v, HALTON_FULL, s->dims, x, 0, 0);
    if (i + 1 >= v.events[s->dims]) /* not when only a carry led here */
        halton_events_past(s, v.events, i + 1);
    s->cursor_index = i + 1;
    return QMC_OK;
}

/* The whole of qmc_seq_next for Halton (not Hammersley), dims a multiple
 * of 4, while the index is below every b^K - 1 (no tails, and base 2 is
 * still reversing bits): groups 0 and 1 (bases 2 to 19) in full, and,
 * between events, groups 2.. for digit 0 alone, in a loop that calls
 * nothing (a call in it would make the step save and restore the values
 * it keeps across the call); the rest goes on in halton_next_events_avx2,
 * as a tail call. */
__attribute__((target("avx2,fma"))) static qmc_status
halton_next_fast_avx2(qmc_seq *s, double *x)
{
    const uint64_t i = s->cursor_index;
    if (__builtin_expect(i >= s->halton_fast_limit, 0))
        return halton_next_avx2(s, x);
    /* not restrict: the tail call goes on through s->cursor */
    halton_lanes *L = s->cursor;
    const qmc__halton_group *G = s->halton_grp;
    const unsigned n = s->dims; /* a multiple of 4 */
    const uint64_t next_event = halton_cursor_view(s, L).events[n];
    /* i + 1 < 2^52 */
    unsigned bits = halton_group_avx2(L, G, x, 0, halton_base2_lane(i));
    if (n >= HALTON_FULL)
        bits |= halton_group_avx2(L + 1, G + 1, x + 4, 0,
                                  _mm256_setzero_si256())
                << 4;
    if (__builtin_expect(bits != 0 || i + 1 >= next_event, 0))
        return halton_next_events_avx2(s, x, i, bits);
    for (unsigned j = HALTON_FULL; j < n; j += 4) {
        halton_lanes *Lg = L + j / 4;
        __m256i R = QMC__LD(Lg->R);
        const halton_consts C = halton_consts_load(G + j / 4);
        halton_group_digit0(&R, &C, x + j, 0);
        _mm256_storeu_si256((__m256i *)(void *)Lg->R, R);
    }
    s->cursor_index = i + 1;
    return QMC_OK;
}

/* Points i .. i+count-1 of group g (coordinates 4g .. 4g+3) into y + 4g,
 * y + 4g + stride, ...: the group's R and constants stay in registers
 * from one point to the next. base2: g = 0, whose lane 0 is base 2. */
static inline __attribute__((target("avx2,fma"), always_inline)) void
halton_run_group(const qmc_seq *s, halton_lanes *lanes, unsigned g,
                 uint64_t i, size_t count, double *y, size_t stride,
                 int base2)
{
    halton_lanes *L = lanes + g;
    /* the constants in locals: the stores to y could otherwise alias
     * them and force reloads every step */
    const halton_consts C = halton_consts_load(s->halton_grp + g);
    __m256i R = QMC__LD(L->R);
    y += 4 * (size_t)g;
    for (size_t k = 0; k < count; k++, y += stride) {
        unsigned bits = 0;
        if (base2)
            bits = halton_group_regs(&R, &C, NULL, y, halton_base2_lane(i + k));
        else if (__builtin_expect(halton_group_digit0(&R, &C, y, 1), 0))
            bits = halton_group_regs(&R, &C, NULL, y, _mm256_setzero_si256());
        if (__builtin_expect(bits != 0, 0)) {
            _mm256_storeu_si256((__m256i *)(void *)L->R, R);
            halton_carry_bits(s, lanes, 4 * g, bits);
            R = QMC__LD(L->R);
        }
    }
    _mm256_storeu_si256((__m256i *)(void *)L->R, R);
}

/* Points i .. i+count-1 of the unscrambled cursor (at i) into y,
 * y + stride, ... (digit coordinates only), leaving the cursor at i +
 * count; for i + count <= halton_fast_limit (no tails, base 2 reversing
 * bits) and at least four digit coordinates. Group by group, so that a
 * step loads and stores no state. */
__attribute__((target("avx2,fma"))) static void
halton_run_avx2(const qmc_seq *s, void *cursor, uint64_t i, size_t count,
                double *y, size_t stride)
{
    halton_cursor v = halton_cursor_view(s, cursor);
    const unsigned n = digit_coords(s), full = n & ~3u;
    halton_run_group(s, v.L, 0, i, count, y, stride, 1);
    for (unsigned g = 1; g < full / 4; g++)
        halton_run_group(s, v.L, g, i, count, y, stride, 0);
    for (unsigned j = full; j < n; j++)
        for (size_t k = 0; k < count; k++)
            halton_coord_scalar(s, &v, j, y + k * stride, 1);
}

/* qmc_seq_points' path: the steps in one function. */
__attribute__((target("avx2,fma"))) static void
halton_steps_avx2(const qmc_seq *s, void *cursor, uint64_t i, size_t count,
                  double *x)
{
    /* chunks of points small enough that the group passes over them
     * find them in the cache */
    enum { CHUNK = 16 };
    if (digit_coords(s) >= 4)
        while (count >= CHUNK && i + CHUNK <= s->halton_fast_limit) {
            for (size_t k = 0; k < CHUNK; k++)
                hammersley_first(s, i + k, x + k * s->dims);
            halton_run_avx2(s, cursor, i, CHUNK, x + s->first_digit_coord,
                            s->dims);
            i += CHUNK;
            count -= CHUNK;
            x += CHUNK * (size_t)s->dims;
        }
    for (size_t k = 0; k < count; k++, i++, x += s->dims) {
        hammersley_first(s, i, x);
        halton_step_avx2_body(s, cursor, i, x + s->first_digit_coord);
    }
}
#undef QMC__LD
#endif

/* The steps of the unscrambled Halton and Hammersley cursor. */
static void halton_steps_unscrambled(const qmc_seq *s, void *cursor,
                                     uint64_t i, size_t count, double *x)
{
    for (size_t k = 0; k < count; k++, i++, x += s->dims) {
        hammersley_first(s, i, x);
        s->halton_step(s, cursor, i, x + s->first_digit_coord);
    }
}

static void halton_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                               int advance, double *x)
{
    halton_cursor v = halton_cursor_view(s, c);
    unsigned n = digit_coords(s);
    double *y = x + s->first_digit_coord;
    hammersley_first(s, i, x);
    if (s->scramble == QMC_SCRAMBLE_OWEN) {
        for (unsigned j = 0; j < n; j++) {
            y[j] = qmc__digits_value(&s->dd[j], s->scramble,
                                     v.digits + (size_t)j * QMC__MAX_DIGITS);
            if (advance)
                halton_increment_from(s, &v, j, 0);
        }
        return;
    }
    if (s->scramble == QMC_SCRAMBLE_NONE && advance) {
        s->halton_step(s, c, i, y);
        return;
    }
    for (unsigned j = 0; j < n; j++)
        y[j] = qmc__assemble(HR(&v, j), HT(&v, j), s->dd[j].bK);
    if (advance)
        for (unsigned j = 0; j < n; j++)
            halton_increment_from(s, &v, j, 0);
}

static const qmc__seq_ops halton_ops = {
    halton_point, halton_cursor_bytes, halton_cursor_seek, halton_cursor_next};

/* The largest c with b^c <= QMC__CHUNK_TABLE_MAX, or 0 when c < 2 (a table
 * of single digits saves nothing); base 2 reverses bits instead. */
static uint32_t chunk_digits(uint32_t b, uint64_t *size)
{
    uint32_t c = 0;
    uint64_t p = 1;
    while (p * b <= QMC__CHUNK_TABLE_MAX) {
        p *= b;
        c++;
    }
    *size = p;
    return b > 2 && c >= 2 ? c : 0;
}

/* One block: the hot fields side by side (each array on a cache line),
 * then the chunk tables. */
static qmc_status halton_tables(qmc_seq *s, unsigned n)
{
    size_t table = 0;
    for (unsigned j = 0; j < n; j++) {
        uint64_t size;
        if (chunk_digits(s->dd[j].base, &size))
            table += size;
    }
    /* the groups of four for qmc__halton_ra4: base 2 and the bases
     * without a chunk table read tables of their own there */
    enum { BASE2_BITS = 12, IDENTITY = 8192 /* > the 1024th prime */ };
    const unsigned nra4 = s->scramble == QMC_SCRAMBLE_NONE ? n / 4 : 0;
    int identity = 0;
    for (unsigned j = 0; j < 4 * nra4; j++) {
        uint64_t size;
        if (s->dd[j].base != 2 && !chunk_digits(s->dd[j].base, &size))
            identity = 1;
    }
    if (nra4)
        table += ((size_t)1 << BASE2_BITS) + (identity ? IDENTITY : 0);
    const size_t ng = groups4(n);
    /* the arrays after the groups start on a cache line too */
    const size_t grp_bytes = (ng * sizeof(qmc__halton_group) + QMC__ALIGN - 1) &
                             ~(size_t)(QMC__ALIGN - 1);
    size_t hot = grp_bytes +
                 lanes8(n) * (4 * sizeof(double) + sizeof(uint64_t) +
                              sizeof(qmc__halton_ra)) +
                 nra4 * sizeof(qmc__halton_ra4) +
                 lanes8(2 * (size_t)nra4) * sizeof(uint64_t);
    void *start;
    s->halton_mem = qmc__aligned_calloc(&s->alloc,
                                        hot + table * sizeof(uint16_t), &start);
    if (!s->halton_mem)
        return QMC_ERR_OUT_OF_MEMORY;
    unsigned char *p = start;
    s->halton_grp = (qmc__halton_group *)(void *)p;
    s->halton_bK = (double *)(void *)(p + grp_bytes);
    s->halton_inv_bK = s->halton_bK + lanes8(n);
    s->halton_sB = s->halton_inv_bK + lanes8(n);
    s->halton_sinv = s->halton_sB + lanes8(n);
    s->halton_bK_int = (uint64_t *)(void *)(s->halton_sinv + lanes8(n));
    s->halton_ra = (qmc__halton_ra *)(void *)(s->halton_bK_int + lanes8(n));
    s->halton_ra4 = (qmc__halton_ra4 *)(void *)(s->halton_ra + lanes8(n));
    s->halton_ra4_groups = nra4;
    s->halton_ra4_lim = (uint64_t *)(void *)(s->halton_ra4 + nra4);
    uint16_t *rev = (uint16_t *)(void *)(p + hot);
    s->halton_rev = rev;
    size_t identity_at = 0;
    if (nra4) { /* base 2's table first, then m -> m */
        for (uint32_t m = 0; m < (UINT32_C(1) << BASE2_BITS); m++)
            rev[m] = (uint16_t)(qmc__reverse_bits64(m) >> (64 - BASE2_BITS));
        rev += (size_t)1 << BASE2_BITS;
        if (identity) {
            identity_at = (size_t)(rev - s->halton_rev);
            for (uint32_t m = 0; m < IDENTITY; m++)
                rev[m] = (uint16_t)m;
            rev += IDENTITY;
        }
    }
    for (unsigned j = 0; j < n; j++) {
        qmc__digit_dim *dd = &s->dd[j];
        const uint64_t b = dd->base, *w = dd->weight;
        s->halton_bK[j] = dd->bK;
        s->halton_inv_bK[j] = 1.0 / dd->bK;
        s->halton_bK_int[j] = dd->bK_int;
        HG(s, j, inv_bK) = s->halton_inv_bK[j];
        HG(s, j, bK) = dd->bK;
        if (j == 0) { /* base 2: stepped apart, see halton_base2_flip */
            HG(s, j, wrap0) = HG(s, j, wrap1) = HG(s, j, wrap2) =
                (uint64_t)INT64_MAX;
        } else {
            HG(s, j, w0) = w[0];
            HG(s, j, wrap0) = QMC__R_HIGH | (dd->bK_int - w[0] - 1);
            HG(s, j, wrap1) = QMC__R_HIGH | (dd->bK_int - w[1] - 1);
            HG(s, j, wrap2) = QMC__R_HIGH | (dd->bK_int - w[2] - 1);
            HG(s, j, d0) = w[1] - (b - 1) * w[0];
            HG(s, j, c1) = w[2] - b * w[1];
            HG(s, j, c2) = w[3] - b * w[2];
        }
        if (j == 0 || dd->bK_int < s->halton_min_bK)
            s->halton_min_bK = dd->bK_int;
        s->halton_sB[j] = (double)b; /* no table: digit by digit */
        s->halton_sinv[j] = 1.0 / (double)b;
        uint64_t size;
        uint32_t c = chunk_digits(dd->base, &size);
        if (!c || s->scramble != QMC_SCRAMBLE_NONE)
            continue;
        dd->chunk = c;
        dd->chunk_div = qmc__divider_make(size);
        dd->chunk_rev = rev;
        s->halton_sB[j] = (double)size;
        s->halton_sinv[j] = 1.0 / (double)size;
        /* 2c <= K: b^(2c) <= 4096^2 < 2^52 */
        qmc__halton_ra ra = {rev, size, dd->weight[c - 1],
                             dd->weight[2 * c - 1]};
        s->halton_ra[j] = ra;
        for (uint64_t m = 0; m < size; m++) {
            uint64_t r = 0, q = m;
            for (uint32_t k = 0; k < c; k++) {
                r = r * dd->base + q % dd->base;
                q /= dd->base;
            }
            rev[m] = (uint16_t)r;
        }
        rev += size;
    }
    for (unsigned j = 0; j < 4 * nra4; j++) {
        const qmc__digit_dim *dd = &s->dd[j];
        uint32_t c = dd->chunk;
        uint64_t B = dd->chunk_div.d;
        double off = (double)(size_t)(dd->chunk_rev - s->halton_rev);
        if (dd->base == 2) {
            c = BASE2_BITS;
            B = UINT64_C(1) << BASE2_BITS;
            off = 0.0;
        } else if (!c) { /* digit by digit: B = b, rev m = m */
            c = 1;
            B = dd->base;
            off = (double)identity_at;
        }
        qmc__halton_ra4 *G = &s->halton_ra4[j / 4];
        const unsigned l = j % 4;
        /* 3c <= K: b^(3c) <= 4096^3 = 2^36, or b^3 <= 8161^3 < b^4 */
        G->B[l] = (double)B;
        double inv = 1.0 / (double)B;
        if (fma(inv, (double)B, -1.0) < 0.0) /* below 1/B: one ulp up */
            inv = nextafter(inv, 1.0);
        G->invB[l] = inv;
        G->off[l] = off;
        G->w1[l] = (double)dd->weight[c - 1];
        G->w2[l] = (double)dd->weight[2 * c - 1];
        G->w3[l] = (double)dd->weight[3 * c - 1];
        G->inv_bK[l] = s->halton_inv_bK[j];
        G->bK[l] = dd->bK;
        const uint64_t B2 = B * B, B3 = B2 * B;
        uint64_t *lim = s->halton_ra4_lim + 2 * (j / 4);
        if (!l || B2 < lim[0])
            lim[0] = B2;
        if (!l || B3 < lim[1])
            lim[1] = B3;
    }
    return QMC_OK;
}

void qmc__halton_use_portable(qmc_seq *s)
{
    s->halton_step = halton_step_generic;
    s->halton_assemble = halton_assemble_generic;
    s->halton_split = halton_split_generic;
    s->halton_ra4_run = NULL;
    s->next = qmc__seq_next_general;
    if (s->steps)
        s->steps = halton_steps_unscrambled;
}

qmc_status qmc__halton_init(qmc_seq *s)
{
    if (s->kind == QMC_SEQ_HAMMERSLEY) {
        if (s->point_count < 1 || s->point_count > (UINT64_C(1) << 53))
            return QMC_ERR_INVALID_ARG;
        s->first_digit_coord = 1;
        s->max_index = s->point_count - 1;
    } else {
        s->first_digit_coord = 0;
        s->max_index = UINT64_MAX;
    }
    unsigned n = digit_coords(s);
    if (n) {
        s->dd = qmc__calloc(&s->alloc, n, sizeof *s->dd);
        if (!s->dd)
            return QMC_ERR_OUT_OF_MEMORY;
    }
    for (unsigned j = 0; j < n; j++)
        qmc__digit_dim_init(&s->dd[j], qmc__prime(j),
                            qmc__hash3(s->seed, j, 0x4a4c54), s->scramble);
    s->ops = &halton_ops;
    s->halton_step = halton_step_generic;
    s->halton_assemble = halton_assemble_generic;
    s->halton_split = halton_split_generic;
#if QMC__X86_DISPATCH
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
        s->halton_step = halton_step_avx2;
        s->halton_assemble = halton_assemble_avx2;
        s->halton_split = halton_split_avx2;
    }
#endif
    if (s->scramble == QMC_SCRAMBLE_NONE) {
        s->steps = halton_steps_unscrambled;
#if QMC__X86_DISPATCH
        if (s->halton_step == halton_step_avx2) {
            s->steps = halton_steps_avx2;
            /* dims % 4 != 0: the last coordinates would take the tail
             * call on every step, slower than halton_next_avx2 (at d = 2,
             * 1.92x against 2.40x GSL's speed in one process) */
            s->next = s->kind == QMC_SEQ_HALTON && s->dims % 4 == 0
                          ? halton_next_fast_avx2
                          : halton_next_avx2;
        }
#endif
    }
    qmc_status st = n ? halton_tables(s, n) : QMC_OK;
    if (st == QMC_OK)
        st = qmc__digit_perm_tables(s, s->dd, n);
#if QMC__X86_DISPATCH
    if (st == QMC_OK && s->halton_ra4_groups &&
        s->halton_split == halton_split_avx2)
        s->halton_ra4_run = halton_ra4_avx2;
#endif
    s->halton_fast_limit = s->halton_min_bK ? s->halton_min_bK - 1 : 0;
    return st;
}

/* ---- Faure ---------------------------------------------------------------
 * Coordinate j has digits y = C_j a (mod b), a the digits of the index and
 * C_j = P^j, P the upper-triangular Pascal matrix: C_j(k,l) =
 * binom(k,l) j^(k-l) mod b, the entry mapping a_k to y_l (l <= k).
 * Moving from i to i+1 changes digits a_0..a_c by +1 (mod b) each (the
 * carried digits go from b-1 to 0), so the cursor adds columns 0..c.
 */
typedef struct faure_cursor {
    uint32_t a[QMC__MAX_DIGITS];
    /* followed by dims x QMC__MAX_DIGITS digits y */
} faure_cursor;

static const uint32_t *faure_matrix(const qmc_seq *s, unsigned j)
{
    size_t P = s->dd[0].ndigits;
    return s->faure_c + (size_t)j * P * P;
}

static void faure_apply(const qmc_seq *s, unsigned j, const uint32_t *a,
                        uint32_t used, uint32_t *y)
{
    const qmc__digit_dim *dd = &s->dd[j];
    const uint32_t P = dd->ndigits, b = dd->base;
    const uint32_t *C = faure_matrix(s, j);
    for (uint32_t l = 0; l < P; l++) {
        uint64_t sum = 0;
        for (uint32_t k = l; k < used; k++)
            sum += (uint64_t)C[k * P + l] * a[k];
        y[l] = (uint32_t)(sum % b);
    }
}

static uint32_t used_digits(const uint32_t *a, uint32_t P)
{
    while (P && a[P - 1] == 0)
        P--;
    return P;
}

static void faure_point(const qmc_seq *s, uint64_t i, unsigned first,
                        unsigned count, double *x)
{
    uint32_t a[QMC__MAX_DIGITS], y[QMC__MAX_DIGITS];
    qmc__digits_of(&s->dd[0], i, a);
    uint32_t used = used_digits(a, s->dd[0].ndigits);
    for (unsigned j = first; j < first + count; j++) {
        faure_apply(s, j, a, used, y);
        x[j - first] = qmc__digits_value(&s->dd[j], s->scramble, y);
    }
}

static size_t faure_cursor_bytes(const qmc_seq *s)
{
    return sizeof(faure_cursor) +
           (size_t)s->dims * QMC__MAX_DIGITS * sizeof(uint32_t);
}

static uint32_t *faure_y(void *c, unsigned j)
{
    return (uint32_t *)(void *)((unsigned char *)c + sizeof(faure_cursor)) +
           (size_t)j * QMC__MAX_DIGITS;
}

static void faure_cursor_seek(const qmc_seq *s, void *c, uint64_t i)
{
    faure_cursor *fc = c;
    qmc__digits_of(&s->dd[0], i, fc->a);
    uint32_t used = used_digits(fc->a, s->dd[0].ndigits);
    for (unsigned j = 0; j < s->dims; j++)
        faure_apply(s, j, fc->a, used, faure_y(c, j));
}

static void faure_cursor_next(const qmc_seq *s, void *c, uint64_t i,
                              int advance, double *x)
{
    (void)i;
    faure_cursor *fc = c;
    const uint32_t P = s->dd[0].ndigits, b = s->dd[0].base;
    for (unsigned j = 0; j < s->dims; j++)
        x[j] = qmc__digits_value(&s->dd[j], s->scramble, faure_y(c, j));
    if (!advance)
        return;
    uint32_t top = 0; /* digits 0..top change */
    while (top < P && fc->a[top] == b - 1)
        fc->a[top++] = 0;
    if (top < P)
        fc->a[top]++;
    else
        top = P - 1;
    for (unsigned j = 0; j < s->dims; j++) {
        const uint32_t *C = faure_matrix(s, j);
        uint32_t *y = faure_y(c, j);
        for (uint32_t l = 0; l <= top; l++) {
            uint64_t sum = y[l];
            for (uint32_t k = l; k <= top; k++)
                sum += C[k * P + l];
            y[l] = (uint32_t)(sum % b);
        }
    }
}

static const qmc__seq_ops faure_ops = {faure_point, faure_cursor_bytes,
                                       faure_cursor_seek, faure_cursor_next};

qmc_status qmc__faure_init(qmc_seq *s)
{
    uint32_t b = qmc__next_prime(s->dims < 2 ? 2 : s->dims);
    s->dd = qmc__calloc(&s->alloc, s->dims, sizeof *s->dd);
    if (!s->dd)
        return QMC_ERR_OUT_OF_MEMORY;
    for (unsigned j = 0; j < s->dims; j++)
        qmc__digit_dim_init(&s->dd[j], b, qmc__hash3(s->seed, j, 0x464155),
                            s->scramble);
    const uint32_t P = s->dd[0].ndigits;
    s->faure_c = qmc__calloc(&s->alloc, (size_t)s->dims * P * P,
                             sizeof *s->faure_c);
    if (!s->faure_c)
        return QMC_ERR_OUT_OF_MEMORY;
    /* binom(k,l) mod b by Pascal's rule, once; then each C_j */
    uint32_t *tmp = qmc__calloc(&s->alloc, (size_t)P * P, sizeof *tmp);
    if (!tmp)
        return QMC_ERR_OUT_OF_MEMORY;
    for (uint32_t k = 0; k < P; k++)
        for (uint32_t l = 0; l <= k; l++)
            tmp[k * P + l] = (l == 0 || l == k)
                                 ? 1
                                 : (tmp[(k - 1) * P + l - 1] +
                                    tmp[(k - 1) * P + l]) % b;
    for (unsigned j = 0; j < s->dims; j++) {
        uint32_t *C = s->faure_c + (size_t)j * P * P;
        uint32_t pw[QMC__MAX_DIGITS]; /* j^e mod b */
        pw[0] = 1;
        for (uint32_t e = 1; e < P; e++)
            pw[e] = (uint32_t)((uint64_t)pw[e - 1] * (j % b) % b);
        for (uint32_t k = 0; k < P; k++)
            for (uint32_t l = 0; l < P; l++)
                C[k * P + l] =
                    l <= k ? (uint32_t)((uint64_t)tmp[k * P + l] * pw[k - l] % b)
                           : 0;
    }
    qmc__free(&s->alloc, tmp);
    s->max_index = UINT64_MAX;
    s->ops = &faure_ops;
    return qmc__digit_perm_tables(s, s->dd, s->dims);
}
