/*
 * Shared by the cmocka test binaries: the includes cmocka needs, in the
 * order it needs them, and a counting allocator for leak and failure tests.
 */
#ifndef QMC_TEST_H
#define QMC_TEST_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

#include "qmcgi/common.h"

/* An allocator that counts live blocks and can be told to fail the n-th
 * allocation (fail_at = 1 fails the first; 0 never fails). */
typedef struct qmc_test_alloc {
    long live;
    long calls;
    long fail_at;
} qmc_test_alloc;

static void *qmc_test_alloc_fn(void *user, size_t size)
{
    qmc_test_alloc *t = (qmc_test_alloc *)user;
    t->calls++;
    if (t->fail_at && t->calls == t->fail_at)
        return NULL;
    void *p = malloc(size);
    if (p)
        t->live++;
    return p;
}

static void qmc_test_free_fn(void *user, void *p)
{
    qmc_test_alloc *t = (qmc_test_alloc *)user;
    if (p)
        t->live--;
    free(p);
}

static inline qmc_allocator qmc_test_allocator(qmc_test_alloc *t)
{
    qmc_allocator a = {qmc_test_alloc_fn, qmc_test_free_fn, t};
    return a;
}

/* xorshift64*: reproducible test data from *state (not 0). */
static inline uint64_t qmc_test_rng(uint64_t *state)
{
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    return *state * 0x2545f4914f6cdd1dULL;
}

#endif
