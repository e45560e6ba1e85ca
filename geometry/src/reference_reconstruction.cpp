#include "vc3d/geometry/reference_reconstruction.h"

#include <stdexcept>

#include "reference_common.h"

namespace vc3d::geometry {

std::string to_string(ReferenceMethod method) {
  switch (method) {
    case ReferenceMethod::cgal_poisson: return "cgal-poisson";
    case ReferenceMethod::pcl_poisson: return "pcl-poisson";
    case ReferenceMethod::pcl_greedy: return "pcl-greedy";
    case ReferenceMethod::pcl_mls_greedy: return "pcl-mls-greedy";
  }
  return "unknown";
}

ReferenceMethod parse_reference_method(const std::string& name) {
  for (ReferenceMethod m : {ReferenceMethod::cgal_poisson, ReferenceMethod::pcl_poisson,
                            ReferenceMethod::pcl_greedy, ReferenceMethod::pcl_mls_greedy})
    if (to_string(m) == name) return m;
  throw std::invalid_argument("reference method '" + name +
                              "' is unknown; expected cgal-poisson, pcl-poisson, pcl-greedy or pcl-mls-greedy");
}

TriangleMesh reconstruct_reference(const PointCloud& cloud, ReferenceMethod method,
                                   const ReferenceOptions& options) {
  if (cloud.points.rows() < 3)
    throw std::invalid_argument("reconstruct_reference: cloud has " + std::to_string(cloud.points.rows()) +
                                " points; expected >= 3");
  if (!cloud.has_normals())
    throw std::invalid_argument("reconstruct_reference: cloud has no normals; expected oriented points");
  validate(cloud, "reconstruct_reference: cloud");
  if (!(options.cgal_poisson_spacing_factor > 0) || options.pcl_poisson_depth < 2 ||
      options.pcl_poisson_depth > 12 || !(options.greedy_radius_factor > 0) || !(options.greedy_mu > 0) ||
      options.greedy_max_neighbours < 3 || !(options.mls_radius_factor > 0) || options.mls_order < 0 ||
      options.mls_order > 3)
    throw std::invalid_argument("reconstruct_reference: an option is out of range (factors > 0, "
                                "pcl_poisson_depth in [2, 12], greedy_max_neighbours >= 3, mls_order in [0, 3])");
  if (method == ReferenceMethod::cgal_poisson) return detail::cgal_poisson(cloud, options);
  return detail::pcl_reference(cloud, method, options);
}

}  // namespace vc3d::geometry
