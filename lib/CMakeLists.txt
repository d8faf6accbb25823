# Every module is one folder under lib/ (DESIGN.md section 2); its .c files
# are compiled into the one library.
set(_qmc_sources)
foreach(_m IN LISTS QMCGI_BUILT_MODULES)
  file(GLOB _s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${_m}/*.c)
  list(APPEND _qmc_sources ${_s})
endforeach()

# One set of objects, compiled once (position-independent, hidden
# visibility), linked into both the shared and the static library.
add_library(qmcgi_objects OBJECT ${_qmc_sources})
set_target_properties(qmcgi_objects PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(qmcgi_objects PRIVATE QMC_BUILDING_SHARED)
# The ray caster's watertight triangle test and its conservative box
# tests count on every float product and sum being rounded on its own;
# GNU C modes would contract them into multiply-adds where the target
# has FMA (the AVX-512 traversal's has).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang" AND "bsp" IN_LIST QMCGI_BUILT_MODULES)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/bsp/bsp_query.c
    PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()
target_include_directories(qmcgi_objects
  PUBLIC  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# OpenEXR output (image module) through OpenEXR's C library, when found.
option(QMCGI_WITH_OPENEXR "Write OpenEXR pictures (needs OpenEXRCore, Debian libopenexr-dev)" ON)
set(_qmc_exr_lib)
if(QMCGI_WITH_OPENEXR AND "image" IN_LIST QMCGI_BUILT_MODULES)
  find_path(QMCGI_OPENEXR_INCLUDE_DIR openexr.h PATH_SUFFIXES OpenEXR)
  find_library(QMCGI_OPENEXR_CORE NAMES OpenEXRCore-3_1 OpenEXRCore-3_2 OpenEXRCore)
  if(QMCGI_OPENEXR_INCLUDE_DIR AND QMCGI_OPENEXR_CORE)
    message(STATUS "qmcgi: OpenEXR output with ${QMCGI_OPENEXR_CORE}")
    target_include_directories(qmcgi_objects SYSTEM PRIVATE ${QMCGI_OPENEXR_INCLUDE_DIR})
    target_compile_definitions(qmcgi_objects PRIVATE QMC_HAVE_OPENEXR)
    set(_qmc_exr_lib ${QMCGI_OPENEXR_CORE})
    get_filename_component(_qmc_exr_name ${QMCGI_OPENEXR_CORE} NAME_WE)
    string(REGEX REPLACE "^lib" "-l" QMCGI_PC_EXR "${_qmc_exr_name}")
  else()
    message(STATUS "qmcgi: no OpenEXRCore found: .exr output gives QMC_ERR_UNSUPPORTED")
  endif()
endif()

find_library(QMCGI_LIBM m)
# The solver runs its passes on a thread pool of its own.
find_package(Threads REQUIRED)
set(_qmc_targets)

if(QMCGI_BUILD_SHARED)
  add_library(qmcgi_shared SHARED $<TARGET_OBJECTS:qmcgi_objects>)
  set_target_properties(qmcgi_shared PROPERTIES
    OUTPUT_NAME qmcgi
    EXPORT_NAME shared
    VERSION ${PROJECT_VERSION}
    SOVERSION ${QMCGI_SOVERSION}
    C_VISIBILITY_PRESET hidden)
  target_include_directories(qmcgi_shared PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(qmcgi_shared INTERFACE QMC_USING_SHARED)
  # Versioned symbols (lib/qmcgi.map), where the linker takes a script.
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE AND NOT WIN32)
    target_link_options(qmcgi_shared PRIVATE
      -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/qmcgi.map)
    set_target_properties(qmcgi_shared PROPERTIES
      LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/qmcgi.map)
  endif()
  if(QMCGI_LIBM)
    target_link_libraries(qmcgi_shared PRIVATE m)
  endif()
  target_link_libraries(qmcgi_shared PRIVATE Threads::Threads ${_qmc_exr_lib})
  add_library(qmcgi::shared ALIAS qmcgi_shared)
  list(APPEND _qmc_targets qmcgi_shared)
endif()

if(QMCGI_BUILD_STATIC)
  add_library(qmcgi_static STATIC $<TARGET_OBJECTS:qmcgi_objects>)
  set_target_properties(qmcgi_static PROPERTIES
    OUTPUT_NAME qmcgi
    EXPORT_NAME static)
  target_include_directories(qmcgi_static PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(QMCGI_LIBM)
    target_link_libraries(qmcgi_static PUBLIC m)
  endif()
  target_link_libraries(qmcgi_static PUBLIC Threads::Threads ${_qmc_exr_lib})
  add_library(qmcgi::static ALIAS qmcgi_static)
  list(APPEND _qmc_targets qmcgi_static)
endif()

if(TARGET qmcgi_shared)
  add_library(qmcgi::qmcgi ALIAS qmcgi_shared)
else()
  add_library(qmcgi::qmcgi ALIAS qmcgi_static)
endif()

install(TARGETS ${_qmc_targets} EXPORT qmcgiTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The .pc file locates the prefix from its own place, so that an install
# moved (or made with cmake --install --prefix) stays usable.
file(RELATIVE_PATH QMCGI_PC_TO_PREFIX
     /qmc_root/${CMAKE_INSTALL_LIBDIR}/pkgconfig /qmc_root)
# the modules this build holds (QMCGI_MODULES), for pkg-config
# --variable=modules qmcgi
string(REPLACE ";" " " QMCGI_MODULE_LIST_PC "${QMCGI_BUILT_MODULES}")
configure_file(qmcgi.pc.in ${PROJECT_BINARY_DIR}/qmcgi.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/qmcgi.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
