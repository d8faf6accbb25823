# bench_gi: the solver's phases on real scenes, against the ray caster's
# own speed on rays of the same kind (bench_gi SCENE.mgf ...).
add_executable(bench_gi ${CMAKE_CURRENT_LIST_DIR}/bench_gi.c)
target_link_libraries(bench_gi PRIVATE qmcgi_static)
