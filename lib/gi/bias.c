/*
 * The element bias of the solver's image, estimated from a coarser
 * resolution of the same particle pass.
 *
 * A coarse element is the union of the elements of one original face
 * whose centroids fall in one cell of a grid of twice the mesh bound h;
 * its L is the area-weighted mean of theirs, the value a mesh of about
 * 2h would have had from the same paths. The render reads both at every
 * SCR ray of the first surface, so the difference D of the two indirect
 * terms costs one more load a ray and carries little noise of its own.
 * With an error c h^p, D = c h^p (2^p - 1) and the image's own error is
 * D / (2^p - 1) (Richardson). The order is taken as p = 1, that of a
 * piecewise-constant L: the larger estimate, so that a target stops late
 * rather than early. Measured (docs/accuracy.md, "Images"): about right
 * on the Cornell box, 1.6 times the error on the RenderPark office, whose
 * elements converge faster. A second level of 4h, to read p off the
 * image, was tried and dropped: from 2h to 4h it changed no faster than
 * from h to 2h on either scene, so it gave p = 1 too.
 *
 * SPDX-License-Identifier: MIT
 */
#include <stdlib.h>

#include "gi/gi_internal.h"

typedef struct cell_key {
    uint32_t face;
    int32_t c[3];
    uint32_t element;
} cell_key;

static int cell_compare(const void *pa, const void *pb)
{
    const cell_key *a = pa, *b = pb;
    if (a->face != b->face)
        return a->face < b->face ? -1 : 1;
    for (int i = 0; i < 3; i++)
        if (a->c[i] != b->c[i])
            return a->c[i] < b->c[i] ? -1 : 1;
    return a->element < b->element ? -1 : a->element > b->element;
}

static int32_t cell_of(double x, double size)
{
    double c = floor(x / size);
    if (c < -2147483647.0)
        return -2147483647;
    if (c > 2147483647.0)
        return 2147483647;
    return (int32_t)c;
}

/* Area-weighted centroids of the elements: 3 doubles each. */
static double *element_centroids(const qmc_gi *g)
{
    double *cen = qmc__calloc(&g->alloc, 3 * g->nelements, sizeof *cen);
    if (!cen)
        return NULL;
    for (size_t t = 0; t < g->ntris; t++) {
        const float *a = g->xyz + 3 * g->tri[3 * t];
        const float *b = g->xyz + 3 * g->tri[3 * t + 1];
        const float *c = g->xyz + 3 * g->tri[3 * t + 2];
        double area = qmc__gi_triangle_area(g, t);
        double *ce = cen + 3 * (size_t)g->tri_element[t];
        for (int i = 0; i < 3; i++)
            ce[i] += area * ((double)a[i] + b[i] + c[i]) / 3.0;
    }
    for (size_t k = 0; k < g->nelements; k++)
        for (int i = 0; i < 3; i++)
            cen[3 * k + i] /= g->elem_area[k];
    return cen;
}

/* The coarse elements of level j: of[k] for every element, and the
 * number formed. */
static qmc_status group_elements(qmc_gi *g, const double *cen, double size,
                                 cell_key *keys, uint32_t *of, size_t *groups)
{
    for (size_t k = 0; k < g->nelements; k++) {
        const qmc_scene_element *el = qmc_scene_element_get(g->scene, k);
        keys[k].face = el ? el->face : 0;
        for (int i = 0; i < 3; i++)
            keys[k].c[i] = cell_of(cen[3 * k + i], size);
        keys[k].element = (uint32_t)k;
    }
    qsort(keys, g->nelements, sizeof *keys, cell_compare);
    size_t n = 0;
    for (size_t i = 0; i < g->nelements; i++) {
        if (i > 0 && (keys[i].face != keys[i - 1].face ||
                      memcmp(keys[i].c, keys[i - 1].c, sizeof keys[i].c) != 0))
            n++;
        of[keys[i].element] = (uint32_t)n;
    }
    *groups = n + 1;
    return QMC_OK;
}

qmc_status qmc__gi_coarse_build(qmc_gi *g)
{
    if (g->coarse[0].of || !(g->mesh_max_edge > 0) || g->nelements == 0)
        return QMC_OK;
    cell_key *keys = qmc__malloc(&g->alloc, g->nelements * sizeof *keys);
    double *cen = element_centroids(g);
    qmc_status st = keys && cen ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
    size_t before = g->nelements;
    for (int j = 0; st == QMC_OK && j < QMC__GI_COARSE_LEVELS; j++) {
        qmc__gi_coarse *c = &g->coarse[j];
        c->of = qmc__malloc(&g->alloc, g->nelements * sizeof *c->of);
        if (!c->of) {
            st = QMC_ERR_OUT_OF_MEMORY;
            break;
        }
        group_elements(g, cen, g->mesh_max_edge * (double)(2 << j), keys,
                       c->of, &c->n); /* cells of 2h, 4h, ... */
        c->L = qmc__calloc(&g->alloc, 6 * c->n, sizeof *c->L);
        c->area = qmc__calloc(&g->alloc, 2 * c->n, sizeof *c->area);
        if (!c->L || !c->area) {
            st = QMC_ERR_OUT_OF_MEMORY;
            break;
        }
        for (size_t k = 0; k < g->nelements; k++)
            for (int side = 0; side < 2; side++)
                c->area[2 * (size_t)c->of[k] + side] +=
                    g->side_open[2 * k + side];
        /* a level no coarser than the one below tells nothing */
        if (c->n >= before)
            st = QMC_ERR_UNSUPPORTED;
        before = c->n;
    }
    qmc__free(&g->alloc, cen);
    qmc__free(&g->alloc, keys);
    if (st != QMC_OK)
        qmc__gi_coarse_free(g);
    return st == QMC_ERR_UNSUPPORTED ? QMC_OK : st;
}

void qmc__gi_coarse_update(qmc_gi *g)
{
    for (int j = 0; g->coarse[0].of && j < QMC__GI_COARSE_LEVELS; j++) {
        qmc__gi_coarse *c = &g->coarse[j];
        memset(c->L, 0, 6 * c->n * sizeof *c->L);
        for (size_t k = 0; k < g->nelements; k++) {
            double *to = c->L + 6 * (size_t)c->of[k];
            const double *from = g->L + 6 * k;
            for (int i = 0; i < 6; i++)
                to[i] += g->side_open[2 * k + i / 3] * from[i];
        }
        for (size_t m = 0; m < c->n; m++)
            for (int i = 0; i < 6; i++)
                if (c->area[2 * m + i / 3] > 0)
                    c->L[6 * m + i] /= c->area[2 * m + i / 3];
    }
}

void qmc__gi_coarse_free(qmc_gi *g)
{
    for (int j = 0; j < QMC__GI_COARSE_LEVELS; j++) {
        qmc__gi_coarse *c = &g->coarse[j];
        qmc__free(&g->alloc, c->of);
        qmc__free(&g->alloc, c->L);
        qmc__free(&g->alloc, c->area);
        memset(c, 0, sizeof *c);
    }
}
