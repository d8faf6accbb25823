/*
 * Tests of the images: the path tracer (QMC_GI_METHOD_PATH) against the
 * analytic furnaces and against the solver, and the progressive driver
 * (qmc_gi_render_progressive): its error estimate against the exact
 * answer, its stops (target, time, passes), its determinism, its errors;
 * and the same in parts over solvers (qmc_gi_passes_*).
 *
 * A closed box whose walls emit L0 and reflect an albedo rho that does
 * not depend on the direction (Lambertian, a mirror, a thin pane that
 * lets tau_s straight through) has L = L0 / (1 - rho - tau) everywhere.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qmc_test.h"
#include "qmcgi/gi.h"
#include "qmcgi/scene.h"

static qmc_camera camera_at(double x, double y, double z, double vh)
{
    qmc_camera cam;
    qmc_camera_default(&cam);
    cam.vp[0] = x;
    cam.vp[1] = y;
    cam.vp[2] = z;
    cam.vh = vh;
    cam.vv = 0;
    return cam;
}

/* The six inward faces of [0,1]^3 in material mw, and, when mp is not
 * UINT32_MAX, a two-sided pane across the box at z = 0.6 in material mp. */
static qmc_scene *box_of(const qmc_material *wall, const qmc_material *pane)
{
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    uint32_t mw, mp;
    assert_int_equal(qmc_scene_add_material(s, wall, &mw), QMC_OK);
    static const float faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1},
        {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0}, {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1},
        {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1}, {1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0},
    };
    for (int f = 0; f < 6; f++)
        assert_int_equal(qmc_scene_add_polygon(s, mw, faces[f], NULL, 4,
                                               NULL, 0),
                         QMC_OK);
    if (pane) {
        static const float across[12] = {0, 0, 0.6f, 1, 0, 0.6f,
                                         1, 1, 0.6f, 0, 1, 0.6f};
        assert_int_equal(qmc_scene_add_material(s, pane, &mp), QMC_OK);
        assert_int_equal(qmc_scene_add_polygon(s, mp, across, NULL, 4, NULL, 0),
                         QMC_OK);
    }
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    return s;
}

static double luminance(const float *rgb)
{
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}

typedef struct image_error {
    double mean;     /* mean luminance                                 */
    double rmse;     /* relative RMSE of the luminance against `exact`  */
} image_error;

static image_error against(const float *img, size_t pixels, double exact)
{
    image_error e = {0, 0};
    for (size_t i = 0; i < pixels; i++) {
        double y = luminance(img + 3 * i);
        assert_true(isfinite(y) && y >= 0);
        e.mean += y;
        e.rmse += (y - exact) * (y - exact);
    }
    e.mean /= (double)pixels;
    e.rmse = sqrt(e.rmse / (double)pixels) / exact;
    return e;
}

/* A furnace rendered by the path tracer in passes to a target error of
 * 1 %: the image's mean is exact to `tol`, and the estimated RMSE agrees
 * with the measured one (the exact image is known) within 25 %. */
static void path_furnace(const qmc_material *wall, const qmc_material *pane,
                         double exact, const char *what, double tol)
{
    qmc_scene *s = box_of(wall, pane);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.method = QMC_GI_METHOD_PATH;
    o.threads = 2;
    o.target_error = 0.01;
    o.max_passes = 2000;
    o.seed = 7;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    enum { W = 24, H = 24 };
    static float img[W * H * 3], err[W * H * 3];
    qmc_camera cam = camera_at(0.5, 0.05, 0.3, 100);
    qmc_gi_image_report r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    assert_int_equal(qmc_gi_render_progressive(g, &cam, W, H, img, err, &r),
                     QMC_OK);
    image_error e = against(img, W * H, exact);
    printf("path tracer, %s furnace: mean %.5f (exact %.5f), %u passes, "
           "RMSE %.4f measured, %.4f estimated\n",
           what, e.mean, exact, r.passes, e.rmse, r.estimated_rmse);
    assert_int_equal(r.stop, QMC_GI_STOP_TARGET);
    assert_true(r.estimated_rmse <= o.target_error);
    assert_true(fabs(e.mean - exact) < tol * exact);
    assert_true(e.rmse > 0.75 * r.estimated_rmse &&
                e.rmse < 1.25 * r.estimated_rmse);
    for (size_t i = 0; i < W * H * 3; i++)
        assert_true(isfinite(err[i]) && err[i] >= 0);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

static void path_tracer_furnaces(void **state)
{
    (void)state;
    qmc_material wall, pane;
    qmc_material_default(&wall);
    for (int c = 0; c < 3; c++) {
        wall.emission[c] = 0.5;
        wall.rho_d[c] = 0.5;
    }
    path_furnace(&wall, NULL, 1.0, "diffuse", 1e-3);
    /* half of the albedo a mirror (alpha 0: a delta lobe) */
    for (int c = 0; c < 3; c++) {
        wall.rho_d[c] = 0.25;
        wall.rho_s[c] = 0.25;
    }
    wall.alpha = 0;
    path_furnace(&wall, NULL, 1.0, "mirror", 1e-3);
    /* a two-sided pane across the box that emits 1/2, reflects 1/4
     * diffusely and lets 1/8 straight and 1/8 diffusely through: with 1
     * around it, it leaves 1 too, so the image is 1 everywhere */
    qmc_material_default(&wall);
    qmc_material_default(&pane);
    for (int c = 0; c < 3; c++) {
        wall.emission[c] = 0.5;
        wall.rho_d[c] = 0.5;
        pane.emission[c] = 0.5;
        pane.rho_d[c] = 0.25;
        pane.tau_s[c] = 0.125;
        pane.tau_d[c] = 0.125;
    }
    pane.sides = 2;
    path_furnace(&wall, &pane, 1.0, "pane", 1e-3);
}

/* The Cornell box of examples/scenes, its camera, and the original face
 * every pixel sees whole (centre and four corners on the same face; -1
 * for the pixels on an edge, whose means mix two surfaces). */
enum { CW = 64, CH = 64 };
static const char cbox_path[] = QMC_SOURCE_DIR "/examples/scenes/cbox.mgf";

static qmc_camera cbox_camera(void)
{
    qmc_camera cam;
    qmc_camera_default(&cam);
    double vp[3] = {0.278, 0.273, -0.8}, vd[3] = {0, 0, 1}, vu[3] = {0, 1, 0};
    memcpy(cam.vp, vp, sizeof vp);
    memcpy(cam.vd, vd, sizeof vd);
    memcpy(cam.vu, vu, sizeof vu);
    cam.vh = 39.3;
    cam.vv = 0;
    return cam;
}

static int face_seen(const qmc_gi *g, const qmc_camera *cam, double px,
                     double py)
{
    uint32_t k;
    assert_int_equal(qmc_gi_pick(g, cam, CW, CH, px, py, &k, NULL), QMC_OK);
    return k == UINT32_MAX
               ? -1
               : (int)qmc_scene_element_get(qmc_gi_scene(g), k)->face;
}

static void cbox_faces(const qmc_gi *g, int *face)
{
    qmc_camera cam = cbox_camera();
    for (int y = 0; y < CH; y++)
        for (int x = 0; x < CW; x++) {
            int f = face_seen(g, &cam, x + 0.5, y + 0.5);
            static const double corner[4][2] = {
                {0.02, 0.02}, {0.98, 0.02}, {0.02, 0.98}, {0.98, 0.98}};
            for (int c = 0; c < 4; c++)
                if (face_seen(g, &cam, x + corner[c][0], y + corner[c][1]) != f)
                    f = -1;
            face[y * CW + x] = f;
        }
}

/* Mean luminance per face over the pixels that see it whole. */
static void face_means(const float *img, const int *face, int nfaces,
                       double *mean, int *count)
{
    for (int f = 0; f < nfaces; f++) {
        mean[f] = 0;
        count[f] = 0;
    }
    for (int i = 0; i < CW * CH; i++)
        if (face[i] >= 0 && face[i] < nfaces) {
            mean[face[i]] += luminance(img + 3 * i);
            count[face[i]]++;
        }
    for (int f = 0; f < nfaces; f++)
        if (count[f])
            mean[f] /= count[f];
}

/* The path tracer and the solver (elements of 1.5 cm, 2 million paths)
 * agree on the mean of every surface of the Cornell box that the camera
 * sees over 40 pixels or more, to 1 % (0.5 % when this was written: the
 * elements' bias; with 3 cm elements the tall block's front is 1 % low). */
static void path_and_solver_agree_on_the_cornell_box(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
    int nfaces = (int)info.face_count;
    int *face = malloc(CW * CH * sizeof *face);
    qmc_camera cam = cbox_camera();
    static float path[CW * CH * 3], solver[CW * CH * 3];

    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.method = QMC_GI_METHOD_PATH;
    o.threads = 2;
    o.target_error = 0.01;
    o.surface_fraction = 0; /* the image's target alone, as written */
    o.max_passes = 4000;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    cbox_faces(g, face);
    qmc_gi_image_report r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    assert_int_equal(qmc_gi_render_progressive(g, &cam, CW, CH, path, NULL, &r),
                     QMC_OK);
    assert_int_equal(r.stop, QMC_GI_STOP_TARGET);
    qmc_gi_destroy(g);

    qmc_gi_options_default(&o);
    o.threads = 2;
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = 0.015;
    o.mesh = &mo;
    o.eps = 0;
    o.max_paths = 2000000;
    o.samples_per_pixel = 64;
    o.direct_samples = 4;
    /* without the discontinuity buffer: at 64 x 64 its 3 x 3 window
     * spans much of a wall seen at a grazing angle, and its mean of the
     * neighbours' indirect light there is 2.3 % low on the ceiling
     * (docs/accuracy.md) */
    o.buffer_size = 1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    assert_int_equal(qmc_gi_render(g, &cam, CW, CH, solver), QMC_OK);
    qmc_gi_destroy(g);

    double *mp = malloc(nfaces * sizeof *mp), *ms = malloc(nfaces * sizeof *ms);
    int *np = malloc(nfaces * sizeof *np), *ns = malloc(nfaces * sizeof *ns);
    face_means(path, face, nfaces, mp, np);
    face_means(solver, face, nfaces, ms, ns);
    int compared = 0;
    double worst = 0;
    for (int f = 0; f < nfaces; f++) {
        if (np[f] < 40)
            continue;
        double dev = ms[f] / mp[f] - 1;
        printf("face %2d: %4d pixels, path %.1f, solver %.1f (%+.2f %%)\n", f,
               np[f], mp[f], ms[f], 100 * dev);
        worst = fmax(worst, fabs(dev));
        compared++;
    }
    assert_true(worst < 0.01);
    assert_true(compared >= 6);
    free(mp);
    free(ms);
    free(np);
    free(ns);
    free(face);
    qmc_scene_destroy(s);
}

/* The stops of qmc_gi_render_progressive: a target (reached, with at
 * least min_passes passes), a pass count, a time budget (held to 10 %). */
static void progressive_stops(void **state)
{
    (void)state;
    qmc_material wall;
    qmc_material_default(&wall);
    for (int c = 0; c < 3; c++) {
        wall.emission[c] = 0.5;
        wall.rho_d[c] = 0.5;
    }
    qmc_scene *s = box_of(&wall, NULL);
    qmc_camera cam = camera_at(0.5, 0.05, 0.3, 100);
    enum { W = 16, H = 16 };
    static float img[W * H * 3];
    for (int method = 0; method < 2; method++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.method = method ? QMC_GI_METHOD_PATH : QMC_GI_METHOD_SOLVER;
        o.threads = 2;
        o.max_paths = 20000;
        o.eps = 0;
        o.target_error = 0.05;
        qmc_gi *g;
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        qmc_gi_image_report r;
        memset(&r, 0, sizeof r);
        r.struct_size = sizeof r;
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, W, H, img, NULL, &r), QMC_OK);
        printf("%s: target 0.05 reached after %u passes: %.4f, %.2f s\n",
               method ? "path" : "solver", r.passes, r.estimated_rmse,
               r.seconds);
        assert_int_equal(r.stop, QMC_GI_STOP_TARGET);
        assert_true(r.estimated_rmse <= 0.05 && r.passes >= o.min_passes);
        assert_true(r.seconds > 0 && r.mean_luminance > 0.9);
        /* the path tracer has no bias to estimate; the solver with the
         * box's own elements cannot estimate its own */
        assert_true(method ? r.estimated_bias == 0 : isnan(r.estimated_bias));
        assert_true(method || r.paths == (uint64_t)r.passes * o.max_paths);
        /* the report again, as the progress callback reads it */
        qmc_gi_image_report again;
        memset(&again, 0, sizeof again);
        again.struct_size = sizeof again;
        assert_int_equal(qmc_gi_image_report_get(g, &again), QMC_OK);
        assert_int_equal(again.passes, r.passes);
        qmc_gi_destroy(g);

        /* a pass count: 3 passes, whatever the target */
        o.target_error = 1e-9;
        o.max_passes = 3;
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, W, H, img, NULL, &r), QMC_OK);
        assert_int_equal(r.stop, QMC_GI_STOP_PASSES);
        assert_int_equal(r.passes, 3);
        qmc_gi_destroy(g);

        /* a time budget of 2 s: the passes are short, so it ends within
         * 10 % of it, having run many */
        o.max_passes = 65536;
        o.time_budget = 2.0;
        o.max_paths = 2000; /* short passes, also under the sanitizers */
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, W, H, img, NULL, &r), QMC_OK);
        printf("%s: 2 s budget: %.3f s, %u passes\n", method ? "path" : "solver",
               r.seconds, r.passes);
        assert_int_equal(r.stop, QMC_GI_STOP_TIME);
        assert_true(r.seconds >= 1.8 && r.seconds <= 2.2);
        assert_true(r.passes > 10);
        qmc_gi_destroy(g);
    }
    qmc_scene_destroy(s);
}

/* At a fixed number of passes, the image and its errors are the same bit
 * for bit on 1 and 2 threads, for both methods, and differ for another
 * seed. */
static void progressive_is_deterministic(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    qmc_camera cam = cbox_camera();
    enum { W = 24, H = 20, N = W * H * 3 };
    static float img[3][N], e[3][N];
    for (int method = 0; method < 2; method++) {
        for (int run = 0; run < 3; run++) {
            qmc_gi_options o;
            qmc_gi_options_default(&o);
            o.method = method ? QMC_GI_METHOD_PATH : QMC_GI_METHOD_SOLVER;
            o.threads = run == 1 ? 2 : 1;
            o.seed = run == 2 ? 5 : 0;
            o.max_paths = 20000;
            o.target_error = 0;
            o.max_passes = 4;
            qmc_scene_mesh_options mo; /* with the bias estimate */
            qmc_scene_mesh_options_default(&mo);
            mo.max_edge = 0.1;
            o.mesh = method ? NULL : &mo;
            qmc_gi *g;
            assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
            assert_int_equal(qmc_gi_render_progressive(g, &cam, W, H, img[run],
                                                       e[run], NULL),
                             QMC_OK);
            qmc_gi_destroy(g);
        }
        assert_memory_equal(img[0], img[1], sizeof img[0]);
        assert_memory_equal(e[0], e[1], sizeof e[0]);
        assert_memory_not_equal(img[0], img[2], sizeof img[0]);
    }
    qmc_scene_destroy(s);
}

/* The SCR rays grow where the indirect term varies: with
 * max_indirect_rays the last of 6 passes casts more of them than without
 * (the same seed, pass for pass), at most max / indirect_rays times as
 * many, and the image's mean stays where it was (both are unbiased). */
static void scr_rays_grow(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    qmc_camera cam = cbox_camera();
    enum { W = 24, H = 24, N = W * H };
    static float img[2][N * 3];
    uint64_t rays[2];
    for (int grow = 0; grow < 2; grow++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.threads = 2;
        o.max_paths = 20000;
        o.eps = 0;
        o.target_error = 0;
        o.max_passes = 6;
        o.max_indirect_rays = grow ? 16 * o.indirect_rays : o.indirect_rays;
        qmc_gi *g;
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, W, H, img[grow], NULL, NULL),
            QMC_OK);
        qmc_gi_render_stats rs;
        memset(&rs, 0, sizeof rs);
        rs.struct_size = sizeof rs;
        assert_int_equal(qmc_gi_render_stats_get(g, &rs), QMC_OK);
        rays[grow] = rs.indirect_rays;
        qmc_gi_destroy(g);
    }
    double mean[2] = {0, 0};
    for (int grow = 0; grow < 2; grow++)
        for (int i = 0; i < N; i++)
            mean[grow] += luminance(img[grow] + 3 * i) / N;
    printf("SCR rays of the last pass: %llu without growth, %llu with; "
           "mean %.4g and %.4g\n",
           (unsigned long long)rays[0], (unsigned long long)rays[1], mean[0],
           mean[1]);
    assert_true(rays[1] > rays[0] && rays[1] <= 16 * rays[0]);
    assert_true(fabs(mean[1] / mean[0] - 1) < 0.05);
    qmc_scene_destroy(s);
}

/* A progressive solver render of the Cornell box at 32 x 32 with
 * elements of at most `edge` metres (0: the scene's own, one a face). */
static void cbox_by_passes(const qmc_scene *s, double edge, unsigned passes,
                           uint64_t seed, float *img, qmc_gi_image_report *r)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = edge;
    o.mesh = edge > 0 ? &mo : NULL;
    o.threads = 2;
    o.seed = seed;
    o.eps = 0;
    o.max_paths = 40000;
    o.samples_per_pixel = 8;
    o.direct_samples = 2;
    o.target_error = 0;
    o.max_passes = passes;
    qmc_camera cam = cbox_camera();
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    memset(r, 0, sizeof *r);
    r->struct_size = sizeof *r;
    assert_int_equal(qmc_gi_render_progressive(g, &cam, 32, 32, img, NULL, r),
                     QMC_OK);
    qmc_gi_destroy(g);
}

/* The original face at the centre of every pixel of a w x h image, as
 * the surfaces' estimate finds it (-1: none). */
static void centre_faces(const qmc_gi *g, const qmc_camera *cam, uint32_t w,
                         uint32_t h, int *face)
{
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            uint32_t k;
            assert_int_equal(
                qmc_gi_pick(g, cam, w, h, x + 0.5, y + 0.5, &k, NULL), QMC_OK);
            face[y * w + x] =
                k == UINT32_MAX
                    ? -1
                    : (int)qmc_scene_element_get(qmc_gi_scene(g), k)->face;
        }
}

/* The surfaces' estimate (estimated_surface_error) against the spread of
 * independent renders: ten seeds of the Cornell box at 32 x 32, 4 passes
 * each. For the face the estimate names in most of them, the standard
 * deviation of its mean over the seeds, relative as the estimate is (to
 * the face's mean or a tenth of the image's, the larger), is within a
 * factor of two of the root mean square of the estimates (ten seeds
 * give the deviation to about 25 %). */
static void surface_error_is_the_spread_of_the_face_means(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    enum { SEEDS = 10, N = 32 * 32 };
    static float img[SEEDS][N * 3];
    qmc_gi_image_report r[SEEDS];
    for (int k = 0; k < SEEDS; k++)
        cbox_by_passes(s, 0.05, 4, 100 + (uint64_t)k, img[k], &r[k]);
    /* the face named most often */
    uint32_t face = r[0].surface_face;
    int most = 0;
    for (int a = 0; a < SEEDS; a++) {
        int n = 0;
        for (int b = 0; b < SEEDS; b++)
            n += r[b].surface_face == r[a].surface_face;
        if (n > most) {
            most = n;
            face = r[a].surface_face;
        }
    }
    assert_true(most >= 4 && face != UINT32_MAX);
    /* the face map of the view, from a solver on the same mesh */
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = 0.05;
    o.mesh = &mo;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    static int map[N];
    qmc_camera cam = cbox_camera();
    centre_faces(g, &cam, 32, 32, map);
    qmc_gi_destroy(g);
    double m[SEEDS], mean = 0, image = 0, est2 = 0;
    for (int k = 0; k < SEEDS; k++) {
        double sum = 0;
        int count = 0;
        for (int i = 0; i < N; i++) {
            if (map[i] == (int)face) {
                sum += luminance(img[k] + 3 * i);
                count++;
            }
            image += luminance(img[k] + 3 * i) / N / SEEDS;
        }
        assert_true(count >= 16);
        m[k] = sum / count;
        mean += m[k] / SEEDS;
        assert_true(r[k].surfaces >= 6 && r[k].passes == 4);
        assert_true(r[k].estimated_surface_error > 0 &&
                    isfinite(r[k].estimated_surface_error));
        if (r[k].surface_face == face)
            est2 += r[k].estimated_surface_error *
                    r[k].estimated_surface_error / most;
    }
    double var = 0;
    for (int k = 0; k < SEEDS; k++)
        var += (m[k] - mean) * (m[k] - mean) / (SEEDS - 1);
    double scale = fmax(mean, 0.1 * image);
    double spread = sqrt(var) / scale, estimate = sqrt(est2);
    printf("face %u: spread of its mean over %d seeds %.4f, estimate %.4f "
           "(named by %d)\n", face, SEEDS, spread, estimate, most);
    assert_true(estimate > 0.5 * spread && estimate < 2.0 * spread);
    qmc_scene_destroy(s);
}

/* A target holds the surfaces too: at 3 % on the Cornell box at 128 x 128
 * the image's estimate is reached while a face's is not (surface test
 * off), and with it on the render goes on until every surface is within
 * a quarter of the target, spending more paths a pass: its error is
 * mostly the particle pass's, shared by the face's pixels. */
static void a_target_holds_the_surfaces(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    enum { W = 128, H = 128 };
    static float img[W * H * 3];
    qmc_gi_image_report r[2];
    for (int on = 0; on < 2; on++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        qmc_scene_mesh_options mo;
        qmc_scene_mesh_options_default(&mo);
        mo.max_edge = 0.03;
        o.mesh = &mo;
        o.threads = 2;
        o.seed = 4;
        o.target_error = 0.03;
        if (!on)
            o.surface_fraction = 0;
        qmc_camera cam = cbox_camera();
        qmc_gi *g;
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        memset(&r[on], 0, sizeof r[on]);
        r[on].struct_size = sizeof r[on];
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, W, H, img, NULL, &r[on]), QMC_OK);
        qmc_gi_destroy(g);
        printf("surface test %s: %u passes, %llu paths, image %.4f, "
               "surface %.4f (face %u of %u)\n", on ? "on" : "off",
               r[on].passes, (unsigned long long)r[on].paths,
               r[on].estimated_rmse, r[on].estimated_surface_error,
               r[on].surface_face, r[on].surfaces);
        assert_int_equal(r[on].stop, QMC_GI_STOP_TARGET);
        assert_true(r[on].estimated_rmse <= o.target_error);
        assert_true(r[on].surfaces >= 6);
    }
    assert_true(r[0].estimated_surface_error > 0.25 * 0.03);
    assert_true(r[1].estimated_surface_error <= 0.25 * 0.03);
    assert_true(r[1].passes >= r[0].passes);
    assert_true((double)r[1].paths / r[1].passes >
                1.5 * (double)r[0].paths / r[0].passes);
    qmc_scene_destroy(s);
}

/* The estimate of the element bias (bias.c). Against the same render
 * with elements eight times finer (seeded apart, so that the two noises
 * are independent), the difference of the images bounds the coarse one's
 * bias from above (it holds the noise too), and the estimate must stay
 * under twice that; and the finer render's must be smaller by half at
 * least (eight times smaller at first order in the element size, but in
 * 8 noisy passes the part of the probes' noise that is left over counts
 * at 5 cm, about 1 % of the 3 % noise). (How close the
 * estimate comes to the measured bias, at full size and against
 * path-traced references: docs/accuracy.md, "Images".) The parts add up,
 * and with one element a face there is nothing coarser to estimate from. */
static void element_bias_is_estimated(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info err;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &err), QMC_OK);
    enum { N = 32 * 32 };
    static float coarse[N * 3], fine[N * 3];
    qmc_gi_image_report rc, rf;
    cbox_by_passes(s, 0.4, 8, 1, coarse, &rc);
    cbox_by_passes(s, 0.05, 8, 2, fine, &rf);
    double d2 = 0, mean = 0;
    for (int i = 0; i < N; i++) {
        double d = luminance(coarse + 3 * i) - luminance(fine + 3 * i);
        d2 += d * d;
        mean += luminance(fine + 3 * i);
    }
    mean /= N;
    double difference = sqrt(d2 / N) / mean;
    printf("40 cm elements: estimated bias %.4f, noise %.4f; 5 cm: %.4f, "
           "%.4f; the images differ by %.4f\n",
           rc.estimated_bias, rc.estimated_noise, rf.estimated_bias,
           rf.estimated_noise, difference);
    assert_true(rc.estimated_bias > 0 && rc.estimated_bias < 2 * difference);
    assert_true(rf.estimated_bias >= 0 &&
                rf.estimated_bias < rc.estimated_bias / 2);
    double total = sqrt(rc.estimated_noise * rc.estimated_noise +
                        rc.estimated_bias * rc.estimated_bias);
    assert_true(fabs(rc.estimated_rmse - total) <= 1e-12 * total);

    /* a target below the bias: the passes stop once more of them could
     * not reach it (the noise under a third of the bias) */
    {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        qmc_scene_mesh_options mo;
        qmc_scene_mesh_options_default(&mo);
        mo.max_edge = 0.4;
        o.mesh = &mo;
        o.threads = 2;
        o.eps = 0;
        o.max_paths = 20000;
        o.samples_per_pixel = 16;
        o.target_error = 0.001;
        o.max_passes = 400;
        qmc_camera cam = cbox_camera(); /* the back wall's middle alone */
        cam.vh = 8;
        qmc_gi *g;
        assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
        static float img[8 * 8 * 3];
        qmc_gi_image_report r;
        memset(&r, 0, sizeof r);
        r.struct_size = sizeof r;
        assert_int_equal(
            qmc_gi_render_progressive(g, &cam, 8, 8, img, NULL, &r), QMC_OK);
        printf("target 0.001 under a bias of %.4f: stopped after %u passes, "
               "noise %.4f\n",
               r.estimated_bias, r.passes, r.estimated_noise);
        assert_int_equal(r.stop, QMC_GI_STOP_BIAS);
        assert_true(r.estimated_noise < r.estimated_bias / 3 &&
                    r.estimated_bias > o.target_error);
        qmc_gi_destroy(g);
    }

    /* one element a face: nothing coarser, no estimate */
    cbox_by_passes(s, 0, 3, 1, coarse, &rc);
    assert_true(isnan(rc.estimated_bias));
    assert_true(rc.estimated_rmse == rc.estimated_noise);
    qmc_scene_destroy(s);
}

static int count_passes(void *user, int phase, uint64_t done, uint64_t total)
{
    (void)total;
    unsigned *calls = user;
    if (phase == 2) {
        calls[0]++;
        calls[1] = (unsigned)done;
    }
    return phase == 2 && done == 3; /* cancel after the third pass */
}

/* Bad options and arguments give clear errors; the image of the passes
 * so far is there inside the callback and not outside; cancelling keeps
 * the mean of the passes done. */
static void progressive_errors(void **state)
{
    (void)state;
    qmc_material wall;
    qmc_material_default(&wall);
    for (int c = 0; c < 3; c++) {
        wall.emission[c] = 0.5;
        wall.rho_d[c] = 0.5;
    }
    qmc_scene *s = box_of(&wall, NULL);
    qmc_gi_options o;
    qmc_gi *g = NULL;
    qmc_gi_options_default(&o);
    o.method = (qmc_gi_method)7;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.target_error = NAN;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.time_budget = -1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.max_passes = 0;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.min_passes = 1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.adaptive_samples = 2;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.max_indirect_rays = (1u << 20) + 1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    assert_null(g);

    unsigned calls[2] = {0, 0};
    qmc_gi_options_default(&o);
    o.method = QMC_GI_METHOD_PATH;
    o.progress = count_passes;
    o.progress_user = calls;
    o.threads = 1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    enum { W = 8, H = 8 };
    static float img[W * H * 3];
    qmc_camera cam = camera_at(0.5, 0.05, 0.3, 100);
    assert_int_equal(qmc_gi_render_progressive(NULL, &cam, W, H, img, NULL,
                                               NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_render_progressive(g, NULL, W, H, img, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_render_progressive(g, &cam, 0, H, img, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_render_progressive(g, &cam, 1u << 15, 1u << 15,
                                               img, NULL, NULL),
                     QMC_ERR_RANGE);
    qmc_camera bad = cam;
    bad.vh = 0;
    assert_int_equal(qmc_gi_render_progressive(g, &bad, W, H, img, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_image_current(g, img, NULL, W * H * 3),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_gi_image_report_get(g, NULL), QMC_ERR_INVALID_ARG);
    /* picking: the centre sees a wall from inside (front side); bad
     * arguments are refused */
    uint32_t k = 0;
    int front = 0;
    assert_int_equal(qmc_gi_pick(g, &cam, W, H, W / 2.0, H / 2.0, &k, &front),
                     QMC_OK);
    assert_true(k < 6 && front == 1);
    assert_int_equal(qmc_gi_pick(NULL, &cam, W, H, 0, 0, &k, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_pick(g, &cam, W, H, NAN, 0, &k, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_pick(g, &bad, W, H, 0, 0, &k, NULL),
                     QMC_ERR_INVALID_ARG);
    qmc_gi_image_report r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    for (size_t i = 0; i < W * H * 3; i++)
        img[i] = -1;
    assert_int_equal(qmc_gi_render_progressive(g, &cam, W, H, img, NULL, &r),
                     QMC_ERR_STATE);
    assert_int_equal(calls[0], 3);
    assert_int_equal(r.passes, 3);
    image_error e = against(img, W * H, 1.0); /* the mean of 3 passes */
    assert_true(fabs(e.mean - 1) < 0.2);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* The render by passes in parts (qmc_gi_passes_*), as a driver over
 * processes runs it: two solvers (1 and 2 threads) each render some
 * bands of every pass, the bands are exchanged so that both hold the
 * whole pass, and both add it. Both must then stop after the same pass,
 * with the image, the errors and the estimate of qmc_gi_render_progressive
 * on a third solver. Solver (elements with a bound: the bias probe; SCR
 * rays that grow: the indirect term) and path tracer. Exchanging the
 * image alone, without the data the next passes are made from, must
 * give another image (the test can see it). */
enum { PW = 16, PH = 12, PN = PW * PH * 3 };

static qmc_gi *passes_solver(const qmc_scene *s, int path, unsigned threads)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.method = path ? QMC_GI_METHOD_PATH : QMC_GI_METHOD_SOLVER;
    o.threads = threads;
    o.max_paths = 5000;
    o.eps = 0;
    o.target_error = 0;
    o.max_passes = 3; /* the third adds the samples the first two ask for */
    qmc_scene_mesh_options mo;
    qmc_scene_mesh_options_default(&mo);
    mo.max_edge = 0.1;
    o.mesh = path ? NULL : &mo;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    return g;
}

/* Passes on two solvers until they stop; side 0 sends only the image
 * of each row (its first 3 PW floats). Rank 0's outputs. */
static void passes_on_two(const qmc_scene *s, int path, int side,
                          float *img, float *err, qmc_gi_image_report *r)
{
    qmc_camera cam = cbox_camera();
    qmc_gi *g[2] = {passes_solver(s, path, 1), passes_solver(s, path, 2)};
    size_t rf[2];
    for (int k = 0; k < 2; k++)
        assert_int_equal(qmc_gi_passes_begin(g[k], &cam, PW, PH, &rf[k]),
                         QMC_OK);
    assert_true(rf[0] == rf[1] && rf[0] >= 3 * PW && rf[0] <= 6 * PW);
    if (!path)
        assert_true(rf[0] > 3 * PW); /* the probe and the indirect term */
    float *buf[2];
    for (int k = 0; k < 2; k++)
        assert_non_null(buf[k] = malloc(PH * rf[0] * sizeof *buf[k]));
    /* rows 5..8 on solver 1, the others on solver 0 */
    const uint32_t band[3][3] = {{0, 5, 0}, {5, 4, 1}, {9, PH - 9, 0}};
    unsigned stop[2] = {0, 0};
    while (!stop[0]) {
        for (int k = 0; k < 2; k++) {
            assert_int_equal(qmc_gi_passes_next(g[k]), QMC_OK);
            if (!path)
                assert_int_equal(qmc_gi_simulate(g[k], NULL), QMC_OK);
        }
        for (int b = 0; b < 3; b++) {
            uint32_t y0 = band[b][0], n = band[b][1], by = band[b][2];
            float *mine = buf[by] + y0 * rf[0], *theirs = buf[!by] + y0 * rf[0];
            assert_int_equal(qmc_gi_passes_render_rows(g[by], y0, n, mine),
                             QMC_OK);
            for (uint32_t y = 0; y < n; y++) {
                size_t keep = side ? rf[0] : 3 * PW;
                memcpy(theirs + y * rf[0], mine + y * rf[0],
                       keep * sizeof *mine);
                memset(theirs + y * rf[0] + keep, 0,
                       (rf[0] - keep) * sizeof *mine);
            }
        }
        for (int k = 0; k < 2; k++)
            assert_int_equal(
                qmc_gi_passes_add(g[k], buf[k], PH * rf[0], &stop[k]),
                QMC_OK);
        assert_int_equal(stop[0], stop[1]);
    }
    memset(r, 0, sizeof *r);
    r->struct_size = sizeof *r;
    assert_int_equal(qmc_gi_passes_end(g[0], stop[0], img, err, r), QMC_OK);
    assert_int_equal(qmc_gi_passes_end(g[1], stop[1], NULL, NULL, NULL),
                     QMC_OK);
    for (int k = 0; k < 2; k++) {
        free(buf[k]);
        qmc_gi_destroy(g[k]);
    }
}

static void passes_in_parts_equal_the_whole(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info e;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &e), QMC_OK);
    qmc_camera cam = cbox_camera();
    static float img[3][PN], err[3][PN];
    for (int path = 0; path < 2; path++) {
        qmc_gi *g = passes_solver(s, path, 1);
        qmc_gi_image_report r[3];
        for (int k = 0; k < 3; k++) {
            memset(&r[k], 0, sizeof r[k]);
            r[k].struct_size = sizeof r[k];
        }
        assert_int_equal(qmc_gi_render_progressive(g, &cam, PW, PH, img[0],
                                                   err[0], &r[0]),
                         QMC_OK);
        qmc_gi_destroy(g);
        passes_on_two(s, path, 1, img[1], err[1], &r[1]);
        assert_memory_equal(img[0], img[1], sizeof img[0]);
        assert_memory_equal(err[0], err[1], sizeof err[0]);
        assert_int_equal(r[1].passes, 3);
        assert_int_equal(r[1].stop, QMC_GI_STOP_PASSES);
        assert_int_equal(r[0].passes, r[1].passes);
        assert_int_equal(r[0].stop, r[1].stop);
        assert_memory_equal(&r[0].estimated_rmse, &r[1].estimated_rmse,
                            sizeof(double));
        assert_memory_equal(&r[0].estimated_bias, &r[1].estimated_bias,
                            sizeof(double));
        assert_memory_equal(&r[0].mean_luminance, &r[1].mean_luminance,
                            sizeof(double));
        assert_true(r[0].paths == r[1].paths && r[0].rays > 0);
        if (!path) { /* the next passes read the side data: the SCR
                      * rays of the third from the indirect term, the
                      * errors from the bias probe */
            passes_on_two(s, path, 0, img[2], err[2], &r[2]);
            assert_memory_not_equal(img[0], img[2], sizeof img[0]);
            assert_memory_not_equal(err[0], err[2], sizeof err[0]);
        }
    }
    qmc_scene_destroy(s);
}

/* The calls of the render by passes in parts refuse what is out of
 * order or out of range, and a solver destroyed with one open frees it
 * (the sanitizer's leak check). */
static void passes_errors(void **state)
{
    (void)state;
    qmc_scene *s;
    qmc_error_info e;
    assert_int_equal(qmc_scene_load_mgf(&s, cbox_path, &e), QMC_OK);
    qmc_camera cam = cbox_camera(), bad = cam;
    bad.vh = 0;
    qmc_gi *g = passes_solver(s, 0, 1);
    static float buf[PH * 6 * PW], img[PN];
    size_t rf = 0;
    assert_int_equal(qmc_gi_passes_begin(NULL, &cam, PW, PH, &rf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_begin(g, NULL, PW, PH, &rf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_begin(g, &cam, PW, 0, &rf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_begin(g, &bad, PW, PH, &rf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_begin(g, &cam, 1u << 15, 1u << 15, &rf),
                     QMC_ERR_RANGE);
    assert_int_equal(qmc_gi_passes_next(NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_next(g), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, 1, buf), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_add(g, buf, 0, NULL), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_end(g, 0, img, NULL, NULL), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_begin(g, &cam, PW, PH, &rf), QMC_OK);
    assert_int_equal(qmc_gi_passes_begin(g, &cam, PW, PH, NULL), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_render_progressive(g, &cam, PW, PH, img, NULL,
                                               NULL),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, 1, buf), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_next(g), QMC_OK);
    /* the solver's particle pass has not run */
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, 1, buf), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_simulate(g, NULL), QMC_OK);
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, 0, buf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_render_rows(g, PH - 1, 2, buf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_render_rows(g, PH, 1, buf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_render_rows(NULL, 0, 1, buf),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, 1, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_render_rows(g, 0, PH, buf), QMC_OK);
    assert_int_equal(qmc_gi_image_current(g, img, NULL, PN), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_passes_add(g, buf, PH * rf - 1, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_add(g, NULL, PH * rf, NULL),
                     QMC_ERR_INVALID_ARG);
    unsigned stop = 9;
    assert_int_equal(qmc_gi_passes_add(g, buf, PH * rf, &stop), QMC_OK);
    assert_int_equal(stop, 0); /* 1 of 3 passes, no target */
    assert_int_equal(qmc_gi_passes_add(g, buf, PH * rf, NULL), QMC_ERR_STATE);
    /* the mean of one pass is that pass's image; its error unknown */
    static float err[PN];
    assert_int_equal(qmc_gi_image_current(g, img, err, PN), QMC_OK);
    for (size_t y = 0; y < PH; y++)
        assert_memory_equal(img + 3 * PW * y, buf + rf * y,
                            3 * PW * sizeof *img);
    assert_true(isinf(err[0]));
    qmc_gi_image_report r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    assert_int_equal(qmc_gi_image_report_get(g, &r), QMC_OK);
    assert_int_equal(r.passes, 1);
    assert_int_equal(r.paths, 5000);
    /* a plain render in between, of a larger image than the passes' */
    static float big[32 * 32 * 3];
    assert_int_equal(qmc_gi_render(g, &cam, 32, 32, big), QMC_OK);
    assert_int_equal(qmc_gi_passes_end(g, QMC_GI_STOP_BIAS + 1, img, NULL,
                                       NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_end(NULL, 0, img, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_passes_end(g, QMC_GI_STOP_TIME, NULL, NULL, &r),
                     QMC_OK);
    assert_int_equal(r.stop, QMC_GI_STOP_TIME);
    assert_int_equal(qmc_gi_passes_end(g, 0, img, NULL, NULL), QMC_ERR_STATE);
    /* left open: qmc_gi_destroy frees it */
    assert_int_equal(qmc_gi_passes_begin(g, &cam, PW, PH, &rf), QMC_OK);
    assert_int_equal(qmc_gi_passes_next(g), QMC_OK);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* A two-sided lamp of radiance L hung a gap g below a ceiling of albedo
 * rho lights, with its back, the ceiling beside it: at a distance x past
 * its edge the irradiance from a half-plane at depth g is
 * E = pi L / 2 (1 - x / sqrt(x^2 + g^2)), and the ceiling's radiance
 * rho E / pi (nothing else lights it: the lamp's front faces an empty
 * half-space, the lamp reflects nothing). Light that arrives at grazing
 * angles from a few millimetres away: a shadow ray to a point drawn on
 * the lamp rarely finds it, so its passes agree with one another and
 * miss it; both renderers must converge to it, and the solver's estimate
 * must cover its error. */
static void lamp_lights_the_ceiling_beside_it(void **state)
{
    (void)state;
    const double g = 0.76e-3, rho = 0.8, L = 1000;
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material wall, lamp;
    qmc_material_default(&wall);
    qmc_material_default(&lamp);
    for (int c = 0; c < 3; c++) {
        wall.rho_d[c] = rho;
        lamp.rho_d[c] = 0;
        lamp.emission[c] = L;
    }
    lamp.sides = 2;
    uint32_t mw, ml;
    assert_int_equal(qmc_scene_add_material(s, &wall, &mw), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &lamp, &ml), QMC_OK);
    /* the ceiling near y = 0, where the rays' origins move off surfaces
     * by 1 um (qmc_ray_offset: 256 ulps of the coordinate; at y = 1 that
     * would narrow the gap by 4 %) */
    const float top = 0.05f, y = (float)(top - g);
    const float ceiling[12] = {-2, top, -2, 2, top, -2,
                               2,  top, 2,  -2, top, 2};
    const float light[12] = {-0.25f, y, -0.25f, 0.25f, y, -0.25f,
                             0.25f,  y, 0.25f,  -0.25f, y, 0.25f};
    assert_int_equal(qmc_scene_add_polygon(s, mw, ceiling, NULL, 4, NULL, 0),
                     QMC_OK);
    assert_int_equal(qmc_scene_add_polygon(s, ml, light, NULL, 4, NULL, 0),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    for (int method = 0; method < 2; method++) {
        /* at x = g and x = 3 g past the lamp's edge, seen from below
         * through a pixel of a few micrometres */
        for (int k = 0; k < 2; k++) {
            double x = (k ? 3 : 1) * g;
            double exact = rho * L / 2 * (1 - x / sqrt(x * x + g * g));
            qmc_gi_options o;
            qmc_gi_options_default(&o);
            o.method = method ? QMC_GI_METHOD_PATH : QMC_GI_METHOD_SOLVER;
            o.threads = 2;
            o.target_error = 0;
            o.max_passes = 32;
            o.samples_per_pixel = 64;
            o.seed = 3;
            qmc_gi *gi;
            assert_int_equal(qmc_gi_create(&gi, s, &o), QMC_OK);
            qmc_camera cam = camera_at(0.25 + x, top - 0.1, 0, 0.002);
            float img[4 * 3], err[4 * 3];
            qmc_gi_image_report r;
            memset(&r, 0, sizeof r);
            r.struct_size = sizeof r;
            assert_int_equal(
                qmc_gi_render_progressive(gi, &cam, 2, 2, img, err, &r),
                QMC_OK);
            double got = 0, e = 0;
            for (int i = 0; i < 4; i++) {
                got += luminance(img + 3 * i) / 4;
                e += luminance(err + 3 * i) * luminance(err + 3 * i) / 16;
            }
            e = sqrt(e); /* of the mean of the four pixels */
            printf("%s, %.0f gaps past the lamp's edge: %.2f (exact %.2f, "
                   "estimated error %.2f)\n",
                   method ? "path tracer" : "solver", x / g, got, exact, e);
            assert_true(e < 0.07 * exact);
            assert_true(fabs(got - exact) < 4 * e + 0.005 * exact);
            qmc_gi_destroy(gi);
        }
    }
    qmc_scene_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(path_tracer_furnaces),
        cmocka_unit_test(path_and_solver_agree_on_the_cornell_box),
        cmocka_unit_test(progressive_stops),
        cmocka_unit_test(progressive_is_deterministic),
        cmocka_unit_test(element_bias_is_estimated),
        cmocka_unit_test(scr_rays_grow),
        cmocka_unit_test(progressive_errors),
        cmocka_unit_test(passes_in_parts_equal_the_whole),
        cmocka_unit_test(passes_errors),
        cmocka_unit_test(lamp_lights_the_ceiling_beside_it),
        cmocka_unit_test(surface_error_is_the_spread_of_the_face_means),
        cmocka_unit_test(a_target_holds_the_surfaces),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
