#pragma once
// One-call surface reconstruction: MLS (offset constraints, narrow-band MLS, marching cubes or
// CGAL's mesher) or a reference method, with normals estimated when the input has none, and the
// time of every stage.

#include <string>
#include <vector>

#include "vc3d/geometry/cgal_mesher.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/geometry/mls_implicit.h"
#include "vc3d/geometry/normals.h"
#include "vc3d/geometry/reference_reconstruction.h"

namespace vc3d::geometry {

enum class SurfaceMethod { mls, cgal_poisson, pcl_poisson, pcl_greedy, pcl_mls_greedy };
enum class Mesher { marching_cubes, cgal };

/// "mls", "cgal-poisson", "pcl-poisson", "pcl-greedy", "pcl-mls-greedy".
std::string to_string(SurfaceMethod method);
SurfaceMethod parse_surface_method(const std::string& name);  ///< throws std::invalid_argument
/// "marching-cubes", "cgal".
std::string to_string(Mesher mesher);
Mesher parse_mesher(const std::string& name);  ///< throws std::invalid_argument

/// Options of reconstruct.
struct ReconstructOptions {
  SurfaceMethod method = SurfaceMethod::mls;  // MLS or a reference method
  Mesher mesher = Mesher::marching_cubes;     // zero-set mesher for MLS
  int resolution = 128;                       // voxels along the grid's longest side (MLS)
  double margin_fraction = 0.05;              // grid margin around the points' bbox (MLS)
  OffsetConstraintOptions constraints;        // MLS constraints
  MlsOptions mls;                             // MLS fit
  MarchingCubesOptions marching_cubes;        // mesher options
  CgalMesherOptions cgal_mesher;
  double trim_factor = 0.0;                   // MLS: drop triangles whose centroid is farther than
                                              // trim_factor x mean point spacing from every input
                                              // point (0: keep all; the surface then closes holes)
  ReferenceOptions reference;                 // reference methods
  NormalEstimationOptions normals;            // used only when the input has no normals
};

/// Wall time of one stage.
struct StageTime {
  std::string name;
  double seconds = 0;
};

/// Result of reconstruct.
struct Reconstruction {
  TriangleMesh mesh;
  OffsetConstraints constraints;  ///< MLS only (empty otherwise)
  Grid3 grid;                     ///< MLS only
  MlsGridStats mls_stats;         ///< MLS only
  bool normals_estimated = false; ///< the input had no normals
  std::vector<StageTime> stages;  ///< in order
  double total_seconds = 0;       ///< sum of the stages
};

/// Reconstructs a surface from `cloud` (normals are estimated and oriented when it has none).
/// Throws std::invalid_argument for bad input or options, std::runtime_error when a stage fails.
Reconstruction reconstruct(const PointCloud& cloud, const ReconstructOptions& options = {});

}  // namespace vc3d::geometry
