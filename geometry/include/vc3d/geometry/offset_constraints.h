#pragma once
// Offset constraints of an oriented point cloud for implicit surface fitting (course Problem 3-1;
// Hoppe et al. 1992, Shen, O'Brien and Shewchuk 2004, "Interpolating and approximating implicit
// surfaces from polygon soup").

#include <utility>
#include <vector>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Options of make_offset_constraints.
struct OffsetConstraintOptions {
  double initial_epsilon = 0.0;  // starting offset eps; 0: 0.01 x the bounding-box diagonal
  int max_halvings = 40;         // eps_i is halved at most this many times (duplicates stop early)
};

/// 3N constraints (positions and target values) of an implicit function f.
/// Rows [0, N) are the input points (f = 0), rows [N, 2N) the outer offsets p_i + eps_i n_i
/// (f = +eps_i), rows [2N, 3N) the inner offsets p_i - eps_i n_i (f = -eps_i).
struct OffsetConstraints {
  Points points;            ///< 3N x 3 constraint positions (input frame and units).
  Eigen::VectorXd values;   ///< 3N target values (units of length).
  Eigen::VectorXd epsilon;  ///< N offsets eps_i used for point i (same for both sides).
  double initial_epsilon = 0;  ///< the eps every point started from.
};

/// Builds the offset constraints: for each point, eps_i starts at options.initial_epsilon and is
/// halved until p_i is a nearest input point (ties allowed, so duplicates do not shrink it) of
/// p_i + eps_i n_i, and independently of p_i - eps_i n_i; the smaller eps_i is used on both sides.
/// Nearest points are found with a kd-tree over the input points.
/// `cloud` needs N >= 1 points with unit normals (N x 3).
/// Throws std::invalid_argument when the cloud has no normals, is empty, has non-finite values or
/// a zero normal, or when an option is out of range.
OffsetConstraints make_offset_constraints(const PointCloud& cloud,
                                          const OffsetConstraintOptions& options = {});

/// Axis-aligned bounding-box diagonal length of `points` (0 for fewer than 2 distinct points).
double bounding_box_diagonal(const Points& points);

/// Mean distance from each point to its nearest other point (kd-tree; duplicates skipped: the
/// first neighbour at a positive distance among the 8 nearest); 0 for N < 2. The sum is exact
/// (nearest_spacing_sum with unit = diagonal x 2^-30), so the mean is the same for any order.
double mean_point_spacing(const Points& points);

/// Nearest-neighbour distances (as mean_point_spacing finds them) of the points i with owned[i]
/// (every point when `owned` is empty), each rounded to a multiple of `unit` and summed as
/// integers: exact, so sums over any split of the points add up to the whole's (processes that
/// each hold a slab of a cloud plus its halo add their owned points' sums). Returns the sum in
/// units and how many owned points have a neighbour at a positive distance.
/// Throws std::invalid_argument for a unit that is not positive, or owned of the wrong size.
std::pair<std::int64_t, std::int64_t> nearest_spacing_sum(const Points& points, double unit,
                                                          const std::vector<char>& owned = {});

}  // namespace vc3d::geometry
