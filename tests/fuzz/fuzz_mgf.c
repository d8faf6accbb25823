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

#include "qmcgi/scene.h"

#define BUDGET ((size_t)256 << 20)

typedef struct {
    size_t used;
} budget;

typedef union {
    size_t size;
    max_align_t align;
} header;

static void *budget_alloc(void *user, size_t size)
{
    budget *b = user;
    if (size > BUDGET - b->used || size > BUDGET)
        return NULL;
    header *h = malloc(sizeof(header) + size);
    if (!h)
        return NULL;
    h->size = size;
    b->used += size;
    return h + 1;
}

static void budget_free(void *user, void *p)
{
    if (!p)
        return;
    budget *b = user;
    header *h = (header *)p - 1;
    b->used -= h->size;
    free(h);
}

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
