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
#include "render_cli.h"

int main(int argc, char **argv)
{
    const char *prog = "qmcgi-render";
    render_args a;
    int rc = parse_args(argc, argv, prog, &a);
    if (rc >= 0)
        return rc;
    qmc_scene *scene = load_scene(&a, prog);
    if (!scene)
        return 1;
    qmc_gi *g = create_solver(&a, scene, 1, prog);
    if (!g) {
        qmc_scene_destroy(scene);
        return 1;
    }
    qmc_gi_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    qmc_image *img = NULL;
    qmc_status st = qmc_gi_simulate(g, &rep);
    if (st == QMC_OK)
        st = qmc_image_create(&img, (uint32_t)a.w, (uint32_t)a.h, NULL);
    if (st == QMC_OK)
        st = qmc_gi_render(g, &a.cam, (uint32_t)a.w, (uint32_t)a.h,
                           qmc_image_data(img));
    rc = 0;
    if (st != QMC_OK) {
        fprintf(stderr, "%s: %s\n", prog, qmc_status_string(st));
        rc = 1;
    } else if (!write_image(&a, img, prog)) {
        rc = 1;
    }
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    qmc_gi_render_stats_get(g, &rs);
    if (rc == 0 && a.report && !write_report(a.report, g, &rep, &rs, 1)) {
        fprintf(stderr, "%s: cannot write %s\n", prog, a.report);
        rc = 1;
    }
    if (rc == 0)
        fprintf(stderr,
                "%s: %zu elements, %llu paths (%s), %.2f s particles, "
                "%.2f s render -> %s\n",
                prog, rep.elements, (unsigned long long)rep.paths,
                rep.converged ? "converged" : "budget",
                rep.seconds_paths + rep.seconds_reduce + rep.seconds_balance,
                rs.seconds_total, a.out);
    qmc_image_destroy(img);
    qmc_gi_destroy(g);
    qmc_scene_destroy(scene);
    return rc;
}
