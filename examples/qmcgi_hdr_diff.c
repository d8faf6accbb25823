/*
 * qmcgi-hdr-diff: how far apart two Radiance .hdr images are.
 *
 *   qmcgi-hdr-diff A.hdr B.hdr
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
    if (argc != 3) {
        fputs("usage: qmcgi-hdr-diff A.hdr B.hdr\n", stderr);
        return 2;
    }
    qmc_image *a = read_or_report(argv[1]);
    qmc_image *b = a ? read_or_report(argv[2]) : NULL;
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
