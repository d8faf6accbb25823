/*
 * Wavefront OBJ loader with its MTL material libraries: polygonal faces
 * (v, vn, vt, f with all four index forms, negative indices, line
 * continuation), materials mapped onto Ward's model (docs/scene.md, "OBJ
 * and MTL"), errors and warnings with file:line:column.
 *
 * Written from the OBJ and MTL format descriptions (Wavefront Advanced
 * Visualizer manual, appendices B1 and B2).
 *
 * SPDX-License-Identifier: MIT
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

#define OBJ_MAX_FILE ((size_t)1 << 30)
#define OBJ_MAX_INDEX 4294967294.0
/* ρd of faces that come before any usemtl, and of faces of a file without
 * materials. */
#define OBJ_DEFAULT_RHO 0.8

/* ---- tokens -------------------------------------------------------------- */

typedef struct {
    const char *path; /* for messages */
    const char *p, *end;
    const char *ls; /* start of the current physical line */
    unsigned long line;
} obj_cur;

typedef struct {
    const char *s;
    size_t n;
    unsigned long line, col;
} obj_tok;

enum {
    W_FREEFORM = 1,
    W_LINES = 2,
    W_TEXTURE = 4,
    W_DISSOLVE = 8,
    W_PBR = 16,
    W_TF = 32,
    W_COLOUR_FORM = 64
};

typedef struct {
    char *name;
    uint32_t id;
} obj_mat;

typedef struct {
    qmc_scene *s;
    const qmc__alloc *a;
    qmc_error_info *err;
    const char *obj_path;
    const char *mtl_text; /* in-memory library for every mtllib, or NULL */
    size_t mtl_len;
    int mtl_text_read;
    float *v, *vn;
    size_t nv, cap_v, nvn, cap_vn, nvt;
    double *fp, *fn;
    size_t cap_fp, cap_fn;
    obj_mat *mat;
    size_t nmat, cap_mat;
    uint32_t cur_mat, default_mat;
    int have_cur, have_default;
    unsigned warned_obj, warned_mtl;
} obj;

static int blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

/* A backslash that ends the physical line (the OBJ continuation). */
static int continuation(const obj_cur *C, const char *q)
{
    if (q >= C->end || *q != '\\')
        return 0;
    q++;
    if (q < C->end && *q == '\r')
        q++;
    return q < C->end && *q == '\n';
}

static qmc_status fail(obj *P, qmc_status st, const char *path,
                       unsigned long line, unsigned long col, const char *fmt,
                       ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 6, 7)))
#endif
    ;

static qmc_status fail(obj *P, qmc_status st, const char *path,
                       unsigned long line, unsigned long col, const char *fmt,
                       ...)
{
    char msg[QMC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return qmc__error_set(P->err, st, path, line, col, "%s", msg);
}

static qmc_status fail_tok(obj *P, const obj_cur *C, const obj_tok *T,
                           const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static qmc_status fail_tok(obj *P, const obj_cur *C, const obj_tok *T,
                           const char *fmt, ...)
{
    char msg[QMC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return qmc__error_set(P->err, QMC_ERR_PARSE, C->path, T->line, T->col, "%s",
                          msg);
}

static void warn_tok(obj *P, const obj_cur *C, const obj_tok *T,
                     const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static void warn_tok(obj *P, const obj_cur *C, const obj_tok *T,
                     const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    qmc__scene_warn_at(P->s, C->path, T->line, T->col, fmt, ap);
    va_end(ap);
}

/* The next token of the current logical line: 1 (in *T), 0 at the end of
 * the line (the cursor stays on its '\n'), -1 on a NUL byte (error set). */
static int tok_next(obj *P, obj_cur *C, obj_tok *T, qmc_status *st)
{
    for (;;) {
        while (C->p < C->end && blank(*C->p))
            C->p++;
        if (continuation(C, C->p)) {
            while (*C->p != '\n')
                C->p++;
            C->p++;
            C->line++;
            C->ls = C->p;
            continue;
        }
        break;
    }
    if (C->p < C->end && *C->p == '#')
        while (C->p < C->end && *C->p != '\n') {
            if (*C->p == 0)
                break;
            C->p++;
        }
    if (C->p >= C->end || *C->p == '\n' || *C->p == '#')
        return 0;
    if (*C->p == 0) {
        *st = fail(P, QMC_ERR_PARSE, C->path, C->line,
                   (unsigned long)(C->p - C->ls) + 1,
                   "NUL byte in the file (not a text file?)");
        return -1;
    }
    T->s = C->p;
    T->line = C->line;
    T->col = (unsigned long)(C->p - C->ls) + 1;
    while (C->p < C->end && !blank(*C->p) && *C->p != '\n' && *C->p != 0 &&
           !continuation(C, C->p))
        C->p++;
    T->n = (size_t)(C->p - T->s);
    return 1;
}

/* Drop the rest of the logical line and step past its '\n'. */
static qmc_status line_skip(obj *P, obj_cur *C)
{
    obj_tok T;
    qmc_status st = QMC_OK;
    int r;
    while ((r = tok_next(P, C, &T, &st)) > 0)
        ;
    if (r < 0)
        return st;
    if (C->p < C->end) {
        C->p++;
        C->line++;
        C->ls = C->p;
    }
    return QMC_OK;
}

static int tok_is(const obj_tok *T, const char *w)
{
    size_t n = strlen(w);
    return T->n == n && memcmp(T->s, w, n) == 0;
}

/* A number token. */
static qmc_status tok_num(obj *P, const obj_cur *C, const obj_tok *T,
                          const char *what, double *out)
{
    char b[128];
    int ok = 0;
    if (T->n < sizeof b) {
        memcpy(b, T->s, T->n);
        b[T->n] = 0;
        *out = qmc__num_chars(b) ? qmc__c_strtod(b, &ok) : 0.0;
    }
    if (!ok)
        return fail_tok(P, C, T, "expected a number (%s), got '%.*s'", what,
                        (int)(T->n < 40 ? T->n : 40), T->s);
    return QMC_OK;
}

/* The number tokens of the rest of the line, between lo and hi of them. */
static qmc_status line_nums(obj *P, obj_cur *C, const obj_tok *kw, int lo,
                            int hi, const char *what, double *x, int *n)
{
    obj_tok T;
    qmc_status st = QMC_OK;
    int r, k = 0;
    while ((r = tok_next(P, C, &T, &st)) > 0) {
        if (k == hi)
            return fail_tok(P, C, &T, "'%.*s' takes at most %d numbers",
                            (int)kw->n, kw->s, hi);
        if ((st = tok_num(P, C, &T, what, &x[k])) != QMC_OK)
            return st;
        k++;
    }
    if (r < 0)
        return st;
    if (k < lo) {
        obj_tok E = {C->p, 0, C->line, (unsigned long)(C->p - C->ls) + 1};
        return fail_tok(P, C, &E, "'%.*s' needs %d numbers (%s), got %d",
                        (int)kw->n, kw->s, lo, what, k);
    }
    *n = k;
    return QMC_OK;
}

/* ---- materials ----------------------------------------------------------- */

static obj_mat *find_mat(obj *P, const char *s, size_t n)
{
    for (size_t i = P->nmat; i-- > 0;)
        if (strlen(P->mat[i].name) == n && memcmp(P->mat[i].name, s, n) == 0)
            return &P->mat[i];
    return NULL;
}

/* A material being read from a library, added to the scene at the next
 * newmtl or at the end of the library. */
typedef struct {
    int open;
    qmc_material m;
    char name[256];
    unsigned long line, col;
    int has_ks, has_ns;
    double ns;
} mtl_pending;

static qmc_status mtl_commit(obj *P, const obj_cur *C, mtl_pending *M)
{
    if (!M->open)
        return QMC_OK;
    M->open = 0;
    int emits =
        M->m.emission[0] > 0 || M->m.emission[1] > 0 || M->m.emission[2] > 0;
    /* Emitters shine from their front (counter-clockwise) side only, as
     * area lights are modelled; everything else reflects on both sides,
     * since OBJ says nothing of sides and meshes are often wound
     * inconsistently. */
    M->m.sides = emits ? 1 : 2;
    /* A Phong exponent n has the lobe width of a Beckmann (Ward) lobe of
     * RMS slope sqrt(2 / (n + 2)) (Walter et al. 2007, eq. 33). */
    M->m.alpha = sqrt(2.0 / (M->ns + 2.0));
    M->m.name = M->name;
    P->s->loc_file = C->path;
    P->s->loc_line = M->line;
    P->s->loc_col = M->col;
    uint32_t id;
    qmc_status st = qmc_scene_add_material(P->s, &M->m, &id);
    if (st != QMC_OK)
        return fail(P, st, C->path, M->line, M->col,
                    "material '%s' cannot be added: %s", M->name,
                    qmc_status_string(st));
    if (qmc__grow(P->a, (void **)&P->mat, &P->cap_mat, P->nmat + 1,
                  sizeof *P->mat, P->nmat))
        return fail(P, QMC_ERR_OUT_OF_MEMORY, C->path, M->line, M->col,
                    "out of memory");
    size_t n = strlen(M->name);
    char *copy = qmc__malloc(P->a, n + 1);
    if (!copy)
        return fail(P, QMC_ERR_OUT_OF_MEMORY, C->path, M->line, M->col,
                    "out of memory");
    memcpy(copy, M->name, n + 1);
    P->mat[P->nmat].name = copy;
    P->mat[P->nmat].id = id;
    P->nmat++;
    return QMC_OK;
}

/* An RGB statement (Kd, Ks, Ke): one grey or three numbers, each clamped
 * to [lo, hi] with a warning. */
static qmc_status mtl_rgb(obj *P, obj_cur *C, const obj_tok *kw, double lo,
                          double hi, double rgb[3])
{
    obj_cur save = *C;
    obj_tok T;
    qmc_status st = QMC_OK;
    int r = tok_next(P, C, &T, &st);
    if (r < 0)
        return st;
    if (r > 0 && (tok_is(&T, "spectral") || tok_is(&T, "xyz"))) {
        if (!(P->warned_mtl & W_COLOUR_FORM))
            warn_tok(P, C, &T, "'%.*s %.*s' is not supported; ignored",
                     (int)kw->n, kw->s, (int)T.n, T.s);
        P->warned_mtl |= W_COLOUR_FORM;
        return line_skip(P, C);
    }
    *C = save;
    double x[3];
    int n = 0;
    if ((st = line_nums(P, C, kw, 1, 3, "colour", x, &n)) != QMC_OK)
        return st;
    if (n == 2) {
        obj_tok E = {C->p, 0, C->line, (unsigned long)(C->p - C->ls) + 1};
        return fail_tok(P, C, &E, "'%.*s' takes 1 or 3 numbers, got 2",
                        (int)kw->n, kw->s);
    }
    if (n == 1)
        x[1] = x[2] = x[0];
    for (int c = 0; c < 3; c++) {
        if (x[c] < lo || x[c] > hi) {
            warn_tok(P, C, kw, "%.*s %g outside [%g, %g]; clamped", (int)kw->n,
                     kw->s, x[c], lo, hi);
            x[c] = x[c] < lo ? lo : hi;
        }
        rgb[c] = x[c];
    }
    return line_skip(P, C);
}

static qmc_status mtl_one(obj *P, obj_cur *C, const obj_tok *kw, double *v)
{
    int n = 0;
    qmc_status st = line_nums(P, C, kw, 1, 1,
                              kw->s[0] == 'N' ? "exponent" : "value", v, &n);
    if (st != QMC_OK)
        return st;
    return line_skip(P, C);
}

static int starts(const obj_tok *T, const char *w)
{
    size_t n = strlen(w);
    return T->n >= n && memcmp(T->s, w, n) == 0;
}

static qmc_status parse_mtl(obj *P, const char *path, const char *text,
                            size_t len)
{
    obj_cur C = {path, text, text + len, text, 1};
    mtl_pending M;
    memset(&M, 0, sizeof M);
    P->warned_mtl = 0;
    qmc_status st = QMC_OK;
    while (C.p < C.end) {
        obj_tok kw;
        int r = tok_next(P, &C, &kw, &st);
        if (r < 0)
            return st;
        if (r == 0) {
            if ((st = line_skip(P, &C)) != QMC_OK)
                return st;
            continue;
        }
        if (tok_is(&kw, "newmtl")) {
            if ((st = mtl_commit(P, &C, &M)) != QMC_OK)
                return st;
            obj_tok T;
            r = tok_next(P, &C, &T, &st);
            if (r < 0)
                return st;
            if (r == 0) {
                obj_tok E = {C.p, 0, C.line, (unsigned long)(C.p - C.ls) + 1};
                return fail_tok(P, &C, &E, "newmtl needs a name");
            }
            if (T.n >= sizeof M.name)
                return fail_tok(P, &C, &T,
                                "material name longer than %zu "
                                "bytes",
                                sizeof M.name - 1);
            qmc_material_default(&M.m);
            memcpy(M.name, T.s, T.n);
            M.name[T.n] = 0;
            M.line = T.line;
            M.col = T.col;
            M.ns = 0;
            M.open = 1;
            if (find_mat(P, T.s, T.n))
                warn_tok(P, &C, &T,
                         "material '%s' defined again; the new "
                         "definition applies from here on",
                         M.name);
            obj_tok X;
            r = tok_next(P, &C, &X, &st);
            if (r < 0)
                return st;
            if (r > 0)
                return fail_tok(P, &C, &X,
                                "newmtl takes one name (names "
                                "with spaces are not supported)");
            if ((st = line_skip(P, &C)) != QMC_OK)
                return st;
            continue;
        }
        int is_mat_stmt = 1;
        if (tok_is(&kw, "Kd") || tok_is(&kw, "Ks") || tok_is(&kw, "Ke") ||
            tok_is(&kw, "Ns") || tok_is(&kw, "Ni") || tok_is(&kw, "d") ||
            tok_is(&kw, "Tr") || tok_is(&kw, "Tf") || tok_is(&kw, "Ka") ||
            tok_is(&kw, "illum") || starts(&kw, "map_") ||
            tok_is(&kw, "bump") || tok_is(&kw, "disp") ||
            tok_is(&kw, "decal") || tok_is(&kw, "refl") ||
            tok_is(&kw, "sharpness") || tok_is(&kw, "norm") ||
            tok_is(&kw, "Pr") || tok_is(&kw, "Pm") || tok_is(&kw, "Ps") ||
            tok_is(&kw, "Pc") || tok_is(&kw, "Pcr") || tok_is(&kw, "aniso") ||
            tok_is(&kw, "anisor")) {
            if (!M.open)
                return fail_tok(P, &C, &kw, "'%.*s' before the first newmtl",
                                (int)kw.n, kw.s);
        } else {
            is_mat_stmt = 0;
        }
        double v = 0;
        if (tok_is(&kw, "Kd")) {
            st = mtl_rgb(P, &C, &kw, 0.0, 1.0, M.m.rho_d);
        } else if (tok_is(&kw, "Ks")) {
            st = mtl_rgb(P, &C, &kw, 0.0, 1.0, M.m.rho_s);
            M.has_ks = 1;
        } else if (tok_is(&kw, "Ke")) {
            st = mtl_rgb(P, &C, &kw, 0.0, DBL_MAX, M.m.emission);
        } else if (tok_is(&kw, "Ns")) {
            if ((st = mtl_one(P, &C, &kw, &v)) == QMC_OK) {
                if (v < 0) {
                    warn_tok(P, &C, &kw, "Ns %g is negative; 0 is used", v);
                    v = 0;
                }
                M.ns = v;
                M.has_ns = 1;
            }
        } else if (tok_is(&kw, "Ni")) {
            if ((st = mtl_one(P, &C, &kw, &v)) == QMC_OK) {
                if (v > 0)
                    M.m.ior_n = v;
                else
                    warn_tok(P, &C, &kw, "Ni %g is not positive; 1 is used", v);
            }
        } else if (tok_is(&kw, "d") || tok_is(&kw, "Tr")) {
            /* "d -halo f" exists too: read the last number */
            obj_tok T, last = kw;
            int k = 0;
            while ((r = tok_next(P, &C, &T, &st)) > 0) {
                last = T;
                k++;
            }
            if (r < 0)
                return st;
            if (k == 0)
                return fail_tok(P, &C, &kw, "'%.*s' needs a number", (int)kw.n,
                                kw.s);
            if ((st = tok_num(P, &C, &last, "dissolve", &v)) != QMC_OK)
                return st;
            double opaque = tok_is(&kw, "d") ? 1.0 : 0.0;
            if (v != opaque && !(P->warned_mtl & W_DISSOLVE)) {
                warn_tok(P, &C, &kw,
                         "dissolve (%.*s %g) is not supported: "
                         "surfaces are opaque",
                         (int)kw.n, kw.s, v);
                P->warned_mtl |= W_DISSOLVE;
            }
            st = line_skip(P, &C);
        } else if (tok_is(&kw, "Tf")) {
            double tf[3] = {0, 0, 0};
            obj_cur save = C;
            if ((st = mtl_rgb(P, &C, &kw, -DBL_MAX, DBL_MAX, tf)) == QMC_OK &&
                !(tf[0] == 1 && tf[1] == 1 && tf[2] == 1) &&
                !(tf[0] == 0 && tf[1] == 0 && tf[2] == 0) &&
                !(P->warned_mtl & W_TF)) {
                warn_tok(P, &save, &kw,
                         "transmission filter (Tf) is not "
                         "supported; ignored");
                P->warned_mtl |= W_TF;
            }
        } else if (tok_is(&kw, "Ka") || tok_is(&kw, "illum") ||
                   tok_is(&kw, "sharpness")) {
            /* ambient colour and the illumination model of a shading
             * program: no meaning in a physical simulation */
            st = line_skip(P, &C);
        } else if (is_mat_stmt &&
                   (starts(&kw, "map_") || tok_is(&kw, "bump") ||
                    tok_is(&kw, "disp") || tok_is(&kw, "decal") ||
                    tok_is(&kw, "refl") || tok_is(&kw, "norm"))) {
            if (!(P->warned_mtl & W_TEXTURE))
                warn_tok(P, &C, &kw,
                         "textures are not supported ('%.*s' "
                         "ignored)",
                         (int)kw.n, kw.s);
            P->warned_mtl |= W_TEXTURE;
            st = line_skip(P, &C);
        } else if (is_mat_stmt) {
            if (!(P->warned_mtl & W_PBR))
                warn_tok(P, &C, &kw,
                         "PBR extension '%.*s' is not supported; "
                         "ignored",
                         (int)kw.n, kw.s);
            P->warned_mtl |= W_PBR;
            st = line_skip(P, &C);
        } else {
            if (P->s->opt.strict)
                return fail_tok(P, &C, &kw, "unknown statement '%.*s'",
                                (int)(kw.n < 40 ? kw.n : 40), kw.s);
            warn_tok(P, &C, &kw, "unknown statement '%.*s'; ignored",
                     (int)(kw.n < 40 ? kw.n : 40), kw.s);
            st = line_skip(P, &C);
        }
        if (st != QMC_OK)
            return st;
    }
    return mtl_commit(P, &C, &M);
}

/* mtllib: each name is a library, relative to the OBJ file's folder. */
static qmc_status e_mtllib(obj *P, obj_cur *C, const obj_tok *kw)
{
    obj_tok T;
    qmc_status st = QMC_OK;
    int r, k = 0;
    while ((r = tok_next(P, C, &T, &st)) > 0) {
        k++;
        if (P->mtl_text) {
            if (!P->mtl_text_read) {
                P->mtl_text_read = 1;
                size_t nl = T.n < 200 ? T.n : 200;
                char name[201];
                memcpy(name, T.s, nl);
                name[nl] = 0;
                if ((st = parse_mtl(P, name, P->mtl_text, P->mtl_len)) !=
                    QMC_OK)
                    return st;
            }
            continue;
        }
        if (P->s->opt.no_includes)
            return fail_tok(P, C, &T,
                            "material libraries are disabled "
                            "(no_includes option)");
        const char *slash = strrchr(P->obj_path, '/');
        size_t dl = (slash && !(T.n && T.s[0] == '/'))
                        ? (size_t)(slash - P->obj_path) + 1
                        : 0;
        char *path = qmc__malloc(P->a, dl + T.n + 1);
        if (!path)
            return fail(P, QMC_ERR_OUT_OF_MEMORY, C->path, T.line, T.col,
                        "out of memory");
        memcpy(path, P->obj_path, dl);
        memcpy(path + dl, T.s, T.n);
        path[dl + T.n] = 0;
        char *text = NULL;
        size_t len = 0;
        st = qmc__read_file(P->a, path, OBJ_MAX_FILE, &text, &len);
        if (st != QMC_OK) {
            qmc__free(P->a, path);
            if (st == QMC_ERR_OUT_OF_MEMORY)
                return fail(P, st, C->path, T.line, T.col, "out of memory");
            return fail(P, QMC_ERR_IO, C->path, T.line, T.col,
                        "material library '%.*s' %s",
                        (int)(T.n < 100 ? T.n : 100), T.s,
                        st == QMC_ERR_RANGE ? "is larger than 1 GiB"
                                            : "cannot be opened or read");
        }
        st = parse_mtl(P, path, text, len);
        qmc__free(P->a, text);
        qmc__free(P->a, path);
        if (st != QMC_OK)
            return st;
    }
    if (r < 0)
        return st;
    if (k == 0)
        return fail_tok(P, C, kw, "mtllib needs a file name");
    return QMC_OK;
}

/* ---- geometry ------------------------------------------------------------ */

static qmc_status e_vertex(obj *P, obj_cur *C, const obj_tok *kw, int normal)
{
    double x[7];
    int n = 0;
    qmc_status st = line_nums(P, C, kw, 3, normal ? 3 : 7,
                              normal ? "normal" : "coordinate", x, &n);
    if (st != QMC_OK)
        return st;
    /* positions into metres (options.scale); normals keep their length */
    for (int k = 0; k < 3 && !normal; k++)
        x[k] *= P->s->opt.scale;
    for (int k = 0; k < 3; k++)
        if (fabs(x[k]) > FLT_MAX)
            return fail_tok(P, C, kw, "%s %g is outside the float range",
                            normal ? "normal component" : "coordinate", x[k]);
    float **arr = normal ? &P->vn : &P->v;
    size_t *cnt = normal ? &P->nvn : &P->nv;
    size_t *cap = normal ? &P->cap_vn : &P->cap_v;
    if ((double)*cnt >= OBJ_MAX_INDEX)
        return fail(P, QMC_ERR_RANGE, C->path, kw->line, kw->col,
                    "more than 2^32 - 2 vertices");
    if (qmc__grow(P->a, (void **)arr, cap, 3 * (*cnt + 1), sizeof(float),
                  3 * *cnt))
        return fail(P, QMC_ERR_OUT_OF_MEMORY, C->path, kw->line, kw->col,
                    "out of memory");
    for (int k = 0; k < 3; k++)
        (*arr)[3 * *cnt + (size_t)k] = (float)x[k];
    (*cnt)++;
    return line_skip(P, C);
}

/* One index of a face corner (1-based, negative from the end) into a list
 * of `count`; *out is 0-based. */
static qmc_status corner_index(obj *P, const obj_cur *C, const obj_tok *T,
                               const char *s, size_t n, size_t count,
                               const char *what, size_t *out)
{
    size_t i = 0;
    int neg = 0;
    if (i < n && (s[i] == '-' || s[i] == '+'))
        neg = s[i++] == '-';
    if (i == n)
        return fail_tok(P, C, T, "expected a %s index in '%.*s'", what,
                        (int)(T->n < 40 ? T->n : 40), T->s);
    double v = 0;
    for (; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return fail_tok(P, C, T, "expected a %s index in '%.*s'", what,
                            (int)(T->n < 40 ? T->n : 40), T->s);
        if (v < 1e15)
            v = 10 * v + (s[i] - '0');
    }
    if (v == 0)
        return fail_tok(P, C, T, "%s index 0 (OBJ indices start at 1)", what);
    if (v > (double)count)
        return fail_tok(P, C, T,
                        "%s index %s%.0f out of range (%zu %ss so "
                        "far)",
                        what, neg ? "-" : "", v, count, what);
    *out = neg ? count - (size_t)v : (size_t)v - 1;
    return QMC_OK;
}

static uint32_t default_material(obj *P, const obj_cur *C, const obj_tok *kw,
                                 qmc_status *st)
{
    if (P->have_default)
        return P->default_mat;
    qmc_material m;
    qmc_material_default(&m);
    m.rho_d[0] = m.rho_d[1] = m.rho_d[2] = OBJ_DEFAULT_RHO;
    *st = qmc_scene_add_material(P->s, &m, &P->default_mat);
    if (*st != QMC_OK) {
        *st = fail(P, *st, C->path, kw->line, kw->col, "%s",
                   qmc_status_string(*st));
        return 0;
    }
    P->have_default = 1;
    return P->default_mat;
}

static qmc_status e_face(obj *P, obj_cur *C, const obj_tok *kw)
{
    obj_tok T;
    qmc_status st = QMC_OK;
    int r;
    size_t n = 0, with_normal = 0;
    while ((r = tok_next(P, C, &T, &st)) > 0) {
        const char *s1 = memchr(T.s, '/', T.n);
        const char *e = T.s + T.n;
        size_t l0 = s1 ? (size_t)(s1 - T.s) : T.n;
        size_t iv, it, in = 0;
        int has_n = 0;
        if ((st = corner_index(P, C, &T, T.s, l0, P->nv, "vertex", &iv)) !=
            QMC_OK)
            return st;
        if (s1) {
            const char *rest = s1 + 1;
            const char *s2 = memchr(rest, '/', (size_t)(e - rest));
            size_t l1 = s2 ? (size_t)(s2 - rest) : (size_t)(e - rest);
            if (!s2 && l1 == 0)
                return fail_tok(P, C, &T,
                                "expected a texture index after "
                                "'/' in '%.*s'",
                                (int)(T.n < 40 ? T.n : 40), T.s);
            if (l1 > 0 && (st = corner_index(P, C, &T, rest, l1, P->nvt,
                                             "texture", &it)) != QMC_OK)
                return st;
            if (s2) {
                const char *nn = s2 + 1;
                if ((st = corner_index(P, C, &T, nn, (size_t)(e - nn), P->nvn,
                                       "normal", &in)) != QMC_OK)
                    return st;
                has_n = 1;
            }
        }
        if (n > SIZE_MAX / 64 ||
            qmc__grow(P->a, (void **)&P->fp, &P->cap_fp, 3 * (n + 1),
                      sizeof(double), 3 * n) ||
            qmc__grow(P->a, (void **)&P->fn, &P->cap_fn, 3 * (n + 1),
                      sizeof(double), 3 * n))
            return fail(P, QMC_ERR_OUT_OF_MEMORY, C->path, T.line, T.col,
                        "out of memory");
        for (size_t k = 0; k < 3; k++) {
            P->fp[3 * n + k] = P->v[3 * iv + k];
            P->fn[3 * n + k] = has_n ? P->vn[3 * in + k] : 0.0;
        }
        with_normal += (size_t)has_n;
        n++;
    }
    if (r < 0)
        return st;
    if (n < 3)
        return fail_tok(P, C, kw, "a face needs at least 3 vertices, got %zu",
                        n);
    uint32_t mat = P->have_cur ? P->cur_mat : default_material(P, C, kw, &st);
    if (st != QMC_OK)
        return st;
    P->s->loc_file = C->path;
    P->s->loc_line = kw->line;
    P->s->loc_col = kw->col;
    st = qmc__scene_add_face(P->s, mat, P->fp, with_normal ? P->fn : NULL, n,
                             NULL, 0);
    if (st != QMC_OK)
        return fail(P, st, C->path, kw->line, kw->col, "%s",
                    st == QMC_ERR_RANGE ? "the scene is too large (2^32 - 2 "
                                          "vertices, triangles or elements)"
                                        : qmc_status_string(st));
    return line_skip(P, C);
}

static qmc_status e_usemtl(obj *P, obj_cur *C, const obj_tok *kw)
{
    obj_tok T;
    qmc_status st = QMC_OK;
    int r = tok_next(P, C, &T, &st);
    if (r < 0)
        return st;
    if (r == 0)
        return fail_tok(P, C, kw, "usemtl needs a material name");
    obj_mat *m = find_mat(P, T.s, T.n);
    if (!m)
        return fail_tok(P, C, &T, "undefined material '%.*s'%s",
                        (int)(T.n < 60 ? T.n : 60), T.s,
                        P->nmat ? "" : " (no material library read)");
    P->cur_mat = m->id;
    P->have_cur = 1;
    return line_skip(P, C);
}

static int is_freeform(const obj_tok *T)
{
    static const char *const w[] = {"vp",   "cstype", "deg",  "bmat", "step",
                                    "curv", "curv2",  "surf", "parm", "trim",
                                    "hole", "scrv",   "sp",   "end",  "con"};
    for (size_t i = 0; i < sizeof w / sizeof w[0]; i++)
        if (tok_is(T, w[i]))
            return 1;
    return 0;
}

static qmc_status parse_obj(obj *P, const char *path, const char *text,
                            size_t len)
{
    obj_cur C = {path, text, text + len, text, 1};
    qmc_status st = QMC_OK;
    while (C.p < C.end) {
        obj_tok kw;
        int r = tok_next(P, &C, &kw, &st);
        if (r < 0)
            return st;
        if (r == 0) {
            st = line_skip(P, &C);
        } else if (tok_is(&kw, "v")) {
            st = e_vertex(P, &C, &kw, 0);
        } else if (tok_is(&kw, "vn")) {
            st = e_vertex(P, &C, &kw, 1);
        } else if (tok_is(&kw, "vt")) {
            double x[3];
            int n = 0;
            st = line_nums(P, &C, &kw, 1, 3, "texture coordinate", x, &n);
            if (st == QMC_OK) {
                P->nvt++;
                st = line_skip(P, &C);
            }
        } else if (tok_is(&kw, "f") || tok_is(&kw, "fo")) {
            st = e_face(P, &C, &kw);
        } else if (tok_is(&kw, "usemtl")) {
            st = e_usemtl(P, &C, &kw);
        } else if (tok_is(&kw, "mtllib")) {
            st = e_mtllib(P, &C, &kw);
            if (st == QMC_OK)
                st = line_skip(P, &C);
        } else if (tok_is(&kw, "g") || tok_is(&kw, "o") || tok_is(&kw, "s") ||
                   tok_is(&kw, "mg")) {
            /* grouping and smoothing: no effect on the simulation */
            st = line_skip(P, &C);
        } else if (tok_is(&kw, "l") || tok_is(&kw, "p")) {
            if (!(P->warned_obj & W_LINES))
                warn_tok(P, &C, &kw,
                         "points and lines have no area; "
                         "ignored");
            P->warned_obj |= W_LINES;
            st = line_skip(P, &C);
        } else if (is_freeform(&kw)) {
            if (!(P->warned_obj & W_FREEFORM))
                warn_tok(P, &C, &kw,
                         "free-form geometry ('%.*s') is not "
                         "supported; ignored",
                         (int)kw.n, kw.s);
            P->warned_obj |= W_FREEFORM;
            st = line_skip(P, &C);
        } else {
            if (P->s->opt.strict)
                return fail_tok(P, &C, &kw, "unknown statement '%.*s'",
                                (int)(kw.n < 40 ? kw.n : 40), kw.s);
            warn_tok(P, &C, &kw, "unknown statement '%.*s'; ignored",
                     (int)(kw.n < 40 ? kw.n : 40), kw.s);
            st = line_skip(P, &C);
        }
        if (st != QMC_OK)
            return st;
    }
    return QMC_OK;
}

/* ---- entry points -------------------------------------------------------- */

static qmc_status load(qmc_scene **out, const char *path, const char *text,
                       size_t len, const char *mtl, size_t mtl_len,
                       const qmc_scene_options *opt, qmc_error_info *err)
{
    qmc_scene *s = NULL;
    qmc_status st = qmc__load_begin(out, path, opt, err, &s);
    if (st != QMC_OK)
        return st;
    obj P;
    memset(&P, 0, sizeof P);
    P.s = s;
    P.a = &s->alloc;
    P.err = err;
    P.obj_path = path;
    P.mtl_text = mtl;
    P.mtl_len = mtl_len;
    char *owned = NULL;
    if (!text) {
        st = qmc__read_file(P.a, path, OBJ_MAX_FILE, &owned, &len);
        if (st == QMC_ERR_OUT_OF_MEMORY)
            qmc__error_set(err, st, path, 0, 0, "out of memory");
        else if (st != QMC_OK)
            st = qmc__error_set(err, QMC_ERR_IO, path, 0, 0, "file %s",
                                st == QMC_ERR_RANGE
                                    ? "is larger than 1 GiB"
                                    : "cannot be opened or read");
        text = owned;
    }
    if (st == QMC_OK)
        st = parse_obj(&P, path, text ? text : "", len);
    qmc__free(P.a, owned);
    qmc__free(P.a, P.v);
    qmc__free(P.a, P.vn);
    qmc__free(P.a, P.fp);
    qmc__free(P.a, P.fn);
    for (size_t i = 0; i < P.nmat; i++)
        qmc__free(P.a, P.mat[i].name);
    qmc__free(P.a, P.mat);
    s->loc_file = NULL;
    return qmc__load_end(s, st, path, err, out);
}

qmc_status qmc_scene_load_obj(qmc_scene **out, const char *path,
                              const qmc_scene_options *opt, qmc_error_info *err)
{
    if (!path) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "path is NULL");
    }
    return load(out, path, NULL, 0, NULL, 0, opt, err);
}

qmc_status qmc_scene_load_obj_mem(qmc_scene **out, const char *obj_text,
                                  size_t obj_len, const char *mtl_text,
                                  size_t mtl_len, const char *name,
                                  const qmc_scene_options *opt,
                                  qmc_error_info *err)
{
    if ((!obj_text && obj_len) || (!mtl_text && mtl_len)) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "text is NULL");
    }
    return load(out, name ? name : "<memory>", obj_text ? obj_text : "",
                obj_len, mtl_text, mtl_text ? mtl_len : 0, opt, err);
}
