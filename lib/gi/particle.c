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
    size_t nblocks;   /* allocated                */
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
        if ((m->diffuse || photons) && !push_record(g, b, &r)) {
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
    qmc_status st = qmc_photonmap_store_photon(g->photons, &ph);
    if (st == QMC_OK && g->caustics && (ph.flags & QMC_PHOTON_CAUSTIC))
        st = qmc_photonmap_store_photon(g->caustics, &ph);
    return st;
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

/* A first hit: the lamp r->emitter reached element r->element directly.
 * The element's list keeps the lamps by the power they brought; when it
 * is full, a newcomer takes the place of the weakest once it brings more
 * than that one has gathered (the list is only an importance function:
 * the rendering's mixture keeps every lamp reachable). */
static void note_lamp(qmc_gi *g, const qmc__gi_record *r)
{
    uint32_t *entry = g->lamp_entry + (size_t)QMC__GI_LAMPS * r->element;
    float *power = g->lamp_power + (size_t)QMC__GI_LAMPS * r->element;
    float p = (float)((r->power[0] + r->power[1] + r->power[2]) / 3.0);
    const qmc__gi_emitter *e = &g->emit[r->emitter];
    uint32_t key = 2 * qmc__gi_element_of(g, e->triangle) + (e->sign < 0);
    int weakest = 0;
    if (g->lamp_hits[r->element] < UINT32_MAX)
        g->lamp_hits[r->element]++;
    for (int i = 0; i < QMC__GI_LAMPS; i++) {
        if (entry[i] == key || entry[i] == UINT32_MAX) {
            entry[i] = key;
            power[i] += p;
            return;
        }
        if (power[i] < power[weakest])
            weakest = i;
    }
    if (p > power[weakest]) {
        entry[weakest] = key;
        power[weakest] = p;
    }
}

/* One hit into the sums of its element side, and into the photon map. */
static qmc_status replay_record(qmc_gi *g, const qmc__gi_record *r)
{
    if (g->lamp_entry && r->emitter != UINT32_MAX)
        note_lamp(g, r);
    const qmc__gi_material *m = &g->mat[qmc__gi_material_of(g, r->element)];
    if (m->diffuse && !(r->flags & QMC__GI_COVERED)) {
        int back = (r->flags & QMC__GI_BACK_SIDE) != 0;
        double w = 1.0 / (QMC__GI_PI * qmc__gi_side_area(g, r->element, back));
        double *s = g->sum + qmc__gi_side_index(r->element, back);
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
    return QMC_OK;
}

/* Replay the records of the blocks in order: deposits and photons. */
static qmc_status replay_blocks(qmc_gi *g, pass_ctx *ctx, size_t nblocks)
{
    for (size_t bi = 0; bi < nblocks; bi++)
        if (ctx->blocks[bi].failed)
            return QMC_ERR_OUT_OF_MEMORY;
    if ((g->effects & QMC_GI_PHOTONS) && !g->photons) {
        uint64_t n = 0, c = 0;
        for (size_t bi = 0; bi < nblocks; bi++)
            count_photons(ctx->blocks[bi].rec, ctx->blocks[bi].count, &n, &c);
        qmc_status st = create_photon_maps(g, n, c, ctx->count);
        if (st != QMC_OK)
            return st;
    }
    for (size_t bi = 0; bi < nblocks; bi++) {
        block_buf *b = &ctx->blocks[bi];
        g->report.rays += b->rays;
        for (size_t i = 0; i < b->count; i++) {
            qmc_status st = replay_record(g, &b->rec[i]);
            if (st != QMC_OK)
                return st;
        }
    }
    g->next_path = ctx->first + ctx->count;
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

static void reset(qmc_gi *g)
{
    size_t n = 6 * g->nelements;
    memset(g->sum, 0, n * sizeof *g->sum);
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
    pass_ctx *ctx = g->trace_ctx;
    qmc_status st = QMC_OK;
    if (ctx && ctx->nblocks < blocks_of(count)) { /* grows only */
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
        g->report.rays += h->rays;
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
    if (!qmc_gi_pass_next(g, &first, &count) || g->next_path != first + count)
        return QMC_ERR_STATE;
    double t0 = qmc__gi_now();
    g->paths = g->next_path;
    update_estimate(g);
    qmc_status st = QMC_OK;
    if (g->paths > count) { /* a Delta needs two estimates */
        double d = delta_of(g);
        st = push_delta(g, d);
        if (g->opt.eps > 0 && d < g->opt.eps) {
            if (++g->below >= g->opt.T) {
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
    if (st == QMC_OK && g->next_path != g->paths)
        st = QMC_ERR_STATE; /* a step replayed in part, not ended */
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
    uint64_t first, count;
    while (st == QMC_OK && qmc_gi_pass_next(g, &first, &count)) {
        double t0 = qmc__gi_now();
        trace_range(g, &ctx, first, count);
        double t1 = qmc__gi_now();
        st = replay_blocks(g, &ctx, blocks_of(count));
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
