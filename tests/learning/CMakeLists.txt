vc3d_add_test_suite(vc3d_learning_tests
  SOURCES main.cpp point_distances_test.cpp cube_dataset_test.cpp image_to_points_test.cpp training_test.cpp
  LIBS vc3d::learning vc3d::common torch
  SUITES nearest_neighbors chamfer hausdorff f_score bad_input cube_dataset image_to_points training tools)
# The tools suite runs the executables.
foreach(tool vc3d-cubes vc3d-points)
  if(TARGET ${tool})
    add_dependencies(vc3d_learning_tests ${tool})
  endif()
endforeach()
vc3d_precompile_torch(vc3d_learning_tests)
