vc3d_add_test_suite(vc3d_learning_tests
  SOURCES main.cpp point_distances_test.cpp
  LIBS vc3d::learning torch
  SUITES nearest_neighbors chamfer hausdorff f_score bad_input)
