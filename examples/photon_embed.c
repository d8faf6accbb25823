/*
 * photon_embed.c: a host application that uses the photon map on its own.
 * It shoots its own photons from an isotropic point light onto a floor,
 * stores them, balances the map, compares density estimates with the
 * analytic irradiance, asks for the nearest photons, and saves the map and
 * loads it back.
 *
 *   photon-embed [PHOTONS] [FILE]     (defaults: 1000000, a temporary file)
 *
 * PHOTONS is a whole number, 1..100000000. The map is saved to FILE when
 * it is given (and kept), else to a temporary file that is removed. A code
 * sample: built, not installed. Exit status: 0 success, 1 failure, 2
 * usage error.
 *
 * Modules: photonmap
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <qmcgi/photonmap.h>

#include "cli_parse.h"

/* Enough for a dense map, and far below what memory holds (a photon is
 * some 20 bytes). */
#define MAX_PHOTONS 100000000ULL

enum { OPT_HELP = 1, OPT_VERSION };

static const cli_option embed_options[] = {
    {OPT_HELP, "--help", "-h", 0, NULL, "print this help and exit"},
    {OPT_VERSION, "--version", NULL, 0, NULL,
     "print the program's and the library's version and exit"},
};

static int fail(const char *what, qmc_status st)
{
    fprintf(stderr, "%s: %s\n", what, qmc_status_string(st));
    return 1;
}

/* The host's random numbers (any generator will do). */
static double uniform(unsigned long long *s)
{
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

int main(int argc, char **argv)
{
    const char *prog = "photon-embed", *args[2] = {NULL, NULL};
    size_t nopts = sizeof embed_options / sizeof embed_options[0];
    cli_parser p;
    cli_init(&p, argc, argv, prog, embed_options, nopts);
    const char *v[3];
    int id, nargs = 0;
    while ((id = cli_next(&p, v, NULL)) != CLI_END) {
        if (id == CLI_ERROR)
            return 2;
        if (id == OPT_HELP) {
            cli_help(stdout, prog, "[PHOTONS] [FILE]",
                     "Shoot PHOTONS photons (default 1000000, at most "
                     "100000000) from an isotropic point light 1 m above a "
                     "floor into a photon map, compare its irradiance "
                     "estimates with the exact values, find the nearest "
                     "photons, and save the map to FILE (default: a "
                     "temporary file in $TMPDIR or /tmp, removed "
                     "afterwards) and load it back.",
                     embed_options, nopts,
                     "Exit status: 0 success, 1 failure, 2 usage error.");
            return 0;
        }
        if (id == OPT_VERSION) {
            cli_version(stdout, prog);
            return 0;
        }
        if (nargs == 2) {
            fprintf(stderr, "%s: unexpected argument '%s'\n", prog, v[0]);
            return 2;
        }
        args[nargs++] = v[0];
    }
    unsigned long long count = 1000000;
    if (args[0] && (!parse_uint(args[0], &count) || count < 1 ||
                    count > MAX_PHOTONS)) {
        fprintf(stderr, "%s: PHOTONS '%s' must be a whole number, "
                        "1..%llu\n",
                prog, args[0], MAX_PHOTONS);
        return 2;
    }
    const long emitted = (long)count;
    /* the temporary file goes to $TMPDIR, else /tmp */
    char tmp_path[4096];
    const char *tmpdir = getenv("TMPDIR");
    snprintf(tmp_path, sizeof tmp_path, "%s/photon-embed-XXXXXX",
             tmpdir && *tmpdir ? tmpdir : "/tmp");
    const char *path = args[1];
    const double pi = 3.14159265358979323846, flux = 100.0, height = 1.0;
    qmc_photonmap *map = NULL;
    qmc_status st = qmc_photonmap_create(&map, NULL); /* compact photons */
    if (st != QMC_OK)
        return fail("create", st);
    /* light at (0, height, 0), floor y = 0: keep the photons going down */
    unsigned long long seed = 1;
    const float power[3] = {(float)(flux / emitted), (float)(flux / emitted),
                            (float)(flux / emitted)};
    for (long i = 0; i < emitted && st == QMC_OK; i++) {
        double z = 2.0 * uniform(&seed) - 1.0, ph = 2.0 * pi * uniform(&seed);
        double s = sqrt(1.0 - z * z);
        float dir[3] = {(float)(s * cos(ph)), (float)z, (float)(s * sin(ph))};
        if (dir[1] >= 0.0f)
            continue; /* upwards: lost */
        double t = height / -dir[1];
        float pos[3] = {(float)(t * dir[0]), 0.0f, (float)(t * dir[2])};
        st = qmc_photonmap_store(map, pos, dir, power);
    }
    if (st != QMC_OK || (st = qmc_photonmap_balance(map)) != QMC_OK) {
        qmc_photonmap_destroy(map);
        return fail("store/balance", st);
    }
    printf("%zu photons, %zu bytes\n", qmc_photonmap_count(map),
           qmc_photonmap_photon_bytes(map));

    /* irradiance on the floor (normal +y) against E = flux h / (4 pi d^3) */
    const float up[3] = {0.0f, 1.0f, 0.0f};
    qmc_photon_estimate_options eo;
    qmc_photon_estimate_options_default(&eo);
    eo.radius = 0.1f;
    eo.kernel = QMC_KERNEL_EPANECHNIKOV;
    printf("%8s %12s %12s %8s\n", "x", "estimate", "exact", "photons");
    for (int k = 0; k <= 4; k++) {
        float x[3] = {0.5f * (float)k, 0.0f, 0.0f};
        double E[3], d = sqrt(x[0] * x[0] + height * height);
        size_t used = 0;
        st = qmc_photonmap_irradiance(map, x, up, &eo, E, &used);
        if (st != QMC_OK)
            break;
        printf("%8.2f %12.5g %12.5g %8zu\n", x[0], E[0],
               flux * height / (4.0 * pi * d * d * d), used);
    }
    /* the 5 nearest photons to the spot under the light */
    qmc_photon near[5];
    float d2[5];
    size_t found = 0;
    const float c[3] = {0.0f, 0.0f, 0.0f};
    if (st == QMC_OK)
        st = qmc_photonmap_knn(map, c, 5, 1.0f, near, d2, &found);
    for (size_t j = 0; st == QMC_OK && j < found; j++)
        printf("nearest %zu: (%.4f, %.4f) at %.5f\n", j, near[j].pos[0],
               near[j].pos[2], sqrt(d2[j]));
    /* save, load back, compare */
    qmc_error_info err = {0};
    qmc_photonmap *copy = NULL;
    int fd = -1;
    if (st == QMC_OK && !path) {
        /* no FILE: a temporary one, removed below */
        if ((fd = mkstemp(tmp_path)) < 0) {
            perror("photon-embed: temporary file");
            st = QMC_ERR_IO;
        } else {
            close(fd);
            path = tmp_path;
        }
    }
    if (st == QMC_OK && (st = qmc_photonmap_save(map, path, &err)) == QMC_OK)
        st = qmc_photonmap_load(&copy, path, NULL, &err);
    if (st == QMC_OK)
        printf("saved %s and loaded %zu photons back (balanced: %d)\n",
               args[1] ? path : "the map", qmc_photonmap_count(copy),
               qmc_photonmap_is_balanced(copy));
    else if (path)
        fprintf(stderr, "%s: %s\n", path, err.message);
    qmc_photonmap_destroy(copy);
    qmc_photonmap_destroy(map);
    if (fd >= 0)
        remove(tmp_path);
    return st == QMC_OK ? 0 : fail("photon-embed", st);
}
