# vc3d-nerf and the recipe reader its tests and benchmark share.
find_package(nlohmann_json 3.2 REQUIRED)
add_library(vc3d_nerf_recipe STATIC nerf_recipe.cpp density_mesh.cpp)
target_include_directories(vc3d_nerf_recipe PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vc3d_nerf_recipe PUBLIC vc3d_tool_support vc3d::rendering vc3d::geometry)
vc3d_set_warnings(vc3d_nerf_recipe)
vc3d_add_tool(vc3d-nerf SOURCES main.cpp LIBS vc3d_nerf_recipe vc3d_data_parallel_tool
  nlohmann_json::nlohmann_json)
