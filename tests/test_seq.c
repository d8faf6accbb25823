/* Tests of the sequence module against independent references: values
 * worked out by hand, Joe and Kuo's direction numbers read from their file,
 * glibc's drand48, net properties counted box by box, brute-force
 * discrepancies and an independent modular inverse. */
#define _DEFAULT_SOURCE /* srand48/drand48 */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "qmc_test.h"
#include "qmcgi/seq.h"
#include "seq/seq_internal.h"

static const qmc_seq_kind all_kinds[] = {QMC_SEQ_HALTON, QMC_SEQ_HAMMERSLEY,
                                         QMC_SEQ_FAURE,  QMC_SEQ_SOBOL,
                                         QMC_SEQ_DRAND48, QMC_SEQ_EICG};
#define NKINDS (sizeof all_kinds / sizeof all_kinds[0])

static qmc_seq *make(qmc_seq_kind kind, unsigned dims, qmc_scramble scr,
                     uint64_t seed, uint64_t n)
{
    qmc_seq_options o;
    qmc_seq_options_default(&o);
    o.scramble = scr;
    o.seed = seed;
    o.point_count = n;
    qmc_seq *s = NULL;
    assert_int_equal(qmc_seq_create(&s, kind, dims, &o), QMC_OK);
    return s;
}

/* Two equal sequences: a with the loops chosen for the CPU, b with the
 * portable ones. */
static void make_cpu_and_portable(qmc_seq_kind kind, unsigned dims,
                                  qmc_scramble scr, uint64_t seed,
                                  uint64_t n, qmc_seq **a, qmc_seq **b)
{
    *a = make(kind, dims, scr, seed, n);
    *b = make(kind, dims, scr, seed, n);
    qmc__seq_use_portable(*b);
}

static int kind_scrambles(qmc_seq_kind k)
{
    return k != QMC_SEQ_DRAND48 && k != QMC_SEQ_EICG;
}

/* ---- radical inverse --------------------------------------------------- */

static void radical_inverse_by_hand(void **state)
{
    (void)state;
    /* van der Corput, base 2 */
    assert_true(qmc_radical_inverse(2, 0) == 0.0);
    assert_true(qmc_radical_inverse(2, 1) == 0.5);
    assert_true(qmc_radical_inverse(2, 2) == 0.25);
    assert_true(qmc_radical_inverse(2, 3) == 0.75);
    assert_true(qmc_radical_inverse(2, 4) == 0.125);
    assert_true(qmc_radical_inverse(2, 5) == 0.625);
    assert_true(qmc_radical_inverse(2, 6) == 0.375);
    assert_true(qmc_radical_inverse(2, 11) == 0.8125); /* 1011 -> .1101 */
    /* base 3: 1 -> 1/3, 2 -> 2/3, 3 = 10_3 -> 1/9, 5 = 12_3 -> 7/9 */
    assert_true(qmc_radical_inverse(3, 1) == 1.0 / 3.0);
    assert_true(qmc_radical_inverse(3, 2) == 2.0 / 3.0);
    assert_true(qmc_radical_inverse(3, 3) == 1.0 / 9.0);
    assert_true(qmc_radical_inverse(3, 4) == 4.0 / 9.0);
    assert_true(qmc_radical_inverse(3, 5) == 7.0 / 9.0);
    assert_true(qmc_radical_inverse(3, 8) == 8.0 / 9.0);
    assert_true(qmc_radical_inverse(3, 9) == 1.0 / 27.0);
    /* base 10: 123 -> 0.321, 1000 -> 0.0001 */
    assert_true(qmc_radical_inverse(10, 123) == 321.0 / 1000.0);
    assert_true(qmc_radical_inverse(10, 1000) == 1.0 / 10000.0);
    /* powers of two stay exact far out */
    assert_true(qmc_radical_inverse(2, UINT64_C(1) << 32) == 0x1p-33);
    assert_true(qmc_radical_inverse(2, UINT64_C(1) << 53) == 0x1p-54);
    assert_true(qmc_radical_inverse(2, UINT64_C(1) << 63) == 0x1p-64);
}

/* Independent reference: digits with the / operator, the exact rational
 * R / b^m, one correctly rounded division (valid while b^m <= 2^53). */
static double reference_radical_inverse(uint64_t b, uint64_t i)
{
    uint64_t R = 0, bm = 1;
    while (i) {
        R = R * b + i % b;
        bm *= b;
        i /= b;
    }
    return (double)R / (double)bm;
}

/* Correctly rounded while i < b^K, b^K the largest power of b <= 2^52 (the
 * library's digit split); beyond, up to the largest power <= 2^53 where the
 * reference is still exact, within one ulp. */
static void radical_inverse_is_correctly_rounded(void **state)
{
    (void)state;
    const unsigned bases[] = {2, 3, 5, 7, 10, 11, 13, 61, 67, 1009, 7919, 65537};
    uint64_t x = 12345;
    for (size_t bi = 0; bi < sizeof bases / sizeof bases[0]; bi++) {
        uint64_t b = bases[bi];
        uint64_t bK = 1, limit = 1;
        while (bK <= (UINT64_C(1) << 52) / b)
            bK *= b;
        while (limit <= (UINT64_C(1) << 53) / b)
            limit *= b;
        for (int t = 0; t < 2000; t++) {
            x = qmc__mix64(x);
            uint64_t i = x % bK;
            assert_true(qmc_radical_inverse((unsigned)b, i) ==
                        reference_radical_inverse(b, i));
        }
        if (limit == bK)
            continue;
        for (int t = 0; t < 2000; t++) {
            x = qmc__mix64(x);
            uint64_t i = bK + x % (limit - bK);
            double ref = reference_radical_inverse(b, i);
            double v = qmc_radical_inverse((unsigned)b, i);
            assert_true(fabs(v - ref) <= nextafter(ref, 1.0) - ref);
        }
    }
}

static void radical_inverse_hard_cases(void **state)
{
    (void)state;
    const uint64_t idx[] = {0,
                            UINT64_C(0xffffffff),
                            UINT64_C(0x100000000),
                            UINT64_C(1) << 53,
                            (UINT64_C(1) << 53) + 1,
                            UINT64_MAX - 1,
                            UINT64_MAX};
    const unsigned bases[] = {2, 3, 5, 251, 65521, 4294967291u, UINT32_MAX};
    for (size_t b = 0; b < sizeof bases / sizeof bases[0]; b++) {
        for (size_t k = 0; k < sizeof idx / sizeof idx[0]; k++) {
            double v = qmc_radical_inverse(bases[b], idx[k]);
            assert_true(isfinite(v));
            assert_true(v >= 0.0 && v < 1.0);
        }
    }
    /* all 64 bits set: the exact value 1 - 2^-64 rounds to 1, clamped */
    assert_true(qmc_radical_inverse(2, UINT64_MAX) == 0x1.fffffffffffffp-1);
    /* 2^32 - 1 in base 2: 1 - 2^-32 exactly */
    assert_true(qmc_radical_inverse(2, UINT64_C(0xffffffff)) ==
                1.0 - 0x1p-32);
    /* base 3 at 2^32: compare with a long double evaluation */
    uint64_t i = UINT64_C(1) << 32;
    long double ref = 0, w = 1.0L / 3;
    for (uint64_t n = i; n; n /= 3, w /= 3)
        ref += (long double)(n % 3) * w;
    assert_true(fabs(qmc_radical_inverse(3, i) - (double)ref) <= 0x1p-53);
    double out = 7;
    assert_true(isnan(qmc_radical_inverse(0, 5)));
    assert_true(isnan(qmc_radical_inverse(1, 5)));
    assert_int_equal(qmc_radical_inverse_checked(0, 5, &out),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_radical_inverse_checked(1, 5, &out),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_radical_inverse_checked(2, 5, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_true(out == 7);
    assert_int_equal(qmc_radical_inverse_checked(2, 5, &out), QMC_OK);
    assert_true(out == 0.625);
}

/* ---- Halton and Hammersley --------------------------------------------- */

static unsigned nth_prime(unsigned n)
{
    unsigned count = 0;
    for (unsigned p = 2;; p++) {
        int prime = 1;
        for (unsigned d = 2; d * d <= p; d++)
            if (p % d == 0) {
                prime = 0;
                break;
            }
        if (prime && count++ == n)
            return p;
    }
}

static void halton_is_radical_inverse_in_primes(void **state)
{
    (void)state;
    const unsigned dims = 1024;
    qmc_seq *s = make(QMC_SEQ_HALTON, dims, QMC_SCRAMBLE_NONE, 0, 0);
    double *x = malloc(dims * sizeof *x);
    unsigned primes[1024];
    for (unsigned j = 0; j < dims; j++)
        primes[j] = nth_prime(j);
    assert_int_equal(primes[999], 7919); /* the 1000th prime */
    const uint64_t idx[] = {0, 1, 2, 17, 1000, 123456789, UINT64_C(1) << 40};
    for (size_t k = 0; k < sizeof idx / sizeof idx[0]; k++) {
        assert_int_equal(qmc_seq_point(s, idx[k], x), QMC_OK);
        for (unsigned j = 0; j < dims; j++)
            assert_true(x[j] == qmc_radical_inverse(primes[j], idx[k]));
    }
    /* Halton point 3 worked out by hand: (3/4, 1/9, 3/5) */
    assert_int_equal(qmc_seq_point(s, 3, x), QMC_OK);
    assert_true(x[0] == 0.75 && x[1] == 1.0 / 9.0 && x[2] == 0.6);
    free(x);
    qmc_seq_destroy(s);
}

static void hammersley_first_coordinate_is_i_over_n(void **state)
{
    (void)state;
    qmc_seq *s = make(QMC_SEQ_HAMMERSLEY, 3, QMC_SCRAMBLE_NONE, 0, 10);
    double x[3];
    for (uint64_t i = 0; i < 10; i++) {
        assert_int_equal(qmc_seq_point(s, i, x), QMC_OK);
        assert_true(x[0] == (double)i / 10.0);
        assert_true(x[1] == qmc_radical_inverse(2, i));
        assert_true(x[2] == qmc_radical_inverse(3, i));
    }
    assert_int_equal(qmc_seq_max_index(s), 9);
    assert_int_equal(qmc_seq_point(s, 10, x), QMC_ERR_RANGE);
    qmc_seq_destroy(s);
}

/* Count the points of a block in every elementary interval of base b with
 * sides b^-q_j, sum q_j = m: a (0,m,s)-net has exactly one in each. */
static int is_net(const double *x, unsigned dims, unsigned b, unsigned m)
{
    size_t n = 1;
    for (unsigned k = 0; k < m; k++)
        n *= b;
    unsigned q[16] = {0};
    size_t *count = calloc(n, sizeof *count);
    int ok = 1;
    /* enumerate compositions q of m into dims parts */
    q[dims - 1] = m;
    for (;;) {
        memset(count, 0, n * sizeof *count);
        for (size_t i = 0; i < n && ok; i++) {
            size_t cell = 0;
            for (unsigned j = 0; j < dims; j++) {
                double side = 1;
                size_t cells = 1;
                for (unsigned k = 0; k < q[j]; k++) {
                    side *= b;
                    cells *= b;
                }
                /* exact net points k/b^m may round to just below k/b^m */
                size_t c = (size_t)(x[i * dims + j] * side + 1e-9);
                assert_true(c < cells);
                cell = cell * cells + c;
            }
            if (++count[cell] > 1)
                ok = 0;
        }
        if (!ok)
            break;
        /* next composition: move one unit leftwards, odometer style */
        unsigned j = dims - 1;
        while (j > 0 && q[j] == 0)
            j--;
        if (j == 0)
            break;
        unsigned rest = q[j] - 1;
        q[j] = 0;
        q[j - 1]++;
        q[dims - 1] = rest;
    }
    free(count);
    return ok;
}

static void hammersley_is_a_0m2_net(void **state)
{
    (void)state;
    const qmc_scramble scr[] = {QMC_SCRAMBLE_NONE,
                                QMC_SCRAMBLE_DIGIT_PERMUTATION,
                                QMC_SCRAMBLE_OWEN};
    for (size_t k = 0; k < 3; k++) {
        for (unsigned m = 1; m <= 10; m++) {
            uint64_t n = UINT64_C(1) << m;
            qmc_seq *s = make(QMC_SEQ_HAMMERSLEY, 2, scr[k], 7, n);
            double *x = malloc(n * 2 * sizeof *x);
            assert_int_equal(qmc_seq_points(s, 0, n, x), QMC_OK);
            assert_true(is_net(x, 2, 2, m));
            free(x);
            qmc_seq_destroy(s);
        }
    }
    /* the test can fail: a shifted grid is not a net */
    double bad[8] = {0.1, 0.1, 0.2, 0.2, 0.6, 0.6, 0.7, 0.7};
    assert_false(is_net(bad, 2, 2, 2));
}

static void van_der_corput_blocks_stratify(void **state)
{
    (void)state;
    /* b^m consecutive points from a multiple of b^m hit each interval of
     * length b^-m once, scrambled or not */
    const unsigned bases_dim[] = {0, 1, 2, 9}; /* primes 2, 3, 5, 29 */
    const qmc_scramble scr[] = {QMC_SCRAMBLE_NONE,
                                QMC_SCRAMBLE_DIGIT_PERMUTATION,
                                QMC_SCRAMBLE_OWEN};
    for (size_t k = 0; k < 3; k++) {
        qmc_seq *s = make(QMC_SEQ_HALTON, 10, scr[k], 99, 0);
        for (size_t d = 0; d < 4; d++) {
            unsigned j = bases_dim[d], b = nth_prime(j), m = b < 10 ? 3 : 2;
            size_t n = 1;
            for (unsigned t = 0; t < m; t++)
                n *= b;
            double *x = malloc(n * 10 * sizeof *x);
            assert_int_equal(qmc_seq_points(s, 5 * n, n, x), QMC_OK);
            double *y = malloc(n * sizeof *y);
            for (size_t i = 0; i < n; i++)
                y[i] = x[i * 10 + j];
            assert_true(is_net(y, 1, b, m));
            free(y);
            free(x);
        }
        qmc_seq_destroy(s);
    }
}

/* ---- Faure -------------------------------------------------------------- */

static void faure_blocks_are_0ms_nets(void **state)
{
    (void)state;
    const qmc_scramble scr[] = {QMC_SCRAMBLE_NONE,
                                QMC_SCRAMBLE_DIGIT_PERMUTATION,
                                QMC_SCRAMBLE_OWEN};
    const struct { unsigned dims, base, m, block; } cases[] = {
        {2, 2, 8, 3}, {3, 3, 4, 2}, {3, 3, 5, 0}, {5, 5, 3, 1}, {4, 5, 3, 7}};
    for (size_t k = 0; k < 3; k++) {
        for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
            unsigned dims = cases[c].dims;
            qmc_seq *s = make(QMC_SEQ_FAURE, dims, scr[k], 3, 0);
            size_t n = 1;
            for (unsigned t = 0; t < cases[c].m; t++)
                n *= cases[c].base;
            double *x = malloc(n * dims * sizeof *x);
            assert_int_equal(
                qmc_seq_points(s, (uint64_t)cases[c].block * n, n, x),
                QMC_OK);
            assert_true(is_net(x, dims, cases[c].base, cases[c].m));
            free(x);
            qmc_seq_destroy(s);
        }
    }
}

static void faure_by_hand(void **state)
{
    (void)state;
    /* base 3, i = 5 = 12_3: a = (2, 1). Dimension 0: .21_3 = 7/9.
     * Dimension 1 (Pascal P): y0 = a0 + a1 = 0, y1 = a1 = 1: 1/9.
     * Dimension 2 (P^2: C(1,0) 2^1 = 2): y0 = a0 + 2 a1 = 1, y1 = 1: 4/9. */
    qmc_seq *s = make(QMC_SEQ_FAURE, 3, QMC_SCRAMBLE_NONE, 0, 0);
    double x[3];
    assert_int_equal(qmc_seq_point(s, 5, x), QMC_OK);
    assert_true(x[0] == 7.0 / 9.0);
    assert_true(x[1] == 1.0 / 9.0);
    assert_true(x[2] == 4.0 / 9.0);
    qmc_seq_destroy(s);
}

/* ---- Sobol' ------------------------------------------------------------- */

static void sobol_published_first_points(void **state)
{
    (void)state;
    /* The first points of Joe and Kuo's generator in 3 dimensions (as
     * printed by their sobol.cc, and by SciPy's qmc.Sobol unscrambled). */
    static const double ref[8][3] = {
        {0, 0, 0},           {0.5, 0.5, 0.5},     {0.75, 0.25, 0.25},
        {0.25, 0.75, 0.75},  {0.375, 0.375, 0.625}, {0.875, 0.875, 0.125},
        {0.625, 0.125, 0.875}, {0.125, 0.625, 0.375}};
    qmc_seq *s = make(QMC_SEQ_SOBOL, 3, QMC_SCRAMBLE_NONE, 0, 0);
    double x[3];
    for (int i = 0; i < 8; i++) {
        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
        for (int j = 0; j < 3; j++)
            assert_true(x[j] == ref[i][j]);
    }
    qmc_seq_destroy(s);
}

/* Independent Sobol' from the direction-number file itself, 32 bits, the
 * textbook recurrence, evaluated at arbitrary indices by Gray code. */
static void sobol_matches_joe_kuo_file(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/data/new-joe-kuo-6.21201.txt",
             QMC_SHARED_DIR);
    FILE *f = fopen(path, "r");
    if (!f) {
        print_message("skipped: %s not present\n", path);
        skip();
    }
    const unsigned dims = 1024;
    uint32_t (*V)[32] = calloc(dims, sizeof *V);
    for (unsigned k = 0; k < 32; k++)
        V[0][k] = UINT32_C(1) << (31 - k);
    char line[4096];
    assert_non_null(fgets(line, sizeof line, f)); /* header */
    for (unsigned d = 1; d < dims; d++) {
        unsigned dd, s, a, m[32];
        assert_int_equal(fscanf(f, "%u %u %u", &dd, &s, &a), 3);
        assert_int_equal(dd, d + 1);
        for (unsigned k = 0; k < s; k++)
            assert_int_equal(fscanf(f, "%u", &m[k]), 1);
        for (unsigned k = 0; k < 32; k++) {
            if (k < s) {
                V[d][k] = m[k] << (31 - k);
            } else {
                uint32_t v = V[d][k - s] ^ (V[d][k - s] >> s);
                for (unsigned t = 1; t < s; t++)
                    if ((a >> (s - 1 - t)) & 1)
                        v ^= V[d][k - t];
                V[d][k] = v;
            }
        }
    }
    fclose(f);
    qmc_seq *s = make(QMC_SEQ_SOBOL, dims, QMC_SCRAMBLE_NONE, 0, 0);
    double *x = malloc(dims * sizeof *x);
    const uint64_t idx[] = {1, 2, 3, 100, 1023, 1024, 65535, 1000003,
                            UINT64_C(0xfffffffe), UINT64_C(0xffffffff)};
    for (size_t k = 0; k < sizeof idx / sizeof idx[0]; k++) {
        uint32_t g = (uint32_t)(idx[k] ^ (idx[k] >> 1));
        assert_int_equal(qmc_seq_point(s, idx[k], x), QMC_OK);
        for (unsigned d = 0; d < dims; d++) {
            uint32_t v = 0;
            for (unsigned b = 0; b < 32; b++)
                if ((g >> b) & 1)
                    v ^= V[d][b];
            assert_true(x[d] == (double)v * 0x1p-32);
        }
    }
    free(x);
    free(V);
    qmc_seq_destroy(s);
}

static void sobol_first_points_are_0m2_nets(void **state)
{
    (void)state;
    const qmc_scramble scr[] = {QMC_SCRAMBLE_NONE,
                                QMC_SCRAMBLE_DIGIT_PERMUTATION,
                                QMC_SCRAMBLE_OWEN};
    for (size_t k = 0; k < 3; k++) {
        qmc_seq *s = make(QMC_SEQ_SOBOL, 2, scr[k], 2024, 0);
        for (unsigned m = 1; m <= 12; m++) {
            size_t n = (size_t)1 << m;
            double *x = malloc(n * 2 * sizeof *x);
            /* every block of 2^m points aligned at a multiple of 2^m */
            assert_int_equal(qmc_seq_points(s, 3 * n, n, x), QMC_OK);
            assert_true(is_net(x, 2, 2, m));
            free(x);
        }
        qmc_seq_destroy(s);
    }
}

static void owen_sobol_is_uniform_and_seeded(void **state)
{
    (void)state;
    qmc_seq *a = make(QMC_SEQ_SOBOL, 4, QMC_SCRAMBLE_OWEN, 1, 0);
    qmc_seq *b = make(QMC_SEQ_SOBOL, 4, QMC_SCRAMBLE_OWEN, 1, 0);
    qmc_seq *c = make(QMC_SEQ_SOBOL, 4, QMC_SCRAMBLE_OWEN, 2, 0);
    double xa[4], xb[4], xc[4];
    double sum[4] = {0};
    int differ = 0;
    const int n = 4096;
    for (int i = 0; i < n; i++) {
        assert_int_equal(qmc_seq_next(a, xa), QMC_OK);
        assert_int_equal(qmc_seq_next(b, xb), QMC_OK);
        assert_int_equal(qmc_seq_next(c, xc), QMC_OK);
        assert_memory_equal(xa, xb, sizeof xa);
        for (int j = 0; j < 4; j++) {
            sum[j] += xa[j];
            differ += xa[j] != xc[j];
        }
    }
    /* stratified in 1/4096 intervals: the mean is 1/2 within 1/4096 */
    for (int j = 0; j < 4; j++)
        assert_true(fabs(sum[j] / n - 0.5) < 1.0 / n);
    assert_true(differ > 4 * n - 8);
    /* point 0 is no longer the origin */
    assert_int_equal(qmc_seq_point(a, 0, xa), QMC_OK);
    assert_true(xa[0] != 0.0 || xa[1] != 0.0);
    qmc_seq_destroy(a);
    qmc_seq_destroy(b);
    qmc_seq_destroy(c);
}

static void scrambles_differ_with_seed(void **state)
{
    (void)state;
    for (size_t k = 0; k < NKINDS; k++) {
        if (!kind_scrambles(all_kinds[k]))
            continue;
        for (int scr = 1; scr <= 2; scr++) {
            qmc_seq *a = make(all_kinds[k], 5, (qmc_scramble)scr, 10, 64);
            qmc_seq *b = make(all_kinds[k], 5, (qmc_scramble)scr, 11, 64);
            qmc_seq *u = make(all_kinds[k], 5, QMC_SCRAMBLE_NONE, 10, 64);
            double xa[5], xb[5], xu[5];
            int diff_seed = 0, diff_plain = 0;
            for (uint64_t i = 0; i < 64; i++) {
                qmc_seq_point(a, i, xa);
                qmc_seq_point(b, i, xb);
                qmc_seq_point(u, i, xu);
                for (int j = all_kinds[k] == QMC_SEQ_HAMMERSLEY; j < 5; j++) {
                    diff_seed += xa[j] != xb[j];
                    diff_plain += xa[j] != xu[j];
                }
            }
            assert_true(diff_seed > 200);
            assert_true(diff_plain > 200);
            qmc_seq_destroy(a);
            qmc_seq_destroy(b);
            qmc_seq_destroy(u);
        }
    }
}

/* ---- Monte Carlo baselines --------------------------------------------- */

static void drand48_matches_glibc(void **state)
{
    (void)state;
    const uint64_t seeds[] = {0, 1, 42, 12345, 0x7fffffff, 0xffffffff};
    for (size_t k = 0; k < sizeof seeds / sizeof seeds[0]; k++) {
        qmc_seq *s = make(QMC_SEQ_DRAND48, 3, QMC_SCRAMBLE_NONE, seeds[k], 0);
        srand48((long)seeds[k]);
        double x[3];
        for (int i = 0; i < 1000; i++) {
            assert_int_equal(qmc_seq_next(s, x), QMC_OK);
            for (int j = 0; j < 3; j++)
                assert_true(x[j] == drand48());
        }
        /* random access far out equals stepping glibc that far */
        for (int i = 0; i < 3 * 5000; i++)
            (void)drand48();
        assert_int_equal(qmc_seq_point(s, 6000, x), QMC_OK);
        for (int j = 0; j < 3; j++)
            assert_true(x[j] == drand48());
        qmc_seq_destroy(s);
    }
}

/* Extended Euclid on signed 128-bit integers: independent of the
 * library's Fermat exponentiation. */
__extension__ typedef __int128 i128;
static uint64_t euclid_inverse(uint64_t z, uint64_t p)
{
    if (z == 0)
        return 0;
    i128 t = 0, nt = 1, r = p, nr = z;
    while (nr) {
        i128 q = r / nr, tmp;
        tmp = t - q * nt; t = nt; nt = tmp;
        tmp = r - q * nr; r = nr; nr = tmp;
    }
    if (t < 0)
        t += p;
    return (uint64_t)t;
}

static void eicg_is_the_inversive_generator(void **state)
{
    (void)state;
    const uint64_t p = (UINT64_C(1) << 61) - 1;
    qmc_seq *s = make(QMC_SEQ_EICG, 4, QMC_SCRAMBLE_NONE, 5, 0);
    assert_int_equal(qmc_seq_max_index(s), p - 1);
    double x[4];
    const uint64_t idx[] = {0, 1, 2, 1000, UINT64_C(1) << 40, p - 2, p - 1};
    for (size_t k = 0; k < sizeof idx / sizeof idx[0]; k++) {
        assert_int_equal(qmc_seq_point(s, idx[k], x), QMC_OK);
        for (unsigned j = 0; j < 4; j++) {
            uint64_t z = (uint64_t)(((qmc__u128)s->eicg_a[j] * idx[k] +
                                     s->eicg_b[j]) % p);
            uint64_t inv = euclid_inverse(z, p);
            assert_true(x[j] == (double)(inv >> 8) * 0x1p-53);
        }
    }
    /* streams of different dimensions are different */
    assert_true(s->eicg_a[0] != s->eicg_a[1]);
    assert_int_equal(qmc_seq_point(s, p, x), QMC_ERR_RANGE);
    assert_int_equal(qmc_seq_point(s, UINT64_MAX, x), QMC_ERR_RANGE);
    qmc_seq_destroy(s);
}

/* ---- incremental equals random access ---------------------------------- */

static void check_run(qmc_seq *s, uint64_t first, size_t count)
{
    unsigned dims = qmc_seq_dims(s);
    double *a = malloc(dims * sizeof *a), *b = malloc(dims * sizeof *b);
    double *block = malloc(count * dims * sizeof *block);
    assert_int_equal(qmc_seq_seek(s, first), QMC_OK);
    assert_int_equal(qmc_seq_points(s, first, count, block), QMC_OK);
    for (size_t k = 0; k < count; k++) {
        assert_int_equal(qmc_seq_tell(s), first + k);
        assert_int_equal(qmc_seq_next(s, a), QMC_OK);
        assert_int_equal(qmc_seq_point(s, first + k, b), QMC_OK);
        assert_memory_equal(a, b, dims * sizeof *a);
        assert_memory_equal(a, block + k * dims, dims * sizeof *a);
        for (unsigned j = 0; j < dims; j++)
            assert_true(a[j] >= 0.0 && a[j] < 1.0);
    }
    free(a);
    free(b);
    free(block);
}

static void incremental_equals_random_access(void **state)
{
    (void)state;
    const uint64_t starts[] = {0,
                               UINT64_C(0xffffffff) - 300,
                               (UINT64_C(1) << 53) - 300,
                               UINT64_MAX - 700};
    for (size_t k = 0; k < NKINDS; k++) {
        for (int scr = 0; scr <= 2; scr++) {
            if (scr && !kind_scrambles(all_kinds[k]))
                continue;
            uint64_t n = all_kinds[k] == QMC_SEQ_HAMMERSLEY ? UINT64_C(1) << 53 : 0;
            qmc_seq *s = make(all_kinds[k], 7, (qmc_scramble)scr, 77, n);
            check_run(s, 0, scr ? 3000 : 20000);
            for (size_t t = 1; t < 4; t++) {
                uint64_t first = starts[t];
                if (first > qmc_seq_max_index(s) - 599)
                    first = qmc_seq_max_index(s) - 599; /* ends on the last */
                check_run(s, first, 600);
            }
            qmc_seq_destroy(s);
        }
    }
    /* long Faure run in a large base crosses many carries */
    qmc_seq *f = make(QMC_SEQ_FAURE, 2, QMC_SCRAMBLE_NONE, 0, 0);
    check_run(f, 0, 70000);
    qmc_seq_destroy(f);
}

/* The cursor steps chosen for the CPU (AVX2, FMA) and the portable ones
 * give the same bits, in every dimension count (partial vectors, more than
 * 64 coordinates), across the base-2 switch at 2^52, and both agree with
 * random access. */
static void simd_and_portable_steps_agree(void **state)
{
    (void)state;
    const qmc_seq_kind kinds[] = {QMC_SEQ_HALTON, QMC_SEQ_HAMMERSLEY,
                                  QMC_SEQ_SOBOL};
    const unsigned dims[] = {1, 2, 3, 5, 16, 40, 70, 130};
    const uint64_t starts[] = {0, (UINT64_C(1) << 52) - 100,
                               UINT64_C(0xffffffff) - 50};
    for (size_t k = 0; k < 3; k++) {
        for (int scr = 0; scr <= 1; scr++) {
            if (scr && kinds[k] != QMC_SEQ_SOBOL)
                continue;
            for (size_t d = 0; d < sizeof dims / sizeof dims[0]; d++) {
                uint64_t n = kinds[k] == QMC_SEQ_HAMMERSLEY ? UINT64_C(1) << 53 : 0;
                qmc_seq *a, *b;
                make_cpu_and_portable(kinds[k], dims[d], (qmc_scramble)scr, 5,
                                      n, &a, &b);
                double *x = malloc(dims[d] * sizeof *x);
                double *y = malloc(dims[d] * sizeof *y);
                for (size_t t = 0; t < 3; t++) {
                    size_t count = t ? 200 : 3000;
                    assert_int_equal(qmc_seq_seek(a, starts[t]), QMC_OK);
                    assert_int_equal(qmc_seq_seek(b, starts[t]), QMC_OK);
                    for (size_t i = 0; i < count; i++) {
                        assert_int_equal(qmc_seq_next(a, x), QMC_OK);
                        assert_int_equal(qmc_seq_next(b, y), QMC_OK);
                        assert_memory_equal(x, y, dims[d] * sizeof *x);
                    }
                    check_run(b, starts[t], 150);
                    for (uint64_t i = starts[t]; i < starts[t] + 300; i += 7) {
                        assert_int_equal(qmc_seq_point(a, i, x), QMC_OK);
                        assert_int_equal(qmc_seq_point(b, i, y), QMC_OK);
                        assert_memory_equal(x, y, dims[d] * sizeof *x);
                    }
                }
                free(x);
                free(y);
                qmc_seq_destroy(a);
                qmc_seq_destroy(b);
            }
        }
    }
}

/* Every dimension count from 1 to 130 (each way a last group of four can
 * be partial, one and two blocks of 64 and more), the CPU's cursor steps
 * against the portable ones and both against random access, from starts
 * where carries pile up: past digit 1 and 2 in base 3 and 5, into the
 * high digits (3^20, 5^13), at 2^32, past b^K into the tail digits (3^32,
 * 5^22), at 2^52 (base 2 leaves its bit
 * reversal, other bases get tails) and, for Sobol', at the cursor's end,
 * 2^64 - 1. */
static void simd_and_portable_agree_in_every_dimension_count(void **state)
{
    (void)state;
    const uint64_t p320 = UINT64_C(3486784401), p513 = UINT64_C(1220703125);
    /* b^K, where the digits of base 3 and 5 run past the ones kept in R
     * and into the tail */
    const uint64_t p332 = UINT64_C(1853020188851841);
    const uint64_t p522 = UINT64_C(2384185791015625);
    const uint64_t starts[] = {0,
                               9 * 3 - 4,
                               25 * 5 - 7,
                               p320 - 9,
                               p513 - 9,
                               UINT64_C(0xffffffff) - 9,
                               p332 - 9,
                               p522 - 9,
                               (UINT64_C(1) << 52) - 9,
                               UINT64_MAX - 11};
    const size_t nstarts = sizeof starts / sizeof starts[0];
    enum { RUN = 24 };
    double *x = malloc(130 * sizeof *x), *y = malloc(130 * sizeof *y);
    double *z = malloc(130 * sizeof *z);
    for (int variant = 0; variant < 4; variant++) {
        qmc_seq_kind kind = variant == 0   ? QMC_SEQ_HALTON
                            : variant == 1 ? QMC_SEQ_HAMMERSLEY
                                           : QMC_SEQ_SOBOL;
        qmc_scramble scr = variant == 3 ? QMC_SCRAMBLE_DIGIT_PERMUTATION
                                        : QMC_SCRAMBLE_NONE;
        uint64_t n = kind == QMC_SEQ_HAMMERSLEY ? UINT64_C(1) << 53 : 0;
        for (unsigned d = 1; d <= 130; d++) {
            qmc_seq *a, *b;
            make_cpu_and_portable(kind, d, scr, 9, n, &a, &b);
            for (size_t t = 0; t < nstarts; t++) {
                uint64_t first = starts[t];
                if (first > qmc_seq_max_index(a) - (RUN - 1))
                    first = qmc_seq_max_index(a) - (RUN - 1);
                assert_int_equal(qmc_seq_seek(a, first), QMC_OK);
                assert_int_equal(qmc_seq_seek(b, first), QMC_OK);
                for (unsigned k = 0; k < RUN; k++) { /* first+RUN may wrap */
                    const uint64_t i = first + k;
                    assert_int_equal(qmc_seq_next(a, x), QMC_OK);
                    assert_int_equal(qmc_seq_next(b, y), QMC_OK);
                    assert_memory_equal(x, y, d * sizeof *x);
                    if (k % 5 == 0 || k + 1 == RUN) {
                        assert_int_equal(qmc_seq_point(a, i, z), QMC_OK);
                        assert_memory_equal(x, z, d * sizeof *x);
                        assert_int_equal(qmc_seq_point(b, i, z), QMC_OK);
                        assert_memory_equal(x, z, d * sizeof *x);
                    }
                }
                if (first + (RUN - 1) == qmc_seq_max_index(a)) {
                    assert_int_equal(qmc_seq_next(a, x), QMC_ERR_RANGE);
                    assert_int_equal(qmc_seq_next(b, y), QMC_ERR_RANGE);
                }
            }
            qmc_seq_destroy(a);
            qmc_seq_destroy(b);
        }
    }
    free(x);
    free(y);
    free(z);
}

/* The unscrambled Sobol' cursor holds its points in 32 bits below 2^32
 * (direction numbers v_1..v_32 have 32 low zero bits, checked here for
 * every dimension) and in 52 bits from there on; the digit-shifted one in
 * 52 bits throughout. Every way into and across 2^32 - 1 -> 2^32 gives
 * the points of random access: stepping across it, seeking to either side
 * of it and to it, seeking back below it from above, blocks of next_n and
 * points that span it; and the high part of the cursor changing by a
 * direction number past bit 32 (at 2^33 and 2^40). CPU loops and portable
 * loops, dimension counts around the vectors of 4 and 8. */
/* Halton with dims a multiple of 4 steps in a fast loop below the
 * smallest b^K - 1 and in the general one from there: stepping and
 * seeking across that index give the points of random access, on the
 * CPU's handle and the portable one, scrambled too. */
static void halton_cursor_leaves_its_fast_step(void **state)
{
    (void)state;
    const unsigned dims[] = {4, 8, 16, 40};
    double x[40], z[40];
    for (int scr = 0; scr <= 1; scr++)
        for (size_t di = 0; di < sizeof dims / sizeof dims[0]; di++) {
            const unsigned d = dims[di];
            qmc_seq *h[2];
            make_cpu_and_portable(QMC_SEQ_HALTON, d, (qmc_scramble)scr, 7, 0,
                                  &h[0], &h[1]);
            const uint64_t L = h[0]->halton_fast_limit;
            assert_true(L > 1000 && L == h[0]->halton_min_bK - 1);
            for (int p = 0; p < 2; p++) {
                qmc_seq *s = h[p];
                const uint64_t starts[] = {L - 40, L - 1, L, L + 1};
                for (size_t t = 0; t < 4; t++) {
                    assert_int_equal(qmc_seq_seek(s, starts[t]), QMC_OK);
                    for (uint64_t i = starts[t]; i < starts[t] + 80; i++) {
                        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
                        assert_int_equal(qmc_seq_point(s, i, z), QMC_OK);
                        assert_memory_equal(x, z, d * sizeof *x);
                    }
                }
            }
            qmc_seq_destroy(h[0]);
            qmc_seq_destroy(h[1]);
        }
}

static void sobol_cursor_forms_meet_at_2_32(void **state)
{
    (void)state;
    qmc_seq *all = make(QMC_SEQ_SOBOL, 1024, QMC_SCRAMBLE_NONE, 0, 0);
    for (size_t k = 0; k < 32; k++)
        for (size_t d = 0; d < 1024; d++)
            assert_true((all->sobol_dir[k * all->sobol_stride + d] &
                         UINT64_C(0xffffffff)) == 0);
    qmc_seq_destroy(all);

    const uint64_t L = UINT64_C(1) << 32;
    const unsigned dims[] = {1, 3, 4, 7, 8, 9, 15, 16, 17, 40};
    enum { N = 140 };
    double *x = malloc(40 * sizeof *x), *z = malloc(40 * sizeof *z);
    double *blk = malloc(N * 40 * sizeof *blk);
    for (int scr = 0; scr <= 1; scr++) {
        for (size_t di = 0; di < sizeof dims / sizeof dims[0]; di++) {
            const unsigned d = dims[di];
            qmc_seq *h[2];
            make_cpu_and_portable(QMC_SEQ_SOBOL, d, (qmc_scramble)scr, 31, 0,
                                  &h[0], &h[1]);
            for (int p = 0; p < 2; p++) {
                qmc_seq *s = h[p];
                /* stepping across */
                assert_int_equal(qmc_seq_seek(s, L - N / 2), QMC_OK);
                for (uint64_t i = L - N / 2; i < L + N / 2; i++) {
                    assert_int_equal(qmc_seq_next(s, x), QMC_OK);
                    assert_int_equal(qmc_seq_point(s, i, z), QMC_OK);
                    assert_memory_equal(x, z, d * sizeof *x);
                }
                /* seeks next to it, and back below it from above */
                const uint64_t seeks[] = {L - 1, L,     L + 1, L - 2, L + 31,
                                          L - 33, L + 32, L - 32, L - 1};
                for (size_t t = 0; t < sizeof seeks / sizeof seeks[0]; t++) {
                    assert_int_equal(qmc_seq_seek(s, seeks[t]), QMC_OK);
                    for (uint64_t i = seeks[t]; i < seeks[t] + 40; i++) {
                        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
                        assert_int_equal(qmc_seq_point(s, i, z), QMC_OK);
                        assert_memory_equal(x, z, d * sizeof *x);
                    }
                }
                /* blocks that span it */
                for (uint64_t first = L - N + 1; first <= L;
                     first += N / 2 - 1) {
                    assert_int_equal(qmc_seq_seek(s, first), QMC_OK);
                    assert_int_equal(qmc_seq_next_n(s, N, blk), QMC_OK);
                    assert_int_equal(qmc_seq_tell(s), first + N);
                    for (size_t k = 0; k < N; k++) {
                        assert_int_equal(qmc_seq_point(s, first + k, z),
                                         QMC_OK);
                        assert_memory_equal(blk + k * d, z, d * sizeof *x);
                    }
                    assert_int_equal(qmc_seq_points(s, first, N, blk), QMC_OK);
                    for (size_t k = 0; k < N; k++) {
                        assert_int_equal(qmc_seq_point(s, first + k, z),
                                         QMC_OK);
                        assert_memory_equal(blk + k * d, z, d * sizeof *x);
                    }
                }
                /* the high part steps past bit 32 */
                const uint64_t far[] = {2 * L - N / 2, (L << 8) - N / 2};
                for (size_t t = 0; t < 2; t++) {
                    assert_int_equal(qmc_seq_seek(s, far[t]), QMC_OK);
                    for (uint64_t i = far[t]; i < far[t] + N; i++) {
                        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
                        assert_int_equal(qmc_seq_point(s, i, z), QMC_OK);
                        assert_memory_equal(x, z, d * sizeof *x);
                    }
                }
            }
            qmc_seq_destroy(h[0]);
            qmc_seq_destroy(h[1]);
        }
    }
    free(x);
    free(z);
    free(blk);
}

/* A long unscrambled Halton run, CPU steps against portable ones: in
 * 400000 steps base 3 carries past digit 2 about 15000 times and up to
 * digit 11, base 5 up to digit 8, and digit 1 wraps in every base up to
 * 631 (at d = 12 and 40, the fast step's events in bases 23 to 37 and 23
 * to 173). Point by point, in blocks of next_n of every length from 1
 * to 40, and in both taking turns (next_n does not keep the fast step's
 * events, which next then finds behind the cursor). */
static void halton_long_run_simd_equals_portable(void **state)
{
    (void)state;
    const unsigned dims[] = {12, 21, 40};
    enum { STEPS = 400000, NEXT = 0, BLOCKS = 1, TURNS = 2 };
    double x[40 * 40], y[40 * 40];
    for (size_t di = 0; di < 3; di++) {
        const unsigned d = dims[di];
        for (int mode = NEXT; mode <= TURNS; mode++) {
            qmc_seq *a, *b;
            make_cpu_and_portable(QMC_SEQ_HALTON, d, QMC_SCRAMBLE_NONE, 0, 0,
                                  &a, &b);
            for (size_t i = 0, k = 0, c; i < STEPS; i += c, k++) {
                c = mode == NEXT ? 1 : k % 40 + 1;
                if (mode == BLOCKS || (mode == TURNS && k % 2 == 0))
                    assert_int_equal(qmc_seq_next_n(a, c, x), QMC_OK);
                else
                    for (size_t p = 0; p < c; p++)
                        assert_int_equal(qmc_seq_next(a, x + p * d), QMC_OK);
                for (size_t p = 0; p < c; p++)
                    assert_int_equal(qmc_seq_next(b, y + p * d), QMC_OK);
                assert_memory_equal(x, y, c * d * sizeof *x);
            }
            /* and where it ended, the radical inverses themselves */
            const uint64_t end = qmc_seq_tell(a);
            assert_int_equal(qmc_seq_tell(b), end);
            assert_true(end >= STEPS);
            assert_int_equal(qmc_seq_next(a, x), QMC_OK);
            for (unsigned j = 0; j < d; j++)
                assert_true(x[j] == qmc_radical_inverse(nth_prime(j), end));
            qmc_seq_destroy(a);
            qmc_seq_destroy(b);
        }
    }
}

/* Random access at the edges of its paths: around every power b^k of the
 * first 64 bases (so around every chunk size B = b^c and B^2, where it
 * switches from two table reads to more divisions), at 2^32 and near
 * 2^52, the CPU's and the portable handle, each against
 * qmc_radical_inverse (digits one by one, no tables). */
static void halton_random_access_at_chunk_edges(void **state)
{
    (void)state;
    const unsigned d = 64;
    qmc_seq *a, *b;
    make_cpu_and_portable(QMC_SEQ_HALTON, d, QMC_SCRAMBLE_NONE, 0, 0, &a,
                          &b);
    double x[64], y[64], ref[64];
    unsigned primes[64];
    for (unsigned j = 0; j < d; j++)
        primes[j] = nth_prime(j);
    uint64_t idx[64 * 60 + 8];
    size_t n = 0;
    for (unsigned j = 0; j < d; j++) {
        uint64_t p = 1;
        while (p <= (UINT64_C(1) << 53) / primes[j]) {
            p *= primes[j];
            if (j % 8 == 0 || p < (UINT64_C(1) << 30)) {
                idx[n++] = p - 1;
                idx[n++] = p;
            }
        }
    }
    idx[n++] = UINT64_C(0xffffffff);
    idx[n++] = UINT64_C(0x100000000);
    idx[n++] = (UINT64_C(1) << 52) - 1;
    idx[n++] = UINT64_C(1) << 52;
    assert_true(n <= sizeof idx / sizeof idx[0]);
    for (size_t k = 0; k < n; k++) {
        for (unsigned j = 0; j < d; j++)
            ref[j] = qmc_radical_inverse(primes[j], idx[k]);
        assert_int_equal(qmc_seq_point(a, idx[k], x), QMC_OK);
        assert_int_equal(qmc_seq_point(b, idx[k], y), QMC_OK);
        assert_memory_equal(x, ref, sizeof x);
        assert_memory_equal(y, ref, sizeof y);
        /* and a slice that starts inside the first group of four */
        assert_int_equal(qmc_seq_point_range(a, idx[k], 3, 9, x), QMC_OK);
        assert_memory_equal(x, ref + 3, 9 * sizeof *x);
    }
    qmc_seq_destroy(a);
    qmc_seq_destroy(b);
}

/* Random access of four coordinates at once from chunk tables (base 2: a
 * 12-bit one; a base above 64 reads single digits, B = b) takes two reads
 * below every lane's B^2 and three below B^3 (B = b^c the largest power
 * with c >= 2 not above 4096), then, for that group of four, the general
 * path: indices at B^2 - 1, B^2, B^3 - 1 and B^3 of every coordinate, in
 * dimension counts whose groups' smallest B^2, B^3 differ (4 to 7: 3^14
 * and 3^21; 8 and more: 17^4 and 17^6 in the second group; 20 and more:
 * 67^2 and 67^3 in the fifth), for Halton and Hammersley (digit
 * coordinates one place on), whole points and slices, against
 * qmc_radical_inverse and the portable handle. */
static void halton_random_access_at_table_limits(void **state)
{
    (void)state;
    const unsigned dims[] = {4, 5, 8, 12, 16, 17, 20, 40};
    for (unsigned kk = 0; kk < 2; kk++) {
        const qmc_seq_kind kind = kk ? QMC_SEQ_HAMMERSLEY : QMC_SEQ_HALTON;
        const uint64_t N = UINT64_C(1) << 40;
        for (size_t di = 0; di < sizeof dims / sizeof dims[0]; di++) {
            const unsigned d = dims[di], f = kk; /* first digit coord */
            qmc_seq *a, *b;
            make_cpu_and_portable(kind, d, QMC_SCRAMBLE_NONE, 0, N, &a, &b);
            double x[40], y[40], ref[40];
            uint64_t idx[4 * 40];
            size_t n = 0;
            for (unsigned j = 0; j + f < d; j++) {
                const uint64_t p = nth_prime(j);
                uint64_t B = 1;
                unsigned c = 0;
                while (B * p <= 4096) {
                    B *= p;
                    c++;
                }
                if (p != 2 && c < 2) /* no chunk table: digit by digit */
                    B = p;
                idx[n++] = B * B - 1;
                idx[n++] = B * B;
                idx[n++] = B * B * B - 1;
                idx[n++] = B * B * B;
            }
            for (size_t k = 0; k < n; k++) {
                for (unsigned j = 0; j < d; j++)
                    ref[j] = j < f ? (double)idx[k] / (double)N
                                   : qmc_radical_inverse(nth_prime(j - f),
                                                         idx[k]);
                assert_int_equal(qmc_seq_point(a, idx[k], x), QMC_OK);
                assert_int_equal(qmc_seq_point(b, idx[k], y), QMC_OK);
                assert_memory_equal(x, ref, d * sizeof *x);
                assert_memory_equal(y, ref, d * sizeof *y);
                /* slices: from the start (a group and a rest), and one
                 * that starts one coordinate in */
                assert_int_equal(qmc_seq_point_range(a, idx[k], 0, d - 1, x),
                                 QMC_OK);
                assert_memory_equal(x, ref, (d - 1) * sizeof *x);
                assert_int_equal(qmc_seq_point_range(a, idx[k], 1, d - 1, x),
                                 QMC_OK);
                assert_memory_equal(x, ref + 1, (d - 1) * sizeof *x);
            }
            qmc_seq_destroy(a);
            qmc_seq_destroy(b);
        }
    }
}

/* Quotients next to a rounding midpoint. A coordinate is RN(R / b^K)
 * (R < B = b^K, the largest power of b not above 2^52), which the AVX2
 * loops form as q = R y, y = RN(1/B), corrected by fma(fma(-q, B, R),
 * y, q) instead of a division. For odd B, R / B lies at least
 * |N| ulp / (2B) from the nearest midpoint between two doubles, N the
 * odd integer R 2^(53-e) - (2m+1) B (R / B in [2^e, 2^(e+1))): the R
 * with N = +-1, +-3, found from R = N 2^-(53-e) mod B by halving mod B,
 * are the quotients that a one-ulp error, a slightly wrong reciprocal or
 * a missing correction get wrong. For every base of a 1024-dimensional
 * Halton handle, the index whose mirrored digits are such an R, stepped
 * onto by the cursor and read by random access, CPU and portable loops,
 * against the division R / B. */
static void halton_quotients_next_to_midpoints(void **state)
{
    (void)state;
    enum { D = 1024 };
    qmc_seq *h[2];
    make_cpu_and_portable(QMC_SEQ_HALTON, D, QMC_SCRAMBLE_NONE, 0, 0, &h[0],
                          &h[1]);
    double *x = malloc(D * sizeof *x), *z = malloc(D * sizeof *z);
    size_t cases = 0;
    for (unsigned j = 1; j < D; j++) { /* base 2: B = 2^52, exact */
        const uint64_t b = nth_prime(j);
        uint64_t B = 1;
        unsigned K = 0;
        while (B <= (UINT64_C(1) << 52) / b) {
            B *= b;
            K++;
        }
        const long Ns[] = {1, -1, 3, -3};
        for (int e = -52; e <= -1; e++) {
            for (size_t t = 0; t < sizeof Ns / sizeof Ns[0]; t++) {
                uint64_t R = Ns[t] > 0 ? (uint64_t)Ns[t] : B - (uint64_t)-Ns[t];
                for (int k = 0; k < 53 - e; k++) /* R / 2 mod B */
                    R = R % 2 ? (R + B) / 2 : R / 2;
                if ((double)R < ldexp((double)B, e) ||
                    (double)R >= ldexp((double)B, e + 1))
                    continue;
                uint64_t i = 0, r = R; /* the index: R's K digits mirrored */
                for (unsigned k = 0; k < K; k++, r /= b)
                    i = i * b + r % b;
                const double want = (double)R / (double)B;
                for (int p = 0; p < 2; p++) {
                    assert_int_equal(qmc_seq_seek(h[p], i ? i - 1 : 0), QMC_OK);
                    if (i)
                        assert_int_equal(qmc_seq_next(h[p], x), QMC_OK);
                    assert_int_equal(qmc_seq_next(h[p], x), QMC_OK);
                    assert_true(x[j] == want);
                    assert_int_equal(qmc_seq_point(h[p], i, z), QMC_OK);
                    assert_memory_equal(x, z, D * sizeof *x);
                    assert_true(qmc_radical_inverse((unsigned)b, i) == want);
                }
                cases++;
            }
        }
    }
    assert_true(cases > 2 * (D - 1)); /* about four a base */
    free(x);
    free(z);
    qmc_seq_destroy(h[0]);
    qmc_seq_destroy(h[1]);
}

/* qmc_seq_next_n gives what as many qmc_seq_next calls give, in blocks
 * of any size, up to and including the last point; a block that does not
 * fit is refused whole. */
static void next_n_equals_next(void **state)
{
    (void)state;
    const size_t sizes[] = {1, 3, 64, 257, 1000};
    enum { D = 5, TOTAL = 1500 };
    double *a = malloc(TOTAL * D * sizeof *a), *b = malloc(D * sizeof *b);
    for (size_t kk = 0; kk < NKINDS; kk++) {
        for (int scr = 0; scr <= 2; scr++) {
            if (scr && !kind_scrambles(all_kinds[kk]))
                continue;
            uint64_t n = all_kinds[kk] == QMC_SEQ_HAMMERSLEY ? 5000 : 0;
            qmc_seq *s = make(all_kinds[kk], D, (qmc_scramble)scr, 4, n);
            qmc_seq *r = make(all_kinds[kk], D, (qmc_scramble)scr, 4, n);
            const uint64_t max = qmc_seq_max_index(s);
            const uint64_t starts[] = {0, max - (TOTAL - 1)};
            for (size_t t = 0; t < 2; t++) {
                assert_int_equal(qmc_seq_seek(s, starts[t]), QMC_OK);
                assert_int_equal(qmc_seq_seek(r, starts[t]), QMC_OK);
                size_t done = 0;
                for (size_t z = 0; done < TOTAL; z++) {
                    size_t c = sizes[z % 5];
                    if (c > TOTAL - done)
                        c = TOTAL - done;
                    assert_int_equal(qmc_seq_next_n(s, c, a + done * D),
                                     QMC_OK);
                    done += c;
                    /* on the last point the cursor stays there */
                    uint64_t at = starts[t] + done - (t && done == TOTAL);
                    assert_int_equal(qmc_seq_tell(s), at);
                }
                for (size_t k = 0; k < TOTAL; k++) {
                    assert_int_equal(qmc_seq_next(r, b), QMC_OK);
                    assert_memory_equal(a + k * D, b, sizeof *b * D);
                }
            }
            /* exhausted: nothing more, nothing written */
            a[0] = -1.0;
            assert_int_equal(qmc_seq_next_n(s, 1, a), QMC_ERR_RANGE);
            assert_true(a[0] == -1.0);
            assert_int_equal(qmc_seq_next_n(s, 0, NULL), QMC_OK);
            /* a block past the end is refused whole, the cursor stays */
            assert_int_equal(qmc_seq_seek(s, max - 2), QMC_OK);
            assert_int_equal(qmc_seq_next_n(s, 4, a), QMC_ERR_RANGE);
            assert_true(a[0] == -1.0);
            assert_int_equal(qmc_seq_tell(s), max - 2);
            assert_int_equal(qmc_seq_next_n(s, 3, a), QMC_OK);
            assert_int_equal(qmc_seq_point(s, max, b), QMC_OK);
            assert_memory_equal(a + 2 * D, b, sizeof *b * D);
            assert_int_equal(qmc_seq_next(s, b), QMC_ERR_RANGE);
            assert_int_equal(qmc_seq_next_n(s, 1, a), QMC_ERR_RANGE);
            assert_int_equal(qmc_seq_next_n(NULL, 1, a), QMC_ERR_INVALID_ARG);
            assert_int_equal(qmc_seq_next_n(s, 1, NULL), QMC_ERR_INVALID_ARG);
            qmc_seq_destroy(s);
            qmc_seq_destroy(r);
        }
    }
    free(a);
    free(b);
}

/* qmc_seq_point_range gives the coordinates of qmc_seq_point, any slice. */
static void point_range_is_a_slice_of_the_point(void **state)
{
    (void)state;
    const uint64_t idx[] = {0, 1, 12345, UINT64_C(0xffffffff),
                            (UINT64_C(1) << 40) + 7};
    for (size_t k = 0; k < NKINDS; k++) {
        for (int scr = 0; scr <= 2; scr++) {
            if (scr && !kind_scrambles(all_kinds[k]))
                continue;
            uint64_t n = all_kinds[k] == QMC_SEQ_HAMMERSLEY ? UINT64_C(1) << 53 : 0;
            qmc_seq *s = make(all_kinds[k], 300, (qmc_scramble)scr, 3, n);
            double full[300], part[300];
            for (size_t t = 0; t < sizeof idx / sizeof idx[0]; t++) {
                if (idx[t] > qmc_seq_max_index(s))
                    continue;
                assert_int_equal(qmc_seq_point(s, idx[t], full), QMC_OK);
                const unsigned cuts[][2] = {{0, 300}, {0, 1}, {1, 3},
                                            {5, 8},   {17, 260}, {299, 1},
                                            {256, 44}};
                for (size_t c = 0; c < sizeof cuts / sizeof cuts[0]; c++) {
                    memset(part, 0, sizeof part);
                    assert_int_equal(qmc_seq_point_range(s, idx[t], cuts[c][0],
                                                         cuts[c][1], part),
                                     QMC_OK);
                    assert_memory_equal(part, full + cuts[c][0],
                                        cuts[c][1] * sizeof *part);
                }
            }
            assert_int_equal(qmc_seq_point_range(s, 0, 300, 0, NULL), QMC_OK);
            assert_int_equal(qmc_seq_point_range(s, 0, 299, 2, part),
                             QMC_ERR_INVALID_ARG);
            assert_int_equal(qmc_seq_point_range(s, 0, 301, 0, part),
                             QMC_ERR_INVALID_ARG);
            assert_int_equal(qmc_seq_point_range(s, 0, 0, 1, NULL),
                             QMC_ERR_INVALID_ARG);
            assert_int_equal(qmc_seq_point_range(NULL, 0, 0, 1, part),
                             QMC_ERR_INVALID_ARG);
            if (qmc_seq_max_index(s) < UINT64_MAX)
                assert_int_equal(qmc_seq_point_range(s, qmc_seq_max_index(s) + 1,
                                                     0, 1, part),
                                 QMC_ERR_RANGE);
            qmc_seq_destroy(s);
        }
    }
}

static void cursor_exhausts_cleanly(void **state)
{
    (void)state;
    double x[2] = {-1, -1};
    qmc_seq *s = make(QMC_SEQ_SOBOL, 2, QMC_SCRAMBLE_NONE, 0, 0);
    assert_int_equal(qmc_seq_seek(s, UINT64_MAX), QMC_OK);
    assert_int_equal(qmc_seq_next(s, x), QMC_OK);
    assert_true(x[0] < 1.0 && x[1] < 1.0);
    x[0] = -1;
    assert_int_equal(qmc_seq_next(s, x), QMC_ERR_RANGE);
    assert_true(x[0] == -1);
    assert_int_equal(qmc_seq_seek(s, 5), QMC_OK);
    assert_int_equal(qmc_seq_next(s, x), QMC_OK);
    qmc_seq_destroy(s);

    s = make(QMC_SEQ_HAMMERSLEY, 2, QMC_SCRAMBLE_NONE, 0, 4);
    for (int i = 0; i < 4; i++)
        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
    assert_int_equal(qmc_seq_next(s, x), QMC_ERR_RANGE);
    assert_int_equal(qmc_seq_seek(s, 4), QMC_ERR_RANGE);
    assert_int_equal(qmc_seq_points(s, 2, 3, x), QMC_ERR_RANGE);
    qmc_seq_destroy(s);
}

static void hard_indices_give_values_or_range(void **state)
{
    (void)state;
    const uint64_t idx[] = {0, UINT64_C(0xffffffff), UINT64_C(0x100000000),
                            UINT64_C(1) << 53, UINT64_MAX};
    for (size_t k = 0; k < NKINDS; k++) {
        for (int scr = 0; scr <= 2; scr++) {
            if (scr && !kind_scrambles(all_kinds[k]))
                continue;
            qmc_seq *s = make(all_kinds[k], 9, (qmc_scramble)scr, 3,
                              UINT64_C(1) << 53);
            for (size_t t = 0; t < sizeof idx / sizeof idx[0]; t++) {
                double x[9];
                for (int j = 0; j < 9; j++)
                    x[j] = -2;
                qmc_status st = qmc_seq_point(s, idx[t], x);
                if (idx[t] <= qmc_seq_max_index(s)) {
                    assert_int_equal(st, QMC_OK);
                    for (int j = 0; j < 9; j++)
                        assert_true(isfinite(x[j]) && x[j] >= 0 && x[j] < 1);
                } else {
                    assert_int_equal(st, QMC_ERR_RANGE);
                    assert_true(x[0] == -2);
                }
            }
            qmc_seq_destroy(s);
        }
    }
    /* which kinds reach UINT64_MAX */
    double x[3];
    qmc_seq *s = make(QMC_SEQ_DRAND48, 3, QMC_SCRAMBLE_NONE, 0, 0);
    assert_int_equal(qmc_seq_point(s, UINT64_MAX, x), QMC_ERR_RANGE);
    assert_int_equal(qmc_seq_point(s, UINT64_MAX / 3 - 1, x), QMC_OK);
    qmc_seq_destroy(s);
    s = make(QMC_SEQ_HALTON, 3, QMC_SCRAMBLE_NONE, 0, 0);
    assert_int_equal(qmc_seq_point(s, UINT64_MAX, x), QMC_OK);
    assert_true(x[0] == 0x1.fffffffffffffp-1); /* clamped, not 1.0 */
    qmc_seq_destroy(s);
}

/* The digit permutations are tabulated for the first coordinates and
 * hashed on each call for the others (digits.c). These values were made
 * by the hashed permutations alone, before the tables existed: the
 * tables must give the same points, below b^K (the tabulated path),
 * above it (the general one), and past the tables' budget (dim 299). */
static void digit_permutation_tables_keep_the_points(void **state)
{
    (void)state;
    static const struct {
        qmc_seq_kind kind;
        unsigned dims, j;
        uint64_t i;
        double x;
    } pin[] = {
        {QMC_SEQ_HALTON, 300, 0, 12345, 0x1.d869bbbf5558p-4},
        {QMC_SEQ_HALTON, 300, 7, 12345, 0x1.098fe16bb23f3p-5},
        {QMC_SEQ_HALTON, 300, 150, 12345, 0x1.0144b643bd4edp-1},
        {QMC_SEQ_HALTON, 300, 299, 12345, 0x1.2511849f6cd8p-2},
        {QMC_SEQ_HALTON, 300, 0, 1099511627783u, 0x1.862a6eefd756p-2},
        {QMC_SEQ_HALTON, 300, 7, 1099511627783u, 0x1.cef4cf7bca7ebp-3},
        {QMC_SEQ_HALTON, 300, 150, 1099511627783u, 0x1.f4789aa5e0829p-3},
        {QMC_SEQ_HALTON, 300, 0, 18364758544493064720u, 0x1.138d63abd8117p-1},
        {QMC_SEQ_HALTON, 300, 7, 18364758544493064720u, 0x1.01a906a6fca63p-1},
        {QMC_SEQ_HALTON, 300, 299, 18364758544493064720u, 0x1.32a5ebb43bb9ap-3},
        {QMC_SEQ_FAURE, 40, 0, 12345, 0x1.e840ec927b33dp-1},
        {QMC_SEQ_FAURE, 40, 39, 12345, 0x1.736dd47a6bd4cp-2},
        {QMC_SEQ_FAURE, 40, 0, 18364758544493064720u, 0x1.72ef263355e2bp-2},
        {QMC_SEQ_FAURE, 40, 39, 18364758544493064720u, 0x1.22d09ca1e3b22p-5},
    };
    double x[300];
    for (size_t k = 0; k < sizeof pin / sizeof pin[0]; k++) {
        qmc_seq *s = make(pin[k].kind, pin[k].dims,
                          QMC_SCRAMBLE_DIGIT_PERMUTATION, 5, 0);
        assert_int_equal(qmc_seq_point(s, pin[k].i, x), QMC_OK);
        assert_true(x[pin[k].j] == pin[k].x);
        /* the cursor reaches the same point by its own path */
        assert_int_equal(qmc_seq_seek(s, pin[k].i), QMC_OK);
        assert_int_equal(qmc_seq_next(s, x), QMC_OK);
        assert_true(x[pin[k].j] == pin[k].x);
        qmc_seq_destroy(s);
    }
}

static void never_one_under_scrambling(void **state)
{
    (void)state;
    /* indices whose digits are all b-1 push values towards 1 */
    for (int scr = 0; scr <= 2; scr++) {
        qmc_seq *s = make(QMC_SEQ_HALTON, 30, (qmc_scramble)scr, 8, 0);
        qmc_seq *f = make(QMC_SEQ_FAURE, 30, (qmc_scramble)scr, 8, 0);
        double x[30];
        uint64_t i = 0;
        for (int k = 0; k < 64; k++) {
            i = (i << 1) | 1;
            assert_int_equal(qmc_seq_point(s, i, x), QMC_OK);
            for (int j = 0; j < 30; j++)
                assert_true(x[j] < 1.0 && x[j] >= 0.0);
            assert_int_equal(qmc_seq_point(f, i, x), QMC_OK);
            for (int j = 0; j < 30; j++)
                assert_true(x[j] < 1.0 && x[j] >= 0.0);
        }
        qmc_seq_destroy(s);
        qmc_seq_destroy(f);
    }
}

/* ---- arguments and memory ---------------------------------------------- */

static void bad_arguments(void **state)
{
    (void)state;
    qmc_seq *s = (qmc_seq *)0x1;
    double x[4];
    assert_int_equal(qmc_seq_create(NULL, QMC_SEQ_SOBOL, 2, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_SOBOL, 0, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_null(s);
    for (size_t k = 0; k < NKINDS; k++) {
        unsigned max = qmc_seq_max_dims(all_kinds[k]);
        assert_true(max >= 1000);
        assert_int_equal(qmc_seq_create(&s, all_kinds[k], max + 1, NULL),
                         QMC_ERR_INVALID_ARG);
        assert_int_equal(qmc_seq_create(&s, all_kinds[k], 0, NULL),
                         QMC_ERR_INVALID_ARG);
    }
    assert_int_equal(qmc_seq_max_dims(QMC_SEQ_SOBOL), 1024);
    assert_int_equal(qmc_seq_create(&s, (qmc_seq_kind)77, 2, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_max_dims((qmc_seq_kind)77), 0);
    qmc_seq_options o;
    qmc_seq_options_default(&o);
    o.scramble = (qmc_scramble)9;
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_HALTON, 2, &o),
                     QMC_ERR_INVALID_ARG);
    qmc_seq_options_default(&o);
    o.scramble = QMC_SCRAMBLE_OWEN;
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_DRAND48, 2, &o),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_EICG, 2, &o),
                     QMC_ERR_INVALID_ARG);
    qmc_seq_options_default(&o);
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_HAMMERSLEY, 2, &o),
                     QMC_ERR_INVALID_ARG); /* N = 0 */
    o.point_count = (UINT64_C(1) << 53) + 1;
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_HAMMERSLEY, 2, &o),
                     QMC_ERR_INVALID_ARG);
    o.struct_size = 0;
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_HALTON, 2, &o),
                     QMC_ERR_INVALID_ARG);
    o.struct_size = sizeof o + 8;
    assert_int_equal(qmc_seq_create(&s, QMC_SEQ_HALTON, 2, &o),
                     QMC_ERR_INVALID_ARG);
    qmc_seq_options_default(NULL);

    s = make(QMC_SEQ_HALTON, 4, QMC_SCRAMBLE_NONE, 0, 0);
    assert_int_equal(qmc_seq_point(NULL, 0, x), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_point(s, 0, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_points(NULL, 0, 1, x), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_points(s, 0, 1, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_points(s, 0, 0, NULL), QMC_OK);
    assert_int_equal(qmc_seq_points(s, UINT64_MAX, 2, x), QMC_ERR_RANGE);
    assert_int_equal(qmc_seq_next(NULL, x), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_next(s, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_seek(NULL, 0), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_dims(NULL), 0);
    assert_int_equal(qmc_seq_dims(s), 4);
    assert_int_equal(qmc_seq_get_kind(s), QMC_SEQ_HALTON);
    assert_int_equal(qmc_seq_get_scramble(s), QMC_SCRAMBLE_NONE);
    qmc_seq_destroy(s);
    qmc_seq_destroy(NULL);
}

static void names_round_trip(void **state)
{
    (void)state;
    for (size_t k = 0; k < NKINDS; k++) {
        qmc_seq_kind back;
        const char *name = qmc_seq_kind_name(all_kinds[k]);
        assert_non_null(name);
        assert_int_equal(qmc_seq_kind_from_name(name, &back), QMC_OK);
        assert_int_equal(back, all_kinds[k]);
    }
    qmc_seq_kind kind;
    qmc_scramble scr;
    assert_int_equal(qmc_seq_kind_from_name("sobel", &kind),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_seq_kind_from_name(NULL, &kind), QMC_ERR_INVALID_ARG);
    assert_null(qmc_seq_kind_name((qmc_seq_kind)99));
    assert_int_equal(qmc_scramble_from_name("owen", &scr), QMC_OK);
    assert_int_equal(scr, QMC_SCRAMBLE_OWEN);
    assert_int_equal(qmc_scramble_from_name("digit", &scr), QMC_OK);
    assert_int_equal(scr, QMC_SCRAMBLE_DIGIT_PERMUTATION);
    assert_string_equal(qmc_scramble_name(QMC_SCRAMBLE_NONE), "none");
    assert_null(qmc_scramble_name((qmc_scramble)5));
}

static void allocator_is_used_and_failures_are_clean(void **state)
{
    (void)state;
    for (size_t k = 0; k < NKINDS; k++) {
        for (int scr = 0; scr <= 1; scr++) {
            if (scr && !kind_scrambles(all_kinds[k]))
                continue;
            qmc_test_alloc t = {0, 0, 0};
            qmc_allocator hooks = qmc_test_allocator(&t);
            qmc_seq_options o;
            qmc_seq_options_default(&o);
            o.allocator = &hooks;
            o.point_count = 100;
            o.scramble = (qmc_scramble)scr;
            qmc_seq *s = NULL;
            assert_int_equal(qmc_seq_create(&s, all_kinds[k], 6, &o), QMC_OK);
            double x[6 * 10];
            assert_int_equal(qmc_seq_points(s, 0, 10, x), QMC_OK);
            assert_true(t.live > 0);
            qmc_seq_destroy(s);
            assert_int_equal(t.live, 0);
            long total = t.calls;
            /* fail each allocation in turn */
            for (long n = 1; n <= total; n++) {
                qmc_test_alloc f = {0, 0, n};
                qmc_allocator fh = qmc_test_allocator(&f);
                o.allocator = &fh;
                s = (qmc_seq *)0x1;
                qmc_status st = qmc_seq_create(&s, all_kinds[k], 6, &o);
                if (st == QMC_OK) {
                    /* the failing call was the scratch of qmc_seq_points */
                    assert_int_equal(qmc_seq_points(s, 0, 10, x),
                                     QMC_ERR_OUT_OF_MEMORY);
                    qmc_seq_destroy(s);
                } else {
                    assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
                    assert_null(s);
                }
                assert_int_equal(f.live, 0);
            }
        }
    }
}

typedef struct thread_job {
    const qmc_seq *s;
    uint64_t first;
    size_t count;
    double *out;
} thread_job;

static void *thread_points(void *arg)
{
    thread_job *j = arg;
    unsigned d = qmc_seq_dims(j->s);
    for (size_t k = 0; k < j->count; k++)
        if (qmc_seq_point(j->s, j->first + k, j->out + k * d) != QMC_OK)
            j->out[k * d] = -1;
    return NULL;
}

static void random_access_is_thread_safe(void **state)
{
    (void)state;
    const size_t n = 4000;
    const unsigned d = 8;
    qmc_seq *s = make(QMC_SEQ_HALTON, d, QMC_SCRAMBLE_OWEN, 4, 0);
    double *serial = malloc(n * d * sizeof *serial);
    double *par = malloc(n * d * sizeof *par);
    assert_int_equal(qmc_seq_points(s, 0, n, serial), QMC_OK);
    pthread_t th[4];
    thread_job jobs[4];
    for (int t = 0; t < 4; t++) {
        jobs[t] = (thread_job){s, (uint64_t)t * n / 4, n / 4,
                               par + (size_t)t * n / 4 * d};
        assert_int_equal(pthread_create(&th[t], NULL, thread_points, &jobs[t]),
                         0);
    }
    for (int t = 0; t < 4; t++)
        pthread_join(th[t], NULL);
    assert_memory_equal(serial, par, n * d * sizeof *serial);
    free(serial);
    free(par);
    qmc_seq_destroy(s);
}

/* ---- discrepancy -------------------------------------------------------- */

static void discrepancy_one_dimension(void **state)
{
    (void)state;
    /* centred points (2i+1)/2N: D* = 1/2N and T^2 = 1/(12 N^2) */
    for (size_t n = 1; n <= 64; n *= 2) {
        double *x = malloc(n * sizeof *x), d;
        for (size_t i = 0; i < n; i++)
            x[i] = (2.0 * i + 1) / (2.0 * n);
        assert_int_equal(qmc_discrepancy_star(x, n, 1, &d), QMC_OK);
        assert_true(fabs(d - 0.5 / n) < 1e-15);
        assert_int_equal(qmc_discrepancy_l2_star(x, n, 1, &d), QMC_OK);
        assert_true(fabs(d - 1.0 / (sqrt(12.0) * n)) < 1e-12);
        free(x);
    }
}

/* brute-force local discrepancy over a grid of box corners */
static double brute_star_2d(const double *x, size_t n)
{
    double best = 0;
    for (size_t a = 0; a <= n; a++) {
        double ua = a < n ? x[2 * a] : 1.0;
        for (size_t b = 0; b <= n; b++) {
            double vb = b < n ? x[2 * b + 1] : 1.0;
            size_t open = 0, closed = 0;
            for (size_t i = 0; i < n; i++) {
                open += x[2 * i] < ua && x[2 * i + 1] < vb;
                closed += x[2 * i] <= ua && x[2 * i + 1] <= vb;
            }
            double vol = ua * vb;
            if (vol - (double)open / n > best)
                best = vol - (double)open / n;
            if ((double)closed / n - vol > best)
                best = (double)closed / n - vol;
        }
    }
    return best;
}

static double brute_l2_2d(const double *x, size_t n)
{
    const int g = 500; /* midpoint rule on a g x g grid */
    double sum = 0;
    for (int a = 0; a < g; a++) {
        for (int b = 0; b < g; b++) {
            double u = (a + 0.5) / g, v = (b + 0.5) / g;
            size_t c = 0;
            for (size_t i = 0; i < n; i++)
                c += x[2 * i] < u && x[2 * i + 1] < v;
            double e = (double)c / n - u * v;
            sum += e * e;
        }
    }
    return sqrt(sum / ((double)g * g));
}

static void discrepancy_two_dimensions(void **state)
{
    (void)state;
    double d, one[2] = {0.5, 0.5};
    /* one point (u,v): D* = max(u, v, 1 - uv) */
    assert_int_equal(qmc_discrepancy_star(one, 1, 2, &d), QMC_OK);
    assert_true(fabs(d - 0.75) < 1e-15);
    double p2[2] = {0.2, 0.9};
    assert_int_equal(qmc_discrepancy_star(p2, 1, 2, &d), QMC_OK);
    assert_true(fabs(d - 0.9) < 1e-15);
    uint64_t seed = 1;
    for (size_t n = 2; n <= 64; n += 31) {
        double *x = malloc(2 * n * sizeof *x);
        for (size_t i = 0; i < 2 * n; i++) {
            seed = qmc__mix64(seed);
            x[i] = (double)(seed >> 11) * 0x1p-53;
        }
        assert_int_equal(qmc_discrepancy_star(x, n, 2, &d), QMC_OK);
        assert_true(fabs(d - brute_star_2d(x, n)) < 1e-12);
        assert_int_equal(qmc_discrepancy_l2_star(x, n, 2, &d), QMC_OK);
        assert_true(fabs(d - brute_l2_2d(x, n)) < 2e-3);
        free(x);
    }
    /* a low-discrepancy set beats random points of the same size */
    qmc_seq *s = make(QMC_SEQ_HAMMERSLEY, 2, QMC_SCRAMBLE_NONE, 0, 256);
    qmc_seq *r = make(QMC_SEQ_DRAND48, 2, QMC_SCRAMBLE_NONE, 1, 0);
    double *x = malloc(512 * sizeof *x), dh, dr;
    qmc_seq_points(s, 0, 256, x);
    assert_int_equal(qmc_discrepancy_star(x, 256, 2, &dh), QMC_OK);
    qmc_seq_points(r, 0, 256, x);
    assert_int_equal(qmc_discrepancy_star(x, 256, 2, &dr), QMC_OK);
    assert_true(dh < dr / 2);
    free(x);
    qmc_seq_destroy(s);
    qmc_seq_destroy(r);
}

static void discrepancy_bad_input(void **state)
{
    (void)state;
    double d, x[4] = {0.1, 0.2, 0.3, 0.4};
    assert_int_equal(qmc_discrepancy_star(x, 1, 3, &d), QMC_ERR_UNSUPPORTED);
    assert_int_equal(qmc_discrepancy_star(x, 0, 2, &d), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_discrepancy_l2_star(x, 2, 0, &d), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_discrepancy_l2_star(NULL, 2, 2, &d),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_discrepancy_l2_star(x, 2, 2, NULL),
                     QMC_ERR_INVALID_ARG);
    x[1] = NAN;
    assert_int_equal(qmc_discrepancy_l2_star(x, 2, 2, &d), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_discrepancy_star(x, 2, 2, &d), QMC_ERR_INVALID_ARG);
    x[1] = 1.5;
    assert_int_equal(qmc_discrepancy_l2_star(x, 2, 2, &d), QMC_ERR_INVALID_ARG);
    x[1] = -0.0; /* -0 is inside [0,1] */
    assert_int_equal(qmc_discrepancy_l2_star(x, 2, 2, &d), QMC_OK);
    assert_true(isfinite(d) && d >= 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(radical_inverse_by_hand),
        cmocka_unit_test(radical_inverse_is_correctly_rounded),
        cmocka_unit_test(radical_inverse_hard_cases),
        cmocka_unit_test(halton_is_radical_inverse_in_primes),
        cmocka_unit_test(hammersley_first_coordinate_is_i_over_n),
        cmocka_unit_test(hammersley_is_a_0m2_net),
        cmocka_unit_test(van_der_corput_blocks_stratify),
        cmocka_unit_test(faure_blocks_are_0ms_nets),
        cmocka_unit_test(faure_by_hand),
        cmocka_unit_test(sobol_published_first_points),
        cmocka_unit_test(sobol_matches_joe_kuo_file),
        cmocka_unit_test(sobol_first_points_are_0m2_nets),
        cmocka_unit_test(owen_sobol_is_uniform_and_seeded),
        cmocka_unit_test(scrambles_differ_with_seed),
        cmocka_unit_test(drand48_matches_glibc),
        cmocka_unit_test(eicg_is_the_inversive_generator),
        cmocka_unit_test(incremental_equals_random_access),
        cmocka_unit_test(digit_permutation_tables_keep_the_points),
        cmocka_unit_test(simd_and_portable_steps_agree),
        cmocka_unit_test(simd_and_portable_agree_in_every_dimension_count),
        cmocka_unit_test(halton_long_run_simd_equals_portable),
        cmocka_unit_test(sobol_cursor_forms_meet_at_2_32),
        cmocka_unit_test(halton_cursor_leaves_its_fast_step),
        cmocka_unit_test(halton_random_access_at_chunk_edges),
        cmocka_unit_test(halton_random_access_at_table_limits),
        cmocka_unit_test(halton_quotients_next_to_midpoints),
        cmocka_unit_test(next_n_equals_next),
        cmocka_unit_test(point_range_is_a_slice_of_the_point),
        cmocka_unit_test(cursor_exhausts_cleanly),
        cmocka_unit_test(hard_indices_give_values_or_range),
        cmocka_unit_test(never_one_under_scrambling),
        cmocka_unit_test(bad_arguments),
        cmocka_unit_test(names_round_trip),
        cmocka_unit_test(allocator_is_used_and_failures_are_clean),
        cmocka_unit_test(random_access_is_thread_safe),
        cmocka_unit_test(discrepancy_one_dimension),
        cmocka_unit_test(discrepancy_two_dimensions),
        cmocka_unit_test(discrepancy_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
