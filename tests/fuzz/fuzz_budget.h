/* An allocator with a budget for the scene harnesses: an input may ask
 * for any size, and the loader must then fail with QMC_ERR_OUT_OF_MEMORY
 * instead of exhausting the machine. used is back at 0 when nothing
 * leaked through the hooks. */
#ifndef QMC_FUZZ_BUDGET_H
#define QMC_FUZZ_BUDGET_H

#include <stddef.h>
#include <stdlib.h>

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

#endif
