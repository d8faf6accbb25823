/* Writes the seed corpus of fuzz_photonmap (tests/fuzz/corpus_photonmap)
 * with the library's own writer: small maps in both modes, balanced and
 * not, empty, and a few broken files. Files named "fix_*" start with '!',
 * which makes the harness recompute their checksum (see fuzz_photonmap.c).
 *   photonmap_corpus DIR */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qmcgi/photonmap.h"

static const char *dir;

static void path_of(char *p, size_t cap, const char *name)
{
    snprintf(p, cap, "%s/%s", dir, name);
}

static unsigned char *slurp(const char *p, size_t *n)
{
    FILE *f = fopen(p, "rb");
    if (!f)
        exit(1);
    unsigned char *b = malloc(1 << 16);
    if (!b)
        exit(1);
    *n = fread(b, 1, 1 << 16, f);
    fclose(f);
    return b;
}

static void spit(const char *name, const unsigned char *b, size_t n,
                 int bang)
{
    char p[4096];
    path_of(p, sizeof p, name);
    FILE *f = fopen(p, "wb");
    if (!f || (bang && fputc('!', f) == EOF) ||
        (n && fwrite(b, 1, n, f) != n) || fclose(f) != 0)
        exit(1);
}

/* A map of n photons on a small lattice with varied powers and
 * directions, from a fixed seed; balanced if asked. Saved as `name`. */
static void make(const char *name, qmc_photonmap_mode mode, size_t n,
                 int balance)
{
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.mode = mode;
    qmc_photonmap *m = NULL;
    if (qmc_photonmap_create(&m, &o) != QMC_OK)
        exit(1);
    uint64_t seed = n;
    for (size_t i = 0; i < n; i++) {
        /* distinct coordinates (a lattice's ties would let a broken
         * tree still answer), within a 2-unit box */
        float pos[3];
        for (int a = 0; a < 3; a++) {
            seed = seed * 6364136223846793005u + 1442695040888963407u;
            pos[a] = (float)(seed >> 40) / (float)(1u << 23);
        }
        float dir[3] = {i & 1 ? -1.0f : .3f, -.5f, (float)(i % 5) - 2.0f};
        float pw[3] = {.1f * (float)(i + 1), .02f, (float)(i % 4)};
        if (qmc_photonmap_store(m, pos, dir, pw) != QMC_OK)
            exit(1);
    }
    if (balance && qmc_photonmap_balance(m) != QMC_OK)
        exit(1);
    char p[4096];
    path_of(p, sizeof p, name);
    if (qmc_photonmap_save(m, p, NULL) != QMC_OK)
        exit(1);
    qmc_photonmap_destroy(m);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: photonmap_corpus DIR\n");
        return 2;
    }
    dir = argv[1];
    make("compact_5.pm", QMC_PHOTONMAP_COMPACT, 5, 0);
    make("compact_20_balanced.pm", QMC_PHOTONMAP_COMPACT, 20, 1);
    make("full_3.pm", QMC_PHOTONMAP_FULL, 3, 0);
    make("full_12_balanced.pm", QMC_PHOTONMAP_FULL, 12, 1);
    /* large enough that queries walk the tree rather than sweep it */
    make("compact_300_balanced.pm", QMC_PHOTONMAP_COMPACT, 300, 1);
    make("empty.pm", QMC_PHOTONMAP_COMPACT, 0, 0);
    make("empty_balanced.pm", QMC_PHOTONMAP_FULL, 0, 1);
    char p[4096];
    size_t n;
    path_of(p, sizeof p, "compact_300_balanced.pm");
    unsigned char *b = slurp(p, &n);
    /* the same file behind '!': loads as it is */
    spit("fix_compact_300_balanced.pm", b, n, 1);
    /* two photons swapped: the checksum is fixed, the kd-tree is not */
    unsigned char t[20];
    memcpy(t, b + 32 + 20, 20);
    memcpy(b + 32 + 20, b + 32 + 40, 20);
    memcpy(b + 32 + 40, t, 20);
    spit("fix_bad_tree.pm", b, n, 1);
    /* a bad direction code (2047) behind a fixed checksum */
    b[32 + 12 + 3] = 0xff;
    b[32 + 12 + 2] |= 0xe0;
    spit("fix_bad_record.pm", b, n, 1);
    /* unfixed: checksum mismatch; a header cut short; a wrong magic */
    spit("bad_crc.pm", b, n, 0);
    spit("short_header.pm", b, 20, 0);
    b[0] = 'X';
    spit("bad_magic.pm", b, n, 0);
    free(b);
    path_of(p, sizeof p, "full_3.pm");
    b = slurp(p, &n);
    spit("truncated_full.pm", b, n - 7, 0);
    free(b);
    return 0;
}
