// Mesh quality metrics. Point-to-triangle distances use CGAL's AABB tree (a kept library);
// sampling and the statistics are a few lines here.
#include "vc3d/geometry/mesh_quality.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <Eigen/Geometry>

namespace vc3d::geometry {
namespace {

using K = CGAL::Simple_cartesian<double>;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

Eigen::Vector3d vertex(const TriangleMesh& m, Eigen::Index f, int k) {
  return m.vertices.row(m.faces(f, k)).transpose();
}

void check_mesh(const TriangleMesh& mesh, const std::string& what) {
  if (mesh.faces.rows() < 1)
    throw std::invalid_argument(what + " has no faces; expected a triangle mesh");
  validate(mesh, what);
}

}  // namespace

void sample_mesh(const TriangleMesh& mesh, int n, std::uint32_t seed, Points& points,
                 Points& normals) {
  check_mesh(mesh, "sample_mesh: mesh");
  if (n < 1) throw std::invalid_argument("sample_mesh: n = " + std::to_string(n) + "; expected >= 1");
  const Eigen::Index nf = mesh.faces.rows();
  std::vector<double> cdf(nf);
  double total = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    total += 0.5 * (vertex(mesh, f, 1) - vertex(mesh, f, 0)).cross(vertex(mesh, f, 2) - vertex(mesh, f, 0)).norm();
    cdf[f] = total;
  }
  if (!(total > 0)) throw std::invalid_argument("sample_mesh: mesh has zero area");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  points.resize(n, 3);
  normals.resize(n, 3);
  for (int s = 0; s < n; ++s) {
    const double pick = u(rng) * total;
    const Eigen::Index f = std::min<Eigen::Index>(
        nf - 1, std::lower_bound(cdf.begin(), cdf.end(), pick) - cdf.begin());
    double a = u(rng), b = u(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    const Eigen::Vector3d p0 = vertex(mesh, f, 0), p1 = vertex(mesh, f, 1), p2 = vertex(mesh, f, 2);
    points.row(s) = (p0 + a * (p1 - p0) + b * (p2 - p0)).transpose();
    Eigen::Vector3d nrm = (p1 - p0).cross(p2 - p0);
    const double len = nrm.norm();
    normals.row(s) = len > 0 ? Eigen::RowVector3d((nrm / len).transpose()) : Eigen::RowVector3d::Zero();
  }
}

Eigen::VectorXd point_to_mesh_distance(const Points& points, const TriangleMesh& mesh,
                                       Points* closest_normals, Eigen::VectorXd* signed_distance) {
  check_mesh(mesh, "point_to_mesh_distance: mesh");
  std::vector<Triangle> triangles;
  triangles.reserve(mesh.faces.rows());
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3d a = vertex(mesh, f, 0), b = vertex(mesh, f, 1), c = vertex(mesh, f, 2);
    triangles.emplace_back(K::Point_3(a.x(), a.y(), a.z()), K::Point_3(b.x(), b.y(), b.z()),
                           K::Point_3(c.x(), c.y(), c.z()));
  }
  Tree tree(triangles.begin(), triangles.end());
  tree.accelerate_distance_queries();
  Eigen::VectorXd d(points.rows());
  if (closest_normals) closest_normals->resize(points.rows(), 3);
  if (signed_distance) signed_distance->resize(points.rows());
  // Build the search structure once before the parallel queries (the tree builds it lazily).
  if (points.rows() > 0) (void)tree.closest_point(K::Point_3(points(0, 0), points(0, 1), points(0, 2)));
#pragma omp parallel for schedule(dynamic, 256)
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const K::Point_3 q(points(i, 0), points(i, 1), points(i, 2));
    const auto hit = tree.closest_point_and_primitive(q);
    d(i) = std::sqrt(CGAL::squared_distance(q, hit.first));
    if (closest_normals || signed_distance) {
      const Eigen::Index f = hit.second - triangles.cbegin();
      Eigen::Vector3d n = (vertex(mesh, f, 1) - vertex(mesh, f, 0)).cross(vertex(mesh, f, 2) - vertex(mesh, f, 0));
      const double len = n.norm();
      if (len > 0) n /= len;
      if (closest_normals) closest_normals->row(i) = len > 0 ? Eigen::RowVector3d(n.transpose()) : Eigen::RowVector3d::Zero();
      if (signed_distance) {
        const Eigen::Vector3d off(q.x() - hit.first.x(), q.y() - hit.first.y(), q.z() - hit.first.z());
        (*signed_distance)(i) = off.dot(n) < 0 ? -d(i) : d(i);
      }
    }
  }
  return d;
}

MeshQuality mesh_quality(const TriangleMesh& reconstruction, const TriangleMesh& reference,
                         const MeshQualityOptions& options) {
  if (options.samples < 1)
    throw std::invalid_argument("mesh_quality: options.samples = " + std::to_string(options.samples) +
                                "; expected >= 1");
  if (!(options.fscore_fraction > 0))
    throw std::invalid_argument("mesh_quality: options.fscore_fraction = " +
                                std::to_string(options.fscore_fraction) + "; expected > 0");
  check_mesh(reconstruction, "mesh_quality: reconstruction");
  check_mesh(reference, "mesh_quality: reference");
  MeshQuality q;
  q.diagonal = (reference.vertices.colwise().maxCoeff() - reference.vertices.colwise().minCoeff()).norm();
  q.tau = options.fscore_fraction * q.diagonal;
  Points sa, na, sb, nb, ca, cb;
  sample_mesh(reconstruction, options.samples, options.seed, sa, na);
  sample_mesh(reference, options.samples, options.seed + 1, sb, nb);
  Eigen::VectorXd sda;
  const Eigen::VectorXd da = point_to_mesh_distance(sa, reference, &ca, &sda);
  q.signed_offset = sda.mean();
  const Eigen::VectorXd db = point_to_mesh_distance(sb, reconstruction, &cb);
  q.accuracy = da.mean();
  q.completeness = db.mean();
  q.chamfer = 0.5 * (q.accuracy + q.completeness);
  q.hausdorff = std::max(da.maxCoeff(), db.maxCoeff());
  q.precision = (da.array() <= q.tau).cast<double>().mean();
  q.recall = (db.array() <= q.tau).cast<double>().mean();
  q.fscore = q.precision + q.recall > 0 ? 2 * q.precision * q.recall / (q.precision + q.recall) : 0.0;
  const double nc_a = (na.array() * ca.array()).rowwise().sum().abs().mean();
  const double nc_b = (nb.array() * cb.array()).rowwise().sum().abs().mean();
  q.normal_consistency = 0.5 * (nc_a + nc_b);
  q.chamfer_rel = q.diagonal > 0 ? q.chamfer / q.diagonal : 0.0;
  q.hausdorff_rel = q.diagonal > 0 ? q.hausdorff / q.diagonal : 0.0;
  return q;
}

}  // namespace vc3d::geometry
