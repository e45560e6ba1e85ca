# vc3d::rendering: cameras, rays, samplers, compositing, volume renderer, SDF scenes, image IO and
# metrics, and NeRF (grid encoding op, fields, occupancy grid, packed ray marching, inverse-CDF
# sampling, Blender, nerfstudio and COLMAP captures, training). libtorch is public (tensors cross
# the API); OpenCV (PNG, undistortion), giflib (GIF) and nlohmann_json (transforms) stay private.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)  # calib3d: undistortion
find_package(GIF REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)

vc3d_add_library(rendering
  SOURCES
    src/camera.cpp
    src/rays.cpp
    src/sampler.cpp
    src/compositing.cpp
    src/volume_renderer.cpp
    src/sdf_scene.cpp
    src/image_io.cpp
    src/image_metrics.cpp
    src/point_splat.cpp
    src/fit_views.cpp
    src/nerf/grid_encoding.cpp
    src/nerf/grid_mlp.cpp
    src/nerf/harmonic_embedding.cpp
    src/nerf/fields.cpp
    src/nerf/occupancy_grid.cpp
    src/nerf/ray_marching.cpp
    src/nerf/packed_compositing.cpp
    src/nerf/inverse_cdf.cpp
    src/nerf/nerf_renderer.cpp
    src/nerf/blender_dataset.cpp
    src/nerf/photo.cpp
    src/nerf/capture_dataset.cpp
    src/nerf/npy_matrix.cpp
    src/nerf/ndc_rays.cpp
    src/nerf/scene_model.cpp
    src/nerf/appearance.cpp
    src/nerf/camera_paths.cpp
    src/nerf/colmap_model.cpp
    src/nerf/scene_transform.cpp
    src/nerf/trainer.cpp
    src/nerf/training_loop.cpp
    src/nerf/memory_estimate.cpp
  PUBLIC vc3d::common torch
  PRIVATE ${OpenCV_LIBS} GIF::GIF OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
target_include_directories(vc3d_rendering PRIVATE ${OpenCV_INCLUDE_DIRS})
# The shared checkpoint reader (vc3d/detail/checkpoint_archive.h), private to the libraries.
target_include_directories(vc3d_rendering PRIVATE ${PROJECT_SOURCE_DIR}/common/private)
vc3d_precompile_torch(vc3d_rendering torch/nn/module.h)
