/* Tests of the photonmap module: encodings, balancing, range and k-nearest
 * queries against brute force on hard point sets, estimates against
 * analytic fluxes, files, allocator hooks. */
#include <float.h>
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
               SET_IDENTICAL, SET_COUNT } set_kind;

static const char *set_name[SET_COUNT] = {"uniform", "clustered", "planar",
                                          "collinear", "identical"};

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
                  : kind == SET_CLUSTERED ? 0.01f : 0.01f;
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
        static const size_t ks[] = {1, 2, 7, 50, 200};
        size_t k = ks[q % 5];
        if (q % 23 == 0)
            k = n + 5; /* k > count */
        if (k > kmax && kind == SET_IDENTICAL && q % 23 != 0)
            k = kmax;
        float max_r = (q % 3 == 0) ? FLT_MAX : rad * 1.5f;
        size_t found = 0;
        if (k > n && kind == SET_IDENTICAL && !at_point)
            max_r = rad; /* bounded: keep the full scans rare */
        assert_int_equal(qmc_photonmap_knn(m, c, k, max_r, kout, kd2, &found),
                         QMC_OK);
        /* found = min(k, points within max_r) */
        size_t within = max_r == FLT_MAX ? n : brute_range(&b, c, max_r,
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
    assert_int_equal(qmc_photonmap_range(m, ok, INFINITY, NULL, NULL, &cnt),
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
    assert_int_equal(qmc_photonmap_knn(m, ok, 2, INFINITY, out, d2, &f),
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
    qmc_photon out[3];
    float d2[3];
    size_t found = 0;
    assert_int_equal(qmc_photonmap_knn(m, o, 3, FLT_MAX, out, d2, &found),
                     QMC_OK);
    assert_int_equal(found, 3);
    assert_true(out[0].pos[0] == 1e-30f);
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
    /* a failed balance leaves a usable, unbalanced map */
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.allocator = &hooks;
    qmc_photonmap *m = NULL;
    assert_int_equal(qmc_photonmap_create(&m, &o), QMC_OK);
    const float p[3] = {1, 1, 1};
    assert_int_equal(qmc_photonmap_store(m, p, UP, ONE), QMC_OK);
    t.fail_at = t.calls + 2;
    assert_int_equal(qmc_photonmap_balance(m), QMC_ERR_OUT_OF_MEMORY);
    assert_false(qmc_photonmap_is_balanced(m));
    t.fail_at = 0;
    assert_int_equal(qmc_photonmap_balance(m), QMC_OK);
    size_t cnt = 0;
    assert_int_equal(qmc_photonmap_range(m, p, 0.0f, NULL, NULL, &cnt),
                     QMC_OK);
    assert_int_equal(cnt, 1);
    qmc_photonmap_destroy(m);
    assert_int_equal(t.live, 0);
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
        cmocka_unit_test(compact_encoding_errors),
        cmocka_unit_test(octahedral_bound),
        cmocka_unit_test(full_mode_is_exact),
        cmocka_unit_test(allocator_counts_and_failures),
        cmocka_unit_test(range_knn_uniform),
        cmocka_unit_test(range_knn_clustered),
        cmocka_unit_test(range_knn_planar),
        cmocka_unit_test(range_knn_collinear),
        cmocka_unit_test(range_knn_identical),
        cmocka_unit_test(million_at_one_point),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
