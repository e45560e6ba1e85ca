# vc3d::learning: point-set distances (libtorch ops), the cube dataset, single image to points.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)
find_package(nanoflann REQUIRED)
vc3d_add_library(learning
  SOURCES
    src/nearest_neighbors.cpp
    src/chamfer_distance.cpp
    src/hausdorff_distance.cpp
    src/f_score.cpp
    src/cube_dataset.cpp
    src/image_to_points.cpp
    src/points_training.cpp
  PUBLIC torch
  PRIVATE vc3d::common vc3d::geometry vc3d::rendering OpenMP::OpenMP_CXX ${OpenCV_LIBS} nlohmann_json::nlohmann_json
    nanoflann::nanoflann)
# The shared nanoflann wrapper (vc3d/detail/kd_tree.h), private to the libraries.
target_include_directories(vc3d_learning PRIVATE ${PROJECT_SOURCE_DIR}/common/private)
vc3d_precompile_torch(vc3d_learning)
