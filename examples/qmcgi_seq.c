/*
 * qmcgi-seq: print points of a low-discrepancy sequence or their discrepancy.
 *
 *   qmcgi-seq --kind K --dims D --count N [--start I] [--scramble S]
 *             [--seed X] [--points N] [--discrepancy l2star|star]
 *   qmcgi-seq --help | --version
 *
 * K: halton, hammersley, faure, sobol, drand48, eicg.  S: none, digit, owen.
 * Prints N lines of D comma-separated coordinates (%.17g) of the points
 * I .. I+N-1. Hammersley's N (the i/N of its first coordinate) is --points,
 * by default I+N. With --discrepancy, prints one number instead.
 * Exit status: 0 success, 1 library error, 2 usage error.
 *
 * Modules: seq
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <qmcgi/seq.h>

#include "cli_parse.h"

enum {
    OPT_KIND = 1, OPT_DIMS, OPT_COUNT, OPT_START, OPT_SCRAMBLE, OPT_SEED,
    OPT_POINTS, OPT_DISCREPANCY, OPT_HELP, OPT_VERSION
};

static const cli_option seq_options[] = {
    {OPT_KIND, "--kind", NULL, 1, "K",
     "the sequence: halton, hammersley, faure, sobol, drand48 or eicg. "
     "Required"},
    {OPT_DIMS, "--dims", NULL, 1, "D",
     "dimensions, 1 up to the kind's maximum (sobol 21201). Required"},
    {OPT_COUNT, "--count", NULL, 1, "N", "points to print, >= 1. Required"},
    {OPT_START, "--start", NULL, 1, "I",
     "index of the first point (default 0)"},
    {OPT_SCRAMBLE, "--scramble", NULL, 1, "none|digit|owen",
     "randomisation of the digits (default none); not for drand48, eicg"},
    {OPT_SEED, "--seed", NULL, 1, "X",
     "seed of the scrambling and of the Monte Carlo kinds (default 0)"},
    {OPT_POINTS, "--points", NULL, 1, "N",
     "Hammersley's N, the i/N of its first coordinate (default I+N)"},
    {OPT_DISCREPANCY, "--discrepancy", NULL, 1, "l2star|star",
     "print the points' L2-star or star discrepancy instead of the points"},
    {OPT_HELP, "--help", "-h", 0, NULL, "print this help and exit"},
    {OPT_VERSION, "--version", NULL, 0, NULL,
     "print the program's and the library's version and exit"},
};

/* An unsigned integer, decimal or 0x hexadecimal, filling all of s. */
static int parse_u64(const char *s, uint64_t *out)
{
    if (!s || *s < '0' || *s > '9')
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
    const char *prog = "qmcgi-seq";
    const char *kind_name = NULL, *scramble_name = "none", *disc = NULL;
    uint64_t dims = 0, count = 0, start = 0, seed = 0, points = 0;
    int have_count = 0;
    size_t nopts = sizeof seq_options / sizeof seq_options[0];
    cli_parser p;
    cli_init(&p, argc, argv, prog, seq_options, nopts);
    const char *v[3];
    const cli_option *o;
    int id;
    while ((id = cli_next(&p, v, &o)) != CLI_END) {
        int ok = 1;
        switch (id) {
        case CLI_ERROR:
            return 2;
        case CLI_POSITIONAL:
            fprintf(stderr, "qmcgi-seq: unexpected argument '%s' (qmcgi-seq "
                            "--help lists the options)\n",
                    v[0]);
            return 2;
        case OPT_HELP:
            cli_help(stdout, prog, "--kind K --dims D --count N [OPTIONS]",
                     "Print points of a low-discrepancy sequence, one a line, "
                     "their coordinates separated by commas (%.17g), or "
                     "their discrepancy.",
                     seq_options, nopts,
                     "Exit status: 0 success, 1 library error, 2 usage "
                     "error.");
            return 0;
        case OPT_VERSION:
            cli_version(stdout, prog);
            return 0;
        case OPT_KIND:
            kind_name = v[0];
            break;
        case OPT_SCRAMBLE:
            scramble_name = v[0];
            break;
        case OPT_DISCREPANCY:
            disc = v[0];
            break;
        case OPT_DIMS:
            ok = parse_u64(v[0], &dims);
            break;
        case OPT_COUNT:
            ok = have_count = parse_u64(v[0], &count);
            break;
        case OPT_START:
            ok = parse_u64(v[0], &start);
            break;
        case OPT_SEED:
            ok = parse_u64(v[0], &seed);
            break;
        case OPT_POINTS:
            ok = parse_u64(v[0], &points);
            break;
        }
        if (!ok) {
            cli_bad_value(prog, o, v, "must be a whole number >= 0");
            return 2;
        }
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
