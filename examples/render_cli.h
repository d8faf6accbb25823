/*
 * render_cli.h: the command line, the solver's set-up and the outputs that
 * qmcgi-render and qmcgi-render-mpi share (DESIGN.md section 5), so that
 * the two take the same arguments and write the same files. Included by
 * those two examples only; everything here is static.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_EXAMPLES_RENDER_CLI_H
#define QMCGI_EXAMPLES_RENDER_CLI_H

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <qmcgi/gi.h>
#include <qmcgi/image.h>
#include <qmcgi/scene.h>
#ifdef QMC_EXAMPLE_HAVE_PNG
#include <png.h>
#endif

#include "cli_parse.h"

/* The solver's default element size, a fraction of the scene's
 * diagonal (--elements). */
#define DEFAULT_RELATIVE_EDGE (1.0 / 64)

typedef struct render_args {
    const char *scene_path, *out, *report, *error_image;
    unsigned long long w, h, threads, paths, spp;
    unsigned long long passes, indirect_rays, max_indirect_rays, seed;
    double target_error, time_budget;
    int single_pass; /* one qmc_gi_render, no passes (as the MPI driver) */
    int uniform;     /* --adaptive off                                    */
    unsigned long long element_count, gather, direct, nearest;
    double eps, exposure, edge;
    qmc_gi_indirect indirect;
    qmc_camera cam;
    int have_vp;
    qmc_seq_kind sampler;
    int png; /* -o ends in .png (else .hdr) */
    qmc_gi_lamps lamps;
    qmc_gi_method method;
} render_args;

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s SCENE.mgf -o OUT.{png,hdr} [-x W] [-y H]\n"
            "         [-vp X Y Z] [-vd X Y Z] [-vu X Y Z] [-vh DEG] [-vv DEG]\n"
            "         [--sampler halton|sobol|faure|drand48|eicg] [--eps E]\n"
            "         [--paths N] [--spp S] [--threads T] [--report FILE.json]\n"
            "         [--exposure X] [--elements EDGE|none | --element-count N]\n"
            "         [--indirect elements|photons] [--gather K] [--direct D]\n"
            "         [--photon-nearest K] [--lamps guided|power]\n"
            "         [--method solver|path] [--target-error E] [--time S]\n"
            "         [--passes N] [--single-pass] [--error-image FILE.hdr]\n"
            "         [--indirect-rays N] [--max-indirect-rays N] [--seed X]\n"
            "         [--adaptive on|off]\n",
            prog);
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

/* What the progress line needs: the solver (for the estimate of the
 * passes) and whether the render goes by passes. */
typedef struct progress_state {
    const qmc_gi *g;
    int by_passes;
    double target;
} progress_state;

static int progress(void *user, int phase, uint64_t done, uint64_t total)
{
    const progress_state *ps = user;
    if (ps && ps->by_passes) { /* one line a pass, with the estimate */
        qmc_gi_image_report r;
        memset(&r, 0, sizeof r);
        r.struct_size = sizeof r;
        if (phase != 2 || qmc_gi_image_report_get(ps->g, &r) != QMC_OK)
            return 0;
        if (done < 2)
            fprintf(stderr, "\rpass %3llu  estimated error   --      "
                            "%6.1f s",
                    (unsigned long long)done, r.seconds);
        else
            fprintf(stderr, "\rpass %3llu  estimated error %6.2f %%  "
                            "%6.1f s",
                    (unsigned long long)done, 100.0 * r.estimated_rmse,
                    r.seconds);
        if (ps->target > 0)
            fprintf(stderr, "  (target %.2f %%)", 100.0 * ps->target);
        return 0;
    }
    const char *what = phase ? "render   " : "particles";
    int width = 40, filled = total ? (int)(width * (double)done / total) : 0;
    if (filled > width)
        filled = width;
    fprintf(stderr, "\r%s [%.*s%*s] %3d%%", what, filled,
            "########################################", width - filled, "",
            total ? (int)(100.0 * done / total) : 0);
    if (phase == 1 && done >= total)
        fputc('\n', stderr);
    return 0;
}

static int write_png(const char *path, const qmc_image *img, double exposure)
{
#ifdef QMC_EXAMPLE_HAVE_PNG
    uint32_t w = qmc_image_width(img), h = qmc_image_height(img);
    unsigned char *rgb = malloc((size_t)w * h * 3);
    if (!rgb)
        return 0;
    qmc_tonemap_options t;
    qmc_tonemap_options_default(&t);
    t.op = QMC_TONEMAP_REINHARD;
    if (exposure > 0)
        t.exposure = exposure;
    else
        t.key = 0.18; /* automatic: the image's log-average to middle grey */
    if (qmc_image_tonemap(img, &t, rgb, 0) != QMC_OK) {
        free(rgb);
        return 0;
    }
    FILE *f = fopen(path, "wb");
    png_structp png = f ? png_create_write_struct(PNG_LIBPNG_VER_STRING,
                                                  NULL, NULL, NULL)
                        : NULL;
    png_infop info = png ? png_create_info_struct(png) : NULL;
    int ok = 0;
    if (info && !setjmp(png_jmpbuf(png))) {
        png_init_io(png, f);
        png_set_IHDR(png, info, w, h, 8, PNG_COLOR_TYPE_RGB,
                     PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                     PNG_FILTER_TYPE_DEFAULT);
        png_write_info(png, info);
        for (uint32_t y = 0; y < h; y++)
            png_write_row(png, rgb + (size_t)y * w * 3);
        png_write_end(png, NULL);
        ok = 1;
    }
    if (png)
        png_destroy_write_struct(&png, info ? &info : NULL);
    if (f && fclose(f) != 0)
        ok = 0;
    free(rgb);
    return ok;
#else
    (void)path;
    (void)img;
    (void)exposure;
    fprintf(stderr, "qmcgi-render: built without libpng; write .hdr\n");
    return 0;
#endif
}

/* Parse the command line into *a. Returns -1 to go on, else the exit
 * status (0 after --help, 2 on a usage error, reported on stderr). */
static int parse_args(int argc, char **argv, const char *prog, render_args *a)
{
    memset(a, 0, sizeof *a);
    a->w = 512;
    a->h = 512;
    a->eps = -1;
    a->target_error = -1;
    a->indirect = QMC_GI_INDIRECT_ELEMENTS;
    a->sampler = QMC_SEQ_HALTON;
    qmc_camera_default(&a->cam);
    a->cam.vv = 0;
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        int ok = 1, used = 1;
        if (!strcmp(o, "-h") || !strcmp(o, "--help")) {
            usage(stdout, prog);
            return 0;
        } else if (!strcmp(o, "-o"))
            ok = (a->out = v) != NULL;
        else if (!strcmp(o, "-x"))
            ok = parse_uint(v, &a->w) && a->w > 0 && a->w <= 16384;
        else if (!strcmp(o, "-y"))
            ok = parse_uint(v, &a->h) && a->h > 0 && a->h <= 16384;
        else if (!strcmp(o, "-vh"))
            ok = parse_double(v, &a->cam.vh);
        else if (!strcmp(o, "-vv"))
            ok = parse_double(v, &a->cam.vv);
        else if (!strcmp(o, "-vp") || !strcmp(o, "-vd") || !strcmp(o, "-vu")) {
            double *t = o[2] == 'p' ? a->cam.vp : o[2] == 'd' ? a->cam.vd : a->cam.vu;
            ok = i + 3 < argc && parse_double(argv[i + 1], &t[0]) &&
                 parse_double(argv[i + 2], &t[1]) &&
                 parse_double(argv[i + 3], &t[2]);
            used = 3;
            a->have_vp |= o[2] == 'p';
        } else if (!strcmp(o, "--sampler"))
            ok = v && qmc_seq_kind_from_name(v, &a->sampler) == QMC_OK &&
                 a->sampler != QMC_SEQ_HAMMERSLEY;
        else if (!strcmp(o, "--eps"))
            ok = parse_double(v, &a->eps) && a->eps >= 0;
        else if (!strcmp(o, "--paths"))
            ok = parse_uint(v, &a->paths) && a->paths > 0;
        else if (!strcmp(o, "--spp"))
            ok = parse_uint(v, &a->spp) && a->spp > 0 && a->spp <= 4096;
        else if (!strcmp(o, "--threads"))
            ok = parse_uint(v, &a->threads) && a->threads <= 256;
        else if (!strcmp(o, "--report"))
            ok = (a->report = v) != NULL;
        else if (!strcmp(o, "--exposure"))
            ok = parse_double(v, &a->exposure) && a->exposure > 0;
        else if (!strcmp(o, "--elements") && v && !strcmp(v, "none"))
            a->edge = -1; /* the scene's elements as they are */
        else if (!strcmp(o, "--elements"))
            ok = parse_double(v, &a->edge) && a->edge > 0 && !a->element_count;
        else if (!strcmp(o, "--element-count"))
            ok = parse_uint(v, &a->element_count) && a->element_count > 0 &&
                 a->edge == 0;
        else if (!strcmp(o, "--indirect")) {
            ok = v && (!strcmp(v, "elements") || !strcmp(v, "photons"));
            if (ok)
                a->indirect = !strcmp(v, "photons") ? QMC_GI_INDIRECT_PHOTONS
                                                 : QMC_GI_INDIRECT_ELEMENTS;
        } else if (!strcmp(o, "--direct"))
            ok = parse_uint(v, &a->direct) && a->direct > 0 && a->direct <= 1024;
        else if (!strcmp(o, "--lamps")) {
            ok = v && (!strcmp(v, "guided") || !strcmp(v, "power"));
            if (ok)
                a->lamps = !strcmp(v, "power") ? QMC_GI_LAMPS_BY_POWER
                                               : QMC_GI_LAMPS_GUIDED;
        } else if (!strcmp(o, "--method")) {
            ok = v && (!strcmp(v, "solver") || !strcmp(v, "path"));
            if (ok)
                a->method = !strcmp(v, "path") ? QMC_GI_METHOD_PATH
                                               : QMC_GI_METHOD_SOLVER;
        } else if (!strcmp(o, "--target-error"))
            ok = parse_double(v, &a->target_error) && a->target_error >= 0;
        else if (!strcmp(o, "--time"))
            ok = parse_double(v, &a->time_budget) && a->time_budget > 0;
        else if (!strcmp(o, "--passes"))
            ok = parse_uint(v, &a->passes) && a->passes > 0 &&
                 a->passes <= 65536;
        else if (!strcmp(o, "--single-pass")) {
            a->single_pass = 1;
            used = 0;
        } else if (!strcmp(o, "--error-image"))
            ok = (a->error_image = v) != NULL && ends_with(v, ".hdr");
        else if (!strcmp(o, "--indirect-rays"))
            ok = parse_uint(v, &a->indirect_rays) && a->indirect_rays > 0 &&
                 a->indirect_rays <= 65536;
        else if (!strcmp(o, "--max-indirect-rays"))
            ok = parse_uint(v, &a->max_indirect_rays) &&
                 a->max_indirect_rays > 0 && a->max_indirect_rays <= 1048576;
        else if (!strcmp(o, "--adaptive")) {
            ok = v && (!strcmp(v, "on") || !strcmp(v, "off"));
            a->uniform = ok && !strcmp(v, "off");
        } else if (!strcmp(o, "--seed"))
            ok = parse_uint(v, &a->seed);
        else if (!strcmp(o, "--photon-nearest"))
            ok = parse_uint(v, &a->nearest) && a->nearest <= 4096;
        else if (!strcmp(o, "--gather"))
            ok = parse_uint(v, &a->gather) && a->gather > 0 && a->gather <= 4096;
        else if (o[0] == '-') {
            fprintf(stderr, "%s: unknown option '%s'\n", prog, o);
            usage(stderr, prog);
            return 2;
        } else if (!a->scene_path) {
            a->scene_path = o;
            used = 0;
        } else {
            fprintf(stderr, "%s: one scene only ('%s')\n", prog, o);
            return 2;
        }
        if (!ok) {
            fprintf(stderr, "%s: option %s needs a valid value\n", prog, o);
            return 2;
        }
        i += used;
    }
    if (!a->scene_path || !a->out) {
        usage(stderr, prog);
        return 2;
    }
    a->png = ends_with(a->out, ".png");
    if (!a->png && !ends_with(a->out, ".hdr")) {
        fprintf(stderr, "%s: -o must end in .png or .hdr\n", prog);
        return 2;
    }
    return -1;
}

/* Without -vp: inside the scene's bounds, a tenth of the way from the
 * wall behind the viewer, looking along vd across the scene (an interior
 * view, as most global illumination scenes are rooms). */
static void auto_view(const qmc_scene *s, qmc_camera *cam)
{
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(s, &info);
    double len = sqrt(cam->vd[0] * cam->vd[0] + cam->vd[1] * cam->vd[1] +
                      cam->vd[2] * cam->vd[2]);
    for (int k = 0; k < 3; k++) {
        double lo = info.bounds_min[k], hi = info.bounds_max[k];
        double c = 0.5 * (lo + hi), d = len > 0 ? cam->vd[k] / len : 0;
        cam->vp[k] = c - d * 0.4 * (hi - lo);
    }
}

/* Load the scene (the view placed when -vp is absent). NULL on failure,
 * reported on stderr. */
static qmc_scene *load_scene(render_args *a, const char *prog)
{
    qmc_error_info err;
    qmc_scene *scene = NULL;
    if (qmc_scene_load_mgf(&scene, a->scene_path, &err) != QMC_OK) {
        char msg[600];
        qmc_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "%s: %s\n", prog, msg);
        return NULL;
    }
    if (!a->have_vp)
        auto_view(scene, &a->cam);
    return scene;
}

/* The solver the arguments ask for. NULL on failure, reported. */
static progress_state the_progress;

static qmc_gi *create_solver(const render_args *a, const qmc_scene *scene,
                             int show_progress, const char *prog)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = a->sampler;
    o.threads = (unsigned)a->threads;
    if (a->eps >= 0)
        o.eps = a->eps;
    if (a->paths)
        o.max_paths = a->paths;
    if (a->spp)
        o.samples_per_pixel = (unsigned)a->spp;
    if (show_progress && isatty(fileno(stderr))) {
        o.progress = progress;
        o.progress_user = &the_progress;
    }
    o.indirect = a->indirect;
    if (a->gather)
        o.gather_photons = (unsigned)a->gather;
    if (a->direct)
        o.direct_samples = (unsigned)a->direct;
    o.photon_nearest = (unsigned)a->nearest;
    o.lamps = a->lamps;
    o.method = a->method;
    o.seed = a->seed;
    o.adaptive_samples = !a->uniform;
    if (a->target_error >= 0)
        o.target_error = a->target_error;
    o.time_budget = a->time_budget;
    if (a->passes)
        o.max_passes = (unsigned)a->passes;
    if (a->indirect_rays)
        o.indirect_rays = (unsigned)a->indirect_rays;
    if (a->max_indirect_rays)
        o.max_indirect_rays = (unsigned)a->max_indirect_rays;
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = a->edge > 0 ? a->edge : 0;
    mo.target_elements = (size_t)a->element_count;
    if (a->edge > 0 || a->element_count)
        o.mesh = &mo;
    /* By default the solver's elements are at most 1/64 of the scene's
     * diagonal: on the Cornell box that brings every surface within
     * 0.2 % of the path-traced reference, where one element per face is
     * off by up to 88 % (docs/accuracy.md, "Images"). */
    if (a->edge == 0 && !a->element_count &&
        a->method == QMC_GI_METHOD_SOLVER &&
        a->indirect == QMC_GI_INDIRECT_ELEMENTS) {
        mo.relative_edge = DEFAULT_RELATIVE_EDGE;
        o.mesh = &mo;
    }
    qmc_gi *g = NULL;
    qmc_status st = qmc_gi_create(&g, scene, &o);
    the_progress.g = g;
    the_progress.by_passes = !a->single_pass;
    the_progress.target = o.target_error;
    if (st != QMC_OK)
        fprintf(stderr, "%s: %s: %s\n", prog, a->scene_path,
                st == QMC_ERR_UNSUPPORTED ? "the scene has no light source"
                                          : qmc_status_string(st));
    return g;
}

/* A hash of every element's L_Ak, both sides, bit for bit (FNV-1a over
 * the doubles' bytes): equal hashes mean equal solutions. */
static uint64_t solution_hash(const qmc_gi *g)
{
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(qmc_gi_scene(g), &info);
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t k = 0; k < info.element_count; k++)
        for (int side = 0; side < 2; side++) {
            double L[3];
            if (qmc_gi_element_side_radiance(g, k, side, L) != QMC_OK)
                continue;
            const unsigned char *b = (const unsigned char *)L;
            for (size_t i = 0; i < sizeof L; i++)
                h = (h ^ b[i]) * 0x100000001b3ULL;
        }
    return h;
}

/* Write the image as -o asks. 1 on success, else 0, reported. */
static int write_image(const render_args *a, qmc_image *img, const char *prog)
{
    if (a->png) {
        if (write_png(a->out, img, a->exposure))
            return 1;
        fprintf(stderr, "%s: cannot write %s\n", prog, a->out);
        return 0;
    }
    qmc_error_info err;
    qmc_image_set_exposure(img, 1.0);
    if (qmc_image_write_hdr(img, a->out, &err) == QMC_OK)
        return 1;
    char msg[600];
    qmc_error_format(&err, msg, sizeof msg);
    fprintf(stderr, "%s: %s\n", prog, msg);
    return 0;
}

/* "key": value, or null when the value is not finite (JSON has neither
 * infinities nor NaN). */
static void json_number(FILE *f, const char *key, double v)
{
    if (isfinite(v))
        fprintf(f, "  \"%s\": %.17g,\n", key, v);
    else
        fprintf(f, "  \"%s\": null,\n", key);
}

/* The JSON report of --report: what the pass and the render did, and the
 * solution's hash; with ir (a render by passes) the passes, the estimated
 * error and why they stopped. "seconds" is the wall clock of the work,
 * "seconds_by_phase" splits the last particle pass and render. 1 on
 * success. */
static int write_report(const char *path, const qmc_gi *g,
                        const qmc_gi_report *r, const qmc_gi_render_stats *rs,
                        int ranks, const qmc_gi_image_report *ir,
                        qmc_gi_method method)
{
    unsigned effects = qmc_gi_effects(g);
    FILE *f = fopen(path, "w");
    if (!f)
        return 0;
    fprintf(f, "{\n  \"paths\": %llu,\n  \"converged\": %s,\n",
            (unsigned long long)r->paths, r->converged ? "true" : "false");
    fprintf(f, "  \"ranks\": %d,\n  \"solution_hash\": \"%016llx\",\n", ranks,
            (unsigned long long)solution_hash(g));
    fprintf(f, "  \"effects\": {\"emission\": %s, \"direct\": %s, "
               "\"indirect\": %s, \"specular\": %s, \"caustics\": %s, "
               "\"photons\": %s, \"transmission\": %s},\n",
            effects & QMC_GI_EMISSION ? "true" : "false",
            effects & QMC_GI_DIRECT ? "true" : "false",
            effects & QMC_GI_INDIRECT ? "true" : "false",
            effects & QMC_GI_SPECULAR ? "true" : "false",
            effects & QMC_GI_CAUSTICS ? "true" : "false",
            effects & QMC_GI_PHOTONS ? "true" : "false",
            effects & QMC_GI_TRANSMISSION ? "true" : "false");
    fprintf(f, "  \"indirect\": \"%s\",\n  \"elements\": %zu,\n"
               "  \"element_max_edge\": %.17g,\n",
            effects & QMC_GI_GATHER ? "photons" : "elements", r->elements,
            r->element_max_edge);
    fprintf(f, "  \"delta\": [");
    for (size_t i = 0; i < r->delta_count; i++)
        fprintf(f, "%s%.17g", i ? ", " : "", r->delta[i]);
    fprintf(f, "],\n  \"rays\": %llu,\n  \"hits\": %llu,\n"
               "  \"photons\": %llu,\n  \"caustic_photons\": %llu,\n",
            (unsigned long long)r->rays, (unsigned long long)r->hits,
            (unsigned long long)r->photons,
            (unsigned long long)r->caustic_photons);
    double seconds = ir ? ir->seconds
                        : r->seconds_paths + r->seconds_reduce +
                              r->seconds_balance + rs->seconds_total;
    fprintf(f, "  \"method\": \"%s\",\n",
            method == QMC_GI_METHOD_PATH ? "path" : "solver");
    if (ir) {
        static const char *why[] = {"running", "target", "time", "passes",
                                    "bias"};
        fprintf(f, "  \"passes\": %u,\n  \"stop\": \"%s\",\n",
                ir->passes, why[ir->stop < 5 ? ir->stop : 0]);
        json_number(f, "estimated_rmse", ir->estimated_rmse);
        json_number(f, "estimated_noise", ir->estimated_noise);
        json_number(f, "estimated_bias", ir->estimated_bias);
        fprintf(f, "  \"mean_luminance\": %.17g,\n  \"paths_all_passes\": "
                   "%llu,\n",
                ir->mean_luminance, (unsigned long long)ir->paths);
    } else {
        fprintf(f, "  \"passes\": 1,\n  \"estimated_rmse\": null,\n");
    }
    fprintf(f, "  \"seconds\": %.17g,\n", seconds);
    fprintf(f, "  \"seconds_by_phase\": {\"paths\": %.17g, \"reduce\": %.17g, "
               "\"balance\": %.17g, \"render\": %.17g, "
               "\"render_filter\": %.17g},\n",
            r->seconds_paths, r->seconds_reduce, r->seconds_balance,
            rs->seconds_total, rs->seconds_indirect_filter);
    fprintf(f, "  \"render_thread_seconds\": {\"camera\": %.17g, "
               "\"direct\": %.17g, \"indirect\": %.17g, "
               "\"specular\": %.17g, \"caustics\": %.17g},\n",
            rs->thread_seconds_camera, rs->thread_seconds_direct,
            rs->thread_seconds_indirect, rs->thread_seconds_specular,
            rs->thread_seconds_caustics);
    fprintf(f, "  \"render_rays\": %llu,\n  \"render_indirect_rays\": %llu\n}\n",
            (unsigned long long)rs->rays,
            (unsigned long long)rs->indirect_rays);
    return fclose(f) == 0;
}

#endif
