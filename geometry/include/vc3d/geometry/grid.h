#pragma once
// A regular grid of vertices over an axis-aligned box, and its sparse (narrow-band) samples.
// Grid index to world: vertex (i, j, k) sits at origin + voxel_size * (i, j, k), 0 <= i <= cells.x()
// (so there are cells + 1 vertices per axis). See docs/conventions.md (geometry).

#include <cstdint>
#include <vector>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// A regular grid: cells.x() x cells.y() x cells.z() cubic voxels of side voxel_size.
struct Grid3 {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< world position of vertex (0, 0, 0)
  double voxel_size = 1.0;                           ///< voxel side (world units)
  Eigen::Vector3i cells = Eigen::Vector3i::Zero();   ///< voxels per axis (>= 1 each)

  Eigen::Vector3i vertices() const { return cells + Eigen::Vector3i::Ones(); }
  std::int64_t vertex_count() const {
    return std::int64_t(cells.x() + 1) * (cells.y() + 1) * (cells.z() + 1);
  }
  std::int64_t voxel_count() const { return std::int64_t(cells.x()) * cells.y() * cells.z(); }
  Eigen::Vector3d position(int i, int j, int k) const {
    return origin + voxel_size * Eigen::Vector3d(i, j, k);
  }
};

/// Largest resolution make_grid accepts (vertex indices then fit 21 bits per axis).
constexpr int kMaxResolution = 1 << 16;

/// Grid around `points`: the bounding box grown by margin_fraction x its longest side on every
/// side, with `resolution` voxels along the longest (grown) side; voxels are cubes.
/// Throws std::invalid_argument for resolution outside [2, kMaxResolution], margin_fraction < 0, or no points.
Grid3 make_grid(const Points& points, int resolution, double margin_fraction = 0.05);

/// The same grid from the bounding box [lo, hi] of the points (streamed inputs know only that).
Grid3 make_grid(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution,
                double margin_fraction = 0.05);

/// Values of an implicit function on a box of vertices of a Grid3 (the whole grid, or one brick
/// of it), stored in blocks of block_size^3 vertices: active blocks (the narrow band) hold one
/// value per vertex, inactive blocks a single tile value for all their vertices (OpenVDB-style
/// tiles). Indices are those of the whole grid: the box holds vertices first + [0, count) per
/// axis, and block (bx, by, bz) owns vertices first + [b * block_size, (b + 1) * block_size).
/// A vertex is *supported* when its value comes from data (an active block, and `supported`
/// is empty or says so); tile values and unsupported values are the sign-only outside value.
struct SparseGrid {
  Grid3 grid;                                        ///< the whole grid: positions and spacing
  Eigen::Vector3i first = Eigen::Vector3i::Zero();   ///< first vertex held (global index)
  Eigen::Vector3i count = Eigen::Vector3i::Zero();   ///< vertices held per axis; 0: to the end
  int block_size = 8;
  Eigen::Vector3i blocks = Eigen::Vector3i::Zero();  ///< blocks per axis
  std::vector<std::int32_t> block_slot;  ///< per block (x fastest): -1 tile, else slot in `values`
  std::vector<double> tile_value;        ///< per block: value of every vertex of a tile block
  std::vector<double> values;            ///< per active block, block_size^3 values (x fastest)
  std::vector<std::uint8_t> supported;   ///< per entry of `values`: 1 from data, 0 outside
                                         ///< value; empty: every active value is from data

  /// Vertices held per axis (count, or up to the grid's last vertex when count is zero).
  Eigen::Vector3i held() const {
    Eigen::Vector3i n = count;
    for (int a = 0; a < 3; ++a)
      if (n[a] == 0) n[a] = grid.cells[a] + 1 - first[a];
    return n;
  }
  /// Index into `values` of global vertex (i, j, k), or -1 for a tile vertex.
  std::int64_t slot_of(int i, int j, int k) const {
    const int b = block_size;
    i -= first.x();
    j -= first.y();
    k -= first.z();
    const std::int64_t block = (std::int64_t(k / b) * blocks.y() + j / b) * blocks.x() + i / b;
    const std::int32_t slot = block_slot[block];
    if (slot < 0) return -1;
    return std::int64_t(slot) * b * b * b + ((k % b) * b + (j % b)) * b + (i % b);
  }
  /// Value at global vertex (i, j, k); first <= (i, j, k) < first + held().
  double at(int i, int j, int k) const {
    const std::int64_t t = slot_of(i, j, k);
    if (t >= 0) return values[std::size_t(t)];
    const int b = block_size;
    return tile_value[(std::int64_t((k - first.z()) / b) * blocks.y() + (j - first.y()) / b) * blocks.x() +
                      (i - first.x()) / b];
  }
  /// Whether the value at global vertex (i, j, k) comes from data (see above).
  bool is_supported(int i, int j, int k) const {
    const std::int64_t t = slot_of(i, j, k);
    return t >= 0 && (supported.empty() || supported[std::size_t(t)] != 0);
  }
  /// Number of active blocks and of vertices evaluated in them.
  std::int64_t active_blocks() const { return std::int64_t(values.size()) / (block_size * block_size * block_size); }
  std::int64_t evaluated_vertices() const { return std::int64_t(values.size()); }
  /// Trilinear interpolation of the vertex values at world position x (clamped to the box).
  double interpolate(const Eigen::Vector3d& x) const;
};

}  // namespace vc3d::geometry
