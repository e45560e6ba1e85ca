# Surface reconstruction tools. OpenCV (PNG pictures) and nlohmann_json stay in the tools.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)
add_library(vc3d_surface_tool_support STATIC surface_render.cpp surface_run.cpp)
target_link_libraries(vc3d_surface_tool_support PUBLIC vc3d::geometry vc3d_tool_support
  nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(vc3d_surface_tool_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
vc3d_set_warnings(vc3d_surface_tool_support)
vc3d_add_tool(vc3d-reconstruct SOURCES reconstruct_main.cpp LIBS vc3d_surface_tool_support)
vc3d_add_tool(vc3d-surface-experiment SOURCES surface_experiment_main.cpp LIBS vc3d_surface_tool_support)
vc3d_add_tool(vc3d-sample-mesh SOURCES sample_mesh_main.cpp LIBS vc3d::geometry)
