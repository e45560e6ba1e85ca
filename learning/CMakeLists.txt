# vc3d::learning: point-set distances (libtorch ops), the cube dataset, single image to points.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
vc3d_add_library(learning
  SOURCES
    src/nearest_neighbors.cpp
    src/chamfer_distance.cpp
    src/hausdorff_distance.cpp
    src/f_score.cpp
  PUBLIC torch
  PRIVATE vc3d::common OpenMP::OpenMP_CXX ${OpenCV_LIBS})
