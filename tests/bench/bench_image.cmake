# bench_image: RGBE encode/decode throughput against stb_image and
# stb_image_write (libstb-dev), which also cross-check the files.
if(PKG_CONFIG_FOUND)
  pkg_check_modules(QMC_STB IMPORTED_TARGET stb)
endif()
if(QMC_STB_FOUND)
  add_executable(bench_image ${CMAKE_CURRENT_LIST_DIR}/bench_image.c)
  target_link_libraries(bench_image PRIVATE qmcgi_static PkgConfig::QMC_STB m)
else()
  message(STATUS "bench_image skipped: stb (libstb-dev) not found")
endif()
