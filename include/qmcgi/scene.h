/*
 * libqmcgi: quasi-Monte Carlo global illumination.
 *
 * scene.h: the scene of the radiance equation. The surface S as triangles
 * in one vertex/index array (the ray caster's input), grouped into surface
 * elements A_k (one polygon = one element, or meshed to a chosen
 * resolution: qmc_scene_remesh), the materials (Ward's rho_d,
 * rho_s, alpha as RGB, emission L0, sides, transmission), the emitters with
 * their power, bounds, a loader for Greg Ward's Materials and Geometry
 * Format (MGF 2.0) with file:line:column errors, and readers of Wavefront
 * OBJ (with MTL materials) and PLY meshes.
 *
 * Units and colour (see docs/scene.md):
 * - Lengths are metres (MGF's unit). Geometry is stored in float.
 * - Colours are linear RGB in the primaries of qmc_scene_options.primaries
 *   (default: the nominal CRT primaries of the MGF specification,
 *   R(.640,.330) G(.290,.600) B(.150,.060), equal-energy white (1/3,1/3)),
 *   scaled so that the CIE Y of an RGB triple is its photometric value:
 *   a grey of reflectance r is (r, r, r).
 * - Emission is the Lambertian radiance L0 of the surface, photometric
 *   (cd/m^2 = lm m^-2 sr^-1); MGF's `ed` (lm/m^2) becomes ed/pi.
 *
 * Life cycle: qmc_scene_create, any number of qmc_scene_add_material and
 * qmc_scene_add_triangles / qmc_scene_add_polygon, then qmc_scene_finish.
 * After finish the scene is read-only and every const accessor is
 * reentrant and safe to call from many threads at once. qmc_scene_load_mgf
 * returns a finished scene.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_SCENE_H
#define QMCGI_SCENE_H

#include <stddef.h>
#include <stdint.h>

#include "qmcgi/common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct qmc_scene qmc_scene;

/* Called for every warning, synchronously, from the thread that loads or
 * builds the scene. The record is only valid during the call. */
typedef void (*qmc_scene_warning_fn)(void *user, const qmc_error_info *w);

/* Options of qmc_scene_create and the scene loaders (MGF, OBJ, PLY).
 * Fill with qmc_scene_options_default(). */
typedef struct qmc_scene_options {
    size_t struct_size;
    const qmc_allocator *allocator; /* NULL = malloc/free                   */
    /* Warnings: every warning is counted; the first max_warnings are kept
     * in the scene (qmc_scene_warning), and each one is passed to `warning`
     * when it is not NULL. Default 64. */
    qmc_scene_warning_fn warning;
    void *warning_user;
    size_t max_warnings;
    /* Chromaticities x,y of the R, G, B primaries and of white, in this
     * order. Default: MGF nominal primaries with equal-energy white. */
    double primaries[8];
    /* Tessellation of curved MGF primitives: divisions per quarter circle
     * (default 5, as mgflib's mg_nqcdivs; 1..1024). When tolerance > 0 it
     * takes precedence: each primitive gets the smallest number of
     * divisions (at least 1, at most 1024 per quarter) whose chords stay
     * within `tolerance` metres of the true surface. */
    unsigned quarter_divisions;
    double tolerance;
    /* MGF, OBJ/MTL: unknown entities or statements are an error
     * (QMC_ERR_PARSE) instead of a warning. Default 0. */
    int strict;
    /* MGF: deepest include nesting (default 64). */
    unsigned max_include_depth;
    /* MGF, OBJ: refuse includes (MGF's `i`, OBJ's mtllib are then a
     * QMC_ERR_PARSE error), for input
     * from untrusted sources, which could otherwise name any readable
     * file. Default 0. */
    int no_includes;
    /* MGF: stop with QMC_ERR_RANGE after this many entities (every line
     * read counts, again for each array instance and include); 0 = no
     * limit (default). With no_includes, a bound on the work an
     * untrusted file can ask for. */
    size_t max_entities;
    /* Meshing of surface elements (metres, default 0 = off). When > 0,
     * qmc_scene_finish meshes every polygon (MGF face, curved-primitive
     * facet, or qmc_scene_add_polygon) into elements whose edges are at
     * most element_size, conforming along shared edges: exactly what
     * qmc_scene_remesh gives with max_edge = element_size (see there for
     * the rule). qmc_scene_add_triangles keeps the host's elements as
     * given. A face that would need more than 65536 segments along its
     * bounding box diagonal is refused by the add (QMC_ERR_RANGE). */
    double element_size;
    /* OBJ, PLY: the length of one unit of the file's coordinates, in
     * metres (default 1: the file is in metres; 0.01 for centimetres,
     * 0.001 for millimetres, 0.0254 for inches). Every vertex position
     * is multiplied by it as it is read (normals are not), so the
     * scene's bounds are the file's times `scale` and its areas times
     * scale^2; element_size stays in metres of the scaled scene. It must
     * be finite and > 0, else every function that takes these options
     * fails with QMC_ERR_INVALID_ARG (the loaders' err message names
     * options.scale). The MGF loaders refuse any value but 1
     * (QMC_ERR_INVALID_ARG): MGF's unit is the metre by its
     * specification, and a file scales itself with xf -s.
     * qmc_scene_create and qmc_scene_make_furnace take their coordinates
     * in metres and ignore it. A caller built against a header without
     * this member (a smaller struct_size) gets 1. */
    double scale;
} qmc_scene_options;

/* Fill *opt with the defaults. NULL is a no-op. Thread-safe. */
QMC_API void qmc_scene_options_default(qmc_scene_options *opt);

/* A material. Fill with qmc_material_default() (a two-sided black
 * absorber, MGF's default material), then set what you need. */
typedef struct qmc_material {
    size_t struct_size;
    double rho_d[3];    /* Lambertian reflectance, RGB, each in [0,1]       */
    double rho_s[3];    /* specular reflectance (Ward lobe), RGB            */
    double alpha;       /* Ward RMS slope of the reflection lobe, >= 0      */
    double tau_d[3];    /* Lambertian transmittance, RGB                    */
    double tau_s[3];    /* specular transmittance, RGB                      */
    double alpha_t;     /* RMS slope of the transmission lobe, >= 0         */
    double emission[3]; /* Lambertian radiance L0, RGB, cd/m^2, >= 0        */
    int sides;          /* 1: one-sided (front only), 2: two-sided          */
    double ior_n;       /* complex index of refraction n + i k (n > 0)      */
    double ior_k;
    /* Name: copied by qmc_scene_add_material (NULL = unnamed); in records
     * returned by the scene it points into the scene (NULL if unnamed). */
    const char *name;
} qmc_material;

/* Fill *m with MGF's default material. NULL is a no-op. Thread-safe. */
QMC_API void qmc_material_default(qmc_material *m);

/* Create an empty scene to be filled through the API. *out = NULL on
 * failure. Errors: QMC_ERR_INVALID_ARG (out NULL, bad options),
 * QMC_ERR_OUT_OF_MEMORY. The caller owns the scene (qmc_scene_destroy). */
QMC_API qmc_status qmc_scene_create(qmc_scene **out,
                                    const qmc_scene_options *opt);

/* Free the scene and everything it owns. NULL is a no-op. */
QMC_API void qmc_scene_destroy(qmc_scene *s);

/* Add a copy of *m; its index (0, 1, ...) is written to *id (may be NULL).
 * The same validation as the loader: every value finite, reflectances and
 * transmittances in [0,1], alpha >= 0, emission >= 0, sides 1 or 2,
 * ior_n > 0, ior_k >= 0, else QMC_ERR_INVALID_ARG. A material whose
 * rho_d + rho_s + tau_d + tau_s exceeds 1 in some channel is accepted,
 * scaled down to sum 1 in that channel, and a warning is recorded.
 * Errors: QMC_ERR_INVALID_ARG, QMC_ERR_STATE (scene finished),
 * QMC_ERR_OUT_OF_MEMORY. Not thread-safe on one scene. */
QMC_API qmc_status qmc_scene_add_material(qmc_scene *s, const qmc_material *m,
                                          uint32_t *id);

/* Add a triangle mesh with one material. xyz: nverts * 3 floats;
 * normals: NULL or nverts * 3 floats of shading normals (need not be unit;
 * 0,0,0 = none); tri: ntris * 3 indices into this call's vertices,
 * counter-clockwise seen from the front. element: NULL (every triangle is
 * its own surface element) or ntris local group numbers: triangles with
 * equal numbers form one element (numbers need not be contiguous).
 * Triangles of zero area are dropped (and warned about). The data are
 * copied. Errors: QMC_ERR_INVALID_ARG (NULL arrays with non-zero counts,
 * index out of range, NaN/Inf coordinate, unknown material),
 * QMC_ERR_RANGE (more than 2^32-2 vertices or triangles in the scene),
 * QMC_ERR_STATE, QMC_ERR_OUT_OF_MEMORY. On failure the scene is unchanged.
 * Not thread-safe on one scene. */
QMC_API qmc_status qmc_scene_add_triangles(qmc_scene *s, uint32_t material,
                                           const float *xyz,
                                           const float *normals, size_t nverts,
                                           const uint32_t *tri, size_t ntris,
                                           const uint32_t *element);

/* Add one planar polygon (n >= 3 vertices of xyz, counter-clockwise seen
 * from the front, convex or concave, optional normals) as ONE element,
 * triangulated by ear clipping (meshed by qmc_scene_finish when
 * options.element_size > 0; kept as an original face for re-meshing).
 * holes: NULL, or nholes loops given as hole_counts[h] vertices each,
 * following the outer loop in xyz (and in normals): each hole clockwise
 * seen from the front. n counts the outer
 * loop only. A polygon of zero area is dropped with a warning and gives
 * QMC_OK. Errors as qmc_scene_add_triangles. */
QMC_API qmc_status qmc_scene_add_polygon(qmc_scene *s, uint32_t material,
                                         const float *xyz, const float *normals,
                                         size_t n, const size_t *hole_counts,
                                         size_t nholes);

/* Seal the scene: mesh it when options.element_size > 0, compute element
 * areas and normals, bounds, emitters, the info record. Errors:
 * QMC_ERR_STATE (already finished), QMC_ERR_RANGE (meshing would make
 * more than 2^32-2 vertices, triangles or elements), QMC_ERR_OUT_OF_MEMORY
 * (the scene stays unfinished and may be retried). Not thread-safe on one
 * scene. */
QMC_API qmc_status qmc_scene_finish(qmc_scene *s);

/* What a finished scene holds and what its materials call for. */
typedef struct qmc_scene_info {
    size_t struct_size;
    size_t vertex_count;
    size_t triangle_count;
    size_t element_count;
    size_t material_count;
    size_t emitter_count; /* elements with non-zero emission            */
    size_t warning_count; /* all warnings, also those not kept          */
    double total_area;    /* sum of element areas, m^2                  */
    double emitted_flux;  /* total luminous flux of the emitters, lm    */
    int has_diffuse;      /* some element has rho_d > 0                 */
    int has_specular;     /* some element has rho_s > 0 (glossy/mirror) */
    int has_transmission; /* some element has tau_d or tau_s > 0        */
    int has_emitters;
    int has_shading_normals; /* some vertex has a shading normal           */
    int closed;              /* every edge is shared by exactly two
                                triangles of opposite orientation (edges
                                matched by exact vertex position)          */
    float bounds_min[3], bounds_max[3]; /* 0 for an empty scene           */
    /* Appended after the fields above (older callers pass a smaller
     * struct_size and do not get them). */
    double element_area_min; /* smallest element area, m^2 (0: empty)  */
    double element_area_max; /* largest element area, m^2 (0: empty)   */
    /* The original faces (polygons as added, plus the host's elements):
     * the element count at one element per face. */
    size_t face_count;
    /* The bounds the elements were meshed with (qmc_scene_remesh, or
     * options.element_size): edge in m, area in m^2; 0 = none. */
    double mesh_max_edge;
    double mesh_max_area;
} qmc_scene_info;

/* Fill *info (set info->struct_size first, or 0 for the full struct).
 * Errors: QMC_ERR_INVALID_ARG, QMC_ERR_STATE (not finished). Thread-safe. */
QMC_API qmc_status qmc_scene_get_info(const qmc_scene *s, qmc_scene_info *info);

/* Geometry arrays, owned by the scene, valid until it is destroyed (and,
 * before qmc_scene_finish, until the next add call). NULL scene gives
 * NULL / 0. Thread-safe after finish. */
QMC_API const float *qmc_scene_vertices(const qmc_scene *s, size_t *count);
/* Shading normals per vertex (0,0,0 where none), as given (not unit). */
QMC_API const float *qmc_scene_normals(const qmc_scene *s, size_t *count);
QMC_API const uint32_t *qmc_scene_triangles(const qmc_scene *s, size_t *count);
/* Element id of every triangle (triangle_count entries). */
QMC_API const uint32_t *qmc_scene_triangle_elements(const qmc_scene *s,
                                                    size_t *count);

/* One surface element A_k. Its triangles are first_triangle ..
 * first_triangle + triangle_count - 1 (they are contiguous). */
typedef struct qmc_scene_element {
    uint32_t material;
    uint32_t first_triangle;
    uint32_t triangle_count;
    double area;     /* m^2, > 0                                    */
    float normal[3]; /* unit, area-weighted, right-hand rule        */
    /* The original face it belongs to, 0 .. info.face_count - 1, in the
     * order faces were added (the same at every resolution). */
    uint32_t face;
} qmc_scene_element;

/* Element k, or NULL when k is out of range. Owned by the scene.
 * Thread-safe after finish. */
QMC_API const qmc_scene_element *qmc_scene_element_get(const qmc_scene *s,
                                                       size_t k);
/* Material i, or NULL. Owned by the scene. Thread-safe after finish. */
QMC_API const qmc_material *qmc_scene_material_get(const qmc_scene *s,
                                                   size_t i);

/* An emitter: one emitting element. flux is luminous, lm: pi * area *
 * Y(emission) per emitting side; power is flux * sides as RGB lm-weighted
 * (pi * area * emission * sides). Two-sided emitters emit on both faces. */
typedef struct qmc_scene_emitter {
    uint32_t element;
    int sides;
    double area;
    double flux_per_side; /* lm */
    double power[3];      /* pi * area * emission * sides */
} qmc_scene_emitter;

/* Emitter i (NULL when i >= qmc_scene_emitter_count), and the number of
 * emitters (0 for a NULL or unfinished scene). Owned by the scene.
 * Thread-safe after finish. */
QMC_API const qmc_scene_emitter *qmc_scene_emitter_get(const qmc_scene *s,
                                                       size_t i);
QMC_API size_t qmc_scene_emitter_count(const qmc_scene *s);

/* Warnings kept in the scene (at most max_warnings; warning_count in the
 * info counts all). qmc_scene_warning returns NULL past the end. Owned by
 * the scene. Thread-safe after finish. */
QMC_API size_t qmc_scene_warning_kept(const qmc_scene *s);
QMC_API const qmc_error_info *qmc_scene_warning(const qmc_scene *s, size_t i);

/* ------------------------------------------------------------------------
 * Surface elements at a chosen resolution.
 *
 * A finished scene keeps its original faces (every polygon as added:
 * MGF faces, curved-primitive facets, qmc_scene_add_polygon, in float as
 * the unmeshed scene stores them), so it can be meshed again at any
 * resolution, finer or coarser, without reloading.
 *
 * The rule (docs/scene.md, "Surface elements and meshing"):
 * - A planar convex quadrilateral (corners within about 4.5e-5 rad of
 *   one plane) becomes an nu x nv bilinear grid of
 *   quadrilateral cells (one element of two triangles each); any other
 *   polygon is triangulated (ear clipping, as unmeshed) and every
 *   triangle is split n-to-n^2 (barycentric lattice: n = 2 is the 4-to-1
 *   split) into triangle elements. A face whose counts are all 1 stays
 *   one element, triangulated exactly as when unmeshed.
 * - Segment counts belong to edges. Every edge of a quadrilateral is
 *   split like the opposite one, the three edges of a triangle alike, and
 *   (conforming = 1) every edge like every other edge of the scene with
 *   the same two end points (exact float positions). Each class of edges
 *   so tied gets the smallest count that makes all of them at most
 *   max_edge long (and, for max_area, the counts each face needs).
 *   Shared edges are therefore split at the same points, computed
 *   bit-identically from the edge's end points, in every face that uses
 *   them: adjacent faces that share an edge meet without T-junctions.
 *   The price: a class can reach over many faces, and then the shorter
 *   edges in it are split finer than they need (see docs/scene.md).
 * - Shape: a triangle element is similar to the triangle of the face's
 *   triangulation it comes from (the same three angles); the corner
 *   angles of a grid cell lie in [b, pi - b] with b = min(a_min, pi -
 *   a_max), a_min and a_max the smallest and largest corner angles of its
 *   quadrilateral. No element is worse shaped than its face allows (up
 *   to the float rounding of vertices, about 1e-7 relative).
 * - Elements keep their face's material; shading normals are
 *   interpolated; element areas are those of the exact sub-elements in
 *   double, so the total area equals the unmeshed one to rounding
 *   (1e-12 relative and better; elements whose float triangles round to
 *   nothing or turn over, in extreme slivers, are dropped). The
 *   host's triangles (qmc_scene_add_triangles) are copied as given.
 * ---------------------------------------------------------------------- */

/* What qmc_scene_remesh should make. Fill with
 * qmc_scene_mesh_options_default(); every bound 0 = one element per face.
 * Several bounds may be combined (all are met); target_elements excludes
 * the others. */
typedef struct qmc_scene_mesh_options {
    size_t struct_size;
    /* m: every side of every element at most this (a grid cell's
     * diagonal, which its two triangles share, can be up to sqrt(2)
     * times longer); 0 = off */
    double max_edge;
    double max_area;      /* m^2: every element area at most this; 0 = off */
    /* max_edge as a fraction of the bounding box diagonal of the scene
     * (0.1 = a tenth of it); with max_edge the smaller one applies. */
    double relative_edge;
    /* Pick max_edge so that the element count is as close as it can get
     * to this (0 = off). The count as a function of max_edge is a
     * non-increasing step function; the result is the step closest to
     * the target (ties: the finer), found by bisection of max_edge to
     * 1e-12 relative. It can miss the target by up to the height of the
     * step there (for a single square: 9 or 16 elements for 12).
     * info.mesh_max_edge reports the max_edge used. */
    size_t target_elements;
    /* 1 (default): tie equal edges of different faces (conforming).
     * 0: counts per face only, fewer elements where faces of different
     * sizes meet, T-junctions there. */
    int conforming;
    /* The new scene's allocator (appended field): NULL (default) takes
     * the source scene's. */
    const qmc_allocator *allocator;
} qmc_scene_mesh_options;

/* Fill *opt with the defaults (all bounds 0, conforming 1). NULL is a
 * no-op. Thread-safe. */
QMC_API void qmc_scene_mesh_options_default(qmc_scene_mesh_options *opt);

/* Make a NEW finished scene from the original faces of src, meshed as
 * *opt asks (NULL = one element per face), with src's materials,
 * warnings, allocator and options; src is unchanged and can be meshed
 * again (a scene made by qmc_scene_remesh keeps the same original faces:
 * re-meshing it equals re-meshing src). Element and face numbering: in
 * the order faces were added; element.face says which face. *out = NULL
 * on failure; the caller owns *out (qmc_scene_destroy). Errors:
 * QMC_ERR_INVALID_ARG (src or out NULL, a bound negative, NaN or Inf,
 * target_elements with another bound or above 2^32-2, conforming not 0
 * or 1, bad struct_size), QMC_ERR_STATE (src not finished),
 * QMC_ERR_RANGE (more than 65536 segments on an edge, or more than
 * 2^32-2 vertices, triangles or elements), QMC_ERR_OUT_OF_MEMORY.
 * Thread-safe: many threads may re-mesh one src at once. Cost: linear in
 * the output plus a hash of the faces' edges (docs/scene.md). */
QMC_API qmc_status qmc_scene_remesh(const qmc_scene *src,
                                    const qmc_scene_mesh_options *opt,
                                    qmc_scene **out);

/* ------------------------------------------------------------------------
 * MGF 2.0 loader. All 29 entities; see docs/scene.md for the support table.
 * On success *out is a finished scene the caller owns. On failure *out is
 * NULL, nothing is leaked, and err (may be NULL) names file, line and
 * column (1-based) and says what was expected. Errors: QMC_ERR_INVALID_ARG
 * (NULL out/path, bad options, options.scale other than 1; err names the
 * option), QMC_ERR_IO (a file, or an include, cannot
 * be read), QMC_ERR_PARSE (malformed content, undefined name, include
 * cycle, too deep nesting, line over 4096 bytes, unbalanced xf/o),
 * QMC_ERR_OUT_OF_MEMORY. Thread-safe (no global state).
 * ---------------------------------------------------------------------- */
QMC_API qmc_status qmc_scene_load_mgf(qmc_scene **out, const char *path,
                                      qmc_error_info *err);
QMC_API qmc_status qmc_scene_load_mgf_opt(qmc_scene **out, const char *path,
                                          const qmc_scene_options *opt,
                                          qmc_error_info *err);
/* Load from memory: text[0..len-1] (need not be NUL-terminated). `name` is
 * used in messages and as the base for relative includes (NULL: "<memory>",
 * includes relative to the current directory). */
QMC_API qmc_status qmc_scene_load_mgf_mem(qmc_scene **out, const char *text,
                                          size_t len, const char *name,
                                          const qmc_scene_options *opt,
                                          qmc_error_info *err);

/* ------------------------------------------------------------------------
 * Mesh formats: Wavefront OBJ with MTL material libraries, and PLY
 * (ASCII, binary little- and big-endian). docs/scene.md, "OBJ and PLY",
 * has the support tables. Both give a finished scene the caller owns
 * (*out; NULL on failure, nothing leaked), one element per polygon
 * (meshed when opt->element_size > 0, and re-meshable), lengths taken as
 * metres, or as units of opt->scale metres (e.g. 0.01 for a file in
 * centimetres). opt may be NULL (defaults); strict makes unknown statements
 * errors, no_includes refuses OBJ's mtllib. Warnings (ignored statements,
 * clamped values, degenerate faces) carry file:line:column like the MGF
 * loader's. Thread-safe (no global state).
 *
 * OBJ: faces (f, fo) of 3 or more corners in any of the index forms
 * v, v/t, v//n, v/t/n, negative indices counted back from the last
 * vertex, '\' line continuation; vn become shading normals. Materials
 * (newmtl in the libraries named by mtllib, relative to the OBJ file):
 *   Kd -> rho_d, Ks -> rho_s (each clamped to [0,1] with a warning; a
 *   sum above 1 is scaled as qmc_scene_add_material does),
 *   Ns (Phong exponent n) -> Ward alpha = sqrt(2 / (n + 2)),
 *   Ke -> emission (cd/m^2; an emitting material is one-sided, its front
 *   the counter-clockwise side, every other material two-sided),
 *   Ni -> ior_n. Ka and illum are ignored; textures, dissolve (d, Tr),
 *   Tf and the PBR extension are ignored with a warning. Faces before any
 *   usemtl get a two-sided grey of rho_d = 0.8.
 * Errors: QMC_ERR_INVALID_ARG (NULL out/path, bad options, among them a
 * scale that is not finite and > 0; err names the option), QMC_ERR_IO
 * (the file or a material library cannot be read; for a library the
 * location is the mtllib line), QMC_ERR_PARSE (a malformed number, an
 * index 0 or out of range, a face of fewer than 3 corners, an undefined
 * material, a coordinate beyond the float range, a NUL byte, mtllib
 * with no_includes, with strict an unknown statement), QMC_ERR_RANGE
 * (more than 2^32 - 2 vertices, triangles or elements), QMC_ERR_OUT_OF_MEMORY.
 * ---------------------------------------------------------------------- */
QMC_API qmc_status qmc_scene_load_obj(qmc_scene **out, const char *path,
                                      const qmc_scene_options *opt,
                                      qmc_error_info *err);
/* From memory: obj_text[0..obj_len-1]. mtl_text: NULL (mtllib reads files
 * relative to `name`'s folder, as qmc_scene_load_obj), or the text of the
 * one material library that every mtllib then stands for (no file is
 * opened). `name` is used in messages (NULL: "<memory>"). Neither text
 * need be NUL-terminated. */
QMC_API qmc_status qmc_scene_load_obj_mem(qmc_scene **out,
                                          const char *obj_text, size_t obj_len,
                                          const char *mtl_text, size_t mtl_len,
                                          const char *name,
                                          const qmc_scene_options *opt,
                                          qmc_error_info *err);

/* PLY: the element "vertex" with properties x, y, z (any numeric type)
 * and optional nx, ny, nz (shading normals), and the element "face" with
 * a list property vertex_indices (or vertex_index) of integers; any other
 * elements and properties are read and skipped. Elements may come in any
 * order. Every face gets one two-sided grey material of rho_d = 0.8 (PLY
 * has no materials). Errors: as qmc_scene_load_obj, and QMC_ERR_PARSE
 * for a malformed header (with line:column), a missing x, y, z or
 * vertex_indices, a float list count or index, a negative or
 * out-of-range index, and truncated or malformed data (ASCII: with
 * line:column; binary: line and column 0 and the byte offset in the
 * message). */
QMC_API qmc_status qmc_scene_load_ply(qmc_scene **out, const char *path,
                                      const qmc_scene_options *opt,
                                      qmc_error_info *err);
/* From memory: data[0..len-1]; `name` is used in messages (NULL:
 * "<memory>"). */
QMC_API qmc_status qmc_scene_load_ply_mem(qmc_scene **out, const void *data,
                                          size_t len, const char *name,
                                          const qmc_scene_options *opt,
                                          qmc_error_info *err);

/* Load a scene file by the extension of its name, in any letter case:
 * .mgf (qmc_scene_load_mgf_opt), .obj (qmc_scene_load_obj), .ply
 * (qmc_scene_load_ply). Any other name is QMC_ERR_UNSUPPORTED, with a
 * message naming the formats read. Other errors: those of the loader
 * chosen. Thread-safe. */
QMC_API qmc_status qmc_scene_load(qmc_scene **out, const char *path,
                                  const qmc_scene_options *opt,
                                  qmc_error_info *err);

/* ------------------------------------------------------------------------
 * Colour helpers (the loader's own conversions, exposed for checking).
 * ---------------------------------------------------------------------- */

/* CIE 1931 2-degree chromaticity and relative luminance of a spectrum of n
 * evenly spaced samples from lo to hi nm (n >= 2, lo < hi), zero outside
 * and clipped to 380..780 nm, integrated on a 1 nm grid against the
 * 10 nm CIE table (linearly interpolated). *Y is the ybar-weighted mean
 * value over 380..780 nm relative to an equal-energy spectrum of value 1.
 * Errors: QMC_ERR_INVALID_ARG (bad sizes, NaN), QMC_ERR_NUMERIC (X+Y+Z
 * not positive). Thread-safe. */
QMC_API qmc_status qmc_spectrum_to_xy(const double *samples, size_t n,
                                      double lo, double hi, double *x,
                                      double *y, double *Y);
/* CIE 1931 chromaticity of a black body (Planck's law, c2 = 1.4388e-2
 * m K) at T kelvin, integrated as qmc_spectrum_to_xy. Errors:
 * QMC_ERR_INVALID_ARG (T outside 1000..1e6 or not finite, NULL x or y).
 * Thread-safe. */
QMC_API qmc_status qmc_cct_to_xy(double T, double *x, double *y);
/* RGB (in the primaries of opt, NULL = default) of chromaticity x,y at
 * luminance Y. Errors: QMC_ERR_INVALID_ARG (y <= 0, x+y > 1, NaN, bad
 * primaries). Thread-safe. */
QMC_API qmc_status qmc_xy_to_rgb(double x, double y, double Y,
                                 const qmc_scene_options *opt, double rgb[3]);

/* ------------------------------------------------------------------------
 * The unit-cube furnace of the paper's Table 1: six inward-facing faces of
 * [0,1]^3, each an n x n grid of square elements (2 triangles each), one
 * one-sided material with rho_d = rho (grey) and emission L0 (grey
 * radiance). With rho = L0 = 1/2 the exact radiance is L0 / (1 - rho) = 1
 * everywhere. The surface is closed (info.closed = 1); total power
 * 6 pi L0. opt: NULL or options (allocator, warnings; element_size and
 * scale are ignored). *out = NULL on failure. Errors: QMC_ERR_INVALID_ARG
 * (out NULL, n = 0 or n > 1024, rho outside [0,1), L0 < 0 or not finite, bad
 * options), QMC_ERR_OUT_OF_MEMORY. Returns a finished scene the caller
 * owns. Thread-safe.
 * ---------------------------------------------------------------------- */
QMC_API qmc_status qmc_scene_make_furnace(qmc_scene **out, unsigned n,
                                          double rho, double L0,
                                          const qmc_scene_options *opt);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_SCENE_H */
