vc3d_add_test_suite(vc3d_geometry_tests
  SOURCES main.cpp ply_io_test.cpp
  LIBS vc3d::geometry
  SUITES ply_io)
