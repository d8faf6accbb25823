/*
 * view_coverage: the share of the pixels of a view that see geometry, as
 * the renderer's own camera rays find it (qmc_gi_pick through each pixel
 * centre), for checking the view qmcgi-render chooses. A scene without a
 * light source has no solver; its rays are then cast here through the
 * ray caster, with rpict's pinhole model.
 *
 *   view_coverage SCENE.mgf W H -vp X Y Z -vd X Y Z -vu X Y Z -vh A -vv B
 *
 * Prints the share (0..1, %.6f). Exit status 0, 1 on failure, 2 on a
 * usage error.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <qmcgi/bsp.h>
#include <qmcgi/gi.h>
#include <qmcgi/scene.h>

static int vec(char **argv, double *out)
{
    for (int k = 0; k < 3; k++) {
        char *end;
        out[k] = strtod(argv[k], &end);
        if (*end || end == argv[k])
            return 0;
    }
    return 1;
}

/* rpict's ray through (px, py) of a w x h image. */
static void pinhole(const qmc_camera *c, unsigned w, unsigned h, double px,
                    double py, float dir[3])
{
    const double pi = 3.14159265358979323846;
    double d[3], r[3], u[3], n = 0;
    for (int k = 0; k < 3; k++)
        n += c->vd[k] * c->vd[k];
    for (int k = 0; k < 3; k++)
        d[k] = c->vd[k] / sqrt(n);
    r[0] = d[1] * c->vu[2] - d[2] * c->vu[1];
    r[1] = d[2] * c->vu[0] - d[0] * c->vu[2];
    r[2] = d[0] * c->vu[1] - d[1] * c->vu[0];
    n = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (int k = 0; k < 3; k++)
        r[k] /= n;
    u[0] = r[1] * d[2] - r[2] * d[1];
    u[1] = r[2] * d[0] - r[0] * d[2];
    u[2] = r[0] * d[1] - r[1] * d[0];
    double sx = px / w - 0.5, sy = 0.5 - py / h;
    double tx = 2 * tan(c->vh * pi / 360), ty = 2 * tan(c->vv * pi / 360);
    double v[3];
    n = 0;
    for (int k = 0; k < 3; k++) {
        v[k] = d[k] + sx * tx * r[k] + sy * ty * u[k];
        n += v[k] * v[k];
    }
    for (int k = 0; k < 3; k++)
        dir[k] = (float)(v[k] / sqrt(n));
}

int main(int argc, char **argv)
{
    qmc_camera cam;
    qmc_camera_default(&cam);
    if (argc != 20 || strcmp(argv[4], "-vp") || strcmp(argv[8], "-vd") ||
        strcmp(argv[12], "-vu") || strcmp(argv[16], "-vh") ||
        strcmp(argv[18], "-vv") || !vec(argv + 5, cam.vp) ||
        !vec(argv + 9, cam.vd) || !vec(argv + 13, cam.vu)) {
        fputs("usage: view_coverage SCENE W H -vp X Y Z -vd X Y Z "
              "-vu X Y Z -vh A -vv B\n",
              stderr);
        return 2;
    }
    unsigned w = (unsigned)atoi(argv[2]), h = (unsigned)atoi(argv[3]);
    cam.vh = atof(argv[17]);
    cam.vv = atof(argv[19]);
    if (w == 0 || h == 0 || w > 4096 || h > 4096)
        return 2;
    qmc_scene *s = NULL;
    qmc_error_info err;
    if (qmc_scene_load_mgf(&s, argv[1], &err) != QMC_OK) {
        fprintf(stderr, "view_coverage: %s: %s\n", argv[1], err.message);
        return 1;
    }
    qmc_gi *g = NULL;
    qmc_bsp *t = NULL;
    qmc_gi_options o;
    qmc_gi_options_default(&o);
    o.threads = 1;
    if (qmc_scene_emitter_count(s) > 0) {
        if (qmc_gi_create(&g, s, &o) != QMC_OK) {
            qmc_scene_destroy(s);
            return 1;
        }
    } else {
        size_t nv, nt;
        const float *xyz = qmc_scene_vertices(s, &nv);
        const uint32_t *tri = qmc_scene_triangles(s, &nt);
        if (qmc_bsp_create(&t, xyz, nv, tri, nt, NULL) != QMC_OK) {
            qmc_scene_destroy(s);
            return 1;
        }
    }
    size_t seen = 0;
    int rc = 0;
    for (unsigned y = 0; y < h && rc == 0; y++)
        for (unsigned x = 0; x < w; x++) {
            if (g) {
                uint32_t e = UINT32_MAX;
                if (qmc_gi_pick(g, &cam, w, h, x + 0.5, y + 0.5, &e, NULL) !=
                    QMC_OK) {
                    fputs("view_coverage: the view is degenerate\n", stderr);
                    rc = 1;
                    break;
                }
                seen += e != UINT32_MAX;
            } else {
                qmc_ray r;
                for (int k = 0; k < 3; k++)
                    r.org[k] = (float)cam.vp[k];
                pinhole(&cam, w, h, x + 0.5, y + 0.5, r.dir);
                r.tnear = 0;
                r.tfar = INFINITY;
                qmc_hit hit;
                seen += (size_t)qmc_bsp_intersect(t, &r, &hit);
            }
        }
    if (rc == 0)
        printf("%.6f\n", (double)seen / ((double)w * h));
    qmc_gi_destroy(g);
    qmc_bsp_destroy(t);
    qmc_scene_destroy(s);
    return rc;
}
