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
  list(APPEND _qmc_tools ${_exe})
  set(_qmc_tool_source_${_exe} ${_src})
endforeach()

# Man pages, made at build time by help2man from the one source of the
# options: each tool's --help and --version; the NAME line is the first
# line of its header comment (" * qmcgi-render: what it does").
find_program(QMCGI_HELP2MAN help2man)
if(QMCGI_HELP2MAN)
  set(_qmc_pages)
  foreach(_exe IN LISTS _qmc_tools)
    file(STRINGS ${_qmc_tool_source_${_exe}} _what REGEX "^ \\* ${_exe}: "
         LIMIT_COUNT 1)
    string(REGEX REPLACE "^ \\* ${_exe}: " "" _what "${_what}")
    string(REGEX REPLACE "[.]$" "" _what "${_what}")
    set(_page ${CMAKE_CURRENT_BINARY_DIR}/man/${_exe}.1)
    # MPI programs start MPI even for --help: let it run as root, and do
    # not count MPI's own allocations as leaks
    add_custom_command(OUTPUT ${_page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
      COMMAND ${CMAKE_COMMAND} -E env OMPI_ALLOW_RUN_AS_ROOT=1
              OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=detect_leaks=0
              ${QMCGI_HELP2MAN} --no-info --section=1 --name=${_what}
              --output=${_page} $<TARGET_FILE:${_exe}>
      DEPENDS ${_exe}
      COMMENT "man page ${_exe}.1"
      VERBATIM)
    list(APPEND _qmc_pages ${_page})
  endforeach()
  add_custom_target(qmcgi_man ALL DEPENDS ${_qmc_pages})
  install(FILES ${_qmc_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  set(QMCGI_MAN_PAGES ON PARENT_SCOPE)
else()
  message(STATUS "man pages skipped: no help2man (scripts/install-deps.sh)")
endif()
