/*
 * Colour conversions of the scene module: spectra and black bodies to CIE
 * 1931 xy, and xy + luminance to linear RGB in chosen primaries.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <string.h>

#include "scene/scene_internal.h"

/* CIE 1931 2-degree standard observer, 380..780 nm every 10 nm
 * (published CIE data: xbar, ybar, zbar). */
const double qmc__cie_xyz[41][3] = {
    {0.001368, 0.000039, 0.006450}, {0.004243, 0.000120, 0.020050},
    {0.014310, 0.000396, 0.067850}, {0.043510, 0.001210, 0.207400},
    {0.134380, 0.004000, 0.645600}, {0.283900, 0.011600, 1.385600},
    {0.348280, 0.023000, 1.747060}, {0.336200, 0.038000, 1.772110},
    {0.290800, 0.060000, 1.669200}, {0.195360, 0.090980, 1.287640},
    {0.095640, 0.139020, 0.812950}, {0.032010, 0.208020, 0.465180},
    {0.004900, 0.323000, 0.272000}, {0.009300, 0.503000, 0.158200},
    {0.063270, 0.710000, 0.078250}, {0.165500, 0.862000, 0.042160},
    {0.290400, 0.954000, 0.020300}, {0.433450, 0.994950, 0.008750},
    {0.594500, 0.995000, 0.003900}, {0.762100, 0.952000, 0.002100},
    {0.916300, 0.870000, 0.001650}, {1.026300, 0.757000, 0.001100},
    {1.062200, 0.631000, 0.000800}, {1.002600, 0.503000, 0.000340},
    {0.854450, 0.381000, 0.000190}, {0.642400, 0.265000, 0.000050},
    {0.447900, 0.175000, 0.000020}, {0.283500, 0.107000, 0.000000},
    {0.164900, 0.061000, 0.000000}, {0.087400, 0.032000, 0.000000},
    {0.046770, 0.017000, 0.000000}, {0.022700, 0.008210, 0.000000},
    {0.011359, 0.004102, 0.000000}, {0.005790, 0.002091, 0.000000},
    {0.002899, 0.001047, 0.000000}, {0.001440, 0.000520, 0.000000},
    {0.000690, 0.000249, 0.000000}, {0.000332, 0.000120, 0.000000},
    {0.000166, 0.000060, 0.000000}, {0.000083, 0.000030, 0.000000},
    {0.000042, 0.000015, 0.000000}};

/* Colour matching functions at integer wavelength l (380..780). */
static void cmf_at(int l, double out[3])
{
    int i = (l - 380) / 10;
    int r = (l - 380) % 10;
    if (i >= 40) {
        i = 39;
        r = 10;
    }
    double f = r / 10.0;
    for (int k = 0; k < 3; k++)
        out[k] = (1.0 - f) * qmc__cie_xyz[i][k] + f * qmc__cie_xyz[i + 1][k];
}

/* Sum of ybar over the 1 nm grid: the Y of an equal-energy spectrum of 1. */
static double ybar_sum(void)
{
    double s = 0.0;
    for (int l = 380; l <= 780; l++) {
        double c[3];
        cmf_at(l, c);
        s += c[1];
    }
    return s;
}

void qmc__spectrum_xyz(const double *v, size_t n, double lo, double hi,
                       double XYZ[3])
{
    double X = 0, YY = 0, Z = 0;
    double step = (hi - lo) / (double)(n - 1);
    for (int l = 380; l <= 780; l++) {
        if (l < lo || l > hi)
            continue;
        double t = (l - lo) / step;
        size_t i = (size_t)t;
        double f = t - (double)i;
        if (i >= n - 1) {
            i = n - 2;
            f = 1.0;
        }
        double s = (1.0 - f) * v[i] + f * v[i + 1];
        double c[3];
        cmf_at(l, c);
        X += s * c[0];
        YY += s * c[1];
        Z += s * c[2];
    }
    XYZ[0] = X;
    XYZ[1] = YY;
    XYZ[2] = Z;
}

qmc_status qmc_spectrum_to_xy(const double *v, size_t n, double lo, double hi,
                              double *x, double *y, double *Y)
{
    if (!v || n < 2 || !isfinite(lo) || !isfinite(hi) || !(lo < hi) || !x || !y)
        return QMC_ERR_INVALID_ARG;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return QMC_ERR_INVALID_ARG;
    double c[3];
    qmc__spectrum_xyz(v, n, lo, hi, c);
    double X = c[0], YY = c[1], Z = c[2];
    double sum = X + YY + Z;
    if (!(sum > 0.0) || !(YY > 0.0) || !isfinite(sum))
        return QMC_ERR_NUMERIC;
    *x = X / sum;
    *y = YY / sum;
    if (Y)
        *Y = YY / ybar_sum();
    return QMC_OK;
}

qmc_status qmc_cct_to_xy(double T, double *x, double *y)
{
    if (!isfinite(T) || T < 1000.0 || T > 1.0e6 || !x || !y)
        return QMC_ERR_INVALID_ARG;
    double s[401];
    const double c2 = 1.4388e-2; /* m K */
    for (int l = 380; l <= 780; l++) {
        double lm = l * 1e-9;
        /* relative to 560 nm to keep the numbers near 1 */
        double e = c2 / (lm * T);
        double e0 = c2 / (560e-9 * T);
        s[l - 380] = pow(560e-9 / lm, 5.0) * expm1(e0) / expm1(e);
    }
    return qmc_spectrum_to_xy(s, 401, 380.0, 780.0, x, y, NULL);
}

static int inv3(double a[3][3], double r[3][3])
{
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                 a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if (!isfinite(det) || fabs(det) < 1e-12)
        return -1;
    r[0][0] = (a[1][1] * a[2][2] - a[1][2] * a[2][1]) / det;
    r[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
    r[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
    r[1][0] = (a[1][2] * a[2][0] - a[1][0] * a[2][2]) / det;
    r[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
    r[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
    r[2][0] = (a[1][0] * a[2][1] - a[1][1] * a[2][0]) / det;
    r[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
    r[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
    return 0;
}

int qmc__rgb_to_xyz(const double prim[8], double M[3][3])
{
    double P[3][3], Pi[3][3];
    for (int c = 0; c < 4; c++) {
        double x = prim[2 * c], y = prim[2 * c + 1];
        if (!isfinite(x) || !isfinite(y) || !(y > 0.0) || x < 0.0 ||
            x + y > 1.0)
            return -1;
    }
    for (int c = 0; c < 3; c++) {
        double x = prim[2 * c], y = prim[2 * c + 1];
        P[0][c] = x / y;
        P[1][c] = 1.0;
        P[2][c] = (1.0 - x - y) / y;
    }
    if (inv3(P, Pi))
        return -1;
    /* scale the primaries so that RGB (1,1,1) is the white point, Y = 1 */
    double W[3] = {prim[6] / prim[7], 1.0, (1.0 - prim[6] - prim[7]) / prim[7]};
    double S[3];
    for (int r = 0; r < 3; r++)
        S[r] = Pi[r][0] * W[0] + Pi[r][1] * W[1] + Pi[r][2] * W[2];
    for (int r = 0; r < 3; r++)
        if (!(S[r] > 0.0))
            return -1;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            M[r][c] = P[r][c] * S[c];
    return 0;
}

int qmc__rgb_matrix(const double prim[8], double m[3][3])
{
    double M[3][3];
    if (qmc__rgb_to_xyz(prim, M))
        return -1;
    return inv3(M, m);
}

/* What is wrong with the options *o, naming the member, or NULL. */
static const char *options_problem(const qmc_scene_options *o)
{
    double m[3][3];
    if (qmc__rgb_matrix(o->primaries, m))
        return "options.primaries are not chromaticities of independent "
               "primaries";
    if (o->quarter_divisions < 1 || o->quarter_divisions > 1024)
        return "options.quarter_divisions must be 1..1024";
    if (!(o->tolerance >= 0.0) || !isfinite(o->tolerance))
        return "options.tolerance must be a finite number >= 0";
    if (o->max_include_depth < 1)
        return "options.max_include_depth must be >= 1";
    if (!(o->element_size >= 0.0) || !isfinite(o->element_size))
        return "options.element_size must be a finite number >= 0";
    if (!(o->scale > 0.0) || !isfinite(o->scale))
        return "options.scale must be a finite number > 0 (metres per unit "
               "of the file)";
    return NULL;
}

qmc_status qmc__scene_options_get(qmc_scene_options *o,
                                  const qmc_scene_options *opt,
                                  const char **why)
{
    qmc_scene_options_default(o);
    const char *problem = NULL;
    if (qmc__options_copy(o, sizeof *o, opt) != QMC_OK)
        problem = "options.struct_size is not the size of a version of "
                  "qmc_scene_options";
    else
        problem = options_problem(o);
    if (why)
        *why = problem;
    return problem ? QMC_ERR_INVALID_ARG : QMC_OK;
}

qmc_status qmc_xy_to_rgb(double x, double y, double Y,
                         const qmc_scene_options *opt, double rgb[3])
{
    if (!rgb || !isfinite(x) || !isfinite(y) || !isfinite(Y) || !(y > 0.0) ||
        x < 0.0 || x + y > 1.0)
        return QMC_ERR_INVALID_ARG;
    qmc_scene_options o;
    qmc_status st = qmc__scene_options_get(&o, opt, NULL);
    if (st != QMC_OK)
        return st;
    double m[3][3];
    qmc__rgb_matrix(o.primaries, m);
    double XYZ[3] = {x / y * Y, Y, (1.0 - x - y) / y * Y};
    for (int r = 0; r < 3; r++)
        rgb[r] = m[r][0] * XYZ[0] + m[r][1] * XYZ[1] + m[r][2] * XYZ[2];
    return QMC_OK;
}
