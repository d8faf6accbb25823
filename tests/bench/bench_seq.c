/*
 * bench_seq: nanoseconds per point and per coordinate of the Sobol' and
 * Halton generators, incremental (qmc_seq_next), random access
 * (qmc_seq_point) and in blocks (qmc_seq_points from an index,
 * qmc_seq_next_n from the cursor), next to GSL's
 * gsl_qrng_sobol and gsl_qrng_halton measured in the same run.
 * Each figure is the median of --repeat runs (default 7), one thread; the
 * generators take turns within each repetition.
 *
 *   bench_seq [--points N] [--repeat R]
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <gsl/gsl_qrng.h>
#include <qmcgi/seq.h>

#include "bench_util.h"


static volatile double sink;

typedef enum { GSL_RUN, NEXT, POINT, BLOCK, NEXT_N, NMODES } mode;

/* seconds for `points` points of one generator in one mode */
static double run_once(mode m, const gsl_qrng_type *gt, qmc_seq_kind kind,
                       unsigned d, size_t points, double *buf)
{
    double acc = 0, t0, t1;
    if (m == GSL_RUN) {
        gsl_qrng *q = gsl_qrng_alloc(gt, d);
        t0 = bench_cpu_now();
        for (size_t i = 0; i < points; i++) {
            gsl_qrng_get(q, buf);
            acc += buf[d - 1];
        }
        t1 = bench_cpu_now();
        gsl_qrng_free(q);
    } else {
        qmc_seq *s;
        if (qmc_seq_create(&s, kind, d, NULL) != QMC_OK)
            exit(1);
        t0 = bench_cpu_now();
        if (m == NEXT) {
            for (size_t i = 0; i < points; i++) {
                qmc_seq_next(s, buf);
                acc += buf[d - 1];
            }
        } else if (m == POINT) {
            for (size_t i = 0; i < points; i++) {
                qmc_seq_point(s, i + 1, buf);
                acc += buf[d - 1];
            }
        } else {
            const size_t block = 1024;
            for (size_t i = 0; i < points; i += block) {
                size_t n = points - i < block ? points - i : block;
                if (m == BLOCK)
                    qmc_seq_points(s, i, n, buf);
                else
                    qmc_seq_next_n(s, n, buf);
                acc += buf[n * d - 1];
            }
        }
        t1 = bench_cpu_now();
        qmc_seq_destroy(s);
    }
    sink = acc;
    return t1 - t0;
}

int main(int argc, char **argv)
{
    size_t points = 0;
    int repeat = 7;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--points"))
            points = (size_t)strtoull(argv[i + 1], NULL, 10);
        else if (!strcmp(argv[i], "--repeat"))
            repeat = atoi(argv[i + 1]);
    }
    if (repeat < 1 || repeat > 64)
        repeat = 7;
    const unsigned dims[] = {2, 16, 40};
    double *buf = malloc(1024 * 40 * sizeof *buf);
    printf("# sequence throughput, one thread, median of %d runs\n", repeat);
    printf("# ns/pt = nanoseconds per point, ns/coord = per coordinate;"
           " speed-up = GSL time / libqmcgi time\n");
    printf("%-7s %4s %-22s %10s %10s %9s\n", "kind", "dims", "generator",
           "ns/pt", "ns/coord", "speed-up");
    for (int kind = 0; kind < 2; kind++) {
        const gsl_qrng_type *gt = kind ? gsl_qrng_halton : gsl_qrng_sobol;
        qmc_seq_kind k = kind ? QMC_SEQ_HALTON : QMC_SEQ_SOBOL;
        const char *name = kind ? "halton" : "sobol";
        for (size_t di = 0; di < 3; di++) {
            unsigned d = dims[di];
            size_t n = points ? points : (size_t)(4e6 / d) + 1000;
            /* the modes take turns in every repetition, so that a busy
             * machine slows them alike and the ratios stay meaningful */
            double t[NMODES][64];
            for (int r = 0; r < repeat; r++)
                for (int m = 0; m < NMODES; m++)
                    t[m][r] = run_once((mode)m, gt, k, d, n, buf);
            const char *labels[] = {"gsl_qrng_get", "qmc_seq_next",
                                    "qmc_seq_point", "qmc_seq_points(1024)",
                                    "qmc_seq_next_n(1024)"};
            double g = bench_median(t[0], repeat) * 1e9 / (double)n;
            for (int m = 0; m < NMODES; m++) {
                double ns = bench_median(t[m], repeat) * 1e9 / (double)n;
                printf("%-7s %4u %-22s %10.2f %10.3f %8.2fx\n", name, d,
                       labels[m], ns, ns / d, g / ns);
            }
        }
    }
    free(buf);
    return 0;
}
