# Benchmarks: built, never run by ctest. Each module's benchmark is
# described in its own tests/bench/bench_<module>.cmake, which finds the
# peer library it is measured against and skips itself if it is missing.
find_package(PkgConfig)
include(CheckLanguage)
check_language(CXX)
if(CMAKE_CXX_COMPILER)
  enable_language(CXX)
  set(CMAKE_CXX_STANDARD 17)
endif()
file(GLOB _qmc_bench_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cmake)
foreach(_f IN LISTS _qmc_bench_files)
  get_filename_component(_module ${_f} NAME_WE)
  string(REGEX REPLACE "^bench_" "" _module ${_module})
  if(_module IN_LIST QMCGI_BUILT_MODULES)
    include(${_f})
  endif()
endforeach()
