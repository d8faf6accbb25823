/*
 * Discrepancy of point sets: L2-star by Warnock's formula (any dims) and
 * the exact star discrepancy in one and two dimensions.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdlib.h>

#include "seq/seq_internal.h"

static int points_valid(const double *x, size_t n, unsigned dims)
{
    for (size_t i = 0; i < n * dims; i++)
        if (!(x[i] >= 0.0 && x[i] <= 1.0))
            return 0;
    return 1;
}

/* Neumaier's compensated sum: the three terms of Warnock's formula are of
 * similar size and cancel, so plain summation would lose the result. */
typedef struct ksum {
    double s, c;
} ksum;

static void ksum_add(ksum *k, double v)
{
    double t = k->s + v;
    if (fabs(k->s) >= fabs(v))
        k->c += (k->s - t) + v;
    else
        k->c += (v - t) + k->s;
    k->s = t;
}

qmc_status qmc_discrepancy_l2_star(const double *x, size_t n, unsigned dims,
                                   double *out)
{
    if (!x || !out || n == 0 || dims == 0 || n > SIZE_MAX / dims)
        return QMC_ERR_INVALID_ARG;
    if (!points_valid(x, n, dims))
        return QMC_ERR_INVALID_ARG;
    ksum single = {0, 0}, pairs = {0, 0};
    for (size_t i = 0; i < n; i++) {
        const double *p = x + i * dims;
        double prod_sq = 1.0, prod_self = 1.0;
        for (unsigned k = 0; k < dims; k++) {
            prod_sq *= 1.0 - p[k] * p[k];
            prod_self *= 1.0 - p[k];
        }
        ksum_add(&single, prod_sq);
        ksum_add(&pairs, prod_self);
        for (size_t j = i + 1; j < n; j++) {
            const double *q = x + j * dims;
            double prod = 1.0;
            for (unsigned k = 0; k < dims; k++)
                prod *= 1.0 - (p[k] > q[k] ? p[k] : q[k]);
            ksum_add(&pairs, 2.0 * prod);
        }
    }
    double nn = (double)n;
    ksum t = {0, 0};
    ksum_add(&t, pow(3.0, -(double)dims));
    ksum_add(&t, -pow(2.0, 1.0 - dims) / nn * (single.s + single.c));
    ksum_add(&t, (pairs.s + pairs.c) / (nn * nn));
    double t2 = t.s + t.c;
    *out = t2 > 0.0 ? sqrt(t2) : 0.0;
    return QMC_OK;
}

static int cmp_double(const void *a, const void *b)
{
    double u = *(const double *)a, v = *(const double *)b;
    return (u > v) - (u < v);
}

static qmc_status star_1d(const double *x, size_t n, double *out)
{
    double *s = malloc(n * sizeof *s);
    if (!s)
        return QMC_ERR_OUT_OF_MEMORY;
    memcpy(s, x, n * sizeof *s);
    qsort(s, n, sizeof *s, cmp_double);
    /* D* = 1/2n + max_i |x_(i) - (2i+1)/2n| (Niederreiter, Thm 2.6) */
    double worst = 0.0;
    for (size_t i = 0; i < n; i++) {
        double e = fabs(s[i] - (2.0 * (double)i + 1.0) / (2.0 * (double)n));
        if (e > worst)
            worst = e;
    }
    free(s);
    *out = 0.5 / (double)n + worst;
    return QMC_OK;
}

typedef struct star2d {
    const double *x;
    size_t n;
    size_t *by_x;    /* point indices sorted by x        */
    size_t *rank_y;  /* rank of each point in y order    */
    double *ys;      /* y values sorted                  */
    size_t *lo, *hi; /* per rank: range of equal y values */
    size_t *count;   /* points inserted, by y rank       */
    size_t *prefix;  /* prefix sums of count             */
} star2d;

/* (value, point) pairs: sorted without a global sort key, so that the
 * function stays reentrant. */
typedef struct keyed {
    double v;
    size_t i;
} keyed;

static int cmp_keyed(const void *a, const void *b)
{
    const keyed *u = a, *v = b;
    if (u->v != v->v)
        return (u->v > v->v) - (u->v < v->v);
    return (u->i > v->i) - (u->i < v->i);
}

/* Largest deviation over boxes [0,a) x [0,b), b running over the y values
 * and 1, for the points inserted so far. open: boxes that exclude their
 * upper edges (vol - count); else boxes that include them (count - vol). */
static double sweep_b(const star2d *st, double a, int open)
{
    const size_t n = st->n;
    st->prefix[0] = 0;
    for (size_t r = 0; r < n; r++)
        st->prefix[r + 1] = st->prefix[r] + st->count[r];
    double best = 0.0, nn = (double)n;
    for (size_t r = 0; r <= n; r++) {
        double b = r < n ? st->ys[r] : 1.0;
        size_t c;
        if (r < n)
            c = st->prefix[open ? st->lo[r] : st->hi[r]];
        else if (open) {
            size_t first_one = n;
            while (first_one > 0 && st->ys[first_one - 1] >= 1.0)
                first_one--;
            c = st->prefix[first_one];
        } else {
            c = st->prefix[n];
        }
        double d = open ? a * b - (double)c / nn : (double)c / nn - a * b;
        if (d > best)
            best = d;
    }
    return best;
}

static qmc_status star_2d(const double *x, size_t n, double *out)
{
    star2d st = {x, n, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    keyed *order_y = malloc(n * sizeof *order_y);
    keyed *order_x = malloc(n * sizeof *order_x);
    st.by_x = malloc(n * sizeof *st.by_x);
    st.rank_y = malloc(n * sizeof *st.rank_y);
    st.ys = malloc(n * sizeof *st.ys);
    st.lo = malloc(n * sizeof *st.lo);
    st.hi = malloc(n * sizeof *st.hi);
    st.count = calloc(n, sizeof *st.count);
    st.prefix = malloc((n + 1) * sizeof *st.prefix);
    qmc_status status = QMC_ERR_OUT_OF_MEMORY;
    if (!order_y || !order_x || !st.by_x || !st.rank_y || !st.ys || !st.lo || !st.hi ||
        !st.count || !st.prefix)
        goto done;
    for (size_t i = 0; i < n; i++) {
        order_x[i] = (keyed){x[2 * i], i};
        order_y[i] = (keyed){x[2 * i + 1], i};
    }
    qsort(order_x, n, sizeof *order_x, cmp_keyed);
    qsort(order_y, n, sizeof *order_y, cmp_keyed);
    for (size_t r = 0; r < n; r++) {
        st.by_x[r] = order_x[r].i;
        st.rank_y[order_y[r].i] = r;
        st.ys[r] = order_y[r].v;
    }
    for (size_t r = 0; r < n; r++)
        st.lo[r] = (r > 0 && st.ys[r - 1] == st.ys[r]) ? st.lo[r - 1] : r;
    for (size_t r = n; r-- > 0;)
        st.hi[r] = (r + 1 < n && st.ys[r + 1] == st.ys[r]) ? st.hi[r + 1]
                                                            : r + 1;
    double best = 0.0;
    size_t pos = 0;
    for (;;) {
        double a = pos < n ? x[2 * st.by_x[pos]] : 1.0;
        size_t end = pos;
        while (end < n && x[2 * st.by_x[end]] == a)
            end++;
        double d = sweep_b(&st, a, 1); /* points with x < a */
        if (d > best)
            best = d;
        for (size_t k = pos; k < end; k++)
            st.count[st.rank_y[st.by_x[k]]]++;
        d = sweep_b(&st, a, 0); /* points with x <= a */
        if (d > best)
            best = d;
        if (pos == n || (end == n && a == 1.0))
            break;
        pos = end;
    }
    *out = best;
    status = QMC_OK;
done:
    free(order_x);
    free(order_y);
    free(st.by_x);
    free(st.rank_y);
    free(st.ys);
    free(st.lo);
    free(st.hi);
    free(st.count);
    free(st.prefix);
    return status;
}

qmc_status qmc_discrepancy_star(const double *x, size_t n, unsigned dims,
                                double *out)
{
    if (!x || !out || n == 0 || dims == 0 || n > SIZE_MAX / 4)
        return QMC_ERR_INVALID_ARG;
    if (!points_valid(x, n, dims))
        return QMC_ERR_INVALID_ARG;
    if (dims == 1)
        return star_1d(x, n, out);
    if (dims == 2)
        return star_2d(x, n, out);
    return QMC_ERR_UNSUPPORTED;
}
