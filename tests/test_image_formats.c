/* Tests of the PFM and OpenEXR writers, the write-beside-and-rename of
 * every writer, and the VIEW=/SOFTWARE= header lines: PFM bytes worked
 * out by hand, round trips (PFM bit for bit; OpenEXR read back through
 * OpenEXR's own decoder, float exact and half against a rounding to 11
 * significant bits computed here), and a failing write on a symlink that
 * must leave the link and its target as they were. */
#define _DEFAULT_SOURCE /* mkdtemp, symlink, lstat */
#include <dirent.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "qmc_test.h"
#include "qmcgi/image.h"

#if defined(QMC_HAVE_OPENEXR)
#include <openexr.h>
#endif

#define PI 3.14159265358979323846

static qmc_image *make(uint32_t w, uint32_t h, const float *px)
{
    qmc_image *img = NULL;
    assert_int_equal(qmc_image_create(&img, w, h, NULL), QMC_OK);
    memcpy(qmc_image_data(img), px, (size_t)w * h * 3 * sizeof(float));
    return img;
}

static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    unsigned char *b = malloc(1 << 20);
    assert_non_null(b);
    *n = fread(b, 1, 1 << 20, f);
    fclose(f);
    return b;
}

static void spit(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
}

/* Files in dir other than . and .. */
static int count_files(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            n++;
    closedir(d);
    return n;
}

static void rm_dir(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *e;
    char p[2048];
    while ((e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            assert_int_equal(remove(p), 0);
        }
    closedir(d);
    assert_int_equal(rmdir(dir), 0);
}

/* ---- PFM ----------------------------------------------------------------- */

/* A 2 x 2 picture: the file holds the bottom row first, each float as
 * its four little-endian bytes (IEEE 754: 1.0 = 3f800000, 2.0 = 40000000,
 * 0.5 = 3f000000, -0.0 = 80000000, 0.1f = 3dcccccd). */
static void pfm_hand_computed_bytes(void **state)
{
    (void)state;
    const float px[12] = {1, 2, 0.5f, -0.0f, 0.1f, 1,  /* top row    */
                          2, 2, 2,    0.5f,  1,    0}; /* bottom row */
    qmc_image *img = make(2, 2, px);
    char dir[] = "/tmp/qmc_pfm_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char p[256];
    snprintf(p, sizeof p, "%s/a.pfm", dir);
    qmc_error_info e;
    assert_int_equal(qmc_image_write_pfm(img, p, &e), QMC_OK);
    assert_int_equal(e.status, QMC_OK);
    static const unsigned char want[] = {
        'P', 'F', '\n', '2', ' ', '2', '\n', '-', '1', '.', '0', '\n',
        /* bottom row: (2, 2, 2), (0.5, 1, 0) */
        0, 0, 0, 0x40, 0, 0, 0, 0x40, 0, 0, 0, 0x40, 0, 0, 0, 0x3f, 0, 0, 0x80,
        0x3f, 0, 0, 0, 0,
        /* top row: (1, 2, 0.5), (-0, 0.1, 1) */
        0, 0, 0x80, 0x3f, 0, 0, 0, 0x40, 0, 0, 0, 0x3f, 0, 0, 0, 0x80, 0xcd,
        0xcc, 0xcc, 0x3d, 0, 0, 0x80, 0x3f};
    size_t n;
    unsigned char *got = slurp(p, &n);
    assert_int_equal(n, sizeof want);
    assert_memory_equal(got, want, sizeof want);
    free(got);
    /* the same through qmc_image_write, by extension */
    snprintf(p, sizeof p, "%s/b.PFM", dir);
    assert_int_equal(qmc_image_write(img, p, &e), QMC_OK);
    got = slurp(p, &n);
    assert_int_equal(n, sizeof want);
    assert_memory_equal(got, want, sizeof want);
    free(got);
    qmc_image_destroy(img);
    rm_dir(dir);
}

/* Write and read give the same floats bit for bit, NaN, infinities,
 * subnormals and -0 included; grey and big-endian files are read. */
static void pfm_round_trips(void **state)
{
    (void)state;
    enum { W = 7, H = 5 };
    float px[W * H * 3];
    for (int i = 0; i < W * H * 3; i++)
        px[i] = (float)((i * 0.37) - 4.0);
    px[0] = NAN;
    px[1] = INFINITY;
    px[2] = -INFINITY;
    px[3] = FLT_MIN / 8; /* subnormal */
    px[4] = -0.0f;
    px[5] = FLT_MAX;
    qmc_image *img = make(W, H, px);
    char dir[] = "/tmp/qmc_pfm_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char p[256];
    snprintf(p, sizeof p, "%s/a.pfm", dir);
    assert_int_equal(qmc_image_write_pfm(img, p, NULL), QMC_OK);
    qmc_image *back = NULL;
    qmc_error_info e;
    assert_int_equal(qmc_image_read_pfm(&back, p, NULL, &e), QMC_OK);
    assert_int_equal(qmc_image_width(back), W);
    assert_int_equal(qmc_image_height(back), H);
    assert_memory_equal(qmc_image_data_const(back), px, sizeof px);
    qmc_image_destroy(back);
    qmc_image_destroy(img);
    /* grey, big-endian (positive scale), 2 x 1: 1.5 = 3fc00000,
     * -2 = c0000000 */
    static const unsigned char grey[] = {'P',  'f',  '\n', '2',  ' ',  '1',
                                         '\n', '1',  '\n', 0x3f, 0xc0, 0,
                                         0,    0xc0, 0,    0,    0};
    assert_int_equal(
        qmc_image_read_pfm_memory(&back, grey, sizeof grey, "g", NULL, &e),
        QMC_OK);
    const float *g = qmc_image_data_const(back);
    for (int c = 0; c < 3; c++) {
        assert_true(g[c] == 1.5f);
        assert_true(g[3 + c] == -2.0f);
    }
    qmc_image_destroy(back);
    /* errors */
    static const struct {
        const char *text;
        size_t len;
        qmc_status st;
    } bad[] = {
        {"P6\n1 1\n255\n", 11, QMC_ERR_PARSE},
        {"PF\n0 1\n-1\n", 10, QMC_ERR_PARSE},
        {"PF\n1 x\n-1\n", 10, QMC_ERR_PARSE},
        {"PF\n1 1\n0\n", 9, QMC_ERR_PARSE},
        {"PF\n1 1\nnan\n", 11, QMC_ERR_PARSE},
        {"PF\n1 1\n-1\n\0\0\0\0\0\0\0\0", 18, QMC_ERR_PARSE}, /* 8 of 12 */
        {"PF\n100000 100000\n-1\n", 20, QMC_ERR_RANGE},
        {"PF\n99999999999 1\n-1\n", 20, QMC_ERR_PARSE},
        {"", 0, QMC_ERR_PARSE},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        back = (qmc_image *)&back;
        assert_int_equal(qmc_image_read_pfm_memory(&back, bad[i].text,
                                                   bad[i].len, "bad.pfm", NULL,
                                                   &e),
                         bad[i].st);
        assert_null(back);
        assert_int_equal(e.status, bad[i].st);
        assert_string_equal(e.file, "bad.pfm");
    }
    snprintf(p, sizeof p, "%s/none.pfm", dir);
    assert_int_equal(qmc_image_read_pfm(&back, p, NULL, &e), QMC_ERR_IO);
    rm_dir(dir);
}

/* ---- writing beside and renaming ----------------------------------------- */

/* Every allocation failure of every writer, aimed at a symlink to an
 * existing picture: the write fails with QMC_ERR_OUT_OF_MEMORY and the
 * link, its target's bytes and its permissions stay, with no stray file
 * left. The successful write replaces the target and keeps the link. */
static void failed_write_keeps_symlink(void **state)
{
    (void)state;
    char dir[] = "/tmp/qmc_out_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char target[256], link[256];
    snprintf(target, sizeof target, "%s/old.hdr", dir);
    snprintf(link, sizeof link, "%s/out", dir);
    static const char old[] = "the picture that was there";
    spit(target, old, sizeof old);
    assert_int_equal(chmod(target, 0640), 0);
    assert_int_equal(symlink("old.hdr", link), 0);
    const float px[3 * 12] = {1, 2, 3};
    for (int fmt = 0; fmt < 3; fmt++) {
        if (fmt == 2 && !qmc_image_exr_supported())
            continue;
        qmc_test_alloc t = {0, 0, 0};
        qmc_allocator hooks = qmc_test_allocator(&t);
        qmc_image_options o;
        qmc_image_options_default(&o);
        o.allocator = &hooks;
        qmc_image *img = NULL;
        assert_int_equal(qmc_image_create(&img, 4, 3, &o), QMC_OK);
        memcpy(qmc_image_data(img), px, sizeof px);
        for (long n = 1;; n++) {
            t.calls = 0; /* fail the n-th allocation of this write */
            t.fail_at = n;
            qmc_error_info e;
            qmc_status st =
                fmt == 0   ? qmc_image_write_hdr(img, link, &e)
                : fmt == 1 ? qmc_image_write_pfm(img, link, &e)
                           : qmc_image_write_exr(img, link, QMC_IMAGE_HALF, &e);
            if (st == QMC_OK) {
                assert_true(n > 1); /* at least one allocation was failed */
                break;
            }
            assert_int_equal(st, QMC_ERR_OUT_OF_MEMORY);
            assert_int_equal(e.status, QMC_ERR_OUT_OF_MEMORY);
            struct stat sb;
            assert_int_equal(lstat(link, &sb), 0);
            assert_true(S_ISLNK(sb.st_mode));
            size_t len;
            unsigned char *b = slurp(target, &len);
            assert_int_equal(len, sizeof old);
            assert_memory_equal(b, old, sizeof old);
            free(b);
            assert_int_equal(count_files(dir), 2);
        }
        t.fail_at = 0;
        /* written: the link stays a link, the target has the picture and
         * its permissions */
        struct stat sb;
        assert_int_equal(lstat(link, &sb), 0);
        assert_true(S_ISLNK(sb.st_mode));
        assert_int_equal(stat(target, &sb), 0);
        assert_int_equal(sb.st_mode & 0777, 0640);
        assert_int_equal(count_files(dir), 2);
        size_t len;
        unsigned char *b = slurp(target, &len);
        static const char *const magic[] = {"#?RADIANCE", "PF\n",
                                            "\x76\x2f\x31\x01"};
        assert_memory_equal(b, magic[fmt], strlen(magic[fmt]));
        free(b);
        spit(target, old, sizeof old);
        qmc_image_destroy(img);
        assert_int_equal(t.live, 0);
    }
    /* a folder that does not exist: an I/O error, nothing made */
    qmc_image *img = make(1, 1, px);
    char p[300];
    snprintf(p, sizeof p, "%s/no/such.hdr", dir);
    qmc_error_info e;
    assert_int_equal(qmc_image_write_hdr(img, p, &e), QMC_ERR_IO);
    assert_string_equal(e.file, p);
    assert_int_equal(qmc_image_write(img, p, &e), QMC_ERR_IO);
    snprintf(p, sizeof p, "%s/x.tiff", dir);
    assert_int_equal(qmc_image_write(img, p, &e), QMC_ERR_UNSUPPORTED);
    assert_non_null(strstr(e.message, ".hdr, .pic, .pfm or .exr"));
    assert_int_equal(count_files(dir), 2);
    qmc_image_destroy(img);
    rm_dir(dir);
}

/* ---- VIEW= and SOFTWARE= ------------------------------------------------- */

static void view_header(void **state)
{
    (void)state;
    qmc_image *img = NULL;
    assert_int_equal(qmc_image_create(&img, 32, 24, NULL), QMC_OK);
    assert_int_equal(qmc_image_set_header(img, "VIEW= -vp 9 9 9\nmine=1\n"
                                               "SOFTWARE= other\n"),
                     QMC_OK);
    const double vp[3] = {0, 1, 3.4}, vd[3] = {0, 0, -1}, vu[3] = {0, 1, 0};
    assert_int_equal(qmc_image_set_view(img, vp, vd, vu, 45, 30), QMC_OK);
    char want[512];
    snprintf(want, sizeof want,
             "mine=1\nVIEW= -vtv -vp 0 1 3.4 -vd 0 0 -1 -vu 0 1 0 -vh 45 "
             "-vv 30 -vo 0 -va 0 -vs 0 -vl 0\nSOFTWARE= libqmcgi %s\n",
             QMC_VERSION_STRING);
    assert_string_equal(qmc_image_header(img), want);
    /* vv 0: square pixels, tan(vv/2) / tan(vh/2) = height / width */
    assert_int_equal(qmc_image_set_view(img, vp, vd, vu, 60, 0), QMC_OK);
    const char *v = strstr(qmc_image_header(img), "-vv ");
    assert_non_null(v);
    double vv = strtod(v + 4, NULL);
    assert_true(fabs(tan(vv * PI / 360) / tan(PI / 6) - 24.0 / 32) < 1e-8);
    assert_int_equal(strstr(v + 1, "VIEW="), NULL); /* only one */
    /* the lines survive a write and a read */
    char dir[] = "/tmp/qmc_view_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char p[256];
    snprintf(p, sizeof p, "%s/a.hdr", dir);
    assert_int_equal(qmc_image_write(img, p, NULL), QMC_OK);
    qmc_image *back = NULL;
    assert_int_equal(qmc_image_read_hdr(&back, p, NULL, NULL), QMC_OK);
    assert_string_equal(qmc_image_header(back), qmc_image_header(img));
    qmc_image_destroy(back);
    rm_dir(dir);
    /* bad views */
    const double nan3[3] = {NAN, 0, 0};
    assert_int_equal(qmc_image_set_view(img, nan3, vd, vu, 45, 0),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_view(img, vp, vd, vu, 0, 0),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_view(img, vp, vd, vu, 180, 0),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_view(img, vp, vd, vu, 45, -1),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc_image_set_view(NULL, vp, vd, vu, 45, 0),
                     QMC_ERR_INVALID_ARG);
    qmc_image_destroy(img);
}

/* ---- OpenEXR ------------------------------------------------------------- */

#if defined(QMC_HAVE_OPENEXR)
/* Read R, G, B of part 0 as floats through OpenEXR's decoder. */
static float *exr_read(const char *path, int *w, int *h)
{
    exr_context_t ctx = NULL;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    assert_int_equal(exr_start_read(&ctx, path, &init), EXR_ERR_SUCCESS);
    exr_attr_box2i_t dw;
    assert_int_equal(exr_get_data_window(ctx, 0, &dw), EXR_ERR_SUCCESS);
    *w = dw.max.x - dw.min.x + 1;
    *h = dw.max.y - dw.min.y + 1;
    int32_t lines;
    assert_int_equal(exr_get_scanlines_per_chunk(ctx, 0, &lines),
                     EXR_ERR_SUCCESS);
    float *px = calloc((size_t)*w * (size_t)*h * 3, sizeof(float));
    assert_non_null(px);
    for (int y = dw.min.y; y <= dw.max.y; y += lines) {
        exr_chunk_info_t ci;
        exr_decode_pipeline_t dec;
        memset(&dec, 0, sizeof dec);
        assert_int_equal(exr_read_scanline_chunk_info(ctx, 0, y, &ci),
                         EXR_ERR_SUCCESS);
        assert_int_equal(exr_decoding_initialize(ctx, 0, &ci, &dec),
                         EXR_ERR_SUCCESS);
        for (int c = 0; c < dec.channel_count; c++) {
            exr_coding_channel_info_t *ch = &dec.channels[c];
            int k = ch->channel_name[0] == 'R'   ? 0
                    : ch->channel_name[0] == 'G' ? 1
                                                 : 2;
            ch->decode_to_ptr =
                (uint8_t *)(px + 3 * (size_t)(y - dw.min.y) * (size_t)*w + k);
            ch->user_pixel_stride = 3 * (int32_t)sizeof(float);
            ch->user_line_stride = 3 * *w * (int32_t)sizeof(float);
            ch->user_bytes_per_element = 4;
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        assert_int_equal(exr_decoding_choose_default_routines(ctx, 0, &dec),
                         EXR_ERR_SUCCESS);
        assert_int_equal(exr_decoding_run(ctx, 0, &dec), EXR_ERR_SUCCESS);
        exr_decoding_destroy(ctx, &dec);
    }
    exr_finish(&ctx);
    return px;
}

/* The nearest half to v, ties to even (11 significant bits, exponent
 * -14 .. 15, subnormal steps of 2^-24, +-Inf from 65520 on). */
static float to_half(float v)
{
    if (!isfinite(v) || v == 0)
        return v;
    double a = fabs((double)v), q;
    int e;
    frexp(a, &e); /* a = m 2^e, m in [0.5, 1) */
    int step = e - 11 < -24 ? -24 : e - 11;
    q = ldexp(nearbyint(ldexp(a, -step)), step);
    if (q >= 65520.0 || q > 65504.0)
        q = INFINITY;
    return (float)(v < 0 ? -q : q);
}
#endif

/* A picture of awkward values (a ramp over 17 orders of magnitude,
 * negatives, a width and height that leave partial chunks) in float and
 * in half. */
static void exr_round_trips(void **state)
{
    (void)state;
    if (!qmc_image_exr_supported()) {
        qmc_image *img = NULL;
        assert_int_equal(qmc_image_create(&img, 1, 1, NULL), QMC_OK);
        qmc_error_info e;
        assert_int_equal(
            qmc_image_write_exr(img, "/tmp/x.exr", QMC_IMAGE_FLOAT, &e),
            QMC_ERR_UNSUPPORTED);
        qmc_image_destroy(img);
        skip();
    }
#if defined(QMC_HAVE_OPENEXR)
    enum { W = 19, H = 37 };
    static float px[W * H * 3];
    for (int i = 0; i < W * H * 3; i++) {
        double t = (double)i / (W * H * 3 - 1);
        px[i] = (float)(pow(10.0, -8 + 17 * t) * ((i % 7) == 3 ? -1 : 1));
    }
    px[0] = 0;
    px[1] = 65504.0f;           /* the largest half */
    px[2] = 65519.0f;           /* rounds down to it */
    px[3] = 1.0f + 1.0f / 2048; /* a tie: to even, 1 */
    px[4] = 1.0f + 3.0f / 2048; /* a tie: to even, 1 + 2/1024 */
    px[5] = 1e-6f;              /* a half subnormal */
    qmc_image *img = make(W, H, px);
    char dir[] = "/tmp/qmc_exr_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char p[256];
    for (int half = 0; half < 2; half++) {
        snprintf(p, sizeof p, "%s/a%d.exr", dir, half);
        qmc_error_info e;
        qmc_status st = qmc_image_write_exr(
            img, p, half ? QMC_IMAGE_HALF : QMC_IMAGE_FLOAT, &e);
        if (st != QMC_OK)
            print_error("%s\n", e.message);
        assert_int_equal(st, QMC_OK);
        int w, h;
        float *back = exr_read(p, &w, &h);
        assert_int_equal(w, W);
        assert_int_equal(h, H);
        for (int i = 0; i < W * H * 3; i++) {
            float want = half ? to_half(px[i]) : px[i];
            if (back[i] != want)
                print_error("pixel value %d: wrote %.9g, read %.9g, want "
                            "%.9g\n",
                            i, px[i], back[i], want);
            assert_true(back[i] == want);
        }
        free(back);
    }
    assert_true(to_half(65519.0f) == 65504.0f && to_half(65520.0f) > 1e38f);
    /* qmc_image_write picks float for .exr */
    snprintf(p, sizeof p, "%s/b.EXR", dir);
    assert_int_equal(qmc_image_write(img, p, NULL), QMC_OK);
    int w, h;
    float *back = exr_read(p, &w, &h);
    assert_memory_equal(back, px, sizeof px);
    free(back);
    qmc_image_destroy(img);
    rm_dir(dir);
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pfm_hand_computed_bytes),
        cmocka_unit_test(pfm_round_trips),
        cmocka_unit_test(failed_write_keeps_symlink),
        cmocka_unit_test(view_header),
        cmocka_unit_test(exr_round_trips),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
