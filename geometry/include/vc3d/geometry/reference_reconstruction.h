#pragma once
// Reference surface reconstructions from kept libraries, behind one interface, to compare MLS
// against: CGAL's Poisson (Kazhdan, Bolitho and Hoppe 2006, CGAL's Delaunay-refinement variant),
// PCL's Poisson, PCL's greedy projection triangulation (Marton, Rusu and Beetz 2009), and PCL's
// MLS smoothing (Alexa et al. 2003) followed by greedy projection.

#include <string>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

enum class ReferenceMethod { cgal_poisson, pcl_poisson, pcl_greedy, pcl_mls_greedy };

/// "cgal-poisson", "pcl-poisson", "pcl-greedy", "pcl-mls-greedy".
std::string to_string(ReferenceMethod method);
/// Inverse of to_string; throws std::invalid_argument naming the accepted names.
ReferenceMethod parse_reference_method(const std::string& name);

/// Options of reconstruct_reference. Lengths given as multiples of the mean point spacing s.
struct ReferenceOptions {
  double cgal_poisson_spacing_factor = 1.0;  // CGAL Poisson: mesh size ~ factor x CGAL's average spacing (6 nn)
  int pcl_poisson_depth = 8;                 // PCL Poisson octree depth
  double greedy_radius_factor = 6.0;         // greedy projection: search radius = factor x s
  double greedy_mu = 2.5;                    // greedy projection: max edge = mu x nearest distance
  int greedy_max_neighbours = 100;           // greedy projection: neighbours considered
  double mls_radius_factor = 6.0;            // PCL MLS smoothing: search radius = factor x s
  int mls_order = 2;                         // PCL MLS polynomial order
};

/// Reconstructs a mesh from an oriented point cloud with a reference method.
/// Throws std::invalid_argument when the cloud has no normals (estimate them first), is empty or
/// has non-finite values; std::runtime_error when the library fails (e.g. produces no triangles).
TriangleMesh reconstruct_reference(const PointCloud& cloud, ReferenceMethod method,
                                   const ReferenceOptions& options = {});

}  // namespace vc3d::geometry
