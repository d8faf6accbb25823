/* Tests of the common module: status strings, version, allocator hooks,
 * options copying and error records. */
#include <stdio.h>
#include <string.h>

#include "qmc_test.h"
#include "common/internal.h"

static void status_strings_are_distinct_and_total(void **state)
{
    (void)state;
    const char *seen[QMC_ERR_INTERNAL + 1];
    for (int s = QMC_OK; s <= QMC_ERR_INTERNAL; s++) {
        seen[s] = qmc_status_string((qmc_status)s);
        assert_non_null(seen[s]);
        assert_string_not_equal(seen[s], "unknown status");
        for (int t = 0; t < s; t++)
            assert_string_not_equal(seen[s], seen[t]);
    }
    assert_string_equal(qmc_status_string((qmc_status)999), "unknown status");
    assert_string_equal(qmc_status_string((qmc_status)-1), "unknown status");
}

static void status_values_are_pinned(void **state)
{
    (void)state;
    /* The ABI promise: these numbers never change. */
    assert_int_equal(QMC_OK, 0);
    assert_int_equal(QMC_ERR_INVALID_ARG, 1);
    assert_int_equal(QMC_ERR_OUT_OF_MEMORY, 2);
    assert_int_equal(QMC_ERR_RANGE, 3);
    assert_int_equal(QMC_ERR_IO, 4);
    assert_int_equal(QMC_ERR_PARSE, 5);
    assert_int_equal(QMC_ERR_UNSUPPORTED, 6);
    assert_int_equal(QMC_ERR_STATE, 7);
    assert_int_equal(QMC_ERR_NUMERIC, 8);
    assert_int_equal(QMC_ERR_INTERNAL, 9);
}

static void version_matches_header(void **state)
{
    (void)state;
    assert_int_equal(qmc_version(), QMC_VERSION_NUMBER);
    assert_string_equal(qmc_version_string(), QMC_VERSION_STRING);
    char buf[32];
    snprintf(buf, sizeof buf, "%d.%d.%d", QMC_VERSION_MAJOR,
             QMC_VERSION_MINOR, QMC_VERSION_PATCH);
    assert_string_equal(qmc_version_string(), buf);
}

static void allocator_hooks_are_used(void **state)
{
    (void)state;
    qmc_test_alloc t = {0, 0, 0};
    qmc_allocator hooks = qmc_test_allocator(&t);
    qmc__alloc a;
    assert_int_equal(qmc__alloc_init(&a, &hooks), QMC_OK);
    void *p = qmc__malloc(&a, 100);
    assert_non_null(p);
    assert_int_equal(t.live, 1);
    qmc__free(&a, p);
    assert_int_equal(t.live, 0);
    /* overflow in n * size is refused, not wrapped */
    assert_null(qmc__calloc(&a, SIZE_MAX / 2, 4));
    t.fail_at = t.calls + 1;
    assert_null(qmc__malloc(&a, 8));
    qmc_allocator half = {qmc_test_alloc_fn, NULL, &t};
    assert_int_equal(qmc__alloc_init(&a, &half), QMC_ERR_INVALID_ARG);
}

typedef struct v1_opts { size_t struct_size; int a; } v1_opts;
typedef struct v2_opts { size_t struct_size; int a; double b; } v2_opts;

static void options_copy_accepts_older_refuses_newer(void **state)
{
    (void)state;
    v2_opts dst = {sizeof(v2_opts), 1, 2.5};
    v1_opts old = {sizeof(v1_opts), 7};
    assert_int_equal(qmc__options_copy(&dst, sizeof dst, &old), QMC_OK);
    assert_int_equal(dst.a, 7);
    assert_true(dst.b == 2.5); /* kept its default */
    assert_int_equal(dst.struct_size, sizeof(v2_opts));
    v1_opts small = {sizeof(v1_opts), 3};
    v2_opts newer = {sizeof(v2_opts), 4, 1.0};
    assert_int_equal(qmc__options_copy(&small, sizeof small, &newer),
                     QMC_ERR_INVALID_ARG);
    v2_opts zero = {0, 0, 0};
    assert_int_equal(qmc__options_copy(&dst, sizeof dst, &zero),
                     QMC_ERR_INVALID_ARG);
    assert_int_equal(qmc__options_copy(&dst, sizeof dst, NULL), QMC_OK);
}

static void error_info_formats_location(void **state)
{
    (void)state;
    qmc_error_info e;
    char buf[512];
    qmc__error_set(&e, QMC_ERR_PARSE, "scene.mgf", 12, 5, "bad token '%s'",
                   "fx");
    assert_int_equal(e.status, QMC_ERR_PARSE);
    size_t n = qmc_error_format(&e, buf, sizeof buf);
    assert_string_equal(buf, "scene.mgf:12:5: bad token 'fx'");
    assert_int_equal(n, strlen(buf));
    /* truncation keeps a terminated string and reports the full length */
    char small[8];
    assert_int_equal(qmc_error_format(&e, small, sizeof small), n);
    assert_int_equal(strlen(small), 7);
    /* an over-long file name is truncated, not overflowed */
    char longname[1000];
    memset(longname, 'a', sizeof longname - 1);
    longname[sizeof longname - 1] = '\0';
    qmc__error_set(&e, QMC_ERR_IO, longname, 0, 0, "x");
    assert_int_equal(strlen(e.file), QMC_ERROR_PATH_MAX - 1);
    assert_int_equal(qmc__error_set(NULL, QMC_ERR_IO, "f", 1, 1, "m"),
                     QMC_ERR_IO);
    e.file[0] = '\0';
    e.message[0] = '\0';
    qmc_error_format(&e, buf, sizeof buf);
    assert_string_equal(buf, qmc_status_string(QMC_ERR_IO));
}

static void mix_is_bijective_on_a_sample(void **state)
{
    (void)state;
    /* distinct inputs stay distinct (a bijection never collides) */
    uint64_t prev = qmc__mix64(0);
    for (uint64_t i = 1; i < 1000; i++) {
        uint64_t h = qmc__mix64(i);
        assert_true(h != prev);
        prev = h;
    }
    assert_true(qmc__hash3(1, 2, 3) != qmc__hash3(1, 3, 2));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(status_strings_are_distinct_and_total),
        cmocka_unit_test(status_values_are_pinned),
        cmocka_unit_test(version_matches_header),
        cmocka_unit_test(allocator_hooks_are_used),
        cmocka_unit_test(options_copy_accepts_older_refuses_newer),
        cmocka_unit_test(error_info_formats_location),
        cmocka_unit_test(mix_is_bijective_on_a_sample),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
