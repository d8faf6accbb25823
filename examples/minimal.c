/*
 * minimal.c: the smallest program that uses libqmcgi: the first points of
 * a 2-D Sobol' sequence. Built against the installed library by the
 * packaging test (pkg-config and find_package).
 *
 * Modules: seq
 */
#include <stdio.h>

#include <qmcgi/qmcgi.h>

int main(void)
{
    if (qmc_version() != QMC_VERSION_NUMBER) {
        fprintf(stderr, "header %s but library %s\n", QMC_VERSION_STRING,
                qmc_version_string());
        return 1;
    }
    qmc_seq *s;
    qmc_status st = qmc_seq_create(&s, QMC_SEQ_SOBOL, 2, NULL);
    if (st != QMC_OK) {
        fprintf(stderr, "qmc_seq_create: %s\n", qmc_status_string(st));
        return 1;
    }
    printf("libqmcgi %s: the first Sobol' points\n", qmc_version_string());
    for (int i = 0; i < 8; i++) {
        double x[2];
        if ((st = qmc_seq_next(s, x)) != QMC_OK)
            break;
        printf("%.17g,%.17g\n", x[0], x[1]);
    }
    qmc_seq_destroy(s);
    return st == QMC_OK ? 0 : 1;
}
