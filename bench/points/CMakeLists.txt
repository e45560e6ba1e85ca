# bench/points: Chamfer / Hausdorff ops against torch::cdist, a bare kd-tree query and Open3D.
find_package(nlohmann_json 3 REQUIRED)
add_executable(vc3d-bench-points points_bench.cpp)
target_link_libraries(vc3d-bench-points PRIVATE vc3d::learning vc3d_tool_support torch OpenMP::OpenMP_CXX
  nlohmann_json::nlohmann_json)
target_compile_definitions(vc3d-bench-points PRIVATE
  VC3D_OPEN3D_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/open3d_distance.py")
vc3d_set_warnings(vc3d-bench-points)
