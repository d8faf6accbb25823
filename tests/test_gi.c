/*
 * Tests of the solver against the analytic furnace (paper Table 1): a
 * closed unit cube whose faces emit L0 = 1/2 and reflect rho = 1/2 has the
 * radiance L = L0 / (1 - rho) = 1 everywhere; paths cut after M hits give
 * L0 (1 - rho^(M+1)) / (1 - rho).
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

static qmc_scene *furnace(unsigned n)
{
    qmc_scene *s = NULL;
    assert_int_equal(qmc_scene_make_furnace(&s, n, 0.5, 0.5, NULL), QMC_OK);
    return s;
}

/* Radiance's default view (along +y, z up) from (x, y, z), horizontal
 * angle vh degrees, the vertical one from the image's aspect. */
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

static qmc_gi_options fixed_options(qmc_seq_kind k, unsigned M, uint64_t N)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = k;
    o.termination = QMC_GI_FIXED_DEPTH;
    o.max_depth = M;
    o.eps = 0;
    o.max_paths = N;
    o.dn = 5000;
    o.threads = 2;
    return o;
}

/* A solver for s with options o, its particle pass run; *rep (may be
 * NULL) receives the report. */
static qmc_gi *simulated(const qmc_scene *s, const qmc_gi_options *o,
                         qmc_gi_report *rep)
{
    qmc_gi *g = NULL;
    assert_int_equal(qmc_gi_create(&g, s, o), QMC_OK);
    if (rep) {
        memset(rep, 0, sizeof *rep);
        rep->struct_size = sizeof *rep;
    }
    assert_int_equal(qmc_gi_simulate(g, rep), QMC_OK);
    return g;
}

typedef struct errors {
    double mean;     /* area-weighted mean of L over the elements */
    double rms;      /* area-weighted RMS of L - expected (Delta_w) */
    double max;      /* largest |L - expected| */
} errors;

static errors element_errors(const qmc_scene *s, const qmc_gi *g,
                             double expected)
{
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
    errors e = {0, 0, 0};
    double area = 0;
    for (size_t k = 0; k < info.element_count; k++) {
        double L[3];
        assert_int_equal(qmc_gi_element_radiance(g, k, L), QMC_OK);
        double A = qmc_scene_element_get(s, k)->area;
        for (int c = 0; c < 3; c++)
            assert_true(isfinite(L[c]));
        assert_true(L[0] == L[1] && L[1] == L[2]); /* grey in, grey out */
        double d = L[0] - expected;
        e.mean += A * L[0];
        e.rms += A * d * d;
        area += A;
        if (fabs(d) > e.max)
            e.max = fabs(d);
    }
    e.mean /= area;
    e.rms = sqrt(e.rms / area);
    return e;
}

/* Fixed depth M: every path of the closed furnace makes exactly M hits,
 * each depositing the same radiance, so the area-weighted mean is exact
 * for any sampler; the per-element values scatter by the sampling error,
 * which the QMC samplers keep well below the Monte Carlo ones. */
static void furnace_fixed_depth(void **state)
{
    (void)state;
    qmc_scene *s = furnace(4);
    const qmc_seq_kind kinds[] = {QMC_SEQ_HALTON, QMC_SEQ_SOBOL,
                                  QMC_SEQ_FAURE, QMC_SEQ_DRAND48,
                                  QMC_SEQ_EICG};
    const uint64_t N = 20000;
    double total[5] = {0, 0, 0, 0, 0};
    for (unsigned M = 1; M <= 3; M++) {
        double expected = 1.0 - pow(0.5, M + 1);
        for (int k = 0; k < 5; k++) {
            qmc_gi_options o = fixed_options(kinds[k], M, N);
            qmc_gi *g;
            assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
            qmc_gi_report rep;
            memset(&rep, 0, sizeof rep);
            rep.struct_size = sizeof rep;
            assert_int_equal(qmc_gi_simulate(g, &rep), QMC_OK);
            assert_int_equal(rep.paths, N);
            assert_int_equal(rep.hits, N * M);
            assert_int_equal(rep.photons, 0); /* diffuse: no photon map */
            errors e = element_errors(s, g, expected);
            assert_true(fabs(e.mean - expected) < 1e-9);
            /* Monte Carlo bound: each of 96 elements collects a binomial
             * share of N M hits; 6 sigma of the worst case M = 3 */
            assert_true(e.max < 0.12);
            total[k] += e.rms;
            printf("furnace M=%u %-8s Delta_w %.5f max %.5f\n", M,
                   qmc_seq_kind_name(kinds[k]), e.rms, e.max);
            qmc_gi_destroy(g);
        }
    }
    /* Halton and Sobol' beat both pseudo-random generators over the three
     * depths (a discontinuous integrand: the margin is modest, as in the
     * paper's Table 1) */
    for (int k = 0; k < 2; k++)
        assert_true(total[k] < total[3] && total[k] < total[4]);
    qmc_scene_destroy(s);
}

/* Russian roulette is unbiased: L = 1 within the sampling error. */
static void furnace_russian_roulette(void **state)
{
    (void)state;
    qmc_scene *s = furnace(3);
    /* Faure under Russian roulette runs in 5 + 3 * 32 = 101 dimensions,
     * base 101: unscrambled, its first b points have all coordinates
     * equal (the Pascal matrices' first entry is 1) and 40 000 points
     * are far from a full block; with the digits permuted it is fine. */
    const qmc_seq_kind kinds[] = {QMC_SEQ_HALTON, QMC_SEQ_SOBOL,
                                  QMC_SEQ_FAURE, QMC_SEQ_DRAND48,
                                  QMC_SEQ_EICG};
    for (int k = 0; k < 5; k++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.sampler = kinds[k];
        if (kinds[k] == QMC_SEQ_FAURE)
            o.scramble = QMC_SCRAMBLE_DIGIT_PERMUTATION;
        o.eps = 0;
        o.max_paths = 40000;
        o.threads = 2;
        qmc_gi *g = simulated(s, &o, NULL);
        errors e = element_errors(s, g, 1.0);
        printf("furnace RR %-8s mean %.5f Delta_w %.5f max %.5f\n",
               qmc_seq_kind_name(kinds[k]), e.mean, e.rms, e.max);
        /* the hit count per path is geometric (mean 2, variance 2):
         * the mean is within 5 sigma = 5 sqrt(2/N)/2 */
        assert_true(fabs(e.mean - 1.0) < 5 * sqrt(2.0 / 40000) / 2 + 1e-3);
        assert_true(e.max < 0.1);
        qmc_gi_destroy(g);
    }
    qmc_scene_destroy(s);
}

/* The furnace re-meshed by the solver at four resolutions: the solution
 * stays 1 at every one, and Keller's Delta, which sees every element,
 * needs more paths to fall below the same eps as the elements shrink
 * (each holds fewer hits). */
static void furnace_at_four_resolutions(void **state)
{
    (void)state;
    qmc_scene *s = furnace(1);
    uint64_t paths[4];
    for (unsigned r = 0; r < 4; r++) {
        unsigned m = 1u << r; /* m x m elements a face */
        qmc_scene_mesh_options mo;
        qmc_scene_mesh_options_default(&mo);
        mo.max_edge = 1.0 / m;
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.mesh = &mo;
        o.eps = 0.004;
        o.dn = 2000;
        o.max_paths = 2000000;
        o.threads = 2;
        qmc_gi_report rep;
        qmc_gi *g = simulated(s, &o, &rep);
        const qmc_scene *ms = qmc_gi_scene(g);
        assert_non_null(ms);
        assert_true(ms != s);
        assert_int_equal(rep.elements, 6 * m * m);
        assert_true(fabs(rep.element_max_edge - 1.0 / m) < 1e-12);
        assert_true(rep.converged);
        errors e = element_errors(ms, g, 1.0);
        printf("furnace %3u elements: %7llu paths, mean %.5f Delta_w %.5f "
               "max %.5f\n",
               6 * m * m, (unsigned long long)rep.paths, e.mean, e.rms, e.max);
        /* the mean is within 5 sigma of 1 (geometric hit count, mean 2,
         * variance 2), the elements within their statistical spread */
        assert_true(fabs(e.mean - 1.0) <
                    5 * sqrt(2.0 / (double)rep.paths) / 2 + 1e-3);
        assert_true(e.max < 0.1);
        paths[r] = rep.paths;
        qmc_gi_destroy(g);
    }
    for (unsigned r = 1; r < 4; r++)
        assert_true(paths[r] > paths[r - 1]);
    qmc_scene_destroy(s);
}

/* Keller's termination: stops once T successive Deltas are below eps. */
static void adaptive_termination(void **state)
{
    (void)state;
    qmc_scene *s = furnace(3);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.eps = 0.01;
    o.dn = 2000;
    o.T = 3;
    o.max_paths = 2000000;
    qmc_gi_report rep;
    qmc_gi *g = simulated(s, &o, &rep);
    assert_true(rep.converged);
    assert_true(rep.paths < o.max_paths);
    assert_int_equal(rep.paths % o.dn, 0);
    assert_int_equal(rep.delta_count, rep.paths / o.dn - 1);
    assert_true(rep.delta_count >= o.T);
    for (size_t i = rep.delta_count - o.T; i < rep.delta_count; i++)
        assert_true(rep.delta[i] < o.eps);
    /* the stop is the first one: the Delta just before the last T was not
     * below eps, or the pass would have stopped a step earlier */
    if (rep.delta_count > o.T)
        assert_true(rep.delta[rep.delta_count - o.T - 1] >= o.eps);
    assert_true(fabs(rep.emitter_radiance - sqrt(3.0) * 0.5) < 1e-12);
    printf("adaptive: N = %llu after %zu steps, last Delta %.5f\n",
           (unsigned long long)rep.paths, rep.delta_count,
           rep.delta[rep.delta_count - 1]);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* The same L_Ak and the same image, bit for bit, for 1 and 2 threads. */
static void threads_do_not_change_results(void **state)
{
    (void)state;
    qmc_scene *s = furnace(3);
    float *img[2];
    double *L[2];
    size_t K = 54;
    for (int t = 0; t < 2; t++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 7777;
        o.dn = 1000;
        o.threads = (unsigned)t + 1;
        o.samples_per_pixel = 2;
        o.indirect_rays = 18;
        qmc_gi *g = simulated(s, &o, NULL);
        L[t] = malloc(K * 3 * sizeof *L[t]);
        for (size_t k = 0; k < K; k++)
            assert_int_equal(qmc_gi_element_radiance(g, k, L[t] + 3 * k),
                             QMC_OK);
        qmc_camera cam = camera_at(0.5, 0.1, 0.5, 90);
        img[t] = malloc(24 * 18 * 3 * sizeof *img[t]);
        assert_int_equal(qmc_gi_render(g, &cam, 24, 18, img[t]), QMC_OK);
        qmc_gi_destroy(g);
    }
    assert_memory_equal(L[0], L[1], K * 3 * sizeof *L[0]);
    assert_memory_equal(img[0], img[1], 24 * 18 * 3 * sizeof *img[0]);
    for (int t = 0; t < 2; t++) {
        free(L[t]);
        free(img[t]);
    }
    qmc_scene_destroy(s);
}

/* Inside the furnace every pixel sees L = 1: emission 1/2, direct 1/4,
 * indirect 1/4 (the last read from L_Ak). */
static void furnace_render(qmc_gi_indirect indirect)
{
    qmc_scene *s = furnace(4);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.indirect = indirect;
    o.eps = 0;
    o.max_paths = 40000;
    o.samples_per_pixel = 4;
    o.direct_samples = 16;
    o.threads = 2;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    qmc_camera cam = camera_at(0.5, 0.05, 0.5, 100);
    enum { W = 40, H = 30 };
    float *img = malloc(W * H * 3 * sizeof *img);
    assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
    double sum = 0;
    size_t close = 0;
    for (size_t i = 0; i < (size_t)W * H * 3; i++) {
        assert_true(isfinite(img[i]) && img[i] >= 0);
        sum += img[i];
        close += fabs(img[i] - 1.0) < 0.15;
    }
    double mean = sum / (W * H * 3);
    printf("furnace render (%s): mean %.4f, %.1f %% of the pixels within "
           "0.15\n", indirect == QMC_GI_INDIRECT_PHOTONS ? "photons" : "elements",
           mean, 100.0 * close / (W * H * 3));
    /* The direct term's 1/d^2 near the cube's edges gives a few bright
     * outliers at 4 x 4 shadow rays; the mean and the bulk are exact. */
    assert_true(fabs(mean - 1.0) < 0.02);
    assert_true(close >= 0.9 * W * H * 3);
    qmc_gi_render_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    assert_int_equal(qmc_gi_render_stats_get(g, &st), QMC_OK);
    assert_true(st.rays > 0 && st.indirect_rays > 0);
    /* the split by term: all there, the SCR rays costing more than the
     * caustics a diffuse scene skips, and no more thread time than the
     * threads had */
    double parts = st.thread_seconds_camera + st.thread_seconds_direct +
                   st.thread_seconds_indirect + st.thread_seconds_specular +
                   st.thread_seconds_caustics;
    assert_true(st.thread_seconds_camera >= 0 && st.thread_seconds_direct > 0 &&
                st.thread_seconds_indirect > 0 &&
                st.thread_seconds_specular >= 0 &&
                st.thread_seconds_caustics >= 0);
    assert_true(st.thread_seconds_caustics < st.thread_seconds_indirect);
    assert_true(parts <= o.threads * st.seconds_total * 1.05 + 1e-3);
    free(img);
    assert_int_equal((qmc_gi_effects(g) & QMC_GI_GATHER) != 0,
                     indirect == QMC_GI_INDIRECT_PHOTONS);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

static void furnace_render_is_one(void **state)
{
    (void)state;
    furnace_render(QMC_GI_INDIRECT_ELEMENTS);
}

/* The element-free indirect term (a k-nearest photon estimate at each
 * SCR hit) gives the same furnace. */
static void furnace_render_is_one_without_elements(void **state)
{
    (void)state;
    furnace_render(QMC_GI_INDIRECT_PHOTONS);
}

/* A box of one material with a square lamp in the ceiling. */
static qmc_scene *lit_box(double rho_s, double alpha)
{
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material wall, lamp;
    qmc_material_default(&wall);
    for (int c = 0; c < 3; c++) {
        wall.rho_d[c] = 0.5;
        wall.rho_s[c] = rho_s;
    }
    wall.alpha = alpha;
    qmc_material_default(&lamp);
    for (int c = 0; c < 3; c++)
        lamp.emission[c] = 10;
    uint32_t mw, ml;
    assert_int_equal(qmc_scene_add_material(s, &wall, &mw), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &lamp, &ml), QMC_OK);
    /* the six inward faces of [0,1]^3, counter-clockwise seen from inside */
    static const float faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, /* floor z=0, normal +z */
        {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1}, /* ceiling, -z          */
        {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0}, /* y=0, +y              */
        {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1}, /* y=1, -y              */
        {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1}, /* x=0, +x              */
        {1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0}, /* x=1, -x              */
    };
    for (int f = 0; f < 6; f++)
        assert_int_equal(qmc_scene_add_polygon(s, mw, faces[f], NULL, 4,
                                               NULL, 0),
                         QMC_OK);
    static const float light[12] = {0.4f, 0.4f, 0.99f, 0.4f, 0.6f, 0.99f,
                                    0.6f, 0.6f, 0.99f, 0.6f, 0.4f, 0.99f};
    assert_int_equal(qmc_scene_add_polygon(s, ml, light, NULL, 4, NULL, 0),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    return s;
}

/* Only what the materials call for runs. */
static void effects_follow_the_materials(void **state)
{
    (void)state;
    double seconds[2];
    for (int glossy = 0; glossy < 2; glossy++) {
        qmc_scene *s = lit_box(glossy ? 0.3 : 0.0, 0.1);
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 20000;
        o.threads = 1;
        qmc_gi_report rep;
        qmc_gi *g = simulated(s, &o, &rep);
        unsigned e = qmc_gi_effects(g);
        assert_int_equal(rep.effects, e);
        assert_true(e & QMC_GI_DIRECT);
        assert_true(e & QMC_GI_INDIRECT);
        if (glossy) {
            assert_true(e & QMC_GI_SPECULAR);
            assert_true(e & QMC_GI_CAUSTICS);
            assert_true(rep.photons > 0);
            assert_true(rep.caustic_photons > 0);
        } else {
            assert_false(e & (QMC_GI_SPECULAR | QMC_GI_CAUSTICS |
                              QMC_GI_PHOTONS));
            assert_int_equal(rep.photons, 0);
        }
        seconds[glossy] = rep.seconds_paths + rep.seconds_reduce +
                          rep.seconds_balance;
        printf("lit box %s: %llu rays, %llu photons, %.3f s\n",
               glossy ? "glossy " : "diffuse", (unsigned long long)rep.rays,
               (unsigned long long)rep.photons, seconds[glossy]);
        enum { W = 16, H = 12 };
        float img[W * H * 3];
        qmc_camera cam = camera_at(0.5, 0.02, 0.5, 90);
        assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
        for (size_t i = 0; i < sizeof img / sizeof img[0]; i++)
            assert_true(isfinite(img[i]) && img[i] >= 0);
        qmc_gi_destroy(g);
        qmc_scene_destroy(s);
    }
    /* storing photons costs something the diffuse scene never pays */
    assert_true(seconds[0] < seconds[1]);
}

/* Three closed boxes side by side along x, each with its lamp: from
 * inside one, two lamps of three are hidden. */
static qmc_scene *three_rooms(void)
{
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material wall, lamp;
    qmc_material_default(&wall);
    wall.rho_d[0] = wall.rho_d[1] = wall.rho_d[2] = 0.5;
    qmc_material_default(&lamp);
    lamp.emission[0] = lamp.emission[1] = lamp.emission[2] = 10;
    uint32_t mw, ml;
    assert_int_equal(qmc_scene_add_material(s, &wall, &mw), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &lamp, &ml), QMC_OK);
    static const float faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1},
        {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0}, {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1},
        {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1}, {1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0},
    };
    static const float light[12] = {0.4f, 0.4f, 0.99f, 0.4f, 0.6f, 0.99f,
                                    0.6f, 0.6f, 0.99f, 0.6f, 0.4f, 0.99f};
    for (int room = 0; room < 3; room++) {
        float v[12];
        for (int f = 0; f < 7; f++) {
            const float *src = f < 6 ? faces[f] : light;
            for (int i = 0; i < 12; i++)
                v[i] = src[i] + (i % 3 == 0 ? 1.5f * room : 0.0f);
            assert_int_equal(qmc_scene_add_polygon(s, f < 6 ? mw : ml, v,
                                                   NULL, 4, NULL, 0),
                             QMC_OK);
        }
    }
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    return s;
}

/* A box of walls with reflectances rho_d, rho_s (alpha 0.1) and a lamp in
 * the ceiling, and, when pane, a clear two-sided pane (tau_s = 1, nothing
 * else) across the box under the lamp. */
static qmc_scene *box_with_pane(double rho_s, int pane)
{
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material wall, lamp, glass;
    qmc_material_default(&wall);
    qmc_material_default(&lamp);
    qmc_material_default(&glass);
    for (int c = 0; c < 3; c++) {
        wall.rho_d[c] = 0.5;
        wall.rho_s[c] = rho_s;
        lamp.emission[c] = 10;
        glass.tau_s[c] = 1;
    }
    wall.alpha = 0.1;
    glass.sides = 2;
    uint32_t mw, ml, mg;
    assert_int_equal(qmc_scene_add_material(s, &wall, &mw), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &lamp, &ml), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &glass, &mg), QMC_OK);
    static const float faces[6][12] = {
        {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1},
        {0, 0, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0}, {0, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1},
        {0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1}, {1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0},
    };
    for (int f = 0; f < 6; f++)
        assert_int_equal(qmc_scene_add_polygon(s, mw, faces[f], NULL, 4,
                                               NULL, 0),
                         QMC_OK);
    static const float light[12] = {0.4f, 0.4f, 0.99f, 0.4f, 0.6f, 0.99f,
                                    0.6f, 0.6f, 0.99f, 0.6f, 0.4f, 0.99f};
    assert_int_equal(qmc_scene_add_polygon(s, ml, light, NULL, 4, NULL, 0),
                     QMC_OK);
    static const float across[12] = {0.01f, 0.01f, 0.8f, 0.99f, 0.01f, 0.8f,
                                     0.99f, 0.99f, 0.8f, 0.01f, 0.99f, 0.8f};
    if (pane)
        assert_int_equal(qmc_scene_add_polygon(s, mg, across, NULL, 4, NULL, 0),
                         QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    return s;
}

/* A clear pane changes nothing: the image of a box with one under its
 * lamp has the mean of the box without it, with diffuse and with glossy
 * walls (the light through the pane counted once: by the shadow rays,
 * not again as caustic photons; the indirect rays read what lies behind
 * it; a glossy path through it to the lamp weighed against the shadow
 * rays). */
static void clear_pane_changes_nothing(void **state)
{
    (void)state;
    for (int glossy = 0; glossy < 2; glossy++) {
        double mean[2];
        for (int pane = 0; pane < 2; pane++) {
            qmc_scene *s = box_with_pane(glossy ? 0.3 : 0.0, pane);
            qmc_gi_options o;
            qmc_gi_options_default(&o);
            o.eps = 0;
            o.max_paths = 60000;
            o.threads = 2;
            o.direct_samples = 4;
            qmc_gi *g = simulated(s, &o, NULL);
            enum { W = 24, H = 24 };
            static float img[W * H * 3];
            qmc_camera cam = camera_at(0.5, 0.02, 0.4, 90);
            assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
            double sum = 0;
            for (size_t i = 0; i < W * H * 3; i++) {
                assert_true(isfinite(img[i]) && img[i] >= 0);
                sum += img[i];
            }
            mean[pane] = sum / (W * H * 3);
            qmc_gi_destroy(g);
            qmc_scene_destroy(s);
        }
        printf("clear pane, %s walls: mean %.4f without, %.4f with\n",
               glossy ? "glossy" : "diffuse", mean[0], mean[1]);
        assert_true(fabs(mean[1] - mean[0]) < 0.05 * mean[0]);
    }
}

/* Shadow rays guided by the lamps each element saw in the particle pass
 * give the image that lamps chosen by power give (the same mean as 64
 * rays by power, within its noise), with less noise: from inside one of
 * three rooms, power sends 2 rays of 3 to hidden lamps. */
static void guided_lamps_are_unbiased_and_quieter(void **state)
{
    (void)state;
    qmc_scene *s = three_rooms();
    enum { W = 24, H = 24, N = W * H * 3 };
    static float img[3][N]; /* power x 64 (reference), power, guided */
    const qmc_gi_lamps mode[3] = {QMC_GI_LAMPS_BY_POWER, QMC_GI_LAMPS_BY_POWER,
                                  QMC_GI_LAMPS_GUIDED};
    for (int r = 0; r < 3; r++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 60000;
        o.threads = 2;
        o.lamps = mode[r];
        o.direct_samples = r == 0 ? 64 : 1;
        o.samples_per_pixel = 1;
        qmc_gi *g = simulated(s, &o, NULL);
        qmc_camera cam = camera_at(1.5 + 0.5, 0.05, 0.5, 90);
        assert_int_equal(qmc_gi_render(g, &cam, W, H, img[r]), QMC_OK);
        qmc_gi_destroy(g);
    }
    double mean[3] = {0, 0, 0}, err[3] = {0, 0, 0};
    for (int r = 0; r < 3; r++)
        for (int i = 0; i < N; i++) {
            assert_true(isfinite(img[r][i]) && img[r][i] >= 0);
            mean[r] += img[r][i] / N;
            err[r] += (img[r][i] - img[0][i]) * (img[r][i] - img[0][i]) / N;
        }
    printf("three rooms: mean %.4f (64 rays by power) %.4f (1 by power) "
           "%.4f (1 guided); RMSE %.4f by power, %.4f guided\n",
           mean[0], mean[1], mean[2], sqrt(err[1]), sqrt(err[2]));
    assert_true(fabs(mean[2] - mean[0]) < 0.02 * mean[0]);
    assert_true(fabs(mean[1] - mean[0]) < 0.02 * mean[0]);
    assert_true(sqrt(err[2]) < 0.7 * sqrt(err[1]));
    qmc_scene_destroy(s);
}

/* The options of the glossy box's passes in steps: converged after a
 * few steps of 3000 paths. */
static qmc_gi_options steps_options(void)
{
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.eps = 0.02;
    o.dn = 3000;
    o.max_paths = 60000;
    o.threads = 2;
    return o;
}

/* b's pass (report rb) is a's (report ra), bit for bit: counts, Delta
 * history and every element's L_Ak, both sides. */
static void assert_same_pass(const qmc_gi *a, const qmc_gi_report *ra,
                             const qmc_gi *b, const qmc_gi_report *rb)
{
    assert_int_equal(rb->converged, ra->converged);
    assert_int_equal(rb->paths, ra->paths);
    assert_int_equal(rb->rays, ra->rays);
    assert_int_equal(rb->hits, ra->hits);
    assert_int_equal(rb->photons, ra->photons);
    assert_int_equal(rb->caustic_photons, ra->caustic_photons);
    assert_int_equal(rb->delta_count, ra->delta_count);
    assert_memory_equal(rb->delta, ra->delta,
                        ra->delta_count * sizeof *ra->delta);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(qmc_gi_scene(a), &info), QMC_OK);
    size_t K = info.element_count;
    for (size_t k = 0; k < K; k++)
        for (int side = 0; side < 2; side++) {
            double la[3], lb[3];
            assert_int_equal(qmc_gi_element_side_radiance(a, k, side, la),
                             QMC_OK);
            assert_int_equal(qmc_gi_element_side_radiance(b, k, side, lb),
                             QMC_OK);
            assert_memory_equal(la, lb, sizeof la);
        }
}

/* The pass in steps, split into uneven parts traced apart and replayed in
 * order (what a distributed driver does), ends with the same estimate,
 * Delta history, photon map and image as qmc_gi_simulate, bit for bit;
 * and an image rendered in bands equals the whole. */
static void parts_equal_the_whole(void **state)
{
    (void)state;
    qmc_scene *s = lit_box(0.3, 0.1); /* glossy: photons and caustics */
    qmc_gi_options o = steps_options();
    qmc_gi_report whole, parts;
    qmc_gi *a = simulated(s, &o, &whole);
    qmc_gi *b = NULL;
    assert_int_equal(qmc_gi_create(&b, s, &o), QMC_OK);
    assert_int_equal(qmc_gi_pass_begin(b), QMC_OK);
    uint64_t first, count;
    int done = 0, steps = 0;
    while (!done && qmc_gi_pass_next(b, &first, &count)) {
        uint64_t cut[4] = {first, first + count / 3 - 7,
                           first + 2 * (count / 3) + 5, first + count};
        void *buf[3];
        size_t size[3];
        for (int p = 0; p < 3; p++)
            assert_int_equal(qmc_gi_trace(b, cut[p], cut[p + 1] - cut[p],
                                          &buf[p], &size[p]),
                             QMC_OK);
        /* out of order, incomplete, damaged: refused, nothing added */
        assert_int_equal(qmc_gi_replay(b, buf[1], size[1]), QMC_ERR_STATE);
        assert_int_equal(qmc_gi_step_end(b, &done), QMC_ERR_STATE);
        assert_int_equal(qmc_gi_replay(b, buf[0], size[0] - 1), QMC_ERR_PARSE);
        unsigned char *bad = malloc(size[0]);
        memcpy(bad, buf[0], size[0]);
        bad[0] ^= 1;
        assert_int_equal(qmc_gi_replay(b, bad, size[0]), QMC_ERR_PARSE);
        if (size[0] > 48 + 56) {
            /* the layout: a 48-byte header (magic, version, record size,
             * 0, first, count, records, rays), then 56-byte records
             * (element, flags, pos, dir, power in double) */
            uint32_t huge = UINT32_MAX, back = 0x40000000u;
            double inf_power = 1e300;
            float zero[3] = {0, 0, 0};
            uint64_t many = UINT64_MAX - 5;
            struct { size_t at; const void *v; size_t n; } edit[] = {
                {48, &huge, 4},        /* element out of range          */
                {52, &back, 4},        /* the back of a one-sided wall,
                                          and no photon flag            */
                {68, zero, 12},        /* no direction                  */
                {80, &inf_power, 8},   /* a power no path reaches       */
                {40, &many, 8},        /* more rays than paths can cast */
            };
            for (size_t e = 0; e < sizeof edit / sizeof edit[0]; e++) {
                memcpy(bad, buf[0], size[0]);
                memcpy(bad + edit[e].at, edit[e].v, edit[e].n);
                assert_int_equal(qmc_gi_replay(b, bad, size[0]),
                                 QMC_ERR_PARSE);
            }
        }
        free(bad);
        for (int p = 0; p < 3; p++) {
            assert_int_equal(qmc_gi_replay(b, buf[p], size[p]), QMC_OK);
            qmc_gi_trace_free(b, buf[p]);
        }
        assert_int_equal(qmc_gi_step_end(b, &done), QMC_OK);
        steps++;
    }
    memset(&parts, 0, sizeof parts);
    parts.struct_size = sizeof parts;
    assert_int_equal(qmc_gi_pass_end(b, &parts), QMC_OK);
    printf("parts: %d steps, %llu paths (converged %d), %llu photons\n",
           steps, (unsigned long long)parts.paths, parts.converged,
           (unsigned long long)parts.photons);
    assert_true(whole.converged && parts.converged);
    assert_same_pass(a, &whole, b, &parts);
    enum { W = 20, H = 14 };
    float img[W * H * 3], band[W * H * 3];
    qmc_camera cam = camera_at(0.5, 0.02, 0.5, 90);
    assert_int_equal(qmc_gi_render(a, &cam, W, H, img), QMC_OK);
    const uint32_t cuts[] = {0, 1, 5, 6, 13, H};
    for (int p = 0; p + 1 < 6; p++)
        assert_int_equal(qmc_gi_render_rows(b, &cam, W, H, cuts[p],
                                            cuts[p + 1] - cuts[p],
                                            band + (size_t)cuts[p] * W * 3),
                         QMC_OK);
    assert_memory_equal(img, band, sizeof img);
    assert_int_equal(qmc_gi_render_rows(b, &cam, W, H, H, 1, band),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_render_rows(b, &cam, W, H, 3, 0, band),
                     QMC_ERR_INVALID_ARG);
    /* a new pass not ended: no render from it */
    assert_int_equal(qmc_gi_pass_begin(b), QMC_OK);
    assert_int_equal(qmc_gi_render_rows(b, &cam, W, H, 0, 1, band),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_gi_pass_end(b, NULL), QMC_OK);
    assert_int_equal(qmc_gi_pass_end(b, NULL), QMC_ERR_STATE);
    qmc_gi_destroy(a);
    qmc_gi_destroy(b);
    qmc_scene_destroy(s);
}

/* How ranks_pass ends: the photons of all ranks assembled, or one
 * rank's buffer left out, given twice, or damaged. */
enum {
    ALL_PHOTONS,
    PHOTONS_MISSING,
    PHOTONS_TWICE,
    PHOTONS_DAMAGED,
    LAMPS_NOT_ADDED /* all photons, but each rank keeps its own lamps */
};

/* The distributed pass of qmcgi-render-mpi in one process: P solvers
 * (threads 1, 2, 3, ...) trace uneven parts of each step into their own
 * sums, the sums are added up in a shuffled order of the ranks and
 * handed back to every one of them, and each assembles the photons of
 * all (buffers in another order). Returns the status of the assembly of
 * rank 0 (the others get all photons). */
static qmc_status ranks_pass(const qmc_scene *s, const qmc_gi_options *o,
                             int P, int mode, qmc_gi **g)
{
    for (int r = 0; r < P; r++) {
        qmc_gi_options ro = *o;
        ro.threads = (unsigned)r + 1;
        assert_int_equal(qmc_gi_create(&g[r], s, &ro), QMC_OK);
        assert_int_equal(qmc_gi_pass_begin(g[r]), QMC_OK);
    }
    uint64_t first, count;
    int done = 0, packed = 0;
    while (!done && qmc_gi_pass_next(g[0], &first, &count)) {
        uint64_t at = first;
        for (int r = 0; r < P; r++) { /* rank r: about (r + 1) parts */
            uint64_t n = r + 1 == P ? first + count - at
                                    : count * (uint64_t)(r + 1) /
                                          (uint64_t)(P * (P + 1) / 2);
            assert_int_equal(qmc_gi_trace_sums(g[r], at, n), QMC_OK);
            at += n;
        }
        void *items[8];
        size_t n[8];
        /* every other step packed: the sides the ranks reached alone */
        uint64_t *mask[8], *all = NULL;
        size_t words = 0;
        for (int r = 0; packed && r < P; r++) {
            assert_int_equal(qmc_gi_sums_mask(g[r], &mask[r], &words), QMC_OK);
            if (!all)
                all = calloc(words ? words : 1, sizeof *all);
            for (size_t i = 0; i < words; i++)
                all[i] |= mask[r][i];
        }
        for (int r = 0; r < P; r++)
            assert_int_equal(packed ? qmc_gi_sums_pack(g[r], all, words,
                                                       &items[r], &n[r])
                                    : qmc_gi_sums(g[r], QMC_GI_SUMS_STEP,
                                                  &items[r], &n[r]),
                             QMC_OK);
        size_t bytes = n[0] * qmc_gi_sums_item_size(QMC_GI_SUMS_STEP);
        unsigned char *sum = malloc(bytes);
        memcpy(sum, items[P - 1], bytes);
        for (int r = P - 2; r >= 0; r--)
            assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_STEP, sum,
                                             items[(r + 1) % (P - 1)], n[0]),
                             QMC_OK);
        int d[8];
        for (int r = 0; r < P; r++) {
            if (packed) {
                assert_int_equal(qmc_gi_sums_unpack(g[r], all, words, sum,
                                                    n[0] + 1),
                                 QMC_ERR_INVALID_ARG);
                assert_int_equal(qmc_gi_sums_unpack(g[r], all, words, sum,
                                                    n[0]),
                                 QMC_OK);
            } else {
                memcpy(items[r], sum, bytes);
            }
            assert_int_equal(qmc_gi_step_end(g[r], &d[r]), QMC_OK);
            assert_int_equal(d[r], d[0]);
        }
        free(sum);
        free(all);
        done = d[0];
        packed = !packed;
    }
    /* the lamps: added up once */
    void *items[8];
    size_t n[8];
    for (int r = 0; r < P; r++)
        assert_int_equal(qmc_gi_sums(g[r], QMC_GI_SUMS_PASS, &items[r], &n[r]),
                         QMC_OK);
    size_t bytes = n[0] * qmc_gi_sums_item_size(QMC_GI_SUMS_PASS);
    unsigned char *sum = malloc(bytes ? bytes : 1);
    memcpy(sum, items[0], bytes);
    for (int r = P - 1; r >= 1; r--)
        assert_int_equal(qmc_gi_sums_add(QMC_GI_SUMS_PASS, sum, items[r], n[0]),
                         QMC_OK);
    for (int r = 0; mode != LAMPS_NOT_ADDED && r < P; r++)
        memcpy(items[r], sum, bytes);
    free(sum);
    /* the photons: every rank's buffer, in the order P-1 .. 0 */
    size_t total = 0, size[8];
    const void *buf[8];
    for (int r = 0; r < P; r++) {
        assert_int_equal(qmc_gi_photons_local(g[r], &buf[r], &size[r]), QMC_OK);
        total += size[r];
    }
    unsigned char *all = malloc(2 * total), *at = all;
    for (int r = P - 1; r >= 0; r--) {
        memcpy(at, buf[r], size[r]);
        at += size[r];
    }
    unsigned char *bad = malloc(2 * total);
    size_t bad_size = total;
    memcpy(bad, all, total);
    if (mode == PHOTONS_MISSING)
        bad_size = total - size[0]; /* rank 0's own, the last, left out */
    if (mode == PHOTONS_TWICE) {
        memcpy(bad + total, buf[1], size[1]);
        bad_size = total + size[1];
    }
    if (mode == PHOTONS_DAMAGED)
        bad[total - 1] ^= 0x80; /* the sign of the last photon's flags */
    qmc_status st = QMC_OK;
    for (int r = P - 1; r >= 0; r--) { /* rank 0's buffer last: it moves */
        if (r == 0 && mode != ALL_PHOTONS && mode != LAMPS_NOT_ADDED)
            st = qmc_gi_photons_assemble(g[r], bad, bad_size);
        else
            assert_int_equal(qmc_gi_photons_assemble(g[r], all, total),
                             QMC_OK);
    }
    if (mode == ALL_PHOTONS || mode == LAMPS_NOT_ADDED)
        st = QMC_OK;
    free(bad);
    free(all);
    return st;
}

/* Ranks that trace parts of every step into exact sums and add them up
 * end with the estimate, Delta history, lamps, photon map and image of
 * qmc_gi_simulate, bit for bit, whatever their threads; the assembly
 * refuses photons missing, twice or damaged; a sum out of range or a
 * step whose sums miss paths is refused. */
/* P ranks of ranks_pass against qmc_gi_simulate on s: equal reports,
 * L_Ak and images; with lamps_matter, ranks that do not add up their
 * lamps render another image (the test can see the lamps). */
static void check_ranks(const qmc_scene *s, const qmc_gi_options *o,
                        const qmc_camera *cam, int lamps_matter)
{
    qmc_gi_report whole;
    qmc_gi *a = simulated(s, o, &whole);
    enum { P = 3 };
    qmc_gi *g[P];
    assert_int_equal(ranks_pass(s, o, P, ALL_PHOTONS, g), QMC_OK);
    enum { W = 20, H = 14 };
    float img[W * H * 3], other[W * H * 3];
    assert_int_equal(qmc_gi_render(a, cam, W, H, img), QMC_OK);
    for (int r = 0; r < P; r++) {
        qmc_gi_report rep;
        memset(&rep, 0, sizeof rep);
        rep.struct_size = sizeof rep;
        assert_int_equal(qmc_gi_pass_end(g[r], &rep), QMC_OK);
        assert_same_pass(a, &whole, g[r], &rep);
        assert_int_equal(qmc_gi_render(g[r], cam, W, H, other), QMC_OK);
        assert_memory_equal(img, other, sizeof img);
        qmc_gi_destroy(g[r]);
    }
    printf("ranks: %llu paths, %llu photons, %zu steps\n",
           (unsigned long long)whole.paths, (unsigned long long)whole.photons,
           whole.delta_count + 1);
    if (lamps_matter) {
        assert_int_equal(ranks_pass(s, o, P, LAMPS_NOT_ADDED, g), QMC_OK);
        assert_int_equal(qmc_gi_pass_end(g[0], NULL), QMC_OK);
        assert_int_equal(qmc_gi_render(g[0], cam, W, H, other), QMC_OK);
        assert_true(memcmp(img, other, sizeof img) != 0);
        for (int r = 0; r < P; r++)
            qmc_gi_destroy(g[r]);
    }
    qmc_gi_destroy(a);
}

static void ranks_equal_the_whole(void **state)
{
    (void)state;
    qmc_scene *s = lit_box(0.3, 0.1); /* glossy: photons and caustics */
    qmc_gi_options o = steps_options();
    qmc_camera cam = camera_at(0.5, 0.02, 0.5, 90);
    check_ranks(s, &o, &cam, 0);
    /* three rooms, a lamp each: elements guided by the lamps they saw */
    qmc_scene *rooms = three_rooms();
    qmc_gi_options ro;
    qmc_gi_options_default(&ro);
    ro.eps = 0;
    ro.dn = 5000;
    ro.max_paths = 60000;
    ro.samples_per_pixel = 1;
    qmc_camera rcam = camera_at(1.5 + 0.5, 0.05, 0.5, 90);
    check_ranks(rooms, &ro, &rcam, 1);
    qmc_scene_destroy(rooms);
    enum { P = 3 };
    qmc_gi *g[P];
    /* photons left out, twice, damaged: refused, and the pass ends */
    const int bad[] = {PHOTONS_MISSING, PHOTONS_TWICE, PHOTONS_DAMAGED};
    const qmc_status want[] = {QMC_ERR_STATE, QMC_ERR_STATE, QMC_ERR_PARSE};
    for (int i = 0; i < 3; i++) {
        assert_int_equal(ranks_pass(s, &o, P, bad[i], g), want[i]);
        assert_int_equal(qmc_gi_pass_end(g[0], NULL), want[i]);
        for (int r = 0; r < P; r++)
            qmc_gi_destroy(g[r]);
    }
    /* a step whose sums miss the other ranks' paths, and a sum out of
     * range (as another rank's could arrive) */
    qmc_gi *b = NULL;
    assert_int_equal(qmc_gi_create(&b, s, &o), QMC_OK);
    assert_int_equal(qmc_gi_pass_begin(b), QMC_OK);
    uint64_t first, count;
    int done = 0;
    assert_true(qmc_gi_pass_next(b, &first, &count));
    assert_int_equal(qmc_gi_trace_sums(b, first + count, 1), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_trace_sums(b, first, count / 2), QMC_OK);
    assert_int_equal(qmc_gi_step_end(b, &done), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_trace_sums(b, first + count / 2,
                                       count - count / 2),
                     QMC_OK);
    void *items;
    size_t n, words;
    uint64_t *mask;
    assert_int_equal(qmc_gi_sums_mask(b, &mask, &words), QMC_OK);
    assert_int_equal(qmc_gi_sums_pack(b, mask, words + 1, &items, &n),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_sums_pack(b, NULL, words, &items, &n),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_sums(b, QMC_GI_SUMS_STEP, &items, &n), QMC_OK);
    memset(items, 0xff, 16); /* the first sum saturated */
    assert_int_equal(qmc_gi_step_end(b, &done), QMC_ERR_RANGE);
    assert_true(done);
    assert_int_equal(qmc_gi_pass_end(b, NULL), QMC_ERR_RANGE);
    assert_int_equal(qmc_gi_sums(b, QMC_GI_SUMS_STEP, &items, &n),
                     QMC_ERR_STATE);
    assert_int_equal(qmc_gi_trace_sums(NULL, 0, 1), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_sums(b, QMC_GI_SUMS_STEP, NULL, &n),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_photons_assemble(NULL, NULL, 0),
                     QMC_ERR_INVALID_ARG);
    qmc_gi_destroy(b);
    qmc_scene_destroy(s);
}

/* The k-nearest photon estimates (photon_nearest: the last specular
 * level, and the caustics from their own map) estimate what the fixed
 * ball does: a glossy box renders to the same mean within a few per cent,
 * with fewer outliers between neighbouring pixels. */
static void nearest_photons_match_the_ball(void **state)
{
    (void)state;
    qmc_scene *s = lit_box(0.4, 0.15);
    enum { W = 24, H = 18 };
    double mean[2], rough[2];
    for (int k = 0; k < 2; k++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 30000;
        o.threads = 2;
        o.photon_nearest = k ? 32 : 0;
        qmc_gi *g = simulated(s, &o, NULL);
        float img[W * H * 3];
        qmc_camera cam = camera_at(0.5, 0.02, 0.5, 90);
        assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
        double sum = 0, d = 0;
        for (size_t i = 0; i < W * H * 3; i++) {
            assert_true(isfinite(img[i]) && img[i] >= 0);
            sum += img[i];
            if (i % (W * 3) >= 3) /* the pixel to the left, same channel */
                d += fabs(img[i] - img[i - 3]);
        }
        mean[k] = sum / (W * H * 3);
        rough[k] = d / sum;
        qmc_gi_destroy(g);
    }
    printf("glossy box: mean %.4f (ball) %.4f (32 nearest), roughness "
           "%.4f %.4f\n", mean[0], mean[1], rough[0], rough[1]);
    assert_true(fabs(mean[1] - mean[0]) < 0.05 * mean[0]);
    assert_true(rough[1] < rough[0]);
    qmc_scene_destroy(s);
}

static void bad_arguments(void **state)
{
    (void)state;
    qmc_scene *s = furnace(1);
    qmc_gi *g = (qmc_gi *)1;
    assert_int_equal(qmc_gi_create(NULL, s, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_create(&g, NULL, NULL), QMC_ERR_INVALID_ARG);
    assert_null(g);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.max_depth = 0;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.max_depth = 65;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.eps = NAN;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.dn = 0;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.sampler = (qmc_seq_kind)99;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.indirect = (qmc_gi_indirect)2;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.lamps = (qmc_gi_lamps)2;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.photon_nearest = 4097;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.gather_photons = 0;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    o.gather_photons = 4097;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.gather_radius = -1;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    o.gather_radius = INFINITY;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    qmc_gi_options_default(&o);
    o.sampler = QMC_SEQ_HAMMERSLEY; /* needs a fixed N (eps 0) */
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    o.eps = 0;
    o.max_paths = 1000;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    double L[3];
    assert_int_equal(qmc_gi_element_radiance(g, 0, L), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_simulate(g, NULL), QMC_OK);
    assert_int_equal(qmc_gi_element_radiance(g, 6, L), QMC_ERR_RANGE);
    assert_int_equal(qmc_gi_element_radiance(g, 0, NULL), QMC_ERR_INVALID_ARG);
    qmc_camera cam;
    qmc_camera_default(&cam);
    float px[3];
    assert_int_equal(qmc_gi_render(g, &cam, 0, 1, px), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_render(g, NULL, 1, 1, px), QMC_ERR_INVALID_ARG);
    cam.vh = 180;
    assert_int_equal(qmc_gi_render(g, &cam, 1, 1, px), QMC_ERR_INVALID_ARG);
    qmc_camera_default(&cam);
    cam.vu[0] = 0; cam.vu[1] = 1; cam.vu[2] = 0; /* parallel to vd */
    assert_int_equal(qmc_gi_render(g, &cam, 1, 1, px), QMC_ERR_INVALID_ARG);
    qmc_camera_default(&cam);
    cam.vd[1] = NAN;
    assert_int_equal(qmc_gi_render(g, &cam, 1, 1, px), QMC_ERR_INVALID_ARG);
    qmc_gi_destroy(g);
    qmc_gi_destroy(NULL);
    assert_int_equal(qmc_gi_simulate(NULL, NULL), QMC_ERR_INVALID_ARG);
    qmc_scene_destroy(s);

    /* a scene without an emitter */
    qmc_scene *dark;
    assert_int_equal(qmc_scene_create(&dark, NULL), QMC_OK);
    qmc_material m;
    qmc_material_default(&m);
    m.rho_d[0] = m.rho_d[1] = m.rho_d[2] = 0.5;
    uint32_t id;
    assert_int_equal(qmc_scene_add_material(dark, &m, &id), QMC_OK);
    const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t idx[3] = {0, 1, 2};
    assert_int_equal(qmc_scene_add_triangles(dark, id, tri, NULL, 3, idx, 1,
                                             NULL),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(dark), QMC_OK);
    assert_int_equal(qmc_gi_create(&g, dark, NULL), QMC_ERR_UNSUPPORTED);
    assert_null(g);
    qmc_scene_destroy(dark);
}

/* The step-wise pass of a driver, two parts a step; the first error of
 * trace, replay or step_end (the pass then ends there). *open_step = 1
 * when it stopped inside a step whose sums it had touched. */
static qmc_status stepped_pass(qmc_gi *g, int *open_step)
{
    *open_step = 0;
    qmc_status st = qmc_gi_pass_begin(g);
    uint64_t first, count;
    int done = 0;
    while (st == QMC_OK && !done && qmc_gi_pass_next(g, &first, &count)) {
        uint64_t half = count / 2;
        for (int p = 0; p < 2; p++) {
            void *buf = NULL;
            size_t size = 0;
            st = qmc_gi_trace(g, p ? first + half : first,
                              p ? count - half : half, &buf, &size);
            if (st != QMC_OK)
                return st;
            st = qmc_gi_replay(g, buf, size);
            qmc_gi_trace_free(g, buf);
            *open_step = 1;
            if (st != QMC_OK)
                return st;
        }
        st = qmc_gi_step_end(g, &done);
        if (st != QMC_OK)
            return st;
        *open_step = 0;
    }
    return st;
}

/* Allocation failures in the step-wise pass, the photon maps, the
 * element-free gather, the k-nearest estimates and a band of rows: every
 * call fails cleanly, a pass stopped inside a step is not rendered from,
 * and nothing leaks. */
static void allocation_failures_in_steps(void **state)
{
    (void)state;
    qmc_scene *s = lit_box(0.3, 0.1);
    for (long fail_at = 1;; fail_at++) {
        qmc_test_alloc ta = {0, 0, fail_at};
        qmc_allocator hooks = qmc_test_allocator(&ta);
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 600;
        o.dn = 300;
        o.threads = 1; /* the counting allocator is not thread-safe */
        o.allocator = &hooks;
        o.indirect = QMC_GI_INDIRECT_PHOTONS;
        o.gather_photons = 8;
        o.photon_nearest = 8;
        o.indirect_rays = 9;
        qmc_scene_mesh_options mo; /* the re-meshed copy is the solver's */
        qmc_scene_mesh_options_default(&mo);
        mo.max_edge = 0.5;
        o.mesh = &mo;
        qmc_gi *g = NULL;
        qmc_status st = qmc_gi_create(&g, s, &o);
        int failed = st != QMC_OK;
        if (st == QMC_OK) {
            int open_step;
            qmc_status pass = stepped_pass(g, &open_step);
            assert_true(pass == QMC_OK || pass == QMC_ERR_OUT_OF_MEMORY);
            qmc_gi_report rep;
            memset(&rep, 0, sizeof rep);
            rep.struct_size = sizeof rep;
            qmc_status end = qmc_gi_pass_end(g, &rep);
            if (open_step)
                assert_true(end == QMC_ERR_OUT_OF_MEMORY ||
                            end == QMC_ERR_STATE);
            else
                assert_true(end == QMC_OK || end == QMC_ERR_OUT_OF_MEMORY);
            float px[4 * 2 * 3];
            qmc_camera cam = camera_at(0.5, 0.1, 0.5, 45);
            qmc_status sr = qmc_gi_render_rows(g, &cam, 4, 4, 1, 2, px);
            if (end != QMC_OK || rep.paths == 0) /* nothing to render */
                assert_int_equal(sr, QMC_ERR_STATE);
            else
                assert_true(sr == QMC_OK || sr == QMC_ERR_OUT_OF_MEMORY);
            failed = pass != QMC_OK || end != QMC_OK || sr != QMC_OK;
            qmc_gi_destroy(g);
        } else {
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
        }
        assert_int_equal(ta.live, 0);
        if (!failed && ta.calls < fail_at)
            break;
    }
    qmc_scene_destroy(s);
}

static void allocation_failures_are_clean(void **state)
{
    (void)state;
    qmc_scene *s = furnace(2);
    for (long fail_at = 1;; fail_at++) {
        qmc_test_alloc ta = {0, 0, fail_at};
        qmc_allocator hooks = qmc_test_allocator(&ta);
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 600;
        o.dn = 300;
        o.threads = 1; /* the counting allocator is not thread-safe */
        o.allocator = &hooks;
        qmc_gi *g = NULL;
        qmc_status st = qmc_gi_create(&g, s, &o);
        if (st == QMC_OK) {
            st = qmc_gi_simulate(g, NULL);
            if (st == QMC_OK) {
                float px[4 * 4 * 3];
                qmc_camera cam = camera_at(0.5, 0.1, 0.5, 45);
                st = qmc_gi_render(g, &cam, 4, 4, px);
            }
            qmc_gi_destroy(g);
        }
        assert_true(st == QMC_OK || st == QMC_ERR_OUT_OF_MEMORY);
        assert_int_equal(ta.live, 0);
        if (st == QMC_OK && ta.calls < fail_at)
            break;
    }
    qmc_scene_destroy(s);
}

/* ---- scattering mode and the per-step estimate ------------------------ */

static double *all_estimates(const qmc_gi *g, size_t K)
{
    double *L = malloc(3 * K * sizeof *L);
    assert_non_null(L);
    assert_int_equal(qmc_gi_estimate_get(g, L, K), QMC_OK);
    return L;
}

/* On a diffuse surface the Ward sampler draws the cosine direction with
 * the same inversion (cos^2 theta = 1 - u0) and the weight rho_d, which is
 * pi f: both modes give the same furnace, to rounding. A wrong direction
 * map or weight in the cosine mode changes the per-element values at
 * the 1e-2 level. */
static void cosine_scatter_equals_brdf_on_diffuse(void **state)
{
    (void)state;
    qmc_scene *s = furnace(3);
    const size_t K = 54;
    double *L[2];
    for (int mode = 0; mode < 2; mode++) {
        qmc_gi_options o = fixed_options(QMC_SEQ_SOBOL, 4, 8000);
        o.scatter = mode ? QMC_GI_SCATTER_COSINE : QMC_GI_SCATTER_BRDF;
        qmc_gi *g = simulated(s, &o, NULL);
        L[mode] = all_estimates(g, K);
        qmc_gi_destroy(g);
    }
    for (size_t i = 0; i < 3 * K; i++)
        assert_true(fabs(L[0][i] - L[1][i]) < 1e-9);
    free(L[0]);
    free(L[1]);
    qmc_scene_destroy(s);
}

/* Glossy walls: both modes estimate the same L_Ak (the weights are f cos
 * / pdf for their own pdf), and sampling only the cosine term has the
 * larger spread over scrambling seeds for a peaked lobe (the paper's
 * "inv." rows). Tolerance: 5 standard errors of the difference, from the
 * seeds themselves. */
static void cosine_scatter_is_unbiased_and_noisier(void **state)
{
    (void)state;
    qmc_scene *s = lit_box(0.4, 0.25);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
    const size_t K = info.element_count;
    enum { SEEDS = 6 };
    double mean[2] = {0, 0}, var[2] = {0, 0}, spread[2] = {0, 0};
    double *first[2] = {NULL, NULL};
    for (int mode = 0; mode < 2; mode++) {
        double tot[SEEDS];
        double **runs = malloc(SEEDS * sizeof *runs);
        for (int seed = 0; seed < SEEDS; seed++) {
            qmc_gi_options o;
            qmc_gi_options_default(&o);
            o.sampler = QMC_SEQ_SOBOL;
            o.scramble = QMC_SCRAMBLE_OWEN;
            o.seed = (uint64_t)seed + 1;
            o.eps = 0;
            o.max_paths = 16384;
            o.dn = 4096;
            o.threads = 2;
            o.scatter = mode ? QMC_GI_SCATTER_COSINE : QMC_GI_SCATTER_BRDF;
            qmc_gi *g = simulated(s, &o, NULL);
            runs[seed] = all_estimates(g, K);
            tot[seed] = 0;
            for (size_t k = 0; k < K; k++)
                tot[seed] += runs[seed][3 * k] *
                             qmc_scene_element_get(s, k)->area;
            mean[mode] += tot[seed] / SEEDS;
            qmc_gi_destroy(g);
        }
        for (int seed = 0; seed < SEEDS; seed++)
            var[mode] += (tot[seed] - mean[mode]) * (tot[seed] - mean[mode]) /
                         (SEEDS - 1);
        /* per-element spread over the seeds, summed over the elements */
        for (size_t k = 0; k < K; k++) {
            double m = 0, v = 0;
            for (int seed = 0; seed < SEEDS; seed++)
                m += runs[seed][3 * k] / SEEDS;
            for (int seed = 0; seed < SEEDS; seed++)
                v += (runs[seed][3 * k] - m) * (runs[seed][3 * k] - m);
            spread[mode] += v;
        }
        first[mode] = runs[0];
        for (int seed = 1; seed < SEEDS; seed++)
            free(runs[seed]);
        free(runs);
    }
    double se = sqrt((var[0] + var[1]) / SEEDS);
    printf("glossy box: total L|A| brdf %.5f (sd %.2g), cosine %.5f "
           "(sd %.2g); element spread brdf %.3g, cosine %.3g\n",
           mean[0], sqrt(var[0]), mean[1], sqrt(var[1]), spread[0],
           spread[1]);
    assert_true(fabs(mean[0] - mean[1]) < 5 * se + 1e-6 * mean[0]);
    assert_true(spread[1] > spread[0]);
    free(first[0]);
    free(first[1]);
    qmc_scene_destroy(s);
}

typedef struct step_probe {
    qmc_gi *g;
    size_t K;
    uint64_t at;       /* record the estimate after this many paths */
    double *L;
    int calls;
    qmc_status st;
} step_probe;

static int probe_progress(void *user, int phase, uint64_t done,
                          uint64_t total)
{
    step_probe *p = user;
    (void)total;
    if (phase == 0) {
        p->calls++;
        if (done == p->at)
            p->st = qmc_gi_estimate_get(p->g, p->L, p->K);
    }
    return 0;
}

/* The estimate read in the progress callback after n paths is the one a
 * pass of exactly n paths ends with (paths come from their index). */
static void estimate_inside_progress(void **state)
{
    (void)state;
    qmc_scene *s = furnace(2);
    const size_t K = 24;
    double L[3 * 24], ref[3 * 24];
    step_probe p = {NULL, K, 3000, L, 0, QMC_ERR_INTERNAL};
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = QMC_SEQ_HALTON;
    o.eps = 0;
    o.max_paths = 5000;
    o.dn = 1000;
    o.threads = 2;
    o.progress = probe_progress;
    o.progress_user = &p;
    assert_int_equal(qmc_gi_create(&p.g, s, &o), QMC_OK);
    assert_int_equal(qmc_gi_estimate_get(p.g, L, K), QMC_ERR_STATE);
    assert_int_equal(qmc_gi_simulate(p.g, NULL), QMC_OK);
    assert_int_equal(p.calls, 5);
    assert_int_equal(p.st, QMC_OK);
    /* after the pass: the same as qmc_gi_element_radiance */
    assert_int_equal(qmc_gi_estimate_get(p.g, ref, K), QMC_OK);
    for (size_t k = 0; k < K; k++) {
        double e[3];
        assert_int_equal(qmc_gi_element_radiance(p.g, k, e), QMC_OK);
        assert_memory_equal(e, ref + 3 * k, sizeof e);
    }
    assert_int_equal(qmc_gi_estimate_get(p.g, ref, K - 1),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_estimate_get(p.g, NULL, K), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_gi_estimate_get(NULL, ref, K), QMC_ERR_INVALID_ARG);
    qmc_gi_destroy(p.g);

    o.progress = NULL;
    o.max_paths = 3000;
    qmc_gi *g = simulated(s, &o, NULL);
    assert_int_equal(qmc_gi_estimate_get(g, ref, K), QMC_OK);
    assert_memory_equal(L, ref, sizeof L);
    qmc_gi_destroy(g);

    qmc_gi_options_default(&o);
    o.scatter = (qmc_gi_scatter)7;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_ERR_INVALID_ARG);
    assert_null(g);
    qmc_scene_destroy(s);
}

/* Cosine sampling of the shared cube's sharp lobes (alpha 0.004) gives
 * path weights that overflow the photons' float range; the pass must
 * still succeed with finite L_Ak. Skipped when the shared scenes are
 * absent. */
static void cosine_scatter_sharp_lobes_stay_finite(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/scenes/renderpark/cube.mgf",
             QMC_SHARED_DIR);
    FILE *f = fopen(path, "rb");
    if (!f)
        skip();
    fclose(f);
    qmc_scene *s;
    assert_int_equal(qmc_scene_load_mgf(&s, path, NULL), QMC_OK);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = QMC_SEQ_HALTON;
    o.scatter = QMC_GI_SCATTER_COSINE;
    o.eps = 0;
    o.max_paths = 24000;
    o.dn = 1000;
    qmc_gi *g = simulated(s, &o, NULL);
    double *L = all_estimates(g, info.element_count);
    for (size_t i = 0; i < 3 * info.element_count; i++)
        assert_true(isfinite(L[i]) && L[i] >= 0);
    free(L);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* Add the faces of the axis box lo..hi as one-element faces whose
 * normals point outwards (sign = +1) or inwards (sign = -1), but for face
 * 2 * axis + side where bit (2 * axis + side) of `skip` is set. */
static void add_box_faces(qmc_scene *s, uint32_t mat, const float lo[3],
                          const float hi[3], float sign, unsigned skip)
{
    for (int axis = 0; axis < 3; axis++) {
        for (int side = 0; side < 2; side++) {
            if ((skip >> (2 * axis + side)) & 1u)
                continue;
            int u = (axis + 1) % 3, v = (axis + 2) % 3;
            float q[12];
            const float cu[4] = {lo[u], hi[u], hi[u], lo[u]};
            const float cv[4] = {lo[v], lo[v], hi[v], hi[v]};
            for (int k = 0; k < 4; k++) {
                q[3 * k + axis] = side ? hi[axis] : lo[axis];
                q[3 * k + u] = cu[k];
                q[3 * k + v] = cv[k];
            }
            /* (u, v, axis) is right-handed: this order faces +axis */
            float want = (side ? 1.0f : -1.0f) * sign;
            if (want < 0) { /* reverse the loop */
                for (int c = 0; c < 3; c++) {
                    float t = q[3 + c];
                    q[3 + c] = q[9 + c];
                    q[9 + c] = t;
                }
            }
            assert_int_equal(qmc_scene_add_polygon(s, mat, q, NULL, 4, NULL, 0),
                             QMC_OK);
        }
    }
}

static void add_box(qmc_scene *s, uint32_t mat, const float lo[3],
                    const float hi[3], float sign)
{
    add_box_faces(s, mat, lo, hi, sign, 0);
}

/* A new scene with the furnace's material: one-sided, emitting 1/2 and
 * reflecting 1/2 (the default is two-sided: the outside would emit too). */
static uint32_t furnace_material(qmc_scene **s)
{
    assert_int_equal(qmc_scene_create(s, NULL), QMC_OK);
    qmc_material m;
    qmc_material_default(&m);
    for (int c = 0; c < 3; c++) {
        m.rho_d[c] = 0.5;
        m.emission[c] = 0.5;
    }
    m.sides = 1;
    uint32_t id;
    assert_int_equal(qmc_scene_add_material(*s, &m, &id), QMC_OK);
    return id;
}

/* The furnace's solution does not depend on the geometry: the unit cube
 * with two floating blocks inside, every face emitting 1/2 and reflecting
 * 1/2, still has L = 1 everywhere (and L0 (1 - rho^(M+1)) / (1 - rho)
 * with M hits per path, exactly in the area-weighted mean). */
static void furnace_with_blocks(void **state)
{
    (void)state;
    qmc_scene *s;
    uint32_t id = furnace_material(&s);
    const float room_lo[3] = {0, 0, 0}, room_hi[3] = {1, 1, 1};
    const float a_lo[3] = {0.15f, 0.2f, 0.1f}, a_hi[3] = {0.45f, 0.5f, 0.7f};
    const float b_lo[3] = {0.55f, 0.5f, 0.1f}, b_hi[3] = {0.85f, 0.8f, 0.4f};
    add_box(s, id, room_lo, room_hi, -1);
    add_box(s, id, a_lo, a_hi, 1);
    add_box(s, id, b_lo, b_hi, 1);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    qmc_scene_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
    assert_int_equal(info.element_count, 18);
    for (unsigned M = 2; M <= 3; M++) {
        qmc_gi_options o = fixed_options(QMC_SEQ_SOBOL, M, 20000);
        qmc_gi_report rep;
        qmc_gi *g = simulated(s, &o, &rep);
        /* Nothing escapes, not even path 0, which QMC point 0 starts
         * exactly at a corner of the room along an edge of the scene's
         * bounding box (a ray lying in the box's boundary planes). */
        uint64_t all = 20000 * (uint64_t)M;
        assert_int_equal(rep.hits, all);
        double expected = 1.0 - pow(0.5, M + 1);
        errors e = element_errors(s, g, expected);
        printf("furnace with blocks M=%u: %llu of %llu hits, mean %.9f "
               "Delta_w %.5f max %.5f\n",
               M, (unsigned long long)rep.hits, (unsigned long long)all,
               e.mean, e.rms, e.max);
        assert_true(fabs(e.mean - expected) < 1e-8);
        assert_true(e.max < 0.06);
        qmc_gi_destroy(g);
    }
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.eps = 0;
    o.max_paths = 40000;
    o.threads = 2;
    qmc_gi *g = simulated(s, &o, NULL);
    errors e = element_errors(s, g, 1.0);
    printf("furnace with blocks RR: mean %.5f Delta_w %.5f max %.5f\n", e.mean,
           e.rms, e.max);
    assert_true(fabs(e.mean - 1.0) < 5 * sqrt(2.0 / 40000) / 2 + 1e-3);
    assert_true(e.max < 0.08);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* A block standing on the floor of the furnace: the floor under it gets
 * no light, and around it L = 1 as everywhere. The floor is one element
 * whose mean over its whole area is therefore 1 - 1/4 (1 - 1/2) = 0.875
 * (the block's footprint is a quarter of it; emission 1/2 everywhere);
 * the mean over the part light reaches, which reachable_area gives, is
 * 1. The footprint [1/4, 3/4]^2 follows the cell lines of the floor's
 * triangles exactly, so nothing but noise is left. */
static void furnace_block_on_the_floor(void **state)
{
    (void)state;
    qmc_scene *s;
    uint32_t id = furnace_material(&s);
    const float room_lo[3] = {0, 0, 0}, room_hi[3] = {1, 1, 1};
    const float lo[3] = {0.25f, 0, 0.25f}, hi[3] = {0.75f, 0.5f, 0.75f};
    add_box(s, id, room_lo, room_hi, -1);
    add_box_faces(s, id, lo, hi, 1, 1u << 2); /* no bottom (-y) */
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    const size_t floor = 2; /* face 2 * axis y + side 0 */
    const qmc_scene_element *fe = qmc_scene_element_get(s, floor);
    assert_non_null(fe);
    assert_true(fabs(fe->area - 1.0) < 1e-6);
    double got[2];
    for (int reach = 0; reach < 2; reach++) {
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 200000;
        o.threads = 2;
        o.reachable_area = reach;
        qmc_gi *g = simulated(s, &o, NULL);
        double rgb[3];
        assert_int_equal(qmc_gi_element_radiance(g, floor, rgb), QMC_OK);
        got[reach] = (rgb[0] + rgb[1] + rgb[2]) / 3;
        /* a wall, which nothing covers, is the same either way */
        double wall[3];
        assert_int_equal(qmc_gi_element_radiance(g, 0, wall), QMC_OK);
        assert_true(fabs((wall[0] + wall[1] + wall[2]) / 3 - 1.0) < 0.03);
        qmc_gi_destroy(g);
    }
    printf("block on the furnace's floor: floor %.4f over its area, "
           "%.4f over the part light reaches\n", got[0], got[1]);
    assert_true(fabs(got[0] - 0.875) < 0.03);
    assert_true(fabs(got[1] - 1.0) < 0.03);
    qmc_scene_destroy(s);
}

/* A thin two-sided pane that reflects 1/4 diffusely, lets 1/4 through and
 * emits 1/2 inside the furnace: every direction still sees radiance 1,
 * so the walls stay at L = 1; the pane's L0 + L_Ak holds its diffuse part
 * only, 1/2 + 1/4 (what it lets through is directional, not in L_Ak).
 * Were the transmitted quarter lost, the walls would sit below 1. */
static void furnace_with_a_pane(void **state)
{
    (void)state;
    qmc_scene *s;
    assert_int_equal(qmc_scene_create(&s, NULL), QMC_OK);
    qmc_material wall, pane;
    qmc_material_default(&wall);
    qmc_material_default(&pane);
    for (int c = 0; c < 3; c++) {
        wall.rho_d[c] = 0.5;
        wall.emission[c] = 0.5;
        pane.rho_d[c] = 0.25;
        pane.tau_s[c] = 0.25;
        pane.emission[c] = 0.5;
    }
    wall.sides = 1;
    pane.sides = 2;
    uint32_t mw, mp;
    assert_int_equal(qmc_scene_add_material(s, &wall, &mw), QMC_OK);
    assert_int_equal(qmc_scene_add_material(s, &pane, &mp), QMC_OK);
    const float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    add_box(s, mw, lo, hi, -1);
    const float quad[12] = {0.5f, 0.1f, 0.1f, 0.5f, 0.9f, 0.1f,
                            0.5f, 0.9f, 0.9f, 0.5f, 0.1f, 0.9f};
    assert_int_equal(qmc_scene_add_polygon(s, mp, quad, NULL, 4, NULL, 0),
                     QMC_OK);
    assert_int_equal(qmc_scene_finish(s), QMC_OK);
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.sampler = QMC_SEQ_SOBOL;
    o.eps = 0;
    o.max_paths = 60000;
    o.threads = 2;
    qmc_gi *g;
    assert_int_equal(qmc_gi_create(&g, s, &o), QMC_OK);
    assert_true(qmc_gi_effects(g) & QMC_GI_TRANSMISSION);
    assert_int_equal(qmc_gi_simulate(g, NULL), QMC_OK);
    double walls = 0, wall_area = 0, worst = 0;
    for (size_t k = 0; k < 7; k++) {
        double L[3];
        assert_int_equal(qmc_gi_element_radiance(g, k, L), QMC_OK);
        double A = qmc_scene_element_get(s, k)->area;
        if (k < 6) {
            walls += A * L[0];
            wall_area += A;
            if (fabs(L[0] - 1.0) > worst)
                worst = fabs(L[0] - 1.0);
        } else {
            double B[3];
            assert_int_equal(qmc_gi_element_side_radiance(g, k, 1, B), QMC_OK);
            printf("pane: front %.4f back %.4f (expected 0.75)\n", L[0], B[0]);
            assert_true(fabs(L[0] - 0.75) < 0.03);
            assert_true(fabs(B[0] - 0.75) < 0.03);
        }
    }
    walls /= wall_area;
    printf("furnace with a pane: walls mean %.4f, worst %.4f\n", walls, worst);
    assert_true(fabs(walls - 1.0) < 0.01);
    assert_true(worst < 0.05);
    /* the render sees 1 everywhere, the pane included */
    qmc_camera cam;
    qmc_camera_default(&cam);
    cam.vp[0] = 0.1; cam.vp[1] = 0.5; cam.vp[2] = 0.5;
    cam.vd[0] = 1; cam.vd[1] = 0; cam.vd[2] = 0;
    cam.vh = 90;
    cam.vv = 0;
    enum { W = 24, H = 24 };
    float img[W * H * 3];
    assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
    double sum = 0;
    for (size_t i = 0; i < sizeof img / sizeof img[0]; i++) {
        assert_true(isfinite(img[i]) && img[i] >= 0);
        sum += img[i];
    }
    printf("furnace with a pane: render mean %.4f\n", sum / (W * H * 3));
    assert_true(fabs(sum / (W * H * 3) - 1.0) < 0.05);
    qmc_gi_destroy(g);
    qmc_scene_destroy(s);
}

/* The shared real scenes (when present) simulate and render without a
 * NaN, an Inf or a negative pixel. */
static void shared_scenes_render_finite(void **state)
{
    (void)state;
    const char *scenes[] = {"renderpark/cube.mgf", "renderpark/corridor.mgf",
                            "renderpark/office3/office.mgf",
                            "renderpark/soda.mgf",
                            "renderpark/hospital/main.mgf",
                            "cornell/cbox.mgf"};
    int found = 0;
    for (size_t i = 0; i < sizeof scenes / sizeof scenes[0]; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/scenes/%s", QMC_SHARED_DIR, scenes[i]);
        FILE *f = fopen(path, "rb");
        if (!f)
            continue;
        fclose(f);
        found++;
        qmc_scene *s;
        qmc_error_info err;
        assert_int_equal(qmc_scene_load_mgf(&s, path, &err), QMC_OK);
        qmc_scene_info info;
        memset(&info, 0, sizeof info);
        info.struct_size = sizeof info;
        assert_int_equal(qmc_scene_get_info(s, &info), QMC_OK);
        qmc_gi_options o;
        qmc_gi_options_default(&o);
        o.eps = 0;
        o.max_paths = 5000;
        o.dn = 2500;
        o.samples_per_pixel = 1;
        o.indirect_rays = 18;
        qmc_gi_report rep;
        qmc_gi *g = simulated(s, &o, &rep);
        for (size_t k = 0; k < info.element_count; k++) {
            double L[3];
            assert_int_equal(qmc_gi_element_radiance(g, k, L), QMC_OK);
            for (int c = 0; c < 3; c++)
                assert_true(isfinite(L[c]) && L[c] >= 0);
        }
        /* from the centre of the bounds, along the six axis directions */
        enum { W = 12, H = 12 };
        float img[W * H * 3];
        for (int axis = 0; axis < 6; axis++) {
            qmc_camera cam;
            qmc_camera_default(&cam);
            for (int k = 0; k < 3; k++)
                cam.vp[k] = 0.5 * ((double)info.bounds_min[k] +
                                   info.bounds_max[k]);
            memset(cam.vd, 0, sizeof cam.vd);
            cam.vd[axis / 2] = axis % 2 ? -1 : 1;
            memset(cam.vu, 0, sizeof cam.vu);
            cam.vu[(axis / 2 + 1) % 3] = 1;
            cam.vh = 90;
            cam.vv = 0;
            assert_int_equal(qmc_gi_render(g, &cam, W, H, img), QMC_OK);
            for (size_t p = 0; p < sizeof img / sizeof img[0]; p++)
                assert_true(isfinite(img[p]) && img[p] >= 0);
        }
        printf("%-30s %7zu elements %4zu emitters: %llu rays, %llu photons\n",
               scenes[i], info.element_count, info.emitter_count,
               (unsigned long long)rep.rays, (unsigned long long)rep.photons);
        qmc_gi_destroy(g);
        qmc_scene_destroy(s);
    }
    if (!found)
        skip();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(furnace_fixed_depth),
        cmocka_unit_test(furnace_russian_roulette),
        cmocka_unit_test(adaptive_termination),
        cmocka_unit_test(furnace_at_four_resolutions),
        cmocka_unit_test(threads_do_not_change_results),
        cmocka_unit_test(furnace_render_is_one),
        cmocka_unit_test(furnace_render_is_one_without_elements),
        cmocka_unit_test(effects_follow_the_materials),
        cmocka_unit_test(parts_equal_the_whole),
        cmocka_unit_test(ranks_equal_the_whole),
        cmocka_unit_test(guided_lamps_are_unbiased_and_quieter),
        cmocka_unit_test(clear_pane_changes_nothing),
        cmocka_unit_test(nearest_photons_match_the_ball),
        cmocka_unit_test(bad_arguments),
        cmocka_unit_test(allocation_failures_are_clean),
        cmocka_unit_test(allocation_failures_in_steps),
        cmocka_unit_test(cosine_scatter_equals_brdf_on_diffuse),
        cmocka_unit_test(cosine_scatter_is_unbiased_and_noisier),
        cmocka_unit_test(estimate_inside_progress),
        cmocka_unit_test(cosine_scatter_sharp_lobes_stay_finite),
        cmocka_unit_test(furnace_with_blocks),
        cmocka_unit_test(furnace_block_on_the_floor),
        cmocka_unit_test(furnace_with_a_pane),
        cmocka_unit_test(shared_scenes_render_finite),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
