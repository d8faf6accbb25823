/*
 * The scene data structure and its programmatic API.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

#define QMC__MAX_INDEX 0xFFFFFFFEu

void qmc_scene_options_default(qmc_scene_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->max_warnings = 64;
    static const double prim[8] = {0.640, 0.330, 0.290,     0.600,
                                   0.150, 0.060, 1.0 / 3.0, 1.0 / 3.0};
    memcpy(opt->primaries, prim, sizeof prim);
    opt->quarter_divisions = 5;
    opt->tolerance = 0.0;
    opt->strict = 0;
    opt->max_include_depth = 64;
    opt->scale = 1.0;
}

void qmc_material_default(qmc_material *m)
{
    if (!m)
        return;
    memset(m, 0, sizeof *m);
    m->struct_size = sizeof *m;
    m->sides = 2;
    m->ior_n = 1.0;
    m->ior_k = 0.0;
}

int qmc__grow(const qmc__alloc *a, void **data, size_t *cap, size_t need,
              size_t elem, size_t used)
{
    if (need <= *cap)
        return 0;
    size_t nc = *cap ? *cap : 16;
    while (nc < need) {
        if (nc > SIZE_MAX / 2)
            return -1;
        nc *= 2;
    }
    if (nc > SIZE_MAX / elem)
        return -1;
    void *p = qmc__malloc(a, nc * elem);
    if (!p)
        return -1;
    if (*data && used)
        memcpy(p, *data, used * elem);
    qmc__free(a, *data);
    *data = p;
    *cap = nc;
    return 0;
}

qmc_status qmc_scene_create(qmc_scene **out, const qmc_scene_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    qmc_scene_options o;
    qmc_status st = qmc__scene_options_get(&o, opt, NULL);
    if (st != QMC_OK)
        return st;
    qmc__alloc a;
    st = qmc__alloc_init(&a, o.allocator);
    if (st != QMC_OK)
        return st;
    qmc_scene *s = qmc__calloc(&a, 1, sizeof *s);
    if (!s)
        return QMC_ERR_OUT_OF_MEMORY;
    s->alloc = a;
    s->opt = o;
    s->opt.allocator = NULL; /* copied into alloc; the pointer may dangle */
    *out = s;
    return QMC_OK;
}

void qmc_scene_destroy(qmc_scene *s)
{
    if (!s)
        return;
    qmc__alloc a = s->alloc;
    qmc__free(&a, s->xyz);
    qmc__free(&a, s->nrm);
    qmc__free(&a, s->tri);
    qmc__free(&a, s->tri_elem);
    qmc__free(&a, s->elem);
    for (size_t i = 0; i < s->nm; i++)
        qmc__free(&a, (void *)s->mat[i].name);
    qmc__free(&a, s->mat);
    qmc__free(&a, s->emit);
    qmc__free(&a, s->warn);
    qmc__free(&a, s->scratch_tri);
    qmc__free(&a, s->scratch);
    qmc__free(&a, s->items);
    qmc__free(&a, s->fpts);
    qmc__free(&a, s->fnrm);
    qmc__free(&a, s->fholes);
    qmc__free(&a, s);
}

void qmc__scene_warn_at(qmc_scene *s, const char *file, unsigned long line,
                        unsigned long col, const char *fmt, va_list ap)
{
    s->nwarn_total++;
    qmc_error_info w;
    memset(&w, 0, sizeof w);
    w.status = QMC_OK;
    if (file) {
        size_t n = strlen(file);
        if (n >= sizeof w.file)
            n = sizeof w.file - 1;
        memcpy(w.file, file, n);
    }
    w.line = line;
    w.column = col;
    vsnprintf(w.message, sizeof w.message, fmt, ap);
    if (s->nwarn_kept < s->opt.max_warnings &&
        qmc__grow(&s->alloc, (void **)&s->warn, &s->cap_warn, s->nwarn_kept + 1,
                  sizeof *s->warn, s->nwarn_kept) == 0)
        s->warn[s->nwarn_kept++] = w;
    if (s->opt.warning)
        s->opt.warning(s->opt.warning_user, &w);
}

void qmc__scene_warn(qmc_scene *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    qmc__scene_warn_at(s, s->loc_file, s->loc_line, s->loc_col, fmt, ap);
    va_end(ap);
}

static int in01(double v) { return isfinite(v) && v >= 0.0 && v <= 1.0; }

qmc_status qmc_scene_add_material(qmc_scene *s, const qmc_material *min,
                                  uint32_t *id)
{
    if (!s || !min)
        return QMC_ERR_INVALID_ARG;
    if (s->finished)
        return QMC_ERR_STATE;
    qmc_material m;
    qmc_material_default(&m);
    qmc_status st = qmc__options_copy(&m, sizeof m, min);
    if (st != QMC_OK)
        return st;
    for (int c = 0; c < 3; c++) {
        if (!in01(m.rho_d[c]) || !in01(m.rho_s[c]) || !in01(m.tau_d[c]) ||
            !in01(m.tau_s[c]))
            return QMC_ERR_INVALID_ARG;
        if (!isfinite(m.emission[c]) || m.emission[c] < 0.0)
            return QMC_ERR_INVALID_ARG;
    }
    if (!isfinite(m.alpha) || m.alpha < 0.0 || !isfinite(m.alpha_t) ||
        m.alpha_t < 0.0)
        return QMC_ERR_INVALID_ARG;
    if (m.sides != 1 && m.sides != 2)
        return QMC_ERR_INVALID_ARG;
    if (!isfinite(m.ior_n) || m.ior_n <= 0.0 || !isfinite(m.ior_k) ||
        m.ior_k < 0.0)
        return QMC_ERR_INVALID_ARG;
    if (s->nm >= QMC__MAX_INDEX)
        return QMC_ERR_RANGE;
    if (qmc__grow(&s->alloc, (void **)&s->mat, &s->cap_m, s->nm + 1,
                  sizeof *s->mat, s->nm))
        return QMC_ERR_OUT_OF_MEMORY;
    char *name = NULL;
    if (m.name) {
        size_t len = strlen(m.name);
        name = qmc__malloc(&s->alloc, len + 1);
        if (!name)
            return QMC_ERR_OUT_OF_MEMORY;
        memcpy(name, m.name, len + 1);
    }
    int clamped = 0;
    for (int c = 0; c < 3; c++) {
        double sum = m.rho_d[c] + m.rho_s[c] + m.tau_d[c] + m.tau_s[c];
        if (sum > 1.0) {
            double k = 1.0 / sum;
            m.rho_d[c] *= k;
            m.rho_s[c] *= k;
            m.tau_d[c] *= k;
            m.tau_s[c] *= k;
            clamped = 1;
        }
    }
    if (clamped)
        qmc__scene_warn(s,
                        "material '%s': reflectance + transmittance exceeds "
                        "1; scaled down to 1 (energy conservation)",
                        m.name ? m.name : "(unnamed)");
    m.name = name;
    m.struct_size = sizeof m;
    s->mat[s->nm] = m;
    if (id)
        *id = (uint32_t)s->nm;
    s->nm++;
    return QMC_OK;
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Area vector (twice the area, along the normal) of a stored triangle. */
void qmc__tri_cross(const float *xyz, const uint32_t *t, double c[3])
{
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)xyz[3 * t[1] + k] - (double)xyz[3 * t[0] + k];
        e2[k] = (double)xyz[3 * t[2] + k] - (double)xyz[3 * t[0] + k];
    }
    cross3(e1, e2, c);
}

qmc_status qmc__scene_reserve(qmc_scene *s, size_t nv, size_t nt, size_t ne)
{
    if (nv > QMC__MAX_INDEX - s->nv || nt > QMC__MAX_INDEX - s->nt ||
        ne > QMC__MAX_INDEX - s->ne)
        return QMC_ERR_RANGE;
    size_t cv = s->cap_v, ct = s->cap_t;
    if (qmc__grow(&s->alloc, (void **)&s->xyz, &cv, s->nv + nv,
                  3 * sizeof(float), s->nv))
        return QMC_ERR_OUT_OF_MEMORY;
    cv = s->cap_v;
    if (qmc__grow(&s->alloc, (void **)&s->nrm, &cv, s->nv + nv,
                  3 * sizeof(float), s->nv))
        return QMC_ERR_OUT_OF_MEMORY;
    s->cap_v = cv;
    if (qmc__grow(&s->alloc, (void **)&s->tri, &ct, s->nt + nt,
                  3 * sizeof(uint32_t), s->nt))
        return QMC_ERR_OUT_OF_MEMORY;
    ct = s->cap_t;
    if (qmc__grow(&s->alloc, (void **)&s->tri_elem, &ct, s->nt + nt,
                  sizeof(uint32_t), s->nt))
        return QMC_ERR_OUT_OF_MEMORY;
    s->cap_t = ct;
    if (qmc__grow(&s->alloc, (void **)&s->elem, &s->cap_e, s->ne + ne,
                  sizeof *s->elem, s->ne))
        return QMC_ERR_OUT_OF_MEMORY;
    return QMC_OK;
}

/* Note: qmc__scene_reserve() grows xyz first with a copy of cap_v; when
 * the first grow succeeds and the second fails, xyz is bigger than cap_v
 * says, which is harmless (cap_v stays the smaller, true-for-both
 * value). */

static int float_ok(double v) { return isfinite(v) && fabs(v) <= 3.0e38; }

void qmc__scene_close_element(qmc_scene *s, uint32_t material, size_t t0,
                              double area, uint32_t face)
{
    double n[3] = {0, 0, 0};
    double fa = 0.0;
    for (size_t t = t0; t < s->nt; t++) {
        double c[3];
        qmc__tri_cross(s->xyz, s->tri + 3 * t, c);
        n[0] += c[0];
        n[1] += c[1];
        n[2] += c[2];
        fa += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        s->tri_elem[t] = (uint32_t)s->ne;
    }
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    qmc_scene_element *e = &s->elem[s->ne++];
    e->material = material;
    e->first_triangle = (uint32_t)t0;
    e->triangle_count = (uint32_t)(s->nt - t0);
    e->area = area > 0.0 ? area : fa;
    for (int k = 0; k < 3; k++)
        e->normal[k] = len > 0.0 ? (float)(n[k] / len) : 0.0f;
    e->face = face;
}

qmc_status qmc__scene_emit_polygon(qmc_scene *s, uint32_t material,
                                   const double *pts, const double *nrm,
                                   size_t n, const size_t *hole_counts,
                                   size_t nholes, uint32_t face, int warn,
                                   int *added)
{
    *added = 0;
    size_t total = n;
    for (size_t h = 0; h < nholes; h++)
        total += hole_counts[h];
    size_t maxt = total + 2 * nholes;
    if (maxt > SIZE_MAX / (3 * sizeof(uint32_t)))
        return QMC_ERR_RANGE;
    if (qmc__grow(&s->alloc, (void **)&s->scratch_tri, &s->cap_scratch_tri,
                  3 * maxt, sizeof(uint32_t), 0))
        return QMC_ERR_OUT_OF_MEMORY;
    size_t ntri = 0;
    qmc_status st =
        qmc__triangulate(s, pts, n, hole_counts, nholes, s->scratch_tri, &ntri);
    if (st != QMC_OK)
        return st;
    return qmc__scene_emit_triangulated(s, material, pts, nrm, total,
                                        s->scratch_tri, ntri, face, warn,
                                        added);
}

qmc_status qmc__scene_emit_triangulated(qmc_scene *s, uint32_t material,
                                        const double *pts, const double *nrm,
                                        size_t total, const uint32_t *tri,
                                        size_t ntri, uint32_t face, int warn,
                                        int *added)
{
    *added = 0;
    qmc_status st = qmc__scene_reserve(s, total, ntri, 1);
    if (st != QMC_OK)
        return st;
    size_t v0 = s->nv, t0 = s->nt;
    for (size_t i = 0; i < total; i++) {
        for (int k = 0; k < 3; k++) {
            s->xyz[3 * (v0 + i) + k] = (float)pts[3 * i + k];
            s->nrm[3 * (v0 + i) + k] = nrm ? (float)nrm[3 * i + k] : 0.0f;
        }
    }
    size_t kept = 0;
    for (size_t t = 0; t < ntri; t++) {
        uint32_t tt[3];
        for (int k = 0; k < 3; k++)
            tt[k] = (uint32_t)(v0 + tri[3 * t + k]);
        double c[3];
        qmc__tri_cross(s->xyz, tt, c);
        if (c[0] == 0.0 && c[1] == 0.0 && c[2] == 0.0)
            continue;
        memcpy(s->tri + 3 * (t0 + kept), tt, sizeof tt);
        kept++;
    }
    if (kept == 0) {
        if (warn)
            qmc__scene_warn(s, "polygon of zero area dropped");
        return QMC_OK;
    }
    s->nv += total;
    s->nt += kept;
    qmc__scene_close_element(s, material, t0, -1.0, face);
    *added = 1;
    return QMC_OK;
}

qmc_status qmc__scene_add_face(qmc_scene *s, uint32_t material,
                               const double *pts, const double *nrm, size_t n,
                               const size_t *hole_counts, size_t nholes)
{
    size_t total = n;
    for (size_t h = 0; h < nholes; h++) {
        if (hole_counts[h] > SIZE_MAX / 64 - total)
            return QMC_ERR_RANGE;
        total += hole_counts[h];
    }
    if (total > QMC__MAX_INDEX || nholes > QMC__MAX_INDEX ||
        total > QMC__MAX_INDEX - s->nfp || nholes > QMC__MAX_INDEX - s->nfh ||
        s->nitems >= QMC__MAX_INDEX)
        return QMC_ERR_RANGE;
    for (size_t i = 0; i < 3 * total; i++)
        if (!float_ok(pts[i]) || (nrm && !float_ok(nrm[i])))
            return QMC_ERR_INVALID_ARG;
    /* the face as the scene stores it: coordinates rounded to float, so
     * that meshing it again later starts from exactly the same polygon */
    double *p = qmc__malloc(&s->alloc, total * 6 * sizeof(double));
    if (!p)
        return QMC_ERR_OUT_OF_MEMORY;
    double *q = p + 3 * total;
    double lo[3] = {INFINITY, INFINITY, INFINITY},
           hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < 3 * total; i++) {
        p[i] = (double)(float)pts[i];
        q[i] = nrm ? (double)(float)nrm[i] : 0.0;
        lo[i % 3] = fmin(lo[i % 3], p[i]);
        hi[i % 3] = fmax(hi[i % 3], p[i]);
    }
    qmc_status st = QMC_OK;
    if (s->opt.element_size > 0.0) {
        /* no edge or diagonal is longer than the bounding box diagonal */
        double d = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) +
                        (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                        (hi[2] - lo[2]) * (hi[2] - lo[2]));
        if (!qmc__cells(d, s->opt.element_size))
            st = QMC_ERR_RANGE;
    }
    /* room for the record first: a failed add leaves the scene as it was */
    if (st == QMC_OK &&
        (qmc__grow(&s->alloc, (void **)&s->items, &s->cap_items, s->nitems + 1,
                   sizeof *s->items, s->nitems) ||
         qmc__grow(&s->alloc, (void **)&s->fpts, &s->cap_fp, s->nfp + total,
                   3 * sizeof(float), s->nfp) ||
         (nrm && qmc__grow(&s->alloc, (void **)&s->fnrm, &s->cap_fn,
                           s->nfn + total, 3 * sizeof(float), s->nfn)) ||
         (nholes && qmc__grow(&s->alloc, (void **)&s->fholes, &s->cap_fh,
                              s->nfh + nholes, sizeof(uint32_t), s->nfh))))
        st = QMC_ERR_OUT_OF_MEMORY;
    int added = 0;
    if (st == QMC_OK)
        st = qmc__scene_emit_polygon(s, material, p, nrm ? q : NULL, n,
                                     hole_counts, nholes, (uint32_t)s->nface, 1,
                                     &added);
    if (st == QMC_OK && added) {
        qmc__scene_item *it = &s->items[s->nitems++];
        it->kind = QMC__ITEM_FACE;
        it->material = material;
        it->first = (uint32_t)s->nfp;
        it->count = (uint32_t)total;
        it->u.f.n = (uint32_t)n;
        it->u.f.nholes = (uint32_t)nholes;
        it->u.f.hole0 = (uint32_t)s->nfh;
        it->u.f.nrm0 = nrm ? (uint32_t)s->nfn : QMC__NONE;
        for (size_t i = 0; i < 3 * total; i++) {
            s->fpts[3 * s->nfp + i] = (float)p[i];
            if (nrm)
                s->fnrm[3 * s->nfn + i] = (float)q[i];
        }
        s->nfp += total;
        if (nrm)
            s->nfn += total;
        for (size_t h = 0; h < nholes; h++)
            s->fholes[s->nfh++] = (uint32_t)hole_counts[h];
        s->nface++;
    }
    qmc__free(&s->alloc, p);
    return st;
}


qmc_status qmc_scene_add_polygon(qmc_scene *s, uint32_t material,
                                 const float *xyz, const float *normals,
                                 size_t n, const size_t *hole_counts,
                                 size_t nholes)
{
    if (!s || !xyz || n < 3 || (nholes && !hole_counts))
        return QMC_ERR_INVALID_ARG;
    if (s->finished)
        return QMC_ERR_STATE;
    if (material >= s->nm)
        return QMC_ERR_INVALID_ARG;
    size_t total = n;
    for (size_t h = 0; h < nholes; h++) {
        if (hole_counts[h] < 3)
            return QMC_ERR_INVALID_ARG;
        if (hole_counts[h] > SIZE_MAX / 64 - total)
            return QMC_ERR_RANGE;
        total += hole_counts[h];
    }
    if (total > SIZE_MAX / 64)
        return QMC_ERR_RANGE;
    double *p = qmc__malloc(&s->alloc, total * 6 * sizeof(double));
    if (!p)
        return QMC_ERR_OUT_OF_MEMORY;
    double *q = p + 3 * total;
    for (size_t i = 0; i < 3 * total; i++) {
        p[i] = xyz[i];
        q[i] = normals ? normals[i] : 0.0;
    }
    qmc_status st = qmc__scene_add_face(s, material, p, normals ? q : NULL, n,
                                        hole_counts, nholes);
    qmc__free(&s->alloc, p);
    return st;
}

typedef struct {
    uint32_t key, tri;
} elem_sort;

static int cmp_elem_sort(const void *a, const void *b)
{
    const elem_sort *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->tri < y->tri ? -1 : x->tri > y->tri;
}

qmc_status qmc_scene_add_triangles(qmc_scene *s, uint32_t material,
                                   const float *xyz, const float *normals,
                                   size_t nverts, const uint32_t *tri,
                                   size_t ntris, const uint32_t *element)
{
    if (!s)
        return QMC_ERR_INVALID_ARG;
    if (s->finished)
        return QMC_ERR_STATE;
    if ((nverts && !xyz) || (ntris && !tri) || material >= s->nm)
        return QMC_ERR_INVALID_ARG;
    for (size_t i = 0; i < 3 * nverts; i++)
        if (!float_ok(xyz[i]) || (normals && !float_ok(normals[i])))
            return QMC_ERR_INVALID_ARG;
    for (size_t i = 0; i < 3 * ntris; i++)
        if (tri[i] >= nverts)
            return QMC_ERR_INVALID_ARG;
    if (ntris == 0)
        return QMC_OK;
    if (ntris > SIZE_MAX / sizeof(elem_sort))
        return QMC_ERR_RANGE;
    qmc_status st = qmc__scene_reserve(s, nverts, ntris, ntris);
    if (st != QMC_OK)
        return st;
    if (s->nitems >= QMC__MAX_INDEX)
        return QMC_ERR_RANGE;
    if (qmc__grow(&s->alloc, (void **)&s->items, &s->cap_items, s->nitems + 1,
                  sizeof *s->items, s->nitems))
        return QMC_ERR_OUT_OF_MEMORY;
    elem_sort *order = qmc__malloc(&s->alloc, ntris * sizeof *order);
    if (!order)
        return QMC_ERR_OUT_OF_MEMORY;
    for (size_t t = 0; t < ntris; t++) {
        order[t].key = element ? element[t] : (uint32_t)t;
        order[t].tri = (uint32_t)t;
    }
    if (element)
        qsort(order, ntris, sizeof *order, cmp_elem_sort);
    size_t v0 = s->nv;
    memcpy(s->xyz + 3 * v0, xyz, 3 * nverts * sizeof(float));
    if (normals)
        memcpy(s->nrm + 3 * v0, normals, 3 * nverts * sizeof(float));
    else
        memset(s->nrm + 3 * v0, 0, 3 * nverts * sizeof(float));
    s->nv += nverts;
    qmc__scene_item *it = &s->items[s->nitems++];
    it->kind = QMC__ITEM_HOST;
    it->material = material;
    it->first = (uint32_t)v0;
    it->count = (uint32_t)nverts;
    it->u.h.t0 = (uint32_t)s->nt;
    it->u.h.e0 = (uint32_t)s->ne;
    size_t dropped = 0;
    for (size_t i = 0; i < ntris;) {
        size_t j = i;
        size_t t0 = s->nt;
        while (j < ntris && order[j].key == order[i].key) {
            uint32_t tt[3];
            for (int k = 0; k < 3; k++)
                tt[k] = (uint32_t)(v0 + tri[3 * (size_t)order[j].tri + k]);
            double c[3];
            qmc__tri_cross(s->xyz, tt, c);
            if (c[0] == 0.0 && c[1] == 0.0 && c[2] == 0.0) {
                dropped++;
            } else {
                memcpy(s->tri + 3 * s->nt, tt, sizeof tt);
                s->nt++;
            }
            j++;
        }
        if (s->nt > t0)
            qmc__scene_close_element(s, material, t0, -1.0,
                                     (uint32_t)s->nface++);
        i = j;
    }
    it->u.h.nt = (uint32_t)(s->nt - it->u.h.t0);
    it->u.h.ne = (uint32_t)(s->ne - it->u.h.e0);
    qmc__free(&s->alloc, order);
    if (dropped)
        qmc__scene_warn(s, "%zu triangle(s) of zero area dropped", dropped);
    return QMC_OK;
}

/* ---- finish: bounds, emitters, info, closedness ---------------------- */

/* An undirected edge of welded vertex ids a < b, with the number of
 * triangles using it and the sum of their directions (+1 for a->b). */
typedef struct {
    uint32_t a, b;
    int32_t count, dir;
} edge_rec;

uint64_t qmc__hash_fpos(const float *p)
{
    uint32_t u[3];
    memcpy(u, p, sizeof u);
    for (int k = 0; k < 3; k++)
        if ((u[k] & 0x7fffffffu) == 0)
            u[k] = 0; /* -0 == +0 */
    return qmc__hash3(u[0], u[1], u[2]);
}

int qmc__fpos_eq(const float *p, const float *q)
{
    return p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
}

/* Closed: every edge (vertices matched by exact position) is used by
 * exactly two triangles walking it in opposite directions. Hash tables,
 * linear in the size. -1 on OOM, else 0/1. */
static int compute_closed(qmc_scene *s)
{
    if (s->nt == 0)
        return 0;
    /* a necessary condition first, without memory: the area vectors of a
     * closed surface add up to zero (most scenes fail it) */
    double sum[3] = {0, 0, 0}, total = 0;
    for (size_t t = 0; t < s->nt; t++) {
        double c[3];
        qmc__tri_cross(s->xyz, s->tri + 3 * t, c);
        for (int k = 0; k < 3; k++)
            sum[k] += c[k];
        total += sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    }
    if (sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) >
        1e-7 * total)
        return 0;
    if (s->nv > SIZE_MAX / 8 || s->nt > SIZE_MAX / 64)
        return -1;
    size_t cap = 16;
    while (cap < 2 * s->nv)
        cap *= 2;
    size_t ecap = 16;
    while (ecap < 4 * s->nt)
        ecap *= 2;
    uint32_t *table = qmc__malloc(&s->alloc, cap * sizeof *table);
    uint32_t *weld = qmc__malloc(&s->alloc, s->nv * sizeof *weld);
    edge_rec *e = qmc__malloc(&s->alloc, ecap * sizeof *e);
    int result = -1;
    if (!table || !weld || !e)
        goto done;
    memset(table, 0xff, cap * sizeof *table);
    for (size_t v = 0; v < s->nv; v++) {
        const float *p = s->xyz + 3 * v;
        size_t h = (size_t)qmc__hash_fpos(p) & (cap - 1);
        for (;;) {
            if (table[h] == 0xffffffffu) {
                table[h] = (uint32_t)v;
                weld[v] = (uint32_t)v;
                break;
            }
            if (qmc__fpos_eq(s->xyz + 3 * (size_t)table[h], p)) {
                weld[v] = table[h];
                break;
            }
            h = (h + 1) & (cap - 1);
        }
    }
    for (size_t i = 0; i < ecap; i++)
        e[i].count = 0;
    result = 1;
    for (size_t t = 0; t < s->nt && result; t++) {
        for (int k = 0; k < 3; k++) {
            uint32_t a = weld[s->tri[3 * t + k]];
            uint32_t b = weld[s->tri[3 * t + (k + 1) % 3]];
            int dir = 1;
            if (a == b) {
                result = 0; /* a collapsed edge */
                break;
            }
            if (a > b) {
                uint32_t x = a;
                a = b;
                b = x;
                dir = -1;
            }
            size_t h = (size_t)qmc__hash3(a, b, 0) & (ecap - 1);
            while (e[h].count && (e[h].a != a || e[h].b != b))
                h = (h + 1) & (ecap - 1);
            if (!e[h].count) {
                e[h].a = a;
                e[h].b = b;
                e[h].dir = 0;
            }
            e[h].count++;
            e[h].dir += dir;
            if (e[h].count > 2) {
                result = 0;
                break;
            }
        }
    }
    for (size_t i = 0; i < ecap && result; i++)
        if (e[i].count && (e[i].count != 2 || e[i].dir != 0))
            result = 0;
done:
    qmc__free(&s->alloc, table);
    qmc__free(&s->alloc, weld);
    qmc__free(&s->alloc, e);
    return result;
}

/* Copy *data (cap elements, used of them in use) into a block of exactly
 * `used` elements; on failure (or when nothing is to gain) keep it. */
static void shrink(const qmc__alloc *a, void **data, size_t *cap, size_t used,
                   size_t elem)
{
    if (!*data || *cap == used)
        return;
    if (used == 0) {
        qmc__free(a, *data);
        *data = NULL;
        *cap = 0;
        return;
    }
    void *p = qmc__malloc(a, used * elem);
    if (!p)
        return;
    memcpy(p, *data, used * elem);
    qmc__free(a, *data);
    *data = p;
    *cap = used;
}

qmc_status qmc_scene_finish(qmc_scene *s)
{
    if (!s)
        return QMC_ERR_INVALID_ARG;
    if (s->finished)
        return QMC_ERR_STATE;
    if (s->opt.element_size > 0.0 && s->mesh_edge != s->opt.element_size) {
        qmc_status st = qmc__scene_mesh_in_place(s);
        if (st != QMC_OK)
            return st;
        s->mesh_edge = s->opt.element_size;
    }
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    size_t nemit = 0;
    for (size_t k = 0; k < s->ne; k++) {
        const qmc_material *m = &s->mat[s->elem[k].material];
        if (m->emission[0] > 0 || m->emission[1] > 0 || m->emission[2] > 0)
            nemit++;
    }
    qmc_scene_emitter *em = NULL;
    if (nemit) {
        em = qmc__calloc(&s->alloc, nemit, sizeof *em);
        if (!em)
            return QMC_ERR_OUT_OF_MEMORY;
    }
    int closed = compute_closed(s);
    if (closed < 0) {
        qmc__free(&s->alloc, em);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    /* the luminance Y of an RGB triple: the middle row of RGB -> XYZ */
    double M[3][3];
    qmc__rgb_to_xyz(s->opt.primaries, M);
    size_t ie = 0;
    for (size_t k = 0; k < s->ne; k++) {
        const qmc_scene_element *e = &s->elem[k];
        const qmc_material *m = &s->mat[e->material];
        info.total_area += e->area;
        if (k == 0 || e->area < info.element_area_min)
            info.element_area_min = e->area;
        if (k == 0 || e->area > info.element_area_max)
            info.element_area_max = e->area;
        for (int c = 0; c < 3; c++) {
            if (m->rho_d[c] > 0)
                info.has_diffuse = 1;
            if (m->rho_s[c] > 0)
                info.has_specular = 1;
            if (m->tau_d[c] > 0 || m->tau_s[c] > 0)
                info.has_transmission = 1;
        }
        if (m->emission[0] > 0 || m->emission[1] > 0 || m->emission[2] > 0) {
            qmc_scene_emitter *r = &em[ie++];
            r->element = (uint32_t)k;
            r->sides = m->sides;
            r->area = e->area;
            r->flux_per_side =
                3.14159265358979323846 * e->area *
                (M[1][0] * m->emission[0] + M[1][1] * m->emission[1] +
                 M[1][2] * m->emission[2]);
            for (int c = 0; c < 3; c++)
                r->power[c] = 3.14159265358979323846 * e->area *
                              m->emission[c] * m->sides;
            info.emitted_flux += r->flux_per_side * m->sides;
        }
    }
    for (size_t v = 0; v < s->nv; v++) {
        const float *p = s->xyz + 3 * v;
        const float *n = s->nrm + 3 * v;
        if (n[0] != 0 || n[1] != 0 || n[2] != 0)
            info.has_shading_normals = 1;
        for (int k = 0; k < 3; k++) {
            if (v == 0 || p[k] < info.bounds_min[k])
                info.bounds_min[k] = p[k];
            if (v == 0 || p[k] > info.bounds_max[k])
                info.bounds_max[k] = p[k];
        }
    }
    info.vertex_count = s->nv;
    info.triangle_count = s->nt;
    info.element_count = s->ne;
    info.material_count = s->nm;
    info.emitter_count = nemit;
    info.has_emitters = nemit > 0;
    info.closed = closed;
    info.face_count = s->nface;
    info.mesh_max_edge = s->mesh_edge;
    info.mesh_max_area = s->mesh_area;
    s->emit = em;
    s->nemit = nemit;
    s->info = info;
    s->finished = 1;
    qmc__free(&s->alloc, s->scratch_tri);
    qmc__free(&s->alloc, s->scratch);
    s->scratch_tri = NULL;
    s->scratch = NULL;
    s->cap_scratch_tri = s->cap_scratch = 0;
    /* the original faces at their exact size (kept as they are when
     * there is no memory for the copy) */
    shrink(&s->alloc, (void **)&s->items, &s->cap_items, s->nitems,
           sizeof *s->items);
    shrink(&s->alloc, (void **)&s->fpts, &s->cap_fp, s->nfp,
           3 * sizeof(float));
    shrink(&s->alloc, (void **)&s->fnrm, &s->cap_fn, s->nfn,
           3 * sizeof(float));
    shrink(&s->alloc, (void **)&s->fholes, &s->cap_fh, s->nfh,
           sizeof(uint32_t));
    return QMC_OK;
}

qmc_status qmc_scene_get_info(const qmc_scene *s, qmc_scene_info *info)
{
    if (!s || !info)
        return QMC_ERR_INVALID_ARG;
    if (!s->finished)
        return QMC_ERR_STATE;
    size_t want = info->struct_size ? info->struct_size : sizeof *info;
    if (want > sizeof *info || want < sizeof(size_t) * 2)
        return QMC_ERR_INVALID_ARG;
    qmc_scene_info full = s->info;
    full.warning_count = s->nwarn_total;
    full.struct_size = want;
    memcpy(info, &full, want);
    return QMC_OK;
}

const float *qmc_scene_vertices(const qmc_scene *s, size_t *count)
{
    if (count)
        *count = s ? s->nv : 0;
    return s ? s->xyz : NULL;
}

const float *qmc_scene_normals(const qmc_scene *s, size_t *count)
{
    if (count)
        *count = s ? s->nv : 0;
    return s ? s->nrm : NULL;
}

const uint32_t *qmc_scene_triangles(const qmc_scene *s, size_t *count)
{
    if (count)
        *count = s ? s->nt : 0;
    return s ? s->tri : NULL;
}

const uint32_t *qmc_scene_triangle_elements(const qmc_scene *s, size_t *count)
{
    if (count)
        *count = s ? s->nt : 0;
    return s ? s->tri_elem : NULL;
}

const qmc_scene_element *qmc_scene_element_get(const qmc_scene *s, size_t k)
{
    return s && k < s->ne ? &s->elem[k] : NULL;
}

const qmc_material *qmc_scene_material_get(const qmc_scene *s, size_t i)
{
    return s && i < s->nm ? &s->mat[i] : NULL;
}

const qmc_scene_emitter *qmc_scene_emitter_get(const qmc_scene *s, size_t i)
{
    return s && i < s->nemit ? &s->emit[i] : NULL;
}

size_t qmc_scene_emitter_count(const qmc_scene *s) { return s ? s->nemit : 0; }

size_t qmc_scene_warning_kept(const qmc_scene *s)
{
    return s ? s->nwarn_kept : 0;
}

const qmc_error_info *qmc_scene_warning(const qmc_scene *s, size_t i)
{
    return s && i < s->nwarn_kept ? &s->warn[i] : NULL;
}

/* ---- the furnace of the paper's Table 1 ------------------------------- */

qmc_status qmc_scene_make_furnace(qmc_scene **out, unsigned n, double rho,
                                  double L0, const qmc_scene_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    if (n == 0 || n > 1024 || !(rho >= 0.0 && rho < 1.0) || !isfinite(L0) ||
        L0 < 0.0)
        return QMC_ERR_INVALID_ARG;
    qmc_scene *s = NULL;
    qmc_status st = qmc_scene_create(&s, opt);
    if (st != QMC_OK)
        return st;
    qmc_material m;
    qmc_material_default(&m);
    for (int c = 0; c < 3; c++) {
        m.rho_d[c] = rho;
        m.emission[c] = L0;
    }
    m.sides = 1;
    m.name = "furnace";
    uint32_t id = 0;
    st = qmc_scene_add_material(s, &m, &id);
    /* corners counter-clockwise seen from inside the cube */
    static const double faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, /* z = 0 */
        {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1}, /* z = 1 */
        {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1}, /* x = 0 */
        {1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0}, /* x = 1 */
        {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0}, /* y = 0 */
        {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1}, /* y = 1 */
    };
    /* six faces, meshed by qmc_scene_finish into n x n grids */
    s->opt.element_size = 1.0 / n;
    for (int f = 0; f < 6 && st == QMC_OK; f++)
        st = qmc__scene_add_face(s, id, faces[f], NULL, 4, NULL, 0);
    if (st == QMC_OK)
        st = qmc_scene_finish(s);
    if (st != QMC_OK) {
        qmc_scene_destroy(s);
        return st;
    }
    *out = s;
    return QMC_OK;
}
