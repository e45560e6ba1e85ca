# Build-time hygiene, run by CTest as `cmake -DSOURCE_DIR=... -P check_includes.cmake`
# (-DSUFFIX=.in scans *.h.in / *.cpp.in instead: the fixture that shows the check can fail):
# - public headers (<subsystem>/include) include no CGAL, PCL, VTK or Boost.Test headers, so a
#   user's translation unit does not pay for them;
# - no source includes libtorch's umbrella <torch/torch.h> (about 17 s of compiling per
#   translation unit against 10 s for <torch/types.h>); sources include the parts they use.
if(NOT SOURCE_DIR)
  message(FATAL_ERROR "check_includes: pass -DSOURCE_DIR=<vc3d checkout>")
endif()
set(failures "")
if(NOT DEFINED SUFFIX)
  set(SUFFIX "")
endif()
# check(<files> <include regex> <why>): appends each matching #include line of <files>.
function(check files pattern why)
  foreach(file ${files})
    file(STRINGS "${file}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*${pattern}")
    foreach(line ${lines})
      string(APPEND failures "  ${file}: ${line} (${why})\n")
    endforeach()
  endforeach()
  set(failures "${failures}" PARENT_SCOPE)
endfunction()

foreach(subsystem common rendering learning geometry)
  file(GLOB_RECURSE headers "${SOURCE_DIR}/${subsystem}/include/*.h${SUFFIX}")
  check("${headers}" "[<\"](CGAL/|pcl/|vtk|boost/test)" "a heavy dependency in a public header")
endforeach()
foreach(dir common rendering learning geometry tools tests bench)
  file(GLOB_RECURSE sources "${SOURCE_DIR}/${dir}/*.h${SUFFIX}"
       "${SOURCE_DIR}/${dir}/*.cpp${SUFFIX}")
  check("${sources}" "<torch/torch\\.h>" "include the libtorch parts used instead")
endforeach()
if(failures)
  message(FATAL_ERROR "check_includes: found\n${failures}")
endif()
message(STATUS "check_includes: public headers and sources are clean")
