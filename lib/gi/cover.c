/*
 * The parts of the elements that light cannot reach.
 *
 * An element's L_Ak is the power that reached it over its area. Where
 * part of that area lies under something in contact with it (the floor
 * under a block), or in a gap thinner than any view of it (a ceiling
 * behind a lamp hung just below it), the mean over the whole element
 * mixes the dark or the trapped light there into what the render reads
 * next to it: a light leak. Each triangle is therefore cut into 64 cells
 * (8 x 8 in barycentric coordinates), and a cell side counts as covered
 * when every probe ray from its centre is blocked at once: it meets a
 * surface within 1/5000 of the scene's diagonal, or the back of a
 * surface (the inside of a closed solid). Four points of each triangle
 * side are probed first; only the triangles across a contact, where they
 * disagree, have their cells probed one by one. The particle pass then leaves
 * out the hits in covered cells, and L_Ak is the mean over the rest: the
 * part of the element that the render can see.
 *
 * The back-face test trusts the scene's orientation (outward normals on
 * solids, inward on rooms). When it would cover more than a quarter of
 * the lamps' emitting area, the orientation is not that, and only the
 * distance test is used. Misjudging a cell is harmless to the mean in the
 * sense that matters: a cell left out loses its hits and its area alike,
 * so L_Ak stays the mean over the cells kept. An element whose cells are
 * all covered keeps them all.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi_internal.h"

#define PROBES 5           /* the normal and 4 cosine-spread directions  */
#define FINE_PROBES 2      /* of them for each cell of a triangle across a
                              contact: the normal and one at 52 degrees  */
#define GAP 2e-4           /* blocked within this share of the diagonal   */
#define FINE 16            /* cells probed one by one on triangles wider
                              than FINE gaps                             */
#define MOST_INSIDE 0.25   /* of the lamps: beyond, the normals are off   */
#define CELL_COUNT (QMC__GI_CELLS * QMC__GI_CELLS)

/* Centre of cell `cell` (qmc__gi_cell_of's numbering) in the barycentric
 * (u, v) of its triangle. */
static void cell_centre(unsigned cell, double *u, double *v)
{
    const unsigned n = QMC__GI_CELLS;
    unsigned j = 0;
    while (j + 1 < n && 2 * n * (j + 1) - (j + 1) * (j + 1) <= cell)
        j++;
    unsigned at = cell - (2 * n * j - j * j);
    unsigned i = at / 2, upper = at & 1u;
    double off = upper ? 2.0 / 3.0 : 1.0 / 3.0;
    *u = (i + off) / n;
    *v = (j + off) / n;
}

/* Probe direction d of the fixed set about n (d = 0: n itself). */
static void probe_dir(const double n[3], unsigned d, double out[3])
{
    if (d == 0) {
        memcpy(out, n, 3 * sizeof *out);
        return;
    }
    /* a Hammersley set of PROBES - 1 = 4 in (sin^2 theta, phi) */
    unsigned k = d - 1, rev = ((k & 1u) << 1) | ((k >> 1) & 1u);
    qmc__gi_cosine_dir(n, (k + 0.5) / 4.0, (rev + 0.5) / 4.0, out);
}

typedef struct cover_ctx {
    qmc_gi *g;
    double gap;
    uint64_t *near;   /* 2 per triangle (a side each): the cells blocked
                         by distance alone                             */
    uint64_t *any;    /* the same, by distance or back face             */
} cover_ctx;

/* Probe one cell side: which of the two tests block every probe. */
static void probe_cell(const cover_ctx *c, const double p[3],
                       const double n[3], unsigned probes, int *near, int *any)
{
    /* the normal, the one at 52 degrees, then the others */
    static const unsigned order[PROBES] = {0, 3, 1, 2, 4};
    *near = *any = 1;
    for (unsigned d = 0; d < probes && (*near || *any); d++) {
        double dir[3];
        probe_dir(n, order[d], dir);
        qmc_hit h;
        if (!qmc__gi_cast(c->g, p, n, dir, INFINITY, &h)) {
            *near = *any = 0;
            break;
        }
        int close = h.t < c->gap;
        int back = dir[0] * h.ng[0] + dir[1] * h.ng[1] + dir[2] * h.ng[2] > 0;
        *near = *near && close;
        *any = *any && (close || back);
    }
}

/* Probe the point (u, v) of a triangle on the side of normal n. */
static void probe_point(const cover_ctx *c, const float *const v[3],
                        double u, double w, const double n[3],
                        unsigned probes, int *near, int *any)
{
    double p[3];
    for (int i = 0; i < 3; i++)
        p[i] = (1.0 - u - w) * v[0][i] + u * v[1][i] + w * v[2][i];
    probe_cell(c, p, n, probes, near, any);
}

/* Probe the cells `cells` (bits) of the side of normal n of a triangle
 * with the first `probes` rays, adding the blocked ones to near and any. */
static void probe_cells(const cover_ctx *c, const float *const v[3],
                        const double n[3], uint64_t cells, unsigned probes,
                        uint64_t *near, uint64_t *any)
{
    for (unsigned cell = 0; cell < CELL_COUNT; cell++) {
        if (!((cells >> cell) & 1u))
            continue;
        double u, w;
        cell_centre(cell, &u, &w);
        int bn, ba;
        probe_point(c, v, u, w, n, probes, &bn, &ba);
        uint64_t bit = (uint64_t)1 << cell;
        if (bn)
            *near |= bit;
        if (ba)
            *any |= bit;
    }
}

/* Points next to the three corners (1/64 of the way to the centre) and
 * the centre. When they agree (a triangle in the open, or inside a solid
 * or a gap), the triangle is taken to be alike all over; only the rest,
 * the triangles across a contact, have every cell probed. */
static const double first_points[4][2] = {
    {1.0 / 192, 1.0 / 192}, {1.0 - 2.0 / 192, 1.0 / 192},
    {1.0 / 192, 1.0 - 2.0 / 192}, {1.0 / 3, 1.0 / 3}};

static double longest_edge(const float *const v[3])
{
    double most = 0;
    for (int e = 0; e < 3; e++) {
        const float *a = v[e], *b = v[(e + 1) % 3];
        double d2 = 0;
        for (int i = 0; i < 3; i++)
            d2 += ((double)b[i] - a[i]) * ((double)b[i] - a[i]);
        most = d2 > most ? d2 : most;
    }
    return sqrt(most);
}

/* Covered cells (bits) of one side of a triangle, by distance (near) and
 * by distance or back face (any). */
static void cover_side(const cover_ctx *c, const float *const v[3],
                       const double n[3], uint64_t *near, uint64_t *any)
{
    const uint64_t all = CELL_COUNT == 64 ? ~(uint64_t)0
                                          : ((uint64_t)1 << CELL_COUNT) - 1;
    unsigned nn = 0, na = 0;
    for (int k = 0; k < 4; k++) {
        int bn, ba;
        probe_point(c, v, first_points[k][0], first_points[k][1], n, PROBES,
                    &bn, &ba);
        nn += (unsigned)bn;
        na += (unsigned)ba;
    }
    *near = *any = 0;
    if (na == 0)
        return;
    if (na == 4 && (nn == 0 || nn == 4)) {
        *any = all;
        *near = nn ? all : 0;
        return;
    }
    /* a triangle across a contact, if it is large enough for its cells
     * to tell more than the contact's own blur */
    if (longest_edge(v) > FINE * c->gap)
        probe_cells(c, v, n, all, FINE_PROBES, near, any);
}

static void cover_triangle(void *vctx, unsigned worker, size_t t)
{
    (void)worker;
    cover_ctx *c = vctx;
    const qmc_gi *g = c->g;
    const float *v[3] = {g->xyz + 3 * g->tri[3 * t],
                         g->xyz + 3 * g->tri[3 * t + 1],
                         g->xyz + 3 * g->tri[3 * t + 2]};
    double e1[3], e2[3], ng[3];
    for (int i = 0; i < 3; i++) {
        e1[i] = (double)v[1][i] - v[0][i];
        e2[i] = (double)v[2][i] - v[0][i];
    }
    qmc__cross3(e1, e2, ng);
    uint64_t *near = c->near + 2 * t, *any = c->any + 2 * t;
    near[0] = near[1] = any[0] = any[1] = 0;
    const qmc__gi_material *m =
        &g->mat[qmc__gi_material_of(g, qmc__gi_element_of(g, (uint32_t)t))];
    if (qmc__normalize3(ng) && (m->diffuse || m->emits)) {
        for (int side = 0; side < m->sides; side++) {
            double n[3];
            for (int i = 0; i < 3; i++)
                n[i] = side ? -ng[i] : ng[i];
            cover_side(c, v, n, &near[side], &any[side]);
        }
    }
}

static unsigned count_bits(uint64_t x)
{
    unsigned n = 0;
    for (; x; x &= x - 1)
        n++;
    return n;
}

/* The area of each element side that the mask leaves open. */
static void open_area(qmc_gi *g, const uint64_t *mask, double *open)
{
    for (size_t k = 0; k < 2 * g->nelements; k++)
        open[k] = 0;
    for (size_t t = 0; t < g->ntris; t++) {
        uint32_t k = qmc__gi_element_of(g, (uint32_t)t);
        int sides = g->mat[qmc__gi_material_of(g, k)].sides;
        double A = qmc__gi_triangle_area(g, t);
        for (int side = 0; side < sides; side++) {
            unsigned shut = count_bits(mask[2 * t + side]);
            open[2 * k + side] += A - A * shut / CELL_COUNT;
        }
    }
}

/* The share of the emitting area that faces the back of surfaces all
 * round (covered by the back-face test, not by distance). A lamp lights
 * the open, so a large share means the scene's normals do not face the
 * way the back-face test assumes. */
static double lamps_inside(const qmc_gi *g, const uint64_t *near,
                           const uint64_t *any)
{
    double all = 0, inside = 0;
    for (size_t i = 0; i < g->nemit; i++) {
        const qmc__gi_emitter *e = &g->emit[i];
        size_t at = 2 * (size_t)e->triangle + (e->sign < 0);
        inside += e->area * count_bits(any[at] & ~near[at]) / CELL_COUNT;
        all += e->area;
    }
    return all > 0 ? inside / all : 0.0;
}

qmc_status qmc__gi_cover_build(qmc_gi *g)
{
    size_t nt = 2 * (g->ntris ? g->ntris : 1);
    size_t ne = g->nelements ? g->nelements : 1;
    cover_ctx c = {g, GAP * g->diag, NULL, NULL};
    c.near = qmc__malloc(&g->alloc, nt * sizeof *c.near);
    c.any = qmc__malloc(&g->alloc, nt * sizeof *c.any);
    g->side_area = qmc__malloc(&g->alloc, 2 * ne * sizeof *g->side_area);
    g->side_open = qmc__malloc(&g->alloc, 2 * ne * sizeof *g->side_open);
    qmc_status st = c.near && c.any && g->side_area && g->side_open
                        ? QMC_OK
                        : QMC_ERR_OUT_OF_MEMORY;
    /* only the solver's render through the elements reads L_Ak */
    int wanted = g->opt.reachable_area &&
                 g->opt.method == QMC_GI_METHOD_SOLVER &&
                 g->opt.indirect == QMC_GI_INDIRECT_ELEMENTS;
    if (st == QMC_OK && wanted)
        st = qmc__gi_parallel(g->threads, g->ntris, cover_triangle, &c);
    else if (st == QMC_OK) {
        memset(c.near, 0, nt * sizeof *c.near);
        memset(c.any, 0, nt * sizeof *c.any);
    }
    uint64_t *mask = c.any;
    if (st == QMC_OK && lamps_inside(g, c.near, c.any) > MOST_INSIDE)
        mask = c.near;
    if (st == QMC_OK) {
        open_area(g, mask, g->side_area);
        memcpy(g->side_open, g->side_area, 2 * ne * sizeof *g->side_open);
        /* an element side covered all over keeps all of its cells */
        for (size_t t = 0; t < g->ntris; t++) {
            uint32_t k = qmc__gi_element_of(g, (uint32_t)t);
            for (int side = 0; side < 2; side++)
                if (!(g->side_area[2 * k + side] > 0))
                    mask[2 * t + side] = 0;
        }
        open_area(g, mask, g->side_area);
        qmc__free(&g->alloc, mask == c.any ? c.near : c.any);
        /* nothing covered: the particle pass need not look */
        size_t shut = 0;
        for (size_t i = 0; i < 2 * g->ntris; i++)
            shut += mask[i] != 0;
        if (shut == 0) {
            qmc__free(&g->alloc, mask);
            mask = NULL;
        }
        g->tri_cover = mask;
    } else {
        qmc__free(&g->alloc, c.near);
        qmc__free(&g->alloc, c.any);
    }
    return st;
}
