# After cpack has made its packages (CPACK_POST_BUILD_SCRIPTS): each -dbgsym
# .ddeb mended by packaging/repack-dbgsym.
foreach(package IN LISTS CPACK_PACKAGE_FILES)
  if(package MATCHES "\\.ddeb$")
    execute_process(COMMAND ${CMAKE_CURRENT_LIST_DIR}/repack-dbgsym ${package} RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "packaging/repack-dbgsym ${package}: exit ${rc}")
    endif()
  endif()
endforeach()
