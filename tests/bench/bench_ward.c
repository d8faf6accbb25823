/*
 * bench_ward: evaluations, densities and samples per second of the ward
 * module, for each variant, next to a textbook baseline measured in the
 * same run. No C library ships Ward's BRDF (pbrt-v4, Mitsuba 3, Cycles
 * and LuxCore have none), so the baseline is the formulas as the papers
 * write them: normalised half vector, theta_h from acos, tan^2 from tan,
 * and the sample weight as eval * cos / pdf from those two. Both are
 * checked against each other on the benchmark's inputs before timing.
 * Each figure is the median of --repeat runs (default 7), one thread.
 *
 *   bench_ward [--pairs N] [--repeat R] [--alpha A]
 *   bench_ward --albedo-table [--points N]
 *
 * The second form prints the directional albedo (rho_d = 0, rho_s = 1)
 * versus the angle of incidence for each variant, integrated with N
 * Sobol' points (default 2^16) by qmc_ward_albedo_sobol().
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qmcgi/ward.h>

#include "bench_util.h"

#include "ward_textbook.h"

#define PI 3.14159265358979323846


static double radical_inverse(unsigned base, uint64_t i)
{
    double inv = 1.0 / base, f = inv, r = 0.0;
    while (i) {
        r += (double)(i % base) * f;
        i /= base;
        f *= inv;
    }
    return r;
}

static volatile double sink;

static double rel(double a, double b)
{
    double m = fmax(fabs(a), fabs(b));
    return m == 0 ? 0 : fabs(a - b) / m;
}

/* ---- the textbook baseline ---------------------------------------------- */

typedef struct base_brdf {
    qmc_ward_variant v;
    double rd, rs, alpha, p_spec;
} base_brdf;

static double base_eval(const base_brdf *b, const double wi[3],
                        const double wo[3])
{
    if (wi[2] <= 0 || wo[2] <= 0)
        return 0;
    return b->rd / PI + b->rs * ward_tb_lobe(b->v, b->alpha, wi, wo);
}

static double base_pdf(const base_brdf *b, const double wo[3],
                       const double wi[3])
{
    return ward_tb_pdf(b->p_spec, b->alpha, wo, wi);
}

/* Same map from u as the library; weight = eval * cos / pdf. Returns the
 * weight, 0 for a rejected sample. */
static double base_sample(const base_brdf *b, const double wo[3],
                          const double u[3], double wi[3])
{
    if (u[2] < 1 - b->p_spec) {
        double st = sqrt(u[0]), ph = 2 * PI * u[1];
        wi[0] = st * cos(ph);
        wi[1] = st * sin(ph);
        wi[2] = sqrt(1 - u[0]);
    } else {
        if (u[0] >= 1)
            return 0;
        double th = atan(b->alpha * sqrt(-log(1 - u[0]))), ph = 2 * PI * u[1];
        double h[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)};
        double d = wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2];
        for (int k = 0; k < 3; k++)
            wi[k] = 2 * d * h[k] - wo[k];
    }
    if (wi[2] <= 0)
        return 0;
    double p = base_pdf(b, wo, wi);
    return p > 0 ? base_eval(b, wi, wo) * wi[2] / p : 0;
}

/* ---- timing ------------------------------------------------------------- */

typedef enum { EVAL, PDF, SAMPLE } op;

typedef struct inputs {
    size_t n;
    double *wo, *wi, *u; /* n x 3 each */
} inputs;

static double run_once(op o, int lib, const qmc_ward *w, const base_brdf *b,
                       const inputs *in, int loops)
{
    double acc = 0;
    double t0 = bench_now();
    for (int l = 0; l < loops; l++)
        for (size_t i = 0; i < in->n; i++) {
            const double *wo = in->wo + 3 * i, *wi = in->wi + 3 * i;
            if (o == EVAL) {
                if (lib) {
                    double f[3];
                    qmc_ward_eval(w, wi, wo, f);
                    acc += f[0];
                } else {
                    acc += base_eval(b, wi, wo);
                }
            } else if (o == PDF) {
                acc += lib ? qmc_ward_pdf(w, wo, wi) : base_pdf(b, wo, wi);
            } else {
                if (lib) {
                    qmc_ward_sample_result r;
                    qmc_ward_sample(w, wo, in->u + 3 * i, &r);
                    acc += r.weight[0];
                } else {
                    double d[3];
                    acc += base_sample(b, wo, in->u + 3 * i, d);
                }
            }
        }
    double t1 = bench_now();
    sink = acc;
    return t1 - t0;
}

/* Library and baseline timed alternately, so that both see the same load
 * on a shared machine: million calls per second of each (medians of
 * `repeat` runs) and the median of the per-run speed-ups. */
static void measure(op o, const qmc_ward *w, const base_brdf *b,
                    const inputs *in, int loops, int repeat, double *m_lib,
                    double *m_base, double *speedup)
{
    double tl[64], tb[64], q[64];
    for (int r = 0; r < repeat; r++) {
        tl[r] = run_once(o, 1, w, b, in, loops);
        tb[r] = run_once(o, 0, w, b, in, loops);
        q[r] = tb[r] / tl[r];
    }
    double calls = (double)in->n * loops * 1e-6;
    *m_lib = calls / bench_median(tl, repeat);
    *m_base = calls / bench_median(tb, repeat);
    *speedup = bench_median(q, repeat);
}

/* Largest relative difference of library and baseline on the inputs
 * (eval, pdf and sample weight), skipping pairs near wi = -wo where both
 * lose digits to cancellation. */
static double check(const qmc_ward *w, const base_brdf *b, const inputs *in)
{
    double worst = 0;
    for (size_t i = 0; i < in->n; i++) {
        const double *wo = in->wo + 3 * i, *wi = in->wi + 3 * i;
        double f[3], v[3];
        qmc_ward_eval(w, wi, wo, f);
        v[0] = rel(f[0], base_eval(b, wi, wo));
        v[1] = rel(qmc_ward_pdf(w, wo, wi), base_pdf(b, wo, wi));
        qmc_ward_sample_result r;
        double d[3];
        qmc_ward_sample(w, wo, in->u + 3 * i, &r);
        double bw = base_sample(b, wo, in->u + 3 * i, d);
        v[2] = r.wi[2] + wo[2] > 1e-3 ? rel(r.weight[0], bw) : 0;
        for (int k = 0; k < 3; k++)
            if (v[k] > worst)
                worst = v[k];
    }
    return worst;
}

static const char *vname(qmc_ward_variant v)
{
    return v == QMC_WARD_BALANCED ? "balanced"
           : v == QMC_WARD_ORIGINAL ? "original"
                                    : "duer";
}

static const qmc_ward_variant variants[3] = {
    QMC_WARD_BALANCED, QMC_WARD_ORIGINAL, QMC_WARD_DUER};

static qmc_ward *make(qmc_ward_variant v, double rd, double rs, double alpha)
{
    qmc_ward_params p;
    qmc_ward_params_default(&p);
    for (int c = 0; c < 3; c++) {
        p.rho_d[c] = rd;
        p.rho_s[c] = rs;
    }
    p.alpha = alpha;
    p.variant = v;
    qmc_ward *w = NULL;
    qmc_status st = qmc_ward_create(&w, &p);
    if (st != QMC_OK) {
        fprintf(stderr, "qmc_ward_create: %s\n", qmc_status_string(st));
        exit(1);
    }
    return w;
}

static int albedo_table(uint64_t points)
{
    const double alphas[] = {0.01, 0.05, 0.1, 0.2, 0.5, 1.0};
    const double thetas[] = {0, 20, 40, 60, 70, 80, 85, 89, 89.9};
    const int na = 6, nt = 9;
    printf("# directional albedo, rho_d = 0, rho_s = 1, %llu Sobol' points"
           " (qmc_ward_albedo_sobol)\n",
           (unsigned long long)points);
    printf("%-9s %6s", "variant", "alpha");
    for (int t = 0; t < nt; t++)
        printf(" %7g", thetas[t]);
    printf("\n");
    for (int v = 0; v < 3; v++)
        for (int a = 0; a < na; a++) {
            qmc_ward *w = make(variants[v], 0.0, 1.0, alphas[a]);
            printf("%-9s %6g", vname(variants[v]), alphas[a]);
            for (int t = 0; t < nt; t++) {
                double th = thetas[t] * PI / 180, out[3];
                double wo[3] = {sin(th), 0, cos(th)};
                if (qmc_ward_albedo_sobol(w, wo, points, out) != QMC_OK)
                    return 1;
                printf(" %7.4f", out[0]);
            }
            printf("\n");
            qmc_ward_destroy(w);
        }
    return 0;
}

int main(int argc, char **argv)
{
    size_t pairs = 1 << 16;
    int repeat = 7, table = 0;
    double alpha = 0.2;
    uint64_t points = 1 << 16;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--albedo-table")) {
            table = 1;
        } else if (v && !strcmp(a, "--pairs")) {
            pairs = (size_t)strtoull(v, NULL, 10);
            i++;
        } else if (v && !strcmp(a, "--repeat")) {
            repeat = atoi(v);
            i++;
        } else if (v && !strcmp(a, "--alpha")) {
            alpha = atof(v);
            i++;
        } else if (v && !strcmp(a, "--points")) {
            points = strtoull(v, NULL, 10);
            i++;
        } else {
            fprintf(stderr,
                    "usage: bench_ward [--pairs N] [--repeat R] [--alpha A]\n"
                    "       bench_ward --albedo-table [--points N]\n");
            return 2;
        }
    }
    if (table)
        return albedo_table(points);
    if (repeat < 1 || repeat > 64)
        repeat = 7;
    if (pairs < 1)
        pairs = 1 << 16;

    /* (wo, wi) pairs over the hemisphere (cosine-distributed, as a path
     * tracer meets them) and u triples, from a Halton set */
    inputs in = {pairs, malloc(3 * pairs * sizeof(double)),
                 malloc(3 * pairs * sizeof(double)),
                 malloc(3 * pairs * sizeof(double))};
    if (!in.wo || !in.wi || !in.u)
        return 1;
    static const unsigned bases[7] = {2, 3, 5, 7, 11, 13, 17};
    for (size_t i = 0; i < pairs; i++) {
        double x[7];
        for (int d = 0; d < 7; d++)
            x[d] = radical_inverse(bases[d], i + 1);
        for (int k = 0; k < 2; k++) {
            double *w = k ? in.wi + 3 * i : in.wo + 3 * i;
            double s = sqrt(x[2 * k]), ph = 2 * PI * x[2 * k + 1];
            w[0] = s * cos(ph);
            w[1] = s * sin(ph);
            w[2] = sqrt(1 - x[2 * k]);
        }
        for (int k = 0; k < 3; k++)
            in.u[3 * i + k] = x[4 + k];
    }
    int loops = (int)(1e6 / (double)pairs) + 1;

    printf("# ward throughput, one thread, alpha %g, rho_d 0.3, rho_s 0.6,"
           " %zu (wo, wi, u) inputs x %d loops, median of %d runs\n",
           alpha, pairs, loops, repeat);
    printf("# Mops/s = million calls per second; baseline = textbook"
           " formulas (acos, tan, normalised h; weight = eval cos / pdf);"
           " speed-up = median over runs of baseline time / libqmcgi time;"
           " max rel = largest relative difference of the two\n");
    printf("%-9s %-7s %12s %12s %9s %10s\n", "variant", "call", "libqmcgi",
           "baseline", "speed-up", "max rel");
    const char *ops[3] = {"eval", "pdf", "sample"};
    for (int vi = 0; vi < 3; vi++) {
        qmc_ward *w = make(variants[vi], 0.3, 0.6, alpha);
        base_brdf b = {variants[vi], 0.3, 0.6, alpha,
                       qmc_ward_specular_probability(w)};
        double worst = check(w, &b, &in);
        for (int o = 0; o < 3; o++) {
            double ml, mb, q;
            measure((op)o, w, &b, &in, loops, repeat, &ml, &mb, &q);
            printf("%-9s %-7s %12.2f %12.2f %8.2fx %10.1e\n",
                   vname(variants[vi]), ops[o], ml, mb, q, worst);
        }
        qmc_ward_destroy(w);
    }
    /* albedo: points per second of the built-in Sobol' integration */
    {
        qmc_ward *w = make(QMC_WARD_BALANCED, 0.3, 0.6, alpha);
        double wo[3] = {0.6, 0, 0.8}, out[3], t[64];
        uint64_t n = 1 << 20;
        for (int r = 0; r < repeat; r++) {
            double t0 = bench_now();
            qmc_ward_albedo_sobol(w, wo, n, out);
            t[r] = bench_now() - t0;
            sink = out[0];
        }
        printf("%-9s %-7s %12.2f %12s %9s %10s\n", "balanced", "albedo",
               (double)n / bench_median(t, repeat) * 1e-6, "-", "-", "-");
        qmc_ward_destroy(w);
    }
    free(in.wo);
    free(in.wi);
    free(in.u);
    return 0;
}
