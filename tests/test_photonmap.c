/* Tests of the photonmap module: encodings, balancing, range and k-nearest
 * queries against brute force on hard point sets, estimates against
 * analytic fluxes, files, allocator hooks. */
#include <float.h>
#include <pthread.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "qmc_test.h"
#include "photonmap/pm_internal.h"
#include "qmcgi/photonmap.h"

/* ---- deterministic test randomness ---------------------------------- */

typedef struct rng {
    uint64_t s;
} rng;

static uint64_t rng_u64(rng *r)
{
    r->s += 0x9e3779b97f4a7c15ULL;
    return qmc__mix64(r->s);
}

static float rng_f(rng *r) /* [0, 1) */
{
    return (float)(rng_u64(r) >> 40) * (1.0f / 16777216.0f);
}

static double rng_d(rng *r)
{
    return (double)(rng_u64(r) >> 11) * (1.0 / 9007199254740992.0);
}

static const float UP[3] = {0.0f, 0.0f, -1.0f};
static const float ONE[3] = {1.0f, 1.0f, 1.0f};

static qmc_photonmap *new_map(qmc_photonmap_mode mode)
{
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.mode = mode;
    qmc_photonmap *m = NULL;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_OK);
    assert_non_null(m);
    return m;
}

/* ---- point sets ------------------------------------------------------ */

typedef enum { SET_UNIFORM, SET_CLUSTERED, SET_PLANAR, SET_COLLINEAR,
               SET_IDENTICAL, SET_SURFACE, SET_COUNT } set_kind;

static const char *set_name[SET_COUNT] = {"uniform", "clustered", "planar",
                                          "collinear", "identical",
                                          "surface"};

/* The surface set: a unit room and two blocks on its floor, as in
 * tests/bench/bench_photonmap.cpp; photons lie on their faces. */
static const float BLOCK_LO[2][3] = {{0.15f, 0.0f, 0.50f},
                                     {0.55f, 0.0f, 0.15f}};
static const float BLOCK_HI[2][3] = {{0.45f, 0.60f, 0.80f},
                                     {0.85f, 0.30f, 0.45f}};

/* A point on a face of the room (which = 0..5: axis which/2, at 0 or 1)
 * or, for which = 6..15, on one of the five visible faces of a block. */
static void surface_point(int which, float p[3], rng *r)
{
    if (which < 6) {
        int a = which / 2;
        p[a] = (float)(which % 2);
        p[(a + 1) % 3] = rng_f(r);
        p[(a + 2) % 3] = rng_f(r);
        return;
    }
    int b = (which - 6) / 5, f = (which - 6) % 5; /* f = 4: the top */
    int a = f == 4 ? 1 : f / 2 * 2; /* x or z sides, or the top (y) */
    for (int t = 0; t < 3; t++)
        p[t] = BLOCK_LO[b][t] + rng_f(r) * (BLOCK_HI[b][t] - BLOCK_LO[b][t]);
    p[a] = f == 4 || f % 2 ? BLOCK_HI[b][a] : BLOCK_LO[b][a];
}

static void make_points(set_kind kind, size_t n, float (*p)[3], rng *r)
{
    for (size_t i = 0; i < n; i++) {
        switch (kind) {
        case SET_UNIFORM:
            p[i][0] = rng_f(r);
            p[i][1] = rng_f(r);
            p[i][2] = rng_f(r);
            break;
        case SET_CLUSTERED: {
            /* photon-like: most points crowd a light at (0.5, 0.95, 0.5)
             * (radius ~ u^3), the rest lie on the floor y = 0 */
            if (rng_f(r) < 0.8f) {
                double u = rng_d(r), z = 2.0 * rng_d(r) - 1.0;
                double ph = 6.283185307179586 * rng_d(r);
                double s = sqrt(1.0 - z * z), rad = 0.4 * u * u * u;
                p[i][0] = (float)(0.5 + rad * s * cos(ph));
                p[i][1] = (float)(0.95 + rad * s * sin(ph));
                p[i][2] = (float)(0.5 + rad * z);
            } else {
                p[i][0] = rng_f(r);
                p[i][1] = 0.0f;
                p[i][2] = rng_f(r);
            }
            break;
        }
        case SET_PLANAR:
            p[i][0] = rng_f(r);
            p[i][1] = rng_f(r);
            p[i][2] = 0.25f;
            break;
        case SET_SURFACE: {
            /* a renderer's photons: on surfaces only, denser on the floor
             * under the light and on the blocks' tops */
            float u = rng_f(r);
            if (u < 0.3f) {
                double rad = 0.3 * sqrt(rng_d(r)), ph = 6.2831853 * rng_d(r);
                p[i][0] = (float)(0.5 + rad * cos(ph));
                p[i][1] = 0.0f;
                p[i][2] = (float)(0.5 + rad * sin(ph));
            } else {
                surface_point((int)(rng_u64(r) % 16), p[i], r);
            }
            break;
        }
        case SET_COLLINEAR: {
            float t = rng_f(r);
            p[i][0] = p[i][1] = p[i][2] = t;
            break;
        }
        default:
            p[i][0] = p[i][1] = p[i][2] = 0.3f;
            break;
        }
    }
}

/* Brute-force reference: points sorted by x, so a query scans only the
 * slab |x - cx| <= r and tests every point of it exactly. */
typedef struct brute {
    size_t n;
    float (*p)[3]; /* sorted by x */
    uint32_t *id;  /* original index of each sorted point */
} brute;

static const float (*cmp_pts)[3];

static int cmp_by_x(const void *a, const void *b)
{
    float x = cmp_pts[*(const uint32_t *)a][0];
    float y = cmp_pts[*(const uint32_t *)b][0];
    return (x > y) - (x < y);
}

static void brute_init(brute *b, const float (*p)[3], size_t n)
{
    b->n = n;
    b->p = malloc(n * sizeof *b->p);
    b->id = malloc(n * sizeof *b->id);
    for (size_t i = 0; i < n; i++)
        b->id[i] = (uint32_t)i;
    cmp_pts = p;
    qsort(b->id, n, sizeof *b->id, cmp_by_x);
    for (size_t i = 0; i < n; i++)
        memcpy(b->p[i], p[b->id[i]], sizeof b->p[i]);
}

static void brute_free(brute *b)
{
    free(b->p);
    free(b->id);
}

static float ref_dist2(const float c[3], const float p[3])
{
    float dx = c[0] - p[0], dy = c[1] - p[1], dz = c[2] - p[2];
    return dx * dx + dy * dy + dz * dz;
}

/* First sorted index with x >= v. */
static size_t brute_lower(const brute *b, float v)
{
    size_t lo = 0, hi = b->n;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (b->p[mid][0] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* Ids (original indices) of all points with dist2 <= r*r; returns count. */
static size_t brute_range(const brute *b, const float c[3], float r,
                          uint32_t *ids, float *d2s)
{
    float r2 = r * r;
    size_t cnt = 0;
    /* widen the slab by one ulp-ish margin: the slab is only a speed-up */
    float lo = c[0] - r * 1.001f - 1e-6f, hi = c[0] + r * 1.001f + 1e-6f;
    for (size_t i = brute_lower(b, lo); i < b->n && b->p[i][0] <= hi; i++) {
        float d2 = ref_dist2(c, b->p[i]);
        if (d2 <= r2) {
            if (ids)
                ids[cnt] = b->id[i];
            if (d2s)
                d2s[cnt] = d2;
            cnt++;
        }
    }
    return cnt;
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

static int cmp_f(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* ---- tree invariant check ------------------------------------------- */

/* Every node of the left subtree of i is <= its split coordinate and every
 * node of the right one >=, checked with propagated bounds per node. */
static void check_tree(const qmc_photonmap *m)
{
    size_t n = m->count;
    if (n == 0)
        return;
    float (*lo)[3] = malloc(n * sizeof *lo);
    float (*hi)[3] = malloc(n * sizeof *hi);
    for (int a = 0; a < 3; a++) {
        lo[0][a] = -INFINITY;
        hi[0][a] = INFINITY;
    }
    for (size_t i = 0; i < n; i++) {
        const qmc__pm_node *nd = &m->nodes[i];
        for (int a = 0; a < 3; a++) {
            assert_true(nd->pos[a] >= lo[i][a]);
            assert_true(nd->pos[a] <= hi[i][a]);
        }
        unsigned ax = nd->meta & QMC__PM_AXIS_MASK;
        assert_true(ax < 3);
        for (size_t c = 2 * i + 1; c <= 2 * i + 2 && c < n; c++) {
            memcpy(lo[c], lo[i], sizeof lo[c]);
            memcpy(hi[c], hi[i], sizeof hi[c]);
            if (c == 2 * i + 1)
                hi[c][ax] = nd->pos[ax];
            else
                lo[c][ax] = nd->pos[ax];
        }
    }
    free(lo);
    free(hi);
}

/* ---- range / knn against brute force -------------------------------- */

typedef struct collect {
    uint32_t *ids;
    float *d2;
    size_t n, cap;
    int overflow;
} collect;

static void collect_visit(const qmc_photon *p, float dist2, void *user)
{
    collect *c = user;
    if (c->n == c->cap) {
        c->overflow = 1;
        return;
    }
    c->ids[c->n] = p->flags;
    c->d2[c->n] = dist2;
    c->n++;
}

static void run_set(set_kind kind, size_t n, size_t nq)
{
    rng r = {1000 + (uint64_t)kind};
    float (*p)[3] = malloc(n * sizeof *p);
    make_points(kind, n, p, &r);
    /* full mode keeps 32 flag bits: the flags carry each point's id */
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_FULL);
    assert_int_equal(qmc_photonmap_reserve(m, n), QMC_OK);
    for (size_t i = 0; i < n; i++) {
        qmc_photon ph;
        memcpy(ph.pos, p[i], sizeof ph.pos);
        memcpy(ph.dir, UP, sizeof ph.dir);
        memcpy(ph.power, ONE, sizeof ph.power);
        ph.flags = (uint32_t)i;
        assert_int_equal(qmc_photonmap_store_photon(m, &ph), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    assert_int_equal(qmc_photonmap_count(m), n);
    check_tree(m);
    brute b;
    brute_init(&b, (const float (*)[3])p, n);

    /* radius scale: about 50 points per ball for the volume sets */
    float rbase = kind == SET_UNIFORM ? 0.05f
                  : kind == SET_PLANAR ? 0.015f
                  : kind == SET_COLLINEAR ? 0.0005f
                  : kind == SET_CLUSTERED ? 0.01f
                  : kind == SET_SURFACE   ? 0.03f : 0.01f;
    size_t cap = n + 16;
    uint32_t *ids = malloc(cap * sizeof *ids);
    float *d2s = malloc(cap * sizeof *d2s);
    collect col = {malloc(cap * sizeof(uint32_t)),
                   malloc(cap * sizeof(float)), 0, cap, 0};
    size_t kmax = 256;
    qmc_photon *kout = malloc((n + 16) * sizeof *kout);
    float *kd2 = malloc((n + 16) * sizeof *kd2);
    uint32_t *kidx = malloc((n + 16) * sizeof *kidx);
    size_t total_found = 0, zero_hits = 0;
    for (size_t q = 0; q < nq; q++) {
        float c[3];
        int at_point = rng_f(&r) < 0.5f;
        size_t pick = (size_t)(rng_u64(&r) % n);
        if (kind == SET_IDENTICAL && rng_f(&r) < 0.98f)
            at_point = 0; /* every hit there visits all n: keep it rare */
        if (at_point) {
            memcpy(c, p[pick], sizeof c);
            if (rng_f(&r) < 0.5f)
                for (int a = 0; a < 3; a++)
                    c[a] += (rng_f(&r) - 0.5f) * rbase * 0.2f;
        } else if (kind == SET_SURFACE) {
            surface_point((int)(rng_u64(&r) % 6), c, &r); /* on a wall */
        } else {
            for (int a = 0; a < 3; a++)
                c[a] = rng_f(&r) * 1.2f - 0.1f;
        }
        float rad = rng_f(&r) * 2.0f * rbase;
        if (q % 17 == 0)
            rad = 0.0f;
        /* range */
        col.n = 0;
        size_t cnt = 99;
        assert_int_equal(
            qmc_photonmap_range(m, c, rad, collect_visit, &col, &cnt),
            QMC_OK);
        assert_false(col.overflow);
        assert_int_equal(cnt, col.n);
        size_t bc = brute_range(&b, c, rad, ids, d2s);
        if (bc != cnt)
            fail_msg("%s query %zu: range found %zu, brute force %zu",
                     set_name[kind], q, cnt, bc);
        /* same photon set, each with its exact squared distance */
        for (size_t j = 0; j < cnt; j++)
            assert_true(col.d2[j] == ref_dist2(c, p[col.ids[j]]));
        qsort(col.ids, cnt, sizeof *col.ids, cmp_u32);
        qsort(ids, bc, sizeof *ids, cmp_u32);
        assert_memory_equal(col.ids, ids, cnt * sizeof *ids);
        size_t cnt2 = 0;
        assert_int_equal(qmc_photonmap_range(m, c, rad, NULL, NULL, &cnt2),
                         QMC_OK);
        assert_int_equal(cnt2, cnt);
        total_found += cnt;
        if (rad == 0.0f && at_point && cnt > 0)
            zero_hits++;

        /* k nearest within max_r */
        static const size_t ks[] = {1, 2, 7, 50, 200, 256, 257, 3};
        size_t k = ks[q % 8];
        if (q % 23 == 0)
            k = n + 5; /* k > count */
        if (k > kmax && kind == SET_IDENTICAL && q % 23 != 0)
            k = kmax;
        float max_r = q % 6 == 0   ? INFINITY
                      : q % 6 == 3 ? FLT_MAX
                                   : rad * 1.5f;
        size_t found = 0;
        if (k > n && kind == SET_IDENTICAL && !at_point)
            max_r = rad; /* bounded: keep the full scans rare */
        assert_int_equal(qmc_photonmap_knn(m, c, k, max_r, kout, kd2, &found),
                         QMC_OK);
        /* found = min(k, points within max_r) */
        size_t within = max_r >= FLT_MAX ? n : brute_range(&b, c, max_r,
                                                           NULL, NULL);
        assert_int_equal(found, within < k ? within : k);
        for (size_t j = 1; j < found; j++)
            assert_true(kd2[j - 1] <= kd2[j]);
        for (size_t j = 0; j < found; j++)
            assert_true(kd2[j] == ref_dist2(c, kout[j].pos));
        if (found > 0) {
            /* every point strictly closer than the k-th distance is among
             * the results, and the distance lists agree */
            float dk = kd2[found - 1];
            float rk = sqrtf(dk) * 1.0001f + 1e-7f;
            size_t bn = brute_range(&b, c, rk, ids, d2s);
            qsort(d2s, bn, sizeof *d2s, cmp_f);
            assert_true(bn >= found);
            for (size_t j = 0; j < found; j++)
                if (d2s[j] != kd2[j])
                    fail_msg("%s query %zu: knn distance %zu is %g, brute "
                             "force %g", set_name[kind], q, j, (double)kd2[j],
                             (double)d2s[j]);
            if (bn > found)
                assert_true(d2s[found] >= dk);
            /* the index variant agrees and points at the same photons */
            size_t f2 = 0;
            assert_int_equal(qmc_photonmap_knn_index(m, c, k, max_r, kidx,
                                                     kd2, &f2),
                             QMC_OK);
            assert_int_equal(f2, found);
            for (size_t j = 0; j < found; j++) {
                qmc_photon g;
                assert_int_equal(qmc_photonmap_get(m, kidx[j], &g), QMC_OK);
                assert_true(kd2[j] == ref_dist2(c, g.pos));
                assert_true(d2s[j] == kd2[j]);
            }
        }
    }
    /* the queries were not vacuous */
    assert_true(total_found > nq);
    if (kind != SET_IDENTICAL)
        assert_true(zero_hits > 0);
    free(kout);
    free(kd2);
    free(kidx);
    free(col.ids);
    free(col.d2);
    free(ids);
    free(d2s);
    brute_free(&b);
    qmc_photonmap_destroy(m);
    free(p);
}

static void range_knn_uniform(void **state)
{
    (void)state;
    run_set(SET_UNIFORM, 100000, 10000);
}

static void range_knn_clustered(void **state)
{
    (void)state;
    run_set(SET_CLUSTERED, 100000, 10000);
}

static void range_knn_planar(void **state)
{
    (void)state;
    run_set(SET_PLANAR, 100000, 10000);
}

static void range_knn_collinear(void **state)
{
    (void)state;
    run_set(SET_COLLINEAR, 100000, 10000);
}

static void range_knn_surface(void **state)
{
    (void)state;
    run_set(SET_SURFACE, 100000, 10000);
}

static void range_knn_identical(void **state)
{
    (void)state;
    run_set(SET_IDENTICAL, 100000, 10000);
}

/* Small maps of every size 0..70 (all tree shapes near the top), with
 * all queries compared. */
static void every_small_size(void **state)
{
    (void)state;
    rng r = {77};
    for (size_t n = 0; n <= 70; n++) {
        float (*p)[3] = malloc((n + 1) * sizeof *p);
        make_points(n % 2 ? SET_UNIFORM : SET_PLANAR, n, p, &r);
        qmc_photonmap *m = new_map(QMC_PHOTONMAP_FULL);
        for (size_t i = 0; i < n; i++) {
            qmc_photon ph = {{p[i][0], p[i][1], p[i][2]}, {0, 0, -1},
                             {1, 1, 1}, (uint32_t)i};
            assert_int_equal(qmc_photonmap_store_photon(m, &ph), QMC_OK);
        }
        assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
        check_tree(m);
        for (int q = 0; q < 50; q++) {
            float c[3] = {rng_f(&r), rng_f(&r), rng_f(&r)};
            float rad = rng_f(&r) * 0.6f;
            size_t cnt = 0, want = 0;
            assert_int_equal(qmc_photonmap_range(m, c, rad, NULL, NULL, &cnt),
                             QMC_OK);
            for (size_t i = 0; i < n; i++)
                want += ref_dist2(c, p[i]) <= rad * rad;
            assert_int_equal(cnt, want);
            qmc_photon out[80];
            float d2[80], all[80];
            size_t k = (size_t)q % 9 + 1, found = 0;
            assert_int_equal(
                qmc_photonmap_knn(m, c, k, FLT_MAX, out, d2, &found), QMC_OK);
            for (size_t i = 0; i < n; i++)
                all[i] = ref_dist2(c, p[i]);
            qsort(all, n, sizeof *all, cmp_f);
            assert_int_equal(found, k < n ? k : n);
            for (size_t j = 0; j < found; j++)
                assert_true(d2[j] == all[j]);
        }
        qmc_photonmap_destroy(m);
        free(p);
    }
}

/* ---- hard cases ------------------------------------------------------ */

static void count_visit(const qmc_photon *p, float d2, void *user)
{
    (void)p;
    (void)d2;
    (*(size_t *)user)++;
}

static void empty_and_one(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    const float c[3] = {0, 0, 0};
    size_t cnt = 7, found = 7, visits = 0;
    qmc_photon out[4];
    float d2[4];
    /* empty: a valid, empty tree */
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    assert_true(qmc_photonmap_is_balanced(m));
    assert_int_equal(qmc_photonmap_range(m, c, 1.0f, count_visit, &visits,
                                         &cnt), QMC_OK);
    assert_int_equal(cnt, 0);
    assert_int_equal(visits, 0);
    assert_int_equal(qmc_photonmap_knn(m, c, 4, FLT_MAX, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 0);
    float lo[3], hi[3];
    assert_int_equal(qmc_photonmap_bounds(m, lo, hi), QMC_ERR_STATE);
    /* one photon */
    const float pos[3] = {1, 2, 3}, pw[3] = {0.5f, 0.25f, 0.125f};
    assert_int_equal(qmc_photonmap_store(m, pos, UP, pw), QMC_OK);
    assert_false(qmc_photonmap_is_balanced(m));
    assert_int_equal(qmc_photonmap_range(m, c, 10.0f, NULL, NULL, &cnt),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_photonmap_knn(m, c, 1, 10.0f, out, d2, &found),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    assert_int_equal(qmc_photonmap_range(m, pos, 0.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 1); /* radius 0 finds the photon at the centre */
    assert_int_equal(qmc_photonmap_range(m, c, 3.7416f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 0); /* |pos| = 3.74166 */
    assert_int_equal(qmc_photonmap_range(m, c, 3.7417f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 1);
    assert_int_equal(qmc_photonmap_knn(m, c, 4, FLT_MAX, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 1); /* k > count */
    assert_true(d2[0] == 14.0f);
    assert_true(out[0].pos[0] == 1.0f && out[0].pos[2] == 3.0f);
    /* powers of two survive RGBE exactly, axis directions the octahedron */
    assert_true(out[0].power[0] == 0.5f && out[0].power[1] == 0.25f &&
                out[0].power[2] == 0.125f);
    assert_true(out[0].dir[0] == 0.0f && out[0].dir[1] == 0.0f &&
                out[0].dir[2] == -1.0f);
    assert_int_equal(qmc_photonmap_knn(m, c, 4, 1.0f, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 0);
    assert_int_equal(qmc_photonmap_knn(m, c, 0, 1.0f, NULL, NULL, &found),
                     QMC_OK);
    assert_int_equal(found, 0);
    assert_int_equal(qmc_photonmap_bounds(m, lo, hi), QMC_OK);
    assert_true(lo[1] == 2.0f && hi[1] == 2.0f);
    qmc_photonmap_destroy(m);
}

static void invalid_arguments(void **state)
{
    (void)state;
    qmc_photonmap *m = NULL;
    assert_int_equal(qmc_photonmap_create(NULL, NULL), QMC_ERR_INVALID_ARG);
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.mode = (qmc_photonmap_mode)7;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_ERR_INVALID_ARG);
    assert_null(m);
    qmc_photonmap_options_default(&o);
    o.struct_size = sizeof o + 8;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_ERR_INVALID_ARG);
    qmc_photonmap_options_default(&o);
    o.initial_capacity = (size_t)UINT32_MAX + 1;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_ERR_RANGE);
    assert_null(m);
    qmc_photonmap_destroy(NULL);

    m = new_map(QMC_PHOTONMAP_COMPACT);
    const float ok[3] = {0.5f, 0.5f, 0.5f};
    float bad[3] = {0.5f, NAN, 0.5f};
    float inf[3] = {0.5f, 0.5f, INFINITY};
    float zero[3] = {0, 0, 0}, neg[3] = {1, -0.5f, 1};
    assert_int_equal(qmc_photonmap_store(m, bad, UP, ONE), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, inf, UP, ONE), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, ok, bad, ONE), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, ok, zero, ONE),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, ok, UP, neg), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, ok, UP, inf), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(m, NULL, UP, ONE),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_store(NULL, ok, UP, ONE),
                     QMC_ERR_INVALID_ARG);
    const float huge[3] = {3e38f, 1.0f, 0.0f};
    assert_int_equal(qmc_photonmap_store(m, ok, UP, huge), QMC_ERR_RANGE);
    qmc_photon fl = {{0, 0, 0}, {0, 0, 1}, {1, 1, 1}, 0x100u};
    assert_int_equal(qmc_photonmap_store_photon(m, &fl), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_count(m), 0);
    assert_int_equal(qmc_photonmap_store(m, ok, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    size_t cnt = 5;
    assert_int_equal(qmc_photonmap_range(m, bad, 1.0f, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(cnt, 0);
    assert_int_equal(qmc_photonmap_range(m, inf, 1.0f, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_range(m, ok, NAN, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_range(m, ok, -INFINITY, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_range(m, ok, -1.0f, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_range(NULL, ok, 1.0f, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_range(m, NULL, 1.0f, NULL, NULL, &cnt),
                     QMC_ERR_INVALID_ARG);
    qmc_photon out[2];
    float d2[2];
    uint32_t idx[2];
    size_t f = 3;
    assert_int_equal(qmc_photonmap_knn(m, ok, 2, NAN, out, d2, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(f, 0);
    assert_int_equal(qmc_photonmap_knn(m, ok, 2, -INFINITY, out, d2, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_knn_index(m, ok, 2, NAN, idx, d2, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_knn(m, bad, 2, 1.0f, out, d2, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_knn(m, ok, 2, 1.0f, NULL, d2, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_knn_index(m, ok, 2, 1.0f, idx, NULL, &f),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_knn_index(m, ok, 2, -1.0f, idx, d2, &f),
                     QMC_ERR_INVALID_ARG);
    qmc_photon g;
    assert_int_equal(qmc_photonmap_get(m, 1, &g), QMC_ERR_RANGE);
    assert_int_equal(qmc_photonmap_get(m, 0, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_balance(NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_reserve(m, (size_t)UINT32_MAX + 1),
                     QMC_ERR_RANGE);
    qmc_photonmap_destroy(m);
}

/* Storing after balancing: queries are refused until the next balance,
 * which rebuilds over old and new photons. */
static void store_after_balance_rebuilds(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_FULL);
    rng r = {5};
    for (int i = 0; i < 1000; i++) {
        float p[3] = {rng_f(&r), rng_f(&r), rng_f(&r)};
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    const float c[3] = {0.5f, 0.5f, 0.5f};
    size_t before = 0, after = 0;
    assert_int_equal(qmc_photonmap_range(m, c, 0.2f, NULL, NULL, &before),
                     QMC_OK);
    for (int i = 0; i < 10; i++)
        assert_int_equal(qmc_photonmap_store(m, c, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_range(m, c, 0.2f, NULL, NULL, &after),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    check_tree(m);
    assert_int_equal(qmc_photonmap_range(m, c, 0.2f, NULL, NULL, &after),
                     QMC_OK);
    assert_int_equal(after, before + 10);
    assert_int_equal(qmc_photonmap_count(m), 1010);
    qmc_photonmap_destroy(m);
}

/* 10^6 photons at one point: selection must not go quadratic on equal
 * keys and the build must not recurse (a quadratic build would run for
 * hours and hit the test timeout). Then 10^6 photons on two points. */
static void million_at_one_point(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    const size_t n = 1000000;
    const float p[3] = {0.25f, -3.0f, 7.5f}, q[3] = {0.25f, -3.0f, 8.5f};
    assert_int_equal(qmc_photonmap_reserve(m, n), QMC_OK);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    check_tree(m);
    size_t cnt = 0;
    assert_int_equal(qmc_photonmap_range(m, p, 0.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, n);
    assert_int_equal(qmc_photonmap_range(m, q, 0.5f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 0);
    qmc_photon out[16];
    float d2[16];
    size_t found = 0;
    assert_int_equal(qmc_photonmap_knn(m, q, 16, FLT_MAX, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 16);
    for (int j = 0; j < 16; j++)
        assert_true(d2[j] == 1.0f);
    /* two points, alternating */
    for (size_t i = 0; i < n; i++)
        assert_int_equal(qmc_photonmap_store(m, q, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    check_tree(m);
    assert_int_equal(qmc_photonmap_range(m, q, 0.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, n);
    assert_int_equal(qmc_photonmap_range(m, q, 1.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 2 * n);
    qmc_photonmap_destroy(m);
}

/* Far-apart coordinates: squared distances overflow float to +Inf, the
 * queries still agree with the closed-ball definition. */
static void huge_coordinates(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_FULL);
    const float a[3] = {-3e38f, 0, 0}, b[3] = {3e38f, 0, 0},
                c[3] = {1e-30f, 0, 0};
    assert_int_equal(qmc_photonmap_store(m, a, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_store(m, b, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_store(m, c, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    const float o[3] = {0, 0, 0};
    size_t cnt = 0;
    assert_int_equal(qmc_photonmap_range(m, o, 1.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 1);
    assert_int_equal(qmc_photonmap_range(m, o, FLT_MAX, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 3); /* r*r = Inf >= every dist2 */
    assert_int_equal(qmc_photonmap_range(m, o, INFINITY, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 3);
    qmc_photon out[3];
    float d2[3];
    size_t found = 0;
    assert_int_equal(qmc_photonmap_knn(m, o, 3, FLT_MAX, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 3);
    assert_true(out[0].pos[0] == 1e-30f);
    assert_true(isinf(d2[1]) && isinf(d2[2]));
    assert_int_equal(qmc_photonmap_knn(m, o, 3, INFINITY, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 3);
    assert_true(out[0].pos[0] == 1e-30f);
    qmc_photonmap_destroy(m);
}

/* INFINITY is "unbounded" for every query, as for qmc_ray.tfar; FLT_MAX
 * (the old spelling) gives the same answers, bit for bit; NaN and
 * negative radii stay errors. Queries inside and far outside the points,
 * against a full sort. */
static void unbounded_queries(void **state)
{
    (void)state;
    enum { N = 3000, Q = 120 };
    rng r = {4242};
    float (*p)[3] = malloc(N * sizeof *p);
    make_points(SET_CLUSTERED, N, p, &r);
    float *all = malloc(N * sizeof *all);
    qmc_photon *o1 = malloc((N + 3) * sizeof *o1),
               *o2 = malloc((N + 3) * sizeof *o2);
    float *d1 = malloc((N + 3) * sizeof *d1), *d2 = malloc((N + 3) * sizeof *d2);
    uint32_t *i1 = malloc((N + 3) * sizeof *i1),
             *i2 = malloc((N + 3) * sizeof *i2);
    for (int md = 0; md < 2; md++) {
        qmc_photonmap *m = new_map((qmc_photonmap_mode)md);
        for (size_t i = 0; i < N; i++)
            assert_int_equal(qmc_photonmap_store(m, p[i], UP, ONE), QMC_OK);
        assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
        for (int q = 0; q < Q; q++) {
            float c[3];
            float far = q % 4 == 0 ? 1e6f : 1.0f; /* every cell far away */
            for (int a = 0; a < 3; a++)
                c[a] = (rng_f(&r) * 1.2f - 0.1f) * far;
            size_t cnt = 0;
            assert_int_equal(
                qmc_photonmap_range(m, c, INFINITY, NULL, NULL, &cnt), QMC_OK);
            assert_int_equal(cnt, N);
            for (size_t i = 0; i < N; i++)
                all[i] = ref_dist2(c, p[i]);
            qsort(all, N, sizeof *all, cmp_f);
            static const size_t ks[] = {1, 7, 50, N + 3};
            size_t k = ks[q % 4], f1 = 0, f2 = 0;
            assert_int_equal(qmc_photonmap_knn(m, c, k, INFINITY, o1, d1, &f1),
                             QMC_OK);
            assert_int_equal(qmc_photonmap_knn(m, c, k, FLT_MAX, o2, d2, &f2),
                             QMC_OK);
            assert_int_equal(f1, k < N ? k : N);
            assert_int_equal(f2, f1);
            for (size_t j = 0; j < f1; j++) {
                assert_true(d1[j] == all[j]);
                assert_true(d2[j] == d1[j]);
                assert_memory_equal(o1[j].pos, o2[j].pos, sizeof o1[j].pos);
            }
            assert_int_equal(
                qmc_photonmap_knn_index(m, c, k, INFINITY, i1, d1, &f1),
                QMC_OK);
            assert_int_equal(
                qmc_photonmap_knn_index(m, c, k, FLT_MAX, i2, d2, &f2),
                QMC_OK);
            assert_int_equal(f1, f2);
            assert_memory_equal(i1, i2, f1 * sizeof *i1);
            for (size_t j = 0; j < f1; j++)
                assert_true(d1[j] == all[j]);
        }
        /* still errors */
        const float c[3] = {0.5f, 0.5f, 0.5f};
        size_t f = 9;
        assert_int_equal(qmc_photonmap_knn(m, c, 3, NAN, o1, d1, &f),
                         QMC_ERR_INVALID_ARG);
        assert_int_equal(qmc_photonmap_knn(m, c, 3, -INFINITY, o1, d1, &f),
                         QMC_ERR_INVALID_ARG);
        assert_int_equal(qmc_photonmap_knn_index(m, c, 3, -1e-30f, i1, d1, &f),
                         QMC_ERR_INVALID_ARG);
        assert_int_equal(f, 0);
        assert_int_equal(qmc_photonmap_range(m, c, -INFINITY, NULL, NULL, &f),
                         QMC_ERR_INVALID_ARG);
        /* estimates: with k > 0 the radius may be unbounded, and gives the
         * FLT_MAX answer; with k = 0 it is the ball and must be finite */
        const float x[3] = {0.5f, 0.0f, 0.5f}, ny[3] = {0.0f, 0.0f, 1.0f};
        qmc_photon_estimate_options eo;
        qmc_photon_estimate_options_default(&eo);
        eo.k = 40;
        eo.scratch = o1;
        eo.scratch_dist2 = d1;
        double e1[3], e2[3];
        size_t u1 = 0, u2 = 0;
        eo.radius = INFINITY;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e1, &u1),
                         QMC_OK);
        eo.radius = FLT_MAX;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e2, &u2),
                         QMC_OK);
        assert_true(u1 == u2 && u1 > 0);
        assert_true(e1[0] == e2[0] && e1[1] == e2[1] && e1[2] == e2[2]);
        assert_true(e1[0] > 0.0);
        /* fewer than k photons in an unbounded ball: their power spread
         * over an infinite disc */
        eo.k = N + 3;
        eo.radius = INFINITY;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e1, &u1),
                         QMC_OK);
        assert_int_equal(u1, N);
        assert_true(e1[0] == 0.0 && e1[1] == 0.0 && e1[2] == 0.0);
        eo.k = 40;
        eo.radius = NAN;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e1, NULL),
                         QMC_ERR_INVALID_ARG);
        eo.radius = -INFINITY;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e1, NULL),
                         QMC_ERR_INVALID_ARG);
        eo.k = 0;
        eo.radius = INFINITY;
        assert_int_equal(qmc_photonmap_irradiance(m, x, ny, &eo, e1, NULL),
                         QMC_ERR_INVALID_ARG);
        qmc_photonmap_destroy(m);
    }
    free(p);
    free(all);
    free(o1);
    free(o2);
    free(d1);
    free(d2);
    free(i1);
    free(i2);
}

/* The queries decode their photons in batches (four at a time with SSE2);
 * qmc_photonmap_get decodes one by one. Both must give the same bits, for
 * directions all over the sphere (the axes and the faces' centres
 * included) and powers from 0 over the subnormal scales up to 1e30. */
typedef struct decoded_set {
    qmc_photon *ref; /* by position x = stored index */
    size_t n, seen, bad;
} decoded_set;

static void check_decoded(const qmc_photon *p, float dist2, void *user)
{
    (void)dist2;
    decoded_set *d = user;
    size_t i = (size_t)p->pos[0];
    d->seen++;
    d->bad += i >= d->n || memcmp(p, &d->ref[i], sizeof *p) != 0;
}

static void batch_decode_is_exact(void **state)
{
    (void)state;
    enum { N = 4099 };
    rng r = {99};
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    for (size_t i = 0; i < N; i++) {
        qmc_photon ph;
        ph.pos[0] = (float)i;
        ph.pos[1] = rng_f(&r);
        ph.pos[2] = 0.0f;
        if (i < 14) {
            /* the six axes and eight face centres */
            memset(ph.dir, 0, sizeof ph.dir);
            if (i < 6)
                ph.dir[i / 2] = i % 2 ? -1.0f : 1.0f;
            else
                for (int a = 0; a < 3; a++)
                    ph.dir[a] = (i - 6) >> a & 1 ? -1.0f : 1.0f;
        } else {
            do {
                for (int a = 0; a < 3; a++)
                    ph.dir[a] = rng_f(&r) * 2.0f - 1.0f;
            } while (ph.dir[0] == 0.0f && ph.dir[1] == 0.0f &&
                     ph.dir[2] == 0.0f);
        }
        /* decades from 1e-44 to 1e30, some zero; runs of tiny ones so
         * that whole groups of four meet the one-by-one path */
        double e = i % 97 < 8 ? -44.0 + rng_d(&r) * 8.0
                              : -40.0 + rng_d(&r) * 70.0;
        for (int c = 0; c < 3; c++)
            ph.power[c] = i % 31 == 0 ? 0.0f
                                      : (float)(pow(10.0, e) * rng_d(&r));
        ph.flags = (uint32_t)(i & 0xff);
        assert_int_equal(qmc_photonmap_store_photon(m, &ph), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    decoded_set d = {calloc(N, sizeof(qmc_photon)), N, 0, 0};
    size_t subnormal_scale = 0;
    for (size_t j = 0; j < N; j++) {
        qmc_photon g;
        assert_int_equal(qmc_photonmap_get(m, j, &g), QMC_OK);
        d.ref[(size_t)g.pos[0]] = g;
        uint32_t E = m->rgbe[j] >> 24;
        subnormal_scale += E > 0 && E < 10;
    }
    assert_true(subnormal_scale > 100); /* the one-by-one path was taken */
    size_t cnt = 0;
    const float c[3] = {2000.0f, 0.5f, 0.0f};
    assert_int_equal(
        qmc_photonmap_range(m, c, INFINITY, check_decoded, &d, &cnt), QMC_OK);
    assert_int_equal(d.seen, N);
    assert_int_equal(d.bad, 0);
    /* and the k-nearest search's decode, for k = N and a k not a multiple
     * of four */
    qmc_photon *out = malloc(N * sizeof *out);
    float *d2 = malloc(N * sizeof *d2);
    static const size_t ks[] = {N, 203, 3};
    for (int t = 0; t < 3; t++) {
        size_t found = 0;
        assert_int_equal(
            qmc_photonmap_knn(m, c, ks[t], INFINITY, out, d2, &found),
            QMC_OK);
        assert_int_equal(found, ks[t]);
        d.seen = d.bad = 0;
        for (size_t j = 0; j < found; j++)
            check_decoded(&out[j], d2[j], &d);
        assert_int_equal(d.bad, 0);
    }
    free(out);
    free(d2);
    free(d.ref);
    qmc_photonmap_destroy(m);
}

/* ---- encodings ------------------------------------------------------- */

/* Bound of the 11 + 11 bit octahedral code with round-to-nearest: a code
 * cell is h = 1/1023 wide in each octahedral coordinate, so rounding moves
 * a point of the octahedron by (dx, dy, -(+-dx +-dy)) with |dx|, |dy| <=
 * h/2, at most sqrt(1.5) h long; the octahedron is at least 1/sqrt(3) from
 * the origin, so the angle is at most sqrt(3) sqrt(1.5) h = sqrt(4.5) h
 * (2.0736e-3 rad). A small margin covers float rounding (1e-6 rad). */
#define OCT_BOUND_DEG ((sqrt(4.5) / 1023.0 + 1e-6) * 180.0 / 3.14159265358979)

/* Angle in degrees between a (any length) and b. */
static double angle_deg(const float a[3], const float b[3])
{
    double dot = 0.0, na = 0.0, nb = 0.0;
    for (int c = 0; c < 3; c++) {
        dot += (double)a[c] * b[c];
        na += (double)a[c] * a[c];
        nb += (double)b[c] * b[c];
    }
    double cs = dot / sqrt(na * nb);
    return acos(cs > 1.0 ? 1.0 : cs < -1.0 ? -1.0 : cs) * 180.0 /
           3.14159265358979;
}

static void compact_encoding_errors(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    rng r = {31};
    const size_t n = 20000;
    qmc_photon *in = malloc(n * sizeof *in);
    for (size_t i = 0; i < n; i++) {
        qmc_photon *p = &in[i];
        p->pos[0] = rng_f(&r);
        p->pos[1] = rng_f(&r);
        p->pos[2] = (float)i; /* unique: find it again after balancing */
        /* directions: uniform on the sphere, some axis-aligned or
         * grazing */
        double z = 2.0 * rng_d(&r) - 1.0, ph = 6.283185307179586 * rng_d(&r);
        if (i % 50 == 0)
            z = 0.0;
        double s = sqrt(1.0 - z * z);
        p->dir[0] = (float)(s * cos(ph) * 3.0); /* not normalised */
        p->dir[1] = (float)(s * sin(ph) * 3.0);
        p->dir[2] = (float)(z * 3.0);
        /* powers across 40 decades, sometimes a zero or tiny channel */
        double scale = pow(10.0, -20.0 + 40.0 * rng_d(&r));
        for (int c = 0; c < 3; c++)
            p->power[c] = (float)(scale * rng_d(&r));
        if (i % 7 == 0)
            p->power[i % 3] = 0.0f;
        p->flags = (uint32_t)(i & 0xff);
        assert_int_equal(qmc_photonmap_store_photon(m, p), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_photon_bytes(m), n * 20);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    double max_ang = 0.0, max_rel = 0.0;
    size_t bad_pos = 0, bad_flags = 0, bad_len = 0, bad_zero = 0;
    for (size_t j = 0; j < n; j++) {
        qmc_photon g;
        assert_int_equal(qmc_photonmap_get(m, j, &g), QMC_OK);
        size_t i = (size_t)g.pos[2];
        const qmc_photon *p = &in[i];
        bad_pos += !(g.pos[0] == p->pos[0] && g.pos[1] == p->pos[1]);
        bad_flags += g.flags != p->flags;
        double gl = sqrt((double)g.dir[0] * g.dir[0] +
                         (double)g.dir[1] * g.dir[1] +
                         (double)g.dir[2] * g.dir[2]);
        bad_len += !(fabs(gl - 1.0) < 1e-6);
        double ang = angle_deg(p->dir, g.dir);
        if (ang > max_ang)
            max_ang = ang;
        double mx = fmax(p->power[0], fmax(p->power[1], p->power[2]));
        for (int c = 0; c < 3; c++) {
            double e = fabs((double)g.power[c] - p->power[c]) / mx;
            if (e > max_rel)
                max_rel = e;
            bad_zero += p->power[c] == 0.0f && g.power[c] != 0.0f;
        }
    }
    size_t bytes = qmc_photonmap_photon_bytes(m);
    free(in);
    qmc_photonmap_destroy(m);
    print_message("compact: max power error %.3g of the largest channel, "
                  "max angle %.4g deg (bound %.4g)\n",
                  max_rel, max_ang, OCT_BOUND_DEG);
    assert_int_equal(bytes, n * 20);
    assert_int_equal(bad_pos, 0);
    assert_int_equal(bad_flags, 0);
    assert_int_equal(bad_len, 0);
    assert_int_equal(bad_zero, 0);
    /* the bounds derived in photonmap.h and docs/photonmap.md: RGBE rounds
     * each channel to half a step of 2^(e-8) with 2^(e-1) <= largest */
    assert_true(max_rel <= 1.0 / 256.0);
    assert_true(max_ang <= OCT_BOUND_DEG);
    /* and they are not loose: both are nearly reached */
    assert_true(max_rel > 1.0 / 512.0);
    assert_true(max_ang > 0.75 * OCT_BOUND_DEG);
}

/* The octahedral code alone, over 10^6 directions uniform on the sphere
 * plus the worst place: the centres of the eight faces, offset by half a
 * cell. The error must stay below the derived bound and reach it within
 * a few percent (a coarser or biased quantiser would exceed it, a finer
 * one would leave the bound loose). */
static void octahedral_bound(void **state)
{
    (void)state;
    rng r = {4242};
    double max_ang = 0.0, sum = 0.0;
    const size_t n = 1000000;
    for (size_t i = 0; i < n; i++) {
        double z = 2.0 * rng_d(&r) - 1.0, ph = 6.283185307179586 * rng_d(&r);
        double s = sqrt(1.0 - z * z);
        float v[3] = {(float)(s * cos(ph)), (float)(s * sin(ph)), (float)z};
        float w[3];
        qmc__oct_decode(qmc__oct_encode(v), w);
        double a = angle_deg(v, w);
        sum += a;
        max_ang = a > max_ang ? a : max_ang;
    }
    double face_max = 0.0;
    const double h = 1.0 / 1023.0;
    for (int f = 0; f < 8; f++) {
        double sx = f & 1 ? -1.0 : 1.0, sy = f & 2 ? -1.0 : 1.0,
               sz = f & 4 ? -1.0 : 1.0;
        for (int t = 0; t < 4096; t++) {
            /* a point of the face x+y+z = 1 near its centre, in the middle
             * between quantisation levels of both octahedral coordinates */
            double jx = (double)(t % 64 - 32), jy = (double)(t / 64 - 32);
            double x = (floor(1023.0 / 3.0) + jx + 0.5 - 1e-4) * h;
            double y = (floor(1023.0 / 3.0) + jy + 0.5 - 1e-4) * h;
            double zz = 1.0 - x - y;
            float v[3] = {(float)(sx * x), (float)(sy * y), (float)(sz * zz)};
            float w[3];
            qmc__oct_decode(qmc__oct_encode(v), w);
            double a = angle_deg(v, w);
            face_max = a > face_max ? a : face_max;
        }
    }
    print_message("octahedral: mean %.4g deg, max %.4g deg uniform, %.4g deg "
                  "at the face centres (bound %.4g)\n",
                  sum / (double)n, max_ang, face_max, OCT_BOUND_DEG);
    assert_true(max_ang <= OCT_BOUND_DEG);
    assert_true(face_max <= OCT_BOUND_DEG);
    assert_true(face_max > 0.97 * OCT_BOUND_DEG);
    assert_true(max_ang > 0.75 * OCT_BOUND_DEG);
}

static void full_mode_is_exact(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_FULL);
    qmc_photon p = {{1, 2, 3}, {0.3f, -0.2f, 0.1f}, {1e-30f, 3.3f, 1e30f},
                    0xdeadbeefu};
    assert_int_equal(qmc_photonmap_store_photon(m, &p), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    qmc_photon g;
    assert_int_equal(qmc_photonmap_get(m, 0, &g), QMC_OK);
    assert_memory_equal(&g, &p, sizeof p);
    assert_int_equal(qmc_photonmap_photon_bytes(m), 44);
    assert_int_equal(qmc_photonmap_get_mode(m), QMC_PHOTONMAP_FULL);
    qmc_photonmap_destroy(m);
}


/* ---- density estimates ----------------------------------------------- */

/* The test's own kernels (w at s = (d/r)^2), independent of the library. */
static double ref_kernel(qmc_photon_kernel k, double cone_k, double s)
{
    switch (k) {
    case QMC_KERNEL_CONE:
        return 1.0 - sqrt(s) / cone_k;
    case QMC_KERNEL_EPANECHNIKOV:
        return 2.0 * (1.0 - s);
    case QMC_KERNEL_GAUSSIAN:
        return 1.0 - (1.0 - exp(-1.953 * s / 2.0)) / (1.0 - exp(-1.953));
    default:
        return 1.0;
    }
}

/* int_0^1 w(t)^e 2t dt by the midpoint rule (e = 1: c_K, e = 2: second
 * moment), over the unit disc. */
static double ref_kernel_moment(qmc_photon_kernel k, double cone_k, int e)
{
    const int steps = 200000;
    double sum = 0.0;
    for (int i = 0; i < steps; i++) {
        double t = (i + 0.5) / steps;
        double w = ref_kernel(k, cone_k, t * t);
        sum += (e == 1 ? w : w * w) * 2.0 * t / steps;
    }
    return sum;
}

typedef struct est_scene {
    qmc_photonmap *m;
    size_t good;    /* photons that lit the plane from the front */
    float (*pos)[3];
    float (*dir)[3];
    uint32_t *flags;
    size_t n;
} est_scene;

/* 2^20 photons of power Phi / 2^20 uniform on the unit square z = 0,
 * arriving from above (odd ones flagged caustic), plus 2^18 arriving from
 * below and 2^18 above and below the plane (z = +-0.02): a uniform flux
 * density Phi = (1, 2, 0.5) on the square's top side. Powers are powers of
 * two, which RGBE keeps exactly. half_slanted: every second good photon
 * arrives at 60 degrees from the normal. */
static void est_scene_make(est_scene *e, qmc_photonmap_mode mode,
                           int half_slanted)
{
    const size_t good = (size_t)1 << 20, noise = (size_t)1 << 18;
    e->n = good + 2 * noise;
    e->good = good;
    e->m = new_map(mode);
    e->pos = malloc(e->n * sizeof *e->pos);
    e->dir = malloc(e->n * sizeof *e->dir);
    e->flags = malloc(e->n * sizeof *e->flags);
    assert_int_equal(qmc_photonmap_reserve(e->m, e->n), QMC_OK);
    rng r = {2024};
    const float pw[3] = {1.0f / 1048576.0f, 2.0f / 1048576.0f,
                         0.5f / 1048576.0f};
    for (size_t i = 0; i < e->n; i++) {
        qmc_photon p;
        p.pos[0] = rng_f(&r);
        p.pos[1] = rng_f(&r);
        p.pos[2] = 0.0f;
        p.dir[0] = 0.0f;
        p.dir[1] = 0.0f;
        p.dir[2] = -1.0f;
        p.flags = (uint32_t)(i & 1u);
        if (i < good) {
            if (half_slanted && (i & 2u)) {
                p.dir[1] = 0.8660254f; /* sin 60 */
                p.dir[2] = -0.5f;
            }
        } else if (i < good + noise) {
            p.dir[2] = 1.0f; /* from below: the back side */
        } else {
            p.pos[2] = (i & 2u) ? 0.02f : -0.02f; /* off the plane */
        }
        memcpy(p.power, pw, sizeof p.power);
        memcpy(e->pos[i], p.pos, sizeof p.pos);
        memcpy(e->dir[i], p.dir, sizeof p.dir);
        e->flags[i] = p.flags;
        assert_int_equal(qmc_photonmap_store_photon(e->m, &p), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_balance(e->m), QMC_OK);
}

static void est_scene_free(est_scene *e)
{
    qmc_photonmap_destroy(e->m);
    free(e->pos);
    free(e->dir);
    free(e->flags);
}

static const float NZ[3] = {0.0f, 0.0f, 1.0f};
static const double PHI[3] = {1.0, 2.0, 0.5};

/* Brute-force estimate with the test's own filter and kernel: the sum of
 * w * f * power (f = wi_z / pi when cosine is set, else 1) over the
 * photons that pass, divided by c_K pi r^2. */
static double brute_estimate(const est_scene *e, const float x[3], double r,
                             qmc_photon_kernel k, double cone_k, double tol,
                             uint32_t mask, uint32_t value, int cosine,
                             size_t *used)
{
    double sum = 0.0;
    size_t u = 0;
    for (size_t i = 0; i < e->n; i++) {
        double d2 = ref_dist2(x, e->pos[i]);
        if (d2 > (double)((float)r * (float)r))
            continue;
        if ((e->flags[i] & mask) != value)
            continue;
        if (!(e->dir[i][2] < 0.0f))
            continue;
        if (fabs((double)e->pos[i][2] - x[2]) > tol * r)
            continue;
        double f = cosine ? -e->dir[i][2] / 3.14159265358979 : 1.0;
        double s = d2 / (r * r);
        sum += ref_kernel(k, cone_k, s > 1.0 ? 1.0 : s) * f;
        u++;
    }
    *used = u;
    return sum / (ref_kernel_moment(k, cone_k, 1) * 3.14159265358979 * r * r);
}

static void irradiance_uniform_flux(void **state)
{
    (void)state;
    est_scene e;
    est_scene_make(&e, QMC_PHOTONMAP_COMPACT, 0);
    const float r = 0.05f;
    const double lambda = (double)e.good * 3.14159265358979 * r * r;
    static const qmc_photon_kernel kernels[] = {
        QMC_KERNEL_BOX, QMC_KERNEL_CONE, QMC_KERNEL_EPANECHNIKOV,
        QMC_KERNEL_GAUSSIAN};
    for (int ki = 0; ki < 4; ki++) {
        qmc_photon_estimate_options o;
        qmc_photon_estimate_options_default(&o);
        o.kernel = kernels[ki];
        o.radius = r;
        double mean[3] = {0, 0, 0};
        /* 16 disjoint balls on a grid: independent estimates */
        for (int q = 0; q < 16; q++) {
            const float x[3] = {0.275f + 0.15f * (float)(q % 4),
                                0.275f + 0.15f * (float)(q / 4), 0.0f};
            double E[3];
            size_t used = 0, bused = 0;
            assert_int_equal(qmc_photonmap_irradiance(e.m, x, NZ, &o, E,
                                                      &used),
                             QMC_OK);
            /* exactly the brute-force sum, photon for photon */
            double b = brute_estimate(&e, x, r, o.kernel, o.cone_k,
                                      o.plane_tol, 0, 0, 0, &bused);
            assert_int_equal(used, bused);
            for (int c = 0; c < 3; c++) {
                double want = b * PHI[c] / (double)e.good;
                assert_true(fabs(E[c] - want) <= 1e-9 * want);
                mean[c] += E[c] / 16.0;
            }
        }
        /* unbiased for a uniform flux density: within 4 sigma of Phi */
        double ck = ref_kernel_moment(o.kernel, o.cone_k, 1);
        double m2 = ref_kernel_moment(o.kernel, o.cone_k, 2);
        double sigma = sqrt(m2 / lambda) / ck / 4.0; /* of the mean of 16 */
        print_message("kernel %d: E/Phi = %.5f (sigma %.4f)\n", ki,
                      mean[0] / PHI[0], sigma);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(mean[c] / PHI[c] - 1.0) < 4.0 * sigma);
    }
    /* caustic photons only: half the flux */
    qmc_photon_estimate_options o;
    qmc_photon_estimate_options_default(&o);
    o.radius = r;
    o.flags_mask = QMC_PHOTON_CAUSTIC;
    o.flags_value = QMC_PHOTON_CAUSTIC;
    const float x[3] = {0.5f, 0.5f, 0.0f};
    double E[3];
    size_t used = 0, bused = 0;
    assert_int_equal(qmc_photonmap_irradiance(e.m, x, NZ, &o, E, &used),
                     QMC_OK);
    double b = brute_estimate(&e, x, r, QMC_KERNEL_BOX, 1.1, 0.25,
                              QMC_PHOTON_CAUSTIC, QMC_PHOTON_CAUSTIC, 0,
                              &bused);
    assert_int_equal(used, bused);
    assert_true(fabs(E[1] - b * PHI[1] / (double)e.good) <= 1e-9 * E[1]);
    assert_true(fabs(E[1] / PHI[1] - 0.5) < 4.0 * sqrt(0.5 / lambda));
    /* seen from below: only the photons that arrived from below */
    const float down[3] = {0.0f, 0.0f, -2.0f}; /* normalised by the call */
    size_t below = 0;
    o.flags_mask = 0;
    o.flags_value = 0;
    assert_int_equal(qmc_photonmap_irradiance(e.m, x, down, &o, E, &below),
                     QMC_OK);
    assert_true(below > 0 && below < used);
    /* a plane that is not there: nothing */
    const float above[3] = {0.5f, 0.5f, 0.3f};
    assert_int_equal(qmc_photonmap_irradiance(e.m, above, NZ, &o, E, &used),
                     QMC_OK);
    assert_int_equal(used, 0);
    assert_true(E[0] == 0.0 && E[1] == 0.0 && E[2] == 0.0);

    /* k nearest (Jensen's adaptive radius) */
    const size_t k = 400;
    qmc_photon *scratch = malloc(k * sizeof *scratch);
    float *sd2 = malloc(k * sizeof *sd2);
    o.k = k;
    o.radius = 0.2f;
    o.scratch = scratch;
    o.scratch_dist2 = sd2;
    double mean = 0.0;
    size_t used_total = 0;
    for (int q = 0; q < 16; q++) {
        const float xq[3] = {0.275f + 0.15f * (float)(q % 4),
                             0.275f + 0.15f * (float)(q / 4), 0.0f};
        assert_int_equal(qmc_photonmap_irradiance(e.m, xq, NZ, &o, E, &used),
                         QMC_OK);
        used_total += used;
        mean += E[0] / PHI[0] / 16.0;
    }
    /* the good photons are 4/5 of those in the plane: f k per ball */
    double f = 0.8;
    double sig = sqrt(1.0 / (f * (double)k)) / 4.0;
    print_message("knn k=%zu: E/Phi = %.5f (sigma %.4f)\n", k, mean, sig);
    assert_true(fabs(mean - 1.0) < 4.0 * sig + 1.0 / (double)(k - 1));
    assert_true(used_total > 16 * k / 2 && used_total < 16 * k);
    free(scratch);
    free(sd2);
    est_scene_free(&e);
}

/* f_r = cos(theta_i) / pi: a BRDF that tells the two directions apart. */
static void cos_brdf(const float wi[3], const float wo[3], const float n[3],
                     void *user, double f[3])
{
    (void)wo;
    double c = wi[0] * n[0] + wi[1] * n[1] + wi[2] * n[2];
    f[0] = f[1] = f[2] = c / 3.14159265358979;
    (*(size_t *)user)++;
}

static void radiance_estimates(void **state)
{
    (void)state;
    est_scene e;
    est_scene_make(&e, QMC_PHOTONMAP_FULL, 1);
    qmc_photon_estimate_options o;
    qmc_photon_estimate_options_default(&o);
    o.radius = 0.04f;
    o.kernel = QMC_KERNEL_CONE;
    const float x[3] = {0.4f, 0.6f, 0.0f}, wo[3] = {0.3f, 0.0f, 1.0f};
    double E[3], L[3];
    size_t ue = 0, ul = 0, calls = 0, bused = 0;
    assert_int_equal(qmc_photonmap_irradiance(e.m, x, NZ, &o, E, &ue),
                     QMC_OK);
    assert_int_equal(qmc_photonmap_radiance(e.m, x, NZ, wo, &o, NULL, NULL,
                                            L, &ul),
                     QMC_OK);
    assert_int_equal(ue, ul);
    for (int c = 0; c < 3; c++)
        assert_true(fabs(L[c] - E[c] / 3.14159265358979) <= 1e-12 * L[c]);
    assert_int_equal(qmc_photonmap_radiance(e.m, x, NZ, wo, &o, cos_brdf,
                                            &calls, L, &ul),
                     QMC_OK);
    assert_int_equal(calls, ul);
    double b = brute_estimate(&e, x, o.radius, o.kernel, o.cone_k,
                              o.plane_tol, 0, 0, 1, &bused);
    assert_int_equal(ul, bused);
    for (int c = 0; c < 3; c++) {
        double want = b * PHI[c] / (double)e.good;
        assert_true(fabs(L[c] - want) <= 1e-6 * want);
    }
    /* half the photons at cos 1, half at cos 1/2: L = 0.75 E / pi */
    double ratio = L[0] / (E[0] / 3.14159265358979);
    assert_true(fabs(ratio - 0.75) < 0.05);
    est_scene_free(&e);
}

static void estimate_invalid_arguments(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    const float x[3] = {0, 0, 0}, nan3[3] = {0, NAN, 0}, zero[3] = {0, 0, 0};
    double E[3] = {1, 1, 1};
    size_t used = 9;
    assert_int_equal(qmc_photonmap_store(m, x, UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, NULL, E, &used),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, NULL, E, &used),
                     QMC_OK);
    assert_int_equal(used, 1);
    /* one photon of power 1 at the centre, box kernel, r = 0.1 */
    assert_true(fabs(E[0] - 1.0 / (3.14159265358979 * 0.1f * 0.1f)) <
                1e-9 * E[0]);
    assert_int_equal(qmc_photonmap_irradiance(NULL, x, NZ, NULL, E, &used),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(used, 0);
    assert_int_equal(qmc_photonmap_irradiance(m, nan3, NZ, NULL, E, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_irradiance(m, x, nan3, NULL, E, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_irradiance(m, x, zero, NULL, E, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_irradiance(m, NULL, NZ, NULL, E, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_photon_estimate_options o;
    float bad_r[] = {0.0f, -1.0f, NAN, INFINITY};
    for (int i = 0; i < 4; i++) {
        qmc_photon_estimate_options_default(&o);
        o.radius = bad_r[i];
        assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                         QMC_ERR_INVALID_ARG);
    }
    qmc_photon_estimate_options_default(&o);
    o.k = 3;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_photon_estimate_options_default(&o);
    o.cone_k = 0.5;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    o.cone_k = NAN;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_photon_estimate_options_default(&o);
    o.plane_tol = -1.0;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    o.plane_tol = NAN;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_photon_estimate_options_default(&o);
    o.kernel = (qmc_photon_kernel)9;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_photon_estimate_options_default(&o);
    o.struct_size = sizeof o + 1;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, NULL),
                     QMC_ERR_INVALID_ARG);
    double L[3];
    assert_int_equal(qmc_photonmap_radiance(m, x, NZ, NULL, NULL, NULL, NULL,
                                            L, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_radiance(m, x, NZ, zero, NULL, NULL, NULL,
                                            L, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_radiance(m, x, NZ, nan3, NULL, NULL, NULL,
                                            L, NULL),
                     QMC_ERR_INVALID_ARG);
    /* k photons exactly at x: the radius stays `radius`, E stays finite */
    qmc_photon sc[1];
    float sd[1];
    qmc_photon_estimate_options_default(&o);
    o.k = 1;
    o.scratch = sc;
    o.scratch_dist2 = sd;
    assert_int_equal(qmc_photonmap_irradiance(m, x, NZ, &o, E, &used),
                     QMC_OK);
    assert_int_equal(used, 1);
    assert_true(isfinite(E[0]) && E[0] > 0.0);
    qmc_photonmap_destroy(m);
}

/* ---- files ----------------------------------------------------------- */

/* Bitwise CRC-32 (IEEE), the test's own. */
static uint32_t ref_crc32(const unsigned char *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int b = 0; b < 8; b++)
            c = c & 1u ? (c >> 1) ^ 0xedb88320u : c >> 1;
    }
    return ~c;
}

static unsigned char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long l = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)l + 1);
    assert_int_equal(fread(b, 1, (size_t)l, f), (size_t)l);
    fclose(f);
    *len = (size_t)l;
    return b;
}

static void write_all(const char *path, const unsigned char *b, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(b, 1, len, f), len);
    fclose(f);
}

/* Rewrite the trailing checksum of a file image after an edit. */
static void fix_crc(unsigned char *b, size_t len)
{
    uint32_t c = ref_crc32(b, len - 4);
    for (int i = 0; i < 4; i++)
        b[len - 4 + (size_t)i] = (unsigned char)(c >> (8 * i));
}

static qmc_status load_status(const char *path)
{
    qmc_photonmap *m = (qmc_photonmap *)&m; /* must become NULL */
    qmc_error_info err;
    memset(&err, 0, sizeof err);
    qmc_status st = qmc_photonmap_load(&m, path, NULL, &err);
    if (st == QMC_OK) {
        qmc_photonmap_destroy(m);
    } else {
        assert_null(m);
        assert_int_equal(err.status, st);
        assert_true(err.message[0] != '\0');
    }
    return st;
}

static void same_maps(const qmc_photonmap *a, const qmc_photonmap *b)
{
    assert_int_equal(a->count, b->count);
    assert_int_equal(a->mode, b->mode);
    assert_int_equal(a->balanced, b->balanced);
    for (size_t i = 0; i < a->count; i++) {
        qmc_photon p, q;
        assert_int_equal(qmc_photonmap_get(a, i, &p), QMC_OK);
        assert_int_equal(qmc_photonmap_get(b, i, &q), QMC_OK);
        assert_memory_equal(&p, &q, sizeof p);
    }
    if (a->count) {
        float lo[3], hi[3], lo2[3], hi2[3];
        assert_int_equal(qmc_photonmap_bounds(a, lo, hi), QMC_OK);
        assert_int_equal(qmc_photonmap_bounds(b, lo2, hi2), QMC_OK);
        assert_memory_equal(lo, lo2, sizeof lo);
        assert_memory_equal(hi, hi2, sizeof hi);
    }
}

#define TMP_FILE "test_photonmap.tmp"

static void files_roundtrip(void **state)
{
    (void)state;
    rng r = {99};
    for (int mode = 0; mode < 2; mode++) {
        for (int bal = 0; bal < 2; bal++) {
            for (size_t n = 0; n <= 3000; n += 1500) {
                qmc_photonmap *m = new_map((qmc_photonmap_mode)mode);
                for (size_t i = 0; i < n; i++) {
                    qmc_photon p = {{rng_f(&r), rng_f(&r), rng_f(&r)},
                                    {rng_f(&r) - 0.5f, rng_f(&r) - 0.5f, 1.0f},
                                    {rng_f(&r), rng_f(&r), rng_f(&r)},
                                    (uint32_t)i & 0xffu};
                    assert_int_equal(qmc_photonmap_store_photon(m, &p),
                                     QMC_OK);
                }
                if (bal)
                    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
                qmc_error_info err;
                assert_int_equal(qmc_photonmap_save(m, TMP_FILE, &err),
                                 QMC_OK);
                size_t len = 0;
                unsigned char *img = read_all(TMP_FILE, &len);
                assert_int_equal(len, 36 + n * (mode ? 44 : 20));
                assert_memory_equal(img, "QMCPHMAP", 8);
                uint32_t crc = (uint32_t)img[len - 4] |
                               (uint32_t)img[len - 3] << 8 |
                               (uint32_t)img[len - 2] << 16 |
                               (uint32_t)img[len - 1] << 24;
                assert_int_equal(crc, ref_crc32(img, len - 4));
                free(img);
                qmc_photonmap *l = NULL;
                assert_int_equal(qmc_photonmap_load(&l, TMP_FILE, NULL, &err),
                                 QMC_OK);
                same_maps(m, l);
                if (bal && n) {
                    const float c[3] = {0.5f, 0.5f, 0.5f};
                    size_t c1 = 0, c2 = 0;
                    assert_int_equal(
                        qmc_photonmap_range(m, c, 0.2f, NULL, NULL, &c1),
                        QMC_OK);
                    assert_int_equal(
                        qmc_photonmap_range(l, c, 0.2f, NULL, NULL, &c2),
                        QMC_OK);
                    assert_int_equal(c1, c2);
                    assert_true(c1 > 0);
                }
                qmc_photonmap_destroy(l);
                qmc_photonmap_destroy(m);
            }
        }
    }
    remove(TMP_FILE);
}

static void files_corrupt(void **state)
{
    (void)state;
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    rng r = {7};
    for (int i = 0; i < 10; i++) {
        float p[3] = {rng_f(&r), rng_f(&r), rng_f(&r)};
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
    }
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    qmc_error_info err;
    memset(&err, 0, sizeof err);
    assert_int_equal(qmc_photonmap_save(NULL, TMP_FILE, &err),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(err.status, QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_save(m, NULL, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_save(m, "no-such-dir/x.pm", &err),
                     QMC_ERR_IO);
    assert_string_equal(err.file, "no-such-dir/x.pm");
    assert_int_equal(load_status("no-such-file.pm"), QMC_ERR_IO);
    assert_int_equal(load_status("."), QMC_ERR_IO);
    qmc_photonmap *l = NULL;
    assert_int_equal(qmc_photonmap_load(NULL, TMP_FILE, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_load(&l, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_photonmap_save(m, TMP_FILE, NULL), QMC_OK);
    size_t len = 0;
    unsigned char *img = read_all(TMP_FILE, &len);
    unsigned char *b = malloc(len + 8);
    assert_int_equal(len, 36 + 10 * 20);
    /* every truncation */
    for (size_t t = 0; t < len; t++) {
        write_all(TMP_FILE, img, t);
        if (load_status(TMP_FILE) != QMC_ERR_PARSE)
            fail_msg("truncated to %zu bytes: not QMC_ERR_PARSE", t);
    }
    /* a trailing byte */
    memcpy(b, img, len);
    b[len] = 0;
    write_all(TMP_FILE, b, len + 1);
    assert_int_equal(load_status(TMP_FILE), QMC_ERR_PARSE);
    /* every single flipped bit of every byte */
    for (size_t i = 0; i < len; i++) {
        for (int bit = 0; bit < 8; bit++) {
            memcpy(b, img, len);
            b[i] ^= (unsigned char)(1u << bit);
            write_all(TMP_FILE, b, len);
            qmc_status st = load_status(TMP_FILE);
            int version_byte = i >= 8 && i < 12;
            if (!(st == QMC_ERR_PARSE ||
                  (version_byte && st == QMC_ERR_UNSUPPORTED)))
                fail_msg("bit %d of byte %zu flipped: status %d", bit, i,
                         (int)st);
        }
    }
    /* a newer version with a valid checksum */
    memcpy(b, img, len);
    b[8] = 2;
    fix_crc(b, len);
    write_all(TMP_FILE, b, len);
    assert_int_equal(load_status(TMP_FILE), QMC_ERR_UNSUPPORTED);
    /* valid checksum, invalid content: a NaN position */
    memcpy(b, img, len);
    const float nan = NAN;
    memcpy(b + 32 + 20 * 3, &nan, 4); /* little-endian host */
    fix_crc(b, len);
    write_all(TMP_FILE, b, len);
    assert_int_equal(load_status(TMP_FILE), QMC_ERR_PARSE);
    /* valid checksum, photons that break the kd-tree order */
    memcpy(b, img, len);
    memcpy(b + 32, img + 32 + 20 * 9, 12);
    memcpy(b + 32 + 20 * 9, img + 32, 12);
    fix_crc(b, len);
    write_all(TMP_FILE, b, len);
    assert_int_equal(load_status(TMP_FILE), QMC_ERR_PARSE);
    /* the same swap in an unbalanced file is fine */
    b[24] = 0;
    fix_crc(b, len);
    write_all(TMP_FILE, b, len);
    assert_int_equal(load_status(TMP_FILE), QMC_OK);
    /* a count that does not fit the file */
    memcpy(b, img, len);
    b[20] = 1;
    fix_crc(b, len);
    write_all(TMP_FILE, b, len);
    assert_int_equal(load_status(TMP_FILE), QMC_ERR_PARSE);
    /* allocation failures while loading: out of memory, nothing leaked */
    write_all(TMP_FILE, img, len);
    for (long f = 1; f < 10; f++) {
        qmc_test_alloc t = {0, 0, f};
        qmc_allocator hooks = qmc_test_allocator(&t);
        qmc_photonmap_options o;
        qmc_photonmap_options_default(&o);
        o.allocator = &hooks;
        qmc_status st = qmc_photonmap_load(&l, TMP_FILE, &o, NULL);
        if (st == QMC_OK) {
            assert_int_equal(f, 4); /* the map and its two arrays */
            qmc_photonmap_destroy(l);
            assert_int_equal(t.live, 0);
            break;
        }
        assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
        assert_null(l);
        assert_int_equal(t.live, 0);
    }
    free(b);
    free(img);
    qmc_photonmap_destroy(m);
    remove(TMP_FILE);
}

/* ---- threads --------------------------------------------------------- */

typedef struct thread_job {
    const qmc_photonmap *m;
    const float (*q)[3];
    size_t nq;
    size_t *range_counts; /* per query */
    float *knn_last;      /* per query: the 20th distance */
    double *irr;          /* per query */
    int bad;
} thread_job;

static void *thread_run(void *arg)
{
    thread_job *j = arg;
    qmc_photon out[20], scratch[30];
    float d2[20], sd2[30];
    qmc_photon_estimate_options o;
    qmc_photon_estimate_options_default(&o);
    o.k = 30;
    o.scratch = scratch; /* per thread */
    o.scratch_dist2 = sd2;
    o.kernel = QMC_KERNEL_CONE;
    for (size_t i = 0; i < j->nq; i++) {
        size_t cnt = 0, found = 0;
        double E[3];
        if (qmc_photonmap_range(j->m, j->q[i], 0.05f, NULL, NULL, &cnt) !=
                QMC_OK ||
            qmc_photonmap_knn(j->m, j->q[i], 20, FLT_MAX, out, d2, &found) !=
                QMC_OK ||
            found != 20 ||
            qmc_photonmap_irradiance(j->m, j->q[i], NZ, &o, E, NULL) !=
                QMC_OK) {
            j->bad = 1;
            return NULL;
        }
        j->range_counts[i] = cnt;
        j->knn_last[i] = d2[19];
        j->irr[i] = E[0];
    }
    return NULL;
}

/* Queries from 4 threads at once on one map give exactly the results of
 * one thread (the queries are const, allocate nothing and share no
 * state). */
static void concurrent_queries(void **state)
{
    (void)state;
    const size_t n = 50000, nq = 3000;
    const int nt = 4;
    rng r = {314};
    qmc_photonmap *m = new_map(QMC_PHOTONMAP_COMPACT);
    float (*p)[3] = malloc(n * sizeof *p);
    make_points(SET_CLUSTERED, n, p, &r);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(qmc_photonmap_store(m, p[i], UP, ONE), QMC_OK);
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    float (*q)[3] = malloc(nq * sizeof *q);
    for (size_t i = 0; i < nq; i++)
        memcpy(q[i], p[rng_u64(&r) % n], sizeof q[i]);
    size_t *rc = malloc((size_t)(nt + 1) * nq * sizeof *rc);
    float *kl = malloc((size_t)(nt + 1) * nq * sizeof *kl);
    double *ir = malloc((size_t)(nt + 1) * nq * sizeof *ir);
    thread_job jobs[5];
    for (int t = 0; t <= nt; t++) {
        jobs[t].m = m;
        jobs[t].q = (const float (*)[3])q;
        jobs[t].nq = nq;
        jobs[t].range_counts = rc + (size_t)t * nq;
        jobs[t].knn_last = kl + (size_t)t * nq;
        jobs[t].irr = ir + (size_t)t * nq;
        jobs[t].bad = 0;
    }
    thread_run(&jobs[nt]); /* the reference, one thread */
    pthread_t th[4];
    for (int t = 0; t < nt; t++)
        assert_int_equal(pthread_create(&th[t], NULL, thread_run, &jobs[t]),
                         0);
    for (int t = 0; t < nt; t++)
        assert_int_equal(pthread_join(th[t], NULL), 0);
    int same = 1;
    size_t total = 0;
    for (int t = 0; t <= nt; t++) {
        same &= !jobs[t].bad;
        for (size_t i = 0; i < nq; i++) {
            same &= rc[(size_t)t * nq + i] == rc[(size_t)nt * nq + i];
            same &= kl[(size_t)t * nq + i] == kl[(size_t)nt * nq + i];
            same &= ir[(size_t)t * nq + i] == ir[(size_t)nt * nq + i];
            total += rc[(size_t)t * nq + i];
        }
    }
    free(rc);
    free(kl);
    free(ir);
    free(q);
    free(p);
    qmc_photonmap_destroy(m);
    assert_true(same);
    assert_true(total > (size_t)(nt + 1) * nq); /* not vacuous */
}

/* ---- allocator ------------------------------------------------------- */

static qmc_status build_with(qmc_test_alloc *t, qmc_photonmap_mode mode,
                             qmc_photonmap **out)
{
    qmc_allocator hooks = qmc_test_allocator(t);
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.allocator = &hooks;
    o.mode = mode;
    o.initial_capacity = 10;
    *out = NULL;
    qmc_photonmap *m = NULL;
    qmc_status st = qmc_photonmap_create(&m, &o);
    if (st != QMC_OK)
        return st;
    rng r = {9};
    for (int i = 0; i < 300 && st == QMC_OK; i++) {
        float p[3] = {rng_f(&r), rng_f(&r), rng_f(&r)};
        st = qmc_photonmap_store(m, p, UP, ONE);
    }
    if (st == QMC_OK)
        st = qmc_photonmap_balance(m);
    if (st != QMC_OK) {
        qmc_photonmap_destroy(m);
        return st;
    }
    *out = m;
    return QMC_OK;
}

static void allocator_counts_and_failures(void **state)
{
    (void)state;
    for (int mode = 0; mode < 2; mode++) {
        qmc_test_alloc t = {0, 0, 0};
        qmc_photonmap *m = NULL;
        assert_int_equal(build_with(&t, (qmc_photonmap_mode)mode, &m),
                         QMC_OK);
        assert_true(t.live > 0);
        long total = t.calls;
        qmc_photonmap_destroy(m);
        assert_int_equal(t.live, 0);
        /* fail each allocation in turn: out of memory, nothing leaked */
        for (long f = 1; f <= total; f++) {
            qmc_test_alloc u = {0, 0, f};
            assert_int_equal(build_with(&u, (qmc_photonmap_mode)mode, &m),
                             QMC_ERR_OUT_OF_MEMORY);
            assert_null(m);
            assert_int_equal(u.live, 0);
        }
    }
    /* a failed balance leaves a usable, unbalanced map: fail each of its
     * allocations in turn (one in compact mode, two in full mode) */
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc_photonmap_options o;
    for (int mode = 0; mode < 2; mode++) {
        qmc_photonmap_options_default(&o);
        o.allocator = &hooks;
        o.mode = (qmc_photonmap_mode)mode;
        qmc_photonmap *m = NULL;
        assert_int_equal(qmc_photonmap_create(&m, &o), QMC_OK);
        const float p[3] = {1, 1, 1}, p2[3] = {2, 1, 1};
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
        assert_int_equal(qmc_photonmap_store(m, p2, UP, ONE), QMC_OK);
        long failures = 0;
        for (long f = 1;; f++) {
            t.fail_at = t.calls + f;
            qmc_status st = qmc_photonmap_balance(m);
            t.fail_at = 0;
            if (st == QMC_OK)
                break;
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_false(qmc_photonmap_is_balanced(m));
            assert_int_equal(qmc_photonmap_count(m), 2);
            failures++;
        }
        assert_int_equal(failures, mode == 0 ? 1 : 2);
        size_t cnt = 0;
        assert_int_equal(qmc_photonmap_range(m, p, 0.0f, NULL, NULL, &cnt),
                         QMC_OK);
        assert_int_equal(cnt, 1);
        assert_int_equal(qmc_photonmap_range(m, p, 1.0f, NULL, NULL, &cnt),
                         QMC_OK);
        assert_int_equal(cnt, 2);
        qmc_photonmap_destroy(m);
        assert_int_equal(t.live, 0);
    }
    /* qmc_photonmap_reserve: fail each of its allocations in turn; the
     * map stays as it was (its photons, its capacity to store more) */
    for (int mode = 0; mode < 2; mode++) {
        qmc_photonmap_options_default(&o);
        o.allocator = &hooks;
        o.mode = (qmc_photonmap_mode)mode;
        qmc_photonmap *m = NULL;
        assert_int_equal(qmc_photonmap_create(&m, &o), QMC_OK);
        const float p[3] = {1, 2, 3};
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
        long live = t.live, failures = 0;
        for (long f = 1;; f++) {
            t.fail_at = t.calls + f;
            qmc_status st = qmc_photonmap_reserve(m, 5000);
            t.fail_at = 0;
            if (st == QMC_OK)
                break;
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_int_equal(t.live, live);
            assert_int_equal(qmc_photonmap_count(m), 1);
            qmc_photon got;
            assert_int_equal(qmc_photonmap_get(m, 0, &got), QMC_OK);
            assert_true(got.pos[0] == 1 && got.pos[1] == 2 && got.pos[2] == 3);
            failures++;
        }
        assert_true(failures >= 1);
        assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
        qmc_photonmap_destroy(m);
        assert_int_equal(t.live, 0);
    }
    qmc_photonmap *m = NULL;
    qmc_allocator half = {qmc_test_alloc_fn, NULL, &t};
    o.allocator = &half;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_ERR_INVALID_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(empty_and_one),
        cmocka_unit_test(invalid_arguments),
        cmocka_unit_test(every_small_size),
        cmocka_unit_test(store_after_balance_rebuilds),
        cmocka_unit_test(huge_coordinates),
        cmocka_unit_test(unbounded_queries),
        cmocka_unit_test(batch_decode_is_exact),
        cmocka_unit_test(compact_encoding_errors),
        cmocka_unit_test(octahedral_bound),
        cmocka_unit_test(full_mode_is_exact),
        cmocka_unit_test(irradiance_uniform_flux),
        cmocka_unit_test(radiance_estimates),
        cmocka_unit_test(estimate_invalid_arguments),
        cmocka_unit_test(files_roundtrip),
        cmocka_unit_test(files_corrupt),
        cmocka_unit_test(concurrent_queries),
        cmocka_unit_test(allocator_counts_and_failures),
        cmocka_unit_test(range_knn_uniform),
        cmocka_unit_test(range_knn_clustered),
        cmocka_unit_test(range_knn_planar),
        cmocka_unit_test(range_knn_collinear),
        cmocka_unit_test(range_knn_identical),
        cmocka_unit_test(range_knn_surface),
        cmocka_unit_test(million_at_one_point),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
