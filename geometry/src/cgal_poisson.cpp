// CGAL's Poisson surface reconstruction (convenience function), one translation unit.
#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/poisson_surface_reconstruction.h>
#include <CGAL/property_map.h>

#include "reference_common.h"

namespace vc3d::geometry::detail {

TriangleMesh cgal_poisson(const PointCloud& cloud, const ReferenceOptions& options) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Pwn = std::pair<K::Point_3, K::Vector_3>;
  std::vector<Pwn> points(cloud.points.rows());
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i)
    points[i] = {K::Point_3(cloud.points(i, 0), cloud.points(i, 1), cloud.points(i, 2)),
                 K::Vector_3(cloud.normals(i, 0), cloud.normals(i, 1), cloud.normals(i, 2))};
  const double spacing = CGAL::compute_average_spacing<CGAL::Sequential_tag>(
      points, 6, CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()));
  CGAL::Surface_mesh<K::Point_3> mesh;
  const bool ok = CGAL::poisson_surface_reconstruction_delaunay(
      points.begin(), points.end(), CGAL::First_of_pair_property_map<Pwn>(),
      CGAL::Second_of_pair_property_map<Pwn>(), mesh, options.cgal_poisson_spacing_factor * spacing);
  if (!ok || mesh.number_of_faces() == 0)
    throw std::runtime_error("CGAL Poisson reconstruction failed (no surface)");
  TriangleMesh out;
  out.vertices.resize(mesh.number_of_vertices(), 3);
  std::vector<std::int32_t> index(mesh.num_vertices(), -1);
  Eigen::Index v = 0;
  for (auto vd : mesh.vertices()) {
    const auto& p = mesh.point(vd);
    out.vertices.row(v) << p.x(), p.y(), p.z();
    index[vd.idx()] = static_cast<std::int32_t>(v++);
  }
  out.faces.resize(mesh.number_of_faces(), 3);
  Eigen::Index f = 0;
  for (auto fd : mesh.faces()) {
    int k = 0;
    for (auto vd : CGAL::vertices_around_face(mesh.halfedge(fd), mesh)) {
      if (k < 3) out.faces(f, k) = index[vd.idx()];
      ++k;
    }
    if (k == 3) ++f;
  }
  out.faces.conservativeResize(f, 3);
  return out;
}

}  // namespace vc3d::geometry::detail
