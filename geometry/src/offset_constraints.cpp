#include "vc3d/geometry/offset_constraints.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "kd_tree.h"

namespace vc3d::geometry {

double bounding_box_diagonal(const Points& points) {
  if (points.rows() < 1) return 0.0;
  return (points.colwise().maxCoeff() - points.colwise().minCoeff()).norm();
}

std::pair<std::int64_t, std::int64_t> nearest_spacing_sum(const Points& points, double unit,
                                                          const std::vector<char>& owned) {
  if (!(unit > 0) || !std::isfinite(unit))
    throw std::invalid_argument("nearest_spacing_sum: unit = " + std::to_string(unit) + "; expected > 0");
  if (!owned.empty() && Eigen::Index(owned.size()) != points.rows())
    throw std::invalid_argument("nearest_spacing_sum: owned has " + std::to_string(owned.size()) +
                                " entries; expected " + std::to_string(points.rows()));
  if (points.rows() < 2) return {0, 0};
  const detail::KdTree tree(points);
  std::int64_t sum = 0, counted = 0;
#pragma omp parallel reduction(+ : sum, counted)
  {
    std::vector<std::size_t> idx;
    std::vector<double> d2;
#pragma omp for schedule(static)
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
      if (!owned.empty() && !owned[std::size_t(i)]) continue;
      const double q[3] = {points(i, 0), points(i, 1), points(i, 2)};
      tree.knn(q, 8, idx, d2);
      for (double d : d2) {
        if (d > 0) {
          sum += std::llround(std::sqrt(d) / unit);
          ++counted;
          break;
        }
      }
    }
  }
  return {sum, counted};
}

double mean_point_spacing(const Points& points) {
  const double diagonal = bounding_box_diagonal(points);
  if (points.rows() < 2 || !(diagonal > 0)) return 0.0;
  const double unit = std::ldexp(diagonal, -30);
  const auto [sum, counted] = nearest_spacing_sum(points, unit);
  return counted > 0 ? double(sum) * unit / double(counted) : 0.0;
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
    // eps = eps0 2^-h for the smallest h at which p_i is a nearest input point of both offsets.
    // A point p_j beats p_i at q = p_i + s eps n (s = +-1) exactly when
    // |p_i - p_j|^2 < 2 s eps n . (p_j - p_i), i.e. when eps exceeds the bound
    // |p_i - p_j|^2 / (2 s n . (p_j - p_i)); every larger eps fails too. So when the nearest
    // point of an offset is another point, h jumps straight to the first eps below its bound:
    // the same eps as halving one step at a time, with a query per distinct violator instead
    // of one per halving (O(N log N) in all, whatever the density).
    double eps = eps0;
    int h = 0;
    while (h < options.max_halvings) {
      double bound = std::numeric_limits<double>::infinity();
      bool violated = false;
      for (double side : {1.0, -1.0}) {
        const Eigen::RowVector3d q = p + side * eps * nrm;
        const auto [j, d2] = tree.nearest(q.data());
        // p_i must be a nearest point: no input point strictly closer than p_i (ties allowed).
        const double own2 = (q - p).squaredNorm();
        if (j == i || !(d2 < own2 * (1.0 - 1e-12))) continue;
        const Eigen::RowVector3d to_j = cloud.points.row(j) - p;
        const double along = side * nrm.dot(to_j);
        violated = true;
        // (along <= 0 only by rounding: then halve once, as one step at a time would.)
        bound = std::min(bound, along > 0 ? to_j.squaredNorm() / (2.0 * along) : 0.5 * eps);
      }
      if (!violated) break;  // both offsets valid
      // Halve at least once, then as long as the violator's bound says.
      do {
        eps *= 0.5;
        ++h;
      } while (h < options.max_halvings && eps > bound);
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
