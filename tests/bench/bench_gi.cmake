# bench_gi: the solver's phases on real scenes, against the ray caster's
# own speed on rays of the same kind (bench_gi SCENE.mgf ...).
add_executable(bench_gi ${CMAKE_CURRENT_LIST_DIR}/bench_gi.c)
target_link_libraries(bench_gi PRIVATE qmcgi_static)

# bench_image_error: an image's error against a reference, pass by pass
# (scripts/image-curves.sh).
add_executable(bench_image_error ${CMAKE_CURRENT_LIST_DIR}/bench_image_error.c)
target_link_libraries(bench_image_error PRIVATE qmcgi_static)
