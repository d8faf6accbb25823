/*
 * Reading Radiance pictures, from memory or from a file (read whole, then
 * parsed from memory).
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "image/image_internal.h"

typedef struct reader {
    const unsigned char *p;
    size_t n, pos;
    const char *name;
    qmc_error_info *err;
} reader;

/* One header line: bytes [start, start + len) without '\n' and without
 * the '\r's before it (CRLF files; a line of only '\r's is empty); next is
 * the offset after the '\n'. */
typedef struct line {
    size_t start, len, next;
} line;

static qmc_status header_error(reader *R, qmc_status st, unsigned long ln,
                               size_t col, const char *msg)
{
    return qmc__error_set(R->err, st, R->name, ln, (unsigned long)col, "%s",
                          msg);
}

/* The line at R->pos; 0 when the data ends before its '\n'. */
static int next_line(const reader *R, line *L)
{
    const unsigned char *nl = memchr(R->p + R->pos, '\n', R->n - R->pos);
    if (!nl)
        return 0;
    L->start = R->pos;
    L->len = (size_t)(nl - R->p) - R->pos;
    L->next = L->start + L->len + 1;
    while (L->len && R->p[L->start + L->len - 1] == '\r')
        L->len--;
    return 1;
}

static int line_is(const reader *R, const line *L, const char *s)
{
    size_t k = strlen(s);
    return L->len == k && memcmp(R->p + L->start, s, k) == 0;
}

static int line_starts(const reader *R, const line *L, const char *s)
{
    size_t k = strlen(s);
    return L->len >= k && memcmp(R->p + L->start, s, k) == 0;
}

static int is_blank(unsigned char c) { return c == ' ' || c == '\t'; }

/* The value of "KEY=value" without surrounding blanks, into buf. */
static int line_value(const reader *R, const line *L, size_t key_len,
                      char *buf, size_t size)
{
    size_t a = L->start + key_len, b = L->start + L->len;
    while (a < b && is_blank(R->p[a]))
        a++;
    while (b > a && is_blank(R->p[b - 1]))
        b--;
    if (b - a >= size)
        return 0;
    memcpy(buf, R->p + a, b - a);
    buf[b - a] = '\0';
    return 1;
}

typedef struct header {
    double exposure;     /* product of EXPOSURE lines                   */
    size_t kept_first;   /* offset of the first line after the magic    */
    size_t kept_end;     /* offset of the empty line                     */
    size_t kept_len;     /* bytes of kept lines, '\n'-terminated        */
    unsigned long lines; /* header lines including the empty one        */
} header;

static int kept_line(const reader *R, const line *L)
{
    return !line_starts(R, L, "FORMAT=") && !line_starts(R, L, "EXPOSURE=");
}

static qmc_status parse_header(reader *R, header *H)
{
    line L;
    H->exposure = 1.0;
    H->kept_len = 0;
    unsigned long ln = 1;
    if (!next_line(R, &L))
        return header_error(R, QMC_ERR_PARSE, 1, 1,
                            R->n ? "not a Radiance picture: no complete "
                                   "first line"
                                 : "empty input");
    if (!line_is(R, &L, "#?RADIANCE") && !line_is(R, &L, "#?RGBE"))
        return header_error(R, QMC_ERR_PARSE, 1, 1,
                            "not a Radiance picture: the first line is "
                            "not #?RADIANCE or #?RGBE");
    R->pos = L.next;
    H->kept_first = R->pos;
    for (;;) {
        ln++;
        if (!next_line(R, &L))
            return header_error(R, QMC_ERR_PARSE, ln, R->n - R->pos + 1,
                                "truncated header: no empty line ends it");
        const unsigned char *nul = memchr(R->p + L.start, '\0', L.len);
        if (nul)
            return header_error(R, QMC_ERR_PARSE, ln,
                                (size_t)(nul - (R->p + L.start)) + 1,
                                "NUL byte in the header");
        if (L.len == 0)
            break;
        char v[64] = "";
        if (line_starts(R, &L, "FORMAT=")) {
            if (!line_value(R, &L, 7, v, sizeof v) ||
                strcmp(v, "32-bit_rle_rgbe") != 0) {
                if (strcmp(v, "32-bit_rle_xyze") == 0)
                    return header_error(R, QMC_ERR_UNSUPPORTED, ln, 8,
                                        "FORMAT=32-bit_rle_xyze (CIE XYZ "
                                        "pixels) is not supported, only "
                                        "32-bit_rle_rgbe");
                return header_error(R, QMC_ERR_UNSUPPORTED, ln, 8,
                                    "unknown pixel FORMAT, only "
                                    "32-bit_rle_rgbe is supported");
            }
        } else if (line_starts(R, &L, "EXPOSURE=")) {
            char *end = NULL;
            double e = 0.0;
            if (line_value(R, &L, 9, v, sizeof v) && v[0])
                e = strtod(v, &end);
            if (!end || *end != '\0' || !isfinite(e) || !(e > 0.0))
                return header_error(R, QMC_ERR_PARSE, ln, 10,
                                    "EXPOSURE is not a finite number "
                                    "above 0");
            H->exposure *= e;
            if (!isfinite(H->exposure) || !(H->exposure > 0.0))
                return header_error(R, QMC_ERR_PARSE, ln, 10,
                                    "the product of the EXPOSURE values "
                                    "is out of range");
        } else {
            H->kept_len += L.len + 1;
            if (H->kept_len > QMC__IMAGE_HEADER_MAX)
                return header_error(R, QMC_ERR_PARSE, ln, 1,
                                    "header lines over 65536 bytes");
        }
        R->pos = L.next;
    }
    H->kept_end = L.start;
    H->lines = ln;
    R->pos = L.next;
    return QMC_OK;
}

/* Resolution string: [+-][XY] N [+-][XY] M. */
typedef struct resolution {
    char major_sign, major_axis, minor_sign;
    uint32_t major_n, minor_n; /* scanlines, pixels per scanline */
    uint32_t width, height;
} resolution;

static int parse_count(const unsigned char *s, size_t n, size_t *i,
                       uint32_t *out)
{
    uint64_t v = 0;
    size_t start = *i;
    while (*i < n && s[*i] >= '0' && s[*i] <= '9') {
        v = v * 10 + (uint64_t)(s[*i] - '0');
        if (v > QMC__IMAGE_SIDE_MAX)
            return 0;
        (*i)++;
    }
    if (*i == start || v == 0)
        return 0;
    *out = (uint32_t)v;
    return 1;
}

static qmc_status parse_resolution(reader *R, unsigned long ln,
                                   resolution *res)
{
    line L;
    if (!next_line(R, &L))
        return header_error(R, QMC_ERR_PARSE, ln, 1,
                            "truncated: no complete resolution string "
                            "after the header");
    const unsigned char *s = R->p + L.start;
    size_t n = L.len, i = 0;
    char sign[2], axis[2];
    uint32_t num[2];
    for (int k = 0; k < 2; k++) {
        while (i < n && is_blank(s[i]))
            i++;
        if (i + 1 >= n || (s[i] != '+' && s[i] != '-') ||
            (s[i + 1] != 'X' && s[i + 1] != 'Y'))
            return header_error(R, QMC_ERR_PARSE, ln, i + 1,
                                "bad resolution string: expected +X, -X, "
                                "+Y or -Y");
        sign[k] = (char)s[i];
        axis[k] = (char)s[i + 1];
        i += 2;
        if (i >= n || !is_blank(s[i]))
            return header_error(R, QMC_ERR_PARSE, ln, i + 1,
                                "bad resolution string: expected a blank "
                                "after the axis");
        while (i < n && is_blank(s[i]))
            i++;
        size_t at = i;
        if (!parse_count(s, n, &i, &num[k]))
            return header_error(R, QMC_ERR_PARSE, ln, at + 1,
                                "bad resolution string: expected a size "
                                "from 1 to 2147483647");
    }
    while (i < n && is_blank(s[i]))
        i++;
    if (i != n)
        return header_error(R, QMC_ERR_PARSE, ln, i + 1,
                            "bad resolution string: unexpected text after "
                            "the sizes");
    if (axis[0] == axis[1])
        return header_error(R, QMC_ERR_PARSE, ln, 1,
                            "bad resolution string: the same axis twice");
    res->major_sign = sign[0];
    res->major_axis = axis[0];
    res->minor_sign = sign[1];
    res->major_n = num[0];
    res->minor_n = num[1];
    res->width = axis[0] == 'X' ? num[0] : num[1];
    res->height = axis[0] == 'Y' ? num[0] : num[1];
    R->pos = L.next;
    return QMC_OK;
}

static qmc_status data_error(reader *R, uint32_t scan, uint32_t count,
                             const char *what)
{
    return qmc__error_set(R->err, QMC_ERR_PARSE, R->name, 0, 0,
                          "scanline %lu of %lu, byte offset %zu: %s",
                          (unsigned long)scan + 1, (unsigned long)count,
                          R->pos, what);
}

/* Old-style (flat) scanline of len pixels whose first 4 bytes are in
 * first; (1,1,1,n) repeats the previous pixel n << shift times, shift
 * growing by 8 for each repeat record in a row (Radiance's convention). */
static qmc_status read_flat(reader *R, unsigned char *sl, size_t len,
                            const unsigned char first[4], uint32_t scan,
                            uint32_t count)
{
    size_t j = 0;
    unsigned shift = 0;
    int have_first = 1;
    while (j < len) {
        const unsigned char *px;
        if (have_first) {
            px = first;
            have_first = 0;
        } else {
            if (R->n - R->pos < 4)
                return data_error(R, scan, count, "truncated pixel data");
            px = R->p + R->pos;
            R->pos += 4;
        }
        if (px[0] == 1 && px[1] == 1 && px[2] == 1) {
            if (j == 0)
                return data_error(R, scan, count,
                                  "repeat record with no pixel before it");
            uint64_t rep = px[3];
            if (rep) {
                if (shift >= 32 || (rep << shift) > len - j)
                    return data_error(R, scan, count,
                                      "repeat record runs past the "
                                      "scanline");
                rep <<= shift;
                for (uint64_t k = 0; k < rep; k++, j++)
                    memcpy(sl + 4 * j, sl + 4 * (j - 1), 4);
            }
            if (shift < 32) /* beyond, any count overruns: saturate */
                shift += 8;
        } else {
            memcpy(sl + 4 * j, px, 4);
            j++;
            shift = 0;
        }
    }
    return QMC_OK;
}

static qmc_status read_rle(reader *R, unsigned char *sl, size_t len,
                           uint32_t scan, uint32_t count)
{
    for (int c = 0; c < 4; c++) {
        size_t j = 0;
        while (j < len) {
            if (R->pos >= R->n)
                return data_error(R, scan, count, "truncated run-length data");
            unsigned code = R->p[R->pos++];
            if (code > 128) {
                code -= 128;
                if (R->pos >= R->n)
                    return data_error(R, scan, count,
                                      "truncated run-length data");
                if (code > len - j)
                    return data_error(R, scan, count,
                                      "run past the end of the scanline");
                unsigned char v = R->p[R->pos++];
                for (unsigned k = 0; k < code; k++, j++)
                    sl[4 * j + (size_t)c] = v;
            } else {
                if (code > len - j)
                    return data_error(R, scan, count,
                                      "literal past the end of the "
                                      "scanline");
                if (code > R->n - R->pos)
                    return data_error(R, scan, count,
                                      "truncated run-length data");
                for (unsigned k = 0; k < code; k++, j++)
                    sl[4 * j + (size_t)c] = R->p[R->pos++];
            }
        }
    }
    return QMC_OK;
}

static qmc_status read_scanline(reader *R, unsigned char *sl, size_t len,
                                uint32_t scan, uint32_t count)
{
    if (R->n - R->pos < 4)
        return data_error(R, scan, count, "truncated pixel data");
    const unsigned char *b = R->p + R->pos;
    unsigned char first[4];
    memcpy(first, b, 4);
    R->pos += 4;
    if (qmc__rgbe_rle_width(len) && b[0] == 2 && b[1] == 2 &&
        !(b[2] & 0x80)) {
        size_t n = (size_t)b[2] << 8 | b[3];
        if (n != len) {
            R->pos -= 2;
            return data_error(R, scan, count,
                              "the scanline length in the run-length "
                              "marker is not the picture's");
        }
        return read_rle(R, sl, len, scan, count);
    }
    return read_flat(R, sl, len, first, scan, count);
}

static qmc_status decode_pixels(reader *R, const resolution *res,
                                double exposure, qmc_image *img)
{
    size_t len = res->minor_n;
    unsigned char *sl = qmc__malloc(&img->alloc, 4 * len);
    if (!sl)
        return qmc__error_set(R->err, QMC_ERR_OUT_OF_MEMORY, R->name, 0, 0,
                              "no memory for a scanline of %zu pixels", len);
    size_t W = img->width;
    /* Radiance's +Y points up; the image keeps the top row first. */
    int rows = res->major_axis == 'Y';
    int major_fwd = rows ? res->major_sign == '-' : res->major_sign == '+';
    int minor_fwd = rows ? res->minor_sign == '+' : res->minor_sign == '-';
    qmc_status st = QMC_OK;
    for (uint32_t j = 0; j < res->major_n && st == QMC_OK; j++) {
        st = read_scanline(R, sl, len, j, res->major_n);
        if (st != QMC_OK)
            break;
        size_t a = major_fwd ? j : res->major_n - 1 - j;
        for (size_t k = 0; k < len; k++) {
            size_t b = minor_fwd ? k : len - 1 - k;
            size_t x = rows ? b : a, y = rows ? a : b;
            float *px = img->data + 3 * (y * W + x);
            qmc_rgbe_decode(sl + 4 * k, px);
            if (exposure != 1.0)
                for (int c = 0; c < 3; c++) {
                    double v = px[c] / exposure; /* keep it finite */
                    px[c] = v < FLT_MAX ? (float)v : FLT_MAX;
                }
        }
    }
    qmc__free(&img->alloc, sl);
    return st;
}

static qmc_status read_memory(qmc_image **out, const unsigned char *data,
                              size_t size, const char *name,
                              const qmc_image_options *o,
                              const qmc__alloc *alloc, qmc_error_info *err)
{
    reader R = {data, size, 0, name, err};
    header H = {1.0, 0, 0, 0, 0};
    resolution res = {0, 0, 0, 0, 0, 0, 0};
    qmc_status st = parse_header(&R, &H);
    if (st != QMC_OK)
        return st;
    st = parse_resolution(&R, H.lines + 1, &res);
    if (st != QMC_OK)
        return st;
    if ((uint64_t)res.width * res.height > o->max_pixels)
        return qmc__error_set(err, QMC_ERR_RANGE, name, H.lines + 1, 1,
                              "%lu x %lu pixels are more than the %llu "
                              "allowed (max_pixels)",
                              (unsigned long)res.width,
                              (unsigned long)res.height,
                              (unsigned long long)o->max_pixels);
    /* every scanline takes 4 bytes at least */
    if ((R.n - R.pos) / 4 < res.major_n)
        return qmc__error_set(err, QMC_ERR_PARSE, name, 0, 0,
                              "byte offset %zu: truncated: %lu scanlines "
                              "cannot fit in the %zu bytes left",
                              R.pos, (unsigned long)res.major_n,
                              R.n - R.pos);
    qmc_image *img;
    st = qmc__image_new(&img, res.width, res.height, alloc, o->max_pixels);
    if (st != QMC_OK)
        return qmc__error_set(err, st, name, 0, 0,
                              "no memory for %lu x %lu pixels",
                              (unsigned long)res.width,
                              (unsigned long)res.height);
    if (H.kept_len) {
        img->header = qmc__malloc(alloc, H.kept_len + 1);
        if (!img->header) {
            qmc_image_destroy(img);
            return qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, name, 0, 0,
                                  "no memory for the header lines");
        }
        reader K = R;
        K.pos = H.kept_first;
        line L;
        size_t o2 = 0;
        while (K.pos < H.kept_end && next_line(&K, &L)) {
            if (kept_line(&K, &L)) {
                memcpy(img->header + o2, K.p + L.start, L.len);
                o2 += L.len;
                img->header[o2++] = '\n';
            }
            K.pos = L.next;
        }
        img->header[o2] = '\0';
        img->header_len = o2;
    }
    double divide = 1.0;
    if (o->apply_exposure)
        divide = H.exposure;
    else
        img->exposure = H.exposure;
    st = decode_pixels(&R, &res, divide, img);
    if (st != QMC_OK) {
        qmc_image_destroy(img);
        return st;
    }
    qmc__image_error_clear(err);
    *out = img;
    return QMC_OK;
}

qmc_status qmc_image_read_hdr_memory(qmc_image **out, const void *data,
                                     size_t size, const char *name,
                                     const qmc_image_options *opt,
                                     qmc_error_info *err)
{
    if (!name)
        name = "<memory>";
    if (out)
        *out = NULL;
    if (!out || (!data && size > 0))
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, name, 0, 0,
                              "NULL argument");
    qmc_image_options o;
    qmc__alloc alloc;
    if (qmc__image_options(&o, &alloc, opt) != QMC_OK)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, name, 0, 0,
                              "bad options");
    static const unsigned char none[1] = {0};
    return read_memory(out, data ? (const unsigned char *)data : none, size,
                       name, &o, &alloc, err);
}

qmc_status qmc_image_read_hdr(qmc_image **out, const char *path,
                              const qmc_image_options *opt,
                              qmc_error_info *err)
{
    if (out)
        *out = NULL;
    if (!out || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    qmc_image_options o;
    qmc__alloc alloc;
    if (qmc__image_options(&o, &alloc, opt) != QMC_OK)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "bad options");
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                              "cannot open the file for reading");
    size_t cap = 65536, len = 0;
    unsigned char *buf = qmc__malloc(&alloc, cap);
    qmc_status st = buf ? QMC_OK : QMC_ERR_OUT_OF_MEMORY;
    while (st == QMC_OK) {
        len += fread(buf + len, 1, cap - len, fp);
        if (len < cap)
            break;
        if (buf[0] != '#' || buf[1] != '?')
            break; /* not a picture: no need to read it all */
        unsigned char *bigger =
            cap <= SIZE_MAX / 2 ? qmc__malloc(&alloc, cap * 2) : NULL;
        if (!bigger) {
            st = QMC_ERR_OUT_OF_MEMORY;
            break;
        }
        memcpy(bigger, buf, len);
        qmc__free(&alloc, buf);
        buf = bigger;
        cap *= 2;
    }
    int failed = ferror(fp);
    fclose(fp);
    if (st == QMC_OK && failed)
        st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                            "reading the file failed");
    else if (st == QMC_ERR_OUT_OF_MEMORY)
        qmc__error_set(err, st, path, 0, 0, "no memory to read the file");
    if (st == QMC_OK)
        st = read_memory(out, buf, len, path, &o, &alloc, err);
    qmc__free(&alloc, buf);
    return st;
}
