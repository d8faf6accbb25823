/*
 * The rendering functionals: a pinhole camera and, per pixel,
 *   L = L0 + Tfd L0 + Tfd Tfd' L + Tfs L + Tfd Tfs L
 * (emission, direct light by shadow rays, indirect diffuse light read from
 * the L_Ak of the particle pass through SCR cosine rays, specular
 * reflection by recursion ending in a photon ball estimate, caustics).
 *
 * The antialiasing samples of a pixel are the first samples_per_pixel
 * points of an Owen-scrambled Sobol' sequence, shifted modulo 1 by a hash
 * of the pixel (a Cranley-Patterson rotation), so that neighbouring pixels'
 * errors do not line up into patterns.
 *
 * Pass 1 (parallel by rows) shades the antialiasing samples and casts the
 * pixel's share of the SCR rays (interleaved: pixel (x,y) takes the
 * directions j = s, s+B, s+2B, ... with s = (x mod n) + n (y mod n),
 * B = n*n). Pass 2 (parallel by rows) is the discontinuity buffer: each
 * pixel averages the indirect estimates of the n x n window around it
 * that lie on the same surface (same material, normals within 25 degrees,
 * depth within 5 %), then adds rho_d times that mean.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

/* Coordinates of a pixel sample: 2 image, 3 direct, 3 per specular level. */
#define PIXEL_DIMS(g) (5u + 3u * (g)->opt.specular_depth)

typedef struct pixel_info {
    double indirect[3]; /* mean L_Ak over the pixel's SCR rays          */
    double coarse[QMC__GI_COARSE_LEVELS][3]; /* the same, coarse elements */
    float normal[3];
    float depth;
    uint32_t material;  /* UINT32_MAX: no surface                       */
    int has_indirect;
} pixel_info;

/* What a worker counts: rays, and the thread seconds of the phases of
 * the primary samples (the recursion below a specular bounce counts as
 * specular). */
enum { PH_ROWS, PH_DIRECT, PH_INDIRECT, PH_SPECULAR, PH_CAUSTICS, PH_COUNT };
typedef struct worker_stats {
    uint64_t rays, indirect_rays;
    double seconds[PH_COUNT];
    qmc_photon *knn;    /* gather_photons entries: the k-nearest scratch */
    unsigned panes;     /* thin panes crossed by the ray being shaded    */
    float *knn_d2;
} worker_stats;

typedef struct render_ctx {
    qmc_gi *g;
    uint32_t w, h;
    qmc__gi_view view;
    float *rgb;
    pixel_info *info;
    double *u;          /* PIXEL_DIMS doubles per worker                 */
    worker_stats *ws;   /* per worker                                    */
    float radius;
    double photon_scale; /* 1/N: the photons carry their path's power    */
    double *scr_v;       /* radical inverse in base 2 of each SCR ray j   */
    float gather_radius; /* QMC_GI_GATHER: bound of the k-nearest ball   */
    float nearest_radius;/* photon_nearest: bound of its k-nearest ball  */
    size_t y0;          /* first row of the band being rendered          */
    uint64_t pass_mix;  /* 0, or a hash of the pass: into every shift    */
    size_t row0;        /* info[] and rgb[] hold rows row0 .. row0+rows-1 */
    int probe;          /* fill g->bias_probe (the first surface's SCR)  */
} render_ctx;

typedef qmc__gi_surface surface;

static int hit_surface(const qmc_gi *g, const double org[3],
                       const double dir[3], surface *s, float *t)
{
    return qmc__gi_first_surface(g, org, dir, s, t);
}

static int next_surface(const qmc_gi *g, const surface *from,
                        const double dir[3], surface *s, uint64_t *rays)
{
    (*rays)++;
    return qmc__gi_next_surface(g, from, dir, s);
}

static int visible_side(const qmc_gi *g, const surface *s)
{
    return s->front || g->mat[s->material].sides == 2;
}

static void add_scaled(double acc[3], const double v[3], double w)
{
    for (int c = 0; c < 3; c++)
        acc[c] += w * v[c];
}

/* The lamps element k saw in the pass: their total power; 0 (no
 * guidance) for none, when too few first hits reached k for its list to
 * say which lamps it sees, or when the list is full (k sees more lamps
 * than it holds). A list that misses lamps k does see would leave their
 * rays to the power branch, where they weigh too much. */
static double lamp_total(const qmc_gi *g, uint32_t k)
{
    if (!g->lamp_entry || g->lamp_hits[k] < QMC__GI_LAMP_HITS)
        return 0;
    const uint32_t *entry = g->lamp_entry + (size_t)QMC__GI_LAMPS * k;
    const float *power = g->lamp_power + (size_t)QMC__GI_LAMPS * k;
    if (entry[QMC__GI_LAMPS - 1] != UINT32_MAX)
        return 0;
    double W = 0;
    for (int i = 0; i < QMC__GI_LAMPS; i++)
        W += power[i];
    return W;
}

/* Emitter entry of triangle t on the side of lamp key (2 element + side). */
static uint32_t entry_of(const qmc_gi *g, uint32_t t, uint32_t key)
{
    return g->emit_of_triangle[t] + (key & 1u);
}

/* The area of a lamp (an emitting element side), as its entries hold it. */
static double key_area(const qmc_gi *g, uint32_t key)
{
    const qmc_scene_element *el = qmc_scene_element_get(g->scene, key >> 1);
    double A = 0;
    for (uint32_t t = el->first_triangle;
         t < el->first_triangle + el->triangle_count; t++)
        A += g->emit[entry_of(g, t, key)].area;
    return A;
}

/* Density (per entry) with which a shadow ray from element k picks
 * emitter entry e: the mixture of the element's lamps (a lamp by its
 * power, then its triangle by area) and the power CDF
 * (QMC_GI_LAMPS_GUIDED), or e's share of the power alone. */
/* (W: lamp_total(g, k), which the caller has at hand.) */
static double lamp_pdf_of(const qmc_gi *g, uint32_t k, uint32_t e, double W)
{
    if (!(W > 0))
        return g->emit[e].prob;
    const qmc__gi_emitter *em = &g->emit[e];
    uint32_t key = 2 * qmc__gi_element_of(g, em->triangle) + (em->sign < 0);
    const uint32_t *entry = g->lamp_entry + (size_t)QMC__GI_LAMPS * k;
    const float *power = g->lamp_power + (size_t)QMC__GI_LAMPS * k;
    double own = 0;
    for (int i = 0; i < QMC__GI_LAMPS; i++)
        if (entry[i] == key)
            own = power[i] / W * em->area / key_area(g, key);
    return QMC__GI_LAMP_MIX * own + (1.0 - QMC__GI_LAMP_MIX) * em->prob;
}

static double lamp_pdf(const qmc_gi *g, uint32_t k, uint32_t e)
{
    return lamp_pdf_of(g, k, e, lamp_total(g, k));
}

/* A point on a lamp for a shadow ray from element k, drawn with v[0..2]:
 * the entry, the point and its normal, and the entry's density in *pdf. */
static const qmc__gi_emitter *pick_lamp(const qmc_gi *g, uint32_t k,
                                        const double v[3], double q[3],
                                        double nq[3], double *pdf)
{
    double W = lamp_total(g, k);
    if (!(W > 0)) {
        const qmc__gi_emitter *e = qmc__gi_sample_emitter(g, v, q, nq);
        *pdf = e->prob;
        return e;
    }
    const qmc__gi_emitter *e = NULL;
    if (v[0] < QMC__GI_LAMP_MIX) { /* among the element's lamps */
        const uint32_t *entry = g->lamp_entry + (size_t)QMC__GI_LAMPS * k;
        const float *power = g->lamp_power + (size_t)QMC__GI_LAMPS * k;
        double t = v[0] / QMC__GI_LAMP_MIX * W, c = 0, rest = 0;
        int pick = -1;
        for (int i = 0; i < QMC__GI_LAMPS && entry[i] != UINT32_MAX; i++) {
            if (!(power[i] > 0))
                continue;
            pick = i;
            if (t < c + power[i]) {
                rest = (t - c) / power[i];
                break;
            }
            c += power[i];
            rest = 0.999999; /* t at the very top: rounding */
        }
        uint32_t key = entry[pick];
        /* the lamp's triangle by area, with what is left of v[0] */
        const qmc_scene_element *el =
            qmc_scene_element_get(g->scene, key >> 1);
        double goal = rest * key_area(g, key), acc = 0;
        uint32_t t_end = el->first_triangle + el->triangle_count;
        for (uint32_t tt = el->first_triangle; tt < t_end; tt++) {
            e = &g->emit[entry_of(g, tt, key)];
            acc += e->area;
            if (goal < acc)
                break;
        }
        qmc__gi_emitter_point(g, e, v[1], v[2], q, nq);
    } else { /* by power over all lamps */
        double u[3] = {(v[0] - QMC__GI_LAMP_MIX) / (1.0 - QMC__GI_LAMP_MIX),
                       v[1], v[2]};
        e = qmc__gi_sample_emitter(g, u, q, nq);
    }
    *pdf = lamp_pdf_of(g, k, (uint32_t)(e - g->emit), W);
    return e;
}

/* The power heuristic's weight of the strategy with density a against
 * the one with density b (densities already multiplied by their sample
 * counts). */
static double power_weight(double a, double b)
{
    return a * a / (a * a + b * b);
}

/* Direct light at s through the diffuse and glossy lobes (the mirror, a
 * delta, only through the specular recursion): one emitter point per
 * sample, u[0..2]. The diffuse part is weighed by the power heuristic
 * against the cosine ray of diffuse_emission, the glossy part against
 * the specular recursion. */
static void direct_light(const qmc_gi *g, const surface *s, const double *u,
                         unsigned samples, double out[3], uint64_t *rays)
{
    const qmc__gi_material *m = &g->mat[s->material];
    if (!m->full || samples == 0)
        return;
    qmc_ward_frame fr;
    qmc_ward_frame_from_normal(&fr, s->n);
    double wo[3];
    qmc_ward_frame_to_local(&fr, s->wo, wo);
    static const double golden[3] = {0.6180339887498949, 0.7548776662466927,
                                     0.5698402909980532};
    double sum[3] = {0, 0, 0};
    for (unsigned k = 0; k < samples; k++) {
        double v[3];
        for (int d = 0; d < 3; d++) {
            v[d] = u[d] + golden[d] * k;
            v[d] -= floor(v[d]);
        }
        double q[3], nq[3], pe;
        const qmc__gi_emitter *e = pick_lamp(g, s->element, v, q, nq, &pe);
        double d[3] = {q[0] - s->p[0], q[1] - s->p[1], q[2] - s->p[2]};
        double d2 = qmc__dot3(d, d);
        if (!(d2 > 0))
            continue;
        double inv = 1.0 / sqrt(d2);
        double cx = qmc__dot3(d, s->n) * inv;
        double cy = -qmc__dot3(d, nq) * inv;
        if (cx <= 0 || cy <= 0)
            continue;
        (*rays)++;
        double tr[3];
        if (!qmc__gi_visible(g, s->p, s->n, q, nq, tr))
            continue;
        double geo = cx * cy / d2 * e->area / pe;
        double wi[3] = {d[0] * inv, d[1] * inv, d[2] * inv}, li[3];
        qmc_ward_frame_to_local(&fr, wi, li);
        double f[3], fs[3] = {0, 0, 0}, w = 1, wd = 1;
        qmc_ward_eval(m->full, li, wo, f);
        double pl = pe / e->area * d2 / cy; /* solid angle */
        if (m->lobe) {
            /* the glossy part is also reached by the specular recursion:
             * weigh the two by the power heuristic */
            qmc_ward_eval(m->lobe, li, wo, fs);
            w = power_weight(pl, qmc_ward_pdf(m->lobe, wo, li));
        }
        if (m->diffuse)
            wd = power_weight(samples * pl, cx / QMC__GI_PI);
        for (int c = 0; c < 3; c++)
            sum[c] += (wd * (f[c] - fs[c]) + w * fs[c]) * e->radiance[c] *
                      geo * tr[c];
    }
    add_scaled(out, sum, 1.0 / samples);
}

/* BRDF callback of the photon estimate: the full Ward BRDF of a material
 * in the frame of n. */
static void photon_brdf(const float wi[3], const float wo[3], const float n[3],
                        void *user, double f[3])
{
    const qmc_ward *brdf = user;
    double nd[3] = {n[0], n[1], n[2]};
    qmc_ward_frame fr;
    qmc_ward_frame_from_normal(&fr, nd);
    double a[3] = {wi[0], wi[1], wi[2]}, b[3] = {wo[0], wo[1], wo[2]};
    double li[3], lo[3];
    qmc_ward_frame_to_local(&fr, a, li);
    qmc_ward_frame_to_local(&fr, b, lo);
    qmc_ward_eval(brdf, li, lo, f);
}

/* The radiance s reflects towards s->wo, estimated from the photons in
 * the ball: through `brdf` (the full material, or its glossy lobe). */
static void photon_radiance(const render_ctx *ctx, const surface *s,
                            const qmc_ward *brdf, worker_stats *ws,
                            double out[3])
{
    const qmc_gi *g = ctx->g;
    if (!g->photons || !brdf)
        return;
    qmc_photon_estimate_options eo;
    qmc_photon_estimate_options_default(&eo);
    eo.radius = ctx->radius;
    if (g->opt.photon_nearest) { /* Jensen's radius, bounded */
        eo.radius = ctx->nearest_radius;
        eo.k = g->opt.photon_nearest;
        eo.scratch = ws->knn;
        eo.scratch_dist2 = ws->knn_d2;
    }
    float x[3] = {(float)s->p[0], (float)s->p[1], (float)s->p[2]};
    float n[3] = {(float)s->n[0], (float)s->n[1], (float)s->n[2]};
    float wo[3] = {(float)s->wo[0], (float)s->wo[1], (float)s->wo[2]};
    double L[3] = {0, 0, 0};
    if (qmc_photonmap_radiance(g->photons, x, n, wo, &eo, photon_brdf,
                               (void *)brdf, L, NULL) == QMC_OK)
        add_scaled(out, L, ctx->photon_scale);
}

static void caustics(const render_ctx *ctx, const surface *s,
                     worker_stats *ws, double out[3])
{
    const qmc_gi *g = ctx->g;
    const qmc__gi_material *m = &g->mat[s->material];
    if (!g->caustics || !m->diffuse)
        return;
    qmc_photon_estimate_options eo;
    qmc_photon_estimate_options_default(&eo);
    eo.radius = ctx->radius;
    if (g->opt.photon_nearest) { /* among the caustic photons alone */
        eo.radius = ctx->nearest_radius;
        eo.k = g->opt.photon_nearest;
        eo.scratch = ws->knn;
        eo.scratch_dist2 = ws->knn_d2;
    }
    float x[3] = {(float)s->p[0], (float)s->p[1], (float)s->p[2]};
    float n[3] = {(float)s->n[0], (float)s->n[1], (float)s->n[2]};
    double E[3] = {0, 0, 0};
    if (qmc_photonmap_irradiance(g->caustics, x, n, &eo, E, NULL) == QMC_OK)
        for (int c = 0; c < 3; c++)
            out[c] += m->rho_d[c] / QMC__GI_PI * E[c] * ctx->photon_scale;
}

/* A number in [0,1) from a key: the Cranley-Patterson shifts that keep
 * neighbouring pixels' and tiles' samples from lining up. */
static double shift_of(uint64_t key)
{
    return (double)(qmc__mix64(key) >> 11) * 0x1p-53;
}

static double wrap01(double v)
{
    return v >= 1.0 ? v - 1.0 : v;
}

/* Mean L_Ak seen from s through its SCR directions j = first, first +
 * stride, ... < total: a Hammersley set ((j + 1/2)/total, rad2(j)) shifted
 * by (s0, s1) modulo 1. */
/* Element-free: the diffusely reflected radiance rho_d E / pi leaving y,
 * E from the k nearest photons. */
static void gathered_radiance(const render_ctx *ctx, const surface *y,
                              worker_stats *ws, double L[3])
{
    const qmc_gi *g = ctx->g;
    const qmc__gi_material *m = &g->mat[y->material];
    if (!m->diffuse || !g->photons)
        return;
    qmc_photon_estimate_options eo;
    qmc_photon_estimate_options_default(&eo);
    eo.radius = ctx->gather_radius;
    eo.k = g->opt.gather_photons;
    eo.scratch = ws->knn;
    eo.scratch_dist2 = ws->knn_d2;
    float x[3] = {(float)y->p[0], (float)y->p[1], (float)y->p[2]};
    float n[3] = {(float)y->n[0], (float)y->n[1], (float)y->n[2]};
    double E[3] = {0, 0, 0};
    if (qmc_photonmap_irradiance(g->photons, x, n, &eo, E, NULL) != QMC_OK)
        return;
    for (int c = 0; c < 3; c++)
        L[c] += m->rho_d[c] / QMC__GI_PI * E[c] * ctx->photon_scale;
}

/* A ray that met y goes on through it when y is a thin pane that lets
 * light straight through: *through takes its tau_s and the ray leaves
 * from y's far side (*from). 0 where the ray ends at y. */
static int cross_pane(const qmc_gi *g, const surface *y, double through[3],
                      surface *from)
{
    const qmc__gi_material *my = &g->mat[y->material];
    if (!my->transmits || !(qmc__gi_mean3(my->tau_s) > 0))
        return 0;
    for (int c = 0; c < 3; c++)
        through[c] *= my->tau_s[c];
    *from = *y;
    for (int c = 0; c < 3; c++) /* leave on the far side */
        from->n[c] = -y->n[c];
    return 1;
}

static void indirect_mean(const render_ctx *ctx, const surface *s,
                          unsigned first,
                          unsigned stride, unsigned total, double s0,
                          double s1, double out[3],
                          double (*coarse)[3], worker_stats *ws, int *count)
{
    const qmc_gi *g = ctx->g;
    double sum[3] = {0, 0, 0}, csum[QMC__GI_COARSE_LEVELS][3] = {{0}};
    int n = 0;
    for (unsigned j = first; j < total; j += stride) {
        double dir[3];
        qmc__gi_cosine_dir(s->n, wrap01((j + 0.5) / total + s0),
                           wrap01(ctx->scr_v[j] + s1), dir);
        surface y;
        n++;
        /* the diffuse light of what the ray meets, and through thin
         * panes, of what lies behind them (as the shadow rays see it) */
        double through[3] = {1, 1, 1};
        surface from = *s;
        for (int layer = 0; layer < 16; layer++) {
            if (!next_surface(g, &from, dir, &y, &ws->rays) ||
                !visible_side(g, &y))
                break;
            double here[3] = {0, 0, 0};
            if (g->effects & QMC_GI_GATHER)
                gathered_radiance(ctx, &y, ws, here);
            else
                add_scaled(here, g->L + qmc__gi_side_index(y.element, !y.front),
                           1.0);
            for (int c = 0; c < 3; c++)
                sum[c] += through[c] * here[c];
            for (int j = 0; coarse && j < QMC__GI_COARSE_LEVELS; j++) {
                const qmc__gi_coarse *cl = &g->coarse[j];
                const double *lc =
                    cl->L + qmc__gi_side_index(cl->of[y.element], !y.front);
                for (int c = 0; c < 3; c++)
                    csum[j][c] += through[c] * lc[c];
            }
            if (!cross_pane(g, &y, through, &from))
                break;
        }
    }
    if (n)
        for (int c = 0; c < 3; c++) {
            out[c] = sum[c] / n;
            for (int j = 0; coarse && j < QMC__GI_COARSE_LEVELS; j++)
                coarse[j][c] = csum[j][c] / n;
        }
    *count = n;
}

/* The solid-angle density with which the shadow rays of direct_light
 * from `from` reach the point s on an emitter: 0 where none could. */
static double shadow_ray_density(const qmc_gi *g, const surface *from,
                                 const surface *s)
{
    uint32_t k = g->emit_of_triangle[s->triangle];
    if (k == UINT32_MAX || g->opt.direct_samples == 0)
        return 0;
    const qmc__gi_emitter *e = &g->emit[k];
    if (!s->front && k + 1 < g->nemit && g->emit[k + 1].triangle == s->triangle)
        e = &g->emit[k + 1]; /* the back side's entry */
    double pe = lamp_pdf(g, from->element, (uint32_t)(e - g->emit));
    double d[3] = {s->p[0] - from->p[0], s->p[1] - from->p[1],
                   s->p[2] - from->p[2]};
    double d2 = qmc__dot3(d, d);
    double cy = qmc__dot3(s->wo, s->n);
    if (!(d2 > 0) || !(cy > 0))
        return 0;
    return pe / e->area * d2 / cy;
}

/* The power-heuristic weight of a glossy-sampled direction (solid-angle
 * density pb) that reached the emitting surface s from `from`: the other
 * way there was the shadow ray of direct_light. */
static double glossy_emission_weight(const qmc_gi *g, const surface *from,
                                     const surface *s, double pb)
{
    double pl = shadow_ray_density(g, from, s);
    return pl > 0 ? power_weight(pb, pl) : 1.0;
}

/* The diffuse reflection at s of the emitters that one cosine ray finds
 * (directions from u[0..1]; through thin panes, as the shadow rays go),
 * weighed by the power heuristic against the `samples` shadow rays of
 * direct_light. A shadow ray rarely finds light that arrives at grazing
 * angles from close by, such as the back of a lamp hung just below a
 * ceiling lights the ceiling beside it; the cosine ray finds it often,
 * and its passes then agree with one another and with the path tracer. */
static void diffuse_emission(const qmc_gi *g, const surface *s,
                             const double *u, unsigned samples, double out[3],
                             uint64_t *rays)
{
    const qmc__gi_material *m = &g->mat[s->material];
    if (!m->diffuse || samples == 0)
        return;
    double dir[3];
    qmc__gi_cosine_dir(s->n, u[0], u[1], dir);
    double pc = qmc__dot3(dir, s->n) / QMC__GI_PI;
    double through[3] = {1, 1, 1};
    surface from = *s, y;
    for (int layer = 0; layer < 16; layer++) {
        if (!next_surface(g, &from, dir, &y, rays) || !visible_side(g, &y))
            return;
        const qmc__gi_material *my = &g->mat[y.material];
        if (my->emits) {
            double w = power_weight(pc, samples * shadow_ray_density(g, s, &y));
            for (int c = 0; c < 3; c++)
                out[c] += w * m->rho_d[c] * my->emission[c] * through[c];
            return;
        }
        if (!cross_pane(g, &y, through, &from))
            return;
    }
}

/* How the emission of the surface a path reaches is weighed: NULL for 1
 * (a camera ray, a mirror), else the glossy bounce the path came from
 * (its point and the density of its direction), for the power heuristic
 * against the shadow rays; kept across thin panes, which the shadow rays
 * pass too. */
typedef struct glossy_origin {
    const surface *from;
    double pdf;
} glossy_origin;

static void specular(const render_ctx *ctx, const surface *s, const double *u,
                     unsigned level, const glossy_origin *go, double out[3],
                     worker_stats *ws);
static void through_pane(const render_ctx *ctx, const surface *s,
                         const double *u, unsigned level,
                         const glossy_origin *go, double out[3],
                         worker_stats *ws);

/* Radiance leaving s towards s->wo, without the indirect diffuse term when
 * `primary` (the buffer adds it), with it otherwise. level = specular
 * bounces taken to reach s; `emission` = the weight of s's own emission
 * (1, or the power-heuristic weight after a glossy bounce). At the last
 * level the photons estimate all the light s reflects, with its full
 * BRDF. */
static void shade(const render_ctx *ctx, const surface *s, const double *u,
                  unsigned level, int primary, const glossy_origin *go,
                  double out[3], worker_stats *ws)
{
    const qmc_gi *g = ctx->g;
    const qmc__gi_material *m = &g->mat[s->material];
    if (!visible_side(g, s))
        return;
    if (m->emits) {
        double w = go ? glossy_emission_weight(g, go->from, s, go->pdf) : 1.0;
        add_scaled(out, m->emission, w);
    }
    if (level > 0 && level >= g->opt.specular_depth) {
        photon_radiance(ctx, s, m->full, ws, out);
        through_pane(ctx, s, u, level, go, out, ws);
        return;
    }
    const int timed = level == 0 && ws->panes == 0; /* the first surface */
    double t0 = timed ? qmc__gi_now() : 0;
    direct_light(g, s, u + 2, g->opt.direct_samples, out, &ws->rays);
    diffuse_emission(g, s, u + 3, g->opt.direct_samples, out, &ws->rays);
    if (timed) {
        double t1 = qmc__gi_now();
        ws->seconds[PH_DIRECT] += t1 - t0;
        t0 = t1;
    }
    if (!primary && m->diffuse) {
        double mean[3] = {0, 0, 0};
        int count;
        unsigned total = g->opt.indirect_rays;
        unsigned stride = g->opt.buffer_size * g->opt.buffer_size;
        uint64_t before = ws->rays;
        uint64_t key = s->element ^ ctx->pass_mix;
        indirect_mean(ctx, s, 0, stride, total, shift_of(key),
                      shift_of(~key), mean, NULL, ws, &count);
        ws->indirect_rays += ws->rays - before;
        for (int c = 0; c < 3; c++)
            out[c] += m->rho_d[c] * mean[c];
    }
    caustics(ctx, s, ws, out);
    if (timed) {
        double t1 = qmc__gi_now();
        ws->seconds[PH_CAUSTICS] += t1 - t0;
        t0 = t1;
    }
    specular(ctx, s, u, level, go, out, ws);
    if (timed)
        ws->seconds[PH_SPECULAR] += qmc__gi_now() - t0;
}

/* A thin pane: what lies straight behind it, through tau_s. Crossing it
 * takes no specular level (the light goes on as it came, as the shadow
 * rays see it); at most 16 panes along one ray. */
static void through_pane(const render_ctx *ctx, const surface *s,
                         const double *u, unsigned level,
                         const glossy_origin *go, double out[3],
                         worker_stats *ws)
{
    const qmc_gi *g = ctx->g;
    const qmc__gi_material *m = &g->mat[s->material];
    if (!m->transmits || !(qmc__gi_mean3(m->tau_s) > 0) || ws->panes >= 16)
        return;
    double dir[3] = {-s->wo[0], -s->wo[1], -s->wo[2]};
    surface y;
    if (!next_surface(g, s, dir, &y, &ws->rays))
        return;
    double L[3] = {0, 0, 0};
    ws->panes++;
    shade(ctx, &y, u, level, 0, go, L, ws);
    ws->panes--;
    for (int c = 0; c < 3; c++)
        out[c] += m->tau_s[c] * L[c];
}

/* The transmitted (tau_s) and specularly reflected parts of shade. */
static void specular(const render_ctx *ctx, const surface *s, const double *u,
                     unsigned level, const glossy_origin *go, double out[3],
                     worker_stats *ws)
{
    const qmc_gi *g = ctx->g;
    const qmc__gi_material *m = &g->mat[s->material];
    through_pane(ctx, s, u, level, go, out, ws);
    if (!m->specular)
        return;
    if (level >= g->opt.specular_depth) { /* specular_depth 0 */
        photon_radiance(ctx, s, m->lobe, ws, out);
        return;
    }
    qmc_ward_frame f;
    qmc_ward_frame_from_normal(&f, s->n);
    double wo[3];
    qmc_ward_frame_to_local(&f, s->wo, wo);
    const double *v = u + 5 + 3 * level;
    qmc_ward_sample_result r;
    if (qmc_ward_sample(m->lobe, wo, v, &r) != QMC_OK || r.rejected)
        return;
    double dir[3];
    qmc_ward_frame_to_world(&f, r.wi, dir);
    if (!qmc__normalize3(dir))
        return;
    surface y;
    if (!next_surface(g, s, dir, &y, &ws->rays))
        return;
    double L[3] = {0, 0, 0};
    glossy_origin here = {s, r.pdf};
    shade(ctx, &y, u, level + 1, 0,
          r.lobe == QMC_WARD_LOBE_MIRROR ? NULL : &here, L, ws);
    for (int c = 0; c < 3; c++)
        out[c] += r.weight[c] * L[c];
}

static void render_row(void *arg, unsigned worker, size_t item)
{
    render_ctx *ctx = arg;
    const size_t row = ctx->y0 + item;
    const qmc_gi *g = ctx->g;
    double *u = ctx->u + (size_t)worker * PIXEL_DIMS(g);
    worker_stats *ws = &ctx->ws[worker];
    double t_row = qmc__gi_now();
    const unsigned spp0 = g->opt.samples_per_pixel;
    const unsigned n = g->opt.buffer_size, B = n * n;
    for (uint32_t x = 0; x < ctx->w; x++) {
        size_t pix = (row - ctx->row0) * ctx->w + x; /* in the band */
        uint64_t key = (uint64_t)row * ctx->w + x;    /* in the image */
        double sum[3] = {0, 0, 0}, ysq = 0;
        pixel_info *pi = &ctx->info[pix];
        pi->material = UINT32_MAX;
        pi->has_indirect = 0;
        const unsigned spp = g->spp_shift ? spp0 << g->spp_shift[key] : spp0;
        for (unsigned k = 0; k < spp; k++) {
            /* point k of the pixel's own shifted copy of the sequence */
            qmc_seq_point(g->pixel_seq, k, u);
            for (unsigned d = 0; d < PIXEL_DIMS(g); d++)
                u[d] = wrap01(u[d] + shift_of(((key << 8) ^ d) ^ ctx->pass_mix));
            double dir[3];
            qmc__gi_view_ray(&ctx->view, x + u[0], (double)row + u[1], dir);
            surface s;
            float t;
            ws->rays++;
            if (!hit_surface(g, ctx->view.org, dir, &s, &t))
                continue;
            double L[3] = {0, 0, 0};
            shade(ctx, &s, u, 0, 1, NULL, L, ws);
            add_scaled(sum, L, 1.0);
            ysq += qmc__gi_luminance(L) * qmc__gi_luminance(L);
            if (k == 0 && visible_side(g, &s)) {
                const qmc__gi_material *m = &g->mat[s.material];
                pi->material = s.material;
                pi->depth = t;
                for (int c = 0; c < 3; c++)
                    pi->normal[c] = (float)s.n[c];
                if (m->diffuse && (g->effects & QMC_GI_INDIRECT)) {
                    unsigned first = (unsigned)(x % n + n * (row % n));
                    int count;
                    uint64_t before = ws->rays;
                    double t0 = qmc__gi_now();
                    /* one shift per n x n tile: its pixels together cast
                     * the whole shifted set */
                    uint64_t tile = ((uint64_t)(row / n) << 32) ^ (x / n) ^
                                    ctx->pass_mix;
                    unsigned total = g->opt.indirect_rays;
                    if (g->scr_shift)
                        total <<= g->scr_shift[key];
                    indirect_mean(ctx, &s, first, B, total,
                                  shift_of(tile * 2 + 1), shift_of(tile * 2),
                                  pi->indirect, ctx->probe ? pi->coarse : NULL,
                                  ws, &count);
                    ws->indirect_rays += ws->rays - before;
                    ws->seconds[PH_INDIRECT] += qmc__gi_now() - t0;
                    pi->has_indirect = count > 0;
                }
            }
        }
        for (int c = 0; c < 3; c++)
            ctx->rgb[3 * pix + c] = (float)(sum[c] / spp);
        if (g->spread_out)
            g->spread_out[key] = (float)qmc__gi_sample_spread(
                qmc__gi_luminance(sum), ysq, spp);
    }
    ws->seconds[PH_ROWS] += qmc__gi_now() - t_row;
}

static int same_surface(const pixel_info *a, const pixel_info *b)
{
    if (b->material != a->material || !b->has_indirect)
        return 0;
    double c = (double)a->normal[0] * b->normal[0] +
               (double)a->normal[1] * b->normal[1] +
               (double)a->normal[2] * b->normal[2];
    if (c < 0.906) /* 25 degrees */
        return 0;
    double d = fabs((double)a->depth - b->depth);
    return d <= 0.05 * a->depth;
}

static void filter_row(void *arg, unsigned worker, size_t item)
{
    (void)worker;
    render_ctx *ctx = arg;
    const size_t row = ctx->y0 + item;
    const qmc_gi *g = ctx->g;
    const int n = (int)g->opt.buffer_size;
    const int lo = -(n / 2), hi = n - 1 - n / 2;
    for (uint32_t x = 0; x < ctx->w; x++) {
        size_t pix = (row - ctx->row0) * ctx->w + x;
        const pixel_info *pi = &ctx->info[pix];
        if (pi->material == UINT32_MAX || !pi->has_indirect)
            continue;
        double sum[3] = {0, 0, 0}, csum[QMC__GI_COARSE_LEVELS][3] = {{0}};
        int count = 0;
        for (int dy = lo; dy <= hi; dy++) {
            long yy = (long)row + dy;
            if (yy < 0 || yy >= (long)ctx->h)
                continue;
            for (int dx = lo; dx <= hi; dx++) {
                long xx = (long)x + dx;
                if (xx < 0 || xx >= (long)ctx->w)
                    continue;
                const pixel_info *q =
                    &ctx->info[((size_t)yy - ctx->row0) * ctx->w + (size_t)xx];
                if (!same_surface(pi, q))
                    continue;
                add_scaled(sum, q->indirect, 1.0);
                for (int j = 0; ctx->probe && j < QMC__GI_COARSE_LEVELS; j++)
                    add_scaled(csum[j], q->coarse[j], 1.0);
                count++;
            }
        }
        const qmc__gi_material *m = &g->mat[pi->material];
        double ind[3];
        for (int c = 0; c < 3; c++) {
            ind[c] = m->rho_d[c] * sum[c] / count;
            ctx->rgb[3 * pix + c] += (float)ind[c];
        }
        if (g->indirect_out)
            g->indirect_out[row * ctx->w + x] =
                (float)qmc__gi_luminance(ind);
        /* the change of the term from each level to the next coarser */
        const double *below = sum;
        for (int j = 0; ctx->probe && j < QMC__GI_COARSE_LEVELS; j++) {
            double d[3];
            for (int c = 0; c < 3; c++)
                d[c] = m->rho_d[c] * (csum[j][c] - below[c]) / count;
            below = csum[j];
            g->bias_probe[(size_t)j * ctx->w * ctx->h + row * ctx->w + x] =
                (float)qmc__gi_luminance(d);
        }
    }
}

/* Render rows y0 .. y0 + rows - 1 of the width x height image into out
 * (rows * width * 3 floats). Pass 1 covers the rows the discontinuity
 * buffer reads too, so that a band equals the same rows of the whole
 * image. */
static qmc_status render_band(qmc_gi *g, const qmc_camera *cam,
                              uint32_t width, uint32_t height, uint32_t y0,
                              uint32_t rows, float *out)
{
    render_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    ctx.g = g;
    ctx.w = width;
    ctx.h = height;
    if (!qmc__gi_view_init(&ctx.view, cam, width, height))
        return QMC_ERR_INVALID_ARG;
    const uint64_t pixel_seed =
        g->pass_key ? qmc__hash3(g->opt.seed, 0x5049584cULL, g->pass_key)
                    : g->opt.seed ^ 0x5049584cULL;
    if (g->pixel_seq && g->pixel_seed != pixel_seed) {
        qmc_seq_destroy(g->pixel_seq);
        g->pixel_seq = NULL;
    }
    if (!g->pixel_seq) {
        qmc_seq_options so;
        qmc_seq_options_default(&so);
        so.scramble = QMC_SCRAMBLE_OWEN;
        so.seed = pixel_seed;
        g->pixel_seed = pixel_seed;
        so.allocator = g->opt.allocator;
        qmc_status st =
            qmc_seq_create(&g->pixel_seq, QMC_SEQ_SOBOL, PIXEL_DIMS(g), &so);
        if (st != QMC_OK)
            return st;
    }
    ctx.radius = g->opt.photon_radius > 0 ? (float)g->opt.photon_radius
                                          : g->diag / 100.0f;
    ctx.nearest_radius = g->opt.photon_radius > 0
                             ? (float)g->opt.photon_radius
                             : g->diag / 20.0f;
    if (!(ctx.nearest_radius > 0))
        ctx.nearest_radius = 1e-2f;
    if (!(ctx.radius > 0))
        ctx.radius = 1e-3f;
    ctx.photon_scale = 1.0 / (double)g->paths;
    ctx.pass_mix = g->pass_key ? qmc__mix64(g->pass_key) : 0;
    ctx.probe =
        g->bias_probe && g->coarse[0].of && !(g->effects & QMC_GI_GATHER);
    ctx.gather_radius = g->opt.gather_radius > 0 ? (float)g->opt.gather_radius
                                                 : g->diag / 10.0f;
    if (!(ctx.gather_radius > 0))
        ctx.gather_radius = 1e-2f;
    /* the rows the buffer's window reaches */
    const uint32_t n = g->opt.buffer_size;
    const uint32_t above = n / 2, below = n - 1 - n / 2;
    const size_t first = y0 > above ? y0 - above : 0;
    const size_t last = (size_t)y0 + rows + below < height
                            ? (size_t)y0 + rows + below
                            : height;
    const size_t band = last - first;
    ctx.row0 = first;
    qmc_status st = QMC_OK;
    float *tmp = NULL;
    if (first == y0 && band == rows) {
        ctx.rgb = out;
    } else {
        tmp = qmc__malloc(&g->alloc, band * width * 3 * sizeof *tmp);
        ctx.rgb = tmp;
        if (!tmp)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    ctx.info = qmc__calloc(&g->alloc, band * width, sizeof *ctx.info);
    ctx.u = qmc__calloc(&g->alloc, (size_t)g->threads * PIXEL_DIMS(g),
                        sizeof *ctx.u);
    ctx.ws = qmc__calloc(&g->alloc, g->threads, sizeof *ctx.ws);
    /* k-nearest scratch for the gather and the last specular level */
    size_t k = (g->effects & QMC_GI_GATHER) ? g->opt.gather_photons : 0;
    if (g->opt.photon_nearest > k)
        k = g->opt.photon_nearest;
    for (unsigned t = 0; ctx.ws && k && t < g->threads; t++) {
        ctx.ws[t].knn = qmc__malloc(&g->alloc, k * sizeof *ctx.ws[t].knn);
        ctx.ws[t].knn_d2 =
            qmc__malloc(&g->alloc, k * sizeof *ctx.ws[t].knn_d2);
        if (!ctx.ws[t].knn || !ctx.ws[t].knn_d2)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    /* the most SCR rays a pixel casts (scr_shift) */
    size_t scr_most = g->opt.indirect_rays;
    if (g->scr_shift && g->opt.max_indirect_rays > scr_most)
        scr_most = g->opt.max_indirect_rays;
    ctx.scr_v = qmc__calloc(&g->alloc, scr_most + 1, sizeof *ctx.scr_v);
    if (!ctx.info || !ctx.u || !ctx.ws || !ctx.scr_v)
        st = QMC_ERR_OUT_OF_MEMORY;
    for (size_t j = 0; st == QMC_OK && j < scr_most; j++)
        ctx.scr_v[j] = qmc_radical_inverse(2, j);
    double t0 = qmc__gi_now(), t1 = t0;
    if (st == QMC_OK) {
        /* rows in bands so that the progress callback can run between */
        const size_t step = 16;
        for (size_t r = first; r < last && st == QMC_OK; r += step) {
            size_t nr = last - r < step ? last - r : step;
            ctx.y0 = r;
            qmc__gi_parallel(g->threads, nr, render_row, &ctx);
            if (g->opt.progress &&
                g->opt.progress(g->opt.progress_user, 1, r + nr - first, band))
                st = QMC_ERR_STATE;
        }
        t1 = qmc__gi_now();
        ctx.y0 = y0;
        if (st == QMC_OK)
            qmc__gi_parallel(g->threads, rows, filter_row, &ctx);
        if (st == QMC_OK && tmp)
            memcpy(out, tmp + (y0 - first) * (size_t)width * 3,
                   (size_t)rows * width * 3 * sizeof *out);
    }
    g->rstats.struct_size = sizeof g->rstats;
    g->rstats.seconds_total = qmc__gi_now() - t0;
    g->rstats.seconds_indirect_filter = qmc__gi_now() - t1;
    g->rstats.rays = 0;
    g->rstats.indirect_rays = 0;
    double ph[PH_COUNT] = {0};
    for (unsigned t = 0; ctx.ws && t < g->threads; t++) {
        g->rstats.rays += ctx.ws[t].rays;
        g->rstats.indirect_rays += ctx.ws[t].indirect_rays;
        for (int k = 0; k < PH_COUNT; k++)
            ph[k] += ctx.ws[t].seconds[k];
    }
    g->rstats.thread_seconds_direct = ph[PH_DIRECT];
    g->rstats.thread_seconds_indirect = ph[PH_INDIRECT];
    g->rstats.thread_seconds_specular = ph[PH_SPECULAR];
    g->rstats.thread_seconds_caustics = ph[PH_CAUSTICS];
    g->rstats.thread_seconds_camera = ph[PH_ROWS] - ph[PH_DIRECT] -
                                      ph[PH_INDIRECT] - ph[PH_SPECULAR] -
                                      ph[PH_CAUSTICS];
    if (g->rstats.thread_seconds_camera < 0)
        g->rstats.thread_seconds_camera = 0;
    qmc__free(&g->alloc, tmp);
    qmc__free(&g->alloc, ctx.info);
    qmc__free(&g->alloc, ctx.u);
    for (unsigned t = 0; ctx.ws && t < g->threads; t++) {
        qmc__free(&g->alloc, ctx.ws[t].knn);
        qmc__free(&g->alloc, ctx.ws[t].knn_d2);
    }
    qmc__free(&g->alloc, ctx.ws);
    qmc__free(&g->alloc, ctx.scr_v);
    return st;
}

qmc_status qmc__gi_solver_render(qmc_gi *g, const qmc_camera *cam,
                                 uint32_t width, uint32_t height, uint32_t y0,
                                 uint32_t rows, float *rgb)
{
    return render_band(g, cam, width, height, y0, rows, rgb);
}

qmc_status qmc__gi_check_image(const qmc_gi *g, const qmc_camera *cam,
                              uint32_t width, uint32_t height,
                              const float *rgb)
{
    if (!g || !cam || !rgb || width == 0 || height == 0)
        return QMC_ERR_INVALID_ARG;
    if ((uint64_t)width * height > (UINT64_C(1) << 28))
        return QMC_ERR_RANGE;
    return QMC_OK;
}

qmc_status qmc_gi_render(qmc_gi *g, const qmc_camera *cam, uint32_t width,
                         uint32_t height, float *rgb)
{
    qmc_status st = qmc__gi_check_image(g, cam, width, height, rgb);
    if (st != QMC_OK)
        return st;
    qmc__gi_view probe;
    if (!qmc__gi_view_init(&probe, cam, width, height))
        return QMC_ERR_INVALID_ARG;
    if (g->opt.method == QMC_GI_METHOD_PATH)
        return qmc__gi_path_render(g, &probe, 0, height, rgb);
    if (!g->simulated) {
        st = qmc_gi_simulate(g, NULL);
        if (st != QMC_OK)
            return st;
    }
    return render_band(g, cam, width, height, 0, height, rgb);
}

qmc_status qmc_gi_render_rows(qmc_gi *g, const qmc_camera *cam,
                              uint32_t width, uint32_t height, uint32_t y0,
                              uint32_t rows, float *rgb)
{
    qmc_status st = qmc__gi_check_image(g, cam, width, height, rgb);
    if (st != QMC_OK)
        return st;
    if (rows == 0 || y0 >= height || rows > height - y0)
        return QMC_ERR_INVALID_ARG;
    if (g->opt.method == QMC_GI_METHOD_PATH) {
        qmc__gi_view view;
        if (!qmc__gi_view_init(&view, cam, width, height))
            return QMC_ERR_INVALID_ARG;
        return qmc__gi_path_render(g, &view, y0, rows, rgb);
    }
    if (!g->simulated)
        return QMC_ERR_STATE;
    return render_band(g, cam, width, height, y0, rows, rgb);
}
