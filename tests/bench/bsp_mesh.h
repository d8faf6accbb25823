/*
 * A small triangle-mesh reader for the bsp test and benchmark: OBJ (v and
 * f lines, polygons fan-triangulated, negative indices, v/vt/vn forms) and
 * binary little-endian PLY (float vertex properties, one face list of
 * uchar count and int/uint indices). Not part of the library.
 */
#ifndef QMC_BSP_MESH_H
#define QMC_BSP_MESH_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct bsp_mesh {
    float *xyz;
    size_t nverts;
    uint32_t *tri;
    size_t ntris;
} bsp_mesh;

static void bsp_mesh_free(bsp_mesh *m)
{
    free(m->xyz);
    free(m->tri);
    memset(m, 0, sizeof *m);
}

static int bsp_mesh_push(void **p, size_t *cap, size_t n, size_t elem)
{
    if (n < *cap)
        return 1;
    size_t nc = *cap ? 2 * *cap : 1024;
    void *q = realloc(*p, nc * elem);
    if (!q)
        return 0;
    *p = q;
    *cap = nc;
    return 1;
}

static int bsp_mesh_load_obj(bsp_mesh *m, FILE *f)
{
    char line[4096];
    size_t vcap = 0, tcap = 0;
    while (fgets(line, sizeof line, f)) {
        char *s = line;
        if (s[0] == 'v' && (s[1] == ' ' || s[1] == '\t')) {
            if (!bsp_mesh_push((void **)&m->xyz, &vcap, 3 * m->nverts + 2,
                               sizeof(float)))
                return 0;
            char *e = s + 2;
            for (int k = 0; k < 3; k++)
                m->xyz[3 * m->nverts + k] = strtof(e, &e);
            m->nverts++;
        } else if (s[0] == 'f' && (s[1] == ' ' || s[1] == '\t')) {
            long idx[64];
            int n = 0;
            char *e = s + 2;
            for (;;) {
                while (*e == ' ' || *e == '\t')
                    e++;
                if (*e == '\0' || *e == '\n' || *e == '\r')
                    break;
                char *end;
                long v = strtol(e, &end, 10);
                if (end == e)
                    return 0;
                if (v < 0)
                    v = (long)m->nverts + v;
                else
                    v = v - 1;
                if (v < 0 || (size_t)v >= m->nverts)
                    return 0;
                if (n < 64)
                    idx[n++] = v;
                e = end;
                while (*e && *e != ' ' && *e != '\t' && *e != '\n' &&
                       *e != '\r')
                    e++;
            }
            for (int i = 2; i < n; i++) {
                if (!bsp_mesh_push((void **)&m->tri, &tcap, 3 * m->ntris + 2,
                                   sizeof(uint32_t)))
                    return 0;
                m->tri[3 * m->ntris] = (uint32_t)idx[0];
                m->tri[3 * m->ntris + 1] = (uint32_t)idx[i - 1];
                m->tri[3 * m->ntris + 2] = (uint32_t)idx[i];
                m->ntris++;
            }
        }
    }
    return m->ntris > 0;
}

static int bsp_mesh_load_ply(bsp_mesh *m, FILE *f)
{
    char line[512];
    size_t nv = 0, nf = 0;
    int nprop = 0, px = -1, py = -1, pz = -1, in_vertex = 0;
    if (!fgets(line, sizeof line, f) || strncmp(line, "ply", 3) != 0)
        return 0;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "format", 6) == 0) {
            if (!strstr(line, "binary_little_endian"))
                return 0;
        } else if (strncmp(line, "element vertex", 14) == 0) {
            nv = strtoul(line + 14, NULL, 10);
            in_vertex = 1;
        } else if (strncmp(line, "element face", 12) == 0) {
            nf = strtoul(line + 12, NULL, 10);
            in_vertex = 0;
        } else if (strncmp(line, "property", 8) == 0 && in_vertex) {
            if (!strstr(line, "float"))
                return 0;
            if (strstr(line, " x\n") || strstr(line, " x\r"))
                px = nprop;
            if (strstr(line, " y\n") || strstr(line, " y\r"))
                py = nprop;
            if (strstr(line, " z\n") || strstr(line, " z\r"))
                pz = nprop;
            nprop++;
        } else if (strncmp(line, "property list", 13) == 0) {
            if (!strstr(line, "uchar"))
                return 0;
        } else if (strncmp(line, "end_header", 10) == 0) {
            break;
        }
    }
    if (px < 0 || py < 0 || pz < 0 || nv == 0)
        return 0;
    m->xyz = (float *)malloc(3 * nv * sizeof(float));
    float *rec = (float *)malloc((size_t)nprop * sizeof(float));
    if (!m->xyz || !rec) {
        free(rec);
        return 0;
    }
    for (size_t i = 0; i < nv; i++) {
        if (fread(rec, sizeof(float), (size_t)nprop, f) != (size_t)nprop) {
            free(rec);
            return 0;
        }
        m->xyz[3 * i] = rec[px];
        m->xyz[3 * i + 1] = rec[py];
        m->xyz[3 * i + 2] = rec[pz];
    }
    free(rec);
    m->nverts = nv;
    size_t tcap = 0;
    for (size_t i = 0; i < nf; i++) {
        unsigned char cnt;
        int32_t idx[256];
        if (fread(&cnt, 1, 1, f) != 1 ||
            fread(idx, sizeof(int32_t), cnt, f) != cnt)
            return 0;
        for (int j = 0; j < cnt; j++)
            if (idx[j] < 0 || (size_t)idx[j] >= nv)
                return 0;
        for (int j = 2; j < cnt; j++) {
            if (!bsp_mesh_push((void **)&m->tri, &tcap, 3 * m->ntris + 2,
                               sizeof(uint32_t)))
                return 0;
            m->tri[3 * m->ntris] = (uint32_t)idx[0];
            m->tri[3 * m->ntris + 1] = (uint32_t)idx[j - 1];
            m->tri[3 * m->ntris + 2] = (uint32_t)idx[j];
            m->ntris++;
        }
    }
    return m->ntris > 0;
}

/* Load path (.obj or .ply). Returns 1 on success; on failure m is empty. */
static int bsp_mesh_load(bsp_mesh *m, const char *path)
{
    memset(m, 0, sizeof *m);
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    size_t n = strlen(path);
    int ok = (n > 4 && strcmp(path + n - 4, ".ply") == 0)
                 ? bsp_mesh_load_ply(m, f)
                 : bsp_mesh_load_obj(m, f);
    fclose(f);
    if (!ok)
        bsp_mesh_free(m);
    return ok;
}

#endif
