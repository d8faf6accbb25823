/* Tests of the scene module against independent references: the polygon,
 * emitter and flux counts that Greg Ward's reference parser (mgflib) gives
 * for the shared scenes (listed in their README), areas and normals worked
 * out in closed form for every MGF entity, published CIE chromaticities
 * and the published sRGB matrix, and brute-force counts made here from the
 * files' text. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include <float.h>
#include <locale.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "qmc_test.h"
#include "qmcgi/scene.h"

#define PI 3.14159265358979323846

/* ---- helpers ------------------------------------------------------------ */

static qmc_status load_text(qmc_scene **s, const char *text,
                            const qmc_scene_options *opt, qmc_error_info *err)
{
    return qmc_scene_load_mgf_mem(s, text, strlen(text), "t.mgf", opt, err);
}

/* Load text that must succeed. */
static qmc_scene *load_ok(const char *text, const qmc_scene_options *opt)
{
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = load_text(&s, text, opt, &e);
    if (st != QMC_OK) {
        char b[600];
        qmc_error_format(&e, b, sizeof b);
        print_error("load failed: %s\n", b);
    }
    assert_int_equal(st, QMC_OK);
    assert_non_null(s);
    return s;
}

static qmc_scene_info info_of(const qmc_scene *s)
{
    qmc_scene_info in;
    memset(&in, 0, sizeof in);
    in.struct_size = sizeof in;
    assert_int_equal(qmc_scene_get_info(s, &in), QMC_OK);
    return in;
}

/* Load text that must fail with `status` at line:col, the message
 * containing `word`. */
static void load_fails(const char *text, qmc_status status, unsigned long line,
                       unsigned long col, const char *word)
{
    qmc_scene *s = (qmc_scene *)&s; /* must be set to NULL */
    qmc_error_info e;
    qmc_status st = load_text(&s, text, NULL, &e);
    char b[600];
    qmc_error_format(&e, b, sizeof b);
    if (st != status || e.line != line || e.column != col ||
        !strstr(e.message, word))
        print_error("for:\n%s\ngot status %d, '%s'; expected %d at %lu:%lu "
                    "with '%s'\n",
                    text, (int)st, b, (int)status, line, col, word);
    assert_int_equal(st, status);
    assert_null(s);
    assert_int_equal(e.status, status);
    assert_string_equal(e.file, "t.mgf");
    assert_int_equal(e.line, line);
    assert_int_equal(e.column, col);
    assert_non_null(strstr(e.message, word));
    /* the formatted message leads with file:line:column */
    char want[64];
    snprintf(want, sizeof want, "t.mgf:%lu:%lu: ", line, col);
    assert_true(strncmp(b, want, strlen(want)) == 0);
}

static void tri_area_normal(const qmc_scene *s, size_t t, double *area,
                            double n[3])
{
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL);
    const float *a = v + 3 * tr[3 * t], *b = v + 3 * tr[3 * t + 1],
                *c = v + 3 * tr[3 * t + 2];
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)b[k] - a[k];
        e2[k] = (double)c[k] - a[k];
    }
    double x[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                   e1[0] * e2[1] - e1[1] * e2[0]};
    double l = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    *area = 0.5 * l;
    for (int k = 0; k < 3; k++)
        n[k] = l > 0 ? x[k] / l : 0;
}

/* Sum of triangle areas, recomputed from the arrays. */
static double triangle_area_sum(const qmc_scene *s)
{
    size_t nt;
    qmc_scene_triangles(s, &nt);
    double sum = 0;
    for (size_t t = 0; t < nt; t++) {
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        sum += a;
    }
    return sum;
}

/* Signed volume enclosed by the triangles (divergence theorem): positive
 * when they face outward. */
static double signed_volume(const qmc_scene *s)
{
    size_t nt;
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, &nt);
    double vol = 0;
    for (size_t t = 0; t < nt; t++) {
        const float *a = v + 3 * tr[3 * t], *b = v + 3 * tr[3 * t + 1],
                    *c = v + 3 * tr[3 * t + 2];
        vol += ((double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
                (double)a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
                (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0])) /
               6.0;
    }
    return vol;
}

/* Centroid of element k (area-weighted over its triangles). */
static void element_centroid(const qmc_scene *s, size_t k, double c[3])
{
    const qmc_scene_element *e = qmc_scene_element_get(s, k);
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL);
    double w = 0;
    c[0] = c[1] = c[2] = 0;
    for (uint32_t t = e->first_triangle;
         t < e->first_triangle + e->triangle_count; t++) {
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        for (int j = 0; j < 3; j++)
            c[j] += a *
                    ((double)v[3 * tr[3 * t] + j] + v[3 * tr[3 * t + 1] + j] +
                     v[3 * tr[3 * t + 2] + j]) /
                    3.0;
        w += a;
    }
    for (int j = 0; j < 3; j++)
        c[j] /= w;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Luminance Y of an RGB triple in the default primaries: the published
 * closed form of the RGB->XYZ middle row, worked out here from the MGF
 * primaries R(.64,.33) G(.29,.60) B(.15,.06), white (1/3,1/3). */
static double lum_default(const double rgb[3])
{
    /* solve P S = W for the white scale S, Y row = S (y's are 1) */
    double P[3][3] = {{.64 / .33, .29 / .60, .15 / .06},
                      {1, 1, 1},
                      {.03 / .33, .11 / .60, .79 / .06}};
    double W[3] = {1, 1, 1};
    /* Cramer's rule */
    double det = P[0][0] * (P[1][1] * P[2][2] - P[1][2] * P[2][1]) -
                 P[0][1] * (P[1][0] * P[2][2] - P[1][2] * P[2][0]) +
                 P[0][2] * (P[1][0] * P[2][1] - P[1][1] * P[2][0]);
    double S[3];
    for (int c = 0; c < 3; c++) {
        double M[3][3];
        memcpy(M, P, sizeof M);
        for (int r = 0; r < 3; r++)
            M[r][c] = W[r];
        S[c] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) /
               det;
    }
    return S[0] * rgb[0] + S[1] * rgb[1] + S[2] * rgb[2];
}

/* ---- the shared scenes ----------------------------------------------------
 */

typedef struct {
    const char *path;
    size_t polygons; /* mgflib, 5 divisions per quarter circle */
    size_t emitters; /* emitting polygons, worked out from the README */
    double flux;     /* one side, lm (README) */
    double flux_tol; /* relative */
    int specular, transmission;
} shared_scene;

static const shared_scene shared[] = {
    /* 1 quad, 38.7 klm */
    {"cornell/cbox.mgf", 17, 1, 38.7e3, 0.002, 0, 0},
    /* 2 tubes, one cyl each = 4 * 5 quads */
    {"radiance/examp1.mgf", 206, 40, 8.7e3, 0.01, 1, 0},
    {"radiance/blinds20c.mgf", 66, 0, 0, 0, 1, 0},
    {"renderpark/cube.mgf", 66, 2, 2.0e5, 1e-6, 1, 0},
    {"renderpark/corridor.mgf", 707, 57, 2.28e6, 0.005, 1, 0},
    /* 5 spheres of 2 * 5 bands of 4 * 5 quads */
    {"renderpark/soda.mgf", 77251, 1000, 1.6e3, 0.01, 1, 1},
    /* 2 faces + 1 sphere */
    {"renderpark/office3/office.mgf", 18579, 202, 16.7e3, 0.01, 1, 1},
    {"renderpark/hospital/main.mgf", 15834, 44, 13.5e3, 0.01, 1, 0},
};

static int shared_dir_present(void)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/scenes/README.md", QMC_SHARED_DIR);
    return access(p, R_OK) == 0;
}

static void shared_scenes_match_mgflib_counts(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    for (size_t i = 0; i < sizeof shared / sizeof shared[0]; i++) {
        const shared_scene *r = &shared[i];
        char p[1024];
        snprintf(p, sizeof p, "%s/scenes/%s", QMC_SHARED_DIR, r->path);
        qmc_scene *s = NULL;
        qmc_error_info e;
        qmc_status st = qmc_scene_load_mgf(&s, p, &e);
        if (st != QMC_OK) {
            char b[600];
            qmc_error_format(&e, b, sizeof b);
            print_error("%s\n", b);
        }
        assert_int_equal(st, QMC_OK);
        qmc_scene_info in = info_of(s);
        if (in.element_count != r->polygons || in.emitter_count != r->emitters)
            print_error("%s: %zu elements, %zu emitters\n", r->path,
                        in.element_count, in.emitter_count);
        assert_int_equal(in.element_count, r->polygons);
        assert_int_equal(in.emitter_count, r->emitters);
        assert_int_equal(qmc_scene_emitter_count(s), r->emitters);
        /* every element has 1 or 2 triangles (MGF primitives become
         * quads and triangles), except faces with more vertices */
        assert_true(in.triangle_count >= in.element_count);
        double flux = 0, flux_sides = 0;
        for (size_t k = 0; k < in.emitter_count; k++) {
            const qmc_scene_emitter *em = qmc_scene_emitter_get(s, k);
            flux += em->flux_per_side;
            flux_sides += em->flux_per_side * em->sides;
            const qmc_scene_element *el = qmc_scene_element_get(s, em->element);
            assert_true(em->area == el->area);
        }
        if (r->flux > 0)
            assert_true(fabs(flux - r->flux) <= r->flux_tol * r->flux + 50);
        assert_true(fabs(flux_sides - in.emitted_flux) <=
                    1e-9 * in.emitted_flux);
        assert_int_equal(in.has_specular, r->specular);
        assert_int_equal(in.has_transmission, r->transmission);
        assert_int_equal(in.has_emitters, r->emitters > 0);
        assert_true(in.has_diffuse);
        /* element areas add up to the triangles' */
        double ta = triangle_area_sum(s);
        assert_true(fabs(ta - in.total_area) <= 1e-6 * ta);
        qmc_scene_destroy(s);
    }
}

/* Count faces and their triangles straight from the text of a file that
 * has only v/p/f geometry and no includes (cbox, cube). */
static void count_faces(const char *path, size_t *faces, size_t *tris,
                        size_t *mats)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[8192];
    *faces = *tris = *mats = 0;
    while (fgets(line, sizeof line, f)) {
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (p[0] == 'f' && (p[1] == ' ' || p[1] == '\t')) {
            size_t words = 0;
            for (char *q = strtok(p, " \t\r\n"); q; q = strtok(NULL, " \t\r\n"))
                words++;
            (*faces)++;
            *tris += words - 3;
        } else if (p[0] == 'm' && p[1] == ' ' && strstr(p, " =")) {
            (*mats)++;
        }
    }
    fclose(f);
}

static void simple_scenes_match_their_text(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    const char *files[] = {"cornell/cbox.mgf", "renderpark/cube.mgf"};
    for (int i = 0; i < 2; i++) {
        char p[1024];
        snprintf(p, sizeof p, "%s/scenes/%s", QMC_SHARED_DIR, files[i]);
        size_t faces, tris, mats;
        count_faces(p, &faces, &tris, &mats);
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_load_mgf(&s, p, NULL), QMC_OK);
        qmc_scene_info in = info_of(s);
        assert_int_equal(in.element_count, faces);
        assert_int_equal(in.triangle_count, tris);
        assert_int_equal(in.material_count, mats); /* each used once */
        qmc_scene_destroy(s);
    }
}

/* The Cornell box: published geometry and the spectra's CIE values. */
static void cornell_box_values(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    char p[1024];
    snprintf(p, sizeof p, "%s/scenes/cornell/cbox.mgf", QMC_SHARED_DIR);
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_load_mgf(&s, p, NULL), QMC_OK);
    qmc_scene_info in = info_of(s);
    /* the box spans x 0..556 mm, y 0..548.8 mm, z 0..559.2 mm */
    assert_float_equal(in.bounds_min[0], 0.0, 1e-6);
    assert_float_equal(in.bounds_max[0], 0.556, 1e-6);
    assert_float_equal(in.bounds_max[1], 0.5488, 1e-6);
    assert_float_equal(in.bounds_max[2], 0.5592, 1e-6);
    /* the light: 130 x 105 mm, facing -y, one-sided */
    const qmc_scene_emitter *em = qmc_scene_emitter_get(s, 0);
    assert_non_null(em);
    assert_float_equal(em->area, 0.130 * 0.105, 1e-9);
    assert_int_equal(em->sides, 1);
    const qmc_scene_element *el = qmc_scene_element_get(s, em->element);
    assert_float_equal(el->normal[1], -1.0, 1e-6);
    assert_float_equal(em->flux_per_side, 2835000 * 0.130 * 0.105, 1.0);
    /* the floor faces up, walls face inward */
    const qmc_scene_element *floor = qmc_scene_element_get(s, 0);
    assert_float_equal(floor->normal[1], 1.0, 1e-6);
    /* materials: Y of rho_d is the file's rd; xy of the colour as
     * integrated from the CIE table (shared notes: white .3336 .3342,
     * green .3155 .4881, red .5475 .3294) */
    static const struct {
        const char *name;
        double Y, x, y;
    } ref[] = {{"cb_white", .7363, .3336, .3342},
               {"cb_green", .2979, .3155, .4881},
               {"cb_red", .1555, .5475, .3294}};
    for (size_t i = 0; i < 3; i++) {
        const qmc_material *m = NULL;
        for (size_t j = 0; j < in.material_count; j++)
            if (qmc_scene_material_get(s, j)->name &&
                !strcmp(qmc_scene_material_get(s, j)->name, ref[i].name))
                m = qmc_scene_material_get(s, j);
        assert_non_null(m);
        assert_float_equal(lum_default(m->rho_d), ref[i].Y, 1e-9);
        double rgb[3];
        assert_int_equal(qmc_xy_to_rgb(ref[i].x, ref[i].y, ref[i].Y, NULL, rgb),
                         QMC_OK);
        for (int c = 0; c < 3; c++)
            assert_float_equal(m->rho_d[c], rgb[c], 3e-3);
    }
    qmc_scene_destroy(s);
}

/* ---- colour ----------------------------------------------------------------
 */

static void colour_published_values(void **state)
{
    (void)state;
    double x, y, Y;
    /* equal-energy white is (1/3, 1/3), Y = 1 */
    double flat[2] = {1, 1};
    assert_int_equal(qmc_spectrum_to_xy(flat, 2, 380, 780, &x, &y, &Y), QMC_OK);
    assert_float_equal(x, 1.0 / 3, 2e-4);
    assert_float_equal(y, 1.0 / 3, 2e-4);
    assert_float_equal(Y, 1.0, 1e-12);
    /* Planckian locus (CIE 15): 2856 K = illuminant A (.44757, .40745),
     * 6500 K (.3135, .3237) */
    assert_int_equal(qmc_cct_to_xy(2856, &x, &y), QMC_OK);
    assert_float_equal(x, .44757, 1e-3);
    assert_float_equal(y, .40745, 1e-3);
    assert_int_equal(qmc_cct_to_xy(6500, &x, &y), QMC_OK);
    assert_float_equal(x, .3135, 1e-3);
    assert_float_equal(y, .3237, 1e-3);
    /* Cornell light spectrum: x .436, y .418 (shared notes) */
    double light[4] = {0, 8, 15.6, 18.4};
    assert_int_equal(qmc_spectrum_to_xy(light, 4, 400, 700, &x, &y, NULL),
                     QMC_OK);
    assert_float_equal(x, .436, 2e-3);
    assert_float_equal(y, .418, 2e-3);
    /* a monochromatic line at 550 nm lies on the spectral locus:
     * CIE 1931 (.30160, .69230) */
    double line[3] = {0, 1, 0};
    assert_int_equal(qmc_spectrum_to_xy(line, 3, 549, 551, &x, &y, NULL),
                     QMC_OK);
    assert_float_equal(x, .30160, 2e-3);
    assert_float_equal(y, .69230, 2e-3);

    /* default primaries: white maps to grey, each primary to one channel */
    double rgb[3];
    assert_int_equal(qmc_xy_to_rgb(1.0 / 3, 1.0 / 3, 0.5, NULL, rgb), QMC_OK);
    for (int c = 0; c < 3; c++)
        assert_float_equal(rgb[c], 0.5, 1e-12);
    assert_int_equal(qmc_xy_to_rgb(.64, .33, 1, NULL, rgb), QMC_OK);
    assert_float_equal(rgb[1], 0, 1e-12);
    assert_float_equal(rgb[2], 0, 1e-12);
    assert_float_equal(lum_default(rgb), 1.0, 1e-12);
    assert_int_equal(qmc_xy_to_rgb(.15, .06, 1, NULL, rgb), QMC_OK);
    assert_float_equal(rgb[0], 0, 1e-12);
    assert_float_equal(rgb[1], 0, 1e-12);

    /* sRGB primaries with D65: the published XYZ->RGB matrix (IEC
     * 61966-2-1) row 0 = 3.2406 -1.5372 -0.4986 */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    double srgb[8] = {.64, .33, .30, .60, .15, .06, .3127, .3290};
    memcpy(o.primaries, srgb, sizeof srgb);
    static const double M[3][3] = {{3.2406, -1.5372, -0.4986},
                                   {-0.9689, 1.8758, 0.0415},
                                   {0.0557, -0.2040, 1.0570}};
    double xy[3][2] = {{.25, .4}, {.5, .3}, {.3127, .3290}};
    for (int i = 0; i < 3; i++) {
        double X = xy[i][0] / xy[i][1],
               Z = (1 - xy[i][0] - xy[i][1]) / xy[i][1];
        assert_int_equal(qmc_xy_to_rgb(xy[i][0], xy[i][1], 1, &o, rgb), QMC_OK);
        for (int r = 0; r < 3; r++)
            assert_float_equal(rgb[r], M[r][0] * X + M[r][1] + M[r][2] * Z,
                               2e-3);
    }
    /* D65 white in sRGB is (1,1,1) */
    assert_int_equal(qmc_xy_to_rgb(.3127, .3290, 1, &o, rgb), QMC_OK);
    for (int c = 0; c < 3; c++)
        assert_float_equal(rgb[c], 1, 1e-9);

    /* bad input */
    assert_int_equal(qmc_xy_to_rgb(NAN, .3, 1, NULL, rgb), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_xy_to_rgb(.5, 0, 1, NULL, rgb), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_xy_to_rgb(.7, .4, 1, NULL, rgb), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_cct_to_xy(999, &x, &y), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_cct_to_xy(INFINITY, &x, &y), QMC_ERR_INVALID_ARG);
    double bad[2] = {1, NAN};
    assert_int_equal(qmc_spectrum_to_xy(bad, 2, 380, 780, &x, &y, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_spectrum_to_xy(flat, 1, 380, 780, &x, &y, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_spectrum_to_xy(flat, 2, 780, 380, &x, &y, NULL),
                     QMC_ERR_INVALID_ARG);
    double zero[2] = {0, 0};
    assert_int_equal(qmc_spectrum_to_xy(zero, 2, 380, 780, &x, &y, NULL),
                     QMC_ERR_NUMERIC);
    /* outside the visible range only */
    assert_int_equal(qmc_spectrum_to_xy(flat, 2, 800, 900, &x, &y, NULL),
                     QMC_ERR_NUMERIC);
}

static const qmc_material *mat_named(const qmc_scene *s, const char *name)
{
    for (size_t j = 0; qmc_scene_material_get(s, j); j++) {
        const qmc_material *m = qmc_scene_material_get(s, j);
        if (m->name && !strcmp(m->name, name))
            return m;
    }
    return NULL;
}

#define QUAD                                                                   \
    "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 1 1 0\n"                      \
    "v d =\n p 0 1 0\n"

static void colour_entities_in_materials(void **state)
{
    (void)state;
    qmc_scene *s =
        load_ok(QUAD "c red =\n cxy .64 .33\nc green =\n cxy .29 .60\n"
                     "c warm =\n cct 2856\n"
                     "c mix =\n cmix 1 red 3 green\n"
                     "c s1 =\n cspec 400 700 1 2 3 4\n"
                     "c s2 =\n cspec 380 780 5 1\n"
                     "c smix =\n cmix 2 s1 1 s2\n"
                     "m mred =\n c red\n rd .1\nf a b c d\n"
                     "m mwarm =\n c warm\n rd .4\nf a b c d\n"
                     "m mmix =\n c mix\n rd .3\nf a b c d\n"
                     "m msmix =\n c smix\n rd .2\nf a b c d\n"
                     "m mgrey =\n c\n rd .6\nf a b c d\n",
                NULL);
    double rgb[3], x, y;
    const qmc_material *m = mat_named(s, "mred");
    assert_non_null(m);
    /* the red primary: only the R channel, Y = .5 */
    assert_float_equal(m->rho_d[1], 0, 1e-12);
    assert_float_equal(m->rho_d[2], 0, 1e-12);
    assert_float_equal(lum_default(m->rho_d), .1, 1e-12);
    m = mat_named(s, "mwarm");
    assert_int_equal(qmc_cct_to_xy(2856, &x, &y), QMC_OK);
    assert_int_equal(qmc_xy_to_rgb(x, y, .4, NULL, rgb), QMC_OK);
    for (int c = 0; c < 3; c++)
        assert_float_equal(m->rho_d[c], rgb[c], 1e-9);
    /* xy mix, weights are luminances: XYZ = 1 * red/Y + 3 * green/Y */
    double X = .64 / .33 + 3 * .29 / .60, Yt = 4,
           Z = (1 - .64 - .33) / .33 + 3 * (1 - .29 - .60) / .60;
    m = mat_named(s, "mmix");
    assert_int_equal(
        qmc_xy_to_rgb(X / (X + Yt + Z), Yt / (X + Yt + Z), .3, NULL, rgb),
        QMC_OK);
    for (int c = 0; c < 3; c++)
        assert_float_equal(m->rho_d[c], rgb[c], 1e-9);
    /* in RGB the mix is 1 part pure red + 3 parts pure green by
     * luminance: B = 0 */
    assert_float_equal(m->rho_d[2], 0, 1e-9);
    /* spectral mix = the spectrum 2 s1/Y(s1) + s2/Y(s2), built here on a
     * 1 nm grid */
    double sp1[4] = {1, 2, 3, 4}, sp2[2] = {5, 1}, Y1, Y2, d;
    assert_int_equal(qmc_spectrum_to_xy(sp1, 4, 400, 700, &x, &y, &Y1), QMC_OK);
    assert_int_equal(qmc_spectrum_to_xy(sp2, 2, 380, 780, &x, &y, &Y2), QMC_OK);
    double sum[401];
    for (int l = 380; l <= 780; l++) {
        double a = 0;
        if (l >= 400 && l <= 700) {
            double t = (l - 400) / 100.0;
            int i = (int)t;
            if (i > 2)
                i = 2;
            a = sp1[i] + (t - i) * (sp1[i + 1] - sp1[i]);
        }
        double b = 5 + (l - 380) * (1 - 5) / 400.0;
        sum[l - 380] = 2 * a / Y1 + b / Y2;
    }
    assert_int_equal(qmc_spectrum_to_xy(sum, 401, 380, 780, &x, &y, &d),
                     QMC_OK);
    assert_float_equal(d, 3.0, 1e-9); /* luminances add */
    m = mat_named(s, "msmix");
    assert_int_equal(qmc_xy_to_rgb(x, y, .2, NULL, rgb), QMC_OK);
    for (int c = 0; c < 3; c++)
        assert_float_equal(m->rho_d[c], rgb[c], 1e-9);
    /* the unnamed colour is neutral: grey */
    m = mat_named(s, "mgrey");
    for (int c = 0; c < 3; c++)
        assert_float_equal(m->rho_d[c], .6, 1e-12);
    qmc_scene_destroy(s);

    /* a basis spectrum (no positive luminance) or cxy with y = 0 used as
     * a colour: warning, neutral white */
    s = load_ok(QUAD "c b =\n cspec 400 700 -1 -2\nc z =\n cxy .4 0\n"
                     "m m1 =\n c b\n rd .5\nf a b c d\n"
                     "m m2 =\n c z\n ed 100\nf a b c d\n",
                NULL);
    assert_int_equal(info_of(s).warning_count, 2);
    assert_non_null(strstr(qmc_scene_warning(s, 0)->message, "luminance"));
    assert_int_equal(qmc_scene_warning(s, 0)->line, 15);
    m = mat_named(s, "m1");
    for (int c = 0; c < 3; c++)
        assert_float_equal(m->rho_d[c], .5, 1e-12);
    qmc_scene_destroy(s);
}

/* ---- materials --------------------------------------------------------- */

static void material_fields(void **state)
{
    (void)state;
    qmc_scene *s = load_ok(QUAD "m glass =\n sides 1\n td .1\n ts .5 .02\n"
                                " rs .04 0\n ir 1.5 0\nf a b c d\n"
                                "m metal =\n rs .9 .1\n ir .2 3.1\n"
                                "f a b c d\n"
                                "m lamp =\n ed 314.159265358979\n rd .2\n"
                                "f a b c d\n",
                           NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.material_count, 3);
    assert_true(in.has_transmission && in.has_specular && in.has_diffuse &&
                in.has_emitters);
    const qmc_material *g = mat_named(s, "glass");
    assert_int_equal(g->sides, 1);
    for (int c = 0; c < 3; c++) {
        assert_float_equal(g->tau_d[c], .1, 1e-12);
        assert_float_equal(g->tau_s[c], .5, 1e-12);
        assert_float_equal(g->rho_s[c], .04, 1e-12);
        assert_float_equal(g->rho_d[c], 0, 0);
    }
    assert_float_equal(g->alpha_t, .02, 0);
    assert_float_equal(g->alpha, 0, 0);
    assert_float_equal(g->ior_n, 1.5, 0);
    assert_float_equal(g->ior_k, 0, 0);
    const qmc_material *me = mat_named(s, "metal");
    assert_float_equal(me->alpha, .1, 0);
    assert_float_equal(me->ior_k, 3.1, 0);
    assert_int_equal(me->sides, 2);
    const qmc_material *l = mat_named(s, "lamp");
    /* L0 = ed / pi (Lambertian), grey */
    for (int c = 0; c < 3; c++)
        assert_float_equal(l->emission[c], 100.0, 1e-9);
    const qmc_scene_emitter *em = qmc_scene_emitter_get(s, 0);
    assert_int_equal(em->sides, 2);
    assert_float_equal(em->flux_per_side, 314.159265358979, 1e-6);
    assert_float_equal(in.emitted_flux, 2 * 314.159265358979, 1e-6);
    for (int c = 0; c < 3; c++)
        assert_float_equal(em->power[c], 2 * 314.159265358979, 1e-6);
    qmc_scene_destroy(s);

    /* non-physical: rd + rs > 1 is scaled down and warned about */
    s = load_ok(QUAD "m hot =\n rd .8\n rs .4 .05\nf a b c d\n", NULL);
    const qmc_material *h = mat_named(s, "hot");
    for (int c = 0; c < 3; c++) {
        assert_float_equal(h->rho_d[c], .8 / 1.2, 1e-12);
        assert_float_equal(h->rho_s[c], .4 / 1.2, 1e-12);
    }
    assert_true(info_of(s).warning_count >= 1);
    assert_non_null(strstr(qmc_scene_warning(s, 0)->message, "physical"));
    qmc_scene_destroy(s);
}

/* MGF's context rules: snapshots, reselection, templates, defaults. */
static void context_rules(void **state)
{
    (void)state;
    qmc_scene *s =
        load_ok(QUAD "m x =\n rd .5\nf a b c d\n"
                     /* editing x later does not change the face already read */
                     " rd .25\nf a b c d\n"
                     /* moving a vertex does not move faces already read */
                     "v a\n p 0 0 5\nf a b c d\n"
                     /* template copy, then reselect */
                     "m y = x\n rs .1 0\nm x\nf a b c d\nm y\nf a b c d\n"
                     /* unnamed material: default black, resets each time */
                     "m\n rd .9\nm\nf a b c d\n",
                NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 6);
    const qmc_scene_element *e0 = qmc_scene_element_get(s, 0),
                            *e1 = qmc_scene_element_get(s, 1),
                            *e2 = qmc_scene_element_get(s, 2),
                            *e3 = qmc_scene_element_get(s, 3),
                            *e4 = qmc_scene_element_get(s, 4),
                            *e5 = qmc_scene_element_get(s, 5);
    assert_float_equal(qmc_scene_material_get(s, e0->material)->rho_d[0], .5,
                       1e-12);
    assert_float_equal(qmc_scene_material_get(s, e1->material)->rho_d[0], .25,
                       1e-12);
    assert_float_equal(e0->area, 1, 1e-12);
    /* element 2 uses a moved to z = 5: area of the skew quad > 1 */
    assert_true(e2->area > 2);
    assert_float_equal(qmc_scene_material_get(s, e3->material)->rho_s[0], 0, 0);
    const qmc_material *my = qmc_scene_material_get(s, e4->material);
    assert_float_equal(my->rho_s[0], .1, 1e-12);
    assert_float_equal(my->rho_d[0], .25, 1e-12);
    const qmc_material *un = qmc_scene_material_get(s, e5->material);
    assert_float_equal(un->rho_d[0], 0, 0);
    assert_int_equal(un->sides, 2);
    assert_null(un->name);
    /* the same material snapshot is shared */
    assert_int_equal(e1->material, e3->material);
    qmc_scene_destroy(s);
}

/* ---- faces --------------------------------------------------------------- */

static void face_square_and_concave(void **state)
{
    (void)state;
    qmc_scene *s = load_ok(QUAD "f a b c d\n", NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.vertex_count, 4);
    assert_int_equal(in.triangle_count, 2);
    assert_int_equal(in.element_count, 1);
    const qmc_scene_element *e = qmc_scene_element_get(s, 0);
    assert_float_equal(e->area, 1, 1e-12);
    assert_float_equal(e->normal[2], 1, 1e-7);
    assert_int_equal(in.has_shading_normals, 0);
    assert_int_equal(in.closed, 0);
    assert_null(qmc_scene_element_get(s, 1));
    qmc_scene_destroy(s);

    /* clockwise: the normal points down */
    s = load_ok(QUAD "f d c b a\n", NULL);
    assert_float_equal(qmc_scene_element_get(s, 0)->normal[2], -1, 1e-7);
    qmc_scene_destroy(s);

    /* concave: an L of area 3 and a comb of area 5 on the y-z plane */
    s = load_ok("v p0 =\n p 0 0 0\nv p1 =\n p 2 0 0\nv p2 =\n p 2 1 0\n"
                "v p3 =\n p 1 1 0\nv p4 =\n p 1 2 0\nv p5 =\n p 0 2 0\n"
                "f p0 p1 p2 p3 p4 p5\n"
                "v q0 =\n p 5 0 0\nv q1 =\n p 5 5 0\nv q2 =\n p 5 5 1\n"
                "v q3 =\n p 5 4 1\nv q4 =\n p 5 4 3\nv q5 =\n p 5 3 3\n"
                "v q6 =\n p 5 3 1\nv q7 =\n p 5 2 1\nv q8 =\n p 5 2 3\n"
                "v q9 =\n p 5 1 3\nv qa =\n p 5 1 1\nv qb =\n p 5 0 1\n"
                "f q0 q1 q2 q3 q4 q5 q6 q7 q8 q9 qa qb\n",
                NULL);
    in = info_of(s);
    assert_int_equal(in.element_count, 2);
    assert_int_equal(in.triangle_count, 4 + 10);
    assert_float_equal(qmc_scene_element_get(s, 0)->area, 3, 1e-12);
    assert_float_equal(qmc_scene_element_get(s, 1)->area, 9, 1e-9);
    assert_float_equal(qmc_scene_element_get(s, 1)->normal[0], 1, 1e-7);
    /* every triangle faces the element's way: none folded over */
    for (size_t t = 0; t < in.triangle_count; t++) {
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        const qmc_scene_element *el =
            qmc_scene_element_get(s, qmc_scene_triangle_elements(s, NULL)[t]);
        double en[3] = {el->normal[0], el->normal[1], el->normal[2]};
        assert_true(dot3(n, en) > 0.999);
    }
    assert_float_equal(triangle_area_sum(s), 3 + 9, 1e-9);
    qmc_scene_destroy(s);
}

static void face_with_holes(void **state)
{
    (void)state;
    /* 4 x 4 square with two 1 x 1 holes (clockwise), given by fh */
    qmc_scene *s = load_ok(
        "v o0 =\n p 0 0 0\nv o1 =\n p 4 0 0\nv o2 =\n p 4 4 0\n"
        "v o3 =\n p 0 4 0\n"
        "v h0 =\n p 1 1 0\nv h1 =\n p 1 2 0\nv h2 =\n p 2 2 0\n"
        "v h3 =\n p 2 1 0\n"
        "v k0 =\n p 2.5 2.5 0\nv k1 =\n p 2.5 3.5 0\nv k2 =\n p 3.5 3.5 0\n"
        "v k3 =\n p 3.5 2.5 0\n"
        "fh o0 o1 o2 o3 - h0 h1 h2 h3 - k0 k1 k2 k3\n"
        /* the same hole given counter-clockwise is accepted too */
        "xf -t 10 0 0\nfh o0 o1 o2 o3 - h3 h2 h1 h0\nxf\n",
        NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 2);
    assert_float_equal(qmc_scene_element_get(s, 0)->area, 14, 1e-9);
    assert_float_equal(qmc_scene_element_get(s, 1)->area, 15, 1e-9);
    assert_float_equal(triangle_area_sum(s), 29, 1e-9);
    /* 12 vertices, 2 holes: 12 + 2 * 2 - 2 triangles */
    assert_int_equal(qmc_scene_element_get(s, 0)->triangle_count, 14);
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL);
    for (size_t t = 0; t < in.triangle_count; t++) {
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        assert_true(n[2] > 0.999);
        /* no triangle centroid inside a hole */
        double cx = 0, cy = 0;
        for (int k = 0; k < 3; k++) {
            cx += v[3 * tr[3 * t + k]] / 3.0;
            cy += v[3 * tr[3 * t + k] + 1] / 3.0;
        }
        if (cx < 10) {
            assert_false(cx > 1 && cx < 2 && cy > 1 && cy < 2);
            assert_false(cx > 2.5 && cx < 3.5 && cy > 2.5 && cy < 3.5);
        } else {
            assert_false(cx > 11 && cx < 12 && cy > 1 && cy < 2);
        }
    }
    qmc_scene_destroy(s);
}

static void vertex_normals_are_kept(void **state)
{
    (void)state;
    qmc_scene *s = load_ok("v a =\n p 0 0 0\n n 0 0 2\nv b =\n p 1 0 0\n"
                           " n 0 0 1\nv c =\n p 0 1 0\n n 0 1 1\n"
                           "f a b c\nv d =\n p 0 0 1\nf a b d\n",
                           NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.has_shading_normals, 1);
    size_t nv;
    const float *n = qmc_scene_normals(s, &nv);
    assert_int_equal(nv, 6);
    /* first face: all three have normals, unit after the loader */
    assert_float_equal(n[2], 1, 1e-7);
    assert_float_equal(n[7], 0.70710678, 1e-6);
    assert_float_equal(n[8], 0.70710678, 1e-6);
    /* second face: d has none, so the face has none */
    for (int i = 9; i < 18; i++)
        assert_float_equal(n[i], 0, 0);
    qmc_scene_destroy(s);
}

static const char *rich_scene;

/* Random simple polygons (star-shaped around the origin, with collinear
 * and repeated-direction vertices now and then), some with square holes
 * inside their kernel: the triangulation covers exactly the shoelace
 * area, and every triangle faces the polygon's way. */
static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;
static double urand(void)
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_state >> 11) * 0x1p-53;
}

static void random_polygons(void **state)
{
    (void)state;
    for (int trial = 0; trial < 1500; trial++) {
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
        qmc_material m;
        qmc_material_default(&m);
        assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_OK);
        size_t n = 3 + (size_t)(urand() * 60);
        size_t nh = trial % 3 == 0 ? 1 + (size_t)(urand() * 3) : 0;
        float *xyz = malloc(3 * (n + 4 * nh) * sizeof *xyz);
        double *ang = malloc(n * sizeof *ang);
        for (size_t i = 0; i < n; i++)
            ang[i] = 2 * PI * urand();
        /* sort the angles: a star-shaped, counter-clockwise loop */
        for (size_t i = 1; i < n; i++)
            for (size_t j = i; j > 0 && ang[j - 1] > ang[j]; j--) {
                double t = ang[j];
                ang[j] = ang[j - 1];
                ang[j - 1] = t;
            }
        double area2 = 0;
        for (size_t i = 0; i < n; i++) {
            double r = 2 + 8 * urand();
            if (trial % 5 == 1 && i % 4 == 2)
                r = 5; /* several at the same radius */
            xyz[3 * i] = (float)(r * cos(ang[i]));
            xyz[3 * i + 1] = (float)(r * sin(ang[i]));
            xyz[3 * i + 2] = 0;
        }
        for (size_t i = 0; i < n; i++) {
            size_t j = (i + 1) % n;
            area2 += (double)xyz[3 * i] * xyz[3 * j + 1] -
                     (double)xyz[3 * j] * xyz[3 * i + 1];
        }
        /* holes: small clockwise squares near the origin, inside r = 2
         * (the kernel contains the disc of radius 2 cos(pi/...) only when
         * the angles are dense; keep them within radius 0.9) */
        size_t hc[3];
        double hole_area = 0;
        for (size_t h = 0; h < nh; h++) {
            double cx = -0.6 + 0.6 * (double)h,
                   cy = trial % 2 ? 0.1 * (double)h : 0.0, e = 0.12;
            float sq[12] = {(float)(cx - e), (float)(cy - e), 0,
                            (float)(cx - e), (float)(cy + e), 0,
                            (float)(cx + e), (float)(cy + e), 0,
                            (float)(cx + e), (float)(cy - e), 0};
            memcpy(xyz + 3 * (n + 4 * h), sq, sizeof sq);
            hc[h] = 4;
            hole_area += 4 * e * e;
        }
        /* the kernel test: a star polygon whose angular gaps are < pi
         * contains the origin's neighbourhood; skip the holes otherwise */
        double gap = 0;
        for (size_t i = 0; i < n; i++) {
            double d = (i + 1 < n ? ang[i + 1] : ang[0] + 2 * PI) - ang[i];
            if (d > gap)
                gap = d;
        }
        if (gap > PI / 2)
            nh = 0, hole_area = 0;
        if (gap >= PI * 0.999) {
            /* not simple: the closing edge may cross the others */
            qmc_scene_destroy(s);
            free(xyz);
            free(ang);
            continue;
        }
        qmc_status st =
            qmc_scene_add_polygon(s, 0, xyz, NULL, n, nh ? hc : NULL, nh);
        assert_int_equal(st, QMC_OK);
        assert_int_equal(qmc_scene_finish(s), QMC_OK);
        qmc_scene_info in = info_of(s);
        if (fabs(area2) < 1e-3) {
            qmc_scene_destroy(s);
            free(xyz);
            free(ang);
            continue;
        }
        assert_int_equal(in.element_count, 1);
        double want = 0.5 * fabs(area2) - hole_area;
        double got = triangle_area_sum(s);
        if (fabs(got - want) > 1e-5 * fabs(area2))
            print_error("trial %d: n %zu holes %zu area %.9g, want %.9g\n",
                        trial, n, nh, got, want);
        assert_true(fabs(got - want) <= 1e-5 * fabs(area2));
        for (size_t t = 0; t < in.triangle_count; t++) {
            double a, nn[3];
            tri_area_normal(s, t, &a, nn);
            /* the right-hand rule: a clockwise loop (possible when the
             * origin is outside) faces -z */
            if (area2 < 0)
                nn[2] = -nn[2];
            if (!(a > 0 && nn[2] > 0.999))
                print_error("trial %d: n %zu holes %zu: triangle %zu area %g "
                            "normal z %g\n",
                            trial, n, nh, t, a, nn[2]);
            assert_true(a > 0);
            assert_true(nn[2] > 0.999);
        }
        qmc_scene_destroy(s);
        free(xyz);
        free(ang);
    }
}

/* A convex outer loop with up to 12 random, disjoint, randomly turned
 * triangular or square holes: area and orientation against the shoelace
 * formula. */
static void random_holes(void **state)
{
    (void)state;
    for (int trial = 0; trial < 400; trial++) {
        size_t n = 3 + (size_t)(urand() * 30);
        size_t nh = (size_t)(urand() * 13);
        float *xyz = malloc(3 * (n + 4 * nh) * sizeof *xyz);
        size_t *hc = malloc((nh + 1) * sizeof *hc);
        double rot = 2 * PI * urand(), R = 10;
        for (size_t i = 0; i < n; i++) {
            double a = rot + 2 * PI * (double)i / (double)n;
            xyz[3 * i] = (float)(R * cos(a));
            xyz[3 * i + 1] = (float)(R * sin(a));
            xyz[3 * i + 2] = 0;
        }
        double want = 0;
        for (size_t i = 0; i < n; i++) {
            size_t j = (i + 1) % n;
            want += 0.5 * ((double)xyz[3 * i] * xyz[3 * j + 1] -
                           (double)xyz[3 * j] * xyz[3 * i + 1]);
        }
        /* holes: centres on a jittered grid inside the inscribed circle
         * (radius R cos(pi/n) >= R/2), radius < half the spacing */
        size_t k = n, placed = 0;
        double cells[16][2];
        size_t nc = 0;
        for (int gx = -2; gx <= 1; gx++)
            for (int gy = -2; gy <= 1; gy++)
                if (nc < 16) {
                    cells[nc][0] = 1.1 * (gx + 0.5) + 0.3 * (urand() - .5);
                    cells[nc][1] = 1.1 * (gy + 0.5) + 0.3 * (urand() - .5);
                    nc++;
                }
        for (size_t h = 0; h < nh && h < nc; h++) {
            size_t m = urand() < .5 ? 3 : 4;
            double r = 0.15 + 0.2 * urand(), t0 = 2 * PI * urand();
            double hx[4], hy[4];
            for (size_t q = 0; q < m; q++) {
                /* clockwise */
                double a = t0 - 2 * PI * (double)q / (double)m;
                hx[q] = cells[h][0] + r * cos(a);
                hy[q] = cells[h][1] + r * sin(a);
            }
            double ha = 0;
            for (size_t q = 0; q < m; q++) {
                xyz[3 * (k + q)] = (float)hx[q];
                xyz[3 * (k + q) + 1] = (float)hy[q];
                xyz[3 * (k + q) + 2] = 0;
            }
            for (size_t q = 0; q < m; q++) {
                size_t q1 = (q + 1) % m;
                ha += 0.5 * ((double)xyz[3 * (k + q)] * xyz[3 * (k + q1) + 1] -
                             (double)xyz[3 * (k + q1)] * xyz[3 * (k + q) + 1]);
            }
            want += ha; /* negative: clockwise */
            hc[placed++] = m;
            k += m;
        }
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
        qmc_material mat;
        qmc_material_default(&mat);
        assert_int_equal(qmc_scene_add_material(s, &mat, NULL), QMC_OK);
        assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, n,
                                               placed ? hc : NULL, placed),
                         QMC_OK);
        assert_int_equal(qmc_scene_finish(s), QMC_OK);
        double got = triangle_area_sum(s);
        if (fabs(got - want) > 1e-5 * want)
            print_error("trial %d: n %zu holes %zu: area %.9g, want %.9g\n",
                        trial, n, placed, got, want);
        assert_true(fabs(got - want) <= 1e-5 * want);
        qmc_scene_info in = info_of(s);
        for (size_t t = 0; t < in.triangle_count; t++) {
            double a, nn[3];
            tri_area_normal(s, t, &a, nn);
            assert_true(a > 0 && nn[2] > 0.999);
        }
        qmc_scene_destroy(s);
        free(xyz);
        free(hc);
    }
}

/* A grid of holes: every bridge ray runs along a row of hole corners. */
static void grid_of_holes(void **state)
{
    (void)state;
    for (int g = 1; g <= 5; g++) {
        size_t nh = (size_t)(g * g), n = 4 + 4 * nh;
        float *xyz = malloc(3 * n * sizeof *xyz);
        size_t *hc = malloc(nh * sizeof *hc);
        float L = (float)(3 * g + 1);
        float outer[12] = {0, 0, 0, L, 0, 0, L, L, 0, 0, L, 0};
        memcpy(xyz, outer, sizeof outer);
        size_t k = 4;
        for (int i = 0; i < g; i++)
            for (int j = 0; j < g; j++) {
                float x = (float)(1 + 3 * i), y = (float)(1 + 3 * j);
                float sq[12] = {x,     y, 0,     x, y + 2, 0, x + 2,
                                y + 2, 0, x + 2, y, 0}; /* clockwise */
                memcpy(xyz + 3 * k, sq, sizeof sq);
                k += 4;
                hc[i * g + j] = 4;
            }
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
        qmc_material m;
        qmc_material_default(&m);
        assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_OK);
        assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 4, hc, nh),
                         QMC_OK);
        assert_int_equal(qmc_scene_finish(s), QMC_OK);
        double want = (double)L * L - 4.0 * (double)nh;
        assert_float_equal(triangle_area_sum(s), want, 1e-9 * want);
        qmc_scene_info in = info_of(s);
        /* n + 2 holes - 2 triangles, less the zero-area ones dropped
         * where a bridge runs through other corners */
        assert_true(in.triangle_count <= n + 2 * nh - 2);
        assert_true(in.triangle_count >= n - 2);
        for (size_t t = 0; t < in.triangle_count; t++) {
            double a, nn[3];
            tri_area_normal(s, t, &a, nn);
            assert_true(a > 0 && nn[2] > 0.999);
        }
        qmc_scene_destroy(s);
        free(xyz);
        free(hc);
    }
}

/* Collinear vertices on the edges, a non-planar quadrilateral, repeated
 * vertices: still covered exactly. */
static void awkward_faces(void **state)
{
    (void)state;
    /* a unit square with a vertex in the middle of every edge */
    qmc_scene *s =
        load_ok("v a =\n p 0 0 0\nv b =\n p .5 0 0\nv c =\n p 1 0 0\n"
                "v d =\n p 1 .5 0\nv e =\n p 1 1 0\nv f =\n"
                " p .5 1 0\nv g =\n p 0 1 0\nv h =\n p 0 .5 0\n"
                "f a b c d e f g h\n"
                /* the same with the first vertex repeated */
                "xf -t 2 0 0\nf a b c c d e f g h a\nxf\n",
                NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 2);
    assert_float_equal(qmc_scene_element_get(s, 0)->area, 1, 1e-12);
    assert_float_equal(qmc_scene_element_get(s, 1)->area, 1, 1e-12);
    for (size_t t = 0; t < in.triangle_count; t++) {
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        assert_true(a > 0 && n[2] > 0.999);
    }
    qmc_scene_destroy(s);
    /* the Cornell left wall as published: off the plane by 3.2 mm; two
     * triangles, both facing -x (into the box) */
    s = load_ok("xf -s .001\nv a =\n p 552.8 0 0\nv b =\n p 549.6 0 559.2\n"
                "v c =\n p 556 548.8 559.2\nv d =\n p 556 548.8 0\n"
                "f a b c d\nxf\n",
                NULL);
    in = info_of(s);
    assert_int_equal(in.triangle_count, 2);
    assert_true(qmc_scene_element_get(s, 0)->normal[0] < -0.99);
    assert_float_equal(in.total_area, 0.5592 * 0.5488, 0.002);
    qmc_scene_destroy(s);
}

/* The loader keeps no global state: scenes loaded at the same time in
 * several threads are identical to one loaded alone. */
typedef struct {
    const char *text;
    size_t triangles;
    double area;
} load_job;

static void *load_worker(void *arg)
{
    load_job *j = arg;
    for (int r = 0; r < 5; r++) {
        qmc_scene *s = NULL;
        if (qmc_scene_load_mgf_mem(&s, j->text, strlen(j->text), "w", NULL,
                                   NULL) != QMC_OK)
            return NULL;
        qmc_scene_info in;
        memset(&in, 0, sizeof in);
        qmc_scene_get_info(s, &in);
        j->triangles = in.triangle_count;
        j->area = triangle_area_sum(s);
        qmc_scene_destroy(s);
    }
    return NULL;
}

/* ---- curved primitives ------------------------------------------------- */

/* Closed-form area of an mgflib-style cone band: nseg isosceles
 * trapezoids between circles of radii r1, r2, distance h apart. */
static double band_area(double r1, double r2, double h, unsigned nseg)
{
    double hs = sin(PI / nseg), hc = cos(PI / nseg);
    double slant = sqrt(h * h + (r1 - r2) * hc * (r1 - r2) * hc);
    return nseg * (r1 + r2) * hs * slant;
}

static void sphere(void **state)
{
    (void)state;
    qmc_scene *s = load_ok("v c =\n p 1 2 3\nsph c 2\n", NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 2 * 5 * 4 * 5);
    /* the tessellated area, band by band */
    double area = 0;
    for (int i = 0; i < 10; i++) {
        double t1 = PI * i / 10, t2 = PI * (i + 1) / 10;
        area +=
            band_area(2 * sin(t1), 2 * sin(t2), 2 * (cos(t1) - cos(t2)), 20);
    }
    assert_float_equal(in.total_area, area, 1e-5 * area);
    assert_true(in.total_area < 4 * PI * 4 &&
                in.total_area > 0.97 * 4 * PI * 4);
    /* vertices on the sphere, elements face outward, volume positive */
    size_t nv;
    const float *v = qmc_scene_vertices(s, &nv);
    for (size_t i = 0; i < nv; i++) {
        double d = sqrt(pow(v[3 * i] - 1, 2) + pow(v[3 * i + 1] - 2, 2) +
                        pow(v[3 * i + 2] - 3, 2));
        assert_float_equal(d, 2, 1e-5);
    }
    double c0[3] = {1, 2, 3};
    for (size_t k = 0; k < in.element_count; k++) {
        double c[3];
        element_centroid(s, k, c);
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        double d[3] = {c[0] - c0[0], c[1] - c0[1], c[2] - c0[2]};
        double n[3] = {e->normal[0], e->normal[1], e->normal[2]};
        assert_true(dot3(d, n) > 0);
    }
    assert_true(signed_volume(s) > 0.9 * 4.0 / 3 * PI * 8);
    assert_int_equal(in.has_shading_normals, 1);
    assert_int_equal(in.closed, 1);
    qmc_scene_destroy(s);

    /* inward sphere */
    s = load_ok("v c =\n p 0 0 0\nsph c -1\n", NULL);
    assert_true(signed_volume(s) < -0.9 * 4.0 / 3 * PI);
    const float *n = qmc_scene_normals(s, NULL);
    const float *v0 = qmc_scene_vertices(s, NULL);
    assert_true(n[0] * v0[0] + n[1] * v0[1] + n[2] * v0[2] < 0);
    qmc_scene_destroy(s);

    /* tolerance: r = 1, 1 cm: 2 acos(.99) per chord -> 6 per quarter */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.tolerance = 0.01;
    s = load_ok("v c =\n p 0 0 0\nsph c 1\n", &o);
    in = info_of(s);
    assert_int_equal(in.element_count, 2 * 6 * 4 * 6);
    qmc_scene_destroy(s);
    /* the same under a scale of 10: the tolerance is in world units */
    s = load_ok("xf -s 10\nv c =\n p 0 0 0\nsph c .1\nxf\n", &o);
    assert_int_equal(info_of(s).element_count, 2 * 6 * 4 * 6);
    qmc_scene_destroy(s);
    o.tolerance = 0;
    o.quarter_divisions = 2;
    s = load_ok("v c =\n p 0 0 0\nsph c 1\n", &o);
    assert_int_equal(info_of(s).element_count, 2 * 2 * 4 * 2);
    qmc_scene_destroy(s);
}

static void cylinder_cone_ring(void **state)
{
    (void)state;
    qmc_scene *s = load_ok("v a =\n p 0 0 0\nv b =\n p 0 0 2\n"
                           "cyl a 1 b\n"
                           "cone a 1 b .5\n"
                           "cone a -1 b -.5\n"
                           "cone a 1 b 0\n",
                           NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 4 * 20);
    double cyl = 0, cone = 0, cone_in = 0, apex = 0;
    for (size_t k = 0; k < 80; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        double c[3];
        element_centroid(s, k, c);
        double rad = c[0] * e->normal[0] + c[1] * e->normal[1];
        if (k < 20)
            cyl += e->area, assert_true(rad > 0);
        else if (k < 40)
            cone += e->area, assert_true(rad > 0 && e->normal[2] > 0);
        else if (k < 60)
            cone_in += e->area, assert_true(rad < 0 && e->normal[2] < 0);
        else
            apex += e->area;
    }
    assert_float_equal(cyl, band_area(1, 1, 2, 20), 1e-5);
    assert_float_equal(cyl, 20 * 2 * sin(PI / 20) * 2, 1e-5);
    assert_float_equal(cone, band_area(1, .5, 2, 20), 1e-5);
    assert_float_equal(cone_in, cone, 1e-5);
    assert_float_equal(apex, band_area(1, 0, 2, 20), 1e-5);
    qmc_scene_destroy(s);

    s = load_ok("v c =\n p 0 0 1\n n 0 0 3\nring c .5 1\nring c 0 2\n", NULL);
    in = info_of(s);
    assert_int_equal(in.element_count, 40);
    double ann = 0, disc = 0;
    for (size_t k = 0; k < 40; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        assert_float_equal(e->normal[2], 1, 1e-6);
        *(k < 20 ? &ann : &disc) += e->area;
    }
    assert_float_equal(ann, 20 * 0.5 * sin(2 * PI / 20) * (1 - .25), 1e-5);
    assert_float_equal(disc, 20 * 0.5 * sin(2 * PI / 20) * 4, 1e-5);
    assert_float_equal(in.bounds_min[2], 1, 0);
    assert_float_equal(in.bounds_max[2], 1, 0);
    qmc_scene_destroy(s);

    /* the specification's example: ring at (5,-10,0) facing -z */
    s = load_ok("xf -t 5 0 0\nv v1 =\n p 0 10 0\n n 0 0 1\nxf -rx 180\n"
                "ring v1 0 1\nxf\nxf\n",
                NULL);
    in = info_of(s);
    assert_float_equal((in.bounds_min[0] + in.bounds_max[0]) / 2, 5, 1e-5);
    assert_float_equal((in.bounds_min[1] + in.bounds_max[1]) / 2, -10, 1e-5);
    assert_float_equal(in.bounds_max[2], 0, 1e-5);
    assert_float_equal(qmc_scene_element_get(s, 0)->normal[2], -1, 1e-6);
    qmc_scene_destroy(s);
}

static void torus(void **state)
{
    (void)state;
    /* rmin 1, rmax 3: tube radius 1 around a circle of radius 2 */
    qmc_scene *s = load_ok("v c =\n p 0 0 0\n n 0 0 1\ntorus c 1 3\n", NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 20 * 20);
    size_t nv;
    const float *v = qmc_scene_vertices(s, &nv);
    for (size_t i = 0; i < nv; i++) {
        double rho = hypot(v[3 * i], v[3 * i + 1]);
        assert_float_equal(pow(rho - 2, 2) + pow(v[3 * i + 2], 2), 1, 1e-5);
    }
    double exact = 4 * PI * PI * 2 * 1;
    assert_true(in.total_area < exact && in.total_area > 0.97 * exact);
    assert_true(signed_volume(s) > 0.95 * 2 * PI * PI * 2);
    assert_int_equal(in.closed, 1);
    assert_float_equal(in.bounds_max[0], 3, 1e-5);
    assert_float_equal(in.bounds_max[2], 1, 1e-5);
    qmc_scene_destroy(s);
    s = load_ok("v c =\n p 0 0 0\n n 0 0 1\ntorus c -1 -3\n", NULL);
    assert_true(signed_volume(s) < -0.95 * 2 * PI * PI * 2);
    qmc_scene_destroy(s);
}

static void prism(void **state)
{
    (void)state;
    /* base counter-clockwise seen from +z: extruded towards -z */
    qmc_scene *s = load_ok(QUAD "prism a b c d 2\n", NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 6);
    assert_float_equal(in.total_area, 2 * 1 + 4 * 2, 1e-9);
    assert_float_equal(signed_volume(s), 2, 1e-6);
    assert_float_equal(in.bounds_min[2], -2, 0);
    assert_float_equal(in.bounds_max[2], 0, 0);
    assert_int_equal(in.closed, 1);
    qmc_scene_destroy(s);
    /* negative length: extruded towards +z, every face inward */
    s = load_ok(QUAD "prism a b c d -2\n", NULL);
    in = info_of(s);
    assert_float_equal(signed_volume(s), -2, 1e-6);
    assert_float_equal(in.bounds_min[2], 0, 0);
    assert_float_equal(in.bounds_max[2], 2, 0);
    assert_int_equal(in.closed, 1);
    for (size_t k = 0; k < 6; k++) {
        double c[3];
        element_centroid(s, k, c);
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        double d[3] = {c[0] - .5, c[1] - .5, c[2] - 1};
        double n[3] = {e->normal[0], e->normal[1], e->normal[2]};
        assert_true(dot3(d, n) < 0);
    }
    qmc_scene_destroy(s);
    /* a triangle prism under mirroring stays outward */
    s = load_ok("xf -mx\nv a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\n"
                "prism a b c 1\nxf\n",
                NULL);
    assert_float_equal(signed_volume(s), 0.5, 1e-6);
    assert_float_equal(info_of(s).bounds_min[0], -1, 0);
    qmc_scene_destroy(s);
}

/* ---- transforms, arrays, objects ------------------------------------- */

static void transforms(void **state)
{
    (void)state;
    /* left to right within one xf: translate, then rotate about z */
    qmc_scene *s = load_ok("v a =\n p 0 0 0\nv b =\n p .1 0 0\nv c =\n"
                           " p 0 .1 0\n"
                           "xf -t 1 0 0 -rz 90\nf a b c\nxf\n"
                           "xf -rz 90\nxf -t 1 0 0\nf a b c\nxf\nxf\n"
                           "xf -i 3 -t 1 0 0\nf a b c\nxf\n"
                           "xf -s 2 -rx 90\nf a b c\nxf\n"
                           "xf -my\nf a b c\nxf\n",
                           NULL);
    /* the centroid (1/30, 1/30, 0) of the face, transformed by hand */
    const double t = 1.0 / 30;
    const double want[5][3] = {
        {-t, 1 + t, 0},    /* translate, then rotate: (x,y) -> (-y,x) */
        {-t, 1 + t, 0},    /* nested: the inner transform first */
        {3 + t, t, 0},     /* -i 3 */
        {2 * t, 0, 2 * t}, /* scale, then (x,y,z) -> (x,-z,y) */
        {t, -t, 0}};       /* mirror */
    for (size_t k = 0; k < 5; k++) {
        double c[3];
        element_centroid(s, k, c);
        for (int j = 0; j < 3; j++)
            assert_float_equal(c[j], want[k][j], 1e-6);
    }
    /* scale then rotate: normal +z -> -y; area x 4 */
    const qmc_scene_element *e = qmc_scene_element_get(s, 3);
    assert_float_equal(e->area, 4 * 0.005, 1e-9);
    assert_float_equal(e->normal[1], -1, 1e-6);
    /* the mirror keeps the right-hand rule: normal +z still, the face
     * mirrored into y < 0 */
    e = qmc_scene_element_get(s, 4);
    assert_float_equal(e->normal[2], 1, 1e-6);
    qmc_scene_destroy(s);
    /* a mirror flips a one-sided surface's vertex order, not its side:
     * its normal is the mirrored one */
    s = load_ok("v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 0 1\n"
                "f a b c\nxf -my\nf a b c\nxf\n",
                NULL);
    assert_float_equal(qmc_scene_element_get(s, 0)->normal[1], -1, 1e-6);
    assert_float_equal(qmc_scene_element_get(s, 1)->normal[1], 1, 1e-6);
    qmc_scene_destroy(s);
}

/* Mirrors and negative scales keep closed primitives outward. */
static void mirrored_primitives(void **state)
{
    (void)state;
    const char *xfs[] = {"xf -mx", "xf -my -rz 30", "xf -s -2", "xf -mz -mx",
                         "xf -t 1 2 3"};
    const double vol_scale[] = {1, 1, 8, 1, 1};
    for (size_t i = 0; i < sizeof xfs / sizeof xfs[0]; i++) {
        char text[512];
        snprintf(text, sizeof text,
                 "%s\nv c =\n p 0 0 0\n n 0 0 1\nv d =\n p 0 0 1\n"
                 "sph c 1\nxf\n",
                 xfs[i]);
        qmc_scene *s = load_ok(text, NULL);
        double v = signed_volume(s);
        assert_true(v > 0.95 * 4.0 / 3 * PI * vol_scale[i]);
        assert_true(v < 4.0 / 3 * PI * vol_scale[i]);
        assert_int_equal(info_of(s).closed, 1);
        /* shading normals point outward too */
        size_t nv;
        const float *n = qmc_scene_normals(s, &nv);
        const float *p = qmc_scene_vertices(s, NULL);
        double cx = (info_of(s).bounds_min[0] + info_of(s).bounds_max[0]) / 2,
               cy = (info_of(s).bounds_min[1] + info_of(s).bounds_max[1]) / 2,
               cz = (info_of(s).bounds_min[2] + info_of(s).bounds_max[2]) / 2;
        for (size_t j = 0; j < nv; j++)
            assert_true(n[3 * j] * (p[3 * j] - cx) +
                            n[3 * j + 1] * (p[3 * j + 1] - cy) +
                            n[3 * j + 2] * (p[3 * j + 2] - cz) >
                        0);
        qmc_scene_destroy(s);
        snprintf(text, sizeof text,
                 "%s\nv c =\n p 0 0 0\n n 0 0 1\ntorus c 1 3\nxf\n", xfs[i]);
        s = load_ok(text, NULL);
        assert_true(signed_volume(s) > 0);
        qmc_scene_destroy(s);
    }
}

/* An o or xf left open is reported where it opened, not past the end of
 * the file. */
static void unclosed_at_opening(void **state)
{
    (void)state;
    static const struct {
        const char *text;
        unsigned long line, col;
    } cases[] = {
        {"# x\n\n  o box\n   o inner\n   o\n# ten\n\n\n\n\n", 3, 3},
        {"o a\n o b\n o\n", 1, 1},
        {"# x\n\to last", 2, 2}, /* no newline at the end */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        qmc_scene *s = load_ok(cases[i].text, NULL);
        assert_int_equal(qmc_scene_warning_kept(s), 1);
        const qmc_error_info *w = qmc_scene_warning(s, 0);
        assert_non_null(strstr(w->message, "o not closed"));
        assert_int_equal(w->line, cases[i].line);
        assert_int_equal(w->column, cases[i].col);
        qmc_scene_destroy(s);
    }
    /* the xf still open is the outer one, the inner having closed */
    load_fails("  xf -t 1 0 0\nxf -t 0 1 0\nxf\n\n", QMC_ERR_PARSE, 1, 3,
               "not closed");
    load_fails("xf -a 2\n xf -t 0 1 0", QMC_ERR_PARSE, 2, 2, "not closed");
}

/* ---- the gamut warning ------------------------------------------------------ */

/* Warnings of a one-face scene in colour `cxy` with reflectance `rd`. */
static qmc_scene *gamut_scene(const char *cxy, const char *rd)
{
    char text[300];
    snprintf(text, sizeof text,
             "c\n cxy %s\nm x =\n rd %s\n"
             "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\nf a b c\n",
             cxy, rd);
    return load_ok(text, NULL);
}

static void gamut_tolerance(void **state)
{
    (void)state;
    /* the default primaries and white exactly: their other channels come
     * out within rounding of 0 (and white's within rounding of rd = 1),
     * which is no gamut problem; rd keeps the primary's own channel in
     * [0, 1] */
    static const char *on_edge[] = {".64 .33", ".29 .60", ".15 .06",
                                    ".333333333333333 .333333333333333"};
    static const char *rd[] = {".2", ".5", ".05", "1"};
    for (size_t i = 0; i < 4; i++) {
        qmc_scene *s = gamut_scene(on_edge[i], rd[i]);
        for (size_t w = 0; w < qmc_scene_warning_kept(s); w++)
            print_error("%s: %s\n", on_edge[i], qmc_scene_warning(s, w)->message);
        assert_int_equal(qmc_scene_warning_kept(s), 0);
        qmc_scene_destroy(s);
    }
    /* beyond red: the warning names the colour and how far it lies
     * outside, which is the negative channel of its RGB */
    double rgb[3];
    assert_int_equal(qmc_xy_to_rgb(.7, .29, .1, NULL, rgb), QMC_OK);
    double lo = fmin(rgb[0], fmin(rgb[1], rgb[2]));
    assert_true(lo < -1e-3);
    qmc_scene *s = gamut_scene(".7 .29", ".1");
    assert_int_equal(qmc_scene_warning_kept(s), 1);
    const qmc_error_info *w = qmc_scene_warning(s, 0);
    char want[64];
    snprintf(want, sizeof want, "%.3g outside", -lo);
    assert_non_null(strstr(w->message, want));
    assert_non_null(strstr(w->message, "rd colour (x 0.7, y 0.29)"));
    assert_int_equal(w->line, 11); /* the face that uses it */
    qmc_scene_destroy(s);
    /* a hair outside, well above rounding, still warns */
    s = gamut_scene(".641 .33", ".2");
    assert_int_equal(qmc_scene_warning_kept(s), 1);
    qmc_scene_destroy(s);
}

/* ---- arrays against a brute-force reference ------------------------------ */

/* One transform of an MGF xf line, applied to a point directly (not as a
 * matrix): the reference for the loader's composed matrices. */
typedef struct {
    char op; /* 't', 'x', 'y', 'z' (rotations), 's' */
    double a[3];
} ref_op;

static void ref_apply(const ref_op *o, double p[3])
{
    if (o->op == 't') {
        for (int j = 0; j < 3; j++)
            p[j] += o->a[j];
    } else if (o->op == 's') {
        for (int j = 0; j < 3; j++)
            p[j] *= o->a[0];
    } else {
        /* MGF's right-handed rotation about an axis, counter-clockwise
         * looking down the axis */
        int ax = o->op - 'x', u = (ax + 1) % 3, v = (ax + 2) % 3;
        double r = o->a[0] * PI / 180, c = cos(r), sn = sin(r);
        double pu = p[u], pv = p[v];
        p[u] = pu * c - pv * sn;
        p[v] = pu * sn + pv * c;
    }
}

static void ref_run(const ref_op *ops, int n, long times, double p[3])
{
    for (long t = 0; t < times; t++)
        for (int i = 0; i < n; i++)
            ref_apply(&ops[i], p);
}

static void arrays_brute_force(void **state)
{
    (void)state;
    /* inner: pre, then three dimensions with a fixed -i run after the
     * first; rotations about different axes, so that no two runs
     * commute. Outer: a 2-array around it (inner before outer). */
    static const char text[] =
        "v a =\n p 0 0 0\nv b =\n p .5 0 0\nv c =\n p 0 .5 0\n"
        "xf -a 2 -rz 30 -t 0 0 1\n"
        "xf -rz 10 -t 1 0 0 -a 3 -rx 25 -t 1 0 0 -i 2 -ry 15 "
        "-a 4 -rz 40 -t 0 1 0 -a 2 -s 1.5 -t 0 0 2\n"
        "f a b c\nxf\nxf\n";
    static const ref_op pre[] = {{'z', {10}}, {'t', {1, 0, 0}}};
    static const ref_op g0[] = {{'x', {25}}, {'t', {1, 0, 0}}};
    static const ref_op b0[] = {{'y', {15}}};
    static const ref_op g1[] = {{'z', {40}}, {'t', {0, 1, 0}}};
    static const ref_op g2[] = {{'s', {1.5}}, {'t', {0, 0, 2}}};
    static const ref_op outer[] = {{'z', {30}}, {'t', {0, 0, 1}}};
    qmc_scene *s = load_ok(text, NULL);
    assert_int_equal(info_of(s).element_count, 48);
    size_t k = 0;
    for (long j = 0; j < 2; j++)
        for (long k2 = 0; k2 < 2; k2++)
            for (long k1 = 0; k1 < 4; k1++)
                for (long k0 = 0; k0 < 3; k0++, k++) {
                    /* the face's centroid moves as its vertices do */
                    double p[3] = {1.0 / 6, 1.0 / 6, 0}, c[3];
                    ref_run(pre, 2, 1, p);
                    ref_run(g0, 2, k0, p);
                    ref_run(b0, 1, 2, p);
                    ref_run(g1, 2, k1, p);
                    ref_run(g2, 2, k2, p);
                    ref_run(outer, 2, j, p);
                    element_centroid(s, k, c);
                    for (int d = 0; d < 3; d++)
                        assert_float_equal(c[d], p[d], 1e-5);
                }
    qmc_scene_destroy(s);

    /* a long array: instance 9999 of a 0.036-degree step is 359.964
     * degrees round, as many steps applied one by one give */
    s = load_ok("v a =\n p 10 0 0\nv b =\n p 10.1 0 0\nv c =\n p 10 .1 0\n"
                "xf -a 10000 -rz .036\nf a b c\nxf\n",
                NULL);
    assert_int_equal(info_of(s).element_count, 10000);
    double p[3] = {10 + .1 / 3, .1 / 3, 0}, c[3];
    static const ref_op step[] = {{'z', {.036}}};
    ref_run(step, 1, 9999, p);
    element_centroid(s, 9999, c);
    for (int d = 0; d < 3; d++)
        assert_float_equal(c[d], p[d], 1e-4);
    qmc_scene_destroy(s);

    /* -i takes counts up to 10^9 (computed by squaring): 10^9 turns of
     * 360 degrees leave the point where it was, within rounding */
    s = load_ok("v a =\n p 1 0 0\nv b =\n p 2 0 0\nv c =\n p 1 1 0\n"
                "xf -rz 360 -i 1000000000\nf a b c\nxf\n",
                NULL);
    element_centroid(s, 0, c);
    assert_float_equal(c[0], 4.0 / 3, 1e-4);
    assert_float_equal(c[1], 1.0 / 3, 1e-4);
    qmc_scene_destroy(s);
}

static void arrays_replay(void **state)
{
    (void)state;
    /* 3 x 4 grid, then moved; the body redefines its vertex each time */
    qmc_scene *s = load_ok("xf -a 3 -t 1 0 0 -a 4 -t 0 1 0 -i 1 -t 15 30 45\n"
                           "v a =\n p 0 0 0\nv b =\n p .5 0 0\nv c =\n"
                           " p 0 .5 0\nf a b c\nxf\n",
                           NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 12);
    int seen[3][4] = {{0}};
    for (size_t k = 0; k < 12; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        double p[3];
        element_centroid(s, k, p);
        p[0] -= 1.0 / 6, p[1] -= 1.0 / 6;
        assert_float_equal(e->area, 0.125, 1e-9);
        int i = (int)lround(p[0] - 15), j = (int)lround(p[1] - 30);
        assert_float_equal(p[0], 15 + i, 1e-5);
        assert_float_equal(p[1], 30 + j, 1e-5);
        assert_true(i >= 0 && i < 3 && j >= 0 && j < 4);
        assert_float_equal(p[2], 45, 1e-5);
        seen[i][j]++;
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++)
            assert_int_equal(seen[i][j], 1);
    qmc_scene_destroy(s);

    /* nested arrays, a translation before the array, material edits
     * replayed */
    s = load_ok("v a =\n p 0 0 0\nv b =\n p .5 0 0\nv c =\n p 0 .5 0\n"
                "xf -t -10 0 0 -a 5 -t 2 0 0\nxf -a 2 -mz\nf a b c\nxf\nxf\n"
                "xf -a 1000\nxf\n",
                NULL);
    in = info_of(s);
    assert_int_equal(in.element_count, 10);
    assert_float_equal(in.bounds_min[0], -10, 1e-6);
    assert_float_equal(in.bounds_max[0], -10 + 8 + .5, 1e-6);
    qmc_scene_destroy(s);

    /* the Venetian blind: 33 slats of two faces */
    if (shared_dir_present()) {
        char p[1024];
        snprintf(p, sizeof p, "%s/scenes/radiance/blinds20c.mgf",
                 QMC_SHARED_DIR);
        assert_int_equal(qmc_scene_load_mgf(&s, p, NULL), QMC_OK);
        in = info_of(s);
        assert_int_equal(in.element_count, 66);
        /* slats are .03 apart in y */
        assert_true(in.bounds_max[1] - in.bounds_min[1] > 32 * .03);
        qmc_scene_destroy(s);
    }
}

static void objects_and_unknowns(void **state)
{
    (void)state;
    qmc_scene *s = load_ok(QUAD "o room\no wall\nf a b c d\no\no\n"
                                "#reception\nfoo 1 2 3\n"
                                "ies lamp.ies -m 2 -t 0 0 1\n# comment\n",
                           NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 1);
    assert_int_equal(in.warning_count, 3);
    const qmc_error_info *w = qmc_scene_warning(s, 0);
    assert_non_null(strstr(w->message, "#reception"));
    assert_int_equal(w->line, 14);
    assert_int_equal(w->column, 1);
    assert_non_null(strstr(qmc_scene_warning(s, 1)->message, "foo"));
    assert_non_null(strstr(qmc_scene_warning(s, 2)->message, "ies"));
    assert_null(qmc_scene_warning(s, 3));
    assert_int_equal(qmc_scene_warning_kept(s), 3);
    qmc_scene_destroy(s);
    /* strict mode: an unknown entity is an error */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.strict = 1;
    qmc_error_info e;
    assert_int_equal(load_text(&s, "\n  foo 1\n", &o, &e), QMC_ERR_PARSE);
    assert_int_equal(e.line, 2);
    assert_int_equal(e.column, 3);
    /* max_warnings bounds what is kept, not what is counted; the
     * callback sees every one */
    o.strict = 0;
    o.max_warnings = 2;
    s = load_ok("aa\nbb\nzz\ndd\n", &o);
    assert_int_equal(info_of(s).warning_count, 4);
    assert_int_equal(qmc_scene_warning_kept(s), 2);
    qmc_scene_destroy(s);
}

static int warn_calls;
static void count_warning(void *user, const qmc_error_info *w)
{
    (void)w;
    (*(int *)user)++;
    warn_calls++;
}

static void warning_callback(void **state)
{
    (void)state;
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    int n = 0;
    o.warning = count_warning;
    o.warning_user = &n;
    o.max_warnings = 0;
    qmc_scene *s = load_ok("aa\nbb\nzz\n", &o);
    assert_int_equal(n, 3);
    assert_int_equal(qmc_scene_warning_kept(s), 0);
    qmc_scene_destroy(s);
}

/* ---- lexical details ------------------------------------------------------
 */

static void lexical(void **state)
{
    (void)state;
    /* CR, CRLF line ends, tabs, continuation lines */
    qmc_scene *s =
        load_ok("v a =\r p 0 0 0\r\nv b =\n\tp 1 \\\n 0 0\nv c =\n p 0 1 0\n"
                "f a \\\r\n b c\n",
                NULL);
    assert_int_equal(info_of(s).element_count, 1);
    qmc_scene_destroy(s);
    /* an error after a continuation names the physical line and column */
    load_fails("v a =\n p 0 0 0\nf a \\\n  b c\n", QMC_ERR_PARSE, 4, 3,
               "undefined vertex 'b'");
    /* a line of exactly 4096 bytes is fine, 4097 is not */
    char *big = malloc(5000);
    memset(big, ' ', 5000);
    memcpy(big, "# ", 2);
    big[4096] = '\n';
    big[4097] = 0;
    s = load_ok(big, NULL);
    qmc_scene_destroy(s);
    memcpy(big, "v a =\n", 6);
    memset(big + 6, ' ', 4990);
    memcpy(big + 6, "# ", 2);
    big[6 + 4097] = '\n';
    big[6 + 4098] = 0;
    load_fails(big, QMC_ERR_PARSE, 2, 1, "longer than 4096");
    free(big);
}

/* A host that set a locale with a decimal comma still reads MGF's points
 * (skipped where no such locale is installed). */
static void numbers_ignore_the_locale(void **state)
{
    (void)state;
    const char *names[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8",
                           "fr_FR.utf8",  "de_DE",      "fr_FR"};
    const char *got = NULL;
    for (size_t i = 0; i < sizeof names / sizeof names[0] && !got; i++)
        got = setlocale(LC_NUMERIC, names[i]);
    if (!got || localeconv()->decimal_point[0] == '.') {
        setlocale(LC_NUMERIC, "C");
        skip();
    }
    qmc_scene *s = load_ok("v a =\n p 0.5 0 0\nv b =\n p 1.5 0 0\nv c =\n"
                           " p 0.5 2.25 0\nf a b c\n",
                           NULL);
    setlocale(LC_NUMERIC, "C");
    assert_float_equal(info_of(s).total_area, 1.125, 1e-12);
    qmc_scene_destroy(s);
}

static void empty_and_degenerate(void **state)
{
    (void)state;
    const char *empties[] = {"", "\n\n", "# nothing\n", "   \t\n\\\n",
                             "v a =\n p 0 0 0\n"};
    for (size_t i = 0; i < sizeof empties / sizeof empties[0]; i++) {
        qmc_scene *s = load_ok(empties[i], NULL);
        qmc_scene_info in = info_of(s);
        assert_int_equal(in.triangle_count, 0);
        assert_int_equal(in.element_count, 0);
        assert_int_equal(in.vertex_count, 0);
        assert_int_equal(in.closed, 0);
        assert_int_equal(in.has_emitters, 0);
        assert_float_equal(in.total_area, 0, 0);
        for (int k = 0; k < 3; k++)
            assert_float_equal(in.bounds_min[k], 0, 0);
        size_t n = 1;
        qmc_scene_triangles(s, &n);
        assert_int_equal(n, 0);
        qmc_scene_destroy(s);
    }
    /* zero-length buffer, NULL text */
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_load_mgf_mem(&s, NULL, 0, NULL, NULL, NULL),
                     QMC_OK);
    assert_int_equal(info_of(s).element_count, 0);
    qmc_scene_destroy(s);
    /* degenerate faces (collinear, repeated vertex) are dropped with a
     * warning */
    s = load_ok("v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 2 0 0\n"
                "f a b c\nf a a b\n",
                NULL);
    assert_int_equal(info_of(s).element_count, 0);
    assert_int_equal(info_of(s).warning_count, 2);
    qmc_scene_destroy(s);
}

static void numbers_nan_inf_huge(void **state)
{
    (void)state;
    load_fails("v a =\n p nan 0 0\n", QMC_ERR_PARSE, 2, 4, "expected a number");
    load_fails("v a =\n p 0 inf 0\n", QMC_ERR_PARSE, 2, 6, "expected a number");
    load_fails("v a =\n p 0 0 1e400\n", QMC_ERR_PARSE, 2, 8,
               "expected a number");
    load_fails("v a =\n p 0x10 0 0\n", QMC_ERR_PARSE, 2, 4,
               "expected a number");
    load_fails("v a =\n p 1..2 0 0\n", QMC_ERR_PARSE, 2, 4,
               "expected a number");
    load_fails("v a =\n p 1 2\n", QMC_ERR_PARSE, 2, 7, "too few arguments");
    /* finite in double, too big for float */
    load_fails("v a =\n p 1e39 0 0\nv b =\n p 0 1 0\nv c =\n p 1 1 0\n"
               "f a b c\n",
               QMC_ERR_PARSE, 7, 1, "single precision");
    load_fails("v a =\n p 1e20 0 0\nv b =\n p 0 1 0\nv c =\n p 1 1 0\n"
               "xf -s 1e20\nf a b c\nxf\n",
               QMC_ERR_PARSE, 8, 1, "single precision");
    /* underflow to 0 is fine, as are huge but representable values */
    qmc_scene *s = load_ok("v a =\n p 1e-400 0 0\nv b =\n p 1e30 0 0\nv c =\n"
                           " p 0 1e30 0\nf a b c\n",
                           NULL);
    assert_float_equal(info_of(s).total_area, 0.5e60, 1e54);
    qmc_scene_destroy(s);
    /* absurd array sizes are refused before any work */
    load_fails("xf -a 100000 -a 100000\nxf\n", QMC_ERR_PARSE, 1, 4,
               "instances");
    load_fails("xf -a 99999999999\nxf\n", QMC_ERR_PARSE, 1, 7, "integer");
    /* a bound on the work: every replayed line counts */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.max_entities = 100;
    qmc_scene *t = NULL;
    qmc_error_info e;
    assert_int_equal(load_text(&t, "xf -a 1000\n\n  xf\n", &o, &e),
                     QMC_ERR_RANGE);
    assert_null(t);
    assert_int_equal(e.line, 3);
    assert_int_equal(e.column, 3);
    assert_non_null(strstr(e.message, "max_entities"));
    o.max_entities = 1001;
    assert_int_equal(load_text(&t, "xf -a 1000\n\n  xf\n", &o, &e), QMC_OK);
    qmc_scene_destroy(t);
    load_fails("xf -i 1.5 -t 0 0 0\nxf\n", QMC_ERR_PARSE, 1, 7, "integer");
    load_fails("v c =\n p 0 0 0\nsph c 1e-400\n", QMC_ERR_PARSE, 3, 7,
               "radius");
}

/* ---- errors: one per class, with file:line:column ---------------------- */

static void errors_have_locations(void **state)
{
    (void)state;
    load_fails("f a b c\n", QMC_ERR_PARSE, 1, 3, "undefined vertex 'a'");
    load_fails(QUAD "f a b\n", QMC_ERR_PARSE, 9, 6, "at least 3");
    load_fails(QUAD "fh a b c - d\n", QMC_ERR_PARSE, 9, 12, "at least 3");
    load_fails("m x\n", QMC_ERR_PARSE, 1, 3, "undefined material 'x'");
    load_fails("c x =\nc y = z\n", QMC_ERR_PARSE, 2, 7, "undefined colour");
    load_fails("m x y\n", QMC_ERR_PARSE, 1, 5, "expected '='");
    load_fails("v 1a =\n", QMC_ERR_PARSE, 1, 3, "vertex name");
    load_fails("c\n cxy .8 .3\n", QMC_ERR_PARSE, 2, 6, "chromaticity");
    load_fails("cmix 1 nosuch\n", QMC_ERR_PARSE, 1, 8, "undefined colour");
    load_fails("cmix 1\n", QMC_ERR_PARSE, 1, 7, "pairs");
    load_fails("cct 500\n", QMC_ERR_PARSE, 1, 5, "temperature");
    load_fails("cspec 700 400 1 1\n", QMC_ERR_PARSE, 1, 11, "lmin < lmax");
    load_fails("m\n rd 1.5\n", QMC_ERR_PARSE, 2, 5, "[0, 1]");
    load_fails("m\n rs .5\n", QMC_ERR_PARSE, 2, 7, "too few");
    load_fails("m\n rs .5 -1\n", QMC_ERR_PARSE, 2, 8, "roughness");
    load_fails("m\n ed -1\n", QMC_ERR_PARSE, 2, 5, "emittance");
    load_fails("m\n sides 3\n", QMC_ERR_PARSE, 2, 8, "sides");
    load_fails("m\n ir 0 0\n", QMC_ERR_PARSE, 2, 5, "refractive");
    load_fails("m\n td .5 .5\n", QMC_ERR_PARSE, 2, 8, "too many");
    load_fails("v c =\nsph c 0\n", QMC_ERR_PARSE, 2, 7, "radius is 0");
    load_fails("v c =\nring c 0 1\n", QMC_ERR_PARSE, 2, 6, "no normal");
    load_fails("v c =\n n 0 0 1\nring c 1 .5\n", QMC_ERR_PARSE, 3, 8, "rmin");
    load_fails("v c =\n n 0 0 1\ntorus c 1 -3\n", QMC_ERR_PARSE, 3, 9, "rmin");
    load_fails("v a =\nv b =\n p 0 0 1\ncone a 1 b -1\n", QMC_ERR_PARSE, 4, 8,
               "mixed sign");
    load_fails("v a =\ncyl a 1 a\n", QMC_ERR_PARSE, 2, 9, "zero length");
    load_fails(QUAD "prism a b c d 0\n", QMC_ERR_PARSE, 9, 15, "length is 0");
    load_fails("v a =\nv b =\nv c =\nprism a b c 1\n", QMC_ERR_PARSE, 4, 7,
               "zero area");
    load_fails("xf -q\n", QMC_ERR_PARSE, 1, 4, "unknown transform option");
    load_fails("xf 1 2 3\n", QMC_ERR_PARSE, 1, 4, "transform option");
    load_fails("xf -t 1 2\n", QMC_ERR_PARSE, 1, 10, "translation");
    load_fails("xf -s 0\nxf\n", QMC_ERR_PARSE, 1, 7, "must not be 0");
    load_fails("xf -a 0\nxf\n", QMC_ERR_PARSE, 1, 7, ">= 1");
    load_fails("xf\n", QMC_ERR_PARSE, 1, 1, "without a matching xf");
    load_fails("\n  xf -t 1 0 0\n", QMC_ERR_PARSE, 2, 3, "not closed");
    load_fails("o\n", QMC_ERR_PARSE, 1, 1, "without a matching o");
    load_fails("o a b\n", QMC_ERR_PARSE, 1, 5, "too many");
    load_fails("ies\n", QMC_ERR_PARSE, 1, 4, "too few");
    load_fails("ies x.ies -m\n", QMC_ERR_PARSE, 1, 13, "multiplier");
    load_fails("# a\nv a =\n p 0 0\x01 0\n", QMC_ERR_PARSE, 3, 6,
               "expected a number");
}

static void nul_byte(void **state)
{
    (void)state;
    const char text[] = "# a\n\n   p 0 \0 0\n";
    qmc_scene *s = NULL;
    qmc_error_info e;
    assert_int_equal(
        qmc_scene_load_mgf_mem(&s, text, sizeof text - 1, "n.mgf", NULL, &e),
        QMC_ERR_PARSE);
    assert_null(s);
    assert_int_equal(e.line, 3);
    assert_int_equal(e.column, 8);
    assert_non_null(strstr(e.message, "NUL"));
}

/* ---- includes ---------------------------------------------------------------
 */

static void write_file(const char *dir, const char *name, const char *text)
{
    char p[2300];
    int n = snprintf(p, sizeof p, "%s/%s", dir, name);
    assert_true(n > 0 && (size_t)n < sizeof p);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void includes(void **state)
{
    (void)state;
    char dir[] = "/tmp/qmc_scene_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char sub[1100];
    snprintf(sub, sizeof sub, "%s/sub", dir);
    assert_int_equal(mkdir(sub, 0700), 0);
    /* tri.mgf (in dir) defines vertices and one face; sub/part.mgf
     * includes ../tri.mgf relative to itself, twice as an array */
    write_file(dir, "tri.mgf",
               "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\n"
               "f a b c\nm inc =\n rd .3\n");
    write_file(sub, "part.mgf", "i ../tri.mgf -a 2 -t 0 0 1\n");
    write_file(dir, "main.mgf",
               "m base =\n rd .5\n"
               "i sub/part.mgf -t 10 0 0\n"
               /* names defined in an include persist: c, inc */
               "f a b c\nm inc\nf a b c\n");
    char p[1200];
    snprintf(p, sizeof p, "%s/main.mgf", dir);
    qmc_scene *s = NULL;
    qmc_error_info e;
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_OK);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 4);
    /* the two included copies at x + 10, z = 0 and z = 1 */
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL);
    float z[2];
    for (int k = 0; k < 2; k++) {
        const float *q =
            v + 3 * tr[3 * qmc_scene_element_get(s, (size_t)k)->first_triangle];
        assert_float_equal(q[0], 10, 1e-6);
        z[k] = q[2];
    }
    assert_float_equal(z[0] + z[1], 1, 1e-6);
    assert_float_equal(fabs(z[0] - z[1]), 1, 1e-6);
    /* after the include: untransformed, the includer's material carried
     * into the include and back out */
    const float *q =
        v + 3 * tr[3 * qmc_scene_element_get(s, 2)->first_triangle];
    assert_float_equal(q[0], 0, 0);
    const qmc_material *m0 =
        qmc_scene_material_get(s, qmc_scene_element_get(s, 0)->material);
    const qmc_material *m3 =
        qmc_scene_material_get(s, qmc_scene_element_get(s, 3)->material);
    assert_string_equal(m0->name, "base");
    assert_string_equal(m3->name, "inc");
    qmc_scene_destroy(s);

    /* a missing include: I/O error located at the include's path */
    write_file(dir, "miss.mgf", "# x\n  i nothere.mgf\n");
    snprintf(p, sizeof p, "%s/miss.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_ERR_IO);
    assert_null(s);
    assert_int_equal(e.line, 2);
    assert_int_equal(e.column, 5);
    assert_non_null(strstr(e.file, "miss.mgf"));
    assert_non_null(strstr(e.message, "nothere.mgf"));
    /* a missing top-level file */
    snprintf(p, sizeof p, "%s/none.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_ERR_IO);
    assert_null(s);
    /* an array of an empty include reads no line, yet each instance
     * counts against max_entities: the i line and 49 more instances */
    write_file(dir, "empty.mgf", "");
    write_file(dir, "arr.mgf", "# x\n i empty.mgf -a 50 -t 1 0 0\n");
    snprintf(p, sizeof p, "%s/arr.mgf", dir);
    qmc_scene_options lim;
    qmc_scene_options_default(&lim);
    lim.max_entities = 51;
    assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &lim, &e), QMC_OK);
    qmc_scene_destroy(s);
    lim.max_entities = 50;
    assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &lim, &e), QMC_ERR_RANGE);
    assert_null(s);
    assert_int_equal(e.line, 2);
    assert_int_equal(e.column, 2);
    assert_non_null(strstr(e.message, "max_entities"));
    /* an include cycle a -> b -> a, reported in b */
    write_file(dir, "ca.mgf", "i cb.mgf\n");
    write_file(dir, "cb.mgf", "\n\ni ./ca.mgf\n");
    snprintf(p, sizeof p, "%s/ca.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_ERR_PARSE);
    assert_non_null(strstr(e.file, "cb.mgf"));
    assert_int_equal(e.line, 3);
    assert_int_equal(e.column, 3);
    assert_non_null(strstr(e.message, "cycle"));
    assert_non_null(strstr(e.message, "included from ca.mgf:1"));
    /* an error inside an include names the included file */
    write_file(dir, "bad.mgf", "v a =\n p 1 2 zz\n");
    write_file(dir, "top.mgf", "i bad.mgf\n");
    snprintf(p, sizeof p, "%s/top.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_ERR_PARSE);
    assert_non_null(strstr(e.file, "bad.mgf"));
    assert_int_equal(e.line, 2);
    assert_int_equal(e.column, 8);
    /* an xf left open in an include is an error in the include; an xf
     * closed in the includer that it did not open is an error too */
    write_file(dir, "open.mgf", "xf -t 1 0 0\n");
    write_file(dir, "top2.mgf", "i open.mgf\nxf\n");
    snprintf(p, sizeof p, "%s/top2.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf(&s, p, &e), QMC_ERR_PARSE);
    assert_non_null(strstr(e.file, "open.mgf"));
    assert_int_equal(e.line, 1);
    /* nesting deeper than the option allows */
    write_file(dir, "d1.mgf", "i d2.mgf\n");
    write_file(dir, "d2.mgf", "i d3.mgf\n");
    write_file(dir, "d3.mgf", "# end\n");
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.max_include_depth = 2;
    snprintf(p, sizeof p, "%s/d1.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &o, &e), QMC_ERR_PARSE);
    assert_non_null(strstr(e.message, "deep"));
    o.max_include_depth = 3;
    assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &o, &e), QMC_OK);
    qmc_scene_destroy(s);
    /* includes can be refused (untrusted input) */
    o.max_include_depth = 64;
    o.no_includes = 1;
    snprintf(p, sizeof p, "%s/main.mgf", dir);
    assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &o, &e), QMC_ERR_PARSE);
    assert_int_equal(e.line, 3);
    assert_non_null(strstr(e.message, "disabled"));
    /* an absolute path works, with a warning (MGF wants relative ones) */
    char abs_inc[1300];
    snprintf(abs_inc, sizeof abs_inc, "i %s/tri.mgf\n", dir);
    assert_int_equal(load_text(&s, abs_inc, NULL, &e), QMC_OK);
    assert_int_equal(info_of(s).element_count, 1);
    assert_non_null(strstr(qmc_scene_warning(s, 0)->message, "absolute"));
    qmc_scene_destroy(s);
    /* a directory as include */
    write_file(dir, "dir.mgf", "i sub\n");
    snprintf(p, sizeof p, "%s/dir.mgf", dir);
    qmc_status st = qmc_scene_load_mgf(&s, p, &e);
    assert_true(st == QMC_ERR_IO || st == QMC_OK);
    qmc_scene_destroy(s);

    const char *names[] = {"tri.mgf",  "sub/part.mgf", "main.mgf", "miss.mgf",
                           "ca.mgf",   "cb.mgf",       "bad.mgf",  "top.mgf",
                           "open.mgf", "top2.mgf",     "d1.mgf",   "d2.mgf",
                           "d3.mgf",   "dir.mgf",      "empty.mgf", "arr.mgf"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, names[i]);
        remove(p);
    }
    rmdir(sub);
    rmdir(dir);
}

/* ---- programmatic building ------------------------------------------------
 */

static void programmatic(void **state)
{
    (void)state;
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material m;
    qmc_material_default(&m);
    m.rho_d[0] = m.rho_d[1] = m.rho_d[2] = .5;
    m.name = "grey";
    uint32_t id = 99;
    assert_int_equal(qmc_scene_add_material(s, &m, &id), QMC_OK);
    assert_int_equal(id, 0);
    m.emission[0] = 10;
    m.name = NULL;
    assert_int_equal(qmc_scene_add_material(s, &m, &id), QMC_OK);
    assert_int_equal(id, 1);
    /* two unit squares as two elements (group numbers 7 and 3), plus a
     * degenerate triangle */
    float xyz[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0, 0, 2, 1, 0};
    uint32_t tri[] = {0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2, 0, 0, 1};
    uint32_t grp[] = {7, 7, 3, 3, 5};
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 6, tri, 5, grp),
                     QMC_OK);
    /* a square with a hole, emitting */
    float poly[] = {0, 0, 1, 4, 0, 1, 4, 4, 1, 0, 4, 1,
                    1, 1, 1, 1, 2, 1, 2, 2, 1, 2, 1, 1};
    size_t hc[] = {4};
    assert_int_equal(qmc_scene_add_polygon(s, 1, poly, NULL, 4, hc, 1), QMC_OK);
    assert_int_equal(qmc_scene_get_info(s, &(qmc_scene_info){0}),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_ERR_STATE);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 3);
    assert_int_equal(in.triangle_count, 4 + 8);
    assert_int_equal(in.material_count, 2);
    assert_int_equal(in.warning_count, 1); /* the degenerate triangle */
    assert_int_equal(in.emitter_count, 1);
    assert_float_equal(in.total_area, 2 + 15, 1e-9);
    /* elements are ordered by group number */
    const uint32_t *te = qmc_scene_triangle_elements(s, NULL);
    assert_int_equal(te[0], 0);
    assert_int_equal(te[1], 0);
    const qmc_scene_element *e = qmc_scene_element_get(s, 0);
    assert_int_equal(e->triangle_count, 2);
    double c[3];
    element_centroid(s, 0, c);
    assert_float_equal(c[0], 1.5, 1e-9); /* group 3 = the second square */
    const qmc_scene_emitter *em = qmc_scene_emitter_get(s, 0);
    assert_int_equal(em->element, 2);
    assert_float_equal(em->area, 15, 1e-9);
    assert_float_equal(em->power[0], PI * 15 * 10 * 2, 1e-6);
    assert_float_equal(em->power[1], 0, 0);
    assert_string_equal(qmc_scene_material_get(s, 0)->name, "grey");
    assert_null(qmc_scene_material_get(s, 2));
    assert_null(qmc_scene_emitter_get(s, 1));
    /* finished: read-only */
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_STATE);
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 6, tri, 1, NULL),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_scene_add_polygon(s, 0, poly, NULL, 4, NULL, 0),
                     QMC_ERR_STATE);
    /* a smaller info struct gets its prefix */
    qmc_scene_info small;
    memset(&small, 0xab, sizeof small);
    small.struct_size = offsetof(qmc_scene_info, element_count);
    assert_int_equal(qmc_scene_get_info(s, &small), QMC_OK);
    assert_int_equal(small.triangle_count, 12);
    assert_int_equal(small.struct_size,
                     offsetof(qmc_scene_info, element_count));
    small.struct_size = sizeof small + 8;
    assert_int_equal(qmc_scene_get_info(s, &small), QMC_ERR_INVALID_ARG);
    qmc_scene_destroy(s);
}

static void programmatic_validation(void **state)
{
    (void)state;
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_create(NULL, NULL), QMC_ERR_INVALID_ARG);
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.quarter_divisions = 0;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
    assert_null(s);
    qmc_scene_options_default(&o);
    o.tolerance = NAN;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
    qmc_scene_options_default(&o);
    o.primaries[1] = 0; /* red y = 0 */
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
    qmc_scene_options_default(&o);
    o.struct_size = sizeof o + 1;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_load_mgf_mem(&s, "", 0, NULL, &o, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_null(s);
    assert_int_equal(qmc_scene_load_mgf(&s, NULL, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_load_mgf(NULL, "x", NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_load_mgf_mem(&s, NULL, 3, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);

    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material m;
    qmc_material_default(&m);
    const qmc_material good = m;
    m.rho_d[1] = 1.5;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_INVALID_ARG);
    m = good;
    m.alpha = NAN;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_INVALID_ARG);
    m = good;
    m.emission[2] = INFINITY;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_INVALID_ARG);
    m = good;
    m.sides = 0;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_INVALID_ARG);
    m = good;
    m.ior_n = 0;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_add_material(s, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_add_material(NULL, &good, NULL),
                     QMC_ERR_INVALID_ARG);
    /* clamped with a warning */
    m = good;
    m.rho_d[0] = .7;
    m.rho_s[0] = .7;
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &good, NULL), QMC_OK);
    float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t tri[3] = {0, 1, 2};
    assert_int_equal(qmc_scene_add_triangles(s, 2, xyz, NULL, 3, tri, 1, NULL),
                     QMC_ERR_INVALID_ARG); /* unknown material */
    tri[2] = 3;
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 3, tri, 1, NULL),
                     QMC_ERR_INVALID_ARG); /* index out of range */
    tri[2] = 2;
    xyz[4] = NAN;
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 3, tri, 1, NULL),
                     QMC_ERR_INVALID_ARG);
    xyz[4] = INFINITY;
    assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 3, NULL, 0),
                     QMC_ERR_INVALID_ARG);
    xyz[4] = 1;
    float nrm[9] = {0, 0, NAN};
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, nrm, 3, tri, 1, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_add_triangles(s, 0, NULL, NULL, 3, tri, 1, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 2, NULL, 0),
                     QMC_ERR_INVALID_ARG);
    size_t hc[1] = {2};
    assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 3, hc, 1),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 3, NULL, 1),
                     QMC_ERR_INVALID_ARG);
    /* nothing was added by the failed calls */
    size_t n;
    qmc_scene_vertices(s, &n);
    assert_int_equal(n, 0);
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, nrm, 0, NULL, 0, NULL),
                     QMC_OK);
    assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 3, tri, 1, NULL),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.warning_count, 1);
    const qmc_material *c = qmc_scene_material_get(s, 0);
    assert_float_equal(c->rho_d[0], .5, 1e-12);
    assert_float_equal(c->rho_s[0], .5, 1e-12);
    qmc_scene_destroy(s);
    qmc_scene_destroy(NULL);
    assert_null(qmc_scene_vertices(NULL, &n));
    assert_int_equal(n, 0);
    assert_null(qmc_scene_element_get(NULL, 0));
    assert_int_equal(qmc_scene_emitter_count(NULL), 0);
    assert_int_equal(qmc_scene_get_info(NULL, &in), QMC_ERR_INVALID_ARG);
}

/* ---- meshing to a chosen element size ----------------------------------- */

static void meshing_preserves_area(void **state)
{
    (void)state;
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.element_size = 0.5;
    /* a 2 x 1 rectangle: a 4 x 2 grid of 0.5 x 0.5 elements */
    qmc_scene *s = load_ok("v a =\n p 0 0 0\nv b =\n p 2 0 0\nv c =\n"
                           " p 2 1 0\nv d =\n p 0 1 0\nf a b c d\n",
                           &o);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 8);
    assert_int_equal(in.triangle_count, 16);
    assert_int_equal(in.vertex_count, 15); /* the grid shares vertices */
    for (size_t k = 0; k < 8; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        assert_float_equal(e->area, 0.25, 1e-12);
        assert_float_equal(e->normal[2], 1, 1e-7);
        assert_int_equal(e->triangle_count, 2);
    }
    assert_float_equal(in.total_area, 2, 1e-12);
    qmc_scene_destroy(s);

    /* a right triangle with legs 1: longest edge sqrt 2 -> 5 x 5 = 25
     * triangles of edges <= 0.3 */
    o.element_size = 0.3;
    s = load_ok("v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\n"
                "f a b c\n",
                &o);
    in = info_of(s);
    assert_int_equal(in.element_count, 25);
    assert_float_equal(in.total_area, 0.5, 1e-12);
    assert_float_equal(triangle_area_sum(s), 0.5, 1e-7);
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL);
    for (size_t t = 0; t < in.triangle_count; t++) {
        for (int k = 0; k < 3; k++) {
            const float *p = v + 3 * tr[3 * t + k],
                        *q = v + 3 * tr[3 * t + (k + 1) % 3];
            double l = hypot(hypot(p[0] - q[0], p[1] - q[1]), p[2] - q[2]);
            assert_true(l <= 0.3 + 1e-6);
        }
        double a, n[3];
        tri_area_normal(s, t, &a, n);
        assert_float_equal(a, 0.5 / 25, 1e-7);
        assert_true(n[2] > 0.999);
    }
    qmc_scene_destroy(s);

    /* the Cornell floor, a trapezoid: a 6 x 6 grid of quadrilaterals;
     * a concave quadrilateral (a dart) is split into triangles */
    o.element_size = 0.1;
    s = load_ok("xf -s .001\nv a =\n p 552.8 0 0\nv b =\n p 0 0 0\n"
                "v c =\n p 0 0 559.2\nv d =\n p 549.6 0 559.2\n"
                "f a b c d\nxf\n",
                &o);
    in = info_of(s);
    assert_int_equal(in.element_count, 36);
    assert_int_equal(in.triangle_count, 72);
    assert_int_equal(in.vertex_count, 49);
    assert_float_equal(in.total_area, 0.5592 * (0.5528 + 0.5496) / 2, 1e-9);
    for (size_t k = 0; k < 36; k++)
        assert_float_equal(qmc_scene_element_get(s, k)->normal[1], 1, 1e-6);
    qmc_scene_destroy(s);
    o.element_size = 0.5;
    s = load_ok("v a =\n p 0 0 0\nv b =\n p 2 1 0\nv c =\n p 0 .5 0\n"
                "v d =\n p -2 1 0\nf a b c d\n",
                &o);
    in = info_of(s);
    assert_float_equal(in.total_area, 1, 1e-9);
    for (size_t k = 0; k < in.element_count; k++)
        assert_int_equal(qmc_scene_element_get(s, k)->triangle_count, 1);
    assert_true(in.element_count > 2);
    qmc_scene_destroy(s);

    /* concave polygons and faces with holes keep their area; curved
     * primitives keep theirs and their interpolated shading normals */
    static const char *cases[] = {
        "v p0 =\n p 0 0 0\nv p1 =\n p 2 0 0\nv p2 =\n p 2 1 0\n"
        "v p3 =\n p 1 1 0\nv p4 =\n p 1 2 0\nv p5 =\n p 0 2 0\n"
        "f p0 p1 p2 p3 p4 p5\n",
        "v o0 =\n p 0 0 0\nv o1 =\n p 4 0 0\nv o2 =\n p 4 4 0\n"
        "v o3 =\n p 0 4 0\nv h0 =\n p 1 1 0\nv h1 =\n p 1 2 0\n"
        "v h2 =\n p 2 2 0\nv h3 =\n p 2 1 0\n"
        "fh o0 o1 o2 o3 - h0 h1 h2 h3\n",
        "v a =\n p 0 0 0\nv b =\n p 0 0 4\ncyl a 1 b\n",
        "v c =\n p 0 0 0\nsph c 3\n",
        "v c =\n p 0 0 0\n n 0 0 1\nring c 0 3\n",
        ("v a =\n p 0 0 0\nv b =\n p 3 0 0\nv c =\n p 0 2 0\n"
         "prism a b c 5\n"),
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        qmc_scene *whole = load_ok(cases[i], NULL);
        o.element_size = 0.4;
        qmc_scene *meshed = load_ok(cases[i], &o);
        qmc_scene_info a = info_of(whole), b = info_of(meshed);
        assert_true(b.element_count > a.element_count);
        assert_float_equal(b.total_area, a.total_area, 1e-9 * a.total_area);
        assert_float_equal(triangle_area_sum(meshed), a.total_area,
                           1e-5 * a.total_area);
        assert_int_equal(b.has_shading_normals, a.has_shading_normals);
        for (int k = 0; k < 3; k++) {
            assert_float_equal(b.bounds_min[k], a.bounds_min[k], 1e-6);
            assert_float_equal(b.bounds_max[k], a.bounds_max[k], 1e-6);
        }
        /* every element is small */
        for (size_t k = 0; k < b.element_count; k++)
            assert_true(qmc_scene_element_get(meshed, k)->area <= 0.4 * 0.4);
        if (a.has_shading_normals) {
            size_t nv;
            const float *n = qmc_scene_normals(meshed, &nv);
            for (size_t j = 0; j < nv; j++)
                assert_true(n[3 * j] != 0 || n[3 * j + 1] != 0 ||
                            n[3 * j + 2] != 0);
        }
        qmc_scene_destroy(whole);
        qmc_scene_destroy(meshed);
    }

    /* the programmatic polygon is meshed too; the host's triangles not */
    o.element_size = 0.5;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_OK);
    qmc_material m;
    qmc_material_default(&m);
    assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_OK);
    float sq[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    uint32_t t2[6] = {0, 1, 2, 0, 2, 3};
    assert_int_equal(qmc_scene_add_polygon(s, 0, sq, NULL, 4, NULL, 0), QMC_OK);
    assert_int_equal(qmc_scene_add_triangles(s, 0, sq, NULL, 4, t2, 2, NULL),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    assert_int_equal(info_of(s).element_count, 4 + 2);
    qmc_scene_destroy(s);

    /* absurd ratios are refused, not attempted */
    o.element_size = 1e-30;
    qmc_error_info e;
    assert_int_equal(load_text(&s,
                               "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n"
                               " p 0 1 0\nf a b c\n",
                               &o, &e),
                     QMC_ERR_PARSE);
    assert_int_equal(e.line, 7);
    o.element_size = -1;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
    o.element_size = INFINITY;
    assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
}

/* ---- the furnace ------------------------------------------------------------
 */

static void check_furnace(const qmc_scene *s, unsigned n)
{
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 6 * n * n);
    assert_int_equal(in.triangle_count, 12 * n * n);
    assert_int_equal(in.emitter_count, 6 * n * n);
    assert_int_equal(in.material_count, 1);
    assert_float_equal(in.total_area, 6, 1e-9);
    assert_int_equal(in.closed, 1);
    assert_true(in.has_diffuse && in.has_emitters && !in.has_specular &&
                !in.has_transmission);
    /* one-sided, L0 = 1/2: 6 m^2 * pi * 1/2 */
    assert_float_equal(in.emitted_flux, 3 * PI, 1e-9);
    const qmc_material *m = qmc_scene_material_get(s, 0);
    assert_int_equal(m->sides, 1);
    for (int c = 0; c < 3; c++) {
        assert_float_equal(m->rho_d[c], .5, 1e-12);
        assert_float_equal(m->emission[c], .5, 1e-12);
    }
    for (int k = 0; k < 3; k++) {
        assert_float_equal(in.bounds_min[k], 0, 0);
        assert_float_equal(in.bounds_max[k], 1, 0);
    }
    for (size_t k = 0; k < in.element_count; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        assert_float_equal(e->area, 1.0 / (n * n), 1e-7);
        double c[3];
        element_centroid(s, k, c);
        double d[3] = {c[0] - .5, c[1] - .5, c[2] - .5};
        double nn[3] = {e->normal[0], e->normal[1], e->normal[2]};
        assert_float_equal(dot3(d, nn), -.5, 1e-6); /* inward, on the face */
    }
    assert_float_equal(signed_volume(s), -1, 1e-6);
}

/* qmc_scene_make_furnace with an allocator that fails at each allocation
 * in turn: out of memory, *out NULL, nothing leaked. The exception is
 * qmc_scene_finish's four shrink-to-fit copies of the faces, which keep
 * the larger block when there is no memory: the scene is then whole. */
static void furnace_allocation_failures(void **state)
{
    (void)state;
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.allocator = &hooks;
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_make_furnace(&s, 3, .5, .5, &o), QMC_OK);
    check_furnace(s, 3);
    qmc_scene_destroy(s);
    assert_int_equal(t.live, 0);
    long calls = t.calls, kept = 0;
    assert_true(calls > 2);
    for (long n = 1; n <= calls; n++) {
        qmc_test_alloc f = {0, 0, n};
        qmc_allocator fh = qmc_test_allocator(&f);
        o.allocator = &fh;
        s = (qmc_scene *)&s;
        qmc_status st = qmc_scene_make_furnace(&s, 3, .5, .5, &o);
        if (st == QMC_OK) {
            kept++;
            check_furnace(s, 3);
            qmc_scene_destroy(s);
        } else {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_null(s);
        }
        assert_int_equal(f.live, 0);
    }
    assert_true(kept <= 4);
    assert_true(kept < calls);
}

static void furnace(void **state)
{
    (void)state;
    unsigned ns[] = {1, 3, 4, 7};
    for (size_t i = 0; i < 4; i++) {
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_make_furnace(&s, ns[i], .5, .5, NULL),
                         QMC_OK);
        check_furnace(s, ns[i]);
        qmc_scene_destroy(s);
        /* examples/scenes/furnace.mgf meshed to 1/n is the same scene */
        char p[1024];
        snprintf(p, sizeof p, "%s/examples/scenes/furnace.mgf", QMC_SOURCE_DIR);
        qmc_scene_options o;
        qmc_scene_options_default(&o);
        o.element_size = 1.0 / ns[i];
        assert_int_equal(qmc_scene_load_mgf_opt(&s, p, &o, NULL), QMC_OK);
        check_furnace(s, ns[i]);
        qmc_scene_destroy(s);
    }
    qmc_scene *s = (qmc_scene *)&s;
    assert_int_equal(qmc_scene_make_furnace(&s, 0, .5, .5, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_null(s);
    assert_int_equal(qmc_scene_make_furnace(&s, 1025, .5, .5, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_make_furnace(&s, 2, 1, .5, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_make_furnace(&s, 2, NAN, .5, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_make_furnace(&s, 2, .5, -1, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_make_furnace(&s, 2, .5, INFINITY, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_scene_make_furnace(NULL, 2, .5, .5, NULL),
                     QMC_ERR_INVALID_ARG);
    /* allocation failures */
    for (long n = 1; n < 60; n++) {
        qmc_test_alloc f = {0, 0, n};
        qmc_allocator fh = qmc_test_allocator(&f);
        qmc_scene_options o;
        qmc_scene_options_default(&o);
        o.allocator = &fh;
        qmc_status st = qmc_scene_make_furnace(&s, 3, .5, .5, &o);
        if (st == QMC_OK) {
            check_furnace(s, 3);
            qmc_scene_destroy(s);
        } else {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_null(s);
        }
        assert_int_equal(f.live, 0);
    }
}

/* ---- the scenes shipped in examples/scenes
 * ----------------------------------- */

static qmc_scene *load_example(const char *name, const qmc_scene_options *o)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/examples/scenes/%s", QMC_SOURCE_DIR, name);
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_mgf_opt(&s, p, o, &e);
    if (st != QMC_OK) {
        char b[600];
        qmc_error_format(&e, b, sizeof b);
        print_error("%s\n", b);
    }
    assert_int_equal(st, QMC_OK);
    return s;
}

static void example_scenes(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        size_t elements, emitters;
    } ex[] = {{"cbox.mgf", 17, 1},
              {"examp1.mgf", 206, 40},
              {"blinds20c.mgf", 66, 0},
              {"furnace.mgf", 6, 6},
              /* counted by hand from the file: 7 room faces, 2 lamps of
               * 20 + 20, table 20 + 20 + 20 + 200 + 400, screen 6,
               * mirror 1, 3 stools of 20 + 20 */
              {"gallery.mgf", 7 + 80 + 660 + 6 + 1 + 120, 40}};
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
        qmc_scene *s = load_example(ex[i].name, NULL);
        qmc_scene_info in = info_of(s);
        assert_int_equal(in.element_count, ex[i].elements);
        assert_int_equal(in.emitter_count, ex[i].emitters);
        qmc_scene_destroy(s);
    }
    /* the gallery's surfaces face where the file says */
    qmc_scene *s = load_example("gallery.mgf", NULL);
    qmc_scene_info in = info_of(s);
    assert_true(in.has_transmission && in.has_specular && in.has_diffuse);
    assert_int_equal(in.warning_count, 1); /* ies */
    assert_non_null(strstr(qmc_scene_warning(s, 0)->message, "ies"));
    for (size_t k = 0; k < in.element_count; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(s, k);
        const qmc_material *m = qmc_scene_material_get(s, e->material);
        double c[3];
        element_centroid(s, k, c);
        if (!strcmp(m->name, "mirror")) {
            assert_float_equal(e->normal[0], -1, 1e-6);
            assert_float_equal(c[0], 3.99, 1e-5);
        } else if (!strcmp(m->name, "glass") && k < 7) {
            assert_float_equal(e->normal[2], 1, 1e-6); /* the pane */
        } else if (k < 6) {
            /* the room faces inward: towards the centre */
            double d[3] = {2 - c[0], 1.5 - c[1], 2 - c[2]};
            double n[3] = {e->normal[0], e->normal[1], e->normal[2]};
            assert_true(dot3(d, n) > 0);
        }
        if (k == 5) /* the back wall with its window */
            assert_float_equal(e->area, 4 * 3 - 1, 1e-9);
        if (!strcmp(m->name, "lamp"))
            assert_true(c[1] > 2.9);
    }
    qmc_scene_destroy(s);
}

static void loads_in_parallel(void **state)
{
    (void)state;
    load_job ref = {rich_scene, 0, 0};
    load_worker(&ref);
    assert_true(ref.triangles > 100);
    pthread_t th[4];
    load_job jobs[4];
    for (int i = 0; i < 4; i++) {
        jobs[i] = (load_job){rich_scene, 0, 0};
        assert_int_equal(pthread_create(&th[i], NULL, load_worker, &jobs[i]),
                         0);
    }
    for (int i = 0; i < 4; i++) {
        pthread_join(th[i], NULL);
        assert_int_equal(jobs[i].triangles, ref.triangles);
        assert_true(jobs[i].area == ref.area);
    }
}

/* ---- allocation failures ------------------------------------------------ */

static const char *rich_scene =
    "c r =\n cxy .5 .3\nc s =\n cspec 400 700 1 2 3\nc mx =\n cmix 1 r 1 s\n"
    "m a =\n c mx\n rd .5\n rs .1 .05\n"
    "m l =\n ed 100\n sides 1\n"
    "v p0 =\n p 0 0 0\n n 0 0 1\nv p1 =\n p 1 0 0\nv p2 =\n p 1 1 0\n"
    "v p3 =\n p 0 1 0\nv h0 =\n p .2 .2 0\nv h1 =\n p .2 .4 0\n"
    "v h2 =\n p .4 .4 0\n"
    "m a\nfh p0 p1 p2 p3 - h0 h1 h2\n"
    "xf -a 3 -t 2 0 0\no box\nprism p0 p1 p2 p3 1\no\nxf\n"
    "m l\nsph p0 .5\nring p0 .1 .2\ncyl p0 .1 p1\ntorus p0 .1 .3\n"
    "unknown entity here\n";

static void allocation_failures_are_clean(void **state)
{
    (void)state;
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.allocator = &hooks;
    o.quarter_divisions = 2;
    qmc_scene *s = NULL;
    qmc_error_info e;
    assert_int_equal(load_text(&s, rich_scene, &o, &e), QMC_OK);
    qmc_scene_info ref = info_of(s);
    qmc_scene_destroy(s);
    assert_int_equal(t.live, 0);
    long calls = t.calls;
    assert_true(calls > 10);
    for (long n = 1; n <= calls + 1; n++) {
        qmc_test_alloc f = {0, 0, n};
        qmc_allocator fh = qmc_test_allocator(&f);
        o.allocator = &fh;
        s = (qmc_scene *)&s;
        qmc_status st = load_text(&s, rich_scene, &o, &e);
        if (st == QMC_OK) {
            /* only the warning store may fail without failing the load */
            qmc_scene_info in = info_of(s);
            assert_int_equal(in.element_count, ref.element_count);
            assert_int_equal(in.triangle_count, ref.triangle_count);
            qmc_scene_destroy(s);
        } else {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_int_equal(e.status, QMC_ERR_OUT_OF_MEMORY);
            assert_null(s);
        }
        assert_int_equal(f.live, 0);
        if (n == 1)
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
    }

    /* the programmatic path: every call either works or reports OOM and
     * leaves the scene usable */
    for (long n = 1; n < 40; n++) {
        qmc_test_alloc f = {0, 0, n};
        qmc_allocator fh = qmc_test_allocator(&f);
        o.allocator = &fh;
        s = NULL;
        qmc_status st = qmc_scene_create(&s, &o);
        if (st != QMC_OK) {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_null(s);
            assert_int_equal(f.live, 0);
            continue;
        }
        qmc_material m;
        qmc_material_default(&m);
        m.name = "x";
        uint32_t id = 0;
        st = qmc_scene_add_material(s, &m, &id);
        if (st == QMC_OK) {
            float xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
            uint32_t tri[6] = {0, 1, 2, 0, 2, 3};
            st = qmc_scene_add_triangles(s, id, xyz, NULL, 4, tri, 2, NULL);
            if (st == QMC_OK)
                st = qmc_scene_add_polygon(s, id, xyz, NULL, 4, NULL, 0);
            qmc_status fs = qmc_scene_finish(s);
            if (fs == QMC_ERR_OUT_OF_MEMORY) {
                f.fail_at = 0; /* retry succeeds */
                assert_int_equal(qmc_scene_finish(s), QMC_OK);
            } else {
                assert_int_equal(fs, QMC_OK);
            }
        }
        assert_true(st == QMC_OK || st == QMC_ERR_OUT_OF_MEMORY);
        qmc_scene_destroy(s);
        assert_int_equal(f.live, 0);
    }
}

/* ---- surface elements at a chosen resolution (qmc_scene_remesh) --------- */

static qmc_scene *remesh_ok(const qmc_scene *src,
                            const qmc_scene_mesh_options *o)
{
    qmc_scene *m = NULL;
    qmc_status st = qmc_scene_remesh(src, o, &m);
    if (st != QMC_OK)
        print_error("remesh: %s\n", qmc_status_string(st));
    assert_int_equal(st, QMC_OK);
    assert_non_null(m);
    return m;
}

static qmc_scene *remesh_edge(const qmc_scene *src, double h, int conforming)
{
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    o.max_edge = h;
    o.conforming = conforming;
    return remesh_ok(src, &o);
}

static void fvec(const float *p, double d[3])
{
    d[0] = p[0];
    d[1] = p[1];
    d[2] = p[2];
}

static void sub3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[0] - b[0];
    c[1] = a[1] - b[1];
    c[2] = a[2] - b[2];
}

static void cross3d(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double len3(const double a[3]) { return sqrt(dot3(a, a)); }

/* Angle at p between the directions to q and r. */
static double angle_at(const double p[3], const double q[3], const double r[3])
{
    double u[3], v[3], x[3];
    sub3(q, p, u);
    sub3(r, p, v);
    cross3d(u, v, x);
    return atan2(len3(x), dot3(u, v));
}

/* The corners of element k as a polygon, counter-clockwise: a triangle,
 * or the quadrilateral of two triangles sharing an edge. Returns the
 * corner count (0 for anything else). */
static int element_corners(const qmc_scene *s, size_t k, double c[4][3])
{
    const qmc_scene_element *e = qmc_scene_element_get(s, k);
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL) + 3 * e->first_triangle;
    if (e->triangle_count == 1) {
        for (int i = 0; i < 3; i++)
            fvec(v + 3 * tr[i], c[i]);
        return 3;
    }
    if (e->triangle_count != 2)
        return 0;
    const uint32_t *t0 = tr, *t1 = tr + 3;
    for (int i = 0; i < 3; i++) {
        uint32_t p = t0[i], q = t0[(i + 1) % 3];
        for (int j = 0; j < 3; j++)
            if (t1[j] == q && t1[(j + 1) % 3] == p) {
                fvec(v + 3 * q, c[0]);
                fvec(v + 3 * t0[(i + 2) % 3], c[1]);
                fvec(v + 3 * p, c[2]);
                fvec(v + 3 * t1[(j + 2) % 3], c[3]);
                return 4;
            }
    }
    return 0;
}

static void polygon_angles(double c[4][3], int n, double *lo, double *hi)
{
    *lo = PI;
    *hi = 0;
    for (int i = 0; i < n; i++) {
        double a = angle_at(c[i], c[(i + 1) % n], c[(i + n - 1) % n]);
        *lo = fmin(*lo, a);
        *hi = fmax(*hi, a);
    }
}

/* Point p lies in triangle t of scene s, within tol (distance to the
 * plane and outside any edge). */
static int in_triangle(const qmc_scene *s, size_t t, const double p[3],
                       double tol)
{
    const float *v = qmc_scene_vertices(s, NULL);
    const uint32_t *tr = qmc_scene_triangles(s, NULL) + 3 * t;
    double a[3], b[3], c[3], e1[3], e2[3], n[3], d[3];
    fvec(v + 3 * tr[0], a);
    fvec(v + 3 * tr[1], b);
    fvec(v + 3 * tr[2], c);
    sub3(b, a, e1);
    sub3(c, a, e2);
    cross3d(e1, e2, n);
    double nl = len3(n);
    if (!(nl > 0))
        return 0;
    sub3(p, a, d);
    if (fabs(dot3(d, n)) / nl > tol)
        return 0;
    const double *q[3] = {a, b, c};
    for (int i = 0; i < 3; i++) {
        double ed[3], w[3], x[3];
        sub3(q[(i + 1) % 3], q[i], ed);
        sub3(p, q[i], w);
        cross3d(ed, w, x);
        /* signed distance of p from edge i, positive inside */
        if (dot3(x, n) / nl / len3(ed) < -tol)
            return 0;
    }
    return 1;
}

static int in_element(const qmc_scene *s, size_t k, const double p[3],
                      double tol)
{
    const qmc_scene_element *e = qmc_scene_element_get(s, k);
    for (uint32_t t = 0; t < e->triangle_count; t++)
        if (in_triangle(s, e->first_triangle + t, p, tol))
            return 1;
    return 0;
}

/* What a meshed scene must satisfy against its unmeshed version `coarse`
 * (one element per face, element i = face i), worked out here from the
 * coarse faces: the total area, every element inside its face with the
 * face's material, edges and areas within the bounds, angles within the
 * bound of the header. `planar`: the faces are planar, so the total area
 * is preserved to 1e-12. */
static void check_mesh(const qmc_scene *coarse, const qmc_scene *fine,
                       double max_edge, double max_area, int planar)
{
    qmc_scene_info ci = info_of(coarse), fi = info_of(fine);
    assert_int_equal(ci.element_count, ci.face_count);
    assert_int_equal(fi.face_count, ci.face_count);
    assert_int_equal(fi.material_count, ci.material_count);
    assert_true(fi.element_count >= ci.element_count);
    if (planar)
        assert_float_equal(fi.total_area, ci.total_area,
                           1e-12 * ci.total_area);
    else
        assert_float_equal(fi.total_area, ci.total_area,
                           1e-6 * ci.total_area);
    assert_float_equal(triangle_area_sum(fine), ci.total_area,
                       1e-5 * ci.total_area);
    double sum = 0, amin = INFINITY, amax = 0;
    /* per face: its bounding box size (tolerances) and angle bound */
    double *fsize = calloc(ci.face_count, sizeof *fsize);
    double *bound = calloc(ci.face_count, sizeof *bound);
    double *qbound = calloc(ci.face_count, sizeof *qbound);
    int *isquad = calloc(ci.face_count, sizeof *isquad);
    assert_non_null(qbound);
    assert_non_null(fsize);
    assert_non_null(bound);
    assert_non_null(isquad);
    for (size_t f = 0; f < ci.face_count; f++) {
        const qmc_scene_element *e = qmc_scene_element_get(coarse, f);
        assert_int_equal(e->face, f);
        double c[4][3], lo, hi;
        int n = element_corners(coarse, f, c);
        const float *v = qmc_scene_vertices(coarse, NULL);
        const uint32_t *tr = qmc_scene_triangles(coarse, NULL);
        double bmin[3] = {INFINITY, INFINITY, INFINITY},
               bmax[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t t = e->first_triangle;
             t < e->first_triangle + e->triangle_count; t++)
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) {
                    bmin[j] = fmin(bmin[j], v[3 * tr[3 * t + i] + j]);
                    bmax[j] = fmax(bmax[j], v[3 * tr[3 * t + i] + j]);
                }
        double dg[3];
        sub3(bmax, bmin, dg);
        fsize[f] = len3(dg);
        if (n == 4) {
            polygon_angles(c, 4, &lo, &hi);
            isquad[f] = 1;
            qbound[f] = fmin(lo, PI - hi);
        }
        /* a triangulated face: the smallest angle of its triangles */
        bound[f] = PI;
        for (uint32_t t = e->first_triangle;
             t < e->first_triangle + e->triangle_count; t++) {
            double q[3][3];
            for (int i = 0; i < 3; i++)
                fvec(v + 3 * tr[3 * t + i], q[i]);
            for (int i = 0; i < 3; i++)
                bound[f] = fmin(bound[f],
                                angle_at(q[i], q[(i + 1) % 3], q[(i + 2) % 3]));
        }
    }
    const float *v = qmc_scene_vertices(fine, NULL);
    const uint32_t *tr = qmc_scene_triangles(fine, NULL);
    const uint32_t *te = qmc_scene_triangle_elements(fine, NULL);
    size_t *per_face = calloc(ci.face_count, sizeof *per_face);
    assert_non_null(per_face);
    for (size_t k = 0; k < fi.element_count; k++) {
        uint32_t face = qmc_scene_element_get(fine, k)->face;
        assert_true(face < ci.face_count);
        per_face[face]++;
    }
    for (size_t k = 0; k < fi.element_count; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(fine, k);
        assert_true(e->face < ci.face_count);
        const qmc_scene_element *f = qmc_scene_element_get(coarse, e->face);
        assert_int_equal(e->material, f->material);
        assert_true(isfinite(e->area) && e->area > 0);
        sum += e->area;
        amin = fmin(amin, e->area);
        amax = fmax(amax, e->area);
        /* facing as the face's triangle it lies on (a face that is not
         * planar has triangles of different normals) */
        double en[3] = {e->normal[0], e->normal[1], e->normal[2]}, best = -1;
        for (uint32_t t = f->first_triangle;
             t < f->first_triangle + f->triangle_count; t++) {
            double ta, tn[3];
            tri_area_normal(coarse, t, &ta, tn);
            best = fmax(best, dot3(en, tn));
        }
        if (!(best > 0.999))
            print_error("element %zu (area %g, %u triangles) of face %u "
                        "(area %g, %u triangles): normal off by %g\n",
                        k, e->area, e->triangle_count, e->face, f->area,
                        f->triangle_count, acos(fmin(best, 1)));
        assert_true(best > 0.999);
        /* a quadrilateral planar only within the mesher's tolerance
         * (corners within 4.5e-5 rad of a plane) bends away from the
         * coarse face's two triangles by up to that much */
        double tol = (planar ? 1e-6 : 1e-4) * fsize[e->face] + 1e-9;
        for (uint32_t t = e->first_triangle;
             t < e->first_triangle + e->triangle_count; t++) {
            assert_int_equal(te[t], k);
            for (int i = 0; i < 3; i++) {
                double p[3];
                fvec(v + 3 * tr[3 * t + i], p);
                if (!in_element(coarse, e->face, p, tol))
                    print_error("element %zu: vertex outside face %u\n", k,
                                e->face);
                assert_true(in_element(coarse, e->face, p, tol));
            }
        }
        double cen[3];
        element_centroid(fine, k, cen);
        if (!in_element(coarse, e->face, cen, tol))
            print_error("element %zu (%u triangles): centroid %.9g %.9g %.9g "
                        "outside face %u (%u triangles)\n",
                        k, e->triangle_count, cen[0], cen[1], cen[2], e->face,
                        f->triangle_count);
        assert_true(in_element(coarse, e->face, cen, tol));
        if (max_area > 0)
            assert_true(e->area <= max_area * (1 + 1e-9));
        if (per_face[e->face] == 1) {
            /* a face left whole: as unmeshed */
            assert_int_equal(e->triangle_count, f->triangle_count);
            assert_true(e->area == f->area);
            continue;
        }
        /* the angle bound */
        double c[4][3], lo, hi;
        int n = element_corners(fine, k, c);
        assert_true(n == 3 || (n == 4 && isquad[e->face]));
        polygon_angles(c, n, &lo, &hi);
        /* the element's sides (not the diagonal of a cell) */
        double smin = INFINITY, cmax = 0;
        for (int i = 0; i < n; i++) {
            double d2[3];
            sub3(c[(i + 1) % n], c[i], d2);
            smin = fmin(smin, len3(d2));
            for (int j = 0; j < 3; j++)
                cmax = fmax(cmax, fabs(c[i][j]));
            if (max_edge > 0)
                assert_true(len3(d2) <= max_edge * (1 + 1e-6));
        }
        /* a grid cell: [b, pi - b] of its quadrilateral; a triangle: the
         * angles of the face's triangle it comes from; up to what the
         * float rounding of the corners (half an ulp of the largest
         * coordinate) can turn a side by */
        double b = n == 4 ? qbound[e->face] : bound[e->face];
        double ta = 1e-6 + 4 * FLT_EPSILON * cmax / smin;
        if (lo < b - ta || (n == 4 && hi > PI - b + ta))
            print_error("element %zu: angles %g..%g, bound %g\n", k, lo, hi,
                        b);
        assert_true(lo >= b - ta);
        if (n == 4)
            assert_true(hi <= PI - b + ta);
    }
    assert_float_equal(sum, fi.total_area, 1e-12 * sum);
    assert_true(fi.element_area_min == amin);
    assert_true(fi.element_area_max == amax);
    free(fsize);
    free(bound);
    free(isquad);
    free(qbound);
    free(per_face);
}

/* Shared edges split at the same points: for every pair of faces of
 * `coarse` with a common edge (same two end points, found here by brute
 * force), the vertices of `fine` that lie on that edge, taken from each
 * face's elements separately, must be the same set of floats. Returns the
 * number of shared edges where they are not; *shared_out: the number of
 * shared edges. */
static size_t shared_edge_mismatches(const qmc_scene *coarse,
                                     const qmc_scene *fine, size_t *shared_out)
{
    size_t bad = 0;
    qmc_scene_info ci = info_of(coarse), fi = info_of(fine);
    const float *cv = qmc_scene_vertices(coarse, NULL);
    const uint32_t *ct = qmc_scene_triangles(coarse, NULL);
    /* boundary edges of every coarse face: triangle edges used once */
    typedef struct {
        size_t face;
        double a[3], b[3];
    } bedge;
    size_t cap = 3 * ci.triangle_count, nb = 0;
    bedge *be = calloc(cap, sizeof *be);
    assert_non_null(be);
    for (size_t f = 0; f < ci.face_count; f++) {
        const qmc_scene_element *e = qmc_scene_element_get(coarse, f);
        for (uint32_t t = e->first_triangle;
             t < e->first_triangle + e->triangle_count; t++)
            for (int i = 0; i < 3; i++) {
                const float *p = cv + 3 * ct[3 * t + i],
                            *q = cv + 3 * ct[3 * t + (i + 1) % 3];
                int uses = 0;
                for (uint32_t u = e->first_triangle;
                     u < e->first_triangle + e->triangle_count; u++)
                    for (int j = 0; j < 3; j++) {
                        const float *r = cv + 3 * ct[3 * u + j],
                                    *w = cv + 3 * ct[3 * u + (j + 1) % 3];
                        if ((!memcmp(p, r, 12) && !memcmp(q, w, 12)) ||
                            (!memcmp(p, w, 12) && !memcmp(q, r, 12)))
                            uses++;
                    }
                if (uses == 1) {
                    be[nb].face = f;
                    fvec(p, be[nb].a);
                    fvec(q, be[nb].b);
                    nb++;
                }
            }
    }
    const float *v = qmc_scene_vertices(fine, NULL);
    const uint32_t *tr = qmc_scene_triangles(fine, NULL);
    size_t shared_edges = 0;
    float *on[2];
    size_t non[2];
    on[0] = malloc(fi.vertex_count * 3 * sizeof(float) + 12);
    on[1] = malloc(fi.vertex_count * 3 * sizeof(float) + 12);
    assert_non_null(on[0]);
    assert_non_null(on[1]);
    for (size_t i = 0; i < nb; i++)
        for (size_t j = i + 1; j < nb; j++) {
            if (be[i].face == be[j].face)
                continue;
            int same = (!memcmp(be[i].a, be[j].a, 24) &&
                        !memcmp(be[i].b, be[j].b, 24)) ||
                       (!memcmp(be[i].a, be[j].b, 24) &&
                        !memcmp(be[i].b, be[j].a, 24));
            if (!same)
                continue;
            shared_edges++;
            double d[3];
            sub3(be[i].b, be[i].a, d);
            double L = len3(d);
            for (int side = 0; side < 2; side++) {
                size_t face = side ? be[j].face : be[i].face;
                non[side] = 0;
                for (size_t k = 0; k < fi.element_count; k++) {
                    const qmc_scene_element *e = qmc_scene_element_get(fine, k);
                    if (e->face != face)
                        continue;
                    for (uint32_t t = e->first_triangle;
                         t < e->first_triangle + e->triangle_count; t++)
                        for (int c = 0; c < 3; c++) {
                            const float *p = v + 3 * tr[3 * t + c];
                            double w[3], x[3];
                            double pp[3];
                            fvec(p, pp);
                            sub3(pp, be[i].a, w);
                            cross3d(d, w, x);
                            double along = dot3(w, d) / L;
                            if (len3(x) / L > 1e-6 * L || along < -1e-6 * L ||
                                along > L * (1 + 1e-6))
                                continue;
                            int dup = 0;
                            for (size_t m = 0; m < non[side] && !dup; m++)
                                dup = !memcmp(on[side] + 3 * m, p, 12);
                            if (!dup)
                                memcpy(on[side] + 3 * non[side]++, p, 12);
                        }
                }
            }
            assert_true(non[0] >= 2 && non[1] >= 2);
            int same_points = non[0] == non[1];
            for (size_t m = 0; m < non[0] && same_points; m++) {
                int found = 0;
                for (size_t q = 0; q < non[1] && !found; q++)
                    found = !memcmp(on[0] + 3 * m, on[1] + 3 * q, 12);
                same_points = found;
            }
            bad += !same_points;
        }
    free(on[0]);
    free(on[1]);
    free(be);
    *shared_out = shared_edges;
    return bad;
}

static size_t check_conforming(const qmc_scene *coarse, const qmc_scene *fine)
{
    size_t shared;
    assert_int_equal(shared_edge_mismatches(coarse, fine, &shared), 0);
    return shared;
}

/* The geometry of two scenes is the same, bit for bit. */
static void assert_same_scene(const qmc_scene *a, const qmc_scene *b)
{
    qmc_scene_info x = info_of(a), y = info_of(b);
    assert_int_equal(x.vertex_count, y.vertex_count);
    assert_int_equal(x.triangle_count, y.triangle_count);
    assert_int_equal(x.element_count, y.element_count);
    assert_int_equal(x.emitter_count, y.emitter_count);
    assert_true(x.total_area == y.total_area);
    assert_memory_equal(qmc_scene_vertices(a, NULL),
                        qmc_scene_vertices(b, NULL),
                        x.vertex_count * 3 * sizeof(float));
    assert_memory_equal(qmc_scene_normals(a, NULL), qmc_scene_normals(b, NULL),
                        x.vertex_count * 3 * sizeof(float));
    assert_memory_equal(qmc_scene_triangles(a, NULL),
                        qmc_scene_triangles(b, NULL),
                        x.triangle_count * 3 * sizeof(uint32_t));
    for (size_t k = 0; k < x.element_count; k++) {
        const qmc_scene_element *e = qmc_scene_element_get(a, k),
                                *f = qmc_scene_element_get(b, k);
        assert_int_equal(e->material, f->material);
        assert_int_equal(e->first_triangle, f->first_triangle);
        assert_int_equal(e->triangle_count, f->triangle_count);
        assert_int_equal(e->face, f->face);
        assert_true(e->area == f->area);
        assert_memory_equal(e->normal, f->normal, sizeof e->normal);
    }
}

/* Two faces sharing an edge, with very different sizes: the segment
 * counts worked out by hand from the rule of the header. */
static void remesh_shared_edges(void **state)
{
    (void)state;
    /* the square [0,2] x [0,1] and the triangle (2,0) (4,.5) (2,1): the
     * triangle's long edges (sqrt(4.25) = 2.06) set its count to 7 at
     * max_edge 0.3, and tie the shared edge x = 2 (and with it the
     * square's vertical edges) to 7 as well; the square's horizontal
     * edges need 7 too (2 / 0.3 = 6.7). Without conformity the vertical
     * edges need only 4. */
    const char *qt = "v a =\n p 0 0 0\nv b =\n p 2 0 0\nv c =\n p 2 1 0\n"
                     "v d =\n p 0 1 0\nv e =\n p 4 .5 0\n"
                     "f a b c d\nf b e c\n";
    qmc_scene *s = load_ok(qt, NULL);
    assert_int_equal(info_of(s).element_count, 2);
    qmc_scene *m = remesh_edge(s, 0.3, 1);
    assert_int_equal(info_of(m).element_count, 7 * 7 + 7 * 7);
    check_mesh(s, m, 0.3, 0, 1);
    assert_int_equal(check_conforming(s, m), 1);
    qmc_scene_destroy(m);
    m = remesh_edge(s, 0.3, 0);
    assert_int_equal(info_of(m).element_count, 7 * 4 + 7 * 7);
    check_mesh(s, m, 0.3, 0, 1);
    size_t shared;
    assert_int_equal(shared_edge_mismatches(s, m, &shared), 1); /* 4 vs 7 */
    assert_int_equal(shared, 1);
    qmc_scene_destroy(m);
    /* coarser than the faces: nothing to split */
    m = remesh_edge(s, 10, 1);
    assert_same_scene(s, m);
    qmc_scene_destroy(m);
    qmc_scene_destroy(s);

    /* two triangles sharing the hypotenuse of the small one: (0,0) (1,0)
     * (0,1) and (1,0) (3,3) (0,1) with edges 3.6: at max_edge 0.5 both
     * get 8 (3.6 / 0.5 = 7.2), i.e. 64 elements each */
    const char *tt = "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\n"
                     "v d =\n p 3 3 0\nf a b c\nf b d c\n";
    s = load_ok(tt, NULL);
    m = remesh_edge(s, 0.5, 1);
    assert_int_equal(info_of(m).element_count, 64 + 64);
    check_mesh(s, m, 0.5, 0, 1);
    assert_int_equal(check_conforming(s, m), 1);
    assert_int_equal(info_of(m).closed, 0);
    qmc_scene_destroy(m);
    m = remesh_edge(s, 0.5, 0);
    assert_int_equal(info_of(m).element_count, 9 + 64);
    assert_int_equal(shared_edge_mismatches(s, m, &shared), 1); /* 3 vs 8 */
    qmc_scene_destroy(m);
    /* the 4-to-1 split: max_edge 2, between half the longest edge
     * (sqrt(13) / 2 = 1.80) and the edge itself */
    m = remesh_edge(s, 2, 1);
    assert_int_equal(info_of(m).element_count, 4 + 4);
    check_mesh(s, m, 2, 0, 1);
    assert_int_equal(check_conforming(s, m), 1);
    for (size_t k = 0; k < 8; k++)
        assert_float_equal(qmc_scene_element_get(m, k)->area,
                           qmc_scene_element_get(s, k / 4)->area / 4, 1e-14);
    qmc_scene_destroy(m);
    qmc_scene_destroy(s);

    /* a closed box of quads and triangles stays closed at every
     * resolution (no T-junction between faces) */
    const char *box = "v p0 =\n p 0 0 0\nv p1 =\n p 1 0 0\nv p2 =\n p 1 2 0\n"
                      "v p3 =\n p 0 2 0\nprism p0 p1 p2 p3 .7\n"
                      "v t0 =\n p 3 0 0\nv t1 =\n p 4 0 0\nv t2 =\n p 3 1 0\n"
                      "v t3 =\n p 3 0 2\nf t0 t2 t1\nf t0 t1 t3\n"
                      "f t1 t2 t3\nf t0 t3 t2\n";
    s = load_ok(box, NULL);
    assert_int_equal(info_of(s).closed, 1);
    double hs[] = {0.45, 0.2, 0.09};
    for (int i = 0; i < 3; i++) {
        m = remesh_edge(s, hs[i], 1);
        assert_int_equal(info_of(m).closed, 1);
        check_mesh(s, m, hs[i], 0, 1);
        assert_int_equal(check_conforming(s, m), 12 + 6);
        assert_float_equal(signed_volume(m), signed_volume(s), 1e-6);
        qmc_scene_destroy(m);
    }
    /* per face only, the tetrahedron's faces (longest edges 1.41, 2.24,
     * 2.24, 2.24) disagree on their shared edges: T-junctions, not
     * closed */
    m = remesh_edge(s, 0.2, 0);
    assert_int_equal(info_of(m).closed, 0);
    assert_true(shared_edge_mismatches(s, m, &shared) > 0);
    qmc_scene_destroy(m);
    qmc_scene_destroy(s);
}

/* The Cornell box and the furnace at three resolutions, against their
 * unmeshed faces; the furnace against the generator's grids. */
static void remesh_cornell_and_furnace(void **state)
{
    (void)state;
    qmc_scene *cb = load_example("cbox.mgf", NULL);
    qmc_scene_info ci = info_of(cb);
    assert_int_equal(ci.face_count, 17);
    assert_true(ci.mesh_max_edge == 0);
    double hs[] = {0.2, 0.1, 0.05};
    size_t prev = ci.element_count;
    for (int i = 0; i < 3; i++) {
        qmc_scene *m = remesh_edge(cb, hs[i], 1);
        qmc_scene_info mi = info_of(m);
        assert_true(mi.element_count > prev);
        prev = mi.element_count;
        assert_true(mi.mesh_max_edge == hs[i]);
        size_t lights = 0;
        for (size_t k = 0; k < mi.element_count; k++) {
            const qmc_material *mt = qmc_scene_material_get(
                m, qmc_scene_element_get(m, k)->material);
            lights += mt->emission[1] > 0;
        }
        assert_int_equal(mi.emitter_count, lights);
        /* the light keeps its flux, split over its elements */
        assert_float_equal(mi.emitted_flux, ci.emitted_flux,
                           1e-12 * ci.emitted_flux);
        assert_true(mi.emitter_count > 1 || hs[i] > 0.13);
        check_mesh(cb, m, hs[i], 0, 1);
        /* floor-back wall, floor-right wall, floor-left wall, ceiling-
         * back/right/left walls, back-right, back-left, the left wall's
         * diagonal, and the blocks' shared edges */
        size_t ns = check_conforming(cb, m);
        assert_true(ns >= 9);
        print_message("cbox max_edge %g: %zu elements, %zu shared edges "
                      "split alike, areas %.3g..%.3g\n",
                      hs[i], mi.element_count, ns, mi.element_area_min,
                      mi.element_area_max);
        qmc_scene_destroy(m);
    }
    /* max_area: every element at most that, quads and triangles */
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    o.max_area = 0.002;
    qmc_scene *m = remesh_ok(cb, &o);
    check_mesh(cb, m, 0, 0.002, 1);
    qmc_scene_info mi = info_of(m);
    assert_true(mi.mesh_max_area == 0.002);
    assert_true(mi.element_area_max <= 0.002);
    /* not wastefully fine: within a factor 8 of area / max_area */
    assert_true(mi.element_count < 8 * ci.total_area / 0.002);
    check_conforming(cb, m);
    qmc_scene_destroy(m);
    /* both bounds at once: both are met; at 0.03 m the edge bound
     * alone already keeps every element under 0.002 m^2 */
    o.max_edge = 0.03;
    m = remesh_ok(cb, &o);
    check_mesh(cb, m, 0.03, 0.002, 1);
    qmc_scene *me = remesh_edge(cb, 0.03, 1);
    assert_int_equal(info_of(m).element_count, info_of(me).element_count);
    qmc_scene_destroy(me);
    qmc_scene_destroy(m);
    o.max_edge = 0.2;
    m = remesh_ok(cb, &o);
    check_mesh(cb, m, 0.2, 0.002, 1);
    assert_true(info_of(m).element_count >= mi.element_count);
    qmc_scene_destroy(m);
    /* relative_edge is max_edge = fraction of the bounds' diagonal */
    double d[3] = {(double)ci.bounds_max[0] - ci.bounds_min[0],
                   (double)ci.bounds_max[1] - ci.bounds_min[1],
                   (double)ci.bounds_max[2] - ci.bounds_min[2]};
    qmc_scene_mesh_options_default(&o);
    o.relative_edge = 0.1;
    m = remesh_ok(cb, &o);
    qmc_scene *m2 = remesh_edge(cb, 0.1 * len3(d), 1);
    assert_same_scene(m, m2);
    qmc_scene_destroy(m2);
    /* with max_edge too, the smaller applies */
    o.max_edge = 1;
    m2 = remesh_ok(cb, &o);
    assert_same_scene(m, m2);
    qmc_scene_destroy(m2);
    qmc_scene_destroy(m);
    qmc_scene_destroy(cb);

    /* the furnace: the generator's 1-element faces re-meshed to 1/n are
     * the generator's n x n grids, bit for bit, closed */
    qmc_scene *f1 = NULL;
    assert_int_equal(qmc_scene_make_furnace(&f1, 1, .5, .5, NULL), QMC_OK);
    unsigned ns[] = {2, 5, 12};
    for (int i = 0; i < 3; i++) {
        qmc_scene *g = NULL;
        assert_int_equal(qmc_scene_make_furnace(&g, ns[i], .5, .5, NULL),
                         QMC_OK);
        m = remesh_edge(f1, 1.0 / ns[i], 1);
        check_furnace(m, ns[i]);
        check_mesh(f1, m, 1.0 / ns[i], 0, 1);
        assert_int_equal(check_conforming(f1, m), 12);
        assert_same_scene(m, g);
        /* and back to one element per face from the fine one */
        qmc_scene *c = remesh_ok(g, NULL);
        assert_same_scene(c, f1);
        qmc_scene_destroy(c);
        qmc_scene_destroy(m);
        qmc_scene_destroy(g);
    }
    qmc_scene_destroy(f1);
}

/* Re-meshing starts from the original faces, whatever the resolution of
 * the scene it is given, and the load-time option is the same mesher. */
static void remesh_from_original_faces(void **state)
{
    (void)state;
    qmc_scene *cb = load_example("cbox.mgf", NULL);
    qmc_scene *fine = remesh_edge(cb, 0.04, 1);
    qmc_scene *a = remesh_edge(fine, 0.1, 1);
    qmc_scene *b = remesh_edge(cb, 0.1, 1);
    assert_same_scene(a, b);
    qmc_scene *c = remesh_edge(a, 0.04, 1);
    assert_same_scene(c, fine);
    qmc_scene *back = remesh_ok(fine, NULL);
    assert_same_scene(back, cb);
    /* src is unchanged by all this */
    qmc_scene *cb2 = load_example("cbox.mgf", NULL);
    assert_same_scene(cb, cb2);
    /* materials and warnings come along */
    for (size_t i = 0; i < info_of(cb).material_count; i++) {
        const qmc_material *x = qmc_scene_material_get(cb, i),
                           *y = qmc_scene_material_get(b, i);
        assert_string_equal(x->name, y->name);
        assert_memory_equal(x->rho_d, y->rho_d, sizeof x->rho_d);
        assert_memory_equal(x->emission, y->emission, sizeof x->emission);
    }
    /* load-time element_size = remesh with max_edge */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.element_size = 0.1;
    qmc_scene *l = load_example("cbox.mgf", &o);
    assert_same_scene(l, b);
    assert_true(info_of(l).mesh_max_edge == 0.1);
    qmc_scene *lb = remesh_ok(l, NULL);
    assert_same_scene(lb, cb);
    qmc_scene_destroy(lb);
    qmc_scene_destroy(l);
    qmc_scene_destroy(cb2);
    qmc_scene_destroy(back);
    qmc_scene_destroy(c);
    qmc_scene_destroy(a);
    qmc_scene_destroy(b);
    qmc_scene_destroy(fine);
    qmc_scene_destroy(cb);

    /* the host's triangles are copied as given; polygons are meshed;
     * faces are numbered in the order they were added */
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material mat;
    qmc_material_default(&mat);
    assert_int_equal(qmc_scene_add_material(s, &mat, NULL), QMC_OK);
    mat.rho_d[0] = .5;
    assert_int_equal(qmc_scene_add_material(s, &mat, NULL), QMC_OK);
    float sq[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    float sq2[12] = {0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};
    float nn[12] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    uint32_t t2[6] = {0, 1, 2, 0, 2, 3}, grp[2] = {7, 7};
    assert_int_equal(qmc_scene_add_polygon(s, 1, sq, NULL, 4, NULL, 0), QMC_OK);
    assert_int_equal(qmc_scene_add_triangles(s, 0, sq2, nn, 4, t2, 2, grp),
                     QMC_OK);
    assert_int_equal(qmc_scene_add_triangles(s, 1, sq2, NULL, 4, t2, 2, NULL),
                     QMC_OK);
    assert_int_equal(qmc_scene_add_polygon(s, 0, sq2, nn, 4, NULL, 0), QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    qmc_scene_info si = info_of(s);
    assert_int_equal(si.face_count, 1 + 1 + 2 + 1);
    qmc_scene *m = remesh_edge(s, 0.25, 1);
    qmc_scene_info mi = info_of(m);
    assert_int_equal(mi.element_count, 16 + 1 + 2 + 16);
    assert_int_equal(mi.face_count, 5);
    uint32_t want_face[] = {0, 1, 2, 3, 4};
    size_t k = 0;
    for (size_t f = 0; f < 5; f++) {
        size_t n = (f == 0 || f == 4) ? 16 : 1;
        for (size_t j = 0; j < n; j++, k++) {
            const qmc_scene_element *e = qmc_scene_element_get(m, k);
            assert_int_equal(e->face, want_face[f]);
            assert_int_equal(e->material,
                             qmc_scene_element_get(s, f)->material);
        }
        if (f == 1 || f == 2 || f == 3) {
            /* a host element: the same triangles, areas and normals */
            const qmc_scene_element *e = qmc_scene_element_get(m, k - 1),
                                    *g = qmc_scene_element_get(s, f);
            assert_int_equal(e->triangle_count, g->triangle_count);
            assert_true(e->area == g->area);
            const float *v = qmc_scene_vertices(m, NULL),
                        *w = qmc_scene_vertices(s, NULL);
            const uint32_t *tm = qmc_scene_triangles(m, NULL),
                           *ts = qmc_scene_triangles(s, NULL);
            for (uint32_t t = 0; t < e->triangle_count; t++)
                for (int c2 = 0; c2 < 3; c2++)
                    assert_memory_equal(
                        v + 3 * tm[3 * (e->first_triangle + t) + c2],
                        w + 3 * ts[3 * (g->first_triangle + t) + c2], 12);
        }
    }
    /* interpolated shading normals on the meshed polygon with normals */
    size_t nv;
    const float *n = qmc_scene_normals(m, &nv);
    const float *v = qmc_scene_vertices(m, NULL);
    for (size_t i = 0; i < nv; i++)
        if (v[3 * i + 2] == 1 && i >= 25 + 8)
            assert_float_equal(n[3 * i + 2], 1, 1e-6);
    qmc_scene *back2 = remesh_ok(m, NULL);
    assert_same_scene(back2, s);
    qmc_scene_destroy(back2);
    qmc_scene_destroy(m);
    qmc_scene_destroy(s);
}

/* The target count: the closest count any max_edge gives, checked
 * against a scan of max_edge made here. */
static void remesh_target_count(void **state)
{
    (void)state;
    qmc_scene *f1 = NULL;
    assert_int_equal(qmc_scene_make_furnace(&f1, 1, .5, .5, NULL), QMC_OK);
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    /* 6 n^2: 96 (n = 4) is closer to 100 than 150 (n = 5) */
    o.target_elements = 100;
    qmc_scene *m = remesh_ok(f1, &o);
    assert_int_equal(info_of(m).element_count, 96);
    qmc_scene_destroy(m);
    o.target_elements = 140;
    m = remesh_ok(f1, &o);
    assert_int_equal(info_of(m).element_count, 150);
    qmc_scene_destroy(m);
    /* 6 * 41420 elements: the paper's soda count per face, n = 83 is
     * 41334, n = 84 is 42336 */
    o.target_elements = 41420;
    m = remesh_ok(f1, &o);
    assert_int_equal(info_of(m).element_count, 6 * 83 * 83);
    qmc_scene_destroy(m);
    /* fewer than the faces: one element per face */
    o.target_elements = 3;
    m = remesh_ok(f1, &o);
    assert_same_scene(m, f1);
    qmc_scene_destroy(m);
    qmc_scene_destroy(f1);

    qmc_scene *cb = load_example("cbox.mgf", NULL);
    size_t targets[] = {60, 300, 1234, 3000};
    /* the scan: element counts at 120 sizes from 0.6 down to 0.02 m */
    size_t scan[120];
    double hs[120];
    for (int i = 0; i < 120; i++) {
        hs[i] = 0.6 * pow(0.02 / 0.6, i / 119.0);
        qmc_scene *x = remesh_edge(cb, hs[i], 1);
        scan[i] = info_of(x).element_count;
        qmc_scene_destroy(x);
        if (i)
            assert_true(scan[i] >= scan[i - 1]); /* monotone */
    }
    for (int t = 0; t < 4; t++) {
        o.target_elements = targets[t];
        m = remesh_ok(cb, &o);
        qmc_scene_info mi = info_of(m);
        double miss = fabs((double)mi.element_count - (double)targets[t]);
        for (int i = 0; i < 120; i++)
            assert_true(fabs((double)scan[i] - (double)targets[t]) >= miss);
        /* it is the count of the max_edge it reports */
        qmc_scene *x = remesh_edge(cb, mi.mesh_max_edge, 1);
        assert_same_scene(x, m);
        print_message("cbox target %zu: %zu elements (max_edge %.6g)\n",
                      targets[t], mi.element_count, mi.mesh_max_edge);
        qmc_scene_destroy(x);
        qmc_scene_destroy(m);
    }
    qmc_scene_destroy(cb);
}

static void remesh_bad_options(void **state)
{
    (void)state;
    qmc_scene *cb = load_example("cbox.mgf", NULL);
    qmc_scene *m = (qmc_scene *)&m;
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    assert_int_equal(o.struct_size, sizeof o);
    assert_int_equal(o.conforming, 1);
    qmc_scene_mesh_options_default(NULL);
    assert_int_equal(qmc_scene_remesh(NULL, &o, &m), QMC_ERR_INVALID_ARG);
    assert_null(m);
    assert_int_equal(qmc_scene_remesh(cb, &o, NULL), QMC_ERR_INVALID_ARG);
    double bad[] = {-1, NAN, INFINITY, -INFINITY, -1e-300};
    for (int i = 0; i < 5; i++) {
        for (int f = 0; f < 3; f++) {
            qmc_scene_mesh_options_default(&o);
            *(f == 0 ? &o.max_edge : f == 1 ? &o.max_area : &o.relative_edge) =
                bad[i];
            m = (qmc_scene *)&m;
            assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
            assert_null(m);
        }
    }
    qmc_scene_mesh_options_default(&o);
    o.target_elements = 100;
    o.max_edge = 0.1;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    o.max_edge = 0;
    o.relative_edge = 0.1;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    o.relative_edge = 0;
    o.max_area = 0.1;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    qmc_scene_mesh_options_default(&o);
    o.target_elements = (size_t)0xFFFFFFFFu;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    qmc_scene_mesh_options_default(&o);
    o.conforming = 2;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    o.conforming = -1;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    qmc_scene_mesh_options_default(&o);
    o.struct_size = 0;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_INVALID_ARG);
    /* an older, shorter struct is fine (the rest takes the defaults) */
    qmc_scene_mesh_options_default(&o);
    o.struct_size = offsetof(qmc_scene_mesh_options, target_elements);
    o.max_edge = 0.2;
    o.conforming = 7; /* not read */
    m = remesh_ok(cb, &o);
    qmc_scene *x = remesh_edge(cb, 0.2, 1);
    assert_same_scene(m, x);
    qmc_scene_destroy(x);
    qmc_scene_destroy(m);
    /* absurd sizes are refused, not attempted */
    qmc_scene_mesh_options_default(&o);
    o.max_edge = 1e-9;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_RANGE);
    assert_null(m);
    o.max_edge = 0;
    o.max_area = 1e-300;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_RANGE);
    /* 60000 segments per edge would be allowed, the element count not */
    o.max_area = 0;
    o.max_edge = 0.8 / 60000;
    assert_int_equal(qmc_scene_remesh(cb, &o, &m), QMC_ERR_RANGE);
    /* the same through the load-time option: the loader says why */
    qmc_scene_options so;
    qmc_scene_options_default(&so);
    so.element_size = 0.8 / 60000;
    char path[1024];
    snprintf(path, sizeof path, "%s/examples/scenes/cbox.mgf", QMC_SOURCE_DIR);
    qmc_error_info err;
    qmc_scene *l = (qmc_scene *)&l;
    assert_int_equal(qmc_scene_load_mgf_opt(&l, path, &so, &err),
                     QMC_ERR_RANGE);
    assert_null(l);
    assert_int_equal(err.status, QMC_ERR_RANGE);
    assert_non_null(strstr(err.message, "too many elements"));
    /* an unfinished scene */
    qmc_scene *u = NULL;
    assert_int_equal(qmc_scene_create(&u, NULL), QMC_OK);
    qmc_scene_mesh_options_default(&o);
    assert_int_equal(qmc_scene_remesh(u, &o, &m), QMC_ERR_STATE);
    assert_null(m);
    /* an empty one is fine */
    assert_int_equal(qmc_scene_finish(u), QMC_OK);
    o.relative_edge = 0.1;
    m = remesh_ok(u, &o);
    qmc_scene_info ei = info_of(m);
    assert_int_equal(ei.element_count, 0);
    assert_true(ei.element_area_min == 0 && ei.element_area_max == 0);
    qmc_scene_destroy(m);
    qmc_scene_destroy(u);
    /* info of the older size still works */
    qmc_scene_info small;
    small.struct_size = offsetof(qmc_scene_info, element_area_min);
    assert_int_equal(qmc_scene_get_info(cb, &small), QMC_OK);
    assert_int_equal(small.element_count, 17);
    qmc_scene_destroy(cb);
}

/* Degenerate faces: zero area, slivers, tiny and huge scales. Nothing
 * crashes, nothing is NaN, areas stay positive. */
static void remesh_degenerate(void **state)
{
    (void)state;
    const char *cases[] = {
        /* a sliver triangle 1e-6 wide and 1 long */
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p .5 1e-6 0\nf a b c\n",
        /* a sliver quadrilateral */
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 1 1e-7 0\n"
        "v d =\n p 0 1e-7 0\nf a b c d\n",
        /* a zero-area face (dropped at load) next to a real one */
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 2 0 0\nv d =\n"
        " p 0 1 0\nf a b c\nf a b d\n",
        /* repeated vertices and a spike */
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 1 1 0\nv d =\n"
        " p 0 1 0\nv e =\n p 0 2 0\nf a b b c d e d\n",
        /* a non-planar quadrilateral */
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 1 1 .3\nv d =\n"
        " p 0 1 0\nf a b c d\n",
        /* concave with a hole */
        "v o0 =\n p 0 0 0\nv o1 =\n p 4 0 0\nv o2 =\n p 4 4 0\nv o3 =\n"
        " p 2 1 0\nv o4 =\n p 0 4 0\nv h0 =\n p 3 .5 0\nv h1 =\n"
        " p 3 1 0\nv h2 =\n p 3.5 1 0\nfh o0 o1 o2 o3 o4 - h0 h1 h2\n",
        /* tiny and huge */
        "v a =\n p 0 0 0\nv b =\n p 1e-20 0 0\nv c =\n p 0 1e-20 0\n"
        "f a b c\n",
        "v a =\n p 0 0 0\nv b =\n p 1e30 0 0\nv c =\n p 0 1e30 1e30\n"
        "f a b c\n",
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        qmc_scene *s = load_ok(cases[i], NULL);
        qmc_scene_info si = info_of(s);
        for (int r = 0; r < 4; r++) {
            qmc_scene_mesh_options o;
            qmc_scene_mesh_options_default(&o);
            if (r == 0)
                o.relative_edge = 0.05;
            else if (r == 1)
                o.max_area = si.total_area / 50;
            else if (r == 2)
                o.target_elements = 300;
            else {
                o.relative_edge = 0.01;
                o.conforming = 0;
            }
            qmc_scene *m = NULL;
            qmc_status st = qmc_scene_remesh(s, &o, &m);
            assert_true(st == QMC_OK || st == QMC_ERR_RANGE);
            if (st != QMC_OK)
                continue;
            qmc_scene_info mi = info_of(m);
            assert_true(isfinite(mi.total_area));
            assert_true(mi.total_area <= si.total_area * (1 + 1e-6));
            /* slivers may lose sub-elements that round to nothing */
            assert_true(mi.total_area >= si.total_area * 0.5);
            for (size_t k = 0; k < mi.element_count; k++) {
                const qmc_scene_element *e = qmc_scene_element_get(m, k);
                assert_true(isfinite(e->area) && e->area > 0);
                for (int j = 0; j < 3; j++)
                    assert_true(isfinite(e->normal[j]));
            }
            size_t nv;
            const float *v = qmc_scene_vertices(m, &nv);
            for (size_t j = 0; j < 3 * nv; j++)
                assert_true(isfinite(v[j]));
            qmc_scene_destroy(m);
        }
        qmc_scene_destroy(s);
    }
}

typedef struct {
    const qmc_scene *src;
    double h;
    qmc_scene *out;
} remesh_job;

static void *remesh_worker(void *arg)
{
    remesh_job *j = arg;
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    o.max_edge = j->h;
    if (qmc_scene_remesh(j->src, &o, &j->out) != QMC_OK)
        j->out = NULL;
    return NULL;
}

/* Allocation failures leave nothing behind; threads may re-mesh one
 * scene at once. */
static void remesh_failures_and_threads(void **state)
{
    (void)state;
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc_scene_options so;
    qmc_scene_options_default(&so);
    so.allocator = &hooks;
    so.quarter_divisions = 2;
    qmc_scene *s = NULL;
    qmc_error_info e;
    assert_int_equal(load_text(&s, rich_scene, &so, &e), QMC_OK);
    long live = t.live;
    qmc_scene_mesh_options o;
    qmc_scene_mesh_options_default(&o);
    o.max_edge = 0.3;
    qmc_scene *ref = NULL;
    long c0 = t.calls;
    assert_int_equal(qmc_scene_remesh(s, &o, &ref), QMC_OK);
    long calls = t.calls - c0;
    assert_true(calls > 10);
    qmc_scene_info ri = info_of(ref);
    /* the warnings come along, counted and kept */
    assert_true(info_of(s).warning_count > 0);
    assert_int_equal(ri.warning_count, info_of(s).warning_count);
    assert_int_equal(qmc_scene_warning_kept(ref), qmc_scene_warning_kept(s));
    for (size_t w = 0; w < qmc_scene_warning_kept(s); w++)
        assert_string_equal(qmc_scene_warning(ref, w)->message,
                            qmc_scene_warning(s, w)->message);
    qmc_scene_destroy(ref);
    assert_int_equal(t.live, live);
    for (long n = 1; n <= calls + 1; n++) {
        t.fail_at = t.calls + n;
        qmc_scene *m = (qmc_scene *)&m;
        qmc_status st = qmc_scene_remesh(s, &o, &m);
        t.fail_at = 0;
        if (st == QMC_OK) {
            assert_true(n > calls - 8); /* only the final shrinking may */
            qmc_scene_info mi = info_of(m);
            assert_int_equal(mi.element_count, ri.element_count);
            assert_true(mi.total_area == ri.total_area);
            qmc_scene_destroy(m);
        } else {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_null(m);
        }
        assert_int_equal(t.live, live);
    }
    qmc_scene_destroy(s);
    assert_int_equal(t.live, 0);

    /* the load-time option: a failed finish leaves the scene unfinished,
     * and a retry works */
    size_t want = 0;
    for (long n = 0; n < 80; n++) {
        qmc_test_alloc f = {0, 0, 0};
        qmc_allocator fh = qmc_test_allocator(&f);
        qmc_scene_options_default(&so);
        so.allocator = &fh;
        so.element_size = 0.25;
        assert_int_equal(qmc_scene_create(&s, &so), QMC_OK);
        qmc_material m;
        qmc_material_default(&m);
        assert_int_equal(qmc_scene_add_material(s, &m, NULL), QMC_OK);
        float xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
        uint32_t tri[6] = {0, 1, 2, 0, 2, 3};
        assert_int_equal(qmc_scene_add_triangles(s, 0, xyz, NULL, 4, tri, 2,
                                                 NULL),
                         QMC_OK);
        assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 4, NULL, 0),
                         QMC_OK);
        assert_int_equal(qmc_scene_add_polygon(s, 0, xyz, NULL, 3, NULL, 0),
                         QMC_OK);
        f.fail_at = n ? f.calls + n : 0;
        qmc_status st = qmc_scene_finish(s);
        f.fail_at = 0;
        if (st != QMC_OK) {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_int_equal(qmc_scene_finish(s), QMC_OK);
        }
        /* the triangle's legs are the square's sides: 6 x 6 for both */
        if (n == 0) {
            want = info_of(s).element_count;
            assert_int_equal(want, 2 + 36 + 36);
        }
        assert_int_equal(info_of(s).element_count, want);
        qmc_scene_destroy(s);
        assert_int_equal(f.live, 0);
    }

    qmc_scene *cb = load_example("cbox.mgf", NULL);
    remesh_job jobs[4];
    pthread_t th[4];
    for (int i = 0; i < 4; i++) {
        jobs[i] = (remesh_job){cb, i % 2 ? 0.05 : 0.1, NULL};
        assert_int_equal(pthread_create(&th[i], NULL, remesh_worker, &jobs[i]),
                         0);
    }
    for (int i = 0; i < 4; i++)
        pthread_join(th[i], NULL);
    for (int i = 0; i < 4; i++) {
        assert_non_null(jobs[i].out);
        assert_same_scene(jobs[i].out, jobs[i % 2].out);
    }
    for (int i = 0; i < 4; i++)
        qmc_scene_destroy(jobs[i].out);
    qmc_scene_destroy(cb);
}

/* Shared scenes: the office, soda and the RenderPark cube against their
 * unmeshed faces. */
static void remesh_shared_scenes(void **state)
{
    (void)state;
    if (!shared_dir_present()) {
        print_message("shared scenes not present: skipped\n");
        return;
    }
    const char *files[] = {"renderpark/office3/office.mgf",
                           "renderpark/cube.mgf", "renderpark/soda.mgf"};
    for (int i = 0; i < 3; i++) {
        char p[1024];
        snprintf(p, sizeof p, "%s/scenes/%s", QMC_SHARED_DIR, files[i]);
        qmc_scene *s = NULL;
        assert_int_equal(qmc_scene_load_mgf(&s, p, NULL), QMC_OK);
        qmc_scene *m = remesh_edge(s, 0.25, 1);
        qmc_scene_info si = info_of(s), mi = info_of(m);
        /* curved facets are planar only to float rounding */
        assert_float_equal(mi.total_area, si.total_area, 1e-9 * si.total_area);
        check_mesh(s, m, 0.25, 0, 0);
        qmc_scene_destroy(m);
        qmc_scene_destroy(s);
    }
}

/* ---- garbage never crashes -------------------------------------------------
 */

static void garbage_inputs(void **state)
{
    (void)state;
    /* every prefix of a rich scene, and single-byte mutations of it, load
     * or fail cleanly (the sanitizers watch) */
    size_t len = strlen(rich_scene);
    char *buf = malloc(len + 1);
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.quarter_divisions = 1;
    for (size_t n = 0; n <= len; n += 3) {
        qmc_scene *s = NULL;
        qmc_error_info e;
        qmc_status st = qmc_scene_load_mgf_mem(&s, rich_scene, n, "p", &o, &e);
        assert_true(st == QMC_OK || st == QMC_ERR_PARSE);
        if (st != QMC_OK)
            assert_true(e.line >= 1);
        qmc_scene_destroy(s);
    }
    const char subst[] = {' ', '\n', '-', '0', '\\', 'x', '\0', '#', '='};
    for (size_t i = 0; i < len; i += 2) {
        memcpy(buf, rich_scene, len + 1);
        buf[i] = subst[i % sizeof subst];
        qmc_scene *s = NULL;
        qmc_status st = qmc_scene_load_mgf_mem(&s, buf, len, "m", &o, NULL);
        assert_true(st == QMC_OK || st == QMC_ERR_PARSE);
        qmc_scene_destroy(s);
    }
    free(buf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(shared_scenes_match_mgflib_counts),
        cmocka_unit_test(simple_scenes_match_their_text),
        cmocka_unit_test(cornell_box_values),
        cmocka_unit_test(colour_published_values),
        cmocka_unit_test(colour_entities_in_materials),
        cmocka_unit_test(material_fields),
        cmocka_unit_test(context_rules),
        cmocka_unit_test(face_square_and_concave),
        cmocka_unit_test(face_with_holes),
        cmocka_unit_test(vertex_normals_are_kept),
        cmocka_unit_test(sphere),
        cmocka_unit_test(cylinder_cone_ring),
        cmocka_unit_test(torus),
        cmocka_unit_test(prism),
        cmocka_unit_test(transforms),
        cmocka_unit_test(mirrored_primitives),
        cmocka_unit_test(unclosed_at_opening),
        cmocka_unit_test(gamut_tolerance),
        cmocka_unit_test(arrays_replay),
        cmocka_unit_test(arrays_brute_force),
        cmocka_unit_test(objects_and_unknowns),
        cmocka_unit_test(warning_callback),
        cmocka_unit_test(lexical),
        cmocka_unit_test(numbers_ignore_the_locale),
        cmocka_unit_test(empty_and_degenerate),
        cmocka_unit_test(numbers_nan_inf_huge),
        cmocka_unit_test(errors_have_locations),
        cmocka_unit_test(nul_byte),
        cmocka_unit_test(includes),
        cmocka_unit_test(programmatic),
        cmocka_unit_test(programmatic_validation),
        cmocka_unit_test(meshing_preserves_area),
        cmocka_unit_test(furnace),
        cmocka_unit_test(furnace_allocation_failures),
        cmocka_unit_test(example_scenes),
        cmocka_unit_test(random_polygons),
        cmocka_unit_test(random_holes),
        cmocka_unit_test(grid_of_holes),
        cmocka_unit_test(awkward_faces),
        cmocka_unit_test(loads_in_parallel),
        cmocka_unit_test(allocation_failures_are_clean),
        cmocka_unit_test(garbage_inputs),
        cmocka_unit_test(remesh_shared_edges),
        cmocka_unit_test(remesh_cornell_and_furnace),
        cmocka_unit_test(remesh_from_original_faces),
        cmocka_unit_test(remesh_target_count),
        cmocka_unit_test(remesh_bad_options),
        cmocka_unit_test(remesh_degenerate),
        cmocka_unit_test(remesh_failures_and_threads),
        cmocka_unit_test(remesh_shared_scenes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
