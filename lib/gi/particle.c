/*
 * The particle pass: light paths from the emitters, L_Ak, photons, and
 * Keller's adaptive termination.
 *
 * Paths are traced in blocks of BLOCK consecutive indices; a block's hits
 * go to its own record buffer, and the buffers are replayed in block order
 * on the calling thread. The sums therefore happen in path order whatever
 * the number of threads, and the result is bit-identical.
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

enum { BLOCK = 256 };

typedef struct block_buf {
    qmc__gi_record *rec;
    size_t count, cap;
    uint64_t rays;
    int failed;
} block_buf;

typedef struct pass_ctx {
    qmc_gi *g;
    uint64_t first;   /* first path of this step  */
    uint64_t count;   /* paths in this step       */
    block_buf *blocks;
    double *u;        /* dims doubles per worker  */
} pass_ctx;

static int push_record(qmc_gi *g, block_buf *b, const qmc__gi_record *r)
{
    if (b->count == b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 1024;
        qmc__gi_record *p = qmc__malloc(&g->alloc, cap * sizeof *p);
        if (!p)
            return 0;
        if (b->count)
            memcpy(p, b->rec, b->count * sizeof *p);
        qmc__free(&g->alloc, b->rec);
        b->rec = p;
        b->cap = cap;
    }
    b->rec[b->count++] = *r;
    return 1;
}

/* QMC_GI_SCATTER_COSINE: wi (local frame) cosine-distributed from
 * (u0, u1) as the emission, sin^2 theta = u0, phi = 2 pi u1; the power
 * takes the weight f cos / pdf = pi f(wi, wo). Returns 0 when the path
 * ends (no energy carried). */
static int cosine_scatter(const qmc__gi_material *m, const double wo[3],
                          double u0, double u1, double wi[3],
                          double power[3], int *after_specular)
{
    double sn = sqrt(u0), phi = 2.0 * QMC__GI_PI * u1;
    wi[0] = sn * cos(phi);
    wi[1] = sn * sin(phi);
    wi[2] = sqrt(1.0 - u0 > 0 ? 1.0 - u0 : 0.0);
    if (!(wi[2] > 0))
        return 0;
    double f[3], fg[3] = {0, 0, 0};
    qmc_ward_eval(m->full, wi, wo, f);
    if (m->lobe)
        qmc_ward_eval(m->lobe, wi, wo, fg);
    double all = 0, glossy = 0;
    int finite = 1;
    for (int c = 0; c < 3; c++) {
        power[c] *= QMC__GI_PI * f[c];
        all += f[c];
        glossy += fg[c];
        /* pi f is unbounded near a sharp lobe at grazing angles, and its
         * products can leave the float range of the photons: such a path
         * ends (the energy it would carry is lost) */
        finite &= power[c] < 0x1p100;
    }
    *after_specular = glossy > all - glossy;
    return all > 0 && finite;
}

/* Coordinates have.. need-1 of point i into u, fetched as the path needs
 * them: a path of h hits reads 5 + 3h of its (5 + 3M) coordinates. */
static int fetch(const qmc_gi *g, uint64_t i, double *u, unsigned *have,
                 unsigned need)
{
    if (need <= *have)
        return 1;
    if (qmc_seq_point_range(g->seq, i, *have, need - *have, u + *have) !=
        QMC_OK)
        return 0;
    *have = need;
    return 1;
}

/* Trace path i; u holds room for its coordinates. */
static void trace_path(qmc_gi *g, block_buf *b, uint64_t i, double *u)
{
    unsigned have = 0;
    if (!fetch(g, i, u, &have, 8)) {
        b->failed = 1;
        return;
    }
    double p[3], n[3], dir[3];
    const qmc__gi_emitter *e = qmc__gi_sample_emitter(g, u, p, n);
    double power[3];
    for (int c = 0; c < 3; c++)
        power[c] = QMC__GI_PI * e->area * e->radiance[c] / e->prob;
    qmc__gi_cosine_dir(n, u[3], u[4], dir);
    const int fixed = g->opt.termination == QMC_GI_FIXED_DEPTH;
    const int photons = (g->effects & QMC_GI_PHOTONS) != 0;
    int after_specular = 0;
    for (unsigned j = 0; j < g->opt.max_depth; j++) {
        if (!fetch(g, i, u, &have, 8 + 3 * j)) {
            b->failed = 1;
            return;
        }
        qmc_hit h;
        b->rays++;
        if (!qmc__gi_cast(g, p, n, dir, INFINITY, &h))
            return;
        uint32_t k = qmc__gi_element_of(g, h.prim);
        const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, k)];
        double ng[3] = {h.ng[0], h.ng[1], h.ng[2]};
        int front = qmc__dot3(ng, dir) < 0;
        if (!front && m->sides == 1)
            return; /* the back of a one-sided surface absorbs */
        if (!front)
            for (int c = 0; c < 3; c++)
                ng[c] = -ng[c];
        qmc__gi_hit_point(g, &h, p);
        memcpy(n, ng, sizeof n);

        qmc__gi_record r;
        r.element = k;
        r.flags = front ? 0 : QMC__GI_BACK_SIDE;
        if (photons) {
            r.flags |= QMC__GI_STORE_PHOTON;
            if (after_specular && m->diffuse)
                r.flags |= QMC_PHOTON_CAUSTIC;
        }
        for (int c = 0; c < 3; c++) {
            r.pos[c] = (float)p[c];
            r.dir[c] = (float)dir[c];
            r.power[c] = power[c];
        }
        if ((m->diffuse || photons) && !push_record(g, b, &r)) {
            b->failed = 1;
            return;
        }
        if ((!m->full && !m->transmits) || j + 1 == g->opt.max_depth)
            return;

        /* Russian roulette and the lobe choice share one coordinate. */
        double v = u[7 + 3 * j];
        if (!fixed) {
            double q = m->survival;
            if (!(v < q))
                return;
            v /= q;
            for (int c = 0; c < 3; c++)
                power[c] /= q;
        }
        if (v >= 1.0)
            v = 0x1.fffffffffffffp-1;
        if (m->transmits) {
            /* reflection or transmission, by the same coordinate again */
            if (v >= m->p_reflect) {
                double t = (v - m->p_reflect) / (1.0 - m->p_reflect);
                double pt = 1.0 - m->p_reflect;
                if (t < m->p_straight) { /* straight through: a thin pane */
                    for (int c = 0; c < 3; c++)
                        power[c] *= m->tau_s[c] / (pt * m->p_straight);
                    after_specular = 1;
                } else { /* diffusely, to the other side */
                    double back_n[3] = {-n[0], -n[1], -n[2]};
                    for (int c = 0; c < 3; c++)
                        power[c] *= m->tau_d[c] / (pt * (1.0 - m->p_straight));
                    qmc__gi_cosine_dir(back_n, u[5 + 3 * j], u[6 + 3 * j], dir);
                    after_specular = 0;
                }
                continue;
            }
            v /= m->p_reflect;
            for (int c = 0; c < 3; c++)
                power[c] /= m->p_reflect;
            if (!m->full)
                return;
        }
        qmc_ward_frame f;
        qmc_ward_frame_from_normal(&f, n);
        double wo[3], back[3] = {-dir[0], -dir[1], -dir[2]};
        qmc_ward_frame_to_local(&f, back, wo);
        double wi[3];
        if (g->opt.scatter == QMC_GI_SCATTER_COSINE) {
            if (!cosine_scatter(m, wo, u[5 + 3 * j], u[6 + 3 * j], wi, power,
                                &after_specular))
                return;
        } else {
            double us[3] = {u[5 + 3 * j], u[6 + 3 * j], v};
            qmc_ward_sample_result s;
            if (qmc_ward_sample(m->full, wo, us, &s) != QMC_OK || s.rejected)
                return;
            for (int c = 0; c < 3; c++)
                power[c] *= s.weight[c];
            after_specular = s.lobe == QMC_WARD_LOBE_GLOSSY ||
                             s.lobe == QMC_WARD_LOBE_MIRROR;
            memcpy(wi, s.wi, sizeof wi);
        }
        qmc_ward_frame_to_world(&f, wi, dir);
        if (!qmc__normalize3(dir))
            return;
    }
}

static void trace_block(void *arg, unsigned worker, size_t item)
{
    pass_ctx *ctx = arg;
    qmc_gi *g = ctx->g;
    block_buf *b = &ctx->blocks[item];
    double *u = ctx->u + (size_t)worker * g->dims;
    b->count = 0;
    b->rays = 0;
    b->failed = 0;
    uint64_t first = ctx->first + (uint64_t)item * BLOCK;
    uint64_t last = first + BLOCK;
    if (last > ctx->first + ctx->count)
        last = ctx->first + ctx->count;
    for (uint64_t i = first; i < last && !b->failed; i++) {
        trace_path(g, b, i, u);
    }
}

/* Photons go straight into the map with the power of their path; the
 * renderer divides its estimates by the number of paths (the estimates
 * are linear in the power), so no second copy of the photons is made. */
static qmc_status store_photon(qmc_gi *g, const qmc__gi_record *r)
{
    qmc_photon ph;
    memcpy(ph.pos, r->pos, sizeof ph.pos);
    memcpy(ph.dir, r->dir, sizeof ph.dir);
    for (int c = 0; c < 3; c++)
        ph.power[c] = (float)r->power[c];
    ph.flags = r->flags & QMC_PHOTON_CAUSTIC;
    return qmc_photonmap_store_photon(g->photons, &ph);
}

/* The map of this pass, created at the first step's replay: that step's
 * photon count, times the number of steps the budget allows, is reserved
 * up front (address space: pages are only touched as photons arrive), so
 * that the map does not grow by copies. A reservation the allocator
 * refuses falls back to a small one. */
static qmc_status open_photon_map(qmc_gi *g, const pass_ctx *ctx,
                                  size_t nblocks)
{
    uint64_t first = 0;
    for (size_t bi = 0; bi < nblocks; bi++)
        for (size_t i = 0; i < ctx->blocks[bi].count; i++)
            first += (ctx->blocks[bi].rec[i].flags & QMC__GI_STORE_PHOTON) != 0;
    uint64_t steps = (g->opt.max_paths + g->opt.dn - 1) / g->opt.dn;
    uint64_t want = first * steps + first / 8 + 64;
    if (first != 0 && want / first < steps)
        want = UINT64_MAX; /* overflow */
    const uint64_t cap_max = UINT64_C(1) << 27;
    qmc_photonmap_options po;
    qmc_photonmap_options_default(&po);
    po.allocator = g->opt.allocator;
    po.initial_capacity = (size_t)(want < cap_max ? want : cap_max);
    qmc_status st = qmc_photonmap_create(&g->photons, &po);
    if (st == QMC_ERR_OUT_OF_MEMORY && po.initial_capacity > 2 * first) {
        po.initial_capacity = (size_t)(2 * first);
        st = qmc_photonmap_create(&g->photons, &po);
    }
    return st;
}

/* Replay the records of the blocks in order: deposits and photons. */
static qmc_status replay(qmc_gi *g, pass_ctx *ctx, size_t nblocks)
{
    if ((g->effects & QMC_GI_PHOTONS) && !g->photons) {
        qmc_status st = open_photon_map(g, ctx, nblocks);
        if (st != QMC_OK)
            return st;
    }
    for (size_t bi = 0; bi < nblocks; bi++) {
        block_buf *b = &ctx->blocks[bi];
        if (b->failed)
            return QMC_ERR_OUT_OF_MEMORY;
        g->report.rays += b->rays;
        for (size_t i = 0; i < b->count; i++) {
            const qmc__gi_record *r = &b->rec[i];
            const qmc__gi_material *m =
                &g->mat[qmc__gi_material_of(g, r->element)];
            if (m->diffuse) {
                double w = 1.0 / (QMC__GI_PI *
                                  qmc__gi_element_area(g, r->element));
                double *s = g->sum +
                            qmc__gi_side_index(r->element,
                                               (r->flags & QMC__GI_BACK_SIDE) != 0);
                for (int c = 0; c < 3; c++)
                    s[c] += m->rho_d[c] * r->power[c] * w;
                g->report.hits++;
            }
            if (r->flags & QMC__GI_STORE_PHOTON) {
                qmc_status st = store_photon(g, r);
                if (st != QMC_OK)
                    return st;
                g->report.photons++;
                if (r->flags & QMC_PHOTON_CAUSTIC)
                    g->report.caustic_photons++;
            }
        }
    }
    return QMC_OK;
}

/* Keller's Delta between the estimate at the last step (prev) and now. */
static double delta_of(qmc_gi *g)
{
    double num = 0, den = 0;
    for (size_t k = 0; k < g->nelements; k++) {
        double A = qmc__gi_element_area(g, (uint32_t)k);
        int sides = g->mat[qmc__gi_material_of(g, (uint32_t)k)].sides;
        for (int side = 0; side < sides; side++) {
            size_t at = qmc__gi_side_index((uint32_t)k, side);
            double d2 = 0;
            for (int c = 0; c < 3; c++) {
                double d = g->L[at + c] - g->prev[at + c];
                d2 += d * d;
            }
            num += d2 * A;
            den += A;
        }
    }
    return den > 0 ? sqrt(num / den) / g->emitter_radiance : 0.0;
}

static qmc_status push_delta(qmc_gi *g, double d)
{
    if (g->ndelta == g->cap_delta) {
        size_t cap = g->cap_delta ? 2 * g->cap_delta : 64;
        double *p = qmc__malloc(&g->alloc, cap * sizeof *p);
        if (!p)
            return QMC_ERR_OUT_OF_MEMORY;
        if (g->ndelta)
            memcpy(p, g->delta, g->ndelta * sizeof *p);
        qmc__free(&g->alloc, g->delta);
        g->delta = p;
        g->cap_delta = cap;
    }
    g->delta[g->ndelta++] = d;
    return QMC_OK;
}

static void update_estimate(qmc_gi *g)
{
    size_t n = 6 * g->nelements;
    memcpy(g->prev, g->L, n * sizeof *g->L);
    for (size_t i = 0; i < n; i++)
        g->L[i] = g->sum[i] / (double)g->paths;
}

static qmc_status build_photon_map(qmc_gi *g)
{
    return g->photons ? qmc_photonmap_balance(g->photons) : QMC_OK;
}

static void reset(qmc_gi *g)
{
    size_t n = 6 * g->nelements;
    memset(g->sum, 0, n * sizeof *g->sum);
    memset(g->L, 0, n * sizeof *g->L);
    memset(g->prev, 0, n * sizeof *g->prev);
    g->paths = 0;
    g->ndelta = 0;
    qmc_photonmap_destroy(g->photons);
    g->photons = NULL;
    g->simulated = 0;
    memset(&g->report, 0, sizeof g->report);
    g->report.struct_size = sizeof g->report;
    g->report.effects = g->effects;
    g->report.emitter_radiance = g->emitter_radiance;
    g->report.elements = g->nelements;
    g->report.element_max_edge = g->mesh_max_edge;
}

static void fill_report(const qmc_gi *g, qmc_gi_report *rep)
{
    if (!rep || rep->struct_size < sizeof(size_t))
        return;
    size_t n = rep->struct_size < sizeof *rep ? rep->struct_size : sizeof *rep;
    qmc_gi_report r = g->report;
    r.struct_size = rep->struct_size;
    r.paths = g->paths;
    r.delta = g->delta;
    r.delta_count = g->ndelta;
    memcpy(rep, &r, n);
}

qmc_status qmc_gi_simulate(qmc_gi *g, qmc_gi_report *rep)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    reset(g);
    const qmc_gi_options *o = &g->opt;
    uint64_t step = o->dn;
    size_t nblocks_max = (size_t)((step + BLOCK - 1) / BLOCK);
    pass_ctx ctx;
    ctx.g = g;
    ctx.blocks = qmc__calloc(&g->alloc, nblocks_max, sizeof *ctx.blocks);
    ctx.u = qmc__calloc(&g->alloc, (size_t)g->threads * g->dims,
                        sizeof *ctx.u);
    qmc_status st = ctx.blocks && ctx.u ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
    unsigned below = 0;
    double t_paths = 0, t_reduce = 0;
    while (st == QMC_OK && g->paths < o->max_paths) {
        ctx.first = g->paths;
        ctx.count = o->max_paths - g->paths < step ? o->max_paths - g->paths
                                                   : step;
        size_t nb = (size_t)((ctx.count + BLOCK - 1) / BLOCK);
        double t0 = qmc__gi_now();
        qmc__gi_parallel(g->threads, nb, trace_block, &ctx);
        double t1 = qmc__gi_now();
        st = replay(g, &ctx, nb);
        g->paths += ctx.count;
        update_estimate(g);
        t_paths += t1 - t0;
        t_reduce += qmc__gi_now() - t1;
        if (st != QMC_OK)
            break;
        if (g->paths > ctx.count) { /* a Delta needs two estimates */
            double d = delta_of(g);
            st = push_delta(g, d);
            if (o->eps > 0 && d < o->eps) {
                if (++below >= o->T) {
                    g->report.converged = 1;
                    break;
                }
            } else {
                below = 0;
            }
        }
        if (o->progress &&
            o->progress(o->progress_user, 0, g->paths, o->max_paths)) {
            st = QMC_ERR_STATE;
            break;
        }
    }
    for (size_t i = 0; ctx.blocks && i < nblocks_max; i++)
        qmc__free(&g->alloc, ctx.blocks[i].rec);
    qmc__free(&g->alloc, ctx.blocks);
    qmc__free(&g->alloc, ctx.u);
    g->report.seconds_paths = t_paths;
    g->report.seconds_reduce = t_reduce;
    if (g->paths > 0 && (st == QMC_OK || st == QMC_ERR_STATE)) {
        double t0 = qmc__gi_now();
        qmc_status sb = build_photon_map(g);
        g->report.seconds_balance = qmc__gi_now() - t0;
        if (sb != QMC_OK)
            st = sb;
        else
            g->simulated = 1;
    }
    fill_report(g, rep);
    return st;
}

qmc_status qmc_gi_estimate_get(const qmc_gi *g, double *rgb, size_t count)
{
    if (!g || !rgb || count != g->nelements)
        return QMC_ERR_INVALID_ARG;
    if (g->paths == 0)
        return QMC_ERR_STATE;
    for (size_t k = 0; k < count; k++) {
        const qmc__gi_material *m =
            &g->mat[qmc__gi_material_of(g, (uint32_t)k)];
        for (int c = 0; c < 3; c++)
            rgb[3 * k + c] =
                m->emission[c] + g->L[qmc__gi_side_index((uint32_t)k, 0) + c];
    }
    return QMC_OK;
}
