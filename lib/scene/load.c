/*
 * qmc_scene_load: the scene loader chosen by the file name's extension.
 *
 * SPDX-License-Identifier: MIT
 */
#include <string.h>

#include "scene/scene_internal.h"

static int ends_with_ci(const char *s, const char *ext)
{
    size_t n = strlen(s), m = strlen(ext);
    if (n < m)
        return 0;
    for (size_t i = 0; i < m; i++) {
        char c = s[n - m + i];
        if (c >= 'A' && c <= 'Z')
            c = (char)(c - 'A' + 'a');
        if (c != ext[i])
            return 0;
    }
    return 1;
}

qmc_status qmc_scene_load(qmc_scene **out, const char *path,
                          const qmc_scene_options *opt, qmc_error_info *err)
{
    if (!path) {
        if (out)
            *out = NULL;
        return qmc__error_set(err, QMC_ERR_INVALID_ARG, NULL, 0, 0,
                              "path is NULL");
    }
    if (ends_with_ci(path, ".mgf"))
        return qmc_scene_load_mgf_opt(out, path, opt, err);
    if (ends_with_ci(path, ".obj"))
        return qmc_scene_load_obj(out, path, opt, err);
    if (ends_with_ci(path, ".ply"))
        return qmc_scene_load_ply(out, path, opt, err);
    if (out)
        *out = NULL;
    return qmc__error_set(err, QMC_ERR_UNSUPPORTED, path, 0, 0,
                          "unknown scene format: the name must end in .mgf, "
                          ".obj or .ply");
}
