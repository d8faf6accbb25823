/*
 * Writing a picture file without harming what was there: the bytes go to
 * a new file beside the destination, which replaces it only once all of
 * them are written. A failed write leaves the old file (or the symlink
 * and its target) as it was. A symlink is followed: its target is
 * replaced and the link stays.
 *
 * SPDX-License-Identifier: MIT
 */
#if !defined(_WIN32)
#define _XOPEN_SOURCE 700 /* realpath, lstat, fchmod */
#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "image/image_internal.h"

/* Where to put the file: a symlink's target, else path itself. */
static char *destination(const qmc__alloc *a, const char *path)
{
    size_t n = strlen(path);
#if !defined(_WIN32)
    struct stat st;
    if (lstat(path, &st) == 0 && S_ISLNK(st.st_mode)) {
        char *real = realpath(path, NULL);
        if (real) {
            size_t rn = strlen(real);
            char *d = qmc__malloc(a, rn + 1);
            if (d)
                memcpy(d, real, rn + 1);
            free(real);
            return d;
        }
        /* a dangling link: written through, as fopen would */
    }
#endif
    char *d = qmc__malloc(a, n + 1);
    if (d)
        memcpy(d, path, n + 1);
    return d;
}

qmc_status qmc__outfile_open(qmc__outfile *o, const qmc__alloc *a,
                             const char *path, qmc_error_info *err)
{
    memset(o, 0, sizeof *o);
    o->alloc = *a;
    o->path = path;
    o->dest = destination(a, path);
    size_t n = o->dest ? strlen(o->dest) : 0;
    o->tmp = o->dest ? qmc__malloc(a, n + 32) : NULL;
    if (!o->tmp) {
        qmc__free(a, o->dest);
        return qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, path, 0, 0,
                              "out of memory");
    }
    /* names that differ between threads and calls; O_EXCL settles the
     * rest */
    uint64_t salt = (uint64_t)(uintptr_t)o ^ ((uint64_t)time(NULL) << 20) ^
                    (uint64_t)clock();
    for (int attempt = 0; attempt < 64; attempt++) {
        unsigned long r = (unsigned long)qmc__mix64(salt + (uint64_t)attempt);
        snprintf(o->tmp, n + 32, "%s.tmp%08lx", o->dest, r & 0xfffffffful);
#if !defined(_WIN32)
        int fd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd < 0) {
            if (errno == EEXIST)
                continue;
            break;
        }
        /* an existing file keeps its permissions */
        struct stat st;
        if (stat(o->dest, &st) == 0 && S_ISREG(st.st_mode))
            (void)fchmod(fd, st.st_mode & 07777);
        o->fp = fdopen(fd, "wb");
        if (!o->fp) {
            close(fd);
            remove(o->tmp);
            break;
        }
#else
        o->fp = fopen(o->tmp, "wbx");
        if (!o->fp)
            continue;
#endif
        return QMC_OK;
    }
    qmc__free(a, o->tmp);
    qmc__free(a, o->dest);
    o->tmp = o->dest = NULL;
    return qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                          "cannot open the file for writing");
}

qmc_status qmc__outfile_close(qmc__outfile *o, qmc_status st,
                              qmc_error_info *err)
{
    if (o->fp && fclose(o->fp) != 0 && st == QMC_OK)
        st = qmc__error_set(err, QMC_ERR_IO, o->path, 0, 0,
                            "writing the file failed");
    o->fp = NULL;
    if (st == QMC_OK) {
#if defined(_WIN32)
        remove(o->dest); /* rename does not replace there */
#endif
        if (rename(o->tmp, o->dest) != 0)
            st = qmc__error_set(err, QMC_ERR_IO, o->path, 0, 0,
                                "cannot replace the file");
    }
    if (st != QMC_OK)
        remove(o->tmp);
    qmc__free(&o->alloc, o->tmp);
    qmc__free(&o->alloc, o->dest);
    o->tmp = o->dest = NULL;
    return st;
}
