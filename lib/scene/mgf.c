/*
 * MGF 2.0 loader: lexer (logical lines with continuation, tokens with
 * line/column), the named contexts (vertex, colour, material), the
 * object and transform stacks with array replay, includes, and every
 * entity, curved primitives tessellated into surface elements.
 *
 * Written from the MGF specification (Ward, "The Materials and Geometry
 * Format"); see docs/scene.md for the support table and the choices made
 * where the specification is silent.
 *
 * SPDX-License-Identifier: MIT
 */
#include <errno.h>
#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

#define MGF_MAXLINE 4096
#define MGF_MAXARGS 1024
#define MGF_MAXARRAY 8
#define MGF_MAX_INSTANCES 10000000.0
#define MGF_MAX_FILE ((size_t)1 << 30)
#define PI 3.14159265358979323846

/* ---- small containers ------------------------------------------------ */

typedef struct {
    double p[3], n[3];
} mgf_vertex;

/* A colour as CIE XYZ of any positive scale (only the chromaticity is
 * used). Mixing is linear in XYZ, which is the same as mixing the spectra
 * and projecting the result. A spectrum without positive luminance (a
 * basis function for cmix) is kept as it is and refused where it is used
 * as a colour. */
typedef struct {
    double X, Y, Z;
} mgf_color;

typedef struct {
    int sides;
    double nr, ni;
    double rd, td, ed, rs, rs_a, ts, ts_a;
    mgf_color rd_c, td_c, ed_c, rs_c, ts_c;
    unsigned long clock;
    unsigned long cached_clock; /* clock when scene_id was made, 0 = none */
    uint32_t scene_id;
} mgf_material;

/* One table of named entries; entry 0 is the unnamed context. */
typedef struct {
    char **names;
    void *data;
    size_t esize;
    size_t count, cap;
    uint32_t *slots; /* open addressing, UINT32_MAX = empty */
    size_t nslots;
} mgf_table;

/* A transform line parsed once. The local transform of instance
 * (k0, k1, ...) is  pre G0^k0 B0 G1^k1 B1 ...  (row vectors, applied left
 * to right): pre is what comes before the first -a, Gd what the d-th -a
 * repeats and Bd the fixed -i part that follows it. */
typedef struct {
    double pre[4][4];
    double g[MGF_MAXARRAY][4][4], b[MGF_MAXARRAY][4][4];
    int ndim;
    long count[MGF_MAXARRAY];
} xf_args;

/* The state of an array's replay, kept so that the next instance costs a
 * constant number of matrix products whatever its index (re-deriving
 * Gd^kd from the arguments made instance k cost k products):
 *   lp = pre G0^k0 (one product to step k0),
 *   pw[d] = Gd^kd (d >= 1),
 *   s[d] = Bd G(d+1)^k(d+1) B(d+1) ... M_parent,
 * so that the total transform is lp s[0]. When dimension d >= 1 steps,
 * s[d-1] ... s[0] are rebuilt, which happens once every k0 ... k(d-1). */
typedef struct {
    xf_args a;
    double lp[4][4];
    double pw[MGF_MAXARRAY][4][4];
    double s[MGF_MAXARRAY][4][4];
} xf_array;

typedef struct xf_entry {
    double m[4][4]; /* total transform, row vectors: p' = p M */
    double scale;
    int rev;
    int ndim;
    long count[MGF_MAXARRAY], k[MGF_MAXARRAY];
    xf_array *arr;    /* arrays only (ndim > 0) */
    unsigned file_id; /* file that pushed it (0 = an include's transform) */
    size_t pos;       /* replay point: just after the xf line */
    unsigned long line;
    unsigned long at_line, at_col;
    double instances; /* product of array sizes of this and outer arrays */
} xf_entry;

typedef struct mgf_file {
    char *path;
    const char *buf;
    size_t len, pos;
    unsigned long line;
    char *owned;
    struct mgf_file *parent;
    unsigned id;
    unsigned long inc_line, inc_col;
    size_t xf_depth0, obj_depth0;
} mgf_file;

typedef struct {
    qmc_scene *s;
    const qmc__alloc *a;
    qmc_error_info *err;
    mgf_table vt, ct, mt;
    size_t cur_v, cur_c, cur_m;
    unsigned long clock;
    xf_entry *xf;
    size_t nxf, cap_xf;
    size_t obj_depth;
    unsigned long (*obj_at)[2]; /* line, column of each open o */
    size_t cap_obj;
    mgf_file *file;
    unsigned next_id;
    unsigned depth;
    /* the current logical line */
    char line[MGF_MAXLINE + MGF_MAXARGS + 2];
    char *argv[MGF_MAXARGS + 1];
    unsigned long tl[MGF_MAXARGS + 1], tc[MGF_MAXARGS + 1];
    int argc;
    unsigned long line_no; /* first physical line of the logical line */
    size_t entities;       /* lines read, replays and includes counted */
    /* scratch for faces */
    double *pts, *nrm;
    size_t cap_pts;
    size_t *holes;
    size_t cap_holes;
} mgf;

/* ---- errors ------------------------------------------------------------ */

static qmc_status fail_at(mgf *P, qmc_status st, unsigned long line,
                          unsigned long col, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

static qmc_status fail_at(mgf *P, qmc_status st, unsigned long line,
                          unsigned long col, const char *fmt, ...)
{
    if (!P->err)
        return st;
    char msg[QMC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    char chain[QMC_ERROR_MESSAGE_MAX];
    chain[0] = 0;
    if (P->file && P->file->parent) {
        const mgf_file *f = P->file;
        const char *pp = f->parent->path;
        const char *slash = strrchr(pp, '/');
        snprintf(chain, sizeof chain, " (included from %s:%lu)",
                 slash ? slash + 1 : pp, f->inc_line);
    }
    size_t ml = strlen(msg), cl = strlen(chain);
    if (ml + cl < sizeof msg)
        memcpy(msg + ml, chain, cl + 1);
    qmc__error_set(P->err, st, P->file ? P->file->path : NULL, line, col, "%s",
                   msg);
    return st;
}

/* Error at argument i of the current line (i == argc: after the last). */
static qmc_status fail_arg(mgf *P, int i, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static qmc_status fail_arg(mgf *P, int i, const char *fmt, ...)
{
    char msg[QMC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    unsigned long l, c;
    if (i < P->argc) {
        l = P->tl[i];
        c = P->tc[i];
    } else {
        l = P->tl[P->argc - 1];
        c = P->tc[P->argc - 1] + strlen(P->argv[P->argc - 1]);
    }
    return fail_at(P, QMC_ERR_PARSE, l, c, "%s", msg);
}

static qmc_status oom(mgf *P)
{
    return fail_at(P, QMC_ERR_OUT_OF_MEMORY, P->line_no, 0, "out of memory");
}

static void warn_arg(mgf *P, int i, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void warn_arg(mgf *P, int i, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    qmc__scene_warn_at(P->s, P->file ? P->file->path : NULL, P->tl[i], P->tc[i],
                       fmt, ap);
    va_end(ap);
}

static void warn_file(mgf *P, unsigned long line, unsigned long col,
                      const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static void warn_file(mgf *P, unsigned long line, unsigned long col,
                      const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    qmc__scene_warn_at(P->s, P->file ? P->file->path : NULL, line, col, fmt,
                       ap);
    va_end(ap);
}

/* ---- names and tables ------------------------------------------------ */

static uint64_t hash_str(const char *s)
{
    uint64_t h = 1469598103934665603ULL;
    while (*s)
        h = (h ^ (unsigned char)*s++) * 1099511628211ULL;
    return h;
}

static int table_init(mgf *P, mgf_table *t, size_t esize, const void *dflt)
{
    memset(t, 0, sizeof *t);
    t->esize = esize;
    t->cap = 16;
    t->names = qmc__calloc(P->a, t->cap, sizeof *t->names);
    t->data = qmc__calloc(P->a, t->cap, esize);
    t->nslots = 64;
    t->slots = qmc__malloc(P->a, t->nslots * sizeof *t->slots);
    if (!t->names || !t->data || !t->slots)
        return -1;
    memset(t->slots, 0xff, t->nslots * sizeof *t->slots);
    memcpy(t->data, dflt, esize);
    t->count = 1;
    return 0;
}

static void table_free(mgf *P, mgf_table *t)
{
    if (t->names)
        for (size_t i = 0; i < t->count; i++)
            qmc__free(P->a, t->names[i]);
    qmc__free(P->a, t->names);
    qmc__free(P->a, t->data);
    qmc__free(P->a, t->slots);
}

static void *table_at(mgf_table *t, size_t i)
{
    return (char *)t->data + i * t->esize;
}

static size_t table_find(const mgf_table *t, const char *name)
{
    size_t h = (size_t)hash_str(name) & (t->nslots - 1);
    for (;;) {
        uint32_t e = t->slots[h];
        if (e == UINT32_MAX)
            return 0;
        if (strcmp(t->names[e], name) == 0)
            return e;
        h = (h + 1) & (t->nslots - 1);
    }
}

/* Add a new name (not present). Returns index, 0 on OOM. */
static size_t table_add(mgf *P, mgf_table *t, const char *name, const void *val)
{
    if (t->count >= UINT32_MAX - 1)
        return 0;
    if (2 * (t->count + 1) > t->nslots) {
        size_t ns = t->nslots * 2;
        uint32_t *sl = qmc__malloc(P->a, ns * sizeof *sl);
        if (!sl)
            return 0;
        memset(sl, 0xff, ns * sizeof *sl);
        for (size_t i = 1; i < t->count; i++) {
            size_t h = (size_t)hash_str(t->names[i]) & (ns - 1);
            while (sl[h] != UINT32_MAX)
                h = (h + 1) & (ns - 1);
            sl[h] = (uint32_t)i;
        }
        qmc__free(P->a, t->slots);
        t->slots = sl;
        t->nslots = ns;
    }
    if (t->count == t->cap) {
        size_t c1 = t->cap, c2 = t->cap;
        if (qmc__grow(P->a, (void **)&t->names, &c1, t->count + 1,
                      sizeof *t->names, t->count))
            return 0;
        if (qmc__grow(P->a, &t->data, &c2, t->count + 1, t->esize, t->count))
            return 0; /* names grew, data did not: cap stays */
        t->cap = c2 < c1 ? c2 : c1;
    }
    size_t len = strlen(name);
    char *nm = qmc__malloc(P->a, len + 1);
    if (!nm)
        return 0;
    memcpy(nm, name, len + 1);
    size_t i = t->count++;
    t->names[i] = nm;
    memcpy(table_at(t, i), val, t->esize);
    size_t h = (size_t)hash_str(name) & (t->nslots - 1);
    while (t->slots[h] != UINT32_MAX)
        h = (h + 1) & (t->nslots - 1);
    t->slots[h] = (uint32_t)i;
    return i;
}

static int is_name(const char *s)
{
    if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z')))
        return 0;
    for (; *s; s++)
        if ((unsigned char)*s < 33 || (unsigned char)*s > 126)
            return 0;
    return 1;
}

/* ---- numbers --------------------------------------------------------- */

static qmc_status get_num(mgf *P, int i, const char *what, double *out)
{
    /* set on every path: the number reader is in another file now, and
     * callers are then not seen to use *out only after QMC_OK */
    *out = 0.0;
    if (i >= P->argc)
        return fail_arg(P, i, "expected a number (%s), found end of line",
                        what);
    const char *s = P->argv[i];
    int ok = 0;
    double v = qmc__num_chars(s) ? qmc__c_strtod(s, &ok) : 0.0;
    if (!ok)
        return fail_arg(P, i, "expected a number (%s), got '%.40s'", what, s);
    *out = v;
    return QMC_OK;
}

static qmc_status get_int(mgf *P, int i, const char *what, long *out)
{
    if (i >= P->argc)
        return fail_arg(P, i, "expected an integer (%s), found end of line",
                        what);
    const char *s = P->argv[i];
    const char *p = s;
    if (*p == '+' || *p == '-')
        p++;
    int ok = *p != 0;
    for (const char *q = p; *q; q++)
        if (*q < '0' || *q > '9')
            ok = 0;
    long v = 0;
    if (ok) {
        char *end;
        errno = 0;
        v = strtol(s, &end, 10);
        if (errno == ERANGE || v > 1000000000L || v < -1000000000L)
            ok = 0;
    }
    if (!ok)
        return fail_arg(P, i, "expected an integer (%s), got '%.40s'", what, s);
    *out = v;
    return QMC_OK;
}

#define TRY(x)                                                                 \
    do {                                                                       \
        qmc_status st_ = (x);                                                  \
        if (st_ != QMC_OK)                                                     \
            return st_;                                                        \
    } while (0)

static qmc_status want_argc(mgf *P, int lo, int hi, const char *usage)
{
    if (P->argc < lo)
        return fail_arg(P, P->argc, "too few arguments: expected '%s'", usage);
    if (hi >= 0 && P->argc > hi)
        return fail_arg(P, hi, "too many arguments: expected '%s'", usage);
    return QMC_OK;
}

/* ---- lexer ----------------------------------------------------------- */

/* 1: a line is in P->argv, 0: end of file, else an error status (<0). */
static int read_line(mgf *P, qmc_status *st)
{
    mgf_file *F = P->file;
    for (;;) {
        if (F->pos >= F->len)
            return 0;
        size_t out = 0, nbytes = 0;
        int in_tok = 0;
        unsigned long col = 1;
        P->argc = 0;
        P->line_no = F->line;
        while (F->pos < F->len) {
            char c = F->buf[F->pos];
            if (c == '\\' && F->pos + 1 < F->len &&
                (F->buf[F->pos + 1] == '\n' || F->buf[F->pos + 1] == '\r')) {
                F->pos++;
                if (F->buf[F->pos] == '\r' && F->pos + 1 < F->len &&
                    F->buf[F->pos + 1] == '\n')
                    F->pos++;
                F->pos++;
                F->line++;
                col = 1;
                nbytes++;
                if (in_tok) {
                    P->line[out++] = 0;
                    in_tok = 0;
                }
                continue;
            }
            if (c == '\n' || c == '\r') {
                F->pos++;
                if (c == '\r' && F->pos < F->len && F->buf[F->pos] == '\n')
                    F->pos++;
                F->line++;
                break;
            }
            F->pos++;
            if (++nbytes > MGF_MAXLINE) {
                *st = fail_at(P, QMC_ERR_PARSE, P->line_no, 1,
                              "line longer than %d bytes", MGF_MAXLINE);
                return -1;
            }
            if (c == ' ' || c == '\t' || c == '\f' || c == '\v') {
                if (in_tok) {
                    P->line[out++] = 0;
                    in_tok = 0;
                }
                col++;
                continue;
            }
            if (c == 0) {
                *st = fail_at(P, QMC_ERR_PARSE, F->line, col,
                              "NUL byte in the file (not a text file?)");
                return -1;
            }
            if (!in_tok) {
                if (P->argc == MGF_MAXARGS) {
                    *st =
                        fail_at(P, QMC_ERR_PARSE, F->line, col,
                                "more than %d words on one line", MGF_MAXARGS);
                    return -1;
                }
                P->argv[P->argc] = P->line + out;
                P->tl[P->argc] = F->line;
                P->tc[P->argc] = col;
                P->argc++;
                in_tok = 1;
            }
            P->line[out++] = c;
            col++;
        }
        if (in_tok)
            P->line[out++] = 0;
        if (P->argc > 0)
            return 1;
    }
}

/* ---- transforms ------------------------------------------------------ */

static void mat_ident(double m[4][4])
{
    memset(m, 0, 16 * sizeof(double));
    for (int i = 0; i < 4; i++)
        m[i][i] = 1.0;
}

/* r = a b; r may be a or b. */
static void mat_mul(double r[4][4], double a[4][4], double b[4][4])
{
    double t[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0;
            for (int k = 0; k < 4; k++)
                s += a[i][k] * b[k][j];
            t[i][j] = s;
        }
    memcpy(r, t, sizeof t);
}

/* m = m g^n, by squaring: -i takes counts up to 10^9, which n products
 * one after the other would take minutes to apply. */
static void mat_mul_pow(double m[4][4], double g[4][4], long n)
{
    if (n == 1) {
        mat_mul(m, m, g);
        return;
    }
    double sq[4][4], acc[4][4];
    memcpy(sq, g, sizeof sq);
    mat_ident(acc);
    for (; n > 0; n >>= 1) {
        if (n & 1)
            mat_mul(acc, acc, sq);
        if (n > 1)
            mat_mul(sq, sq, sq);
    }
    mat_mul(m, m, acc);
}

/* Parse transform arguments argv[i0..argc-1] (all must be consumed) into
 * *xa. Each -a or -i ends the run of transforms before it and sets the
 * exponent of the run after it: -i n a fixed n, the d-th -a the array
 * counter kd. */
static qmc_status xf_parse(mgf *P, int i0, xf_args *xa)
{
    double g[4][4];
    double(*dst)[4] = xa->pre; /* where a fixed run is multiplied in */
    mat_ident(xa->pre);
    mat_ident(g);
    long gcount = 1; /* exponent of the run in g; -1: array dimension */
    int nd = 0;
    for (int i = i0;; i++) {
        const char *a = i < P->argc ? P->argv[i] : NULL;
        int marker = a && (!strcmp(a, "-i") || !strcmp(a, "-a"));
        if (!a || marker) {
            /* the run in g is complete */
            if (gcount < 0)
                memcpy(xa->g[nd - 1], g, sizeof g);
            else
                mat_mul_pow(dst, g, gcount);
            mat_ident(g);
            if (!a)
                break;
            long n;
            TRY(get_int(P, i + 1,
                        a[1] == 'i' ? "iteration count" : "array size", &n));
            if (a[1] == 'i' && n < 0)
                return fail_arg(P, i + 1, "-i count must be >= 0");
            if (a[1] == 'a' && n < 1)
                return fail_arg(P, i + 1, "-a array size must be >= 1");
            if (a[1] == 'a') {
                if (nd == MGF_MAXARRAY)
                    return fail_arg(P, i, "more than %d array dimensions",
                                    MGF_MAXARRAY);
                xa->count[nd] = n;
                mat_ident(xa->b[nd]);
                dst = xa->b[nd];
                nd++;
                gcount = -1;
            } else {
                gcount = n;
            }
            i++;
            continue;
        }
        double t[4][4];
        mat_ident(t);
        if (a[0] != '-')
            return fail_arg(P, i,
                            "expected a transform option (-t, -rx, "
                            "-ry, -rz, -s, -mx, -my, -mz, -i, -a), "
                            "got '%.40s'",
                            a);
        if (!strcmp(a, "-t")) {
            for (int c = 0; c < 3; c++)
                TRY(get_num(P, i + 1 + c, "translation", &t[3][c]));
            i += 3;
        } else if (!strcmp(a, "-rx") || !strcmp(a, "-ry") ||
                   !strcmp(a, "-rz")) {
            double deg;
            TRY(get_num(P, i + 1, "angle in degrees", &deg));
            i++;
            double r = deg * (PI / 180.0), c = cos(r), s = sin(r);
            int ax = a[2] - 'x';
            int u = (ax + 1) % 3, v = (ax + 2) % 3;
            t[u][u] = c;
            t[u][v] = s;
            t[v][u] = -s;
            t[v][v] = c;
        } else if (!strcmp(a, "-s")) {
            double f;
            TRY(get_num(P, i + 1, "scale factor", &f));
            if (f == 0.0)
                return fail_arg(P, i + 1, "scale factor must not be 0");
            i++;
            t[0][0] = t[1][1] = t[2][2] = f;
        } else if (!strcmp(a, "-mx") || !strcmp(a, "-my") ||
                   !strcmp(a, "-mz")) {
            int ax = a[2] - 'x';
            t[ax][ax] = -1.0;
        } else {
            return fail_arg(P, i, "unknown transform option '%.40s'", a);
        }
        mat_mul(g, g, t);
    }
    xa->ndim = nd;
    return QMC_OK;
}

/* Set x->m = local and what follows from it. */
static void xf_finish(xf_entry *x, double local[4][4])
{
    memcpy(x->m, local, sizeof x->m);
    double(*m)[4] = x->m;
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    x->rev = det < 0;
    x->scale = cbrt(fabs(det));
}

/* Rebuild s[from] ... s[0] of an array, from < ndim - 1 (pw and s above
 * from are current; s[ndim - 1], which holds the parent, is set once at
 * the push). */
static void xf_suffix(xf_array *r, int from)
{
    for (int d = from; d >= 0; d--) {
        double t[4][4];
        mat_mul(t, r->pw[d + 1], r->s[d + 1]);
        mat_mul(r->s[d], r->a.b[d], t);
    }
}

static const xf_entry *xf_top(const mgf *P)
{
    return P->nxf ? &P->xf[P->nxf - 1] : NULL;
}

/* Push a transform from argv[i0..]. */
static qmc_status xf_push(mgf *P, int i0, unsigned file_id)
{
    if (qmc__grow(P->a, (void **)&P->xf, &P->cap_xf, P->nxf + 1, sizeof *P->xf,
                  P->nxf))
        return oom(P);
    xf_args xa;
    TRY(xf_parse(P, i0, &xa));
    xf_entry x;
    memset(&x, 0, sizeof x);
    x.ndim = xa.ndim;
    double inst = 1.0;
    for (int d = 0; d < x.ndim; d++) {
        x.count[d] = xa.count[d];
        inst *= (double)x.count[d];
    }
    const xf_entry *par = xf_top(P);
    x.instances = inst * (par ? par->instances : 1.0);
    if (x.instances > MGF_MAX_INSTANCES)
        return fail_arg(P, i0,
                        "array of %.0f instances (with enclosing "
                        "arrays) is more than %.0f",
                        x.instances, MGF_MAX_INSTANCES);
    double pm[4][4];
    if (par)
        memcpy(pm, par->m, sizeof pm);
    else
        mat_ident(pm);
    double local[4][4];
    if (x.ndim) {
        xf_array *r = qmc__malloc(P->a, sizeof *r);
        if (!r)
            return oom(P);
        r->a = xa;
        /* instance 0: every counter 0, every power the identity */
        memcpy(r->lp, xa.pre, sizeof r->lp);
        for (int d = 0; d < x.ndim; d++)
            mat_ident(r->pw[d]);
        mat_mul(r->s[x.ndim - 1], xa.b[x.ndim - 1], pm);
        xf_suffix(r, x.ndim - 2);
        mat_mul(local, r->lp, r->s[0]);
        x.arr = r;
    } else {
        mat_mul(local, xa.pre, pm);
    }
    xf_finish(&x, local);
    x.file_id = file_id;
    x.pos = P->file->pos;
    x.line = P->file->line;
    x.at_line = P->tl[0];
    x.at_col = P->tc[0];
    P->xf[P->nxf++] = x;
    return QMC_OK;
}

/* Advance the array of the top entry: 1 = next instance (matrix
 * updated), 0 = done. Two matrix products when k0 steps; when dimension
 * d >= 1 steps, 2d + 2 more, once every count0 ... count(d-1) instances. */
static int xf_advance(mgf *P)
{
    xf_entry *x = &P->xf[P->nxf - 1];
    if (!x->ndim)
        return 0;
    xf_array *r = x->arr;
    int d = 0;
    for (; d < x->ndim; d++) {
        if (++x->k[d] < x->count[d])
            break;
        x->k[d] = 0;
    }
    if (d == x->ndim)
        return 0;
    if (d == 0) {
        mat_mul(r->lp, r->lp, r->a.g[0]);
    } else {
        mat_mul(r->pw[d], r->pw[d], r->a.g[d]);
        for (int j = 1; j < d; j++)
            mat_ident(r->pw[j]);
        memcpy(r->lp, r->a.pre, sizeof r->lp);
        xf_suffix(r, d - 1);
    }
    double local[4][4];
    mat_mul(local, r->lp, r->s[0]);
    xf_finish(x, local);
    return 1;
}

static void xf_pop(mgf *P)
{
    xf_entry *x = &P->xf[--P->nxf];
    qmc__free(P->a, x->arr);
}

static void apply_point(const xf_entry *x, const double p[3], double out[3])
{
    if (!x) {
        memcpy(out, p, 3 * sizeof(double));
        return;
    }
    for (int j = 0; j < 3; j++)
        out[j] = p[0] * x->m[0][j] + p[1] * x->m[1][j] + p[2] * x->m[2][j] +
                 x->m[3][j];
}

static void apply_normal(const xf_entry *x, const double n[3], double out[3])
{
    double t[3];
    if (!x)
        memcpy(t, n, sizeof t);
    else
        for (int j = 0; j < 3; j++)
            t[j] = n[0] * x->m[0][j] + n[1] * x->m[1][j] + n[2] * x->m[2][j];
    double l = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int j = 0; j < 3; j++)
        out[j] = l > 0 ? t[j] / l : 0.0;
}

/* ---- materials to the scene ------------------------------------------ */

/* The colour that lies farthest outside [0, 1] (or below 0 for an
 * emitter), for the warning. */
typedef struct {
    double far; /* how far outside; 0 = inside */
    const char *field;
    double x, y;   /* its chromaticity */
    double rgb[3]; /* before clipping */
} gamut_report;

/* out = the RGB of colour c with luminance v, clipped to [0, 1] (upper
 * = 0: to [0, inf)). A channel is computed as a sum of three products, so
 * a colour on the gamut's boundary (cxy .64 .33 is the red primary) comes
 * out a few ulps of the terms' magnitude to either side: within that,
 * clipping is rounding, not a gamut problem, and goes unreported. */
static void color_rgb(mgf *P, const mgf_color *c, double v, double out[3],
                      int upper, const char *field, gamut_report *rep)
{
    double m[3][3];
    qmc__rgb_matrix(P->s->opt.primaries, m);
    double XYZ[3] = {c->X / c->Y, 1.0, c->Z / c->Y};
    double raw[3], far = 0;
    for (int r = 0; r < 3; r++) {
        double t = 0, mag = 0;
        for (int j = 0; j < 3; j++) {
            t += m[r][j] * XYZ[j];
            mag += fabs(m[r][j] * XYZ[j]);
        }
        t *= v;
        double tol = 8 * DBL_EPSILON * (v * mag + (upper ? 1.0 : 0.0));
        raw[r] = t;
        if (t < 0) {
            if (-t > tol && -t > far)
                far = -t;
            t = 0;
        } else if (upper && t > 1.0) {
            if (t - 1.0 > tol && t - 1.0 > far)
                far = t - 1.0;
            t = 1.0;
        }
        out[r] = t;
    }
    if (far > rep->far) {
        double sum = c->X + c->Y + c->Z;
        rep->far = far;
        rep->field = field;
        rep->x = c->X / sum;
        rep->y = c->Y / sum;
        memcpy(rep->rgb, raw, sizeof raw);
    }
}

static qmc_status current_material(mgf *P, int argi, uint32_t *id)
{
    mgf_material *m = table_at(&P->mt, P->cur_m);
    if (m->cached_clock == m->clock && m->cached_clock) {
        *id = m->scene_id;
        return QMC_OK;
    }
    const char *name = P->cur_m ? P->mt.names[P->cur_m] : NULL;
    double rd = m->rd, td = m->td, rs = m->rs, ts = m->ts;
    double sum = rd + td + rs + ts;
    if (sum > 1.0) {
        warn_arg(P, argi,
                 "material '%s' is not physical: rd + td + rs + ts = %g > 1; "
                 "scaled down to 1",
                 name ? name : "(unnamed)", sum);
        rd /= sum, td /= sum, rs /= sum, ts /= sum;
    }
    qmc_material q;
    qmc_material_default(&q);
    gamut_report rep;
    memset(&rep, 0, sizeof rep);
    color_rgb(P, &m->rd_c, rd, q.rho_d, 1, "rd", &rep);
    color_rgb(P, &m->td_c, td, q.tau_d, 1, "td", &rep);
    color_rgb(P, &m->rs_c, rs, q.rho_s, 1, "rs", &rep);
    color_rgb(P, &m->ts_c, ts, q.tau_s, 1, "ts", &rep);
    color_rgb(P, &m->ed_c, m->ed / PI, q.emission, 0, "ed", &rep);
    if (rep.far > 0)
        warn_arg(P, argi,
                 "material '%s': the %s colour (x %.4g, y %.4g) is RGB "
                 "(%.4g, %.4g, %.4g), %.3g outside the RGB gamut; clipped",
                 name ? name : "(unnamed)", rep.field, rep.x, rep.y,
                 rep.rgb[0], rep.rgb[1], rep.rgb[2], rep.far);
    q.alpha = m->rs_a;
    q.alpha_t = m->ts_a;
    q.sides = m->sides;
    q.ior_n = m->nr;
    q.ior_k = m->ni;
    q.name = name;
    P->s->loc_file = P->file->path;
    P->s->loc_line = P->tl[argi];
    P->s->loc_col = P->tc[argi];
    qmc_status st = qmc_scene_add_material(P->s, &q, id);
    if (st == QMC_ERR_OUT_OF_MEMORY)
        return oom(P);
    if (st != QMC_OK)
        return fail_arg(P, argi, "material '%s' cannot be used (%s)",
                        name ? name : "(unnamed)", qmc_status_string(st));
    m->scene_id = *id;
    m->cached_clock = m->clock;
    return QMC_OK;
}

/* Make room for n points (and normals) and nh holes in the scratch. */
static qmc_status scratch(mgf *P, size_t n, size_t nh)
{
    size_t c = P->cap_pts;
    if (qmc__grow(P->a, (void **)&P->pts, &c, n, 3 * sizeof(double), 0))
        return oom(P);
    c = P->cap_pts;
    if (qmc__grow(P->a, (void **)&P->nrm, &c, n, 3 * sizeof(double), 0))
        return oom(P);
    P->cap_pts = c;
    if (qmc__grow(P->a, (void **)&P->holes, &P->cap_holes, nh + 1,
                  sizeof(size_t), 0))
        return oom(P);
    return QMC_OK;
}

/* Emit the polygon in P->pts / P->nrm (object space) as one element:
 * transform, reverse under mirroring, triangulate. */
static qmc_status emit(mgf *P, int argi, size_t n, size_t nholes, int has_nrm)
{
    uint32_t mid;
    TRY(current_material(P, argi, &mid));
    const xf_entry *x = xf_top(P);
    size_t total = n;
    for (size_t h = 0; h < nholes; h++)
        total += P->holes[h];
    for (size_t i = 0; i < total; i++) {
        double t[3];
        apply_point(x, P->pts + 3 * i, t);
        memcpy(P->pts + 3 * i, t, sizeof t);
        apply_normal(x, P->nrm + 3 * i, t);
        memcpy(P->nrm + 3 * i, t, sizeof t);
    }
    if (x && x->rev) {
        size_t off = 0;
        for (size_t h = 0; h <= nholes; h++) {
            size_t m = h == 0 ? n : P->holes[h - 1];
            for (size_t i = 0; i < m / 2; i++)
                for (int k = 0; k < 3; k++) {
                    double *a = P->pts + 3 * (off + i) + k;
                    double *b = P->pts + 3 * (off + m - 1 - i) + k;
                    double t = *a;
                    *a = *b;
                    *b = t;
                    a = P->nrm + 3 * (off + i) + k;
                    b = P->nrm + 3 * (off + m - 1 - i) + k;
                    t = *a;
                    *a = *b;
                    *b = t;
                }
            off += m;
        }
    }
    for (size_t i = 0; i < 3 * total; i++)
        if (!isfinite(P->pts[i]) || fabs(P->pts[i]) > 3.0e38)
            return fail_arg(P, argi,
                            "transformed coordinates overflow single "
                            "precision");
    P->s->loc_file = P->file->path;
    P->s->loc_line = P->tl[argi];
    P->s->loc_col = P->tc[argi];
    qmc_status st = qmc__scene_add_face(
        P->s, mid, P->pts, has_nrm ? P->nrm : NULL, n, P->holes, nholes);
    if (st == QMC_ERR_OUT_OF_MEMORY)
        return oom(P);
    if (st != QMC_OK)
        return fail_arg(P, argi, "face cannot be added (%s)",
                        qmc_status_string(st));
    return QMC_OK;
}

/* ---- vertices -------------------------------------------------------- */

static qmc_status get_vertex(mgf *P, int i, const mgf_vertex **v)
{
    if (i >= P->argc)
        return fail_arg(P, i, "expected a vertex name, found end of line");
    size_t k = table_find(&P->vt, P->argv[i]);
    if (!k)
        return fail_arg(P, i, "undefined vertex '%.60s'", P->argv[i]);
    *v = table_at(&P->vt, k);
    return QMC_OK;
}

static int has_normal(const mgf_vertex *v)
{
    return v->n[0] != 0 || v->n[1] != 0 || v->n[2] != 0;
}

/* ---- the named-context entities (v, c, m) ----------------------------- */

static qmc_status ctx_entity(mgf *P, mgf_table *t, size_t *cur,
                             const void *dflt, const char *kind)
{
    TRY(want_argc(P, 1, 4, "name [= [template]]"));
    if (P->argc == 1) {
        *cur = 0;
        memcpy(table_at(t, 0), dflt, t->esize);
        if (t == &P->mt)
            ((mgf_material *)table_at(t, 0))->clock = ++P->clock;
        return QMC_OK;
    }
    const char *name = P->argv[1];
    if (!is_name(name))
        return fail_arg(P, 1,
                        "expected a %s name (a letter, then visible "
                        "characters), got '%.40s'",
                        kind, name);
    size_t k = table_find(t, name);
    if (P->argc == 2) {
        if (!k)
            return fail_arg(P, 1, "undefined %s '%.60s'", kind, name);
        *cur = k;
        return QMC_OK;
    }
    if (strcmp(P->argv[2], "="))
        return fail_arg(P, 2, "expected '=', got '%.40s'", P->argv[2]);
    const void *src = dflt;
    if (P->argc == 4) {
        size_t tk = table_find(t, P->argv[3]);
        if (!tk)
            return fail_arg(P, 3, "undefined %s template '%.60s'", kind,
                            P->argv[3]);
        src = table_at(t, tk);
    }
    if (!k) {
        /* copy src first: the table may move */
        union {
            mgf_vertex v;
            mgf_color c;
            mgf_material m;
        } tmp;
        memcpy(&tmp, src, t->esize);
        k = table_add(P, t, name, &tmp);
        if (!k)
            return oom(P);
    } else if (table_at(t, k) != src) {
        memcpy(table_at(t, k), src, t->esize);
    }
    if (t == &P->mt) {
        mgf_material *m = table_at(t, k);
        m->clock = ++P->clock;
        m->cached_clock = 0;
    }
    *cur = k;
    return QMC_OK;
}

/* ---- colour ---------------------------------------------------------- */

static mgf_color *cur_color(mgf *P) { return table_at(&P->ct, P->cur_c); }

/* A colour usable for a material: positive luminance, X, Z >= 0. */
static int color_ok(const mgf_color *c)
{
    return c->Y > 0 && c->X >= 0 && c->Z >= 0 && isfinite(c->X + c->Y + c->Z);
}

/* The current colour for a material field. A colour without positive
 * luminance (cxy with y = 0, a basis spectrum) cannot give a material its
 * colour: warn and use neutral (equal-energy) white instead. */
static void use_color(mgf *P, int argi, mgf_color *dst)
{
    const mgf_color *c = cur_color(P);
    if (color_ok(c)) {
        *dst = *c;
        return;
    }
    warn_arg(P, argi,
             "colour%s%.60s%s has no positive luminance (y = 0, or a basis "
             "spectrum); neutral white used",
             P->cur_c ? " '" : "", P->cur_c ? P->ct.names[P->cur_c] : "",
             P->cur_c ? "'" : "");
    dst->X = dst->Y = dst->Z = 1.0;
}

static qmc_status e_cxy(mgf *P)
{
    TRY(want_argc(P, 3, 3, "cxy x y"));
    double x, y;
    TRY(get_num(P, 1, "chromaticity x", &x));
    TRY(get_num(P, 2, "chromaticity y", &y));
    if (x < 0 || y < 0 || x + y > 1)
        return fail_arg(P, 1,
                        "illegal chromaticity (%g, %g): need x >= 0, "
                        "y >= 0, x + y <= 1",
                        x, y);
    mgf_color *c = cur_color(P);
    c->X = x;
    c->Y = y;
    c->Z = 1.0 - x - y;
    return QMC_OK;
}

static qmc_status e_cspec(mgf *P)
{
    TRY(want_argc(P, 5, -1, "cspec lmin lmax v1 v2 ..."));
    double lo, hi;
    TRY(get_num(P, 1, "minimum wavelength in nm", &lo));
    TRY(get_num(P, 2, "maximum wavelength in nm", &hi));
    if (!(lo < hi) || lo <= 0)
        return fail_arg(P, 2, "need 0 < lmin < lmax, got %g %g", lo, hi);
    size_t n = (size_t)P->argc - 3;
    double v[MGF_MAXARGS];
    for (size_t i = 0; i < n; i++)
        TRY(get_num(P, (int)(3 + i), "spectral value", &v[i]));
    double XYZ[3];
    qmc__spectrum_xyz(v, n, lo, hi, XYZ);
    mgf_color *c = cur_color(P);
    c->X = XYZ[0];
    c->Y = XYZ[1];
    c->Z = XYZ[2];
    return QMC_OK;
}

static qmc_status e_cct(mgf *P)
{
    TRY(want_argc(P, 2, 2, "cct temperature"));
    double T;
    TRY(get_num(P, 1, "temperature in kelvin", &T));
    if (T < 1000 || T > 1e6)
        return fail_arg(P, 1, "colour temperature %g K outside 1000..1e6 K", T);
    double x, y;
    if (qmc_cct_to_xy(T, &x, &y) != QMC_OK)
        return fail_arg(P, 1, "colour temperature %g K cannot be converted", T);
    mgf_color *c = cur_color(P);
    c->X = x / y;
    c->Y = 1.0;
    c->Z = (1.0 - x - y) / y;
    return QMC_OK;
}

static qmc_status e_cmix(mgf *P)
{
    if (P->argc < 3 || P->argc % 2 == 0)
        return fail_arg(P, P->argc < 3 ? P->argc : P->argc - 1,
                        "expected 'cmix w1 c1 [w2 c2 ...]' (pairs of weight "
                        "and colour name)");
    double X = 0, Y = 0, Z = 0;
    for (int i = 1; i < P->argc; i += 2) {
        double w;
        TRY(get_num(P, i, "mixing weight", &w));
        size_t k = table_find(&P->ct, P->argv[i + 1]);
        if (!k)
            return fail_arg(P, i + 1, "undefined colour '%.60s'",
                            P->argv[i + 1]);
        const mgf_color *c = table_at(&P->ct, k);
        if (!color_ok(c)) {
            warn_arg(P, i + 1,
                     "colour '%.60s' has no positive luminance (y = 0, or a "
                     "basis spectrum); mixed as neutral white",
                     P->argv[i + 1]);
            X += w;
            Z += w;
        } else {
            X += w * c->X / c->Y;
            Z += w * c->Z / c->Y;
        }
        Y += w;
    }
    mgf_color r = {X, Y, Z};
    if (!color_ok(&r))
        return fail_arg(P, 1,
                        "colour mix has no positive luminance or "
                        "lies outside the chromaticity diagram");
    *cur_color(P) = r;
    return QMC_OK;
}

/* ---- material fields ------------------------------------------------- */

static mgf_material *cur_mat(mgf *P)
{
    mgf_material *m = table_at(&P->mt, P->cur_m);
    m->clock = ++P->clock;
    return m;
}

static qmc_status get_frac(mgf *P, int i, const char *what, double *v)
{
    TRY(get_num(P, i, what, v));
    if (*v < 0 || *v > 1)
        return fail_arg(P, i, "%s must lie in [0, 1], got %g", what, *v);
    return QMC_OK;
}

static qmc_status e_matfield(mgf *P, const char *kw)
{
    if (!strcmp(kw, "sides")) {
        TRY(want_argc(P, 2, 2, "sides 1|2"));
        long n;
        TRY(get_int(P, 1, "number of sides", &n));
        if (n != 1 && n != 2)
            return fail_arg(P, 1, "sides must be 1 or 2, got %ld", n);
        cur_mat(P)->sides = (int)n;
    } else if (!strcmp(kw, "ir")) {
        TRY(want_argc(P, 3, 3, "ir n k"));
        double n, k;
        TRY(get_num(P, 1, "real part of the refractive index", &n));
        TRY(get_num(P, 2, "imaginary part of the refractive index", &k));
        if (n <= 0)
            return fail_arg(P, 1, "refractive index must be > 0, got %g", n);
        if (k < 0)
            return fail_arg(P, 2, "extinction k must be >= 0, got %g", k);
        mgf_material *m = cur_mat(P);
        m->nr = n;
        m->ni = k;
    } else if (!strcmp(kw, "rs") || !strcmp(kw, "ts")) {
        TRY(want_argc(P, 3, 3,
                      kw[0] == 'r' ? "rs reflectance alpha"
                                   : "ts transmittance alpha"));
        double v, a;
        TRY(get_frac(P, 1,
                     kw[0] == 'r' ? "specular reflectance"
                                  : "specular transmittance",
                     &v));
        TRY(get_num(P, 2, "roughness alpha", &a));
        if (a < 0)
            return fail_arg(P, 2, "roughness must be >= 0, got %g", a);
        mgf_color c;
        use_color(P, 0, &c);
        mgf_material *m = cur_mat(P);
        if (kw[0] == 'r') {
            m->rs = v, m->rs_a = a, m->rs_c = c;
        } else {
            m->ts = v, m->ts_a = a, m->ts_c = c;
        }
    } else {
        TRY(want_argc(P, 2, 2,
                      kw[0] == 'r'   ? "rd reflectance"
                      : kw[0] == 't' ? "td transmittance"
                                     : "ed emittance"));
        double v;
        mgf_material *m;
        mgf_color c;
        if (kw[0] == 'e') {
            TRY(get_num(P, 1, "emittance in lm/m2", &v));
            if (v < 0)
                return fail_arg(P, 1, "emittance must be >= 0, got %g", v);
            use_color(P, 0, &c);
            m = cur_mat(P);
            m->ed = v, m->ed_c = c;
        } else {
            TRY(get_frac(P, 1,
                         kw[0] == 'r' ? "diffuse reflectance"
                                      : "diffuse transmittance",
                         &v));
            use_color(P, 0, &c);
            m = cur_mat(P);
            if (kw[0] == 'r')
                m->rd = v, m->rd_c = c;
            else
                m->td = v, m->td_c = c;
        }
    }
    return QMC_OK;
}

/* ---- faces ----------------------------------------------------------- */

static qmc_status e_face(mgf *P, int holes_allowed)
{
    if (P->argc < 4)
        return fail_arg(P, P->argc, "a face needs at least 3 vertices, got %d",
                        P->argc - 1);
    TRY(scratch(P, (size_t)P->argc, (size_t)P->argc));
    size_t n = 0, nh = 0, loop = 0;
    int all_n = 1;
    int loop_start_arg = 1;
    for (int i = 1; i <= P->argc; i++) {
        if (i == P->argc || (holes_allowed && !strcmp(P->argv[i], "-"))) {
            size_t cnt = n - loop;
            if (cnt < 3)
                return fail_arg(P, i == P->argc ? loop_start_arg : i,
                                "a face loop needs at least 3 vertices, "
                                "got %zu",
                                cnt);
            if (loop > 0)
                P->holes[nh++] = cnt;
            loop = n;
            loop_start_arg = i + 1;
            continue;
        }
        const mgf_vertex *v;
        TRY(get_vertex(P, i, &v));
        memcpy(P->pts + 3 * n, v->p, 3 * sizeof(double));
        memcpy(P->nrm + 3 * n, v->n, 3 * sizeof(double));
        if (!has_normal(v))
            all_n = 0;
        n++;
    }
    size_t outer = n;
    for (size_t h = 0; h < nh; h++)
        outer -= P->holes[h];
    return emit(P, 0, outer, nh, all_n);
}

/* ---- curved primitives ----------------------------------------------- */

static unsigned divisions(mgf *P, double r)
{
    const xf_entry *x = xf_top(P);
    double rw = fabs(r) * (x ? x->scale : 1.0);
    double tol = P->s->opt.tolerance;
    if (!(tol > 0))
        return P->s->opt.quarter_divisions;
    if (tol >= rw)
        return 1;
    double th = 2.0 * acos(1.0 - tol / rw);
    double q = ceil((PI / 2) / th);
    if (!(q >= 1))
        q = 1;
    if (q > 1024)
        q = 1024;
    return (unsigned)q;
}

/* Orthonormal u, w with u x w = a (a unit). */
static void basis(const double a[3], double u[3], double w[3])
{
    double t[3] = {0, 0, 0};
    int m = fabs(a[0]) < fabs(a[1]) ? (fabs(a[0]) < fabs(a[2]) ? 0 : 2)
                                    : (fabs(a[1]) < fabs(a[2]) ? 1 : 2);
    t[m] = 1;
    /* u = normalize(t - (t.a) a) */
    double d = t[0] * a[0] + t[1] * a[1] + t[2] * a[2];
    for (int k = 0; k < 3; k++)
        u[k] = t[k] - d * a[k];
    double l = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int k = 0; k < 3; k++)
        u[k] /= l;
    w[0] = a[1] * u[2] - a[2] * u[1];
    w[1] = a[2] * u[0] - a[0] * u[2];
    w[2] = a[0] * u[1] - a[1] * u[0];
}

/* Ring point: c + r (cos f u + sin f w) + h a, for segment j of nseg. */
static void ring_pt(const double c[3], const double u[3], const double w[3],
                    const double a[3], double r, double h, unsigned j,
                    unsigned nseg, double out[3])
{
    double f = 2.0 * PI * (double)(j % nseg) / (double)nseg;
    double cs = cos(f), sn = sin(f);
    for (int k = 0; k < 3; k++)
        out[k] = c[k] + r * (cs * u[k] + sn * w[k]) + h * a[k];
}

/* One quad (or triangle when two corners coincide) as an element with
 * normals; the four points/normals are already in P->pts/P->nrm. */
static qmc_status quad(mgf *P, int inward)
{
    if (inward) {
        for (int k = 0; k < 3; k++) {
            double t = P->pts[3 + k];
            P->pts[3 + k] = P->pts[9 + k];
            P->pts[9 + k] = t;
            t = P->nrm[3 + k];
            P->nrm[3 + k] = P->nrm[9 + k];
            P->nrm[9 + k] = t;
        }
        for (int i = 0; i < 12; i++)
            P->nrm[i] = -P->nrm[i];
    }
    return emit(P, 0, 4, 0, 1);
}

/* A cone band from circle (c1, r1) to (c2, r2) around unit axis a
 * (pointing from c1 to c2), radii >= 0, nseg segments. */
static qmc_status cone_band(mgf *P, const double c1[3], double r1,
                            const double c2[3], double r2, const double a[3],
                            unsigned nseg, int inward)
{
    double u[3], w[3];
    basis(a, u, w);
    double L = 0;
    for (int k = 0; k < 3; k++)
        L += (c2[k] - c1[k]) * a[k];
    TRY(scratch(P, 4, 0));
    for (unsigned j = 0; j < nseg; j++) {
        double *p = P->pts, *n = P->nrm;
        ring_pt(c1, u, w, a, r1, 0, j, nseg, p);
        ring_pt(c1, u, w, a, r1, 0, j + 1, nseg, p + 3);
        ring_pt(c2, u, w, a, r2, 0, j + 1, nseg, p + 6);
        ring_pt(c2, u, w, a, r2, 0, j, nseg, p + 9);
        unsigned js[4] = {j, j + 1, j + 1, j};
        for (int q = 0; q < 4; q++) {
            double zero[3] = {0, 0, 0};
            double rad[3];
            ring_pt(zero, u, w, a, 1.0, 0, js[q], nseg, rad);
            for (int k = 0; k < 3; k++)
                n[3 * q + k] = rad[k] * L + a[k] * (r1 - r2);
        }
        TRY(quad(P, inward));
    }
    return QMC_OK;
}

static qmc_status e_cone_like(mgf *P, int is_cyl)
{
    if (is_cyl)
        TRY(want_argc(P, 4, 4, "cyl v1 radius v2"));
    else
        TRY(want_argc(P, 5, 5, "cone v1 radius1 v2 radius2"));
    const mgf_vertex *v1, *v2;
    double r1, r2;
    TRY(get_vertex(P, 1, &v1));
    TRY(get_num(P, 2, "radius", &r1));
    TRY(get_vertex(P, 3, &v2));
    if (is_cyl)
        r2 = r1;
    else
        TRY(get_num(P, 4, "radius", &r2));
    if (r1 == 0 && r2 == 0)
        return fail_arg(P, 2, "both radii are 0");
    if ((r1 < 0 && r2 > 0) || (r1 > 0 && r2 < 0))
        return fail_arg(P, 2, "radii of mixed sign (%g, %g)", r1, r2);
    if (is_cyl && r1 == 0)
        return fail_arg(P, 2, "cylinder radius is 0");
    double a[3], L = 0;
    for (int k = 0; k < 3; k++) {
        a[k] = v2->p[k] - v1->p[k];
        L += a[k] * a[k];
    }
    L = sqrt(L);
    if (!(L > 0))
        return fail_arg(P, 3,
                        "axis has zero length (use ring for a flat "
                        "annulus)");
    for (int k = 0; k < 3; k++)
        a[k] /= L;
    int inward = r1 < 0 || r2 < 0;
    double p1[3], p2[3];
    memcpy(p1, v1->p, sizeof p1);
    memcpy(p2, v2->p, sizeof p2);
    unsigned nq = divisions(P, fmax(fabs(r1), fabs(r2)));
    return cone_band(P, p1, fabs(r1), p2, fabs(r2), a, 4 * nq, inward);
}

static qmc_status e_sph(mgf *P)
{
    TRY(want_argc(P, 3, 3, "sph vcenter radius"));
    const mgf_vertex *vc;
    double r;
    TRY(get_vertex(P, 1, &vc));
    TRY(get_num(P, 2, "radius", &r));
    if (r == 0)
        return fail_arg(P, 2, "sphere radius is 0");
    unsigned nq = divisions(P, r);
    double c[3];
    memcpy(c, vc->p, sizeof c);
    double ar = fabs(r);
    double a[3] = {0, 0, 1};
    /* 2 nq bands from the north pole (+z) to the south pole, as cones
     * running downwards: the band's axis is -z so that the outward
     * orientation of cone_band applies. */
    double down[3] = {0, 0, -1};
    (void)a;
    unsigned nb = 2 * nq;
    for (unsigned i = 0; i < nb; i++) {
        double t1 = PI * (double)i / nb, t2 = PI * (double)(i + 1) / nb;
        double c1[3], c2[3];
        memcpy(c1, c, sizeof c1);
        memcpy(c2, c, sizeof c2);
        c1[2] += ar * cos(t1);
        c2[2] += ar * cos(t2);
        double r1 = i == 0 ? 0.0 : ar * sin(t1);
        double r2 = i + 1 == nb ? 0.0 : ar * sin(t2);
        /* normals: radial from the centre, computed per corner */
        double u[3], w[3];
        basis(down, u, w);
        unsigned nseg = 4 * nq;
        TRY(scratch(P, 4, 0));
        for (unsigned j = 0; j < nseg; j++) {
            double *p = P->pts, *n = P->nrm;
            ring_pt(c1, u, w, down, r1, 0, j, nseg, p);
            ring_pt(c1, u, w, down, r1, 0, j + 1, nseg, p + 3);
            ring_pt(c2, u, w, down, r2, 0, j + 1, nseg, p + 6);
            ring_pt(c2, u, w, down, r2, 0, j, nseg, p + 9);
            for (int q = 0; q < 4; q++) {
                for (int k = 0; k < 3; k++)
                    n[3 * q + k] = p[3 * q + k] - c[k];
            }
            TRY(quad(P, r < 0));
        }
    }
    return QMC_OK;
}

/* The common part of ring and torus: centre vertex with a normal, two
 * radii, the unit axis. */
static qmc_status axis_args(mgf *P, const char *usage, const char *what,
                            const mgf_vertex **vc, double *r0, double *r1,
                            double a[3])
{
    TRY(want_argc(P, 4, 4, usage));
    TRY(get_vertex(P, 1, vc));
    TRY(get_num(P, 2, "inner radius", r0));
    TRY(get_num(P, 3, "outer radius", r1));
    if (!has_normal(*vc))
        return fail_arg(P, 1, "%s centre vertex '%.60s' has no normal", what,
                        P->argv[1]);
    double l = 0;
    for (int k = 0; k < 3; k++)
        l += (*vc)->n[k] * (*vc)->n[k];
    l = sqrt(l);
    for (int k = 0; k < 3; k++)
        a[k] = (*vc)->n[k] / l;
    return QMC_OK;
}

static qmc_status e_ring(mgf *P)
{
    const mgf_vertex *vc;
    double r0, r1, a[3];
    TRY(axis_args(P, "ring vcenter rmin rmax", "ring", &vc, &r0, &r1, a));
    if (r0 < 0 || !(r0 < r1))
        return fail_arg(P, 2, "need 0 <= rmin < rmax, got %g %g", r0, r1);
    double u[3], w[3], c[3];
    basis(a, u, w);
    memcpy(c, vc->p, sizeof c);
    unsigned nseg = 4 * divisions(P, r1);
    TRY(scratch(P, 4, 0));
    for (unsigned j = 0; j < nseg; j++) {
        double *p = P->pts, *n = P->nrm;
        ring_pt(c, u, w, a, r0, 0, j, nseg, p);
        ring_pt(c, u, w, a, r1, 0, j, nseg, p + 3);
        ring_pt(c, u, w, a, r1, 0, j + 1, nseg, p + 6);
        ring_pt(c, u, w, a, r0, 0, j + 1, nseg, p + 9);
        for (int q = 0; q < 4; q++)
            memcpy(n + 3 * q, a, sizeof a);
        TRY(emit(P, 0, 4, 0, 1));
    }
    return QMC_OK;
}

static qmc_status e_torus(mgf *P)
{
    const mgf_vertex *vc;
    double r0, r1, a[3];
    TRY(axis_args(P, "torus vcenter rmin rmax", "torus", &vc, &r0, &r1, a));
    int inward = 0;
    if (r1 < 0 && r0 <= 0) {
        inward = 1;
        r0 = -r0;
        r1 = -r1;
    }
    if (r0 < 0 || !(r0 < r1))
        return fail_arg(P, 2,
                        "need 0 <= rmin < rmax (or both negative for an "
                        "inward torus), got %s %s",
                        P->argv[2], P->argv[3]);
    double u[3], w[3], c[3];
    basis(a, u, w);
    memcpy(c, vc->p, sizeof c);
    double rt = 0.5 * (r1 - r0), R = 0.5 * (r0 + r1);
    unsigned nseg = 4 * divisions(P, r1);
    unsigned ntube = 4 * divisions(P, rt);
    TRY(scratch(P, 4, 0));
    for (unsigned i = 0; i < ntube; i++) {
        for (unsigned j = 0; j < nseg; j++) {
            unsigned is[4] = {i, i, i + 1, i + 1};
            unsigned js[4] = {j, j + 1, j + 1, j};
            for (int q = 0; q < 4; q++) {
                double psi = 2 * PI * (double)(is[q] % ntube) / ntube;
                double rad[3], zero[3] = {0, 0, 0};
                ring_pt(zero, u, w, a, 1.0, 0, js[q], nseg, rad);
                double cp = cos(psi), sp = sin(psi);
                for (int k = 0; k < 3; k++) {
                    P->pts[3 * q + k] =
                        c[k] + (R + rt * cp) * rad[k] + rt * sp * a[k];
                    P->nrm[3 * q + k] = cp * rad[k] + sp * a[k];
                }
            }
            TRY(quad(P, inward));
        }
    }
    return QMC_OK;
}

static qmc_status e_prism(mgf *P)
{
    if (P->argc < 5)
        return fail_arg(P, P->argc,
                        "expected 'prism v1 v2 v3 ... length' (at least 3 "
                        "vertices)");
    int nv = P->argc - 2;
    double len;
    TRY(get_num(P, P->argc - 1, "prism length", &len));
    if (len == 0)
        return fail_arg(P, P->argc - 1, "prism length is 0");
    TRY(scratch(P, (size_t)nv + 4, 1));
    /* keep the base in a separate buffer: emit() overwrites P->pts */
    size_t bytes = (size_t)nv * 6 * sizeof(double);
    double *base = qmc__malloc(P->a, bytes);
    if (!base)
        return oom(P);
    double *bn = base + 3 * nv;
    double nn[3] = {0, 0, 0};
    qmc_status st = QMC_OK;
    for (int i = 0; i < nv; i++) {
        const mgf_vertex *v;
        st = get_vertex(P, 1 + i, &v);
        if (st != QMC_OK)
            goto done;
        memcpy(base + 3 * i, v->p, 3 * sizeof(double));
        memcpy(bn + 3 * i, v->n, 3 * sizeof(double));
    }
    for (int i = 0; i < nv; i++) {
        const double *a = base + 3 * i, *b = base + 3 * ((i + 1) % nv);
        nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    double l = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
    if (!(l > 0)) {
        st = fail_arg(P, 1, "prism base polygon has zero area");
        goto done;
    }
    double off[3];
    for (int k = 0; k < 3; k++)
        off[k] = -len * nn[k] / l;
    /* base face, as given */
    memcpy(P->pts, base, 3 * (size_t)nv * sizeof(double));
    memset(P->nrm, 0, 3 * (size_t)nv * sizeof(double));
    st = emit(P, 0, (size_t)nv, 0, 0);
    if (st != QMC_OK)
        goto done;
    /* far face, reversed */
    for (int i = 0; i < nv; i++)
        for (int k = 0; k < 3; k++)
            P->pts[3 * i + k] = base[3 * (nv - 1 - i) + k] + off[k];
    memset(P->nrm, 0, 3 * (size_t)nv * sizeof(double));
    st = emit(P, 0, (size_t)nv, 0, 0);
    if (st != QMC_OK)
        goto done;
    for (int i = 0; i < nv; i++) {
        int j = (i + 1) % nv;
        int nrm_ok =
            (bn[3 * i] != 0 || bn[3 * i + 1] != 0 || bn[3 * i + 2] != 0) &&
            (bn[3 * j] != 0 || bn[3 * j + 1] != 0 || bn[3 * j + 2] != 0);
        int idx[4] = {i, i, j, j};
        int top[4] = {0, 1, 1, 0};
        for (int q = 0; q < 4; q++)
            for (int k = 0; k < 3; k++) {
                P->pts[3 * q + k] = base[3 * idx[q] + k] + top[q] * off[k];
                P->nrm[3 * q + k] = bn[3 * idx[q] + k];
            }
        st = emit(P, 0, 4, 0, nrm_ok);
        if (st != QMC_OK)
            goto done;
    }
done:
    qmc__free(P->a, base);
    return st;
}

/* ---- files and includes ---------------------------------------------- */

static qmc_status load_file(mgf *P, const char *path, const char *text,
                            size_t len, int argi);
static qmc_status parse_file(mgf *P);

/* One more unit of work (a line read, or an include instance) against
 * max_entities; line:col is where an overrun is reported. */
static qmc_status count_entity(mgf *P, unsigned long line, unsigned long col)
{
    if (P->s->opt.max_entities && ++P->entities > P->s->opt.max_entities)
        return fail_at(P, QMC_ERR_RANGE, line, col,
                       "more than %zu entities (array instances and "
                       "includes counted): max_entities reached",
                       P->s->opt.max_entities);
    return QMC_OK;
}

/* The directory of base joined with rel, "." and "dir/.." folded
 * (leading ".." kept). */
static char *join_path(mgf *P, const char *base, const char *rel)
{
    size_t dl = 0;
    if (rel[0] != '/' && base) {
        const char *sl = strrchr(base, '/');
        if (sl)
            dl = (size_t)(sl - base) + 1;
    }
    size_t rl = strlen(rel);
    char *in = qmc__malloc(P->a, 2 * (dl + rl + 2));
    if (!in)
        return NULL;
    char *out = in + dl + rl + 2;
    memcpy(in, base, dl);
    memcpy(in + dl, rel, rl + 1);
    size_t w = 0, kept = 0; /* kept: folding-eligible components in out */
    const char *r = in;
    int absolute = in[0] == '/';
    if (absolute)
        out[w++] = '/';
    while (*r) {
        while (*r == '/')
            r++;
        if (!*r)
            break;
        const char *e = strchr(r, '/');
        size_t n = e ? (size_t)(e - r) : strlen(r);
        if (n == 1 && r[0] == '.') {
            /* skip */
        } else if (n == 2 && r[0] == '.' && r[1] == '.' && kept > 0) {
            /* remove the last component and its separator */
            if (w > 0 && out[w - 1] == '/' && w > (size_t)absolute)
                w--;
            while (w > (size_t)absolute && out[w - 1] != '/')
                w--;
            kept--;
        } else {
            if (w > (size_t)absolute && out[w - 1] != '/')
                out[w++] = '/';
            memcpy(out + w, r, n);
            w += n;
            out[w++] = '/';
            if (!(n == 2 && r[0] == '.' && r[1] == '.'))
                kept++;
        }
        r += n;
    }
    if (w > (size_t)absolute && out[w - 1] == '/')
        w--;
    if (w == 0)
        out[w++] = '.';
    out[w] = 0;
    memmove(in, out, w + 1);
    return in;
}

static qmc_status e_include(mgf *P)
{
    TRY(want_argc(P, 2, -1, "i path [transform]"));
    if (P->s->opt.no_includes)
        return fail_arg(P, 0, "includes are disabled (no_includes option)");
    const char *rel = P->argv[1];
    if (rel[0] == '/' || (rel[0] && rel[1] == ':') || rel[0] == '\\')
        warn_arg(P, 1,
                 "absolute include path '%.60s' (MGF allows relative paths "
                 "only)",
                 rel);
    char *path = join_path(P, P->file->path, rel);
    if (!path)
        return oom(P);
    /* include cycles: the same file already open */
    for (const mgf_file *f = P->file; f; f = f->parent)
        if (!strcmp(f->path, path)) {
            qmc__free(P->a, path);
            return fail_arg(P, 1,
                            "include cycle: '%.60s' is already being "
                            "read",
                            rel);
        }
    if (P->depth >= P->s->opt.max_include_depth) {
        qmc__free(P->a, path);
        return fail_arg(P, 1, "includes nested more than %u deep",
                        P->s->opt.max_include_depth);
    }
    qmc_status st = QMC_OK;
    int pushed = 0;
    if (P->argc > 2) {
        st = xf_push(P, 2, 0);
        if (st != QMC_OK)
            goto out;
        pushed = 1;
    }
    /* keep the line's position for messages: load_file replaces argv */
    unsigned long l0 = P->tl[0], c0 = P->tc[0], l1 = P->tl[1], c1 = P->tc[1];
    for (int first = 1;; first = 0) {
        /* an instance of an empty file reads no line, yet costs a read:
         * count each instance after the first (the first is the i line) */
        if (!first) {
            st = count_entity(P, l0, c0);
            if (st != QMC_OK)
                goto out;
        }
        P->tl[1] = l1;
        P->tc[1] = c1;
        P->argc = 2;
        st = load_file(P, path, NULL, 0, 1);
        if (st != QMC_OK || !pushed || !xf_advance(P))
            break;
    }
out:
    if (pushed && st == QMC_OK)
        xf_pop(P);
    qmc__free(P->a, path);
    return st;
}

static qmc_status e_ies(mgf *P)
{
    TRY(want_argc(P, 2, -1, "ies path [-m multiplier] [transform]"));
    int i = 2;
    if (P->argc > 2 && !strcmp(P->argv[2], "-m")) {
        double m;
        TRY(get_num(P, 3, "candela multiplier", &m));
        i = 4;
    }
    if (i < P->argc) {
        /* validate the transform without keeping it */
        xf_args xa;
        TRY(xf_parse(P, i, &xa));
    }
    warn_arg(P, 0, "ies luminaire '%.60s' not supported; ignored", P->argv[1]);
    return QMC_OK;
}

static qmc_status e_xf(mgf *P)
{
    if (P->argc > 1)
        return xf_push(P, 1, P->file->id);
    if (P->nxf <= P->file->xf_depth0)
        return fail_arg(P, 0, "xf end without a matching xf in this file");
    xf_entry *x = &P->xf[P->nxf - 1];
    if (x->ndim && xf_advance(P)) {
        P->file->pos = x->pos;
        P->file->line = x->line;
        return QMC_OK;
    }
    xf_pop(P);
    return QMC_OK;
}

static qmc_status e_obj(mgf *P)
{
    if (P->argc > 2)
        return fail_arg(P, 2, "too many arguments: expected 'o [name]'");
    if (P->argc == 2) {
        /* kept so that an o left open is reported where it opened */
        if (qmc__grow(P->a, (void **)&P->obj_at, &P->cap_obj,
                      P->obj_depth + 1, sizeof *P->obj_at, P->obj_depth))
            return oom(P);
        P->obj_at[P->obj_depth][0] = P->tl[0];
        P->obj_at[P->obj_depth][1] = P->tc[0];
        P->obj_depth++;
        return QMC_OK;
    }
    if (P->obj_depth <= P->file->obj_depth0)
        return fail_arg(P, 0, "o end without a matching o in this file");
    P->obj_depth--;
    return QMC_OK;
}

static qmc_status e_vfield(mgf *P, int is_n)
{
    TRY(want_argc(P, 4, 4, is_n ? "n dx dy dz" : "p x y z"));
    mgf_vertex *v = table_at(&P->vt, P->cur_v);
    double t[3];
    for (int k = 0; k < 3; k++)
        TRY(get_num(P, 1 + k, is_n ? "normal component" : "coordinate", &t[k]));
    memcpy(is_n ? v->n : v->p, t, sizeof t);
    return QMC_OK;
}

static qmc_status entity(mgf *P)
{
    const char *kw = P->argv[0];
    static const mgf_vertex vdef = {{0, 0, 0}, {0, 0, 0}};
    static const mgf_color cdef = {1.0, 1.0, 1.0};
    switch (kw[0]) {
    case '#':
        if (!kw[1])
            return QMC_OK;
        break;
    case 'c':
        if (!kw[1]) {
            qmc_status st = ctx_entity(P, &P->ct, &P->cur_c, &cdef, "colour");
            return st;
        }
        if (!strcmp(kw, "cxy"))
            return e_cxy(P);
        if (!strcmp(kw, "cspec"))
            return e_cspec(P);
        if (!strcmp(kw, "cct"))
            return e_cct(P);
        if (!strcmp(kw, "cmix"))
            return e_cmix(P);
        if (!strcmp(kw, "cyl"))
            return e_cone_like(P, 1);
        if (!strcmp(kw, "cone"))
            return e_cone_like(P, 0);
        break;
    case 'm':
        if (!kw[1]) {
            mgf_material mdef;
            memset(&mdef, 0, sizeof mdef);
            mdef.sides = 2;
            mdef.nr = 1.0;
            mdef.rd_c = mdef.td_c = mdef.ed_c = mdef.rs_c = mdef.ts_c = cdef;
            return ctx_entity(P, &P->mt, &P->cur_m, &mdef, "material");
        }
        break;
    case 'v':
        if (!kw[1])
            return ctx_entity(P, &P->vt, &P->cur_v, &vdef, "vertex");
        break;
    case 'p':
        if (!kw[1])
            return e_vfield(P, 0);
        if (!strcmp(kw, "prism"))
            return e_prism(P);
        break;
    case 'n':
        if (!kw[1])
            return e_vfield(P, 1);
        break;
    case 'f':
        if (!kw[1])
            return e_face(P, 0);
        if (!strcmp(kw, "fh"))
            return e_face(P, 1);
        break;
    case 'o':
        if (!kw[1])
            return e_obj(P);
        break;
    case 'x':
        if (!strcmp(kw, "xf"))
            return e_xf(P);
        break;
    case 'i':
        if (!kw[1])
            return e_include(P);
        if (!strcmp(kw, "ir"))
            return e_matfield(P, kw);
        if (!strcmp(kw, "ies"))
            return e_ies(P);
        break;
    case 's':
        if (!strcmp(kw, "sides"))
            return e_matfield(P, kw);
        if (!strcmp(kw, "sph"))
            return e_sph(P);
        break;
    case 'r':
        if (!strcmp(kw, "rd") || !strcmp(kw, "rs"))
            return e_matfield(P, kw);
        if (!strcmp(kw, "ring"))
            return e_ring(P);
        break;
    case 't':
        if (!strcmp(kw, "td") || !strcmp(kw, "ts"))
            return e_matfield(P, kw);
        if (!strcmp(kw, "torus"))
            return e_torus(P);
        break;
    case 'e':
        if (!strcmp(kw, "ed"))
            return e_matfield(P, kw);
        break;
    default:
        break;
    }
    if (P->s->opt.strict)
        return fail_arg(P, 0, "unknown entity '%.40s'", kw);
    warn_arg(P, 0, "unknown entity '%.40s' ignored", kw);
    return QMC_OK;
}

static qmc_status parse_file(mgf *P)
{
    for (;;) {
        qmc_status st = QMC_OK;
        int r = read_line(P, &st);
        if (r < 0)
            return st;
        if (r == 0)
            break;
        TRY(count_entity(P, P->tl[0], P->tc[0]));
        st = entity(P);
        if (st != QMC_OK)
            return st;
    }
    mgf_file *F = P->file;
    if (P->nxf > F->xf_depth0) {
        const xf_entry *x = &P->xf[P->nxf - 1];
        return fail_at(P, QMC_ERR_PARSE, x->at_line, x->at_col,
                       "xf not closed before the end of the file");
    }
    if (P->obj_depth > F->obj_depth0) {
        const unsigned long *at = P->obj_at[P->obj_depth - 1];
        warn_file(P, at[0], at[1], "o not closed before the end of the file");
        P->obj_depth = F->obj_depth0;
    }
    return QMC_OK;
}

/* Read and parse one file (text NULL: from disk). argi: the include's
 * argument on the including line, for I/O errors (-1 = top level). */
static qmc_status load_file(mgf *P, const char *path, const char *text,
                            size_t len, int argi)
{
    mgf_file F;
    memset(&F, 0, sizeof F);
    size_t pl = strlen(path);
    F.path = qmc__malloc(P->a, pl + 1);
    if (!F.path)
        return oom(P);
    memcpy(F.path, path, pl + 1);
    if (text) {
        F.buf = text;
        F.len = len;
    } else {
        qmc_status st =
            qmc__read_file(P->a, path, MGF_MAX_FILE, &F.owned, &F.len);
        if (st != QMC_OK) {
            const char *why = st == QMC_ERR_RANGE ? "is larger than 1 GiB"
                                                  : "cannot be opened or read";
            qmc__free(P->a, F.path);
            if (st == QMC_ERR_OUT_OF_MEMORY)
                return oom(P);
            if (argi >= 0)
                return fail_at(P, QMC_ERR_IO, P->tl[argi], P->tc[argi],
                               "include file '%.100s' %s", path, why);
            return qmc__error_set(P->err, QMC_ERR_IO, path, 0, 0, "file %s",
                                  why);
        }
        F.buf = F.owned;
    }
    F.line = 1;
    F.parent = P->file;
    F.id = ++P->next_id;
    F.inc_line = argi >= 0 ? P->tl[argi] : 0;
    F.xf_depth0 = P->nxf;
    F.obj_depth0 = P->obj_depth;
    P->file = &F;
    P->depth++;
    qmc_status st = parse_file(P);
    P->depth--;
    /* on error, keep the innermost location (already in err); unwind the
     * transforms this file pushed */
    while (P->nxf > F.xf_depth0)
        xf_pop(P);
    P->file = F.parent;
    qmc__free(P->a, F.owned);
    qmc__free(P->a, F.path);
    return st;
}

static qmc_status load(qmc_scene **out, const char *path, const char *text,
                       size_t len, const qmc_scene_options *opt,
                       qmc_error_info *err)
{
    qmc_scene *s = NULL;
    qmc_status st = qmc__load_begin(out, path, opt, err, &s);
    if (st != QMC_OK)
        return st;
    if (s->opt.scale != 1.0) {
        /* MGF's unit is the metre (its specification); xf -s scales */
        qmc_scene_destroy(s);
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, path, 0, 0,
                              "options.scale applies to OBJ and PLY only: "
                              "MGF lengths are metres");
    }
    mgf *P = qmc__calloc(&s->alloc, 1, sizeof *P);
    if (!P) {
        qmc_scene_destroy(s);
        return qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, path, 0, 0,
                              "out of memory");
    }
    P->s = s;
    P->a = &s->alloc;
    P->err = err;
    mgf_vertex vdef = {{0, 0, 0}, {0, 0, 0}};
    mgf_color cdef = {1.0, 1.0, 1.0};
    mgf_material mdef;
    memset(&mdef, 0, sizeof mdef);
    mdef.sides = 2;
    mdef.nr = 1.0;
    mdef.rd_c = mdef.td_c = mdef.ed_c = mdef.rs_c = mdef.ts_c = cdef;
    mdef.clock = 1;
    P->clock = 1;
    if (table_init(P, &P->vt, sizeof(mgf_vertex), &vdef) ||
        table_init(P, &P->ct, sizeof(mgf_color), &cdef) ||
        table_init(P, &P->mt, sizeof(mgf_material), &mdef)) {
        st = qmc__error_set(err, QMC_ERR_OUT_OF_MEMORY, path, 0, 0,
                            "out of memory");
    } else {
        st = load_file(P, path, text, len, -1);
    }
    while (P->nxf)
        xf_pop(P);
    table_free(P, &P->vt);
    table_free(P, &P->ct);
    table_free(P, &P->mt);
    qmc__free(P->a, P->xf);
    qmc__free(P->a, P->obj_at);
    qmc__free(P->a, P->pts);
    qmc__free(P->a, P->nrm);
    qmc__free(P->a, P->holes);
    qmc__free(&s->alloc, P);
    if (st == QMC_OK)
        s->loc_file = NULL;
    return qmc__load_end(s, st, path, err, out);
}

qmc_status qmc_scene_load_mgf_opt(qmc_scene **out, const char *path,
                                  const qmc_scene_options *opt,
                                  qmc_error_info *err)
{
    if (!path) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "path is NULL");
    }
    return load(out, path, NULL, 0, opt, err);
}

qmc_status qmc_scene_load_mgf(qmc_scene **out, const char *path,
                              qmc_error_info *err)
{
    return qmc_scene_load_mgf_opt(out, path, NULL, err);
}

qmc_status qmc_scene_load_mgf_mem(qmc_scene **out, const char *text, size_t len,
                                  const char *name,
                                  const qmc_scene_options *opt,
                                  qmc_error_info *err)
{
    if (!text && len) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "text is NULL");
    }
    return load(out, name ? name : "<memory>", text ? text : "", len, opt, err);
}
