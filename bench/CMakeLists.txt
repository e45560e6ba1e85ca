# One benchmark program per capability; each prints JSON on stdout.
foreach(capability render nerf points surface distributed)
  add_subdirectory(${capability})
endforeach()
