/*
 * libqmcgi: quasi-Monte Carlo global illumination.
 *
 * common.h: what every module shares. Status codes, version, the export
 * macro, allocator hooks, error records for parsers and the convention for
 * options structs.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_COMMON_H
#define QMCGI_COMMON_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------
 * Version. This header is the single source of truth: CMake parses these
 * three lines. QMC_VERSION_NUMBER = MAJOR*10000 + MINOR*100 + PATCH.
 * ---------------------------------------------------------------------- */
#define QMC_VERSION_MAJOR 0
#define QMC_VERSION_MINOR 1
#define QMC_VERSION_PATCH 0

#define QMC_VERSION_NUMBER \
    (QMC_VERSION_MAJOR * 10000 + QMC_VERSION_MINOR * 100 + QMC_VERSION_PATCH)
#define QMC__STR2(x) #x
#define QMC__STR(x) QMC__STR2(x)
#define QMC_VERSION_STRING                                                   \
    QMC__STR(QMC_VERSION_MAJOR) "." QMC__STR(QMC_VERSION_MINOR) "." QMC__STR( \
        QMC_VERSION_PATCH)

/* ------------------------------------------------------------------------
 * Export macro. The library is built with hidden visibility; only functions
 * marked QMC_API are exported from the shared object.
 * ---------------------------------------------------------------------- */
#if defined(_WIN32)
#if defined(QMC_BUILDING_SHARED)
#define QMC_API __declspec(dllexport)
#elif defined(QMC_USING_SHARED)
#define QMC_API __declspec(dllimport)
#else
#define QMC_API
#endif
#elif defined(__GNUC__) && __GNUC__ >= 4
#define QMC_API __attribute__((visibility("default")))
#else
#define QMC_API
#endif

/* ------------------------------------------------------------------------
 * Status codes. Every fallible call returns one. The numeric values are
 * pinned and the list only grows at the end: callers must tolerate codes
 * they do not know (qmc_status_string() names them "unknown status").
 * ---------------------------------------------------------------------- */
typedef enum qmc_status {
    QMC_OK = 0,
    QMC_ERR_INVALID_ARG = 1,   /* NULL pointer, dims 0, NaN, base < 2, ... */
    QMC_ERR_OUT_OF_MEMORY = 2, /* an allocation failed                     */
    QMC_ERR_RANGE = 3,         /* an index or size past what is supported  */
    QMC_ERR_IO = 4,            /* a file could not be opened/read/written  */
    QMC_ERR_PARSE = 5,         /* a file's content is malformed            */
    QMC_ERR_UNSUPPORTED = 6,   /* valid request this build cannot serve    */
    QMC_ERR_STATE = 7,         /* call not allowed in the handle's state   */
    QMC_ERR_NUMERIC = 8,       /* a computation could not stay finite      */
    QMC_ERR_INTERNAL = 9       /* a bug in the library: please report it   */
} qmc_status;

/* Static English text for a status, never NULL. Thread-safe. */
QMC_API const char *qmc_status_string(qmc_status status);

/* The run-time library version, as QMC_VERSION_NUMBER and
 * QMC_VERSION_STRING were when it was built. Thread-safe. */
QMC_API unsigned qmc_version(void);
QMC_API const char *qmc_version_string(void);

/* ------------------------------------------------------------------------
 * Allocator hooks. Every constructor takes them (through its options or
 * parameter struct); NULL means malloc/free. The struct is copied into the
 * handle, so it need not outlive the call, but `user` must outlive the
 * handle. alloc must return memory aligned for any type (like malloc), or
 * NULL on failure; free(user, NULL) must be harmless.
 * ---------------------------------------------------------------------- */
typedef struct qmc_allocator {
    void *(*alloc)(void *user, size_t size);
    void (*free)(void *user, void *ptr);
    void *user;
} qmc_allocator;

/* ------------------------------------------------------------------------
 * Error record filled by parsers (MGF, RGBE, photon map files) and by
 * anything else that can say where an error is. line and column are
 * 1-based; 0 means "not known". Fixed-size buffers: filling one never
 * allocates. Strings are always NUL-terminated (truncated if needed).
 * ---------------------------------------------------------------------- */
#define QMC_ERROR_PATH_MAX 256
#define QMC_ERROR_MESSAGE_MAX 256

typedef struct qmc_error_info {
    qmc_status status;
    char file[QMC_ERROR_PATH_MAX];
    unsigned long line;
    unsigned long column;
    char message[QMC_ERROR_MESSAGE_MAX];
} qmc_error_info;

/* Format "file:line:column: message" (the parts that are known) into buf.
 * Returns the length that the full text needs, like snprintf. Thread-safe. */
QMC_API size_t qmc_error_format(const qmc_error_info *err, char *buf,
                                size_t size);

/* ------------------------------------------------------------------------
 * Options structs. Every options struct of the library starts with
 * `size_t struct_size`, is initialised by its qmc_X_options_default(), and
 * may grow at the end in later versions. A struct from an older caller
 * (smaller struct_size) is accepted, the missing fields taking defaults; a
 * struct_size larger than the library knows, or smaller than one field, is
 * QMC_ERR_INVALID_ARG.
 * ---------------------------------------------------------------------- */

#ifdef __cplusplus
}
#endif

#endif /* QMCGI_COMMON_H */
