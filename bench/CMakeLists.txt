# One benchmark program per capability; each prints JSON on stdout.
foreach(capability render nerf points surface)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${capability}/CMakeLists.txt)
    add_subdirectory(${capability})
  endif()
endforeach()
