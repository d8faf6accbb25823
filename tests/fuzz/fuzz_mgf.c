/* libFuzzer harness for the MGF loader: any input must load or fail with
 * a status, never crash, leak or read out of bounds. Includes are off (the
 * input could name any file), the allocator has a budget and the
 * number of entities read is bounded, so that nested arrays of big bodies
 * end in an error instead of exhausting the machine. Built with
 * -fsanitize=fuzzer by tests/fuzz/CMakeLists.txt (QMCGI_BUILD_FUZZERS, clang),
 * and linked with replay.c to replay the corpus under ctest. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_budget.h"
#include "qmcgi/scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    budget b = {0};
    qmc_allocator hooks = {budget_alloc, budget_free, &b};
    qmc_scene_options o;
    qmc_scene_options_default(&o);
    o.allocator = &hooks;
    o.no_includes = 1;
    o.max_entities = 20000; /* nested arrays can ask for billions */
    o.max_warnings = 8;
    o.quarter_divisions = 2;
    /* the first byte picks a meshing size now and then */
    if (size > 0 && data[0] == '!')
        o.element_size = 0.25;
    qmc_scene *s = NULL;
    qmc_error_info e;
    qmc_status st = qmc_scene_load_mgf_mem(&s, (const char *)data, size,
                                           "fuzz.mgf", &o, &e);
    if (st == QMC_OK) {
        qmc_scene_info in;
        memset(&in, 0, sizeof in);
        in.struct_size = sizeof in;
        if (qmc_scene_get_info(s, &in) != QMC_OK)
            abort();
        /* the arrays are consistent */
        size_t nv, nt, ne = in.element_count;
        qmc_scene_vertices(s, &nv);
        const uint32_t *tri = qmc_scene_triangles(s, &nt);
        const uint32_t *te = qmc_scene_triangle_elements(s, NULL);
        for (size_t t = 0; t < 3 * nt; t++)
            if (tri[t] >= nv)
                abort();
        for (size_t t = 0; t < nt; t++)
            if (te[t] >= ne)
                abort();
        qmc_scene_destroy(s);
    } else if (s != NULL || e.status != st) {
        abort();
    }
    if (b.used != 0)
        abort(); /* a leak through the allocator hooks */
    return 0;
}
