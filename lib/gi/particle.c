/*
 * The particle pass: light paths from the emitters, L_Ak, photons, and
 * Keller's adaptive termination.
 *
 * Paths are traced in blocks of BLOCK consecutive indices on the solver's
 * threads. Each thread adds the hits of its paths to its own exact sums
 * (sums.c: integers, so the total is the same in any order) and lamp
 * sets; a block's photons go to its own buffer, and the buffers go to the
 * photon map in block order on the calling thread, so the map is in path
 * order. The result is bit-identical for any number of threads, and for
 * any split of the paths over processes (qmc_gi_trace_sums).
 *
 * SPDX-License-Identifier: MIT
 */
#include "gi/gi_internal.h"

enum { BLOCK = 256 };

typedef struct block_buf {
    qmc__gi_record *rec;
    size_t count, cap;
    uint64_t rays, hits;
    int failed;
} block_buf;

typedef struct pass_ctx {
    qmc_gi *g;
    uint64_t first;   /* first path of this step  */
    uint64_t count;   /* paths in this step       */
    block_buf *blocks;
    size_t nblocks;   /* allocated                */
    double *u;        /* dims doubles per worker  */
    int sums;         /* 1: hits into the workers' sums, photons alone
                         into the blocks; 0: every hit into the blocks
                         (qmc_gi_trace) */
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

/* A lamp's key: its emitting element, twice, plus the side. */
static uint32_t lamp_key(const qmc_gi *g, const qmc__gi_emitter *e)
{
    return 2 * qmc__gi_element_of(g, e->triangle) + (e->sign < 0);
}

/* A hit of power p on a side of a diffuse element into the sums. */
static void add_hit(const qmc_gi *g, qmc__gi_fixed *sum, uint64_t *reached,
                    uint32_t element, int back, const double p[3])
{
    size_t slot = (size_t)g->slot[element] + (back != 0);
    reached[slot / 64] |= UINT64_C(1) << (slot % 64);
    qmc__gi_fixed *at = sum + 3 * slot;
    for (int c = 0; c < 3; c++) {
        qmc__gi_fixed f = qmc__gi_fixed_of(p[c], g->sum_scale);
        qmc__gi_fixed_add(&at[c], &f);
    }
}

/* Counter `which` of sums (after the 3 sums per slot). */
static qmc__gi_fixed *counter(const qmc_gi *g, qmc__gi_fixed *sums, int which)
{
    return sums + (g->nsums - QMC__GI_COUNTERS) + which;
}

static void counter_add(const qmc_gi *g, qmc__gi_fixed *sums, int which,
                        uint64_t n)
{
    qmc__gi_fixed f = {n, 0};
    qmc__gi_fixed_add(counter(g, sums, which), &f);
}

/* Where a worker's hits go: its block, and in sums mode its sums and
 * lamp sets. */
typedef struct sink {
    block_buf *b;
    qmc__gi_fixed *sum;
    uint64_t *reached;
    qmc__gi_lamp_set *lamps;
    int sums;
} sink;

/* A recorded hit: into the block (every one for qmc_gi_trace, the
 * photons alone in sums mode), the sums and the lamps. */
static int take_hit(const qmc_gi *g, sink *o, const qmc__gi_record *r,
                    const qmc__gi_material *m)
{
    if (!o->sums)
        return push_record((qmc_gi *)g, o->b, r);
    if (m->diffuse && !(r->flags & QMC__GI_COVERED)) {
        add_hit(g, o->sum, o->reached, r->element,
                (r->flags & QMC__GI_BACK_SIDE) != 0, r->power);
        o->b->hits++;
    }
    if (o->lamps && r->emitter != UINT32_MAX)
        qmc__gi_lamp_set_note(&o->lamps[r->element],
                              lamp_key(g, &g->emit[r->emitter]));
    if (r->flags & QMC__GI_STORE_PHOTON)
        return push_record((qmc_gi *)g, o->b, r);
    return 1;
}

/* Trace path i; u holds room for its coordinates. */
static void trace_path(qmc_gi *g, sink *o, uint64_t i, double *u)
{
    block_buf *b = o->b;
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
        r.emitter = j == 0 ? (uint32_t)(e - g->emit) : UINT32_MAX;
        r.reserved = 0;
        r.flags = front ? 0 : QMC__GI_BACK_SIDE;
        if (qmc__gi_hit_covered(g, &h, !front))
            r.flags |= QMC__GI_COVERED;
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
        if ((m->diffuse || photons) && !take_hit(g, o, &r, m)) {
            b->failed = 1;
            return;
        }
        if ((!m->full && !m->transmits) || j + 1 == g->opt.max_depth)
            return;

        /* Russian roulette and the lobe choice share one coordinate. */
        double v = u[7 + 3 * j];
        int how = qmc__gi_choose_scatter(m, !fixed, &v, power);
        if (how == QMC__GI_ABSORBED)
            return;
        if (how == QMC__GI_STRAIGHT)
            continue; /* a pane changes nothing of where the light came
                       * from: straight through it, the light of a lamp
                       * is still direct (the shadow rays pass panes), and
                       * that of a diffuse surface still indirect */
        if (how == QMC__GI_DIFFUSE_THROUGH) {
            double back_n[3] = {-n[0], -n[1], -n[2]};
            qmc__gi_cosine_dir(back_n, u[5 + 3 * j], u[6 + 3 * j], dir);
            after_specular = 0;
            continue;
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
    b->hits = 0;
    b->failed = 0;
    unsigned w = worker < g->nworkers ? worker : 0;
    sink o = {b, qmc__gi_worker_sums(g, w), qmc__gi_worker_reached(g, w),
              qmc__gi_worker_lamps(g, w), ctx->sums};
    if (ctx->sums)
        g->wused[w] = 3; /* its own worker's flag: no race */
    uint64_t first = ctx->first + (uint64_t)item * BLOCK;
    uint64_t last = first + BLOCK;
    if (last > ctx->first + ctx->count)
        last = ctx->first + ctx->count;
    for (uint64_t i = first; i < last && !b->failed; i++) {
        trace_path(g, &o, i, u);
    }
}

/* Photons go straight into the map with the power of their path; the
 * renderer divides its estimates by the number of paths (the estimates
 * are linear in the power), so no second copy of the photons is made. */
static void photon_of(const qmc__gi_record *r, qmc_photon *ph)
{
    memcpy(ph->pos, r->pos, sizeof ph->pos);
    memcpy(ph->dir, r->dir, sizeof ph->dir);
    for (int c = 0; c < 3; c++)
        ph->power[c] = (float)r->power[c];
    ph->flags = r->flags & QMC_PHOTON_CAUSTIC;
}

qmc_status qmc__gi_store_photon(qmc_gi *g, const qmc_photon *ph)
{
    qmc_status st = qmc_photonmap_store_photon(g->photons, ph);
    if (st == QMC_OK && g->caustics && (ph->flags & QMC_PHOTON_CAUSTIC))
        st = qmc_photonmap_store_photon(g->caustics, ph);
    return st;
}

static qmc_status store_photon(qmc_gi *g, const qmc__gi_record *r)
{
    qmc_photon ph;
    photon_of(r, &ph);
    return qmc__gi_store_photon(g, &ph);
}

/* A map reserving room for `n` photons of the first `paths` paths scaled
 * to the path budget (address space: pages are only touched as photons
 * arrive), so that it does not grow by copies. A reservation the
 * allocator refuses falls back to a small one. The capacity changes
 * nothing but memory. */
static qmc_status reserved_map(const qmc_gi *g, uint64_t n, uint64_t paths,
                               qmc_photonmap **out)
{
    uint64_t parts = paths ? (g->opt.max_paths + paths - 1) / paths : 1;
    uint64_t want = n * parts + n / 8 + 64;
    if (n != 0 && want / n < parts)
        want = UINT64_MAX; /* overflow */
    const uint64_t cap_max = UINT64_C(1) << 22; /* beyond, the map grows */
    qmc_photonmap_options po;
    qmc_photonmap_options_default(&po);
    po.allocator = g->opt.allocator;
    po.initial_capacity = (size_t)(want < cap_max ? want : cap_max);
    qmc_status st = qmc_photonmap_create(out, &po);
    if (st == QMC_ERR_OUT_OF_MEMORY && po.initial_capacity > 2 * n) {
        po.initial_capacity = (size_t)(2 * n);
        st = qmc_photonmap_create(out, &po);
    }
    return st;
}

/* The photons and the caustic ones among records: the counts the maps of
 * the pass reserve for, at its first replay. */
static void count_photons(const qmc__gi_record *rec, size_t n,
                          uint64_t *photons, uint64_t *caustic)
{
    for (size_t i = 0; i < n; i++)
        if (rec[i].flags & QMC__GI_STORE_PHOTON) {
            (*photons)++;
            *caustic += (rec[i].flags & QMC_PHOTON_CAUSTIC) != 0;
        }
}

/* The maps of this pass: all photons, and the caustic ones apart when the
 * scene has caustics. */
static qmc_status create_photon_maps(qmc_gi *g, uint64_t photons,
                                     uint64_t caustic, uint64_t paths)
{
    qmc_status st = reserved_map(g, photons, paths, &g->photons);
    if (st == QMC_OK && (g->effects & QMC_GI_CAUSTICS))
        st = reserved_map(g, caustic, paths, &g->caustics);
    return st;
}

qmc_status qmc__gi_photon_maps(qmc_gi *g, uint64_t photons, uint64_t caustic)
{
    qmc_photonmap_options po;
    qmc_photonmap_options_default(&po);
    po.allocator = g->opt.allocator;
    if (photons > qmc_photonmap_max_count())
        return QMC_ERR_RANGE;
    po.initial_capacity = (size_t)photons;
    qmc_status st = qmc_photonmap_create(&g->photons, &po);
    if (st == QMC_OK && (g->effects & QMC_GI_CAUSTICS)) {
        po.initial_capacity = (size_t)caustic;
        st = qmc_photonmap_create(&g->caustics, &po);
    }
    return st;
}

/* One hit of a replayed buffer into the step's sums and the pass's lamp
 * sets, and into the photon map. */
static qmc_status replay_record(qmc_gi *g, const qmc__gi_record *r)
{
    if (g->lamps && r->emitter != UINT32_MAX)
        qmc__gi_lamp_set_note(&g->lamps[r->element],
                              lamp_key(g, &g->emit[r->emitter]));
    const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, r->element)];
    if (m->diffuse && !(r->flags & QMC__GI_COVERED)) {
        add_hit(g, g->step, g->reached, r->element,
                (r->flags & QMC__GI_BACK_SIDE) != 0, r->power);
        counter_add(g, g->step, QMC__GI_C_HITS, 1);
    }
    if (r->flags & QMC__GI_STORE_PHOTON) {
        qmc_status st = store_photon(g, r);
        if (st != QMC_OK)
            return st;
        counter_add(g, g->step, QMC__GI_C_PHOTONS, 1);
        if (r->flags & QMC_PHOTON_CAUSTIC)
            counter_add(g, g->step, QMC__GI_C_CAUSTIC, 1);
    }
    return QMC_OK;
}

/* After a trace in sums mode: the workers' sums into the step's, the
 * blocks' counts into its counters. */
static qmc_status gather_blocks(qmc_gi *g, pass_ctx *ctx, size_t nblocks)
{
    for (size_t bi = 0; bi < nblocks; bi++)
        if (ctx->blocks[bi].failed)
            return QMC_ERR_OUT_OF_MEMORY;
    qmc__gi_sums_gather_workers(g);
    uint64_t rays = 0, hits = 0, photons = 0, caustic = 0;
    for (size_t bi = 0; bi < nblocks; bi++) {
        rays += ctx->blocks[bi].rays;
        hits += ctx->blocks[bi].hits;
        count_photons(ctx->blocks[bi].rec, ctx->blocks[bi].count, &photons,
                      &caustic);
    }
    counter_add(g, g->step, QMC__GI_C_PATHS, ctx->count);
    counter_add(g, g->step, QMC__GI_C_RAYS, rays);
    counter_add(g, g->step, QMC__GI_C_HITS, hits);
    counter_add(g, g->step, QMC__GI_C_PHOTONS, photons);
    counter_add(g, g->step, QMC__GI_C_CAUSTIC, caustic);
    return QMC_OK;
}

/* qmc_gi_simulate's step: the blocks' photons into the map, in order. */
static qmc_status store_blocks(qmc_gi *g, pass_ctx *ctx, size_t nblocks)
{
    if (!(g->effects & QMC_GI_PHOTONS))
        return QMC_OK;
    if (!g->photons) {
        uint64_t n = 0, c = 0;
        for (size_t bi = 0; bi < nblocks; bi++)
            count_photons(ctx->blocks[bi].rec, ctx->blocks[bi].count, &n, &c);
        qmc_status st = create_photon_maps(g, n, c, ctx->count);
        if (st != QMC_OK)
            return st;
    }
    for (size_t bi = 0; bi < nblocks; bi++) {
        block_buf *b = &ctx->blocks[bi];
        for (size_t i = 0; i < b->count; i++) {
            qmc_status st = store_photon(g, &b->rec[i]);
            if (st != QMC_OK)
                return st;
        }
    }
    return QMC_OK;
}

/* qmc_gi_trace_sums's step: the blocks' photons into this process's
 * own photons, as one segment of paths. */
static qmc_status keep_blocks(qmc_gi *g, pass_ctx *ctx, size_t nblocks)
{
    uint64_t n = 0, c = 0;
    for (size_t bi = 0; bi < nblocks; bi++)
        count_photons(ctx->blocks[bi].rec, ctx->blocks[bi].count, &n, &c);
    if (!(g->effects & QMC_GI_PHOTONS))
        return QMC_OK;
    qmc_photon *out = NULL;
    qmc_status st = qmc__gi_local_segment(g, ctx->first, ctx->count, n, &out);
    for (size_t bi = 0; st == QMC_OK && bi < nblocks; bi++) {
        block_buf *b = &ctx->blocks[bi];
        for (size_t i = 0; i < b->count; i++)
            photon_of(&b->rec[i], out++);
    }
    return st;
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

/* L_Ak from the pass's sums: rho_d / (pi |A_k|) times the power over N. */
static void update_estimate(qmc_gi *g)
{
    size_t n = 6 * g->nelements;
    memcpy(g->prev, g->L, n * sizeof *g->L);
    for (size_t k = 0; k < g->nelements; k++) {
        if (g->slot[k] == UINT32_MAX)
            continue; /* not diffuse: L stays 0 */
        const qmc__gi_material *m =
            &g->mat[qmc__gi_material_of(g, (uint32_t)k)];
        for (int side = 0; side < m->sides; side++) {
            /* over the part of the side that light reaches (cover.c) */
            double w = 1.0 / (QMC__GI_PI *
                              qmc__gi_side_area(g, (uint32_t)k, side));
            const double *s = g->total_d + 3 * ((size_t)g->slot[k] + side);
            double *L = g->L + qmc__gi_side_index((uint32_t)k, side);
            for (int c = 0; c < 3; c++)
                L[c] = s[c] * (m->rho_d[c] * w) / (double)g->paths;
        }
    }
}

/* A counter of the pass's sums as a number (saturated: UINT64_MAX). */
static uint64_t counter_value(const qmc_gi *g, int which)
{
    const qmc__gi_fixed *f = counter(g, g->total, which);
    return f->hi ? UINT64_MAX : f->lo;
}

/* The step's sums of one element side into the pass's (and their
 * doubles), then zeroed; *over set when one saturates. */
static void add_slot(qmc_gi *g, size_t slot, void *over)
{
    for (size_t i = 3 * slot; i < 3 * slot + 3; i++) {
        if (!(g->step[i].lo | g->step[i].hi))
            continue;
        qmc__gi_fixed_add(&g->total[i], &g->step[i]);
        *(int *)over |= qmc__gi_fixed_saturated(&g->total[i]);
        g->total_d[i] = qmc__gi_fixed_value(&g->total[i], g->sum_unit);
        memset(&g->step[i], 0, sizeof g->step[i]);
    }
}

/* The step's sums into the pass's: QMC_ERR_STATE unless they hold the
 * step's paths exactly once, QMC_ERR_RANGE for a sum out of range. */
static qmc_status add_step(qmc_gi *g, uint64_t count)
{
    const qmc__gi_fixed *paths = counter(g, g->step, QMC__GI_C_PATHS);
    if (paths->hi || paths->lo != count)
        return QMC_ERR_STATE;
    int over = 0;
    if (g->step_dense) { /* written by a driver: every side */
        size_t slots = (g->nsums - QMC__GI_COUNTERS) / 3;
        for (size_t i = 0; i < slots; i++)
            add_slot(g, i, &over);
    } else { /* the sides the step reached */
        qmc__gi_each_slot(g, g->reached, add_slot, &over);
    }
    for (size_t i = g->nsums - QMC__GI_COUNTERS; i < g->nsums; i++) {
        qmc__gi_fixed_add(&g->total[i], &g->step[i]);
        over |= qmc__gi_fixed_saturated(&g->total[i]);
        memset(&g->step[i], 0, sizeof g->step[i]);
    }
    memset(g->reached, 0, g->nwords * sizeof *g->reached);
    g->step_dense = 0;
    if (over)
        return QMC_ERR_RANGE;
    g->report.rays = counter_value(g, QMC__GI_C_RAYS);
    g->report.hits = counter_value(g, QMC__GI_C_HITS);
    g->report.photons = counter_value(g, QMC__GI_C_PHOTONS);
    g->report.caustic_photons = counter_value(g, QMC__GI_C_CAUSTIC);
    return QMC_OK;
}

static void reset(qmc_gi *g)
{
    size_t n = 6 * g->nelements;
    qmc__gi_sums_reset(g);
    qmc__gi_local_reset(g);
    memset(g->L, 0, n * sizeof *g->L);
    memset(g->prev, 0, n * sizeof *g->prev);
    g->paths = 0;
    g->next_path = 0;
    g->below = 0;
    g->pass_done = 0;
    g->pass_error = QMC_OK;
    for (size_t i = 0; g->lamp_entry && i < QMC__GI_LAMPS * g->nelements; i++) {
        g->lamp_entry[i] = UINT32_MAX;
        g->lamp_power[i] = 0;
    }
    for (size_t k = 0; g->lamp_hits && k < g->nelements; k++)
        g->lamp_hits[k] = 0;
    g->ndelta = 0;
    qmc_photonmap_destroy(g->photons);
    qmc_photonmap_destroy(g->caustics);
    g->photons = NULL;
    g->caustics = NULL;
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

/* ---- the pass in steps: qmc_gi_simulate and distributed drivers -------- */

qmc_status qmc_gi_pass_begin(qmc_gi *g)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    reset(g);
    g->pass_open = 1;
    return QMC_OK;
}

int qmc_gi_pass_next(const qmc_gi *g, uint64_t *first, uint64_t *count)
{
    if (!g || !first || !count || !g->pass_open || g->pass_done ||
        g->paths >= g->opt.max_paths)
        return 0;
    uint64_t left = g->opt.max_paths - g->paths;
    *first = g->paths;
    *count = left < g->opt.dn ? left : g->opt.dn;
    return 1;
}

/* Blocks of BLOCK paths that hold count paths (no overflow). */
static size_t blocks_of(uint64_t count)
{
    uint64_t n = count / BLOCK + (count % BLOCK != 0);
    return n > SIZE_MAX ? SIZE_MAX : (size_t)n;
}

/* Trace paths [first, first + count) into ctx's blocks, on g's threads. */
static qmc_status trace_range(qmc_gi *g, pass_ctx *ctx, uint64_t first,
                              uint64_t count)
{
    ctx->first = first;
    ctx->count = count;
    qmc__gi_parallel(g->threads, blocks_of(count), trace_block, ctx);
    return QMC_OK;
}

static qmc_status ctx_open(qmc_gi *g, pass_ctx *ctx, uint64_t count)
{
    memset(ctx, 0, sizeof *ctx);
    ctx->g = g;
    ctx->nblocks = blocks_of(count);
    ctx->blocks = qmc__calloc(&g->alloc, ctx->nblocks ? ctx->nblocks : 1,
                              sizeof *ctx->blocks);
    ctx->u = qmc__calloc(&g->alloc, (size_t)g->threads * g->dims,
                         sizeof *ctx->u);
    return ctx->blocks && ctx->u ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
}

static void ctx_close(qmc_gi *g, pass_ctx *ctx)
{
    for (size_t i = 0; ctx->blocks && i < ctx->nblocks; i++)
        qmc__free(&g->alloc, ctx->blocks[i].rec);
    qmc__free(&g->alloc, ctx->blocks);
    qmc__free(&g->alloc, ctx->u);
}

/* The serialised hits of qmc_gi_trace: this header, then the records. */
#define TRACE_MAGIC 0x52494751u /* "QGIR" */
#define TRACE_VERSION 1u
typedef struct trace_header {
    uint32_t magic, version, record_size, reserved;
    uint64_t first, count, records, rays;
} trace_header;

/* Interpret a buffer of qmc_gi_trace; NULL when it is not one. */
static const trace_header *trace_view(const void *buf, size_t size)
{
    if (!buf || size < sizeof(trace_header) ||
        (uintptr_t)buf % _Alignof(qmc__gi_record) != 0)
        return NULL;
    const trace_header *h = buf;
    if (h->magic != TRACE_MAGIC || h->version != TRACE_VERSION ||
        h->record_size != sizeof(qmc__gi_record))
        return NULL;
    if (h->records > (size - sizeof *h) / sizeof(qmc__gi_record) ||
        sizeof *h + h->records * sizeof(qmc__gi_record) != size)
        return NULL;
    return h;
}

static int finite3f(const float v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/* A record that qmc_gi_trace of this solver could have made: what the
 * replay adds from it can then not fail but for memory. */
static int record_valid(const qmc_gi *g, const qmc__gi_record *r)
{
    const uint32_t known = QMC__GI_STORE_PHOTON | QMC__GI_BACK_SIDE |
                           QMC__GI_COVERED | QMC_PHOTON_CAUSTIC;
    const int photons = (g->effects & QMC_GI_PHOTONS) != 0;
    if (r->element >= g->nelements || (r->flags & ~known) || r->reserved ||
        (r->emitter != UINT32_MAX && r->emitter >= g->nemit))
        return 0;
    const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, r->element)];
    /* every hit is a photon when the scene has them; without, only
     * diffuse hits are recorded; one-sided elements are hit in front */
    if (!(r->flags & QMC__GI_STORE_PHOTON) != !photons ||
        (!photons && !m->diffuse) ||
        ((r->flags & QMC_PHOTON_CAUSTIC) && !photons) ||
        ((r->flags & QMC__GI_BACK_SIDE) && m->sides != 2))
        return 0;
    if (!finite3f(r->pos) || !finite3f(r->dir))
        return 0;
    if (r->dir[0] == 0 && r->dir[1] == 0 && r->dir[2] == 0)
        return 0;
    for (int c = 0; c < 3; c++) /* the paths end before 2^100 */
        if (!(r->power[c] >= 0) || !(r->power[c] < 0x1p110))
            return 0;
    return 1;
}

/* The blocks of qmc_gi_trace and qmc_gi_trace_sums, kept between calls
 * (each call would otherwise fault in fresh pages); they grow only. */
static qmc_status cached_ctx(qmc_gi *g, uint64_t count, pass_ctx **out)
{
    pass_ctx *ctx = g->trace_ctx;
    qmc_status st = QMC_OK;
    if (ctx && ctx->nblocks < blocks_of(count)) {
        ctx_close(g, ctx);
        qmc__free(&g->alloc, ctx);
        g->trace_ctx = ctx = NULL;
    }
    if (!ctx) {
        ctx = qmc__malloc(&g->alloc, sizeof *ctx);
        st = ctx ? ctx_open(g, ctx, count) : QMC_ERR_OUT_OF_MEMORY;
        if (st != QMC_OK && ctx) {
            ctx_close(g, ctx);
            qmc__free(&g->alloc, ctx);
            ctx = NULL;
        }
        g->trace_ctx = ctx;
    }
    *out = ctx;
    return st;
}

qmc_status qmc_gi_trace_sums(qmc_gi *g, uint64_t first, uint64_t count)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    uint64_t step_first, step_count;
    if (!qmc_gi_pass_next(g, &step_first, &step_count) || first < step_first ||
        count > step_first + step_count - first)
        return QMC_ERR_STATE;
    if (count == 0)
        return QMC_OK;
    double t0 = qmc__gi_now();
    pass_ctx *ctx = NULL;
    qmc_status st = cached_ctx(g, count, &ctx);
    if (st == QMC_OK) {
        ctx->sums = 1;
        trace_range(g, ctx, first, count);
        ctx->sums = 0;
    }
    double t1 = qmc__gi_now();
    if (st == QMC_OK)
        st = gather_blocks(g, ctx, blocks_of(count));
    if (st == QMC_OK)
        st = keep_blocks(g, ctx, blocks_of(count));
    if (st != QMC_OK) { /* the sums are partial: the pass cannot go on */
        g->pass_done = 1;
        g->pass_error = st;
    }
    g->report.seconds_paths += t1 - t0;
    g->report.seconds_reduce += qmc__gi_now() - t1;
    return st;
}

qmc_status qmc_gi_trace(qmc_gi *g, uint64_t first, uint64_t count,
                        void **buf, size_t *size)
{
    if (buf)
        *buf = NULL;
    if (size)
        *size = 0;
    if (!g || !buf || !size)
        return QMC_ERR_INVALID_ARG;
    if (first > g->opt.max_paths || count > g->opt.max_paths - first)
        return QMC_ERR_RANGE;
    double t0 = qmc__gi_now();
    pass_ctx *ctx = NULL;
    qmc_status st = cached_ctx(g, count, &ctx);
    if (st == QMC_OK)
        st = trace_range(g, ctx, first, count);
    size_t records = 0, nb = blocks_of(count);
    uint64_t rays = 0;
    for (size_t bi = 0; st == QMC_OK && bi < nb; bi++) {
        if (ctx->blocks[bi].failed)
            st = QMC_ERR_OUT_OF_MEMORY;
        records += ctx->blocks[bi].count;
        rays += ctx->blocks[bi].rays;
    }
    unsigned char *out = NULL;
    size_t bytes = sizeof(trace_header) + records * sizeof(qmc__gi_record);
    if (st == QMC_OK && g->trace_spare && g->trace_spare_cap >= bytes) {
        out = g->trace_spare; /* the last buffer given back */
        g->trace_lent = out;
        g->trace_lent_cap = g->trace_spare_cap;
        g->trace_spare = NULL;
    } else if (st == QMC_OK) {
        out = qmc__malloc(&g->alloc, bytes);
        if (!out)
            st = QMC_ERR_OUT_OF_MEMORY;
        g->trace_lent = out;
        g->trace_lent_cap = bytes;
    }
    if (st == QMC_OK) {
        trace_header h = {TRACE_MAGIC, TRACE_VERSION, sizeof(qmc__gi_record),
                          0, first, count, records, rays};
        memcpy(out, &h, sizeof h);
        size_t at = sizeof h;
        for (size_t bi = 0; bi < nb; bi++) {
            size_t n = ctx->blocks[bi].count * sizeof(qmc__gi_record);
            if (n)
                memcpy(out + at, ctx->blocks[bi].rec, n);
            at += n;
        }
        *buf = out;
        *size = bytes;
    }
    g->report.seconds_paths += qmc__gi_now() - t0;
    return st;
}

void qmc_gi_trace_free(qmc_gi *g, void *buf)
{
    if (!g || !buf)
        return;
    if (buf == g->trace_lent &&
        (!g->trace_spare || g->trace_spare_cap < g->trace_lent_cap)) {
        qmc__free(&g->alloc, g->trace_spare); /* keep the larger one */
        g->trace_spare = buf;
        g->trace_spare_cap = g->trace_lent_cap;
        g->trace_lent = NULL;
        return;
    }
    if (buf == g->trace_lent)
        g->trace_lent = NULL;
    qmc__free(&g->alloc, buf);
}

void qmc__gi_trace_cache_free(qmc_gi *g)
{
    if (g->trace_ctx) {
        ctx_close(g, g->trace_ctx);
        qmc__free(&g->alloc, g->trace_ctx);
        g->trace_ctx = NULL;
    }
    qmc__free(&g->alloc, g->trace_spare);
    g->trace_spare = NULL;
    /* a buffer the caller did not give back: its memory is the solver's */
    qmc__free(&g->alloc, g->trace_lent);
    g->trace_lent = NULL;
}

/* n > count * per, without overflow. */
static int more_than(uint64_t n, uint64_t count, uint64_t per)
{
    return n != 0 && (n - 1) / per >= count;
}

qmc_status qmc_gi_replay(qmc_gi *g, const void *buf, size_t size)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open || g->pass_done)
        return QMC_ERR_STATE;
    const trace_header *h = trace_view(buf, size);
    if (!h)
        return QMC_ERR_PARSE;
    uint64_t step_first, step_count;
    if (!qmc_gi_pass_next(g, &step_first, &step_count))
        return QMC_ERR_STATE;
    /* the parts of a step come in path order, and stay inside it */
    if (h->first != g->next_path ||
        h->count > step_first + step_count - h->first)
        return QMC_ERR_STATE;
    /* a path makes at most max_depth hits, each after one ray */
    if (more_than(h->records, h->count, g->opt.max_depth) ||
        more_than(h->rays, h->count, g->opt.max_depth))
        return QMC_ERR_PARSE;
    const qmc__gi_record *rec =
        (const qmc__gi_record *)(const void *)((const unsigned char *)buf +
                                               sizeof *h);
    for (uint64_t i = 0; i < h->records; i++)
        if (!record_valid(g, &rec[i]))
            return QMC_ERR_PARSE;
    double t0 = qmc__gi_now();
    qmc_status st = QMC_OK;
    if ((g->effects & QMC_GI_PHOTONS) && !g->photons) {
        uint64_t n = 0, c = 0;
        count_photons(rec, (size_t)h->records, &n, &c);
        st = create_photon_maps(g, n, c, h->count);
    }
    for (uint64_t i = 0; st == QMC_OK && i < h->records; i++)
        st = replay_record(g, &rec[i]);
    if (st == QMC_OK) {
        counter_add(g, g->step, QMC__GI_C_RAYS, h->rays);
        counter_add(g, g->step, QMC__GI_C_PATHS, h->count);
        g->next_path = h->first + h->count;
    } else {
        /* the sums are partial: the pass cannot go on */
        g->pass_done = 1;
        g->pass_error = st;
    }
    g->report.seconds_reduce += qmc__gi_now() - t0;
    return st;
}

qmc_status qmc_gi_step_end(qmc_gi *g, int *done)
{
    if (done)
        *done = 1;
    if (!g || !done)
        return QMC_ERR_INVALID_ARG;
    uint64_t first, count;
    if (!qmc_gi_pass_next(g, &first, &count))
        return QMC_ERR_STATE;
    double t0 = qmc__gi_now();
    qmc_status st = add_step(g, count);
    if (st == QMC_ERR_STATE)
        return st; /* the step is not complete: nothing changed */
    g->next_path = g->paths = first + count;
    update_estimate(g);
    if (st == QMC_OK && g->paths > count) { /* a Delta needs two estimates */
        double d = delta_of(g);
        st = push_delta(g, d);
        if (g->opt.eps > 0 && d < g->opt.eps) {
            if (++g->below >= g->opt.T && g->paths >= g->min_paths) {
                g->report.converged = 1;
                g->pass_done = 1;
            }
        } else {
            g->below = 0;
        }
    }
    if (st != QMC_OK) {
        g->pass_done = 1;
        g->pass_error = st;
    }
    g->report.seconds_reduce += qmc__gi_now() - t0;
    *done = g->pass_done || g->paths >= g->opt.max_paths;
    return st;
}

qmc_status qmc_gi_pass_end(qmc_gi *g, qmc_gi_report *rep)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    g->pass_open = 0;
    qmc_status st = g->pass_error;
    const qmc__gi_fixed *partial = counter(g, g->step, QMC__GI_C_PATHS);
    if (st == QMC_OK && (partial->lo || partial->hi))
        st = QMC_ERR_STATE; /* a step traced in part, not ended */
    if (st == QMC_OK)
        st = qmc__gi_lamps_publish(g);
    if (st == QMC_OK && !g->assembled && g->paths > 0)
        st = qmc__gi_local_store(g); /* qmc_gi_trace_sums's photons */
    if (st != QMC_OK) { /* a failed pass is not rendered from */
        fill_report(g, rep);
        return st;
    }
    if (g->paths > 0) {
        double t0 = qmc__gi_now();
        if (g->photons)
            st = qmc_photonmap_balance(g->photons);
        if (st == QMC_OK && g->caustics)
            st = qmc_photonmap_balance(g->caustics);
        g->report.seconds_balance = qmc__gi_now() - t0;
        g->simulated = st == QMC_OK;
    }
    fill_report(g, rep);
    return st;
}

qmc_status qmc_gi_simulate(qmc_gi *g, qmc_gi_report *rep)
{
    if (!g)
        return QMC_ERR_INVALID_ARG;
    qmc_gi_pass_begin(g);
    const qmc_gi_options *o = &g->opt;
    pass_ctx ctx;
    qmc_status st =
        ctx_open(g, &ctx, o->dn < o->max_paths ? o->dn : o->max_paths);
    ctx.sums = 1;
    uint64_t first, count;
    while (st == QMC_OK && qmc_gi_pass_next(g, &first, &count)) {
        double t0 = qmc__gi_now();
        trace_range(g, &ctx, first, count);
        double t1 = qmc__gi_now();
        st = gather_blocks(g, &ctx, blocks_of(count));
        if (st == QMC_OK)
            st = store_blocks(g, &ctx, blocks_of(count));
        g->report.seconds_paths += t1 - t0;
        g->report.seconds_reduce += qmc__gi_now() - t1;
        int done = 1;
        if (st == QMC_OK)
            st = qmc_gi_step_end(g, &done);
        if (st != QMC_OK || g->pass_done)
            break; /* converged (no progress call), or failed */
        if (o->progress &&
            o->progress(o->progress_user, 0, g->paths, o->max_paths)) {
            st = QMC_ERR_STATE; /* cancelled: keep what is done */
            break;
        }
    }
    ctx_close(g, &ctx);
    if (st == QMC_OK || st == QMC_ERR_STATE) {
        qmc_status se = qmc_gi_pass_end(g, rep);
        return se != QMC_OK ? se : st;
    }
    g->pass_open = 0;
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

qmc_status qmc__gi_particle_seed(qmc_gi *g, uint64_t pass)
{
    const qmc_gi_options *o = &g->opt;
    qmc_seq_options so;
    qmc_seq_options_default(&so);
    so.scramble = o->scramble;
    so.seed = o->seed;
    so.point_count = o->max_paths;
    so.allocator = o->allocator;
    if (pass) {
        so.seed = qmc__hash3(o->seed, 0x50415254u, pass);
        /* the pseudo-random baselines are randomised by their seed alone;
         * Sobol' by Owen's scrambling (about as fast as the plain one),
         * the others by random digit permutations (Owen's costs Halton
         * four times its plain speed, docs/accuracy.md) */
        if (so.scramble == QMC_SCRAMBLE_NONE && o->sampler != QMC_SEQ_DRAND48 &&
            o->sampler != QMC_SEQ_EICG)
            so.scramble = o->sampler == QMC_SEQ_SOBOL
                              ? QMC_SCRAMBLE_OWEN
                              : QMC_SCRAMBLE_DIGIT_PERMUTATION;
    }
    qmc_seq *s = NULL;
    qmc_status st = qmc_seq_create(&s, o->sampler, g->dims, &so);
    if (st != QMC_OK)
        return st;
    qmc_seq_destroy(g->seq);
    g->seq = s;
    return QMC_OK;
}

qmc_status qmc_gi_report_get(const qmc_gi *g, qmc_gi_report *rep)
{
    if (!g || !rep || rep->struct_size < sizeof(size_t))
        return QMC_ERR_INVALID_ARG;
    fill_report(g, rep);
    return QMC_OK;
}
