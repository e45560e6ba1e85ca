#pragma once
// Plain data types of vc3d::geometry: point sets, oriented point clouds and triangle meshes.
// Frames and units: whatever the input uses (the course's bunny is in metres, in the scan's frame).
// See docs/conventions.md (geometry section).

#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace vc3d::geometry {

/// N x 3 points, one point a row (row-major, so it maps onto an (N, 3) tensor without a copy).
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// F x 3 triangle vertex indices (0-based, counter-clockwise seen from outside, i.e. the
/// right-hand normal points outwards).
using Faces = Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// A point cloud with optional per-point attributes.
struct PointCloud {
  Points points;   ///< N x 3 positions.
  Points normals;  ///< Empty (0 x 3) or N x 3 unit normals, pointing out of the object.
  Points colours;  ///< Empty (0 x 3) or N x 3 RGB colours in [0, 1] (stored as 8-bit in PLY).
  /// Empty or N per-point scalars, stored as the PLY vertex property `quality` (the scalar field
  /// MeshLab and CloudCompare show); e.g. the offset value f of each constraint.
  Eigen::VectorXd quality;

  bool has_normals() const { return normals.rows() > 0; }
  bool has_colours() const { return colours.rows() > 0; }
  bool has_quality() const { return quality.size() > 0; }
};

/// A triangle mesh.
struct TriangleMesh {
  Points vertices;  ///< V x 3 positions.
  Faces faces;      ///< F x 3 indices into `vertices`.
  Points normals;   ///< Empty (0 x 3) or V x 3 vertex normals (unit, or zero for a vertex with no
                    ///< face of non-zero area), pointing out of the surface.
  bool has_normals() const { return normals.rows() > 0; }
};

/// Throws std::invalid_argument naming `what` when the attribute sizes of `cloud` disagree
/// (normals, colours or quality neither empty nor N rows) or any value is not finite.
void validate(const PointCloud& cloud, const std::string& what = "cloud");

/// Throws std::invalid_argument naming `what` when a face index is out of range, a vertex or
/// normal is not finite, or the normals are neither empty nor V x 3.
void validate(const TriangleMesh& mesh, const std::string& what = "mesh");

}  // namespace vc3d::geometry
