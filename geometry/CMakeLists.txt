# vc3d::geometry: point clouds, PLY IO, MLS implicit surfaces, meshing, reference reconstructions
# and quality metrics. Public dependency: Eigen (and vc3d::common); PCL, CGAL, VTK, nanoflann and
# OpenCV stay PRIVATE, each included by the one translation unit that needs it.
find_package(PCL 1.10 REQUIRED COMPONENTS common io)
set(VC3D_GEOMETRY_SOURCES
  src/ply_io.cpp)
vc3d_add_library(geometry
  SOURCES ${VC3D_GEOMETRY_SOURCES}
  PUBLIC Eigen3::Eigen vc3d::common
  PRIVATE ${PCL_LIBRARIES})
target_include_directories(vc3d_geometry SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(vc3d_geometry PRIVATE ${PCL_DEFINITIONS})
