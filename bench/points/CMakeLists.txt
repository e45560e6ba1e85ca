# bench/points: Chamfer / Hausdorff ops against torch::cdist, a bare kd-tree query and Open3D.
find_package(nlohmann_json 3 REQUIRED)
add_executable(points_bench points_bench.cpp)
target_link_libraries(points_bench PRIVATE vc3d::learning vc3d_tool_support torch OpenMP::OpenMP_CXX
  nlohmann_json::nlohmann_json)
target_compile_definitions(points_bench PRIVATE
  VC3D_OPEN3D_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/open3d_distance.py")
vc3d_set_warnings(points_bench)
set_target_properties(points_bench PROPERTIES OUTPUT_NAME vc3d-bench-points)
