cmake_minimum_required(VERSION 3.20)

# The version lives in include/qmcgi/common.h alone; read it from there.
file(STRINGS include/qmcgi/common.h _qmc_version_lines
     REGEX "^#define QMC_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(_line IN LISTS _qmc_version_lines)
  string(REGEX MATCH "QMC_VERSION_([A-Z]+) ([0-9]+)" _ "${_line}")
  set(_qmc_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
endforeach()

project(qmcgi
  VERSION ${_qmc_MAJOR}.${_qmc_MINOR}.${_qmc_PATCH}
  DESCRIPTION "Quasi-Monte Carlo global illumination library"
  LANGUAGES C)

# ABI version of the shared object, separate from the product version:
# bumped only when the ABI breaks.
set(QMCGI_SOVERSION 0)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

include(GNUInstallDirs)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_qmc_top ON)
else()
  set(_qmc_top OFF)
endif()

option(QMCGI_BUILD_SHARED "Build the shared library" ON)
option(QMCGI_BUILD_STATIC "Build the static library" ON)
option(QMCGI_BUILD_TESTS "Build the cmocka tests" ${_qmc_top})
option(QMCGI_BUILD_EXAMPLES "Build the example programs" ${_qmc_top})
option(QMCGI_BUILD_BENCHMARKS "Build the benchmarks (need peer libraries)" ${_qmc_top})
set(QMCGI_MODULES "all" CACHE STRING
  "Modules to build (folders of lib/, ;-separated), or all; common is always built")
option(QMCGI_WERROR "Treat warnings as errors (-Wall -Wextra -Wpedantic -Werror)" OFF)
option(QMCGI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (ON), or ThreadSanitizer (thread)" OFF)
option(QMCGI_BUILD_PYTHON "Build and install the Python package (python/; needs NumPy)" ON)

if(NOT QMCGI_BUILD_SHARED AND NOT QMCGI_BUILD_STATIC)
  message(FATAL_ERROR "qmcgi: enable QMCGI_BUILD_SHARED or QMCGI_BUILD_STATIC")
endif()

if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Wpedantic)
  if(QMCGI_WERROR)
    add_compile_options(-Werror)
  endif()
  # TSan cannot be combined with ASan: it gets a build tree of its own.
  if(QMCGI_SANITIZE STREQUAL "thread")
    add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
    add_link_options(-fsanitize=thread)
  elseif(QMCGI_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

# The modules present under lib/, filtered by QMCGI_MODULES.
file(GLOB _qmc_module_dirs LIST_DIRECTORIES true RELATIVE ${PROJECT_SOURCE_DIR}/lib
     CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/*)
set(QMCGI_BUILT_MODULES common)
foreach(_m IN LISTS _qmc_module_dirs)
  if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/lib/${_m} AND NOT _m STREQUAL "common")
    if(QMCGI_MODULES STREQUAL "all" OR _m IN_LIST QMCGI_MODULES)
      list(APPEND QMCGI_BUILT_MODULES ${_m})
    endif()
  endif()
endforeach()
# The solver stands on the other modules (DESIGN.md section 2).
if("gi" IN_LIST QMCGI_BUILT_MODULES)
  foreach(_m seq ward bsp photonmap scene)
    if(NOT _m IN_LIST QMCGI_BUILT_MODULES)
      list(APPEND QMCGI_BUILT_MODULES ${_m})
    endif()
  endforeach()
endif()
message(STATUS "qmcgi modules: ${QMCGI_BUILT_MODULES}")

add_subdirectory(lib)

if(QMCGI_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(QMCGI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(QMCGI_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()

if(QMCGI_BUILD_PYTHON AND TARGET qmcgi_shared)
  add_subdirectory(python)
endif()

# ---- install: headers, pkg-config, CMake package --------------------------
# The headers of the modules built, and no others: a program that
# includes a module this build left out fails at compile time, not at
# link time. A partial build installs an umbrella qmcgi.h of its own
# modules; the .pc file's `modules` variable and the CMake package's
# components (find_package(qmcgi COMPONENTS gi)) name them too.
set(_qmc_all_modules ON)
foreach(_m IN LISTS _qmc_module_dirs)
  if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/lib/${_m} AND NOT _m IN_LIST QMCGI_BUILT_MODULES)
    set(_qmc_all_modules OFF)
  endif()
endforeach()
set(_qmc_headers)
set(_qmc_umbrella_includes)
foreach(_m IN LISTS QMCGI_BUILT_MODULES)
  if(EXISTS ${PROJECT_SOURCE_DIR}/include/qmcgi/${_m}.h)
    list(APPEND _qmc_headers ${PROJECT_SOURCE_DIR}/include/qmcgi/${_m}.h)
    string(APPEND _qmc_umbrella_includes "#include \"qmcgi/${_m}.h\"\n")
  endif()
endforeach()
if(_qmc_all_modules)
  list(APPEND _qmc_headers ${PROJECT_SOURCE_DIR}/include/qmcgi/qmcgi.h)
else()
  string(REPLACE ";" " " QMCGI_MODULE_LIST "${QMCGI_BUILT_MODULES}")
  set(QMCGI_UMBRELLA_INCLUDES "${_qmc_umbrella_includes}")
  configure_file(cmake/qmcgi_partial.h.in ${PROJECT_BINARY_DIR}/include/qmcgi/qmcgi.h @ONLY)
  list(APPEND _qmc_headers ${PROJECT_BINARY_DIR}/include/qmcgi/qmcgi.h)
endif()
install(FILES ${_qmc_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/qmcgi)
install(FILES LICENSE THIRD-PARTY-NOTICES.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/qmcgi)

include(CMakePackageConfigHelpers)
set(_qmc_cmakedir ${CMAKE_INSTALL_LIBDIR}/cmake/qmcgi)
install(EXPORT qmcgiTargets NAMESPACE qmcgi:: DESTINATION ${_qmc_cmakedir})
configure_package_config_file(cmake/qmcgiConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/qmcgiConfig.cmake
  INSTALL_DESTINATION ${_qmc_cmakedir})
write_basic_package_version_file(
  ${CMAKE_CURRENT_BINARY_DIR}/qmcgiConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/qmcgiConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/qmcgiConfigVersion.cmake
        DESTINATION ${_qmc_cmakedir})
