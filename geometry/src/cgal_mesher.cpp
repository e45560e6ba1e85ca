// CGAL's surface mesher on the grid field, one translation unit.
#include "vc3d/geometry/cgal_mesher.h"

#include <array>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

#include <CGAL/Complex_2_in_triangulation_3.h>
#include <CGAL/Implicit_surface_3.h>
#include <CGAL/Surface_mesh_default_triangulation_3.h>
#include <CGAL/make_surface_mesh.h>
#include <Eigen/Geometry>

namespace vc3d::geometry {
namespace {

using Tr = CGAL::Surface_mesh_default_triangulation_3;
using C2t3 = CGAL::Complex_2_in_triangulation_3<Tr>;
using GT = Tr::Geom_traits;
using Point3 = GT::Point_3;

struct GridFunction {
  const SparseGrid* field;
  GT::FT operator()(const Point3& p) const {
    return field->interpolate(Eigen::Vector3d(p.x(), p.y(), p.z()));
  }
};

}  // namespace

TriangleMesh cgal_mesh_implicit(const SparseGrid& field, const CgalMesherOptions& o) {
  if (!(o.angle_bound > 0 && o.angle_bound <= 30))
    throw std::invalid_argument("cgal_mesh_implicit: angle_bound = " + std::to_string(o.angle_bound) +
                                "; expected (0, 30] (CGAL's refinement terminates up to 30 degrees)");
  if (!(o.radius_bound > 0) || !(o.distance_bound > 0) || o.initial_points < 1)
    throw std::invalid_argument("cgal_mesh_implicit: radius_bound, distance_bound must be > 0 and "
                                "initial_points >= 1");
  const Grid3& g = field.grid;
  // Centre: the most negative evaluated vertex (inside the surface).
  double best = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  const Eigen::Vector3i nv = g.vertices();
  for (int k = 0; k < nv.z(); ++k)
    for (int j = 0; j < nv.y(); ++j)
      for (int i = 0; i < nv.x(); ++i) {
        const double v = field.at(i, j, k);
        if (v < best) {
          best = v;
          centre = g.position(i, j, k);
        }
      }
  if (!(best < 0)) throw std::invalid_argument("cgal_mesh_implicit: the field has no negative vertex");
  double r2 = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner = g.position(c & 1 ? g.cells.x() : 0, c & 2 ? g.cells.y() : 0,
                                              c & 4 ? g.cells.z() : 0);
    r2 = std::max(r2, (corner - centre).squaredNorm());
  }
  Tr tr;
  C2t3 c2t3(tr);
  GridFunction fn{&field};
  CGAL::Implicit_surface_3<GT, GridFunction> surface(
      fn, GT::Sphere_3(Point3(centre.x(), centre.y(), centre.z()), r2 * 1.0001), 1e-4);
  const double h = g.voxel_size;
  CGAL::Surface_mesh_default_criteria_3<Tr> criteria(o.angle_bound, o.radius_bound * h,
                                                     o.distance_bound * h);
  CGAL::make_surface_mesh(c2t3, surface, criteria, CGAL::Manifold_with_boundary_tag(), o.initial_points);
  if (c2t3.number_of_facets() == 0) throw std::runtime_error("CGAL surface mesher found no surface");

  TriangleMesh out;
  std::map<Tr::Vertex_handle, std::int32_t> index;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::int32_t, 3>> faces;
  for (auto f = c2t3.facets_begin(); f != c2t3.facets_end(); ++f) {
    const auto cell = f->first;
    const int opposite = f->second;
    std::array<std::int32_t, 3> tri;
    for (int k = 0, t = 0; k < 4; ++k) {
      if (k == opposite) continue;
      const auto vh = cell->vertex(k);
      auto it = index.find(vh);
      if (it == index.end()) {
        it = index.emplace(vh, std::int32_t(vertices.size())).first;
        const auto& p = vh->point();
        vertices.emplace_back(p.x(), p.y(), p.z());
      }
      tri[t++] = it->second;
    }
    // Orient outwards: the normal must point towards increasing f.
    const Eigen::Vector3d a = vertices[tri[0]], b = vertices[tri[1]], c = vertices[tri[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const Eigen::Vector3d m = (a + b + c) / 3.0;
    const double len = n.norm();
    if (len > 0) {
      const Eigen::Vector3d step = (0.25 * h / len) * n;
      if (field.interpolate(m + step) < field.interpolate(m - step)) std::swap(tri[1], tri[2]);
    }
    faces.push_back(tri);
  }
  out.vertices.resize(vertices.size(), 3);
  for (std::size_t v = 0; v < vertices.size(); ++v) out.vertices.row(v) = vertices[v].transpose();
  out.faces.resize(faces.size(), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) out.faces(f, k) = faces[f][k];
  return out;
}

}  // namespace vc3d::geometry
