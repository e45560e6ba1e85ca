find_package(Boost 1.70 REQUIRED COMPONENTS unit_test_framework)

# Header-only test helpers (comparison with worst-error reports, finite differences).
add_library(vc3d_testing INTERFACE)
target_include_directories(vc3d_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/testing)
target_link_libraries(vc3d_testing INTERFACE Boost::unit_test_framework)
target_compile_definitions(vc3d_testing INTERFACE BOOST_TEST_DYN_LINK
  VC3D_DATA_DIR="${VC3D_DATA_DIR}"
  VC3D_SHARED_DATA_DIR="${VC3D_SHARED_DATA_DIR}"
  VC3D_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  VC3D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# vc3d_add_test_suite(<name> SOURCES ... LIBS ...): one Boost.Test executable, one CTest entry
# per top-level test suite listed in SUITES (or one entry for the whole executable).
function(vc3d_add_test_suite name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;SUITES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE vc3d_testing ${ARG_LIBS})
  vc3d_set_warnings(${name})
  if(ARG_SUITES)
    foreach(suite ${ARG_SUITES})
      add_test(NAME ${name}.${suite} COMMAND ${name} --run_test=${suite} --log_level=warning)
    endforeach()
  else()
    add_test(NAME ${name} COMMAND ${name} --log_level=warning)
  endif()
endfunction()

add_subdirectory(common)
foreach(subsystem rendering nerf learning geometry report consumer hygiene python)
  add_subdirectory(${subsystem})
endforeach()
