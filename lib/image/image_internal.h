/*
 * Private declarations of the image module.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_IMAGE_INTERNAL_H
#define QMCGI_IMAGE_INTERNAL_H

#include <stdio.h>
#include <string.h>

#include "common/internal.h"
#include "qmcgi/image.h"

#define QMC__IMAGE_HEADER_MAX 65536u      /* bytes of kept header lines */
#define QMC__IMAGE_MAX_PIXELS_LIMIT (1ull << 31)
#define QMC__IMAGE_SIDE_MAX 2147483647u   /* Radiance's resolution is an int */

struct qmc_image {
    qmc__alloc alloc;
    uint32_t width, height;
    float *data;     /* width * height * 3 */
    double exposure;
    char *header;    /* NULL or NUL-terminated lines, each ending in '\n' */
    size_t header_len;
};

/* Check the options and fill *o (defaults for NULL) and *alloc. */
qmc_status qmc__image_options(qmc_image_options *o, qmc__alloc *alloc,
                              const qmc_image_options *opt);

/* Create an image with an allocator already checked. */
qmc_status qmc__image_new(qmc_image **out, uint32_t width, uint32_t height,
                          const qmc__alloc *alloc, uint64_t max_pixels);

/* Check header text (see qmc_image_set_header); 0 if acceptable. */
int qmc__image_header_bad(const char *text, size_t len);

/* A successful call leaves *err (when not NULL) zeroed with QMC_OK. */
static inline void qmc__image_error_clear(qmc_error_info *err)
{
    if (err) {
        memset(err, 0, sizeof *err);
        err->status = QMC_OK;
    }
}

/* Largest bytes one encoded scanline of n pixels can take. */
static inline size_t qmc__rgbe_scanline_bound(size_t n)
{
    return 4 + 4 * (n + (n + 127) / 128);
}

/* Whether a scanline of n pixels is written in the adaptive RLE. */
static inline int qmc__rgbe_rle_width(size_t n)
{
    return n >= 8 && n <= 32767;
}

/* Encode one scanline of n RGBE pixels (4n bytes) into out, which holds
 * qmc__rgbe_scanline_bound(n) bytes; returns the bytes written. */
size_t qmc__rgbe_encode_scanline(const unsigned char *rgbe, size_t n,
                                 unsigned char *out);

/* A picture being written (outfile.c): to a new file beside the
 * destination, renamed over it by a successful close. */
typedef struct qmc__outfile {
    FILE *fp;         /* write here                          */
    const char *path; /* as the caller gave it (messages)    */
    char *dest, *tmp; /* the file replaced, the one written  */
    qmc__alloc alloc;
} qmc__outfile;

/* Create the temporary file. Errors (in *err too): QMC_ERR_IO,
 * QMC_ERR_OUT_OF_MEMORY. */
qmc_status qmc__outfile_open(qmc__outfile *o, const qmc__alloc *a,
                             const char *path, qmc_error_info *err);
/* Close; with st == QMC_OK put the file in place, else (or when closing
 * or renaming fails) remove it. Returns the final status. */
qmc_status qmc__outfile_close(qmc__outfile *o, qmc_status st,
                              qmc_error_info *err);

#endif /* QMCGI_IMAGE_INTERNAL_H */
