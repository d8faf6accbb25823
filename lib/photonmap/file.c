/*
 * Photon map files: a versioned little-endian binary format with a CRC-32.
 *
 *   offset  size  field
 *   0       8     magic "QMCPHMAP"
 *   8       4     format version (1)
 *   12      4     mode (0 compact, 1 full)
 *   16      8     photon count
 *   24      4     balanced (0 or 1)
 *   28      4     bytes per photon record (20 compact, 44 full)
 *   32      ...   records: pos x, y, z (float32), meta (uint32), then
 *                 compact: RGBE power (uint32)
 *                 full:    dir x, y, z, power r, g, b (float32), flags
 *   end-4   4     CRC-32 (IEEE 802.3, as zlib's crc32) of all bytes before
 *
 * SPDX-License-Identifier: MIT
 */
#include <stdio.h>

#include "photonmap/pm_internal.h"

#define PM_MAGIC "QMCPHMAP"
#define PM_HEADER 32u
#define PM_CHUNK 128 /* photons per write/read buffer */

/* ---- CRC-32, reflected polynomial 0xEDB88320, four bits at a time ---- */

static uint32_t crc32_update(uint32_t crc, const unsigned char *p, size_t n)
{
    static const uint32_t tab[16] = {
        0x00000000u, 0x1db71064u, 0x3b6e20c8u, 0x26d930acu,
        0x76dc4190u, 0x6b6b51f4u, 0x4db26158u, 0x5005713cu,
        0xedb88320u, 0xf00f9344u, 0xd6d6a3e8u, 0xcb61b38cu,
        0x9b64c2b0u, 0x86d3d2d4u, 0xa00ae278u, 0xbdbdf21cu};
    crc = ~crc;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        crc = (crc >> 4) ^ tab[crc & 15u];
        crc = (crc >> 4) ^ tab[crc & 15u];
    }
    return ~crc;
}

static void put32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

static uint32_t get32(const unsigned char *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
           (uint32_t)b[3] << 24;
}

static void putf(unsigned char *b, float f)
{
    uint32_t v;
    memcpy(&v, &f, sizeof v);
    put32(b, v);
}

static float getf(const unsigned char *b)
{
    uint32_t v = get32(b);
    float f;
    memcpy(&f, &v, sizeof f);
    return f;
}

static size_t record_size(qmc_photonmap_mode mode)
{
    return mode == QMC_PHOTONMAP_COMPACT ? 20u : 44u;
}

static void encode_record(const qmc_photonmap *m, size_t i, unsigned char *b)
{
    const qmc__pm_node *nd = &m->nodes[i];
    for (int a = 0; a < 3; a++)
        putf(b + 4 * a, nd->pos[a]);
    put32(b + 12, nd->meta);
    if (m->mode == QMC_PHOTONMAP_COMPACT) {
        put32(b + 16, m->rgbe[i]);
        return;
    }
    const qmc__pm_full *f = &m->full[i];
    for (int a = 0; a < 3; a++) {
        putf(b + 16 + 4 * a, f->dir[a]);
        putf(b + 28 + 4 * a, f->power[a]);
    }
    put32(b + 40, f->flags);
}

qmc_status qmc_photonmap_save(const qmc_photonmap *m, const char *path,
                              qmc_error_info *err)
{
    if (!m || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "photon map or path is NULL");
    FILE *f = fopen(path, "wb");
    if (!f)
        return qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                              "cannot open for writing");
    unsigned char buf[PM_CHUNK * 44];
    memcpy(buf, PM_MAGIC, 8);
    put32(buf + 8, QMC_PHOTONMAP_FILE_VERSION);
    put32(buf + 12, (uint32_t)m->mode);
    put32(buf + 16, (uint32_t)m->count);
    put32(buf + 20, (uint32_t)((uint64_t)m->count >> 32));
    put32(buf + 24, m->balanced ? 1u : 0u);
    size_t rs = record_size(m->mode);
    put32(buf + 28, (uint32_t)rs);
    uint32_t crc = crc32_update(0, buf, PM_HEADER);
    int ok = fwrite(buf, 1, PM_HEADER, f) == PM_HEADER;
    for (size_t i = 0; ok && i < m->count; i += PM_CHUNK) {
        size_t c = m->count - i < PM_CHUNK ? m->count - i : PM_CHUNK;
        for (size_t j = 0; j < c; j++)
            encode_record(m, i + j, buf + j * rs);
        crc = crc32_update(crc, buf, c * rs);
        ok = fwrite(buf, 1, c * rs, f) == c * rs;
    }
    if (ok) {
        put32(buf, crc);
        ok = fwrite(buf, 1, 4, f) == 4;
    }
    if (fclose(f) != 0)
        ok = 0;
    if (!ok)
        return qmc__error_set(err, QMC_ERR_IO, path, 0, 0, "write failed");
    return QMC_OK;
}

/* Decode and check one record into photon slot i; 0 if its content is
 * invalid. */
static int decode_record(qmc_photonmap *m, size_t i, const unsigned char *b)
{
    qmc__pm_node *nd = &m->nodes[i];
    for (int a = 0; a < 3; a++)
        nd->pos[a] = getf(b + 4 * a);
    nd->meta = get32(b + 12);
    if (!qmc__pm_finite3(nd->pos))
        return 0;
    if ((nd->meta & QMC__PM_AXIS_MASK) == 3u)
        return 0;
    if (m->mode == QMC_PHOTONMAP_COMPACT) {
        uint32_t code = nd->meta >> QMC__PM_DIR_SHIFT;
        if ((code & 0x7ffu) > 2046u || (code >> 11) > 2046u)
            return 0;
        m->rgbe[i] = get32(b + 16);
        return 1;
    }
    if (nd->meta & ~QMC__PM_AXIS_MASK)
        return 0;
    qmc__pm_full *f = &m->full[i];
    for (int a = 0; a < 3; a++) {
        f->dir[a] = getf(b + 16 + 4 * a);
        f->power[a] = getf(b + 28 + 4 * a);
    }
    f->flags = get32(b + 40);
    if (!qmc__pm_finite3(f->dir) || !qmc__pm_finite3(f->power))
        return 0;
    if (f->dir[0] == 0.0f && f->dir[1] == 0.0f && f->dir[2] == 0.0f)
        return 0;
    return f->power[0] >= 0.0f && f->power[1] >= 0.0f && f->power[2] >= 0.0f;
}

/* The heap-order kd-tree invariant, checked for every node against all
 * its ancestors: O(N log N) time, no memory. */
static int tree_valid(const qmc_photonmap *m)
{
    const qmc__pm_node *nd = m->nodes;
    for (size_t i = 1; i < m->count; i++) {
        for (size_t j = i; j > 0; j = (j - 1) / 2) {
            size_t p = (j - 1) / 2;
            unsigned a = nd[p].meta & QMC__PM_AXIS_MASK;
            if (j == 2 * p + 1 ? !(nd[i].pos[a] <= nd[p].pos[a])
                               : !(nd[i].pos[a] >= nd[p].pos[a]))
                return 0;
        }
    }
    return 1;
}

static qmc_status load_fail(FILE *f, qmc_photonmap *m, qmc_error_info *err,
                            qmc_status st, const char *path,
                            const char *msg)
{
    if (f)
        fclose(f);
    qmc_photonmap_destroy(m);
    return qmc__error_set(err, st, path, 0, 0, "%s", msg);
}

qmc_status qmc_photonmap_load(qmc_photonmap **out, const char *path,
                              const qmc_photonmap_options *opt,
                              qmc_error_info *err)
{
    if (out)
        *out = NULL;
    if (!out || !path)
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "out or path is NULL");
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    qmc_status st = qmc__options_copy(&o, sizeof o, opt);
    if (st != QMC_OK)
        return qmc__error_set(err, st, path, 0, 0, "bad options");
    FILE *f = fopen(path, "rb");
    if (!f)
        return qmc__error_set(err, QMC_ERR_IO, path, 0, 0,
                              "cannot open for reading");
    unsigned char buf[PM_CHUNK * 44];
    size_t got = fread(buf, 1, PM_HEADER, f);
    if (ferror(f))
        return load_fail(f, NULL, err, QMC_ERR_IO, path, "read failed");
    if (got < 8 || memcmp(buf, PM_MAGIC, 8) != 0)
        return load_fail(f, NULL, err, QMC_ERR_PARSE, path,
                         "not a photon map file");
    if (got < PM_HEADER)
        return load_fail(f, NULL, err, QMC_ERR_PARSE, path,
                         "truncated header");
    uint32_t version = get32(buf + 8);
    if (version > QMC_PHOTONMAP_FILE_VERSION)
        return load_fail(f, NULL, err, QMC_ERR_UNSUPPORTED, path,
                         "newer file format version");
    uint32_t mode = get32(buf + 12);
    uint64_t count = (uint64_t)get32(buf + 16) | (uint64_t)get32(buf + 20)
                                                     << 32;
    uint32_t balanced = get32(buf + 24), rs32 = get32(buf + 28);
    if (version == 0 || mode > 1u || balanced > 1u ||
        rs32 != record_size((qmc_photonmap_mode)mode) ||
        count > (uint64_t)qmc_photonmap_max_count())
        return load_fail(f, NULL, err, QMC_ERR_PARSE, path, "bad header");
    size_t rs = rs32, n = (size_t)count;
    /* the file length must match before anything is allocated */
    uint64_t expect = PM_HEADER + 4u + (uint64_t)n * rs;
    if (fseek(f, 0, SEEK_END) != 0)
        return load_fail(f, NULL, err, QMC_ERR_IO, path, "cannot seek");
    long len = ftell(f);
    if (len < 0 || fseek(f, (long)PM_HEADER, SEEK_SET) != 0)
        return load_fail(f, NULL, err, QMC_ERR_IO, path, "cannot seek");
    if ((uint64_t)len != expect)
        return load_fail(f, NULL, err, QMC_ERR_PARSE, path,
                         (uint64_t)len < expect
                             ? "truncated file"
                             : "trailing bytes after the checksum");
    uint32_t crc = crc32_update(0, buf, PM_HEADER);
    qmc_photonmap_options mo = o;
    mo.mode = (qmc_photonmap_mode)mode;
    mo.initial_capacity = 0;
    qmc_photonmap *m = NULL;
    st = qmc_photonmap_create(&m, &mo);
    if (st == QMC_OK)
        st = qmc__pm_grow(m, n);
    if (st != QMC_OK)
        return load_fail(f, m, err, st, path,
                         st == QMC_ERR_OUT_OF_MEMORY ? "out of memory"
                                                     : "bad options");
    int content_ok = 1;
    for (size_t i = 0; i < n; i += PM_CHUNK) {
        size_t c = n - i < PM_CHUNK ? n - i : PM_CHUNK;
        if (fread(buf, 1, c * rs, f) != c * rs)
            return load_fail(f, m, err,
                             ferror(f) ? QMC_ERR_IO : QMC_ERR_PARSE, path,
                             "truncated file");
        crc = crc32_update(crc, buf, c * rs);
        for (size_t j = 0; j < c; j++)
            content_ok &= decode_record(m, i + j, buf + j * rs);
    }
    m->count = n;
    if (fread(buf, 1, 4, f) != 4)
        return load_fail(f, m, err, ferror(f) ? QMC_ERR_IO : QMC_ERR_PARSE,
                         path, "truncated file");
    fclose(f);
    if (get32(buf) != crc)
        return load_fail(NULL, m, err, QMC_ERR_PARSE, path,
                         "checksum mismatch");
    if (!content_ok)
        return load_fail(NULL, m, err, QMC_ERR_PARSE, path,
                         "invalid photon record");
    if (balanced && !tree_valid(m))
        return load_fail(NULL, m, err, QMC_ERR_PARSE, path,
                         "the photons do not form a valid kd-tree");
    m->balanced = (int)balanced;
    if (!balanced)
        for (size_t i = 0; i < n; i++)
            m->nodes[i].meta &= ~QMC__PM_AXIS_MASK;
    qmc__pm_update_bounds(m);
    *out = m;
    return QMC_OK;
}
