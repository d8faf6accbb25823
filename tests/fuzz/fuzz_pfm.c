/* libFuzzer harness for the PFM reader: any input must read or fail with
 * a status and a message, never crash, leak or read out of bounds; what
 * reads has the size its header says, within max_pixels, and every pixel
 * can be read. Replayed under ctest by fuzz_pfm_replay (replay.c) on
 * tests/fuzz/corpus_pfm. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "qmcgi/image.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    qmc_image_options o;
    qmc_image_options_default(&o);
    o.max_pixels = 1u << 20;
    qmc_image *img = NULL;
    qmc_error_info err;
    if (qmc_image_read_pfm_memory(&img, data, size, "fuzz", &o, &err) !=
        QMC_OK) {
        if (img || err.status == QMC_OK || err.message[0] == 0)
            abort();
        return 0;
    }
    uint32_t w = qmc_image_width(img), h = qmc_image_height(img);
    if (w == 0 || h == 0 || (uint64_t)w * h > o.max_pixels)
        abort();
    /* the pixel bytes the header asks for are all in the input */
    size_t channels = data[1] == 'F' ? 3 : 1;
    if ((uint64_t)w * h * channels * 4 > size)
        abort();
    const float *px = qmc_image_data_const(img);
    uint32_t bits = 0;
    for (size_t i = 0; i < (size_t)w * h * 3; i++) {
        uint32_t u;
        memcpy(&u, &px[i], sizeof u);
        bits ^= u;
    }
    (void)bits;
    qmc_image_destroy(img);
    return 0;
}
