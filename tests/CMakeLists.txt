# cmocka binaries: tests/test_<module>.c -> test_<module>, and
# tests/test_<module>_<part>.c for a module's tests in several binaries.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_package(Threads REQUIRED)

file(GLOB _qmc_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(_src IN LISTS _qmc_test_sources)
  get_filename_component(_name ${_src} NAME_WE)
  string(REGEX REPLACE "^test_([a-z]+).*$" "\\1" _module ${_name})
  if(NOT _module IN_LIST QMCGI_BUILT_MODULES)
    continue()
  endif()
  add_executable(${_name} ${_src})
  # Tests link the static library so they may also reach private helpers.
  target_link_libraries(${_name} PRIVATE qmcgi_static PkgConfig::CMOCKA Threads::Threads)
  target_include_directories(${_name} PRIVATE ${PROJECT_SOURCE_DIR}/lib
                                              ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${_name} PRIVATE
    QMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    QMC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  add_test(NAME ${_name} COMMAND ${_name})
  set_tests_properties(${_name} PROPERTIES TIMEOUT 600)
endforeach()

# The OpenEXR tests read the files back through OpenEXR's own decoder.
if(TARGET test_image_formats AND QMCGI_OPENEXR_CORE AND QMCGI_OPENEXR_INCLUDE_DIR
   AND QMCGI_WITH_OPENEXR)
  target_include_directories(test_image_formats SYSTEM PRIVATE ${QMCGI_OPENEXR_INCLUDE_DIR})
  target_compile_definitions(test_image_formats PRIVATE QMC_HAVE_OPENEXR)
endif()

# The ray caster's tests again, on its other structure (QMC_BSP_KDTREE;
# test_bsp itself runs on the default, the BVH).
if(TARGET test_bsp)
  add_test(NAME test_bsp_kdtree COMMAND test_bsp)
  set_tests_properties(test_bsp_kdtree PROPERTIES TIMEOUT 600
                       ENVIRONMENT QMC_BSP_STRUCTURE=kdtree)
endif()

# Only qmc_* symbols may leave the shared library.
if(TARGET qmcgi_shared)
  find_program(QMCGI_NM NAMES nm)
  add_test(NAME exported_symbols
    COMMAND ${CMAKE_COMMAND} -DNM=${QMCGI_NM} -DLIB=$<TARGET_FILE:qmcgi_shared>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.cmake)
endif()

# Install to a temporary prefix and build an example against it, with
# pkg-config and with find_package(qmcgi): packaging proven, not assumed.
# (The example uses the sequences.)
if("seq" IN_LIST QMCGI_BUILT_MODULES)
set(_qmc_san_link)
if(QMCGI_SANITIZE STREQUAL "thread")
  set(_qmc_san_link -fsanitize=thread)
elseif(QMCGI_SANITIZE)
  set(_qmc_san_link -fsanitize=address -fsanitize=undefined)
endif()
add_test(NAME install_and_link
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.sh
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${CMAKE_C_COMPILER}
          "${CMAKE_C_FLAGS}" ${_qmc_san_link})
set_tests_properties(install_and_link PROPERTIES TIMEOUT 600)
# A partial build installs its modules' headers only, and says which.
add_test(NAME install_partial
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/check_partial_install.sh
          ${PROJECT_SOURCE_DIR} ${CMAKE_C_COMPILER})
set_tests_properties(install_partial PROPERTIES TIMEOUT 900)
if(QMCGI_MAN_PAGES)
  set_tests_properties(install_and_link PROPERTIES ENVIRONMENT QMCGI_EXPECT_MAN=1)
endif()
endif()

# The command-line contracts of the examples (DESIGN.md section 5).
if(TARGET qmcgi-seq)
  add_test(NAME cli_qmcgi_seq
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_seq_cli.sh $<TARGET_FILE:qmcgi-seq>)
endif()
if(TARGET qmcgi-converge)
  add_test(NAME cli_qmcgi_converge
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_converge_cli.sh
            $<TARGET_FILE:qmcgi-converge> ${PROJECT_SOURCE_DIR})
  # OBJ and PLY scenes with --unit/--scale: an OBJ furnace against L = 1
  add_test(NAME cli_converge_mesh
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_converge_mesh.sh
            $<TARGET_FILE:qmcgi-converge>)
  # two rows of docs/accuracy.md's Table 1 against their documented figures
  add_test(NAME accuracy_table1_row
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_accuracy_row.sh
            $<TARGET_FILE:qmcgi-converge> ${PROJECT_SOURCE_DIR})
endif()

if(TARGET photon-embed)
  add_test(NAME cli_photon_embed
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_photon_embed.sh
            $<TARGET_FILE:photon-embed>)
endif()
if(TARGET qmcgi-hdr-diff)
  add_test(NAME cli_common_options
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_common_options.sh
            ${PROJECT_SOURCE_DIR} $<TARGET_FILE:qmcgi-hdr-diff>
            $<$<TARGET_EXISTS:qmcgi-seq>:$<TARGET_FILE:qmcgi-seq>>
            $<$<TARGET_EXISTS:qmcgi-converge>:$<TARGET_FILE:qmcgi-converge>>
            $<$<TARGET_EXISTS:qmcgi-render>:$<TARGET_FILE:qmcgi-render>>)
endif()

# The default view sees geometry on every example and shared scene.
if(TARGET qmcgi-render)
  add_executable(view_coverage cli/view_coverage.c)
  target_link_libraries(view_coverage PRIVATE qmcgi_static)
  add_test(NAME cli_default_view
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_default_view.sh
            $<TARGET_FILE:qmcgi-render> $<TARGET_FILE:view_coverage>
            ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/../shared)
  set_tests_properties(cli_default_view PROPERTIES TIMEOUT 900)
endif()

if(TARGET qmcgi-render AND TARGET qmcgi-hdr-diff)
  add_test(NAME cli_qmcgi_render
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_render_cli.sh
            $<TARGET_FILE:qmcgi-render> $<TARGET_FILE:qmcgi-hdr-diff>
            ${PROJECT_SOURCE_DIR})
endif()

# qmcgi-render on OBJ+MTL and PLY scenes (the shared Cornell box OBJ).
if(TARGET qmcgi-render AND TARGET qmcgi-hdr-diff)
  add_test(NAME cli_render_mesh
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_render_mesh.sh
            $<TARGET_FILE:qmcgi-render> $<TARGET_FILE:qmcgi-hdr-diff>
            ${PROJECT_SOURCE_DIR}/../shared)
endif()

# .exr through OpenEXR's exrheader, .hdr's VIEW= line, .pfm, -o symlinks
# (skipped without exrheader or without OpenEXR in the build).
if(TARGET qmcgi-render)
  add_test(NAME cli_picture_formats
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_exr.sh
            $<TARGET_FILE:qmcgi-render> ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli_picture_formats PROPERTIES SKIP_RETURN_CODE 77)
endif()

# The distributed render against the single-process one (MPI on loopback).
if(TARGET qmcgi-render-mpi AND TARGET qmcgi-render)
  find_package(MPI QUIET COMPONENTS C)
  add_test(NAME mpi_qmcgi_render
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mpi/check_render_mpi.sh
            ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:qmcgi-render>
            $<TARGET_FILE:qmcgi-render-mpi> ${PROJECT_SOURCE_DIR}
            ${PROJECT_SOURCE_DIR}/../shared)
  set_tests_properties(mpi_qmcgi_render PROPERTIES TIMEOUT 900)
endif()

# Fuzz harnesses and the replay of their corpus (tests/fuzz/).
add_subdirectory(fuzz)
