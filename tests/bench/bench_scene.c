/*
 * bench_scene: for every scene, the counts of docs/scene.md (triangles,
 * elements, emitters, emitted flux, effects) and the load time of the MGF
 * loader, median of --repeat loads (default 7), next to a baseline measured
 * in the same run: reading the same file and converting every word that
 * looks like a number with strtod (what any loader must at least do).
 * The baseline is given for single-file scenes only.
 *
 * Then the re-meshing table: qmc_scene_remesh of each scene at max_edge =
 * 5 %, 2 % and 1 % of its bounding box diagonal (conforming, and per face
 * only), median thread CPU time of --repeat runs, next to the load time of
 * the same scene measured in the same run (CPU time too).
 *
 *   bench_scene [--repeat R] [--markdown] [--no-load] [--no-remesh]
 *               [FILE.mgf ...]
 *
 * Without files: the scenes of examples/scenes and, when present, of the
 * shared test data (../shared/scenes); the re-meshing table then covers
 * the Cornell box, the office and soda.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qmcgi/scene.h>

#include "bench_util.h"


static volatile double sink;

/* Read the file and strtod every number-like word; -1 if unreadable. */
static double baseline(const char *path, size_t *bytes, int *has_include)
{
    double t0 = bench_now();
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    size_t cap = 1 << 16, n = 0;
    char *b = malloc(cap + 1);
    for (;;) {
        size_t got = fread(b + n, 1, cap - n, f);
        n += got;
        if (n < cap)
            break;
        cap *= 2;
        b = realloc(b, cap + 1);
    }
    fclose(f);
    b[n] = 0;
    double acc = 0;
    *has_include = 0;
    for (char *p = b; *p;) {
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' ||
               *p == '\\')
            p++;
        if (!*p)
            break;
        char *e = p;
        while (*e && *e != ' ' && *e != '\t' && *e != '\n' && *e != '\r')
            e++;
        if ((*p >= '0' && *p <= '9') || *p == '-' || *p == '.' || *p == '+') {
            char *end;
            acc += strtod(p, &end);
        } else if (e - p == 1 && *p == 'i' && (p == b || p[-1] == '\n')) {
            *has_include = 1;
        }
        p = e;
    }
    sink = acc;
    free(b);
    *bytes = n;
    return bench_now() - t0;
}

/* Median CPU time of `repeat` re-meshes of s at relative_edge rel; the
 * last result's info in *out. -1 on failure. */
static double time_remesh(const qmc_scene *s, double rel, int conforming,
                          int repeat, qmc_scene_info *out)
{
    double *t = malloc(sizeof(double) * (size_t)repeat);
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    o.relative_edge = rel;
    o.conforming = conforming;
    for (int r = 0; r < repeat; r++) {
        qmc_scene *m = NULL;
        double t0 = bench_cpu_now();
        qmc_status st = qmc_scene_remesh(s, &o, &m);
        t[r] = bench_cpu_now() - t0;
        if (st != QMC_OK) {
            fprintf(stderr, "remesh: %s\n", qmc_status_string(st));
            free(t);
            return -1;
        }
        memset(out, 0, sizeof *out);
        out->struct_size = sizeof *out;
        qmc_scene_get_info(m, out);
        qmc_scene_destroy(m);
    }
    double med = bench_median(t, repeat);
    free(t);
    return med;
}

static int remesh_table(const char **files, int nf, int repeat, int md)
{
    printf("\n# qmc_scene_remesh: max_edge = a fraction of the bounding box "
           "diagonal; median thread CPU time of %d runs; 'load' is the MGF "
           "load of the same scene (CPU time, same run); elements 'per face' "
           "with conforming = 0\n",
           repeat);
    if (md)
        printf("| scene | faces | fraction | max_edge (m) | elements | "
               "triangles | per face | remesh (ms) | per face (ms) | load "
               "(ms) | remesh / load | ns per element |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    else
        printf("%-30s %7s %6s %9s %9s %9s %9s %9s %9s %9s %7s %8s\n",
               "scene", "faces", "frac", "edge_m", "elements", "triangles",
               "perface", "remesh_ms", "pf_ms", "load_ms", "ratio",
               "ns_elem");
    int bad = 0;
    static const double fr[] = {0.05, 0.02, 0.01};
    for (int i = 0; i < nf; i++) {
        double *tl = malloc(sizeof(double) * (size_t)repeat);
        qmc_scene *s = NULL;
        for (int r = 0; r < repeat; r++) {
            qmc_scene_destroy(s);
            s = NULL;
            double t0 = bench_cpu_now();
            qmc_status st = qmc_scene_load_mgf(&s, files[i], NULL);
            tl[r] = bench_cpu_now() - t0;
            if (st != QMC_OK) {
                bad = 1;
                break;
            }
        }
        if (!s) {
            free(tl);
            continue;
        }
        double load = bench_median(tl, repeat) * 1e3;
        free(tl);
        qmc_scene_info si = {.struct_size = sizeof si};
        qmc_scene_get_info(s, &si);
        const char *name = strstr(files[i], "/scenes/");
        name = name ? name + 8 : files[i];
        for (int k = 0; k < 3; k++) {
            qmc_scene_info a, b;
            double tb = time_remesh(s, fr[k], 0, repeat, &b);
            double ta = time_remesh(s, fr[k], 1, repeat, &a);
            if (ta < 0 || tb < 0) {
                bad = 1;
                continue;
            }
            ta *= 1e3;
            tb *= 1e3;
            double ns = ta * 1e6 / (double)a.element_count;
            if (md)
                printf("| `%s` | %zu | %g | %.4g | %zu | %zu | %zu | %.2f | "
                       "%.2f | %.2f | %.2f | %.0f |\n",
                       name, si.face_count, fr[k], a.mesh_max_edge,
                       a.element_count, a.triangle_count, b.element_count, ta,
                       tb, load, ta / load, ns);
            else
                printf("%-30s %7zu %6g %9.4g %9zu %9zu %9zu %9.2f %9.2f "
                       "%9.2f %7.2f %8.0f\n",
                       name, si.face_count, fr[k], a.mesh_max_edge,
                       a.element_count, a.triangle_count, b.element_count, ta,
                       tb, load, ta / load, ns);
        }
        qmc_scene_destroy(s);
    }
    return bad;
}

int main(int argc, char **argv)
{
    int repeat = 7, md = 0, do_load = 1, do_remesh = 1;
    const char *files[64];
    int nf = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--markdown"))
            md = 1;
        else if (!strcmp(argv[i], "--no-load"))
            do_load = 0;
        else if (!strcmp(argv[i], "--no-remesh"))
            do_remesh = 0;
        else if (nf < 64)
            files[nf++] = argv[i];
    }
    if (repeat < 1 || repeat > 1000)
        repeat = 7;
    static char paths[32][1024];
    const char *rfiles[64];
    int nrf = 0;
    if (nf) {
        for (int i = 0; i < nf; i++)
            rfiles[nrf++] = files[i];
    }
    if (nf == 0) {
        static const char *ex[] = {"cbox.mgf", "furnace.mgf", "gallery.mgf",
                                   "examp1.mgf", "blinds20c.mgf"};
        static const char *sh[] = {"cornell/cbox.mgf",
                                   "radiance/examp1.mgf",
                                   "radiance/blinds20c.mgf",
                                   "renderpark/cube.mgf",
                                   "renderpark/corridor.mgf",
                                   "renderpark/soda.mgf",
                                   "renderpark/office3/office.mgf",
                                   "renderpark/hospital/main.mgf"};
        for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
            snprintf(paths[nf], sizeof paths[nf], "%s/examples/scenes/%s",
                     QMC_SOURCE_DIR, ex[i]);
            files[nf] = paths[nf];
            nf++;
        }
        for (size_t i = 0; i < sizeof sh / sizeof sh[0]; i++) {
            snprintf(paths[nf], sizeof paths[nf], "%s/scenes/%s",
                     QMC_SHARED_DIR, sh[i]);
            FILE *f = fopen(paths[nf], "rb");
            if (!f)
                continue;
            fclose(f);
            files[nf] = paths[nf];
            if (strstr(sh[i], "cbox") || strstr(sh[i], "office") ||
                strstr(sh[i], "soda"))
                rfiles[nrf++] = paths[nf];
            nf++;
        }
        if (nrf == 0) /* no shared data: the shipped Cornell box */
            rfiles[nrf++] = paths[0];
    }
    int bad = 0;
    if (!do_load)
        goto remesh;
    printf("# MGF loader: default options (5 divisions per quarter circle), "
           "median of %d loads\n",
           repeat);
    printf("# flux: luminous flux per side (lm), both sides of two-sided "
           "emitters in 'total'; effects: d diffuse, s glossy/specular, "
           "t transmission, e emitters, n shading normals, c closed\n");
    if (md)
        printf("| scene | triangles | elements | materials | emitters | flux "
               "(lm) | total (lm) | effects | warnings | load (ms) | baseline "
               "(ms) | ratio |\n|---|---|---|---|---|---|---|---|---|---|---|"
               "---|\n");
    else
        printf("%-34s %9s %8s %5s %6s %12s %12s %7s %5s %9s %9s %6s\n", "scene",
               "triangles", "elements", "mats", "emit", "flux_lm", "total_lm",
               "effects", "warn", "load_ms", "base_ms", "ratio");
    for (int i = 0; i < nf; i++) {
        double *t = malloc(sizeof(double) * (size_t)repeat);
        double *tb = malloc(sizeof(double) * (size_t)repeat);
        qmc_scene_info in;
        memset(&in, 0, sizeof in);
        double flux = 0;
        int ok = 1, inc = 0;
        size_t bytes = 0;
        for (int r = 0; r < repeat && ok; r++) {
            tb[r] = baseline(files[i], &bytes, &inc);
            qmc_scene *s = NULL;
            qmc_error_info e;
            double t0 = bench_now();
            qmc_status st = qmc_scene_load_mgf(&s, files[i], &e);
            t[r] = bench_now() - t0;
            if (st != QMC_OK) {
                char b[600];
                qmc_error_format(&e, b, sizeof b);
                fprintf(stderr, "%s\n", b);
                ok = 0;
                bad = 1;
                break;
            }
            if (r == 0) {
                in.struct_size = sizeof in;
                qmc_scene_get_info(s, &in);
                for (size_t k = 0; k < qmc_scene_emitter_count(s); k++)
                    flux += qmc_scene_emitter_get(s, k)->flux_per_side;
            }
            qmc_scene_destroy(s);
        }
        if (ok) {
            const char *name = strstr(files[i], "/scenes/");
            name = name ? name + 8 : files[i];
            char eff[8];
            int p = 0;
            if (in.has_diffuse)
                eff[p++] = 'd';
            if (in.has_specular)
                eff[p++] = 's';
            if (in.has_transmission)
                eff[p++] = 't';
            if (in.has_emitters)
                eff[p++] = 'e';
            if (in.has_shading_normals)
                eff[p++] = 'n';
            if (in.closed)
                eff[p++] = 'c';
            eff[p] = 0;
            double ml = bench_median(t, repeat) * 1e3, mb = bench_median(tb, repeat) * 1e3;
            char base[32] = "-", ratio[32] = "-";
            if (!inc) {
                snprintf(base, sizeof base, "%.3f", mb);
                snprintf(ratio, sizeof ratio, "%.1f", ml / mb);
            }
            if (md)
                printf(
                    "| `%s` | %zu | %zu | %zu | %zu | %.6g | %.6g | %s | %zu "
                    "| %.3f | %s | %s |\n",
                    name, in.triangle_count, in.element_count,
                    in.material_count, in.emitter_count, flux, in.emitted_flux,
                    eff, in.warning_count, ml, base, ratio);
            else
                printf("%-34s %9zu %8zu %5zu %6zu %12.6g %12.6g %7s %5zu "
                       "%9.3f %9s %6s\n",
                       name, in.triangle_count, in.element_count,
                       in.material_count, in.emitter_count, flux,
                       in.emitted_flux, eff, in.warning_count, ml, base, ratio);
        }
        free(t);
        free(tb);
    }
remesh:
    if (do_remesh)
        bad |= remesh_table(rfiles, nrf, repeat, md);
    return bad;
}
