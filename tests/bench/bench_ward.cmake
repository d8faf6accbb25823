# bench_ward: Ward BRDF throughput against a textbook baseline written in
# the benchmark itself (no packaged C library implements Ward's BRDF), and
# the albedo table of docs/ward.md (bench_ward --albedo-table).
add_executable(bench_ward ${CMAKE_CURRENT_LIST_DIR}/bench_ward.c)
target_link_libraries(bench_ward PRIVATE qmcgi_static)
