# vc3d::rendering: cameras, rays, samplers, compositing, volume renderer, SDF scenes, image IO.
# libtorch is public (tensors cross the API); OpenCV (PNG) and giflib (GIF) stay private.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(GIF REQUIRED)

vc3d_add_library(rendering
  SOURCES
    src/camera.cpp
    src/rays.cpp
    src/sampler.cpp
    src/compositing.cpp
    src/volume_renderer.cpp
    src/sdf_scene.cpp
    src/image_io.cpp
    src/point_splat.cpp
    src/fit_views.cpp
  PUBLIC vc3d::common torch
  PRIVATE ${OpenCV_LIBS} GIF::GIF OpenMP::OpenMP_CXX)
target_include_directories(vc3d_rendering PRIVATE ${OpenCV_INCLUDE_DIRS})
include(${CMAKE_CURRENT_SOURCE_DIR}/nerf_sources.cmake OPTIONAL)
vc3d_precompile_torch(vc3d_rendering torch/nn/module.h)
