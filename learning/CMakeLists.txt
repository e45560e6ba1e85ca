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
    src/points_memory.cpp
  PUBLIC vc3d::common torch
  PRIVATE vc3d::geometry vc3d::rendering OpenMP::OpenMP_CXX ${OpenCV_LIBS} nlohmann_json::nlohmann_json
    nanoflann::nanoflann)
# The shared nanoflann wrapper and checkpoint reader (vc3d/detail/), private to the libraries.
target_include_directories(vc3d_learning PRIVATE ${PROJECT_SOURCE_DIR}/common/private)
vc3d_precompile_torch(vc3d_learning)
# Data parallelism on libtorch's c10d (data_parallel.h): its Gloo backend needs Debian's
# libgloo-dev headers and library; without them only a world of one is built. The local launcher
# (local_launch.h) is POSIX only.
target_sources(vc3d_learning PRIVATE src/data_parallel.cpp src/local_launch.cpp)
find_path(VC3D_GLOO_INCLUDE_DIR gloo/config.h)
find_library(VC3D_GLOO_LIBRARY gloo)
if(VC3D_GLOO_INCLUDE_DIR AND VC3D_GLOO_LIBRARY)
  set(VC3D_WITH_GLOO ON)
  target_compile_definitions(vc3d_learning PRIVATE VC3D_WITH_GLOO USE_C10D_GLOO)
  target_include_directories(vc3d_learning SYSTEM PRIVATE ${VC3D_GLOO_INCLUDE_DIR})
  target_link_libraries(vc3d_learning PRIVATE ${VC3D_GLOO_LIBRARY})
  message(STATUS "vc3d: c10d Gloo found, training runs data-parallel across processes")
else()
  set(VC3D_WITH_GLOO OFF)
  message(STATUS "vc3d: gloo not found (libgloo-dev): training runs in one process only")
endif()
set(VC3D_WITH_GLOO ${VC3D_WITH_GLOO} PARENT_SCOPE)
