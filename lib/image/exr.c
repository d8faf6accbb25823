/*
 * OpenEXR output through OpenEXR's C library (OpenEXRCore): one scanline
 * part with the channels R, G, B in half or float, ZIP compressed (16
 * lines a chunk). Built when CMake finds OpenEXRCore (QMCGI_WITH_OPENEXR);
 * otherwise qmc_image_write_exr returns QMC_ERR_UNSUPPORTED.
 *
 * SPDX-License-Identifier: MIT
 */
#include <limits.h>
#include <stdio.h>

#include "image/image_internal.h"

#if defined(QMC_HAVE_OPENEXR)
#include <openexr.h>

/* What the callbacks need: the file, the first error's text. */
typedef struct {
    FILE *fp;
    int failed;
    char msg[160];
} exr_sink;

static void on_error(exr_const_context_t ctxt, exr_result_t code,
                     const char *msg)
{
    void *u = NULL;
    if (exr_get_user_data(ctxt, &u) != EXR_ERR_SUCCESS || !u)
        return;
    exr_sink *s = u;
    if (!s->msg[0])
        snprintf(s->msg, sizeof s->msg, "OpenEXR: %s (%s)", msg ? msg : "",
                 exr_get_error_code_as_string(code));
}

static int64_t on_write(exr_const_context_t ctxt, void *user,
                        const void *buffer, uint64_t sz, uint64_t offset,
                        exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    exr_sink *s = user;
    if (s->failed || offset > (uint64_t)LONG_MAX ||
        fseek(s->fp, (long)offset, SEEK_SET) != 0 ||
        fwrite(buffer, 1, (size_t)sz, s->fp) != (size_t)sz) {
        s->failed = 1;
        return -1;
    }
    return (int64_t)sz;
}

qmc_status qmc_image_write_exr(const qmc_image *img, const char *path,
                               qmc_image_pixel_type type, qmc_error_info *err)
{
    if (!img || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "NULL argument");
    if (type != QMC_IMAGE_HALF && type != QMC_IMAGE_FLOAT)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "unknown pixel type %d", (int)type);
    if (img->width > 0x7fffffffu || img->height > 0x7fffffffu)
        return qmc__error_set(err, QMC_ERR_RANGE, path, 0, 0,
                              "too large for OpenEXR");
    qmc__outfile o;
    qmc_status st = qmc__outfile_open(&o, &img->alloc, path, err);
    if (st != QMC_OK)
        return st;
    exr_sink sink;
    memset(&sink, 0, sizeof sink);
    sink.fp = o.fp;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    init.user_data = &sink;
    init.write_fn = on_write;
    exr_context_t ctx = NULL;
    exr_pixel_type_t pt =
        type == QMC_IMAGE_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
    int part = 0;
    exr_result_t r =
        exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (r == EXR_ERR_SUCCESS)
        r = exr_add_part(ctx, "rgb", EXR_STORAGE_SCANLINE, &part);
    if (r == EXR_ERR_SUCCESS)
        r = exr_initialize_required_attr_simple(ctx, part, (int32_t)img->width,
                                                (int32_t)img->height,
                                                EXR_COMPRESSION_ZIP);
    /* channels in the alphabetical order OpenEXR keeps them */
    static const char *const names[3] = {"B", "G", "R"};
    for (int c = 0; c < 3 && r == EXR_ERR_SUCCESS; c++)
        r = exr_add_channel(ctx, part, names[c], pt,
                            EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
    if (r == EXR_ERR_SUCCESS)
        r = exr_write_header(ctx);
    int32_t lines = 1;
    if (r == EXR_ERR_SUCCESS)
        r = exr_get_scanlines_per_chunk(ctx, part, &lines);
    size_t w = img->width;
    for (uint32_t y = 0; y < img->height && r == EXR_ERR_SUCCESS;
         y += (uint32_t)lines) {
        exr_chunk_info_t ci;
        exr_encode_pipeline_t enc;
        memset(&enc, 0, sizeof enc);
        r = exr_write_scanline_chunk_info(ctx, part, (int)y, &ci);
        if (r == EXR_ERR_SUCCESS)
            r = exr_encoding_initialize(ctx, part, &ci, &enc);
        if (r == EXR_ERR_SUCCESS) {
            for (int c = 0; c < enc.channel_count; c++) {
                exr_coding_channel_info_t *ch = &enc.channels[c];
                int k = ch->channel_name[0] == 'R'   ? 0
                        : ch->channel_name[0] == 'G' ? 1
                                                     : 2;
                ch->encode_from_ptr =
                    (const uint8_t *)(img->data + 3 * (size_t)y * w + k);
                ch->user_pixel_stride = 3 * (int32_t)sizeof(float);
                ch->user_line_stride = (int32_t)(3 * w * sizeof(float));
                ch->user_bytes_per_element = (int16_t)sizeof(float);
                ch->user_data_type = EXR_PIXEL_FLOAT;
            }
            r = exr_encoding_choose_default_routines(ctx, part, &enc);
            if (r == EXR_ERR_SUCCESS)
                r = exr_encoding_run(ctx, part, &enc);
            exr_encoding_destroy(ctx, &enc);
        }
    }
    exr_result_t fr = ctx ? exr_finish(&ctx) : EXR_ERR_SUCCESS;
    if (r == EXR_ERR_SUCCESS)
        r = fr;
    if (r != EXR_ERR_SUCCESS || sink.failed)
        st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0, "%s",
                            sink.msg[0]   ? sink.msg
                            : sink.failed ? "writing the file failed"
                                          : exr_get_default_error_message(r));
    st = qmc__outfile_close(&o, st, err);
    if (st == QMC_OK)
        qmc__image_error_clear(err);
    return st;
}

int qmc_image_exr_supported(void)
{
    return 1;
}

#else

qmc_status qmc_image_write_exr(const qmc_image *img, const char *path,
                               qmc_image_pixel_type type, qmc_error_info *err)
{
    (void)img;
    (void)type;
    return qmc__error_set(err, QMC_ERR_UNSUPPORTED, path, 0, 0,
                          "this build has no OpenEXR support (OpenEXRCore "
                          "was not found at build time)");
}

int qmc_image_exr_supported(void)
{
    return 0;
}

#endif
