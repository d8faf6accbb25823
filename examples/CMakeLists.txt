# Example programs: each is one file that uses only <qmcgi/...> headers and
# links qmcgi::qmcgi, as a user's program would. A line "Modules: a b" in
# an example's header comment names the modules it needs; it is skipped
# when one of them is not built (QMCGI_MODULES).
#
# The tools (qmcgi-render, qmcgi-render-mpi, qmcgi-seq, qmcgi-converge,
# qmcgi-hdr-diff) are installed into bin/, with an RPATH of
# $ORIGIN/../<libdir> so that they find the library of their own prefix
# without LD_LIBRARY_PATH. The code samples (minimal.c, photon_embed.c)
# are built, to keep them compiling, but not installed.
set(_qmc_code_samples minimal photon_embed)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  file(RELATIVE_PATH _qmc_bin_to_lib
       "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}" "${CMAKE_INSTALL_LIBDIR}")
else()
  file(RELATIVE_PATH _qmc_bin_to_lib
       "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}"
       "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}")
endif()
find_package(PNG QUIET)
file(GLOB _qmc_example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
foreach(_src IN LISTS _qmc_example_sources)
  get_filename_component(_name ${_src} NAME_WE)
  if(_name STREQUAL "minimal")
    set(_exe qmcgi-minimal)
  else()
    string(REPLACE "_" "-" _exe ${_name})
  endif()
  file(STRINGS ${_src} _needs REGEX "^ \\* Modules:" LIMIT_COUNT 1)
  string(REGEX REPLACE "^ \\* Modules:[ ]*" "" _needs "${_needs}")
  string(REPLACE " " ";" _needs "${_needs}")
  set(_skip OFF)
  foreach(_m IN LISTS _needs)
    if(NOT _m IN_LIST QMCGI_BUILT_MODULES)
      set(_skip ON)
    endif()
  endforeach()
  if(_skip)
    message(STATUS "example ${_exe} skipped: needs ${_needs}")
    continue()
  endif()
  if(_exe STREQUAL "qmcgi-render-mpi")
    find_package(MPI QUIET COMPONENTS C)
    if(NOT MPI_C_FOUND)
      message(STATUS "example ${_exe} skipped: no MPI")
      continue()
    endif()
  endif()
  add_executable(${_exe} ${_src})
  target_link_libraries(${_exe} PRIVATE qmcgi::qmcgi)
  if(QMCGI_LIBM)
    target_link_libraries(${_exe} PRIVATE m)
  endif()
  if(_exe MATCHES "^qmcgi-render" AND PNG_FOUND)
    target_link_libraries(${_exe} PRIVATE PNG::PNG)
    target_compile_definitions(${_exe} PRIVATE QMC_EXAMPLE_HAVE_PNG)
  endif()
  if(_exe STREQUAL "qmcgi-render-mpi")
    target_link_libraries(${_exe} PRIVATE MPI::MPI_C)
  endif()
  if(_name IN_LIST _qmc_code_samples)
    continue()
  endif()
  set_target_properties(${_exe} PROPERTIES
    INSTALL_RPATH "$ORIGIN/${_qmc_bin_to_lib}")
  install(TARGETS ${_exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
