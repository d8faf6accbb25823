/*
 * Status strings, version, allocator hooks, options and error records.
 *
 * SPDX-License-Identifier: MIT
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/internal.h"

const char *qmc_status_string(qmc_status status)
{
    switch (status) {
    case QMC_OK: return "success";
    case QMC_ERR_INVALID_ARG: return "invalid argument";
    case QMC_ERR_OUT_OF_MEMORY: return "out of memory";
    case QMC_ERR_RANGE: return "index or size out of range";
    case QMC_ERR_IO: return "input/output error";
    case QMC_ERR_PARSE: return "parse error";
    case QMC_ERR_UNSUPPORTED: return "not supported";
    case QMC_ERR_STATE: return "call not allowed in this state";
    case QMC_ERR_NUMERIC: return "numeric failure";
    case QMC_ERR_INTERNAL: return "internal error";
    }
    return "unknown status";
}

unsigned qmc_version(void) { return QMC_VERSION_NUMBER; }

const char *qmc_version_string(void) { return QMC_VERSION_STRING; }

static void *default_alloc(void *user, size_t size)
{
    (void)user;
    return malloc(size);
}

static void default_free(void *user, void *p)
{
    (void)user;
    free(p);
}

qmc_status qmc__alloc_init(qmc__alloc *a, const qmc_allocator *hooks)
{
    if (!hooks || (!hooks->alloc && !hooks->free)) {
        a->hooks.alloc = default_alloc;
        a->hooks.free = default_free;
        a->hooks.user = NULL;
        return QMC_OK;
    }
    if (!hooks->alloc || !hooks->free)
        return QMC_ERR_INVALID_ARG;
    a->hooks = *hooks;
    return QMC_OK;
}

void *qmc__malloc(const qmc__alloc *a, size_t size)
{
    if (size == 0)
        return NULL;
    return a->hooks.alloc(a->hooks.user, size);
}

void *qmc__calloc(const qmc__alloc *a, size_t n, size_t size)
{
    if (n == 0 || size == 0 || n > SIZE_MAX / size)
        return NULL;
    void *p = a->hooks.alloc(a->hooks.user, n * size);
    if (p)
        memset(p, 0, n * size);
    return p;
}

void qmc__free(const qmc__alloc *a, void *p)
{
    if (p)
        a->hooks.free(a->hooks.user, p);
}

qmc_status qmc__options_copy(void *defaults, size_t known_size,
                             const void *src)
{
    if (!src)
        return QMC_OK;
    size_t given;
    memcpy(&given, src, sizeof given);
    if (given < 2 * sizeof(size_t) || given > known_size)
        return QMC_ERR_INVALID_ARG;
    memcpy(defaults, src, given);
    memcpy(defaults, &known_size, sizeof known_size);
    return QMC_OK;
}

static void copy_truncated(char *dst, size_t size, const char *src)
{
    size_t n = strlen(src);
    if (n >= size)
        n = size - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

qmc_status qmc__error_set(qmc_error_info *err, qmc_status status,
                          const char *file, unsigned long line,
                          unsigned long column, const char *fmt, ...)
{
    if (!err)
        return status;
    err->status = status;
    copy_truncated(err->file, sizeof err->file, file ? file : "");
    err->line = line;
    err->column = column;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    return status;
}

size_t qmc_error_format(const qmc_error_info *err, char *buf, size_t size)
{
    char tmp[1];
    if (!buf || size == 0) {
        buf = tmp;
        size = sizeof tmp;
    }
    if (!err) {
        buf[0] = '\0';
        return 0;
    }
    int n;
    const char *msg = err->message[0] ? err->message
                                      : qmc_status_string(err->status);
    if (err->file[0] && err->line && err->column)
        n = snprintf(buf, size, "%s:%lu:%lu: %s", err->file, err->line,
                     err->column, msg);
    else if (err->file[0] && err->line)
        n = snprintf(buf, size, "%s:%lu: %s", err->file, err->line, msg);
    else if (err->file[0])
        n = snprintf(buf, size, "%s: %s", err->file, msg);
    else
        n = snprintf(buf, size, "%s", msg);
    return n < 0 ? 0 : (size_t)n;
}
