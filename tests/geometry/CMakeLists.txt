find_package(nlohmann_json 3 REQUIRED)
vc3d_add_test_suite(vc3d_geometry_tests
  SOURCES main.cpp ply_io_test.cpp offset_constraints_test.cpp mls_implicit_test.cpp
    marching_cubes_test.cpp mesh_quality_test.cpp reconstruct_test.cpp
    scan_scale_test.cpp tools_test.cpp
  LIBS vc3d::geometry nlohmann_json::nlohmann_json
  SUITES ply_io offset_constraints mls_implicit marching_cubes_suite mesh_quality_suite
    reconstruct_suite scan_scale reconstruct_tool)
if(TARGET vc3d-reconstruct)
  add_dependencies(vc3d_geometry_tests vc3d-reconstruct)
endif()
