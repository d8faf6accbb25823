/*
 * qmcgi_py_layout: print sizeof and the offsetof of every field of the C
 * structs that the Python package mirrors with ctypes (python/qmcgi/
 * _lib.py), one "Struct field offset" line each, so that test_layout.py
 * can compare them with ctypes' layout. The field lists name the C
 * fields; a field renamed or moved in a header breaks the build or the
 * test, not a caller's memory.
 */
#include <stddef.h>
#include <stdio.h>

#include <qmcgi/qmcgi.h>

#define SIZE(py, c) printf("%s sizeof %zu\n", py, sizeof(c))
#define FIELD(py, c, f) printf("%s %s %zu\n", py, #f, offsetof(c, f))

int main(void)
{
    SIZE("ErrorInfo", qmc_error_info);
    FIELD("ErrorInfo", qmc_error_info, status);
    FIELD("ErrorInfo", qmc_error_info, file);
    FIELD("ErrorInfo", qmc_error_info, line);
    FIELD("ErrorInfo", qmc_error_info, column);
    FIELD("ErrorInfo", qmc_error_info, message);

    SIZE("SeqOptions", qmc_seq_options);
    FIELD("SeqOptions", qmc_seq_options, struct_size);
    FIELD("SeqOptions", qmc_seq_options, scramble);
    FIELD("SeqOptions", qmc_seq_options, seed);
    FIELD("SeqOptions", qmc_seq_options, point_count);
    FIELD("SeqOptions", qmc_seq_options, allocator);

    SIZE("Photon", qmc_photon);
    FIELD("Photon", qmc_photon, pos);
    FIELD("Photon", qmc_photon, dir);
    FIELD("Photon", qmc_photon, power);
    FIELD("Photon", qmc_photon, flags);

    SIZE("PhotonmapOptions", qmc_photonmap_options);
    FIELD("PhotonmapOptions", qmc_photonmap_options, struct_size);
    FIELD("PhotonmapOptions", qmc_photonmap_options, mode);
    FIELD("PhotonmapOptions", qmc_photonmap_options, initial_capacity);
    FIELD("PhotonmapOptions", qmc_photonmap_options, allocator);

    SIZE("EstimateOptions", qmc_photon_estimate_options);
    FIELD("EstimateOptions", qmc_photon_estimate_options, struct_size);
    FIELD("EstimateOptions", qmc_photon_estimate_options, kernel);
    FIELD("EstimateOptions", qmc_photon_estimate_options, radius);
    FIELD("EstimateOptions", qmc_photon_estimate_options, k);
    FIELD("EstimateOptions", qmc_photon_estimate_options, scratch);
    FIELD("EstimateOptions", qmc_photon_estimate_options, scratch_dist2);
    FIELD("EstimateOptions", qmc_photon_estimate_options, cone_k);
    FIELD("EstimateOptions", qmc_photon_estimate_options, plane_tol);
    FIELD("EstimateOptions", qmc_photon_estimate_options, flags_mask);
    FIELD("EstimateOptions", qmc_photon_estimate_options, flags_value);

    SIZE("SceneInfo", qmc_scene_info);
    FIELD("SceneInfo", qmc_scene_info, struct_size);
    FIELD("SceneInfo", qmc_scene_info, vertex_count);
    FIELD("SceneInfo", qmc_scene_info, triangle_count);
    FIELD("SceneInfo", qmc_scene_info, element_count);
    FIELD("SceneInfo", qmc_scene_info, material_count);
    FIELD("SceneInfo", qmc_scene_info, emitter_count);
    FIELD("SceneInfo", qmc_scene_info, warning_count);
    FIELD("SceneInfo", qmc_scene_info, total_area);
    FIELD("SceneInfo", qmc_scene_info, emitted_flux);
    FIELD("SceneInfo", qmc_scene_info, has_diffuse);
    FIELD("SceneInfo", qmc_scene_info, has_specular);
    FIELD("SceneInfo", qmc_scene_info, has_transmission);
    FIELD("SceneInfo", qmc_scene_info, has_emitters);
    FIELD("SceneInfo", qmc_scene_info, has_shading_normals);
    FIELD("SceneInfo", qmc_scene_info, closed);
    FIELD("SceneInfo", qmc_scene_info, bounds_min);
    FIELD("SceneInfo", qmc_scene_info, bounds_max);
    FIELD("SceneInfo", qmc_scene_info, element_area_min);
    FIELD("SceneInfo", qmc_scene_info, element_area_max);
    FIELD("SceneInfo", qmc_scene_info, face_count);
    FIELD("SceneInfo", qmc_scene_info, mesh_max_edge);
    FIELD("SceneInfo", qmc_scene_info, mesh_max_area);

    SIZE("MeshOptions", qmc_scene_mesh_options);
    FIELD("MeshOptions", qmc_scene_mesh_options, struct_size);
    FIELD("MeshOptions", qmc_scene_mesh_options, max_edge);
    FIELD("MeshOptions", qmc_scene_mesh_options, max_area);
    FIELD("MeshOptions", qmc_scene_mesh_options, relative_edge);
    FIELD("MeshOptions", qmc_scene_mesh_options, target_elements);
    FIELD("MeshOptions", qmc_scene_mesh_options, conforming);
    FIELD("MeshOptions", qmc_scene_mesh_options, allocator);

    SIZE("GiOptions", qmc_gi_options);
    FIELD("GiOptions", qmc_gi_options, struct_size);
    FIELD("GiOptions", qmc_gi_options, sampler);
    FIELD("GiOptions", qmc_gi_options, scramble);
    FIELD("GiOptions", qmc_gi_options, seed);
    FIELD("GiOptions", qmc_gi_options, termination);
    FIELD("GiOptions", qmc_gi_options, max_depth);
    FIELD("GiOptions", qmc_gi_options, eps);
    FIELD("GiOptions", qmc_gi_options, dn);
    FIELD("GiOptions", qmc_gi_options, T);
    FIELD("GiOptions", qmc_gi_options, max_paths);
    FIELD("GiOptions", qmc_gi_options, threads);
    FIELD("GiOptions", qmc_gi_options, samples_per_pixel);
    FIELD("GiOptions", qmc_gi_options, direct_samples);
    FIELD("GiOptions", qmc_gi_options, indirect_rays);
    FIELD("GiOptions", qmc_gi_options, buffer_size);
    FIELD("GiOptions", qmc_gi_options, specular_depth);
    FIELD("GiOptions", qmc_gi_options, photon_radius);
    FIELD("GiOptions", qmc_gi_options, progress);
    FIELD("GiOptions", qmc_gi_options, progress_user);
    FIELD("GiOptions", qmc_gi_options, allocator);
    FIELD("GiOptions", qmc_gi_options, scatter);
    FIELD("GiOptions", qmc_gi_options, indirect);
    FIELD("GiOptions", qmc_gi_options, gather_photons);
    FIELD("GiOptions", qmc_gi_options, gather_radius);
    FIELD("GiOptions", qmc_gi_options, mesh);
    FIELD("GiOptions", qmc_gi_options, photon_nearest);
    FIELD("GiOptions", qmc_gi_options, lamps);
    FIELD("GiOptions", qmc_gi_options, method);
    FIELD("GiOptions", qmc_gi_options, target_error);
    FIELD("GiOptions", qmc_gi_options, time_budget);
    FIELD("GiOptions", qmc_gi_options, max_passes);
    FIELD("GiOptions", qmc_gi_options, min_passes);
    FIELD("GiOptions", qmc_gi_options, adaptive_samples);
    FIELD("GiOptions", qmc_gi_options, max_indirect_rays);
    FIELD("GiOptions", qmc_gi_options, reachable_area);
    FIELD("GiOptions", qmc_gi_options, surface_fraction);

    SIZE("ImageReport", qmc_gi_image_report);
    FIELD("ImageReport", qmc_gi_image_report, struct_size);
    FIELD("ImageReport", qmc_gi_image_report, passes);
    FIELD("ImageReport", qmc_gi_image_report, stop);
    FIELD("ImageReport", qmc_gi_image_report, estimated_rmse);
    FIELD("ImageReport", qmc_gi_image_report, mean_luminance);
    FIELD("ImageReport", qmc_gi_image_report, seconds);
    FIELD("ImageReport", qmc_gi_image_report, paths);
    FIELD("ImageReport", qmc_gi_image_report, rays);
    FIELD("ImageReport", qmc_gi_image_report, estimated_noise);
    FIELD("ImageReport", qmc_gi_image_report, estimated_bias);
    FIELD("ImageReport", qmc_gi_image_report, estimated_surface_error);
    FIELD("ImageReport", qmc_gi_image_report, surfaces);
    FIELD("ImageReport", qmc_gi_image_report, surface_face);

    SIZE("GiReport", qmc_gi_report);
    FIELD("GiReport", qmc_gi_report, struct_size);
    FIELD("GiReport", qmc_gi_report, paths);
    FIELD("GiReport", qmc_gi_report, converged);
    FIELD("GiReport", qmc_gi_report, effects);
    FIELD("GiReport", qmc_gi_report, delta);
    FIELD("GiReport", qmc_gi_report, delta_count);
    FIELD("GiReport", qmc_gi_report, rays);
    FIELD("GiReport", qmc_gi_report, hits);
    FIELD("GiReport", qmc_gi_report, photons);
    FIELD("GiReport", qmc_gi_report, caustic_photons);
    FIELD("GiReport", qmc_gi_report, seconds_paths);
    FIELD("GiReport", qmc_gi_report, seconds_reduce);
    FIELD("GiReport", qmc_gi_report, seconds_balance);
    FIELD("GiReport", qmc_gi_report, emitter_radiance);
    FIELD("GiReport", qmc_gi_report, elements);
    FIELD("GiReport", qmc_gi_report, element_max_edge);

    SIZE("Camera", qmc_camera);
    FIELD("Camera", qmc_camera, vp);
    FIELD("Camera", qmc_camera, vd);
    FIELD("Camera", qmc_camera, vu);
    FIELD("Camera", qmc_camera, vh);
    FIELD("Camera", qmc_camera, vv);

    SIZE("RenderStats", qmc_gi_render_stats);
    FIELD("RenderStats", qmc_gi_render_stats, struct_size);
    FIELD("RenderStats", qmc_gi_render_stats, seconds_total);
    FIELD("RenderStats", qmc_gi_render_stats, seconds_indirect_filter);
    FIELD("RenderStats", qmc_gi_render_stats, rays);
    FIELD("RenderStats", qmc_gi_render_stats, indirect_rays);
    FIELD("RenderStats", qmc_gi_render_stats, thread_seconds_camera);
    FIELD("RenderStats", qmc_gi_render_stats, thread_seconds_direct);
    FIELD("RenderStats", qmc_gi_render_stats, thread_seconds_indirect);
    FIELD("RenderStats", qmc_gi_render_stats, thread_seconds_specular);
    FIELD("RenderStats", qmc_gi_render_stats, thread_seconds_caustics);

    SIZE("ImageOptions", qmc_image_options);
    FIELD("ImageOptions", qmc_image_options, struct_size);
    FIELD("ImageOptions", qmc_image_options, allocator);
    FIELD("ImageOptions", qmc_image_options, apply_exposure);
    FIELD("ImageOptions", qmc_image_options, max_pixels);
    return 0;
}
