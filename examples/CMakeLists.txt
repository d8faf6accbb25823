# Example programs: each is one file that uses only <qmcgi/...> headers and
# links qmcgi::qmcgi, as a user's program would.
file(GLOB _qmc_example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
foreach(_src IN LISTS _qmc_example_sources)
  get_filename_component(_name ${_src} NAME_WE)
  if(_name STREQUAL "minimal")
    set(_exe qmcgi-minimal)
  else()
    string(REPLACE "_" "-" _exe ${_name})
  endif()
  add_executable(${_exe} ${_src})
  target_link_libraries(${_exe} PRIVATE qmcgi::qmcgi)
  install(TARGETS ${_exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
