/*
 * qmcgi-converge: what accuracy costs in paths and seconds, per sampler
 * (Keller 1996, Tables 1 and 2, and error-versus-N-versus-time curves).
 *
 *   qmcgi-converge [--scene furnace|FILE.{mgf,obj,ply}] [--samplers LIST]
 *                  [--eps E] [--dn DN] [--T T] [--M M|rr]
 *                  [--scatter brdf|cosine] [--seeds K] [--max-paths N]
 *                  [--threads T] [--n GRID] [--element-size S]
 *                  [--unit m|cm|mm|in|ft | --scale S] [--reference FILE.csv]
 *                  [--make-reference FILE.csv --paths N]
 *                  [--curves FILE.csv --budget N] [--format text|csv]
 *
 * Table mode (the default): for each sampler, the particle pass with
 * Keller's adaptive termination (eps, dn, T; the paper's 1e-4, 1000, 2),
 * then the columns N, Delta_u(N), Delta_w(N) and seconds, with rays per
 * path and microseconds per path. The deviation is from the exact
 * solution of the furnace (L = 1; in the fixed-depth furnace also from the
 * truncated expectation 1 - 2^-(M+1), which separates the truncation bias
 * from the sampling error), or from a reference solution (--reference) of
 * a scene file: MGF, OBJ+MTL or PLY, read by its extension as
 * qmcgi-render reads it (qmc_scene_load; --unit or --scale give an OBJ or
 * PLY file's unit).
 *
 * LIST is comma-separated: drand48, eicg, halton, faure, sobol, hammersley
 * is not allowed (it needs a fixed N); a scrambled variant is written
 * KIND:digit or KIND:owen. With --seeds K the randomised samplers (the
 * scrambled ones and the two pseudo-random generators) run with seeds
 * 1..K and the table shows every seed and a mean row.
 *
 * --make-reference FILE --paths N writes the reference solution of the
 * scene: N paths of Owen-scrambled Sobol' (seed 1) under Russian roulette,
 * one line "k,r,g,b" per element, with the command in its header.
 *
 * --curves FILE --budget N: every sampler (and seed) runs exactly N paths
 * (no adaptive stop); after every dn paths the error is recorded. FILE
 * gets one CSV line per sampler and step (mean and standard deviation
 * over the seeds), and a summary table is printed: the fitted slope of
 * log Delta_w over log N and over log seconds, microseconds and rays per
 * path, and the paths and seconds needed to reach Delta_w of 1 % and
 * 0.1 % (the first step from which the mean stays below the target;
 * when the budget does not reach it, "~" marks an extrapolation along
 * the fitted slope, if it is steeper than -0.2; a flatter curve, such as
 * one held up by the truncation bias, gets "-").
 *
 * --image-curves FILE (with --curves): the error of the rendered image
 * (W x H, default 48 x 48, the camera as qmcgi-render's -vp -vd -vu -vh;
 * in the furnace a view from inside) against a reference render after a
 * pass of --image-ref-paths paths (default 16 budget) of scrambled Sobol',
 * after N = dn, 2 dn, 4 dn ... <= budget paths of every sampler and seed.
 * Each image is compared with a reference of the same seed, hence the
 * same pixel samples, so the difference is what the particle pass leaves
 * in the image. Error: the RMS over the pixels of
 * |rgb - ref| / sqrt(3), over the mean of |ref| / sqrt(3).
 *
 * Errors, per element k with radiance L_k (emission + L_Ak) and reference
 * R_k: d_k = |L_k - R_k| / sqrt(3) (the RGB distance; for grey, the grey
 * difference), Delta_u = sqrt(sum d_k^2 / K) / S, Delta_w =
 * sqrt(sum d_k^2 |A_k| / sum |A_k|) / S, with S the area-weighted mean of
 * |R_k| / sqrt(3) over the elements that do not emit (all elements if all
 * emit: S = 1 in the furnace, the paper's definition).
 *
 * The furnace is the closed unit cube of qmc_scene_make_furnace with
 * --n GRID elements along each face edge (default 1: six elements, one
 * per face).
 *
 * Timings are wall clock of the particle pass (time spent recording the
 * curve is subtracted). Exit status: 0 success, 1 failure, 2 usage error.
 *
 * Modules: gi scene
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qmcgi/gi.h>
#include <qmcgi/scene.h>

#include "cli_parse.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* ---- samplers ----------------------------------------------------------- */
enum { MAX_SAMPLERS = 32, MAX_SEEDS = 64 };

typedef struct sampler {
    qmc_seq_kind kind;
    qmc_scramble scramble;
    char name[32];
} sampler;

static int randomised(const sampler *s)
{
    return s->scramble != QMC_SCRAMBLE_NONE || s->kind == QMC_SEQ_DRAND48 ||
           s->kind == QMC_SEQ_EICG;
}

/* Parse "sobol,halton:owen,...". Returns the count, 0 on error. */
static size_t parse_samplers(const char *list, sampler *out)
{
    size_t n = 0;
    const char *p = list;
    while (*p) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == 0 || len >= sizeof out->name || n == MAX_SAMPLERS)
            return 0;
        sampler *s = &out[n];
        memcpy(s->name, p, len);
        s->name[len] = 0;
        char kind[32];
        memcpy(kind, s->name, len + 1);
        char *colon = strchr(kind, ':');
        s->scramble = QMC_SCRAMBLE_NONE;
        if (colon) {
            *colon = 0;
            if (qmc_scramble_from_name(colon + 1, &s->scramble) != QMC_OK)
                return 0;
        }
        if (qmc_seq_kind_from_name(kind, &s->kind) != QMC_OK ||
            s->kind == QMC_SEQ_HAMMERSLEY)
            return 0;
        n++;
        p += len;
        if (*p == ',')
            p++;
        else if (*p)
            return 0;
    }
    return n;
}

/* ---- the error against a reference ------------------------------------- */
typedef struct target {
    size_t K;
    const double *ref;   /* 3 K: reference radiance per element           */
    const double *area;  /* K                                              */
    double scale;        /* S                                              */
    double truncated;    /* furnace, fixed depth: 1 - 2^-(M+1); 0 = none  */
} target;

typedef struct errors {
    double du, dw;       /* against the reference                         */
    double dw_trunc;     /* against the truncated expectation (or NAN)    */
} errors;

static errors measure(const target *t, const double *L)
{
    double su = 0, sw = 0, st = 0, A = 0;
    for (size_t k = 0; k < t->K; k++) {
        double d2 = 0, e2 = 0;
        for (int c = 0; c < 3; c++) {
            double d = L[3 * k + c] - t->ref[3 * k + c];
            double e = L[3 * k + c] - t->truncated;
            d2 += d * d;
            e2 += e * e;
        }
        d2 /= 3;
        e2 /= 3;
        su += d2;
        sw += d2 * t->area[k];
        st += e2 * t->area[k];
        A += t->area[k];
    }
    errors e;
    e.du = sqrt(su / (double)t->K) / t->scale;
    e.dw = sqrt(sw / A) / t->scale;
    e.dw_trunc = t->truncated > 0 ? sqrt(st / A) / t->scale : NAN;
    return e;
}

static double reference_scale(const qmc_scene *s, const double *ref,
                              size_t K)
{
    double num[2] = {0, 0}, den[2] = {0, 0};
    for (size_t k = 0; k < K; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        const qmc_material *m = qmc_scene_material_get(s, e->material);
        int emits = m->emission[0] + m->emission[1] + m->emission[2] > 0;
        const double *r = ref + 3 * k;
        double v = sqrt((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / 3);
        num[emits] += v * e->area;
        den[emits] += e->area;
    }
    if (den[0] > 0 && num[0] > 0)
        return num[0] / den[0];
    return den[1] > 0 && num[1] > 0 ? num[1] / den[1] : 1.0;
}

/* ---- one run ------------------------------------------------------------ */
typedef struct curve_point {
    uint64_t paths;
    double seconds, du, dw;
} curve_point;

typedef struct run_ctx {
    qmc_gi *g;
    const target *t;
    double *L;
    double t0, in_callback;
    curve_point *pts;   /* NULL: no curve                                 */
    size_t npts, cap;
    int failed;
} run_ctx;

static int record_step(void *user, int phase, uint64_t done, uint64_t total)
{
    run_ctx *c = user;
    (void)total;
    if (phase != 0 || !c->pts)
        return 0;
    double t1 = now();
    if (c->npts < c->cap &&
        qmc_gi_estimate_get(c->g, c->L, c->t->K) == QMC_OK) {
        errors e = measure(c->t, c->L);
        curve_point *p = &c->pts[c->npts++];
        p->paths = done;
        p->seconds = t1 - c->t0 - c->in_callback;
        p->du = e.du;
        p->dw = e.dw;
    } else {
        c->failed = 1;
    }
    c->in_callback += now() - t1;
    return 0;
}

typedef struct result {
    uint64_t paths, rays;
    int converged;
    double seconds;
    errors e;
} result;

static qmc_status run_one(const qmc_scene *scene, const qmc_gi_options *base,
                          const target *t, curve_point *pts, size_t cap,
                          size_t *npts, result *res)
{
    qmc_gi_options o = *base;
    run_ctx c;
    memset(&c, 0, sizeof c);
    c.t = t;
    c.pts = pts;
    c.cap = cap;
    c.L = malloc(3 * t->K * sizeof *c.L);
    if (!c.L)
        return QMC_ERR_OUT_OF_MEMORY;
    o.progress = record_step;
    o.progress_user = &c;
    qmc_status st = qmc_gi_create(&c.g, scene, &o);
    if (st == QMC_OK) {
        qmc_gi_report rep;
        memset(&rep, 0, sizeof rep);
        rep.struct_size = sizeof rep;
        c.t0 = now();
        st = qmc_gi_simulate(c.g, &rep);
        double t1 = now();
        if (st == QMC_OK)
            st = qmc_gi_estimate_get(c.g, c.L, t->K);
        if (st == QMC_OK && c.failed)
            st = QMC_ERR_OUT_OF_MEMORY;
        if (st == QMC_OK) {
            res->paths = rep.paths;
            res->rays = rep.rays;
            res->converged = rep.converged;
            res->seconds = t1 - c.t0 - c.in_callback;
            res->e = measure(t, c.L);
        }
    }
    if (npts)
        *npts = c.npts;
    qmc_gi_destroy(c.g);
    free(c.L);
    return st;
}

/* ---- reference files ---------------------------------------------------- */
static qmc_status read_reference(const char *path, double *ref, size_t K)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return QMC_ERR_IO;
    char line[512];
    size_t seen = 0;
    qmc_status st = QMC_OK;
    while (st == QMC_OK && fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == '\n' || !strncmp(line, "k,", 2))
            continue;
        unsigned long long k;
        double r, g, b;
        if (sscanf(line, "%llu,%lf,%lf,%lf", &k, &r, &g, &b) != 4 ||
            k != seen || k >= K)
            st = QMC_ERR_PARSE;
        else {
            ref[3 * k] = r;
            ref[3 * k + 1] = g;
            ref[3 * k + 2] = b;
            seen++;
        }
    }
    fclose(f);
    if (st == QMC_OK && seen != K)
        st = QMC_ERR_PARSE;
    return st;
}

static qmc_status write_reference(const char *path, const double *L,
                                  size_t K, int argc, char **argv,
                                  const result *r)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return QMC_ERR_IO;
    fputs("# reference solution: radiance (emission + L_Ak, RGB) per "
          "element\n# made by:", f);
    for (int i = 0; i < argc; i++)
        fprintf(f, " %s", i == 0 ? "qmcgi-converge" : argv[i]);
    fprintf(f, "\n# %llu paths, sobol:owen seed 1, %.1f s, %llu rays\n",
            (unsigned long long)r->paths, r->seconds,
            (unsigned long long)r->rays);
    fputs("k,r,g,b\n", f);
    for (size_t k = 0; k < K; k++)
        fprintf(f, "%zu,%.9g,%.9g,%.9g\n", k, L[3 * k], L[3 * k + 1],
                L[3 * k + 2]);
    return fclose(f) == 0 ? QMC_OK : QMC_ERR_IO;
}

/* ---- curves ------------------------------------------------------------- */
/* Least-squares slope of log y over log x for the points with x >= xmin. */
static double loglog_slope(const double *x, const double *y, size_t n,
                           double xmin)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (!(x[i] >= xmin) || !(x[i] > 0) || !(y[i] > 0))
            continue;
        double a = log(x[i]), b = log(y[i]);
        sx += a;
        sy += b;
        sxx += a * a;
        sxy += a * b;
        m++;
    }
    double den = (double)m * sxx - sx * sx;
    return m >= 2 && den > 0 ? ((double)m * sxy - sx * sy) / den : NAN;
}

/* The first step from which y stays below the target; n if never. */
static size_t reach(const double *y, size_t n, double goal)
{
    size_t i = n;
    while (i > 0 && y[i - 1] < goal)
        i--;
    return i;
}

/* ---- main --------------------------------------------------------------- */
typedef struct args {
    const char *scene, *samplers, *reference, *make_reference, *curves,
        *image_curves;
    double eps, element_size;
    cli_scale unit;  /* an OBJ/PLY scene's unit (--unit, --scale) */
    unsigned long long dn, T, M, seeds, max_paths, threads, grid, paths,
        budget, width, height, image_ref_paths;
    int rr, csv, have_vp;
    qmc_gi_scatter scatter;
    qmc_camera cam;
} args;

enum {
    OPT_SCENE = 1, OPT_SAMPLERS, OPT_EPS, OPT_DN, OPT_T, OPT_M, OPT_SCATTER,
    OPT_SEEDS, OPT_MAX_PATHS, OPT_THREADS, OPT_N, OPT_ELEMENT_SIZE, OPT_UNIT,
    OPT_SCALE,
    OPT_REFERENCE, OPT_MAKE_REFERENCE, OPT_PATHS, OPT_CURVES, OPT_BUDGET,
    OPT_FORMAT, OPT_IMAGE_CURVES, OPT_IMAGE_REF_PATHS, OPT_W, OPT_H, OPT_VP,
    OPT_VD, OPT_VU, OPT_VH, OPT_HELP, OPT_VERSION
};

static const cli_option converge_options[] = {
    {OPT_SCENE, "--scene", NULL, 1, "furnace|FILE.{mgf,obj,ply}",
     "the unit-cube furnace of Table 1 (default) or a scene file, MGF, "
     "OBJ+MTL or PLY by its extension (as qmcgi-render reads it)"},
    {OPT_SAMPLERS, "--samplers", NULL, 1, "LIST",
     "comma-separated drand48, eicg, halton, faure, sobol, each optionally "
     ":digit or :owen (default drand48,eicg,halton,faure,sobol,"
     "halton:owen,faure:owen,sobol:owen)"},
    {OPT_EPS, "--eps", NULL, 1, "E",
     "Keller's termination threshold on Delta, >= 0 (default 1e-4)"},
    {OPT_DN, "--dn", NULL, 1, "DN",
     "paths between two Delta tests, >= 1 (default 1000)"},
    {OPT_T, "--T", NULL, 1, "T",
     "successive tests below eps that stop the pass, 1..999 (default 2)"},
    {OPT_M, "--M", NULL, 1, "M|rr",
     "hits per path, 1..64 (fixed depth, default 7), or rr: Russian "
     "roulette (at most 32)"},
    {OPT_SCATTER, "--scatter", NULL, 1, "brdf|cosine",
     "how paths scatter: by the BRDF (default) or cosine-weighted"},
    {OPT_SEEDS, "--seeds", NULL, 1, "K",
     "seeds 1..K for the randomised samplers, 1..64 (default 1)"},
    {OPT_MAX_PATHS, "--max-paths", NULL, 1, "N",
     "most paths of a pass, >= 1 (default 10000000)"},
    {OPT_THREADS, "--threads", NULL, 1, "T",
     "threads, 0..256; 0 = one per CPU (default 1, for timings)"},
    {OPT_N, "--n", NULL, 1, "GRID",
     "furnace elements along each face edge, 1..1024 (default 1)"},
    {OPT_ELEMENT_SIZE, "--element-size", NULL, 1, "S",
     "mesh a scene file into elements of at most S metres, >= 0 "
     "(default 0: its faces)"},
    {OPT_UNIT, "--unit", NULL, 1, CLI_UNIT_METAVAR, CLI_UNIT_HELP},
    {OPT_SCALE, "--scale", NULL, 1, "S", CLI_SCALE_HELP},
    {OPT_REFERENCE, "--reference", NULL, 1, "FILE.csv",
     "the reference solution of a scene file; without it the Delta "
     "columns of a scene other than the furnace are nan"},
    {OPT_MAKE_REFERENCE, "--make-reference", NULL, 1, "FILE.csv",
     "write the reference solution: --paths paths of sobol:owen, seed 1, "
     "under Russian roulette"},
    {OPT_PATHS, "--paths", NULL, 1, "N", "paths of --make-reference, >= 1"},
    {OPT_CURVES, "--curves", NULL, 1, "FILE.csv",
     "error after every dn paths of --budget paths, per sampler and seed"},
    {OPT_BUDGET, "--budget", NULL, 1, "N",
     "paths of --curves, at least 2 dn"},
    {OPT_FORMAT, "--format", NULL, 1, "text|csv",
     "the table as text (default) or CSV"},
    {OPT_IMAGE_CURVES, "--image-curves", NULL, 1, "FILE.csv",
     "with --curves: the error of the rendered image against a reference "
     "render"},
    {OPT_IMAGE_REF_PATHS, "--image-ref-paths", NULL, 1, "N",
     "paths of the reference render (default 16 budget)"},
    {OPT_W, "-x", NULL, 1, "W",
     "width of the --image-curves image, 1..4096 (default 48)"},
    {OPT_H, "-y", NULL, 1, "H",
     "height of the --image-curves image, 1..4096 (default 48)"},
    {OPT_VP, "-vp", NULL, 3, "X Y Z",
     "view point of --image-curves, as qmcgi-render's (default: inside "
     "the furnace, or Radiance's 0 0 0)"},
    {OPT_VD, "-vd", NULL, 3, "X Y Z", "view direction (default 0 1 0)"},
    {OPT_VU, "-vu", NULL, 3, "X Y Z", "view up vector (default 0 0 1)"},
    {OPT_VH, "-vh", NULL, 1, "DEG",
     "horizontal view angle in (0, 180) (default 45; 90 in the furnace)"},
    {OPT_HELP, "--help", "-h", 0, NULL, "print this help and exit"},
    {OPT_VERSION, "--version", NULL, 0, NULL,
     "print the program's and the library's version and exit"},
};

/* Parse the command line into *a: 1 to go on, 0 after a usage error
 * (reported), -1 after --help or --version. */
static int parse_args(int argc, char **argv, args *a)
{
    const char *prog = "qmcgi-converge";
    memset(a, 0, sizeof *a);
    a->scene = "furnace";
    a->samplers = "drand48,eicg,halton,faure,sobol,halton:owen,faure:owen,"
                  "sobol:owen";
    a->eps = 1e-4;
    a->dn = 1000;
    a->T = 2;
    a->M = 7;
    a->seeds = 1;
    a->max_paths = 10000000;
    a->threads = 1;
    a->grid = 1;
    a->unit.scale = 1.0;
    a->scatter = QMC_GI_SCATTER_BRDF;
    a->width = 48;
    a->height = 48;
    qmc_camera_default(&a->cam);
    a->cam.vv = 0;
    size_t nopts = sizeof converge_options / sizeof converge_options[0];
    cli_parser p;
    cli_init(&p, argc, argv, prog, converge_options, nopts);
    const char *v[3];
    const cli_option *o;
    int id;
    while ((id = cli_next(&p, v, &o)) != CLI_END) {
        const char *why = NULL;
        switch (id) {
        case CLI_ERROR:
            return 0;
        case CLI_POSITIONAL:
            fprintf(stderr, "%s: unexpected argument '%s' (the scene is "
                            "--scene FILE)\n",
                    prog, v[0]);
            return 0;
        case OPT_HELP:
            cli_help(stdout, prog, "[OPTIONS]",
                     "What accuracy costs in paths and seconds, per sampler "
                     "(Keller 1996, Tables 1 and 2): for each sampler the "
                     "particle pass with Keller's adaptive termination, then "
                     "the columns N, Delta_u(N), Delta_w(N) and seconds. "
                     "The deviation is from the exact solution of the "
                     "furnace, or from a reference solution (--reference) "
                     "of a scene file (MGF, OBJ+MTL or PLY).",
                     converge_options, nopts,
                     "Exit status: 0 success, 1 failure, 2 usage error.");
            return -1;
        case OPT_VERSION:
            cli_version(stdout, prog);
            return -1;
        case OPT_SCENE:
            a->scene = v[0];
            break;
        case OPT_SAMPLERS:
            a->samplers = v[0];
            break;
        case OPT_EPS:
            if (!parse_double(v[0], &a->eps) || a->eps < 0)
                why = "must be a number >= 0";
            break;
        case OPT_DN:
            if (!parse_uint(v[0], &a->dn) || a->dn == 0)
                why = "must be a whole number >= 1";
            break;
        case OPT_T:
            if (!parse_uint(v[0], &a->T) || a->T == 0 || a->T >= 1000)
                why = "must be a whole number, 1..999";
            break;
        case OPT_M:
            a->rr = !strcmp(v[0], "rr");
            if (a->rr)
                a->M = 32;
            else if (!parse_uint(v[0], &a->M) || a->M < 1 || a->M > 64)
                why = "must be a whole number, 1..64, or rr";
            break;
        case OPT_SCATTER:
            if (!strcmp(v[0], "brdf"))
                a->scatter = QMC_GI_SCATTER_BRDF;
            else if (!strcmp(v[0], "cosine"))
                a->scatter = QMC_GI_SCATTER_COSINE;
            else
                why = "must be brdf or cosine";
            break;
        case OPT_SEEDS:
            if (!parse_uint(v[0], &a->seeds) || a->seeds < 1 ||
                a->seeds > MAX_SEEDS)
                why = "must be a whole number, 1..64";
            break;
        case OPT_MAX_PATHS:
            if (!parse_uint(v[0], &a->max_paths) || a->max_paths == 0)
                why = "must be a whole number >= 1";
            break;
        case OPT_THREADS:
            if (!parse_uint(v[0], &a->threads) || a->threads > 256)
                why = "must be a whole number, 0..256";
            break;
        case OPT_N:
            if (!parse_uint(v[0], &a->grid) || a->grid < 1 || a->grid > 1024)
                why = "must be a whole number, 1..1024";
            break;
        case OPT_ELEMENT_SIZE:
            if (!parse_double(v[0], &a->element_size) || a->element_size < 0)
                why = "must be a length in metres >= 0";
            break;
        case OPT_UNIT:
        case OPT_SCALE:
            why = cli_scene_scale(id == OPT_UNIT, v[0], o, &a->unit);
            break;
        case OPT_REFERENCE:
            a->reference = v[0];
            break;
        case OPT_MAKE_REFERENCE:
            a->make_reference = v[0];
            break;
        case OPT_PATHS:
            if (!parse_uint(v[0], &a->paths) || a->paths == 0)
                why = "must be a whole number >= 1";
            break;
        case OPT_CURVES:
            a->curves = v[0];
            break;
        case OPT_BUDGET:
            if (!parse_uint(v[0], &a->budget) || a->budget == 0)
                why = "must be a whole number >= 1";
            break;
        case OPT_IMAGE_CURVES:
            a->image_curves = v[0];
            break;
        case OPT_IMAGE_REF_PATHS:
            if (!parse_uint(v[0], &a->image_ref_paths) ||
                a->image_ref_paths == 0)
                why = "must be a whole number >= 1";
            break;
        case OPT_W:
        case OPT_H: {
            unsigned long long *d = id == OPT_W ? &a->width : &a->height;
            if (!parse_uint(v[0], d) || *d < 1 || *d > 4096)
                why = "must be a whole number of pixels, 1..4096";
            break;
        }
        case OPT_VH:
            if (!parse_double(v[0], &a->cam.vh) ||
                !(a->cam.vh > 0 && a->cam.vh < 180))
                why = "must be an angle in degrees, in (0, 180)";
            break;
        case OPT_VP:
        case OPT_VD:
        case OPT_VU: {
            double *t = id == OPT_VP ? a->cam.vp : id == OPT_VD ? a->cam.vd
                                                                 : a->cam.vu;
            if (!parse_double(v[0], &t[0]) || !parse_double(v[1], &t[1]) ||
                !parse_double(v[2], &t[2]))
                why = "must be three finite numbers";
            if (id == OPT_VP)
                a->have_vp = 1;
            break;
        }
        case OPT_FORMAT:
            if (!strcmp(v[0], "csv"))
                a->csv = 1;
            else if (strcmp(v[0], "text"))
                why = "must be text or csv";
            break;
        }
        if (why) {
            cli_bad_value(prog, o, v, why);
            return 0;
        }
    }
    if (!cli_check_scene_scale(prog, &a->unit, a->scene))
        return 0;
    if (a->make_reference && !a->paths) {
        fprintf(stderr, "qmcgi-converge: --make-reference needs --paths\n");
        return 0;
    }
    if (a->image_curves && !a->curves) {
        fprintf(stderr, "qmcgi-converge: --image-curves goes with "
                        "--curves\n");
        return 0;
    }
    if (a->curves && (!a->budget || a->budget < 2 * a->dn)) {
        fprintf(stderr, "qmcgi-converge: --curves needs --budget of at "
                        "least 2 dn\n");
        return 0;
    }
    return 1;
}

static void base_options(const args *a, qmc_gi_options *o)
{
    qmc_gi_options_default(o);
    o->termination = a->rr ? QMC_GI_RUSSIAN_ROULETTE : QMC_GI_FIXED_DEPTH;
    o->max_depth = (unsigned)a->M;
    o->eps = a->eps;
    o->dn = a->dn;
    o->T = (unsigned)a->T;
    o->max_paths = a->max_paths;
    o->threads = (unsigned)a->threads;
    o->scatter = a->scatter;
}

static const char *status_text(qmc_status st)
{
    const char *s = qmc_status_string(st);
    return s ? s : "error";
}

/* Table mode: adaptive termination per sampler and seed. */
static int table(const args *a, const qmc_scene *scene, const target *t,
                 const sampler *smp, size_t ns)
{
    qmc_gi_options o;
    base_options(a, &o);
    int trunc = t->truncated > 0;
    if (a->csv)
        printf("sampler,seed,N,converged,delta_u,delta_w%s,seconds,rays,"
               "rays_per_path,us_per_path\n",
               trunc ? ",delta_w_trunc" : "");
    else
        printf("%-12s %5s %9s %12s %12s%s %9s %10s %8s\n", "sampler", "seed",
               "N", "Delta_u(N)", "Delta_w(N)",
               trunc ? "  Delta_w(trunc)" : "", "seconds", "rays/path",
               "us/path");
    for (size_t i = 0; i < ns; i++) {
        unsigned nseeds = randomised(&smp[i]) ? (unsigned)a->seeds : 1;
        double mN = 0, mu = 0, mw = 0, mt = 0, ms = 0, mr = 0;
        for (unsigned s = 0; s < nseeds; s++) {
            o.sampler = smp[i].kind;
            o.scramble = smp[i].scramble;
            o.seed = randomised(&smp[i]) ? s + 1 : 0;
            result r;
            qmc_status st = run_one(scene, &o, t, NULL, 0, NULL, &r);
            if (st != QMC_OK) {
                fprintf(stderr, "qmcgi-converge: %s: %s\n", smp[i].name,
                        status_text(st));
                return 0;
            }
            double rpp = (double)r.rays / (double)r.paths;
            double upp = 1e6 * r.seconds / (double)r.paths;
            char seed[16];
            snprintf(seed, sizeof seed, "%llu", (unsigned long long)o.seed);
            if (a->csv) {
                printf("%s,%s,%llu,%d,%.17g,%.17g", smp[i].name, seed,
                       (unsigned long long)r.paths, r.converged, r.e.du,
                       r.e.dw);
                if (trunc)
                    printf(",%.17g", r.e.dw_trunc);
                printf(",%.17g,%llu,%.17g,%.17g\n", r.seconds,
                       (unsigned long long)r.rays, rpp, upp);
            } else {
                printf("%-12s %5s %8llu%s %12.6g %12.6g", smp[i].name, seed,
                       (unsigned long long)r.paths, r.converged ? " " : "*",
                       r.e.du, r.e.dw);
                if (trunc)
                    printf("  %15.6g", r.e.dw_trunc);
                printf(" %9.3f %10.3f %8.3f\n", r.seconds, rpp, upp);
            }
            mN += (double)r.paths / nseeds;
            mu += r.e.du / nseeds;
            mw += r.e.dw / nseeds;
            mt += r.e.dw_trunc / nseeds;
            ms += r.seconds / nseeds;
            mr += rpp / nseeds;
        }
        if (nseeds > 1) {
            if (a->csv) {
                printf("%s,mean,%.17g,,%.17g,%.17g", smp[i].name, mN, mu, mw);
                if (trunc)
                    printf(",%.17g", mt);
                printf(",%.17g,,%.17g,%.17g\n", ms, mr, 1e6 * ms / mN);
            } else {
                printf("%-12s %5s %8.0f  %12.6g %12.6g", smp[i].name, "mean",
                       mN, mu, mw);
                if (trunc)
                    printf("  %15.6g", mt);
                printf(" %9.3f %10.3f %8.3f\n", ms, mr, 1e6 * ms / mN);
            }
        }
        fflush(stdout);
    }
    if (!a->csv)
        puts("(* = stopped at --max-paths, not converged)");
    return 1;
}

/* Curve mode: a fixed budget per sampler and seed, the error every dn. */
static int curves(const args *a, const qmc_scene *scene, const target *t,
                  const sampler *smp, size_t ns)
{
    FILE *f = fopen(a->curves, "w");
    if (!f) {
        fprintf(stderr, "qmcgi-converge: cannot write %s\n", a->curves);
        return 0;
    }
    qmc_gi_options o;
    base_options(a, &o);
    o.eps = 0;
    o.max_paths = a->budget;
    size_t cap = (size_t)(a->budget / a->dn) + 2;
    size_t nseeds_max = (size_t)a->seeds;
    curve_point *pts = calloc(cap * nseeds_max, sizeof *pts);
    double *x = calloc(cap, sizeof *x), *ts = calloc(cap, sizeof *ts);
    double *y = calloc(cap, sizeof *y);
    int ok = pts && x && ts && y;
    fprintf(f, "sampler,N,seconds,delta_w,delta_w_sd,delta_u,delta_u_sd,"
               "seeds\n");
    printf("%-12s %5s %8s %8s %9s %9s %10s %10s %10s %10s\n", "sampler",
           "seeds", "slope_N", "slope_t", "us/path", "rays/path", "N(1%)",
           "s(1%)", "N(0.1%)", "s(0.1%)");
    for (size_t i = 0; ok && i < ns; i++) {
        unsigned nseeds = randomised(&smp[i]) ? (unsigned)a->seeds : 1;
        size_t n = cap;
        double rays = 0, secs = 0;
        o.sampler = smp[i].kind;
        o.scramble = smp[i].scramble;
        for (unsigned s = 0; ok && s < nseeds; s++) {
            o.seed = randomised(&smp[i]) ? s + 1 : 0;
            result r;
            size_t got = 0;
            qmc_status st =
                run_one(scene, &o, t, pts + s * cap, cap, &got, &r);
            if (st != QMC_OK) {
                fprintf(stderr, "qmcgi-converge: %s: %s\n", smp[i].name,
                        status_text(st));
                ok = 0;
                break;
            }
            if (got < n)
                n = got;
            rays += (double)r.rays / nseeds;
            secs += r.seconds / nseeds;
        }
        if (!ok)
            break;
        for (size_t j = 0; j < n; j++) {
            double mw = 0, mu = 0, vw = 0, vu = 0, mt = 0;
            for (unsigned s = 0; s < nseeds; s++) {
                const curve_point *p = &pts[s * cap + j];
                mw += p->dw / nseeds;
                mu += p->du / nseeds;
                mt += p->seconds / nseeds;
            }
            for (unsigned s = 0; s < nseeds; s++) {
                const curve_point *p = &pts[s * cap + j];
                vw += (p->dw - mw) * (p->dw - mw);
                vu += (p->du - mu) * (p->du - mu);
            }
            double sw = nseeds > 1 ? sqrt(vw / (nseeds - 1)) : 0;
            double su = nseeds > 1 ? sqrt(vu / (nseeds - 1)) : 0;
            fprintf(f, "%s,%llu,%.9g,%.9g,%.9g,%.9g,%.9g,%u\n", smp[i].name,
                    (unsigned long long)pts[j].paths, mt, mw, sw, mu, su,
                    nseeds);
            x[j] = (double)pts[j].paths;
            ts[j] = mt;
            y[j] = mw;
        }
        /* slopes over the last 7/8 of the budget: the first steps are
         * dominated by the few first points */
        double xmin = (double)a->budget / 8;
        double tmin = ts[n ? n - 1 : 0] / 8;
        double slope_n = loglog_slope(x, y, n, xmin);
        double slope_t = loglog_slope(ts, y, n, tmin);
        double upp = 1e6 * secs / (double)a->budget;
        printf("%-12s %5u %8.3f %8.3f %9.3f %9.3f", smp[i].name, nseeds,
               slope_n, slope_t, upp, rays / (double)a->budget);
        static const double goals[2] = {1e-2, 1e-3};
        for (int g = 0; g < 2; g++) {
            size_t j = reach(y, n, goals[g]);
            if (j < n) {
                printf(" %10llu %10.3f", (unsigned long long)x[j], ts[j]);
            } else if (n > 0 && slope_n < -0.2) {
                /* not reached: extrapolated along the fitted slope from
                 * the last step, marked with ~ */
                double N = x[n - 1] * pow(y[n - 1] / goals[g], -1 / slope_n);
                char a[32], b[32];
                snprintf(a, sizeof a, "~%.3g", N);
                snprintf(b, sizeof b, "~%.3g", N * 1e-6 * upp);
                printf(" %10s %10s", a, b);
            } else {
                printf(" %10s %10s", "-", "-");
            }
        }
        putchar('\n');
        fflush(stdout);
    }
    free(pts);
    free(x);
    free(ts);
    free(y);
    if (fclose(f) != 0)
        ok = 0;
    return ok;
}

/* ---- image error ------------------------------------------------------- */
/* Render with a finished pass of o (o.max_paths paths); rgb has w*h*3. */
static qmc_status render_after(const qmc_scene *scene, const qmc_gi_options *o,
                               const qmc_camera *cam, uint32_t w, uint32_t h,
                               float *rgb, double *seconds)
{
    qmc_gi *g = NULL;
    qmc_status st = qmc_gi_create(&g, scene, o);
    double t0 = now();
    if (st == QMC_OK)
        st = qmc_gi_simulate(g, NULL);
    *seconds = now() - t0;
    if (st == QMC_OK)
        st = qmc_gi_render(g, cam, w, h, rgb);
    qmc_gi_destroy(g);
    return st;
}

/* Relative RMS difference of two images: sqrt(mean |a - b|^2 / 3) over
 * the mean of |b| / sqrt(3). */
static double image_error(const float *a, const float *b, size_t n)
{
    double d2 = 0, m = 0;
    for (size_t i = 0; i < n; i++) {
        const float *p = a + 3 * i, *q = b + 3 * i;
        double s = 0, r = 0;
        for (int c = 0; c < 3; c++) {
            double d = (double)p[c] - q[c];
            s += d * d;
            r += (double)q[c] * q[c];
        }
        d2 += s / 3;
        m += sqrt(r / 3);
    }
    return m > 0 ? sqrt(d2 / (double)n) / (m / (double)n) : NAN;
}

/* The image error against a reference render (scrambled Sobol' with
 * image_ref_paths paths), after N = dn, 2 dn, 4 dn ... <= budget paths.
 * The pixel samples of a render depend on the solver's seed, so there is
 * one reference render per seed (0 for the unscrambled sequences, 1..K),
 * and every image is compared with the reference of its own seed: the
 * difference is what the particle pass leaves in the image (indirect
 * light, photons), not the noise of the pixel samples. */
static int image_curves(const args *a, const qmc_scene *scene,
                        const sampler *smp, size_t ns)
{
    uint32_t w = (uint32_t)a->width, h = (uint32_t)a->height;
    size_t n = (size_t)w * h, nref = (size_t)a->seeds + 1;
    float *ref = malloc(nref * 3 * n * sizeof *ref);
    float *img = malloc(3 * n * sizeof *img);
    int *have = calloc(nref, sizeof *have);
    FILE *f = fopen(a->image_curves, "w");
    int ok = ref && img && have && f;
    qmc_gi_options o;
    base_options(a, &o);
    o.eps = 0;
    uint64_t ref_paths =
        a->image_ref_paths ? a->image_ref_paths : 16 * a->budget;
    double secs;
    if (ok) {
        fprintf(f, "# reference renders: %llu paths of sobol:owen with the "
                   "seed of the run, %ux%u\n",
                (unsigned long long)ref_paths, w, h);
        fputs("sampler,N,seconds,image_error,image_error_sd,seeds\n", f);
    }
    for (size_t i = 0; ok && i < ns; i++) {
        unsigned nseeds = randomised(&smp[i]) ? (unsigned)a->seeds : 1;
        for (uint64_t N = a->dn; ok && N <= a->budget; N *= 2) {
            double e[MAX_SEEDS], me = 0, ve = 0, mt = 0;
            for (unsigned s = 0; ok && s < nseeds; s++) {
                unsigned seed = randomised(&smp[i]) ? s + 1 : 0;
                float *r = ref + (size_t)seed * 3 * n;
                qmc_status st = QMC_OK;
                if (!have[seed]) {
                    o.sampler = QMC_SEQ_SOBOL;
                    o.scramble = QMC_SCRAMBLE_OWEN;
                    o.seed = seed;
                    o.max_paths = ref_paths;
                    st = render_after(scene, &o, &a->cam, w, h, r, &secs);
                    have[seed] = st == QMC_OK;
                }
                o.sampler = smp[i].kind;
                o.scramble = smp[i].scramble;
                o.seed = seed;
                o.max_paths = N;
                if (st == QMC_OK)
                    st = render_after(scene, &o, &a->cam, w, h, img, &secs);
                if (st != QMC_OK) {
                    fprintf(stderr, "qmcgi-converge: %s: %s\n", smp[i].name,
                            status_text(st));
                    ok = 0;
                    break;
                }
                e[s] = image_error(img, r, n);
                me += e[s] / nseeds;
                mt += secs / nseeds;
            }
            if (!ok)
                break;
            for (unsigned s = 0; s < nseeds; s++)
                ve += (e[s] - me) * (e[s] - me);
            fprintf(f, "%s,%llu,%.9g,%.9g,%.9g,%u\n", smp[i].name,
                    (unsigned long long)N, mt, me,
                    nseeds > 1 ? sqrt(ve / (nseeds - 1)) : 0.0, nseeds);
        }
    }
    if (f && fclose(f) != 0)
        ok = 0;
    free(ref);
    free(img);
    free(have);
    return ok;
}

int main(int argc, char **argv)
{
    args a;
    int parsed = parse_args(argc, argv, &a);
    if (parsed <= 0)
        return parsed < 0 ? 0 : 2;
    sampler smp[MAX_SAMPLERS];
    size_t ns = parse_samplers(a.samplers, smp);
    if (ns == 0) {
        fprintf(stderr, "qmcgi-converge: --samplers %s: must be a "
                        "comma-separated list of drand48, eicg, halton, "
                        "faure, sobol, each optionally :digit or :owen "
                        "(not hammersley, which needs a fixed N)\n",
                a.samplers);
        return 2;
    }
    int furnace = !strcmp(a.scene, "furnace");
    qmc_scene *scene = NULL;
    qmc_status st;
    if (furnace) {
        st = qmc_scene_make_furnace(&scene, (unsigned)a.grid, 0.5, 0.5, NULL);
    } else {
        qmc_scene_options so;
        qmc_scene_options_default(&so);
        so.element_size = a.element_size;
        so.scale = a.unit.scale;
        qmc_error_info err;
        memset(&err, 0, sizeof err);
        /* by the extension, as qmcgi-render reads scenes */
        st = qmc_scene_load(&scene, a.scene, &so, &err);
        if (st != QMC_OK) {
            char msg[600];
            qmc_error_format(&err, msg, sizeof msg);
            fprintf(stderr, "qmcgi-converge: %s\n", msg);
            return 1;
        }
    }
    if (st != QMC_OK) {
        fprintf(stderr, "qmcgi-converge: %s\n", status_text(st));
        return 1;
    }
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    qmc_scene_get_info(scene, &info);
    if (info.emitter_count == 0) {
        /* as qmcgi-render says it (a PLY file has no materials, so no
         * light) */
        fprintf(stderr, "qmcgi-converge: %s: the scene has no light source\n",
                a.scene);
        qmc_scene_destroy(scene);
        return 1;
    }
    size_t K = info.element_count;
    double *ref = malloc(3 * K * sizeof *ref);
    double *area = malloc(K * sizeof *area);
    int rc = 0;
    if (!ref || !area) {
        fprintf(stderr, "qmcgi-converge: out of memory\n");
        rc = 1;
        goto done;
    }
    for (size_t k = 0; k < K; k++)
        area[k] = qmc_scene_element_get(scene, k)->area;

    if (a.make_reference) {
        qmc_gi_options o;
        base_options(&a, &o);
        o.termination = QMC_GI_RUSSIAN_ROULETTE;
        o.max_depth = 32;
        o.sampler = QMC_SEQ_SOBOL;
        o.scramble = QMC_SCRAMBLE_OWEN;
        o.seed = 1;
        o.eps = 0;
        o.max_paths = a.paths;
        o.dn = a.paths < 100000 ? a.paths : 100000;
        o.threads = (unsigned)a.threads;
        qmc_gi *g = NULL;
        qmc_gi_report rep;
        memset(&rep, 0, sizeof rep);
        rep.struct_size = sizeof rep;
        double t0 = now();
        st = qmc_gi_create(&g, scene, &o);
        if (st == QMC_OK)
            st = qmc_gi_simulate(g, &rep);
        if (st == QMC_OK)
            st = qmc_gi_estimate_get(g, ref, K);
        result r;
        memset(&r, 0, sizeof r);
        r.paths = rep.paths;
        r.rays = rep.rays;
        r.seconds = now() - t0;
        qmc_gi_destroy(g);
        if (st == QMC_OK)
            st = write_reference(a.make_reference, ref, K, argc, argv, &r);
        if (st != QMC_OK) {
            fprintf(stderr, "qmcgi-converge: reference: %s\n",
                    status_text(st));
            rc = 1;
        } else {
            printf("reference: %zu elements, %llu paths, %.1f s -> %s\n", K,
                   (unsigned long long)r.paths, r.seconds, a.make_reference);
        }
        goto done;
    }

    target t;
    t.K = K;
    t.ref = ref;
    t.area = area;
    t.truncated = 0;
    if (furnace) {
        for (size_t i = 0; i < 3 * K; i++)
            ref[i] = 1.0;
        t.scale = 1.0;
        if (!a.rr)
            t.truncated = 1.0 - ldexp(1.0, -(int)(a.M + 1));
    } else if (a.reference) {
        st = read_reference(a.reference, ref, K);
        if (st != QMC_OK) {
            fprintf(stderr, "qmcgi-converge: %s: %s (a reference of %zu "
                            "elements expected)\n",
                    a.reference, status_text(st), K);
            rc = 1;
            goto done;
        }
        t.scale = reference_scale(scene, ref, K);
    } else {
        /* no reference: the deviations print as NaN */
        for (size_t i = 0; i < 3 * K; i++)
            ref[i] = NAN;
        t.scale = 1.0;
    }
    if (!a.csv) {
        printf("# scene %s: %zu elements, %zu emitters, %zu triangles\n",
               furnace ? "furnace" : a.scene, K, info.emitter_count,
               info.triangle_count);
        printf("# eps %g, dn %llu, T %llu, %s, scatter %s, threads %llu\n",
               a.eps, a.dn, a.T,
               a.rr ? "Russian roulette" : "fixed depth", 
               a.scatter == QMC_GI_SCATTER_COSINE ? "cosine" : "brdf",
               a.threads);
        if (!a.rr)
            printf("# M = %llu hits per path (5 + 3M = %llu coordinates of "
                   "the sequence per path)\n",
                   a.M, 5 + 3 * a.M);
        if (!furnace && !a.reference)
            printf("# no --reference: Delta_u and Delta_w are nan (make "
                   "one with --make-reference FILE.csv --paths N)\n");
    }
    if (!furnace && !a.reference)
        fprintf(stderr, "qmcgi-converge: %s: no --reference, so the Delta "
                        "columns are nan; make one with --make-reference "
                        "FILE.csv --paths N, then pass --reference "
                        "FILE.csv\n",
                a.scene);
    if (a.curves ? !curves(&a, scene, &t, smp, ns)
                 : !table(&a, scene, &t, smp, ns))
        rc = 1;
    if (rc == 0 && a.image_curves) {
        if (furnace && !a.have_vp) {
            /* inside the cube, looking at the far wall */
            a.cam.vp[0] = 0.5;
            a.cam.vp[1] = 0.05;
            a.cam.vp[2] = 0.5;
            a.cam.vh = 90;
        }
        if (!image_curves(&a, scene, smp, ns))
            rc = 1;
    }
done:
    free(ref);
    free(area);
    qmc_scene_destroy(scene);
    return rc;
}
