/*
 * render_cli.h: the command line, the solver's set-up and the outputs that
 * qmcgi-render and qmcgi-render-mpi share (DESIGN.md section 5), so that
 * the two take the same arguments and write the same files. Included by
 * those two examples only; everything here is static.
 *
 * Order of work: every argument, the view and the output paths are
 * checked before the scene is read (a typo costs no render); then the
 * scene is loaded with its warnings on stderr, the default view is chosen
 * when none is given (view_choose), the solver is built and the image
 * rendered.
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
#include <sys/stat.h>
#include <unistd.h>

#include <qmcgi/bsp.h>
#include <qmcgi/gi.h>
#include <qmcgi/image.h>
#include <qmcgi/scene.h>
#include <qmcgi/seq.h>
#ifdef QMC_EXAMPLE_HAVE_PNG
#include <png.h>
#endif

#include "cli_parse.h"

/* The solver's default element size, a fraction of the scene's
 * diagonal (--elements). */
#define DEFAULT_RELATIVE_EDGE (1.0 / 64)
/* The default horizontal view angles of the chosen views, degrees: wide
 * enough inside a room to see two walls, narrower for an object. */
#define VIEW_INSIDE_VH 60.0
#define VIEW_OUTSIDE_VH 45.0

typedef struct render_args {
    const char *prog, *scene_path, *out, *report, *error_image;
    unsigned long long w, h, threads, paths, spp;
    unsigned long long passes, indirect_rays, max_indirect_rays, seed;
    double target_error, time_budget, surface_fraction;
    int single_pass; /* one qmc_gi_render, no passes (as the MPI driver) */
    int uniform;     /* --adaptive off                                    */
    int whole_area;  /* --reachable off                                   */
    unsigned long long element_count, gather, direct, nearest;
    double eps, exposure, edge;
    qmc_gi_indirect indirect;
    qmc_camera cam;
    int have_vp, have_vd, have_vu, have_vh, have_vv;
    qmc_seq_kind sampler;
    qmc_scramble scramble;
    char sampler_name[32];
    int png; /* -o ends in .png (else .hdr) */
    qmc_gi_lamps lamps;
    qmc_gi_method method;
    cli_scale unit;  /* an OBJ/PLY scene's unit (--unit, --scale)        */
    int quiet;   /* --quiet: no loader warnings                          */
    int dry_run; /* --dry-run: check, load, print the view, stop         */
    /* filled on the way */
    char view_how[200];       /* how the view was found (stderr, report) */
    size_t warnings;          /* the loader's warnings, all of them      */
    size_t triangles, scene_elements, emitters;
    double coverage;          /* pixels whose centre sees geometry       */
    double exposure_used;     /* the PNG's exposure                      */
    qmc_gi_options gi;        /* what the solver was given               */
} render_args;

/* The options, in the order --help lists them. A new option is a row
 * here and a case in apply_option. */
enum {
    OPT_OUT = 1, OPT_W, OPT_H, OPT_UNIT, OPT_SCALE, OPT_VP, OPT_VD, OPT_VU,
    OPT_VH, OPT_VV,
    OPT_METHOD, OPT_SAMPLER, OPT_SEED, OPT_EPS, OPT_PATHS, OPT_SPP,
    OPT_DIRECT, OPT_INDIRECT_RAYS, OPT_MAX_INDIRECT_RAYS, OPT_INDIRECT,
    OPT_GATHER, OPT_NEAREST,
    OPT_LAMPS, OPT_ELEMENTS, OPT_ELEMENT_COUNT, OPT_TARGET, OPT_SURFACE, OPT_TIME,
    OPT_PASSES, OPT_SINGLE_PASS, OPT_ADAPTIVE, OPT_REACHABLE, OPT_ERROR_IMAGE,
    OPT_EXPOSURE, OPT_THREADS, OPT_REPORT, OPT_QUIET, OPT_DRY_RUN,
    OPT_HELP, OPT_VERSION
};

static const cli_option render_options[] = {
    {OPT_OUT, "-o", "--output", 1, "FILE",
     "the image to write, by its extension: FILE.hdr (Radiance RGBE, "
     "linear radiance, with rpict's VIEW= line), FILE.pfm (float), "
     "FILE.exr (OpenEXR, when built with it) or FILE.png (8-bit sRGB, "
     "tone mapped). Required. Its directory must exist and be writable."},
    {OPT_W, "-x", NULL, 1, "W", "image width in pixels, 1..16384 "
     "(default 512); W x H at most 134217728 pixels"},
    {OPT_H, "-y", NULL, 1, "H", "image height in pixels, 1..16384 "
     "(default 512)"},
    {OPT_UNIT, "--unit", NULL, 1, CLI_UNIT_METAVAR, CLI_UNIT_HELP},
    {OPT_SCALE, "--scale", NULL, 1, "S", CLI_SCALE_HELP},
    {OPT_VP, "-vp", NULL, 3, "X Y Z",
     "view point, metres, as Radiance's rpict. Without -vp, -vd and -vu "
     "the view is chosen from the scene (see VIEW below) and printed"},
    {OPT_VD, "-vd", NULL, 3, "X Y Z",
     "view direction, not zero. With -vd alone the view point is placed "
     "inside the scene's bounds a tenth of the way from the wall behind"},
    {OPT_VU, "-vu", NULL, 3, "X Y Z",
     "view up vector, not parallel to -vd (default: the scene's up axis, "
     "or 0 0 1 with -vp)"},
    {OPT_VH, "-vh", NULL, 1, "DEG", "horizontal view angle, degrees, in "
     "(0, 180) (default 60 inside a room, 45 for an object or with -vp)"},
    {OPT_VV, "-vv", NULL, 1, "DEG", "vertical view angle, degrees, in "
     "(0, 180) (default: from -vh and the aspect ratio W:H)"},
    {OPT_METHOD, "--method", NULL, 1, "solver|path",
     "solver: Keller's particle pass and rendering (default); path: the "
     "reference path tracer"},
    {OPT_SAMPLER, "--sampler", NULL, 1, "KIND[:SCRAMBLE]",
     "the particle pass's sequence: halton (default, the paper's), sobol, "
     "faure, drand48, eicg; SCRAMBLE none (default), digit or owen "
     "(Halton, Faure, Sobol'), e.g. sobol:owen"},
    {OPT_SEED, "--seed", NULL, 1, "X",
     "seed of the scrambling and of the Monte Carlo samplers, 0..2^64-1 "
     "(default 0)"},
    {OPT_EPS, "--eps", NULL, 1, "E", "stop the particle pass once Delta "
     "stays below E, >= 0; 0 runs --paths paths (default 0.002)"},
    {OPT_PATHS, "--paths", NULL, 1, "N",
     "most paths of the particle pass, >= 1 (default 1000000)"},
    {OPT_SPP, "--spp", NULL, 1, "S",
     "samples per pixel, 1..4096 (default 4); the path tracer's paths "
     "per pixel and pass"},
    {OPT_DIRECT, "--direct", NULL, 1, "D",
     "shadow rays per pixel sample, 1..1024 (default 1); 16 takes most "
     "speckle out of the direct light"},
    {OPT_INDIRECT_RAYS, "--indirect-rays", NULL, 1, "N",
     "rays a pixel's indirect term averages, 1..65536 (default 81)"},
    {OPT_MAX_INDIRECT_RAYS, "--max-indirect-rays", NULL, 1, "N",
     "with --adaptive on, the most rays a pixel's indirect term averages "
     "in a pass: from the third pass, pixels whose indirect term varied "
     "most get up to N, 1..1048576 (default 1296)"},
    {OPT_INDIRECT, "--indirect", NULL, 1, "elements|photons",
     "where the indirect light is read: the surface elements' L_Ak "
     "(default) or the photon map"},
    {OPT_GATHER, "--gather", NULL, 1, "K",
     "photons per estimate with --indirect photons, 1..4096 (default 64)"},
    {OPT_NEAREST, "--photon-nearest", NULL, 1, "K",
     "the specular photon estimate from the K nearest photons, 0..4096; "
     "0 takes all in the ball (default); 64 gives steadier caustics"},
    {OPT_LAMPS, "--lamps", NULL, 1, "guided|power",
     "how shadow rays pick a lamp: guided by the particle pass (default) "
     "or by power alone"},
    {OPT_ELEMENTS, "--elements", NULL, 1, "EDGE|none",
     "mesh the faces into elements of at most EDGE metres (> 0), or none: "
     "the scene's faces as they are (default: 1/64 of the scene's "
     "diagonal with the solver's elements, else none)"},
    {OPT_ELEMENT_COUNT, "--element-count", NULL, 1, "N",
     "mesh into about N elements, >= 1 (not with --elements)"},
    {OPT_TARGET, "--target-error", NULL, 1, "E",
     "render by passes until the estimated relative RMSE is at most E, "
     ">= 0; 0: no target (default 0.015)"},
    {OPT_SURFACE, "--surface", NULL, 1, "F",
     "with a target E, also hold the mean of every surface that fills "
     "1/256 of the image to a standard error of at most F E, >= 0; 0: the "
     "image's estimate alone (default 0.25)"},
    {OPT_TIME, "--time", NULL, 1, "S",
     "stop the passes after S seconds, > 0 (default: no limit)"},
    {OPT_PASSES, "--passes", NULL, 1, "N",
     "most passes, 1..65536 (default 256)"},
    {OPT_SINGLE_PASS, "--single-pass", NULL, 0, NULL,
     "one render with a fixed randomisation, no error estimate (as "
     "qmcgi-render-mpi)"},
    {OPT_ADAPTIVE, "--adaptive", NULL, 1, "on|off",
     "more samples where pixels vary most, from the second pass (default "
     "on)"},
    {OPT_REACHABLE, "--reachable", NULL, 1, "on|off",
     "on: an element's light is the mean over the part of it that light "
     "can reach, leaving out what lies under a block or in a thin gap "
     "behind a lamp (no light leaks there); off: over its whole area, as "
     "in the paper (default on)"},
    {OPT_ERROR_IMAGE, "--error-image", NULL, 1, "FILE.hdr",
     "also write the per-pixel standard error of the passes"},
    {OPT_EXPOSURE, "--exposure", NULL, 1, "X",
     "PNG exposure, a linear scale > 0 (default: automatic, the "
     "log-average luminance of the pixels that see geometry to middle "
     "grey)"},
    {OPT_THREADS, "--threads", NULL, 1, "T",
     "worker threads, 0..256; 0: one per online CPU (default)"},
    {OPT_REPORT, "--report", NULL, 1, "FILE.json",
     "write a JSON report: every input (scene, view, size, sampler, seed, "
     "quality options, threads, library version, counts, warnings) and "
     "what the render did"},
    {OPT_QUIET, "--quiet", "-q", 0, NULL,
     "do not print the scene loader's warnings (they are still counted)"},
    {OPT_DRY_RUN, "--dry-run", NULL, 0, NULL,
     "check the arguments, load the scene, print the view and the scene's "
     "counts, and stop without rendering"},
    {OPT_HELP, "--help", "-h", 0, NULL, "print this help and exit"},
    {OPT_VERSION, "--version", NULL, 0, NULL,
     "print the program's and the library's version and exit"},
};

#define RENDER_SYNOPSIS                                                       \
    "SCENE.{mgf,obj,ply} -o OUT.{png,hdr,pfm,exr} [OPTIONS]"

static const char render_about[] =
    "Render a scene (MGF, OBJ+MTL or PLY) with the global illumination "
    "solver of Keller (1996) or with a path tracer. The image is rendered "
    "by passes until its estimated error reaches --target-error, or "
    "--time or --passes "
    "end it; a line on stderr (when it is a terminal) shows the estimate "
    "after every pass. Loader warnings go to stderr as "
    "file:line:column: warning: text.";

static const char render_footer[] =
    "VIEW: without -vp, -vd and -vu the view is chosen from the scene. "
    "The up axis is the one the light sources lie towards (lamps hang "
    "from ceilings); when they do not tell, it is +Z, the convention of "
    "Radiance and MGF. When, from some point inside the scene's bounds, "
    "rays meet the front of a surface in nearly every direction, the scene "
    "is a room: the view stands inside it near a wall and looks across, "
    "horizontally, or, when the room has an open side (the Cornell box), "
    "stands outside that side looking in. Otherwise the scene is an "
    "object, seen from outside and from above at 30 or 60 degrees, framed "
    "to fill the image. Of the candidate views the one whose rays meet "
    "most geometry wins. The view is printed on stderr as "
    "-vp/-vd/-vu/-vh/-vv flags, to be given back or edited, and written "
    "to the report.\n"
    "Exit status: 0 success, 1 failure, 2 usage error.";

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

/* "sobol:owen" into kind and scramble. 1 on success. */
static int parse_sampler(const char *v, qmc_seq_kind *kind,
                         qmc_scramble *scramble)
{
    char name[32];
    const char *colon = strchr(v, ':');
    size_t n = colon ? (size_t)(colon - v) : strlen(v);
    if (n == 0 || n >= sizeof name)
        return 0;
    memcpy(name, v, n);
    name[n] = '\0';
    *scramble = QMC_SCRAMBLE_NONE;
    if (qmc_seq_kind_from_name(name, kind) != QMC_OK ||
        *kind == QMC_SEQ_HAMMERSLEY)
        return 0;
    if (colon && qmc_scramble_from_name(colon + 1, scramble) != QMC_OK)
        return 0;
    /* the sequence module knows which kinds have which scrambles */
    qmc_seq_options so;
    qmc_seq_options_default(&so);
    so.scramble = *scramble;
    qmc_seq *s = NULL;
    if (qmc_seq_create(&s, *kind, 1, &so) != QMC_OK)
        return 0;
    qmc_seq_destroy(s);
    return 1;
}

static int parse_vec3(const char **v, double out[3])
{
    return parse_double(v[0], &out[0]) && parse_double(v[1], &out[1]) &&
           parse_double(v[2], &out[2]);
}

/* One option's values into *a. 1 on success, else 0 after a message
 * that names the option and its valid values. */
static int apply_option(render_args *a, const char *prog, int id,
                        const cli_option *o, const char **v)
{
    unsigned long long u = 0;
    double d = 0;
    const char *why = NULL;
    switch (id) {
    case OPT_OUT:
        a->out = v[0];
        break;
    case OPT_UNIT:
    case OPT_SCALE:
        why = cli_scene_scale(id == OPT_UNIT, v[0], o, &a->unit);
        break;
    case OPT_W:
    case OPT_H:
        if (!parse_uint(v[0], &u) || u < 1 || u > 16384)
            why = "must be a whole number of pixels, 1..16384";
        else if (id == OPT_W)
            a->w = u;
        else
            a->h = u;
        break;
    case OPT_VP:
    case OPT_VD:
    case OPT_VU: {
        double t[3];
        if (!parse_vec3(v, t)) {
            why = "must be three finite numbers";
            break;
        }
        if (id != OPT_VP && t[0] == 0 && t[1] == 0 && t[2] == 0) {
            why = "must not be the zero vector";
            break;
        }
        memcpy(id == OPT_VP ? a->cam.vp : id == OPT_VD ? a->cam.vd
                                                        : a->cam.vu,
               t, sizeof t);
        *(id == OPT_VP ? &a->have_vp : id == OPT_VD ? &a->have_vd
                                                     : &a->have_vu) = 1;
        break;
    }
    case OPT_VH:
    case OPT_VV:
        if (!parse_double(v[0], &d) || !(d > 0 && d < 180))
            why = "must be an angle in degrees, in (0, 180)";
        else if (id == OPT_VH) {
            a->cam.vh = d;
            a->have_vh = 1;
        } else {
            a->cam.vv = d;
            a->have_vv = 1;
        }
        break;
    case OPT_METHOD:
        if (!strcmp(v[0], "solver") || !strcmp(v[0], "path"))
            a->method = !strcmp(v[0], "path") ? QMC_GI_METHOD_PATH
                                              : QMC_GI_METHOD_SOLVER;
        else
            why = "must be solver or path";
        break;
    case OPT_SAMPLER:
        if (!parse_sampler(v[0], &a->sampler, &a->scramble))
            why = "must be halton, sobol, faure, drand48 or eicg, the "
                  "first three optionally with :none, :digit or :owen";
        else
            snprintf(a->sampler_name, sizeof a->sampler_name, "%s", v[0]);
        break;
    case OPT_SEED:
        if (!parse_uint(v[0], &a->seed))
            why = "must be a whole number, 0..18446744073709551615";
        break;
    case OPT_EPS:
        if (!parse_double(v[0], &a->eps) || a->eps < 0)
            why = "must be a number >= 0";
        break;
    case OPT_PATHS:
        if (!parse_uint(v[0], &a->paths) || a->paths < 1)
            why = "must be a whole number >= 1";
        break;
    case OPT_SPP:
        if (!parse_uint(v[0], &a->spp) || a->spp < 1 || a->spp > 4096)
            why = "must be a whole number, 1..4096";
        break;
    case OPT_DIRECT:
        if (!parse_uint(v[0], &a->direct) || a->direct < 1 ||
            a->direct > 1024)
            why = "must be a whole number, 1..1024";
        break;
    case OPT_INDIRECT_RAYS:
        if (!parse_uint(v[0], &a->indirect_rays) || a->indirect_rays < 1 ||
            a->indirect_rays > 65536)
            why = "must be a whole number, 1..65536";
        break;
    case OPT_MAX_INDIRECT_RAYS:
        if (!parse_uint(v[0], &a->max_indirect_rays) ||
            a->max_indirect_rays < 1 || a->max_indirect_rays > 1048576)
            why = "must be a whole number, 1..1048576";
        break;
    case OPT_INDIRECT:
        if (!strcmp(v[0], "elements") || !strcmp(v[0], "photons"))
            a->indirect = !strcmp(v[0], "photons") ? QMC_GI_INDIRECT_PHOTONS
                                                   : QMC_GI_INDIRECT_ELEMENTS;
        else
            why = "must be elements or photons";
        break;
    case OPT_GATHER:
        if (!parse_uint(v[0], &a->gather) || a->gather < 1 ||
            a->gather > 4096)
            why = "must be a whole number, 1..4096";
        break;
    case OPT_NEAREST:
        if (!parse_uint(v[0], &a->nearest) || a->nearest > 4096)
            why = "must be a whole number, 0..4096";
        break;
    case OPT_LAMPS:
        if (!strcmp(v[0], "guided") || !strcmp(v[0], "power"))
            a->lamps = !strcmp(v[0], "power") ? QMC_GI_LAMPS_BY_POWER
                                              : QMC_GI_LAMPS_GUIDED;
        else
            why = "must be guided or power";
        break;
    case OPT_ELEMENTS:
        if (a->element_count)
            why = "cannot be given with --element-count";
        else if (!strcmp(v[0], "none"))
            a->edge = -1; /* the scene's elements as they are */
        else if (!parse_double(v[0], &a->edge) || !(a->edge > 0))
            why = "must be an edge length in metres > 0, or none";
        break;
    case OPT_ELEMENT_COUNT:
        if (a->edge != 0)
            why = "cannot be given with --elements";
        else if (!parse_uint(v[0], &a->element_count) ||
                 a->element_count < 1)
            why = "must be a whole number >= 1";
        break;
    case OPT_TARGET:
        if (!parse_double(v[0], &a->target_error) || a->target_error < 0)
            why = "must be a relative error >= 0 (0: no target)";
        break;
    case OPT_SURFACE:
        if (!parse_double(v[0], &a->surface_fraction) ||
            !(a->surface_fraction >= 0) || !isfinite(a->surface_fraction))
            why = "must be a fraction of the target >= 0 (0: no surface test)";
        break;
    case OPT_TIME:
        if (!parse_double(v[0], &a->time_budget) || !(a->time_budget > 0))
            why = "must be a number of seconds > 0";
        break;
    case OPT_PASSES:
        if (!parse_uint(v[0], &a->passes) || a->passes < 1 ||
            a->passes > 65536)
            why = "must be a whole number, 1..65536";
        break;
    case OPT_SINGLE_PASS:
        a->single_pass = 1;
        break;
    case OPT_ADAPTIVE:
        if (!strcmp(v[0], "on") || !strcmp(v[0], "off"))
            a->uniform = !strcmp(v[0], "off");
        else
            why = "must be on or off";
        break;
    case OPT_REACHABLE:
        if (!strcmp(v[0], "on") || !strcmp(v[0], "off"))
            a->whole_area = !strcmp(v[0], "off");
        else
            why = "must be on or off";
        break;
    case OPT_ERROR_IMAGE:
        if (!ends_with(v[0], ".hdr"))
            why = "must name a .hdr file";
        else
            a->error_image = v[0];
        break;
    case OPT_EXPOSURE:
        if (!parse_double(v[0], &a->exposure) || !(a->exposure > 0))
            why = "must be a linear scale > 0";
        break;
    case OPT_THREADS:
        if (!parse_uint(v[0], &a->threads) || a->threads > 256)
            why = "must be a whole number, 0..256 (0: one per CPU)";
        break;
    case OPT_REPORT:
        a->report = v[0];
        break;
    case OPT_QUIET:
        a->quiet = 1;
        break;
    case OPT_DRY_RUN:
        a->dry_run = 1;
        break;
    default:
        why = "is not handled";
        break;
    }
    if (why)
        cli_bad_value(prog, o, v, why);
    return why == NULL;
}

/* The file `path` can be written: it is a writable file that is not a
 * directory, or it does not exist in a writable directory. 1 if so, else
 * 0 after a message naming `opt`. */
static int check_writable(const char *prog, const char *opt,
                          const char *path)
{
    struct stat st;
    if (stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode)) {
            fprintf(stderr, "%s: %s %s: is a directory\n", prog, opt, path);
            return 0;
        }
        if (access(path, W_OK) != 0) {
            fprintf(stderr, "%s: %s %s: cannot be written: %s\n", prog, opt,
                    path, strerror(errno));
            return 0;
        }
        return 1;
    }
    char dir[4096];
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: %s %s: directory %s does not exist\n", prog,
                opt, path, dir);
        return 0;
    }
    if (access(dir, W_OK | X_OK) != 0) {
        fprintf(stderr, "%s: %s %s: directory %s is not writable\n", prog,
                opt, path, dir);
        return 0;
    }
    return 1;
}

/* The camera's frame as the renderer builds it (rpict's): 1 and the unit
 * direction, right and up vectors, else 0 (zero vd, vu parallel to it). */
static int view_frame(const qmc_camera *c, double d[3], double r[3],
                      double u[3])
{
    double n = sqrt(c->vd[0] * c->vd[0] + c->vd[1] * c->vd[1] +
                    c->vd[2] * c->vd[2]);
    if (!(n > 0))
        return 0;
    for (int k = 0; k < 3; k++)
        d[k] = c->vd[k] / n;
    r[0] = d[1] * c->vu[2] - d[2] * c->vu[1];
    r[1] = d[2] * c->vu[0] - d[0] * c->vu[2];
    r[2] = d[0] * c->vu[1] - d[1] * c->vu[0];
    double m = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    double vu_len = sqrt(c->vu[0] * c->vu[0] + c->vu[1] * c->vu[1] +
                         c->vu[2] * c->vu[2]);
    /* parallel within about 0.06 degrees: no usable frame */
    if (!(m > 1e-3 * vu_len))
        return 0;
    for (int k = 0; k < 3; k++)
        r[k] /= m;
    u[0] = r[1] * d[2] - r[2] * d[1];
    u[1] = r[2] * d[0] - r[0] * d[2];
    u[2] = r[0] * d[1] - r[1] * d[0];
    return 1;
}

/* Parse the command line into *a and check all of it, the view and the
 * output paths included, before anything is loaded. Returns -1 to go on,
 * else the exit status (0 after --help or --version, 2 on a usage error,
 * reported on stderr). */
static int parse_args(int argc, char **argv, const char *prog, render_args *a)
{
    memset(a, 0, sizeof *a);
    a->prog = prog;
    a->w = 512;
    a->h = 512;
    a->eps = -1;
    a->target_error = -1;
    a->surface_fraction = -1;
    a->indirect = QMC_GI_INDIRECT_ELEMENTS;
    a->sampler = QMC_SEQ_HALTON;
    a->scramble = QMC_SCRAMBLE_NONE;
    a->unit.scale = 1.0;
    snprintf(a->sampler_name, sizeof a->sampler_name, "halton");
    qmc_camera_default(&a->cam);
    a->cam.vv = 0;
    size_t nopts = sizeof render_options / sizeof render_options[0];
    cli_parser p;
    cli_init(&p, argc, argv, prog, render_options, nopts);
    const char *v[3];
    const cli_option *o;
    int id;
    while ((id = cli_next(&p, v, &o)) != CLI_END) {
        if (id == CLI_ERROR)
            return 2;
        if (id == OPT_HELP) {
            cli_help(stdout, prog, RENDER_SYNOPSIS, render_about,
                     render_options, nopts, render_footer);
            return 0;
        }
        if (id == OPT_VERSION) {
            cli_version(stdout, prog);
            return 0;
        }
        if (id == CLI_POSITIONAL) {
            if (a->scene_path) {
                fprintf(stderr, "%s: one scene only ('%s' and '%s')\n", prog,
                        a->scene_path, v[0]);
                return 2;
            }
            a->scene_path = v[0];
        } else if (!apply_option(a, prog, id, o, v)) {
            return 2;
        }
    }
    if (!a->scene_path || !a->out) {
        fprintf(stderr, "%s: %s\nusage: %s %s (%s --help lists the "
                        "options)\n",
                prog, !a->scene_path ? "no scene given" : "no -o OUT given",
                prog, RENDER_SYNOPSIS, prog);
        return 2;
    }
    if (!cli_check_scene_scale(prog, &a->unit, a->scene_path))
        return 2;
    a->png = ends_with(a->out, ".png");
    if (!a->png && !ends_with(a->out, ".hdr") && !ends_with(a->out, ".pfm") &&
        !ends_with(a->out, ".exr")) {
        fprintf(stderr, "%s: -o %s: must end in .png, .hdr, .pfm or .exr\n",
                prog, a->out);
        return 2;
    }
    if (a->single_pass && (a->target_error >= 0 || a->time_budget > 0 ||
                           a->passes || a->error_image ||
                           a->surface_fraction >= 0)) {
        fprintf(stderr, "%s: --single-pass renders one pass: --target-error, "
                        "--surface, --time, --passes and --error-image go "
                        "with the passes\n",
                prog);
        return 2;
    }
    qmc_image_options io;
    qmc_image_options_default(&io);
    if (a->w * a->h > io.max_pixels) {
        fprintf(stderr, "%s: -x %llu -y %llu: %llu pixels, at most %llu "
                        "(e.g. -x 16384 -y %llu)\n",
                prog, a->w, a->h, a->w * a->h,
                (unsigned long long)io.max_pixels,
                (unsigned long long)io.max_pixels / 16384);
        return 2;
    }
    if (a->have_vp && !a->have_vh)
        a->cam.vh = VIEW_OUTSIDE_VH; /* rpict's default */
    /* the view's parts that are given must make a frame together (with
     * -vu alone the direction is chosen across it) */
    if (a->have_vd || (a->have_vu && a->have_vp)) {
        qmc_camera c = a->cam;
        double d[3], r[3], u[3];
        if (!a->have_vu && !a->have_vp) {
            /* the up axis is chosen later: any axis not along vd will do */
            c.vu[0] = 0;
            c.vu[1] = 0;
            c.vu[2] = 1;
            if (!view_frame(&c, d, r, u)) {
                c.vu[1] = 1;
                c.vu[2] = 0;
            }
        }
        if (!view_frame(&c, d, r, u)) {
            fprintf(stderr, "%s: -vu %g %g %g is parallel to -vd %g %g %g%s; "
                            "the up vector must not be along the view "
                            "direction\n",
                    prog, c.vu[0], c.vu[1], c.vu[2], c.vd[0], c.vd[1],
                    c.vd[2], a->have_vd ? "" : " (its default)");
            return 2;
        }
    }
    if (!check_writable(prog, "-o", a->out) ||
        (a->report && !check_writable(prog, "--report", a->report)) ||
        (a->error_image &&
         !check_writable(prog, "--error-image", a->error_image)))
        return 2;
#ifndef QMC_EXAMPLE_HAVE_PNG
    if (a->png) {
        fprintf(stderr, "%s: -o %s: built without libpng; write .hdr\n",
                prog, a->out);
        return 2;
    }
#endif
    return -1;
}

/* ---- the default view -------------------------------------------------- */

/* The scene's geometry and its ray caster, for choosing the view and for
 * the mask of the pixels that see geometry. */
typedef struct view_scene {
    qmc_bsp *bsp;
    double lo[3], hi[3], c[3], ext[3], diag;
} view_scene;

static qmc_status view_scene_init(view_scene *vs, const qmc_scene *s)
{
    memset(vs, 0, sizeof *vs);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_status st = qmc_scene_get_info(s, &info);
    if (st != QMC_OK)
        return st;
    double d2 = 0;
    for (int k = 0; k < 3; k++) {
        vs->lo[k] = info.bounds_min[k];
        vs->hi[k] = info.bounds_max[k];
        vs->c[k] = 0.5 * (vs->lo[k] + vs->hi[k]);
        vs->ext[k] = vs->hi[k] - vs->lo[k];
        d2 += vs->ext[k] * vs->ext[k];
    }
    vs->diag = sqrt(d2);
    size_t nv = 0, nt = 0;
    const float *xyz = qmc_scene_vertices(s, &nv);
    const uint32_t *tri = qmc_scene_triangles(s, &nt);
    return qmc_bsp_create(&vs->bsp, xyz, nv, tri, nt, NULL);
}

/* Of w x h rays through the pixel centres of cam (the renderer's rays),
 * the fraction that meets geometry; *close gets the fraction that meets
 * it nearer than `near` (the eye inside something), *depth the mean
 * distance of the hits. mask (w*h, may be NULL) gets 1 per pixel that
 * sees geometry. close, depth may be NULL. */
static double view_coverage(const view_scene *vs, const qmc_camera *cam,
                            unsigned w, unsigned h, double near,
                            double *close, double *depth, unsigned char *mask)
{
    double d[3], r[3], u[3];
    if (close)
        *close = 0;
    if (!view_frame(cam, d, r, u))
        return 0;
    double hx = 2.0 * tan(cam->vh * 3.14159265358979323846 / 360.0);
    double vy = cam->vv > 0 ? 2.0 * tan(cam->vv * 3.14159265358979323846 /
                                        360.0)
                            : hx * h / w;
    size_t hits = 0, near_hits = 0;
    double tsum = 0;
    for (unsigned y = 0; y < h; y++)
        for (unsigned x = 0; x < w; x++) {
            double sx = (x + 0.5) / w - 0.5, sy = 0.5 - (y + 0.5) / h;
            double dir[3], n = 0;
            for (int k = 0; k < 3; k++) {
                dir[k] = d[k] + sx * hx * r[k] + sy * vy * u[k];
                n += dir[k] * dir[k];
            }
            n = sqrt(n);
            qmc_ray ray;
            for (int k = 0; k < 3; k++) {
                ray.org[k] = (float)cam->vp[k];
                ray.dir[k] = (float)(dir[k] / n);
            }
            ray.tnear = 0;
            ray.tfar = INFINITY;
            qmc_hit hit;
            int seen = qmc_bsp_intersect(vs->bsp, &ray, &hit);
            if (mask)
                mask[(size_t)y * w + x] = (unsigned char)seen;
            hits += (size_t)seen;
            near_hits += (size_t)(seen && hit.t < near);
            tsum += seen ? hit.t : 0;
        }
    if (close)
        *close = (double)near_hits / ((double)w * h);
    if (depth)
        *depth = hits ? tsum / (double)hits : 0;
    return (double)hits / ((double)w * h);
}

/* The up axis the light sources imply: the axis (and its sign) along
 * which their flux-weighted centre lies farthest from the area-weighted
 * centre of all surfaces, in half extents of the bounds, when that is at
 * least 0.3; else +Z, the convention of Radiance and MGF. Returns the
 * axis, sets *sign and a phrase saying why. */
static int view_up_axis(const qmc_scene *s, const view_scene *vs, int *sign,
                        const char **why)
{
    size_t ne = qmc_scene_emitter_count(s), nv = 0, nt = 0;
    const float *xyz = qmc_scene_vertices(s, &nv);
    const uint32_t *tri = qmc_scene_triangles(s, &nt);
    double sum[3] = {0, 0, 0}, wsum = 0;
    for (size_t i = 0; i < ne; i++) {
        const qmc_scene_emitter *e = qmc_scene_emitter_get(s, i);
        const qmc_scene_element *el = e ? qmc_scene_element_get(s, e->element)
                                        : NULL;
        if (!el || el->triangle_count == 0)
            continue;
        double c[3] = {0, 0, 0};
        for (uint32_t t = el->first_triangle;
             t < el->first_triangle + el->triangle_count; t++)
            for (int j = 0; j < 3; j++)
                for (int k = 0; k < 3; k++)
                    c[k] += xyz[3 * tri[3 * t + j] + k];
        double wt = e->flux_per_side * e->sides;
        for (int k = 0; k < 3; k++)
            sum[k] += wt * c[k] / (3.0 * el->triangle_count);
        wsum += wt;
    }
    /* against the centre of the surfaces (area-weighted), so that a scene
     * that is all lamp, or lamps spread like the rest, tells nothing */
    double g[3] = {0, 0, 0}, area = 0;
    for (size_t t = 0; t < nt; t++) {
        const float *p0 = xyz + 3 * tri[3 * t], *p1 = xyz + 3 * tri[3 * t + 1],
                    *p2 = xyz + 3 * tri[3 * t + 2];
        double e1[3], e2[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = (double)p1[k] - p0[k];
            e2[k] = (double)p2[k] - p0[k];
        }
        double cx = e1[1] * e2[2] - e1[2] * e2[1],
               cy = e1[2] * e2[0] - e1[0] * e2[2],
               cz = e1[0] * e2[1] - e1[1] * e2[0];
        double at = 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
        for (int k = 0; k < 3; k++)
            g[k] += at * ((double)p0[k] + p1[k] + p2[k]) / 3.0;
        area += at;
    }
    for (int k = 0; k < 3; k++)
        g[k] = area > 0 ? g[k] / area : vs->c[k];
    int best = -1;
    double best_off = 0.3;
    for (int k = 0; wsum > 0 && k < 3; k++) {
        if (!(vs->ext[k] > 1e-9 * vs->diag))
            continue;
        double off = (sum[k] / wsum - g[k]) / (0.5 * vs->ext[k]);
        if (fabs(off) >= best_off) {
            best_off = fabs(off);
            best = k;
            *sign = off > 0 ? 1 : -1;
        }
    }
    if (best >= 0) {
        *why = "the light sources lie towards it";
        return best;
    }
    *sign = 1;
    *why = ne ? "the light sources do not tell; the convention of Radiance "
                "and MGF"
              : "no light sources; the convention of Radiance and MGF";
    return 2;
}

/* Of 256 rays from p spread over the sphere, the fraction that meets
 * geometry, and of those the fraction that meets a surface from its back
 * (the inside of a closed object, or of a solid wall). */
static double view_enclosure(const view_scene *vs, const double p[3],
                             double *backfacing)
{
    const int n = 256;
    int hits = 0, back = 0;
    for (int i = 0; i < n; i++) {
        /* Fibonacci sphere */
        double z = 1.0 - (2.0 * i + 1.0) / n, rho = sqrt(1.0 - z * z);
        double phi = 2.39996322972865332 * i;
        qmc_ray ray;
        for (int k = 0; k < 3; k++)
            ray.org[k] = (float)p[k];
        ray.dir[0] = (float)(rho * cos(phi));
        ray.dir[1] = (float)(rho * sin(phi));
        ray.dir[2] = (float)z;
        ray.tnear = 0;
        ray.tfar = INFINITY;
        qmc_hit h;
        if (qmc_bsp_intersect(vs->bsp, &ray, &h)) {
            hits++;
            back += h.ng[0] * ray.dir[0] + h.ng[1] * ray.dir[1] +
                        h.ng[2] * ray.dir[2] > 0;
        }
    }
    *backfacing = hits ? (double)back / hits : 0;
    return (double)hits / n;
}

static const char *axis_name(int axis, int sign)
{
    static const char *names[] = {"-X", "-Y", "-Z", "+X", "+Y", "+Z"};
    return names[axis + (sign > 0 ? 3 : 0)];
}

/* The best view so far. */
typedef struct view_best {
    qmc_camera cam;
    double score, coverage;
    char dir[8];
} view_best;

static void view_try(view_best *b, const qmc_camera *c, double score,
                     double coverage, int axis, int sign)
{
    if (score > b->score) {
        b->score = score;
        b->coverage = coverage;
        b->cam = *c;
        snprintf(b->dir, sizeof b->dir, "%s", axis_name(axis, sign));
    }
}

/* Choose the parts of the view that were not given (see render_footer)
 * and say how into a->view_how. */
static void view_choose(render_args *a, const qmc_scene *s,
                        const view_scene *vs)
{
    const double pi = 3.14159265358979323846;
    qmc_camera *cam = &a->cam;
    int sign = 1;
    const char *up_why = "";
    int up = view_up_axis(s, vs, &sign, &up_why);
    if (a->have_vu) {
        /* the given up vector's main axis */
        up = 0;
        for (int k = 1; k < 3; k++)
            if (fabs(cam->vu[k]) > fabs(cam->vu[up]))
                up = k;
        sign = cam->vu[up] > 0 ? 1 : -1;
        up_why = "as -vu gives it";
    }
    if (!a->have_vu && !a->have_vp) {
        cam->vu[0] = cam->vu[1] = cam->vu[2] = 0;
        cam->vu[up] = sign;
        double d[3], r[3], u[3];
        if (a->have_vd && !view_frame(cam, d, r, u)) {
            /* -vd along the implied up axis: the next axis will do */
            cam->vu[up] = 0;
            cam->vu[(up + 1) % 3] = 1;
        }
    }
    if (a->have_vp) {
        snprintf(a->view_how, sizeof a->view_how, "as given");
        return;
    }
    if (a->have_vd) {
        /* inside the bounds, a tenth of the way from the wall behind,
         * looking along vd */
        double len = sqrt(cam->vd[0] * cam->vd[0] + cam->vd[1] * cam->vd[1] +
                          cam->vd[2] * cam->vd[2]);
        for (int k = 0; k < 3; k++)
            cam->vp[k] = vs->c[k] - cam->vd[k] / len * 0.4 * vs->ext[k];
        if (!a->have_vh)
            cam->vh = VIEW_OUTSIDE_VH;
        snprintf(a->view_how, sizeof a->view_how,
                 "placed along the given -vd");
        return;
    }
    /* A room: from some point of a 3 x 3 x 3 grid in the bounds (or the
     * centre) nearly every ray meets a surface, and meets its front. */
    double inner[28][3];
    int n_inner = 0;
    for (int g = 0; g < 28; g++) {
        double p[3];
        for (int k = 0; k < 3; k++) {
            static const double f[] = {0.2, 0.5, 0.8};
            int digit = g == 27 ? 1 : (g / (k == 0 ? 1 : k == 1 ? 3 : 9)) % 3;
            p[k] = vs->lo[k] + f[digit] * vs->ext[k];
        }
        double back = 0, enclosed = view_enclosure(vs, p, &back);
        if (enclosed >= 0.8 && back < 0.25)
            memcpy(inner[n_inner++], p, sizeof p);
    }
    int room = n_inner > 0;
    const unsigned gw = 48;
    unsigned gh = (unsigned)(gw * (double)a->h / (double)a->w + 0.5);
    gh = gh < 8 ? 8 : gh > 96 ? 96 : gh;
    view_best best;
    memset(&best, 0, sizeof best);
    best.cam = *cam;
    best.score = -1e300;
    int h1 = (up + 1) % 3, h2 = (up + 2) % 3;
    for (int cand = 0; cand < 4; cand++) {
        int ax = cand < 2 ? h1 : h2, sg = cand % 2 ? -1 : 1;
        qmc_camera c = *cam;
        c.vh = a->have_vh ? cam->vh : room ? VIEW_INSIDE_VH : VIEW_OUTSIDE_VH;
        double hdir[3] = {0, 0, 0};
        hdir[ax] = sg;
        if (room) {
            /* inside: near the wall behind at eye height (at most 1.6 m
             * above the lowest point), or at a grid point inside, looking
             * horizontally across; the view that sees most, and deepest,
             * without the eye inside something, and with the room's
             * opening, if it has one (the Cornell box), behind it */
            qmc_camera rear = c;
            memcpy(rear.vp, vs->c, sizeof rear.vp);
            for (int k = 0; k < 3; k++)
                rear.vd[k] = -hdir[k];
            rear.vh = rear.vv = 90;
            double open_behind =
                1.0 - view_coverage(vs, &rear, 16, 16, 0, NULL, NULL, NULL);
            for (int e = 0; e < 3 + n_inner; e++) {
                if (e == 0 && open_behind >= 0.1) {
                    /* an open side behind: stand outside it, the room's
                     * cross-section framed, looking in (the Cornell box's
                     * published view) */
                    qmc_camera o = c;
                    for (int k = 0; k < 3; k++)
                        o.vd[k] = hdir[k];
                    int other = ax == h1 ? h2 : h1;
                    double th = tan(o.vh * pi / 360.0);
                    double tv = o.vv > 0 ? tan(o.vv * pi / 360.0)
                                         : th * (double)a->h / (double)a->w;
                    double dist = fmax(0.5 * vs->ext[other] / th,
                                       0.5 * vs->ext[up] / tv);
                    memcpy(o.vp, vs->c, sizeof o.vp);
                    o.vp[ax] = (sg > 0 ? vs->lo[ax] : vs->hi[ax]) - sg * dist;
                    double cov = view_coverage(vs, &o, gw, gh, 0, NULL,
                                               NULL, NULL);
                    /* preferred to the views inside when it sees as
                     * much */
                    double score = cov + 0.3 + 0.05 * open_behind;
                    view_try(&best, &o, score, cov, ax, sg);
                }
                static const double back_off[] = {0.4, 0.25, 0.0};
                for (int k = 0; k < 3; k++) {
                    c.vd[k] = hdir[k];
                    c.vp[k] = e < 3 ? vs->c[k] -
                                          hdir[k] * back_off[e] * vs->ext[k]
                                    : inner[e - 3][k];
                }
                /* at eye height (preferred), and for a grid point also
                 * at its own */
                for (int at_eye = 1; at_eye >= (e < 3 ? 1 : 0); at_eye--) {
                    if (at_eye) {
                        double eye = 0.5 * vs->ext[up];
                        eye = eye > 1.6 ? 1.6 : eye;
                        c.vp[up] = sign > 0 ? vs->lo[up] + eye
                                            : vs->hi[up] - eye;
                    } else {
                        c.vp[up] = inner[e - 3][up];
                    }
                    double close = 0, depth = 0;
                    double cov = view_coverage(vs, &c, gw, gh,
                                               0.02 * vs->diag, &close,
                                               &depth, NULL);
                    double score =
                        cov - 2.0 * close +
                        0.2 * fmin(depth / (0.5 * vs->diag), 1.0) +
                        0.05 * open_behind + (e < 3 ? 0.01 : 0.0) +
                        (at_eye ? 0.02 : 0.0);
                    view_try(&best, &c, score, cov, ax, sg);
                }
            }
        } else {
            /* outside: from above at 30 or 60 degrees, the bounds framed
             * to fill the image, then closer while the object fills less
             * than 90 % of it */
            for (int elev = 30; elev <= 60; elev += 30) {
                double el = elev * pi / 180.0;
                for (int k = 0; k < 3; k++)
                    c.vd[k] = cos(el) * hdir[k];
                c.vd[up] -= sin(el) * sign;
                double d[3], r[3], u[3];
                if (!view_frame(&c, d, r, u))
                    continue;
                double th = tan(c.vh * pi / 360.0);
                double tv = c.vv > 0 ? tan(c.vv * pi / 360.0)
                                     : th * (double)a->h / (double)a->w;
                double dist = 0;
                for (int corner = 0; corner < 8; corner++) {
                    double qd = 0, qr = 0, qu = 0;
                    for (int k = 0; k < 3; k++) {
                        double q = (corner >> k & 1 ? vs->hi[k] : vs->lo[k]) -
                                   vs->c[k];
                        qd += q * d[k];
                        qr += q * r[k];
                        qu += q * u[k];
                    }
                    double need = fmax(fabs(qr) / th, fabs(qu) / tv) - qd;
                    dist = need > dist ? need : dist;
                }
                for (double zoom = 1.0; zoom > 0.08; zoom *= 0.85) {
                    for (int k = 0; k < 3; k++)
                        c.vp[k] = vs->c[k] - d[k] * dist * zoom;
                    double cov = view_coverage(vs, &c, gw, gh, 0, NULL, NULL,
                                               NULL);
                    /* the farthest view that the object fills, which
                     * shows most of it; 30 degrees before 60 */
                    double score = cov >= 0.9 ? 1.0 + zoom - elev / 1000.0
                                              : cov;
                    view_try(&best, &c, score, cov, ax, sg);
                    if (cov >= 0.9)
                        break;
                }
            }
        }
    }
    if (best.score > -1e300)
        *cam = best.cam;
    int outside = 0;
    for (int k = 0; k < 3; k++)
        outside |= cam->vp[k] < vs->lo[k] || cam->vp[k] > vs->hi[k];
    snprintf(a->view_how, sizeof a->view_how,
             "chosen: %s, looking along %s%s; up %s: %s; %.0f %% of the "
             "rays meet geometry",
             !room     ? "an object seen from outside"
             : outside ? "a room seen through its open side"
                       : "inside a room",
             best.dir, room ? "" : " from above", axis_name(up, sign),
             up_why, 100.0 * best.coverage);
}

/* The view as flags that give it back. */
static void print_view(FILE *f, const char *prog, const render_args *a)
{
    const qmc_camera *c = &a->cam;
    double vv = c->vv > 0 ? c->vv
                          : 360.0 / 3.14159265358979323846 *
                                atan(tan(c->vh * 3.14159265358979323846 /
                                         360.0) *
                                     (double)a->h / (double)a->w);
    fprintf(f, "%s: view -vp %.9g %.9g %.9g -vd %.9g %.9g %.9g "
               "-vu %.9g %.9g %.9g -vh %.9g -vv %.9g\n%s: view %s\n",
            prog, c->vp[0], c->vp[1], c->vp[2], c->vd[0], c->vd[1], c->vd[2],
            c->vu[0], c->vu[1], c->vu[2], c->vh, vv, prog, a->view_how);
}

/* ---- loading ------------------------------------------------------------ */

typedef struct warn_state {
    int print;
    const char *prog;
} warn_state;

/* A loader warning as compilers print theirs. */
static void print_warning(void *user, const qmc_error_info *w)
{
    const warn_state *ws = user;
    if (!ws->print)
        return;
    if (w->file[0] && w->line && w->column)
        fprintf(stderr, "%s:%lu:%lu: warning: %s\n", w->file, w->line,
                w->column, w->message);
    else if (w->file[0] && w->line)
        fprintf(stderr, "%s:%lu: warning: %s\n", w->file, w->line,
                w->message);
    else
        fprintf(stderr, "%s: warning: %s\n", w->file[0] ? w->file : ws->prog,
                w->message);
}

/* Load the scene, its warnings on stderr unless --quiet (or `verbose` is
 * 0), choose the view's missing parts and print the view. vs gets the
 * scene's ray caster. NULL on failure, reported on stderr. */
static qmc_scene *load_scene(render_args *a, const char *prog, int verbose,
                             view_scene *vs)
{
    qmc_error_info err;
    qmc_scene *scene = NULL;
    warn_state ws = {verbose && !a->quiet, prog};
    qmc_scene_options so;
    qmc_scene_options_default(&so);
    so.warning = print_warning;
    so.warning_user = &ws;
    so.scale = a->unit.scale;
    if (qmc_scene_load(&scene, a->scene_path, &so, &err) != QMC_OK) {
        char msg[600];
        qmc_error_format(&err, msg, sizeof msg);
        if (verbose)
            fprintf(stderr, "%s: %s\n", prog, msg);
        return NULL;
    }
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(scene, &info);
    a->warnings = info.warning_count;
    a->triangles = info.triangle_count;
    a->scene_elements = info.element_count;
    a->emitters = info.emitter_count;
    qmc_status st = view_scene_init(vs, scene);
    if (st != QMC_OK) {
        if (verbose)
            fprintf(stderr, "%s: %s: %s\n", prog, a->scene_path,
                    qmc_status_string(st));
        qmc_scene_destroy(scene);
        return NULL;
    }
    view_choose(a, scene, vs);
    if (verbose) {
        if (a->warnings && a->quiet)
            fprintf(stderr, "%s: %s: %zu warnings (not shown: --quiet)\n",
                    prog, a->scene_path, a->warnings);
        print_view(stderr, prog, a);
    }
    return scene;
}

/* The PNG exposure: Reinhard's key 0.18 over the log-average luminance of
 * the pixels that see geometry (mask), so that a wide view with much
 * black background is not washed out. All pixels when none does. */
static double auto_exposure(const qmc_image *img, const unsigned char *mask)
{
    uint32_t w = qmc_image_width(img), h = qmc_image_height(img);
    const float *p = qmc_image_data_const(img);
    double sum = 0;
    size_t n = 0;
    for (int pass = 0; pass < 2 && n == 0; pass++)
        for (size_t i = 0; i < (size_t)w * h; i++) {
            if (pass == 0 && mask && !mask[i])
                continue;
            double L = 0.2126 * p[3 * i] + 0.7152 * p[3 * i + 1] +
                       0.0722 * p[3 * i + 2];
            if (!(L >= 0) || !isfinite(L))
                L = 0;
            sum += log(1e-6 + L);
            n++;
        }
    return n ? 0.18 / exp(sum / (double)n) : 1.0;
}

/* The mask of the pixels that see geometry (the pixel centres' rays),
 * a->coverage and the PNG exposure. 1 on success. */
static int measure_image(render_args *a, const view_scene *vs,
                         const qmc_image *img)
{
    uint32_t w = (uint32_t)a->w, h = (uint32_t)a->h;
    unsigned char *mask = malloc((size_t)w * h);
    if (!mask)
        return 0;
    a->coverage = view_coverage(vs, &a->cam, w, h, 0, NULL, NULL, mask);
    a->exposure_used = a->exposure > 0 ? a->exposure
                                       : auto_exposure(img, mask);
    free(mask);
    return 1;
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
    t.exposure = exposure; /* given, or measure_image's */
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

/* The solver the arguments ask for. NULL on failure, reported. */
static progress_state the_progress;

static qmc_gi *create_solver(render_args *a, const qmc_scene *scene,
                             int show_progress, const char *prog)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = a->sampler;
    o.scramble = a->scramble;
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
    o.reachable_area = !a->whole_area;
    if (a->target_error >= 0)
        o.target_error = a->target_error;
    if (a->surface_fraction >= 0)
        o.surface_fraction = a->surface_fraction;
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
    a->gi = o;
    a->gi.mesh = NULL;
    a->gi.progress = NULL;
    a->gi.progress_user = NULL;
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
        if (write_png(a->out, img, a->exposure_used))
            return 1;
        fprintf(stderr, "%s: cannot write %s\n", prog, a->out);
        return 0;
    }
    qmc_error_info err;
    qmc_image_set_exposure(img, 1.0);
    qmc_image_set_view(img, a->cam.vp, a->cam.vd, a->cam.vu, a->cam.vh,
                       a->cam.vv);
    if (qmc_image_write(img, a->out, &err) == QMC_OK)
        return 1;
    char msg[600];
    qmc_error_format(&err, msg, sizeof msg);
    fprintf(stderr, "%s: %s\n", prog, msg);
    return 0;
}

/* The per-pixel standard error as an .hdr. 1 on success, else 0,
 * reported. */
static int write_error_image(const char *path, uint32_t w, uint32_t h,
                             const float *err, const char *prog)
{
    qmc_image *img = NULL;
    if (qmc_image_create(&img, w, h, NULL) != QMC_OK) {
        fprintf(stderr, "%s: out of memory\n", prog);
        return 0;
    }
    float *d = qmc_image_data(img);
    for (size_t i = 0; i < (size_t)w * h * 3; i++)
        d[i] = isfinite(err[i]) ? err[i] : 0.0f;
    qmc_error_info e;
    int ok = qmc_image_write_hdr(img, path, &e) == QMC_OK;
    if (!ok) {
        char msg[600];
        qmc_error_format(&e, msg, sizeof msg);
        fprintf(stderr, "%s: %s\n", prog, msg);
    }
    qmc_image_destroy(img);
    return ok;
}

/* A string as JSON. */
static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\')
            fprintf(f, "\\%c", ch);
        else if (ch < 0x20)
            fprintf(f, "\\u%04x", ch);
        else
            fputc(ch, f);
    }
    fputc('"', f);
}

/* The report's first part: every input of the render, as the solver was
 * given it (defaults filled in). */
static void write_inputs(FILE *f, const render_args *a)
{
    const qmc_gi_options *o = &a->gi;
    const qmc_camera *c = &a->cam;
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    fprintf(f, "{\n  \"program\": ");
    json_string(f, a->prog);
    fprintf(f, ",\n  \"library_version\": ");
    json_string(f, qmc_version_string());
    fprintf(f, ",\n  \"scene\": ");
    json_string(f, a->scene_path);
    fprintf(f, ",\n  \"scene_scale\": %.17g", a->unit.scale);
    fprintf(f, ",\n  \"output\": ");
    json_string(f, a->out);
    fprintf(f, ",\n  \"width\": %llu,\n  \"height\": %llu,\n", a->w, a->h);
    double vv = c->vv > 0 ? c->vv
                          : 360.0 / 3.14159265358979323846 *
                                atan(tan(c->vh * 3.14159265358979323846 /
                                         360.0) *
                                     (double)a->h / (double)a->w);
    fprintf(f, "  \"camera\": {\"vp\": [%.17g, %.17g, %.17g], "
               "\"vd\": [%.17g, %.17g, %.17g], \"vu\": [%.17g, %.17g, "
               "%.17g], \"vh\": %.17g, \"vv\": %.17g},\n",
            c->vp[0], c->vp[1], c->vp[2], c->vd[0], c->vd[1], c->vd[2],
            c->vu[0], c->vu[1], c->vu[2], c->vh, vv);
    fprintf(f, "  \"view\": ");
    json_string(f, a->view_how);
    fprintf(f, ",\n  \"sampler\": ");
    json_string(f, a->sampler_name);
    fprintf(f, ",\n  \"scramble\": \"%s\",\n  \"seed\": %llu,\n",
            qmc_scramble_name(o->scramble), (unsigned long long)o->seed);
    fprintf(f, "  \"eps\": %.17g,\n  \"max_paths\": %llu,\n  \"dn\": %llu,\n",
            o->eps, (unsigned long long)o->max_paths,
            (unsigned long long)o->dn);
    fprintf(f, "  \"spp\": %u,\n  \"direct_samples\": %u,\n"
               "  \"indirect_rays\": %u,\n  \"max_indirect_rays\": %u,\n",
            o->samples_per_pixel, o->direct_samples, o->indirect_rays,
            o->max_indirect_rays);
    fprintf(f, "  \"gather_photons\": %u,\n  \"photon_nearest\": %u,\n",
            o->gather_photons, o->photon_nearest);
    fprintf(f, "  \"lamps\": \"%s\",\n",
            o->lamps == QMC_GI_LAMPS_BY_POWER ? "power" : "guided");
    /* the solver's options the command line leaves at their defaults */
    fprintf(f, "  \"termination\": \"%s\",\n  \"max_depth\": %u,\n"
               "  \"T\": %u,\n  \"buffer_size\": %u,\n"
               "  \"specular_depth\": %u,\n  \"photon_radius\": %.17g,\n"
               "  \"gather_radius\": %.17g,\n  \"min_passes\": %u,\n",
            o->termination == QMC_GI_FIXED_DEPTH ? "fixed-depth"
                                                 : "russian-roulette",
            o->max_depth, o->T, o->buffer_size, o->specular_depth,
            o->photon_radius, o->gather_radius, o->min_passes);
    if (a->element_count)
        fprintf(f, "  \"mesh\": {\"target_elements\": %llu},\n",
                a->element_count);
    else if (a->edge > 0)
        fprintf(f, "  \"mesh\": {\"max_edge\": %.17g},\n", a->edge);
    else if (a->edge == 0 && a->method == QMC_GI_METHOD_SOLVER &&
             a->indirect == QMC_GI_INDIRECT_ELEMENTS)
        fprintf(f, "  \"mesh\": {\"relative_edge\": %.17g},\n",
                DEFAULT_RELATIVE_EDGE);
    else
        fprintf(f, "  \"mesh\": null,\n");
    fprintf(f, "  \"single_pass\": %s,\n  \"target_error\": %.17g,\n"
               "  \"surface_fraction\": %.17g,\n"
               "  \"time_budget\": %.17g,\n  \"max_passes\": %u,\n"
               "  \"adaptive\": %s,\n  \"reachable_area\": %s,\n",
            a->single_pass ? "true" : "false", o->target_error,
            o->surface_fraction, o->time_budget, o->max_passes,
            o->adaptive_samples ? "true" : "false",
            o->reachable_area ? "true" : "false");
    fprintf(f, "  \"threads\": %u,\n  \"threads_used\": %ld,\n",
            o->threads, o->threads ? (long)o->threads : cpus > 0 ? cpus : 1);
    fprintf(f, "  \"scene_triangles\": %zu,\n  \"scene_elements\": %zu,\n"
               "  \"scene_emitters\": %zu,\n  \"warnings\": %zu,\n",
            a->triangles, a->scene_elements, a->emitters, a->warnings);
    fprintf(f, "  \"coverage\": %.17g,\n", a->coverage);
    if (a->png)
        fprintf(f, "  \"png_exposure\": %.17g,\n", a->exposure_used);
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

/* What a distributed run (qmcgi-render-mpi) adds to the report: the
 * ranks, the steps of the particle pass, per phase (0 the particle pass,
 * 1 the render) the most bytes any rank sent and received through the
 * collectives and the most seconds any rank spent in them, and the most
 * bytes a rank received per step in the steps' reductions alone (the
 * pass less what travels once at its end: lamps and photons). */
typedef struct report_mpi {
    int ranks;
    unsigned steps;
    double sent_max[2], received_max[2], seconds_max[2];
    double step_received_max;
} report_mpi;

static void write_report_mpi(FILE *f, const report_mpi *m)
{
    static const char *phase[2] = {"particle_pass", "render"};
    fprintf(f, "  \"mpi\": {\"ranks\": %d, \"steps\": %u, "
               "\"step_bytes_received_max\": %.0f",
            m->ranks, m->steps, m->step_received_max);
    for (int i = 0; i < 2; i++)
        fprintf(f, ", \"%s\": {\"bytes_sent_max\": %.0f, "
                   "\"bytes_received_max\": %.0f, "
                   "\"seconds_communication_max\": %.6g}",
                phase[i], m->sent_max[i], m->received_max[i],
                m->seconds_max[i]);
    fprintf(f, "},\n");
}

/* The JSON report of --report: what the pass and the render did, and the
 * solution's hash; with ir (a render by passes) the passes, the estimated
 * error and why they stopped. "seconds" is the wall clock of the work,
 * "seconds_by_phase" splits the last particle pass and render; mpi (NULL
 * on one process) adds the "mpi" object. 1 on success. */
static int write_report(const char *path, const render_args *a,
                        const qmc_gi *g, const qmc_gi_report *r,
                        const qmc_gi_render_stats *rs, const report_mpi *mpi,
                        const qmc_gi_image_report *ir, qmc_gi_method method)
{
    int ranks = mpi ? mpi->ranks : 1;
    unsigned effects = qmc_gi_effects(g);
    FILE *f = fopen(path, "w");
    if (!f)
        return 0;
    write_inputs(f, a);
    fprintf(f, "  \"paths\": %llu,\n  \"converged\": %s,\n",
            (unsigned long long)r->paths, r->converged ? "true" : "false");
    fprintf(f, "  \"ranks\": %d,\n  \"solution_hash\": \"%016llx\",\n", ranks,
            (unsigned long long)solution_hash(g));
    if (mpi)
        write_report_mpi(f, mpi);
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
        json_number(f, "estimated_surface_error", ir->estimated_surface_error);
        fprintf(f, "  \"surfaces\": %u,\n", ir->surfaces);
        if (ir->surface_face == UINT32_MAX)
            fprintf(f, "  \"surface_face\": null,\n");
        else
            fprintf(f, "  \"surface_face\": %u,\n", ir->surface_face);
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
