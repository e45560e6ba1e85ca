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

/// Grid around `points`: the bounding box grown by margin_fraction x its longest side on every
/// side, with `resolution` voxels along the longest (grown) side; voxels are cubes.
/// Throws std::invalid_argument for resolution < 2, margin_fraction < 0, or no points.
Grid3 make_grid(const Points& points, int resolution, double margin_fraction = 0.05);

/// Values of an implicit function on the vertices of a Grid3, stored in blocks of
/// block_size^3 vertices: active blocks (the narrow band) hold one value per vertex, inactive
/// blocks a single tile value for all their vertices (OpenVDB-style tiles).
/// Block (bx, by, bz) owns vertices [b * block_size, (b + 1) * block_size) per axis.
struct SparseGrid {
  Grid3 grid;
  int block_size = 8;
  Eigen::Vector3i blocks = Eigen::Vector3i::Zero();  ///< blocks per axis
  std::vector<std::int32_t> block_slot;  ///< per block (x fastest): -1 tile, else slot in `values`
  std::vector<double> tile_value;        ///< per block: value of every vertex of a tile block
  std::vector<double> values;            ///< per active block, block_size^3 values (x fastest)

  /// Value at vertex (i, j, k); 0 <= i <= grid.cells.x() etc.
  double at(int i, int j, int k) const {
    const int b = block_size;
    const std::int64_t block =
        (std::int64_t(k / b) * blocks.y() + j / b) * blocks.x() + i / b;
    const std::int32_t slot = block_slot[block];
    if (slot < 0) return tile_value[block];
    return values[std::size_t(slot) * b * b * b + ((k % b) * b + (j % b)) * b + (i % b)];
  }
  /// Number of active blocks and of vertices evaluated in them.
  std::int64_t active_blocks() const { return std::int64_t(values.size()) / (block_size * block_size * block_size); }
  std::int64_t evaluated_vertices() const { return std::int64_t(values.size()); }
  /// Trilinear interpolation of the vertex values at world position x (clamped to the grid).
  double interpolate(const Eigen::Vector3d& x) const;
};

}  // namespace vc3d::geometry
