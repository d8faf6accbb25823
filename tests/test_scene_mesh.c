/* Tests of the OBJ/MTL and PLY loaders against independent references:
 * small files written here whose triangle counts, areas, normals and
 * materials are worked out by hand, the same mesh in every PLY encoding
 * (bytes written here), the counts the shared meshes' README gives, and
 * errors at the line and column where the fault is. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "qmc_test.h"
#include "qmcgi/scene.h"

#define PI 3.14159265358979323846

/* ---- helpers ------------------------------------------------------------- */


/* The shared scenes (../shared next to the source tree) are not part of
 * the project: the tests that read them skip when they are absent. */
static int shared_dir_present(void)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/scenes/README.md", QMC_SHARED_DIR);
    return access(p, R_OK) == 0;
}

static qmc_scene_info info_of(const qmc_scene *s)
{
    qmc_scene_info in;
    memset(&in, 0, sizeof in);
    in.struct_size = sizeof in;
    assert_int_equal(qmc_scene_get_info(s, &in), QMC_OK);
    return in;
}

static void report(qmc_status st, const qmc_error_info *e)
{
    if (st != QMC_OK) {
        char b[600];
        qmc_error_format(e, b, sizeof b);
        print_error("load failed: %s\n", b);
    }
}

static qmc_scene *obj_ok(const char *obj, const char *mtl,
                         const qmc_scene_options *opt)
{
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_obj_mem(
        &s, obj, strlen(obj), mtl, mtl ? strlen(mtl) : 0, "t.obj", opt, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    assert_non_null(s);
    return s;
}

static qmc_scene *ply_ok(const void *data, size_t len)
{
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_ply_mem(&s, data, len, "t.ply", NULL, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    assert_non_null(s);
    return s;
}

/* The error must be `status` in `file` at line:col (0 = unknown), the
 * message holding `word`, and the formatted text must lead with them. */
static void check_error(qmc_status st, const qmc_scene *s,
                        const qmc_error_info *e, qmc_status status,
                        const char *file, unsigned long line, unsigned long col,
                        const char *word)
{
    char b[600];
    qmc_error_format(e, b, sizeof b);
    if (st != status || e->line != line || e->column != col ||
        !strstr(e->message, word) || strcmp(e->file, file) != 0)
        print_error("got status %d, '%s'; expected %d at %s:%lu:%lu with "
                    "'%s'\n",
                    (int)st, b, (int)status, file, line, col, word);
    assert_int_equal(st, status);
    assert_null(s);
    assert_int_equal(e->status, status);
    assert_string_equal(e->file, file);
    assert_int_equal(e->line, line);
    assert_int_equal(e->column, col);
    assert_non_null(strstr(e->message, word));
    char want[128];
    if (line)
        snprintf(want, sizeof want, "%s:%lu:%lu: ", file, line, col);
    else
        snprintf(want, sizeof want, "%s: ", file);
    assert_true(strncmp(b, want, strlen(want)) == 0);
}

static void obj_fails(const char *obj, const char *mtl, qmc_status status,
                      const char *file, unsigned long line, unsigned long col,
                      const char *word)
{
    qmc_scene *s = (qmc_scene *)&s; /* must be set to NULL */
    qmc_error_info e;
    qmc_status st = qmc_scene_load_obj_mem(
        &s, obj, strlen(obj), mtl, mtl ? strlen(mtl) : 0, "t.obj", NULL, &e);
    check_error(st, s, &e, status, file, line, col, word);
}

static void ply_fails(const void *data, size_t len, unsigned long line,
                      unsigned long col, const char *word)
{
    qmc_scene *s = (qmc_scene *)&s;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_ply_mem(&s, data, len, "t.ply", NULL, &e);
    check_error(st, s, &e, QMC_ERR_PARSE, "t.ply", line, col, word);
}

static void ply_text_fails(const char *text, unsigned long line,
                           unsigned long col, const char *word)
{
    ply_fails(text, strlen(text), line, col, word);
}

static const qmc_material *material_named(const qmc_scene *s, const char *name)
{
    for (size_t i = 0;; i++) {
        const qmc_material *m = qmc_scene_material_get(s, i);
        if (!m)
            return NULL;
        if (m->name && strcmp(m->name, name) == 0)
            return m;
    }
}

static void write_file(const char *dir, const char *name, const void *data,
                       size_t len)
{
    char p[2300];
    int n = snprintf(p, sizeof p, "%s/%s", dir, name);
    assert_true(n > 0 && (size_t)n < sizeof p);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
}

static void remove_file(const char *dir, const char *name)
{
    char p[2300];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    assert_int_equal(remove(p), 0);
}

/* ---- OBJ geometry -------------------------------------------------------- */

/* A unit square as one quad: one element of two triangles, area 1, normal
 * +z (counter-clockwise), the default grey material. */
static void obj_unit_square(void **state)
{
    (void)state;
    qmc_scene *s = obj_ok("# a square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                          "f 1 2 3 4\n",
                          NULL, NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 1);
    assert_int_equal(in.triangle_count, 2);
    assert_int_equal(in.material_count, 1);
    assert_int_equal(in.emitter_count, 0);
    assert_int_equal(in.warning_count, 0);
    assert_true(fabs(in.total_area - 1.0) < 1e-12);
    const qmc_scene_element *el = qmc_scene_element_get(s, 0);
    assert_true(fabs(el->normal[2] - 1.0f) < 1e-6);
    const qmc_material *m = qmc_scene_material_get(s, 0);
    for (int c = 0; c < 3; c++) {
        assert_true(m->rho_d[c] == 0.8);
        assert_true(m->rho_s[c] == 0.0);
        assert_true(m->emission[c] == 0.0);
    }
    assert_int_equal(m->sides, 2);
    assert_int_equal(in.has_shading_normals, 0);
    qmc_scene_destroy(s);
}

/* The four index forms, negative indices and '\' continuation give the
 * same square; vn become shading normals. */
static void obj_index_forms(void **state)
{
    (void)state;
    const char *forms[] = {
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 2\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\n",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 2\n"
        "f 1//1 2//1 3//1 4//-1\n",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0 0\nvn 0 0 2\n"
        "f -4/-2/1 -3/-1/-1 \\\n -2//1 -1/2/1\n",
        "v 0 0 0\nv 1 0 0\r\nv 1 1 0\nv 0 1 0\nvn 0 0 2\n"
        "f -4//-1\t-3//-1 -2//-1 -1//-1 # end\n",
    };
    for (size_t i = 0; i < sizeof forms / sizeof forms[0]; i++) {
        qmc_scene *s = obj_ok(forms[i], NULL, NULL);
        qmc_scene_info in = info_of(s);
        assert_int_equal(in.element_count, 1);
        assert_int_equal(in.triangle_count, 2);
        assert_true(fabs(in.total_area - 1.0) < 1e-12);
        assert_int_equal(in.has_shading_normals, 1);
        size_t nn;
        const float *n = qmc_scene_normals(s, &nn);
        assert_true(nn >= 4);
        for (size_t k = 0; k < nn; k++) {
            assert_true(n[3 * k] == 0 && n[3 * k + 1] == 0);
            assert_true(n[3 * k + 2] > 0);
        }
        qmc_scene_destroy(s);
    }
}

/* The tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1), faces outward:
 * three right triangles of area 1/2 and one equilateral of side sqrt(2),
 * area sqrt(3)/2; closed; concave polygons keep their area. */
static void obj_tetrahedron_and_concave(void **state)
{
    (void)state;
    qmc_scene *s = obj_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                          "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
                          NULL, NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 4);
    assert_int_equal(in.triangle_count, 4);
    assert_true(fabs(in.total_area - (1.5 + sqrt(3.0) / 2)) < 1e-7);
    assert_int_equal(in.closed, 1);
    qmc_scene_destroy(s);
    /* an L of three unit squares: area 3, one element, 4 triangles */
    s = obj_ok("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n"
               "f 1 2 3 4 5 6\n",
               NULL, NULL);
    in = info_of(s);
    assert_int_equal(in.element_count, 1);
    assert_int_equal(in.triangle_count, 4);
    assert_true(fabs(in.total_area - 3.0) < 1e-12);
    qmc_scene_destroy(s);
}

/* Numerically hard: a triangle of side 1e-20 (area 5e-41, below float's
 * normal range but fine in the double areas), one of side 1e37 (area
 * 5e73), a zero-area sliver dropped with a warning at its line. */
static void obj_tiny_huge_degenerate(void **state)
{
    (void)state;
    qmc_scene *s = obj_ok("v 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\n"
                          "v 0 0 5\nv 1e37 0 5\nv 0 1e37 5\n"
                          "v 0 0 9\nv 1 0 9\nv 2 0 9\n"
                          "f 1 2 3\nf 4 5 6\n  f 7 8 9\n",
                          NULL, NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 2);
    assert_int_equal(in.warning_count, 1);
    const qmc_error_info *w = qmc_scene_warning(s, 0);
    assert_string_equal(w->file, "t.obj");
    assert_int_equal(w->line, 12);
    assert_int_equal(w->column, 3);
    double a0 = qmc_scene_element_get(s, 0)->area;
    double a1 = qmc_scene_element_get(s, 1)->area;
    /* the float vertices are 1e-20 and 1e37 rounded to float */
    double t = (double)1e-20f, h = (double)1e37f;
    assert_true(fabs(a0 - 0.5 * t * t) <= 1e-12 * 0.5 * t * t);
    assert_true(fabs(a1 - 0.5 * h * h) <= 1e-12 * 0.5 * h * h);
    assert_true(isfinite(in.total_area));
    qmc_scene_destroy(s);
}

/* ---- OBJ materials ------------------------------------------------------- */

static void obj_materials(void **state)
{
    (void)state;
    const char *mtl =
        "newmtl red\n Kd 0.6 0.1 0.05\n Ka 1 1 1\n illum 2\n"
        "newmtl gloss\n Kd 0.2\n Ks 0.3 0.3 0.3\n Ns 98\n Ni 1.5\n"
        "newmtl lamp\n Kd 0.5\n Ke 2 2 2\n";
    const char *obj = "mtllib any.mtl\n"
                      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                      "usemtl red\nf 1 2 3 4\n"
                      "usemtl gloss\nf 1 2 3\n"
                      "usemtl lamp\nf 1 2 3 4\n";
    qmc_scene *s = obj_ok(obj, mtl, NULL);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.warning_count, 0);
    assert_int_equal(in.material_count, 3);
    assert_int_equal(in.element_count, 3);
    const qmc_material *red = material_named(s, "red");
    const qmc_material *gl = material_named(s, "gloss");
    const qmc_material *lamp = material_named(s, "lamp");
    assert_non_null(red);
    assert_non_null(gl);
    assert_non_null(lamp);
    assert_true(red->rho_d[0] == 0.6 && red->rho_d[1] == 0.1 &&
                red->rho_d[2] == 0.05);
    assert_true(red->rho_s[0] == 0 && red->emission[0] == 0);
    assert_int_equal(red->sides, 2);
    /* Ns 98: alpha = sqrt(2 / 100) */
    assert_true(fabs(gl->alpha - 0.14142135623730951) < 1e-15);
    assert_true(gl->rho_d[1] == 0.2 && gl->rho_s[2] == 0.3);
    assert_true(gl->ior_n == 1.5);
    assert_int_equal(lamp->sides, 1);
    assert_true(lamp->emission[0] == 2 && lamp->emission[2] == 2);
    /* one one-sided emitter of area 1 and grey radiance 2: pi * 2 lm */
    assert_int_equal(in.emitter_count, 1);
    assert_true(fabs(in.emitted_flux - 2 * PI) < 1e-9);
    assert_int_equal(qmc_scene_element_get(s, 0)->material,
                     (uint32_t)(red - qmc_scene_material_get(s, 0)));
    assert_int_equal(qmc_scene_element_get(s, 2)->material,
                     (uint32_t)(lamp - qmc_scene_material_get(s, 0)));
    qmc_scene_destroy(s);
}

/* Out-of-range values are clamped with a warning at the value's
 * statement; a sum above 1 is scaled (warned by the scene); unsupported
 * statements warn once. */
static void obj_material_warnings(void **state)
{
    (void)state;
    const char *mtl = "newmtl a\nKd 1.5 0.5 0.5\nKs 0.5\n"
                      "map_Kd wood.png\nmap_Ks x.png\nd 0.5\n";
    qmc_scene *s = obj_ok("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                          "usemtl a\nf 1 2 3\n",
                          mtl, NULL);
    qmc_scene_info in = info_of(s);
    const qmc_material *a = material_named(s, "a");
    /* Kd red clamped to 1, then Kd + Ks = 1.5 scaled to 1 in red */
    assert_true(fabs(a->rho_d[0] + a->rho_s[0] - 1.0) < 1e-12);
    assert_true(fabs(a->rho_d[0] / a->rho_s[0] - 2.0) < 1e-12);
    assert_true(a->rho_d[1] == 0.5 && a->rho_s[1] == 0.5);
    /* clamp, texture (once), dissolve, scaling */
    assert_int_equal(in.warning_count, 4);
    const qmc_error_info *w = qmc_scene_warning(s, 0);
    assert_string_equal(w->file, "m.mtl");
    assert_int_equal(w->line, 2);
    assert_int_equal(w->column, 1);
    assert_non_null(strstr(w->message, "clamped"));
    w = qmc_scene_warning(s, 1);
    assert_int_equal(w->line, 4);
    assert_non_null(strstr(w->message, "textures"));
    w = qmc_scene_warning(s, 2);
    assert_int_equal(w->line, 6);
    assert_non_null(strstr(w->message, "dissolve"));
    qmc_scene_destroy(s);
}

/* The shared Cornell box (README: 36 triangles from 18 quads, the light
 * at y = 1.98, x in [-0.24, 0.23], z in [-0.22, 0.16], Ke 17 12 4). */
static void obj_cornell_box(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    char p[1024];
    snprintf(p, sizeof p, "%s/scenes/meshes/CornellBox-Original.obj",
             QMC_SHARED_DIR);
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load(&s, p, NULL, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.triangle_count, 36);
    assert_int_equal(in.element_count, 18);
    assert_int_equal(in.material_count, 8);
    assert_int_equal(in.warning_count, 0);
    assert_int_equal(in.emitter_count, 1);
    const qmc_scene_emitter *em = qmc_scene_emitter_get(s, 0);
    assert_true(fabs(em->area - 0.47 * 0.38) < 1e-6);
    assert_int_equal(em->sides, 1);
    const qmc_scene_element *el = qmc_scene_element_get(s, em->element);
    assert_true(fabs(el->normal[1] + 1.0f) < 1e-6); /* it faces down */
    const qmc_material *m = qmc_scene_material_get(s, el->material);
    assert_string_equal(m->name, "light");
    assert_true(m->emission[0] == 17 && m->emission[1] == 12 &&
                m->emission[2] == 4);
    const qmc_material *l = material_named(s, "leftWall");
    assert_true(l->rho_d[0] == 0.63 && l->rho_d[1] == 0.065 &&
                l->rho_d[2] == 0.05);
    /* Ns 10: alpha = sqrt(2 / 12) */
    assert_true(fabs(l->alpha - sqrt(1.0 / 6)) < 1e-15);
    assert_true(in.bounds_min[1] == 0.0f && in.bounds_max[1] == 1.99f);
    qmc_scene_destroy(s);
}

/* The shared meshes without materials: the README's triangle counts
 * (sponza: 66 454 of which one has zero area). */
static void obj_shared_meshes(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    static const struct {
        const char *file;
        size_t tris, warnings;
    } m[] = {{"stanford-bunny.obj", 69451, 0}, {"sponza.obj", 66453, 1}};
    for (size_t i = 0; i < 2; i++) {
        char p[1024];
        snprintf(p, sizeof p, "%s/scenes/meshes/%s", QMC_SHARED_DIR, m[i].file);
        qmc_scene *s = NULL;
        qmc_error_info e;
        qmc_status st = qmc_scene_load_obj(&s, p, NULL, &e);
        report(st, &e);
        assert_int_equal(st, QMC_OK);
        qmc_scene_info in = info_of(s);
        assert_int_equal(in.triangle_count, m[i].tris);
        assert_int_equal(in.warning_count, m[i].warnings);
        assert_int_equal(in.material_count, 1);
        qmc_scene_destroy(s);
    }
}

/* ---- OBJ errors ---------------------------------------------------------- */

static void obj_errors(void **state)
{
    (void)state;
    const char *sq = "v 0 0 0\nv 1 0 0\nv 1 1 0\n";
    char b[512];
    obj_fails("v 1 abc 2\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 5,
              "expected a number");
    obj_fails("v 1 2\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 6, "needs 3");
    obj_fails("v 1 2 3 4 5 6 7 8\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 17,
              "at most 7");
    obj_fails("v 1 nan 2\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 5,
              "expected a number");
    obj_fails("v 1 1e39 2\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 1,
              "float range");
    obj_fails("v 1 1e400 2\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 5,
              "expected a number");
    snprintf(b, sizeof b, "%sf 1 2 4\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "out of range");
    snprintf(b, sizeof b, "%sf 1 2 -4\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "out of range");
    snprintf(b, sizeof b, "%sf 0 1 2\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 3, "index 0");
    snprintf(b, sizeof b, "%sf 1 2\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 1, "at least 3");
    snprintf(b, sizeof b, "%sf 1 2 3/1\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "texture index");
    snprintf(b, sizeof b, "%sf 1 2 3//\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "normal index");
    snprintf(b, sizeof b, "%sf 1 2 3/\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "after '/'");
    snprintf(b, sizeof b, "%sf 1 2 x3\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "vertex index");
    snprintf(b, sizeof b, "%sf 1 2 99999999999999999999\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 7, "out of range");
    /* the location follows a continuation line */
    snprintf(b, sizeof b, "%sf 1 \\\n  2 9\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 5, 5, "out of range");
    snprintf(b, sizeof b, "%susemtl nothing\nf 1 2 3\n", sq);
    obj_fails(b, NULL, QMC_ERR_PARSE, "t.obj", 4, 8, "undefined material");
    obj_fails("usemtl\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 1, "needs");
    obj_fails("mtllib\n", NULL, QMC_ERR_PARSE, "t.obj", 1, 1, "file name");
    /* errors in the library name the library */
    obj_fails("mtllib m.mtl\n", "newmtl a\nKd 0.5 0.5\n", QMC_ERR_PARSE,
              "m.mtl", 2, 11, "1 or 3");
    obj_fails("mtllib m.mtl\n", "Kd 0.5\n", QMC_ERR_PARSE, "m.mtl", 1, 1,
              "before the first newmtl");
    obj_fails("mtllib m.mtl\n", "newmtl\n", QMC_ERR_PARSE, "m.mtl", 1, 7,
              "needs a name");
    obj_fails("mtllib m.mtl\n", "newmtl a b\n", QMC_ERR_PARSE, "m.mtl", 1, 10,
              "one name");
    obj_fails("mtllib m.mtl\n", "newmtl a\nNs x\n", QMC_ERR_PARSE, "m.mtl", 2,
              4, "expected a number");
    /* a NUL byte */
    static const char nul[] = "v 0 0 0\nv 1\0 0 0\n";
    qmc_scene *s = (qmc_scene *)&s;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_obj_mem(&s, nul, sizeof nul - 1, NULL, 0,
                                           "t.obj", NULL, &e);
    check_error(st, s, &e, QMC_ERR_PARSE, "t.obj", 2, 4, "NUL byte");
    /* strict: unknown statements are errors, else warnings */
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.strict = 1;
    s = (qmc_scene *)&s;
    st = qmc_scene_load_obj_mem(&s, "v 0 0 0\n bogus 1\n", 17, NULL, 0, "t.obj",
                                &o, &e);
    check_error(st, s, &e, QMC_ERR_PARSE, "t.obj", 2, 2, "unknown statement");
    s = obj_ok("v 0 0 0\n bogus 1\n", NULL, NULL);
    assert_int_equal(info_of(s).warning_count, 1);
    assert_int_equal(qmc_scene_warning(s, 0)->line, 2);
    assert_int_equal(qmc_scene_warning(s, 0)->column, 2);
    qmc_scene_destroy(s);
    /* no_includes refuses mtllib */
    o.strict = 0;
    o.no_includes = 1;
    s = (qmc_scene *)&s;
    st = qmc_scene_load_obj_mem(&s, "mtllib a.mtl\n", 13, NULL, 0, "t.obj", &o,
                                &e);
    check_error(st, s, &e, QMC_ERR_PARSE, "t.obj", 1, 8, "disabled");
    /* NULL arguments */
    assert_int_equal(qmc_scene_load_obj(NULL, "x.obj", NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    s = (qmc_scene *)&s;
    assert_int_equal(qmc_scene_load_obj(&s, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_null(s);
    assert_int_equal(
        qmc_scene_load_obj_mem(&s, NULL, 3, NULL, 0, NULL, NULL, NULL),
        QMC_ERR_INVALID_ARG);
    /* an empty file is an empty scene */
    s = obj_ok("", NULL, NULL);
    assert_int_equal(info_of(s).triangle_count, 0);
    qmc_scene_destroy(s);
}

/* Files on disk: the library relative to the OBJ file, a missing one an
 * I/O error at its mtllib word; qmc_scene_load by extension. */
static void obj_files_and_dispatch(void **state)
{
    (void)state;
    char dir[] = "/tmp/qmc_mesh_XXXXXX";
    assert_non_null(mkdtemp(dir));
    const char *mtl = "newmtl w\nKd 0.5\n";
    const char *obj = "mtllib w.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                      "usemtl w\nf 1 2 3\n";
    write_file(dir, "w.mtl", mtl, strlen(mtl));
    write_file(dir, "a.OBJ", obj, strlen(obj));
    const char *bad = "v 0 0 0\nmtllib none.mtl\n";
    write_file(dir, "b.obj", bad, strlen(bad));
    const char *ply = "ply\nformat ascii 1.0\nelement vertex 3\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "element face 1\nproperty list uchar int vertex_indices\n"
                      "end_header\n0 0 0\n2 0 0\n0 2 0\n3 0 1 2\n";
    write_file(dir, "c.ply", ply, strlen(ply));
    write_file(dir, "d.txt", ply, strlen(ply));
    const char *mgf = "m white =\nc\nrd .5\nv a =\np 0 0 0\nv b =\np 3 0 0\n"
                      "v c =\np 0 3 0\nf a b c\n";
    write_file(dir, "e.MGF", mgf, strlen(mgf));
    char p[2300];
    qmc_scene *s = NULL;
    qmc_error_info e;
    snprintf(p, sizeof p, "%s/a.OBJ", dir);
    assert_int_equal(qmc_scene_load(&s, p, NULL, &e), QMC_OK);
    assert_true(material_named(s, "w")->rho_d[0] == 0.5);
    assert_true(fabs(info_of(s).total_area - 0.5) < 1e-12);
    qmc_scene_destroy(s);
    snprintf(p, sizeof p, "%s/c.ply", dir);
    assert_int_equal(qmc_scene_load(&s, p, NULL, &e), QMC_OK);
    assert_true(fabs(info_of(s).total_area - 2.0) < 1e-12);
    qmc_scene_destroy(s);
    snprintf(p, sizeof p, "%s/e.MGF", dir);
    assert_int_equal(qmc_scene_load(&s, p, NULL, &e), QMC_OK);
    assert_true(fabs(info_of(s).total_area - 4.5) < 1e-12);
    assert_true(fabs(qmc_scene_material_get(s, 0)->rho_d[1] - 0.5) < 1e-9);
    qmc_scene_destroy(s);
    snprintf(p, sizeof p, "%s/b.obj", dir);
    s = (qmc_scene *)&s;
    qmc_status st = qmc_scene_load(&s, p, NULL, &e);
    check_error(st, s, &e, QMC_ERR_IO, p, 2, 8, "none.mtl");
    snprintf(p, sizeof p, "%s/d.txt", dir);
    s = (qmc_scene *)&s;
    st = qmc_scene_load(&s, p, NULL, &e);
    check_error(st, s, &e, QMC_ERR_UNSUPPORTED, p, 0, 0, ".mgf, .obj or .ply");
    snprintf(p, sizeof p, "%s/missing.obj", dir);
    s = (qmc_scene *)&s;
    st = qmc_scene_load(&s, p, NULL, &e);
    check_error(st, s, &e, QMC_ERR_IO, p, 0, 0, "cannot be opened");
    remove_file(dir, "w.mtl");
    remove_file(dir, "a.OBJ");
    remove_file(dir, "b.obj");
    remove_file(dir, "c.ply");
    remove_file(dir, "d.txt");
    remove_file(dir, "e.MGF");
    assert_int_equal(rmdir(dir), 0);
}

/* Every allocation failure gives QMC_ERR_OUT_OF_MEMORY and leaks
 * nothing; the rest load the same scene. */
static void allocation_failures(void **state)
{
    (void)state;
    const char *mtl = "newmtl a\nKd 0.5\nnewmtl b\nKe 1\n";
    const char *obj = "mtllib m\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                      "vn 0 0 1\nf 1//1 2//1 3//1 4//1\nusemtl a\nf 1 2 3\n"
                      "usemtl b\nf 1 3 4\n";
    const char *ply = "ply\nformat ascii 1.0\nelement vertex 4\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "element face 2\nproperty list uchar int vertex_indices\n"
                      "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n"
                      "4 0 1 2 3\n";
    for (int fmt = 0; fmt < 2; fmt++) {
        qmc_test_alloc t = {0, 0, 0};
        qmc_allocator hooks = qmc_test_allocator(&t);
        qmc_scene_options o;
        qmc_scene_options_default(&o);
        o.allocator = &hooks;
        qmc_scene *s = NULL;
        qmc_status st =
            fmt ? qmc_scene_load_ply_mem(&s, ply, strlen(ply), "t.ply", &o,
                                         NULL)
                : qmc_scene_load_obj_mem(&s, obj, strlen(obj), mtl, strlen(mtl),
                                         "t.obj", &o, NULL);
        assert_int_equal(st, QMC_OK);
        size_t tris = info_of(s).triangle_count;
        qmc_scene_destroy(s);
        assert_int_equal(t.live, 0);
        long calls = t.calls;
        assert_true(calls > 5);
        for (long n = 1; n <= calls; n++) {
            qmc_test_alloc f = {0, 0, n};
            qmc_allocator fh = qmc_test_allocator(&f);
            o.allocator = &fh;
            s = (qmc_scene *)&s;
            qmc_error_info e;
            st = fmt ? qmc_scene_load_ply_mem(&s, ply, strlen(ply), "t.ply", &o,
                                              &e)
                     : qmc_scene_load_obj_mem(&s, obj, strlen(obj), mtl,
                                              strlen(mtl), "t.obj", &o, &e);
            if (st == QMC_OK) {
                assert_int_equal(info_of(s).triangle_count, tris);
                qmc_scene_destroy(s);
            } else {
                assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
                assert_int_equal(e.status, QMC_ERR_OUT_OF_MEMORY);
                assert_null(s);
            }
            assert_int_equal(f.live, 0);
        }
    }
}

/* ---- PLY ----------------------------------------------------------------- */

/* The unit cube, faces outward: 8 vertices, 6 quads. */
static const float cube_v[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
static const int cube_f[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                 {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};

static void check_cube(const qmc_scene *s)
{
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.element_count, 6);
    assert_int_equal(in.triangle_count, 12);
    assert_int_equal(in.material_count, 1);
    assert_true(fabs(in.total_area - 6.0) < 1e-12);
    assert_int_equal(in.closed, 1);
    assert_true(in.bounds_min[0] == 0 && in.bounds_max[2] == 1);
    assert_true(qmc_scene_material_get(s, 0)->rho_d[0] == 0.8);
}

/* A byte buffer for building binary files. */
typedef struct {
    unsigned char b[4096];
    size_t n;
    int be;
} buf;

static void put_text(buf *B, const char *t)
{
    size_t n = strlen(t);
    assert_true(B->n + n <= sizeof B->b);
    memcpy(B->b + B->n, t, n);
    B->n += n;
}

static void put_bytes(buf *B, const void *p, size_t n)
{
    assert_true(B->n + n <= sizeof B->b);
    const unsigned char *q = p;
    /* the host is little-endian or big-endian; write in the file's order */
    unsigned one = 1;
    int host_le = *(const unsigned char *)&one == 1;
    for (size_t i = 0; i < n; i++)
        B->b[B->n + i] = q[(host_le == !B->be) ? i : n - 1 - i];
    B->n += n;
}

/* The cube in binary, with x as double, y as float, z as short, an
 * ignored uchar colour, faces with a ushort count, uint indices and an
 * ignored float list, and an extra element between. */
static void binary_cube(buf *B, int be, int faces_first)
{
    memset(B, 0, sizeof *B);
    B->be = be;
    put_text(B, "ply\r\nformat ");
    put_text(B, be ? "binary_big_endian" : "binary_little_endian");
    put_text(B, " 1.0\ncomment made by the test\n");
    const char *vh = "element vertex 8\nproperty float64 x\n"
                     "property float y\nproperty int16 z\n"
                     "property uchar red\n";
    const char *fh = "element face 6\nproperty list ushort uint "
                     "vertex_indices\nproperty list uchar float texcoord\n"
                     "property int flags\n";
    put_text(B, faces_first ? fh : vh);
    put_text(B, "element edge 1\nproperty int a\nproperty int b\n");
    put_text(B, faces_first ? vh : fh);
    put_text(B, "end_header\n");
    for (int part = 0; part < 3; part++) {
        int what = part == 1 ? 2 : (part == 0) == !faces_first ? 0 : 1;
        if (what == 0)
            for (int i = 0; i < 8; i++) {
                double x = cube_v[i][0];
                float y = cube_v[i][1];
                int16_t z = (int16_t)cube_v[i][2];
                unsigned char red = 200;
                put_bytes(B, &x, 8);
                put_bytes(B, &y, 4);
                put_bytes(B, &z, 2);
                put_bytes(B, &red, 1);
            }
        else if (what == 1)
            for (int f = 0; f < 6; f++) {
                uint16_t n = 4;
                put_bytes(B, &n, 2);
                for (int k = 0; k < 4; k++) {
                    uint32_t v = (uint32_t)cube_f[f][k];
                    put_bytes(B, &v, 4);
                }
                unsigned char m = 2;
                float uv[2] = {0.25f, 0.5f};
                put_bytes(B, &m, 1);
                put_bytes(B, &uv[0], 4);
                put_bytes(B, &uv[1], 4);
                int32_t flags = -1;
                put_bytes(B, &flags, 4);
            }
        else {
            int32_t ab[2] = {0, 1};
            put_bytes(B, &ab[0], 4);
            put_bytes(B, &ab[1], 4);
        }
    }
}

/* The cube in ASCII PLY (with an ignored colour) into text[2048]; its
 * length. */
static size_t ascii_cube(char *text)
{
    const size_t size = 2048;
    int n = snprintf(text, size,
                     "ply\nformat ascii 1.0\ncomment cube\n"
                     "element vertex 8\nproperty float x\nproperty float y\n"
                     "property float z\nproperty uchar red\n"
                     "element face 6\nproperty list uchar int vertex_index\n"
                     "end_header\n");
    for (int i = 0; i < 8; i++)
        n += snprintf(text + n, size - (size_t)n, "%g %g %g 7\n",
                      cube_v[i][0], cube_v[i][1], cube_v[i][2]);
    for (int f = 0; f < 6; f++)
        n += snprintf(text + n, size - (size_t)n, "4 %d %d %d %d\n",
                      cube_f[f][0], cube_f[f][1], cube_f[f][2], cube_f[f][3]);
    assert_true(n > 0 && (size_t)n < size);
    return (size_t)n;
}

static void ply_cube_every_encoding(void **state)
{
    (void)state;
    char text[2048];
    qmc_scene *ref = ply_ok(text, ascii_cube(text));
    check_cube(ref);
    size_t nv;
    const float *rv = qmc_scene_vertices(ref, &nv);
    for (int be = 0; be < 2; be++)
        for (int ff = 0; ff < 2; ff++) {
            buf B;
            binary_cube(&B, be, ff);
            qmc_scene *s = ply_ok(B.b, B.n);
            check_cube(s);
            size_t nv2;
            const float *v = qmc_scene_vertices(s, &nv2);
            assert_int_equal(nv2, nv);
            assert_memory_equal(v, rv, nv * 3 * sizeof(float));
            qmc_scene_destroy(s);
            /* every truncation is a parse error naming a byte offset */
            for (size_t cut = B.n - 1; cut > B.n - 40; cut--) {
                qmc_scene *t = (qmc_scene *)&t;
                qmc_error_info e;
                assert_int_equal(
                    qmc_scene_load_ply_mem(&t, B.b, cut, "t.ply", NULL, &e),
                    QMC_ERR_PARSE);
                assert_null(t);
                assert_non_null(strstr(e.message, "byte offset"));
            }
        }
    qmc_scene_destroy(ref);
}

/* A right triangle of legs 1 with normals nx, ny, nz = 0 0 1. */
static const char ply_triangle_normals[] =
    "ply\nformat ascii 1.0\nelement vertex 3\n"
    "property float x\nproperty float y\nproperty float z\n"
    "property float nx\nproperty float ny\nproperty float nz\n"
    "element face 1\nproperty list uchar int vertex_indices\n"
    "end_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n"
    "3 0 1 2\n";

/* Normals nx, ny, nz become shading normals. */
static void ply_normals(void **state)
{
    (void)state;
    const char *t = ply_triangle_normals;
    qmc_scene *s = ply_ok(t, strlen(t));
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.has_shading_normals, 1);
    assert_true(fabs(in.total_area - 0.5) < 1e-12);
    size_t nn;
    const float *n = qmc_scene_normals(s, &nn);
    for (size_t k = 0; k < nn; k++)
        assert_true(n[3 * k + 2] == 1.0f);
    qmc_scene_destroy(s);
}

static void ply_errors(void **state)
{
    (void)state;
    const char *head = "ply\nformat ascii 1.0\nelement vertex 3\n"
                       "property float x\nproperty float y\n"
                       "property float z\nelement face 1\n"
                       "property list uchar int vertex_indices\nend_header\n";
    char b[1024];
    ply_text_fails("plx\n", 1, 1, "not a PLY file");
    ply_text_fails("ply\nformat ascii 1.0\n", 3, 1, "no end_header");
    ply_text_fails("ply\nformat text 1.0\nend_header\n", 2, 8,
                   "unknown format");
    ply_text_fails("ply\nelement vertex 1\nend_header\n", 2, 1, "format line");
    ply_text_fails("ply\nformat ascii 1.0\nproperty float x\n", 3, 1,
                   "before the first element");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 1\n"
                   "property real x\n",
                   4, 10, "unknown type");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 1\n"
                   "property list float int x\n",
                   4, 15, "integer type");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex -1\n", 3, 16,
                   "element count");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 1\n"
                   "property float x\nproperty float x\n",
                   5, 16, "declared twice");
    ply_text_fails("ply\nformat ascii 1.0\nmystery\n", 3, 1,
                   "unknown header keyword");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 0\nend_header x\n", 4,
                   12, "after end_header");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n", head);
    ply_text_fails(b, 11, 5, "expected a number");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", head);
    ply_text_fails(b, 13, 7, "past the last vertex");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", head);
    ply_text_fails(b, 13, 5, "negative vertex index");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", head);
    ply_text_fails(b, 13, 1, "out of the range of uchar");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n2 0 1\n", head);
    ply_text_fails(b, 13, 1, "at least 3");
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1\n", head);
    ply_text_fails(b, 14, 1, "ends inside"); /* where the file ends */
    snprintf(b, sizeof b, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 1.5\n", head);
    ply_text_fails(b, 13, 7, "integer");
    ply_text_fails("ply\nformat ascii 1.0\nelement face 0\n"
                   "property list uchar int vertex_indices\nend_header\n",
                   0, 0, "no element 'vertex'");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 1\n"
                   "property float x\nproperty float y\nend_header\n0 0\n",
                   0, 0, "no x, y and z");
    ply_text_fails("ply\nformat ascii 1.0\nelement vertex 0\n"
                   "property float x\nproperty float y\nproperty float z\n"
                   "element face 1\nproperty int a\nend_header\n1\n",
                   0, 0, "vertex_indices");
    /* faces before the vertices are checked once the vertices are read */
    ply_text_fails("ply\nformat ascii 1.0\nelement face 1\n"
                   "property list uchar int vertex_indices\n"
                   "element vertex 3\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n3 0 1 7\n0 0 0\n1 0 0\n"
                   "0 1 0\n",
                   0, 0, "vertex index 7");
    /* binary: NaN and infinite coordinates, a count past the end of a
     * file that claims 2^40 vertices */
    for (int k = 0; k < 3; k++) {
        buf B;
        memset(&B, 0, sizeof B);
        put_text(&B, "ply\nformat binary_little_endian 1.0\nelement vertex ");
        put_text(&B, k == 2 ? "1099511627776" : "1");
        put_text(&B, "\nproperty float x\nproperty float y\n"
                     "property float z\nend_header\n");
        float v[3] = {0, k == 0 ? NAN : INFINITY, 0};
        for (int i = 0; i < 3; i++)
            put_bytes(&B, &v[i], 4);
        qmc_scene *s = (qmc_scene *)&s;
        qmc_error_info e;
        qmc_status st = qmc_scene_load_ply_mem(&s, B.b, B.n, "t.ply", NULL, &e);
        if (k == 2) {
            assert_int_equal(st, QMC_ERR_RANGE);
        } else {
            check_error(st, s, &e, QMC_ERR_PARSE, "t.ply", 0, 0,
                        "not a finite float");
            assert_non_null(strstr(e.message, "byte offset"));
        }
        assert_null(s);
    }
    /* a list count of 2^31 in a short file */
    buf B;
    memset(&B, 0, sizeof B);
    B.be = 1;
    put_text(&B, "ply\nformat binary_big_endian 1.0\nelement vertex 0\n"
                 "property float x\nproperty float y\nproperty float z\n"
                 "element face 1\nproperty list int int vertex_indices\n"
                 "end_header\n");
    int32_t big = 0x7fffffff;
    put_bytes(&B, &big, 4);
    ply_fails(B.b, B.n, 0, 0, "ends inside its list");
}

/* An element of no properties takes no bytes: 2^63 of them are read at
 * once (a loop over them would never end). */
static void ply_empty_elements(void **state)
{
    (void)state;
    const char *t = "ply\nformat binary_little_endian 1.0\n"
                    "element nothing 9223372036854775807\n"
                    "element vertex 0\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n";
    qmc_scene *s = ply_ok(t, strlen(t));
    assert_int_equal(info_of(s).triangle_count, 0);
    qmc_scene_destroy(s);
}

/* ---- options.scale: the file's unit ------------------------------------- */

/* A slanted, off-origin mesh in file units: a triangle and a concave
 * quad, with shading normals on the triangle. */
static const double scale_v[7][3] = {{0.3, -1.7, 2.25}, {4.1, 0.2, 2.0},
                                     {1.0, 3.3, -0.6},  {-2.0, -2.0, 0.0},
                                     {2.0, -2.0, 0.5},  {0.0, -1.0, 0.25},
                                     {-2.0, 2.0, 1.5}};

static void scale_obj_text(char *t, size_t size)
{
    int n = 0;
    for (int i = 0; i < 7; i++)
        n += snprintf(t + n, size - (size_t)n, "v %.17g %.17g %.17g\n",
                      scale_v[i][0], scale_v[i][1], scale_v[i][2]);
    snprintf(t + n, size - (size_t)n,
             "vn 0 0 2\nvn 0 1 1\nvn 1 0 0\n"
             "f 1//1 2//2 3//3\nf 4 5 6 7\n");
}

static qmc_scene *obj_scaled(const char *text, double scale)
{
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.scale = scale;
    return obj_ok(text, NULL, &o);
}

/* Loaded at scale s, every vertex is (float)(file coordinate * s), the
 * bounds are s times those at scale 1, every area s^2 times, and the
 * shading normals and element normals are unchanged. */
static void scale_obj(void **state)
{
    (void)state;
    char t[1024];
    scale_obj_text(t, sizeof t);
    qmc_scene *ref = obj_scaled(t, 1.0);
    qmc_scene_info r = info_of(ref);
    assert_int_equal(r.element_count, 2);
    static const double scales[] = {0.01, 0.001, 0.0254, 0.3048, 3.5, 1e3};
    for (size_t k = 0; k < sizeof scales / sizeof scales[0]; k++) {
        double sc = scales[k];
        qmc_scene *s = obj_scaled(t, sc);
        qmc_scene_info in = info_of(s);
        size_t nv, nr;
        const float *v = qmc_scene_vertices(s, &nv);
        qmc_scene_vertices(ref, &nr);
        assert_int_equal(nv, nr);
        /* the loader keeps the file's vertices in order here (no
         * meshing): each is the file's coordinate times the scale */
        assert_int_equal(nv, 7);
        for (size_t i = 0; i < nv; i++)
            for (int c = 0; c < 3; c++)
                assert_true(v[3 * i + c] == (float)(scale_v[i][c] * sc));
        for (int c = 0; c < 3; c++) {
            assert_true(fabs(in.bounds_min[c] - sc * r.bounds_min[c]) <=
                        1e-6 * sc * fabs(r.bounds_min[c]));
            assert_true(fabs(in.bounds_max[c] - sc * r.bounds_max[c]) <=
                        1e-6 * sc * fabs(r.bounds_max[c]));
        }
        assert_true(fabs(in.total_area - sc * sc * r.total_area) <=
                    1e-6 * sc * sc * r.total_area);
        for (size_t e = 0; e < in.element_count; e++) {
            const qmc_scene_element *a = qmc_scene_element_get(s, e);
            const qmc_scene_element *b = qmc_scene_element_get(ref, e);
            assert_true(fabs(a->area - sc * sc * b->area) <=
                        1e-6 * sc * sc * b->area);
            for (int c = 0; c < 3; c++)
                assert_true(fabs(a->normal[c] - b->normal[c]) < 1e-5);
        }
        size_t nn, rn;
        const float *n = qmc_scene_normals(s, &nn);
        const float *rnm = qmc_scene_normals(ref, &rn);
        assert_int_equal(nn, rn);
        assert_memory_equal(n, rnm, nn * 3 * sizeof(float));
        qmc_scene_destroy(s);
    }
    qmc_scene_destroy(ref);
    /* the file's area of the triangle, by hand: |(b - a) x (c - a)| / 2 */
    double e1[3], e2[3];
    for (int c = 0; c < 3; c++) {
        e1[c] = scale_v[1][c] - scale_v[0][c];
        e2[c] = scale_v[2][c] - scale_v[0][c];
    }
    double cx = e1[1] * e2[2] - e1[2] * e2[1];
    double cy = e1[2] * e2[0] - e1[0] * e2[2];
    double cz = e1[0] * e2[1] - e1[1] * e2[0];
    double tri = 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
    qmc_scene *s = obj_scaled(t, 0.01);
    assert_true(fabs(qmc_scene_element_get(s, 0)->area - 1e-4 * tri) <=
                1e-6 * 1e-4 * tri);
    qmc_scene_destroy(s);
}

/* element_size is in metres of the scaled scene: a 100 x 50 square in
 * centimetres meshes as the 1 x 0.5 m square does; a coordinate that
 * fits a float but not once scaled is an error at its line. */
static void scale_obj_meshing_and_range(void **state)
{
    (void)state;
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.element_size = 0.125;
    qmc_scene *m = obj_ok("v 0 0 0\nv 1 0 0\nv 1 0.5 0\nv 0 0.5 0\n"
                          "f 1 2 3 4\n",
                          NULL, &o);
    o.scale = 0.01;
    qmc_scene *cm = obj_ok("v 0 0 0\nv 100 0 0\nv 100 50 0\nv 0 50 0\n"
                           "f 1 2 3 4\n",
                           NULL, &o);
    qmc_scene_info a = info_of(m), b = info_of(cm);
    assert_int_equal(a.element_count, 32); /* 8 x 4 squares of 0.125 m */
    assert_int_equal(b.element_count, a.element_count);
    assert_int_equal(b.triangle_count, a.triangle_count);
    assert_true(fabs(b.total_area - 0.5) < 1e-6);
    assert_true(b.mesh_max_edge == 0.125);
    qmc_scene_destroy(m);
    qmc_scene_destroy(cm);
    o.element_size = 0;
    o.scale = 1e10;
    qmc_scene *s = (qmc_scene *)&s;
    qmc_error_info e;
    const char *t = "v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n";
    qmc_status st = qmc_scene_load_obj_mem(&s, t, strlen(t), NULL, 0, "t.obj",
                                           &o, &e);
    check_error(st, s, &e, QMC_ERR_PARSE, "t.obj", 2, 1, "float range");
}

/* PLY: the cube of ply_cube_every_encoding at scale s spans [0, s]^3 with
 * area 6 s^2; its nx, ny, nz stay as read. */
static void scale_ply(void **state)
{
    (void)state;
    const char *t = ply_triangle_normals;
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.scale = 0.0254;
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_ply_mem(&s, t, strlen(t), "t.ply", &o, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    qmc_scene_info in = info_of(s);
    assert_true(fabs(in.total_area - 0.5 * 0.0254 * 0.0254) <=
                1e-6 * 0.5 * 0.0254 * 0.0254);
    assert_true(in.bounds_max[0] == (float)0.0254 &&
                in.bounds_max[1] == (float)0.0254);
    size_t nn;
    const float *n = qmc_scene_normals(s, &nn);
    for (size_t k = 0; k < nn; k++)
        assert_true(n[3 * k + 2] == 1.0f);
    qmc_scene_destroy(s);

    char text[2048];
    size_t len = ascii_cube(text);
    static const double scales[] = {0.001, 0.01, 2.0};
    for (size_t k = 0; k < 3; k++) {
        double sc = scales[k];
        o.scale = sc;
        /* the binary cube too (x double, y float, z short) */
        buf B;
        binary_cube(&B, (int)(k & 1), 0);
        for (int which = 0; which < 2; which++) {
            s = NULL;
            st = which ? qmc_scene_load_ply_mem(&s, B.b, B.n, "t.ply", &o, &e)
                       : qmc_scene_load_ply_mem(&s, text, len, "t.ply", &o,
                                                &e);
            report(st, &e);
            assert_int_equal(st, QMC_OK);
            in = info_of(s);
            assert_int_equal(in.element_count, 6);
            assert_int_equal(in.closed, 1);
            assert_true(fabs(in.total_area - 6 * sc * sc) <= 1e-6 * sc * sc);
            for (int c = 0; c < 3; c++) {
                assert_true(in.bounds_min[c] == 0.0f);
                assert_true(in.bounds_max[c] == (float)sc);
            }
            qmc_scene_destroy(s);
        }
    }
}

/* A scale that is not finite and > 0 is QMC_ERR_INVALID_ARG from every
 * entry that takes the options, the loaders' message naming it; the MGF
 * loaders refuse any scale but 1; a caller whose struct ends before
 * `scale` gets 1. */
static void scale_invalid(void **state)
{
    (void)state;
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    const char *ply = "ply\nformat ascii 1.0\nelement vertex 3\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "element face 1\nproperty list uchar int vertex_indices\n"
                      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    const char *mgf = "v a =\np 0 0 0\nv b =\np 1 0 0\nv c =\np 0 1 0\n"
                      "f a b c\n";
    const double bad[] = {0.0, -0.01, -0.0, NAN, INFINITY, -INFINITY};
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    assert_true(o.scale == 1.0);
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        o.scale = bad[k];
        qmc_scene *s = (qmc_scene *)&s;
        qmc_error_info e;
        qmc_status st = qmc_scene_load_obj_mem(&s, obj, strlen(obj), NULL, 0,
                                               "t.obj", &o, &e);
        check_error(st, s, &e, QMC_ERR_INVALID_ARG, "t.obj", 0, 0,
                    "options.scale must be a finite number > 0");
        s = (qmc_scene *)&s;
        st = qmc_scene_load_ply_mem(&s, ply, strlen(ply), "t.ply", &o, &e);
        check_error(st, s, &e, QMC_ERR_INVALID_ARG, "t.ply", 0, 0,
                    "options.scale must be a finite number > 0");
        s = (qmc_scene *)&s;
        st = qmc_scene_load_mgf_mem(&s, mgf, strlen(mgf), "t.mgf", &o, &e);
        check_error(st, s, &e, QMC_ERR_INVALID_ARG, "t.mgf", 0, 0,
                    "options.scale must be a finite number > 0");
        s = (qmc_scene *)&s;
        assert_int_equal(qmc_scene_create(&s, &o), QMC_ERR_INVALID_ARG);
        assert_null(s);
        s = (qmc_scene *)&s;
        assert_int_equal(qmc_scene_make_furnace(&s, 1, 0.5, 0.5, &o),
                         QMC_ERR_INVALID_ARG);
        assert_null(s);
    }
    /* MGF is in metres: any other scale is refused, 1 is fine */
    o.scale = 0.01;
    qmc_scene *s = (qmc_scene *)&s;
    qmc_error_info e;
    qmc_status st =
        qmc_scene_load_mgf_mem(&s, mgf, strlen(mgf), "t.mgf", &o, &e);
    check_error(st, s, &e, QMC_ERR_INVALID_ARG, "t.mgf", 0, 0,
                "applies to OBJ and PLY only");
    /* the programmatic scene and the furnace take metres: scale ignored */
    assert_int_equal(qmc_scene_make_furnace(&s, 1, 0.5, 0.5, &o), QMC_OK);
    assert_true(info_of(s).bounds_max[0] == 1.0f);
    qmc_scene_destroy(s);
    o.scale = 1.0;
    s = NULL;
    st = qmc_scene_load_mgf_mem(&s, mgf, strlen(mgf), "t.mgf", &o, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    qmc_scene_destroy(s);
    /* an options struct of the size before `scale` existed: metres,
     * whatever lies beyond it */
    struct {
        qmc_scene_options o;
        double pad;
    } old;
    qmc_scene_options_default(&old.o);
    old.o.struct_size = offsetof(qmc_scene_options, scale);
    old.o.scale = -5;
    s = NULL;
    st = qmc_scene_load_obj_mem(&s, obj, strlen(obj), NULL, 0, "t.obj",
                                &old.o, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    assert_true(info_of(s).bounds_max[0] == 1.0f);
    qmc_scene_destroy(s);
}

/* The shared conference room (README: 331 179 triangles, 53 627 of them
 * of zero area). */
static void ply_conference(void **state)
{
    (void)state;
    if (!shared_dir_present())
        skip();
    char p[1024];
    snprintf(p, sizeof p, "%s/scenes/meshes/conference.ply", QMC_SHARED_DIR);
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load(&s, p, NULL, &e);
    report(st, &e);
    assert_int_equal(st, QMC_OK);
    qmc_scene_info in = info_of(s);
    assert_int_equal(in.triangle_count, 331179 - 53627);
    assert_int_equal(in.warning_count, 53627);
    assert_int_equal(in.element_count, 331179 - 53627);
    /* README bounds: x [-1020, 1686], y [-2.8, 650] */
    assert_true(fabs(in.bounds_min[0] + 1020) < 1 &&
                fabs(in.bounds_max[0] - 1686) < 1);
    assert_true(fabs(in.bounds_min[1] + 2.8) < 0.1 &&
                fabs(in.bounds_max[1] - 650) < 1);
    qmc_scene_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(obj_unit_square),
        cmocka_unit_test(obj_index_forms),
        cmocka_unit_test(obj_tetrahedron_and_concave),
        cmocka_unit_test(obj_tiny_huge_degenerate),
        cmocka_unit_test(obj_materials),
        cmocka_unit_test(obj_material_warnings),
        cmocka_unit_test(obj_cornell_box),
        cmocka_unit_test(obj_shared_meshes),
        cmocka_unit_test(obj_errors),
        cmocka_unit_test(obj_files_and_dispatch),
        cmocka_unit_test(allocation_failures),
        cmocka_unit_test(ply_cube_every_encoding),
        cmocka_unit_test(ply_normals),
        cmocka_unit_test(ply_errors),
        cmocka_unit_test(ply_empty_elements),
        cmocka_unit_test(ply_conference),
        cmocka_unit_test(scale_obj),
        cmocka_unit_test(scale_obj_meshing_and_range),
        cmocka_unit_test(scale_ply),
        cmocka_unit_test(scale_invalid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
