#pragma once
// Internal: a 3D kd-tree over a Points matrix, the shared nanoflann wrapper
// (common/private/vc3d/detail/kd_tree.h) with geometry's index type.
#include <utility>

#include "vc3d/detail/kd_tree.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry::detail {

class KdTree : public vc3d::detail::PointKdTree<double, std::size_t> {
 public:
  /// Indexes `points` (row-major N x 3, kept by pointer: it must outlive the tree).
  explicit KdTree(const Points& points)
      : PointKdTree(points.data(), static_cast<std::size_t>(points.rows())) {}
  Eigen::Index size() const { return static_cast<Eigen::Index>(PointKdTree::size()); }

  /// Index of the nearest point and its squared distance.
  std::pair<Eigen::Index, double> nearest(const double* q) const {
    const auto [idx, d2] = PointKdTree::nearest(q);
    return {static_cast<Eigen::Index>(idx), d2};
  }
};

}  // namespace vc3d::geometry::detail
