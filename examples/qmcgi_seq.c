/*
 * qmcgi-seq: print points of a low-discrepancy sequence, or their
 * discrepancy.
 *
 *   qmcgi-seq --kind K --dims D --count N [--start I] [--scramble S]
 *             [--seed X] [--points N] [--discrepancy l2star|star]
 *
 * K: halton, hammersley, faure, sobol, drand48, eicg.  S: none, digit, owen.
 * Prints N lines of D comma-separated coordinates (%.17g) of the points
 * I .. I+N-1. Hammersley's N (the i/N of its first coordinate) is --points,
 * by default I+N. With --discrepancy, prints one number instead.
 * Exit status: 0 success, 1 library error, 2 usage error.
 *
 * Modules: seq
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <qmcgi/seq.h>

static void usage(FILE *f)
{
    fputs("usage: qmcgi-seq --kind K --dims D --count N [--start I]\n"
          "                 [--scramble none|digit|owen] [--seed X]\n"
          "                 [--points N] [--discrepancy l2star|star]\n"
          "  K: halton hammersley faure sobol drand48 eicg\n",
          f);
}

static int parse_u64(const char *s, uint64_t *out)
{
    if (!s || !*s || *s == '-')
        return 0;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 0);
    if (errno || *end)
        return 0;
    *out = (uint64_t)v;
    return 1;
}

static int fail(const char *what, qmc_status st)
{
    fprintf(stderr, "qmcgi-seq: %s: %s\n", what, qmc_status_string(st));
    return 1;
}

int main(int argc, char **argv)
{
    const char *kind_name = NULL, *scramble_name = "none", *disc = NULL;
    uint64_t dims = 0, count = 0, start = 0, seed = 0, points = 0;
    int have_count = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        int ok = 1;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--kind"))
            ok = (kind_name = v) != NULL;
        else if (!strcmp(a, "--scramble"))
            ok = (scramble_name = v) != NULL;
        else if (!strcmp(a, "--discrepancy"))
            ok = (disc = v) != NULL;
        else if (!strcmp(a, "--dims"))
            ok = parse_u64(v, &dims);
        else if (!strcmp(a, "--count"))
            ok = have_count = parse_u64(v, &count);
        else if (!strcmp(a, "--start"))
            ok = parse_u64(v, &start);
        else if (!strcmp(a, "--seed"))
            ok = parse_u64(v, &seed);
        else if (!strcmp(a, "--points"))
            ok = parse_u64(v, &points);
        else {
            fprintf(stderr, "qmcgi-seq: unknown option '%s'\n", a);
            usage(stderr);
            return 2;
        }
        if (!ok) {
            fprintf(stderr, "qmcgi-seq: option %s needs a valid value\n", a);
            return 2;
        }
        i++;
    }
    qmc_seq_kind kind;
    qmc_scramble scramble;
    if (!kind_name || qmc_seq_kind_from_name(kind_name, &kind) != QMC_OK) {
        fprintf(stderr, "qmcgi-seq: --kind must be one of halton, hammersley,"
                        " faure, sobol, drand48, eicg\n");
        return 2;
    }
    if (qmc_scramble_from_name(scramble_name, &scramble) != QMC_OK) {
        fprintf(stderr, "qmcgi-seq: --scramble must be none, digit or owen\n");
        return 2;
    }
    if (dims == 0 || dims > qmc_seq_max_dims(kind)) {
        fprintf(stderr, "qmcgi-seq: --dims must be 1..%u for %s\n",
                qmc_seq_max_dims(kind), kind_name);
        return 2;
    }
    if (!have_count || count == 0 || count > SIZE_MAX / dims / sizeof(double)) {
        fprintf(stderr, "qmcgi-seq: --count must be a positive number\n");
        return 2;
    }
    if (disc && strcmp(disc, "l2star") && strcmp(disc, "star")) {
        fprintf(stderr, "qmcgi-seq: --discrepancy must be l2star or star\n");
        return 2;
    }

    qmc_seq_options opt;
    qmc_seq_options_default(&opt);
    opt.scramble = scramble;
    opt.seed = seed;
    opt.point_count = points ? points : start + count;
    qmc_seq *s;
    qmc_status st = qmc_seq_create(&s, kind, (unsigned)dims, &opt);
    if (st != QMC_OK)
        return fail("cannot create the sequence", st);

    double *x = malloc((size_t)count * dims * sizeof *x);
    if (!x) {
        qmc_seq_destroy(s);
        return fail("points", QMC_ERR_OUT_OF_MEMORY);
    }
    st = qmc_seq_points(s, start, (size_t)count, x);
    if (st != QMC_OK) {
        free(x);
        qmc_seq_destroy(s);
        return fail("points", st);
    }
    if (disc) {
        double d;
        st = !strcmp(disc, "star")
                 ? qmc_discrepancy_star(x, (size_t)count, (unsigned)dims, &d)
                 : qmc_discrepancy_l2_star(x, (size_t)count, (unsigned)dims, &d);
        if (st == QMC_OK)
            printf("%.17g\n", d);
    } else {
        for (uint64_t i = 0; i < count; i++) {
            for (uint64_t j = 0; j < dims; j++)
                printf(j ? ",%.17g" : "%.17g", x[i * dims + j]);
            putchar('\n');
        }
    }
    free(x);
    qmc_seq_destroy(s);
    if (st != QMC_OK)
        return fail("discrepancy", st);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "qmcgi-seq: cannot write the output\n");
        return 1;
    }
    return 0;
}
