#pragma once
// PLY input and output for point clouds (positions, normals, colours) and triangle meshes.
// Reading accepts ASCII and binary (little or big endian) files with float or double (or any
// integer) properties; writing produces ASCII or binary little-endian files (float32 by
// default), atomically. Other formats (PCD, XYZ, PWN, OFF, OBJ): point_io.h.

#include <cstdint>
#include <filesystem>
#include <memory>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Options of read_ply_points (and of read_points for every format).
struct PlyReadOptions {
  bool require_normals = false;  // throw when the file has no nx/ny/nz properties
  bool normalise_normals = true; // rescale every normal to unit length (zero normals throw)
};

/// Options of write_ply_points / write_ply_mesh.
struct PlyWriteOptions {
  bool binary = true;    // binary_little_endian; false writes ASCII
  bool float32 = true;   // coordinates, normals and quality as float (what PCL's typed loaders,
                         // MeshLab and CloudCompare expect); false stores double
};

/// Reads the vertices of a PLY file: x/y/z, and nx/ny/nz, red/green/blue and quality when present
/// (colours are mapped from 8-bit to [0, 1]). Faces, if any, are ignored.
/// The header is checked against the file size before any data is read, so a header that claims
/// more data than the file holds (or a truncated file) fails without allocating what it claims.
/// Throws std::runtime_error when the file cannot be opened, is not a PLY file, is truncated or
/// lacks x/y/z; std::invalid_argument for a non-finite value, a zero normal, or missing normals
/// when options.require_normals is set.
PointCloud read_ply_points(const std::filesystem::path& path, const PlyReadOptions& options = {});

/// Reads the vertices of a PLY file in chunks, for files larger than memory. Binary files whose
/// first element is `vertex` with scalar properties are decoded chunk by chunk straight from the
/// file (float, double or integer properties, either endianness); any other PLY is read whole
/// on construction and served in chunks. Every chunk is checked as read_ply_points checks the
/// whole file (the header against the file size on construction, then finite values and
/// non-zero normals, naming the vertex), and the chunks concatenate to read_ply_points' cloud.
class PlyPointStream {
 public:
  /// Throws as read_ply_points for a bad header or truncated file.
  explicit PlyPointStream(const std::filesystem::path& path, const PlyReadOptions& options = {});
  ~PlyPointStream();
  PlyPointStream(PlyPointStream&&) noexcept;
  PlyPointStream& operator=(PlyPointStream&&) noexcept;

  std::int64_t size() const;      ///< vertices in the file
  bool has_normals() const;       ///< the file has nx, ny and nz
  bool has_colours() const;       ///< the file has red, green and blue
  bool streamed() const;          ///< decoded chunk by chunk (false: read whole)
  /// Next read starts at vertex `first` (0 <= first <= size()); throws std::out_of_range.
  void seek(std::int64_t first);
  /// The next at most `max_points` vertices (none at the end). Throws as read_ply_points.
  PointCloud read(std::int64_t max_points);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// Reads a triangle mesh (vertex x/y/z, nx/ny/nz when present, and face vertex_indices; polygons
/// are fan-triangulated).
/// Throws as read_ply_points, plus std::runtime_error when the file has no faces and
/// std::invalid_argument when a face index is out of range.
TriangleMesh read_ply_mesh(const std::filesystem::path& path);

/// Writes a point cloud (normals, colours and quality when present) atomically.
/// Throws std::invalid_argument for an inconsistent cloud, std::runtime_error on IO failure.
void write_ply_points(const std::filesystem::path& path, const PointCloud& cloud,
                      const PlyWriteOptions& options = {});

/// Writes a triangle mesh atomically (vertex normals when present; faces as
/// `list uchar int vertex_indices`).
/// Throws std::invalid_argument for an inconsistent mesh, std::runtime_error on IO failure.
void write_ply_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                    const PlyWriteOptions& options = {});

}  // namespace vc3d::geometry
