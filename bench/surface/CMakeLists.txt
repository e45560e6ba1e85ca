find_package(nlohmann_json 3 REQUIRED)
add_executable(surface_bench surface_bench.cpp)
find_package(nanoflann REQUIRED)
target_link_libraries(surface_bench PRIVATE vc3d::geometry vc3d_tool_support nlohmann_json::nlohmann_json
  nanoflann::nanoflann)
target_compile_definitions(surface_bench PRIVATE VC3D_DATA_DIR="${VC3D_DATA_DIR}"
  VC3D_SHARED_DATA_DIR="${VC3D_SHARED_DATA_DIR}")
vc3d_set_warnings(surface_bench)
set_target_properties(surface_bench PROPERTIES OUTPUT_NAME vc3d-bench-surface)
