/* libFuzzer harness for the Radiance picture reader: any input must read
 * or fail with a status, never crash, leak or read out of bounds. What
 * reads must survive write-and-read: with the exposure left in the pixels,
 * the second round trip gives the same pixels, exposure and header lines
 * bit for bit as the first. The tone
 * mapper runs on it too. max_pixels is small so that huge claimed sizes
 * end in an error. Replayed under ctest by fuzz_hdr_replay (replay.c). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "qmcgi/image.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static qmc_image *round_trip(const qmc_image *img, const qmc_image_options *o)
{
    size_t cap = qmc_image_hdr_bound(img), n = 0;
    unsigned char *buf = malloc(cap);
    qmc_image *back = NULL;
    if (!buf || qmc_image_write_hdr_memory(img, buf, cap, &n, NULL) != QMC_OK ||
        qmc_image_read_hdr_memory(&back, buf, n, NULL, o, NULL) != QMC_OK)
        abort();
    free(buf);
    return back;
}

static int same(const qmc_image *a, const qmc_image *b)
{
    uint32_t w = qmc_image_width(a), h = qmc_image_height(a);
    return qmc_image_width(b) == w && qmc_image_height(b) == h &&
           memcmp(qmc_image_data_const(a), qmc_image_data_const(b),
                  (size_t)w * h * 3 * sizeof(float)) == 0 &&
           qmc_image_exposure(a) == qmc_image_exposure(b) &&
           strcmp(qmc_image_header(a), qmc_image_header(b)) == 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    qmc_image_options o;
    qmc_image_options_default(&o);
    o.apply_exposure = 0;
    o.max_pixels = 1u << 20;
    qmc_image *img = NULL;
    qmc_error_info err;
    if (qmc_image_read_hdr_memory(&img, data, size, "fuzz", &o, &err) !=
        QMC_OK) {
        if (img || err.status == QMC_OK)
            abort();
        return 0;
    }
    /* The file's pixels need not be normalised (largest mantissa >= 128)
     * nor above the 1e-32 threshold, so the first trip may change them;
     * after it they are, and the second trip is exact. */
    qmc_image *one = round_trip(img, &o), *two = round_trip(one, &o);
    if (!same(one, two))
        abort();
    uint32_t w = qmc_image_width(img), h = qmc_image_height(img);
    unsigned char *ldr = malloc((size_t)w * h * 3);
    qmc_tonemap_options t;
    qmc_tonemap_options_default(&t);
    t.op = (size & 1) ? QMC_TONEMAP_REINHARD : QMC_TONEMAP_CLAMP;
    t.key = (size & 2) ? 0.18 : 0.0;
    if (!ldr || qmc_image_tonemap(img, &t, ldr, 0) != QMC_OK)
        abort();
    free(ldr);
    qmc_image_destroy(two);
    qmc_image_destroy(one);
    qmc_image_destroy(img);
    return 0;
}
