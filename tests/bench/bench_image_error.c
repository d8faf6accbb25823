/*
 * bench_image_error: time to error of an image against a converged
 * reference (docs/accuracy.md, section "Images"; scripts/image-curves.sh).
 *
 *   bench_image_error SCENE.mgf REF.hdr [REF_ERROR] -x W -y H [view]
 *       [--method solver|path] [--elements EDGE] [--indirect photons]
 *       [--direct D] [--spp S] [--adaptive on|off] [--time S]
 *       [--indirect-rays R] [--buffer N] [--passes P] [--lamps guided|power]
 *       [--reachable on|off] [--eps E] [--paths N]
 *       [--max-indirect-rays R]
 *       [--target-error E] [--surface F] [--seed X] [--threads T]
 *       [--label NAME]
 *
 * Renders by passes (qmc_gi_render_progressive) and, after every pass,
 * reads the image so far (qmc_gi_image_current) and prints one CSV row:
 *   label,seed,pass,seconds,estimated,measured,corrected,noise,bias,
 *   surface,surface_face,paths
 * estimated: the driver's own relative RMSE (noise, bias: its two parts,
 * qmc_gi_image_report; bias nan where not estimated); surface,
 * surface_face: the report's estimated_surface_error and the face it is
 * of (-1: none); paths: the particle paths of the passes so far;
 * measured: the relative RMSE
 * of the luminance against the reference (over the reference's mean),
 * the image rounded to RGBE as the reference is (qmc_rgbe_encode): the
 * rounding of a bright constant, a lamp 100 times the mean, would
 * otherwise count as error (1.8 % of the Cornell box's RMSE);
 * corrected: measured with the reference's own error (REF_ERROR, its
 * estimated relative RMSE, 0 if not given) taken out in quadrature. The
 * time of these comparisons is left out of `seconds`. At the end, lines
 * starting with '#' give the mean luminance of every original face seen
 * whole by 40 pixels or more, against the reference's.
 *
 * SPDX-License-Identifier: MIT
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "qmcgi/gi.h"
#include "qmcgi/image.h"
#include "qmcgi/scene.h"

static double luminance(const float *p)
{
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef struct run {
    const qmc_gi *g;
    const float *ref;
    double ref_mean, ref_error;
    float *cur;
    size_t n;
    const char *label;
    unsigned long long seed;
    double outside;     /* seconds spent here, not in the render         */
} run;

static double relative_rmse(const float *a, const float *ref, size_t n,
                            double ref_mean)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) {
        double d = luminance(a + 3 * i) - luminance(ref + 3 * i);
        s += d * d;
    }
    return sqrt(s / (double)n) / ref_mean;
}

/* img rounded to RGBE precision, in place. */
static void as_rgbe(float *img, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned char e[4];
        qmc_rgbe_encode(img + 3 * i, e);
        qmc_rgbe_decode(e, img + 3 * i);
    }
}

static int on_pass(void *user, int phase, uint64_t done, uint64_t total)
{
    (void)total;
    run *r = user;
    if (phase != 2)
        return 0;
    double t0 = now();
    qmc_gi_image_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    if (qmc_gi_image_report_get(r->g, &rep) != QMC_OK ||
        qmc_gi_image_current(r->g, r->cur, NULL, 3 * r->n) != QMC_OK)
        return 1;
    as_rgbe(r->cur, r->n);
    double m = relative_rmse(r->cur, r->ref, r->n, r->ref_mean);
    double c2 = m * m - r->ref_error * r->ref_error;
    printf("%s,%llu,%llu,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%ld,%llu\n",
           r->label, r->seed, (unsigned long long)done,
           rep.seconds - r->outside, rep.estimated_rmse, m,
           c2 > 0 ? sqrt(c2) : 0.0, rep.estimated_noise, rep.estimated_bias,
           rep.estimated_surface_error,
           rep.surface_face == UINT32_MAX ? -1L : (long)rep.surface_face,
           (unsigned long long)rep.paths);
    fflush(stdout);
    r->outside += now() - t0;
    return 0;
}

/* Per original face seen whole (centre and corners of the pixel) by 40
 * pixels or more: the mean luminance of img and of ref. */
static void face_table(const qmc_gi *g, const qmc_camera *cam, uint32_t w,
                       uint32_t h, const float *img, const float *ref)
{
    const qmc_scene *s = qmc_gi_scene(g);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(s, &info);
    size_t nf = info.face_count;
    double *a = calloc(nf, sizeof *a), *b = calloc(nf, sizeof *b);
    size_t *count = calloc(nf, sizeof *count);
    if (!a || !b || !count)
        goto done;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            static const double at[5][2] = {{0.5, 0.5},   {0.02, 0.02},
                                            {0.98, 0.02}, {0.02, 0.98},
                                            {0.98, 0.98}};
            long f = -1;
            for (int c = 0; c < 5; c++) {
                uint32_t k;
                int front;
                qmc_gi_pick(g, cam, w, h, x + at[c][0], y + at[c][1], &k,
                            &front);
                long fc = k == UINT32_MAX
                              ? -2
                              : (long)qmc_scene_element_get(s, k)->face;
                if (c == 0)
                    f = fc;
                else if (fc != f)
                    f = -2;
            }
            if (f < 0)
                continue;
            size_t i = (size_t)y * w + x;
            a[f] += luminance(img + 3 * i);
            b[f] += luminance(ref + 3 * i);
            count[f]++;
        }
    printf("# face,pixels,image,reference,deviation\n");
    for (size_t f = 0; f < nf; f++)
        if (count[f] >= 40)
            printf("# %zu,%zu,%.6g,%.6g,%+.4f\n", f, count[f],
                   a[f] / count[f], b[f] / count[f], a[f] / b[f] - 1);
done:
    free(a);
    free(b);
    free(count);
}

static int usage(void)
{
    fprintf(stderr,
            "usage: bench_image_error SCENE.mgf REF.hdr [REF_ERROR] -x W -y H\n"
            "  [-vp X Y Z] [-vd X Y Z] [-vu X Y Z] [-vh DEG]\n"
            "  [--method solver|path] [--elements EDGE] [--indirect photons]\n"
            "  [--direct D] [--spp S] [--adaptive on|off] [--time S]\n"
            "  [--indirect-rays R] [--buffer N] [--passes P]\n"
            "  [--lamps guided|power] [--max-indirect-rays R] [--reachable on|off]\n"
            "  [--eps E] [--paths N]\n"
            "  [--target-error E] [--surface F] [--seed X] [--threads T]\n"
            "  [--label NAME]\n");
    return 2;
}

int main(int argc, char **argv)
{
    if (argc < 3)
        return usage();
    const char *scene_path = argv[1], *ref_path = argv[2];
    int i = 3;
    double ref_error = 0;
    if (i < argc && argv[i][0] != '-')
        ref_error = atof(argv[i++]);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.target_error = 0;
    o.max_passes = 65536;
    o.time_budget = 10;
    qmc_camera cam;
    qmc_camera_default(&cam);
    cam.vv = 0;
    uint32_t w = 0, h = 0;
    double edge = 0;
    const char *label = "run";
    for (; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v)
            return usage();
        if (!strcmp(a, "-x"))
            w = (uint32_t)atoi(v);
        else if (!strcmp(a, "-y"))
            h = (uint32_t)atoi(v);
        else if (!strcmp(a, "-vh"))
            cam.vh = atof(v);
        else if (!strcmp(a, "-vp") || !strcmp(a, "-vd") || !strcmp(a, "-vu")) {
            if (i + 3 >= argc)
                return usage();
            double *t = a[2] == 'p' ? cam.vp : a[2] == 'd' ? cam.vd : cam.vu;
            for (int k = 0; k < 3; k++)
                t[k] = atof(argv[i + 1 + k]);
            i += 2;
        } else if (!strcmp(a, "--method"))
            o.method = !strcmp(v, "path") ? QMC_GI_METHOD_PATH
                                          : QMC_GI_METHOD_SOLVER;
        else if (!strcmp(a, "--elements"))
            edge = atof(v);
        else if (!strcmp(a, "--indirect"))
            o.indirect = !strcmp(v, "photons") ? QMC_GI_INDIRECT_PHOTONS
                                               : QMC_GI_INDIRECT_ELEMENTS;
        else if (!strcmp(a, "--direct"))
            o.direct_samples = (unsigned)atoi(v);
        else if (!strcmp(a, "--spp"))
            o.samples_per_pixel = (unsigned)atoi(v);
        else if (!strcmp(a, "--adaptive"))
            o.adaptive_samples = strcmp(v, "off") != 0;
        else if (!strcmp(a, "--indirect-rays"))
            o.indirect_rays = (unsigned)atoi(v);
        else if (!strcmp(a, "--lamps"))
            o.lamps = !strcmp(v, "power") ? QMC_GI_LAMPS_BY_POWER
                                          : QMC_GI_LAMPS_GUIDED;
        else if (!strcmp(a, "--max-indirect-rays"))
            o.max_indirect_rays = (unsigned)atoi(v);
        else if (!strcmp(a, "--eps"))
            o.eps = atof(v);
        else if (!strcmp(a, "--paths"))
            o.max_paths = strtoull(v, NULL, 10);
        else if (!strcmp(a, "--reachable"))
            o.reachable_area = strcmp(v, "off") != 0;
        else if (!strcmp(a, "--buffer"))
            o.buffer_size = (unsigned)atoi(v);
        else if (!strcmp(a, "--passes"))
            o.max_passes = (unsigned)atoi(v);
        else if (!strcmp(a, "--time"))
            o.time_budget = atof(v);
        else if (!strcmp(a, "--target-error"))
            o.target_error = atof(v);
        else if (!strcmp(a, "--surface"))
            o.surface_fraction = atof(v);
        else if (!strcmp(a, "--seed"))
            o.seed = strtoull(v, NULL, 10);
        else if (!strcmp(a, "--threads"))
            o.threads = (unsigned)atoi(v);
        else if (!strcmp(a, "--label"))
            label = v;
        else
            return usage();
        i++;
    }
    if (w == 0 || h == 0)
        return usage();
    qmc_error_info err;
    qmc_scene *scene = NULL;
    qmc_image *ref = NULL;
    if (qmc_scene_load_mgf(&scene, scene_path, &err) != QMC_OK ||
        qmc_image_read_hdr(&ref, ref_path, NULL, &err) != QMC_OK) {
        char msg[600];
        qmc_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "bench_image_error: %s\n", msg);
        qmc_scene_destroy(scene);
        return 1;
    }
    if (qmc_image_width(ref) != w || qmc_image_height(ref) != h) {
        fprintf(stderr, "bench_image_error: the reference is not %u x %u\n", w,
                h);
        return 1;
    }
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = edge;
    if (edge > 0)
        o.mesh = &mo;
    run r;
    memset(&r, 0, sizeof r);
    r.n = (size_t)w * h;
    r.ref = qmc_image_data(ref);
    for (size_t k = 0; k < r.n; k++)
        r.ref_mean += luminance(r.ref + 3 * k);
    r.ref_mean /= (double)r.n;
    r.ref_error = ref_error;
    r.label = label;
    r.seed = (unsigned long long)o.seed;
    r.cur = malloc(3 * r.n * sizeof *r.cur);
    float *img = malloc(3 * r.n * sizeof *img);
    o.progress = on_pass;
    o.progress_user = &r;
    qmc_gi *g = NULL;
    qmc_status st = r.cur && img ? qmc_gi_create(&g, scene, &o)
                                 : QMC_ERR_OUT_OF_MEMORY;
    r.g = g;
    if (st == QMC_OK)
        st = qmc_gi_render_progressive(g, &cam, w, h, img, NULL, NULL);
    if (st == QMC_OK) {
        as_rgbe(img, r.n);
        face_table(g, &cam, w, h, img, r.ref);
    }
    else
        fprintf(stderr, "bench_image_error: %s\n", qmc_status_string(st));
    qmc_gi_destroy(g);
    free(img);
    free(r.cur);
    qmc_image_destroy(ref);
    qmc_scene_destroy(scene);
    return st == QMC_OK ? 0 : 1;
}
