/*
 * qmcgi-hdr-diff: how far apart two Radiance .hdr images are.
 *
 *   qmcgi-hdr-diff A.hdr B.hdr
 *   qmcgi-hdr-diff --help | --version
 *
 * Prints, on luminance Y = 0.2126 R + 0.7152 G + 0.0722 B of the linear
 * pixels: the RMSE, the RMSE relative to B's mean luminance, the largest
 * absolute difference and both means. The images must have the same
 * size. Exit status: 0 success, 1 failure (unreadable file, sizes
 * differ), 2 usage error.
 *
 * Modules: image
 */
#include <math.h>
#include <stdio.h>

#include <qmcgi/image.h>

#include "cli_parse.h"

enum { OPT_HELP = 1, OPT_VERSION };

static const cli_option diff_options[] = {
    {OPT_HELP, "--help", "-h", 0, NULL, "print this help and exit"},
    {OPT_VERSION, "--version", NULL, 0, NULL,
     "print the program's and the library's version and exit"},
};

static qmc_image *read_or_report(const char *path)
{
    qmc_image *img = NULL;
    qmc_error_info err;
    if (qmc_image_read_hdr(&img, path, NULL, &err) != QMC_OK) {
        char msg[600];
        qmc_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "qmcgi-hdr-diff: %s\n", msg);
        return NULL;
    }
    return img;
}

static double luminance(const float *rgb)
{
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}

int main(int argc, char **argv)
{
    const char *prog = "qmcgi-hdr-diff", *files[2] = {NULL, NULL};
    size_t nopts = sizeof diff_options / sizeof diff_options[0];
    cli_parser p;
    cli_init(&p, argc, argv, prog, diff_options, nopts);
    const char *v[3];
    int id, nfiles = 0;
    while ((id = cli_next(&p, v, NULL)) != CLI_END) {
        if (id == CLI_ERROR)
            return 2;
        if (id == OPT_HELP) {
            cli_help(stdout, prog, "A.hdr B.hdr",
                     "How far apart two Radiance .hdr images of the same "
                     "size are, on the luminance Y = 0.2126 R + 0.7152 G + "
                     "0.0722 B of their linear pixels. Prints one line: "
                     "rmse R relative R/mean(B) max D mean_a MA mean_b MB.",
                     diff_options, nopts,
                     "Exit status: 0 success, 1 failure (an unreadable "
                     "file, sizes that differ), 2 usage error.");
            return 0;
        }
        if (id == OPT_VERSION) {
            cli_version(stdout, prog);
            return 0;
        }
        if (nfiles == 2) {
            fprintf(stderr, "%s: two images only ('%s')\n", prog, v[0]);
            return 2;
        }
        files[nfiles++] = v[0];
    }
    if (nfiles != 2) {
        fprintf(stderr, "%s: two images needed\nusage: %s A.hdr B.hdr\n",
                prog, prog);
        return 2;
    }
    qmc_image *a = read_or_report(files[0]);
    qmc_image *b = a ? read_or_report(files[1]) : NULL;
    int rc = 1;
    if (a && b) {
        uint32_t w = qmc_image_width(a), h = qmc_image_height(a);
        if (w != qmc_image_width(b) || h != qmc_image_height(b)) {
            fprintf(stderr, "qmcgi-hdr-diff: sizes differ (%ux%u, %ux%u)\n",
                    w, h, qmc_image_width(b), qmc_image_height(b));
        } else {
            const float *pa = qmc_image_data_const(a),
                        *pb = qmc_image_data_const(b);
            double se = 0, ma = 0, mb = 0, worst = 0;
            size_t n = (size_t)w * h;
            for (size_t i = 0; i < n; i++) {
                double ya = luminance(pa + 3 * i), yb = luminance(pb + 3 * i);
                se += (ya - yb) * (ya - yb);
                ma += ya;
                mb += yb;
                if (fabs(ya - yb) > worst)
                    worst = fabs(ya - yb);
            }
            double rmse = sqrt(se / (double)n);
            ma /= (double)n;
            mb /= (double)n;
            printf("rmse %.6g relative %.6g max %.6g mean_a %.6g mean_b "
                   "%.6g\n",
                   rmse, mb > 0 ? rmse / mb : 0.0, worst, ma, mb);
            rc = 0;
        }
    }
    qmc_image_destroy(a);
    qmc_image_destroy(b);
    return rc;
}
