# bench_scene: the per-scene table of docs/scene.md (counts, flux, effects)
# and load times of the MGF loader against a read-and-lex baseline (fread
# plus strtod of every number) measured in the same run. No peer library.
add_executable(bench_scene ${CMAKE_CURRENT_LIST_DIR}/bench_scene.c)
target_link_libraries(bench_scene PRIVATE qmcgi_static)
target_compile_definitions(bench_scene PRIVATE
  QMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  QMC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
