/*
 * qmcgi-render: render an MGF scene with the paper's solver.
 *
 *   qmcgi-render SCENE.mgf -o OUT.{png,hdr} [-x W] [-y H]
 *                [-vp X Y Z] [-vd X Y Z] [-vu X Y Z] [-vh DEG] [-vv DEG]
 *                [--sampler K] [--eps E] [--paths N] [--spp S]
 *                [--threads T] [--report FILE.json] [--exposure X]
 *                [--elements EDGE | --element-count N]
 *                [--indirect elements|photons] [--gather K] [--direct D]
 *
 * View options as in Radiance's rpict. Without -vp the camera stands
 * inside the scene's bounds near the wall behind it, looking along vd. The .hdr
 * output is Radiance RGBE (linear); .png is tone mapped to sRGB (needs
 * libpng at build time; the exposure is automatic unless --exposure is
 * given). A progress bar goes to stderr when it is a
 * terminal. --elements meshes the scene's faces into surface elements
 * of at most EDGE metres, --element-count into about N elements
 * (qmc_scene_remesh); --indirect photons reads the indirect light from
 * the K nearest photons (default 64) instead of the elements; --direct
 * sets the shadow rays per pixel sample (default 1).
 * Exit status: 0 success, 1 failure, 2 usage error.
 *
 * Modules: gi image scene
 */
#define _POSIX_C_SOURCE 200809L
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

static void usage(FILE *f)
{
    fputs("usage: qmcgi-render SCENE.mgf -o OUT.{png,hdr} [-x W] [-y H]\n"
          "         [-vp X Y Z] [-vd X Y Z] [-vu X Y Z] [-vh DEG] [-vv DEG]\n"
          "         [--sampler halton|sobol|faure|drand48|eicg] [--eps E]\n"
          "         [--paths N] [--spp S] [--threads T] [--report FILE.json]\n"
          "         [--exposure X] [--elements EDGE | --element-count N]\n"
          "         [--indirect elements|photons] [--gather K] [--direct D]\n",
          f);
}

static int parse_double(const char *s, double *out)
{
    if (!s)
        return 0;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

static int parse_uint(const char *s, unsigned long long *out)
{
    if (!s || !*s || *s == '-')
        return 0;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end)
        return 0;
    *out = v;
    return 1;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

static int progress(void *user, int phase, uint64_t done, uint64_t total)
{
    (void)user;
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

static int write_report(const char *path, const qmc_gi_report *r,
                        const qmc_gi_render_stats *rs, unsigned effects)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return 0;
    fprintf(f, "{\n  \"paths\": %llu,\n  \"converged\": %s,\n",
            (unsigned long long)r->paths, r->converged ? "true" : "false");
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
    fprintf(f, "  \"seconds\": {\"paths\": %.17g, \"reduce\": %.17g, "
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

int main(int argc, char **argv)
{
    const char *scene_path = NULL, *out = NULL, *report = NULL;
    unsigned long long w = 512, h = 512, threads = 0, paths = 0, spp = 0;
    double eps = -1, exposure = 0, edge = 0;
    unsigned long long element_count = 0, gather = 0, direct = 0;
    qmc_gi_indirect indirect = QMC_GI_INDIRECT_ELEMENTS;
    qmc_camera cam;
    qmc_camera_default(&cam);
    cam.vv = 0;
    int have_vp = 0;
    qmc_seq_kind sampler = QMC_SEQ_HALTON;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        int ok = 1, used = 1;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "-o"))
            ok = (out = v) != NULL;
        else if (!strcmp(a, "-x"))
            ok = parse_uint(v, &w) && w > 0 && w <= 16384;
        else if (!strcmp(a, "-y"))
            ok = parse_uint(v, &h) && h > 0 && h <= 16384;
        else if (!strcmp(a, "-vh"))
            ok = parse_double(v, &cam.vh);
        else if (!strcmp(a, "-vv"))
            ok = parse_double(v, &cam.vv);
        else if (!strcmp(a, "-vp") || !strcmp(a, "-vd") || !strcmp(a, "-vu")) {
            double *t = a[2] == 'p' ? cam.vp : a[2] == 'd' ? cam.vd : cam.vu;
            ok = i + 3 < argc && parse_double(argv[i + 1], &t[0]) &&
                 parse_double(argv[i + 2], &t[1]) &&
                 parse_double(argv[i + 3], &t[2]);
            used = 3;
            have_vp |= a[2] == 'p';
        } else if (!strcmp(a, "--sampler"))
            ok = v && qmc_seq_kind_from_name(v, &sampler) == QMC_OK &&
                 sampler != QMC_SEQ_HAMMERSLEY;
        else if (!strcmp(a, "--eps"))
            ok = parse_double(v, &eps) && eps >= 0;
        else if (!strcmp(a, "--paths"))
            ok = parse_uint(v, &paths) && paths > 0;
        else if (!strcmp(a, "--spp"))
            ok = parse_uint(v, &spp) && spp > 0 && spp <= 4096;
        else if (!strcmp(a, "--threads"))
            ok = parse_uint(v, &threads) && threads <= 256;
        else if (!strcmp(a, "--report"))
            ok = (report = v) != NULL;
        else if (!strcmp(a, "--exposure"))
            ok = parse_double(v, &exposure) && exposure > 0;
        else if (!strcmp(a, "--elements"))
            ok = parse_double(v, &edge) && edge > 0 && !element_count;
        else if (!strcmp(a, "--element-count"))
            ok = parse_uint(v, &element_count) && element_count > 0 &&
                 edge == 0;
        else if (!strcmp(a, "--indirect")) {
            ok = v && (!strcmp(v, "elements") || !strcmp(v, "photons"));
            if (ok)
                indirect = !strcmp(v, "photons") ? QMC_GI_INDIRECT_PHOTONS
                                                 : QMC_GI_INDIRECT_ELEMENTS;
        } else if (!strcmp(a, "--direct"))
            ok = parse_uint(v, &direct) && direct > 0 && direct <= 1024;
        else if (!strcmp(a, "--gather"))
            ok = parse_uint(v, &gather) && gather > 0 && gather <= 4096;
        else if (a[0] == '-') {
            fprintf(stderr, "qmcgi-render: unknown option '%s'\n", a);
            usage(stderr);
            return 2;
        } else if (!scene_path) {
            scene_path = a;
            used = 0;
        } else {
            fprintf(stderr, "qmcgi-render: one scene only ('%s')\n", a);
            return 2;
        }
        if (!ok) {
            fprintf(stderr, "qmcgi-render: option %s needs a valid value\n", a);
            return 2;
        }
        i += used;
    }
    if (!scene_path || !out) {
        usage(stderr);
        return 2;
    }
    int png = ends_with(out, ".png");
    if (!png && !ends_with(out, ".hdr")) {
        fprintf(stderr, "qmcgi-render: -o must end in .png or .hdr\n");
        return 2;
    }

    qmc_error_info err;
    qmc_scene *scene;
    qmc_status st = qmc_scene_load_mgf(&scene, scene_path, &err);
    if (st != QMC_OK) {
        char msg[600];
        qmc_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "qmcgi-render: %s\n", msg);
        return 1;
    }
    if (!have_vp)
        auto_view(scene, &cam);

    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = sampler;
    o.threads = (unsigned)threads;
    if (eps >= 0)
        o.eps = eps;
    if (paths)
        o.max_paths = paths;
    if (spp)
        o.samples_per_pixel = (unsigned)spp;
    if (isatty(fileno(stderr)))
        o.progress = progress;
    o.indirect = indirect;
    if (gather)
        o.gather_photons = (unsigned)gather;
    if (direct)
        o.direct_samples = (unsigned)direct;
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = edge;
    mo.target_elements = (size_t)element_count;
    if (edge > 0 || element_count)
        o.mesh = &mo;
    qmc_gi *g;
    st = qmc_gi_create(&g, scene, &o);
    if (st != QMC_OK) {
        fprintf(stderr, "qmcgi-render: %s: %s\n", scene_path,
                st == QMC_ERR_UNSUPPORTED ? "the scene has no light source"
                                          : qmc_status_string(st));
        qmc_scene_destroy(scene);
        return 1;
    }
    qmc_gi_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    qmc_image *img = NULL;
    st = qmc_gi_simulate(g, &rep);
    if (st == QMC_OK)
        st = qmc_image_create(&img, (uint32_t)w, (uint32_t)h, NULL);
    if (st == QMC_OK)
        st = qmc_gi_render(g, &cam, (uint32_t)w, (uint32_t)h,
                           qmc_image_data(img));
    int rc = 0;
    if (st != QMC_OK) {
        fprintf(stderr, "qmcgi-render: %s\n", qmc_status_string(st));
        rc = 1;
    } else if (png) {
        if (!write_png(out, img, exposure)) {
            fprintf(stderr, "qmcgi-render: cannot write %s\n", out);
            rc = 1;
        }
    } else {
        qmc_image_set_exposure(img, 1.0);
        if (qmc_image_write_hdr(img, out, &err) != QMC_OK) {
            char msg[600];
            qmc_error_format(&err, msg, sizeof msg);
            fprintf(stderr, "qmcgi-render: %s\n", msg);
            rc = 1;
        }
    }
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    qmc_gi_render_stats_get(g, &rs);
    if (rc == 0 && report &&
        !write_report(report, &rep, &rs, qmc_gi_effects(g))) {
        fprintf(stderr, "qmcgi-render: cannot write %s\n", report);
        rc = 1;
    }
    if (rc == 0)
        fprintf(stderr,
                "qmcgi-render: %zu elements, %llu paths (%s), %.2f s "
                "particles, %.2f s render -> %s\n",
                rep.elements, (unsigned long long)rep.paths,
                rep.converged ? "converged" : "budget",
                rep.seconds_paths + rep.seconds_reduce + rep.seconds_balance,
                rs.seconds_total, out);
    qmc_image_destroy(img);
    qmc_gi_destroy(g);
    qmc_scene_destroy(scene);
    return rc;
}
