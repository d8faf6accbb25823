/*
 * PLY loader (Turk's polygon file format): the header with its elements
 * and properties, then the data as ASCII or binary of either byte order.
 * Vertex positions and normals and the faces' index lists are kept; every
 * other element and property is read past.
 *
 * Written from the format's description (G. Turk, "The PLY Polygon File
 * Format", 1994).
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

#define PLY_MAX_FILE ((size_t)1 << 31)
#define PLY_NAME_MAX 64
#define PLY_DEFAULT_RHO 0.8

typedef enum { T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ply_type;

static const struct {
    const char *a, *b;
    size_t size;
} ply_types[] = {{"char", "int8", 1},     {"uchar", "uint8", 1},
                 {"short", "int16", 2},   {"ushort", "uint16", 2},
                 {"int", "int32", 4},     {"uint", "uint32", 4},
                 {"float", "float32", 4}, {"double", "float64", 8}};

typedef struct {
    char name[PLY_NAME_MAX];
    int list;
    ply_type count_t, t;
} ply_prop;

typedef struct {
    char name[PLY_NAME_MAX];
    uint64_t count;
    ply_prop *prop;
    size_t nprop, cap_prop;
} ply_elem;

enum { F_ASCII, F_LE, F_BE };

typedef struct {
    qmc_scene *s;
    const qmc__alloc *a;
    qmc_error_info *err;
    const char *path;
    const unsigned char *d;
    size_t len, pos;
    unsigned long line, col; /* ASCII data: where pos is */
    int format;
    ply_elem *el;
    size_t nel, cap_el;
    /* what is kept */
    float *xyz, *nrm;
    size_t nv, cap_xyz, cap_nrm;
    int have_vertex, have_normals;
    uint32_t *fcount, *fidx;
    size_t nf, cap_fc, nidx, cap_fi;
    /* the current datum (messages) */
    const char *el_name;
    uint64_t el_index;
} ply;

static qmc_status fail(ply *P, qmc_status st, unsigned long line,
                       unsigned long col, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

static qmc_status fail(ply *P, qmc_status st, unsigned long line,
                       unsigned long col, const char *fmt, ...)
{
    char msg[QMC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return qmc__error_set(P->err, st, P->path, line, col, "%s", msg);
}

static qmc_status oom(ply *P)
{
    return fail(P, QMC_ERR_OUT_OF_MEMORY, 0, 0, "out of memory");
}

/* An error in the data: ASCII at the token's line:column, binary with the
 * byte offset. */
static qmc_status fail_data(ply *P, unsigned long line, unsigned long col,
                            size_t at, const char *what)
{
    if (P->format == F_ASCII)
        return fail(P, QMC_ERR_PARSE, line, col, "element '%s' %llu: %s",
                    P->el_name, (unsigned long long)P->el_index, what);
    return fail(P, QMC_ERR_PARSE, 0, 0,
                "element '%s' %llu: %s (byte offset %zu)", P->el_name,
                (unsigned long long)P->el_index, what, at);
}

/* ---- header -------------------------------------------------------------- */

typedef struct {
    const char *s;
    size_t n;
    unsigned long col;
} hword;

static int word_is(const hword *w, const char *s)
{
    size_t n = strlen(s);
    return w->n == n && memcmp(w->s, s, n) == 0;
}

static int type_of(const hword *w, ply_type *t)
{
    for (int i = 0; i < 8; i++)
        if (word_is(w, ply_types[i].a) || word_is(w, ply_types[i].b)) {
            *t = (ply_type)i;
            return 1;
        }
    return 0;
}

static qmc_status parse_header(ply *P)
{
    static const char magic[] = "ply";
    if (P->len < 4 || memcmp(P->d, magic, 3) != 0 ||
        (P->d[3] != '\n' && P->d[3] != '\r'))
        return fail(P, QMC_ERR_PARSE, 1, 1,
                    "not a PLY file (the first line must be 'ply')");
    size_t pos = 0;
    unsigned long line = 0;
    int have_format = 0;
    for (;;) {
        line++;
        size_t ls = pos, le = pos;
        while (le < P->len && P->d[le] != '\n')
            le++;
        if (le == P->len)
            return fail(P, QMC_ERR_PARSE, line, 1,
                        "the header has no end_header line");
        pos = le + 1;
        size_t e = le;
        if (e > ls && P->d[e - 1] == '\r')
            e--;
        hword w[8];
        int nw = 0;
        for (size_t i = ls; i < e;) {
            unsigned char c = P->d[i];
            if (c == 0)
                return fail(P, QMC_ERR_PARSE, line, (unsigned long)(i - ls) + 1,
                            "NUL byte in the header");
            if (c == ' ' || c == '\t' || c == '\r') {
                i++;
                continue;
            }
            size_t j = i;
            while (j < e && P->d[j] != ' ' && P->d[j] != '\t' && P->d[j] != 0)
                j++;
            if (nw < 8) {
                w[nw].s = (const char *)P->d + i;
                w[nw].n = j - i;
                w[nw].col = (unsigned long)(i - ls) + 1;
            }
            nw++;
            /* comments may say anything */
            if (nw == 1 &&
                (word_is(&w[0], "comment") || word_is(&w[0], "obj_info")))
                break;
            i = j;
        }
        if (line == 1)
            continue; /* "ply" */
        if (nw == 0)
            continue;
        hword *k = &w[0];
        unsigned long endcol = (unsigned long)(e - ls) + 1;
        if (word_is(k, "comment") || word_is(k, "obj_info"))
            continue;
        if (word_is(k, "end_header")) {
            if (nw != 1)
                return fail(P, QMC_ERR_PARSE, line, w[1].col,
                            "text after end_header");
            if (!have_format)
                return fail(P, QMC_ERR_PARSE, line, 1,
                            "end_header before the format line");
            P->pos = pos;
            P->line = line + 1;
            P->col = 1;
            return QMC_OK;
        }
        if (word_is(k, "format")) {
            if (have_format)
                return fail(P, QMC_ERR_PARSE, line, 1, "a second format line");
            if (line != 2)
                return fail(P, QMC_ERR_PARSE, line, 1,
                            "the format line must follow 'ply'");
            if (nw != 3)
                return fail(P, QMC_ERR_PARSE, line, nw < 3 ? endcol : w[3].col,
                            "expected 'format ascii|binary_little_endian|"
                            "binary_big_endian 1.0'");
            if (word_is(&w[1], "ascii"))
                P->format = F_ASCII;
            else if (word_is(&w[1], "binary_little_endian"))
                P->format = F_LE;
            else if (word_is(&w[1], "binary_big_endian"))
                P->format = F_BE;
            else
                return fail(P, QMC_ERR_PARSE, line, w[1].col,
                            "unknown format '%.*s'",
                            (int)(w[1].n < 40 ? w[1].n : 40), w[1].s);
            if (!word_is(&w[2], "1.0") && !word_is(&w[2], "1"))
                return fail(P, QMC_ERR_UNSUPPORTED, line, w[2].col,
                            "PLY version '%.*s' (only 1.0 is known)",
                            (int)(w[2].n < 20 ? w[2].n : 20), w[2].s);
            have_format = 1;
            continue;
        }
        if (!have_format)
            return fail(P, QMC_ERR_PARSE, line, 1,
                        "the format line must follow 'ply'");
        if (word_is(k, "element")) {
            if (nw != 3)
                return fail(P, QMC_ERR_PARSE, line, nw < 3 ? endcol : w[3].col,
                            "expected 'element NAME COUNT'");
            if (w[1].n >= PLY_NAME_MAX)
                return fail(P, QMC_ERR_PARSE, line, w[1].col,
                            "element name longer than %d bytes",
                            PLY_NAME_MAX - 1);
            uint64_t count = 0;
            for (size_t i = 0; i < w[2].n; i++) {
                char c = w[2].s[i];
                if (c < '0' || c > '9' || count > (UINT64_MAX - 9) / 10)
                    return fail(P, QMC_ERR_PARSE, line, w[2].col,
                                "expected an element count, got '%.*s'",
                                (int)(w[2].n < 40 ? w[2].n : 40), w[2].s);
                count = 10 * count + (uint64_t)(c - '0');
            }
            for (size_t i = 0; i < P->nel; i++)
                if (strlen(P->el[i].name) == w[1].n &&
                    memcmp(P->el[i].name, w[1].s, w[1].n) == 0)
                    return fail(P, QMC_ERR_PARSE, line, w[1].col,
                                "element '%.*s' declared twice", (int)w[1].n,
                                w[1].s);
            if (qmc__grow(P->a, (void **)&P->el, &P->cap_el, P->nel + 1,
                          sizeof *P->el, P->nel))
                return oom(P);
            ply_elem *el = &P->el[P->nel++];
            memset(el, 0, sizeof *el);
            memcpy(el->name, w[1].s, w[1].n);
            el->count = count;
            continue;
        }
        if (word_is(k, "property")) {
            if (P->nel == 0)
                return fail(P, QMC_ERR_PARSE, line, 1,
                            "property before the first element");
            ply_elem *el = &P->el[P->nel - 1];
            ply_prop p;
            memset(&p, 0, sizeof p);
            hword *name;
            if (nw >= 2 && word_is(&w[1], "list")) {
                if (nw != 5)
                    return fail(P, QMC_ERR_PARSE, line,
                                nw < 5 ? endcol : w[5].col,
                                "expected 'property list COUNT-TYPE "
                                "TYPE NAME'");
                if (!type_of(&w[2], &p.count_t))
                    return fail(P, QMC_ERR_PARSE, line, w[2].col,
                                "unknown type '%.*s'",
                                (int)(w[2].n < 40 ? w[2].n : 40), w[2].s);
                if (p.count_t == T_F32 || p.count_t == T_F64)
                    return fail(P, QMC_ERR_PARSE, line, w[2].col,
                                "a list count must be of an integer type");
                if (!type_of(&w[3], &p.t))
                    return fail(P, QMC_ERR_PARSE, line, w[3].col,
                                "unknown type '%.*s'",
                                (int)(w[3].n < 40 ? w[3].n : 40), w[3].s);
                p.list = 1;
                name = &w[4];
            } else {
                if (nw != 3)
                    return fail(P, QMC_ERR_PARSE, line,
                                nw < 3 ? endcol : w[3].col,
                                "expected 'property TYPE NAME'");
                if (!type_of(&w[1], &p.t))
                    return fail(P, QMC_ERR_PARSE, line, w[1].col,
                                "unknown type '%.*s'",
                                (int)(w[1].n < 40 ? w[1].n : 40), w[1].s);
                name = &w[2];
            }
            if (name->n >= PLY_NAME_MAX)
                return fail(P, QMC_ERR_PARSE, line, name->col,
                            "property name longer than %d bytes",
                            PLY_NAME_MAX - 1);
            for (size_t i = 0; i < el->nprop; i++)
                if (strlen(el->prop[i].name) == name->n &&
                    memcmp(el->prop[i].name, name->s, name->n) == 0)
                    return fail(P, QMC_ERR_PARSE, line, name->col,
                                "property '%.*s' declared twice", (int)name->n,
                                name->s);
            memcpy(p.name, name->s, name->n);
            if (qmc__grow(P->a, (void **)&el->prop, &el->cap_prop,
                          el->nprop + 1, sizeof *el->prop, el->nprop))
                return oom(P);
            el->prop[el->nprop++] = p;
            continue;
        }
        return fail(P, QMC_ERR_PARSE, line, k->col,
                    "unknown header keyword '%.*s'",
                    (int)(k->n < 40 ? k->n : 40), k->s);
    }
}

/* ---- data ---------------------------------------------------------------- */

/* Read one value of type t. ASCII values are checked against the type's
 * range; *line, *col (ASCII) and *at (binary) say where it was. */
static qmc_status get_value(ply *P, ply_type t, double *v, unsigned long *line,
                            unsigned long *col, size_t *at)
{
    *at = P->pos;
    if (P->format != F_ASCII) {
        size_t n = ply_types[t].size;
        if (P->len - P->pos < n)
            return fail_data(P, 0, 0, P->pos, "the file ends inside it");
        unsigned char b[8];
        for (size_t i = 0; i < n; i++)
            b[i] = P->d[P->pos + (P->format == F_LE ? i : n - 1 - i)];
        P->pos += n;
        uint64_t u = 0;
        for (size_t i = n; i-- > 0;)
            u = (u << 8) | b[i];
        switch (t) {
        case T_I8:
            *v = (double)(int8_t)u;
            break;
        case T_U8:
            *v = (double)(uint8_t)u;
            break;
        case T_I16:
            *v = (double)(int16_t)(uint16_t)u;
            break;
        case T_U16:
            *v = (double)(uint16_t)u;
            break;
        case T_I32:
            *v = (double)(int32_t)(uint32_t)u;
            break;
        case T_U32:
            *v = (double)(uint32_t)u;
            break;
        case T_F32: {
            uint32_t w = (uint32_t)u;
            float f;
            memcpy(&f, &w, sizeof f);
            *v = f;
            break;
        }
        default: {
            double d;
            memcpy(&d, &u, sizeof d);
            *v = d;
            break;
        }
        }
        return QMC_OK;
    }
    /* ASCII: the next word, across line ends */
    while (P->pos < P->len) {
        unsigned char c = P->d[P->pos];
        if (c == '\n') {
            P->line++;
            P->col = 1;
        } else if (c == ' ' || c == '\t' || c == '\r') {
            P->col++;
        } else {
            break;
        }
        P->pos++;
    }
    *line = P->line;
    *col = P->col;
    *at = P->pos;
    if (P->pos == P->len)
        return fail_data(P, P->line, P->col, P->pos, "the file ends inside it");
    size_t s = P->pos;
    while (P->pos < P->len && P->d[P->pos] != ' ' && P->d[P->pos] != '\t' &&
           P->d[P->pos] != '\r' && P->d[P->pos] != '\n')
        P->pos++;
    size_t n = P->pos - s;
    P->col += (unsigned long)n;
    char b[128];
    int ok = 0;
    if (n < sizeof b) {
        memcpy(b, P->d + s, n);
        b[n] = 0;
        if (memchr(b, 0, n))
            return fail_data(P, *line, *col, s, "NUL byte in the data");
        if (t == T_F32 || t == T_F64) {
            *v = qmc__num_chars(b) ? qmc__c_strtod(b, &ok) : 0.0;
        } else {
            static const double lo[] = {-128, 0, -32768, 0, -2147483648.0, 0};
            static const double hi[] = {127,   255,          32767,
                                        65535, 2147483647.0, 4294967295.0};
            size_t i = 0;
            int neg = 0;
            if (b[0] == '-' || b[0] == '+')
                neg = b[i++] == '-';
            double x = 0;
            ok = i < n;
            for (; i < n && ok; i++) {
                if (b[i] < '0' || b[i] > '9')
                    ok = 0;
                else if (x < 1e15)
                    x = 10 * x + (b[i] - '0');
            }
            x = neg ? -x : x;
            if (ok && (x < lo[t] || x > hi[t])) {
                char m[96];
                snprintf(m, sizeof m, "%.0f is out of the range of %s", x,
                         ply_types[t].a);
                return fail_data(P, *line, *col, s, m);
            }
            *v = x;
        }
    }
    if (!ok) {
        char m[96];
        snprintf(m, sizeof m, "expected %s %s, got '%.*s'",
                 t == T_F32 || t == T_F64 ? "a number of type"
                                          : "an integer "
                                            "of type",
                 ply_types[t].a, (int)(n < 40 ? n : 40),
                 (const char *)P->d + s);
        return fail_data(P, *line, *col, s, m);
    }
    return QMC_OK;
}

static qmc_status read_element(ply *P, const ply_elem *el)
{
    int is_vertex = strcmp(el->name, "vertex") == 0;
    int is_face = strcmp(el->name, "face") == 0;
    int ix[6] = {-1, -1, -1, -1, -1, -1}, iface = -1;
    static const char *const vn[6] = {"x", "y", "z", "nx", "ny", "nz"};
    for (size_t i = 0; i < el->nprop; i++) {
        const ply_prop *p = &el->prop[i];
        if (is_vertex)
            for (int k = 0; k < 6; k++)
                if (!p->list && strcmp(p->name, vn[k]) == 0)
                    ix[k] = (int)i;
        if (is_face && p->list &&
            (strcmp(p->name, "vertex_indices") == 0 ||
             strcmp(p->name, "vertex_index") == 0) &&
            iface < 0)
            iface = (int)i;
    }
    if (is_vertex && (ix[0] < 0 || ix[1] < 0 || ix[2] < 0))
        return fail(P, QMC_ERR_PARSE, 0, 0,
                    "element 'vertex' has no x, y and z properties");
    if (is_face && iface < 0)
        return fail(P, QMC_ERR_PARSE, 0, 0,
                    "element 'face' has no list property vertex_indices");
    if (is_face && (el->prop[iface].t == T_F32 || el->prop[iface].t == T_F64))
        return fail(P, QMC_ERR_PARSE, 0, 0,
                    "vertex_indices must be of an integer type");
    int normals = is_vertex && ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
    if (is_vertex) {
        if (el->count > 4294967294u)
            return fail(P, QMC_ERR_RANGE, 0, 0, "more than 2^32 - 2 vertices");
        P->have_vertex = 1;
        P->have_normals = normals;
    }
    P->el_name = el->name;
    /* an element of no properties takes no bytes, however many there are */
    if (el->nprop == 0)
        return QMC_OK;
    for (uint64_t e = 0; e < el->count; e++) {
        P->el_index = e;
        double vals[6] = {0, 0, 0, 0, 0, 0};
        for (size_t i = 0; i < el->nprop; i++) {
            const ply_prop *p = &el->prop[i];
            unsigned long line = 0, col = 0;
            size_t at = 0;
            double v;
            qmc_status st;
            if (!p->list) {
                if ((st = get_value(P, p->t, &v, &line, &col, &at)) != QMC_OK)
                    return st;
                for (int k = 0; k < 6; k++)
                    if (ix[k] == (int)i) {
                        /* x, y, z into metres (options.scale) */
                        if (k < 3)
                            v *= P->s->opt.scale;
                        if (!isfinite(v) || fabs(v) > FLT_MAX)
                            return fail_data(P, line, col, at,
                                             "a coordinate or normal is not "
                                             "a finite float");
                        vals[k] = v;
                    }
                continue;
            }
            if ((st = get_value(P, p->count_t, &v, &line, &col, &at)) != QMC_OK)
                return st;
            if (v < 0)
                return fail_data(P, line, col, at, "a negative list count");
            size_t n = (size_t)v;
            if (P->format != F_ASCII &&
                n > (P->len - P->pos) / ply_types[p->t].size)
                return fail_data(P, 0, 0, at, "the file ends inside its list");
            int keep = is_face && (int)i == iface;
            if (keep) {
                if (n < 3)
                    return fail_data(P, line, col, at,
                                     "a face needs at least 3 vertices");
                if (P->nidx > UINT32_MAX - n ||
                    qmc__grow(P->a, (void **)&P->fidx, &P->cap_fi, P->nidx + n,
                              sizeof *P->fidx, P->nidx) ||
                    qmc__grow(P->a, (void **)&P->fcount, &P->cap_fc, P->nf + 1,
                              sizeof *P->fcount, P->nf))
                    return P->nidx > UINT32_MAX - n
                               ? fail(P, QMC_ERR_RANGE, 0, 0,
                                      "more than 2^32 face indices")
                               : oom(P);
            }
            for (size_t j = 0; j < n; j++) {
                if ((st = get_value(P, p->t, &v, &line, &col, &at)) != QMC_OK)
                    return st;
                if (!keep)
                    continue;
                if (v < 0)
                    return fail_data(P, line, col, at,
                                     "a negative vertex "
                                     "index");
                if (v > 4294967294.0 || (P->have_vertex && v >= (double)P->nv))
                    return fail_data(P, line, col, at,
                                     "a vertex index past "
                                     "the last vertex");
                P->fidx[P->nidx++] = (uint32_t)v;
            }
            if (keep)
                P->fcount[P->nf++] = (uint32_t)n;
        }
        if (is_vertex) {
            if (qmc__grow(P->a, (void **)&P->xyz, &P->cap_xyz, 3 * (P->nv + 1),
                          sizeof(float), 3 * P->nv) ||
                (normals &&
                 qmc__grow(P->a, (void **)&P->nrm, &P->cap_nrm, 3 * (P->nv + 1),
                           sizeof(float), 3 * P->nv)))
                return oom(P);
            for (int k = 0; k < 3; k++) {
                P->xyz[3 * P->nv + (size_t)k] = (float)vals[k];
                if (normals)
                    P->nrm[3 * P->nv + (size_t)k] = (float)vals[3 + k];
            }
            P->nv++;
        }
    }
    return QMC_OK;
}

static qmc_status read_data(ply *P)
{
    for (size_t i = 0; i < P->nel; i++) {
        qmc_status st = read_element(P, &P->el[i]);
        if (st != QMC_OK)
            return st;
    }
    if (!P->have_vertex)
        return fail(P, QMC_ERR_PARSE, 0, 0, "no element 'vertex'");
    /* faces read before the vertices were not checked */
    for (size_t i = 0; i < P->nidx; i++)
        if (P->fidx[i] >= P->nv)
            return fail(P, QMC_ERR_PARSE, 0, 0,
                        "a face has vertex index %lu; there are %zu "
                        "vertices",
                        (unsigned long)P->fidx[i], P->nv);
    return QMC_OK;
}

static qmc_status add_faces(ply *P)
{
    if (P->nf == 0)
        return QMC_OK;
    qmc_material m;
    qmc_material_default(&m);
    m.rho_d[0] = m.rho_d[1] = m.rho_d[2] = PLY_DEFAULT_RHO;
    uint32_t mat;
    qmc_status st = qmc_scene_add_material(P->s, &m, &mat);
    if (st != QMC_OK)
        return fail(P, st, 0, 0, "%s", qmc_status_string(st));
    size_t maxn = 0;
    for (size_t f = 0; f < P->nf; f++)
        if (P->fcount[f] > maxn)
            maxn = P->fcount[f];
    double *pts = qmc__calloc(P->a, 6 * maxn, sizeof(double));
    if (!pts)
        return oom(P);
    double *nrm = pts + 3 * maxn;
    P->s->loc_file = P->path;
    P->s->loc_line = P->s->loc_col = 0;
    size_t k = 0;
    for (size_t f = 0; f < P->nf && st == QMC_OK; f++) {
        size_t n = P->fcount[f];
        for (size_t j = 0; j < n; j++) {
            uint32_t v = P->fidx[k + j];
            for (size_t c = 0; c < 3; c++) {
                pts[3 * j + c] = P->xyz[3 * (size_t)v + c];
                nrm[3 * j + c] =
                    P->have_normals ? P->nrm[3 * (size_t)v + c] : 0.0;
            }
        }
        k += n;
        st = qmc__scene_add_face(P->s, mat, pts, P->have_normals ? nrm : NULL,
                                 n, NULL, 0);
        if (st != QMC_OK)
            st = fail(P, st, 0, 0, "face %zu: %s", f,
                      st == QMC_ERR_RANGE ? "the scene is too large (2^32 - "
                                            "2 vertices, triangles or "
                                            "elements)"
                                          : qmc_status_string(st));
    }
    qmc__free(P->a, pts);
    return st;
}

static qmc_status load(qmc_scene **out, const char *path,
                       const unsigned char *data, size_t len,
                       const qmc_scene_options *opt, qmc_error_info *err)
{
    qmc_scene *s = NULL;
    qmc_status st = qmc__load_begin(out, path, opt, err, &s);
    if (st != QMC_OK)
        return st;
    ply P;
    memset(&P, 0, sizeof P);
    P.s = s;
    P.a = &s->alloc;
    P.err = err;
    P.path = path;
    char *owned = NULL;
    if (!data) {
        st = qmc__read_file(P.a, path, PLY_MAX_FILE, &owned, &len);
        if (st == QMC_ERR_OUT_OF_MEMORY)
            qmc__error_set(err, st, path, 0, 0, "out of memory");
        else if (st != QMC_OK)
            st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0, "file %s",
                                st == QMC_ERR_RANGE
                                    ? "is larger than 2 GiB"
                                    : "cannot be opened or read");
        data = (const unsigned char *)owned;
    }
    P.d = data;
    P.len = len;
    if (st == QMC_OK)
        st = parse_header(&P);
    if (st == QMC_OK)
        st = read_data(&P);
    qmc__free(P.a, owned);
    P.d = NULL;
    if (st == QMC_OK)
        st = add_faces(&P);
    for (size_t i = 0; i < P.nel; i++)
        qmc__free(P.a, P.el[i].prop);
    qmc__free(P.a, P.el);
    qmc__free(P.a, P.xyz);
    qmc__free(P.a, P.nrm);
    qmc__free(P.a, P.fcount);
    qmc__free(P.a, P.fidx);
    s->loc_file = NULL;
    return qmc__load_end(s, st, path, err, out);
}

qmc_status qmc_scene_load_ply(qmc_scene **out, const char *path,
                              const qmc_scene_options *opt, qmc_error_info *err)
{
    if (!path) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "path is NULL");
    }
    return load(out, path, NULL, 0, opt, err);
}

qmc_status qmc_scene_load_ply_mem(qmc_scene **out, const void *data, size_t len,
                                  const char *name,
                                  const qmc_scene_options *opt,
                                  qmc_error_info *err)
{
    if (!data && len) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "data is NULL");
    }
    static const unsigned char empty[1] = {0};
    return load(out, name ? name : "<memory>",
                data ? (const unsigned char *)data : empty, data ? len : 0, opt,
                err);
}
