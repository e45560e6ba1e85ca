# A user's CMake project that finds vc3d with find_package(vc3d CONFIG) and links vc3d::rendering:
# configured, built and run by CTest against the build tree (vc3d_consumer) and against an
# installed tree (vc3d_consumer_installed: `cmake --install` of this build to a temporary prefix,
# the project found through CMAKE_PREFIX_PATH; with the Python module, `import vc3d` from that
# prefix alone, loading the prefix's libraries).
add_test(NAME vc3d_consumer
  COMMAND ${CMAKE_COMMAND}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
    -DCONSUMER_BINARY=${CMAKE_CURRENT_BINARY_DIR}/project
    -DVC3D_DIR=${PROJECT_BINARY_DIR}
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(vc3d_consumer PROPERTIES TIMEOUT 600)

set(consumer_python_args "")
if(TARGET vc3d_python)
  set(consumer_python_args -DPYTHON_EXECUTABLE=${Python3_EXECUTABLE} -DPYTHON_DIR=${VC3D_PYTHON_INSTALL_DIR})
endif()
add_test(NAME vc3d_consumer_installed
  COMMAND ${CMAKE_COMMAND}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
    -DCONSUMER_BINARY=${CMAKE_CURRENT_BINARY_DIR}/project-installed
    -DVC3D_BUILD=${PROJECT_BINARY_DIR}
    -DINSTALL_PREFIX=${CMAKE_CURRENT_BINARY_DIR}/install-prefix
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    ${consumer_python_args}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(vc3d_consumer_installed PROPERTIES TIMEOUT 600)
