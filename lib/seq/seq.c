/*
 * The sequence handle: creation, random access, the cursor, names.
 *
 * SPDX-License-Identifier: MIT
 */
#include "seq/seq_internal.h"
#include "seq/sobol_table.h"

static const char *const kind_names[] = {"halton", "hammersley", "faure",
                                         "sobol",  "drand48",    "eicg"};
static const char *const scramble_names[] = {"none", "digit", "owen"};

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

void qmc_seq_options_default(qmc_seq_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->struct_size = sizeof *opt;
    opt->scramble = QMC_SCRAMBLE_NONE;
}

unsigned qmc_seq_max_dims(qmc_seq_kind kind)
{
    switch (kind) {
    case QMC_SEQ_HALTON:
    case QMC_SEQ_HAMMERSLEY:
    case QMC_SEQ_FAURE: return QMC__SEQ_MAX_DIMS_DIGITS;
    case QMC_SEQ_SOBOL: return QMC__SOBOL_TABLE_DIMS;
    case QMC_SEQ_DRAND48:
    case QMC_SEQ_EICG: return QMC__SEQ_MAX_DIMS_MC;
    }
    return 0;
}

static int kind_scrambles(qmc_seq_kind kind)
{
    return kind != QMC_SEQ_DRAND48 && kind != QMC_SEQ_EICG;
}

static qmc_status init_kind(qmc_seq *s)
{
    switch (s->kind) {
    case QMC_SEQ_HALTON:
    case QMC_SEQ_HAMMERSLEY: return qmc__halton_init(s);
    case QMC_SEQ_FAURE: return qmc__faure_init(s);
    case QMC_SEQ_SOBOL: return qmc__sobol_init(s);
    case QMC_SEQ_DRAND48: return qmc__drand48_init(s);
    case QMC_SEQ_EICG: return qmc__eicg_init(s);
    }
    return QMC_ERR_INVALID_ARG;
}

void *qmc__aligned_calloc(const qmc__alloc *a, size_t bytes, void **aligned)
{
    if (bytes > SIZE_MAX - QMC__ALIGN)
        return NULL;
    unsigned char *mem = qmc__calloc(a, 1, bytes + QMC__ALIGN - 1);
    if (mem) {
        uintptr_t p = (uintptr_t)mem;
        *aligned = mem + ((QMC__ALIGN - p % QMC__ALIGN) % QMC__ALIGN);
    }
    return mem;
}

/* A zeroed cursor on a cache-line boundary: its vectors are loaded right
 * after they were stored, and a store split across two lines is not
 * forwarded to the next load. Returns the block to free. */
static void *cursor_alloc(const qmc_seq *s, void **cursor)
{
    return qmc__aligned_calloc(&s->alloc, s->ops->cursor_bytes(s), cursor);
}

qmc_status qmc_seq_create(qmc_seq **out, qmc_seq_kind kind, unsigned dims,
                          const qmc_seq_options *opt)
{
    if (!out)
        return QMC_ERR_INVALID_ARG;
    *out = NULL;
    unsigned max = qmc_seq_max_dims(kind);
    if (max == 0 || dims == 0 || dims > max)
        return QMC_ERR_INVALID_ARG;
    qmc_seq_options o;
    qmc_seq_options_default(&o);
    if (qmc__options_copy(&o, sizeof o, opt) != QMC_OK)
        return QMC_ERR_INVALID_ARG;
    if ((unsigned)o.scramble >= COUNT(scramble_names) ||
        (o.scramble != QMC_SCRAMBLE_NONE && !kind_scrambles(kind)))
        return QMC_ERR_INVALID_ARG;
    qmc__alloc alloc;
    if (qmc__alloc_init(&alloc, o.allocator) != QMC_OK)
        return QMC_ERR_INVALID_ARG;

    qmc_seq *s = qmc__calloc(&alloc, 1, sizeof *s);
    if (!s)
        return QMC_ERR_OUT_OF_MEMORY;
    s->alloc = alloc;
    s->kind = kind;
    s->scramble = o.scramble;
    s->dims = dims;
    s->seed = o.seed;
    s->point_count = o.point_count;
    qmc_status st = init_kind(s);
    if (!s->next)
        s->next = qmc__seq_next_general;
    if (st == QMC_OK) {
        s->cursor_mem = cursor_alloc(s, &s->cursor);
        if (!s->cursor_mem)
            st = QMC_ERR_OUT_OF_MEMORY;
    }
    if (st != QMC_OK) {
        qmc_seq_destroy(s);
        return st;
    }
    s->ops->cursor_seek(s, s->cursor, 0);
    *out = s;
    return QMC_OK;
}

void qmc__seq_use_portable(qmc_seq *s)
{
    if (s->kind == QMC_SEQ_SOBOL)
        qmc__sobol_use_portable(s);
    else if (s->kind == QMC_SEQ_HALTON || s->kind == QMC_SEQ_HAMMERSLEY)
        qmc__halton_use_portable(s);
    s->next = qmc__seq_next_general;
}

void qmc_seq_destroy(qmc_seq *s)
{
    if (!s)
        return;
    qmc__alloc a = s->alloc;
    qmc__free(&a, s->dd);
    qmc__free(&a, s->halton_mem);
    qmc__free(&a, s->faure_c);
    qmc__free(&a, s->perm_mem);
    qmc__free(&a, s->sobol_dir);
    qmc__free(&a, s->sobol_key);
    qmc__free(&a, s->sobol_key52);
    qmc__free(&a, s->eicg_a);
    qmc__free(&a, s->eicg_b);
    qmc__free(&a, s->sobol_low_mem);
    qmc__free(&a, s->cursor_mem);
    qmc__free(&a, s);
}

unsigned qmc_seq_dims(const qmc_seq *s) { return s ? s->dims : 0; }

qmc_seq_kind qmc_seq_get_kind(const qmc_seq *s)
{
    return s ? s->kind : QMC_SEQ_HALTON;
}

qmc_scramble qmc_seq_get_scramble(const qmc_seq *s)
{
    return s ? s->scramble : QMC_SCRAMBLE_NONE;
}

uint64_t qmc_seq_max_index(const qmc_seq *s) { return s ? s->max_index : 0; }

qmc_status qmc_seq_point(const qmc_seq *s, uint64_t index, double *x)
{
    if (!s || !x)
        return QMC_ERR_INVALID_ARG;
    if (index > s->max_index)
        return QMC_ERR_RANGE;
    s->ops->point(s, index, 0, s->dims, x);
    return QMC_OK;
}

qmc_status qmc_seq_point_range(const qmc_seq *s, uint64_t index,
                               unsigned first, unsigned count, double *x)
{
    if (!s || (!x && count))
        return QMC_ERR_INVALID_ARG;
    if (first > s->dims || count > s->dims - first)
        return QMC_ERR_INVALID_ARG;
    if (index > s->max_index)
        return QMC_ERR_RANGE;
    if (count)
        s->ops->point(s, index, first, count, x);
    return QMC_OK;
}

qmc_status qmc_seq_points(const qmc_seq *s, uint64_t first, size_t count,
                          double *x)
{
    if (!s || (!x && count))
        return QMC_ERR_INVALID_ARG;
    if (count == 0)
        return QMC_OK;
    if (first > s->max_index || count - 1 > s->max_index - first)
        return QMC_ERR_RANGE;
    void *c;
    void *mem = cursor_alloc(s, &c);
    if (!mem)
        return QMC_ERR_OUT_OF_MEMORY;
    s->ops->cursor_seek(s, c, first);
    size_t k = 0;
    if (s->steps) {
        k = count - 1;
        s->steps(s, c, first, k, x);
    }
    for (; k < count; k++)
        s->ops->cursor_next(s, c, first + k, k + 1 < count,
                            x + k * (size_t)s->dims);
    qmc__free(&s->alloc, mem);
    return QMC_OK;
}

qmc_status qmc_seq_next(qmc_seq *s, double *x)
{
    if (!s || !x)
        return QMC_ERR_INVALID_ARG;
    return s->next(s, x);
}

qmc_status qmc__seq_next_general(qmc_seq *s, double *x)
{
    uint64_t i = s->cursor_index;
    int advance = i < s->max_index; /* false once done */
    if (advance && s->steps) {
        s->steps(s, s->cursor, i, 1, x);
        s->cursor_index = i + 1;
        return QMC_OK;
    }
    if (s->cursor_done)
        return QMC_ERR_RANGE;
    s->ops->cursor_next(s, s->cursor, i, advance, x);
    if (advance)
        s->cursor_index = i + 1;
    else
        s->cursor_done = 1;
    return QMC_OK;
}

qmc_status qmc_seq_next_n(qmc_seq *s, size_t count, double *x)
{
    if (!s || (!x && count))
        return QMC_ERR_INVALID_ARG;
    if (count == 0)
        return QMC_OK;
    const uint64_t i = s->cursor_index;
    if (s->cursor_done || count - 1 > s->max_index - i)
        return QMC_ERR_RANGE;
    const uint64_t last = i + (count - 1); /* <= max_index */
    size_t k = 0;
    if (s->steps) { /* the steps may not move the cursor past max_index */
        k = last < s->max_index ? count : count - 1;
        if (k)
            s->steps(s, s->cursor, i, k, x);
    }
    for (; k < count; k++)
        s->ops->cursor_next(s, s->cursor, i + k, i + k < s->max_index,
                            x + k * (size_t)s->dims);
    if (last < s->max_index) {
        s->cursor_index = last + 1;
    } else {
        s->cursor_index = last;
        s->cursor_done = 1;
    }
    return QMC_OK;
}

qmc_status qmc_seq_seek(qmc_seq *s, uint64_t index)
{
    if (!s)
        return QMC_ERR_INVALID_ARG;
    if (index > s->max_index)
        return QMC_ERR_RANGE;
    s->ops->cursor_seek(s, s->cursor, index);
    s->cursor_index = index;
    s->cursor_done = 0;
    return QMC_OK;
}

uint64_t qmc_seq_tell(const qmc_seq *s)
{
    if (!s)
        return 0;
    return s->cursor_done ? s->max_index : s->cursor_index;
}

const char *qmc_seq_kind_name(qmc_seq_kind kind)
{
    return (unsigned)kind < COUNT(kind_names) ? kind_names[kind] : NULL;
}

qmc_status qmc_seq_kind_from_name(const char *name, qmc_seq_kind *kind)
{
    if (!name || !kind)
        return QMC_ERR_INVALID_ARG;
    for (unsigned k = 0; k < COUNT(kind_names); k++) {
        if (strcmp(name, kind_names[k]) == 0) {
            *kind = (qmc_seq_kind)k;
            return QMC_OK;
        }
    }
    return QMC_ERR_INVALID_ARG;
}

const char *qmc_scramble_name(qmc_scramble scramble)
{
    return (unsigned)scramble < COUNT(scramble_names)
               ? scramble_names[scramble]
               : NULL;
}

qmc_status qmc_scramble_from_name(const char *name, qmc_scramble *scramble)
{
    if (!name || !scramble)
        return QMC_ERR_INVALID_ARG;
    for (unsigned k = 0; k < COUNT(scramble_names); k++) {
        if (strcmp(name, scramble_names[k]) == 0) {
            *scramble = (qmc_scramble)k;
            return QMC_OK;
        }
    }
    return QMC_ERR_INVALID_ARG;
}
