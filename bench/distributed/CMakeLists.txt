# bench/distributed: gradient all-reduce between data-parallel ranks on this machine, for the
# parameter lists of the shipped NeRF and points recipes.
find_package(nlohmann_json 3 REQUIRED)
add_executable(bench_data_parallel bench_data_parallel.cpp)
target_link_libraries(bench_data_parallel PRIVATE vc3d_nerf_recipe vc3d::learning torch
  nlohmann_json::nlohmann_json)
target_compile_definitions(bench_data_parallel PRIVATE VC3D_SOURCE_DIR_BENCH="${PROJECT_SOURCE_DIR}")
vc3d_set_warnings(bench_data_parallel)
set_target_properties(bench_data_parallel PROPERTIES OUTPUT_NAME vc3d-bench-data-parallel)
