/*
 * minimal.c: the smallest program that uses libqmcgi. Built against the
 * installed library by the packaging test (pkg-config and find_package).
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
    printf("libqmcgi %s\n", qmc_version_string());
    return 0;
}
