#include "vc3d/geometry/offset_constraints.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "kd_tree.h"

namespace vc3d::geometry {

double bounding_box_diagonal(const Points& points) {
  if (points.rows() < 1) return 0.0;
  return (points.colwise().maxCoeff() - points.colwise().minCoeff()).norm();
}

double mean_point_spacing(const Points& points) {
  if (points.rows() < 2) return 0.0;
  const detail::KdTree tree(points);
  double sum = 0;
  int counted = 0;
#pragma omp parallel for reduction(+ : sum, counted) schedule(static)
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    std::vector<std::size_t> idx;
    std::vector<double> d2;
    const double q[3] = {points(i, 0), points(i, 1), points(i, 2)};
    // Skip duplicates: take the first neighbour at a positive distance among the 8 nearest.
    tree.knn(q, 8, idx, d2);
    for (double d : d2) {
      if (d > 0) {
        sum += std::sqrt(d);
        ++counted;
        break;
      }
    }
  }
  return counted > 0 ? sum / counted : 0.0;
}

OffsetConstraints make_offset_constraints(const PointCloud& cloud,
                                          const OffsetConstraintOptions& options) {
  const Eigen::Index n = cloud.points.rows();
  if (n < 1) throw std::invalid_argument("make_offset_constraints: cloud has 0 points; expected >= 1");
  if (!cloud.has_normals())
    throw std::invalid_argument(
        "make_offset_constraints: cloud has no normals; expected N x 3 oriented normals (estimate "
        "them with estimate_normals)");
  validate(cloud, "make_offset_constraints: cloud");
  if (!(options.initial_epsilon >= 0) || !std::isfinite(options.initial_epsilon))
    throw std::invalid_argument("make_offset_constraints: options.initial_epsilon = " +
                                std::to_string(options.initial_epsilon) + "; expected >= 0");
  if (options.max_halvings < 0 || options.max_halvings > 200)
    throw std::invalid_argument("make_offset_constraints: options.max_halvings = " +
                                std::to_string(options.max_halvings) + "; expected [0, 200]");
  for (Eigen::Index i = 0; i < n; ++i) {
    const double len = cloud.normals.row(i).norm();
    if (std::abs(len - 1.0) > 1e-6)
      throw std::invalid_argument("make_offset_constraints: normal " + std::to_string(i) +
                                  " has length " + std::to_string(len) + "; expected unit length");
  }
  double eps0 = options.initial_epsilon;
  if (eps0 == 0) eps0 = 0.01 * bounding_box_diagonal(cloud.points);
  if (eps0 == 0) eps0 = 1e-3;  // a single point (or all coincident): any positive offset works

  const detail::KdTree tree(cloud.points);
  OffsetConstraints out;
  out.initial_epsilon = eps0;
  out.points.resize(3 * n, 3);
  out.values.resize(3 * n);
  out.epsilon.resize(n);
#pragma omp parallel for schedule(dynamic, 256)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d p = cloud.points.row(i);
    const Eigen::RowVector3d nrm = cloud.normals.row(i);
    double eps = eps0;
    for (int h = 0; h <= options.max_halvings; ++h) {
      bool ok = true;
      for (double side : {1.0, -1.0}) {
        const Eigen::RowVector3d q = p + side * eps * nrm;
        const auto [j, d2] = tree.nearest(q.data());
        // p_i must be a nearest point: no input point strictly closer than p_i (ties allowed).
        const double own2 = (q - p).squaredNorm();
        if (j != i && d2 < own2 * (1.0 - 1e-12)) ok = false;
      }
      if (ok || h == options.max_halvings) break;
      eps *= 0.5;
    }
    out.epsilon(i) = eps;
    out.points.row(i) = p;
    out.points.row(n + i) = p + eps * nrm;
    out.points.row(2 * n + i) = p - eps * nrm;
    out.values(i) = 0.0;
    out.values(n + i) = eps;
    out.values(2 * n + i) = -eps;
  }
  return out;
}

}  // namespace vc3d::geometry
