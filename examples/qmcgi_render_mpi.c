/*
 * qmcgi-render-mpi: qmcgi-render spread over the processes of an MPI job.
 *
 *   mpirun -np P qmcgi-render-mpi SCENE.mgf -o OUT.{png,hdr} [options]
 *
 * The same command line as qmcgi-render (see there). Every rank loads the
 * scene and builds the same solver. Each step of dn paths is cut into P
 * contiguous parts, rank r traces part r into its own exact sums (the
 * library's fixed point, qmcgi/gi.h), and MPI_Allreduce adds them up (a
 * bitwise or of the masks of the element sides reached, then the sums of
 * those sides with the library's addition as the operation), so that
 * all ranks hold the same L_Ak and take the same termination decision;
 * no hit is sent. After the pass the lamps the elements saw are added up
 * once, and the photons, which each rank kept, are gathered once and
 * assembled in path order into the same map on every rank. The image is
 * then rendered in tiles of rows that a counter at rank 0 hands out one
 * at a time; rank 0 gathers them and writes the outputs. With any of
 * --passes, --target-error, --time or --error-image it renders by
 * passes (qmcgi-render's default): each pass such a particle pass and
 * such a render, whose tiles every rank receives and adds
 * (qmc_gi_passes_add), so that all hold the same sums, estimate and
 * samples for the next pass; rank 0 decides when to stop and tells the
 * others. Without them it renders the one pass of qmcgi-render
 * --single-pass. The image, the error image and the solution are bit
 * for bit those of qmcgi-render with the same arguments (and
 * --single-pass without those options), for any P (the report's
 * solution_hash shows it); a time budget may end after another number
 * of passes. Exit status as qmcgi-render's, from rank 0.
 *
 * Modules: gi image scene bsp seq
 */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <mpi.h>

#include "render_cli.h"

/* What this rank sent and received through the collectives, and the
 * wall clock it spent in them (waiting for the others included), for
 * the particle pass and for the render. The bytes are those of the data
 * each collective moves at least, per rank (the bandwidth term): an
 * allreduce of B bytes 2 B (P - 1) / P each way (reduce-scatter then
 * allgather, what the ring and Rabenseifner's algorithms send), an
 * allgather of parts s_r the others' parts each way (what a ring moves),
 * a gather to rank 0 its part sent, the others' received at rank 0. */
typedef struct comm_phase {
    double sent, received, seconds;
} comm_phase;
static comm_phase comm_pass, comm_render, *comm_now = &comm_pass;
static double comm_steps_received; /* of the passes' steps alone */
static int comm_P = 1;

static void note_allreduce(double bytes)
{
    double b = 2.0 * bytes * (comm_P - 1) / comm_P;
    comm_now->sent += b;
    comm_now->received += b;
}

static double comm_t0;
static void comm_begin(void) { comm_t0 = MPI_Wtime(); }
static void comm_end(void) { comm_now->seconds += MPI_Wtime() - comm_t0; }

/* st on this rank if every rank succeeded; else this rank's error, or
 * QMC_ERR_STATE where another rank failed. Every rank takes the same
 * branch after it, so none is left waiting in a collective. */
static qmc_status agree(qmc_status st)
{
    int ok = st == QMC_OK, all_ok = 0;
    comm_begin();
    MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    comm_end();
    note_allreduce(sizeof ok);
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

/* The operations of the allreduces: the library's exact additions. */
static void add_step_sums(void *in, void *inout, int *len, MPI_Datatype *t)
{
    (void)t;
    qmc_gi_sums_add(QMC_GI_SUMS_STEP, inout, in, (size_t)*len);
}

static void add_pass_sums(void *in, void *inout, int *len, MPI_Datatype *t)
{
    (void)t;
    qmc_gi_sums_add(QMC_GI_SUMS_PASS, inout, in, (size_t)*len);
}

/* items (n of that kind) replaced by their sum over the ranks. */
static qmc_status allreduce_items(qmc_gi_sums_kind kind, void *items, size_t n)
{
    if (n > INT_MAX)
        return QMC_ERR_RANGE; /* the same on every rank */
    size_t size = qmc_gi_sums_item_size(kind);
    MPI_Datatype item;
    MPI_Op op;
    MPI_Type_contiguous((int)size, MPI_BYTE, &item);
    MPI_Type_commit(&item);
    /* associative and commutative: any order of the ranks gives the same
     * bits */
    MPI_Op_create(kind == QMC_GI_SUMS_STEP ? add_step_sums : add_pass_sums, 1,
                  &op);
    comm_begin();
    if (n)
        MPI_Allreduce(MPI_IN_PLACE, items, (int)n, item, op, MPI_COMM_WORLD);
    comm_end();
    note_allreduce((double)n * (double)size);
    MPI_Op_free(&op);
    MPI_Type_free(&item);
    return QMC_OK;
}

/* This rank's lamp sets replaced by their union over the ranks. */
static qmc_status reduce_pass_sums(qmc_gi *g)
{
    void *items = NULL;
    size_t n = 0;
    qmc_status st = agree(qmc_gi_sums(g, QMC_GI_SUMS_PASS, &items, &n));
    return st != QMC_OK ? st : allreduce_items(QMC_GI_SUMS_PASS, items, n);
}

/* The step's sums over the ranks, packed: the union of the element
 * sides the ranks' paths reached (a bit each, one allreduce), then the
 * sums of those sides alone (another). */
static qmc_status reduce_step_sums(qmc_gi *g)
{
    uint64_t *mask = NULL;
    size_t words = 0;
    qmc_status st = agree(qmc_gi_sums_mask(g, &mask, &words));
    if (st != QMC_OK)
        return st;
    if (words > INT_MAX)
        return QMC_ERR_RANGE;
    comm_begin();
    MPI_Allreduce(MPI_IN_PLACE, mask, (int)words, MPI_UINT64_T, MPI_BOR,
                  MPI_COMM_WORLD);
    comm_end();
    note_allreduce((double)words * sizeof *mask);
    void *items = NULL;
    size_t n = 0;
    st = agree(qmc_gi_sums_pack(g, mask, words, &items, &n));
    if (st == QMC_OK)
        st = allreduce_items(QMC_GI_SUMS_STEP, items, n);
    if (st == QMC_OK)
        st = qmc_gi_sums_unpack(g, mask, words, items, n);
    return st;
}

/* Every rank's photons to every rank, and the map made from them in path
 * order. Counted in 8-byte words (the buffers are multiples of 8), so
 * that 16 GB fit the int counts. */
static qmc_status gather_photons(qmc_gi *g, int P)
{
    const void *mine = NULL;
    size_t size = 0;
    qmc_status st = agree(qmc_gi_photons_local(g, &mine, &size));
    if (st != QMC_OK)
        return st;
    st = agree(size / 8 <= INT_MAX ? QMC_OK : QMC_ERR_RANGE);
    if (st != QMC_OK)
        return st;
    int words = (int)(size / 8);
    int *counts = malloc((size_t)P * sizeof *counts);
    int *displs = malloc((size_t)P * sizeof *displs);
    if (!counts || !displs)
        MPI_Abort(MPI_COMM_WORLD, 1); /* no rank can go on alone */
    comm_begin();
    MPI_Allgather(&words, 1, MPI_INT, counts, 1, MPI_INT, MPI_COMM_WORLD);
    comm_end();
    comm_now->sent += sizeof(int) * (double)(P - 1);
    comm_now->received += sizeof(int) * (double)(P - 1);
    size_t total = 0;
    for (int r = 0; r < P; r++) {
        displs[r] = (int)total;
        total += (size_t)counts[r];
    }
    if (total > INT_MAX) {
        free(counts);
        free(displs);
        return QMC_ERR_RANGE; /* the same on every rank */
    }
    unsigned char *all = malloc(total ? total * 8 : 8);
    if (!all)
        MPI_Abort(MPI_COMM_WORLD, 1);
    MPI_Datatype word;
    MPI_Type_contiguous(8, MPI_BYTE, &word);
    MPI_Type_commit(&word);
    comm_begin();
    MPI_Allgatherv(mine, words, word, all, counts, displs, word,
                   MPI_COMM_WORLD);
    comm_end();
    MPI_Type_free(&word);
    double others = 8.0 * (double)(total - (size_t)words);
    comm_now->sent += others;
    comm_now->received += others;
    st = qmc_gi_photons_assemble(g, all, total * 8);
    free(all);
    free(counts);
    free(displs);
    return st;
}

/* The particle pass over all ranks; *rep as qmc_gi_simulate's, its
 * steps added to *steps. Each
 * step: rank r traces its part of the step's paths into its own exact
 * sums, one allreduce adds them up, and every rank ends the step with
 * the same sums (the same Delta, the same stop). After the last step the
 * lamp sets are added up and the photons gathered, once. */
static qmc_status distributed_pass(qmc_gi *g, int rank, int P,
                                   qmc_gi_report *rep, unsigned *steps)
{
    qmc_status st = qmc_gi_pass_begin(g);
    uint64_t first, count;
    double received = comm_pass.received;
    while (st == QMC_OK && qmc_gi_pass_next(g, &first, &count)) {
        uint64_t pf, pc;
        part_of(first, count, rank, P, &pf, &pc);
        st = agree(qmc_gi_trace_sums(g, pf, pc));
        if (st == QMC_OK)
            st = reduce_step_sums(g);
        int done = 1;
        if (st == QMC_OK)
            st = qmc_gi_step_end(g, &done);
        st = agree(st); /* done is then the same on every rank */
        ++*steps;
        if (st != QMC_OK || done)
            break;
    }
    comm_steps_received += comm_pass.received - received;
    if (st == QMC_OK)
        st = reduce_pass_sums(g);
    if (st == QMC_OK)
        st = gather_photons(g, P);
    qmc_status se = qmc_gi_pass_end(g, rep);
    return agree(st != QMC_OK ? st : se);
}

/* The render in tiles of rows handed out one at a time: a counter at rank
 * 0 (MPI_Fetch_and_op on a window) gives each rank the next tile when it
 * is done with its last, so that a rank whose rows are expensive (a lamp,
 * a mirror) takes fewer of them. A tile is exactly those rows of the
 * whole image (qmc_gi_render_rows), so the image does not depend on who
 * rendered which; rank 0 gathers the tiles into img. */
static uint32_t tile_rows(uint32_t h, int P)
{
    /* about four tiles a rank, and at least 8 rows: a tile also shades
     * the rows next to it that the discontinuity buffer reads */
    uint32_t t = (h + 4u * (uint32_t)P - 1) / (4u * (uint32_t)P);
    return t < 8 ? 8 : t;
}

/* Rank 0's counter of the tiles handed out. */
static int64_t next_tile(MPI_Win win)
{
    int64_t one = 1, t = 0;
    comm_begin();
    MPI_Fetch_and_op(&one, &t, MPI_INT64_T, 0, 0, MPI_SUM, win);
    MPI_Win_flush(0, win);
    comm_end();
    comm_now->sent += sizeof one;
    comm_now->received += sizeof t;
    return t;
}

/* Add the last render's counts and thread seconds to *sum. */
static void add_render_stats(const qmc_gi *g, qmc_gi_render_stats *sum)
{
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    qmc_gi_render_stats_get(g, &rs);
    sum->rays += rs.rays;
    sum->indirect_rays += rs.indirect_rays;
    sum->seconds_indirect_filter += rs.seconds_indirect_filter;
    sum->thread_seconds_camera += rs.thread_seconds_camera;
    sum->thread_seconds_direct += rs.thread_seconds_direct;
    sum->thread_seconds_indirect += rs.thread_seconds_indirect;
    sum->thread_seconds_specular += rs.thread_seconds_specular;
    sum->thread_seconds_caustics += rs.thread_seconds_caustics;
}

/* A gatherv to rank 0, or to every rank (all). */
static void gatherv(int all, const void *send, int n, MPI_Datatype t,
                    void *recv, const int *counts, const int *displs)
{
    if (all)
        MPI_Allgatherv(send, n, t, recv, counts, displs, t, MPI_COMM_WORLD);
    else
        MPI_Gatherv(send, n, t, recv, counts, displs, t, 0, MPI_COMM_WORLD);
}

/* Rows of tile t of an image of H rows in tiles of R. */
static uint32_t rows_of_tile(int t, uint32_t H, uint32_t R)
{
    uint32_t y0 = (uint32_t)t * R;
    return H - y0 < R ? H - y0 : R;
}

/* The tiles this rank rendered (k of them, mine[], their rf-float rows in
 * px, at floats) gathered in place into out, on rank 0 or, with all, on
 * every rank. */
static void gather_tiles(int all, int rank, int P, uint32_t H, uint32_t R,
                         size_t rf, const int *mine, int k, const float *px,
                         size_t at, float *out)
{
    const int ntiles = (int)((H + R - 1) / R);
    const int here = all || rank == 0;
    int *tiles = NULL, *tc = NULL, *td = NULL, *pc = NULL, *pd = NULL;
    float *got = NULL;
    if (here) {
        tiles = malloc((size_t)ntiles * sizeof *tiles);
        tc = malloc((size_t)P * sizeof *tc);
        td = malloc((size_t)P * sizeof *td);
        pc = malloc((size_t)P * sizeof *pc);
        pd = malloc((size_t)P * sizeof *pd);
        got = malloc((size_t)H * rf * sizeof *got);
        if (!tiles || !tc || !td || !pc || !pd || !got)
            MPI_Abort(MPI_COMM_WORLD, 1); /* no rank can go on alone */
    }
    comm_begin();
    if (all)
        MPI_Allgather(&k, 1, MPI_INT, tc, 1, MPI_INT, MPI_COMM_WORLD);
    else
        MPI_Gather(&k, 1, MPI_INT, tc, 1, MPI_INT, 0, MPI_COMM_WORLD);
    for (int r = 0, sum = 0; here && r < P; r++) {
        td[r] = sum;
        sum += tc[r];
    }
    gatherv(all, mine, k, MPI_INT, tiles, tc, td);
    for (int r = 0, sum = 0; here && r < P; r++) { /* each rank's rows */
        pd[r] = sum;
        pc[r] = 0;
        for (int i = td[r]; i < td[r] + tc[r]; i++)
            pc[r] += (int)(rows_of_tile(tiles[i], H, R) * rf);
        sum += pc[r];
    }
    gatherv(all, px, (int)at, MPI_FLOAT, got, pc, pd);
    comm_end();
    size_t from = 0;
    for (int i = 0; here && i < ntiles; i++) { /* in the order received */
        size_t n = (size_t)rows_of_tile(tiles[i], H, R) * rf;
        memcpy(out + (size_t)tiles[i] * R * rf, got + from, n * sizeof *got);
        from += n;
    }
    /* the others' tiles and counts in, this rank's out */
    double others = (double)((size_t)H * rf - at) * sizeof(float) +
                    sizeof(int) * (double)(ntiles - k + P - 1);
    double own = (double)at * sizeof(float) + sizeof(int) * (double)(k + 1);
    if (here)
        comm_now->received += others;
    if (all || rank != 0)
        comm_now->sent += all ? others : own;
    free(tiles);
    free(tc);
    free(td);
    free(pc);
    free(pd);
    free(got);
}

/* The image (passes 0: qmc_gi_render_rows, to rank 0's out) or the open
 * pass (passes 1: qmc_gi_passes_render_rows, rf floats a row, to every
 * rank's out) in tiles handed out by rank 0's counter. The render's
 * counts of this rank's tiles are added to *rs. */
static qmc_status render_tiles(qmc_gi *g, const render_args *a, int rank,
                               int P, size_t rf, int passes, float *out,
                               qmc_gi_render_stats *rs)
{
    uint32_t W = (uint32_t)a->w, H = (uint32_t)a->h, R = tile_rows(H, P);
    int ntiles = (int)((H + R - 1) / R);
    int *mine = malloc((size_t)ntiles * sizeof *mine);
    float *px = malloc((size_t)H * rf * sizeof *px);
    if (!mine || !px)
        MPI_Abort(MPI_COMM_WORLD, 1); /* no rank can go on alone */
    int64_t *counter = NULL;
    MPI_Win win;
    MPI_Win_allocate(rank == 0 ? sizeof *counter : 0, sizeof *counter,
                     MPI_INFO_NULL, MPI_COMM_WORLD, &counter, &win);
    if (rank == 0)
        *counter = 0;
    MPI_Win_fence(0, win); /* the 0 is there before any rank asks */
    MPI_Win_fence(MPI_MODE_NOSUCCEED, win);
    MPI_Win_lock_all(0, win);
    qmc_status st = QMC_OK;
    int k = 0;
    size_t at = 0; /* floats of px used */
    for (;;) {
        int64_t t = next_tile(win);
        if (t >= ntiles)
            break;
        uint32_t y0 = (uint32_t)t * R, n = rows_of_tile((int)t, H, R);
        if (st == QMC_OK) { /* after a failure, take the tiles but skip them */
            st = passes ? qmc_gi_passes_render_rows(g, y0, n, px + at)
                        : qmc_gi_render_rows(g, &a->cam, W, H, y0, n, px + at);
            add_render_stats(g, rs);
        }
        mine[k++] = (int)t;
        at += (size_t)n * rf;
    }
    MPI_Win_unlock_all(win);
    MPI_Win_free(&win);
    st = agree(st);
    if (st == QMC_OK)
        gather_tiles(passes, rank, P, H, R, rf, mine, k, px, at, out);
    free(mine);
    free(px);
    return st;
}

/* The render by passes (qmcgi-render's default, qmc_gi_render_progressive
 * on one process), each pass a distributed particle pass and a
 * distributed render of its tiles, which every rank receives and adds:
 * every rank then holds the same sums, estimate and allocation of the
 * next pass's samples. Whether to stop is rank 0's decision (its clock
 * for --time), sent to all, so that all stop after the same pass. Rank 0
 * gets the image into rgb, the errors into err (may be NULL); *rs the
 * render counts of the last pass's tiles of this rank. */
static qmc_status distributed_passes(qmc_gi *g, const render_args *a,
                                     int rank, int P, float *rgb, float *err,
                                     qmc_gi_report *rep, qmc_gi_image_report *ir,
                                     qmc_gi_render_stats *rs, unsigned *steps)
{
    uint32_t W = (uint32_t)a->w, H = (uint32_t)a->h;
    size_t rf = 0;
    qmc_status st = agree(qmc_gi_passes_begin(g, &a->cam, W, H, &rf));
    if (st != QMC_OK)
        return st;
    float *pass = malloc((size_t)H * rf * sizeof *pass);
    if (!pass)
        MPI_Abort(MPI_COMM_WORLD, 1); /* no rank can go on alone */
    unsigned why = 0;
    while (st == QMC_OK) {
        st = agree(qmc_gi_passes_next(g));
        comm_now = &comm_pass;
        if (st == QMC_OK && a->method == QMC_GI_METHOD_SOLVER)
            st = distributed_pass(g, rank, P, rep, steps);
        comm_now = &comm_render;
        memset(rs, 0, sizeof *rs);
        rs->struct_size = sizeof *rs;
        double t0 = MPI_Wtime();
        if (st == QMC_OK)
            st = render_tiles(g, a, rank, P, rf, 1, pass, rs);
        rs->seconds_total = MPI_Wtime() - t0;
        if (st == QMC_OK)
            st = agree(qmc_gi_passes_add(g, pass, (size_t)H * rf, &why));
        if (st != QMC_OK)
            break;
        comm_begin();
        MPI_Bcast(&why, 1, MPI_UNSIGNED, 0, MPI_COMM_WORLD);
        comm_end();
        if (rank == 0)
            comm_now->sent += sizeof why * (double)(P - 1);
        else
            comm_now->received += sizeof why;
        if (why)
            break;
    }
    free(pass);
    qmc_status se = qmc_gi_passes_end(g, why, rank == 0 ? rgb : NULL,
                                      rank == 0 ? err : NULL, ir);
    qmc_gi_report_get(g, rep); /* the last particle pass's, as qmcgi-render */
    return agree(st != QMC_OK ? st : se);
}

int main(int argc, char **argv)
{
    const char *prog = "qmcgi-render-mpi";
    MPI_Init(&argc, &argv);
    int rank = 0, P = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &P);
    comm_P = P;
    render_args a;
    int rc = parse_args(argc, argv, prog, &a);
    /* by passes when any of their options is given; else the one pass of
     * qmc_gi_render's fixed randomisation (qmcgi-render --single-pass) */
    const int by_passes = rc < 0 && (a.target_error >= 0 ||
                                     a.time_budget > 0 || a.passes ||
                                     a.error_image);
    /* the floats a pixel of what is gathered: the image's 3, and with
     * passes up to 2 of the data the next passes are made from */
    const int per_pixel = by_passes ? 5 : 3;
    if (rc < 0 && (long long)a.w * (long long)a.h * per_pixel > INT_MAX) {
        if (rank == 0)
            fprintf(stderr, "%s: -x %llu -y %llu: at most %d pixels in a "
                            "distributed render%s (MPI counts are int)\n",
                    prog, a.w, a.h, INT_MAX / per_pixel,
                    by_passes ? " by passes" : "");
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
    double t0 = MPI_Wtime(), t1 = t0;
    qmc_gi_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    qmc_gi_image_report ir;
    memset(&ir, 0, sizeof ir);
    ir.struct_size = sizeof ir;
    qmc_gi_render_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.struct_size = sizeof rs;
    unsigned steps = 0;
    qmc_image *img = NULL;
    float *err = NULL;
    qmc_status st = QMC_OK;
    if (rank == 0) {
        st = qmc_image_create(&img, (uint32_t)a.w, (uint32_t)a.h, NULL);
        if (st == QMC_OK && a.error_image &&
            !(err = malloc((size_t)a.w * a.h * 3 * sizeof *err)))
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    st = agree(st);
    if (st == QMC_OK && by_passes) {
        st = distributed_passes(g, &a, rank, P, img ? qmc_image_data(img) : NULL,
                                err, &rep, &ir, &rs, &steps);
    } else if (st == QMC_OK) {
        st = distributed_pass(g, rank, P, &rep, &steps);
        t1 = MPI_Wtime();
        comm_now = &comm_render;
        if (st == QMC_OK)
            st = render_tiles(g, &a, rank, P, (size_t)a.w * 3, 0,
                              img ? qmc_image_data(img) : NULL, &rs);
    }
    double t2 = MPI_Wtime();
    /* the render's counts and thread seconds (of the last pass), and the
     * rays of all passes, summed over the ranks */
    uint64_t rays[3] = {rs.rays, rs.indirect_rays, ir.rays},
             rays_all[3] = {0, 0, 0};
    double secs[5] = {rs.thread_seconds_camera, rs.thread_seconds_direct,
                      rs.thread_seconds_indirect, rs.thread_seconds_specular,
                      rs.thread_seconds_caustics};
    double secs_all[5] = {0, 0, 0, 0, 0};
    MPI_Reduce(rays, rays_all, 3, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(secs, secs_all, 5, MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
    /* the largest traffic and communication time of any rank */
    double comm[7] = {comm_pass.sent,   comm_pass.received,
                      comm_pass.seconds, comm_render.sent,
                      comm_render.received, comm_render.seconds,
                      steps ? comm_steps_received / steps : 0};
    double comm_max[7] = {0, 0, 0, 0, 0, 0, 0};
    MPI_Reduce(comm, comm_max, 7, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
    report_mpi mpi = {P,
                      steps,
                      {comm_max[0], comm_max[3]},
                      {comm_max[1], comm_max[4]},
                      {comm_max[2], comm_max[5]},
                      comm_max[6]};
    rc = 0;
    if (st != QMC_OK) {
        if (rank == 0)
            fprintf(stderr, "%s: %s\n", prog, qmc_status_string(st));
        rc = 1;
    } else if (rank == 0) {
        if (!by_passes)
            rs.seconds_total = t2 - t1; /* the whole image, all ranks */
        rs.rays = rays_all[0];
        ir.rays = rays_all[2];
        rs.indirect_rays = rays_all[1];
        rs.thread_seconds_camera = secs_all[0];
        rs.thread_seconds_direct = secs_all[1];
        rs.thread_seconds_indirect = secs_all[2];
        rs.thread_seconds_specular = secs_all[3];
        rs.thread_seconds_caustics = secs_all[4];
        if (!measure_image(&a, &vs, img)) {
            fprintf(stderr, "%s: out of memory\n", prog);
            rc = 1;
        } else if (!write_image(&a, img, prog) ||
                   (err && !write_error_image(a.error_image, (uint32_t)a.w,
                                              (uint32_t)a.h, err, prog)))
            rc = 1;
        else if (a.report &&
                 !write_report(a.report, &a, g, &rep, &rs, &mpi,
                               by_passes ? &ir : NULL, a.method)) {
            fprintf(stderr, "%s: cannot write %s\n", prog, a.report);
            rc = 1;
        }
        if (rc == 0 && by_passes)
            fprintf(stderr,
                    "%s: %d ranks, %s, %zu elements, %u passes, estimated "
                    "error %.2f %%, %.2f s -> %s\n",
                    prog, P,
                    a.method == QMC_GI_METHOD_PATH ? "path tracer" : "solver",
                    rep.elements, ir.passes, 100.0 * ir.estimated_rmse,
                    ir.seconds, a.out);
        else if (rc == 0)
            fprintf(stderr,
                    "%s: %d ranks, %zu elements, %llu paths (%s), %.2f s "
                    "particles (%.0f paths/s), %.2f s render -> %s\n",
                    prog, P, rep.elements, (unsigned long long)rep.paths,
                    rep.converged ? "converged" : "budget", t1 - t0,
                    (double)rep.paths / (t1 - t0), t2 - t1, a.out);
    }
    MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
    free(err);
    qmc_image_destroy(img);
    qmc_gi_destroy(g);
    qmc_bsp_destroy(vs.bsp);
    qmc_scene_destroy(scene);
    MPI_Finalize();
    return rc;
}
