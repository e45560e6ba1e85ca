find_package(nlohmann_json 3 REQUIRED)
vc3d_add_tool(vc3d-cubes SOURCES cubes_main.cpp LIBS vc3d::learning)
vc3d_add_tool(vc3d-points SOURCES points_main.cpp points_run.cpp
  LIBS vc3d_data_parallel_tool vc3d::learning vc3d::rendering vc3d::geometry vc3d::common nlohmann_json::nlohmann_json)
