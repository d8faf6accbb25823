/*
 * The image handle: options, creation, accessors, exposure, header lines.
 *
 * SPDX-License-Identifier: MIT
 */
#include <math.h>

#include "image/image_internal.h"

void qmc_image_options_default(qmc_image_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->allocator = NULL;
    opt->apply_exposure = 1;
    opt->max_pixels = 1ull << 27;
}

qmc_status qmc__image_options(qmc_image_options *o, qmc__alloc *alloc,
                              const qmc_image_options *opt)
{
    qmc_image_options_default(o);
    if (qmc__options_copy(o, sizeof *o, opt) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    if (o->max_pixels == 0 || o->max_pixels > QMC__IMAGE_MAX_PIXELS_LIMIT)
        return QMC_ERR_INVALID_ARG;
    if (qmc__alloc_init(alloc, o->allocator) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    return QMC_OK;
}

qmc_status qmc__image_new(qmc_image **out, uint32_t width, uint32_t height,
                          const qmc__alloc *alloc, uint64_t max_pixels)
{
    *out = NULL;
    if (width == 0 || height == 0)
        return QMC_ERR_INVALID_ARG;
    if (width > QMC__IMAGE_SIDE_MAX || height > QMC__IMAGE_SIDE_MAX ||
        (uint64_t)width * height > max_pixels)
        return QMC_ERR_RANGE;
    uint64_t n = (uint64_t)width * height * 3;
    if (n > SIZE_MAX / sizeof(float))
        return QMC_ERR_RANGE;
    qmc_image *img = qmc__calloc(alloc, 1, sizeof *img);
    if (!img)
        return QMC_ERR_OUT_OF_MEMORY;
    img->alloc = *alloc;
    img->data = qmc__calloc(alloc, (size_t)n, sizeof(float));
    if (!img->data) {
        qmc__free(alloc, img);
        return QMC_ERR_OUT_OF_MEMORY;
    }
    img->width = width;
    img->height = height;
    img->exposure = 1.0;
    *out = img;
    return QMC_OK;
}

qmc_status qmc_image_create(qmc_image **out, uint32_t width, uint32_t height,
                            const qmc_image_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    qmc_image_options o;
    qmc__alloc alloc;
    qmc_status st = qmc__image_options(&o, &alloc, opt);
    if (st != QMC_OK)
        return st;
    return qmc__image_new(out, width, height, &alloc, o.max_pixels);
}

void qmc_image_destroy(qmc_image *img)
{
    if (!img)
        return;
    qmc__alloc a = img->alloc;
    qmc__free(&a, img->header);
    qmc__free(&a, img->data);
    qmc__free(&a, img);
}

uint32_t qmc_image_width(const qmc_image *img) { return img ? img->width : 0; }

uint32_t qmc_image_height(const qmc_image *img)
{
    return img ? img->height : 0;
}

float *qmc_image_data(qmc_image *img) { return img ? img->data : NULL; }

const float *qmc_image_data_const(const qmc_image *img)
{
    return img ? img->data : NULL;
}

qmc_status qmc_image_get_pixel(const qmc_image *img, uint32_t x, uint32_t y,
                               float rgb[3])
{
    if (!img || !rgb)
        return QMC_ERR_INVALID_ARG;
    if (x >= img->width || y >= img->height)
        return QMC_ERR_RANGE;
    memcpy(rgb, img->data + 3 * ((size_t)y * img->width + x),
           3 * sizeof(float));
    return QMC_OK;
}

qmc_status qmc_image_set_pixel(qmc_image *img, uint32_t x, uint32_t y,
                               const float rgb[3])
{
    if (!img || !rgb)
        return QMC_ERR_INVALID_ARG;
    if (x >= img->width || y >= img->height)
        return QMC_ERR_RANGE;
    memcpy(img->data + 3 * ((size_t)y * img->width + x), rgb,
           3 * sizeof(float));
    return QMC_OK;
}

double qmc_image_exposure(const qmc_image *img)
{
    return img ? img->exposure : 1.0;
}

qmc_status qmc_image_set_exposure(qmc_image *img, double exposure)
{
    if (!img || !isfinite(exposure) || !(exposure > 0.0))
        return QMC_ERR_INVALID_ARG;
    img->exposure = exposure;
    return QMC_OK;
}

const char *qmc_image_header(const qmc_image *img)
{
    if (!img)
        return NULL;
    return img->header ? img->header : "";
}

static int starts_with(const char *s, size_t n, const char *prefix)
{
    size_t k = strlen(prefix);
    return n >= k && memcmp(s, prefix, k) == 0;
}

int qmc__image_header_bad(const char *text, size_t len)
{
    size_t i = 0;
    while (i < len) {
        const char *nl = memchr(text + i, '\n', len - i);
        size_t n = nl ? (size_t)(nl - (text + i)) : len - i;
        if (n == 0 || text[i + n - 1] == '\r')
            return 1; /* empty lines end the header; the reader drops CRs */
        if (starts_with(text + i, n, "FORMAT=") ||
            starts_with(text + i, n, "EXPOSURE="))
            return 1;
        i += n + 1;
    }
    return 0;
}

qmc_status qmc_image_set_header(qmc_image *img, const char *text)
{
    if (!img)
        return QMC_ERR_INVALID_ARG;
    size_t len = text ? strlen(text) : 0;
    if (len == 0) {
        qmc__free(&img->alloc, img->header);
        img->header = NULL;
        img->header_len = 0;
        return QMC_OK;
    }
    if (qmc__image_header_bad(text, len))
        return QMC_ERR_INVALID_ARG;
    int add_nl = text[len - 1] != '\n';
    if (len + (size_t)add_nl > QMC__IMAGE_HEADER_MAX)
        return QMC_ERR_RANGE;
    char *h = qmc__malloc(&img->alloc, len + (size_t)add_nl + 1);
    if (!h)
        return QMC_ERR_OUT_OF_MEMORY;
    memcpy(h, text, len);
    if (add_nl)
        h[len++] = '\n';
    h[len] = '\0';
    qmc__free(&img->alloc, img->header);
    img->header = h;
    img->header_len = len;
    return QMC_OK;
}
