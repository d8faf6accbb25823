/*
 * Private helpers shared by every module. Not installed.
 * Names use the qmc__ prefix: they are extern in the static archive, but
 * hidden in the shared library.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_INTERNAL_H
#define QMCGI_INTERNAL_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "qmcgi/common.h"

/* The allocator a handle keeps: the caller's hooks, or malloc/free. */
typedef struct qmc__alloc {
    qmc_allocator hooks;
} qmc__alloc;

/* Copy the caller's hooks (NULL means malloc/free). Fails with
 * QMC_ERR_INVALID_ARG when only one of alloc/free is given. */
qmc_status qmc__alloc_init(qmc__alloc *a, const qmc_allocator *hooks);

/* malloc-like; NULL on failure or when size is 0. */
void *qmc__malloc(const qmc__alloc *a, size_t size);
/* Zeroed array of n elements of `size` bytes; NULL on overflow too. */
void *qmc__calloc(const qmc__alloc *a, size_t n, size_t size);
/* free-like; NULL is a no-op. */
void qmc__free(const qmc__alloc *a, void *p);

/* Copy a caller's options struct over `defaults` (already filled, of
 * `known_size` bytes). The first field of both is size_t struct_size.
 * A NULL src keeps the defaults. */
qmc_status qmc__options_copy(void *defaults, size_t known_size,
                             const void *src);

/* Fill an error record; a NULL err is a no-op. Returns status. */
qmc_status qmc__error_set(qmc_error_info *err, qmc_status status,
                          const char *file, unsigned long line,
                          unsigned long column, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 6, 7)))
#endif
    ;

/* 64-bit finaliser of SplitMix64: a bijective mix for seeds and hashes. */
static inline uint64_t qmc__mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebULL;
    x ^= x >> 31;
    return x;
}

/* Hash of a seed and a small tuple: for per-dimension, per-digit keys. */
static inline uint64_t qmc__hash3(uint64_t seed, uint64_t a, uint64_t b)
{
    uint64_t h = qmc__mix64(seed + 0x9e3779b97f4a7c15ULL);
    h = qmc__mix64(h ^ (a + 0x632be59bd9b4e019ULL));
    return qmc__mix64(h ^ (b + 0x8cb92ba72f3d8dd7ULL));
}

#endif /* QMCGI_INTERNAL_H */
