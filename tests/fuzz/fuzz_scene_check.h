/* What every scene harness checks of a load: a scene on success with
 * its arrays consistent, or on failure no scene and the status in the
 * error record. Aborts otherwise (libFuzzer then keeps the input). */
#ifndef QMC_FUZZ_SCENE_CHECK_H
#define QMC_FUZZ_SCENE_CHECK_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "qmcgi/scene.h"

static void check_load(qmc_status st, qmc_scene *s, const qmc_error_info *e)
{
    if (st != QMC_OK) {
        if (s != NULL || e->status != st || e->message[0] == 0)
            abort();
        return;
    }
    qmc_scene_info in;
    memset(&in, 0, sizeof in);
    in.struct_size = sizeof in;
    if (qmc_scene_get_info(s, &in) != QMC_OK)
        abort();
    size_t nv, nt, ne = in.element_count;
    qmc_scene_vertices(s, &nv);
    const uint32_t *tri = qmc_scene_triangles(s, &nt);
    const uint32_t *te = qmc_scene_triangle_elements(s, NULL);
    for (size_t t = 0; t < 3 * nt; t++)
        if (tri[t] >= nv)
            abort();
    for (size_t t = 0; t < nt; t++)
        if (te[t] >= ne)
            abort();
    /* finite areas and materials in their ranges */
    if (!isfinite(in.total_area) || !isfinite(in.emitted_flux))
        abort();
    for (size_t k = 0; k < ne; k++) {
        const qmc_scene_element *el = qmc_scene_element_get(s, k);
        if (!(el->area > 0) || !isfinite(el->area) ||
            el->material >= in.material_count)
            abort();
    }
    for (size_t i = 0; i < in.material_count; i++) {
        const qmc_material *m = qmc_scene_material_get(s, i);
        for (int c = 0; c < 3; c++)
            if (!(m->rho_d[c] >= 0 && m->rho_d[c] + m->rho_s[c] <= 1 + 1e-12 &&
                  m->rho_s[c] >= 0 && m->emission[c] >= 0 &&
                  isfinite(m->emission[c])))
                abort();
        if (!(m->alpha >= 0) || !isfinite(m->alpha))
            abort();
    }
    qmc_scene_destroy(s);
}

#endif
