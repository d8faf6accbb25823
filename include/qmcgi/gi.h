/*
 * libqmcgi: quasi-Monte Carlo global illumination.
 *
 * gi.h: the radiance functionals (paper section 4): the solver that ties
 * the modules together.
 *
 *  1. Particle pass (qmc_gi_simulate): N light paths from the emitters,
 *     path i driven by point i of ONE low-discrepancy (or pseudo-random)
 *     sequence of the seq module. Every hit adds the diffusely reflected
 *     radiance to the mean radiance L_Ak of its surface element and, when
 *     the scene has specular materials, stores a photon (caustic photons
 *     flagged). Every dn paths the change of the L_Ak is measured
 *     (Keller's Delta) and the pass stops when it stays below eps for T
 *     successive steps, or at the path budget.
 *  2. Rendering (qmc_gi_render): a pinhole camera; per pixel sample the
 *     emission, direct light by shadow rays to the emitters (the lamps
 *     each element saw in the pass guide the choice), indirect diffuse
 *     light by cosine-distributed rays that read L_Ak (or, element-free,
 *     a photon estimate at the point they hit; shared between
 *     neighbouring pixels of one surface by the discontinuity buffer),
 *     specular reflection by recursion along a Ward-sampled direction
 *     ending in a photon density estimate, and caustics from the caustic
 *     photons.
 *  3. The same in parts, for drivers that spread the work over
 *     processes (qmc_gi_pass_begin ..., qmc_gi_render_rows).
 *
 * Only the terms the scene's materials call for run; the report says which.
 * Results are bit-identical for any number of threads.
 *
 * The coordinates of path i (point i of a (5 + 3 max_depth)-dimensional
 * sequence) are, in this fixed order:
 *   u0        emitter triangle and side (inversion of the power CDF)
 *   u1, u2    point on it: b0 = 1 - sqrt(u1), b1 = sqrt(u1)(1 - u2),
 *             b2 = sqrt(u1) u2 (area-preserving)
 *   u3, u4    emission direction, cosine-distributed: sin^2 theta = u3,
 *             phi = 2 pi u4
 *   per hit j: u(5+3j), u(6+3j) the scattered direction (Ward sampling by
 *             inversion) and u(7+3j) Russian roulette and the lobe choice
 *             (survival when u < q, then u/q picks the lobe). Under
 *             QMC_GI_SCATTER_COSINE, u(5+3j), u(6+3j) give a
 *             cosine-distributed direction and u(7+3j) only the roulette.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_GI_H
#define QMCGI_GI_H

#include <stddef.h>
#include <stdint.h>

#include "qmcgi/common.h"
#include "qmcgi/scene.h"
#include "qmcgi/seq.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct qmc_gi qmc_gi;

/* How light paths end. */
typedef enum qmc_gi_termination {
    /* Russian roulette with survival probability q = min(1, max channel of
     * the path's throughput change), unbiased up to the cap max_depth
     * (bias below rho_max^max_depth). The default. */
    QMC_GI_RUSSIAN_ROULETTE = 0,
    /* Exactly max_depth recorded hits (the paper's M): the expectation of
     * the furnace is L0 (1 - rho^(M+1)) / (1 - rho). */
    QMC_GI_FIXED_DEPTH = 1
} qmc_gi_termination;

/* How the particles choose the scattered direction at a hit (the
 * paper's Table 2 compares the two: its "inv." rows invert the BRDF). */
typedef enum qmc_gi_scatter {
    /* Importance sampling of the full Ward BRDF by inversion (diffuse,
     * glossy and mirror lobes); the path weight is f cos / pdf. The
     * default. */
    QMC_GI_SCATTER_BRDF = 0,
    /* Only the cosine term is sampled (cos theta / pi), and the path
     * weight is pi f(wi, wo): the same expectation for the diffuse and
     * glossy parts, more variance where the BRDF is peaked. A mirror
     * (delta) lobe cannot be reached by a direction drawn this way: its
     * energy is lost, so mirror scenes are biased under this mode; so is
     * a path whose power leaves the float range (2^100) after bounces on
     * sharp glossy lobes at grazing angles, where pi f is unbounded: it
     * ends there. A
     * photon is flagged caustic when the glossy part of the weight of the
     * last bounce exceeded its diffuse part. */
    QMC_GI_SCATTER_COSINE = 1
} qmc_gi_scatter;

/* Where the rendering's indirect diffuse term (the SCR rays) reads the
 * light leaving the surfaces it reaches. */
typedef enum qmc_gi_indirect {
    /* The mean radiance L_Ak of the element hit (the paper's method): one
     * value per element, so the result depends on the element size. The
     * default. */
    QMC_GI_INDIRECT_ELEMENTS = 0,
    /* Element-free (the paper's own suggestion, Jensen's final gathering):
     * the radiance rho_d E / pi at the hit point, E estimated from the k
     * nearest photons of the global photon map (every hit of the
     * particle pass is then stored as a photon). Storage no longer
     * depends on the elements; a gather costs a k-nearest query. */
    QMC_GI_INDIRECT_PHOTONS = 1
} qmc_gi_indirect;

/* How the rendering picks the lamp of a shadow ray. */
typedef enum qmc_gi_lamps {
    /* Guided by the particle pass (the default): each surface element
     * keeps the lamps (emitting element sides) whose paths reached it
     * directly, with the power they brought; half of its shadow rays
     * pick among those by that power, half by emitted power over all
     * lamps, and every ray is weighed by the mixture's density (unbiased;
     * the second half keeps every lamp reachable). Lamps hidden from an
     * element are then seldom tried: in scenes of many rooms and lamps,
     * far less speckle. An element is not guided (power alone) when
     * fewer than 32 first hits reached it or when it saw 8 lamps or
     * more, and a lamp meshed into many elements counts as many lamps. */
    QMC_GI_LAMPS_GUIDED = 0,
    /* By emitted power alone, the same for every point. */
    QMC_GI_LAMPS_BY_POWER = 1
} qmc_gi_lamps;

/* How an image is computed (qmc_gi_options.method). */
typedef enum qmc_gi_method {
    /* Keller's method: the particle pass estimates L_Ak, the rendering
     * reads it through the indirect term (see the top of this header).
     * The default. */
    QMC_GI_METHOD_SOLVER = 0,
    /* A plain path tracer from the camera, the reference integrator: at
     * every hit next-event estimation (one shadow ray to an emitter point
     * chosen by power, weighed against the BRDF-sampled direction by the
     * power heuristic), then a direction from the full Ward BRDF (diffuse,
     * glossy, mirror) or through a thin surface (tau_s straight on,
     * tau_d diffusely to the other side), Russian roulette on the
     * material's albedo, at most max_depth surfaces after the first.
     * Unbiased but for that cap. No particle pass, no elements, no
     * photons: the path's coordinates come from an Owen-scrambled Sobol'
     * sequence (2 + 6 max_depth dimensions; point k of a pixel is the
     * pixel's k-th sample, shifted modulo 1 by a hash of the pixel). */
    QMC_GI_METHOD_PATH = 1
} qmc_gi_method;

/* Progress: phase 0 = particle pass (done/total in paths, total = the
 * path budget), phase 1 = rendering (done/total in rows), phase 2 = the
 * passes of qmc_gi_render_progressive (done = passes ended, total =
 * max_passes; qmc_gi_image_report_get gives the estimate so far). Called from the
 * thread that called qmc_gi_simulate / qmc_gi_render, between steps of
 * work. Return non-zero to cancel: the call then returns QMC_ERR_STATE. */
typedef int (*qmc_gi_progress_fn)(void *user, int phase, uint64_t done,
                                  uint64_t total);

/* Options of qmc_gi_create. Fill with qmc_gi_options_default(). */
typedef struct qmc_gi_options {
    size_t struct_size;
    qmc_seq_kind sampler;     /* default QMC_SEQ_HALTON (the paper's)      */
    qmc_scramble scramble;    /* default QMC_SCRAMBLE_NONE                 */
    uint64_t seed;            /* scrambling / MC seed, default 0           */
    qmc_gi_termination termination; /* default Russian roulette            */
    unsigned max_depth;       /* M: hits per path, 1..64; default 32 under
                                 Russian roulette, give it for FIXED_DEPTH */
    /* Adaptive termination: every dn paths Delta(N - dn, N) is computed;
     * the pass stops once T successive values are below eps, or after
     * max_paths. eps <= 0 disables the test (max_paths paths are run). */
    double eps;               /* default 0.002                             */
    uint64_t dn;              /* default 10000                             */
    unsigned T;               /* default 3                                 */
    uint64_t max_paths;       /* default 10^6                              */
    unsigned threads;         /* 0 = one per online CPU (default)          */
    /* Rendering. */
    unsigned samples_per_pixel;  /* antialiasing samples, default 4; the
                                    path tracer's camera paths a pixel     */
    unsigned direct_samples;     /* shadow rays per pixel sample, default 1;
                                    with one cosine ray a sample that adds
                                    the emission it meets, the two weighed
                                    by the power heuristic (0: neither)     */
    unsigned indirect_rays;      /* SCR, cosine rays per pixel, default 81  */
    unsigned buffer_size;        /* discontinuity buffer n (n x n subsets),
                                    1 = off; default 3                      */
    unsigned specular_depth;     /* specular recursion levels, default 3    */
    double photon_radius;        /* ball radius r, metres; 0 = automatic
                                    (1/100 of the scene diagonal, default)  */
    qmc_gi_progress_fn progress; /* NULL = none                            */
    void *progress_user;
    const qmc_allocator *allocator; /* NULL = malloc/free                  */
    qmc_gi_scatter scatter;   /* default QMC_GI_SCATTER_BRDF                */
    qmc_gi_indirect indirect; /* default QMC_GI_INDIRECT_ELEMENTS           */
    /* QMC_GI_INDIRECT_PHOTONS: photons per estimate (k, 1..4096, default
     * 64), looked for within gather_radius metres (0 = automatic: 1/10
     * of the scene diagonal, the default); fewer found within it give
     * the estimate over the whole ball. */
    unsigned gather_photons;
    double gather_radius;
    /* The surface elements A_k: NULL (default) takes the scene's elements
     * as they are; otherwise qmc_gi_create re-meshes the scene with these
     * options (qmc_scene_remesh) and works on that copy, which the solver
     * owns (qmc_gi_scene). The pointer is read by qmc_gi_create only. */
    const qmc_scene_mesh_options *mesh;
    /* The photon estimate at the last specular level: 0 (default) takes
     * every photon in the ball of photon_radius; k (1..4096) the k
     * nearest within it (Jensen's adaptive radius: smaller where photons
     * are dense, so less blur and steadier noise), bounded by
     * photon_radius, or by 1/20 of the scene diagonal when that is 0.
     * The caustics likewise, among the caustic photons alone (a map of
     * their own). */
    unsigned photon_nearest;
    qmc_gi_lamps lamps;       /* default QMC_GI_LAMPS_GUIDED                */
    qmc_gi_method method;     /* default QMC_GI_METHOD_SOLVER               */
    /* qmc_gi_render_progressive: independent passes until the estimated
     * relative RMSE of the image is at most target_error (0: no target),
     * or time_budget seconds of wall clock have passed (0: none), or
     * max_passes passes have run, or the estimated element bias alone is
     * above the target with the noise under a third of it
     * (QMC_GI_STOP_BIAS); the first reached wins. The estimate
     * needs min_passes passes (2..65536) before a target can stop. */
    double target_error;      /* default 0.015                              */
    double time_budget;       /* default 0                                  */
    unsigned max_passes;      /* default 256 (1..65536)                     */
    unsigned min_passes;      /* default 4                                  */
    /* qmc_gi_render_progressive: from the second pass on, a pixel gets
     * samples_per_pixel times 2^s samples (s = 0..8), about in proportion
     * to how much its pass values varied so far (after the first pass,
     * its own samples in it; the allocation of least MSE for the cost),
     * and at least as many as its 3 x 3 neighbours:
     * the edges of lamps and of bright reflections, which hold most of an
     * image's error, get up to 256 times the samples. On the Cornell box
     * at 128 x 128 a pass then casts 1.4 (solver) to 1.8 (path tracer)
     * times the rays of a plain one (docs/gi.md). 1 (default) on, 0 off. */
    int adaptive_samples;
    /* With adaptive_samples, the solver's SCR rays likewise: from the
     * third pass on, a pixel casts indirect_rays times 2^t (t = 0..8),
     * about in proportion to how much its indirect term varied over the
     * passes so far, and at most max_indirect_rays (default 1296, 16
     * times the default indirect_rays; at most indirect_rays: no growth;
     * at most 2^20). */
    unsigned max_indirect_rays;
    /* 1 (default): an element's L_Ak is the mean over the part of it that
     * light can reach. Each triangle is cut into 64 cells; a cell that
     * lies under something in contact with it (the floor under a block)
     * or in a gap thinner than 1/5000 of the scene's diagonal (a ceiling
     * behind a lamp hung just below it) is left out, with the hits there.
     * Without this, the elements that straddle such a contact mix its
     * darkness, or the light trapped in the gap, into what is seen next to
     * it: a light leak (docs/gi.md, "Light leaks"). A side covered all
     * over keeps its whole area. Costs a few rays a triangle and up to 128
     * a triangle across a contact, once, in qmc_gi_create. It applies to
     * the solver's render through the elements (QMC_GI_METHOD_SOLVER with
     * QMC_GI_INDIRECT_ELEMENTS), the only one that reads L_Ak. 0: the
     * mean over the whole area, as in the paper. */
    int reachable_area;
    /* qmc_gi_render_progressive, with a target_error: the target is met
     * only when, besides the image's estimate, the mean luminance of
     * every surface (original face) that fills at least 1/256 of the
     * image has an estimated standard error of at most surface_fraction
     * times target_error, relative to the surface's mean (or to a tenth
     * of the image's, if that is larger); see estimated_surface_error.
     * The image's RMSE weighs a dark face by its few pixels, while its
     * error is seen over the whole face. The default 0.25 keeps each
     * such surface within about two thirds of the target at 2.7 standard
     * errors. When a surface's error is what holds the render and it
     * comes mostly from the particle pass (its pixels' errors moving
     * together), the solver doubles the paths of the following passes'
     * particle passes (up to max_paths). 0: no surface test. */
    double surface_fraction;
} qmc_gi_options;

/* Fill *opt with the defaults above. NULL is a no-op. Thread-safe. */
QMC_API void qmc_gi_options_default(qmc_gi_options *opt);

/* The terms of the radiance decomposition (bits of qmc_gi_report.effects). */
#define QMC_GI_EMISSION 0x01u  /* L0                                        */
#define QMC_GI_DIRECT 0x02u    /* Tfd L0: shadow rays                       */
#define QMC_GI_INDIRECT 0x04u  /* Tfd Tfd' L: L_Ak of the particle pass     */
#define QMC_GI_SPECULAR 0x08u  /* Tfs L: recursion + photon ball estimate   */
#define QMC_GI_CAUSTICS 0x10u  /* Tfd Tfs L: caustic photons                */
#define QMC_GI_PHOTONS 0x20u   /* a photon map was built                    */
#define QMC_GI_GATHER 0x80u     /* the indirect term reads the photon map
                                     (QMC_GI_INDIRECT_PHOTONS), not L_Ak   */
#define QMC_GI_TRANSMISSION 0x40u /* thin surfaces transmit (MGF td, ts):
                                     tau_s straight through, tau_d
                                     diffusely to the other side; the
                                     rendering passes shadow and camera
                                     rays through tau_s and leaves tau_d out */

/* What qmc_gi_simulate did. Delta history: delta[i] = Delta((i+1) dn,
 * (i+2) dn) ... see delta_count; owned by the solver, valid until the next
 * qmc_gi_simulate, qmc_gi_pass_begin, qmc_gi_step_end (which may move it)
 * or qmc_gi_destroy. */
typedef struct qmc_gi_report {
    size_t struct_size;
    uint64_t paths;            /* N used                                   */
    int converged;             /* 1: stopped by the eps test               */
    unsigned effects;          /* QMC_GI_* bits the scene calls for        */
    const double *delta;       /* Delta after each step of dn paths        */
    size_t delta_count;
    uint64_t rays;             /* rays cast by the particle pass           */
    uint64_t hits;             /* hits recorded (deposits)                 */
    uint64_t photons;          /* photons stored (global map)              */
    uint64_t caustic_photons;  /* of which caustic                         */
    double seconds_paths;      /* tracing the paths (wall clock)           */
    double seconds_reduce;     /* accumulating L_Ak, storing photons       */
    double seconds_balance;    /* building the photon kd-tree              */
    double emitter_radiance;   /* L0 bar: norm of the area-weighted mean
                                  emission (the Delta normaliser)          */
    size_t elements;           /* surface elements the pass estimated     */
    double element_max_edge;   /* the mesh bound they were made with, m
                                  (0: one element per face, or the host's
                                  own elements)                           */
} qmc_gi_report;

/* Create a solver for a finished scene. The scene must outlive the
 * solver and not change. Re-meshes it when opt->mesh is set, builds the
 * ray caster over the scene, the Ward materials and the emitter table,
 * and decides the effects.
 * Errors: QMC_ERR_INVALID_ARG (NULL, scene not finished, bad options:
 * unknown sampler, max_depth 0 or > 64, dn 0, NaN eps, samples 0, bad
 * mesh options...), QMC_ERR_RANGE (the mesh would be too fine for the
 * scene module), QMC_ERR_UNSUPPORTED (the scene has no emitter),
 * QMC_ERR_OUT_OF_MEMORY.
 * *out is NULL on failure. Thread-safe (for distinct out). */
QMC_API qmc_status qmc_gi_create(qmc_gi **out, const qmc_scene *scene,
                                 const qmc_gi_options *opt);

/* Free the solver. NULL is a no-op. */
QMC_API void qmc_gi_destroy(qmc_gi *g);

/* The scene the solver works on: the one given to qmc_gi_create, or its
 * re-meshed copy (opt->mesh), owned by the solver and valid until
 * qmc_gi_destroy. Element k of qmc_gi_element_radiance is element k of
 * this scene (qmc_scene_element_get(...)->face names its original face).
 * NULL for NULL. Thread-safe. */
QMC_API const qmc_scene *qmc_gi_scene(const qmc_gi *g);

/* The QMC_GI_* effects the scene calls for (0 for NULL). Thread-safe. */
QMC_API unsigned qmc_gi_effects(const qmc_gi *g);

/* Run the particle pass (again from zero if it ran before) and fill *rep
 * (may be NULL; set rep->struct_size). Errors: QMC_ERR_INVALID_ARG,
 * QMC_ERR_OUT_OF_MEMORY, QMC_ERR_STATE (cancelled by the progress
 * callback; the estimate of the paths done so far is kept). Uses
 * opt.threads threads; the result does not depend on their number.
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_simulate(qmc_gi *g, qmc_gi_report *rep);

/* The report of the last particle pass (of qmc_gi_simulate, of
 * qmc_gi_pass_end, or of the last pass of qmc_gi_render_progressive) into
 * *rep, as qmc_gi_simulate fills it; all zero but the effects and the
 * element count before one. Errors: QMC_ERR_INVALID_ARG (NULL,
 * struct_size below sizeof(size_t)). Thread-safe, not while another
 * thread runs a pass on g. */
QMC_API qmc_status qmc_gi_report_get(const qmc_gi *g, qmc_gi_report *rep);

/* ------------------------------------------------------------------------
 * The particle pass in steps, for drivers that spread it over processes
 * (examples/qmcgi_render_mpi.c). qmc_gi_simulate is this loop on one
 * process:
 *
 *   qmc_gi_pass_begin(g);
 *   while (qmc_gi_pass_next(g, &first, &count)) {      // a step of dn paths
 *       // each process traces a part of [first, first + count) into its
 *       // own sums:
 *       qmc_gi_trace_sums(g, part_first, part_count);
 *       // the step's sums of all processes are added up (an allreduce
 *       // with qmc_gi_sums_add as its operation), in place (or packed:
 *       // qmc_gi_sums_mask, _pack, _unpack):
 *       qmc_gi_sums(g, QMC_GI_SUMS_STEP, &items, &n);   allreduce(items, n)
 *       qmc_gi_step_end(g, &done);                     // the estimate, Delta
 *       if (done) break;
 *   }
 *   qmc_gi_sums(g, QMC_GI_SUMS_PASS, &items, &n);       allreduce(items, n)
 *   qmc_gi_photons_local(g, &buf, &size);              allgather(buf, size)
 *   qmc_gi_photons_assemble(g, all, all_size);         // in path order
 *   qmc_gi_pass_end(g, &rep);                          // the photon map
 *
 * The sums are exact (integers in fixed point, below), so their total
 * does not depend on how the paths were split or in which order the
 * parts were added: every process ends with the same L_Ak, Delta
 * history, termination, lamps and (assembled in path order) photon map,
 * bit for bit equal to qmc_gi_simulate's (same options, same scene). On
 * one process the allreduce, the allgather and the assembly are left
 * out. What a step sends is the step's sums, 16 bytes per element side
 * and channel (packed: of the sides the step reached, and a bit per
 * side), whatever the number of paths or processes; the photons travel
 * once, at the end.
 *
 * The L_Ak sums. A hit adds the power of its path (per channel) to its
 * element side; L_Ak = rho_d / (pi |A_k|) times that sum over N. The
 * sums are 128-bit unsigned integers in units of 2^(s - 50), where 2^s
 * is the first power of two above the largest power Pmax a path starts
 * with (every path starts with about the emitted power, the emission
 * being sampled by power): each hit's power is rounded once to the
 * nearest unit (2^-50 to 2^-49 of Pmax, at most 1.8e-15 Pmax; a hit
 * below half a unit adds nothing), then added exactly. Range: a sum (of
 * one step, of the pass) below 2^128 units, at least 2^78 Pmax (about
 * 3e23 Pmax). A sum that would pass it saturates, and qmc_gi_step_end
 * then fails with QMC_ERR_RANGE.
 *
 * The older exchange, qmc_gi_trace / qmc_gi_replay, still works: every
 * process replays every hit of the step in path order (O(N) traffic and
 * replay per process); its sums are the same exact ones.
 * The buffers are in the native byte order and layout of this build:
 * exchange them between processes of the same build only.
 * ---------------------------------------------------------------------- */

/* Start a pass (discarding the last one). Errors: QMC_ERR_INVALID_ARG.
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_pass_begin(qmc_gi *g);

/* The next step's paths [*first, *first + *count): returns 1, or 0 when the
 * pass has ended (converged, budget spent, a failed replay, no pass
 * begun; NULL arguments). Thread-safe with other const calls. */
QMC_API int qmc_gi_pass_next(const qmc_gi *g, uint64_t *first,
                             uint64_t *count);

/* Trace paths [first, first + count) on the solver's threads and return
 * their hits in a new buffer (*buf, *size bytes; free it with
 * qmc_gi_trace_free). Needs no pass begun; changes nothing the replay
 * reads. Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE (past
 * max_paths), QMC_ERR_OUT_OF_MEMORY; *buf is NULL on failure. Not
 * thread-safe on one solver. */
QMC_API qmc_status qmc_gi_trace(qmc_gi *g, uint64_t first, uint64_t count,
                                void **buf, size_t *size);

/* Give back a buffer of qmc_gi_trace (NULL is a no-op): the solver keeps
 * the largest for its next trace and frees the others. Give every buffer
 * back before qmc_gi_destroy (it frees only the last one handed out and
 * the one kept). */
QMC_API void qmc_gi_trace_free(qmc_gi *g, void *buf);

/* Add the hits of one buffer of qmc_gi_trace to the pass: its paths must
 * start where the last replay ended and lie in the current step. The
 * buffer is checked first (header, size, every record) and nothing is
 * added from a bad one. Errors: QMC_ERR_INVALID_ARG (NULL g),
 * QMC_ERR_PARSE (not a trace buffer of this build, or a record that
 * cannot come from this solver), QMC_ERR_STATE (no pass, paths out of
 * order or outside the step), QMC_ERR_OUT_OF_MEMORY (the pass then ends).
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_replay(qmc_gi *g, const void *buf, size_t size);

/* End the step once all of its paths are in its sums (replayed, or
 * traced and their sums added up over the processes): add them to the
 * estimate, compute Delta and the termination test. *done = 1 when the
 * pass is over. Errors: QMC_ERR_INVALID_ARG, QMC_ERR_STATE (the step's
 * sums do not hold its paths exactly once), QMC_ERR_RANGE (a sum out of
 * range, above; the pass then ends), QMC_ERR_OUT_OF_MEMORY. Not
 * thread-safe on one solver. */
QMC_API qmc_status qmc_gi_step_end(qmc_gi *g, int *done);

/* End the pass: the lamps of the elements from the pass's sums, the
 * photon map (the assembled photons, else this process's in path
 * order) balanced; fill *rep (may be NULL) as qmc_gi_simulate does; the
 * solver can then render. Errors: QMC_ERR_INVALID_ARG, QMC_ERR_STATE (no
 * pass begun), QMC_ERR_PARSE (pass sums no pass makes),
 * QMC_ERR_OUT_OF_MEMORY. Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_pass_end(qmc_gi *g, qmc_gi_report *rep);

/* What qmc_gi_sums hands out: QMC_GI_SUMS_STEP, the sums of the current
 * step (3 per element side of a diffuse element, then 5 counters: paths,
 * rays, hits, photons, caustic photons), 128-bit fixed point; and
 * QMC_GI_SUMS_PASS, per element the lamps whose paths reached it first
 * (for QMC_GI_LAMPS_GUIDED; none otherwise). */
typedef enum qmc_gi_sums_kind {
    QMC_GI_SUMS_STEP = 0,
    QMC_GI_SUMS_PASS = 1
} qmc_gi_sums_kind;

/* Trace paths [first, first + count) of the current step on the
 * solver's threads into this process's sums of the step (qmc_gi_sums)
 * and its lamps; their photons are kept apart (qmc_gi_photons_local)
 * until qmc_gi_pass_end. A process may trace several disjoint ranges of
 * a step. Do not mix with qmc_gi_replay in one pass. Errors:
 * QMC_ERR_INVALID_ARG (NULL), QMC_ERR_STATE (no pass, or the range not
 * inside the current step), QMC_ERR_OUT_OF_MEMORY (the pass then ends).
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_trace_sums(qmc_gi *g, uint64_t first,
                                     uint64_t count);

/* The size of one item of kind (16 for QMC_GI_SUMS_STEP, 72 for
 * QMC_GI_SUMS_PASS); 0 for an unknown kind. Thread-safe. */
QMC_API size_t qmc_gi_sums_item_size(qmc_gi_sums_kind kind);

/* The sums of this process of that kind: *count items of
 * qmc_gi_sums_item_size(kind) bytes at *items, owned by the solver,
 * valid until the next call on g. A driver replaces them, in place, by
 * their sum over all processes (qmc_gi_sums_add) before
 * qmc_gi_step_end (QMC_GI_SUMS_STEP, every step) or qmc_gi_pass_end
 * (QMC_GI_SUMS_PASS, once, after the last step). Errors:
 * QMC_ERR_INVALID_ARG (NULL, unknown kind), QMC_ERR_STATE (no pass).
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_sums(qmc_gi *g, qmc_gi_sums_kind kind,
                               void **items, size_t *count);

/* inout[i] += in[i] for count items of that kind: the operation of the
 * allreduce. Exact, associative and commutative (for QMC_GI_SUMS_STEP a
 * saturating 128-bit sum, for QMC_GI_SUMS_PASS a union of lamp sets);
 * items need no alignment. Errors: QMC_ERR_INVALID_ARG (unknown kind,
 * NULL with count > 0). Thread-safe (distinct inout). */
QMC_API qmc_status qmc_gi_sums_add(qmc_gi_sums_kind kind, void *inout,
                                   const void *in, size_t count);

/* The step's sums in compact form, for steps that reach few of the
 * elements: a step of dn paths adds to at most dn * max_depth element
 * sides, often far fewer than all. qmc_gi_sums_mask gives a mask of the
 * element sides this process's paths of the step reached (*words 64-bit
 * words, owned by the solver, valid until the next call on g); the
 * driver ORs the masks of all processes (an allreduce with bitwise or),
 * and with that union, the same on every process, qmc_gi_sums_pack
 * gives the step's sums of those sides (3 items each) and the 5
 * counters, packed in order (*count items of qmc_gi_sums_item_size
 * (QMC_GI_SUMS_STEP), owned by the solver, valid until the next call);
 * the driver adds them up over the processes as the dense ones
 * (qmc_gi_sums_add) and gives the sum back with qmc_gi_sums_unpack,
 * which makes it the step's sums: then qmc_gi_step_end. The result is
 * that of the dense reduction, bit for bit. Errors: QMC_ERR_INVALID_ARG
 * (NULL, a mask of another length or with bits past the sides, count
 * not that of the mask), QMC_ERR_STATE (no pass), QMC_ERR_OUT_OF_MEMORY.
 * Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_sums_mask(qmc_gi *g, uint64_t **mask, size_t *words);
QMC_API qmc_status qmc_gi_sums_pack(qmc_gi *g, const uint64_t *mask,
                                    size_t words, void **items, size_t *count);
QMC_API qmc_status qmc_gi_sums_unpack(qmc_gi *g, const uint64_t *mask,
                                      size_t words, const void *items,
                                      size_t count);

/* The photons this process traced with qmc_gi_trace_sums in the pass so
 * far, as one buffer (*buf, *size bytes, a multiple of 8; owned by the
 * solver, valid until the next call on g): a header, the segments of
 * paths it traced and their photons (40 bytes each). Errors:
 * QMC_ERR_INVALID_ARG (NULL), QMC_ERR_STATE (no pass). Not thread-safe on
 * one solver. */
QMC_API qmc_status qmc_gi_photons_local(qmc_gi *g, const void **buf,
                                        size_t *size);

/* After the last qmc_gi_step_end: make the pass's photons those of the
 * buffers of qmc_gi_photons_local of all processes, given one after the
 * other in buf (size bytes, in any order of the processes). Their
 * segments must cover paths [0, N) exactly once; their photons go to the
 * map in path order. Errors: QMC_ERR_INVALID_ARG (NULL g, NULL buf with
 * size > 0), QMC_ERR_STATE (no pass, a step not ended, paths missing or
 * twice, photon counts not those of the sums), QMC_ERR_PARSE (not such
 * buffers, or a photon no pass makes), QMC_ERR_OUT_OF_MEMORY. The pass
 * ends on failure. Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_photons_assemble(qmc_gi *g, const void *buf,
                                           size_t size);

/* Mean outgoing diffuse radiance of element k after the particle pass:
 * emission + L_Ak, RGB, of its front side (the side its normal points
 * to); the mean over the part of the element that light reaches when
 * opt.reachable_area applies (see there). Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE (k >= element
 * count), QMC_ERR_STATE (no pass has run). Thread-safe. */
QMC_API qmc_status qmc_gi_element_radiance(const qmc_gi *g, size_t k,
                                           double rgb[3]);

/* The same for one side: 0 front, 1 back. The two sides of a two-sided
 * element are estimated apart (a partition lit on one side is dark on the
 * other); a one-sided element's back is 0. Errors as
 * qmc_gi_element_radiance, and QMC_ERR_INVALID_ARG for another side. */
QMC_API qmc_status qmc_gi_element_side_radiance(const qmc_gi *g, size_t k,
                                                int side, double rgb[3]);

/* The current estimate of every element, emission + L_Ak (RGB, of its
 * front side as qmc_gi_element_radiance), after the last completed step
 * of dn paths: rgb[3 k + c] for k < count. Valid
 * inside the progress callback of qmc_gi_simulate (phase 0: the estimate
 * after `done` paths; this is how error-versus-N curves are recorded
 * without re-running the pass) and after it. count must equal the
 * scene's element count. Errors: QMC_ERR_INVALID_ARG (NULL, count not
 * the element count), QMC_ERR_STATE (no step has completed).
 * Reentrant; not while another thread runs qmc_gi_simulate on g (the
 * progress callback runs on the simulating thread, so calling it from
 * there is safe). */
QMC_API qmc_status qmc_gi_estimate_get(const qmc_gi *g, double *rgb,
                                       size_t count);

/* A pinhole camera with Radiance's view parameters (rpict -vp -vd -vu -vh
 * -vv): position, view direction, up vector, horizontal and vertical full
 * angles in degrees (0 < angle < 180). vv = 0 means: derived from vh and
 * the image's aspect ratio. */
typedef struct qmc_camera {
    double vp[3], vd[3], vu[3];
    double vh, vv;
} qmc_camera;

/* Radiance's default view: vp (0,0,0), vd (0,1,0), vu (0,0,1), vh 45,
 * vv 45 (set vv 0 to derive it). NULL is a no-op. */
QMC_API void qmc_camera_default(qmc_camera *c);

/* Render a width x height image into rgb (width*height*3 floats, row 0 at
 * the top, linear radiance in the scene's units). The solver runs the
 * particle pass first if it has not run; QMC_GI_METHOD_PATH traces
 * samples_per_pixel camera paths a pixel and needs no particle pass. One
 * fixed randomisation: the same call gives the same image (for images
 * with an error estimate, qmc_gi_render_progressive). Errors: QMC_ERR_INVALID_ARG (NULL, zero size,
 * a degenerate camera: vd zero, vu parallel to vd, angles outside
 * (0,180)), QMC_ERR_RANGE (width*height above 2^28), QMC_ERR_STATE
 * (cancelled), QMC_ERR_OUT_OF_MEMORY. Multi-threaded by rows; the image
 * does not depend on the number of threads. Not thread-safe on one solver
 * while qmc_gi_simulate runs. */
QMC_API qmc_status qmc_gi_render(qmc_gi *g, const qmc_camera *cam,
                                 uint32_t width, uint32_t height, float *rgb);

/* What the camera sees at image point (px, py) of a width x height image
 * (in pixels from the top left corner: pixel (x, y) spans [x, x+1) x
 * [y, y+1)), the ray of qmc_gi_render's samples: the element of
 * qmc_gi_scene it meets first into *element (UINT32_MAX when the ray
 * leaves the scene) and, when front is not NULL, 1 when it meets the
 * element's front side. For picking, and for per-surface statistics of
 * images. Errors: QMC_ERR_INVALID_ARG (NULL g, cam or element, a zero
 * size, a non-finite point, a degenerate camera). Thread-safe. */
QMC_API qmc_status qmc_gi_pick(const qmc_gi *g, const qmc_camera *cam,
                               uint32_t width, uint32_t height, double px,
                               double py, uint32_t *element, int *front);

/* Rows y0 .. y0 + rows - 1 of the width x height image of qmc_gi_render,
 * into rgb (rows * width * 3 floats), bit for bit the same as those rows
 * of the whole image (the rows next to the band that the discontinuity
 * buffer reads are shaded too, not returned). For drivers that share an
 * image between processes. The progress callback sees the rows of the
 * band. Errors: as qmc_gi_render, QMC_ERR_INVALID_ARG for an empty band
 * or one past the image, QMC_ERR_STATE when no particle pass has ended
 * (it does not run one). Not thread-safe on one solver. */
QMC_API qmc_status qmc_gi_render_rows(qmc_gi *g, const qmc_camera *cam,
                                      uint32_t width, uint32_t height,
                                      uint32_t y0, uint32_t rows, float *rgb);

/* What the last qmc_gi_render did. seconds_* are wall clock: the whole
 * render, and the discontinuity buffer's pass over the image.
 * thread_seconds_* split the shading pass by term, summed over the
 * threads (with T threads they add up to about T times the wall clock of
 * that pass): camera rays and emission; direct light (shadow rays);
 * indirect (the pixels' SCR rays); specular (transmission and specular
 * recursion, with all the terms below the first bounce); caustics (the
 * caustic photon queries of the first surface). */
typedef struct qmc_gi_render_stats {
    size_t struct_size;
    double seconds_total;
    double seconds_indirect_filter;
    uint64_t rays;               /* all rays of the render                */
    uint64_t indirect_rays;      /* of which indirect (SCR) rays          */
    double thread_seconds_camera;
    double thread_seconds_direct;
    double thread_seconds_indirect;
    double thread_seconds_specular;
    double thread_seconds_caustics;
} qmc_gi_render_stats;
/* Fill *st (set st->struct_size first; fields past it are not written).
 * All zero before the first render. Errors: QMC_ERR_INVALID_ARG (NULL, or
 * struct_size below sizeof(size_t)).
 * Thread-safe, not while qmc_gi_render runs on g. */
QMC_API qmc_status qmc_gi_render_stats_get(const qmc_gi *g,
                                           qmc_gi_render_stats *st);

/* ------------------------------------------------------------------------
 * Images that converge. qmc_gi_render_progressive renders independent
 * passes and returns their mean. A pass is one randomisation of the whole
 * method: for QMC_GI_METHOD_PATH samples_per_pixel path-traced samples per
 * pixel from a freshly seeded Owen scrambling; for the solver a particle
 * pass of its own (the sampler scrambled with a seed of the pass; when
 * options.scramble is QMC_SCRAMBLE_NONE, by Owen's scrambling for Sobol'
 * and random digit permutations for Halton, Faure and Hammersley) and a
 * render with pixel samples, shadow rays and SCR directions seeded by the
 * pass.
 * The passes are independent, so the spread of the P pass images around
 * their mean estimates the error of the mean: per pixel, the standard
 * error s / sqrt(W) of each channel (s^2: the variance over the passes
 * of a pass value of one unit of samples, W the units summed over the
 * passes; each pass value weighs by its units, 1 without
 * adaptive_samples, so that W = P and s / sqrt(P) is the textbook
 * error); over the image, the estimated relative RMSE
 *   sqrt(mean over pixels of s_Y^2 / W) / (mean over pixels of Y)
 * of the luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (estimated_noise).
 * What the passes share is not in it: the solver's discretisation into
 * elements and the photon density estimates' blur. The element part is
 * estimated when the mesh has a bound h (opt.mesh, or a scene meshed by
 * its loader): every SCR ray of the first surface also reads the mean L
 * of a coarse element, the union of the elements of its face within a
 * cell of 2h. The change D of the indirect term from h to 2h, averaged
 * over the passes, is a pixel's bias (Richardson's estimate for an error
 * of first order in h; D^2 less the variance of D's mean, so that its
 * noise does not count). The image's estimated_bias is the root mean
 * square of that over the pixels, relative to the mean luminance, and
 *   estimated_rmse = sqrt(estimated_noise^2 + estimated_bias^2);
 * the error image adds each pixel's bias in quadrature. First order is
 * the cautious choice: measured, the estimate is about right on the
 * Cornell box and 1.6 times the bias on the RenderPark office, whose
 * elements converge faster (docs/accuracy.md, "Images"). The photon blur
 * is not estimated. The image is bit-identical for any thread count at
 * the same number of passes; a time budget may end after a different
 * number of passes from run to run.
 * The image's RMSE weighs each pixel alike, so the error of a dark face,
 * which its pixels share (the L_Ak its SCR rays read come from one
 * particle pass, and the pixels of a face share the SCR directions), can
 * stay above the target while the image's estimate meets it. The passes
 * give that error too: per original face seen at the centres of at least
 * 1/256 of the pixels, the spread of the face's mean over the passes,
 * less the part of it that its pixels' own noise explains, plus what
 * that noise leaves in the mean image (estimated_surface_error, the
 * largest over the faces; see accum_surface_estimate in progressive.c).
 * A target holds those too (surface_fraction), and when a face's error
 * is mostly shared, the solver's next particle passes run twice the
 * paths, until they would cast about as many rays as a pass's render.
 * ---------------------------------------------------------------------- */

/* Why qmc_gi_render_progressive stopped (qmc_gi_image_report.stop). */
#define QMC_GI_STOP_TARGET 1u /* the estimate reached target_error         */
#define QMC_GI_STOP_TIME 2u   /* the next pass would pass time_budget      */
#define QMC_GI_STOP_PASSES 3u /* max_passes passes                         */
/* The estimated element bias alone is above target_error and the noise
 * is under a third of it: more passes would not reach the target (finer
 * elements would). */
#define QMC_GI_STOP_BIAS 4u

/* What qmc_gi_render_progressive did, or has done so far. */
typedef struct qmc_gi_image_report {
    size_t struct_size;
    unsigned passes;          /* passes in the image                       */
    unsigned stop;            /* QMC_GI_STOP_*, 0 while running            */
    double estimated_rmse;    /* relative, over the image (above); +Inf
                                 before two passes                         */
    double mean_luminance;    /* of the image                              */
    double seconds;           /* wall clock since the call began           */
    uint64_t paths;           /* particle paths, summed over the passes    */
    uint64_t rays;            /* rays of the renders, summed               */
    /* The two parts of estimated_rmse (its square is the sum of theirs):
     * the spread of the passes, and the solver's element bias (above);
     * estimated_bias is 0 for the path tracer and NaN where it cannot be
     * estimated (the scene's own elements, QMC_GI_INDIRECT_PHOTONS). */
    double estimated_noise;
    double estimated_bias;
    /* The largest estimated relative standard error of the mean
     * luminance of a surface: over the original faces seen at the
     * centres of at least 1/256 of the pixels (and 16), the spread of
     * the face's mean over the passes, as a fraction of the face's mean
     * or of a tenth of the image's, whichever is larger. +Inf before two
     * passes, 0 when no face is that large. surfaces: how many faces
     * count; surface_face: the one with the largest error (UINT32_MAX
     * if none). */
    double estimated_surface_error;
    unsigned surfaces;
    uint32_t surface_face;
} qmc_gi_image_report;

/* Render a width x height image by passes (above) into rgb (width *
 * height * 3 floats, as qmc_gi_render) and, when error is not NULL, the
 * per-pixel standard error of each channel into error (same layout; +Inf
 * after a single pass); fill *rep (may be NULL; set rep->struct_size).
 * Options: method, target_error, time_budget, max_passes, min_passes and
 * those of the method. The time includes the particle passes; a budget
 * stops before a pass that the passes so far say would overrun it (at
 * least one pass runs). Errors: as qmc_gi_render; QMC_ERR_STATE when
 * cancelled by the progress callback (rgb then holds the mean of the
 * passes done, if any). Not thread-safe on one solver; QMC_ERR_STATE
 * too while a render by passes (qmc_gi_passes_begin) is open. Runs the
 * solver's particle pass again (qmc_gi_element_radiance then gives the
 * last pass's). */
QMC_API qmc_status qmc_gi_render_progressive(qmc_gi *g, const qmc_camera *cam,
                                             uint32_t width, uint32_t height,
                                             float *rgb, float *error,
                                             qmc_gi_image_report *rep);

/* ------------------------------------------------------------------------
 * The render by passes in parts, for drivers that spread each pass over
 * processes (examples/qmcgi_render_mpi.c). qmc_gi_render_progressive is
 * this loop on one process:
 *
 *   qmc_gi_passes_begin(g, cam, w, h, &row_floats);
 *   do {
 *       qmc_gi_passes_next(g);              // the pass's randomisation
 *       qmc_gi_simulate(g, NULL);           // the solver's particle pass
 *                                           // (or qmc_gi_pass_begin ...)
 *       qmc_gi_passes_render_rows(g, 0, h, pass); // any bands, anywhere
 *       qmc_gi_passes_add(g, pass, h * row_floats, &stop);
 *   } while (!stop);
 *   qmc_gi_passes_end(g, stop, rgb, error, &rep);
 *
 * A pass's buffer holds row_floats floats a row, h rows: the pass's image
 * and the per-pixel data (the bias probe, the indirect term, the first
 * pass's spread of its own samples) that the estimate and the samples
 * of the next passes are made from. Rows
 * rendered by different processes (each with its own solver made with
 * the same scene and options, and the same pass) are the rows of one
 * process's buffer bit for bit; gathered into one buffer and added on
 * every process, they give every process the same sums, the same
 * allocation of samples for the next pass and the same estimate, and
 * qmc_gi_passes_end gives the image, the errors and the report of
 * qmc_gi_render_progressive with that number of passes. After
 * qmc_gi_passes_next, the solver's particle pass draws from that pass's
 * sequence until the next qmc_gi_passes_next or qmc_gi_passes_end;
 * qmc_gi_render and qmc_gi_render_rows keep their own randomisation.
 * None of these is thread-safe on one solver.
 * ---------------------------------------------------------------------- */

/* Open a render by passes of a width x height image seen by cam (copied):
 * the sums of the passes (allocated, owned by the solver until
 * qmc_gi_passes_end or qmc_gi_destroy), the image report reset (passes 0,
 * the time from now). *row_floats (may be NULL) gets the floats a row of
 * a pass's buffer holds (3 width to 5 width, the same on every process
 * with the same options). Errors: QMC_ERR_INVALID_ARG (NULL g or cam, a
 * zero size, a degenerate camera), QMC_ERR_RANGE (width*height above
 * 2^28), QMC_ERR_STATE (a render by passes is open already),
 * QMC_ERR_OUT_OF_MEMORY. */
QMC_API qmc_status qmc_gi_passes_begin(qmc_gi *g, const qmc_camera *cam,
                                       uint32_t width, uint32_t height,
                                       size_t *row_floats);

/* Begin the next pass (pass number passes + 1): seed the render's samples
 * with it and, for the solver, the particle pass's sequence. The solver
 * then needs that pass run (qmc_gi_simulate, or qmc_gi_pass_begin ...
 * qmc_gi_pass_end over the processes) before its rows are rendered; the
 * path tracer needs none. Calling it again before qmc_gi_passes_add
 * begins the same pass again. Errors: QMC_ERR_INVALID_ARG (NULL),
 * QMC_ERR_STATE (no render by passes open), QMC_ERR_RANGE (UINT_MAX
 * passes added), QMC_ERR_OUT_OF_MEMORY. */
QMC_API qmc_status qmc_gi_passes_next(qmc_gi *g);

/* Rows y0 .. y0 + rows - 1 of the pass begun by qmc_gi_passes_next into
 * out (rows * row_floats floats, written as those rows of the pass's
 * buffer), with opt.threads threads; the rows do not depend on the
 * thread count nor on the bands the image is cut into (the rows next to
 * the band that the discontinuity buffer reads are shaded too, not
 * returned). The solver renders from its last particle pass that
 * ended: run the pass's own first (qmc_gi_passes_next). Errors:
 * QMC_ERR_INVALID_ARG (NULL, an empty band or one past the image),
 * QMC_ERR_STATE (no pass begun; for the solver, no particle pass ended
 * or the last one failed; cancelled by the progress callback),
 * QMC_ERR_OUT_OF_MEMORY. */
QMC_API qmc_status qmc_gi_passes_render_rows(qmc_gi *g, uint32_t y0,
                                             uint32_t rows, float *out);

/* Add the whole pass (pass: height * row_floats floats, every row as
 * qmc_gi_passes_render_rows gives it, read only) to the sums: the mean,
 * the spread, the estimate (qmc_gi_image_report_get), and the samples
 * of the next pass where adaptive_samples asks for them. *stop (may be
 * NULL) gets the QMC_GI_STOP_* reason the options give to stop now, 0
 * to go on, by this process's clock for the time budget. The pass's
 * paths (the last particle pass's N) and the rays of the rows this
 * process rendered go to the report. Errors: QMC_ERR_INVALID_ARG (NULL g
 * or pass, count not height * row_floats), QMC_ERR_STATE (no pass begun,
 * or this one added already). */
QMC_API qmc_status qmc_gi_passes_add(qmc_gi *g, const float *pass,
                                     size_t count, unsigned *stop);

/* Close the render by passes: the mean of the passes added into rgb and,
 * when error is not NULL, the per-pixel standard errors into error (as
 * qmc_gi_render_progressive; width * height * 3 floats each; rgb NULL
 * writes neither, nor does a render of no pass), stop (0 to 4: the
 * reason the driver stopped for, 0 when it was not one of
 * QMC_GI_STOP_*) into the report, the report into *rep (may be NULL; set
 * rep->struct_size), the sums freed, and the solver left as
 * qmc_gi_render knows it. Errors: QMC_ERR_INVALID_ARG (NULL g, stop
 * above QMC_GI_STOP_BIAS; nothing is closed), QMC_ERR_STATE (none open),
 * QMC_ERR_OUT_OF_MEMORY (re-seeding the particle pass; the render is
 * closed and the outputs written all the same). */
QMC_API qmc_status qmc_gi_passes_end(qmc_gi *g, unsigned stop, float *rgb,
                                     float *error, qmc_gi_image_report *rep);

/* The report of the running or last qmc_gi_render_progressive (all zero
 * before one): callable from its progress callback (phase 2). Errors:
 * QMC_ERR_INVALID_ARG (NULL, struct_size below sizeof(size_t)). Fields
 * past rep->struct_size are not written. Thread-safe, not while another
 * thread renders on g. */
QMC_API qmc_status qmc_gi_image_report_get(const qmc_gi *g,
                                           qmc_gi_image_report *rep);

/* The image of the passes so far, while qmc_gi_render_progressive runs:
 * from its progress callback (phase 2), the mean into rgb and, when error
 * is not NULL, the standard errors into error (count floats each:
 * width * height * 3 of that render), as the call will return them if it
 * stops now. For showing an image as it converges, or recording its
 * error against a reference pass by pass. Errors: QMC_ERR_INVALID_ARG
 * (NULL g or rgb, count not the image's), QMC_ERR_STATE (no progressive
 * render running, or no pass ended yet). Not thread-safe: call it on the
 * thread that runs the render (the callback's). */
QMC_API qmc_status qmc_gi_image_current(const qmc_gi *g, float *rgb,
                                        float *error, size_t count);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_GI_H */
