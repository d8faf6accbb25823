/*
 * libqmcgi: images. Radiance RGBE pictures (.hdr), PFM and OpenEXR
 * output, and tone mapping.
 *
 * A qmc_image holds width x height pixels of linear RGB radiance in float,
 * row-major, top row first, three floats per pixel (the layout a renderer
 * writes and PNG reads). It reads and writes Radiance's picture format
 * (Ward's "real pixels": an 8-bit mantissa per channel and one shared
 * 8-bit exponent, with run-length encoded scanlines), and maps radiance to
 * 8-bit sRGB for display.
 *
 *     qmc_image *img;
 *     if (qmc_image_create(&img, 640, 480, NULL) != QMC_OK) ...;
 *     float *rgb = qmc_image_data(img);      // 640*480*3 floats
 *     ... fill rgb ...
 *     qmc_error_info err;
 *     if (qmc_image_write_hdr(img, "out.hdr", &err) != QMC_OK) ...;
 *     qmc_image_destroy(img);
 *
 * Precision of the format: a channel c of a pixel whose largest channel is
 * M comes back within 2^-8 * M of c (the derivation is in docs/image.md
 * and next to qmc_rgbe_encode). Values below 1e-32 (in the largest
 * channel) become 0; see qmc_rgbe_encode for NaN, Inf and negatives.
 *
 * Thread-safety: functions taking a const qmc_image * may run on one image
 * from many threads at once; functions that change an image need it to
 * themselves. Distinct images are independent. No global state.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_IMAGE_H
#define QMCGI_IMAGE_H

#include "qmcgi/common.h"

#ifdef __cplusplus
extern "C" {
#endif

/* An image (opaque). */
typedef struct qmc_image qmc_image;

/* Options of qmc_image_create and of the readers. Fill with
 * qmc_image_options_default() first. */
typedef struct qmc_image_options {
    size_t struct_size;             /* sizeof(qmc_image_options)           */
    const qmc_allocator *allocator; /* NULL: malloc/free                   */
    /* Readers: with 1 (the default) the pixels are divided by the product
     * of the file's EXPOSURE values, so they are the radiance that was
     * written before any exposure was applied, and the image's exposure
     * is 1 (a value the division would push past FLT_MAX is FLT_MAX).
     * With 0 the pixels are the file's values as they are and
     * qmc_image_exposure() reports the product. */
    int apply_exposure;
    /* Largest width * height accepted (create and read); larger gives
     * QMC_ERR_RANGE. Default 2^27 (a 16384 x 8192 panorama, 1.5 GiB of
     * floats), at most 2^31. A guard against files that claim huge sizes
     * (old-style repeat records can describe 2^27 pixels in 20 bytes). */
    uint64_t max_pixels;
} qmc_image_options;

/* Fill *opt with the defaults. NULL is a no-op. Thread-safe. */
QMC_API void qmc_image_options_default(qmc_image_options *opt);

/* Create a width x height image, all pixels 0, exposure 1, no header
 * lines. opt may be NULL (defaults). On success *out owns the image; free
 * it with qmc_image_destroy. On failure *out is NULL.
 * Errors: QMC_ERR_INVALID_ARG (out NULL, width or height 0, bad options),
 * QMC_ERR_RANGE (width * height above opt->max_pixels, or a side above
 * 2^31 - 1), QMC_ERR_OUT_OF_MEMORY. Thread-safe. */
QMC_API qmc_status qmc_image_create(qmc_image **out, uint32_t width,
                                    uint32_t height,
                                    const qmc_image_options *opt);

/* Free an image. NULL is a no-op. */
QMC_API void qmc_image_destroy(qmc_image *img);

/* Width and height in pixels (0 for NULL). Thread-safe. */
QMC_API uint32_t qmc_image_width(const qmc_image *img);
QMC_API uint32_t qmc_image_height(const qmc_image *img);

/* The pixels: width * height * 3 floats, pixel (x, y) (y = 0 the top row)
 * at index 3 * (y * width + x), channels R, G, B. Owned by the image, valid
 * until qmc_image_destroy. NULL for NULL. Writing through the pointer is
 * not thread-safe with readers of the same image. */
QMC_API float *qmc_image_data(qmc_image *img);
QMC_API const float *qmc_image_data_const(const qmc_image *img);

/* One pixel, checked. Errors: QMC_ERR_INVALID_ARG (NULL), QMC_ERR_RANGE
 * (x >= width or y >= height; rgb untouched). get is thread-safe. */
QMC_API qmc_status qmc_image_get_pixel(const qmc_image *img, uint32_t x,
                                       uint32_t y, float rgb[3]);
QMC_API qmc_status qmc_image_set_pixel(qmc_image *img, uint32_t x,
                                       uint32_t y, const float rgb[3]);

/* The exposure of the pixel values, as Radiance's EXPOSURE: the values are
 * radiance multiplied by it. 1 for a new image, and for an image read with
 * apply_exposure; the product of the file's EXPOSURE lines otherwise. The
 * writer writes an EXPOSURE line when it is not 1. (1.0 for NULL.) */
QMC_API double qmc_image_exposure(const qmc_image *img);
/* Errors: QMC_ERR_INVALID_ARG (NULL, exposure not finite or <= 0). */
QMC_API qmc_status qmc_image_set_exposure(qmc_image *img, double exposure);

/* Header lines kept with the image: written after the "#?RADIANCE" line,
 * filled by the readers with the file's lines other than the magic line,
 * FORMAT and EXPOSURE (VIEW=, SOFTWARE=, PRIMARIES=, a program's command
 * line...). Each line ends with '\n'. qmc_image_header returns "" when
 * there are none (NULL for NULL); the text is owned by the image.
 * qmc_image_set_header copies `text` (NULL or "" clears); a missing final
 * '\n' is added. Errors: QMC_ERR_INVALID_ARG (img NULL, an empty line, a
 * line ending in '\r' (the reader drops those), a FORMAT= or EXPOSURE=
 * line: those the writer makes itself), QMC_ERR_RANGE
 * (over 65536 bytes), QMC_ERR_OUT_OF_MEMORY (the old text is kept). */
QMC_API const char *qmc_image_header(const qmc_image *img);
QMC_API qmc_status qmc_image_set_header(qmc_image *img, const char *text);

/* ------------------------------------------------------------------------
 * Radiance RGBE pictures.
 *
 * Written: "#?RADIANCE", the header lines, "FORMAT=32-bit_rle_rgbe", an
 * "EXPOSURE=" line when the exposure is not 1, an empty line, then the
 * resolution string "-Y H +X W" and H scanlines from the top, each in the
 * adaptive run-length encoding (widths 8 .. 32767) or flat 4 bytes a pixel
 * (other widths), as Radiance writes them.
 *
 * Read: the magic "#?RADIANCE" or "#?RGBE"; any header lines (CRLF
 * tolerated); FORMAT missing or 32-bit_rle_rgbe (32-bit_rle_xyze is
 * QMC_ERR_UNSUPPORTED); EXPOSURE lines (finite, > 0; see apply_exposure);
 * all eight orientations of the resolution string (+-Y H +-X W and
 * +-X W +-Y H), stored top row first; each scanline either new-style RLE
 * or flat with old-style repeat records (1,1,1,n), decided per scanline.
 *
 * Errors fill *err (when not NULL): header errors with the 1-based line and
 * column; pixel data errors with line = column = 0 and a message naming
 * the scanline and the byte offset in the file. A truncated or corrupt
 * file is QMC_ERR_PARSE, never a crash; on any failure *out is NULL and
 * nothing leaks.
 * ---------------------------------------------------------------------- */

/* Write img to `path`. The picture goes to a new file beside `path`
 * that replaces it only when it is complete: on failure whatever was at
 * `path` (a file, or a symlink and its target) is left as it was. A
 * symlink is followed: its target is replaced and the link stays. An
 * existing file keeps its permissions. Errors (also in *err):
 * QMC_ERR_INVALID_ARG (NULL), QMC_ERR_IO (the new file cannot be made
 * in that folder, a write or the final rename failed),
 * QMC_ERR_OUT_OF_MEMORY. Thread-safe (const on img). The writers of PFM
 * and OpenEXR below do the same. */
QMC_API qmc_status qmc_image_write_hdr(const qmc_image *img,
                                       const char *path,
                                       qmc_error_info *err);

/* Encode img into buf[0..capacity-1], like snprintf: *size receives the
 * full encoded size even when it does not fit, and then the call returns
 * QMC_ERR_RANGE (buf's content is unspecified). buf may be NULL when
 * capacity is 0 (a size query). qmc_image_hdr_bound gives a capacity that
 * is always enough. Errors (also in *err): QMC_ERR_INVALID_ARG (img or size
 * NULL, buf NULL with capacity > 0), QMC_ERR_RANGE, QMC_ERR_OUT_OF_MEMORY.
 * Thread-safe (const on img). */
QMC_API qmc_status qmc_image_write_hdr_memory(const qmc_image *img,
                                              void *buf, size_t capacity,
                                              size_t *size,
                                              qmc_error_info *err);

/* An upper bound of the encoded size of img (header included); 0 for NULL
 * or when it does not fit a size_t. Thread-safe. */
QMC_API size_t qmc_image_hdr_bound(const qmc_image *img);

/* Read the picture at `path` into a new image (*out). opt may be NULL.
 * Errors (also in *err): QMC_ERR_INVALID_ARG (NULL out or path, bad
 * options), QMC_ERR_IO (cannot open or read), QMC_ERR_PARSE (not a
 * Radiance picture, malformed header or resolution, truncated or corrupt
 * pixels), QMC_ERR_UNSUPPORTED (another pixel FORMAT), QMC_ERR_RANGE (more
 * pixels than opt->max_pixels), QMC_ERR_OUT_OF_MEMORY. Thread-safe. */
QMC_API qmc_status qmc_image_read_hdr(qmc_image **out, const char *path,
                                      const qmc_image_options *opt,
                                      qmc_error_info *err);

/* The same from data[0..size-1]. `name` is the file name in *err (NULL:
 * "<memory>"). Bytes after the last scanline are ignored. */
QMC_API qmc_status qmc_image_read_hdr_memory(qmc_image **out,
                                             const void *data, size_t size,
                                             const char *name,
                                             const qmc_image_options *opt,
                                             qmc_error_info *err);

/* ------------------------------------------------------------------------
 * Other picture formats, and the header lines of a rendering.
 * ---------------------------------------------------------------------- */

/* Portable float map: "PF\n<width> <height>\n-1.0\n", then the pixels
 * as 32-bit little-endian IEEE floats, R G B, rows from the BOTTOM up
 * (the PFM convention). Values are written as they are (NaN and Inf
 * too); the exposure and header lines are not kept. Errors as
 * qmc_image_write_hdr. Thread-safe (const on img). */
QMC_API qmc_status qmc_image_write_pfm(const qmc_image *img, const char *path,
                                       qmc_error_info *err);

/* Read a PFM ("PF" colour or "Pf" grey, which fills all three channels;
 * the sign of the scale gives the byte order, its size is ignored).
 * Bytes after the pixels are ignored. Errors (also in *err):
 * QMC_ERR_INVALID_ARG, QMC_ERR_IO, QMC_ERR_PARSE (no magic, a bad size
 * or scale, fewer pixel bytes than the size needs), QMC_ERR_RANGE (more
 * than opt->max_pixels), QMC_ERR_OUT_OF_MEMORY. On failure *out is NULL.
 * Thread-safe. */
QMC_API qmc_status qmc_image_read_pfm(qmc_image **out, const char *path,
                                      const qmc_image_options *opt,
                                      qmc_error_info *err);
/* The same from data[0..size-1]; `name` is used in messages (NULL:
 * "<memory>"). */
QMC_API qmc_status qmc_image_read_pfm_memory(qmc_image **out,
                                             const void *data, size_t size,
                                             const char *name,
                                             const qmc_image_options *opt,
                                             qmc_error_info *err);

/* Pixel type of OpenEXR channels. */
typedef enum qmc_image_pixel_type {
    QMC_IMAGE_HALF = 1, /* 16-bit: 11 significant bits, up to 65504 */
    QMC_IMAGE_FLOAT = 2 /* 32-bit IEEE float, the image's own values  */
} qmc_image_pixel_type;

/* OpenEXR: one scanline part, channels R, G, B of `type` (the values
 * rounded to nearest by OpenEXR for half; beyond 65504 they become
 * infinite), ZIP compression, written through OpenEXR's C library. The
 * exposure and header lines are not kept. Errors as qmc_image_write_hdr
 * (OpenEXR's message in *err), QMC_ERR_INVALID_ARG for an unknown type,
 * and QMC_ERR_UNSUPPORTED when the library was built without OpenEXR
 * (see qmc_image_exr_supported). OpenEXR's own buffers come from malloc,
 * not from the image's allocator. Thread-safe (const on img). */
QMC_API qmc_status qmc_image_write_exr(const qmc_image *img, const char *path,
                                       qmc_image_pixel_type type,
                                       qmc_error_info *err);

/* 1 when this build writes OpenEXR, else 0. Thread-safe. */
QMC_API int qmc_image_exr_supported(void);

/* Write by the name's extension, in any letter case: .hdr or .pic
 * (Radiance), .pfm, .exr (float channels). Anything else is
 * QMC_ERR_UNSUPPORTED, with a message naming the formats. Other errors:
 * those of the writer chosen. Thread-safe (const on img). */
QMC_API qmc_status qmc_image_write(const qmc_image *img, const char *path,
                                   qmc_error_info *err);

/* Put in img's header lines the view it was rendered with and the
 * software, as Radiance's rpict writes them:
 *   VIEW= -vtv -vp X Y Z -vd X Y Z -vu X Y Z -vh H -vv V -vo 0 -va 0
 *         -vs 0 -vl 0          (one line)
 *   SOFTWARE= libqmcgi MAJOR.MINOR.PATCH
 * replacing any VIEW= and SOFTWARE= lines already there (the others are
 * kept). A perspective view: vh, vv in degrees; vv 0 derives it from vh
 * and the image's aspect for square pixels (tan(vv/2) = tan(vh/2) *
 * height / width). Errors: QMC_ERR_INVALID_ARG (NULL, a non-finite
 * vector, vh outside (0, 180), vv outside [0, 180)),
 * QMC_ERR_OUT_OF_MEMORY (the old lines are kept). Not thread-safe on one
 * image. */
QMC_API qmc_status qmc_image_set_view(qmc_image *img, const double vp[3],
                                      const double vd[3], const double vu[3],
                                      double vh, double vv);

/* ------------------------------------------------------------------------
 * One pixel in Ward's shared-exponent encoding (bytes R, G, B, E).
 *
 * Encode: non-finite and negative channels are first replaced: NaN and
 * negatives (-Inf included) by 0, +Inf and values above the largest
 * encodable value 255 * 2^119 (about 1.7e38) by that value. Then with M
 * the largest channel: M <= 1e-32 gives (0, 0, 0, 0); otherwise
 * M = m * 2^e with m in [0.5, 1) (frexp), E = e + 128, and each channel c
 * becomes floor(c * 2^(8-e)), in 0..255 (the largest in 128..255).
 *
 * Decode (as Radiance's colr_color): E = 0 gives 0; otherwise channel q
 * becomes (q + 0.5) * 2^(E-136), the centre of the bucket the encoder
 * truncated into. So |decoded - c| <= 0.5 * 2^(e-8) = 2^(e-9), and since
 * M >= 2^(e-1), |decoded - c| <= 2^-8 * M. The decoded value is exact in
 * float (9 significant bits, exponent within float's range).
 * A channel that was 0 decodes to 0.5 * 2^(E-136) (2^-9 M to 2^-8 M)
 * unless the whole pixel is 0: the price of the unbiased bucket centre.
 *
 * Thread-safe, no allocation. NULL pointers are not allowed.
 * ---------------------------------------------------------------------- */
QMC_API void qmc_rgbe_encode(const float rgb[3], unsigned char rgbe[4]);
QMC_API void qmc_rgbe_decode(const unsigned char rgbe[4], float rgb[3]);

/* ------------------------------------------------------------------------
 * Tone mapping to 8-bit sRGB.
 * ---------------------------------------------------------------------- */

typedef enum qmc_tonemap_operator {
    /* Scale by the exposure and clip each channel to [0, 1]. */
    QMC_TONEMAP_CLAMP = 0,
    /* Reinhard et al. 2002, global: the luminance L (Rec. 709 weights
     * 0.2126, 0.7152, 0.0722) of the scaled pixel maps to
     * L (1 + L / white^2) / (1 + L), the channels keep their ratios, then
     * each is clipped to [0, 1]. white 0 means L / (1 + L). */
    QMC_TONEMAP_REINHARD = 1
} qmc_tonemap_operator;

typedef struct qmc_tonemap_options {
    size_t struct_size;      /* sizeof(qmc_tonemap_options)               */
    qmc_tonemap_operator op; /* default QMC_TONEMAP_CLAMP                 */
    double exposure;         /* linear scale first applied; default 1     */
    /* > 0: automatic exposure, exposure = key / (geometric mean of
     * 1e-6 + L over the image), Reinhard's "key" (0.18 is middle grey),
     * and the field exposure is ignored. Default 0 (off). */
    double key;
    double white;            /* Reinhard's white point; default 0 (none)  */
    /* Transfer curve: 0 (default) the sRGB curve (IEC 61966-2-1:
     * 12.92 v for v <= 0.0031308, else 1.055 v^(1/2.4) - 0.055);
     * > 0 a pure power v^(1/gamma) (1 is linear). */
    double gamma;
} qmc_tonemap_options;

/* Fill *opt with the defaults. NULL is a no-op. Thread-safe. */
QMC_API void qmc_tonemap_options_default(qmc_tonemap_options *opt);

/* Map img to 8-bit RGB in out: row y (top first) at out + y * stride,
 * 3 bytes a pixel, each round(255 * curve(v)) with v in [0, 1]. stride 0
 * means 3 * width. NaN and negative channels give 0, +Inf gives 255.
 * opt may be NULL (defaults).
 * Errors: QMC_ERR_INVALID_ARG (NULL img or out, stride below 3 * width,
 * bad options: exposure, key, white or gamma negative or not finite,
 * unknown operator). Thread-safe (const on img); no allocation. */
QMC_API qmc_status qmc_image_tonemap(const qmc_image *img,
                                     const qmc_tonemap_options *opt,
                                     unsigned char *out, size_t stride);

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_IMAGE_H */
