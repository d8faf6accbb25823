/*
 * Tests of the exact sums of the particle pass (lib/gi/sums.c): the
 * 128-bit fixed point against independent references (the rounding of
 * nearbyint in long double, a sum in the compiler's 128-bit integers),
 * its saturation at the ends of its range, the associativity of the
 * public addition over any grouping, and the lamp sets against a
 * brute-force set.
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qmc_test.h"
#include "gi/gi_internal.h"

#if !defined(__SIZEOF_INT128__)
#error "these tests check against the compiler's 128-bit integers"
#endif
__extension__ typedef unsigned __int128 u128;

static u128 as_u128(const qmc__gi_fixed *f)
{
    return (u128)f->hi << 64 | f->lo;
}

/* A reproducible stream (qmc_test.h), and doubles in [0, 1). */
static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;
static uint64_t rng_next(void) { return qmc_test_rng(&rng_state); }
static double rng_unit(void) { return (double)(rng_next() >> 11) * 0x1p-53; }

/* A value of v's scale: mantissa random, exponent in [lo, hi] relative to
 * 2^scale. */
static double random_value(int scale, int lo, int hi)
{
    int e = lo + (int)(rng_next() % (uint64_t)(hi - lo + 1));
    return ldexp(0.5 + 0.5 * rng_unit(), scale + e);
}

/* v in units, rounded to nearest (ties to even) by the C library in long
 * double (64-bit significand: exact below 2^64 units). */
static uint64_t units_reference(double v, int scale)
{
    long double x = ldexpl((long double)v, QMC__GI_FIXED_FRAC - scale);
    return (uint64_t)nearbyintl(x);
}

static void conversion_matches_nearbyint(void **state)
{
    (void)state;
    const int scales[] = {0, -7, 13, 200, -300};
    for (size_t s = 0; s < sizeof scales / sizeof *scales; s++) {
        int sc = scales[s];
        for (int i = 0; i < 20000; i++) {
            /* from far below a unit to just under 2^13 P (< 2^63 units) */
            double v = random_value(sc, -60, 12);
            qmc__gi_fixed f = qmc__gi_fixed_of(v, sc);
            assert_int_equal(f.hi, 0);
            assert_true(f.lo == units_reference(v, sc));
        }
        /* exact ties: k + 1/2 units go to the even neighbour */
        for (uint64_t k = 0; k < 64; k++) {
            double v = ldexp((double)k + 0.5, sc - QMC__GI_FIXED_FRAC);
            qmc__gi_fixed f = qmc__gi_fixed_of(v, sc);
            assert_true(f.lo == (k % 2 ? k + 1 : k));
        }
    }
}

/* Above 2^64 units the value is m 2^sh exactly: compare with u128. */
static void large_values_are_exact(void **state)
{
    (void)state;
    for (int i = 0; i < 5000; i++) {
        double v = random_value(0, 14, 77); /* 2^64 .. 2^127 units */
        qmc__gi_fixed f = qmc__gi_fixed_of(v, 0);
        int e;
        double m = frexp(v, &e);
        u128 want = (u128)(uint64_t)ldexp(m, 53)
                    << (e - 53 + QMC__GI_FIXED_FRAC);
        assert_true(as_u128(&f) == want);
    }
}

static void sums_are_exact_in_any_order(void **state)
{
    (void)state;
    enum { N = 4000 };
    static qmc__gi_fixed terms[N];
    u128 want = 0;
    for (int i = 0; i < N; i++) {
        /* deposits spread over 70 octaves, as bounces dim a path */
        double v = random_value(3, -62, 8);
        terms[i] = qmc__gi_fixed_of(v, 3);
        want += units_reference(v, 3);
    }
    qmc__gi_fixed fwd = {0, 0}, back = {0, 0};
    for (int i = 0; i < N; i++)
        qmc__gi_fixed_add(&fwd, &terms[i]);
    for (int i = N - 1; i >= 0; i--)
        qmc__gi_fixed_add(&back, &terms[i]);
    assert_true(as_u128(&fwd) == want);
    assert_memory_equal(&fwd, &back, sizeof fwd);
    /* grouped as ranks would add them: parts summed apart, then the
     * parts in a shuffled order through the public operation */
    for (int trial = 0; trial < 20; trial++) {
        enum { P = 7 };
        qmc__gi_fixed part[P];
        memset(part, 0, sizeof part);
        for (int i = 0; i < N; i++)
            qmc__gi_fixed_add(&part[rng_next() % P], &terms[i]);
        int order[P];
        for (int r = 0; r < P; r++)
            order[r] = r;
        for (int r = P - 1; r > 0; r--) {
            int j = (int)(rng_next() % (uint64_t)(r + 1)), t = order[r];
            order[r] = order[j];
            order[j] = t;
        }
        unsigned char acc[16], item[16];
        memcpy(acc, &part[order[0]], sizeof acc);
        for (int r = 1; r < P; r++) {
            memcpy(item, &part[order[r]], sizeof item);
            assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_STEP, acc, item, 1),
                             QMC_OK);
        }
        assert_memory_equal(acc, &fwd, sizeof acc);
    }
    /* and the double the pass reads is the correctly rounded value */
    double v = qmc__gi_fixed_value(&fwd, ldexp(1.0, 3 - QMC__GI_FIXED_FRAC));
    long double exact = ldexpl((long double)fwd.hi, 64) + (long double)fwd.lo;
    long double err = fabsl(ldexpl((long double)v, QMC__GI_FIXED_FRAC - 3) -
                            exact);
    int e;
    frexp(v, &e);
    assert_true(err <= ldexpl(1.0L, e - 54 + QMC__GI_FIXED_FRAC - 3));
}

/* The value of any 128-bit sum is its nearest double: no double lies
 * closer to the exact value (checked in u128, against the neighbours). */
static void values_round_to_nearest(void **state)
{
    (void)state;
    for (int i = 0; i < 20000; i++) {
        qmc__gi_fixed f = {rng_next(), rng_next() >> (1 + rng_next() % 63)};
        if (i % 3 == 0)
            f.hi = 0;
        if (qmc__gi_fixed_saturated(&f))
            continue;
        double v = qmc__gi_fixed_value(&f, 1.0); /* unit 1 */
        u128 x = as_u128(&f);
        /* v and its neighbours are integers here (v >= 1 or 0) */
        double below = nextafter(v, 0), above = nextafter(v, INFINITY);
        qmc__gi_fixed fv = qmc__gi_fixed_of(v, QMC__GI_FIXED_FRAC);
        u128 uv = as_u128(&fv);
        u128 d = uv > x ? uv - x : x - uv;
        if (below >= 1) {
            qmc__gi_fixed fb = qmc__gi_fixed_of(below, QMC__GI_FIXED_FRAC);
            u128 ub = as_u128(&fb), db = ub > x ? ub - x : x - ub;
            assert_true(d <= db);
        }
        if (above < 0x1p127) {
            qmc__gi_fixed fa = qmc__gi_fixed_of(above, QMC__GI_FIXED_FRAC);
            u128 ua = as_u128(&fa), da = ua > x ? ua - x : x - ua;
            assert_true(d <= da);
        }
    }
}

static void extremes_and_overflow(void **state)
{
    (void)state;
    qmc__gi_fixed f;
    /* nothing, and less than half a unit: 0 */
    f = qmc__gi_fixed_of(0.0, 0);
    assert_true(f.lo == 0 && f.hi == 0);
    f = qmc__gi_fixed_of(-0.0, 0);
    assert_true(f.lo == 0 && f.hi == 0);
    f = qmc__gi_fixed_of(DBL_TRUE_MIN, 0);
    assert_true(f.lo == 0 && f.hi == 0);
    f = qmc__gi_fixed_of(ldexp(0.49, -QMC__GI_FIXED_FRAC), 0);
    assert_true(f.lo == 0 && f.hi == 0);
    f = qmc__gi_fixed_of(ldexp(1.0, -QMC__GI_FIXED_FRAC), 0);
    assert_true(f.lo == 1 && f.hi == 0);
    /* the top of the range: 2^78 P less a unit's worth of bits is in,
     * 2^78 P is out; no valid number is the saturated one */
    f = qmc__gi_fixed_of(ldexp(1.0 - 0x1p-53, 78), 0);
    assert_false(qmc__gi_fixed_saturated(&f));
    assert_true(f.hi == (UINT64_MAX << 11));
    assert_true(qmc__gi_fixed_saturated(&(qmc__gi_fixed){UINT64_MAX,
                                                         UINT64_MAX}));
    const double out[] = {0x1p78, DBL_MAX, INFINITY, NAN, -1.0, -DBL_TRUE_MIN};
    for (size_t i = 0; i < sizeof out / sizeof *out; i++) {
        f = qmc__gi_fixed_of(out[i], 0);
        assert_true(qmc__gi_fixed_saturated(&f));
    }
    /* the sum saturates instead of wrapping, and stays saturated:
     * min(a + b, MAX) in any order */
    qmc__gi_fixed big = qmc__gi_fixed_of(0x1.8p77, 0);
    qmc__gi_fixed a = big, b = big, one = {1, 0}, zero = {0, 0};
    qmc__gi_fixed_add(&a, &one);
    assert_false(qmc__gi_fixed_saturated(&a));
    qmc__gi_fixed_add(&a, &b); /* 3 2^77 > 2^78 */
    assert_true(qmc__gi_fixed_saturated(&a));
    qmc__gi_fixed_add(&a, &zero);
    assert_true(qmc__gi_fixed_saturated(&a));
    qmc__gi_fixed c = one;
    qmc__gi_fixed_add(&c, &a);
    assert_true(qmc__gi_fixed_saturated(&c));
    /* a carry out of the low word */
    qmc__gi_fixed lo = {UINT64_MAX, 0};
    qmc__gi_fixed_add(&lo, &one);
    assert_true(lo.lo == 0 && lo.hi == 1);
    /* the scale puts a path's power in the top octave of 2^scale */
    assert_int_equal(qmc__gi_sum_scale(1.0), 1);
    assert_int_equal(qmc__gi_sum_scale(0.75), 0);
    assert_int_equal(qmc__gi_sum_scale(37.0), 6);
    assert_int_equal(qmc__gi_sum_scale(0.0), 0);
    /* the public operation refuses what it cannot do */
    unsigned char x[16] = {0};
    assert_int_equal(qmc_gi_sums_add((qmc_gi_sums_kind)7, x, x, 1),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_STEP, NULL, x, 1),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_STEP, NULL, NULL, 0), QMC_OK);
    assert_int_equal(qmc_gi_sums_item_size(QMC_GI_SUMS_STEP), 16);
    assert_int_equal(qmc_gi_sums_item_size(QMC_GI_SUMS_PASS), 72);
    assert_int_equal(qmc_gi_sums_item_size((qmc_gi_sums_kind)-1), 0);
}

/* A lamp set against the brute-force one: the keys seen and their hits;
 * full once QMC__GI_LAMPS keys were seen. */
typedef struct brute {
    uint32_t hits[32];
    uint32_t first_hits;
} brute;

static void assert_matches(const qmc__gi_lamp_set *s, const brute *b)
{
    assert_int_equal(s->first_hits, b->first_hits);
    uint32_t keys = 0;
    for (int k = 0; k < 32; k++)
        keys += b->hits[k] != 0;
    if (keys >= QMC__GI_LAMPS) {
        assert_int_equal(s->n, QMC__GI_LAMPS);
        return;
    }
    assert_int_equal(s->n, keys);
    uint32_t i = 0;
    for (uint32_t k = 0; k < 32; k++)
        if (b->hits[k]) {
            assert_int_equal(s->key[i], k);
            assert_int_equal(s->hits[i], b->hits[k]);
            i++;
        }
    for (; i < QMC__GI_LAMPS; i++)
        assert_int_equal(s->key[i], UINT32_MAX);
}

static void lamp_sets_are_unions(void **state)
{
    (void)state;
    for (int trial = 0; trial < 400; trial++) {
        enum { P = 5 };
        qmc__gi_lamp_set part[P], whole;
        brute ref;
        memset(&ref, 0, sizeof ref);
        qmc__gi_lamp_set_clear(&whole);
        for (int r = 0; r < P; r++)
            qmc__gi_lamp_set_clear(&part[r]);
        /* few keys or many: below and above the limit */
        uint32_t range = 2 + (uint32_t)(trial % 12);
        int hits = 1 + (int)(rng_next() % 60);
        for (int h = 0; h < hits; h++) {
            uint32_t key = (uint32_t)(rng_next() % range) * 2 + 1;
            ref.hits[key % 32]++;
            ref.first_hits++;
            qmc__gi_lamp_set_note(&whole, key % 32);
            qmc__gi_lamp_set_note(&part[rng_next() % P], key % 32);
        }
        assert_matches(&whole, &ref);
        /* the parts' union in two groupings, through the public call */
        qmc__gi_lamp_set left = part[0], right = part[P - 1];
        for (int r = 1; r < P; r++)
            assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_PASS, &left, &part[r], 1),
                             QMC_OK);
        for (int r = P - 2; r >= 0; r--) {
            qmc__gi_lamp_set t = part[r];
            qmc__gi_lamp_set_merge(&t, &right);
            right = t;
        }
        assert_memory_equal(&left, &whole, sizeof whole);
        assert_memory_equal(&right, &whole, sizeof whole);
    }
    /* counts saturate instead of wrapping */
    qmc__gi_lamp_set a, b;
    qmc__gi_lamp_set_clear(&a);
    qmc__gi_lamp_set_note(&a, 4);
    a.first_hits = a.hits[0] = UINT32_MAX - 1;
    b = a;
    qmc__gi_lamp_set_merge(&a, &b);
    assert_int_equal(a.first_hits, UINT32_MAX);
    assert_int_equal(a.hits[0], UINT32_MAX);
    qmc__gi_lamp_set_note(&a, 4);
    assert_int_equal(a.hits[0], UINT32_MAX);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(conversion_matches_nearbyint),
        cmocka_unit_test(large_values_are_exact),
        cmocka_unit_test(sums_are_exact_in_any_order),
        cmocka_unit_test(values_round_to_nearest),
        cmocka_unit_test(extremes_and_overflow),
        cmocka_unit_test(lamp_sets_are_unions),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
