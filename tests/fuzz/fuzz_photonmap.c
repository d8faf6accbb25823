/* libFuzzer harness for the photon-map file reader (qmc_photonmap_load):
 * any file must load or fail with a status, never crash, leak or read out
 * of bounds. The reader takes a path, so each input is written to a
 * temporary file first (in /dev/shm when there is one).
 *
 * The file ends in a CRC-32, which random bytes almost never match; an
 * input that starts with '!' has the '!' dropped and its last four bytes
 * replaced by the right checksum, so that the record and kd-tree checks
 * behind the checksum get fuzzed too (the corpus has both kinds).
 *
 * What loads must hold up: a balanced map answers a range search with the
 * count a brute-force scan of its photons gives, and the map survives
 * save-and-load photon for photon. Replayed under ctest by
 * fuzz_photonmap_replay (replay.c). */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "qmcgi/photonmap.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The same CRC as the file format's (IEEE 802.3, reflected 0xEDB88320),
 * bit by bit: written apart from the library's table-driven one. */
static uint32_t crc32_bits(const uint8_t *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static char in_path[64], out_path[64];

static void remove_paths(void)
{
    remove(in_path);
    remove(out_path);
}

static void make_paths(void)
{
    if (in_path[0])
        return;
    /* a disk-backed /tmp makes every input wait for the disk: prefer
     * memory when the system has it */
    const char *dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    snprintf(in_path, sizeof in_path, "%s/qmc_fuzz_pm_%ld_in", dir,
             (long)getpid());
    snprintf(out_path, sizeof out_path, "%s/qmc_fuzz_pm_%ld_out", dir,
             (long)getpid());
    atexit(remove_paths);
}

static void write_all(const char *path, const uint8_t *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0)
        abort();
}

/* The number of photons within r of c, by looking at every one (in
 * double: the float sum the library uses may be contracted into fused
 * multiply-adds, so the caller brackets the radius). */
static size_t brute_count(const qmc_photonmap *m, const float c[3], double r)
{
    size_t n = qmc_photonmap_count(m), found = 0;
    for (size_t i = 0; i < n; i++) {
        qmc_photon p;
        if (qmc_photonmap_get(m, i, &p) != QMC_OK)
            abort();
        double dx = (double)c[0] - p.pos[0], dy = (double)c[1] - p.pos[1],
               dz = (double)c[2] - p.pos[2];
        if (dx * dx + dy * dy + dz * dz <= r * r)
            found++;
    }
    return found;
}

static void check_map(const qmc_photonmap *m)
{
    size_t n = qmc_photonmap_count(m);
    if (qmc_photonmap_is_balanced(m)) {
        /* around up to 16 of its photons, radii from "just the point"
         * (which must find at least that photon) to wide */
        static const float radii[] = {0.0f, 0.3f, 1.1f, 1e3f};
        size_t step = n / 16 + 1;
        for (size_t c = 0; c < n; c += step) {
            qmc_photon p;
            if (qmc_photonmap_get(m, c, &p) != QMC_OK)
                abort();
            for (size_t i = 0; i < sizeof radii / sizeof radii[0]; i++) {
                size_t got = 0;
                double r = radii[i];
                if (qmc_photonmap_range(m, p.pos, radii[i], NULL, NULL,
                                        &got) != QMC_OK ||
                    got < brute_count(m, p.pos, r * (1 - 1e-5)) ||
                    got > brute_count(m, p.pos, r * (1 + 1e-5)) || got == 0)
                    abort();
            }
        }
    }
    /* save and load again: the same photons in the same order */
    qmc_photonmap *back = NULL;
    if (qmc_photonmap_save(m, out_path, NULL) != QMC_OK ||
        qmc_photonmap_load(&back, out_path, NULL, NULL) != QMC_OK ||
        qmc_photonmap_count(back) != n ||
        qmc_photonmap_is_balanced(back) != qmc_photonmap_is_balanced(m) ||
        qmc_photonmap_get_mode(back) != qmc_photonmap_get_mode(m))
        abort();
    for (size_t i = 0; i < n; i++) {
        qmc_photon a, b;
        if (qmc_photonmap_get(m, i, &a) != QMC_OK ||
            qmc_photonmap_get(back, i, &b) != QMC_OK ||
            memcmp(&a, &b, sizeof a) != 0)
            abort();
    }
    qmc_photonmap_destroy(back);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    make_paths();
    if (size >= 5 && data[0] == '!') {
        uint8_t *fixed = malloc(size - 1);
        if (!fixed)
            abort();
        memcpy(fixed, data + 1, size - 1);
        uint32_t c = crc32_bits(fixed, size - 5);
        for (int k = 0; k < 4; k++)
            fixed[size - 5 + (size_t)k] = (uint8_t)(c >> (8 * k));
        write_all(in_path, fixed, size - 1);
        free(fixed);
    } else {
        write_all(in_path, data, size);
    }
    qmc_photonmap *m = NULL;
    qmc_error_info err;
    qmc_status st = qmc_photonmap_load(&m, in_path, NULL, &err);
    if (st != QMC_OK) {
        if (m || err.status != st)
            abort();
        return 0;
    }
    check_map(m);
    qmc_photonmap_destroy(m);
    return 0;
}
