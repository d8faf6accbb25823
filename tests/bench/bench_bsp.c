/*
 * bench_bsp: build time and rays per second of the library's ray caster next
 * to Embree 3 (build quality high, rtcIntersect1 / rtcOccluded1) on the
 * same mesh and the same rays, in the same run:
 *
 *   (a) coherent: primary rays of a W x W pinhole camera (default 1024);
 *   (b) incoherent: from each primary hit point, offset off the surface, a
 *       cosine-distributed direction about the normal facing the camera
 *       (one bounce of a photon walk);
 *
 * each for closest hit and any hit, on one thread and on all threads
 * (each thread a contiguous slice of the rays). Every figure is the median
 * of --repeat runs (default 5); the two libraries take turns within each
 * repetition. Embree's build is timed on one thread (device "threads=1")
 * like ours, and on all threads for reference. One-thread ray figures are
 * the thread's CPU time (CLOCK_THREAD_CPUTIME_ID), all-thread ones wall
 * time.
 *
 *   bench_bsp MESH.{obj,ply} [--size W] [--repeat R] [--threads T]
 *             [--eye X Y Z --at X Y Z --fov DEG]
 *             [--ct C] [--ci C] [--empty-bonus L] [--reference-cost R]
 *             [--leaf-size N] [--max-depth D]     (qmc_bsp_options)
 *             [--kdtree] [--warm K]     (--kdtree: QMC_BSP_KDTREE)
 *
 * The tree is the default structure (QMC_BSP_BVH8; --bvh is accepted and
 * changes nothing). With --threads 1 the all-thread runs are skipped.
 *
 * Both libraries are also timed on streams of STREAM_BATCH rays
 * (qmc_bsp_*_stream against rtcIntersect1M / rtcOccluded1M). --warm K adds
 * the cache-warm figures of warm_runs().
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <embree3/rtcore.h>
#include <qmcgi/bsp.h>

#include "bsp_mesh.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* CPU time of the calling thread: the one-thread figures do not count
 * the time other work on a shared machine takes the core away. */
static double thread_cpu(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double u = *(const double *)a, v = *(const double *)b;
    return (u > v) - (u < v);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void die(const char *msg)
{
    fprintf(stderr, "bench_bsp: %s\n", msg);
    exit(1);
}

/* ---- Embree ---- */

typedef struct emb {
    RTCDevice dev;
    RTCScene scene;
} emb;

static double emb_build(emb *e, const bsp_mesh *m, const char *config)
{
    e->dev = rtcNewDevice(config);
    if (!e->dev)
        die("rtcNewDevice failed");
    double t0 = now();
    e->scene = rtcNewScene(e->dev);
    rtcSetSceneBuildQuality(e->scene, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry g = rtcNewGeometry(e->dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
    float *v = (float *)rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
        m->nverts);
    unsigned *ix = (unsigned *)rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
        m->ntris);
    if (!v || !ix)
        die("Embree buffers");
    memcpy(v, m->xyz, 3 * m->nverts * sizeof(float));
    memcpy(ix, m->tri, 3 * m->ntris * sizeof(unsigned));
    rtcCommitGeometry(g);
    rtcAttachGeometry(e->scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(e->scene);
    double t1 = now();
    if (rtcGetDeviceError(e->dev) != RTC_ERROR_NONE)
        die("Embree build failed");
    return t1 - t0;
}

static void emb_free(emb *e)
{
    rtcReleaseScene(e->scene);
    rtcReleaseDevice(e->dev);
}

/* ---- the rays ---- */

typedef struct camera {
    float eye[3], at[3], fov;
} camera;

static void norm3(float v[3])
{
    float l = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; k++)
        v[k] /= l;
}

static void cross3f(const float a[3], const float b[3], float c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static qmc_ray *primary_rays(const camera *c, int w)
{
    qmc_ray *r = (qmc_ray *)malloc((size_t)w * w * sizeof *r);
    if (!r)
        die("out of memory");
    float f[3], up[3] = {0, 1, 0}, s[3], u[3];
    for (int k = 0; k < 3; k++)
        f[k] = c->at[k] - c->eye[k];
    norm3(f);
    cross3f(f, up, s);
    norm3(s);
    cross3f(s, f, u);
    float h = tanf(0.5f * c->fov * 3.14159265f / 180.0f);
    for (int y = 0; y < w; y++)
        for (int x = 0; x < w; x++) {
            float px = (2.0f * (x + 0.5f) / w - 1.0f) * h;
            float py = (1.0f - 2.0f * (y + 0.5f) / w) * h;
            qmc_ray *q = &r[(size_t)y * w + x];
            for (int k = 0; k < 3; k++) {
                q->org[k] = c->eye[k];
                q->dir[k] = f[k] + px * s[k] + py * u[k];
            }
            norm3(q->dir);
            q->tnear = 0.0f;
            q->tfar = INFINITY;
        }
    return r;
}

static uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebULL;
    x ^= x >> 31;
    return x;
}

/* One cosine-distributed bounce from every primary hit. */
static qmc_ray *bounce_rays(const qmc_bsp *t, const qmc_ray *prim,
                            const qmc_hit *hits, size_t n, size_t *count)
{
    qmc_ray *r = (qmc_ray *)malloc((n ? n : 1) * sizeof *r);
    if (!r)
        die("out of memory");
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (hits[i].prim == QMC_NO_HIT)
            continue;
        float p[3], nn[3], a[3], b[3];
        if (qmc_bsp_hit_point(t, &hits[i], p) != QMC_OK)
            continue;
        float d = hits[i].ng[0] * prim[i].dir[0] +
                  hits[i].ng[1] * prim[i].dir[1] +
                  hits[i].ng[2] * prim[i].dir[2];
        for (int k = 0; k < 3; k++)
            nn[k] = d > 0 ? -hits[i].ng[k] : hits[i].ng[k];
        /* a frame about nn */
        float o[3] = {fabsf(nn[0]) < 0.9f ? 1.0f : 0.0f,
                      fabsf(nn[0]) < 0.9f ? 0.0f : 1.0f, 0.0f};
        cross3f(nn, o, a);
        norm3(a);
        cross3f(nn, a, b);
        uint64_t h = mix64(i + 0x1234);
        double u1 = (double)(h >> 11) * 0x1p-53;
        double u2 = (double)(mix64(h) >> 11) * 0x1p-53;
        float sr = (float)sqrt(u1), phi = (float)(6.283185307179586 * u2);
        float ct = (float)sqrt(1.0 - u1);
        qmc_ray *q = &r[m++];
        qmc_ray_offset(p, nn, q->org);
        for (int k = 0; k < 3; k++)
            q->dir[k] = sr * cosf(phi) * a[k] + sr * sinf(phi) * b[k] +
                        ct * nn[k];
        q->tnear = 0.0f;
        q->tfar = INFINITY;
    }
    *count = m;
    return r;
}

/* ---- timed runs ---- */

/* OURS, EMBREE: one call per ray (qmc_bsp_intersect / rtcIntersect1);
 * the streams: batches of STREAM_BATCH rays (qmc_bsp_intersect_stream /
 * rtcIntersect1M, Embree's rays converted inside the timed loop as in
 * its one-ray runs) */
typedef enum { OURS, EMBREE, OURS_STREAM, EMBREE_STREAM } lib;
#define STREAM_BATCH 256

typedef struct job {
    lib which;
    int any;
    const qmc_bsp *t;
    RTCScene scene;
    const qmc_ray *rays;
    size_t n;
    size_t hits;
    uint32_t *prim; /* closest-hit triangles, may be NULL */
} job;

/* Embree's record of one of our rays. */
static void to_rtc_ray(const qmc_ray *q, struct RTCRay *r)
{
    r->org_x = q->org[0];
    r->org_y = q->org[1];
    r->org_z = q->org[2];
    r->dir_x = q->dir[0];
    r->dir_y = q->dir[1];
    r->dir_z = q->dir[2];
    r->tnear = q->tnear;
    r->tfar = q->tfar;
    r->time = 0.0f;
    r->mask = UINT32_MAX;
    r->id = 0;
    r->flags = 0;
}

static void to_rtc_rayhit(const qmc_ray *q, struct RTCRayHit *rh)
{
    to_rtc_ray(q, &rh->ray);
    rh->hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

static void *run(void *arg)
{
    job *j = (job *)arg;
    size_t hits = 0;
    if (j->which == OURS_STREAM) {
        qmc_hit hb[STREAM_BATCH];
        unsigned char ob[STREAM_BATCH];
        for (size_t i = 0; i < j->n; i += STREAM_BATCH) {
            size_t m = j->n - i < STREAM_BATCH ? j->n - i : STREAM_BATCH;
            if (j->any) {
                hits += qmc_bsp_occluded_stream(j->t, j->rays + i, m, ob);
            } else {
                hits += qmc_bsp_intersect_stream(j->t, j->rays + i, m, hb);
                if (j->prim)
                    for (size_t k = 0; k < m; k++)
                        j->prim[i + k] = hb[k].prim;
            }
        }
    } else if (j->which == EMBREE_STREAM) {
        struct RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        struct RTCRayHit rb[STREAM_BATCH];
        for (size_t i = 0; i < j->n; i += STREAM_BATCH) {
            size_t m = j->n - i < STREAM_BATCH ? j->n - i : STREAM_BATCH;
            for (size_t k = 0; k < m; k++)
                to_rtc_rayhit(&j->rays[i + k], &rb[k]);
            if (j->any) {
                /* an RTCRayHit starts with its RTCRay */
                rtcOccluded1M(j->scene, &ctx, &rb[0].ray, (unsigned)m,
                              sizeof rb[0]);
                for (size_t k = 0; k < m; k++)
                    hits += rb[k].ray.tfar < 0.0f;
            } else {
                rtcIntersect1M(j->scene, &ctx, rb, (unsigned)m, sizeof rb[0]);
                for (size_t k = 0; k < m; k++) {
                    int hit = rb[k].hit.geomID != RTC_INVALID_GEOMETRY_ID;
                    hits += (size_t)hit;
                    if (j->prim)
                        j->prim[i + k] = hit ? rb[k].hit.primID : QMC_NO_HIT;
                }
            }
        }
    } else if (j->which == OURS) {
        if (j->any) {
            for (size_t i = 0; i < j->n; i++)
                hits += (size_t)qmc_bsp_occluded(j->t, &j->rays[i]);
        } else {
            for (size_t i = 0; i < j->n; i++) {
                qmc_hit h;
                hits += (size_t)qmc_bsp_intersect(j->t, &j->rays[i], &h);
                if (j->prim)
                    j->prim[i] = h.prim;
            }
        }
    } else {
        struct RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (size_t i = 0; i < j->n; i++) {
            const qmc_ray *q = &j->rays[i];
            if (j->any) {
                struct RTCRay r;
                to_rtc_ray(q, &r);
                rtcOccluded1(j->scene, &ctx, &r);
                hits += r.tfar < 0.0f;
            } else {
                struct RTCRayHit rh;
                to_rtc_rayhit(q, &rh);
                rtcIntersect1(j->scene, &ctx, &rh);
                hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
                if (j->prim)
                    j->prim[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID
                                     ? rh.hit.primID
                                     : QMC_NO_HIT;
            }
        }
    }
    j->hits = hits;
    return NULL;
}

/* Mrays/s of one configuration on nthreads threads. */
static double timed(lib which, int any, const qmc_bsp *t, RTCScene sc,
                    const qmc_ray *rays, size_t n, int nthreads,
                    size_t *hits, uint32_t *prim)
{
    pthread_t th[256];
    job jobs[256];
    if (nthreads > 256)
        nthreads = 256;
    for (int k = 0; k < nthreads; k++) {
        size_t a = n * (size_t)k / (size_t)nthreads,
               b = n * (size_t)(k + 1) / (size_t)nthreads;
        jobs[k] = (job){which, any, t, sc, rays + a, b - a, 0,
                        prim ? prim + a : NULL};
    }
    double t0 = nthreads == 1 ? thread_cpu() : now(), t1;
    if (nthreads == 1) {
        run(&jobs[0]);
        t1 = thread_cpu();
    } else {
        for (int k = 0; k < nthreads; k++)
            if (pthread_create(&th[k], NULL, run, &jobs[k]) != 0)
                die("pthread_create");
        for (int k = 0; k < nthreads; k++)
            pthread_join(th[k], NULL);
        t1 = now();
    }
    size_t h = 0;
    for (int k = 0; k < nthreads; k++)
        h += jobs[k].hits;
    *hits = h;
    return (double)n / (t1 - t0) * 1e-6;
}

/* --warm K: K of the incoherent rays, spread over the set, each cast
 * again and again (as many casts in all as the set has rays), so that
 * what they read stays in the caches: the figures without the memory
 * latency of the large trees, for both libraries. One thread, closest
 * and any hit. */
static void warm_runs(const qmc_bsp *t, RTCScene sc, const qmc_ray *inc,
                      size_t ni, size_t k, int repeat)
{
    if (k > ni)
        k = ni;
    qmc_ray *r = (qmc_ray *)malloc(ni * sizeof *r);
    double *x[2][2] = {{NULL, NULL}, {NULL, NULL}};
    for (int a = 0; a < 2; a++)
        for (int l = 0; l < 2; l++)
            if (!(x[a][l] = (double *)calloc((size_t)repeat, sizeof(double))))
                die("out of memory");
    if (!r)
        die("out of memory");
    for (size_t i = 0; i < ni; i++)
        r[i] = inc[(i % k) * (ni / k)];
    size_t hh;
    for (int rep = 0; rep < repeat; rep++)
        for (int any = 0; any < 2; any++)
            for (int l = 0; l < 2; l++)
                x[any][l][rep] = timed((lib)l, any, t, sc, r, ni, 1, &hh, NULL);
    printf("cache-warm: %zu incoherent rays, each cast %zu times, 1 thread:\n",
           k, ni / k);
    const char *names[2] = {"warm closest", "warm any"};
    for (int any = 0; any < 2; any++) {
        double a = median(x[any][0], repeat), b = median(x[any][1], repeat);
        printf("%-22s %10.2f %10.2f %7.2f\n", names[any], a, b, a / b);
        free(x[any][0]);
        free(x[any][1]);
    }
    free(r);
}

static void default_camera(const char *path, const qmc_bsp_stats *st,
                           camera *c)
{
    const float *lo = st->bounds_min, *hi = st->bounds_max;
    float ctr[3], ext[3];
    for (int k = 0; k < 3; k++) {
        ctr[k] = 0.5f * (lo[k] + hi[k]);
        ext[k] = hi[k] - lo[k];
    }
    if (strstr(path, "sponza")) {
        /* the view the mesh's README suggests */
        *c = (camera){{-15.0f, 2.5f, 0.0f}, {10.0f, 5.0f, 0.0f}, 60.0f};
    } else if (strstr(path, "conference")) {
        /* the view the mesh's README suggests */
        *c = (camera){{1450.0f, 420.0f, -194.0f}, {-600.0f, 150.0f, -194.0f},
                      60.0f};
    } else if (strstr(path, "Cornell")) {
        *c = (camera){{0.0f, 1.0f, 3.4f}, {0.0f, 1.0f, 0.0f}, 45.0f};
    } else {
        /* in front (+z), the whole box in view */
        float d = fmaxf(ext[0], fmaxf(ext[1], ext[2]));
        *c = (camera){{ctr[0], ctr[1] + 0.1f * d, ctr[2] + 1.6f * d},
                      {ctr[0], ctr[1], ctr[2]},
                      45.0f};
    }
}

int main(int argc, char **argv)
{
    const char *path = NULL;
    int w = 1024, repeat = 5, nthreads = (int)sysconf(_SC_NPROCESSORS_ONLN);
    camera cam = {{0, 0, 0}, {0, 0, 1}, 45.0f};
    int have_cam = 0, qmcgi_only = 0;
    size_t warm = 0;
    qmc_bsp_options bo_opt;
    qmc_bsp_options_default(&bo_opt);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--ct") && i + 1 < argc)
            bo_opt.cost_traversal = strtof(argv[++i], NULL);
        else if (!strcmp(argv[i], "--ci") && i + 1 < argc)
            bo_opt.cost_intersect = strtof(argv[++i], NULL);
        else if (!strcmp(argv[i], "--empty-bonus") && i + 1 < argc)
            bo_opt.empty_bonus = strtof(argv[++i], NULL);
        else if (!strcmp(argv[i], "--reference-cost") && i + 1 < argc)
            bo_opt.reference_cost = strtof(argv[++i], NULL);
        else if (!strcmp(argv[i], "--leaf-size") && i + 1 < argc)
            bo_opt.leaf_size = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--max-depth") && i + 1 < argc)
            bo_opt.max_depth = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--bvh"))
            bo_opt.structure = QMC_BSP_BVH8;
        else if (!strcmp(argv[i], "--kdtree"))
            bo_opt.structure = QMC_BSP_KDTREE;
        else if (!strcmp(argv[i], "--warm") && i + 1 < argc)
            warm = (size_t)strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--qmcgi-only"))
            qmcgi_only = 1; /* for profiling: skip Embree's ray runs */
        else if (!strcmp(argv[i], "--size") && i + 1 < argc)
            w = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
            nthreads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--eye") && i + 3 < argc) {
            for (int k = 0; k < 3; k++)
                cam.eye[k] = strtof(argv[++i], NULL);
            have_cam |= 1;
        } else if (!strcmp(argv[i], "--at") && i + 3 < argc) {
            for (int k = 0; k < 3; k++)
                cam.at[k] = strtof(argv[++i], NULL);
            have_cam |= 2;
        } else if (!strcmp(argv[i], "--fov") && i + 1 < argc) {
            cam.fov = strtof(argv[++i], NULL);
            have_cam |= 4;
        } else if (argv[i][0] != '-' && !path)
            path = argv[i];
        else
            die("usage: bench_bsp MESH [--size W] [--repeat R] "
                "[--threads T] [--eye X Y Z --at X Y Z --fov DEG]");
    }
    if (!path || w < 1 || repeat < 1 || nthreads < 1 || nthreads > 256 ||
        (have_cam && have_cam != 7))
        die("usage: bench_bsp MESH [--size W] [--repeat R] [--threads T] "
            "[--eye X Y Z --at X Y Z --fov DEG]");
    bsp_mesh m;
    if (!bsp_mesh_load(&m, path))
        die("cannot read the mesh");

    /* builds */
    double *tb_ours = (double *)malloc((size_t)repeat * sizeof(double));
    double *tb_emb1 = (double *)malloc((size_t)repeat * sizeof(double));
    double *tb_embn = (double *)malloc((size_t)repeat * sizeof(double));
    if (!tb_ours || !tb_emb1 || !tb_embn)
        die("out of memory");
    qmc_bsp *t = NULL;
    emb e;
    for (int r = 0; r < repeat; r++) {
        qmc_bsp *tt = NULL;
        double t0 = now();
        if (qmc_bsp_create(&tt, m.xyz, m.nverts, m.tri, m.ntris, &bo_opt) !=
            QMC_OK)
            die("qmc_bsp_create failed");
        tb_ours[r] = now() - t0;
        if (r + 1 < repeat)
            qmc_bsp_destroy(tt);
        else
            t = tt;
        emb e1;
        tb_emb1[r] = emb_build(&e1, &m, "threads=1");
        emb_free(&e1);
        tb_embn[r] = emb_build(&e, &m, NULL);
        if (r + 1 < repeat)
            emb_free(&e);
    }
    qmc_bsp_stats st;
    st.struct_size = sizeof st;
    qmc_bsp_stats_get(t, &st);
    if (!have_cam)
        default_camera(path, &st, &cam);

    /* rays */
    size_t np = (size_t)w * w, ni = 0;
    qmc_ray *prim = primary_rays(&cam, w);
    qmc_hit *hits = (qmc_hit *)malloc(np * sizeof *hits);
    if (!hits)
        die("out of memory");
    qmc_bsp_intersect_stream(t, prim, np, hits);
    qmc_ray *inc = bounce_rays(t, prim, hits, np, &ni);
    free(hits);

    /* agreement with Embree on the closest triangle (same ray, same
     * triangle, or both miss) */
    uint32_t *pa = (uint32_t *)malloc((np > ni ? np : ni) * sizeof *pa);
    uint32_t *pb = (uint32_t *)malloc((np > ni ? np : ni) * sizeof *pb);
    if (!pa || !pb)
        die("out of memory");
    double agree[2];
    for (int s = 0; s < 2; s++) {
        const qmc_ray *rays = s ? inc : prim;
        size_t n = s ? ni : np, hh, same = 0;
        timed(OURS, 0, t, NULL, rays, n, 1, &hh, pa);
        timed(EMBREE, 0, NULL, e.scene, rays, n, 1, &hh, pb);
        for (size_t i = 0; i < n; i++)
            same += pa[i] == pb[i];
        agree[s] = n ? 100.0 * (double)same / (double)n : 100.0;
    }
    free(pa);
    free(pb);

    /* the timed runs: [set][any][threads][lib] */
    double *v[2][2][2][4];
    size_t nh[2][2][4] = {{{0}}};
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            for (int c = 0; c < 2; c++)
                for (int d = 0; d < 4; d++) {
                    v[a][b][c][d] =
                        (double *)calloc((size_t)repeat, sizeof(double));
                    if (!v[a][b][c][d])
                        die("out of memory");
                }
    for (int r = 0; r < repeat; r++)
        for (int s = 0; s < 2; s++)
            for (int any = 0; any < 2; any++)
                for (int th = 0; th < 2; th++)
                    for (int l = 0; l < 4; l++) {
                        if (qmcgi_only && (l == EMBREE || l == EMBREE_STREAM))
                            continue;
                        if (th && nthreads == 1)
                            continue; /* the same as the one-thread run */
                        const qmc_ray *rays = s ? inc : prim;
                        size_t n = s ? ni : np;
                        v[s][any][th][l][r] =
                            timed((lib)l, any, t, e.scene, rays, n,
                                  th ? nthreads : 1, &nh[s][any][l], NULL);
                    }

    printf("mesh %s: %zu triangles (%zu degenerate), %d repetitions, "
           "medians\n",
           path, m.ntris, st.degenerate, repeat);
    printf("%s: %zu nodes, %zu leaves, %zu references, depth %u, "
           "SAH cost %.1f, %.1f MB\n",
           bo_opt.structure == QMC_BSP_BVH8 ? "BVH8" : "kd-tree", st.nodes,
           st.leaves, st.references, st.depth, st.sah_cost,
           (double)st.bytes / 1048576.0);
    /* per-repetition ratios first: median() sorts */
    double blo = INFINITY, bhi = 0.0;
    for (int r = 0; r < repeat; r++) {
        double q = tb_ours[r] / tb_emb1[r];
        blo = q < blo ? q : blo;
        bhi = q > bhi ? q : bhi;
    }
    double bo = median(tb_ours, repeat), b1 = median(tb_emb1, repeat),
           bn = median(tb_embn, repeat);
    printf("build seconds: qmcgi %.3f, Embree 1 thread %.3f (ratio %.2f, "
           "%.2f to %.2f), Embree %d threads %.3f\n",
           bo, b1, bo / b1, blo, bhi, nthreads, bn);
    printf("camera %dx%d eye %g %g %g at %g %g %g fov %g; %zu incoherent "
           "rays; same closest triangle as Embree: primary %.3f%%, "
           "incoherent %.3f%%\n",
           w, w, cam.eye[0], cam.eye[1], cam.eye[2], cam.at[0], cam.at[1],
           cam.at[2], cam.fov, ni, agree[0], agree[1]);
    printf("%-22s %10s %10s %7s | %10s %10s %7s   (Mrays/s; %d threads on "
           "the right)\n",
           "rays", "qmcgi", "Embree", "ratio", "qmcgi", "Embree", "ratio",
           nthreads);
    const char *names[2][2] = {{"coherent closest", "coherent any"},
                               {"incoherent closest", "incoherent any"}};
    for (int st = 0; st < 2; st++) {
        if (st)
            printf("streams of %d rays (qmc_bsp_*_stream, rtcIntersect1M / "
                   "rtcOccluded1M):\n",
                   STREAM_BATCH);
        for (int s = 0; s < 2; s++)
            for (int any = 0; any < 2; any++) {
                /* the one-thread ratio of each repetition: its range */
                double rlo = INFINITY, rhi = 0.0;
                for (int r = 0; r < repeat; r++) {
                    double q = v[s][any][0][2 * st][r] /
                               v[s][any][0][2 * st + 1][r];
                    rlo = q < rlo ? q : rlo;
                    rhi = q > rhi ? q : rhi;
                }
                double x[2][2];
                for (int th = 0; th < 2; th++)
                    for (int l = 0; l < 2; l++)
                        x[th][l] = median(v[s][any][th][2 * st + l], repeat);
                printf("%-22s %10.2f %10.2f %7.2f", names[s][any], x[0][0],
                       x[0][1], x[0][0] / x[0][1]);
                if (nthreads > 1)
                    printf(" | %10.2f %10.2f %7.2f", x[1][0], x[1][1],
                           x[1][0] / x[1][1]);
                printf("   (hits %zu / %zu; ratios %.2f to %.2f)\n",
                       nh[s][any][2 * st], nh[s][any][2 * st + 1], rlo, rhi);
            }
    }
    if (warm > 0 && ni > 0)
        warm_runs(t, e.scene, inc, ni, warm, repeat);
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            for (int c = 0; c < 2; c++)
                for (int d = 0; d < 4; d++)
                    free(v[a][b][c][d]);
    free(tb_ours);
    free(tb_emb1);
    free(tb_embn);
    free(prim);
    free(inc);
    emb_free(&e);
    qmc_bsp_destroy(t);
    bsp_mesh_free(&m);
    return 0;
}
