# vc3d::geometry: point clouds, PLY IO, MLS implicit surfaces, meshing, reference reconstructions
# and quality metrics. Public dependency: Eigen (and vc3d::common); PCL, CGAL, VTK, nanoflann and
# OpenCV stay PRIVATE, each included by the one translation unit that needs it.
find_package(PCL 1.10 REQUIRED COMPONENTS common io octree search kdtree features sample_consensus surface)
find_package(CGAL REQUIRED)
include(CGAL_Eigen3_support)
find_package(nanoflann REQUIRED)
set(VC3D_GEOMETRY_SOURCES
  src/ply_io.cpp
  src/pcd_io.cpp
  src/text_io.cpp
  src/point_io.cpp
  src/vertex_normals.cpp
  src/grid.cpp
  src/point_bins.cpp
  src/offset_constraints.cpp
  src/mls_implicit.cpp
  src/marching_cubes.cpp
  src/cgal_mesher.cpp
  src/mesh_quality.cpp
  src/normals.cpp
  src/noise.cpp
  src/reference_reconstruction.cpp
  src/cgal_poisson.cpp
  src/pcl_reconstruction.cpp
  src/reconstruct.cpp
  src/reconstruct_memory.cpp)
vc3d_add_library(geometry
  SOURCES ${VC3D_GEOMETRY_SOURCES}
  PUBLIC Eigen3::Eigen vc3d::common
  PRIVATE ${PCL_LIBRARIES} nanoflann::nanoflann OpenMP::OpenMP_CXX CGAL::CGAL
    CGAL::Eigen3_support)
target_include_directories(vc3d_geometry SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(vc3d_geometry PRIVATE ${PCL_DEFINITIONS})
# The shared nanoflann wrapper (vc3d/detail/kd_tree.h), private to the libraries.
target_include_directories(vc3d_geometry PRIVATE ${PROJECT_SOURCE_DIR}/common/private)

# Sanitized builds (`make test-sanitize`): CGAL's Poisson header forms a reference from a null
# pointer (tests/sanitize/ubsan.supp); its one translation unit may recover from null reports
# so that the suppression file can silence that one. Other reports still halt.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[a-z,]*undefined")
  set_source_files_properties(src/cgal_poisson.cpp PROPERTIES COMPILE_OPTIONS -fsanitize-recover=null)
endif()
