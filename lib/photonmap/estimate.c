/*
 * Density estimates over a balanced photon map: irradiance and radiance at
 * a surface point, with box, cone, Epanechnikov and Gaussian kernels.
 *
 * SPDX-License-Identifier: MIT
 */
#include "photonmap/pm_internal.h"

#define PM_PI 3.14159265358979323846

/* Pavicic's Gaussian filter constant (as in Jensen's photon map book). */
#define PM_GAUSS_B 1.953

void qmc_photon_estimate_options_default(qmc_photon_estimate_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->kernel = QMC_KERNEL_BOX;
    opt->radius = 0.1f;
    opt->k = 0;
    opt->scratch = NULL;
    opt->scratch_dist2 = NULL;
    opt->cone_k = 1.1;
    opt->plane_tol = 0.25;
    opt->flags_mask = 0;
    opt->flags_value = 0;
}

/* What one estimate needs while it visits the photons. */
typedef struct pm_gather {
    const qmc_photon_estimate_options *o;
    double x[3], n[3], wo[3];
    double r, r2, inv_r2;     /* radius of the estimate               */
    double plane;             /* |dot(p - x, n)| allowed               */
    double gauss_norm;        /* 1 / (1 - exp(-b))                     */
    qmc_photon_brdf brdf;     /* NULL: irradiance (weight 1)           */
    void *brdf_user;
    double sum[3];
    size_t used;
} pm_gather;

/* Kernel weight at squared distance d2 (<= r2) and the kernel's mean over
 * the unit disc (c_K), so that E = sum w P / (c_K pi r^2). */
static double kernel_weight(const pm_gather *g, double d2)
{
    double s = d2 * g->inv_r2; /* (d/r)^2 in [0, 1] */
    switch (g->o->kernel) {
    case QMC_KERNEL_CONE:
        return 1.0 - sqrt(s) / g->o->cone_k;
    case QMC_KERNEL_EPANECHNIKOV:
        return 2.0 * (1.0 - s);
    case QMC_KERNEL_GAUSSIAN:
        return 1.0 - (1.0 - exp(-0.5 * PM_GAUSS_B * s)) * g->gauss_norm;
    default:
        return 1.0;
    }
}

static double kernel_mean(const qmc_photon_estimate_options *o)
{
    switch (o->kernel) {
    case QMC_KERNEL_CONE:
        /* int_0^1 (1 - t/k) 2t dt */
        return 1.0 - 2.0 / (3.0 * o->cone_k);
    case QMC_KERNEL_EPANECHNIKOV:
        return 1.0;
    case QMC_KERNEL_GAUSSIAN: {
        /* int_0^1 [1 - (1 - e^{-b s/2}) / (1 - e^{-b})] ds */
        double b = PM_GAUSS_B;
        double in = 1.0 - (2.0 / b) * (1.0 - exp(-0.5 * b));
        return 1.0 - in / (1.0 - exp(-b));
    }
    default:
        return 1.0;
    }
}

static void gather_photon(pm_gather *g, const qmc_photon *p, float dist2)
{
    const qmc_photon_estimate_options *o = g->o;
    if ((p->flags & o->flags_mask) != o->flags_value)
        return;
    double dn = p->dir[0] * g->n[0] + p->dir[1] * g->n[1] +
                p->dir[2] * g->n[2];
    if (!(dn < 0.0))
        return; /* arrived from behind the surface (or along it) */
    double h = (p->pos[0] - g->x[0]) * g->n[0] +
               (p->pos[1] - g->x[1]) * g->n[1] +
               (p->pos[2] - g->x[2]) * g->n[2];
    if (fabs(h) > g->plane)
        return; /* too far off the tangent plane */
    double d2 = (double)dist2 > g->r2 ? g->r2 : (double)dist2;
    double w = kernel_weight(g, d2);
    double f[3] = {1.0, 1.0, 1.0};
    if (g->brdf) {
        /* the photon's direction needs normalising only in full mode */
        double len = sqrt((double)p->dir[0] * p->dir[0] +
                          (double)p->dir[1] * p->dir[1] +
                          (double)p->dir[2] * p->dir[2]);
        float wi[3] = {(float)(-p->dir[0] / len), (float)(-p->dir[1] / len),
                       (float)(-p->dir[2] / len)};
        float wo[3] = {(float)g->wo[0], (float)g->wo[1], (float)g->wo[2]};
        float n[3] = {(float)g->n[0], (float)g->n[1], (float)g->n[2]};
        g->brdf(wi, wo, n, g->brdf_user, f);
    }
    for (int c = 0; c < 3; c++)
        g->sum[c] += w * f[c] * p->power[c];
    g->used++;
}

static void gather_visit(const qmc_photon *p, float dist2, void *user)
{
    gather_photon((pm_gather *)user, p, dist2);
}

/* Normalise a finite non-zero vector into out (double); 0 if it is not. */
static int unit3(const float v[3], double out[3])
{
    if (!v || !qmc__pm_finite3(v))
        return 0;
    double l = sqrt((double)v[0] * v[0] + (double)v[1] * v[1] +
                    (double)v[2] * v[2]);
    if (!(l > 0.0) || !isfinite(l))
        return 0;
    for (int c = 0; c < 3; c++)
        out[c] = v[c] / l;
    return 1;
}

static qmc_status estimate(const qmc_photonmap *m, const float x[3],
                           const float n[3], const float wo[3],
                           const qmc_photon_estimate_options *opt,
                           qmc_photon_brdf brdf, void *brdf_user,
                           double out[3], size_t *used)
{
    if (used)
        *used = 0;
    if (out)
        out[0] = out[1] = out[2] = 0.0;
    if (!m || !x || !out || !qmc__pm_finite3(x))
        return QMC_ERR_INVALID_ARG;
    qmc_photon_estimate_options o;
    qmc_photon_estimate_options_default(&o);
    qmc_status st = qmc__options_copy(&o, sizeof o, opt);
    if (st != QMC_OK)
        return st;
    if (o.kernel != QMC_KERNEL_BOX && o.kernel != QMC_KERNEL_CONE &&
        o.kernel != QMC_KERNEL_EPANECHNIKOV &&
        o.kernel != QMC_KERNEL_GAUSSIAN)
        return QMC_ERR_INVALID_ARG;
    /* With k > 0 the radius only bounds the search, and INFINITY leaves
     * it unbounded as in the queries; with k = 0 it is the ball itself. */
    if (!(o.radius > 0.0f) || (o.k == 0 && isinf(o.radius)))
        return QMC_ERR_INVALID_ARG;
    if (!(o.cone_k >= 1.0) || !isfinite(o.cone_k))
        return QMC_ERR_INVALID_ARG;
    if (!(o.plane_tol >= 0.0))
        return QMC_ERR_INVALID_ARG;
    if (o.k > 0 && (!o.scratch || !o.scratch_dist2))
        return QMC_ERR_INVALID_ARG;
    pm_gather g;
    memset(&g, 0, sizeof g);
    g.o = &o;
    if (!unit3(n, g.n))
        return QMC_ERR_INVALID_ARG;
    if (wo && !unit3(wo, g.wo))
        return QMC_ERR_INVALID_ARG;
    if (!m->balanced)
        return QMC_ERR_STATE;
    for (int c = 0; c < 3; c++)
        g.x[c] = x[c];
    g.brdf = brdf;
    g.brdf_user = brdf_user;
    g.gauss_norm = 1.0 / (1.0 - exp(-PM_GAUSS_B));
    double r = o.radius;
    if (o.k == 0) {
        g.r = r;
        g.r2 = r * r;
        g.inv_r2 = 1.0 / g.r2;
        g.plane = o.plane_tol * r;
        st = qmc_photonmap_range(m, x, o.radius, gather_visit, &g, NULL);
        if (st != QMC_OK)
            return st;
    } else {
        size_t found = 0;
        st = qmc_photonmap_knn(m, x, o.k, o.radius, o.scratch,
                               o.scratch_dist2, &found);
        if (st != QMC_OK)
            return st;
        /* Jensen's adaptive radius: the distance of the k-th photon. A
         * k-th distance of 0 (k photons exactly at x) keeps `radius`. */
        if (found == o.k && o.scratch_dist2[found - 1] > 0.0f)
            r = sqrt((double)o.scratch_dist2[found - 1]);
        g.r = r;
        g.r2 = r * r;
        g.inv_r2 = 1.0 / g.r2;
        g.plane = o.plane_tol * r;
        for (size_t j = 0; j < found; j++)
            gather_photon(&g, &o.scratch[j], o.scratch_dist2[j]);
    }
    /* r >= the smallest float, so r^2 stays finite in double; an
     * unbounded search that found fewer than k photons (r = INFINITY)
     * spreads their power over an infinite disc: norm = 0 */
    double norm = 1.0 / (kernel_mean(&o) * PM_PI * g.r2);
    for (int c = 0; c < 3; c++)
        out[c] = g.sum[c] * norm;
    if (!brdf && wo)
        for (int c = 0; c < 3; c++)
            out[c] /= PM_PI; /* white Lambertian: f_r = 1/pi */
    if (used)
        *used = g.used;
    return QMC_OK;
}

qmc_status qmc_photonmap_irradiance(const qmc_photonmap *m, const float x[3],
                                    const float n[3],
                                    const qmc_photon_estimate_options *opt,
                                    double E[3], size_t *used)
{
    return estimate(m, x, n, NULL, opt, NULL, NULL, E, used);
}

qmc_status qmc_photonmap_radiance(const qmc_photonmap *m, const float x[3],
                                  const float n[3], const float wo[3],
                                  const qmc_photon_estimate_options *opt,
                                  qmc_photon_brdf brdf, void *brdf_user,
                                  double L[3], size_t *used)
{
    if (!wo) {
        if (used)
            *used = 0;
        if (L)
            L[0] = L[1] = L[2] = 0.0;
        return QMC_ERR_INVALID_ARG;
    }
    return estimate(m, x, n, wo, opt, brdf, brdf_user, L, used);
}
