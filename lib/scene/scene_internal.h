/*
 * Private declarations of the scene module. Not installed.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_SCENE_INTERNAL_H
#define QMCGI_SCENE_INTERNAL_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "common/internal.h"
#include "qmcgi/scene.h"

struct qmc_scene {
    qmc__alloc alloc;
    qmc_scene_options opt;
    int finished;
    float *xyz, *nrm;
    size_t nv, cap_v;
    uint32_t *tri, *tri_elem;
    size_t nt, cap_t;
    qmc_scene_element *elem;
    size_t ne, cap_e;
    qmc_material *mat;
    size_t nm, cap_m;
    qmc_scene_emitter *emit;
    size_t nemit;
    qmc_error_info *warn;
    size_t nwarn_kept, nwarn_total, cap_warn;
    qmc_scene_info info;
    /* where the loader is, for warnings raised while adding geometry */
    const char *loc_file;
    unsigned long loc_line, loc_col;
    /* scratch for triangulation, reused between faces */
    uint32_t *scratch_tri;
    size_t cap_scratch_tri;
    void *scratch;
    size_t cap_scratch;
};

/* Grow *data (of *cap elements of `elem` bytes) to hold `need` elements.
 * Returns 0 on success, -1 on overflow or allocation failure (then *data
 * is unchanged). */
int qmc__grow(const qmc__alloc *a, void **data, size_t *cap, size_t need,
              size_t elem, size_t used);

/* Record a warning at the scene's current location (or the one given). */
void qmc__scene_warn(qmc_scene *s, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void qmc__scene_warn_at(qmc_scene *s, const char *file, unsigned long line,
                        unsigned long col, const char *fmt, va_list ap);

/* Add one planar polygon with holes as one element. pts: (n + sum of
 * hole_counts) * 3 doubles; nrm NULL or the same number of normals.
 * Degenerate polygons are dropped with a warning (QMC_OK). reverse != 0
 * reverses every loop (mirroring transforms). */
qmc_status qmc__scene_add_face(qmc_scene *s, uint32_t material,
                               const double *pts, const double *nrm, size_t n,
                               const size_t *hole_counts, size_t nholes);

/* Add the quad c (4 points, 12 doubles, counter-clockwise) as an nu x nv
 * grid of elements of two triangles each, sharing vertices; nrm NULL or
 * 4 corner normals (interpolated). Errors: QMC_ERR_RANGE,
 * QMC_ERR_OUT_OF_MEMORY (the scene may then hold part of the grid only
 * when some vertices were added: callers treat OOM as fatal). */
qmc_status qmc__scene_add_grid(qmc_scene *s, uint32_t material, const double *c,
                               const double *nrm, size_t nu, size_t nv);

/* Ear-clipping triangulation of a polygon with holes. pts as above.
 * Writes at most (total + 2 * nholes) triangles of indices into pts to
 * tri (which must have room for 3 * (total + 2 * nholes) entries) and
 * returns their number in *ntri. Uses `work` scratch memory from s.
 * Errors: QMC_ERR_OUT_OF_MEMORY. Never fails on geometry: degenerate or
 * self-intersecting input still gives a triangulation covering the loop. */
qmc_status qmc__triangulate(qmc_scene *s, const double *pts, size_t n,
                            const size_t *hole_counts, size_t nholes,
                            uint32_t *tri, size_t *ntri);

/* Colour: primaries (x,y of R, G, B, white) to the RGB->XYZ matrix, RGB
 * (1,1,1) being white of Y = 1, and to its inverse XYZ->RGB. Return 0 on
 * success, -1 for primaries that do not make a basis. */
int qmc__rgb_to_xyz(const double prim[8], double M[3][3]);
int qmc__rgb_matrix(const double prim[8], double m[3][3]);
/* Defaults, overlaid by the caller's options (NULL: defaults), validated.
 * Errors: QMC_ERR_INVALID_ARG. */
qmc_status qmc__scene_options_get(qmc_scene_options *o,
                                  const qmc_scene_options *opt);
/* Unnormalised CIE XYZ of a spectrum (as qmc_spectrum_to_xy, no checks:
 * v finite, n >= 2, lo < hi). */
void qmc__spectrum_xyz(const double *v, size_t n, double lo, double hi,
                       double XYZ[3]);
/* CIE 1931 2-degree table, 380..780 nm in 10 nm steps (41 rows). */
extern const double qmc__cie_xyz[41][3];

#endif
