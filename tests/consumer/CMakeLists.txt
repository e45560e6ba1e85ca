# A user's CMake project that finds vc3d with find_package(vc3d CONFIG) in this build tree and
# links vc3d::rendering: configured, built and run by one CTest entry.
add_test(NAME vc3d_consumer
  COMMAND ${CMAKE_COMMAND}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
    -DCONSUMER_BINARY=${CMAKE_CURRENT_BINARY_DIR}/project
    -DVC3D_DIR=${PROJECT_BINARY_DIR}
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(vc3d_consumer PROPERTIES TIMEOUT 600)
