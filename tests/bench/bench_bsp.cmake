# bench_bsp: build time and rays/s of the kd-tree against Embree 3
# (libembree-dev; its CMake package is embree, version 3).
find_package(embree 3 CONFIG QUIET)
find_package(Threads)
if(embree_FOUND AND Threads_FOUND)
  add_executable(bench_bsp ${CMAKE_CURRENT_LIST_DIR}/bench_bsp.c)
  target_link_libraries(bench_bsp PRIVATE qmcgi_static embree Threads::Threads m)
else()
  message(STATUS "bench_bsp skipped: Embree 3 (libembree-dev) not found")
endif()
