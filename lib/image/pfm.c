/*
 * Portable float maps (.pfm): "PF" (RGB) or "Pf" (grey), width, height
 * and a scale whose sign gives the byte order (negative: little-endian),
 * then 32-bit IEEE floats, rows from the bottom up.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "image/image_internal.h"

static void put_f32_le(unsigned char *b, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    for (int i = 0; i < 4; i++)
        b[i] = (unsigned char)(u >> (8 * i));
}

qmc_status qmc_image_write_pfm(const qmc_image *img, const char *path,
                               qmc_error_info *err)
{
    if (!img || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    size_t w = img->width;
    unsigned char *row = qmc__malloc(&img->alloc, 12 * w);
    if (!row)
        return qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, path, 0, 0,
                              "no memory for a row of %zu pixels", w);
    qmc__outfile o;
    qmc_status st = qmc__outfile_open(&o, &img->alloc, path, err);
    if (st != QMC_OK) {
        qmc__free(&img->alloc, row);
        return st;
    }
    int ok = fprintf(o.fp, "PF\n%lu %lu\n-1.0\n", (unsigned long)img->width,
                     (unsigned long)img->height) > 0;
    for (uint32_t y = img->height; ok && y-- > 0;) {
        const float *px = img->data + 3 * (size_t)y * w;
        for (size_t i = 0; i < 3 * w; i++)
            put_f32_le(row + 4 * i, px[i]);
        ok = fwrite(row, 1, 12 * w, o.fp) == 12 * w;
    }
    qmc__free(&img->alloc, row);
    if (!ok)
        st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                            "writing the file failed");
    st = qmc__outfile_close(&o, st, err);
    if (st == QMC_OK)
        qmc__image_error_clear(err);
    return st;
}

/* One header number: blanks, then digits (and for the scale a sign, a
 * point and an exponent). *pos moves past it. */
static int header_word(const unsigned char *d, size_t n, size_t *pos, char *buf,
                       size_t cap)
{
    while (*pos < n && (d[*pos] == ' ' || d[*pos] == '\t' || d[*pos] == '\n' ||
                        d[*pos] == '\r'))
        (*pos)++;
    size_t k = 0;
    while (*pos < n && d[*pos] != ' ' && d[*pos] != '\t' && d[*pos] != '\n' &&
           d[*pos] != '\r') {
        if (k + 1 >= cap)
            return 0;
        buf[k++] = (char)d[(*pos)++];
    }
    buf[k] = 0;
    return k > 0;
}

static int parse_side(const char *s, uint32_t *out)
{
    unsigned long v = 0;
    if (!*s)
        return 0;
    for (; *s; s++) {
        if (*s < '0' || *s > '9' || v > 214748364ul)
            return 0;
        v = 10 * v + (unsigned long)(*s - '0');
    }
    if (v == 0 || v > QMC__IMAGE_SIDE_MAX)
        return 0;
    *out = (uint32_t)v;
    return 1;
}

qmc_status qmc_image_read_pfm_memory(qmc_image **out, const void *data,
                                     size_t size, const char *name,
                                     const qmc_image_options *opt,
                                     qmc_error_info *err)
{
    if (!name)
        name = "<memory>";
    if (!out || (!data && size))
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, name, 0, 0,
                              "NULL argument");
    *out = NULL;
    qmc_image_options o;
    qmc__alloc alloc;
    if (qmc__image_options(&o, &alloc, opt) != QMC_OK)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, name, 0, 0,
                              "invalid options");
    const unsigned char *d = data;
    if (size < 3 || d[0] != 'P' || (d[1] != 'F' && d[1] != 'f') ||
        (d[2] != '\n' && d[2] != ' ' && d[2] != '\r' && d[2] != '\t'))
        return qmc__error_set(err, QMC_ERR_PARSE, name, 1, 1,
                              "not a PFM file (no PF or Pf magic)");
    int channels = d[1] == 'F' ? 3 : 1;
    size_t pos = 2;
    char ws[32], hs[32], ss[64];
    uint32_t w = 0, h = 0;
    if (!header_word(d, size, &pos, ws, sizeof ws) || !parse_side(ws, &w) ||
        !header_word(d, size, &pos, hs, sizeof hs) || !parse_side(hs, &h))
        return qmc__error_set(err, QMC_ERR_PARSE, name, 0, 0,
                              "bad width or height in the header");
    int ok = 0;
    double scale = 0;
    if (header_word(d, size, &pos, ss, sizeof ss)) {
        char *end = NULL;
        scale = strtod(ss, &end);
        ok = end && !*end && isfinite(scale) && scale != 0;
    }
    /* exactly one whitespace byte ends the header */
    if (!ok || pos >= size)
        return qmc__error_set(err, QMC_ERR_PARSE, name, 0, 0,
                              "bad scale in the header (a non-zero number)");
    pos++;
    if ((uint64_t)w * h > o.max_pixels)
        return qmc__error_set(err, QMC_ERR_RANGE, name, 0, 0,
                              "%lu x %lu pixels is more than max_pixels",
                              (unsigned long)w, (unsigned long)h);
    uint64_t need = (uint64_t)w * h * (uint64_t)channels * 4;
    if (size - pos < need)
        return qmc__error_set(err, QMC_ERR_PARSE, name, 0, 0,
                              "the file ends after %zu of %llu pixel bytes",
                              size - pos, (unsigned long long)need);
    qmc_image *img;
    qmc_status st = qmc__image_new(&img, w, h, &alloc, o.max_pixels);
    if (st != QMC_OK)
        return qmc__error_set(err, st, name, 0, 0, "%s", qmc_status_string(st));
    int le = scale < 0;
    const unsigned char *p = d + pos;
    for (uint32_t y = h; y-- > 0;) {
        float *row = img->data + 3 * (size_t)y * w;
        for (size_t x = 0; x < w; x++)
            for (int c = 0; c < channels; c++) {
                uint32_t u = 0;
                for (int i = 0; i < 4; i++)
                    u |= (uint32_t)p[le ? i : 3 - i] << (8 * i);
                p += 4;
                float v;
                memcpy(&v, &u, sizeof v);
                if (channels == 3)
                    row[3 * x + (size_t)c] = v;
                else
                    row[3 * x] = row[3 * x + 1] = row[3 * x + 2] = v;
            }
    }
    *out = img;
    qmc__image_error_clear(err);
    return QMC_OK;
}

qmc_status qmc_image_read_pfm(qmc_image **out, const char *path,
                              const qmc_image_options *opt, qmc_error_info *err)
{
    if (!out || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    *out = NULL;
    qmc_image_options o;
    qmc__alloc alloc;
    if (qmc__image_options(&o, &alloc, opt) != QMC_OK)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "invalid options");
    FILE *f = fopen(path, "rb");
    if (!f)
        return qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                              "cannot open the file");
    size_t cap = 0, n = 0;
    unsigned char *b = NULL;
    qmc_status st = QMC_OK;
    for (;;) {
        if (n == cap) {
            size_t nc = cap ? 2 * cap : 65536;
            /* header + max_pixels RGB floats is the most a file can use */
            if (cap > 64 + 12 * o.max_pixels) {
                st = qmc__error_set(err, QMC_ERR_RANGE, path, 0, 0,
                                    "larger than max_pixels allows");
                break;
            }
            unsigned char *nb = qmc__malloc(&alloc, nc);
            if (!nb) {
                st = qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, path, 0, 0,
                                    "out of memory");
                break;
            }
            if (n)
                memcpy(nb, b, n);
            qmc__free(&alloc, b);
            b = nb;
            cap = nc;
        }
        size_t got = fread(b + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f))
                st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                                    "reading the file failed");
            break;
        }
    }
    fclose(f);
    if (st == QMC_OK)
        st = qmc_image_read_pfm_memory(out, b, n, path, opt, err);
    qmc__free(&alloc, b);
    return st;
}
