find_package(nlohmann_json 3 REQUIRED)
add_executable(vc3d-bench-surface surface_bench.cpp)
find_package(nanoflann REQUIRED)
target_link_libraries(vc3d-bench-surface PRIVATE vc3d::geometry vc3d_tool_support nlohmann_json::nlohmann_json
  nanoflann::nanoflann)
target_compile_definitions(vc3d-bench-surface PRIVATE VC3D_DATA_DIR="${VC3D_DATA_DIR}"
  VC3D_SHARED_DATA_DIR="${VC3D_SHARED_DATA_DIR}")
vc3d_set_warnings(vc3d-bench-surface)
