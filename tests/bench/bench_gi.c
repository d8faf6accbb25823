/*
 * bench_gi: the cost of the solver's phases on real scenes, one thread.
 *
 *   bench_gi [--paths N] [--size S] [--repeat R] SCENE.mgf ...
 *
 * For each scene: paths/s of the particle pass and its rays/s, next to the
 * rays/s of the ray caster alone on rays of the same kind (origins on the
 * surfaces by area, offset off them, cosine-distributed directions) built
 * over the same triangles, hence the share of the pass spent outside ray
 * casting (thread CPU time, the pass and the ray caster timed next to each
 * other in every run, the median of the per-run shares; the balancing
 * of the photon map is left out of the pass); then
 * the render time of an S x S image (default 128) and its split by term
 * (camera rays, direct, indirect, specular, caustics, then the
 * discontinuity buffer's filter pass). Medians of --repeat runs
 * (default 3).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qmcgi/bsp.h>
#include <qmcgi/gi.h>
#include <qmcgi/scene.h>

#include "bench_util.h"

static volatile size_t bench_sink;


static uint64_t rng = 0x9e3779b97f4a7c15ULL;
static double uniform(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1p-53;
}

/* Rays like the particle pass's: from a point of a triangle chosen by
 * area, cosine-distributed about its normal (either side). The origin is
 * left on the surface and the side's normal kept in normals[3i..3i+2]:
 * the timed loop offsets it (qmc_ray_offset), as the solver does. */
static qmc_ray *surface_rays(const qmc_scene *s, size_t n, float *normals)
{
    size_t nv, nt;
    const float *xyz = qmc_scene_vertices(s, &nv);
    const uint32_t *tri = qmc_scene_triangles(s, &nt);
    double *cdf = malloc(nt * sizeof *cdf);
    qmc_ray *rays = malloc(n * sizeof *rays);
    if (!cdf || !rays || nt == 0) {
        free(cdf);
        free(rays);
        return NULL;
    }
    double total = 0;
    for (size_t t = 0; t < nt; t++) {
        const float *a = xyz + 3 * tri[3 * t], *b = xyz + 3 * tri[3 * t + 1],
                    *c = xyz + 3 * tri[3 * t + 2];
        double e1[3], e2[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = (double)b[k] - a[k];
            e2[k] = (double)c[k] - a[k];
        }
        double cx = e1[1] * e2[2] - e1[2] * e2[1];
        double cy = e1[2] * e2[0] - e1[0] * e2[2];
        double cz = e1[0] * e2[1] - e1[1] * e2[0];
        total += 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
        cdf[t] = total;
    }
    for (size_t i = 0; i < n; i++) {
        double u = uniform() * total;
        size_t lo = 0, hi = nt - 1;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (cdf[mid] > u)
                hi = mid;
            else
                lo = mid + 1;
        }
        const float *a = xyz + 3 * tri[3 * lo], *b = xyz + 3 * tri[3 * lo + 1],
                    *c = xyz + 3 * tri[3 * lo + 2];
        double r1 = sqrt(uniform()), r2 = uniform();
        double w0 = 1 - r1, w1 = r1 * (1 - r2), w2 = r1 * r2;
        double e1[3], e2[3], nn[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = (double)b[k] - a[k];
            e2[k] = (double)c[k] - a[k];
        }
        nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
        nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
        nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
        double len = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
        if (uniform() < 0.5)
            len = -len;
        float p[3], nf[3];
        for (int k = 0; k < 3; k++) {
            p[k] = (float)(w0 * a[k] + w1 * b[k] + w2 * c[k]);
            nf[k] = (float)(nn[k] / len);
        }
        memcpy(rays[i].org, p, sizeof p);
        memcpy(normals + 3 * i, nf, sizeof nf);
        /* cosine direction: a random unit vector plus the normal */
        double d[3], dl;
        do {
            for (int k = 0; k < 3; k++)
                d[k] = 2 * uniform() - 1;
            dl = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        } while (dl > 1 || dl < 1e-6);
        dl = sqrt(dl);
        for (int k = 0; k < 3; k++)
            rays[i].dir[k] = (float)(d[k] / dl + nf[k]);
        rays[i].tnear = 0;
        rays[i].tfar = INFINITY;
    }
    free(cdf);
    return rays;
}

int main(int argc, char **argv)
{
    unsigned long long paths = 100000;
    unsigned size = 128;
    int repeat = 3;
    int reachable = 1;
    int first_scene = argc;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--paths") && i + 1 < argc)
            paths = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--size") && i + 1 < argc)
            size = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--reachable") && i + 1 < argc)
            reachable = strcmp(argv[++i], "off") != 0;
        else {
            first_scene = i;
            break;
        }
    }
    if (first_scene >= argc || paths == 0 || size == 0 || repeat < 1 ||
        repeat > 64) {
        fprintf(stderr, "usage: bench_gi [--paths N] [--size S] [--repeat R] "
                        "[--reachable on|off] SCENE.mgf ...\n");
        return 2;
    }
    printf("# one thread, medians of %d runs; %llu paths (Halton, Russian "
           "roulette), %u x %u render\n",
           repeat, paths, size, size);
    printf("%-14s %7s %8s %5s %6s %6s %7s | %7s %6s %6s %6s %6s %6s %6s "
           "%6s\n",
           "scene", "tris", "paths/s", "rays/", "pass", "bsp", "outside",
           "render", "camera", "direct", "indir", "spec", "caust", "filter",
           "Mrays");
    printf("%-14s %7s %8s %5s %6s %6s %7s | %7s %6s %6s %6s %6s %6s %6s "
           "%6s\n",
           "", "", "", "path", "Mr/s", "Mr/s", "", "s", "s", "s", "s", "s",
           "s", "s", "");
    for (int a = first_scene; a < argc; a++) {
        qmc_scene *s;
        qmc_error_info err;
        if (qmc_scene_load_mgf(&s, argv[a], &err) != QMC_OK) {
            char msg[600];
            qmc_error_format(&err, msg, sizeof msg);
            fprintf(stderr, "bench_gi: %s\n", msg);
            return 1;
        }
        qmc_scene_info info;
        memset(&info, 0, sizeof info);
        info.struct_size = sizeof info;
        qmc_scene_get_info(s, &info);
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = paths;
        o.dn = paths < 10000 ? paths : 10000;
        o.threads = 1;
        o.reachable_area = reachable;
        double t_pass[64], t_bsp[64], t_render[64], t_filter[64];
        double t_phase[5][64], share[64];
        double rays_per_path = 0, render_rays = 0;
        size_t nv, nt;
        const float *xyz = qmc_scene_vertices(s, &nv);
        const uint32_t *tri = qmc_scene_triangles(s, &nt);
        qmc_bsp *bsp = NULL;
        qmc_bsp_create(&bsp, xyz, nv, tri, nt, NULL);
        const size_t nrays = 200000;
        float *normals = malloc(nrays * 3 * sizeof *normals);
        qmc_ray *rays = normals ? surface_rays(s, nrays, normals) : NULL;
        float *img = malloc((size_t)size * size * 3 * sizeof *img);
        for (int r = 0; r < repeat; r++) {
            qmc_gi *g;
            if (qmc_gi_create(&g, s, &o) != QMC_OK) {
                fprintf(stderr, "bench_gi: %s: cannot create the solver\n",
                        argv[a]);
                return 1;
            }
            qmc_gi_report rep;
            memset(&rep, 0, sizeof rep);
            rep.struct_size = sizeof rep;
            double c0 = bench_cpu_now();
            qmc_gi_simulate(g, &rep);
            t_pass[r] = bench_cpu_now() - c0 - rep.seconds_balance;
            rays_per_path = (double)rep.rays / (double)rep.paths;
            qmc_camera cam;
            qmc_camera_default(&cam);
            for (int k = 0; k < 3; k++)
                cam.vp[k] = 0.5 * ((double)info.bounds_min[k] +
                                   info.bounds_max[k]);
            cam.vh = 90;
            cam.vv = 0;
            qmc_gi_render(g, &cam, size, size, img);
            qmc_gi_render_stats rs;
            memset(&rs, 0, sizeof rs);
            rs.struct_size = sizeof rs;
            qmc_gi_render_stats_get(g, &rs);
            t_render[r] = rs.seconds_total;
            t_filter[r] = rs.seconds_indirect_filter;
            t_phase[0][r] = rs.thread_seconds_camera;
            t_phase[1][r] = rs.thread_seconds_direct;
            t_phase[2][r] = rs.thread_seconds_indirect;
            t_phase[3][r] = rs.thread_seconds_specular;
            t_phase[4][r] = rs.thread_seconds_caustics;
            render_rays = (double)rs.rays;
            qmc_gi_destroy(g);
            double t0 = bench_cpu_now();
            qmc_hit h;
            size_t hits = 0;
            for (size_t i = 0; rays && i < nrays; i++) {
                qmc_ray ray = rays[i];
                qmc_ray_offset(rays[i].org, normals + 3 * i, ray.org);
                hits += (size_t)qmc_bsp_intersect(bsp, &ray, &h);
            }
            t_bsp[r] = bench_cpu_now() - t0;
            share[r] = 1.0 - (double)rep.rays / t_pass[r] /
                                 ((double)nrays / t_bsp[r]);
            bench_sink = hits; /* keeps the loop from being optimised out */
        }
        double pass = bench_median(t_pass, repeat), bspt = bench_median(t_bsp, repeat);
        double pass_rate = rays_per_path * (double)paths / pass;
        double bsp_rate = (double)nrays / bspt;
        const char *name = strrchr(argv[a], '/');
        name = name ? name + 1 : argv[a];
        printf("%-14s %7zu %8.0f %5.2f %6.2f %6.2f %6.1f%% | %7.3f", name, nt,
               (double)paths / pass, rays_per_path, pass_rate * 1e-6,
               bsp_rate * 1e-6, 100.0 * bench_median(share, repeat),
               bench_median(t_render, repeat));
        for (int k = 0; k < 5; k++)
            printf(" %6.3f", bench_median(t_phase[k], repeat));
        printf(" %6.3f %6.2f\n", bench_median(t_filter, repeat),
               render_rays * 1e-6);
        free(img);
        free(rays);
        free(normals);
        qmc_bsp_destroy(bsp);
        qmc_scene_destroy(s);
    }
    return 0;
}
