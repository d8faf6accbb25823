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

/* One original face (a polygon as added, before meshing) or one block of
 * host triangles (qmc_scene_add_triangles), in the order they were added:
 * the input that meshing starts from, whatever resolution the scene's
 * elements have. */
enum { QMC__ITEM_FACE = 0, QMC__ITEM_HOST = 1 };
#define QMC__NONE 0xFFFFFFFFu
typedef struct {
    uint32_t kind, material;
    /* face: points [first, first + count) of fpts (outer loop, then the
     * holes); host: vertices [first, first + count) of the scene's arrays */
    uint32_t first, count;
    union {
        /* n points in the outer loop, holes [hole0, hole0 + nholes) of
         * fholes, normals from nrm0 in fnrm (QMC__NONE: none) */
        struct {
            uint32_t n, nholes, hole0, nrm0;
        } f;
        /* triangles [t0, t0 + nt), elements [e0, e0 + ne) */
        struct {
            uint32_t t0, nt, e0, ne;
        } h;
    } u;
} qmc__scene_item;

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
    /* the original faces, kept for re-meshing (exact size once finished) */
    qmc__scene_item *items;
    size_t nitems, cap_items;
    float *fpts, *fnrm;
    size_t nfp, cap_fp, nfn, cap_fn;
    uint32_t *fholes;
    size_t nfh, cap_fh;
    size_t nface; /* faces numbered so far (qmc_scene_element.face) */
    double mesh_edge, mesh_area; /* bounds the elements were meshed with */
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

/* Reserve room for nv more vertices, nt more triangles, ne more
 * elements. Errors: QMC_ERR_RANGE, QMC_ERR_OUT_OF_MEMORY (nothing
 * changes but capacities). */
qmc_status qmc__scene_reserve(qmc_scene *s, size_t nv, size_t nt, size_t ne);

/* Twice the area vector of the stored triangle t (3 indices). */
void qmc__tri_cross(const float *xyz, const uint32_t *t, double c[3]);

/* Append the element made of triangles [t0, s->nt) (at least one), of
 * face `face`; area < 0: the sum of the float triangles' areas. */
void qmc__scene_close_element(qmc_scene *s, uint32_t material, size_t t0,
                              double area, uint32_t face);

/* Emit one polygon (pts/nrm: doubles already rounded to float) as ONE
 * element triangulated by ear clipping; zero-area triangles are dropped.
 * *added = 1 when an element was made (0: the polygon has zero area; a
 * warning is recorded when warn != 0). Errors: QMC_ERR_OUT_OF_MEMORY,
 * QMC_ERR_RANGE (nothing added). */
qmc_status qmc__scene_emit_polygon(qmc_scene *s, uint32_t material,
                                   const double *pts, const double *nrm,
                                   size_t n, const size_t *hole_counts,
                                   size_t nholes, uint32_t face, int warn,
                                   int *added);

/* The second half of qmc__scene_emit_polygon: the polygon's `total`
 * points and its triangulation tri (ntri triangles of local indices). */
qmc_status qmc__scene_emit_triangulated(qmc_scene *s, uint32_t material,
                                        const double *pts, const double *nrm,
                                        size_t total, const uint32_t *tri,
                                        size_t ntri, uint32_t face, int warn,
                                        int *added);

/* Hash of a float position (-0 and +0 alike), and exact equality. */
uint64_t qmc__hash_fpos(const float *p);
int qmc__fpos_eq(const float *p, const float *q);

/* Number of segments of at most `size` along `len` (1 for len <= size or
 * size 0; 0 when more than QMC__MAX_CELLS would be needed). */
#define QMC__MAX_CELLS 65536u
size_t qmc__cells(double len, double size);

/* Mesh s in place from its original faces with edges of at most
 * s->opt.element_size (qmc_scene_finish). Errors: QMC_ERR_RANGE,
 * QMC_ERR_OUT_OF_MEMORY (s unchanged). */
qmc_status qmc__scene_mesh_in_place(qmc_scene *s);

/* Add one planar polygon with holes as one element. pts: (n + sum of
 * hole_counts) * 3 doubles; nrm NULL or the same number of normals.
 * Degenerate polygons are dropped with a warning (QMC_OK). reverse != 0
 * reverses every loop (mirroring transforms). */
qmc_status qmc__scene_add_face(qmc_scene *s, uint32_t material,
                               const double *pts, const double *nrm, size_t n,
                               const size_t *hole_counts, size_t nholes);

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
 * Errors: QMC_ERR_INVALID_ARG, and then *why (why may be NULL) is a
 * message naming the member at fault, else NULL. */
qmc_status qmc__scene_options_get(qmc_scene_options *o,
                                  const qmc_scene_options *opt,
                                  const char **why);
/* Unnormalised CIE XYZ of a spectrum (as qmc_spectrum_to_xy, no checks:
 * v finite, n >= 2, lo < hi). */
void qmc__spectrum_xyz(const double *v, size_t n, double lo, double hi,
                       double XYZ[3]);
/* CIE 1931 2-degree table, 380..780 nm in 10 nm steps (41 rows). */
extern const double qmc__cie_xyz[41][3];

/* Text loaders (text.c). Whether s is non-empty and made only of the
 * characters of a decimal number. */
int qmc__num_chars(const char *s);
/* strtod of the whole of s with '.' as the decimal point whatever the C
 * locale; *ok = 0 unless all of s is one finite number (overflow too). */
double qmc__c_strtod(const char *s, int *ok);
/* The whole file at path into *buf (owned by the caller, freed with a),
 * *len bytes, not NUL-terminated. Errors: QMC_ERR_IO (cannot open or
 * read), QMC_ERR_RANGE (max bytes or more), QMC_ERR_OUT_OF_MEMORY. */
qmc_status qmc__read_file(const qmc__alloc *a, const char *path, size_t max,
                          char **buf, size_t *len);
/* The start and the end every loader shares. begin: clears *err, sets
 * *out = NULL and creates the scene *s (errors: QMC_ERR_INVALID_ARG for a
 * NULL out or bad options, reported). end: with st == QMC_OK finishes s
 * and hands it to *out; otherwise, or when finishing fails (reported at
 * path), destroys it; returns the status. */
qmc_status qmc__load_begin(qmc_scene **out, const char *path,
                           const qmc_scene_options *opt, qmc_error_info *err,
                           qmc_scene **s);
qmc_status qmc__load_end(qmc_scene *s, qmc_status st, const char *path,
                         qmc_error_info *err, qmc_scene **out);

#endif
