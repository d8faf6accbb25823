/* libFuzzer harness for the PLY reader (ASCII and binary): any input must
 * load or fail with a status and a message, never crash, leak or read out
 * of bounds, and a loaded scene must be consistent (fuzz_scene_check.h).
 * Inputs starting with '!' are also meshed to 0.25 m; since a PLY file
 * starts with "ply", the '!' is dropped before the input is read.
 * Replayed under ctest by fuzz_ply_replay (replay.c) on
 * tests/fuzz/corpus_ply. */
#include <stdint.h>
#include <string.h>

#include "fuzz_budget.h"
#include "fuzz_scene_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    budget b = {0};
    qmc_allocator hooks = {budget_alloc, budget_free, &b};
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.allocator = &hooks;
    o.max_warnings = 8;
    if (size > 0 && data[0] == '!') {
        o.element_size = 0.25;
        data++;
        size--;
    }
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_ply_mem(&s, data, size, "fuzz.ply", &o, &e);
    check_load(st, s, &e);
    if (b.used != 0)
        abort(); /* a leak through the allocator hooks */
    return 0;
}
