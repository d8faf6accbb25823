/*
 * qmcgi-render: render an MGF scene with the paper's solver or a path tracer.
 *
 *   qmcgi-render SCENE.{mgf,obj,ply} -o OUT.{png,hdr,pfm,exr} [OPTIONS]
 *
 * `qmcgi-render --help` lists every option with its meaning and default
 * (the table is in render_cli.h; docs/gi.md has the guide). View options
 * as in Radiance's rpict; without them the view is chosen from the scene
 * and printed. The .hdr output is Radiance RGBE (linear); .png is tone
 * mapped to sRGB (needs libpng at build time).
 *
 * The image is rendered by passes (qmc_gi_render_progressive) until its
 * estimated relative RMSE is at most --target-error (default 0.02), or
 * --time seconds have passed, or --passes passes (default 256) have run.
 * --single-pass renders once with the fixed randomisation of
 * qmc_gi_render (as qmcgi-render-mpi does), without an estimate.
 * Exit status: 0 success, 1 failure, 2 usage error.
 *
 * Modules: gi image scene bsp seq
 */
#define _POSIX_C_SOURCE 200809L
#include "render_cli.h"

int main(int argc, char **argv)
{
    const char *prog = "qmcgi-render";
    render_args a;
    int rc = parse_args(argc, argv, prog, &a);
    if (rc >= 0)
        return rc;
    view_scene vs;
    qmc_scene *scene = load_scene(&a, prog, 1, &vs);
    if (!scene)
        return 1;
    if (a.dry_run) {
        fprintf(stderr, "%s: %s: %zu triangles, %zu elements, %zu emitters, "
                        "%zu warnings; not rendered (--dry-run)\n",
                prog, a.scene_path, a.triangles, a.scene_elements,
                a.emitters, a.warnings);
        qmc_bsp_destroy(vs.bsp);
        qmc_scene_destroy(scene);
        return 0;
    }
    qmc_gi *g = create_solver(&a, scene, 1, prog);
    if (!g) {
        qmc_bsp_destroy(vs.bsp);
        qmc_scene_destroy(scene);
        return 1;
    }
    const uint32_t w = (uint32_t)a.w, h = (uint32_t)a.h;
    qmc_gi_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    qmc_gi_image_report ir;
    memset(&ir, 0, sizeof ir);
    ir.struct_size = sizeof ir;
    qmc_image *img = NULL;
    float *err = NULL;
    qmc_status st = qmc_image_create(&img, w, h, NULL);
    if (st == QMC_OK && a.single_pass) {
        if (a.method == QMC_GI_METHOD_SOLVER)
            st = qmc_gi_simulate(g, &rep);
        if (st == QMC_OK)
            st = qmc_gi_render(g, &a.cam, w, h, qmc_image_data(img));
    } else if (st == QMC_OK) {
        if (a.error_image && !(err = malloc((size_t)w * h * 3 * sizeof *err)))
            st = QMC_ERR_OUT_OF_MEMORY;
        if (st == QMC_OK)
            st = qmc_gi_render_progressive(g, &a.cam, w, h,
                                           qmc_image_data(img), err, &ir);
        if (isatty(fileno(stderr)))
            fputc('\n', stderr);
        qmc_gi_report_get(g, &rep);
    }
    rc = 0;
    if (st == QMC_OK && !measure_image(&a, &vs, img))
        st = QMC_ERR_OUT_OF_MEMORY;
    if (st != QMC_OK) {
        fprintf(stderr, "%s: %s\n", prog, qmc_status_string(st));
        rc = 1;
    } else if (!write_image(&a, img, prog) ||
               (err && !write_error_image(a.error_image, w, h, err, prog))) {
        rc = 1;
    }
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    qmc_gi_render_stats_get(g, &rs);
    if (rc == 0 && a.report &&
        !write_report(a.report, &a, g, &rep, &rs, NULL, a.single_pass ? NULL : &ir,
                      a.method)) {
        fprintf(stderr, "%s: cannot write %s\n", prog, a.report);
        rc = 1;
    }
    if (rc == 0 && a.single_pass)
        fprintf(stderr,
                "%s: %zu elements, %llu paths (%s), %.2f s particles, "
                "%.2f s render -> %s\n",
                prog, rep.elements, (unsigned long long)rep.paths,
                rep.converged ? "converged" : "budget",
                rep.seconds_paths + rep.seconds_reduce + rep.seconds_balance,
                rs.seconds_total, a.out);
    else if (rc == 0)
        fprintf(stderr,
                "%s: %s, %zu elements, %u passes, estimated error %.2f %%, "
                "%.2f s -> %s\n",
                prog, a.method == QMC_GI_METHOD_PATH ? "path tracer" : "solver",
                rep.elements, ir.passes, 100.0 * ir.estimated_rmse, ir.seconds,
                a.out);
    free(err);
    qmc_image_destroy(img);
    qmc_gi_destroy(g);
    qmc_bsp_destroy(vs.bsp);
    qmc_scene_destroy(scene);
    return rc;
}
