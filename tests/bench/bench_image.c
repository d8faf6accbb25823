/*
 * bench_image: Radiance RGBE encoding and decoding in megapixels per
 * second, against stb_image_write's stbi_write_hdr_to_func and
 * stb_image's stbi_loadf_from_memory measured in the same run, on two
 * pictures: a render-like one (smooth gradients, flat walls, some noise)
 * and pure noise (no runs). Also the encoded sizes and tone mapping.
 *
 * Before timing, each library reads the other's file: stb decodes a
 * mantissa q as q * 2^(E-136) and qmcgi as (q + 1/2) * 2^(E-136), so the
 * check is that the two agree up to exactly that half step.
 * Each figure is the median of --repeat runs (default 9), one thread;
 * the operations are interleaved within each run.
 *
 *   bench_image [--width W] [--height H] [--repeat R]
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qmcgi/image.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include "bench_util.h"


static uint64_t rng = 88172645463325252ULL;
static double rnd01(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1p-53;
}

static void fill(float *d, int w, int h, int noise)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            float *p = d + 3 * ((size_t)y * w + x);
            if (noise) {
                for (int c = 0; c < 3; c++)
                    p[c] = (float)exp(8.0 * rnd01() - 4.0);
                continue;
            }
            double u = (double)x / w, v = (double)y / h;
            if (u < 0.3) { /* flat wall */
                p[0] = 0.5f, p[1] = 0.4f, p[2] = 0.3f;
            } else if (v < 0.2) { /* bright light */
                p[0] = p[1] = p[2] = 40.0f;
            } else { /* lit floor with sampling noise */
                double g = 1.0 / (1.0 + 4.0 * (u * u + v * v));
                for (int c = 0; c < 3; c++)
                    p[c] = (float)(g * (0.6 + 0.1 * c) *
                                   (1.0 + 0.05 * (rnd01() - 0.5)));
            }
        }
}

typedef struct membuf {
    unsigned char *p;
    size_t len, cap;
} membuf;

static void mem_write(void *ctx, void *data, int size)
{
    membuf *m = ctx;
    if (m->len + (size_t)size > m->cap) {
        size_t cap = m->cap ? m->cap * 2 : 65536;
        while (cap < m->len + (size_t)size)
            cap *= 2;
        m->p = realloc(m->p, cap);
        if (!m->p)
            abort();
        m->cap = cap;
    }
    memcpy(m->p + m->len, data, (size_t)size);
    m->len += (size_t)size;
}

/* Agreement of the two decoders on the same bytes: ours - stb is half a
 * mantissa step of the pixel's exponent (0 for zero pixels). */
static int cross_check(const float *ours, const float *stb, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        const float *a = ours + 3 * i, *b = stb + 3 * i;
        if (a[0] == 0 && a[1] == 0 && a[2] == 0) {
            if (b[0] != 0 || b[1] != 0 || b[2] != 0)
                return 0;
            continue;
        }
        float m = fmaxf(a[0], fmaxf(a[1], a[2]));
        int e;
        frexpf(m, &e); /* the largest decoded channel is below 2^e */
        double half = ldexp(0.5, e - 8);
        for (int c = 0; c < 3; c++)
            if ((double)a[c] - (double)b[c] != half)
                return 0;
    }
    return 1;
}

int main(int argc, char **argv)
{
    int W = 1024, H = 768, R = 9;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--width"))
            W = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--height"))
            H = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--repeat"))
            R = atoi(argv[i + 1]);
        else {
            fprintf(stderr, "usage: bench_image [--width W] [--height H] "
                            "[--repeat R]\n");
            return 2;
        }
    }
    if (W < 1 || H < 1 || R < 1 || R > 1000)
        return 2;
    double mpx = (double)W * H * 1e-6;
    double *t = malloc(5 * (size_t)R * sizeof *t);
    unsigned char *ldr = malloc((size_t)W * H * 3);
    printf("bench_image: %d x %d, median of %d runs, one thread\n", W, H, R);
    printf("%-8s %-22s %10s %10s %8s\n", "picture", "operation", "qmcgi",
           "stb", "ratio");
    for (int noise = 0; noise <= 1; noise++) {
        const char *name = noise ? "noise" : "render";
        qmc_image *img;
        if (qmc_image_create(&img, (uint32_t)W, (uint32_t)H, NULL) != QMC_OK)
            return 1;
        fill(qmc_image_data(img), W, H, noise);
        size_t cap = qmc_image_hdr_bound(img), size = 0;
        unsigned char *buf = malloc(cap);
        membuf sb = {NULL, 0, 0};
        if (!buf || qmc_image_write_hdr_memory(img, buf, cap, &size, NULL))
            return 1;
        stbi_write_hdr_to_func(mem_write, &sb, W, H, 3,
                               qmc_image_data_const(img));
        /* cross-checks: each reads the other's file */
        qmc_image *back;
        int x, y, comp;
        float *sf = stbi_loadf_from_memory(buf, (int)size, &x, &y, &comp, 3);
        if (!sf || qmc_image_read_hdr_memory(&back, buf, size, NULL, NULL,
                                             NULL) != QMC_OK)
            return 1;
        int ok1 = cross_check(qmc_image_data_const(back), sf, (size_t)W * H);
        stbi_image_free(sf);
        qmc_image_destroy(back);
        sf = stbi_loadf_from_memory(sb.p, (int)sb.len, &x, &y, &comp, 3);
        if (!sf || qmc_image_read_hdr_memory(&back, sb.p, sb.len, NULL, NULL,
                                             NULL) != QMC_OK)
            return 1;
        int ok2 = cross_check(qmc_image_data_const(back), sf, (size_t)W * H);
        stbi_image_free(sf);
        qmc_image_destroy(back);
        if (!ok1 || !ok2) {
            fprintf(stderr, "cross-check failed (%s): qmcgi file %s, stb "
                            "file %s\n",
                    name, ok1 ? "ok" : "differs", ok2 ? "ok" : "differs");
            return 1;
        }

        /* the five operations interleaved, so that both libraries see the
         * same load on a shared machine */
        for (int r = 0; r < R; r++) {
            double t0 = bench_now();
            qmc_image_write_hdr_memory(img, buf, cap, &size, NULL);
            double t1 = bench_now();
            sb.len = 0;
            stbi_write_hdr_to_func(mem_write, &sb, W, H, 3,
                                   qmc_image_data_const(img));
            double t2 = bench_now();
            qmc_image_read_hdr_memory(&back, buf, size, NULL, NULL, NULL);
            double t3 = bench_now();
            sf = stbi_loadf_from_memory(buf, (int)size, &x, &y, &comp, 3);
            double t4 = bench_now();
            qmc_image_tonemap(img, NULL, ldr, 0);
            double t5 = bench_now();
            qmc_image_destroy(back);
            stbi_image_free(sf);
            t[0 * R + r] = t1 - t0;
            t[1 * R + r] = t2 - t1;
            t[2 * R + r] = t3 - t2;
            t[3 * R + r] = t4 - t3;
            t[4 * R + r] = t5 - t4;
        }
        double enc_q = bench_median(t, R), enc_s = bench_median(t + R, R);
        double dec_q = bench_median(t + 2 * R, R), dec_s = bench_median(t + 3 * R, R);
        double tm = bench_median(t + 4 * R, R);
        printf("%-8s %-22s %10.1f %10.1f %8.2f\n", name, "encode Mpx/s",
               mpx / enc_q, mpx / enc_s, enc_s / enc_q);
        printf("%-8s %-22s %10.1f %10.1f %8.2f\n", name, "decode Mpx/s",
               mpx / dec_q, mpx / dec_s, dec_s / dec_q);
        printf("%-8s %-22s %10.3f %10.3f %8.2f\n", name, "bytes per pixel",
               (double)size / ((double)W * H),
               (double)sb.len / ((double)W * H),
               (double)sb.len / (double)size);
        printf("%-8s %-22s %10.1f %10s %8s\n", name, "tonemap sRGB Mpx/s",
               mpx / tm, "-", "-");
        free(sb.p);
        free(buf);
        qmc_image_destroy(img);
    }
    printf("cross-check: each library reads the other's files, equal up to "
           "the half mantissa step\n");
    free(ldr);
    free(t);
    return 0;
}
