/*
 * Images that converge: independent passes of the chosen method, their
 * mean, and the error of that mean estimated from their spread.
 *
 * Pass p (p = 1, 2, ...) is one randomisation of the whole method, keyed
 * by p: the solver runs a particle pass of its own (qmc__gi_particle_seed)
 * and renders with pixel samples and shifts of the pass (pass_key); the
 * path tracer draws its camera paths from a scrambling of the pass. The
 * pass images are then independent and identically distributed, and per
 * pixel (Welford's update, in double, in pass order, so the result does
 * not depend on the thread count) the sample variance s^2 of the pass
 * values over P gives the variance of their mean. The image's estimate
 * is sqrt(mean s_Y^2 / P) / mean Y over the pixels, Y the luminance.
 *
 * SPDX-License-Identifier: MIT
 */
#include <limits.h>

#include "gi/gi_internal.h"

/* Rec. 709 luminance, as qmcgi-hdr-diff and the docs measure it. */
static double luminance(const float *rgb)
{
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}

/* Per pixel: the weighted running means and sums of squared deviations
 * (West's weighted form of Welford's update) of the pass values, each
 * pass weighed by its samples (1 << shift: a pixel that got 2^s times
 * the samples counts 2^s times). m2 / (P - 1) estimates the variance of
 * a pass value of weight 1, m2 / (P - 1) / W that of the weighted mean. */
typedef struct accum {
    size_t n;           /* pixels                                        */
    double *w;          /* n: summed weights W                           */
    double *mean;       /* 3 n: running mean of each channel             */
    double *m2;         /* 3 n                                           */
    double *ymean, *ym2;/* n each: the same for the luminance            */
    uint8_t *shift;     /* n: the next pass's samples, log2 of the factor */
    uint8_t *own;       /* n: the same from the pixel's own spread        */
    uint32_t width;     /* of the image (n / width rows)                  */
    /* The element bias (bias.c): per pixel the pass's probe,
     * and the running mean and squared deviations of it over the passes
     * (each pass counts once: the probe comes from the first sample). */
    float *probe;       /* n (a level), or NULL: no estimate              */
    double *dmean, *dm2;/* n                                              */
    /* The SCR rays (max_indirect_rays): per pixel the pass's indirect
     * term, its running mean and squared deviations, and the next pass's
     * shift; NULL when they do not grow. */
    float *ind;
    double *imean, *im2;
    uint8_t *scr;
    unsigned scr_most;  /* the largest shift max_indirect_rays allows     */
    /* The first pass's per-pixel variance from its own samples, which
     * allocates the second pass's samples (adaptive_samples; a row of
     * each pass's buffer, zero after the first pass). */
    float *spread;
    /* The surfaces (qmc_gi_options.surface_fraction): per pixel the slot
     * of the original face seen at its centre, or -1; per slot the face,
     * its pixels, the pass's sum of their luminance, the running mean and
     * squared deviations over the passes of the face's mean luminance,
     * and the part of the worst face's error that its pixels share. */
    int32_t *slot;
    double *inv_w;      /* n: the sum over the passes of 1 / w            */
    size_t slots;
    uint32_t *sface, *spixels;
    double *ssum, *smean, *sm2, *sindep;
    double worst_shared;
} accum;

/* 2^p - 1 for the order p = 1 of the element error (bias.c). */
#define RICHARDSON_DIVISOR 1.0
#define LEVELS QMC__GI_COARSE_LEVELS

static qmc_status accum_init(qmc_gi *g, accum *a, uint32_t width, size_t n)
{
    a->n = n;
    a->width = width;
    a->own = qmc__calloc(&g->alloc, n, sizeof *a->own);
    a->w = qmc__calloc(&g->alloc, n, sizeof *a->w);
    a->mean = qmc__calloc(&g->alloc, 3 * n, sizeof *a->mean);
    a->m2 = qmc__calloc(&g->alloc, 3 * n, sizeof *a->m2);
    a->ymean = qmc__calloc(&g->alloc, n, sizeof *a->ymean);
    a->ym2 = qmc__calloc(&g->alloc, n, sizeof *a->ym2);
    a->shift = qmc__calloc(&g->alloc, n, sizeof *a->shift);
    if (g->opt.adaptive_samples)
        a->spread = qmc__calloc(&g->alloc, n, sizeof *a->spread);
    if (!(a->w && a->mean && a->m2 && a->ymean && a->ym2 && a->shift &&
          a->own) || (g->opt.adaptive_samples && !a->spread))
        return QMC_ERR_OUT_OF_MEMORY;
    if (g->opt.method != QMC_GI_METHOD_SOLVER)
        return QMC_OK;
    if (g->opt.adaptive_samples && (g->effects & QMC_GI_INDIRECT)) {
        while (a->scr_most < QMC__GI_SCR_SHIFT_MAX &&
               ((uint64_t)g->opt.indirect_rays << (a->scr_most + 1)) <=
                   g->opt.max_indirect_rays)
            a->scr_most++;
    }
    if (a->scr_most) {
        a->ind = qmc__calloc(&g->alloc, n, sizeof *a->ind);
        a->imean = qmc__calloc(&g->alloc, n, sizeof *a->imean);
        a->im2 = qmc__calloc(&g->alloc, n, sizeof *a->im2);
        a->scr = qmc__calloc(&g->alloc, n, sizeof *a->scr);
        if (!a->ind || !a->imean || !a->im2 || !a->scr)
            return QMC_ERR_OUT_OF_MEMORY;
    }
    if (g->effects & QMC_GI_GATHER)
        return QMC_OK;
    qmc_status st = qmc__gi_coarse_build(g);
    if (st != QMC_OK || !g->coarse[0].of)
        return st;
    a->probe = qmc__calloc(&g->alloc, LEVELS * n, sizeof *a->probe);
    a->dmean = qmc__calloc(&g->alloc, LEVELS * n, sizeof *a->dmean);
    a->dm2 = qmc__calloc(&g->alloc, LEVELS * n, sizeof *a->dm2);
    return a->probe && a->dmean && a->dm2 ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
}

/* A face counts as a surface when it fills at least 1/256 of the image
 * (and 16 pixels): enough pixels that its mean is what the eye compares,
 * and that the image's RMSE can hide its error. */
static size_t surface_pixels(size_t n) { return n / 256 > 16 ? n / 256 : 16; }

/* Find the surfaces of the view: the faces seen at the pixels' centres,
 * those that fill enough of the image getting a slot. */
static qmc_status accum_surfaces(qmc_gi *g, accum *a, const qmc_camera *cam,
                                 uint32_t w, uint32_t h)
{
    const qmc_scene *scene = qmc_gi_scene(g);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(scene, &info);
    if (info.face_count == 0 || info.face_count > INT32_MAX)
        return QMC_OK;
    const size_t nf = info.face_count;
    uint32_t *count = qmc__calloc(&g->alloc, nf, sizeof *count);
    a->slot = qmc__malloc(&g->alloc, a->n * sizeof *a->slot);
    if (!count || !a->slot) {
        qmc__free(&g->alloc, count);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            uint32_t k = UINT32_MAX;
            int32_t f = -1;
            if (qmc_gi_pick(g, cam, w, h, x + 0.5, y + 0.5, &k, NULL) ==
                    QMC_OK &&
                k != UINT32_MAX) {
                f = (int32_t)qmc_scene_element_get(scene, k)->face;
                count[f]++;
            }
            a->slot[(size_t)y * w + x] = f;
        }
    /* count[] becomes the slot + 1 of each face that has one */
    const size_t least = surface_pixels(a->n);
    for (size_t f = 0; f < nf; f++)
        count[f] = count[f] >= least ? (uint32_t)++a->slots : 0;
    qmc_status st = QMC_OK;
    if (a->slots) {
        a->sface = qmc__calloc(&g->alloc, a->slots, sizeof *a->sface);
        a->spixels = qmc__calloc(&g->alloc, a->slots, sizeof *a->spixels);
        a->ssum = qmc__calloc(&g->alloc, 4 * a->slots, sizeof *a->ssum);
        a->inv_w = qmc__calloc(&g->alloc, a->n, sizeof *a->inv_w);
        if (!a->sface || !a->spixels || !a->ssum || !a->inv_w)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    if (st == QMC_OK && a->slots) {
        a->smean = a->ssum + a->slots;
        a->sm2 = a->smean + a->slots;
        a->sindep = a->sm2 + a->slots;
        for (size_t f = 0; f < nf; f++)
            if (count[f])
                a->sface[count[f] - 1] = (uint32_t)f;
        for (size_t i = 0; i < a->n; i++) {
            int32_t f = a->slot[i];
            a->slot[i] = f >= 0 && count[f] ? (int32_t)count[f] - 1 : -1;
            if (a->slot[i] >= 0)
                a->spixels[a->slot[i]]++;
        }
    }
    qmc__free(&g->alloc, count);
    return st;
}

static void accum_free(qmc_gi *g, accum *a)
{
    qmc__free(&g->alloc, a->slot);
    qmc__free(&g->alloc, a->inv_w);
    qmc__free(&g->alloc, a->sface);
    qmc__free(&g->alloc, a->spixels);
    qmc__free(&g->alloc, a->ssum);
    qmc__free(&g->alloc, a->w);
    qmc__free(&g->alloc, a->mean);
    qmc__free(&g->alloc, a->m2);
    qmc__free(&g->alloc, a->ymean);
    qmc__free(&g->alloc, a->ym2);
    qmc__free(&g->alloc, a->shift);
    qmc__free(&g->alloc, a->own);
    qmc__free(&g->alloc, a->probe);
    qmc__free(&g->alloc, a->dmean);
    qmc__free(&g->alloc, a->dm2);
    qmc__free(&g->alloc, a->ind);
    qmc__free(&g->alloc, a->imean);
    qmc__free(&g->alloc, a->im2);
    qmc__free(&g->alloc, a->scr);
    qmc__free(&g->alloc, a->spread);
}

static void welford(double *mean, double *m2, double x, double w, double W)
{
    double d = x - *mean;
    *mean += d * w / W;
    *m2 += w * d * (x - *mean);
}

/* Add pass image img (pass `passes`, 1, 2, ...), whose pixels had
 * 1 << a->shift[i] times the samples, to the sums. */
static void accum_add(accum *a, const float *img, unsigned passes)
{
    for (size_t s = 0; s < a->slots; s++)
        a->ssum[s] = 0;
    for (size_t i = 0; i < a->n; i++) {
        double w = (double)(1u << a->shift[i]);
        double W = a->w[i] += w;
        for (int c = 0; c < 3; c++)
            welford(&a->mean[3 * i + c], &a->m2[3 * i + c], img[3 * i + c],
                    w, W);
        double y = luminance(img + 3 * i);
        welford(&a->ymean[i], &a->ym2[i], y, w, W);
        if (a->slots && a->slot[i] >= 0) {
            a->ssum[a->slot[i]] += y;
            a->inv_w[i] += 1.0 / w;
        }
    }
    for (size_t s = 0; s < a->slots; s++)
        welford(&a->smean[s], &a->sm2[s], a->ssum[s] / a->spixels[s], 1.0,
                (double)passes);
}

/* Add the pass's bias probes: pass `passes` (1, 2, ...) counts once. */
static void accum_add_probe(accum *a, unsigned passes)
{
    for (size_t i = 0; a->probe && i < LEVELS * a->n; i++)
        welford(&a->dmean[i], &a->dm2[i], a->probe[i], 1.0, (double)passes);
}

/* The square of the mean probe of pixel i, less
 * the variance of that mean, so that the probe's noise does not count:
 * an unbiased estimate of the square of its expectation, which can be
 * negative. */
static double probe2(const accum *a, size_t i, unsigned passes)
{
    double m = a->dmean[i];
    return m * m - a->dm2[i] / ((passes - 1.0) * passes);
}

static double relative(double mse, double mean_y)
{
    if (!(mean_y > 0))
        return mse > 0 ? INFINITY : 0;
    return sqrt(mse) / mean_y;
}

/* The estimates after `passes` passes into r: the relative RMSE of the
 * mean image from the spread of the passes (noise), the element bias
 * where the probe gives it (else NaN; 0 for the unbiased path tracer),
 * the two together, and the mean luminance. */
static void accum_estimate(const accum *a, unsigned passes, int unbiased,
                           qmc_gi_image_report *r)
{
    double mse = 0, y = 0, b2 = 0;
    for (size_t i = 0; i < a->n; i++) {
        mse += a->ym2[i] / a->w[i];
        y += a->ymean[i];
    }
    r->mean_luminance = y / (double)a->n;
    r->estimated_bias = unbiased ? 0 : NAN;
    if (passes < 2) {
        r->estimated_noise = r->estimated_rmse = INFINITY;
        return;
    }
    mse /= (double)a->n * (passes - 1.0);
    r->estimated_noise = relative(mse, r->mean_luminance);
    if (a->probe) {
        const double div = RICHARDSON_DIVISOR;
        for (size_t i = 0; i < a->n; i++)
            b2 += probe2(a, i, passes);
        b2 = b2 > 0 ? b2 / (double)a->n / (div * div) : 0;
        r->estimated_bias = relative(b2, r->mean_luminance);
    }
    r->estimated_rmse = relative(mse + b2, r->mean_luminance);
}

/* The surfaces' estimate after `passes` (>= 2) passes into r. A face's
 * pass value V_p, the mean of its pixels' pass values, errs by a part its
 * pixels share (the L_Ak of the particle pass, the SCR directions) and by
 * their own noise, which the adaptive samples make smaller from pass to
 * pass. With s_i^2 the variance of pixel i's value of one unit of
 * samples (m2 / (P - 1)), w_ip its units in pass p, W_i their sum and c
 * the face's pixels:
 *   own_p  = sum_i s_i^2 / w_ip / c^2,   (the pixels' own noise in V_p)
 *   shared = var_p(V_p) - mean_p(own_p), (at least 0)
 *   error^2 of the face's mean in the image
 *          = shared / P + sum_i s_i^2 / W_i / c^2.
 * Also the share of the worst face's error that its pixels share. */
static void accum_surface_estimate(accum *a, unsigned passes,
                                   qmc_gi_image_report *r)
{
    r->surfaces = (unsigned)a->slots;
    r->surface_face = UINT32_MAX;
    r->estimated_surface_error = a->slots && passes < 2 ? INFINITY : 0;
    a->worst_shared = 0;
    if (!a->slots || passes < 2)
        return;
    const double P = (double)passes;
    /* per slot: sum_i s_i^2 sum_p 1/w_ip in ssum, sum_i s_i^2 / W_i in
     * sindep (ssum is free between passes) */
    for (size_t s = 0; s < a->slots; s++)
        a->ssum[s] = a->sindep[s] = 0;
    for (size_t i = 0; i < a->n; i++) {
        if (a->slot[i] < 0)
            continue;
        double s2 = a->ym2[i] / (P - 1.0);
        a->ssum[a->slot[i]] += s2 * a->inv_w[i];
        a->sindep[a->slot[i]] += s2 / a->w[i];
    }
    const double floor = 0.1 * r->mean_luminance;
    for (size_t s = 0; s < a->slots; s++) {
        double c2 = (double)a->spixels[s] * a->spixels[s];
        double own_mean = a->ssum[s] / P / c2;
        double shared = a->sm2[s] / (P - 1.0) - own_mean;
        if (shared < 0)
            shared = 0;
        double var = shared / P + a->sindep[s] / c2;
        double scale = a->smean[s] > floor ? a->smean[s] : floor;
        double e = scale > 0 ? sqrt(var) / scale : var > 0 ? INFINITY : 0;
        if (!(e > r->estimated_surface_error) &&
            r->surface_face != UINT32_MAX)
            continue;
        r->estimated_surface_error = e;
        r->surface_face = a->sface[s];
        a->worst_shared = var > 0 ? shared / P / var : 0;
    }
    for (size_t s = 0; s < a->slots; s++)
        a->ssum[s] = 0;
}

/* Samples where the passes varied most: a pixel whose pass values spread
 * sigma gets about sigma / (mean sigma over the pixels) times the
 * samples (at least 1, at most 256 times, a power of two), the allocation
 * that minimises the image's MSE for its cost (n proportional to sigma);
 * and its neighbours (3 x 3) as many: a pixel that a lamp's edge crosses
 * in a thin sliver can miss it in every pass so far and look certain,
 * while the pixel next to it has seen the edge. */
/* out[i] = log2 of the factor for a pixel whose squared deviations over
 * the passes sum to m2[i]: the power of two nearest to sigma_i / (mean
 * sigma), at most 2^most. */
/* (var: the variances themselves, in place of m2 over passes - 1) */
static double sigma_at(const double *m2, const float *var, size_t i,
                       unsigned passes)
{
    return var ? sqrt((double)var[i]) : sqrt(m2[i] / (passes - 1.0));
}

static void shifts_by_spread(const double *m2, const float *var, size_t n,
                             unsigned passes, unsigned most, uint8_t *out)
{
    double typical = 0;
    for (size_t i = 0; i < n; i++)
        typical += sigma_at(m2, var, i, passes);
    typical /= (double)n;
    for (size_t i = 0; i < n; i++) {
        double r = typical > 0 ? sigma_at(m2, var, i, passes) / typical : 0;
        unsigned s = 0;
        while (s < most && r >= 1.4142135623730951 * (double)(1u << s))
            s++;
        out[i] = (uint8_t)s;
    }
}

static void accum_allocate(accum *a, unsigned passes, unsigned spp)
{
    unsigned most = 8;
    while (most > 0 && ((size_t)spp << most) > 65536)
        most--;
    if (passes >= 2)
        shifts_by_spread(a->ym2, NULL, a->n, passes, most, a->own);
    else /* the first pass's own samples */
        shifts_by_spread(NULL, a->spread, a->n, 1, most, a->own);
    const size_t w = a->width, h = a->n / w;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            uint8_t s = 0;
            for (size_t yy = y ? y - 1 : 0; yy <= y + 1 && yy < h; yy++)
                for (size_t xx = x ? x - 1 : 0; xx <= x + 1 && xx < w; xx++)
                    if (a->own[yy * w + xx] > s)
                        s = a->own[yy * w + xx];
            a->shift[y * w + x] = s;
        }
}

/* The mean image, and per channel its standard error with the pixel's
 * bias (where estimated) added in quadrature, shared out over the
 * channels as the pixel's colour. */
/* SCR rays where the indirect term varied most: a pixel whose term
 * spread sigma over the passes gets about sigma / (mean sigma over the
 * pixels) times the rays (a power of two, at most 2^scr_most), the same
 * rule as the samples'. */
static void accum_add_indirect(accum *a, unsigned passes)
{
    if (!a->ind)
        return;
    for (size_t i = 0; i < a->n; i++)
        welford(&a->imean[i], &a->im2[i], a->ind[i], 1.0, (double)passes);
    if (passes >= 2)
        shifts_by_spread(a->im2, NULL, a->n, passes, a->scr_most, a->scr);
}

static void accum_write(const accum *a, unsigned passes, float *rgb,
                        float *error)
{
    const double div = RICHARDSON_DIVISOR;
    for (size_t i = 0; i < a->n; i++) {
        double b2 = a->probe && passes >= 2
                        ? probe2(a, i, passes) / (div * div)
                        : 0;
        double y = qmc__gi_luminance(a->mean + 3 * i);
        for (int c = 0; c < 3; c++) {
            rgb[3 * i + c] = (float)a->mean[3 * i + c];
            if (!error)
                continue;
            if (passes < 2) {
                error[3 * i + c] = INFINITY;
                continue;
            }
            double share = y > 0 ? a->mean[3 * i + c] / y : 1.0;
            double e2 = a->m2[3 * i + c] / (passes - 1.0) / a->w[i];
            if (b2 > 0)
                e2 += b2 * share * share;
            error[3 * i + c] = (float)sqrt(e2);
        }
    }
}

/* The surfaces' part of the target (qmc_gi_options.surface_fraction). */
static double surface_target(const qmc_gi_options *o)
{
    return o->surface_fraction * o->target_error;
}

static int surfaces_met(const qmc_gi_options *o, const qmc_gi_image_report *r)
{
    return o->surface_fraction <= 0 ||
           r->estimated_surface_error <= surface_target(o);
}

/* More particle paths for the next passes when a surface holds the
 * render, its test further from met than the image's, and its error is
 * mostly shared by its pixels: the L_Ak's noise, which a pass's paths
 * lower and its pixel samples do not. The growth stops where the
 * particle pass would cast about as many rays as the next pass's render
 * (render_rays; a path casts some PATH_RAYS rays): a shared error need
 * not be the particle pass's, since a face's pixels share the SCR rays'
 * directions too, and past that balance more passes lower both parts for
 * the same cost. */
#define PATH_RAYS 4u

/* The rays the next pass's render casts, about, from its allocation
 * alone (the same on every rank of a distributed render, unlike the rays
 * counted): per pixel sample a camera ray, the shadow rays and a cosine
 * ray; per pixel its share of the SCR rays (the buffer's window shares
 * them out). */
static uint64_t render_rays(const qmc_gi_options *o, const accum *a)
{
    const uint64_t per_sample = 2u + o->direct_samples;
    const uint64_t window = (uint64_t)o->buffer_size * o->buffer_size;
    uint64_t rays = 0;
    for (size_t i = 0; i < a->n; i++) {
        rays += ((uint64_t)o->samples_per_pixel << a->shift[i]) * per_sample;
        uint64_t scr = (uint64_t)o->indirect_rays << (a->scr ? a->scr[i] : 0);
        rays += scr / window;
    }
    return rays;
}

static void grow_paths(qmc_gi *g, const accum *a, const qmc_gi_image_report *r)
{
    const qmc_gi_options *o = &g->opt;
    if (o->method != QMC_GI_METHOD_SOLVER || o->target_error <= 0 ||
        r->passes < 2 || surfaces_met(o, r) || a->worst_shared <= 0.5)
        return;
    if (r->estimated_surface_error / surface_target(o) <=
        r->estimated_rmse / o->target_error)
        return;
    uint64_t most = render_rays(o, a) / PATH_RAYS;
    if (most > o->max_paths)
        most = o->max_paths;
    if (g->paths < most)
        g->min_paths = g->paths <= most / 2 ? 2 * g->paths : most;
}

/* Why to stop after the passes so far, or 0 to go on. */
static unsigned stop_reason(const qmc_gi_options *o,
                            const qmc_gi_image_report *r)
{
    if (o->target_error > 0 && r->passes >= o->min_passes &&
        r->estimated_rmse <= o->target_error && surfaces_met(o, r))
        return QMC_GI_STOP_TARGET;
    /* a bias above the target that more passes cannot lower: stop once
     * the noise is under a third of it (the total then within 6 % of
     * what any number of passes would give) */
    if (o->target_error > 0 && r->passes >= o->min_passes &&
        r->estimated_bias > o->target_error &&
        r->estimated_noise < r->estimated_bias / 3)
        return QMC_GI_STOP_BIAS;
    if (r->passes >= o->max_passes)
        return QMC_GI_STOP_PASSES;
    /* the next pass, at the mean cost of those so far, would overrun */
    if (o->time_budget > 0 &&
        r->seconds + r->seconds / r->passes > o->time_budget)
        return QMC_GI_STOP_TIME;
    return 0;
}

static void copy_report(const qmc_gi_image_report *from,
                        qmc_gi_image_report *to)
{
    if (!to || to->struct_size < sizeof(size_t))
        return;
    size_t n = to->struct_size < sizeof *to ? to->struct_size : sizeof *to;
    qmc_gi_image_report r = *from;
    r.struct_size = to->struct_size;
    memcpy(to, &r, n);
}

/* A render by passes between qmc_gi_passes_begin and qmc_gi_passes_end:
 * the sums, the view, and the pass being made. g->acc points to its
 * first member, so that qmc_gi_image_current and the render see the sums
 * as they did when the loop lived in one function. */
typedef struct passes {
    accum a;            /* first: g->acc == &p->a == (accum *)p          */
    qmc_camera cam;
    qmc__gi_view view;
    float *img;         /* 3 n: the pass's image in image order          */
    double t0;          /* when qmc_gi_passes_begin was called           */
    uint64_t rays;      /* of the pass's rows rendered so far            */
    unsigned pass;      /* the pass begun (1, 2, ...)                     */
    int open;           /* qmc_gi_passes_next called, _add not yet       */
    int coarse;         /* the coarse elements follow this pass's L      */
} passes;

static passes *passes_of(const qmc_gi *g) { return (passes *)g->acc; }

/* Floats a row of a pass's buffer holds: the image's 3 a row, then
 * those of the side data that the next passes' estimate and allocation
 * read (the bias probe of each level, the indirect term, the first
 * pass's sample spread), a row each. */
static size_t pass_row_floats(const accum *a)
{
    size_t per_pixel = 3;
    if (a->probe)
        per_pixel += LEVELS;
    if (a->ind)
        per_pixel++;
    if (a->spread)
        per_pixel++;
    return per_pixel * a->width;
}

static void passes_free(qmc_gi *g, passes *p)
{
    if (!p)
        return;
    accum_free(g, &p->a);
    qmc__free(&g->alloc, p->img);
    qmc__free(&g->alloc, p);
}

void qmc__gi_passes_free(qmc_gi *g)
{
    if (g && g->acc) {
        passes_free(g, passes_of(g));
        g->acc = NULL;
    }
}

qmc_status qmc_gi_passes_begin(qmc_gi *g, const qmc_camera *cam,
                               uint32_t width, uint32_t height,
                               size_t *row_floats)
{
    if (!g || !cam || width == 0 || height == 0)
        return QMC_ERR_INVALID_ARG;
    if ((uint64_t)width * height > (UINT64_C(1) << 28))
        return QMC_ERR_RANGE;
    if (g->acc)
        return QMC_ERR_STATE;
    const size_t n = (size_t)width * height;
    passes *p = qmc__calloc(&g->alloc, 1, sizeof *p);
    if (!p)
        return QMC_ERR_OUT_OF_MEMORY;
    if (!qmc__gi_view_init(&p->view, cam, width, height)) {
        passes_free(g, p);
        return QMC_ERR_INVALID_ARG;
    }
    p->cam = *cam;
    p->img = qmc__malloc(&g->alloc, 3 * n * sizeof *p->img);
    qmc_status st = p->img ? accum_init(g, &p->a, width, n)
                           : QMC_ERR_OUT_OF_MEMORY;
    if (st == QMC_OK)
        st = accum_surfaces(g, &p->a, cam, width, height);
    if (st != QMC_OK) {
        passes_free(g, p);
        return st;
    }
    qmc_gi_image_report *r = &g->irep;
    memset(r, 0, sizeof *r);
    r->struct_size = sizeof *r;
    r->estimated_rmse = r->estimated_noise = INFINITY;
    r->estimated_bias = g->opt.method == QMC_GI_METHOD_PATH ? 0 : NAN;
    r->surfaces = (unsigned)p->a.slots;
    r->surface_face = UINT32_MAX;
    r->estimated_surface_error = p->a.slots ? INFINITY : 0;
    g->min_paths = 0;
    p->t0 = qmc__gi_now();
    g->acc = &p->a;
    if (row_floats)
        *row_floats = pass_row_floats(&p->a);
    return QMC_OK;
}

qmc_status qmc_gi_passes_next(qmc_gi *g)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    passes *p = passes_of(g);
    if (!p)
        return QMC_ERR_STATE;
    if (g->irep.passes == UINT_MAX)
        return QMC_ERR_RANGE;
    p->open = 0;
    p->pass = g->irep.passes + 1u;
    if (g->opt.method == QMC_GI_METHOD_SOLVER) {
        qmc_status st = qmc__gi_particle_seed(g, p->pass);
        if (st != QMC_OK)
            return st;
    }
    p->rays = 0;
    p->coarse = 0;
    p->open = 1;
    return QMC_OK;
}

/* The band's rows of the side data planes, zeroed: the render writes
 * the pixels that have the term and leaves the others. */
static void clear_side_rows(accum *a, uint32_t y0, uint32_t rows)
{
    const size_t n = a->n, from = (size_t)y0 * a->width,
                 count = (size_t)rows * a->width;
    for (size_t j = 0; a->probe && j < LEVELS; j++)
        memset(a->probe + j * n + from, 0, count * sizeof *a->probe);
    if (a->ind)
        memset(a->ind + from, 0, count * sizeof *a->ind);
    if (a->spread)
        memset(a->spread + from, 0, count * sizeof *a->spread);
}

/* The parts of row y of the pass, in the order of a buffer's row (the
 * image, the probe of each level, the indirect term, the spread): *k of
 * them, at part[i], size[i] floats each. */
static size_t row_parts(passes *p, size_t y, float **part, size_t *size)
{
    accum *a = &p->a;
    const size_t w = a->width;
    size_t k = 0;
    part[k] = p->img + 3 * w * y;
    size[k++] = 3 * w;
    for (size_t j = 0; a->probe && j < LEVELS; j++) {
        part[k] = a->probe + j * a->n + w * y;
        size[k++] = w;
    }
    if (a->ind) {
        part[k] = a->ind + w * y;
        size[k++] = w;
    }
    if (a->spread) {
        part[k] = a->spread + w * y;
        size[k++] = w;
    }
    return k;
}

/* Rows y0 .. y0 + rows - 1 of the pass into out or, when out is NULL,
 * from in (pass_row_floats a row, in row_parts' order). */
static void rows_copy(passes *p, uint32_t y0, uint32_t rows, float *out,
                      const float *in)
{
    size_t at = 0;
    for (size_t y = y0; y < (size_t)y0 + rows; y++) {
        float *part[3 + LEVELS];
        size_t size[3 + LEVELS], k = row_parts(p, y, part, size);
        for (size_t i = 0; i < k; at += size[i], i++) {
            if (out)
                memcpy(out + at, part[i], size[i] * sizeof *out);
            else
                memcpy(part[i], in + at, size[i] * sizeof *in);
        }
    }
}

/* The pass begun on g into *out; QMC_ERR_INVALID_ARG for a NULL g or
 * buffer, QMC_ERR_STATE when no pass is begun. */
static qmc_status begun_pass(const qmc_gi *g, const float *buf, passes **out)
{
    if (!g || !buf)
        return QMC_ERR_INVALID_ARG;
    *out = passes_of(g);
    return *out && (*out)->open ? QMC_OK : QMC_ERR_STATE;
}

qmc_status qmc_gi_passes_render_rows(qmc_gi *g, uint32_t y0, uint32_t rows,
                                     float *out)
{
    passes *p = NULL;
    qmc_status st = begun_pass(g, out, &p);
    if (st != QMC_OK)
        return st;
    accum *a = &p->a;
    const uint32_t w = p->view.w, h = p->view.h;
    if (rows == 0 || y0 >= h || rows > h - y0)
        return QMC_ERR_INVALID_ARG;
    if (g->opt.method == QMC_GI_METHOD_SOLVER && !g->simulated)
        return QMC_ERR_STATE;
    float *img = p->img + (size_t)3 * w * y0;
    /* the pass's randomisation and samples for this render only, so that
     * qmc_gi_render between two calls is the plain one (and reads no
     * allocation of another image's size) */
    g->pass_key = p->pass;
    if (g->opt.adaptive_samples && g->irep.passes) {
        g->spp_shift = a->shift;
        g->scr_shift = a->scr;
    }
    clear_side_rows(a, y0, rows);
    g->spread_out = p->pass == 1 ? a->spread : NULL;
    if (g->opt.method == QMC_GI_METHOD_PATH) {
        st = qmc__gi_path_render(g, &p->view, y0, rows, img);
    } else {
        if (a->probe && !p->coarse) {
            qmc__gi_coarse_update(g);
            p->coarse = 1;
        }
        g->bias_probe = a->probe;
        g->indirect_out = a->ind;
        st = qmc__gi_solver_render(g, &p->cam, w, h, y0, rows, img);
        g->bias_probe = NULL;
        g->indirect_out = NULL;
    }
    g->pass_key = 0;
    g->spp_shift = NULL;
    g->scr_shift = NULL;
    g->spread_out = NULL;
    p->rays += g->rstats.rays;
    if (st == QMC_OK)
        rows_copy(p, y0, rows, out, NULL);
    return st;
}

qmc_status qmc_gi_passes_add(qmc_gi *g, const float *pass, size_t count,
                             unsigned *stop)
{
    passes *p = NULL;
    qmc_status st = begun_pass(g, pass, &p);
    if (st != QMC_OK)
        return st;
    accum *a = &p->a;
    const uint32_t h = p->view.h;
    if (count != (size_t)h * pass_row_floats(a))
        return QMC_ERR_INVALID_ARG;
    rows_copy(p, 0, h, NULL, pass);
    p->open = 0;
    qmc_gi_image_report *r = &g->irep;
    r->passes++;
    if (g->opt.method == QMC_GI_METHOD_SOLVER)
        r->paths += g->paths;
    r->rays += p->rays;
    accum_add(a, p->img, r->passes);
    accum_add_probe(a, r->passes);
    if (g->opt.adaptive_samples) {
        accum_allocate(a, r->passes, g->opt.samples_per_pixel);
        accum_add_indirect(a, r->passes);
    }
    accum_estimate(a, r->passes, g->opt.method == QMC_GI_METHOD_PATH, r);
    accum_surface_estimate(a, r->passes, r);
    r->seconds = qmc__gi_now() - p->t0;
    unsigned why = stop_reason(&g->opt, r);
    if (!why)
        grow_paths(g, a, r);
    if (stop)
        *stop = why;
    return QMC_OK;
}

qmc_status qmc_gi_passes_end(qmc_gi *g, unsigned stop, float *rgb,
                             float *error, qmc_gi_image_report *rep)
{
    if (!g || stop > QMC_GI_STOP_BIAS)
        return QMC_ERR_INVALID_ARG;
    passes *p = passes_of(g);
    if (!p)
        return QMC_ERR_STATE;
    qmc_gi_image_report *r = &g->irep;
    r->stop = stop;
    g->min_paths = 0;
    if (r->passes && rgb)
        accum_write(&p->a, r->passes, rgb, error);
    /* leave the solver as qmc_gi_render knows it */
    qmc_status st = QMC_OK;
    if (g->opt.method == QMC_GI_METHOD_SOLVER && r->passes)
        st = qmc__gi_particle_seed(g, 0);
    r->seconds = qmc__gi_now() - p->t0;
    qmc__gi_passes_free(g);
    copy_report(r, rep);
    return st;
}

qmc_status qmc_gi_render_progressive(qmc_gi *g, const qmc_camera *cam,
                                     uint32_t width, uint32_t height,
                                     float *rgb, float *error,
                                     qmc_gi_image_report *rep)
{
    qmc_status st = qmc__gi_check_image(g, cam, width, height, rgb);
    size_t rf = 0;
    if (st == QMC_OK)
        st = qmc_gi_passes_begin(g, cam, width, height, &rf);
    if (st != QMC_OK)
        return st;
    float *pass = qmc__malloc(&g->alloc, (size_t)height * rf * sizeof *pass);
    if (!pass)
        st = QMC_ERR_OUT_OF_MEMORY;
    unsigned why = 0;
    while (st == QMC_OK) {
        st = qmc_gi_passes_next(g);
        if (st == QMC_OK && g->opt.method == QMC_GI_METHOD_SOLVER)
            st = qmc_gi_simulate(g, NULL);
        if (st == QMC_OK)
            st = qmc_gi_passes_render_rows(g, 0, height, pass);
        if (st == QMC_OK)
            st = qmc_gi_passes_add(g, pass, (size_t)height * rf, &why);
        if (st != QMC_OK)
            break;
        if (g->opt.progress &&
            g->opt.progress(g->opt.progress_user, 2, g->irep.passes,
                            g->opt.max_passes))
            st = QMC_ERR_STATE;
        if (why)
            break;
    }
    qmc__free(&g->alloc, pass);
    qmc_status se = qmc_gi_passes_end(g, why, rgb, error, rep);
    return st != QMC_OK ? st : se;
}

qmc_status qmc_gi_image_report_get(const qmc_gi *g, qmc_gi_image_report *rep)
{
    if (!g || !rep || rep->struct_size < sizeof(size_t))
        return QMC_ERR_INVALID_ARG;
    copy_report(&g->irep, rep);
    return QMC_OK;
}

qmc_status qmc_gi_image_current(const qmc_gi *g, float *rgb, float *error,
                                size_t count)
{
    if (!g || !rgb)
        return QMC_ERR_INVALID_ARG;
    if (!g->acc || g->irep.passes == 0)
        return QMC_ERR_STATE;
    if (count != 3 * g->acc->n)
        return QMC_ERR_INVALID_ARG;
    accum_write(g->acc, g->irep.passes, rgb, error);
    return QMC_OK;
}
