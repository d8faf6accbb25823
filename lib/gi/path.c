/*
 * The reference integrator (QMC_GI_METHOD_PATH): a path tracer from the
 * camera. At every surface it reached, a path adds
 *   - the surface's emission, weighed against the shadow ray of the
 *     surface before by the power heuristic (weight 1 for the camera ray
 *     and after a mirror or a diffuse transmission, which no shadow ray
 *     could have stood for);
 *   - next-event estimation: one shadow ray to an emitter point chosen by
 *     power (qmc__gi_sample_emitter, the particle pass's choice), through
 *     the diffuse and glossy lobes, weighed against the BRDF's own
 *     sampling; thin panes on the way pass tau_s;
 * then plays Russian roulette and picks reflection or transmission with
 * the particle pass's rule (qmc__gi_choose_scatter), and reflects by
 * Ward sampling of the full BRDF.
 *
 * Coordinates of a camera path (point k of an Owen-scrambled Sobol'
 * sequence for sample k of the pixel, shifted modulo 1 by a hash of the
 * pixel and the pass): 0, 1 the position in the pixel; per surface j
 * (j = 0 the first), at 2 + 6 j: three for the shadow ray's emitter point,
 * two for the direction, one for the roulette and the lobe.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

#define PATH_DIMS(g) (2u + 6u * ((g)->opt.max_depth + 1u))

/* A number in [0,1) from a key: the Cranley-Patterson shifts. */
static double unit_of(uint64_t key)
{
    return (double)(qmc__mix64(key) >> 11) * 0x1p-53;
}

typedef struct path_ctx {
    const qmc_gi *g;
    const qmc__gi_view *view;
    uint32_t y0;        /* first row of the rows being shaded            */
    float *rgb;         /* those rows                                    */
    double *u;          /* PATH_DIMS doubles per worker                  */
    uint64_t *rays;     /* per worker                                    */
    int *failed;        /* per worker: a coordinate could not be drawn   */
} path_ctx;

/* A sample's coordinates [0, need) in u, drawn as the path needs them
 * (a short path reads a few of its 2 + 6 (max_depth + 1)). */
typedef struct coords {
    const qmc_seq *seq;
    uint64_t index;     /* the sample's point                            */
    uint64_t key;       /* hash of the pixel and the pass: the shifts'   */
    unsigned have;
    double *u;
} coords;

static int fetch(coords *c, unsigned need)
{
    if (need <= c->have)
        return 1;
    if (qmc_seq_point_range(c->seq, c->index, c->have, need - c->have,
                            c->u + c->have) != QMC_OK)
        return 0;
    for (unsigned d = c->have; d < need; d++) {
        double v = c->u[d] + unit_of(c->key + d);
        c->u[d] = v >= 1.0 ? v - 1.0 : v;
    }
    c->have = need;
    return 1;
}

/* Density per solid angle, at `from`, of the shadow ray's choice of the
 * point s->p on an emitter: the entry's probability over its area, to
 * solid angle. 0 when s is not a side that emits. */
static double light_pdf(const qmc_gi *g, const double from[3],
                        const qmc__gi_surface *s)
{
    uint32_t k = g->emit_of_triangle[s->triangle];
    if (k == UINT32_MAX)
        return 0;
    const qmc__gi_emitter *e = &g->emit[k];
    if (!s->front) {
        if (k + 1 < g->nemit && g->emit[k + 1].triangle == s->triangle)
            e = &g->emit[k + 1];
        else
            return 0;
    }
    double d[3] = {s->p[0] - from[0], s->p[1] - from[1], s->p[2] - from[2]};
    double d2 = qmc__dot3(d, d);
    double cy = qmc__dot3(s->wo, s->n);
    if (!(d2 > 0) || !(cy > 0))
        return 0;
    return e->prob / e->area * d2 / cy;
}

static double power_heuristic(double a, double b)
{
    return a * a / (a * a + b * b);
}

/* Next-event estimation at s: the light of one emitter point through the
 * diffuse and glossy lobes, times the path's weight beta, into L. */
static void shadow_ray(const qmc_gi *g, const qmc__gi_surface *s,
                       const qmc_ward_frame *fr, const double wo[3],
                       const double v[3], const double beta[3], double L[3],
                       uint64_t *rays)
{
    const qmc__gi_material *m = &g->mat[s->material];
    double q[3], nq[3];
    const qmc__gi_emitter *e = qmc__gi_sample_emitter(g, v, q, nq);
    double d[3] = {q[0] - s->p[0], q[1] - s->p[1], q[2] - s->p[2]};
    double d2 = qmc__dot3(d, d);
    if (!(d2 > 0))
        return;
    double inv = 1.0 / sqrt(d2);
    double cx = qmc__dot3(d, s->n) * inv, cy = -qmc__dot3(d, nq) * inv;
    if (cx <= 0 || cy <= 0)
        return;
    double wi[3] = {d[0] * inv, d[1] * inv, d[2] * inv}, li[3], f[3];
    qmc_ward_frame_to_local(fr, wi, li);
    qmc_ward_eval(m->full, li, wo, f);
    if (!(f[0] + f[1] + f[2] > 0))
        return;
    (*rays)++;
    double tr[3];
    if (!qmc__gi_visible(g, s->p, s->n, q, nq, tr))
        return;
    double pl = e->prob / e->area * d2 / cy;
    double pb = m->p_reflect * qmc_ward_pdf(m->full, wo, li);
    double w = power_heuristic(pl, pb);
    double geo = cx * cy / d2 * e->area / e->prob;
    for (int c = 0; c < 3; c++)
        L[c] += beta[c] * f[c] * e->radiance[c] * geo * tr[c] * w;
}

/* The emission of s seen along a path whose last scattering is `prev`
 * (NULL: the camera ray, a mirror, a diffuse transmission) with BRDF
 * density prev_pdf: the power-heuristic weight against the shadow ray
 * from prev, which could have found the same point. */
static double emission_weight(const qmc_gi *g, const qmc__gi_surface *s,
                              const double *prev, double prev_pdf)
{
    if (!prev)
        return 1.0;
    double pl = light_pdf(g, prev, s);
    return pl > 0 ? power_heuristic(prev_pdf, pl) : 1.0;
}

/* One camera path along dir from the eye: its radiance into L. Returns
 * 0 when a coordinate could not be drawn. */
static int trace_camera_path(const qmc_gi *g, const qmc__gi_view *view,
                             coords *cs, const double dir0[3], double L[3],
                             uint64_t *rays)
{
    double dir[3] = {dir0[0], dir0[1], dir0[2]};
    double beta[3] = {1, 1, 1};
    L[0] = L[1] = L[2] = 0;
    double prev_p[3], prev_pdf = 0;
    const double *prev = NULL;
    qmc__gi_surface s, from;
    float t;
    (*rays)++;
    if (!qmc__gi_first_surface(g, view->org, dir, &s, &t))
        return 1;
    for (unsigned j = 0;; j++) {
        const qmc__gi_material *m = &g->mat[s.material];
        if (!s.front && m->sides == 1)
            return 1; /* the back of a one-sided surface absorbs */
        if (m->emits) {
            double w = emission_weight(g, &s, prev, prev_pdf);
            for (int c = 0; c < 3; c++)
                L[c] += beta[c] * w * m->emission[c];
        }
        if (!m->full && !m->transmits)
            return 1;
        const unsigned base = 2 + 6 * j;
        if (!fetch(cs, base + 6))
            return 0;
        const double *u = cs->u + base;
        qmc_ward_frame fr;
        qmc_ward_frame_from_normal(&fr, s.n);
        double wo[3];
        qmc_ward_frame_to_local(&fr, s.wo, wo);
        if (m->full)
            shadow_ray(g, &s, &fr, wo, u, beta, L, rays);
        if (j == g->opt.max_depth)
            return 1;
        double v = u[5];
        int how = qmc__gi_choose_scatter(m, 1, &v, beta);
        if (how == QMC__GI_ABSORBED)
            return 1;
        from = s;
        if (how == QMC__GI_STRAIGHT) {
            /* on as it came: the shadow ray before the pane passes it too,
             * so the weight against it (prev, prev_pdf) stays */
            for (int c = 0; c < 3; c++)
                from.n[c] = -s.n[c];
        } else if (how == QMC__GI_DIFFUSE_THROUGH) {
            double back[3] = {-s.n[0], -s.n[1], -s.n[2]};
            qmc__gi_cosine_dir(back, u[3], u[4], dir);
            from.n[0] = back[0], from.n[1] = back[1], from.n[2] = back[2];
            prev = NULL; /* no shadow ray looks behind a surface */
        } else {
            double us[3] = {u[3], u[4], v};
            qmc_ward_sample_result r;
            if (qmc_ward_sample(m->full, wo, us, &r) != QMC_OK || r.rejected)
                return 1;
            for (int c = 0; c < 3; c++)
                beta[c] *= r.weight[c];
            qmc_ward_frame_to_world(&fr, r.wi, dir);
            if (!qmc__normalize3(dir))
                return 1;
            if (r.lobe == QMC_WARD_LOBE_MIRROR) {
                prev = NULL;
            } else {
                memcpy(prev_p, s.p, sizeof prev_p);
                prev = prev_p;
                prev_pdf = m->p_reflect * qmc_ward_pdf(m->full, wo, r.wi);
            }
        }
        if (!(beta[0] + beta[1] + beta[2] > 0))
            return 1;
        (*rays)++;
        if (!qmc__gi_next_surface(g, &from, dir, &s))
            return 1;
    }
}

static void path_row(void *arg, unsigned worker, size_t item)
{
    const path_ctx *ctx = arg;
    const qmc_gi *g = ctx->g;
    const uint32_t row = ctx->y0 + (uint32_t)item, w = ctx->view->w;
    const unsigned spp0 = g->opt.samples_per_pixel;
    coords cs;
    cs.seq = g->path_seq;
    cs.u = ctx->u + (size_t)worker * PATH_DIMS(g);
    for (uint32_t x = 0; x < w; x++) {
        double sum[3] = {0, 0, 0}, ysq = 0;
        cs.key = qmc__mix64(((uint64_t)row << 32 | x) ^ g->pass_key);
        const unsigned spp =
            g->spp_shift ? spp0 << g->spp_shift[(size_t)row * w + x] : spp0;
        for (unsigned k = 0; k < spp; k++) {
            cs.index = k;
            cs.have = 0;
            double L[3], dir[3];
            if (!fetch(&cs, 2)) {
                ctx->failed[worker] = 1;
                return;
            }
            qmc__gi_view_ray(ctx->view, x + cs.u[0], row + cs.u[1], dir);
            if (!trace_camera_path(g, ctx->view, &cs, dir, L,
                                   &ctx->rays[worker])) {
                ctx->failed[worker] = 1;
                return;
            }
            for (int c = 0; c < 3; c++)
                sum[c] += L[c];
            ysq += qmc__gi_luminance(L) * qmc__gi_luminance(L);
        }
        float *out = ctx->rgb + 3 * ((size_t)item * w + x);
        for (int c = 0; c < 3; c++)
            out[c] = (float)(sum[c] / spp);
        if (g->spread_out)
            g->spread_out[(size_t)row * w + x] =
                (float)qmc__gi_sample_spread(qmc__gi_luminance(sum), ysq,
                                             spp);
    }
}

qmc_status qmc__gi_path_seq(qmc_gi *g)
{
    uint64_t seed = qmc__hash3(g->opt.seed, 0x50415448u, g->pass_key);
    if (g->path_seq && g->path_seed == seed)
        return QMC_OK;
    qmc_seq_destroy(g->path_seq);
    g->path_seq = NULL;
    qmc_seq_options so;
    qmc_seq_options_default(&so);
    so.scramble = QMC_SCRAMBLE_OWEN;
    so.seed = seed;
    so.allocator = g->opt.allocator;
    qmc_status st = qmc_seq_create(&g->path_seq, QMC_SEQ_SOBOL, PATH_DIMS(g),
                                   &so);
    if (st == QMC_OK)
        g->path_seed = seed;
    return st;
}

qmc_status qmc__gi_path_render(qmc_gi *g, const qmc__gi_view *view,
                               uint32_t y0, uint32_t rows, float *rgb)
{
    qmc_status st = qmc__gi_path_seq(g);
    if (st != QMC_OK)
        return st;
    path_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    ctx.g = g;
    ctx.view = view;
    ctx.u = qmc__calloc(&g->alloc, (size_t)g->threads * PATH_DIMS(g),
                        sizeof *ctx.u);
    ctx.rays = qmc__calloc(&g->alloc, g->threads, sizeof *ctx.rays);
    ctx.failed = qmc__calloc(&g->alloc, g->threads, sizeof *ctx.failed);
    if (!ctx.u || !ctx.rays || !ctx.failed)
        st = QMC_ERR_OUT_OF_MEMORY;
    double t0 = qmc__gi_now();
    /* rows in bands so that the progress callback can run between */
    const uint32_t step = 16;
    for (uint32_t r = 0; st == QMC_OK && r < rows; r += step) {
        uint32_t nr = rows - r < step ? rows - r : step;
        ctx.y0 = y0 + r;
        ctx.rgb = rgb + (size_t)r * view->w * 3;
        qmc__gi_parallel(g->threads, nr, path_row, &ctx);
        for (unsigned t = 0; t < g->threads; t++)
            if (ctx.failed[t])
                st = QMC_ERR_OUT_OF_MEMORY;
        if (st == QMC_OK && g->opt.progress &&
            g->opt.progress(g->opt.progress_user, 1, r + nr, rows))
            st = QMC_ERR_STATE;
    }
    memset(&g->rstats, 0, sizeof g->rstats);
    g->rstats.struct_size = sizeof g->rstats;
    g->rstats.seconds_total = qmc__gi_now() - t0;
    for (unsigned t = 0; ctx.rays && t < g->threads; t++)
        g->rstats.rays += ctx.rays[t];
    qmc__free(&g->alloc, ctx.u);
    qmc__free(&g->alloc, ctx.rays);
    qmc__free(&g->alloc, ctx.failed);
    return st;
}
