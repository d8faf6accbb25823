/*
 * Writing Radiance pictures, to a file or to memory.
 *
 * SPDX-License-Identifier: MIT
 */
#include <stdio.h>

#include "image/image_internal.h"

static const char magic[] = "#?RADIANCE\n";

/* Where the bytes go: a FILE, or a caller buffer counted like snprintf. */
typedef struct sink {
    FILE *fp;
    int failed;          /* file: a write failed                   */
    unsigned char *buf;  /* memory                                 */
    size_t cap, len;     /* memory: len counts what was offered    */
} sink;

static void put(sink *s, const void *p, size_t n)
{
    if (n == 0)
        return;
    if (s->fp) {
        if (!s->failed && fwrite(p, 1, n, s->fp) != n)
            s->failed = 1;
        return;
    }
    if (s->len <= s->cap && n <= s->cap - s->len)
        memcpy(s->buf + s->len, p, n);
    s->len = n <= SIZE_MAX - s->len ? s->len + n : SIZE_MAX;
}

/* The header after the caller's lines: FORMAT, EXPOSURE, the empty line
 * and the resolution string. Returns its length (under 128). */
static size_t header_tail(const qmc_image *img, char tail[128])
{
    int n = 0, k;
    k = snprintf(tail, 128, "FORMAT=32-bit_rle_rgbe\n");
    n += k > 0 ? k : 0;
    if (img->exposure != 1.0) {
        k = snprintf(tail + n, 128 - (size_t)n, "EXPOSURE=%.17g\n",
                     img->exposure);
        n += k > 0 ? k : 0;
    }
    k = snprintf(tail + n, 128 - (size_t)n, "\n-Y %lu +X %lu\n",
                 (unsigned long)img->height, (unsigned long)img->width);
    n += k > 0 ? k : 0;
    return (size_t)n;
}

size_t qmc_image_hdr_bound(const qmc_image *img)
{
    if (!img)
        return 0;
    char tail[128];
    size_t head = (sizeof magic - 1) + img->header_len +
                   header_tail(img, tail);
    size_t line = qmc__rgbe_scanline_bound(img->width);
    if (line > (SIZE_MAX - head) / img->height)
        return 0;
    return head + line * img->height;
}

static qmc_status encode(const qmc_image *img, sink *s, qmc_error_info *err,
                         const char *name)
{
    size_t w = img->width;
    unsigned char *row = qmc__malloc(&img->alloc,
                                     4 * w + qmc__rgbe_scanline_bound(w));
    if (!row)
        return qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, name, 0, 0,
                              "no memory for a scanline of %zu pixels", w);
    unsigned char *enc = row + 4 * w;
    char tail[128];
    size_t tail_len = header_tail(img, tail);
    put(s, magic, sizeof magic - 1);
    if (img->header_len)
        put(s, img->header, img->header_len);
    put(s, tail, tail_len);
    for (uint32_t y = 0; y < img->height && !s->failed; y++) {
        const float *px = img->data + 3 * (size_t)y * w;
        for (size_t x = 0; x < w; x++)
            qmc_rgbe_encode(px + 3 * x, row + 4 * x);
        put(s, enc, qmc__rgbe_encode_scanline(row, w, enc));
    }
    qmc__free(&img->alloc, row);
    return QMC_OK;
}

qmc_status qmc_image_write_hdr_memory(const qmc_image *img, void *buf,
                                      size_t capacity, size_t *size,
                                      qmc_error_info *err)
{
    const char *name = "<memory>";
    if (!img || !size || (!buf && capacity > 0))
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, name, 0, 0,
                              "NULL argument");
    sink s = {NULL, 0, (unsigned char *)buf, capacity, 0};
    qmc_status st = encode(img, &s, err, name);
    if (st != QMC_OK)
        return st;
    *size = s.len;
    if (s.len > capacity)
        return qmc__error_set(err, QMC_ERR_RANGE, name, 0, 0,
                              "the picture takes %zu bytes, the buffer "
                              "holds %zu",
                              s.len, capacity);
    qmc__image_error_clear(err);
    return QMC_OK;
}

qmc_status qmc_image_write_hdr(const qmc_image *img, const char *path,
                               qmc_error_info *err)
{
    if (!img || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    qmc__outfile o;
    qmc_status st = qmc__outfile_open(&o, &img->alloc, path, err);
    if (st != QMC_OK)
        return st;
    sink s = {o.fp, 0, NULL, 0, 0};
    st = encode(img, &s, err, path);
    if (st == QMC_OK && s.failed)
        st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                            "writing the file failed");
    st = qmc__outfile_close(&o, st, err);
    if (st == QMC_OK)
        qmc__image_error_clear(err);
    return st;
}
