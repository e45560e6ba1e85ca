# Surface reconstruction tools. OpenCV (labels, plots) and nlohmann_json stay in the tools;
# point pictures and PNG files come from vc3d::rendering.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)
add_library(vc3d_surface_tool_support STATIC surface_render.cpp surface_run.cpp distributed.cpp
  brick_checkpoint.cpp)
target_link_libraries(vc3d_surface_tool_support PUBLIC vc3d::geometry vc3d::rendering vc3d_tool_support
  nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(vc3d_surface_tool_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
vc3d_set_warnings(vc3d_surface_tool_support)
# MPI (Open MPI from Debian) shares vc3d-reconstruct's bricks over processes; optional.
find_package(MPI COMPONENTS CXX QUIET)
option(VC3D_WITH_MPI "vc3d-reconstruct runs across processes under mpirun" ${MPI_CXX_FOUND})
if(VC3D_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(vc3d_surface_tool_support PUBLIC MPI::MPI_CXX)
  target_compile_definitions(vc3d_surface_tool_support PRIVATE VC3D_WITH_MPI)
  message(STATUS "vc3d: MPI found, vc3d-reconstruct runs under mpirun")
else()
  message(STATUS "vc3d: MPI not found (libopenmpi-dev): vc3d-reconstruct runs in one process")
endif()
set(VC3D_WITH_MPI ${VC3D_WITH_MPI} PARENT_SCOPE)
vc3d_add_tool(vc3d-reconstruct SOURCES reconstruct_main.cpp LIBS vc3d_surface_tool_support)
vc3d_add_tool(vc3d-surface-experiment SOURCES surface_experiment_main.cpp LIBS vc3d_surface_tool_support)
vc3d_add_tool(vc3d-sample-mesh SOURCES sample_mesh_main.cpp LIBS vc3d::geometry)
vc3d_add_tool(vc3d-mesh-quality SOURCES mesh_quality_main.cpp LIBS vc3d_surface_tool_support)
