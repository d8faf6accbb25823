/*
 * Triangulation of planar polygons with holes: holes are joined to the
 * outer loop by bridges (the visible-vertex method: ray to the right of a
 * hole's rightmost vertex), then the single loop is cut into triangles by
 * ear clipping in the polygon's own plane, projected on the two axes of
 * least normal component.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "scene/scene_internal.h"

typedef struct {
    double *u, *v;  /* 2D coordinates per input vertex            */
    uint32_t *poly; /* merged loop: indices of input vertices     */
    uint32_t *prev, *next;
    size_t len;
} tri_work;

static double orient(const tri_work *w, uint32_t a, uint32_t b, uint32_t c)
{
    return (w->u[b] - w->u[a]) * (w->v[c] - w->v[a]) -
           (w->v[b] - w->v[a]) * (w->u[c] - w->u[a]);
}

static int same_pos(const tri_work *w, uint32_t a, uint32_t b)
{
    return w->u[a] == w->u[b] && w->v[a] == w->v[b];
}

static double loop_area(const tri_work *w, const uint32_t *idx, size_t n)
{
    double a = 0.0;
    for (size_t i = 0; i < n; i++) {
        uint32_t p = idx[i], q = idx[(i + 1) % n];
        a += w->u[p] * w->v[q] - w->u[q] * w->v[p];
    }
    return 0.5 * a;
}

/* Point p inside or on triangle abc (counter-clockwise). */
static int in_tri(const tri_work *w, uint32_t a, uint32_t b, uint32_t c,
                  uint32_t p)
{
    return orient(w, a, b, p) >= 0.0 && orient(w, b, c, p) >= 0.0 &&
           orient(w, c, a, p) >= 0.0;
}

/* M lies inside the angle of the loop at position i (between its
 * neighbours), for a convex or a reflex corner. */
static int locally_inside(const tri_work *w, size_t i, uint32_t M)
{
    uint32_t a = w->poly[i];
    uint32_t pv = w->poly[i ? i - 1 : w->len - 1];
    uint32_t nx = w->poly[i + 1 < w->len ? i + 1 : 0];
    if (orient(w, pv, a, nx) >= 0.0)
        return orient(w, a, M, nx) <= 0.0 && orient(w, a, pv, M) <= 0.0;
    return orient(w, a, M, pv) > 0.0 || orient(w, a, nx, M) > 0.0;
}

/* Join the hole loop h[0..m-1] (clockwise) to w->poly. */
static void bridge_hole(tri_work *w, const uint32_t *h, size_t m)
{
    /* rightmost vertex of the hole */
    size_t hm = 0;
    for (size_t i = 1; i < m; i++)
        if (w->u[h[i]] > w->u[h[hm]] ||
            (w->u[h[i]] == w->u[h[hm]] && w->v[h[i]] < w->v[h[hm]]))
            hm = i;
    uint32_t M = h[hm];
    double mx = w->u[M], my = w->v[M];
    /* closest edge crossing the ray y = my to the right of M */
    size_t best = (size_t)-1;
    double bx = INFINITY;
    for (size_t i = 0; i < w->len; i++) {
        uint32_t a = w->poly[i], b = w->poly[(i + 1) % w->len];
        double ay = w->v[a], by = w->v[b];
        if ((ay > my) == (by > my) && ay != my && by != my)
            continue;
        if (ay == by) {
            if (ay != my)
                continue;
            double x = w->u[a] < w->u[b] ? w->u[a] : w->u[b];
            if (x >= mx && x < bx) {
                bx = x;
                best = w->u[a] < w->u[b] ? i : (i + 1) % w->len;
                best |= (size_t)1 << (sizeof(size_t) * 8 - 1);
            }
            continue;
        }
        double t = (my - ay) / (by - ay);
        if (t < 0.0 || t > 1.0)
            continue;
        double x = w->u[a] + t * (w->u[b] - w->u[a]);
        if (x >= mx && x < bx) {
            bx = x;
            /* candidate: the endpoint of larger u (or the one on the ray) */
            size_t pick;
            if (t == 0.0)
                pick = i;
            else if (t == 1.0)
                pick = (i + 1) % w->len;
            else
                pick = w->u[a] > w->u[b] ? i : (i + 1) % w->len;
            best = pick | ((size_t)1 << (sizeof(size_t) * 8 - 1));
        }
    }
    size_t pi;
    if (best == (size_t)-1) {
        /* the hole is not inside the outer loop: join to the nearest
         * vertex so that the triangulation still covers everything */
        double bd = INFINITY;
        pi = 0;
        for (size_t i = 0; i < w->len; i++) {
            double du = w->u[w->poly[i]] - mx, dv = w->v[w->poly[i]] - my;
            double d = du * du + dv * dv;
            if (d < bd) {
                bd = d;
                pi = i;
            }
        }
    } else {
        pi = best & ~((size_t)1 << (sizeof(size_t) * 8 - 1));
        uint32_t P = w->poly[pi];
        if (!(w->v[P] == my)) {
            /* vertices inside triangle (M, I, P) may hide P: take the one
             * of least angle to the ray */
            double ix = bx;
            double best_ang = INFINITY, best_d = INFINITY;
            size_t bi = pi;
            for (size_t i = 0; i < w->len; i++) {
                uint32_t q = w->poly[i];
                if (q == P)
                    continue;
                double qu = w->u[q], qv = w->v[q];
                if (qu < mx)
                    continue;
                /* inside triangle M, (ix,my), P (either orientation) */
                double pu = w->u[P], pv = w->v[P];
                double d1 = (ix - mx) * (qv - my) - 0.0 * (qu - mx);
                double d2 = (pu - ix) * (qv - my) - (pv - my) * (qu - ix);
                double d3 = (mx - pu) * (qv - pv) - (my - pv) * (qu - pu);
                int neg = d1 < 0 || d2 < 0 || d3 < 0;
                int pos = d1 > 0 || d2 > 0 || d3 > 0;
                if (neg && pos)
                    continue;
                double du = qu - mx, dv = qv - my;
                double ang = fabs(atan2(dv, du));
                double d = du * du + dv * dv;
                if (ang < best_ang || (ang == best_ang && d < best_d)) {
                    best_ang = ang;
                    best_d = d;
                    bi = i;
                }
            }
            pi = bi;
        }
    }
    /* a vertex can occur more than once in the loop (the ends of earlier
     * bridges): take the occurrence whose angle contains M */
    if (!locally_inside(w, pi, M)) {
        for (size_t i = 0; i < w->len; i++)
            if (i != pi && same_pos(w, w->poly[i], w->poly[pi]) &&
                locally_inside(w, i, M)) {
                pi = i;
                break;
            }
    }
    /* insert after poly[pi]: M h... (m vertices from hm round), M, P */
    uint32_t P = w->poly[pi];
    size_t ins = m + 2;
    memmove(w->poly + pi + 1 + ins, w->poly + pi + 1,
            (w->len - pi - 1) * sizeof *w->poly);
    size_t k = pi + 1;
    for (size_t i = 0; i <= m; i++)
        w->poly[k++] = h[(hm + i) % m];
    w->poly[k++] = P;
    w->len += ins;
}

qmc_status qmc__triangulate(qmc_scene *s, const double *pts, size_t n,
                            const size_t *hole_counts, size_t nholes,
                            uint32_t *tri, size_t *ntri)
{
    *ntri = 0;
    size_t total = n;
    for (size_t h = 0; h < nholes; h++)
        total += hole_counts[h];
    size_t cap = total + 2 * nholes;
    /* layout: u, v (total doubles each), then poly, prev, next (cap each)
     * and hole scratch (total) */
    size_t need = 2 * total * sizeof(double) + (4 * cap) * sizeof(uint32_t);
    size_t have = s->cap_scratch;
    if (qmc__grow(&s->alloc, &s->scratch, &have, need, 1, 0))
        return QMC_ERR_OUT_OF_MEMORY;
    s->cap_scratch = have;
    tri_work w;
    w.u = (double *)s->scratch;
    w.v = w.u + total;
    w.poly = (uint32_t *)(w.v + total);
    w.prev = w.poly + cap;
    w.next = w.prev + cap;
    uint32_t *hbuf = w.next + cap;

    /* Newell normal of the outer loop */
    double nn[3] = {0, 0, 0};
    for (size_t i = 0; i < n; i++) {
        const double *a = pts + 3 * i, *b = pts + 3 * ((i + 1) % n);
        nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    int ax = 0;
    if (fabs(nn[1]) > fabs(nn[ax]))
        ax = 1;
    if (fabs(nn[2]) > fabs(nn[ax]))
        ax = 2;
    int iu = (ax + 1) % 3, iv = (ax + 2) % 3;
    double flip = nn[ax] < 0 ? -1.0 : 1.0;
    for (size_t i = 0; i < total; i++) {
        w.u[i] = flip * pts[3 * i + iu];
        w.v[i] = pts[3 * i + iv];
    }
    for (size_t i = 0; i < n; i++)
        w.poly[i] = (uint32_t)i;
    w.len = n;
    if (nn[ax] == 0.0) {
        /* degenerate (zero area): fan; the caller drops empty triangles */
        for (size_t i = 1; i + 1 < n; i++) {
            tri[3 * *ntri] = 0;
            tri[3 * *ntri + 1] = (uint32_t)i;
            tri[3 * *ntri + 2] = (uint32_t)(i + 1);
            (*ntri)++;
        }
        return QMC_OK;
    }
    if (loop_area(&w, w.poly, n) < 0) {
        /* cannot happen after the flip unless the loop self-intersects;
         * keep the loop's own orientation then */
        for (size_t i = 0; i < total; i++)
            w.u[i] = -w.u[i];
        flip = -flip;
    }
    /* holes: by decreasing rightmost u */
    size_t base = n;
    size_t *order = NULL;
    (void)order;
    /* simple selection over holes (their number is small in practice) */
    unsigned char *done = NULL;
    if (nholes) {
        done = qmc__calloc(&s->alloc, nholes, 1);
        if (!done)
            return QMC_ERR_OUT_OF_MEMORY;
    }
    for (size_t step = 0; step < nholes; step++) {
        size_t pick = (size_t)-1, off = 0, poff = 0;
        double bu = -INFINITY;
        off = base;
        for (size_t h = 0; h < nholes; h++) {
            if (!done[h]) {
                for (size_t i = 0; i < hole_counts[h]; i++) {
                    if (w.u[off + i] > bu || pick == (size_t)-1) {
                        bu = w.u[off + i];
                        pick = h;
                        poff = off;
                    }
                }
            }
            off += hole_counts[h];
        }
        done[pick] = 1;
        size_t m = hole_counts[pick];
        for (size_t i = 0; i < m; i++)
            hbuf[i] = (uint32_t)(poff + i);
        if (loop_area(&w, hbuf, m) > 0) /* holes must run clockwise */
            for (size_t i = 0; i < m / 2; i++) {
                uint32_t t = hbuf[i];
                hbuf[i] = hbuf[m - 1 - i];
                hbuf[m - 1 - i] = t;
            }
        bridge_hole(&w, hbuf, m);
    }
    qmc__free(&s->alloc, done);

    /* ear clipping on the linked loop */
    size_t len = w.len;
    for (size_t i = 0; i < len; i++) {
        w.prev[i] = (uint32_t)(i ? i - 1 : len - 1);
        w.next[i] = (uint32_t)(i + 1 < len ? i + 1 : 0);
    }
    size_t cur = 0, remaining = len, misses = 0;
    while (remaining > 3) {
        uint32_t ip = w.prev[cur], in = w.next[cur];
        uint32_t a = w.poly[ip], b = w.poly[cur], c = w.poly[in];
        double o = orient(&w, a, b, c);
        int ear = 0;
        if (o == 0.0) {
            ear = 1; /* collinear or spike: a zero-area cut */
        } else if (o > 0.0) {
            ear = 1;
            for (uint32_t j = w.next[in]; j != ip; j = w.next[j]) {
                uint32_t p = w.poly[j];
                if (same_pos(&w, p, a) || same_pos(&w, p, b) ||
                    same_pos(&w, p, c))
                    continue;
                if (in_tri(&w, a, b, c, p)) {
                    ear = 0;
                    break;
                }
            }
        }
        if (!ear && misses > remaining) {
            /* no ear in a whole round (self-intersecting or numerically
             * hopeless input): cut a convex vertex anyway, else any */
            if (o > 0.0 || misses > 2 * remaining)
                ear = 1;
        }
        if (ear) {
            tri[3 * *ntri] = a;
            tri[3 * *ntri + 1] = b;
            tri[3 * *ntri + 2] = c;
            (*ntri)++;
            w.next[ip] = in;
            w.prev[in] = ip;
            remaining--;
            cur = ip; /* re-test the neighbour, which may have become an ear */
            misses = 0;
        } else {
            cur = in;
            misses++;
        }
    }
    if (remaining == 3) {
        uint32_t ip = w.prev[cur], in = w.next[cur];
        tri[3 * *ntri] = w.poly[ip];
        tri[3 * *ntri + 1] = w.poly[cur];
        tri[3 * *ntri + 2] = w.poly[in];
        (*ntri)++;
    }
    return QMC_OK;
}
