/*
 * qmcgi-render-mpi: qmcgi-render spread over the processes of an MPI job.
 *
 *   mpirun -np P qmcgi-render-mpi SCENE.mgf -o OUT.{png,hdr} [options]
 *
 * The same command line as qmcgi-render (see there). Every rank loads the
 * scene and builds the same solver. Each step of dn paths is cut into P
 * contiguous parts, rank r traces part r, the parts' hits are exchanged
 * (MPI_Allgatherv) and every rank replays all of them in path order, so
 * that all ranks hold the same L_Ak, take the same termination decision
 * and build the same photon map. The image rows are then cut into P bands,
 * each rank renders its band, and rank 0 gathers them and writes the
 * outputs. The image and the solution are bit for bit those of
 * qmcgi-render with the same arguments, for any P (the report's
 * solution_hash shows it). Exit status as qmcgi-render's, from rank 0.
 *
 * Modules: gi image scene bsp seq
 */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <mpi.h>

#include "render_cli.h"

/* st on this rank if every rank succeeded; else this rank's error, or
 * QMC_ERR_STATE where another rank failed. Every rank takes the same
 * branch after it, so none is left waiting in a collective. */
static qmc_status agree(qmc_status st)
{
    int ok = st == QMC_OK, all_ok = 0;
    MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (all_ok)
        return QMC_OK;
    return st != QMC_OK ? st : QMC_ERR_STATE;
}

/* Part r of P of [first, first + count): contiguous, in rank order. */
static void part_of(uint64_t first, uint64_t count, int r, int P,
                    uint64_t *part_first, uint64_t *part_count)
{
    uint64_t a = first + count * (uint64_t)r / (uint64_t)P;
    uint64_t b = first + count * (uint64_t)(r + 1) / (uint64_t)P;
    *part_first = a;
    *part_count = b - a;
}

/* The receive buffer of the exchange, kept from step to step. */
typedef struct exchange {
    unsigned char *all;
    size_t cap;
    int *sizes, *displs;
} exchange;

/* All ranks' traces of this step, replayed in rank (= path) order. */
static qmc_status exchange_and_replay(qmc_gi *g, exchange *x, void *mine,
                                      size_t size, int P)
{
    qmc_status big = agree(size <= INT_MAX ? QMC_OK : QMC_ERR_RANGE);
    if (big != QMC_OK)
        return big; /* a part over 2 GB: use more ranks or a smaller dn */
    int n = (int)size;
    if (!x->sizes) {
        x->sizes = malloc((size_t)P * sizeof *x->sizes);
        x->displs = malloc((size_t)P * sizeof *x->displs);
        if (!x->sizes || !x->displs)
            MPI_Abort(MPI_COMM_WORLD, 1);
    }
    MPI_Allgather(&n, 1, MPI_INT, x->sizes, 1, MPI_INT, MPI_COMM_WORLD);
    size_t total = 0;
    for (int r = 0; r < P; r++) {
        x->displs[r] = (int)total; /* sizes are multiples of 8: aligned */
        total += (size_t)x->sizes[r];
    }
    if (total > INT_MAX)
        return QMC_ERR_RANGE; /* the same on every rank */
    if (total > x->cap) {
        free(x->all);
        x->all = malloc(total);
        x->cap = total;
        if (!x->all)
            MPI_Abort(MPI_COMM_WORLD, 1); /* no rank can go on alone */
    }
    MPI_Allgatherv(mine, n, MPI_BYTE, x->all, x->sizes, x->displs, MPI_BYTE,
                   MPI_COMM_WORLD);
    qmc_status st = QMC_OK;
    for (int r = 0; r < P && st == QMC_OK; r++)
        st = qmc_gi_replay(g, x->all + x->displs[r], (size_t)x->sizes[r]);
    return st;
}

/* The particle pass over all ranks; *rep as qmc_gi_simulate's. */
static qmc_status distributed_pass(qmc_gi *g, int rank, int P,
                                   qmc_gi_report *rep)
{
    qmc_status st = qmc_gi_pass_begin(g);
    exchange x = {NULL, 0, NULL, NULL};
    uint64_t first, count;
    while (st == QMC_OK && qmc_gi_pass_next(g, &first, &count)) {
        uint64_t pf, pc;
        part_of(first, count, rank, P, &pf, &pc);
        void *buf = NULL;
        size_t size = 0;
        st = agree(qmc_gi_trace(g, pf, pc, &buf, &size));
        if (st != QMC_OK) {
            qmc_gi_trace_free(g, buf);
            break;
        }
        st = exchange_and_replay(g, &x, buf, size, P);
        qmc_gi_trace_free(g, buf);
        int done = 1;
        if (st == QMC_OK)
            st = qmc_gi_step_end(g, &done);
        st = agree(st); /* done is then the same on every rank */
        if (st != QMC_OK || done)
            break;
    }
    free(x.all);
    free(x.sizes);
    free(x.displs);
    qmc_status se = qmc_gi_pass_end(g, rep);
    return agree(st != QMC_OK ? st : se);
}

/* Rank r renders its band of rows; rank 0 gathers the image into img. */
static qmc_status distributed_render(qmc_gi *g, const render_args *a,
                                     int rank, int P, qmc_image *img)
{
    uint64_t f, c;
    part_of(0, a->h, rank, P, &f, &c);
    size_t row = (size_t)a->w * 3;
    float *band = malloc((c ? c : 1) * row * sizeof *band);
    qmc_status st = band ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
    if (st == QMC_OK && c)
        st = qmc_gi_render_rows(g, &a->cam, (uint32_t)a->w, (uint32_t)a->h,
                                (uint32_t)f, (uint32_t)c, band);
    st = agree(st);
    if (st == QMC_OK) {
        int *counts = NULL, *displs = NULL;
        if (rank == 0) {
            counts = malloc((size_t)P * sizeof *counts);
            displs = malloc((size_t)P * sizeof *displs);
            if (!counts || !displs)
                MPI_Abort(MPI_COMM_WORLD, 1);
            for (int r = 0; r < P; r++) {
                uint64_t rf, rc;
                part_of(0, a->h, r, P, &rf, &rc);
                counts[r] = (int)(rc * row);
                displs[r] = (int)(rf * row);
            }
        }
        MPI_Gatherv(band, (int)(c * row), MPI_FLOAT,
                    rank == 0 ? qmc_image_data(img) : NULL, counts, displs,
                    MPI_FLOAT, 0, MPI_COMM_WORLD);
        free(counts);
        free(displs);
    }
    free(band);
    return st;
}

int main(int argc, char **argv)
{
    const char *prog = "qmcgi-render-mpi";
    MPI_Init(&argc, &argv);
    int rank = 0, P = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &P);
    render_args a;
    int rc = parse_args(argc, argv, prog, &a);
    if (rc < 0 && (a.target_error >= 0 || a.time_budget > 0 || a.passes ||
                   a.error_image)) {
        /* one pass, with qmc_gi_render's randomisation: what
         * qmcgi-render --single-pass gives */
        fprintf(stderr, "%s: renders one pass; --target-error, --time, "
                        "--passes and --error-image are qmcgi-render's\n",
                prog);
        rc = 2;
    }
    if (rc < 0 && (long long)a.w * (long long)a.h * 3 > INT_MAX) {
        if (rank == 0)
            fprintf(stderr, "%s: -x %llu -y %llu: at most %d pixels in a "
                            "distributed render (MPI counts are int)\n",
                    prog, a.w, a.h, INT_MAX / 3);
        rc = 2;
    }
    if (rc >= 0) {
        MPI_Finalize();
        return rc;
    }
    view_scene vs;
    qmc_scene *scene = load_scene(&a, prog, rank == 0, &vs);
    if (scene && a.dry_run) {
        qmc_bsp_destroy(vs.bsp);
        qmc_scene_destroy(scene);
        MPI_Finalize();
        return 0;
    }
    qmc_gi *g = scene ? create_solver(&a, scene, 0, prog) : NULL;
    int ok = g != NULL, all_ok = 0;
    MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (!all_ok) {
        qmc_gi_destroy(g);
        if (scene)
            qmc_bsp_destroy(vs.bsp);
        qmc_scene_destroy(scene);
        MPI_Finalize();
        return 1;
    }
    double t0 = MPI_Wtime();
    qmc_gi_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    qmc_status st = distributed_pass(g, rank, P, &rep);
    double t1 = MPI_Wtime();
    qmc_image *img = NULL;
    if (st == QMC_OK && rank == 0)
        st = qmc_image_create(&img, (uint32_t)a.w, (uint32_t)a.h, NULL);
    st = agree(st);
    if (st == QMC_OK)
        st = distributed_render(g, &a, rank, P, img);
    double t2 = MPI_Wtime();
    /* the render's counts and thread seconds, summed over the ranks */
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    qmc_gi_render_stats_get(g, &rs);
    uint64_t rays[2] = {rs.rays, rs.indirect_rays}, rays_all[2] = {0, 0};
    double secs[5] = {rs.thread_seconds_camera, rs.thread_seconds_direct,
                      rs.thread_seconds_indirect, rs.thread_seconds_specular,
                      rs.thread_seconds_caustics};
    double secs_all[5] = {0, 0, 0, 0, 0};
    MPI_Reduce(rays, rays_all, 2, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(secs, secs_all, 5, MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
    rc = 0;
    if (st != QMC_OK) {
        if (rank == 0)
            fprintf(stderr, "%s: %s\n", prog, qmc_status_string(st));
        rc = 1;
    } else if (rank == 0) {
        rs.seconds_total = t2 - t1; /* the whole image, all ranks */
        rs.rays = rays_all[0];
        rs.indirect_rays = rays_all[1];
        rs.thread_seconds_camera = secs_all[0];
        rs.thread_seconds_direct = secs_all[1];
        rs.thread_seconds_indirect = secs_all[2];
        rs.thread_seconds_specular = secs_all[3];
        rs.thread_seconds_caustics = secs_all[4];
        if (!measure_image(&a, &vs, img)) {
            fprintf(stderr, "%s: out of memory\n", prog);
            rc = 1;
        } else if (!write_image(&a, img, prog))
            rc = 1;
        else if (a.report &&
                 !write_report(a.report, &a, g, &rep, &rs, P, NULL, a.method)) {
            fprintf(stderr, "%s: cannot write %s\n", prog, a.report);
            rc = 1;
        }
        if (rc == 0)
            fprintf(stderr,
                    "%s: %d ranks, %zu elements, %llu paths (%s), %.2f s "
                    "particles (%.0f paths/s), %.2f s render -> %s\n",
                    prog, P, rep.elements, (unsigned long long)rep.paths,
                    rep.converged ? "converged" : "budget", t1 - t0,
                    (double)rep.paths / (t1 - t0), t2 - t1, a.out);
    }
    MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
    qmc_image_destroy(img);
    qmc_gi_destroy(g);
    qmc_bsp_destroy(vs.bsp);
    qmc_scene_destroy(scene);
    MPI_Finalize();
    return rc;
}
