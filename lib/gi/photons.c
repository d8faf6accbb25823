/*
 * The photons of qmc_gi_trace_sums: each process keeps those of its own
 * paths, in segments of consecutive paths, and the map is assembled once
 * at the end of the pass from the segments of all processes in path
 * order (qmc_gi_photons_assemble), so that it is the map of
 * qmc_gi_simulate, photon for photon and in the same order.
 *
 * The buffer (qmc_gi_photons_local): a 48-byte header, then per segment
 * 24 bytes (first path, paths, photons) and its photons as qmc_photon
 * (40 bytes). Every size is a multiple of 8.
 *
 * SPDX-License-Identifier: MIT
 */
#include <stdlib.h>

#include "gi/gi_internal.h"

#define LOCAL_MAGIC 0x50494751u /* "QGIP" */
#define LOCAL_VERSION 1u

typedef struct local_header {
    uint32_t magic, version, photon_size, reserved;
    uint64_t segments, photons, bytes, reserved2;
} local_header;

typedef struct segment {
    uint64_t first, count, photons;
} segment;

/* A segment found in a buffer: its paths and where its photons are. */
typedef struct segment_ref {
    uint64_t first, count, photons;
    const unsigned char *at;
} segment_ref;

void qmc__gi_local_reset(qmc_gi *g)
{
    g->local_size = 0;
    g->assembled = 0;
}

void qmc__gi_local_free(qmc_gi *g)
{
    qmc__free(&g->alloc, g->local);
    g->local = NULL;
    g->local_size = g->local_cap = 0;
}

/* Room for `more` bytes at the end of the buffer. */
static qmc_status local_grow(qmc_gi *g, size_t more)
{
    if (more > SIZE_MAX / 2 - g->local_size)
        return QMC_ERR_OUT_OF_MEMORY;
    if (g->local_size + more <= g->local_cap)
        return QMC_OK;
    size_t cap = g->local_cap ? g->local_cap : 4096;
    while (cap < g->local_size + more)
        cap *= 2;
    unsigned char *p = qmc__malloc(&g->alloc, cap);
    if (!p)
        return QMC_ERR_OUT_OF_MEMORY;
    if (g->local_size)
        memcpy(p, g->local, g->local_size);
    qmc__free(&g->alloc, g->local);
    g->local = p;
    g->local_cap = cap;
    return QMC_OK;
}

/* The header of an empty buffer, when there is none yet. */
static qmc_status local_start(qmc_gi *g)
{
    if (g->local_size)
        return QMC_OK;
    qmc_status st = local_grow(g, sizeof(local_header));
    if (st != QMC_OK)
        return st;
    local_header h = {LOCAL_MAGIC, LOCAL_VERSION, sizeof(qmc_photon), 0,
                      0, 0, sizeof h, 0};
    memcpy(g->local, &h, sizeof h);
    g->local_size = sizeof h;
    return QMC_OK;
}

qmc_status qmc__gi_local_segment(qmc_gi *g, uint64_t first, uint64_t count,
                                 uint64_t photons, qmc_photon **out)
{
    *out = NULL;
    qmc_status st = local_start(g);
    if (st != QMC_OK)
        return st;
    if (photons > (SIZE_MAX / 2) / sizeof(qmc_photon))
        return QMC_ERR_OUT_OF_MEMORY;
    size_t more = sizeof(segment) + (size_t)photons * sizeof(qmc_photon);
    st = local_grow(g, more);
    if (st != QMC_OK)
        return st;
    segment s = {first, count, photons};
    memcpy(g->local + g->local_size, &s, sizeof s);
    *out = (qmc_photon *)(void *)(g->local + g->local_size + sizeof s);
    g->local_size += more;
    local_header h;
    memcpy(&h, g->local, sizeof h);
    h.segments++;
    h.photons += photons;
    h.bytes = g->local_size;
    memcpy(g->local, &h, sizeof h);
    return QMC_OK;
}

qmc_status qmc_gi_photons_local(qmc_gi *g, const void **buf, size_t *size)
{
    if (buf)
        *buf = NULL;
    if (size)
        *size = 0;
    if (!g || !buf || !size)
        return QMC_ERR_INVALID_ARG;
    if (!g->pass_open)
        return QMC_ERR_STATE;
    qmc_status st = local_start(g);
    if (st != QMC_OK)
        return st;
    *buf = g->local;
    *size = g->local_size;
    return QMC_OK;
}

/* The segments of the buffers one after the other in buf, appended to
 * *refs (*n of them, room for *cap). QMC_ERR_PARSE when buf is not such
 * buffers. */
static qmc_status collect(qmc_gi *g, const unsigned char *buf, size_t size,
                          segment_ref **refs, size_t *n, size_t *cap)
{
    size_t at = 0;
    while (at < size) {
        local_header h;
        if (size - at < sizeof h)
            return QMC_ERR_PARSE;
        memcpy(&h, buf + at, sizeof h);
        if (h.magic != LOCAL_MAGIC || h.version != LOCAL_VERSION ||
            h.photon_size != sizeof(qmc_photon) || h.bytes < sizeof h ||
            h.bytes > size - at || h.bytes % 8)
            return QMC_ERR_PARSE;
        size_t end = at + (size_t)h.bytes, p = at + sizeof h;
        uint64_t photons = 0;
        for (uint64_t i = 0; i < h.segments; i++) {
            segment s;
            if (end - p < sizeof s)
                return QMC_ERR_PARSE;
            memcpy(&s, buf + p, sizeof s);
            p += sizeof s;
            if (s.photons > (end - p) / sizeof(qmc_photon))
                return QMC_ERR_PARSE;
            if (*n == *cap) {
                size_t c = *cap ? 2 * *cap : 64;
                segment_ref *r = qmc__malloc(&g->alloc, c * sizeof *r);
                if (!r)
                    return QMC_ERR_OUT_OF_MEMORY;
                if (*n)
                    memcpy(r, *refs, *n * sizeof *r);
                qmc__free(&g->alloc, *refs);
                *refs = r;
                *cap = c;
            }
            segment_ref r = {s.first, s.count, s.photons, buf + p};
            (*refs)[(*n)++] = r;
            p += (size_t)s.photons * sizeof(qmc_photon);
            photons += s.photons;
        }
        if (p != end || photons != h.photons)
            return QMC_ERR_PARSE;
        at = end;
    }
    return QMC_OK;
}

static int by_first(const void *a, const void *b)
{
    const segment_ref *x = a, *y = b;
    return x->first < y->first ? -1 : x->first > y->first;
}

static int finite3f(const float v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/* A photon the pass could have stored. */
static int photon_valid(const qmc_photon *p)
{
    if (!finite3f(p->pos) || !finite3f(p->dir) || !finite3f(p->power) ||
        (p->flags & ~QMC_PHOTON_CAUSTIC))
        return 0;
    if (p->dir[0] == 0 && p->dir[1] == 0 && p->dir[2] == 0)
        return 0;
    return p->power[0] >= 0 && p->power[1] >= 0 && p->power[2] >= 0;
}

/* The segments, in path order, cover paths [0, N) once; the photons are
 * those the sums counted and each is one a pass makes. */
static qmc_status check_segments(const qmc_gi *g, const segment_ref *r,
                                 size_t n)
{
    uint64_t next = 0, photons = 0, caustic = 0;
    for (size_t i = 0; i < n; i++) {
        if (r[i].first != next || r[i].count > g->paths - next)
            return QMC_ERR_STATE;
        next += r[i].count;
        photons += r[i].photons;
        for (uint64_t j = 0; j < r[i].photons; j++) {
            qmc_photon p;
            memcpy(&p, r[i].at + j * sizeof p, sizeof p);
            if (!photon_valid(&p))
                return QMC_ERR_PARSE;
            caustic += (p.flags & QMC_PHOTON_CAUSTIC) != 0;
        }
    }
    if (next != g->paths || photons != g->report.photons ||
        caustic != g->report.caustic_photons)
        return QMC_ERR_STATE;
    return QMC_OK;
}

/* The maps from the segments, in path order. */
static qmc_status store_segments(qmc_gi *g, const segment_ref *r, size_t n)
{
    qmc_photonmap_destroy(g->photons);
    qmc_photonmap_destroy(g->caustics);
    g->photons = g->caustics = NULL;
    qmc_status st = qmc__gi_photon_maps(g, g->report.photons,
                                        g->report.caustic_photons);
    for (size_t i = 0; st == QMC_OK && i < n; i++)
        for (uint64_t j = 0; st == QMC_OK && j < r[i].photons; j++) {
            qmc_photon p;
            memcpy(&p, r[i].at + j * sizeof p, sizeof p);
            st = qmc__gi_store_photon(g, &p);
        }
    return st;
}

static qmc_status assemble(qmc_gi *g, const unsigned char *buf, size_t size)
{
    segment_ref *refs = NULL;
    size_t n = 0, cap = 0;
    qmc_status st = collect(g, buf, size, &refs, &n, &cap);
    if (st == QMC_OK) {
        qsort(refs, n, sizeof *refs, by_first);
        st = check_segments(g, refs, n);
    }
    if (st == QMC_OK)
        st = store_segments(g, refs, n);
    qmc__free(&g->alloc, refs);
    return st;
}

/* The photons of a pass with no map yet: from this process's own
 * segments (a pass of qmc_gi_trace_sums on one process). */
qmc_status qmc__gi_local_store(qmc_gi *g)
{
    if (!(g->effects & QMC_GI_PHOTONS) || !g->local_size)
        return QMC_OK; /* none, or stored as they came (qmc_gi_simulate) */
    qmc_status st = assemble(g, g->local, g->local_size);
    g->local_size = 0;
    return st;
}

qmc_status qmc_gi_photons_assemble(qmc_gi *g, const void *buf, size_t size)
{
    if (!g || (!buf && size))
        return QMC_ERR_INVALID_ARG;
    const qmc__gi_fixed *partial =
        g->step ? g->step + (g->nsums - QMC__GI_COUNTERS) + QMC__GI_C_PATHS
                : NULL;
    if (!g->pass_open || g->pass_error != QMC_OK || g->assembled ||
        (partial && (partial->lo || partial->hi)))
        return QMC_ERR_STATE;
    if (!(g->effects & QMC_GI_PHOTONS)) {
        g->assembled = 1;
        return QMC_OK; /* nothing to assemble */
    }
    double t0 = qmc__gi_now();
    qmc_status st = assemble(g, buf, size);
    if (st == QMC_OK) {
        g->assembled = 1;
        qmc__gi_local_free(g); /* the map holds them now */
    } else {
        g->pass_done = 1;
        g->pass_error = st;
    }
    g->report.seconds_reduce += qmc__gi_now() - t0;
    return st;
}
