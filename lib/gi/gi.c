/*
 * The solver handle: options, materials, emitters, geometry helpers and
 * the thread pool.
 *
 * SPDX-License-Identifier: MIT
 */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <time.h>
#include <unistd.h>

#include "gi/gi_internal.h"

void qmc_gi_options_default(qmc_gi_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->sampler = QMC_SEQ_HALTON;
    opt->scramble = QMC_SCRAMBLE_NONE;
    opt->termination = QMC_GI_RUSSIAN_ROULETTE;
    opt->max_depth = 32;
    opt->eps = 0.002;
    opt->dn = 10000;
    opt->T = 3;
    opt->max_paths = 1000000;
    opt->samples_per_pixel = 4;
    opt->direct_samples = 1;
    opt->indirect_rays = 81;
    opt->buffer_size = 3;
    opt->specular_depth = 3;
    opt->indirect = QMC_GI_INDIRECT_ELEMENTS;
    opt->gather_photons = 64;
    opt->method = QMC_GI_METHOD_SOLVER;
    opt->target_error = 0.015;
    opt->max_passes = 256;
    opt->min_passes = 4;
    opt->surface_fraction = 0.25;
    opt->adaptive_samples = 1;
    opt->max_indirect_rays = 1296;
    opt->reachable_area = 1;
}

void qmc_camera_default(qmc_camera *c)
{
    if (!c)
        return;
    memset(c, 0, sizeof *c);
    c->vd[1] = 1.0;
    c->vu[2] = 1.0;
    c->vh = 45.0;
    c->vv = 45.0;
}

double qmc__gi_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int options_valid(const qmc_gi_options *o)
{
    if ((unsigned)o->sampler > QMC_SEQ_EICG ||
        (unsigned)o->scramble > QMC_SCRAMBLE_OWEN)
        return 0;
    if (o->termination != QMC_GI_RUSSIAN_ROULETTE &&
        o->termination != QMC_GI_FIXED_DEPTH)
        return 0;
    if (o->scatter != QMC_GI_SCATTER_BRDF &&
        o->scatter != QMC_GI_SCATTER_COSINE)
        return 0;
    if (o->max_depth < 1 || o->max_depth > QMC__GI_MAX_DEPTH)
        return 0;
    if (isnan(o->eps) || o->dn == 0 || o->max_paths == 0 || o->T == 0)
        return 0;
    if (o->samples_per_pixel == 0 || o->samples_per_pixel > 4096 ||
        o->direct_samples > 1024 || o->indirect_rays > 65536 ||
        o->buffer_size == 0 || o->buffer_size > 16 ||
        o->specular_depth > 16)
        return 0;
    if (!(o->photon_radius >= 0) || !isfinite(o->photon_radius))
        return 0;
    if (o->indirect != QMC_GI_INDIRECT_ELEMENTS &&
        o->indirect != QMC_GI_INDIRECT_PHOTONS)
        return 0;
    if (o->photon_nearest > 4096)
        return 0;
    if (o->lamps != QMC_GI_LAMPS_GUIDED && o->lamps != QMC_GI_LAMPS_BY_POWER)
        return 0;
    if (o->gather_photons < 1 || o->gather_photons > 4096 ||
        !(o->gather_radius >= 0) || !isfinite(o->gather_radius))
        return 0;
    if (o->method != QMC_GI_METHOD_SOLVER && o->method != QMC_GI_METHOD_PATH)
        return 0;
    if (!(o->target_error >= 0) || !isfinite(o->target_error) ||
        !(o->time_budget >= 0) || !isfinite(o->time_budget))
        return 0;
    if (o->max_passes < 1 || o->max_passes > 65536 || o->min_passes < 2 ||
        o->min_passes > 65536)
        return 0;
    if (!(o->surface_fraction >= 0) || !isfinite(o->surface_fraction))
        return 0;
    if (o->adaptive_samples != 0 && o->adaptive_samples != 1)
        return 0;
    if (o->max_indirect_rays > (1u << 20))
        return 0;
    if (o->reachable_area != 0 && o->reachable_area != 1)
        return 0;
    return 1;
}



static qmc_status make_ward(qmc_gi *g, const double rho_d[3],
                            const double rho_s[3], double alpha,
                            qmc_ward **out)
{
    qmc_ward_params p;
    qmc_ward_params_default(&p);
    memcpy(p.rho_d, rho_d, sizeof p.rho_d);
    memcpy(p.rho_s, rho_s, sizeof p.rho_s);
    p.alpha = alpha > QMC_WARD_ALPHA_MAX ? QMC_WARD_ALPHA_MAX : alpha;
    p.allocator = g->opt.allocator;
    return qmc_ward_create(out, &p);
}

static qmc_status init_materials(qmc_gi *g, const qmc_scene_info *info)
{
    g->nmaterials = info->material_count;
    g->mat = qmc__calloc(&g->alloc, g->nmaterials ? g->nmaterials : 1,
                         sizeof *g->mat);
    if (!g->mat)
        return QMC_ERR_OUT_OF_MEMORY;
    static const double zero[3] = {0, 0, 0};
    for (size_t i = 0; i < g->nmaterials; i++) {
        const qmc_material *m = qmc_scene_material_get(g->scene, i);
        qmc__gi_material *gm = &g->mat[i];
        memcpy(gm->rho_d, m->rho_d, sizeof gm->rho_d);
        memcpy(gm->rho_s, m->rho_s, sizeof gm->rho_s);
        memcpy(gm->emission, m->emission, sizeof gm->emission);
        memcpy(gm->tau_d, m->tau_d, sizeof gm->tau_d);
        memcpy(gm->tau_s, m->tau_s, sizeof gm->tau_s);
        gm->sides = m->sides;
        gm->transmits = qmc__gi_mean3(m->tau_d) + qmc__gi_mean3(m->tau_s) > 0;
        if (gm->transmits)
            g->any_transmission = 1;
        double refl = qmc__gi_mean3(m->rho_d) + qmc__gi_mean3(m->rho_s);
        double trans = qmc__gi_mean3(m->tau_d) + qmc__gi_mean3(m->tau_s);
        gm->p_reflect = refl + trans > 0 ? refl / (refl + trans) : 1.0;
        gm->p_straight = trans > 0 ? qmc__gi_mean3(m->tau_s) / trans : 0.0;
        gm->diffuse = qmc__gi_mean3(m->rho_d) > 0;
        gm->specular = qmc__gi_mean3(m->rho_s) > 0;
        gm->emits = qmc__gi_mean3(m->emission) > 0;
        for (int c = 0; c < 3; c++) {
            double a = m->rho_d[c] + m->rho_s[c] + m->tau_d[c] + m->tau_s[c];
            if (a > gm->survival)
                gm->survival = a;
        }
        if (gm->survival > 1)
            gm->survival = 1;
        if (gm->diffuse || gm->specular) {
            qmc_status st = make_ward(g, m->rho_d, m->rho_s, m->alpha,
                                      &gm->full);
            if (st != QMC_OK)
                return st;
        }
        if (gm->specular) {
            qmc_status st = make_ward(g, zero, m->rho_s, m->alpha, &gm->lobe);
            if (st != QMC_OK)
                return st;
        }
    }
    return QMC_OK;
}

/* The emission CDF over triangle sides, weighted by the mean RGB power
 * pi L0 |A| of each side. */
static qmc_status init_emitters(qmc_gi *g)
{
    size_t n = 0;
    for (size_t t = 0; t < g->ntris; t++) {
        const qmc__gi_material *m =
            &g->mat[qmc__gi_material_of(g, qmc__gi_element_of(g, (uint32_t)t))];
        if (m->emits)
            n += (size_t)m->sides;
    }
    if (n == 0)
        return QMC_ERR_UNSUPPORTED;
    g->emit = qmc__calloc(&g->alloc, n, sizeof *g->emit);
    g->emit_of_triangle =
        qmc__malloc(&g->alloc, g->ntris * sizeof *g->emit_of_triangle);
    if (!g->emit || !g->emit_of_triangle)
        return QMC_ERR_OUT_OF_MEMORY;
    for (size_t t = 0; t < g->ntris; t++)
        g->emit_of_triangle[t] = UINT32_MAX;
    double total = 0, area = 0, rad[3] = {0, 0, 0};
    size_t k = 0;
    for (size_t t = 0; t < g->ntris; t++) {
        const qmc__gi_material *m =
            &g->mat[qmc__gi_material_of(g, qmc__gi_element_of(g, (uint32_t)t))];
        if (!m->emits)
            continue;
        const float *a = g->xyz + 3 * g->tri[3 * t];
        const float *b = g->xyz + 3 * g->tri[3 * t + 1];
        const float *c = g->xyz + 3 * g->tri[3 * t + 2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double nn[3];
        qmc__cross3(e1, e2, nn);
        double A = 0.5 * sqrt(qmc__dot3(nn, nn));
        g->emit_of_triangle[t] = (uint32_t)k;
        for (int side = 0; side < m->sides; side++) {
            qmc__gi_emitter *e = &g->emit[k++];
            e->triangle = (uint32_t)t;
            e->sign = side ? -1.0f : 1.0f;
            e->area = A;
            memcpy(e->radiance, m->emission, sizeof e->radiance);
            total += QMC__GI_PI * A * qmc__gi_mean3(m->emission);
            e->cdf = total;
            area += A;
            for (int c = 0; c < 3; c++)
                rad[c] += A * m->emission[c];
        }
    }
    g->nemit = n;
    if (!(total > 0))
        return QMC_ERR_UNSUPPORTED;
    double prev = 0;
    for (size_t i = 0; i < n; i++) {
        g->emit[i].cdf /= total;
        g->emit[i].prob = g->emit[i].cdf - prev;
        prev = g->emit[i].cdf;
    }
    g->emit[n - 1].cdf = 1.0;
    for (int c = 0; c < 3; c++)
        rad[c] /= area;
    g->emitter_radiance = sqrt(qmc__dot3(rad, rad));
    return QMC_OK;
}

/* ---- thread pool: a shared counter of work items ---------------------- */
typedef struct pool {
    pthread_mutex_t lock;
    size_t next, count;
    qmc__gi_work_fn fn;
    void *ctx;
} pool;

typedef struct worker_arg {
    pool *p;
    unsigned index;
} worker_arg;

static void *worker_main(void *arg)
{
    worker_arg *w = arg;
    pool *p = w->p;
    for (;;) {
        pthread_mutex_lock(&p->lock);
        size_t item = p->next < p->count ? p->next++ : p->count;
        pthread_mutex_unlock(&p->lock);
        if (item >= p->count)
            break;
        p->fn(p->ctx, w->index, item);
    }
    return NULL;
}

qmc_status qmc__gi_parallel(unsigned threads, size_t count,
                            qmc__gi_work_fn fn, void *ctx)
{
    enum { MAX_THREADS = 256 };
    if (threads > MAX_THREADS)
        threads = MAX_THREADS;
    if (threads <= 1 || count <= 1) {
        for (size_t i = 0; i < count; i++)
            fn(ctx, 0, i);
        return QMC_OK;
    }
    pool p;
    p.next = 0;
    p.count = count;
    p.fn = fn;
    p.ctx = ctx;
    if (pthread_mutex_init(&p.lock, NULL) != 0) {
        for (size_t i = 0; i < count; i++)
            fn(ctx, 0, i);
        return QMC_OK;
    }
    pthread_t tid[MAX_THREADS];
    worker_arg args[MAX_THREADS];
    unsigned started = 0;
    for (unsigned t = 1; t < threads; t++) {
        args[t].p = &p;
        args[t].index = t;
        if (pthread_create(&tid[t], NULL, worker_main, &args[t]) != 0)
            break;
        started = t;
    }
    args[0].p = &p;
    args[0].index = 0;
    worker_main(&args[0]);
    for (unsigned t = 1; t <= started; t++)
        pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&p.lock);
    return QMC_OK;
}

/* ---- create / destroy -------------------------------------------------- */
static unsigned decide_effects(const qmc_scene_info *info,
                               qmc_gi_indirect indirect)
{
    unsigned e = QMC_GI_EMISSION;
    if (info->has_diffuse || info->has_specular)
        e |= QMC_GI_DIRECT;
    if (info->has_diffuse)
        e |= QMC_GI_INDIRECT;
    if (info->has_specular || info->has_transmission)
        e |= QMC_GI_SPECULAR | QMC_GI_PHOTONS;
    if ((info->has_specular || info->has_transmission) && info->has_diffuse)
        e |= QMC_GI_CAUSTICS;
    if (info->has_transmission)
        e |= QMC_GI_TRANSMISSION;
    if ((e & QMC_GI_INDIRECT) && indirect == QMC_GI_INDIRECT_PHOTONS)
        e |= QMC_GI_GATHER | QMC_GI_PHOTONS;
    return e;
}

static unsigned online_cpus(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1u : n > 256 ? 256u : (unsigned)n;
}

qmc_status qmc_gi_create(qmc_gi **out, const qmc_scene *scene,
                         const qmc_gi_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    if (!scene)
        return QMC_ERR_INVALID_ARG;
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    if (qmc__options_copy(&o, sizeof o, opt) != QMC_OK || !options_valid(&o))
        return QMC_ERR_INVALID_ARG;
    if (o.sampler == QMC_SEQ_HAMMERSLEY && o.eps > 0)
        return QMC_ERR_INVALID_ARG; /* a finite set needs a fixed N */
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    if (qmc_scene_get_info(scene, &info) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    if (!info.has_emitters)
        return QMC_ERR_UNSUPPORTED;
    qmc__alloc alloc;
    if (qmc__alloc_init(&alloc, o.allocator) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    qmc_scene *owned = NULL;
    if (o.mesh) {
        qmc_scene_mesh_options mo;
        qmc_scene_mesh_options_default(&mo);
        if (qmc__options_copy(&mo, sizeof mo, o.mesh) != QMC_OK)
            return QMC_ERR_INVALID_ARG;
        if (!mo.allocator)
            mo.allocator = o.allocator; /* the copy is the solver's */
        qmc_status sm = qmc_scene_remesh(scene, &mo, &owned);
        if (sm != QMC_OK)
            return sm;
        scene = owned;
        qmc_scene_get_info(scene, &info);
        o.mesh = NULL; /* read here only */
    }
    qmc_gi *g = qmc__calloc(&alloc, 1, sizeof *g);
    if (!g) {
        qmc_scene_destroy(owned);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    g->alloc = alloc;
    g->opt = o;
    g->scene = scene;
    g->owned_scene = owned;
    g->mesh_max_edge = info.mesh_max_edge;
    g->threads = o.threads ? o.threads : online_cpus();
    size_t nv = 0, ne = 0;
    g->xyz = qmc_scene_vertices(scene, &nv);
    g->tri = qmc_scene_triangles(scene, &g->ntris);
    g->tri_element = qmc_scene_triangle_elements(scene, &ne);
    g->nelements = info.element_count;
    g->effects = decide_effects(&info, o.indirect);
    double dx = (double)info.bounds_max[0] - info.bounds_min[0];
    double dy = (double)info.bounds_max[1] - info.bounds_min[1];
    double dz = (double)info.bounds_max[2] - info.bounds_min[2];
    g->diag = (float)sqrt(dx * dx + dy * dy + dz * dz);

    qmc_status st = QMC_OK;
    size_t ne1 = g->nelements ? g->nelements : 1;
    g->elem_material = qmc__malloc(&g->alloc, ne1 * sizeof *g->elem_material);
    g->elem_area = qmc__malloc(&g->alloc, ne1 * sizeof *g->elem_area);
    if (!g->elem_material || !g->elem_area)
        st = QMC_ERR_OUT_OF_MEMORY;
    for (size_t k = 0; st == QMC_OK && k < g->nelements; k++) {
        const qmc_scene_element *el = qmc_scene_element_get(scene, k);
        g->elem_material[k] = el->material;
        g->elem_area[k] = el->area;
    }
    if (st == QMC_OK)
        st = init_materials(g, &info);
    if (st == QMC_OK)
        st = init_emitters(g);
    if (st == QMC_OK) {
        qmc_bsp_options bo;
        qmc_bsp_options_default(&bo);
        bo.allocator = o.allocator;
        st = qmc_bsp_create(&g->bsp, g->xyz, nv, g->tri, g->ntris, &bo);
    }
    if (st == QMC_OK)
        st = qmc__gi_cover_build(g);
    if (st == QMC_OK) {
        g->dims = 5 + 3 * o.max_depth;
        qmc_seq_options so;
        qmc_seq_options_default(&so);
        so.scramble = o.scramble;
        so.seed = o.seed;
        so.point_count = o.max_paths;
        so.allocator = o.allocator;
        st = qmc_seq_create(&g->seq, o.sampler, g->dims, &so);
    }
    if (st == QMC_OK) {
        size_t n = g->nelements ? g->nelements : 1;
        g->L = qmc__calloc(&g->alloc, 6 * n, sizeof *g->L);
        g->prev = qmc__calloc(&g->alloc, 6 * n, sizeof *g->prev);
        if (!g->L || !g->prev)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    if (st == QMC_OK && o.lamps == QMC_GI_LAMPS_GUIDED && g->nemit > 1 &&
        g->nelements) {
        size_t n = (size_t)QMC__GI_LAMPS * g->nelements;
        g->lamp_entry = qmc__malloc(&g->alloc, n * sizeof *g->lamp_entry);
        g->lamp_power = qmc__malloc(&g->alloc, n * sizeof *g->lamp_power);
        g->lamp_hits =
            qmc__malloc(&g->alloc, g->nelements * sizeof *g->lamp_hits);
        if (!g->lamp_entry || !g->lamp_power || !g->lamp_hits)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    if (st == QMC_OK)
        st = qmc__gi_sums_create(g);
    if (st != QMC_OK) {
        qmc_gi_destroy(g);
        return st;
    }
    *out = g;
    return QMC_OK;
}

void qmc_gi_destroy(qmc_gi *g)
{
    if (!g)
        return;
    qmc__alloc a = g->alloc;
    for (size_t i = 0; g->mat && i < g->nmaterials; i++) {
        qmc_ward_destroy(g->mat[i].full);
        qmc_ward_destroy(g->mat[i].lobe);
    }
    qmc__free(&a, g->mat);
    qmc__free(&a, g->emit);
    qmc__free(&a, g->emit_of_triangle);
    qmc_bsp_destroy(g->bsp);
    qmc_seq_destroy(g->seq);
    qmc_seq_destroy(g->pixel_seq);
    qmc_seq_destroy(g->path_seq);
    qmc__free(&a, g->elem_material);
    qmc__free(&a, g->elem_area);
    qmc__free(&a, g->side_area);
    qmc__free(&a, g->side_open);
    qmc__free(&a, g->tri_cover);
    qmc__free(&a, g->lamp_entry);
    qmc__free(&a, g->lamp_power);
    qmc__free(&a, g->lamp_hits);
    qmc__gi_sums_free(g);
    qmc__gi_local_free(g);
    qmc__free(&a, g->L);
    qmc__free(&a, g->prev);
    qmc__free(&a, g->delta);
    qmc_photonmap_destroy(g->photons);
    qmc_photonmap_destroy(g->caustics);
    qmc__gi_trace_cache_free(g);
    qmc__gi_passes_free(g); /* a render by passes left open */
    qmc__gi_coarse_free(g);
    qmc_scene_destroy(g->owned_scene);
    qmc__free(&a, g);
}

const qmc_scene *qmc_gi_scene(const qmc_gi *g) { return g ? g->scene : NULL; }

unsigned qmc_gi_effects(const qmc_gi *g) { return g ? g->effects : 0; }

qmc_status qmc_gi_element_radiance(const qmc_gi *g, size_t k, double rgb[3])
{
    if (!g || !rgb)
        return QMC_ERR_INVALID_ARG;
    if (k >= g->nelements)
        return QMC_ERR_RANGE;
    if (!g->simulated)
        return QMC_ERR_STATE;
    const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, (uint32_t)k)];
    for (int c = 0; c < 3; c++)
        rgb[c] = m->emission[c] + g->L[qmc__gi_side_index((uint32_t)k, 0) + c];
    return QMC_OK;
}

qmc_status qmc_gi_element_side_radiance(const qmc_gi *g, size_t k, int side,
                                        double rgb[3])
{
    if (!g || !rgb || (side != 0 && side != 1))
        return QMC_ERR_INVALID_ARG;
    if (k >= g->nelements)
        return QMC_ERR_RANGE;
    if (!g->simulated)
        return QMC_ERR_STATE;
    const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, (uint32_t)k)];
    int emits = side == 0 || m->sides == 2;
    for (int c = 0; c < 3; c++)
        rgb[c] = (emits ? m->emission[c] : 0.0) +
                 g->L[qmc__gi_side_index((uint32_t)k, side) + c];
    return QMC_OK;
}

qmc_status qmc_gi_render_stats_get(const qmc_gi *g, qmc_gi_render_stats *st)
{
    if (!g || !st || st->struct_size < sizeof(size_t))
        return QMC_ERR_INVALID_ARG;
    size_t n = st->struct_size < sizeof *st ? st->struct_size : sizeof *st;
    qmc_gi_render_stats s = g->rstats;
    s.struct_size = st->struct_size;
    memcpy(st, &s, n);
    return QMC_OK;
}
