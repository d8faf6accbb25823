/*
 * Private parts of the solver.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_GI_INTERNAL_H
#define QMCGI_GI_INTERNAL_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "common/internal.h"
#include "qmcgi/bsp.h"
#include "qmcgi/gi.h"
#include "qmcgi/photonmap.h"
#include "qmcgi/scene.h"
#include "qmcgi/seq.h"
#include "qmcgi/ward.h"

#define QMC__GI_MAX_DEPTH 64u
#define QMC__GI_SCR_SHIFT_MAX 8u
#define QMC__GI_PI 3.14159265358979323846

/* One side of one emitting triangle: an entry of the emission CDF. */
typedef struct qmc__gi_emitter {
    uint32_t triangle;
    float sign;        /* +1 front, -1 back side                          */
    double area;       /* of the triangle                                 */
    double cdf;        /* cumulative weight, the last entry is 1          */
    double prob;       /* probability of this entry                       */
    double radiance[3];/* L0                                              */
} qmc__gi_emitter;

/* Per material: what it does, and its Ward lobes. */
typedef struct qmc__gi_material {
    double rho_d[3];
    double rho_s[3];
    double emission[3];
    double tau_d[3];   /* Lambertian transmittance (thin surface)         */
    double tau_s[3];   /* straight-through transmittance (thin surface)   */
    double survival;   /* Russian roulette: max channel of rho + tau      */
    double p_reflect;  /* mean(rho_d + rho_s) / mean(rho + tau)           */
    double p_straight; /* mean(tau_s) / mean(tau_d + tau_s)               */
    int sides;
    int diffuse, specular, emits, transmits;
    qmc_ward *full;    /* rho_d + rho_s: scattering of the particles      */
    qmc_ward *lobe;    /* rho_s only: the specular term of the rendering  */
} qmc__gi_material;

/* A hit of the particle pass, recorded by a worker, replayed in order. */
typedef struct qmc__gi_record {
    uint32_t element;
    uint32_t flags;    /* QMC_PHOTON_CAUSTIC, and bit 31 = store photon   */
    float pos[3];
    float dir[3];
    double power[3];   /* path power, not yet divided by N                */
    uint32_t emitter;  /* the path's emitter entry on its first hit, else
                          UINT32_MAX                                      */
    uint32_t reserved; /* 0                                               */
} qmc__gi_record;

/* Lamps a surface element sees: up to QMC__GI_LAMPS emitting element
 * sides (key 2 element + side) whose paths reached it directly in the
 * particle pass, with the power they brought. */
#define QMC__GI_LAMPS 8
#define QMC__GI_LAMP_MIX 0.5 /* share of the shadow rays they guide   */
#define QMC__GI_LAMP_HITS 32 /* first hits an element needs to guide   */

#define QMC__GI_STORE_PHOTON 0x80000000u
#define QMC__GI_BACK_SIDE 0x40000000u  /* the hit was on the back side     */
#define QMC__GI_COVERED 0x20000000u    /* in a covered cell (cover.c)      */

/* The cells of a triangle (cover.c): QMC__GI_CELLS^2 in barycentric
 * coordinates, row j (along v) after row j - 1, in a row the cells
 * (i, lower) and (i, upper) at 2i and 2i + 1: numbers 0..63. */
#define QMC__GI_CELLS 8u
static inline unsigned qmc__gi_cell_of(float u, float v)
{
    const unsigned n = QMC__GI_CELLS;
    float a = u * (float)n, b = v * (float)n;
    unsigned i = a > 0 ? (unsigned)a : 0, j = b > 0 ? (unsigned)b : 0;
    if (i > n - 1)
        i = n - 1;
    if (j > n - 1)
        j = n - 1;
    if (i + j > n - 1) { /* past the hypotenuse by rounding */
        if (i > j)
            i = n - 1 - j;
        else
            j = n - 1 - i;
    }
    unsigned upper = i + j < n - 1 && (a - (float)i) + (b - (float)j) > 1.0f;
    return 2 * n * j - j * j + 2 * i + upper;
}

/* L_Ak is kept per side: entry 2k + side (0 front, 1 back), 3 doubles. */
static inline size_t qmc__gi_side_index(uint32_t element, int back)
{
    return 3 * (2 * (size_t)element + (back ? 1 : 0));
}

/* An exact sum (sums.c): a 128-bit unsigned integer in units of
 * 2^(scale - QMC__GI_FIXED_FRAC), scale the solver's sum_scale (the
 * largest power a path starts with is below 2^scale). A deposit is
 * rounded to the nearest unit once, then added exactly; a sum that would
 * reach 2^128 units stays at the saturated value (all bits set), which
 * the pass reports as QMC_ERR_RANGE. */
#define QMC__GI_FIXED_FRAC 50
typedef struct qmc__gi_fixed {
    uint64_t lo, hi;
} qmc__gi_fixed;
/* (Inline: they run three times a hit.) */
static inline qmc__gi_fixed qmc__gi_fixed_max(void)
{
    qmc__gi_fixed m = {UINT64_MAX, UINT64_MAX};
    return m;
}

static inline int qmc__gi_fixed_saturated(const qmc__gi_fixed *a)
{
    return a->lo == UINT64_MAX && a->hi == UINT64_MAX;
}

/* a += b, or the saturated value: min(a + b, MAX), associative for
 * a, b >= 0. */
static inline void qmc__gi_fixed_add(qmc__gi_fixed *a, const qmc__gi_fixed *b)
{
    uint64_t lo = a->lo + b->lo;
    uint64_t carry = lo < a->lo;
    uint64_t hi = a->hi + b->hi;
    int over = hi < a->hi;
    uint64_t hi2 = hi + carry;
    over |= hi2 < hi;
    if (over) {
        *a = qmc__gi_fixed_max();
        return;
    }
    a->lo = lo;
    a->hi = hi2;
}

/* m 2^sh rounded to the nearest integer (ties to even), m < 2^53. */
static inline qmc__gi_fixed qmc__gi_fixed_scaled(uint64_t m, int sh)
{
    qmc__gi_fixed r = {0, 0};
    if (sh >= 0) {
        if (sh > 128 - 53)
            return qmc__gi_fixed_max(); /* out of range */
        if (sh >= 64)
            r.hi = m << (sh - 64);
        else {
            r.lo = m << sh;
            r.hi = sh ? m >> (64 - sh) : 0;
        }
        return r;
    }
    int s = -sh;
    if (s > 63)
        return r; /* below half a unit */
    uint64_t q = m >> s, rem = m & ((UINT64_C(1) << s) - 1);
    uint64_t half = UINT64_C(1) << (s - 1);
    if (rem > half || (rem == half && (q & 1)))
        q++;
    r.lo = q;
    return r;
}

/* v in units of 2^(scale - QMC__GI_FIXED_FRAC), rounded to nearest;
 * NaN, negative, infinite or too large: saturated. */
static inline qmc__gi_fixed qmc__gi_fixed_of(double v, int scale)
{
    qmc__gi_fixed zero = {0, 0};
    if (!(v >= 0) || v == INFINITY)
        return qmc__gi_fixed_max();
    /* v = m 2^ex from its bits (frexp would cost a call) */
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int biased = (int)(u >> 52 & 0x7ff);
    uint64_t m = u & ((UINT64_C(1) << 52) - 1);
    int ex = -1074; /* subnormal */
    if (biased) {
        m |= UINT64_C(1) << 52;
        ex = biased - 1075;
    }
    if (!m)
        return zero;
    long sh = (long)ex - (long)scale + QMC__GI_FIXED_FRAC;
    if (sh > 200)
        return qmc__gi_fixed_max();
    if (sh < -200)
        return zero;
    return qmc__gi_fixed_scaled(m, (int)sh);
}

/* The sum as a double, correctly rounded; unit = 2^(scale - FRAC). */
double qmc__gi_fixed_value(const qmc__gi_fixed *a, double unit);
/* The scale of sums whose typical term is at most `largest`. */
int qmc__gi_sum_scale(double largest);

/* The lamps (keys 2 element + side) whose paths reached an element
 * directly: up to QMC__GI_LAMPS - 1 keys in ascending order with their
 * first hits, or n = QMC__GI_LAMPS once that many were seen (then no key
 * is kept: the render does not guide such an element). Union with
 * saturating counts: associative and commutative. */
typedef struct qmc__gi_lamp_set {
    uint32_t key[QMC__GI_LAMPS];
    uint32_t hits[QMC__GI_LAMPS];
    uint32_t first_hits;
    uint32_t n;
} qmc__gi_lamp_set;
void qmc__gi_lamp_set_clear(qmc__gi_lamp_set *s);
void qmc__gi_lamp_set_note(qmc__gi_lamp_set *s, uint32_t key);
void qmc__gi_lamp_set_merge(qmc__gi_lamp_set *a, const qmc__gi_lamp_set *b);

/* The counters after the 3 sums per slot in a step's and the pass's
 * sums: paths, rays, hits, photons, caustic photons. */
enum {
    QMC__GI_C_PATHS = 0,
    QMC__GI_C_RAYS,
    QMC__GI_C_HITS,
    QMC__GI_C_PHOTONS,
    QMC__GI_C_CAUSTIC,
    QMC__GI_COUNTERS
};

/* Coarse elements of the bias estimate (bias.c): they unite the elements
 * of a face within a cell of twice the mesh bound. */
#define QMC__GI_COARSE_LEVELS 1
typedef struct qmc__gi_coarse {
    uint32_t *of;              /* per element: its coarse element          */
    size_t n;
    double *L;                 /* 6 per coarse element, as qmc_gi.L        */
    double *area;              /* 2 per coarse element: open area a side */
} qmc__gi_coarse;

struct qmc_gi {
    qmc__alloc alloc;
    qmc_gi_options opt;
    const qmc_scene *scene;
    qmc_scene *owned_scene;    /* the re-meshed copy (opt.mesh), or NULL  */
    double mesh_max_edge;
    qmc_bsp *bsp;
    const float *xyz;
    const uint32_t *tri;
    const uint32_t *tri_element;
    size_t ntris, nelements, nmaterials;
    uint32_t *elem_material;   /* per element                             */
    double *elem_area;
    double *side_area;         /* 2 per element: the area light reaches
                                  (all of it on a side covered all over) */
    double *side_open;         /* the same, 0 on a side covered all over:
                                  the weights of the coarse elements     */
    uint64_t *tri_cover;       /* 2 per triangle: the covered cells of a
                                  side (cover.c); NULL when none is    */
    qmc__gi_material *mat;
    qmc__gi_emitter *emit;
    size_t nemit;
    uint32_t *emit_of_triangle; /* first entry of a triangle, or UINT32_MAX */
    double emitter_radiance;   /* L0 bar                                 */
    float diag;                /* scene diagonal                          */
    int any_transmission;      /* some material has tau_d or tau_s > 0    */
    unsigned effects;
    unsigned threads;

    /* particle pass */
    qmc_seq *seq;
    unsigned dims;
    double *L;                 /* 6 per element: L_Ak after the pass     */
    double *prev;              /* 6 per element: L_Ak at the last step   */
    uint64_t paths;            /* N of the estimate (steps ended)         */
    uint64_t next_path;        /* paths replayed so far                   */
    unsigned below;            /* successive Deltas below eps             */
    uint64_t min_paths;        /* the eps test stops no pass before these
                                  (the progressive driver's, else 0)     */
    int pass_open;             /* between qmc_gi_pass_begin and _end      */
    int pass_done;             /* converged, or failed                    */
    qmc_status pass_error;     /* why a replay or step_end failed, else OK */
    int simulated;
    double *delta;
    size_t ndelta, cap_delta;
    qmc_photonmap *photons;    /* power of the path, not divided by N    */
    uint32_t *lamp_entry;      /* QMC__GI_LAMPS per element, or NULL      */
    float *lamp_power;
    uint32_t *lamp_hits;       /* first hits per element                  */
    qmc_photonmap *caustics;   /* the caustic photons again, on their own
                                  (k-nearest among them alone)           */
    qmc_gi_report report;

    /* Exact sums (sums.c). slot[k]: the first of element k's sides in
     * the sums (3 each), UINT32_MAX for a non-diffuse element. total: of
     * the steps ended; step: of the current step; wsum: per worker, of
     * its paths of the current trace; nsums items each (3 per slot, then
     * the counters). lamps and wlamps (per worker): the lamp sets of the
     * pass, per element, NULL without guided lamps. */
    uint32_t *slot;
    size_t nsums;
    unsigned nworkers;
    int sum_scale;
    double sum_unit;           /* 2^(sum_scale - QMC__GI_FIXED_FRAC)     */
    qmc__gi_fixed *total, *step, *wsum;
    qmc__gi_lamp_set *lamps, *wlamps;
    uint64_t *mask;            /* qmc_gi_sums_mask's, or NULL            */
    /* The element sides each worker's hits reached since its sums were
     * last gathered (worker 0: the step's), nwords 64-bit words each, so
     * that the end of a step touches those alone; step_dense: the step's
     * sums may hold more (a driver wrote them through qmc_gi_sums). */
    uint64_t *reached;
    size_t nwords;
    int step_dense;
    double *total_d;           /* the pass's sums as doubles (L_Ak's)     */
    qmc__gi_fixed *packed;     /* qmc_gi_sums_pack's, or NULL            */
    unsigned char *wused;      /* per worker: 1 its sums, 2 its lamps hold
                                  something not yet gathered            */
    /* The photons of qmc_gi_trace_sums (not yet in a map): decoded, in
     * segments of paths, until qmc_gi_pass_end or
     * qmc_gi_photons_assemble. */
    unsigned char *local;      /* header, segments, photons (photons.c)  */
    size_t local_size, local_cap;
    int assembled;             /* the map came from qmc_gi_photons_assemble */

    /* qmc_gi_trace: its blocks and one returned buffer kept for reuse
     * (each call would otherwise fault in fresh pages) */
    void *trace_ctx;
    unsigned char *trace_spare, *trace_lent;
    size_t trace_spare_cap, trace_lent_cap;

    /* rendering */
    qmc_seq *pixel_seq;
    uint64_t pixel_seed;       /* the seed pixel_seq was made with        */
    qmc_gi_render_stats rstats;
    /* The randomisation of the render: 0 for qmc_gi_render's fixed one,
     * else a key per pass of qmc_gi_render_progressive that seeds the
     * pixel samples and every Cranley-Patterson shift. */
    uint64_t pass_key;
    /* NULL, or per pixel of the image being rendered: its samples are
     * samples_per_pixel << spp_shift[pixel] (the progressive driver sends
     * more samples where the passes so far varied most). */
    const uint8_t *spp_shift;
    /* NULL, or per pixel: its SCR rays are indirect_rays << scr_shift
     * (at most QMC__GI_SCR_SHIFT_MAX); and NULL, or per pixel, where the
     * render writes the luminance of the indirect term it added, for the
     * progressive driver's allocation of them. */
    const uint8_t *scr_shift;
    float *indirect_out;
    /* NULL, or per pixel: where the render writes the variance of the
     * pass's pixel luminance from the spread of its own samples, so that
     * the first pass can already say where samples are needed. */
    float *spread_out;
    qmc_seq *path_seq;         /* QMC_GI_METHOD_PATH's camera paths       */
    uint64_t path_seed;
    qmc_gi_image_report irep;  /* of qmc_gi_render_progressive            */
    struct accum *acc;         /* its sums while it runs, else NULL       */
    /* The element bias estimate (bias.c): coarse elements; coarse[0].of
     * NULL when the mesh has no bound or nothing coarser can be formed. */
    qmc__gi_coarse coarse[QMC__GI_COARSE_LEVELS];
    /* NULL, or per pixel of the image being rendered: the luminance of
     * the indirect term read from the coarse elements less the one read
     * from the elements (per level j, at j * pixels) */
    float *bias_probe;
};



/* Small vector helpers in double. */
static inline double qmc__gi_mean3(const double v[3])
{
    return (v[0] + v[1] + v[2]) / 3.0;
}

/* Rec. 709 luminance, as the error estimates and the docs measure it. */
static inline double qmc__gi_luminance(const double rgb[3])
{
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}

/* The variance of the mean of n samples whose sum is `sum` and whose
 * squares sum to `sq` (0 for fewer than two). */
static inline double qmc__gi_sample_spread(double sum, double sq, unsigned n)
{
    if (n < 2)
        return 0;
    double v = (sq - sum * sum / n) / (n - 1.0) / n;
    return v > 0 ? v : 0.0;
}

static inline double qmc__dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void qmc__cross3(const double a[3], const double b[3],
                               double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static inline int qmc__normalize3(double v[3])
{
    double n = sqrt(qmc__dot3(v, v));
    if (!(n > 0) || !isfinite(n))
        return 0;
    v[0] /= n;
    v[1] /= n;
    v[2] /= n;
    return 1;
}

/* The element and material of triangle t. */
static inline uint32_t qmc__gi_element_of(const qmc_gi *g, uint32_t t)
{
    return g->tri_element[t];
}

/* The area of triangle t. */
static inline double qmc__gi_triangle_area(const qmc_gi *g, size_t t)
{
    const float *a = g->xyz + 3 * g->tri[3 * t];
    const float *b = g->xyz + 3 * g->tri[3 * t + 1];
    const float *c = g->xyz + 3 * g->tri[3 * t + 2];
    double e1[3], e2[3], n[3];
    for (int i = 0; i < 3; i++) {
        e1[i] = (double)b[i] - a[i];
        e2[i] = (double)c[i] - a[i];
    }
    qmc__cross3(e1, e2, n);
    return 0.5 * sqrt(qmc__dot3(n, n));
}

/* The material and area of an element (the solver's copies, read on
 * every hit). */
static inline uint32_t qmc__gi_material_of(const qmc_gi *g, uint32_t element)
{
    return g->elem_material[element];
}

static inline double qmc__gi_element_area(const qmc_gi *g, uint32_t element)
{
    return g->elem_area[element];
}

/* The area of an element side that light can reach (cover.c): what its
 * L_Ak is the mean over. */
static inline double qmc__gi_side_area(const qmc_gi *g, uint32_t element,
                                       int back)
{
    return g->side_area[2 * (size_t)element + (back ? 1 : 0)];
}

/* Whether a hit on the given side lies in a covered cell (cover.c). */
static inline int qmc__gi_hit_covered(const qmc_gi *g, const qmc_hit *h,
                                      int back)
{
    return g->tri_cover &&
           ((g->tri_cover[2 * (size_t)h->prim + (back ? 1 : 0)] >>
             qmc__gi_cell_of(h->u, h->v)) & 1u);
}

/* Point on the emitter chosen by u[0] with (u[1], u[2]): position, unit
 * normal of the emitting side; returns the entry. */
const qmc__gi_emitter *qmc__gi_sample_emitter(const qmc_gi *g,
                                              const double u[3], double p[3],
                                              double n[3]);
/* Point (u1, u2) on the triangle of entry e, area-preserving. */
void qmc__gi_emitter_point(const qmc_gi *g, const qmc__gi_emitter *e,
                           double u1, double u2, double p[3], double n[3]);

/* Cast a ray from p (on a surface with normal n, offset along the side of
 * dir) in direction dir; returns 1 on a hit. */
int qmc__gi_cast(const qmc_gi *g, const double p[3], const double n[3],
                 const double dir[3], float tfar, qmc_hit *h);
/* Shadow ray from p to q (both on surfaces with normals np, nq): 0 when
 * blocked, else 1 and the transmittance of the thin transmitting surfaces
 * crossed (1 without them) in t[3]. */
int qmc__gi_visible(const qmc_gi *g, const double p[3], const double np[3],
                    const double q[3], const double nq[3], double t[3]);
/* Hit point in double. */
void qmc__gi_hit_point(const qmc_gi *g, const qmc_hit *h, double p[3]);

/* Cosine-distributed direction about n from (u0, u1). */
void qmc__gi_cosine_dir(const double n[3], double u0, double u1,
                        double out[3]);

/* What a particle or a camera path does at a surface of material m, from
 * one coordinate v: Russian roulette first (when `roulette`, survival
 * m->survival), then reflection or transmission (probability
 * m->p_reflect), then straight through (tau_s) or diffusely through
 * (tau_d). w (the path's weight) takes the factors that keep the estimate
 * unbiased; on QMC__GI_REFLECT, *v is what is left of the coordinate
 * (uniform in [0,1)) for the choice of the Ward lobe. */
enum {
    QMC__GI_ABSORBED = 0,
    QMC__GI_REFLECT = 1,
    QMC__GI_STRAIGHT = 2,
    QMC__GI_DIFFUSE_THROUGH = 3
};
int qmc__gi_choose_scatter(const qmc__gi_material *m, int roulette, double *v,
                           double w[3]);

/* A point where a ray met a surface: n is the normal on the side the
 * ray came from (the side of wo). */
typedef struct qmc__gi_surface {
    double p[3], n[3], wo[3];
    uint32_t element, material, triangle;
    int front;
} qmc__gi_surface;
/* First hit of a ray from org along dir (org not on a surface; t: the
 * distance along the unit dir). 0 when it leaves the scene. */
int qmc__gi_first_surface(const qmc_gi *g, const double org[3],
                          const double dir[3], qmc__gi_surface *s, float *t);
/* The same from a point on the surface `from` (offset off it). */
int qmc__gi_next_surface(const qmc_gi *g, const qmc__gi_surface *from,
                         const double dir[3], qmc__gi_surface *s);

/* The pinhole camera of an image: eye, and the view direction and the
 * image plane's half-extents scaled so that pixel (px, py) maps to
 * dir + (px/w - 1/2) right + (1/2 - py/h) up. */
typedef struct qmc__gi_view {
    uint32_t w, h;
    double org[3], dir[3], right[3], up[3];
} qmc__gi_view;
/* 0 for a degenerate camera (non-finite, vd zero, vu parallel to vd,
 * angles outside (0, 180)). */
int qmc__gi_view_init(qmc__gi_view *v, const qmc_camera *cam, uint32_t w,
                      uint32_t h);
/* Unit direction through image point (px, py), in pixels from the top
 * left corner. */
void qmc__gi_view_ray(const qmc__gi_view *v, double px, double py,
                      double dir[3]);

/* Run fn(ctx, item) for item in 0..count-1 on the solver's threads; each
 * worker gets its index in 0..threads-1. Returns QMC_ERR_OUT_OF_MEMORY
 * if threads cannot be started (the work is then done on this thread). */
typedef void (*qmc__gi_work_fn)(void *ctx, unsigned worker, size_t item);
qmc_status qmc__gi_parallel(unsigned threads, size_t count,
                            qmc__gi_work_fn fn, void *ctx);

double qmc__gi_now(void);

/* QMC_GI_METHOD_PATH: rows y0 .. y0 + rows - 1 of the view's image into
 * rgb (rows * w * 3 floats), samples_per_pixel camera paths a pixel,
 * seeded by pass_key. Errors: QMC_ERR_OUT_OF_MEMORY, QMC_ERR_STATE
 * (cancelled). */
qmc_status qmc__gi_path_render(qmc_gi *g, const qmc__gi_view *view,
                               uint32_t y0, uint32_t rows, float *rgb);
/* The arguments of an image call: QMC_ERR_INVALID_ARG (NULL, a zero
 * size), QMC_ERR_RANGE (more than 2^28 pixels), else QMC_OK. */
qmc_status qmc__gi_check_image(const qmc_gi *g, const qmc_camera *cam,
                               uint32_t width, uint32_t height,
                               const float *rgb);
/* The solver's render of rows y0 .. y0 + rows - 1 (qmc_gi_render_rows
 * without its checks; the particle pass must have ended). */
qmc_status qmc__gi_solver_render(qmc_gi *g, const qmc_camera *cam,
                                 uint32_t width, uint32_t height, uint32_t y0,
                                 uint32_t rows, float *rgb);
/* The particle pass's sequence for a pass of qmc_gi_render_progressive:
 * pass 0 the options' own (sampler, scramble, seed), pass p > 0 seeded
 * by p and scrambled (when the options ask for none: Owen's scrambling
 * for Sobol', random digit permutations for the others; drand48 and EICG
 * by their seed alone). On failure the old one stays. */
qmc_status qmc__gi_particle_seed(qmc_gi *g, uint64_t pass);
/* (Re)create path_seq for the current pass_key. */
qmc_status qmc__gi_path_seq(qmc_gi *g);
/* Free a render by passes left open (qmc_gi_passes_begin without
 * qmc_gi_passes_end); nothing when none is. */
void qmc__gi_passes_free(qmc_gi *g);

/* Find the covered cells of every triangle and the open area of every
 * element side (both sides' areas whole when opt.reachable_area is 0).
 * Needs the tree. Errors: QMC_ERR_OUT_OF_MEMORY. */
qmc_status qmc__gi_cover_build(qmc_gi *g);

/* Form the coarse elements of the bias estimate once (none when the mesh
 * has no bound or a level would not be coarser). Errors:
 * QMC_ERR_OUT_OF_MEMORY. */
qmc_status qmc__gi_coarse_build(qmc_gi *g);
/* The coarse elements' L from L, after a particle pass. */
void qmc__gi_coarse_update(qmc_gi *g);
void qmc__gi_coarse_free(qmc_gi *g);
/* The sums of a solver (sums.c): allocate, free, zero; the workers'
 * sums into the step's and their lamp sets into the pass's; the lamp
 * sets into lamp_entry / lamp_power / lamp_hits (QMC_ERR_PARSE for a set
 * no pass can make). */
qmc_status qmc__gi_sums_create(qmc_gi *g);
void qmc__gi_sums_free(qmc_gi *g);
void qmc__gi_compact_free(qmc_gi *g);
void qmc__gi_sums_reset(qmc_gi *g);
void qmc__gi_sums_gather_workers(qmc_gi *g);
void qmc__gi_lamps_gather_workers(qmc_gi *g);
/* Where worker w adds its hits: the step's sums and the pass's lamps for
 * worker 0, its own for the others (lamps NULL without guided lamps). */
qmc__gi_fixed *qmc__gi_worker_sums(qmc_gi *g, unsigned w);
qmc__gi_lamp_set *qmc__gi_worker_lamps(qmc_gi *g, unsigned w);
uint64_t *qmc__gi_worker_reached(qmc_gi *g, unsigned w);
/* Call fn(g, slot, arg) for each element side set in bits (nwords). */
void qmc__gi_each_slot(qmc_gi *g, const uint64_t *bits,
                       void (*fn)(qmc_gi *g, size_t slot, void *arg),
                       void *arg);
qmc_status qmc__gi_lamps_publish(qmc_gi *g);
/* This process's photons of qmc_gi_trace_sums (photons.c): forget them
 * (the next pass), free them; room for a segment of paths
 * [first, first + count) with `photons` photons (*out: where they go);
 * into the maps in path order when no assembly made them. */
void qmc__gi_local_reset(qmc_gi *g);
void qmc__gi_local_free(qmc_gi *g);
qmc_status qmc__gi_local_segment(qmc_gi *g, uint64_t first, uint64_t count,
                                 uint64_t photons, qmc_photon **out);
qmc_status qmc__gi_local_store(qmc_gi *g);
/* A photon into the map, and into the caustic map when it is caustic
 * (particle.c); new maps reserving room for exactly so many photons. */
qmc_status qmc__gi_store_photon(qmc_gi *g, const qmc_photon *ph);
qmc_status qmc__gi_photon_maps(qmc_gi *g, uint64_t photons, uint64_t caustic);
/* Free what qmc_gi_trace keeps between calls. */
void qmc__gi_trace_cache_free(qmc_gi *g);

#endif
