# NeRF part of vc3d::rendering (issue 3): grid encoding op, fields, occupancy grid, packed ray
# marching and compositing, inverse-CDF sampling, Blender dataset, training and evaluation.
# Included by rendering/CMakeLists.txt after vc3d_rendering is defined.
find_package(nlohmann_json 3.2 REQUIRED)
target_sources(vc3d_rendering PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/grid_encoding.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/harmonic_embedding.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/fields.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/occupancy_grid.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/ray_marching.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/packed_compositing.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/inverse_cdf.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/nerf_renderer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/blender_dataset.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/capture_dataset.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/colmap_model.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/scene_transform.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/trainer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/nerf/image_metrics.cpp)
target_link_libraries(vc3d_rendering PRIVATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
find_package(OpenCV REQUIRED COMPONENTS calib3d)  # undistortion of captured photographs
target_link_libraries(vc3d_rendering PRIVATE opencv_calib3d)
