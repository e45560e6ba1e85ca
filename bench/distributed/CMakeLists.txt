# bench/distributed: gradient all-reduce between data-parallel ranks on this machine, for the
# parameter lists of the shipped NeRF and points recipes.
find_package(nlohmann_json 3 REQUIRED)
add_executable(vc3d-bench-data-parallel bench_data_parallel.cpp)
target_link_libraries(vc3d-bench-data-parallel PRIVATE vc3d_nerf_recipe vc3d::learning torch
  nlohmann_json::nlohmann_json)
target_compile_definitions(vc3d-bench-data-parallel PRIVATE VC3D_SOURCE_DIR_BENCH="${PROJECT_SOURCE_DIR}")
vc3d_set_warnings(vc3d-bench-data-parallel)
