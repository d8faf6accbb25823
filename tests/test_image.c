/*
 * Tests of the image module: Ward's RGBE pixels against a reference
 * written here from the definition, the error bound, the run-length
 * encoding against a reference decoder, Radiance headers and
 * orientations, truncated and corrupt files at every byte, allocation
 * failures, and tone mapping against hand-computed sRGB values.
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "qmc_test.h"
#include "qmcgi/image.h"
#include "image/image_internal.h"

/* ---- helpers ------------------------------------------------------------ */

/* xorshift64*: reproducible test data */
static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;
static uint64_t rnd(void) { return qmc_test_rng(&rng_state); }
static double rnd01(void) { return (double)(rnd() >> 11) * 0x1p-53; }

static qmc_image *make_image(uint32_t w, uint32_t h)
{
    qmc_image *img = NULL;
    assert_int_equal(qmc_image_create(&img, w, h, NULL), QMC_OK);
    assert_non_null(img);
    return img;
}

/* Encode to a fresh malloc'd buffer. */
static unsigned char *encode_mem(const qmc_image *img, size_t *size)
{
    size_t need = 0;
    assert_int_equal(qmc_image_write_hdr_memory(img, NULL, 0, &need, NULL),
                     QMC_ERR_RANGE);
    unsigned char *buf = malloc(need);
    assert_non_null(buf);
    assert_int_equal(qmc_image_write_hdr_memory(img, buf, need, size, NULL),
                     QMC_OK);
    assert_int_equal(*size, need);
    assert_true(need <= qmc_image_hdr_bound(img));
    return buf;
}

static qmc_image *decode_mem(const void *data, size_t size)
{
    qmc_image *img = NULL;
    qmc_error_info err;
    qmc_status st = qmc_image_read_hdr_memory(&img, data, size, NULL, NULL,
                                              &err);
    if (st != QMC_OK)
        print_error("unexpected: %s\n", err.message);
    assert_int_equal(st, QMC_OK);
    assert_int_equal(err.status, QMC_OK);
    return img;
}

/* Reference encoder from the definition, without frexp: e is the least
 * integer with M < 2^e, found by comparison with exact powers of two. */
static void ref_encode(const double c[3], unsigned char out[4])
{
    double m = c[0] > c[1] ? c[0] : c[1];
    if (c[2] > m)
        m = c[2];
    if (m <= 1e-32) {
        memset(out, 0, 4);
        return;
    }
    int e = -140;
    while (!(m < ldexp(1.0, e)))
        e++;
    double unit = ldexp(1.0, e - 8); /* value of one mantissa step */
    for (int k = 0; k < 3; k++) {
        int q = 0;
        while ((q + 1) * unit <= c[k])
            q++; /* floor(c / unit) by counting */
        out[k] = (unsigned char)q;
    }
    out[3] = (unsigned char)(e + 128);
}

/* ---- pixels --------------------------------------------------------------- */

static void known_encodings(void **state)
{
    (void)state;
    struct {
        float in[3];
        unsigned char out[4];
    } cases[] = {
        {{1.0f, 1.0f, 1.0f}, {128, 128, 128, 129}},
        {{0.5f, 0.5f, 0.5f}, {128, 128, 128, 128}},
        {{1.0f, 0.5f, 0.25f}, {128, 64, 32, 129}},
        {{0.99609375f, 0.0f, 0.0f}, {255, 0, 0, 128}},
        {{3.0f, 1.0f, 0.0f}, {192, 64, 0, 130}},
        {{0.0f, 0.0f, 0.0f}, {0, 0, 0, 0}},
        {{1e-33f, 0.0f, 0.0f}, {0, 0, 0, 0}},
        {{256.0f, 255.0f, 1.0f}, {128, 127, 0, 137}},
        /* NaN and negatives are 0, +Inf saturates at 255 * 2^119 */
        {{NAN, 1.0f, -1.0f}, {0, 128, 0, 129}},
        {{-INFINITY, -0.0f, 0.5f}, {0, 0, 128, 128}},
        {{INFINITY, 0.0f, 0.0f}, {255, 0, 0, 255}},
        {{FLT_MAX, FLT_MAX, 1e38f}, {255, 255, 150, 255}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        unsigned char got[4];
        qmc_rgbe_encode(cases[i].in, got);
        if (memcmp(got, cases[i].out, 4) != 0)
            print_error("case %zu: %u %u %u %u\n", i, got[0], got[1], got[2],
                        got[3]);
        assert_memory_equal(got, cases[i].out, 4);
    }
    /* decoding: the centre of the bucket */
    float rgb[3];
    qmc_rgbe_decode((const unsigned char[4]){128, 128, 128, 129}, rgb);
    assert_true(rgb[0] == 1.00390625f && rgb[1] == rgb[0] && rgb[2] == rgb[0]);
    qmc_rgbe_decode((const unsigned char[4]){128, 64, 0, 129}, rgb);
    assert_true(rgb[0] == 128.5f / 128 && rgb[1] == 64.5f / 128 &&
                rgb[2] == 0.5f / 128);
    qmc_rgbe_decode((const unsigned char[4]){200, 100, 50, 0}, rgb);
    assert_true(rgb[0] == 0.0f && rgb[1] == 0.0f && rgb[2] == 0.0f);
    /* smallest exponent byte: 0.5 * 2^-135, a float denormal, exact */
    qmc_rgbe_decode((const unsigned char[4]){0, 1, 255, 1}, rgb);
    assert_true(rgb[0] == ldexpf(1.0f, -136) && rgb[1] == ldexpf(3.0f, -136) &&
                rgb[2] == ldexpf(511.0f, -136));
    /* the largest: 255.5 * 2^119, finite */
    qmc_rgbe_decode((const unsigned char[4]){255, 255, 255, 255}, rgb);
    assert_true(isfinite(rgb[0]) && rgb[0] == (float)ldexp(255.5, 119));
}

static void encoding_matches_reference(void **state)
{
    (void)state;
    for (int i = 0; i < 20000; i++) {
        /* log-uniform over the whole range, with the other channels
         * smaller by random ratios, a power of two, or equal */
        double m = exp(rnd01() * (log(1e38) - log(1e-34)) + log(1e-34));
        float in[3];
        int kind = (int)(rnd() % 3);
        for (int k = 0; k < 3; k++) {
            double v = m * rnd01();                            /* ratios */
            if (kind == 1)
                v = ldexp(1.0, (int)(rnd() % 200) - 100);      /* 2^k    */
            else if (kind == 2)
                v = m;                                         /* equal  */
            in[k] = (float)v;
        }
        double c[3] = {in[0], in[1], in[2]};
        unsigned char a[4], b[4];
        qmc_rgbe_encode(in, a);
        ref_encode(c, b);
        if (memcmp(a, b, 4) != 0)
            print_error("%.9g %.9g %.9g: %u %u %u %u vs %u %u %u %u\n", c[0],
                        c[1], c[2], a[0], a[1], a[2], a[3], b[0], b[1], b[2],
                        b[3]);
        assert_memory_equal(a, b, 4);
    }
    /* powers of two and their neighbours, where frexp's exponent steps */
    for (int e = -106; e <= 126; e++) {
        float p = ldexpf(1.0f, e);
        float vals[3] = {p, nextafterf(p, 0.0f), nextafterf(p, INFINITY)};
        for (int k = 0; k < 3; k++) {
            float in[3] = {vals[k], vals[k] * 0.5f, 0.0f};
            double c[3] = {in[0], in[1], in[2]};
            unsigned char a[4], b[4];
            qmc_rgbe_encode(in, a);
            ref_encode(c, b);
            assert_memory_equal(a, b, 4);
            assert_true(a[3] == 0 || a[0] >= 128);
        }
    }
}

/* The bound. With M the largest channel, M = f 2^e, f in [0.5, 1), a
 * channel c is stored as q = floor(c 2^(8-e)), so c lies in the bucket
 * [q, q + 1) 2^(e-8), and is decoded as (q + 1/2) 2^(e-8), the bucket's
 * centre: |decoded - c| <= 2^(e-9). As M >= 2^(e-1), that is at most
 * 2^-8 M. (Truncation without the 1/2 would give 2^-7 M: the test below
 * would catch it.) The bound is attained up to a factor that tends to 1:
 * the largest ratio seen must be above 0.99 * 2^-8. */
static void round_trip_error_bound(void **state)
{
    (void)state;
    double worst = 0.0;
    for (int i = 0; i < 200000; i++) {
        double m = exp(rnd01() * (log(1e38) - log(1e-31)) + log(1e-31));
        float in[3] = {(float)m, (float)(m * rnd01()), (float)(m * rnd01())};
        if (rnd() & 1) {
            float t = in[0];
            in[0] = in[2];
            in[2] = t;
        }
        unsigned char e[4];
        float out[3];
        qmc_rgbe_encode(in, e);
        qmc_rgbe_decode(e, out);
        double M = fmax(in[0], fmax(in[1], in[2]));
        for (int k = 0; k < 3; k++) {
            assert_true(isfinite(out[k]) && out[k] >= 0.0f);
            double r = fabs((double)out[k] - (double)in[k]) / M;
            assert_true(r <= 0x1p-8);
            if (r > worst)
                worst = r;
        }
    }
    assert_true(worst > 0.99 * 0x1p-8);
}

static void hard_inputs(void **state)
{
    (void)state;
    /* tiny values, float denormals, values near the threshold */
    float tiny[] = {0.0f, -0.0f, 1e-45f, FLT_MIN, 1e-33f, 9e-33f};
    for (size_t i = 0; i < sizeof tiny / sizeof tiny[0]; i++) {
        float in[3] = {tiny[i], tiny[i], tiny[i]}, out[3];
        unsigned char e[4];
        qmc_rgbe_encode(in, e);
        assert_int_equal(e[3], 0);
        qmc_rgbe_decode(e, out);
        assert_true(out[0] == 0.0f && out[1] == 0.0f && out[2] == 0.0f);
    }
    float just[3] = {2e-32f, 0.0f, 0.0f}, out[3];
    unsigned char e[4];
    qmc_rgbe_encode(just, e);
    assert_int_not_equal(e[3], 0);
    qmc_rgbe_decode(e, out);
    assert_true(fabs(out[0] - just[0]) <= 0x1p-8 * just[0]);
    /* huge: 1e38 keeps the bound; FLT_MAX and Inf saturate, finite */
    float big[3] = {1e38f, 5e37f, 1.0f};
    qmc_rgbe_encode(big, e);
    qmc_rgbe_decode(e, out);
    assert_true(fabs(out[0] - big[0]) <= 0x1p-8 * big[0]);
    assert_true(fabs(out[1] - big[1]) <= 0x1p-8 * big[0]);
    float sat[3] = {INFINITY, FLT_MAX, NAN};
    qmc_rgbe_encode(sat, e);
    qmc_rgbe_decode(e, out);
    assert_true(isfinite(out[0]) && out[0] > 1.69e38f);
    assert_true(out[0] == out[1] && out[2] < 1e37f);
    /* every byte quadruple decodes to finite non-negative values, and
     * every normalised one (largest mantissa >= 128) above the 1e-32
     * threshold re-encodes to itself: decoded values sit inside their
     * bucket */
    for (unsigned x = 0; x < 256; x++)
        for (unsigned q = 0; q < 256; q++) {
            unsigned char c[4] = {(unsigned char)q, (unsigned char)(255 - q),
                                  (unsigned char)(q * 7), (unsigned char)x};
            qmc_rgbe_decode(c, out);
            for (int k = 0; k < 3; k++)
                assert_true(isfinite(out[k]) && out[k] >= 0.0f);
            if (x >= 24 && (c[0] >= 128 || c[1] >= 128 || c[2] >= 128)) {
                unsigned char back[4];
                qmc_rgbe_encode(out, back);
                assert_memory_equal(back, c, 4);
            }
        }
}

/* ---- run-length encoding ------------------------------------------------ */

/* Reference decoder of one new-style scanline, straight from the format's
 * description; returns the bytes consumed or 0 on error. */
static size_t ref_decode_scanline(const unsigned char *p, size_t n,
                                  size_t len, unsigned char *out)
{
    if (n < 4 || p[0] != 2 || p[1] != 2 || ((size_t)p[2] << 8 | p[3]) != len)
        return 0;
    size_t i = 4;
    for (int c = 0; c < 4; c++) {
        size_t j = 0;
        while (j < len) {
            if (i >= n)
                return 0;
            size_t code = p[i++];
            if (code > 128) {
                if (i >= n || j + code - 128 > len)
                    return 0;
                for (size_t k = 0; k < code - 128; k++)
                    out[4 * j++ + (size_t)c] = p[i];
                i++;
            } else {
                if (j + code > len || i + code > n)
                    return 0;
                for (size_t k = 0; k < code; k++)
                    out[4 * j++ + (size_t)c] = p[i++];
            }
        }
    }
    return i;
}

/* Encode a scanline with the library and check it against the reference
 * decoder; returns the encoded size. */
static size_t check_scanline(const unsigned char *rgbe, size_t len)
{
    unsigned char *enc = malloc(qmc__rgbe_scanline_bound(len));
    unsigned char *dec = malloc(4 * len);
    assert_true(enc && dec);
    size_t n = qmc__rgbe_encode_scanline(rgbe, len, enc);
    assert_true(n <= qmc__rgbe_scanline_bound(len));
    if (qmc__rgbe_rle_width(len)) {
        assert_int_equal(ref_decode_scanline(enc, n, len, dec), n);
        assert_memory_equal(dec, rgbe, 4 * len);
    } else {
        assert_int_equal(n, 4 * len);
        assert_memory_equal(enc, rgbe, 4 * len);
    }
    free(enc);
    free(dec);
    return n;
}

static void rle_exact_streams(void **state)
{
    (void)state;
    unsigned char sl[4 * 300];
    /* all equal: one run a channel */
    memset(sl, 7, sizeof sl);
    unsigned char enc[4 * 300 + 64];
    size_t n = qmc__rgbe_encode_scanline(sl, 8, enc);
    const unsigned char run8[] = {2, 2, 0, 8, 136, 7, 136, 7, 136, 7, 136, 7};
    assert_int_equal(n, sizeof run8);
    assert_memory_equal(enc, run8, n);
    /* a run of 129 = 127 + a literal of 2; 128 = 127 + literal 1 */
    for (size_t len = 128; len <= 129; len++) {
        n = qmc__rgbe_encode_scanline(sl, len, enc);
        assert_int_equal(n, 4 + 4 * (2 + 1 + (len - 127)));
        assert_int_equal(enc[4], 255);
        assert_int_equal(enc[5], 7);
        assert_int_equal(enc[6], len - 127);
    }
    /* distinct bytes: literals of 128 and the rest */
    for (size_t j = 0; j < 300; j++)
        for (int c = 0; c < 4; c++)
            sl[4 * j + (size_t)c] = (unsigned char)(j + (size_t)c);
    n = qmc__rgbe_encode_scanline(sl, 130, enc);
    assert_int_equal(n, 4 + 4 * (1 + 128 + 1 + 2));
    assert_int_equal(enc[4], 128);
    assert_int_equal(enc[4 + 129], 2);
}

static void rle_runs_and_literals_of_all_lengths(void **state)
{
    (void)state;
    static const size_t lens[] = {1,   2,   3,   4,   5,   126, 127, 128,
                                  129, 130, 131, 254, 255, 256, 257, 383};
    size_t nl = sizeof lens / sizeof lens[0];
    unsigned char *sl = malloc(4 * 1200);
    assert_non_null(sl);
    for (size_t a = 0; a < nl; a++)
        for (size_t b = 0; b < nl; b++) {
            /* channel 0: literal of lens[a] then run of lens[b];
             * channel 1: run then literal; channel 2: literal, run,
             * literal; channel 3: alternating pairs */
            size_t len = lens[a] + lens[b] + 1;
            if (len < 8)
                len = 8;
            for (size_t j = 0; j < len; j++) {
                sl[4 * j] = j < lens[a] ? (unsigned char)(j * 13 + 1) : 200;
                sl[4 * j + 1] = j < lens[b] ? 9 : (unsigned char)(j * 31);
                sl[4 * j + 2] = (j >= lens[a] && j < lens[a] + lens[b])
                                    ? 3
                                    : (unsigned char)(j ^ 0x5a);
                sl[4 * j + 3] = (unsigned char)((j / 2) & 1);
            }
            check_scanline(sl, len);
        }
    /* random scanlines with random run structure, all widths 8..300 */
    for (size_t len = 1; len <= 300; len++) {
        for (size_t j = 0; j < len; j++)
            for (int c = 0; c < 4; c++)
                sl[4 * j + (size_t)c] =
                    (j && rnd() % 3) ? sl[4 * (j - 1) + (size_t)c]
                                     : (unsigned char)rnd();
        check_scanline(sl, len);
    }
    free(sl);
}

/* Hand-made RLE scanlines the encoder never writes: zero-length literals,
 * the longest run and literal, and overruns. */
static size_t put_header(unsigned char *p, const char *res)
{
    int n = sprintf((char *)p, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n%s\n",
                    res);
    return (size_t)n;
}

static void rle_reader_accepts_and_rejects(void **state)
{
    (void)state;
    unsigned char buf[2048];
    size_t h = put_header(buf, "-Y 1 +X 200");
    size_t n = h;
    const unsigned char mark[] = {2, 2, 0, 200};
    memcpy(buf + n, mark, 4);
    n += 4;
    /* even channels: an empty literal (allowed, as in Radiance), a run of
     * 127, a literal of 73; odd channels: a literal of 128, a run of 72 */
    for (int c = 0; c < 4; c++) {
        if (c % 2 == 0) {
            buf[n++] = 0;
            buf[n++] = 255;
            buf[n++] = (unsigned char)(128 + c);
            buf[n++] = 73;
            for (int k = 0; k < 73; k++)
                buf[n++] = (unsigned char)(k + 1);
        } else {
            buf[n++] = 128;
            for (int k = 0; k < 128; k++)
                buf[n++] = (unsigned char)(130 + c + k / 64);
            buf[n++] = 128 + 72;
            buf[n++] = (unsigned char)(40 + c);
        }
    }
    qmc_image *img = decode_mem(buf, n);
    float px[3];
    assert_int_equal(qmc_image_get_pixel(img, 0, 0, px), QMC_OK);
    float want[3];
    qmc_rgbe_decode((const unsigned char[4]){128, 131, 130, 133}, want);
    assert_memory_equal(px, want, sizeof px);
    assert_int_equal(qmc_image_get_pixel(img, 199, 0, px), QMC_OK);
    qmc_rgbe_decode((const unsigned char[4]){73, 41, 73, 43}, want);
    assert_memory_equal(px, want, sizeof px);
    qmc_image_destroy(img);

    /* a run one past the end, a literal one past the end */
    qmc_error_info err;
    unsigned char bad[64];
    h = put_header(bad, "-Y 1 +X 8");
    memcpy(bad + h, (const unsigned char[]){2, 2, 0, 8, 128 + 9, 1}, 6);
    img = (qmc_image *)bad;
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, bad, h + 6, "x.hdr", NULL, &err),
        QMC_ERR_PARSE);
    assert_null(img);
    assert_non_null(strstr(err.message, "scanline 1 of 1"));
    assert_non_null(strstr(err.message, "run past"));
    assert_string_equal(err.file, "x.hdr");
    assert_int_equal(err.line, 0);
    memcpy(bad + h, (const unsigned char[]){2, 2, 0, 8, 9, 1, 2, 3, 4, 5, 6,
                                            7, 8, 9},
           14);
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, bad, h + 14, NULL, NULL, &err),
        QMC_ERR_PARSE);
    assert_non_null(strstr(err.message, "literal past"));
    /* a marker with another length */
    memcpy(bad + h, (const unsigned char[]){2, 2, 0, 9, 136, 1}, 6);
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, bad, h + 6, NULL, NULL, &err),
        QMC_ERR_PARSE);
    assert_non_null(strstr(err.message, "length"));
}

/* ---- whole pictures ------------------------------------------------------- */

static void fill_random(qmc_image *img, int runs)
{
    float *d = qmc_image_data(img);
    size_t n = (size_t)qmc_image_width(img) * qmc_image_height(img);
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            if (runs && i && rnd() % 4)
                d[3 * i + (size_t)c] = d[3 * (i - 1) + (size_t)c];
            else
                d[3 * i + (size_t)c] =
                    (float)exp(rnd01() * 20.0 - 10.0) * (float)(rnd() % 2);
        }
}

static void expect_same_as_encoded(const qmc_image *a, const qmc_image *b)
{
    assert_int_equal(qmc_image_width(a), qmc_image_width(b));
    assert_int_equal(qmc_image_height(a), qmc_image_height(b));
    size_t n = (size_t)qmc_image_width(a) * qmc_image_height(a);
    const float *x = qmc_image_data_const(a), *y = qmc_image_data_const(b);
    for (size_t i = 0; i < n; i++) {
        unsigned char e[4];
        float want[3];
        qmc_rgbe_encode(x + 3 * i, e);
        qmc_rgbe_decode(e, want);
        assert_memory_equal(y + 3 * i, want, sizeof want);
    }
}

static void header_byte_exact(void **state)
{
    (void)state;
    qmc_image *img = make_image(3, 2);
    float px[3] = {1.0f, 0.5f, 0.25f};
    assert_int_equal(qmc_image_set_pixel(img, 2, 1, px), QMC_OK);
    size_t n;
    unsigned char *buf = encode_mem(img, &n);
    const char head[] = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 3\n";
    assert_int_equal(n, sizeof head - 1 + 4 * 6);
    assert_memory_equal(buf, head, sizeof head - 1);
    const unsigned char pix[24] = {[20] = 128, 64, 32, 129};
    assert_memory_equal(buf + sizeof head - 1, pix, 24);
    free(buf);

    assert_int_equal(qmc_image_set_header(img, "SOFTWARE=qmcgi test"), QMC_OK);
    assert_string_equal(qmc_image_header(img), "SOFTWARE=qmcgi test\n");
    assert_int_equal(qmc_image_set_exposure(img, 2.5), QMC_OK);
    buf = encode_mem(img, &n);
    const char head2[] = "#?RADIANCE\nSOFTWARE=qmcgi test\n"
                         "FORMAT=32-bit_rle_rgbe\nEXPOSURE=2.5\n\n"
                         "-Y 2 +X 3\n";
    assert_memory_equal(buf, head2, sizeof head2 - 1);
    /* read back with and without applying the exposure */
    qmc_image *back = decode_mem(buf, n);
    assert_string_equal(qmc_image_header(back), "SOFTWARE=qmcgi test\n");
    assert_true(qmc_image_exposure(back) == 1.0);
    float got[3];
    qmc_image_get_pixel(back, 2, 1, got);
    assert_true(got[0] == (float)(1.00390625 / 2.5));
    qmc_image_destroy(back);
    qmc_image_options o;
    qmc_image_options_default(&o);
    o.apply_exposure = 0;
    assert_int_equal(qmc_image_read_hdr_memory(&back, buf, n, NULL, &o, NULL),
                     QMC_OK);
    assert_true(qmc_image_exposure(back) == 2.5);
    qmc_image_get_pixel(back, 2, 1, got);
    assert_true(got[0] == 1.00390625f);
    /* writing it again keeps the exposure: the same bytes */
    size_t n2;
    unsigned char *buf2 = encode_mem(back, &n2);
    assert_int_equal(n2, n);
    assert_memory_equal(buf, buf2, n);
    free(buf2);
    qmc_image_destroy(back);
    free(buf);
    qmc_image_destroy(img);
}

static void widths_around_the_rle_limits(void **state)
{
    (void)state;
    static const uint32_t widths[] = {1, 7, 8, 9, 127, 128, 129, 32767, 32768};
    for (size_t i = 0; i < sizeof widths / sizeof widths[0]; i++) {
        uint32_t w = widths[i], h = w > 1000 ? 2 : 3;
        qmc_image *img = make_image(w, h);
        fill_random(img, (int)(i & 1));
        size_t n;
        unsigned char *buf = encode_mem(img, &n);
        char head[80];
        int hl = sprintf(head, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"
                               "-Y %u +X %u\n",
                         (unsigned)h, (unsigned)w);
        assert_memory_equal(buf, head, (size_t)hl);
        const unsigned char *s = buf + hl;
        if (w >= 8 && w <= 32767) {
            assert_true(s[0] == 2 && s[1] == 2 && s[2] == (w >> 8) &&
                        s[3] == (w & 255));
        } else {
            assert_int_equal(n, (size_t)hl + 4 * (size_t)w * h);
        }
        qmc_image *back = decode_mem(buf, n);
        expect_same_as_encoded(img, back);
        qmc_image_destroy(back);
        free(buf);
        qmc_image_destroy(img);
    }
}

/* A 3 x 2 picture (or W x H) written by hand in each orientation. */
static void orientations(void **state)
{
    (void)state;
    static const char *const res[] = {"-Y %u +X %u", "-Y %u -X %u",
                                      "+Y %u +X %u", "+Y %u -X %u",
                                      "+X %u +Y %u", "+X %u -Y %u",
                                      "-X %u +Y %u", "-X %u -Y %u"};
    static const uint32_t sizes[][2] = {{3, 2}, {9, 10}};
    for (size_t sz = 0; sz < 2; sz++) {
        uint32_t W = sizes[sz][0], H = sizes[sz][1];
        /* pixel (x, y), y = 0 the top: distinct mantissas */
        unsigned char want[10][9][4];
        for (uint32_t y = 0; y < H; y++)
            for (uint32_t x = 0; x < W; x++) {
                unsigned char p[4] = {(unsigned char)(128 + 10 * y + x),
                                      (unsigned char)x, (unsigned char)y,
                                      130};
                memcpy(want[y][x], p, 4);
            }
        for (int o = 0; o < 8; o++) {
            unsigned char buf[4096];
            char line[64];
            int rows = res[o][1] == 'Y';
            uint32_t major = rows ? H : W, minor = rows ? W : H;
            sprintf(line, res[o], (unsigned)major, (unsigned)minor);
            size_t n = put_header(buf, line);
            int mfwd = rows ? res[o][0] == '-' : res[o][0] == '+';
            char ms = res[o][strlen(res[o]) - 5];
            int nfwd = rows ? ms == '+' : ms == '-';
            for (uint32_t j = 0; j < major; j++) {
                unsigned char sl[10 * 4];
                for (uint32_t k = 0; k < minor; k++) {
                    uint32_t a = mfwd ? j : major - 1 - j;
                    uint32_t b = nfwd ? k : minor - 1 - k;
                    uint32_t x = rows ? b : a, y = rows ? a : b;
                    memcpy(sl + 4 * k, want[y][x], 4);
                }
                n += qmc__rgbe_encode_scanline(sl, minor, buf + n);
            }
            qmc_image *img = decode_mem(buf, n);
            assert_int_equal(qmc_image_width(img), W);
            assert_int_equal(qmc_image_height(img), H);
            for (uint32_t y = 0; y < H; y++)
                for (uint32_t x = 0; x < W; x++) {
                    float got[3], exp_[3];
                    qmc_image_get_pixel(img, x, y, got);
                    qmc_rgbe_decode(want[y][x], exp_);
                    assert_memory_equal(got, exp_, sizeof got);
                }
            qmc_image_destroy(img);
        }
    }
}

static void old_style_repeats(void **state)
{
    (void)state;
    unsigned char buf[4096];
    /* width 5: p0, repeat 3 (p0 x4), p1 */
    size_t n = put_header(buf, "-Y 1 +X 5");
    const unsigned char a[] = {200, 1, 2, 130, 1, 1, 1, 3, 150, 150, 150, 129};
    memcpy(buf + n, a, sizeof a);
    qmc_image *img = decode_mem(buf, n + sizeof a);
    float got[3], want[3];
    for (uint32_t x = 0; x < 5; x++) {
        qmc_image_get_pixel(img, x, 0, got);
        qmc_rgbe_decode(x < 4 ? a : a + 8, want);
        assert_memory_equal(got, want, sizeof got);
    }
    qmc_image_destroy(img);
    /* width 258 (an RLE width, but no marker: old style per scanline):
     * p0 then (1,1,1,1)(1,1,1,1) = 1 + 256 repeats */
    n = put_header(buf, "-Y 1 +X 258");
    const unsigned char b[] = {200, 1, 2, 130, 1, 1, 1, 1, 1, 1, 1, 1};
    memcpy(buf + n, b, sizeof b);
    img = decode_mem(buf, n + sizeof b);
    qmc_image_get_pixel(img, 257, 0, got);
    qmc_rgbe_decode(b, want);
    assert_memory_equal(got, want, sizeof got);
    qmc_image_destroy(img);
    /* one more repeat than the scanline holds; a repeat first */
    qmc_error_info err;
    n = put_header(buf, "-Y 1 +X 257");
    memcpy(buf + n, b, sizeof b);
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, buf, n + sizeof b, NULL, NULL, &err),
        QMC_ERR_PARSE);
    assert_non_null(strstr(err.message, "repeat record runs past"));
    n = put_header(buf, "-Y 1 +X 4");
    memcpy(buf + n, b + 4, 8);
    memcpy(buf + n + 8, b, 4);
    memcpy(buf + n + 12, b, 4);
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, buf, n + 16, NULL, NULL, &err),
        QMC_ERR_PARSE);
    assert_non_null(strstr(err.message, "no pixel before"));
    assert_null(img);
    /* empty repeat records still shift the next count; ten of them are
     * harmless, but a count after four or more of them overruns */
    n = put_header(buf, "-Y 1 +X 2");
    memcpy(buf + n, b, 4);
    for (int k = 0; k < 10; k++)
        memcpy(buf + n + 4 + 4 * k, (const unsigned char[4]){1, 1, 1, 0}, 4);
    memcpy(buf + n + 44, a + 8, 4);
    img = decode_mem(buf, n + 48);
    qmc_image_get_pixel(img, 1, 0, got);
    qmc_rgbe_decode(a + 8, want);
    assert_memory_equal(got, want, sizeof got);
    qmc_image_destroy(img);
    memcpy(buf + n + 44, b + 4, 4);
    assert_int_equal(
        qmc_image_read_hdr_memory(&img, buf, n + 48, NULL, NULL, &err),
        QMC_ERR_PARSE);
    assert_non_null(strstr(err.message, "runs past"));
}

static qmc_status read_text(const char *text, qmc_image_options *o,
                            qmc_error_info *err, qmc_image **img)
{
    return qmc_image_read_hdr_memory(img, text, strlen(text), "t.hdr", o, err);
}

static void header_parsing(void **state)
{
    (void)state;
    qmc_image *img;
    qmc_error_info err;
    /* accepted variants: #?RGBE, no FORMAT, CRLF, blanks, kept lines */
    const char *ok[] = {
        "#?RGBE\n\n-Y 1 +X 1\n\x80\x80\x80\x81",
        "#?RADIANCE\r\nVIEW= -vp 0 0 0\r\r\nFORMAT= 32-bit_rle_rgbe \r\n\r\r\n"
        "  -Y   1 +X\t1  \r\n\x80\x80\x80\x81",
        "#?RADIANCE\nEXPOSURE=2\nEXPOSURE=0.5e1\nCOLORCORR=1 1 1\n"
        "FORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n\x80\x80\x80\x81",
    };
    for (int i = 0; i < 3; i++) {
        size_t len = strlen(ok[i]);
        assert_int_equal(
            qmc_image_read_hdr_memory(&img, ok[i], len, NULL, NULL, &err),
            QMC_OK);
        float px[3];
        qmc_image_get_pixel(img, 0, 0, px);
        float v = i == 2 ? (float)(128.5 / 128 / 10) : 128.5f / 128;
        assert_true(px[0] == v && px[1] == v);
        if (i == 1)
            assert_string_equal(qmc_image_header(img), "VIEW= -vp 0 0 0\n");
        if (i == 2)
            assert_string_equal(qmc_image_header(img), "COLORCORR=1 1 1\n");
        qmc_image_destroy(img);
    }
    /* errors with line and column */
    struct {
        const char *text;
        qmc_status st;
        unsigned long line, column;
        const char *msg;
    } bad[] = {
        {"", QMC_ERR_PARSE, 1, 1, "empty"},
        {"P6\n3 2\n255\n", QMC_ERR_PARSE, 1, 1, "not a Radiance picture"},
        {"#?RADIANCE", QMC_ERR_PARSE, 1, 1, "no complete first line"},
        {"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n", QMC_ERR_UNSUPPORTED,
         2, 8, "xyze"},
        {"#?RADIANCE\nFORMAT=16-bit\n\n-Y 1 +X 1\n", QMC_ERR_UNSUPPORTED, 2, 8,
         "unknown pixel FORMAT"},
        {"#?RADIANCE\nA=1\nEXPOSURE=0\n\n-Y 1 +X 1\n", QMC_ERR_PARSE, 3, 10,
         "EXPOSURE"},
        {"#?RADIANCE\nEXPOSURE=-2\n\n", QMC_ERR_PARSE, 2, 10, "EXPOSURE"},
        {"#?RADIANCE\nEXPOSURE=1x\n\n", QMC_ERR_PARSE, 2, 10, "EXPOSURE"},
        {"#?RADIANCE\nEXPOSURE=1e999\n\n", QMC_ERR_PARSE, 2, 10, "EXPOSURE"},
        {"#?RADIANCE\nEXPOSURE=\n\n", QMC_ERR_PARSE, 2, 10, "EXPOSURE"},
        {"#?RADIANCE\nEXPOSURE=1e200\nEXPOSURE=1e200\n\n", QMC_ERR_PARSE, 3, 10,
         "product"},
        {"#?RADIANCE\nA=1\n", QMC_ERR_PARSE, 3, 1, "truncated header"},
        {"#?RADIANCE\nA=1\nB", QMC_ERR_PARSE, 3, 2, "truncated header"},
        {"#?RADIANCE\n\n-Y 1 +X 1", QMC_ERR_PARSE, 3, 1, "resolution"},
        {"#?RADIANCE\n\n-Y 0 +X 1\n", QMC_ERR_PARSE, 3, 4, "size"},
        {"#?RADIANCE\n\n-Y 1 +Y 1\n", QMC_ERR_PARSE, 3, 1, "same axis"},
        {"#?RADIANCE\n\n-Y 1 *X 1\n", QMC_ERR_PARSE, 3, 6, "expected +X"},
        {"#?RADIANCE\n\n-Z 1 +X 1\n", QMC_ERR_PARSE, 3, 1, "expected +X"},
        {"#?RADIANCE\n\n-Y1 +X 1\n", QMC_ERR_PARSE, 3, 3, "blank"},
        {"#?RADIANCE\n\n-Y 1 +X 1 2\n", QMC_ERR_PARSE, 3, 11, "unexpected"},
        {"#?RADIANCE\n\n-Y 1 +X 2147483648\n", QMC_ERR_PARSE, 3, 9, "size"},
        {"#?RADIANCE\n\n-Y 100000 +X 100000\n", QMC_ERR_RANGE, 3, 1,
         "max_pixels"},
        {"#?RADIANCE\n\n-Y 2 +X 1\n\x80\x80\x80\x81", QMC_ERR_PARSE, 0, 0,
         "truncated"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        memset(&err, 0, sizeof err);
        img = (qmc_image *)&err;
        qmc_status st = read_text(bad[i].text, NULL, &err, &img);
        if (st != bad[i].st || err.line != bad[i].line ||
            err.column != bad[i].column || !strstr(err.message, bad[i].msg))
            print_error("case %zu: %d %lu:%lu %s\n", i, (int)st, err.line,
                        err.column, err.message);
        assert_int_equal(st, bad[i].st);
        assert_int_equal(err.status, bad[i].st);
        assert_null(img);
        assert_int_equal(err.line, bad[i].line);
        assert_int_equal(err.column, bad[i].column);
        assert_non_null(strstr(err.message, bad[i].msg));
        assert_string_equal(err.file, "t.hdr");
    }
    /* a NUL in the header */
    const char nul[] = "#?RADIANCE\nA=\0\n\n-Y 1 +X 1\n\x80\x80\x80\x81";
    assert_int_equal(qmc_image_read_hdr_memory(&img, nul, sizeof nul - 1, NULL,
                                               NULL, &err),
                     QMC_ERR_PARSE);
    assert_int_equal(err.line, 2);
    assert_int_equal(err.column, 3);
    /* the formatted message */
    char msg[400];
    read_text("#?RADIANCE\n\n-Y 0 +X 1\n", NULL, &err, &img);
    qmc_error_format(&err, msg, sizeof msg);
    assert_true(strncmp(msg, "t.hdr:3:4: ", 11) == 0);
}

/* Three valid files: RLE with header lines, flat, old-style repeats. */
static unsigned char *sample_file(int which, size_t *n)
{
    if (which == 2) {
        unsigned char *b = malloc(256);
        assert_non_null(b);
        *n = put_header(b, "+Y 2 -X 5");
        const unsigned char d[] = {200, 1, 2, 130, 1, 1, 1, 3, 150, 150, 150,
                                   129, 9, 9, 200, 128, 1, 1, 1, 4};
        memcpy(b + *n, d, sizeof d);
        *n += sizeof d;
        return b;
    }
    qmc_image *img = make_image(which == 0 ? 20 : 5, 4);
    fill_random(img, 1);
    if (which == 0) {
        qmc_image_set_header(img, "VIEW= -vp 1 2 3\nSOFTWARE=t\n");
        qmc_image_set_exposure(img, 0.25);
    }
    unsigned char *b = encode_mem(img, n);
    qmc_image_destroy(img);
    return b;
}

static void truncated_at_every_byte(void **state)
{
    (void)state;
    for (int which = 0; which < 3; which++) {
        size_t n;
        unsigned char *full = sample_file(which, &n);
        qmc_image *img = decode_mem(full, n);
        qmc_image_destroy(img);
        for (size_t len = 0; len < n; len++) {
            /* a copy of exactly len bytes, so ASan sees any overread */
            unsigned char *cut = malloc(len ? len : 1);
            assert_non_null(cut);
            memcpy(cut, full, len);
            qmc_error_info err;
            img = (qmc_image *)cut;
            qmc_status st =
                qmc_image_read_hdr_memory(&img, cut, len, NULL, NULL, &err);
            assert_int_equal(st, QMC_ERR_PARSE);
            assert_null(img);
            assert_true(err.message[0] != '\0');
            assert_int_equal(err.status, QMC_ERR_PARSE);
            free(cut);
        }
        free(full);
    }
}

static void corrupt_at_every_byte(void **state)
{
    (void)state;
    static const unsigned char vals[] = {0, 1, 2, 0x7f, 0x80, 0x81, 0xff, '\n'};
    for (int which = 0; which < 3; which++) {
        size_t n;
        unsigned char *full = sample_file(which, &n);
        unsigned char *c = malloc(n);
        assert_non_null(c);
        long ok = 0, failed = 0;
        for (size_t i = 0; i < n; i++)
            for (size_t v = 0; v < sizeof vals; v++) {
                memcpy(c, full, n);
                if (c[i] == vals[v])
                    continue;
                c[i] = vals[v];
                qmc_image *img = NULL;
                qmc_error_info err;
                qmc_status st =
                    qmc_image_read_hdr_memory(&img, c, n, NULL, NULL, &err);
                if (st == QMC_OK) {
                    assert_non_null(img);
                    /* every pixel finite */
                    size_t np = (size_t)qmc_image_width(img) *
                                qmc_image_height(img) * 3;
                    for (size_t k = 0; k < np; k++)
                        assert_true(isfinite(qmc_image_data(img)[k]));
                    qmc_image_destroy(img);
                    ok++;
                } else {
                    assert_true(st == QMC_ERR_PARSE ||
                                st == QMC_ERR_UNSUPPORTED ||
                                st == QMC_ERR_RANGE);
                    assert_null(img);
                    assert_int_equal(err.status, st);
                    failed++;
                }
            }
        assert_true(ok > 0 && failed > 0);
        free(c);
        free(full);
    }
}

static void files_and_io_errors(void **state)
{
    (void)state;
    const char *path = "test_image_tmp.hdr";
    /* larger than the reader's first buffer, to exercise its growth */
    qmc_image *img = make_image(300, 200);
    fill_random(img, 0);
    qmc_error_info err;
    assert_int_equal(qmc_image_write_hdr(img, path, &err), QMC_OK);
    assert_int_equal(err.status, QMC_OK);
    qmc_image *back = NULL;
    assert_int_equal(qmc_image_read_hdr(&back, path, NULL, &err), QMC_OK);
    expect_same_as_encoded(img, back);
    qmc_image_destroy(back);
    /* the file holds the memory encoding, byte for byte */
    size_t n;
    unsigned char *mem = encode_mem(img, &n);
    assert_true(n > 65536);
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    unsigned char *f = malloc(n + 1);
    assert_int_equal(fread(f, 1, n + 1, fp), n);
    fclose(fp);
    assert_memory_equal(f, mem, n);
    free(f);
    free(mem);
    remove(path);

    assert_int_equal(qmc_image_read_hdr(&back, "no-such-file.hdr", NULL, &err),
                     QMC_ERR_IO);
    assert_null(back);
    assert_string_equal(err.file, "no-such-file.hdr");
    assert_int_equal(
        qmc_image_write_hdr(img, "no-such-dir/sub/x.hdr", &err), QMC_ERR_IO);
    /* a file that is not a picture, with its name in the error */
    fp = fopen(path, "wb");
    fputs("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +Y 1\n", fp);
    fclose(fp);
    assert_int_equal(qmc_image_read_hdr(&back, path, NULL, &err), QMC_ERR_PARSE);
    assert_string_equal(err.file, path);
    assert_int_equal(err.line, 4);
    /* a large file that is not a picture fails on its first line */
    fp = fopen(path, "wb");
    for (int i = 0; i < 100000; i++)
        fputs("xxxxxxxxx\n", fp);
    fclose(fp);
    assert_int_equal(qmc_image_read_hdr(&back, path, NULL, &err), QMC_ERR_PARSE);
    assert_int_equal(err.line, 1);
    assert_non_null(strstr(err.message, "not a Radiance picture"));
    remove(path);
    qmc_image_destroy(img);
}

static void memory_writer_like_snprintf(void **state)
{
    (void)state;
    qmc_image *img = make_image(40, 3);
    fill_random(img, 1);
    size_t need = 0, got = 0;
    assert_int_equal(qmc_image_write_hdr_memory(img, NULL, 0, &need, NULL),
                     QMC_ERR_RANGE);
    unsigned char *buf = malloc(need + 8);
    memset(buf, 0xee, need + 8);
    qmc_error_info err;
    assert_int_equal(qmc_image_write_hdr_memory(img, buf, need - 1, &got, &err),
                     QMC_ERR_RANGE);
    assert_int_equal(got, need);
    assert_int_equal(err.status, QMC_ERR_RANGE);
    assert_int_equal(qmc_image_write_hdr_memory(img, buf, need + 8, &got, &err),
                     QMC_OK);
    assert_int_equal(got, need);
    assert_int_equal(buf[need], 0xee); /* nothing past the end */
    assert_true(need <= qmc_image_hdr_bound(img));
    free(buf);
    qmc_image_destroy(img);
}

static void bad_arguments(void **state)
{
    (void)state;
    qmc_image *img = NULL;
    qmc_image_options o;
    qmc_image_options_default(&o);
    assert_int_equal(qmc_image_create(NULL, 1, 1, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_create(&img, 0, 1, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_create(&img, 1, 0, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_create(&img, 1u << 15, 1u << 14, NULL),
                     QMC_ERR_RANGE);
    assert_true(o.max_pixels == 1ull << 27 && o.apply_exposure == 1);
    assert_int_equal(qmc_image_create(&img, 1u << 14, (1u << 13) + 1, NULL),
                     QMC_ERR_RANGE);
    o.max_pixels = 0;
    assert_int_equal(qmc_image_create(&img, 1, 1, &o), QMC_ERR_INVALID_ARG);
    qmc_image_options_default(&o);
    o.struct_size = sizeof o + 8;
    assert_int_equal(qmc_image_create(&img, 1, 1, &o), QMC_ERR_INVALID_ARG);
    qmc_image_options_default(&o);
    o.max_pixels = 6;
    assert_int_equal(qmc_image_create(&img, 3, 3, &o), QMC_ERR_RANGE);
    assert_null(img);
    assert_int_equal(qmc_image_create(&img, 3, 2, &o), QMC_OK);
    assert_int_equal(qmc_image_width(NULL), 0);
    assert_null(qmc_image_data(NULL));
    assert_null(qmc_image_header(NULL));
    assert_string_equal(qmc_image_header(img), "");
    float px[3] = {1, 2, 3};
    assert_int_equal(qmc_image_set_pixel(img, 3, 0, px), QMC_ERR_RANGE);
    assert_int_equal(qmc_image_get_pixel(img, 0, 2, px), QMC_ERR_RANGE);
    assert_int_equal(qmc_image_get_pixel(img, 0, 0, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_exposure(img, 0.0), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_exposure(img, NAN), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_exposure(img, INFINITY), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "A=1\n\nB=2"), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "\n"), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "A\r\nB"), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "A\n\r\r"), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "FORMAT=x"), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_header(img, "A\nEXPOSURE=2"),
                     QMC_ERR_INVALID_ARG);
    char *big = malloc(70000);
    memset(big, 'a', 69999);
    big[69999] = '\0';
    assert_int_equal(qmc_image_set_header(img, big), QMC_ERR_RANGE);
    free(big);
    assert_int_equal(qmc_image_set_header(img, "A=1"), QMC_OK);
    assert_int_equal(qmc_image_set_header(img, NULL), QMC_OK);
    assert_string_equal(qmc_image_header(img), "");
    size_t n;
    assert_int_equal(qmc_image_write_hdr_memory(NULL, NULL, 0, &n, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_write_hdr_memory(img, NULL, 5, &n, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_write_hdr_memory(img, px, 5, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_write_hdr(img, NULL, NULL), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_hdr_bound(NULL), 0);
    qmc_image *r = img;
    assert_int_equal(qmc_image_read_hdr(&r, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_null(r);
    assert_int_equal(qmc_image_read_hdr(NULL, "x", NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_read_hdr_memory(&r, NULL, 3, NULL, NULL, NULL),
                     QMC_ERR_INVALID_ARG);
    o.max_pixels = (1ull << 31) + 1;
    assert_int_equal(qmc_image_read_hdr_memory(&r, "", 0, NULL, &o, NULL),
                     QMC_ERR_INVALID_ARG);
    /* max_pixels is enforced by the reader */
    o.max_pixels = 5;
    const char six[] = "#?RADIANCE\n\n-Y 2 +X 3\n";
    assert_int_equal(
        qmc_image_read_hdr_memory(&r, six, sizeof six - 1, NULL, &o, NULL),
        QMC_ERR_RANGE);
    qmc_image_destroy(img);
    qmc_image_destroy(NULL);
}

static void allocation_failures(void **state)
{
    (void)state;
    size_t n;
    unsigned char *file = sample_file(0, &n);
    const char *path = "test_image_alloc.hdr";
    qmc_image *big = make_image(300, 120);
    fill_random(big, 0);
    assert_int_equal(qmc_image_write_hdr(big, path, NULL), QMC_OK);
    for (int what = 0; what < 4; what++) {
        qmc_test_alloc t = {0, 0, 0};
        qmc_allocator hooks = qmc_test_allocator(&t);
        qmc_image_options o;
        qmc_image_options_default(&o);
        o.allocator = &hooks;
        /* a full run with the counting allocator */
        qmc_image *img = NULL;
        qmc_status st = QMC_OK;
        if (what == 0)
            st = qmc_image_create(&img, 9, 4, &o);
        else if (what == 1)
            st = qmc_image_read_hdr_memory(&img, file, n, NULL, &o, NULL);
        else
            st = qmc_image_read_hdr(&img, path, &o, NULL);
        assert_int_equal(st, QMC_OK);
        if (what == 3) {
            unsigned char *buf = malloc(qmc_image_hdr_bound(img));
            size_t got;
            assert_int_equal(qmc_image_write_hdr_memory(
                                 img, buf, qmc_image_hdr_bound(img), &got, NULL),
                             QMC_OK);
            assert_int_equal(qmc_image_set_header(img, "A=1"), QMC_OK);
            free(buf);
        }
        assert_true(t.live > 0);
        qmc_image_destroy(img);
        assert_int_equal(t.live, 0);
        long total = t.calls;
        assert_true(total >= 2);
        for (long k = 1; k <= total; k++) {
            qmc_test_alloc f = {0, 0, what == 3 ? 0 : k};
            qmc_allocator fh = qmc_test_allocator(&f);
            o.allocator = &fh;
            img = (qmc_image *)file;
            qmc_error_info err;
            if (what == 0)
                st = qmc_image_create(&img, 9, 4, &o);
            else if (what == 1)
                st = qmc_image_read_hdr_memory(&img, file, n, NULL, &o, &err);
            else
                st = qmc_image_read_hdr(&img, path, &o, &err);
            if (what == 3) {
                /* the image is made; the k-th later allocation fails */
                assert_int_equal(st, QMC_OK);
                f.fail_at = f.calls + 1;
                unsigned char buf[16];
                size_t got;
                assert_int_equal(
                    qmc_image_write_hdr_memory(img, buf, 0, &got, &err),
                    QMC_ERR_OUT_OF_MEMORY);
                assert_int_equal(err.status, QMC_ERR_OUT_OF_MEMORY);
                f.fail_at = f.calls + 1;
                assert_int_equal(qmc_image_set_header(img, "B=2"),
                                 QMC_ERR_OUT_OF_MEMORY);
                assert_string_equal(qmc_image_header(img), "");
                qmc_image_destroy(img);
                assert_int_equal(f.live, 0);
                break;
            }
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_null(img);
            if (what)
                assert_int_equal(err.status, QMC_ERR_OUT_OF_MEMORY);
            assert_int_equal(f.live, 0);
        }
    }
    remove(path);
    qmc_image_destroy(big);
    free(file);
}

/* ---- threads: const calls on one image ------------------------------- */

typedef struct job {
    const qmc_image *img;
    unsigned char *hdr, *ldr;
    size_t size;
    qmc_status st;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    for (int r = 0; r < 20 && j->st == QMC_OK; r++) {
        j->st = qmc_image_write_hdr_memory(j->img, j->hdr,
                                           qmc_image_hdr_bound(j->img),
                                           &j->size, NULL);
        if (j->st == QMC_OK)
            j->st = qmc_image_tonemap(j->img, NULL, j->ldr, 0);
    }
    return NULL;
}

static void const_calls_from_threads(void **state)
{
    (void)state;
    qmc_image *img = make_image(200, 50);
    fill_random(img, 1);
    size_t n;
    unsigned char *want = encode_mem(img, &n);
    unsigned char *want8 = malloc(200 * 50 * 3);
    assert_int_equal(qmc_image_tonemap(img, NULL, want8, 0), QMC_OK);
    enum { T = 4 };
    pthread_t th[T];
    job jobs[T];
    for (int i = 0; i < T; i++) {
        jobs[i] = (job){img, malloc(qmc_image_hdr_bound(img)),
                        malloc(200 * 50 * 3), 0, QMC_OK};
        assert_int_equal(pthread_create(&th[i], NULL, run_job, &jobs[i]), 0);
    }
    for (int i = 0; i < T; i++) {
        pthread_join(th[i], NULL);
        assert_int_equal(jobs[i].st, QMC_OK);
        assert_int_equal(jobs[i].size, n);
        assert_memory_equal(jobs[i].hdr, want, n);
        assert_memory_equal(jobs[i].ldr, want8, 200 * 50 * 3);
        free(jobs[i].hdr);
        free(jobs[i].ldr);
    }
    free(want);
    free(want8);
    qmc_image_destroy(img);
}

/* ---- tone mapping ------------------------------------------------------- */

static void tonemap_srgb_table(void **state)
{
    (void)state;
    /* hand-computed: 255 * (1.055 v^(1/2.4) - 0.055), or 255 * 12.92 v
     * below 0.0031308, rounded to nearest */
    static const struct {
        float v;
        unsigned char s;
    } table[] = {
        {0.0f, 0},       {0.001f, 3},    {0.0031308f, 10}, {0.004f, 13},
        {0.01f, 25},     {0.05f, 63},    {0.1f, 89},       {0.18f, 118},
        {0.5f, 188},     {0.75f, 225},   {0.9f, 243},      {0.99f, 254},
        {1.0f, 255},     {2.0f, 255},    {-1.0f, 0},       {NAN, 0},
        {INFINITY, 255}, {-INFINITY, 0}, {1e-30f, 0},      {FLT_MAX, 255},
    };
    size_t n = sizeof table / sizeof table[0];
    qmc_image *img = make_image((uint32_t)n, 1);
    for (size_t i = 0; i < n; i++) {
        float px[3] = {table[i].v, table[i].v, table[i].v};
        qmc_image_set_pixel(img, (uint32_t)i, 0, px);
    }
    unsigned char *out = malloc(3 * n);
    assert_int_equal(qmc_image_tonemap(img, NULL, out, 0), QMC_OK);
    for (size_t i = 0; i < n; i++) {
        if (out[3 * i] != table[i].s)
            print_error("v=%g: got %u, want %u\n", (double)table[i].v,
                        out[3 * i], table[i].s);
        assert_int_equal(out[3 * i], table[i].s);
        assert_int_equal(out[3 * i + 1], table[i].s);
    }
    free(out);
    qmc_image_destroy(img);

    /* every code's threshold, from the inverse curve: just above the value
     * that the curve maps to k - 1/2 gives k, just below gives k - 1 */
    img = make_image(2, 255);
    for (uint32_t k = 1; k <= 255; k++) {
        double s = (k - 0.5) / 255.0;
        double t = s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4);
        float lo[3] = {(float)(t * (1 - 1e-5)), 0, 0};
        float hi[3] = {(float)(t * (1 + 1e-5)), 0, 0};
        qmc_image_set_pixel(img, 0, k - 1, lo);
        qmc_image_set_pixel(img, 1, k - 1, hi);
    }
    unsigned char rows[255][8];
    memset(rows, 0xaa, sizeof rows);
    assert_int_equal(qmc_image_tonemap(img, NULL, &rows[0][0], 8), QMC_OK);
    for (uint32_t k = 1; k <= 255; k++) {
        assert_int_equal(rows[k - 1][0], k - 1);
        assert_int_equal(rows[k - 1][3], k);
        assert_int_equal(rows[k - 1][6], 0xaa); /* padding untouched */
    }
    qmc_image_destroy(img);
}

static void tonemap_operators(void **state)
{
    (void)state;
    qmc_image *img = make_image(4, 1);
    const float p[4][3] = {{1, 1, 1}, {0.25f, 0.25f, 0.25f}, {4, 0, 0},
                           {0.5f, 0.5f, 0.5f}};
    for (uint32_t x = 0; x < 4; x++)
        qmc_image_set_pixel(img, x, 0, p[x]);
    qmc_tonemap_options o;
    qmc_tonemap_options_default(&o);
    unsigned char out[12];
    /* exposure 0.5 halves: 1 -> 0.5 -> 188 */
    o.exposure = 0.5;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_OK);
    assert_int_equal(out[0], 188);
    /* linear and a power */
    o.exposure = 1.0;
    o.gamma = 1.0;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_OK);
    assert_int_equal(out[3], 64);  /* 0.25 * 255 = 63.75 */
    assert_int_equal(out[9], 128); /* 127.5 rounds up */
    o.gamma = 2.0;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_OK);
    assert_int_equal(out[3], 128); /* sqrt(0.25) = 0.5 */
    /* Reinhard: L / (1 + L) on the luminance, ratios kept */
    o.gamma = 1.0;
    o.op = QMC_TONEMAP_REINHARD;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_OK);
    assert_int_equal(out[0], 128); /* 1 -> 0.5 */
    assert_int_equal(out[3], 51);  /* 0.25 -> 0.2 */
    /* red 4: L = 0.8504, factor 1/1.8504, red 2.16 clips, others 0 */
    assert_int_equal(out[6], 255);
    assert_int_equal(out[7], 0);
    /* with white = 1: L = 1 maps to 1 */
    o.white = 1.0;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_OK);
    assert_int_equal(out[0], 255);
    /* 0.25: 0.25 (1 + 0.25) / 1.25 = 0.25 */
    assert_int_equal(out[3], 64);
    /* automatic exposure: a uniform 0.36 image with key 0.18 -> 0.18 */
    qmc_image *u = make_image(2, 2);
    for (int i = 0; i < 12; i++)
        qmc_image_data(u)[i] = 0.36f;
    qmc_tonemap_options_default(&o);
    o.key = 0.18;
    o.exposure = 1000; /* ignored */
    assert_int_equal(qmc_image_tonemap(u, &o, out, 0), QMC_OK);
    assert_int_equal(out[0], 118); /* 0.36 * 0.18 / 0.36 = 0.18 */
    qmc_image_destroy(u);
    /* bad options */
    qmc_tonemap_options_default(&o);
    o.exposure = -1;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_ERR_INVALID_ARG);
    o.exposure = NAN;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_ERR_INVALID_ARG);
    qmc_tonemap_options_default(&o);
    o.op = (qmc_tonemap_operator)7;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_ERR_INVALID_ARG);
    qmc_tonemap_options_default(&o);
    o.gamma = INFINITY;
    assert_int_equal(qmc_image_tonemap(img, &o, out, 0), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_tonemap(img, NULL, out, 11), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_tonemap(NULL, NULL, out, 0), QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_tonemap(img, NULL, NULL, 0), QMC_ERR_INVALID_ARG);
    qmc_image_destroy(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(known_encodings),
        cmocka_unit_test(encoding_matches_reference),
        cmocka_unit_test(round_trip_error_bound),
        cmocka_unit_test(hard_inputs),
        cmocka_unit_test(rle_exact_streams),
        cmocka_unit_test(rle_runs_and_literals_of_all_lengths),
        cmocka_unit_test(rle_reader_accepts_and_rejects),
        cmocka_unit_test(header_byte_exact),
        cmocka_unit_test(widths_around_the_rle_limits),
        cmocka_unit_test(orientations),
        cmocka_unit_test(old_style_repeats),
        cmocka_unit_test(header_parsing),
        cmocka_unit_test(truncated_at_every_byte),
        cmocka_unit_test(corrupt_at_every_byte),
        cmocka_unit_test(files_and_io_errors),
        cmocka_unit_test(memory_writer_like_snprintf),
        cmocka_unit_test(bad_arguments),
        cmocka_unit_test(allocation_failures),
        cmocka_unit_test(const_calls_from_threads),
        cmocka_unit_test(tonemap_srgb_table),
        cmocka_unit_test(tonemap_operators),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
