vc3d_add_test_suite(vc3d_learning_tests
  SOURCES main.cpp point_distances_test.cpp cube_dataset_test.cpp image_to_points_test.cpp training_test.cpp
          points_memory_test.cpp
  LIBS vc3d::learning vc3d::common torch
  SUITES nearest_neighbors chamfer hausdorff f_score bad_input cube_dataset image_to_points training tools
         points_memory)
# The tools suite runs the executables.
foreach(tool vc3d-cubes vc3d-points)
  if(TARGET ${tool})
    add_dependencies(vc3d_learning_tests ${tool})
  endif()
endforeach()
vc3d_precompile_torch(vc3d_learning_tests)
# Data parallelism: the data_parallel suite starts vc3d_data_parallel_worker ranks with the local
# launcher; data_parallel_env.cmake starts them through the launch variables alone (as torchrun
# does) and checks that a killed or stalled rank fails the other within the timeout.
target_sources(vc3d_learning_tests PRIVATE data_parallel_test.cpp)
add_test(NAME vc3d_learning_tests.data_parallel
  COMMAND vc3d_learning_tests --run_test=data_parallel --log_level=warning)
set_tests_properties(vc3d_learning_tests.data_parallel PROPERTIES TIMEOUT 120)
add_executable(vc3d_data_parallel_worker data_parallel_worker.cpp)
target_link_libraries(vc3d_data_parallel_worker PRIVATE vc3d::learning torch)
vc3d_set_warnings(vc3d_data_parallel_worker)
add_dependencies(vc3d_learning_tests vc3d_data_parallel_worker)
if(VC3D_WITH_GLOO)
  add_test(NAME vc3d_data_parallel_env
    COMMAND ${CMAKE_COMMAND} -D WORKER=$<TARGET_FILE:vc3d_data_parallel_worker>
      -D WORK=${CMAKE_CURRENT_BINARY_DIR}/data_parallel_env -P ${CMAKE_CURRENT_SOURCE_DIR}/data_parallel_env.cmake)
  set_tests_properties(vc3d_data_parallel_env PROPERTIES TIMEOUT 120)
endif()
# The training tools data-parallel (data_parallel_tools.cmake): 2 ranks against 1 for vc3d-points
# and vc3d-nerf, a 2-rank NeRF run resumed with 1 and 2 ranks, a killed rank. Needs lego_400.
if(VC3D_WITH_GLOO AND EXISTS ${VC3D_SHARED_DATA_DIR}/lego_400/transforms_train.json)
  add_test(NAME vc3d_data_parallel_tools
    COMMAND ${CMAKE_COMMAND} -D BIN=${PROJECT_BINARY_DIR}/bin -D SOURCE=${PROJECT_SOURCE_DIR}
      -D LEGO=${VC3D_SHARED_DATA_DIR}/lego_400 -D WORK=${CMAKE_CURRENT_BINARY_DIR}/data_parallel_tools
      -P ${CMAKE_CURRENT_SOURCE_DIR}/data_parallel_tools.cmake)
  set_tests_properties(vc3d_data_parallel_tools PROPERTIES TIMEOUT 600)
endif()
