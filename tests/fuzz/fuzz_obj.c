/* libFuzzer harness for the OBJ and MTL reader: any input must load or
 * fail with a status and a message, never crash, leak or read out of
 * bounds, and a loaded scene must be consistent (fuzz_scene_check.h).
 * The input is the OBJ text up to its first NUL byte and, after it, the
 * text of the material library every mtllib stands for (no file is ever
 * opened: no_includes for inputs without a NUL). Inputs starting with
 * '!' are also meshed to 0.25 m. Replayed under ctest by fuzz_obj_replay
 * (replay.c) on tests/fuzz/corpus_obj. */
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
    o.no_includes = 1;
    o.max_warnings = 8;
    if (size > 0 && data[0] == '!')
        o.element_size = 0.25;
    const char *text = (const char *)data;
    const char *nul = size ? memchr(text, 0, size) : NULL;
    size_t obj_len = nul ? (size_t)(nul - text) : size;
    const char *mtl = nul ? nul + 1 : NULL;
    size_t mtl_len = nul ? size - obj_len - 1 : 0;
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_obj_mem(&s, text, obj_len, mtl, mtl_len,
                                           "fuzz.obj", &o, &e);
    check_load(st, s, &e);
    if (b.used != 0)
        abort(); /* a leak through the allocator hooks */
    return 0;
}
