#pragma once
// Density-adaptive representatives of a large point cloud: the points of each cubic cell of a
// lattice are replaced by their mean position and mean normal, chunk by chunk, so a scan of any
// size becomes at most one point per cell ("model only what the grid can resolve").

#include <cstdint>
#include <memory>
#include <vector>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Representatives of the points binned so far.
struct BinnedCloud {
  PointCloud cloud;                 ///< one point per occupied cell: mean position, unit mean
                                    ///< normal (when the input had normals), mean colour
  std::vector<std::int32_t> counts; ///< input points per representative (>= 1)
  std::int64_t input_points = 0;    ///< points added in all
  std::int64_t dropped_normals = 0; ///< cells whose normals cancelled (mean normal ~ 0): dropped
  std::vector<std::uint64_t> keys;  ///< cell_key of each representative (ascending)
  std::vector<std::uint64_t> dropped_keys;  ///< cell_key of each dropped cell
};

/// Cell index along `axis` (0 x, 1 y, 2 z) of a cell_key.
inline std::int64_t cell_index(std::uint64_t key, int axis) {
  return std::int64_t((key >> (21 * axis)) & ((std::uint64_t(1) << 21) - 1));
}

/// Accumulates points per cell of the lattice {origin + cell_size (a, b, c)}. Positions (within
/// the cell, in 2^-31 of its size) and unit normals (in 2^-30) are summed in fixed point, so the
/// representatives' positions and normals depend only on the set of points added, not on their
/// order or on how they were split into chunks (colours are summed in double, in input order).
/// A representative lies within 2^-32 cell sizes of the exact mean; a cell holding one point
/// keeps it bit for bit. Each normal counts as a unit vector (a zero normal adds nothing).
/// Cell keys use 21 bits per axis: the points must lie within 2^21 cells of the origin.
class PointBins {
 public:
  /// Throws std::invalid_argument for a cell_size that is not positive and finite.
  PointBins(const Eigen::Vector3d& origin, double cell_size);
  ~PointBins();
  PointBins(PointBins&&) noexcept;
  PointBins& operator=(PointBins&&) noexcept;

  /// Adds a chunk. Every chunk must agree on having normals (and colours).
  /// Throws std::invalid_argument for a point outside the lattice's range, an inconsistent
  /// chunk, or a cell reaching 2^31 points.
  void add(const PointCloud& chunk);

  /// Number of occupied cells so far.
  std::int64_t cells() const;

  /// The representatives, ordered by cell key (z, then y, then x), which is a deterministic
  /// order whatever the input order. Cells whose normals sum to (nearly) zero are dropped (their
  /// orientation is undecided) and counted in dropped_normals.
  BinnedCloud representatives() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// Integer key of the lattice cell of x (21 bits per axis, x fastest); throws
/// std::invalid_argument when x lies outside [origin, origin + 2^21 cell_size).
std::uint64_t cell_key(const Eigen::Vector3d& x, const Eigen::Vector3d& origin, double cell_size);

}  // namespace vc3d::geometry
