/*
 * Surface elements at a chosen resolution: the original faces of a scene
 * split into bilinear grids (planar convex quadrilaterals) and barycentric
 * lattices (the triangles of every other face), with one segment count
 * per class of tied edges (opposite edges of a quadrilateral, the three
 * edges of a triangle, equal edges of different faces), so that a shared
 * edge is split at the same points by every face that uses it.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "scene/scene_internal.h"

#define QMC__MAX_INDEX 0xFFFFFFFEu

size_t qmc__cells(double len, double size)
{
    if (!(size > 0.0))
        return 1;
    double k = ceil(len / size * (1.0 - 1e-12));
    if (!(k >= 1.0))
        return 1;
    if (k > QMC__MAX_CELLS)
        return 0;
    return (size_t)k;
}

void qmc_scene_mesh_options_default(qmc_scene_mesh_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->conforming = 1;
}

/* ---- small geometry ------------------------------------------------- */

static double dist3(const double *a, const double *b)
{
    double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* |(b - a) x (c - a)|: twice the area of triangle abc. */
static double cross_len(const double *a, const double *b, const double *c)
{
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, x[3];
    cross3(e1, e2, x);
    return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
}

static int lex_less(const double *p, const double *q)
{
    if (p[0] != q[0])
        return p[0] < q[0];
    if (p[1] != q[1])
        return p[1] < q[1];
    return p[2] < q[2];
}

/* Point i of n segments from a to b, the same bits whichever way round
 * the edge is given: always evaluated from its lexicographically smaller
 * end point, end points exact. */
static void edge_point(const double *a, const double *b, size_t i, size_t n,
                       double out[3])
{
    if (i == 0 || i == n) {
        memcpy(out, i ? b : a, 3 * sizeof(double));
        return;
    }
    if (lex_less(b, a)) {
        const double *t = a;
        a = b;
        b = t;
        i = n - i;
    }
    double wa = (double)(n - i), wb = (double)i, d = (double)n;
    for (int k = 0; k < 3; k++)
        out[k] = (wa * a[k] + wb * b[k]) / d;
}

/* Bilinear point of the quad c0 c1 c2 c3 at (i/nu, j/nv), integer weights
 * and one division. */
static void grid_point(const double *c, size_t i, size_t j, size_t nu,
                       size_t nv, double out[3])
{
    double w0 = (double)(nu - i) * (double)(nv - j),
           w1 = (double)i * (double)(nv - j), w2 = (double)i * (double)j,
           w3 = (double)(nu - i) * (double)j, d = (double)nu * (double)nv;
    for (int k = 0; k < 3; k++)
        out[k] =
            (w0 * c[k] + w1 * c[3 + k] + w2 * c[6 + k] + w3 * c[9 + k]) / d;
}

/* A planar convex quadrilateral (within rounding), not degenerate: it can
 * be meshed as a bilinear grid of planar convex cells. */
static int convex_quad(const double *c)
{
    double n[3] = {0, 0, 0}, x[4][3];
    for (int i = 0; i < 4; i++) {
        const double *p = c + 3 * i, *q = c + 3 * ((i + 1) % 4),
                     *r = c + 3 * ((i + 3) % 4);
        double e1[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
        double e2[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
        x[i][0] = e1[1] * e2[2] - e1[2] * e2[1];
        x[i][1] = e1[2] * e2[0] - e1[0] * e2[2];
        x[i][2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int k = 0; k < 3; k++)
            n[k] += x[i][k];
    }
    double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(nl > 0.0))
        return 0;
    for (int i = 0; i < 4; i++) {
        /* every corner turns the same way, and by the same normal */
        double d = (x[i][0] * n[0] + x[i][1] * n[1] + x[i][2] * n[2]) / nl;
        double l =
            sqrt(x[i][0] * x[i][0] + x[i][1] * x[i][1] + x[i][2] * x[i][2]);
        if (!(d > 0.0) || d < (1.0 - 1e-9) * l)
            return 0;
    }
    return 1;
}

/* ---- the plan: pieces, edge slots, classes --------------------------- */

enum { PIECE_QUAD, PIECE_TRIS, PIECE_HOST };

typedef struct {
    uint32_t a, b;  /* end points: indices into src->fpts */
    uint32_t item;  /* the face it belongs to */
} slot;

typedef struct {
    double edge, area;
    int conforming;
} mesh_param;

typedef struct {
    const qmc_scene *src;
    qmc_scene *dst; /* receives the geometry; its scratch triangulates */
    size_t nitems;
    unsigned char *kind;
    size_t *slot0; /* first slot of item i; nitems + 1 entries */
    size_t *tri0;  /* first triangle of item i in tri; nitems + 1 */
    uint32_t *tri; /* triangles of PIECE_TRIS faces, face-local corners */
    size_t ntri, cap_tri;
    slot *sl;
    size_t ns, cap_s;
    uint32_t *root; /* class of every slot (union-find, then compressed) */
    double *lmax;   /* per class: its longest edge */
    uint32_t *dem;  /* per class: the count the faces' areas need */
    uint32_t *cnt;  /* per class: the count */
    double *pts;    /* one face in double: points then normals */
    size_t cap_pts;
    size_t *holes;
    size_t cap_holes;
    double *lat; /* lattice / grid points of one piece */
    size_t cap_lat;
} plan;

static void plan_free(plan *P)
{
    const qmc__alloc *a = &P->dst->alloc;
    qmc__free(a, P->kind);
    qmc__free(a, P->slot0);
    qmc__free(a, P->tri0);
    qmc__free(a, P->tri);
    qmc__free(a, P->sl);
    qmc__free(a, P->root);
    qmc__free(a, P->lmax);
    qmc__free(a, P->dem);
    qmc__free(a, P->cnt);
    qmc__free(a, P->pts);
    qmc__free(a, P->holes);
    qmc__free(a, P->lat);
}

/* Face it in double (rounded from the stored floats, so exactly them):
 * points at P->pts, normals (or NULL) after them, hole counts in
 * P->holes. */
static qmc_status load_face(plan *P, const qmc__scene_item *it,
                            const double **pts, const double **nrm)
{
    const qmc_scene *s = P->src;
    size_t m = it->count;
    if (qmc__grow(&P->dst->alloc, (void **)&P->pts, &P->cap_pts, 6 * m,
                  sizeof(double), 0) ||
        (it->u.f.nholes &&
         qmc__grow(&P->dst->alloc, (void **)&P->holes, &P->cap_holes,
                   it->u.f.nholes, sizeof(size_t), 0)))
        return QMC_ERR_OUT_OF_MEMORY;
    const float *fp = s->fpts + 3 * (size_t)it->first;
    for (size_t i = 0; i < 3 * m; i++)
        P->pts[i] = fp[i];
    *pts = P->pts;
    *nrm = NULL;
    if (it->u.f.nrm0 != QMC__NONE) {
        const float *fn = s->fnrm + 3 * (size_t)it->u.f.nrm0;
        for (size_t i = 0; i < 3 * m; i++)
            P->pts[3 * m + i] = fn[i];
        *nrm = P->pts + 3 * m;
    }
    for (size_t h = 0; h < it->u.f.nholes; h++)
        P->holes[h] = s->fholes[it->u.f.hole0 + h];
    return QMC_OK;
}

static uint32_t find(uint32_t *up, uint32_t x)
{
    while (up[x] != x) {
        up[x] = up[up[x]];
        x = up[x];
    }
    return x;
}

static void unite(uint32_t *up, uint32_t a, uint32_t b)
{
    a = find(up, a);
    b = find(up, b);
    if (a < b)
        up[b] = a;
    else if (b < a)
        up[a] = b;
}

static qmc_status add_slot(plan *P, uint32_t a, uint32_t b, size_t item)
{
    if (P->ns >= QMC__MAX_INDEX)
        return QMC_ERR_RANGE;
    if (qmc__grow(&P->dst->alloc, (void **)&P->sl, &P->cap_s, P->ns + 1,
                  sizeof *P->sl, P->ns))
        return QMC_ERR_OUT_OF_MEMORY;
    P->sl[P->ns].a = a;
    P->sl[P->ns].b = b;
    P->sl[P->ns].item = (uint32_t)item;
    P->ns++;
    return QMC_OK;
}

/* End points of slot k, smaller first. */
static void slot_ends(const plan *P, size_t k, const float **lo,
                      const float **hi)
{
    const float *a = P->src->fpts + 3 * (size_t)P->sl[k].a,
                *b = P->src->fpts + 3 * (size_t)P->sl[k].b;
    double da[3] = {a[0], a[1], a[2]}, db[3] = {b[0], b[1], b[2]};
    if (lex_less(db, da)) {
        const float *t = a;
        a = b;
        b = t;
    }
    *lo = a;
    *hi = b;
}

/* Tie slots with the same two end points (and, when not conforming, the
 * same face): a hash table of slot ids. */
static qmc_status tie_equal_edges(plan *P, int conforming)
{
    if (P->ns == 0)
        return QMC_OK;
    size_t cap = 16;
    while (cap < 2 * P->ns) {
        if (cap > SIZE_MAX / 8)
            return QMC_ERR_OUT_OF_MEMORY;
        cap *= 2;
    }
    uint32_t *table = qmc__malloc(&P->dst->alloc, cap * sizeof *table);
    if (!table)
        return QMC_ERR_OUT_OF_MEMORY;
    memset(table, 0xff, cap * sizeof *table);
    for (size_t k = 0; k < P->ns; k++) {
        const float *lo, *hi;
        slot_ends(P, k, &lo, &hi);
        uint64_t h = qmc__hash3(qmc__hash_fpos(lo), qmc__hash_fpos(hi),
                                conforming ? 0 : (uint64_t)P->sl[k].item + 1);
        size_t at = (size_t)h & (cap - 1);
        for (;;) {
            uint32_t o = table[at];
            if (o == QMC__NONE) {
                table[at] = (uint32_t)k;
                break;
            }
            const float *lo2, *hi2;
            slot_ends(P, o, &lo2, &hi2);
            if (qmc__fpos_eq(lo, lo2) && qmc__fpos_eq(hi, hi2) &&
                (conforming || P->sl[o].item == P->sl[k].item)) {
                unite(P->root, (uint32_t)k, o);
                break;
            }
            at = (at + 1) & (cap - 1);
        }
    }
    qmc__free(&P->dst->alloc, table);
    return QMC_OK;
}

static double slot_len(const plan *P, size_t k)
{
    const float *a = P->src->fpts + 3 * (size_t)P->sl[k].a,
                *b = P->src->fpts + 3 * (size_t)P->sl[k].b;
    double p[3] = {a[0], a[1], a[2]}, q[3] = {b[0], b[1], b[2]};
    return dist3(p, q);
}

static void demand(plan *P, size_t k, size_t n)
{
    uint32_t r = P->root[k];
    if (n > P->dem[r])
        P->dem[r] = (uint32_t)n;
}

/* Build the plan of src's faces: pieces, slots, classes, the longest edge
 * of every class and (area > 0) what the faces' areas need. */
static qmc_status plan_build(plan *P, const qmc_scene *src, qmc_scene *dst,
                             const mesh_param *mp)
{
    memset(P, 0, sizeof *P);
    P->src = src;
    P->dst = dst;
    P->nitems = src->nitems;
    const qmc__alloc *a = &dst->alloc;
    size_t ni = src->nitems;
    P->kind = qmc__malloc(a, ni + 1);
    P->slot0 = qmc__malloc(a, (ni + 1) * sizeof *P->slot0);
    P->tri0 = qmc__malloc(a, (ni + 1) * sizeof *P->tri0);
    if (!P->kind || !P->slot0 || !P->tri0)
        return QMC_ERR_OUT_OF_MEMORY;
    /* room for every slot and triangle at once (at most: a polygon of m
     * points with h holes has at most m + 2h triangles) */
    size_t most_t = 0;
    for (size_t i = 0; i < ni; i++)
        if (src->items[i].kind == QMC__ITEM_FACE)
            most_t += (size_t)src->items[i].count +
                      2 * (size_t)src->items[i].u.f.nholes;
    if (most_t > SIZE_MAX / 64)
        return QMC_ERR_RANGE;
    if (most_t &&
        (qmc__grow(a, (void **)&P->tri, &P->cap_tri, most_t,
                   3 * sizeof(uint32_t), 0) ||
         qmc__grow(a, (void **)&P->sl, &P->cap_s, 3 * most_t, sizeof *P->sl,
                   0)))
        return QMC_ERR_OUT_OF_MEMORY;
    qmc_status st = QMC_OK;
    for (size_t i = 0; i < ni; i++) {
        const qmc__scene_item *it = &src->items[i];
        P->slot0[i] = P->ns;
        P->tri0[i] = P->ntri;
        if (it->kind == QMC__ITEM_HOST) {
            P->kind[i] = PIECE_HOST;
            continue;
        }
        const double *pts, *nrm;
        if ((st = load_face(P, it, &pts, &nrm)) != QMC_OK)
            return st;
        uint32_t g = it->first;
        if (it->u.f.n == 4 && it->u.f.nholes == 0 && convex_quad(pts)) {
            P->kind[i] = PIECE_QUAD;
            for (uint32_t k = 0; k < 4; k++)
                if ((st = add_slot(P, g + k, g + (k + 1) % 4, i)) != QMC_OK)
                    return st;
            continue;
        }
        P->kind[i] = PIECE_TRIS;
        size_t maxt = (size_t)it->count + 2 * (size_t)it->u.f.nholes;
        if (qmc__grow(a, (void **)&P->tri, &P->cap_tri, P->ntri + maxt,
                      3 * sizeof(uint32_t), P->ntri))
            return QMC_ERR_OUT_OF_MEMORY;
        size_t nt = 0;
        st = qmc__triangulate(dst, pts, it->u.f.n, P->holes, it->u.f.nholes,
                              P->tri + 3 * P->ntri, &nt);
        if (st != QMC_OK)
            return st;
        for (size_t t = 0; t < nt; t++) {
            const uint32_t *c = P->tri + 3 * (P->ntri + t);
            for (int k = 0; k < 3; k++)
                if ((st = add_slot(P, g + c[k], g + c[(k + 1) % 3], i)) !=
                    QMC_OK)
                    return st;
        }
        P->ntri += nt;
    }
    P->slot0[ni] = P->ns;
    P->tri0[ni] = P->ntri;
    size_t nc = P->ns ? P->ns : 1;
    P->root = qmc__malloc(a, nc * sizeof *P->root);
    P->lmax = qmc__calloc(a, nc, sizeof *P->lmax);
    P->dem = qmc__malloc(a, nc * sizeof *P->dem);
    P->cnt = qmc__malloc(a, nc * sizeof *P->cnt);
    if (!P->root || !P->lmax || !P->dem || !P->cnt)
        return QMC_ERR_OUT_OF_MEMORY;
    for (size_t k = 0; k < P->ns; k++) {
        P->root[k] = (uint32_t)k;
        P->dem[k] = 1;
    }
    /* the ties within a face */
    for (size_t i = 0; i < ni; i++) {
        size_t s0 = P->slot0[i], s1 = P->slot0[i + 1];
        if (P->kind[i] == PIECE_QUAD) {
            unite(P->root, (uint32_t)s0, (uint32_t)(s0 + 2));
            unite(P->root, (uint32_t)(s0 + 1), (uint32_t)(s0 + 3));
        } else if (P->kind[i] == PIECE_TRIS) {
            for (size_t k = s0; k < s1; k += 3) {
                unite(P->root, (uint32_t)k, (uint32_t)(k + 1));
                unite(P->root, (uint32_t)k, (uint32_t)(k + 2));
            }
        }
    }
    /* equal edges: across faces when conforming, else the diagonals
     * shared by the triangles of one face */
    if ((st = tie_equal_edges(P, mp->conforming)) != QMC_OK)
        return st;
    for (size_t k = 0; k < P->ns; k++)
        P->root[k] = find(P->root, (uint32_t)k);
    for (size_t k = 0; k < P->ns; k++) {
        double l = slot_len(P, k);
        if (l > P->lmax[P->root[k]])
            P->lmax[P->root[k]] = l;
    }
    if (mp->area > 0.0) {
        double sa = sqrt(mp->area);
        for (size_t i = 0; i < ni; i++) {
            const qmc__scene_item *it = &src->items[i];
            if (P->kind[i] == PIECE_HOST)
                continue;
            const double *pts, *nrm;
            if ((st = load_face(P, it, &pts, &nrm)) != QMC_OK)
                return st;
            size_t s0 = P->slot0[i];
            if (P->kind[i] == PIECE_QUAD) {
                /* the cell area is at most the largest corner cross
                 * product over nu nv (the Jacobian of a planar bilinear
                 * map interpolates its corner values) */
                double J = 0.0;
                for (int k = 0; k < 4; k++)
                    J = fmax(J, cross_len(pts + 3 * k, pts + 3 * ((k + 1) % 4),
                                          pts + 3 * ((k + 3) % 4)));
                double Lu = fmax(dist3(pts, pts + 3), dist3(pts + 9, pts + 6));
                double Lv = fmax(dist3(pts, pts + 9), dist3(pts + 3, pts + 6));
                double g = sqrt(J / mp->area), r = sqrt(Lu / Lv);
                size_t nu = qmc__cells(g * r, 1.0), nv = qmc__cells(g / r, 1.0);
                if (!nu || !nv)
                    return QMC_ERR_RANGE;
                demand(P, s0, nu);
                demand(P, s0 + 1, nv);
            } else {
                for (size_t t = P->tri0[i]; t < P->tri0[i + 1]; t++) {
                    const uint32_t *c = P->tri + 3 * t;
                    double A = 0.5 * cross_len(pts + 3 * c[0], pts + 3 * c[1],
                                               pts + 3 * c[2]);
                    size_t k = qmc__cells(sqrt(A), sa);
                    if (!k)
                        return QMC_ERR_RANGE;
                    demand(P, s0 + 3 * (t - P->tri0[i]), k);
                }
            }
        }
    }
    return QMC_OK;
}

/* Counts of every class for max edge h. Returns 0, or -1 when some edge
 * would need more than QMC__MAX_CELLS segments. */
static int plan_counts(plan *P, double h)
{
    for (size_t k = 0; k < P->ns; k++) {
        if (P->root[k] != k)
            continue;
        size_t c = h > 0.0 ? qmc__cells(P->lmax[k], h) : 1;
        if (!c)
            return -1;
        P->cnt[k] = c > P->dem[k] ? (uint32_t)c : P->dem[k];
    }
    return 0;
}

static size_t slot_count(const plan *P, size_t k)
{
    return P->cnt[P->root[k]];
}

/* Vertices, triangles and elements the counts give (in double: they may
 * be huge). */
static void plan_totals(const plan *P, double *nv, double *nt, double *ne)
{
    *nv = *nt = *ne = 0.0;
    for (size_t i = 0; i < P->nitems; i++) {
        const qmc__scene_item *it = &P->src->items[i];
        size_t s0 = P->slot0[i];
        if (P->kind[i] == PIECE_HOST) {
            *nv += it->count;
            *nt += it->u.h.nt;
            *ne += it->u.h.ne;
        } else if (P->kind[i] == PIECE_QUAD) {
            double nu = (double)slot_count(P, s0),
                   nw = (double)slot_count(P, s0 + 1);
            if (nu == 1 && nw == 1) {
                *nv += it->count;
                *nt += it->count;
                *ne += 1;
            } else {
                *nv += (nu + 1) * (nw + 1);
                *nt += 2 * nu * nw;
                *ne += nu * nw;
            }
        } else {
            double v = 0, e = 0;
            int split = 0;
            for (size_t t = P->tri0[i]; t < P->tri0[i + 1]; t++) {
                double k = (double)slot_count(P, s0 + 3 * (t - P->tri0[i]));
                split |= k > 1;
                v += (k + 1) * (k + 2) / 2;
                e += k * k;
            }
            if (!split) {
                *nv += it->count;
                *nt += (double)it->count + 2.0 * it->u.f.nholes;
                *ne += 1;
            } else {
                *nv += v;
                *nt += e;
                *ne += e;
            }
        }
    }
}

/* Element count at max edge h (infinity when out of range). */
static double plan_elements(plan *P, double h)
{
    if (plan_counts(P, h))
        return INFINITY;
    double nv, nt, ne;
    plan_totals(P, &nv, &nt, &ne);
    return ne;
}

/* The max edge whose element count is closest to target (ties: finer). */
static double pick_edge(plan *P, double target)
{
    double top = 0.0;
    for (size_t k = 0; k < P->ns; k++)
        top = fmax(top, P->lmax[k]);
    if (!(top > 0.0) || plan_elements(P, 0.0) >= target)
        return 0.0;
    /* at h = top every count is 1 */
    double hi = top, lo = top / 2;
    while (plan_elements(P, lo) < target) {
        hi = lo;
        lo /= 2;
    }
    for (int it = 0; it < 200 && hi > lo * (1.0 + 1e-12); it++) {
        double m = sqrt(lo * hi);
        if (!(m > lo && m < hi))
            break;
        if (plan_elements(P, m) >= target)
            lo = m;
        else
            hi = m;
    }
    double nlo = plan_elements(P, lo), nhi = plan_elements(P, hi);
    return nlo - target <= target - nhi ? lo : hi;
}

/* ---- generation -------------------------------------------------------- */

static qmc_status lat_room(plan *P, size_t npts)
{
    if (npts > SIZE_MAX / (3 * sizeof(double)))
        return QMC_ERR_RANGE;
    if (qmc__grow(&P->dst->alloc, (void **)&P->lat, &P->cap_lat, 3 * npts,
                  sizeof(double), 0))
        return QMC_ERR_OUT_OF_MEMORY;
    return QMC_OK;
}

static void put_vertex(qmc_scene *d, const double p[3], const double n[3])
{
    for (int k = 0; k < 3; k++) {
        d->xyz[3 * d->nv + k] = (float)p[k];
        d->nrm[3 * d->nv + k] = (float)n[k];
    }
    d->nv++;
}

/* Append triangle tt unless, in float, it has zero area or faces against
 * its piece's normal pn (a sub-sliver the rounding turned over); 1 if
 * kept. */
static int put_tri(qmc_scene *d, const uint32_t tt[3], const double pn[3])
{
    double x[3];
    qmc__tri_cross(d->xyz, tt, x);
    if (!(x[0] * pn[0] + x[1] * pn[1] + x[2] * pn[2] > 0.0))
        return 0;
    memcpy(d->tri + 3 * d->nt, tt, 3 * sizeof(uint32_t));
    d->nt++;
    return 1;
}

static qmc_status emit_grid(plan *P, uint32_t mat, const double *c,
                            const double *cn, size_t nu, size_t nv,
                            uint32_t face)
{
    qmc_scene *d = P->dst;
    qmc_status st = lat_room(P, (nu + 1) * (nv + 1));
    if (st != QMC_OK)
        return st;
    /* the quad's normal: the cross product of its diagonals */
    double pn[3], d1[3], d2[3];
    for (int k = 0; k < 3; k++) {
        d1[k] = c[6 + k] - c[k];
        d2[k] = c[9 + k] - c[3 + k];
    }
    cross3(d1, d2, pn);
    size_t v0 = d->nv;
    for (size_t j = 0; j <= nv; j++)
        for (size_t i = 0; i <= nu; i++) {
            double *p = P->lat + 3 * (j * (nu + 1) + i), n[3] = {0, 0, 0};
            if (j == 0)
                edge_point(c, c + 3, i, nu, p);
            else if (j == nv)
                edge_point(c + 9, c + 6, i, nu, p);
            else if (i == 0)
                edge_point(c, c + 9, j, nv, p);
            else if (i == nu)
                edge_point(c + 3, c + 6, j, nv, p);
            else
                grid_point(c, i, j, nu, nv, p);
            if (cn)
                grid_point(cn, i, j, nu, nv, n);
            put_vertex(d, p, n);
        }
    for (size_t j = 0; j < nv; j++)
        for (size_t i = 0; i < nu; i++) {
            size_t a = j * (nu + 1) + i, b = a + 1, dd = a + nu + 1,
                   cc = dd + 1;
            const double *L = P->lat;
            double area = 0.5 * (cross_len(L + 3 * a, L + 3 * b, L + 3 * cc) +
                                 cross_len(L + 3 * a, L + 3 * cc, L + 3 * dd));
            uint32_t t1[3] = {(uint32_t)(v0 + a), (uint32_t)(v0 + b),
                              (uint32_t)(v0 + cc)};
            uint32_t t2[3] = {(uint32_t)(v0 + a), (uint32_t)(v0 + cc),
                              (uint32_t)(v0 + dd)};
            size_t t0 = d->nt;
            put_tri(d, t1, pn);
            put_tri(d, t2, pn);
            if (d->nt > t0)
                qmc__scene_close_element(d, mat, t0, area, face);
        }
    return QMC_OK;
}

/* Triangle A B C (normals nA nB nC or NULL) split into k^2 triangle
 * elements on the barycentric lattice. */
static qmc_status emit_lattice(plan *P, uint32_t mat, const double *A,
                               const double *B, const double *C,
                               const double *nA, const double *nB,
                               const double *nC, size_t k, uint32_t face)
{
    qmc_scene *d = P->dst;
    qmc_status st = lat_room(P, (k + 1) * (k + 2) / 2);
    if (st != QMC_OK)
        return st;
    double pn[3], e1[3], e2[3];
    for (int q = 0; q < 3; q++) {
        e1[q] = B[q] - A[q];
        e2[q] = C[q] - A[q];
    }
    cross3(e1, e2, pn);
    size_t v0 = d->nv;
    double dk = (double)k;
    for (size_t j = 0; j <= k; j++)
        for (size_t i = 0; i + j <= k; i++) {
            double *p = P->lat + 3 * (d->nv - v0), n[3] = {0, 0, 0};
            double wa = (double)(k - i - j), wb = (double)i, wc = (double)j;
            if (j == 0)
                edge_point(A, B, i, k, p);
            else if (i == 0)
                edge_point(A, C, j, k, p);
            else if (i + j == k)
                edge_point(B, C, j, k, p);
            else
                for (int q = 0; q < 3; q++)
                    p[q] = (wa * A[q] + wb * B[q] + wc * C[q]) / dk;
            if (nA)
                for (int q = 0; q < 3; q++)
                    n[q] = (wa * nA[q] + wb * nB[q] + wc * nC[q]) / dk;
            put_vertex(d, p, n);
        }
    /* lattice point (i, j): rows of k + 1 - j points */
#define LAT(i, j) ((j) * (k + 1) - (j) * ((j)-1) / 2 + (i))
    for (size_t j = 0; j < k; j++)
        for (size_t i = 0; i + j < k; i++) {
            size_t up[3] = {LAT(i, j), LAT(i + 1, j), LAT(i, j + 1)};
            size_t dn[3] = {LAT(i + 1, j), LAT(i + 1, j + 1), LAT(i, j + 1)};
            for (int h = 0; h < 2; h++) {
                if (h == 1 && i + j + 1 >= k)
                    break;
                const size_t *q = h ? dn : up;
                const double *L = P->lat;
                double area =
                    0.5 * cross_len(L + 3 * q[0], L + 3 * q[1], L + 3 * q[2]);
                uint32_t tt[3] = {(uint32_t)(v0 + q[0]), (uint32_t)(v0 + q[1]),
                                  (uint32_t)(v0 + q[2])};
                size_t t0 = d->nt;
                if (put_tri(d, tt, pn))
                    qmc__scene_close_element(d, mat, t0, area, face);
            }
        }
#undef LAT
    return QMC_OK;
}

static void copy_host(plan *P, const qmc__scene_item *it, qmc__scene_item *out)
{
    const qmc_scene *s = P->src;
    qmc_scene *d = P->dst;
    size_t v0 = d->nv, t0 = d->nt, e0 = d->ne;
    memcpy(d->xyz + 3 * v0, s->xyz + 3 * (size_t)it->first,
           3 * (size_t)it->count * sizeof(float));
    memcpy(d->nrm + 3 * v0, s->nrm + 3 * (size_t)it->first,
           3 * (size_t)it->count * sizeof(float));
    d->nv += it->count;
    for (size_t t = 0; t < it->u.h.nt; t++) {
        for (int k = 0; k < 3; k++)
            d->tri[3 * (t0 + t) + k] = (uint32_t)(
                s->tri[3 * ((size_t)it->u.h.t0 + t) + k] - it->first + v0);
        d->tri_elem[t0 + t] =
            (uint32_t)(s->tri_elem[it->u.h.t0 + t] - it->u.h.e0 + e0);
    }
    d->nt += it->u.h.nt;
    for (size_t e = 0; e < it->u.h.ne; e++) {
        qmc_scene_element el = s->elem[it->u.h.e0 + e];
        el.first_triangle = (uint32_t)(el.first_triangle - it->u.h.t0 + t0);
        el.face = (uint32_t)d->nface++;
        d->elem[d->ne++] = el;
    }
    *out = *it;
    out->first = (uint32_t)v0;
    out->u.h.t0 = (uint32_t)t0;
    out->u.h.e0 = (uint32_t)e0;
}

/* Make dst's geometry and item list from the plan's counts. */
static qmc_status plan_generate(plan *P)
{
    qmc_scene *d = P->dst;
    double tv, tt, te;
    plan_totals(P, &tv, &tt, &te);
    if (tv > QMC__MAX_INDEX || tt > QMC__MAX_INDEX || te > QMC__MAX_INDEX)
        return QMC_ERR_RANGE;
    qmc_status st = qmc__scene_reserve(d, (size_t)tv, (size_t)tt, (size_t)te);
    if (st != QMC_OK)
        return st;
    if (qmc__grow(&d->alloc, (void **)&d->items, &d->cap_items, P->nitems,
                  sizeof *d->items, 0))
        return QMC_ERR_OUT_OF_MEMORY;
    d->nitems = 0;
    d->nface = 0;
    for (size_t i = 0; i < P->nitems; i++) {
        const qmc__scene_item *it = &P->src->items[i];
        qmc__scene_item *out = &d->items[d->nitems++];
        if (P->kind[i] == PIECE_HOST) {
            copy_host(P, it, out);
            continue;
        }
        *out = *it;
        const double *pts, *nrm;
        if ((st = load_face(P, it, &pts, &nrm)) != QMC_OK)
            return st;
        size_t s0 = P->slot0[i];
        uint32_t face = (uint32_t)d->nface;
        int coarse = 1;
        if (P->kind[i] == PIECE_QUAD) {
            size_t nu = slot_count(P, s0), nv = slot_count(P, s0 + 1);
            if (nu > 1 || nv > 1) {
                coarse = 0;
                st = emit_grid(P, it->material, pts, nrm, nu, nv, face);
            }
        } else {
            for (size_t k = s0; k < P->slot0[i + 1]; k++)
                coarse &= slot_count(P, k) == 1;
            for (size_t t = P->tri0[i]; !coarse && t < P->tri0[i + 1]; t++) {
                const uint32_t *c = P->tri + 3 * t;
                size_t k = slot_count(P, s0 + 3 * (t - P->tri0[i]));
                st = emit_lattice(P, it->material, pts + 3 * c[0],
                                  pts + 3 * c[1], pts + 3 * c[2],
                                  nrm ? nrm + 3 * c[0] : NULL,
                                  nrm ? nrm + 3 * c[1] : NULL,
                                  nrm ? nrm + 3 * c[2] : NULL, k, face);
                if (st != QMC_OK)
                    break;
            }
        }
        int added;
        if (coarse && P->kind[i] == PIECE_TRIS) /* as triangulated above */
            st = qmc__scene_emit_triangulated(
                d, it->material, pts, nrm, it->count, P->tri + 3 * P->tri0[i],
                P->tri0[i + 1] - P->tri0[i], face, 0, &added);
        else if (coarse)
            st = qmc__scene_emit_polygon(d, it->material, pts, nrm, it->u.f.n,
                                         P->holes, it->u.f.nholes, face, 0,
                                         &added);
        if (st != QMC_OK)
            return st;
        d->nface++;
    }
    return QMC_OK;
}

/* ---- entry points ---------------------------------------------------- */

static void free_geometry(qmc_scene *s)
{
    qmc__free(&s->alloc, s->xyz);
    qmc__free(&s->alloc, s->nrm);
    qmc__free(&s->alloc, s->tri);
    qmc__free(&s->alloc, s->tri_elem);
    qmc__free(&s->alloc, s->elem);
    qmc__free(&s->alloc, s->items);
    qmc__free(&s->alloc, s->scratch_tri);
    qmc__free(&s->alloc, s->scratch);
}

/* Move t's geometry and items into s (whose own are freed). */
static void take_geometry(qmc_scene *s, qmc_scene *t)
{
    qmc__free(&s->alloc, s->xyz);
    qmc__free(&s->alloc, s->nrm);
    qmc__free(&s->alloc, s->tri);
    qmc__free(&s->alloc, s->tri_elem);
    qmc__free(&s->alloc, s->elem);
    qmc__free(&s->alloc, s->items);
    s->xyz = t->xyz;
    s->nrm = t->nrm;
    s->nv = t->nv;
    s->cap_v = t->cap_v;
    s->tri = t->tri;
    s->tri_elem = t->tri_elem;
    s->nt = t->nt;
    s->cap_t = t->cap_t;
    s->elem = t->elem;
    s->ne = t->ne;
    s->cap_e = t->cap_e;
    s->items = t->items;
    s->nitems = t->nitems;
    s->cap_items = t->cap_items;
    s->nface = t->nface;
    t->xyz = t->nrm = NULL;
    t->tri = t->tri_elem = NULL;
    t->elem = NULL;
    t->items = NULL;
}

qmc_status qmc__scene_mesh_in_place(qmc_scene *s)
{
    qmc_scene *t = qmc__calloc(&s->alloc, 1, sizeof *t);
    if (!t)
        return QMC_ERR_OUT_OF_MEMORY;
    t->alloc = s->alloc;
    t->opt = s->opt;
    mesh_param mp = {s->opt.element_size, 0.0, 1};
    plan P;
    qmc_status st = plan_build(&P, s, t, &mp);
    if (st == QMC_OK && plan_counts(&P, mp.edge))
        st = QMC_ERR_RANGE;
    if (st == QMC_OK)
        st = plan_generate(&P);
    if (P.dst)
        plan_free(&P);
    if (st == QMC_OK)
        take_geometry(s, t);
    free_geometry(t);
    qmc__free(&s->alloc, t);
    return st;
}

static int bound_ok(double v) { return isfinite(v) && v >= 0.0; }

/* A copy of n elements of `size` bytes (NULL for none); -1 on failure. */
static int dup_array(const qmc__alloc *a, void **out, const void *src,
                     size_t n, size_t size)
{
    *out = NULL;
    if (!n)
        return 0;
    *out = qmc__malloc(a, n * size);
    if (!*out)
        return -1;
    memcpy(*out, src, n * size);
    return 0;
}

/* The new scene's materials, warnings and original faces. */
static qmc_status copy_base(qmc_scene *d, const qmc_scene *s)
{
    const qmc__alloc *a = &d->alloc;
    if (dup_array(a, (void **)&d->mat, s->mat, s->nm, sizeof *s->mat))
        return QMC_ERR_OUT_OF_MEMORY;
    d->cap_m = s->nm;
    for (size_t i = 0; i < s->nm; i++) {
        const char *name = s->mat[i].name;
        d->mat[i].name = NULL;
        d->nm = i + 1;
        if (name) {
            size_t len = strlen(name) + 1;
            char *c = qmc__malloc(a, len);
            if (!c)
                return QMC_ERR_OUT_OF_MEMORY;
            memcpy(c, name, len);
            d->mat[i].name = c;
        }
    }
    d->nm = s->nm;
    if (dup_array(a, (void **)&d->warn, s->warn, s->nwarn_kept,
                  sizeof *s->warn))
        return QMC_ERR_OUT_OF_MEMORY;
    d->nwarn_kept = d->cap_warn = s->nwarn_kept;
    d->nwarn_total = s->nwarn_total;
    if (dup_array(a, (void **)&d->fpts, s->fpts, s->nfp, 3 * sizeof(float)) ||
        dup_array(a, (void **)&d->fnrm, s->fnrm, s->nfn, 3 * sizeof(float)) ||
        dup_array(a, (void **)&d->fholes, s->fholes, s->nfh, sizeof(uint32_t)))
        return QMC_ERR_OUT_OF_MEMORY;
    d->nfp = d->cap_fp = s->nfp;
    d->nfn = d->cap_fn = s->nfn;
    d->nfh = d->cap_fh = s->nfh;
    return QMC_OK;
}

qmc_status qmc_scene_remesh(const qmc_scene *src,
                            const qmc_scene_mesh_options *opt,
                            qmc_scene **out)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    if (!src)
        return QMC_ERR_INVALID_ARG;
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    qmc_status st = qmc__options_copy(&o, sizeof o, opt);
    if (st != QMC_OK)
        return st;
    if (!bound_ok(o.max_edge) || !bound_ok(o.max_area) ||
        !bound_ok(o.relative_edge) || o.target_elements > QMC__MAX_INDEX ||
        (o.target_elements &&
         (o.max_edge > 0 || o.max_area > 0 || o.relative_edge > 0)) ||
        (o.conforming != 0 && o.conforming != 1))
        return QMC_ERR_INVALID_ARG;
    if (!src->finished)
        return QMC_ERR_STATE;
    mesh_param mp = {o.max_edge, o.max_area, o.conforming};
    if (o.relative_edge > 0.0) {
        const float *lo = src->info.bounds_min, *hi = src->info.bounds_max;
        double d0 = (double)hi[0] - lo[0], d1 = (double)hi[1] - lo[1],
               d2 = (double)hi[2] - lo[2];
        double r = o.relative_edge * sqrt(d0 * d0 + d1 * d1 + d2 * d2);
        if (r > 0.0 && (mp.edge == 0.0 || r < mp.edge))
            mp.edge = r;
    }
    qmc__alloc alloc = src->alloc;
    if (o.allocator && qmc__alloc_init(&alloc, o.allocator) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    qmc_scene *d = qmc__calloc(&alloc, 1, sizeof *d);
    if (!d)
        return QMC_ERR_OUT_OF_MEMORY;
    d->alloc = alloc;
    d->opt = src->opt;
    d->opt.element_size = 0.0; /* meshed here, not again by finish */
    plan P;
    P.dst = NULL;
    st = copy_base(d, src);
    if (st == QMC_OK)
        st = plan_build(&P, src, d, &mp);
    if (st == QMC_OK && o.target_elements)
        mp.edge = pick_edge(&P, (double)o.target_elements);
    if (st == QMC_OK && plan_counts(&P, mp.edge))
        st = QMC_ERR_RANGE;
    if (st == QMC_OK)
        st = plan_generate(&P);
    if (P.dst)
        plan_free(&P);
    if (st == QMC_OK) {
        d->mesh_edge = mp.edge;
        d->mesh_area = mp.area;
        st = qmc_scene_finish(d);
    }
    if (st != QMC_OK) {
        qmc_scene_destroy(d);
        return st;
    }
    *out = d;
    return QMC_OK;
}
