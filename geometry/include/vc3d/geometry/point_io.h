#pragma once
// Point-cloud and mesh files in the formats of vc3d's neighbours, chosen by extension:
//   .ply  PLY, ASCII or binary (ply_io.h; binary files are streamed)
//   .pcd  PCL's point cloud data, ASCII, binary or binary_compressed (read by PCL's reader)
//   .xyz  text, one point a line: "x y z" or "x y z nx ny nz" (CGAL's XYZ; '#' comments)
//   .pwn  text, "x y z nx ny nz" a line (CGAL's points with normals)
//   .off  Object File Format: OFF or NOFF (vertex normals), faces fan-triangulated
//   .obj  Wavefront OBJ: v, vn, f (v, v/t, v//n, v/t/n, negative indices), faces fan-triangulated
// Every reader gives the guarantees of read_ply_points: counts are checked against what the
// file holds before anything is allocated for them, a truncated file, a non-finite value or a
// zero normal throws naming the file and the point (by its index in the file, from 0), and
// nothing is returned half-read. Writers write atomically (ply_io.h's rule).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// A file format of point clouds and meshes.
enum class FileFormat { ply, pcd, xyz, pwn, off, obj };

/// "ply", "pcd", ...
std::string to_string(FileFormat format);
/// Parses "ply" | "pcd" | "xyz" | "pwn" | "off" | "obj"; throws std::invalid_argument listing them.
FileFormat parse_file_format(const std::string& name);
/// The format of `path` from its extension (case-insensitive); throws std::invalid_argument
/// naming the extension and the ones accepted.
FileFormat file_format_of(const std::filesystem::path& path);

/// Reads the points of any format above (a mesh's vertices, with its vertex normals when the
/// file has them). PCD points whose x, y and z are all NaN (PCL's invalid points of an
/// organised scan) are left out; any other non-finite value throws. In OBJ a vertex's normal is
/// the `vn` its faces name (vertex and normal counts equal and no faces: paired by index).
PointCloud read_points(const std::filesystem::path& path, const PlyReadOptions& options = {});

/// Reads a triangle mesh from .ply, .off or .obj (vertex normals when the file has them).
/// Throws std::runtime_error when the file holds no triangle, std::invalid_argument when a face
/// names a vertex that does not exist, and as read_points otherwise.
TriangleMesh read_mesh(const std::filesystem::path& path);

/// Writes points in the format of `path`'s extension: PLY (ply_io.h's options), PCD (binary,
/// float32 x y z, normal_x normal_y normal_z and packed rgb when present), XYZ (with the normals
/// when present), PWN (normals required), OFF and OBJ (vertices, and normals as NOFF / vn).
/// Throws std::invalid_argument for an inconsistent cloud or a format that cannot hold it,
/// std::runtime_error on IO failure.
void write_points(const std::filesystem::path& path, const PointCloud& cloud,
                  const PlyWriteOptions& ply_options = {});

/// Writes a mesh as PLY (ply_io.h's options), OFF (NOFF with normals) or OBJ (v, vn, f v//n),
/// by `path`'s extension. Text formats use 9 significant digits (float precision).
void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                const PlyWriteOptions& ply_options = {});

/// The points of a file of any format above in chunks: binary PLY is decoded chunk by chunk from
/// the file (PlyPointStream), every other file is read whole on construction and served in
/// chunks. The chunks concatenate to read_points' cloud.
class PointStream {
 public:
  /// Throws as read_points for a bad file.
  explicit PointStream(const std::filesystem::path& path, const PlyReadOptions& options = {});
  ~PointStream();
  PointStream(PointStream&&) noexcept;
  PointStream& operator=(PointStream&&) noexcept;

  std::int64_t size() const;   ///< points in the file
  bool has_normals() const;    ///< the file has normals
  bool streamed() const;       ///< decoded chunk by chunk (false: read whole)
  /// Next read starts at point `first` (0 <= first <= size()); throws std::out_of_range.
  void seek(std::int64_t first);
  /// The next at most `max_points` points (none at the end). Throws as read_points.
  PointCloud read(std::int64_t max_points);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace vc3d::geometry
