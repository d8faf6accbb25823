# bench_photonmap: the photon map against nanoflann (libnanoflann-dev, a
# header-only C++ library) and a brute-force scan. Needs a C++ compiler.
find_path(QMC_NANOFLANN_INCLUDE nanoflann.hpp)
if(CMAKE_CXX_COMPILER AND QMC_NANOFLANN_INCLUDE)
  add_executable(bench_photonmap ${CMAKE_CURRENT_LIST_DIR}/bench_photonmap.cpp)
  target_include_directories(bench_photonmap PRIVATE ${QMC_NANOFLANN_INCLUDE})
  target_link_libraries(bench_photonmap PRIVATE qmcgi_static)
else()
  message(STATUS "bench_photonmap skipped: nanoflann (libnanoflann-dev) or a C++ compiler not found")
endif()
