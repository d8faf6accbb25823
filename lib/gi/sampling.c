/*
 * What every role of the solver shares: rays cast from surfaces, shadow
 * rays through thin panes, points on the emitters, cosine directions and
 * the pinhole camera. The particle pass, the solver's render and the path
 * tracer call these, so that they see the same geometry.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

const qmc__gi_emitter *qmc__gi_sample_emitter(const qmc_gi *g,
                                              const double u[3], double p[3],
                                              double n[3])
{
    size_t lo = 0, hi = g->nemit - 1;
    while (lo < hi) { /* first entry with cdf > u0 */
        size_t mid = lo + (hi - lo) / 2;
        if (g->emit[mid].cdf > u[0])
            hi = mid;
        else
            lo = mid + 1;
    }
    const qmc__gi_emitter *e = &g->emit[lo];
    qmc__gi_emitter_point(g, e, u[1], u[2], p, n);
    return e;
}

void qmc__gi_emitter_point(const qmc_gi *g, const qmc__gi_emitter *e,
                           double u1, double u2, double p[3], double n[3])
{
    const float *a = g->xyz + 3 * g->tri[3 * e->triangle];
    const float *b = g->xyz + 3 * g->tri[3 * e->triangle + 1];
    const float *c = g->xyz + 3 * g->tri[3 * e->triangle + 2];
    double s = sqrt(u1);
    double b0 = 1.0 - s, b1 = s * (1.0 - u2), b2 = s * u2;
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        p[k] = b0 * a[k] + b1 * b[k] + b2 * c[k];
        e1[k] = (double)b[k] - a[k];
        e2[k] = (double)c[k] - a[k];
    }
    qmc__cross3(e1, e2, n);
    qmc__normalize3(n);
    for (int k = 0; k < 3; k++)
        n[k] *= e->sign;
}

void qmc__gi_hit_point(const qmc_gi *g, const qmc_hit *h, double p[3])
{
    const float *a = g->xyz + 3 * g->tri[3 * h->prim];
    const float *b = g->xyz + 3 * g->tri[3 * h->prim + 1];
    const float *c = g->xyz + 3 * g->tri[3 * h->prim + 2];
    double w = 1.0 - (double)h->u - (double)h->v;
    for (int k = 0; k < 3; k++)
        p[k] = w * a[k] + (double)h->u * b[k] + (double)h->v * c[k];
}

static void offset_origin(const double p[3], const double n[3],
                          const double dir[3], float out[3])
{
    float pf[3] = {(float)p[0], (float)p[1], (float)p[2]};
    double s = qmc__dot3(n, dir) >= 0 ? 1.0 : -1.0;
    float nf[3] = {(float)(s * n[0]), (float)(s * n[1]), (float)(s * n[2])};
    qmc_ray_offset(pf, nf, out);
}

int qmc__gi_cast(const qmc_gi *g, const double p[3], const double n[3],
                 const double dir[3], float tfar, qmc_hit *h)
{
    qmc_ray r;
    offset_origin(p, n, dir, r.org);
    for (int k = 0; k < 3; k++)
        r.dir[k] = (float)dir[k];
    r.tnear = 0.0f;
    r.tfar = tfar;
    return qmc_bsp_intersect(g->bsp, &r, h);
}

int qmc__gi_visible(const qmc_gi *g, const double p[3], const double np[3],
                    const double q[3], const double nq[3], double t[3])
{
    double d[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
    qmc_ray r;
    offset_origin(p, np, d, r.org);
    float qo[3];
    double back[3] = {-d[0], -d[1], -d[2]};
    offset_origin(q, nq, back, qo);
    for (int k = 0; k < 3; k++) {
        r.dir[k] = qo[k] - r.org[k];
        t[k] = 1.0;
    }
    r.tnear = 0.0f;
    r.tfar = 1.0f;
    if (!g->any_transmission)
        return !qmc_bsp_occluded(g->bsp, &r);
    /* through thin transmitting surfaces, at most 16 of them */
    for (int layer = 0; layer < 16; layer++) {
        qmc_hit h;
        if (!qmc_bsp_intersect(g->bsp, &r, &h))
            return 1;
        const qmc__gi_material *m =
            &g->mat[qmc__gi_material_of(g, qmc__gi_element_of(g, h.prim))];
        if (!(qmc__gi_mean3(m->tau_s) > 0))
            return 0;
        for (int k = 0; k < 3; k++)
            t[k] *= m->tau_s[k];
        double hp[3], hn[3] = {h.ng[0], h.ng[1], h.ng[2]}, dd[3];
        qmc__gi_hit_point(g, &h, hp);
        for (int k = 0; k < 3; k++)
            dd[k] = r.dir[k];
        float o[3];
        offset_origin(hp, hn, dd, o);
        for (int k = 0; k < 3; k++)
            r.dir[k] = qo[k] - o[k];
        memcpy(r.org, o, sizeof o);
        /* the remaining segment, as a fraction of the new direction */
        if (r.dir[0] * dd[0] + r.dir[1] * dd[1] + r.dir[2] * dd[2] <= 0)
            return 1;
    }
    return 0;
}

void qmc__gi_cosine_dir(const double n[3], double u0, double u1,
                        double out[3])
{
    qmc_ward_frame f;
    qmc_ward_frame_from_normal(&f, n);
    double s = sqrt(u0), phi = 2.0 * QMC__GI_PI * u1;
    double z = sqrt(1.0 - u0 > 0 ? 1.0 - u0 : 0.0);
    double local[3] = {s * cos(phi), s * sin(phi), z};
    qmc_ward_frame_to_world(&f, local, out);
}

int qmc__gi_view_init(qmc__gi_view *v, const qmc_camera *cam, uint32_t w,
                      uint32_t h)
{
    double vd[3], vu[3];
    memcpy(vd, cam->vd, sizeof vd);
    memcpy(vu, cam->vu, sizeof vu);
    for (int k = 0; k < 3; k++)
        if (!isfinite(cam->vp[k]) || !isfinite(vd[k]) || !isfinite(vu[k]))
            return 0;
    if (!(cam->vh > 0 && cam->vh < 180) ||
        !(cam->vv == 0 || (cam->vv > 0 && cam->vv < 180)))
        return 0;
    if (!qmc__normalize3(vd))
        return 0;
    double right[3], up[3];
    qmc__cross3(vd, vu, right);
    if (!qmc__normalize3(right))
        return 0;
    qmc__cross3(right, vd, up);
    qmc__normalize3(up);
    double hx = 2.0 * tan(cam->vh * QMC__GI_PI / 360.0);
    double vy = cam->vv > 0 ? 2.0 * tan(cam->vv * QMC__GI_PI / 360.0)
                            : hx * h / w;
    v->w = w;
    v->h = h;
    for (int k = 0; k < 3; k++) {
        v->org[k] = cam->vp[k];
        v->dir[k] = vd[k];
        v->right[k] = right[k] * hx;
        v->up[k] = up[k] * vy;
    }
    return 1;
}

void qmc__gi_view_ray(const qmc__gi_view *v, double px, double py,
                      double dir[3])
{
    double sx = px / v->w - 0.5, sy = 0.5 - py / v->h;
    for (int k = 0; k < 3; k++)
        dir[k] = v->dir[k] + sx * v->right[k] + sy * v->up[k];
    qmc__normalize3(dir);
}

/* The surface record of a closest hit of a ray along dir. */
static void fill_surface(const qmc_gi *g, const qmc_hit *h,
                         const double dir[3], qmc__gi_surface *s)
{
    s->triangle = h->prim;
    s->element = qmc__gi_element_of(g, h->prim);
    s->material = qmc__gi_material_of(g, s->element);
    double ng[3] = {h->ng[0], h->ng[1], h->ng[2]};
    s->front = qmc__dot3(ng, dir) < 0;
    for (int k = 0; k < 3; k++) {
        s->n[k] = s->front ? ng[k] : -ng[k];
        s->wo[k] = -dir[k];
    }
    qmc__gi_hit_point(g, h, s->p);
}

int qmc__gi_first_surface(const qmc_gi *g, const double org[3],
                          const double dir[3], qmc__gi_surface *s, float *t)
{
    qmc_ray r;
    for (int k = 0; k < 3; k++) {
        r.org[k] = (float)org[k];
        r.dir[k] = (float)dir[k];
    }
    r.tnear = 0.0f;
    r.tfar = INFINITY;
    qmc_hit h;
    if (!qmc_bsp_intersect(g->bsp, &r, &h))
        return 0;
    *t = h.t;
    fill_surface(g, &h, dir, s);
    return 1;
}

int qmc__gi_next_surface(const qmc_gi *g, const qmc__gi_surface *from,
                         const double dir[3], qmc__gi_surface *s)
{
    qmc_hit h;
    if (!qmc__gi_cast(g, from->p, from->n, dir, INFINITY, &h))
        return 0;
    fill_surface(g, &h, dir, s);
    return 1;
}

int qmc__gi_choose_scatter(const qmc__gi_material *m, int roulette, double *v,
                           double w[3])
{
    double x = *v;
    if (roulette) {
        double q = m->survival;
        if (!(x < q))
            return QMC__GI_ABSORBED;
        x /= q;
        for (int c = 0; c < 3; c++)
            w[c] /= q;
    }
    if (x >= 1.0)
        x = 0x1.fffffffffffffp-1;
    if (m->transmits) {
        if (x >= m->p_reflect) {
            double t = (x - m->p_reflect) / (1.0 - m->p_reflect);
            double pt = 1.0 - m->p_reflect;
            if (t < m->p_straight) {
                for (int c = 0; c < 3; c++)
                    w[c] *= m->tau_s[c] / (pt * m->p_straight);
                return QMC__GI_STRAIGHT;
            }
            for (int c = 0; c < 3; c++)
                w[c] *= m->tau_d[c] / (pt * (1.0 - m->p_straight));
            return QMC__GI_DIFFUSE_THROUGH;
        }
        x /= m->p_reflect;
        for (int c = 0; c < 3; c++)
            w[c] /= m->p_reflect;
        if (!m->full)
            return QMC__GI_ABSORBED;
    }
    *v = x;
    return QMC__GI_REFLECT;
}

qmc_status qmc_gi_pick(const qmc_gi *g, const qmc_camera *cam, uint32_t width,
                       uint32_t height, double px, double py,
                       uint32_t *element, int *front)
{
    if (!g || !cam || !element || width == 0 || height == 0 ||
        !isfinite(px) || !isfinite(py))
        return QMC_ERR_INVALID_ARG;
    qmc__gi_view v;
    if (!qmc__gi_view_init(&v, cam, width, height))
        return QMC_ERR_INVALID_ARG;
    double dir[3];
    qmc__gi_view_ray(&v, px, py, dir);
    qmc__gi_surface s;
    float t;
    *element = UINT32_MAX;
    if (!qmc__gi_first_surface(g, v.org, dir, &s, &t))
        return QMC_OK;
    *element = s.element;
    if (front)
        *front = s.front;
    return QMC_OK;
}
