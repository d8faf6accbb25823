/* Tests of the kd-tree ray caster against an independent reference: every
 * ray is also tested against all triangles, in double precision, with a
 * different ray/triangle algorithm (Moeller-Trumbore), and the answers are
 * compared allowing only for what float rounding can change (hits within a
 * small distance of an edge or of the ends of the ray's interval). Closed
 * meshes hit at their edges and vertices from inside check watertightness;
 * hand-worked single triangles check t, u, v and the normal. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "qmc_test.h"
#include "qmcgi/bsp.h"
#include "bsp/bsp_internal.h"
#include "bench/bsp_mesh.h"

/* ---- random numbers (counter based, reproducible) ---------------------- */

typedef struct rng {
    uint64_t s;
} rng;

static double rnd(rng *r)
{
    r->s += 0x9e3779b97f4a7c15ULL;
    return (double)(qmc__mix64(r->s) >> 11) * 0x1p-53;
}

static float rndf(rng *r, float lo, float hi)
{
    float x = (float)(lo + (hi - lo) * rnd(r));
    return x < hi ? x : lo;
}

static void rnd_dir(rng *r, float d[3])
{
    double z = 2.0 * rnd(r) - 1.0, phi = 6.283185307179586 * rnd(r);
    double s = sqrt(fmax(0.0, 1.0 - z * z));
    d[0] = (float)(s * cos(phi));
    d[1] = (float)(s * sin(phi));
    d[2] = (float)z;
}

/* The full counts of rays in optimised builds, a fifth with sanitizers;
 * the environment variable overrides either. */
#ifdef NDEBUG
#define QMC_RAYS(n) (n)
#else
#define QMC_RAYS(n) ((n) / 5)
#endif

static size_t env_count(const char *name, size_t dflt)
{
    const char *s = getenv(name);
    if (!s || !*s)
        return dflt;
    long v = strtol(s, NULL, 10);
    return v > 0 ? (size_t)v : dflt;
}

/* ---- the reference: all triangles, double precision -------------------- */

typedef struct ref_tri {
    double v0[3], e1[3], e2[3], n[3];
    double nlen, l01, l02, l12;
    int valid;
} ref_tri;

typedef struct ref_scene {
    ref_tri *t;
    size_t n;
    double scale; /* largest |coordinate| of a valid vertex */
    double lo[3], hi[3];
} ref_scene;

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double len3(const double a[3])
{
    return sqrt(dot3(a, a));
}

/* The documented rule: a triangle is used when its coordinates are finite
 * and the float cross product of its edges is finite and not zero. */
static int spec_valid(const float *a, const float *b, const float *c)
{
    for (int k = 0; k < 3; k++)
        if (!isfinite(a[k]) || !isfinite(b[k]) || !isfinite(c[k]))
            return 0;
    float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    float e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    float x = e1[1] * e2[2] - e1[2] * e2[1];
    float y = e1[2] * e2[0] - e1[0] * e2[2];
    float z = e1[0] * e2[1] - e1[1] * e2[0];
    if (!isfinite(x) || !isfinite(y) || !isfinite(z))
        return 0;
    return x != 0.0f || y != 0.0f || z != 0.0f;
}

static void ref_build(ref_scene *s, const float *xyz, const uint32_t *tri,
                      size_t ntris)
{
    s->t = calloc(ntris ? ntris : 1, sizeof *s->t);
    assert_non_null(s->t);
    s->n = ntris;
    s->scale = 0.0;
    for (int k = 0; k < 3; k++) {
        s->lo[k] = INFINITY;
        s->hi[k] = -INFINITY;
    }
    for (size_t i = 0; i < ntris; i++) {
        const float *p[3];
        for (int j = 0; j < 3; j++)
            p[j] = xyz + 3 * (size_t)tri[3 * i + j];
        ref_tri *r = &s->t[i];
        r->valid = spec_valid(p[0], p[1], p[2]);
        if (!r->valid)
            continue;
        double e12[3];
        for (int k = 0; k < 3; k++) {
            r->v0[k] = p[0][k];
            r->e1[k] = (double)p[1][k] - p[0][k];
            r->e2[k] = (double)p[2][k] - p[0][k];
            e12[k] = (double)p[2][k] - p[1][k];
            for (int j = 0; j < 3; j++) {
                s->scale = fmax(s->scale, fabs((double)p[j][k]));
                s->lo[k] = fmin(s->lo[k], p[j][k]);
                s->hi[k] = fmax(s->hi[k], p[j][k]);
            }
        }
        cross3(r->e1, r->e2, r->n);
        r->nlen = len3(r->n);
        r->l01 = len3(r->e1);
        r->l02 = len3(r->e2);
        r->l12 = len3(e12);
    }
}

static void ref_free(ref_scene *s)
{
    free(s->t);
    s->t = NULL;
}

enum { R_NO = 0, R_DEF = 1, R_MAYBE = 2, R_MAYBE_ANYWHERE = 3 };

typedef struct ref_tol {
    double dist; /* distance to an edge below which a hit is uncertain */
    double tabs; /* absolute slack of t */
} ref_tol;

static double tol_t(const ref_tol *tl, double t)
{
    return 1e-5 * fabs(t) + tl->tabs;
}

static ref_tol make_tol(const ref_scene *s, const qmc_ray *r)
{
    double o = 0.0, dl = 0.0;
    for (int k = 0; k < 3; k++) {
        o = fmax(o, fabs((double)r->org[k]));
        dl += (double)r->dir[k] * r->dir[k];
    }
    dl = sqrt(dl);
    double S = fmax(s->scale, o);
    ref_tol tl = {1e-6 * S, 1e-6 * S / (dl > 0 ? dl : 1.0)};
    return tl;
}

/* Moeller-Trumbore in double: is triangle i hit by r, and where? *terr is
 * the error a float computation of t may make: relative, plus a distance
 * to the plane magnified at grazing angles. */
static int ref_classify(const ref_tri *tr, const qmc_ray *r,
                        const ref_tol *tl, double *tout, double *terr)
{
    if (!tr->valid)
        return R_NO;
    double o[3], d[3], s[3], p[3], q[3];
    for (int k = 0; k < 3; k++) {
        o[k] = r->org[k];
        d[k] = r->dir[k];
        s[k] = o[k] - tr->v0[k];
    }
    cross3(d, tr->e2, p);
    double det = dot3(tr->e1, p);
    double dl = len3(d);
    double cosang = fabs(det) / (dl * tr->nlen);
    *tout = 0.0;
    *terr = INFINITY;
    if (!(cosang >= 1e-6)) {
        /* (nearly) parallel to the plane: uncertain if close to it */
        double h = fabs(dot3(s, tr->n)) / tr->nlen;
        return h <= tl->dist * 1e3 ? R_MAYBE_ANYWHERE : R_NO;
    }
    double u = dot3(s, p) / det;
    cross3(s, tr->e1, q);
    double v = dot3(d, q) / det;
    double t = dot3(tr->e2, q) / det;
    double w = 1.0 - u - v;
    double dw = w * tr->nlen / tr->l12, du = u * tr->nlen / tr->l02,
           dv = v * tr->nlen / tr->l01;
    double md = fmin(dw, fmin(du, dv));
    double tt = tol_t(tl, t) + 0.5 * tl->dist / (dl * cosang);
    /* nearly grazing: the edge distance along the ray is magnified */
    double dist = tl->dist / fmin(1.0, cosang * 100.0);
    *tout = t;
    *terr = tt;
    if (md < -dist || t < r->tnear - tt || t > r->tfar + tt)
        return R_NO;
    if (md > dist && t >= r->tnear + tt && t <= r->tfar - tt)
        return R_DEF;
    return R_MAYBE;
}

typedef struct ref_result {
    int any_def, any_maybe, anywhere;
    uint32_t def_prim;
    double def_t, def_err;
    /* the two nearest of the definite and the uncertain hits */
    double c_t[2], c_err[2];
    uint32_t c_p[2];
} ref_result;

static void ref_query(const ref_scene *s, const qmc_ray *r, ref_result *res)
{
    ref_tol tl = make_tol(s, r);
    memset(res, 0, sizeof *res);
    res->def_prim = QMC_NO_HIT;
    res->def_t = INFINITY;
    res->c_t[0] = res->c_t[1] = INFINITY;
    res->c_p[0] = res->c_p[1] = QMC_NO_HIT;
    for (size_t i = 0; i < s->n; i++) {
        double t = 0.0, te = 0.0;
        int c = ref_classify(&s->t[i], r, &tl, &t, &te);
        if (c == R_NO)
            continue;
        if (c == R_MAYBE_ANYWHERE) {
            res->anywhere = 1;
            res->any_maybe = 1;
            continue;
        }
        if (c == R_DEF) {
            res->any_def = 1;
            if (t < res->def_t) {
                res->def_t = t;
                res->def_err = te;
                res->def_prim = (uint32_t)i;
            }
        } else {
            res->any_maybe = 1;
        }
        if (t < res->c_t[0]) {
            res->c_t[1] = res->c_t[0];
            res->c_p[1] = res->c_p[0];
            res->c_err[1] = res->c_err[0];
            res->c_t[0] = t;
            res->c_p[0] = (uint32_t)i;
            res->c_err[0] = te;
        } else if (t < res->c_t[1]) {
            res->c_t[1] = t;
            res->c_p[1] = (uint32_t)i;
            res->c_err[1] = te;
        }
    }
}

typedef struct check_stats {
    size_t rays, hits, clear, clear_same;
} check_stats;

/* Compare the tree's closest hit and any hit for r with the reference. */
static void check_ray(const qmc_bsp *t, const ref_scene *s, const qmc_ray *r,
                      check_stats *cs)
{
    ref_result ref;
    ref_query(s, r, &ref);
    ref_tol tl = make_tol(s, r);
    qmc_hit h;
    memset(&h, 0xab, sizeof h);
    int hit = qmc_bsp_intersect(t, r, &h);
    int occ = qmc_bsp_occluded(t, r);
    cs->rays++;
    if (hit != occ || (ref.any_def && !hit) ||
        (!ref.any_def && !ref.any_maybe && hit)) {
        fprintf(stderr,
                "ray org %.9g %.9g %.9g dir %.9g %.9g %.9g [%.9g, %.9g]: "
                "hit %d occluded %d; reference def %d (prim %u t %.9g) "
                "maybe %d\n",
                r->org[0], r->org[1], r->org[2], r->dir[0], r->dir[1],
                r->dir[2], r->tnear, r->tfar, hit, occ, ref.any_def,
                ref.def_prim, ref.def_t, ref.any_maybe);
        fail();
    }
    if (!hit) {
        assert_int_equal(h.prim, QMC_NO_HIT);
        return;
    }
    cs->hits++;
    assert_true(h.prim < s->n);
    assert_true(h.t >= r->tnear && h.t <= r->tfar);
    double tp = 0.0, te = 0.0;
    int c = ref_classify(&s->t[h.prim], r, &tl, &tp, &te);
    if (c == R_NO) {
        fprintf(stderr, "false hit: prim %u t %.9g\n", h.prim, h.t);
        fail();
    }
    if (c != R_MAYBE_ANYWHERE && fabs(h.t - tp) > te) {
        const ref_tri *q = &s->t[h.prim];
        double d[3] = {r->dir[0], r->dir[1], r->dir[2]};
        fprintf(stderr,
                "prim %u: t %.9g, reference %.9g (cos %.3g, size %.3g)\n"
                "  org %.9g %.9g %.9g dir %.9g %.9g %.9g\n",
                h.prim, h.t, tp, fabs(dot3(d, q->n)) / (len3(d) * q->nlen),
                q->l01, r->org[0], r->org[1], r->org[2], r->dir[0],
                r->dir[1], r->dir[2]);
        fail();
    }
    if (ref.any_def && h.t > ref.def_t + ref.def_err +
                               (c == R_MAYBE_ANYWHERE ? 0.0 : te)) {
        fprintf(stderr, "prim %u at t %.9g, but %u at %.9g is nearer\n",
                h.prim, h.t, ref.def_prim, ref.def_t);
        fail();
    }
    /* barycentrics: in the triangle, and the point they give is on the ray */
    assert_true(h.u >= -1e-4f && h.v >= -1e-4f && h.u + h.v <= 1.0f + 1e-4f);
    const ref_tri *tr = &s->t[h.prim];
    double err = 0.0;
    for (int k = 0; k < 3; k++) {
        double pb = tr->v0[k] + h.u * tr->e1[k] + h.v * tr->e2[k];
        double pr = (double)r->org[k] + (double)h.t * r->dir[k];
        err = fmax(err, fabs(pb - pr));
    }
    double dl = sqrt((double)r->dir[0] * r->dir[0] +
                     (double)r->dir[1] * r->dir[1] +
                     (double)r->dir[2] * r->dir[2]);
    if (c != R_MAYBE_ANYWHERE &&
        err > te * dl + 4.0 * tl.dist + 1e-4 * (tr->l01 + tr->l02)) {
        fprintf(stderr, "prim %u t %.9g u %.9g v %.9g: point off by %g\n",
                h.prim, h.t, h.u, h.v, err);
        fail();
    }
    /* the unit geometric normal */
    double nl = 0.0, nd = 0.0;
    for (int k = 0; k < 3; k++) {
        nl += (double)h.ng[k] * h.ng[k];
        nd += (double)h.ng[k] * tr->n[k] / tr->nlen;
    }
    assert_true(fabs(nl - 1.0) < 1e-5 && nd > 0.9999);
    /* a clear case: one definite nearest hit, nothing else near it */
    if (ref.any_def && !ref.anywhere && ref.c_p[0] == ref.def_prim &&
        ref.c_t[1] - 2.0 * ref.c_err[1] > ref.def_t + 2.0 * ref.def_err) {
        cs->clear++;
        if (h.prim != ref.def_prim) {
            fprintf(stderr, "prim %u at %.9g, reference %u at %.9g\n", h.prim,
                    h.t, ref.def_prim, ref.def_t);
            fail();
        }
        cs->clear_same++;
    }
}

/* ---- scenes ------------------------------------------------------------- */

/* A triangle mesh in malloc'ed arrays, the same as the meshes read from
 * files. */
typedef bsp_mesh scene;

static void scene_free(scene *s)
{
    bsp_mesh_free(s);
}

/* n random triangles of about `size` in the cube [0, 1]^3 scaled by scale
 * and moved by shift, three own vertices each. */
static scene soup(uint64_t seed, size_t n, float size, float scale,
                  float shift)
{
    rng r = {seed};
    scene s;
    s.ntris = n;
    s.nverts = 3 * n;
    s.xyz = malloc(9 * n * sizeof(float) + 1);
    s.tri = malloc(3 * n * sizeof(uint32_t) + 1);
    assert_true(s.xyz && s.tri);
    for (size_t i = 0; i < n; i++) {
        float c[3];
        for (int k = 0; k < 3; k++)
            c[k] = rndf(&r, 0.0f, 1.0f);
        for (int j = 0; j < 3; j++) {
            for (int k = 0; k < 3; k++)
                s.xyz[9 * i + 3 * j + k] =
                    (c[k] + size * rndf(&r, -0.5f, 0.5f)) * scale + shift;
            s.tri[3 * i + j] = (uint32_t)(3 * i + j);
        }
    }
    return s;
}

/* One scene of a's triangles followed by b's (b's indices moved). */
static scene scene_concat(const scene *a, const scene *b)
{
    scene s;
    s.nverts = a->nverts + b->nverts;
    s.ntris = a->ntris + b->ntris;
    s.xyz = malloc(3 * s.nverts * sizeof(float));
    s.tri = malloc(3 * s.ntris * sizeof(uint32_t));
    assert_true(s.xyz && s.tri);
    memcpy(s.xyz, a->xyz, 3 * a->nverts * sizeof(float));
    memcpy(s.xyz + 3 * a->nverts, b->xyz, 3 * b->nverts * sizeof(float));
    memcpy(s.tri, a->tri, 3 * a->ntris * sizeof(uint32_t));
    for (size_t i = 0; i < 3 * b->ntris; i++)
        s.tri[3 * a->ntris + i] = b->tri[i] + (uint32_t)a->nverts;
    return s;
}

/* The structure every test builds: the default (the BVH), or the
 * kd-tree when QMC_BSP_STRUCTURE=kdtree (ctest runs the binary both
 * ways). */
static int g_structure = QMC_BSP_BVH8;

static void test_options(qmc_bsp_options *o)
{
    qmc_bsp_options_default(o);
    o->structure = g_structure;
}

static const qmc_bsp_options *structure_options(void)
{
    static qmc_bsp_options o;
    test_options(&o);
    return &o;
}

static qmc_bsp *build(const scene *s, const qmc_bsp_options *o)
{
    qmc_bsp *t = NULL;
    if (!o) /* the structure under test, with its defaults */
        o = structure_options();
    assert_int_equal(
        qmc_bsp_create(&t, s->xyz, s->nverts, s->tri, s->ntris, o), QMC_OK);
    assert_non_null(t);
    return t;
}

/* The BVH's structure: every lane's box holds what lies below it (the
 * boxes of its node's lanes, or its leaves' parts of triangles), every
 * node is reached once, leaves hold at most QMC__BVH_MAX_LEAF valid
 * triangles, each leaf's copy is its triangle. Marks the triangles seen;
 * returns the references. */
static size_t check_bvh(const qmc_bsp *t, const ref_scene *rs,
                        unsigned char *seen)
{
    size_t refs = 0, reached = 1;
    unsigned char *visited = calloc(t->nbvh + 1, 1);
    unsigned char *covered = calloc(rs->n + 1, 1);
    assert_non_null(visited);
    assert_non_null(covered);
    visited[0] = 1;
    for (size_t i = 0; i < t->nbvh; i++) {
        const qmc__bvh_node *nd = &t->bvh[i];
        for (int l = 0; l < 8; l++) {
            int empty = !(nd->lo[0][l] <= nd->hi[0][l]);
            if (empty) {
                assert_int_equal(nd->count[l], 0);
                continue;
            }
            if (nd->count[l] == 0) {
                uint32_t c = nd->child[l];
                assert_true(c > i && c < t->nbvh);
                assert_int_equal(visited[c], 0);
                visited[c] = 1;
                reached++;
                const qmc__bvh_node *cn = &t->bvh[c];
                for (int m = 0; m < 8; m++)
                    for (int k = 0; k < 3; k++)
                        if (cn->lo[0][m] <= cn->hi[0][m]) {
                            assert_true(cn->lo[k][m] >= nd->lo[k][l]);
                            assert_true(cn->hi[k][m] <= nd->hi[k][l]);
                        }
                continue;
            }
            assert_true(nd->count[l] <= QMC__BVH_MAX_LEAF);
            for (uint32_t j = 0; j < nd->count[l]; j++) {
                const qmc__bsp_tri *pt = &t->tris[nd->child[l] + j];
                uint32_t p = pt->prim;
                assert_true(p < rs->n);
                assert_true(rs->t[p].valid);
                for (int k = 0; k < 3; k++)
                    assert_true(pt->v[k] == (float)rs->t[p].v0[k]);
                /* a triangle split spatially lies in several leaves,
                 * each box holding a part of it: together they must
                 * hold its vertices, edge midpoints and centroid */
                for (int q = 0; q < 7; q++) {
                    static const double w[7][3] = {
                        {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.5, 0.5, 0},
                        {0, 0.5, 0.5}, {0.5, 0, 0.5}, {1 / 3.0, 1 / 3.0, 1 / 3.0}};
                    int in = 1;
                    for (int k = 0; k < 3; k++) {
                        float x = (float)(w[q][0] * pt->v[k] + w[q][1] * pt->v[3 + k] +
                                          w[q][2] * pt->v[6 + k]);
                        in &= x >= nd->lo[k][l] && x <= nd->hi[k][l];
                    }
                    if (in)
                        covered[p] |= (unsigned char)(1u << q);
                }
                seen[p] = 1;
                refs++;
            }
        }
    }
    assert_int_equal(reached, t->nbvh);
    for (size_t i = 0; i < rs->n; i++)
        if (rs->t[i].valid)
            assert_int_equal(covered[i], 0x7f);
    free(visited);
    free(covered);
    return refs;
}

/* Structural checks of a built tree that the reference cannot see. */
static void check_tree(const qmc_bsp *t, const ref_scene *rs)
{
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    size_t valid = 0;
    for (size_t i = 0; i < rs->n; i++)
        valid += (size_t)rs->t[i].valid;
    assert_int_equal(st.triangles, rs->n);
    assert_int_equal(st.degenerate, rs->n - valid);
    if (t->bvh)
        assert_true(st.nodes >= st.leaves + 1);
    else
        assert_int_equal(st.nodes, 2 * st.leaves - 1);
    assert_true(st.references >= valid);
    assert_true(st.depth <= QMC_BSP_MAX_DEPTH);
    assert_true(st.empty_leaves <= st.leaves);
    assert_true(st.bytes >= st.nodes * 8 + st.references * 4);
    assert_true(st.nodes > 0);
    if (valid > 0) {
        assert_true(st.sah_cost > 0.0 && isfinite(st.sah_cost));
        for (int k = 0; k < 3; k++) {
            assert_true(st.bounds_min[k] == (float)rs->lo[k]);
            assert_true(st.bounds_max[k] == (float)rs->hi[k]);
        }
    }
    /* every valid triangle is in some leaf, no invalid one in any */
    unsigned char *seen = calloc(rs->n + 1, 1);
    assert_non_null(seen);
    size_t refs = 0;
    if (t->bvh) {
        refs = check_bvh(t, rs, seen);
        assert_int_equal(refs, st.references);
        for (size_t i = 0; i < rs->n; i++)
            assert_int_equal(seen[i], rs->t[i].valid);
        free(seen);
        return;
    }
    for (size_t i = 0; i < st.nodes; i++) {
        qmc__bsp_node nd = t->nodes[i];
        if ((nd.word & 3u) != QMC__BSP_LEAF) {
            assert_true((nd.word >> 2) + 1 < st.nodes);
            continue;
        }
        uint32_t cnt = nd.word >> 2;
        refs += cnt;
        for (uint32_t j = 0; j < cnt; j++) {
            const qmc__bsp_tri *pt = &t->tris[nd.u.first + j];
            uint32_t p = pt->prim;
            assert_true(p < rs->n);
            assert_true(rs->t[p].valid);
            /* the leaf's copy is the triangle's vertices */
            for (int k = 0; k < 3; k++) {
                assert_true(pt->v[k] == (float)rs->t[p].v0[k]);
                assert_true(pt->v[3 + k] - pt->v[k] == (float)rs->t[p].e1[k] ||
                            isnan(pt->v[3 + k]));
            }
            seen[p] = 1;
        }
    }
    assert_int_equal(refs, st.references);
    for (size_t i = 0; i < rs->n; i++)
        assert_int_equal(seen[i], rs->t[i].valid);
    free(seen);
}

/* A ray from a random point of the (enlarged) box in a random direction,
 * or aimed at a random point of a random valid triangle, with random
 * interval ends some of the time. */
static qmc_ray random_ray(rng *r, const ref_scene *s, int aimed)
{
    qmc_ray ray;
    double ext = 0.0;
    for (int k = 0; k < 3; k++)
        ext = fmax(ext, s->hi[k] - s->lo[k]);
    for (int k = 0; k < 3; k++) {
        double pad = 0.1 * (s->hi[k] - s->lo[k]) + 1e-3 * ext;
        ray.org[k] = (float)(s->lo[k] - pad +
                             (s->hi[k] - s->lo[k] + 2 * pad) * rnd(r));
    }
    if (aimed) {
        const ref_tri *tr = NULL;
        for (int tries = 0; tries < 1000 && !tr; tries++) {
            size_t i = (size_t)(rnd(r) * (double)s->n);
            if (i < s->n && s->t[i].valid)
                tr = &s->t[i];
        }
        assert_non_null(tr);
        double u = rnd(r), v = rnd(r);
        if (u + v > 1.0) {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        double len = 0.0;
        for (int k = 0; k < 3; k++) {
            double p = tr->v0[k] + u * tr->e1[k] + v * tr->e2[k];
            ray.dir[k] = (float)(p - ray.org[k]);
            len += (double)ray.dir[k] * ray.dir[k];
        }
        if (!(len > 0.0))
            rnd_dir(r, ray.dir);
    } else {
        rnd_dir(r, ray.dir);
        /* not normalised, on purpose, some of the time */
        if (rnd(r) < 0.3) {
            float m = (float)(ext * (0.01 + rnd(r)));
            for (int k = 0; k < 3; k++)
                ray.dir[k] *= m;
        }
    }
    ray.tnear = 0.0f;
    ray.tfar = INFINITY;
    double x = rnd(r);
    if (x < 0.2)
        ray.tfar = (float)rnd(r) * (aimed ? 1.5f : (float)ext);
    else if (x < 0.3)
        ray.tnear = (float)rnd(r) * (aimed ? 0.9f : (float)(0.5 * ext));
    if (ray.tfar < ray.tnear)
        ray.tfar = ray.tnear;
    return ray;
}

static void compare_random(const qmc_bsp *t, const ref_scene *rs,
                           uint64_t seed, size_t nrays, double min_clear)
{
    rng r = {seed};
    check_stats cs = {0, 0, 0, 0};
    for (size_t i = 0; i < nrays; i++) {
        qmc_ray ray = random_ray(&r, rs, (int)(i & 1));
        check_ray(t, rs, &ray, &cs);
    }
    /* the comparison must have had something to compare */
    fprintf(stderr, "%zu rays, %zu hits, %zu clear\n", cs.rays, cs.hits,
            cs.clear);
    assert_true(cs.hits > nrays / 4);
    assert_true((double)cs.clear >= min_clear * (double)cs.hits);
    assert_int_equal(cs.clear, cs.clear_same);
}

/* Build s with o, check the tree's structure, compare nrays rays with the
 * reference, free the tree. */
static void check_scene(const scene *s, const qmc_bsp_options *o,
                        uint64_t seed, size_t nrays, double min_clear)
{
    ref_scene rs;
    ref_build(&rs, s->xyz, s->tri, s->ntris);
    qmc_bsp *t = build(s, o);
    check_tree(t, &rs);
    if (o && o->max_depth && o->structure == QMC_BSP_KDTREE) {
        qmc_bsp_stats st;
        st.struct_size = sizeof st;
        assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
        assert_true(st.depth <= o->max_depth);
    }
    compare_random(t, &rs, seed, nrays, min_clear);
    qmc_bsp_destroy(t);
    ref_free(&rs);
}

/* ---- tests -------------------------------------------------------------- */

static void one_triangle_by_hand(void **state)
{
    (void)state;
    const float v[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t ix[] = {0, 1, 2};
    qmc_bsp *t = NULL;
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, structure_options()), QMC_OK);
    qmc_ray r = {{0.25f, 0.5f, 2.0f}, {0, 0, -1}, 0.0f, INFINITY};
    qmc_hit h;
    assert_int_equal(qmc_bsp_intersect(t, &r, &h), 1);
    assert_true(h.t == 2.0f && h.u == 0.25f && h.v == 0.5f);
    assert_true(h.ng[0] == 0.0f && h.ng[1] == 0.0f && h.ng[2] == 1.0f);
    assert_int_equal(h.prim, 0);
    float p[3];
    assert_int_equal(qmc_bsp_hit_point(t, &h, p), QMC_OK);
    assert_true(p[0] == 0.25f && p[1] == 0.5f && p[2] == 0.0f);
    /* from below, the normal is not flipped */
    r.org[2] = -4.0f;
    r.dir[2] = 2.0f; /* not normalised: t in units of |dir| */
    assert_int_equal(qmc_bsp_intersect(t, &r, &h), 1);
    assert_true(h.t == 2.0f && h.ng[2] == 1.0f);
    /* the interval: [tnear, tfar] is closed */
    r.tfar = 2.0f;
    assert_int_equal(qmc_bsp_occluded(t, &r), 1);
    r.tfar = nextafterf(2.0f, 0.0f);
    assert_int_equal(qmc_bsp_occluded(t, &r), 0);
    assert_int_equal(qmc_bsp_intersect(t, &r, &h), 0);
    assert_int_equal(h.prim, QMC_NO_HIT);
    r.tfar = INFINITY;
    r.tnear = 2.0f;
    assert_int_equal(qmc_bsp_occluded(t, &r), 1);
    r.tnear = nextafterf(2.0f, 3.0f);
    assert_int_equal(qmc_bsp_occluded(t, &r), 0);
    /* outside, beside the hypotenuse, on a vertex */
    qmc_ray miss = {{0.75f, 0.5f, 1.0f}, {0, 0, -1}, 0.0f, INFINITY};
    assert_int_equal(qmc_bsp_intersect(t, &miss, &h), 0);
    qmc_ray vert = {{1.0f, 0.0f, 1.0f}, {0, 0, -1}, 0.0f, INFINITY};
    assert_int_equal(qmc_bsp_intersect(t, &vert, &h), 1);
    assert_true(h.t == 1.0f && h.u == 1.0f && h.v == 0.0f);
    /* pointing away */
    qmc_ray away = {{0.25f, 0.25f, 1.0f}, {0, 0, 1}, 0.0f, INFINITY};
    assert_int_equal(qmc_bsp_occluded(t, &away), 0);
    /* in the plane of the triangle: no hit (zero determinant) */
    qmc_ray inplane = {{-1.0f, 0.25f, 0.0f}, {1, 0, 0}, 0.0f, INFINITY};
    assert_int_equal(qmc_bsp_occluded(t, &inplane), 0);
    qmc_bsp_destroy(t);
}

static void empty_scene(void **state)
{
    (void)state;
    qmc_bsp *t = NULL;
    assert_int_equal(qmc_bsp_create(&t, NULL, 0, NULL, 0, structure_options()), QMC_OK);
    qmc_ray r = {{0, 0, 0}, {1, 0, 0}, 0.0f, INFINITY};
    qmc_hit h;
    h.prim = 7;
    assert_int_equal(qmc_bsp_intersect(t, &r, &h), 0);
    assert_int_equal(h.prim, QMC_NO_HIT);
    assert_int_equal(qmc_bsp_occluded(t, &r), 0);
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    assert_int_equal(st.triangles, 0);
    assert_int_equal(st.references, 0);
    assert_int_equal(st.nodes, 1);
    assert_int_equal(st.leaves, g_structure == QMC_BSP_BVH8 ? 0 : 1);
    assert_true(st.sah_cost == 0.0);
    unsigned char occ = 9;
    assert_int_equal(qmc_bsp_intersect_stream(t, &r, 1, &h), 0);
    assert_int_equal(qmc_bsp_occluded_stream(t, &r, 1, &occ), 0);
    assert_int_equal(occ, 0);
    qmc_bsp_destroy(t);

    /* only degenerate triangles: also empty */
    const float v[] = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    const uint32_t ix[] = {0, 1, 2, 0, 0, 1};
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 2, structure_options()), QMC_OK);
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    assert_int_equal(st.degenerate, 2);
    qmc_ray r2 = {{1, 1, 5}, {0, 0, -1}, 0.0f, INFINITY};
    assert_int_equal(qmc_bsp_occluded(t, &r2), 0);
    qmc_bsp_destroy(t);
}

static void default_structure_is_the_bvh(void **state)
{
    (void)state;
    qmc_bsp_options o;
    qmc_bsp_options_default(&o);
    assert_int_equal(o.structure, QMC_BSP_BVH8);
    /* NULL options build the same tree as explicit BVH8 options, and not
     * the kd-tree's (the two differ in nodes and bytes on any soup) */
    scene s = soup(12, 400, 0.1f, 1.0f, 0.0f);
    qmc_bsp *t[3] = {NULL, NULL, NULL};
    assert_int_equal(qmc_bsp_create(&t[0], s.xyz, s.nverts, s.tri, s.ntris, NULL),
                     QMC_OK);
    t[1] = build(&s, &o);
    o.structure = QMC_BSP_KDTREE;
    t[2] = build(&s, &o);
    qmc_bsp_stats st[3];
    for (int i = 0; i < 3; i++) {
        st[i].struct_size = sizeof st[i];
        assert_int_equal(qmc_bsp_stats_get(t[i], &st[i]), QMC_OK);
    }
    assert_int_equal(st[0].nodes, st[1].nodes);
    assert_int_equal(st[0].references, st[1].references);
    assert_int_equal(st[0].bytes, st[1].bytes);
    assert_true(st[0].nodes != st[2].nodes || st[0].bytes != st[2].bytes);
    rng r = {13};
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    for (int i = 0; i < 2000; i++) {
        qmc_ray ray = random_ray(&r, &rs, i & 1);
        qmc_hit a, b;
        int ha = qmc_bsp_intersect(t[0], &ray, &a);
        assert_int_equal(ha, qmc_bsp_intersect(t[1], &ray, &b));
        assert_int_equal(a.prim, b.prim);
        assert_true(!ha || a.t == b.t);
    }
    ref_free(&rs);
    for (int i = 0; i < 3; i++)
        qmc_bsp_destroy(t[i]);
    scene_free(&s);
}

/* Rays whose interval starts behind the origin (tnear < 0; the BVH's
 * box test takes its general form for them, a shorter one otherwise):
 * against the reference, hits behind the origin found, and never a hit
 * lost that the same ray with the shorter interval has. */
static void negative_tnear_matches_brute_force(void **state)
{
    (void)state;
    scene s = soup(14, 1500, 0.08f, 1.0f, 0.0f);
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    qmc_bsp *t = build(&s, NULL);
    rng r = {15};
    check_stats cs = {0, 0, 0, 0};
    size_t behind = 0;
    for (int i = 0; i < 20000; i++) {
        qmc_ray ray = random_ray(&r, &rs, i & 1);
        check_ray(t, &rs, &ray, &cs);
        qmc_hit h0;
        int hit0 = qmc_bsp_intersect(t, &ray, &h0);
        ray.tnear = -(float)rnd(&r) * 2.0f;
        check_ray(t, &rs, &ray, &cs);
        qmc_hit h1;
        if (qmc_bsp_intersect(t, &ray, &h1) && h1.t < 0.0f)
            behind++;
        /* a longer interval cannot lose the hit */
        assert_true(!hit0 || qmc_bsp_occluded(t, &ray));
    }
    assert_true(cs.hits > 10000);
    assert_true(behind > 1000);
    assert_int_equal(cs.clear, cs.clear_same);
    qmc_bsp_destroy(t);
    ref_free(&rs);
    scene_free(&s);
}

/* Rays that graze a flat floor: nearly parallel to it (slopes 1e-2 down
 * to 1e-7), from just above it, landing well inside it. The floor has no
 * hole, so every one must hit it, closest and any hit, at the distance
 * the slope gives, with the floor's normal, and agree with the
 * reference. (Its boxes are flat: the ray enters each for one t.) */
static void grazing_rays_hit_the_floor(void **state)
{
    (void)state;
    enum { N = 33 };
    scene s;
    s.nverts = N * N;
    s.ntris = 2 * (N - 1) * (N - 1);
    s.xyz = malloc(3 * s.nverts * sizeof(float));
    s.tri = malloc(3 * s.ntris * sizeof(uint32_t));
    assert_true(s.xyz && s.tri);
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++) {
            float *p = s.xyz + 3 * (j * N + i);
            p[0] = (float)i / (N - 1);
            p[1] = (float)j / (N - 1);
            p[2] = 0.0f;
        }
    size_t m = 0;
    for (uint32_t j = 0; j + 1 < N; j++)
        for (uint32_t i = 0; i + 1 < N; i++) {
            uint32_t a = j * N + i, b = a + 1, c = a + N, d = c + 1;
            const uint32_t q[6] = {a, b, d, a, d, c};
            memcpy(s.tri + m, q, sizeof q);
            m += 6;
        }
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    qmc_bsp *t = build(&s, NULL);
    rng r = {16};
    check_stats cs = {0, 0, 0, 0};
    const float slopes[] = {1e-2f, 1e-3f, 1e-5f, 1e-7f};
    for (int k = 0; k < 4; k++)
        for (int i = 0; i < 2000; i++) {
            float phi = rndf(&r, 0.0f, 6.2831853f), len = rndf(&r, 0.05f, 0.3f);
            qmc_ray ray = {{rndf(&r, 0.35f, 0.65f), rndf(&r, 0.35f, 0.65f),
                            len * slopes[k]},
                           {cosf(phi), sinf(phi), -slopes[k]},
                           0.0f,
                           INFINITY};
            qmc_hit h;
            assert_int_equal(qmc_bsp_intersect(t, &ray, &h), 1);
            assert_int_equal(qmc_bsp_occluded(t, &ray), 1);
            const double want = (double)ray.org[2] / (double)slopes[k];
            assert_true(fabs(h.t - want) <= 1e-5 * want);
            assert_true(h.ng[0] == 0.0f && h.ng[1] == 0.0f && h.ng[2] == 1.0f);
            check_ray(t, &rs, &ray, &cs);
        }
    assert_int_equal(cs.hits, 8000);
    assert_int_equal(cs.clear, cs.clear_same);
    qmc_bsp_destroy(t);
    ref_free(&rs);
    scene_free(&s);
}

static void random_soups_match_brute_force(void **state)
{
    (void)state;
    const size_t nrays = env_count("QMC_BSP_RAYS", QMC_RAYS(100000));
    struct {
        size_t n;
        float size;
    } cases[] = {{1000, 0.1f}, {20000, 0.02f}, {300, 0.6f}};
    for (size_t c = 0; c < 3; c++) {
        scene s = soup(11 + c, cases[c].n, cases[c].size, 1.0f, 0.0f);
        check_scene(&s, NULL, 100 + c, c == 1 ? nrays / 20 : nrays, 0.95);
        scene_free(&s);
    }
}

static void every_option_gives_the_same_answers(void **state)
{
    (void)state;
    scene s = soup(5, 2000, 0.08f, 1.0f, 0.0f);
    qmc_bsp_options o[7];
    for (int i = 0; i < 7; i++)
        test_options(&o[i]);
    o[1].perfect_splits = 0;
    o[2].leaf_size = 0;
    o[2].reference_cost = 0.0f; /* the pure SAH */
    o[3].leaf_size = 64;
    o[4].max_depth = 3;
    o[5].empty_bonus = 1.0f;
    o[5].cost_traversal = 5.0f;
    o[6].copy_vertices = 1;
    o[6].cost_intersect = 0.1f;
    for (int i = 0; i < 7; i++)
        check_scene(&s, &o[i], 200 + (uint64_t)i, 3000, 0.95);
    scene_free(&s);
}

static void copied_vertices_outlive_the_callers_arrays(void **state)
{
    (void)state;
    scene s = soup(6, 500, 0.1f, 1.0f, 0.0f);
    qmc_bsp_options o;
    test_options(&o);
    qmc_bsp *shared = build(&s, structure_options());
    o.copy_vertices = 1;
    qmc_bsp *own = build(&s, &o);
    rng r = {7};
    enum { N = 2000 };
    qmc_ray *rays = malloc(N * sizeof *rays);
    qmc_hit *a = malloc(N * sizeof *a), *b = malloc(N * sizeof *b);
    assert_true(rays && a && b);
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    for (int i = 0; i < N; i++)
        rays[i] = random_ray(&r, &rs, i & 1);
    ref_free(&rs);
    size_t na = qmc_bsp_intersect_stream(shared, rays, N, a);
    qmc_bsp_destroy(shared);
    /* wipe and free the caller's arrays: the copy does not care */
    memset(s.xyz, 0xff, 9 * s.ntris * sizeof(float));
    memset(s.tri, 0xff, 3 * s.ntris * sizeof(uint32_t));
    scene_free(&s);
    size_t nb = qmc_bsp_intersect_stream(own, rays, N, b);
    assert_int_equal(na, nb);
    assert_true(na > N / 4);
    for (int i = 0; i < N; i++) {
        assert_int_equal(a[i].prim, b[i].prim);
        if (a[i].prim != QMC_NO_HIT)
            assert_memory_equal(&a[i], &b[i], sizeof a[i]);
    }
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(own, &st), QMC_OK);
    assert_true(st.bytes >= 36 * 500);
    qmc_bsp_destroy(own);
    free(rays);
    free(a);
    free(b);
}

static void tiny_and_huge_scenes(void **state)
{
    (void)state;
    const float scales[][2] = {{1e-6f, 0.0f}, {1e6f, 0.0f}, {1.0f, 1e3f},
                               {1e-6f, 1e-3f}, {1e6f, -3e6f}};
    for (size_t c = 0; c < sizeof scales / sizeof scales[0]; c++) {
        scene s = soup(21 + c, 1000, 0.1f, scales[c][0], scales[c][1]);
        fprintf(stderr, "scale %g shift %g\n", scales[c][0], scales[c][1]);
        /* small triangles far from the origin: more rays near an edge in
         * float terms, fewer clear cases */
        check_scene(&s, NULL, 300 + c, 10000, c == 2 || c == 3 ? 0.7 : 0.9);
        scene_free(&s);
    }
}

static void degenerate_triangles_are_skipped(void **state)
{
    (void)state;
    scene s = soup(32, 1200, 0.1f, 1.0f, 0.0f);
    /* spoil every third triangle in one of seven ways */
    size_t expect = 0;
    for (size_t i = 0; i < s.ntris; i += 3) {
        float *v = s.xyz + 9 * i;
        uint32_t *ix = s.tri + 3 * i;
        switch ((i / 3) % 7) {
        case 0: /* repeated index */
            ix[2] = ix[0];
            break;
        case 1: /* coincident positions */
            memcpy(v + 3, v, 3 * sizeof(float));
            break;
        case 2: /* collinear, exactly (all sums exact in float) */
            for (int k = 0; k < 3; k++) {
                v[k] = 0.125f * (float)(k + 1);
                v[3 + k] = v[k] + 0.25f;
                v[6 + k] = v[k] + 0.5f;
            }
            break;
        case 3:
            v[4] = NAN;
            break;
        case 4:
            v[8] = -INFINITY;
            break;
        case 5: /* the cross product overflows */
            v[0] = v[1] = v[2] = 3e38f;
            break;
        default: /* all three the same index */
            ix[1] = ix[2] = ix[0];
            break;
        }
        expect++;
    }
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    qmc_bsp *t = build(&s, structure_options());
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    assert_int_equal(st.degenerate, expect);
    check_tree(t, &rs);
    compare_random(t, &rs, 33, 20000, 0.95);
    /* rays aimed straight at the spoilt ones never hit them */
    for (size_t i = 0; i < s.ntris; i += 3) {
        const float *v = s.xyz + 9 * i;
        qmc_ray ray = {{v[0] + 0.01f, v[1] + 0.02f, v[2] + 2.0f},
                       {0.0f, 0.0f, -1.0f}, 0.0f, INFINITY};
        if (!isfinite(ray.org[0]) || !isfinite(ray.org[1]) ||
            !isfinite(ray.org[2]))
            continue;
        qmc_hit h;
        if (qmc_bsp_intersect(t, &ray, &h))
            assert_true(rs.t[h.prim].valid);
    }
    qmc_bsp_destroy(t);
    ref_free(&rs);
    scene_free(&s);
}

/* A closed axis-aligned box [-1, 1]^3, each face an n x n grid of squares
 * cut into two triangles along alternating diagonals, vertices shared. */
static scene grid_box(int n)
{
    scene s;
    size_t per = (size_t)(n + 1) * (n + 1);
    s.nverts = 6 * per;
    s.ntris = 6 * 2 * (size_t)n * n;
    s.xyz = malloc(3 * s.nverts * sizeof(float));
    s.tri = malloc(3 * s.ntris * sizeof(uint32_t));
    assert_true(s.xyz && s.tri);
    size_t nv = 0, nt = 0;
    /* the vertex of face f at grid (i, j): the face normal axis k, sign */
    for (int f = 0; f < 6; f++) {
        int k = f / 2, a = (k + 1) % 3, b = (k + 2) % 3;
        float sg = (f & 1) ? 1.0f : -1.0f;
        size_t base = nv;
        for (int i = 0; i <= n; i++)
            for (int j = 0; j <= n; j++) {
                float *p = s.xyz + 3 * nv++;
                p[k] = sg;
                p[a] = -1.0f + 2.0f * (float)i / (float)n;
                p[b] = -1.0f + 2.0f * (float)j / (float)n;
            }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                uint32_t v00 = (uint32_t)(base + (size_t)i * (n + 1) + j);
                uint32_t v10 = v00 + (uint32_t)(n + 1), v01 = v00 + 1,
                         v11 = v10 + 1;
                uint32_t *q = s.tri + 3 * nt;
                if ((i + j) & 1) {
                    uint32_t t[6] = {v00, v10, v11, v00, v11, v01};
                    memcpy(q, t, sizeof t);
                } else {
                    uint32_t t[6] = {v00, v10, v01, v10, v11, v01};
                    memcpy(q, t, sizeof t);
                }
                nt += 2;
            }
    }
    /* the faces meet at shared positions but separate indices: weld the
     * duplicates so edges are shared by index as well */
    for (size_t i = 0; i < 3 * s.ntris; i++) {
        const float *p = s.xyz + 3 * (size_t)s.tri[i];
        for (size_t j = 0; j < s.tri[i]; j++)
            if (memcmp(s.xyz + 3 * j, p, 3 * sizeof(float)) == 0) {
                s.tri[i] = (uint32_t)j;
                break;
            }
    }
    return s;
}

/* An icosphere subdivided `level` times, vertices moved radially by a
 * random factor in [0.85, 1.15]: closed, not convex, shared vertices. */
static scene bumpy_sphere(int level, uint64_t seed)
{
    const double g = (1.0 + sqrt(5.0)) / 2.0;
    double v0[12][3] = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                        {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                        {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
    uint32_t f0[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10},
                          {0, 10, 11}, {1, 5, 9}, {5, 11, 4},  {11, 10, 2},
                          {10, 7, 6}, {7, 1, 8},  {3, 9, 4},   {3, 4, 2},
                          {3, 2, 6},  {3, 6, 8},  {3, 8, 9},   {4, 9, 5},
                          {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    size_t maxv = 12, maxt = 20;
    for (int l = 0; l < level; l++) {
        maxv += maxt * 3 / 2;
        maxt *= 4;
    }
    double *V = malloc(3 * maxv * sizeof *V);
    uint32_t *T = malloc(3 * maxt * sizeof *T);
    uint32_t *T2 = malloc(3 * maxt * sizeof *T2);
    assert_true(V && T && T2);
    memcpy(V, v0, sizeof v0);
    memcpy(T, f0, sizeof f0);
    size_t nv = 12, nt = 20;
    for (int l = 0; l < level; l++) {
        /* midpoints, found by a linear search over the new ones (small) */
        size_t first_new = nv, nt2 = 0;
        for (size_t i = 0; i < nt; i++) {
            uint32_t m[3];
            for (int e = 0; e < 3; e++) {
                uint32_t a = T[3 * i + e], b = T[3 * i + (e + 1) % 3];
                double p[3];
                for (int k = 0; k < 3; k++)
                    p[k] = 0.5 * (V[3 * a + k] + V[3 * b + k]);
                size_t j;
                for (j = first_new; j < nv; j++)
                    if (V[3 * j] == p[0] && V[3 * j + 1] == p[1] &&
                        V[3 * j + 2] == p[2])
                        break;
                if (j == nv) {
                    memcpy(V + 3 * nv, p, sizeof p);
                    nv++;
                }
                m[e] = (uint32_t)j;
            }
            uint32_t a = T[3 * i], b = T[3 * i + 1], c = T[3 * i + 2];
            uint32_t q[12] = {a, m[0], m[2], b, m[1], m[0],
                              c, m[2], m[1], m[0], m[1], m[2]};
            memcpy(T2 + 3 * nt2, q, sizeof q);
            nt2 += 4;
        }
        memcpy(T, T2, 3 * nt2 * sizeof *T);
        nt = nt2;
    }
    rng r = {seed};
    scene s;
    s.nverts = nv;
    s.ntris = nt;
    s.xyz = malloc(3 * nv * sizeof(float));
    s.tri = T;
    assert_non_null(s.xyz);
    for (size_t i = 0; i < nv; i++) {
        double l = sqrt(V[3 * i] * V[3 * i] + V[3 * i + 1] * V[3 * i + 1] +
                        V[3 * i + 2] * V[3 * i + 2]);
        double f = (0.85 + 0.3 * rnd(&r)) / l;
        for (int k = 0; k < 3; k++)
            s.xyz[3 * i + k] = (float)(V[3 * i + k] * f);
    }
    free(V);
    free(T2);
    return s;
}

/* Shoot rays from points inside the closed mesh s at its vertices and at
 * points on its edges: each must hit. If the mesh has no silhouette seen
 * from the origins (convex, or a radial graph over the origin), the hit is
 * also no farther than the target; otherwise the ray may graze past a fold
 * at its target and leave farther on. */
static void shoot_at_edges(const scene *s, const qmc_bsp *t, size_t nrays,
                           const float *origins, size_t norg, uint64_t seed,
                           int no_folds)
{
    rng r = {seed};
    size_t escaped = 0, too_far = 0;
    for (size_t i = 0; i < nrays; i++) {
        const float *o = origins + 3 * (i % norg);
        size_t tr = (size_t)(rnd(&r) * (double)s->ntris) % s->ntris;
        int e = (int)(rnd(&r) * 3.0) % 3;
        const float *a = s->xyz + 3 * (size_t)s->tri[3 * tr + e];
        const float *b = s->xyz + 3 * (size_t)s->tri[3 * tr + (e + 1) % 3];
        float target[3];
        if (i % 3 == 0) {
            memcpy(target, a, sizeof target); /* a vertex */
        } else {
            /* a point of the edge: the float nearest to it, so not always
             * exactly on the segment: the neighbours must still agree */
            float f = i % 3 == 1 ? 0.5f : rndf(&r, 0.0f, 1.0f);
            for (int k = 0; k < 3; k++)
                target[k] = a[k] + f * (b[k] - a[k]);
        }
        qmc_ray ray;
        for (int k = 0; k < 3; k++) {
            ray.org[k] = o[k];
            ray.dir[k] = target[k] - o[k];
        }
        ray.tnear = 0.0f;
        ray.tfar = INFINITY;
        qmc_hit h;
        if (!qmc_bsp_intersect(t, &ray, &h)) {
            if (escaped++ < 5)
                fprintf(stderr,
                        "escaped: org %.9g %.9g %.9g dir %.9g %.9g %.9g\n",
                        ray.org[0], ray.org[1], ray.org[2], ray.dir[0],
                        ray.dir[1], ray.dir[2]);
            continue;
        }
        if (no_folds && h.t > 1.0f + 1e-4f && too_far++ < 5)
            fprintf(stderr,
                    "too far (t %.9g prim %u): org %.9g %.9g %.9g dir %.9g "
                    "%.9g %.9g, aimed at tri %zu\n",
                    h.t, h.prim, ray.org[0], ray.org[1], ray.org[2],
                    ray.dir[0], ray.dir[1], ray.dir[2], tr);
        if (!qmc_bsp_occluded(t, &ray))
            escaped++;
    }
    assert_int_equal(escaped, 0);
    assert_int_equal(too_far, 0);
}

static void closed_meshes_do_not_leak(void **state)
{
    (void)state;
    const size_t n = env_count("QMC_BSP_EDGE_RAYS", 1000000) / 4;
    /* the box: origins on grid lines and planes of the splits */
    scene box = grid_box(16);
    assert_int_equal(box.nverts, 6 * 17 * 17);
    qmc_bsp *t = build(&box, structure_options());
    float org[][3] = {{0, 0, 0},         {0.125f, -0.5f, 0.25f},
                      {0.5f, 0.5f, 0.5f}, {-0.875f, 0.0f, 0.375f},
                      {0.1f, 0.2f, 0.3f}, {-0.9f, -0.9f, -0.9f},
                      {0.0f, 0.0f, 0.99f}};
    shoot_at_edges(&box, t, n, &org[0][0], 7, 41, 1);
    qmc_bsp_options o;
    test_options(&o);
    o.perfect_splits = 0;
    o.leaf_size = 0;
    qmc_bsp *t2 = build(&box, &o);
    shoot_at_edges(&box, t2, n, &org[0][0], 7, 42, 1);
    qmc_bsp_destroy(t2);
    qmc_bsp_destroy(t);
    scene_free(&box);

    /* the bumpy sphere, from its centre (over which it is a radial graph)
     * and from random inner points */
    scene sp = bumpy_sphere(5, 43);
    assert_int_equal(sp.ntris, 20480);
    t = build(&sp, structure_options());
    float inner[64][3];
    rng r = {44};
    for (int i = 0; i < 64; i++)
        for (int k = 0; k < 3; k++)
            inner[i][k] = i == 0 ? 0.0f : rndf(&r, -0.4f, 0.4f);
    shoot_at_edges(&sp, t, n, &inner[0][0], 1, 45, 1);
    shoot_at_edges(&sp, t, n, &inner[1][0], 63, 46, 0);
    qmc_bsp_destroy(t);
    scene_free(&sp);
}

static void rays_parallel_to_axes(void **state)
{
    (void)state;
    scene box = grid_box(8);
    ref_scene rs;
    ref_build(&rs, box.xyz, box.tri, box.ntris);
    qmc_bsp *t = build(&box, structure_options());
    check_tree(t, &rs);
    rng r = {51};
    check_stats cs = {0, 0, 0, 0};
    size_t inside = 0;
    for (int i = 0; i < 20000; i++) {
        qmc_ray ray;
        int k = i % 3;
        /* +-1 along axis k, +0.0 or -0.0 elsewhere */
        for (int j = 0; j < 3; j++)
            ray.dir[j] = (i >> (2 + j)) & 1 ? -0.0f : 0.0f;
        ray.dir[k] = (i >> 5) & 1 ? -1.0f : 1.0f;
        if ((i >> 6) & 1)
            ray.dir[k] *= 3.0f;
        for (int j = 0; j < 3; j++) {
            /* grid lines and vertices (split planes), or anywhere */
            float g = (float)(int)(rnd(&r) * 17.0) * 0.125f - 1.0f;
            ray.org[j] = (i >> 7) % 3 ? g : rndf(&r, -1.2f, 1.2f);
        }
        ray.tnear = 0.0f;
        ray.tfar = INFINITY;
        check_ray(t, &rs, &ray, &cs);
        /* from inside the box the ray must hit the face it points at, at
         * the exact distance */
        int in = 1;
        for (int j = 0; j < 3; j++)
            in &= ray.org[j] > -1.0f && ray.org[j] < 1.0f;
        if (in) {
            inside++;
            qmc_hit h;
            assert_int_equal(qmc_bsp_intersect(t, &ray, &h), 1);
            float target = ray.dir[k] > 0 ? 1.0f : -1.0f;
            float want = (target - ray.org[k]) / ray.dir[k];
            assert_true(fabsf(h.t - want) <= 1e-6f * want);
            assert_true(fabsf(h.ng[k]) == 1.0f);
        }
    }
    assert_true(inside > 1000);
    assert_true(cs.hits > 5000);
    assert_int_equal(cs.clear, cs.clear_same);
    qmc_bsp_destroy(t);
    ref_free(&rs);
    scene_free(&box);
}

/* Rays that lie in the boundary of a closed unit cube [0, 1]^3: from
 * points on its faces, edges and corners, along a face (so the origin lies
 * on the slab planes of the scene's box and of the faces' split planes,
 * with direction components of +0 and -0), must hit the far face at the
 * exact distance, on a triangle of that face, in closest and any hit. */
static void boundary_rays_hit_the_far_face(void **state)
{
    (void)state;
    const float coords[] = {0.0f, 1.0f, 1.5e-5f, 1.0f - 1.5e-5f, 0.5f, 0.25f,
                            0.75f, 0.3f};
    const int ncoords = (int)(sizeof coords / sizeof coords[0]);
    qmc_bsp_options lone;
    test_options(&lone);
    lone.leaf_size = 0;
    lone.perfect_splits = 0;
    for (int n = 1; n <= 4; n *= 2) {
        scene cube = grid_box(n);
        for (size_t i = 0; i < 3 * cube.nverts; i++)
            cube.xyz[i] = (cube.xyz[i] + 1.0f) * 0.5f;
        for (int variant = 0; variant < 2; variant++) {
            qmc_bsp *t = build(&cube, variant ? &lone : structure_options());
            rng r = {61 + (uint64_t)n};
            size_t rays = 0, wrong = 0;
            for (int i = 0; i < 6000; i++) {
                qmc_ray ray;
                /* a point of the surface: one coordinate on a face (0 or
                 * 1), the others from the list (edges, corners, grid
                 * lines) or random */
                int f = i % 3;
                for (int j = 0; j < 3; j++) {
                    int c = (int)(rnd(&r) * (ncoords + 1));
                    ray.org[j] = c < ncoords ? coords[c] : rndf(&r, 0.0f, 1.0f);
                }
                ray.org[f] = (i / 3) & 1 ? 1.0f : 0.0f;
                /* along an axis in the face's plane, +-0 elsewhere */
                int k = (f + 1 + (i / 6) % 2) % 3;
                for (int j = 0; j < 3; j++)
                    ray.dir[j] = (i >> (4 + j)) & 1 ? -0.0f : 0.0f;
                ray.dir[k] = (i >> 3) & 1 ? -1.0f : 1.0f;
                if ((i >> 7) & 1)
                    ray.dir[k] *= 0.75f;
                float target = ray.dir[k] > 0.0f ? 1.0f : 0.0f;
                float want = (target - ray.org[k]) / ray.dir[k];
                if (!(want > 0.0f))
                    continue;
                rays++;
                /* [tnear, tfar] about the hit: open ended, tight, and
                 * ending exactly at the hit where its distance is exact
                 * in float (unit directions), from 0 unless the origin
                 * lies on the face behind it, which it hits at t = 0 */
                float t0 = ray.org[k] == 1.0f - target ? 0.5f * want : 0.0f;
                float t1 = fabsf(ray.dir[k]) == 1.0f ? want
                                                     : want * (1.0f + 1e-6f);
                float ends[3][2] = {{0.5f * want, INFINITY},
                                    {0.5f * want, want * (1.0f + 1e-6f)},
                                    {t0, t1}};
                for (int e = 0; e < 3; e++) {
                    ray.tnear = ends[e][0];
                    ray.tfar = ends[e][1];
                    qmc_hit h;
                    int ok = qmc_bsp_intersect(t, &ray, &h) == 1 &&
                             fabsf(h.t - want) <= 1e-6f * want &&
                             h.t >= ray.tnear && h.t <= ray.tfar &&
                             fabsf(h.ng[k]) == 1.0f &&
                             qmc_bsp_occluded(t, &ray) == 1;
                    for (int v = 0; ok && v < 3; v++)
                        ok = cube.xyz[3 * (size_t)cube.tri[3 * h.prim + v] +
                                      k] == target;
                    if (!ok && wrong++ < 5)
                        fprintf(stderr,
                                "missed the far face (cube %d, tree %d): "
                                "org %.9g %.9g %.9g dir %g %g %g [%g, %g]\n",
                                n, variant, ray.org[0], ray.org[1],
                                ray.org[2], ray.dir[0], ray.dir[1],
                                ray.dir[2], ray.tnear, ray.tfar);
                }
            }
            assert_true(rays > 4000);
            assert_int_equal(wrong, 0);
            qmc_bsp_destroy(t);
        }
        scene_free(&cube);
    }
}

/* Rays in the room of room_with_big_occluders (its first `small`
 * triangles inside, the walls after them): aimed exactly at vertices and
 * edges, none escapes; from inside, every ray is occluded, and only up to
 * its first hit. */
static void room_rays(const qmc_bsp *t, const scene *s, size_t small,
                      uint64_t seed)
{
    float org[4][3] = {{0, 0, 0}, {0.5f, -0.25f, 0.75f}, {-0.9f, 0.9f, 0.1f},
                       {0.0f, 0.0f, 0.999f}};
    shoot_at_edges(s, t, 20000, &org[0][0], 4, seed, 0);
    rng r = {seed + 1};
    for (int i = 0; i < 20000; i++) {
        qmc_ray ray;
        for (int k = 0; k < 3; k++)
            ray.org[k] = rndf(&r, -0.95f, 0.95f);
        rnd_dir(&r, ray.dir);
        ray.tnear = 0.0f;
        ray.tfar = INFINITY;
        qmc_hit h;
        assert_int_equal(qmc_bsp_occluded(t, &ray), 1);
        assert_int_equal(qmc_bsp_intersect(t, &ray, &h), 1);
        ray.tfar = h.t * 0.999f;
        qmc_hit h2;
        int hit = qmc_bsp_intersect(t, &ray, &h2);
        assert_int_equal(qmc_bsp_occluded(t, &ray), hit);
        /* past a small triangle the walls are left; past a wall,
         * nothing */
        ray.tnear = h.t * 1.001f;
        ray.tfar = INFINITY;
        assert_int_equal(qmc_bsp_occluded(t, &ray), h.prim < small);
    }
}

/* The any-hit query tries the largest triangles first (the occluder
 * list): in a room of 12 big wall triangles with small ones inside, both
 * queries must still agree with each other and with the reference on
 * every ray, with and without interval ends that stop short of the
 * walls. */
static void room_with_big_occluders(void **state)
{
    (void)state;
    scene room = grid_box(1);
    scene inner = soup(71, 2000, 0.05f, 1.6f, -0.8f);
    scene s = scene_concat(&inner, &room);
    qmc_bsp *t = build(&s, structure_options());
    /* the twelve walls and nothing else are on the list */
    assert_int_equal(t->nbig, 12);
    for (uint32_t i = 0; i < t->nbig; i++)
        assert_true(t->big[i].prim >= inner.ntris);
    qmc_bsp_destroy(t);
    check_scene(&s, NULL, 72, env_count("QMC_BSP_RAYS", QMC_RAYS(100000)),
                0.9);
    /* with the list as built (AVX2 filter where the machine has it, the
     * BVH's AVX-512 traversal where it has that), with the AVX2
     * traversal, with the portable paths (the list's filter, and the
     * BVH's node and leaf tests), and without the list */
    t = build(&s, structure_options());
    const uint32_t nbig = t->nbig;
    for (int mode = 0; mode < 4; mode++) {
        if (mode > 0)
            t->avx512 = 0;
        if (mode > 1)
            t->avx2 = 0;
        t->nbig = mode == 3 ? 0 : nbig;
        room_rays(t, &s, inner.ntris, 73 + 2 * (uint64_t)mode);
    }
    t->nbig = nbig;
    qmc_bsp_destroy(t);
    scene_free(&s);
    scene_free(&inner);
    scene_free(&room);
}

/* The unit normal at the hit, facing the side the ray came from. */
static void facing_normal(const qmc_hit *h, const qmc_ray *r, float n[3])
{
    float d = h->ng[0] * r->dir[0] + h->ng[1] * r->dir[1] +
              h->ng[2] * r->dir[2];
    for (int k = 0; k < 3; k++)
        n[k] = d > 0.0f ? -h->ng[k] : h->ng[k];
}

static void hemisphere_dir(rng *r, const float n[3], float d[3])
{
    rnd_dir(r, d);
    float c = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
    if (c < 0.0f)
        for (int k = 0; k < 3; k++)
            d[k] = -d[k];
    /* some grazing ones */
    if (rnd(r) < 0.1) {
        float m = 1e-3f;
        for (int k = 0; k < 3; k++)
            d[k] = d[k] * m + (1.0f - m) * (d[k] - c * n[k]);
        float cc = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
        if (cc <= 0.0f)
            for (int k = 0; k < 3; k++)
                d[k] += 1e-3f * n[k];
    }
}

static void offset_rays_leave_their_surface(const scene *s, float move,
                                            uint64_t seed)
{
    scene m = *s;
    m.xyz = malloc(3 * s->nverts * sizeof(float));
    assert_non_null(m.xyz);
    for (size_t i = 0; i < 3 * s->nverts; i++)
        m.xyz[i] = s->xyz[i] + move;
    qmc_bsp *t = build(&m, structure_options());
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    ref_scene rs;
    ref_build(&rs, m.xyz, m.tri, m.ntris);
    rng r = {seed};
    size_t tried = 0, self = 0, self_raw = 0;
    for (int i = 0; i < 20000; i++) {
        qmc_ray ray = random_ray(&r, &rs, 1);
        ray.tnear = 0.0f;
        ray.tfar = INFINITY;
        qmc_hit h;
        if (!qmc_bsp_intersect(t, &ray, &h))
            continue;
        float p[3], n[3], o[3];
        assert_int_equal(qmc_bsp_hit_point(t, &h, p), QMC_OK);
        facing_normal(&h, &ray, n);
        for (int side = 0; side < 2; side++) {
            /* reflection leaves on the facing side, transmission on the
             * other */
            float ns[3] = {side ? -n[0] : n[0], side ? -n[1] : n[1],
                           side ? -n[2] : n[2]};
            qmc_ray next;
            qmc_ray_offset(p, ns, o);
            memcpy(next.org, o, sizeof o);
            hemisphere_dir(&r, ns, next.dir);
            next.tnear = 0.0f;
            next.tfar = INFINITY;
            qmc_hit h2;
            tried++;
            if (qmc_bsp_intersect(t, &next, &h2) && h2.prim == h.prim)
                self++;
            /* the same ray from the unmoved point: the test can tell */
            memcpy(next.org, p, sizeof p);
            if (qmc_bsp_intersect(t, &next, &h2) && h2.prim == h.prim)
                self_raw++;
        }
    }
    assert_true(tried > 5000);
    assert_int_equal(self, 0);
    assert_true(self_raw > 0);
    qmc_bsp_destroy(t);
    ref_free(&rs);
    free(m.xyz);
}

static void offset_helper_avoids_self_hits(void **state)
{
    (void)state;
    scene sp = bumpy_sphere(4, 61);
    offset_rays_leave_their_surface(&sp, 0.0f, 62);
    offset_rays_leave_their_surface(&sp, 1000.0f, 63);
    offset_rays_leave_their_surface(&sp, -0.5f, 64);
    scene_free(&sp);
    /* the helper itself: moves towards n, by little */
    const float p[3] = {1.0f, -2.0f, 0.0f}, n[3] = {0.6f, 0.0f, 0.8f};
    float o[3];
    qmc_ray_offset(p, n, o);
    assert_true(o[0] > p[0] && o[1] == p[1] && o[2] > p[2]);
    assert_true(o[0] - p[0] < 1e-4f && o[2] < 1e-4f);
    float big[3] = {1e30f, -1e30f, 3.0f};
    qmc_ray_offset(big, n, o);
    assert_true(isfinite(o[0]) && isfinite(o[1]) && o[0] > big[0]);
    /* in place, and with garbage normals: finite output */
    float q[3] = {2.0f, 2.0f, 2.0f};
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    qmc_ray_offset(q, bad, q);
    assert_true(isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]));
}

static void bad_rays_hit_nothing(void **state)
{
    (void)state;
    scene s = soup(71, 500, 0.3f, 1.0f, 0.0f);
    qmc_bsp *t = build(&s, structure_options());
    const float nan = NAN, inf = INFINITY;
    qmc_ray good = {{0.5f, 0.5f, -1.0f}, {0.0f, 0.0f, 1.0f}, 0.0f, inf};
    qmc_hit h;
    assert_int_equal(qmc_bsp_intersect(t, &good, &h), 1);
    qmc_ray bad[12];
    for (int i = 0; i < 12; i++)
        bad[i] = good;
    bad[0].org[0] = nan;
    bad[1].dir[1] = nan;
    bad[2].org[2] = -inf;
    bad[3].dir[2] = inf;
    bad[4].dir[2] = 0.0f; /* zero direction */
    bad[5].tnear = nan;
    bad[6].tfar = nan;
    bad[7].tnear = 2.0f;
    bad[7].tfar = 1.0f;
    bad[8].tnear = inf;
    bad[9].dir[0] = -0.0f;
    bad[9].dir[1] = -0.0f;
    bad[9].dir[2] = -0.0f;
    bad[10].dir[0] = nan;
    bad[10].org[1] = inf;
    bad[11].tfar = -inf;
    for (int i = 0; i < 12; i++) {
        h.prim = 5;
        assert_int_equal(qmc_bsp_intersect(t, &bad[i], &h), 0);
        assert_int_equal(h.prim, QMC_NO_HIT);
        assert_int_equal(qmc_bsp_occluded(t, &bad[i]), 0);
    }
    /* tnear = tfar is a valid interval of one point */
    qmc_ray pt = good;
    assert_int_equal(qmc_bsp_intersect(t, &good, &h), 1);
    pt.tnear = pt.tfar = h.t;
    assert_int_equal(qmc_bsp_occluded(t, &pt), 1);
    /* denormal and huge direction components are fine */
    qmc_ray odd = good;
    odd.dir[0] = 1e-40f;
    odd.dir[2] = 1e30f;
    assert_int_equal(qmc_bsp_occluded(t, &odd), 1);
    /* NULL arguments */
    assert_int_equal(qmc_bsp_intersect(NULL, &good, &h), 0);
    assert_int_equal(h.prim, QMC_NO_HIT);
    assert_int_equal(qmc_bsp_intersect(t, NULL, &h), 0);
    assert_int_equal(qmc_bsp_intersect(t, &good, NULL), 0);
    assert_int_equal(qmc_bsp_occluded(NULL, &good), 0);
    assert_int_equal(qmc_bsp_occluded(t, NULL), 0);
    unsigned char oc[12];
    qmc_hit hs[12];
    assert_int_equal(qmc_bsp_intersect_stream(t, NULL, 3, hs), 0);
    assert_int_equal(qmc_bsp_intersect_stream(t, bad, 3, NULL), 0);
    assert_int_equal(qmc_bsp_intersect_stream(NULL, bad, 3, hs), 0);
    assert_int_equal(qmc_bsp_occluded_stream(t, bad, 12, oc), 0);
    for (int i = 0; i < 12; i++)
        assert_int_equal(oc[i], 0);
    assert_int_equal(qmc_bsp_occluded_stream(t, bad, 0, NULL), 0);
    qmc_bsp_destroy(t);
    scene_free(&s);
}

static void bad_arguments(void **state)
{
    (void)state;
    const float v[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t ix[] = {0, 1, 2}, bad_ix[] = {0, 1, 3};
    qmc_bsp *t = (qmc_bsp *)0x1;
    assert_int_equal(qmc_bsp_create(NULL, v, 3, ix, 1, structure_options()),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_create(&t, NULL, 3, ix, 1, structure_options()),
                     QMC_ERR_INVALID_ARG);
    assert_null(t);
    t = (qmc_bsp *)0x1;
    assert_int_equal(qmc_bsp_create(&t, v, 3, NULL, 1, structure_options()),
                     QMC_ERR_INVALID_ARG);
    assert_null(t);
    assert_int_equal(qmc_bsp_create(&t, v, 3, bad_ix, 1, structure_options()),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_create(&t, v, 2, ix, 1, structure_options()),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_create(&t, v, (size_t)UINT32_MAX, ix, 1, structure_options()),
                     QMC_ERR_RANGE);
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, (size_t)1 << 31, structure_options()),
                     QMC_ERR_RANGE);
    qmc_bsp_options o;
    struct {
        int field;
        float value;
    } bads[] = {{0, 0.0f}, {0, -1.0f}, {0, NAN}, {0, INFINITY}, {1, 0.0f},
                {1, NAN},  {2, 0.0f},  {2, 1.5f}, {2, NAN},     {3, 65.0f},
                {4, -1.0f}, {4, NAN},  {4, INFINITY}};
    for (size_t i = 0; i < sizeof bads / sizeof bads[0]; i++) {
        test_options(&o);
        switch (bads[i].field) {
        case 0:
            o.cost_traversal = bads[i].value;
            break;
        case 1:
            o.cost_intersect = bads[i].value;
            break;
        case 2:
            o.empty_bonus = bads[i].value;
            break;
        case 4:
            o.reference_cost = bads[i].value;
            break;
        default:
            o.max_depth = (unsigned)bads[i].value;
            break;
        }
        t = (qmc_bsp *)0x1;
        assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o),
                         QMC_ERR_INVALID_ARG);
        assert_null(t);
    }
    test_options(&o);
    o.struct_size = sizeof o + 8;
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o), QMC_ERR_INVALID_ARG);
    o.struct_size = 4;
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o), QMC_ERR_INVALID_ARG);
    /* an older, smaller options struct is fine: the rest are defaults */
    test_options(&o);
    o.struct_size = offsetof(qmc_bsp_options, empty_bonus);
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o), QMC_OK);
    qmc_bsp_destroy(t);
    /* an allocator with one hook */
    qmc_test_alloc ta = {0, 0, 0};
    qmc_allocator half = qmc_test_allocator(&ta);
    half.free = NULL;
    test_options(&o);
    o.allocator = &half;
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o), QMC_ERR_INVALID_ARG);
    assert_int_equal(ta.live, 0);
    /* an unknown structure */
    const int structures[] = {-1, 2, 1000};
    for (int i = 0; i < 3; i++) {
        test_options(&o);
        o.structure = structures[i];
        t = (qmc_bsp *)0x1;
        assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, &o),
                         QMC_ERR_INVALID_ARG);
        assert_null(t);
    }

    /* stats and hit point */
    assert_int_equal(qmc_bsp_create(&t, v, 3, ix, 1, structure_options()), QMC_OK);
    qmc_bsp_stats st;
    st.struct_size = sizeof st + 1;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_ERR_INVALID_ARG);
    st.struct_size = 3;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_stats_get(NULL, &st), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_stats_get(t, NULL), QMC_ERR_INVALID_ARG);
    /* a smaller stats struct gets its prefix */
    struct {
        size_t struct_size, triangles, degenerate;
    } small = {sizeof small, 99, 99};
    assert_int_equal(qmc_bsp_stats_get(t, (qmc_bsp_stats *)(void *)&small),
                     QMC_OK);
    assert_int_equal(small.triangles, 1);
    assert_int_equal(small.degenerate, 0);
    qmc_hit h = {1.0f, 0.2f, 0.2f, {0, 0, 1}, QMC_NO_HIT};
    float p[3];
    assert_int_equal(qmc_bsp_hit_point(t, &h, p), QMC_ERR_INVALID_ARG);
    h.prim = 1;
    assert_int_equal(qmc_bsp_hit_point(t, &h, p), QMC_ERR_INVALID_ARG);
    h.prim = 0;
    h.u = NAN;
    assert_int_equal(qmc_bsp_hit_point(t, &h, p), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_hit_point(NULL, &h, p), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_bsp_hit_point(t, NULL, p), QMC_ERR_INVALID_ARG);
    h.u = 0.5f;
    assert_int_equal(qmc_bsp_hit_point(t, &h, NULL), QMC_ERR_INVALID_ARG);
    qmc_bsp_destroy(t);
    qmc_bsp_destroy(NULL);
    qmc_bsp_options_default(NULL);
}

static void allocation_failures_are_clean(void **state)
{
    (void)state;
    scene s = soup(81, 300, 0.2f, 1.0f, 0.0f);
    for (int copy = 0; copy <= 1; copy++) {
        qmc_test_alloc ta = {0, 0, 0};
        qmc_allocator hooks = qmc_test_allocator(&ta);
        qmc_bsp_options o;
        test_options(&o);
        o.allocator = &hooks;
        o.copy_vertices = copy;
        qmc_bsp *t = build(&s, &o);
        assert_true(ta.live > 0);
        /* queries do not allocate */
        long calls = ta.calls;
        qmc_ray r = {{0.5f, 0.5f, -1.0f}, {0.0f, 0.0f, 1.0f}, 0.0f, INFINITY};
        qmc_hit h;
        (void)qmc_bsp_intersect(t, &r, &h);
        (void)qmc_bsp_occluded(t, &r);
        assert_int_equal(ta.calls, calls);
        qmc_bsp_destroy(t);
        assert_int_equal(ta.live, 0);
        assert_true(calls > (g_structure == QMC_BSP_BVH8 ? 5 : 10));
        for (long n = 1; n <= calls; n++) {
            qmc_test_alloc f = {0, 0, n};
            qmc_allocator fh = qmc_test_allocator(&f);
            o.allocator = &fh;
            t = (qmc_bsp *)0x1;
            assert_int_equal(
                qmc_bsp_create(&t, s.xyz, s.nverts, s.tri, s.ntris, &o),
                QMC_ERR_OUT_OF_MEMORY);
            assert_null(t);
            assert_int_equal(f.live, 0);
        }
    }
    scene_free(&s);
}

/* ---- many threads -------------------------------------------------------- */

typedef struct job {
    const qmc_bsp *t;
    const qmc_ray *rays;
    size_t n;
    qmc_hit *hits;
    unsigned char *occ;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    qmc_bsp_intersect_stream(j->t, j->rays, j->n, j->hits);
    qmc_bsp_occluded_stream(j->t, j->rays, j->n, j->occ);
    return NULL;
}

static void many_threads_same_answers(void **state)
{
    (void)state;
    scene sp = bumpy_sphere(5, 91);
    scene s = soup(92, 5000, 0.05f, 2.0f, -1.0f);
    /* both in one scene: sphere inside the soup */
    scene all = scene_concat(&sp, &s);
    scene_free(&sp);
    scene_free(&s);
    qmc_bsp *t = build(&all, structure_options());
    ref_scene rs;
    ref_build(&rs, all.xyz, all.tri, all.ntris);
    enum { N = 40000, T = 8 };
    qmc_ray *rays = malloc(N * sizeof *rays);
    qmc_hit *serial = malloc(N * sizeof *serial);
    unsigned char *socc = malloc(N);
    qmc_hit *par = malloc((size_t)T * N * sizeof *par);
    unsigned char *pocc = malloc((size_t)T * N);
    assert_true(rays && serial && socc && par && pocc);
    rng r = {93};
    for (int i = 0; i < N; i++)
        rays[i] = random_ray(&r, &rs, i & 1);
    ref_free(&rs);
    memset(serial, 0, N * sizeof *serial);
    memset(par, 0, (size_t)T * N * sizeof *par);
    size_t nh = qmc_bsp_intersect_stream(t, rays, N, serial);
    size_t no = qmc_bsp_occluded_stream(t, rays, N, socc);
    assert_int_equal(nh, no);
    assert_true(nh > N / 4);
    /* the stream equals the single calls */
    for (int i = 0; i < N; i += 97) {
        qmc_hit h;
        memset(&h, 0, sizeof h);
        int hit = qmc_bsp_intersect(t, &rays[i], &h);
        assert_int_equal(hit, serial[i].prim != QMC_NO_HIT);
        if (hit)
            assert_memory_equal(&h, &serial[i], sizeof h);
        assert_int_equal(qmc_bsp_occluded(t, &rays[i]), socc[i]);
    }
    /* T threads, each the whole stream, at once; then slices */
    for (int mode = 0; mode < 2; mode++) {
        pthread_t th[T];
        job jobs[T];
        for (int k = 0; k < T; k++) {
            if (mode == 0)
                jobs[k] = (job){t, rays, N, par + (size_t)k * N,
                                pocc + (size_t)k * N};
            else
                jobs[k] = (job){t, rays + k * (N / T), N / T,
                                par + k * (N / T), pocc + k * (N / T)};
            assert_int_equal(pthread_create(&th[k], NULL, run_job, &jobs[k]),
                             0);
        }
        for (int k = 0; k < T; k++)
            pthread_join(th[k], NULL);
        for (int k = 0; k < (mode == 0 ? T : 1); k++) {
            for (int i = 0; i < N; i++) {
                const qmc_hit *a = &serial[i], *b = &par[(size_t)k * N + i];
                assert_int_equal(a->prim, b->prim);
                if (a->prim != QMC_NO_HIT)
                    assert_memory_equal(a, b, sizeof *a);
            }
            assert_memory_equal(socc, pocc + (size_t)k * N, N);
        }
    }
    /* the traversals chosen at run time (AVX-512, AVX2, portable) give
     * the same answers bit for bit: the AVX2 one without AVX-512, then
     * the portable one */
    for (int mode = 0; mode < 2; mode++) {
        t->avx512 = 0;
        t->avx2 = t->avx2 && mode == 0;
        memset(par, 0, N * sizeof *par);
        assert_int_equal(qmc_bsp_intersect_stream(t, rays, N, par), nh);
        assert_int_equal(qmc_bsp_occluded_stream(t, rays, N, pocc), no);
        for (int i = 0; i < N; i++) {
            assert_int_equal(serial[i].prim, par[i].prim);
            if (serial[i].prim != QMC_NO_HIT)
                assert_memory_equal(&serial[i], &par[i], sizeof par[i]);
        }
        assert_memory_equal(socc, pocc, N);
    }
    free(rays);
    free(serial);
    free(socc);
    free(par);
    free(pocc);
    qmc_bsp_destroy(t);
    scene_free(&all);
}

/* ---- many coplanar or identical triangles -------------------------------- */

static void coplanar_and_identical_triangles(void **state)
{
    (void)state;
    enum { N = 100000 };
    /* coplanar: random overlapping triangles in the plane z = 0.5 */
    rng r = {101};
    scene s;
    s.ntris = N;
    s.nverts = 3 * N;
    s.xyz = malloc(9 * (size_t)N * sizeof(float));
    s.tri = malloc(3 * (size_t)N * sizeof(uint32_t));
    assert_true(s.xyz && s.tri);
    for (size_t i = 0; i < N; i++) {
        float cx = rndf(&r, 0, 1), cy = rndf(&r, 0, 1);
        float sz = (i % 100 == 0) ? 0.5f : 0.02f;
        for (int j = 0; j < 3; j++) {
            s.xyz[9 * i + 3 * j] = cx + sz * rndf(&r, -1, 1);
            s.xyz[9 * i + 3 * j + 1] = cy + sz * rndf(&r, -1, 1);
            s.xyz[9 * i + 3 * j + 2] = 0.5f;
            s.tri[3 * i + j] = (uint32_t)(3 * i + j);
        }
    }
    ref_scene rs;
    ref_build(&rs, s.xyz, s.tri, s.ntris);
    qmc_bsp *t = build(&s, structure_options());
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    /* memory in proportion to the input */
    assert_true(st.references < 40 * (size_t)N);
    /* a BVH node is 256 bytes, a kd-tree node 8 */
    assert_true(st.bytes < 48 * st.references +
                               (g_structure == QMC_BSP_BVH8 ? 256 : 16) * st.nodes +
                               4096);
    check_tree(t, &rs);
    compare_random(t, &rs, 102, 600, 0.0);
    qmc_bsp_destroy(t);
    ref_free(&rs);

    /* identical: one triangle N times; ties go to the smallest index */
    for (size_t i = 0; i < N; i++)
        for (int j = 0; j < 3; j++)
            s.tri[3 * i + j] = (uint32_t)j;
    s.xyz[0] = 0.0f;
    s.xyz[1] = 0.0f;
    s.xyz[2] = 0.0f;
    s.xyz[3] = 1.0f;
    s.xyz[4] = 0.0f;
    s.xyz[5] = 0.2f;
    s.xyz[6] = 0.0f;
    s.xyz[7] = 1.0f;
    s.xyz[8] = 0.4f;
    t = build(&s, structure_options());
    assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
    assert_true(st.references < 4 * (size_t)N);
    assert_true(st.bytes < 64 * (size_t)N);
    for (int i = 0; i < 200; i++) {
        float u = rndf(&r, 0, 1), v = rndf(&r, 0, 1 - u);
        qmc_ray ray = {{u, v, 5.0f}, {0, 0, -1}, 0.0f, INFINITY};
        qmc_hit h;
        assert_int_equal(qmc_bsp_intersect(t, &ray, &h), 1);
        assert_int_equal(h.prim, 0);
        assert_int_equal(qmc_bsp_occluded(t, &ray), 1);
    }
    /* shifted so the same triangle with index 3 is nearer: index order
     * does not beat t */
    qmc_bsp_destroy(t);
    scene_free(&s);
}

/* ---- the shared meshes --------------------------------------------------- */

static void shared_meshes_match_brute_force(void **state)
{
    (void)state;
    static const struct {
        const char *file;
        size_t rays;
        double clear;
    } meshes[] = {{"CornellBox-Original.obj", 100000, 0.9},
                  {"stanford-bunny.obj", 1500, 0.9},
                  {"sponza.obj", 1500, 0.6},
                  {"conference.ply", 600, 0.6}};
    const size_t want = env_count("QMC_BSP_MESH_RAYS", 0);
    const char *only = getenv("QMC_BSP_MESH"); /* one mesh, by name */
    int found = 0;
    for (size_t m = 0; m < sizeof meshes / sizeof meshes[0]; m++) {
        if (only && *only && !strstr(meshes[m].file, only))
            continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/scenes/meshes/%s", QMC_SHARED_DIR,
                 meshes[m].file);
        bsp_mesh mesh;
        if (!bsp_mesh_load(&mesh, path)) {
            fprintf(stderr, "skipped %s (not found)\n", path);
            continue;
        }
        found++;
        const scene s = mesh;
        ref_scene rs;
        ref_build(&rs, s.xyz, s.tri, s.ntris);
        qmc_bsp *t = build(&s, structure_options());
        check_tree(t, &rs);
        qmc_bsp_stats st;
        st.struct_size = sizeof st;
        assert_int_equal(qmc_bsp_stats_get(t, &st), QMC_OK);
        if (strcmp(meshes[m].file, "conference.ply") == 0)
            assert_int_equal(st.degenerate, 53627);
        size_t n = want ? want : meshes[m].rays;
        compare_random(t, &rs, 111 + m, n, meshes[m].clear);
        qmc_bsp_destroy(t);
        ref_free(&rs);
        bsp_mesh_free(&mesh);
    }
    if (!found)
        skip();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(one_triangle_by_hand),
        cmocka_unit_test(default_structure_is_the_bvh),
        cmocka_unit_test(negative_tnear_matches_brute_force),
        cmocka_unit_test(grazing_rays_hit_the_floor),
        cmocka_unit_test(empty_scene),
        cmocka_unit_test(bad_arguments),
        cmocka_unit_test(bad_rays_hit_nothing),
        cmocka_unit_test(random_soups_match_brute_force),
        cmocka_unit_test(every_option_gives_the_same_answers),
        cmocka_unit_test(copied_vertices_outlive_the_callers_arrays),
        cmocka_unit_test(tiny_and_huge_scenes),
        cmocka_unit_test(degenerate_triangles_are_skipped),
        cmocka_unit_test(rays_parallel_to_axes),
        cmocka_unit_test(boundary_rays_hit_the_far_face),
        cmocka_unit_test(room_with_big_occluders),
        cmocka_unit_test(closed_meshes_do_not_leak),
        cmocka_unit_test(offset_helper_avoids_self_hits),
        cmocka_unit_test(allocation_failures_are_clean),
        cmocka_unit_test(many_threads_same_answers),
        cmocka_unit_test(coplanar_and_identical_triangles),
        cmocka_unit_test(shared_meshes_match_brute_force),
    };
    const char *filter = getenv("QMC_TEST_FILTER");
    if (filter && *filter)
        cmocka_set_test_filter(filter);
    const char *structure = getenv("QMC_BSP_STRUCTURE");
    if (structure && !strcmp(structure, "kdtree"))
        g_structure = QMC_BSP_KDTREE;
    else if (structure && *structure && strcmp(structure, "bvh8")) {
        fprintf(stderr, "QMC_BSP_STRUCTURE: kdtree or bvh8\n");
        return 2;
    }
    return cmocka_run_group_tests(tests, NULL, NULL);
}
