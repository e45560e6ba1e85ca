#pragma once
// Point-cloud and mesh files in the formats of vc3d's neighbours, chosen by extension:
//   .ply  PLY, ASCII or binary (ply_io.h; binary files are streamed)
//   .pcd  PCL's point cloud data, ASCII, binary or binary_compressed (read by PCL's reader)
//   .xyz  text, one point a line: x y z, then normals and/or colours told apart by their values
//         (x y z nx ny nz, x y z r g b [a], x y z r g b nx ny nz ...; '#' comments)
//   .pwn  text, "x y z nx ny nz" a line (CGAL's points with normals)
//   .pts  Leica's text format: blocks of a point-count line, then "x y z [intensity] [r g b]"
//   .off  Object File Format: [ST][C][N][4]OFF, the keyword optional and the counts on its line
//         or the next; faces fan-triangulated
//   .obj  Wavefront OBJ: v, vn, f (v, v/t, v//n, v/t/n, negative indices), faces fan-triangulated,
//         lines continued with a trailing backslash
// docs/geometry.md has a table per format of what is read and what is refused. Every reader
// gives the guarantees of read_ply_points: counts are checked against what the file holds before
// anything is allocated for them, a truncated file or a non-finite position throws naming the
// file and the point or line, and nothing is returned half-read. Missing normals (NaN, or zero
// length) follow one rule in every format (read_points). Writers write atomically (ply_io.h).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// A file format of point clouds and meshes.
enum class FileFormat { ply, pcd, xyz, pwn, pts, off, obj };

/// "ply", "pcd", ...
std::string to_string(FileFormat format);
/// Parses "ply" | "pcd" | "xyz" | "pwn" | "pts" | "off" | "obj"; throws std::invalid_argument listing them.
FileFormat parse_file_format(const std::string& name);
/// The format of `path` from its extension (case-insensitive); throws std::invalid_argument
/// naming the extension and the ones accepted.
FileFormat file_format_of(const std::filesystem::path& path);

/// Reads the points of any format above (a mesh's vertices, with its vertex normals when the
/// file has them). PCD points whose x, y and z are all NaN (PCL's invalid points of an
/// organised scan) are left out; any other non-finite position throws. In OBJ a vertex's normal
/// is the `vn` its faces name (vertex and normal counts equal and no faces: paired by index).
/// Normals: one that is NaN, or zero when options.normalise_normals, is missing. When every
/// normal is missing (3D Gaussian Splatting writes zeros) the cloud has none; when some are
/// (PCL marks with NaN the points it could fit no normal to), options.require_normals leaves those
/// points out, otherwise the normals are dropped and every point kept. What was left out or
/// dropped, and header lines that were skipped, are appended to `notes` (one sentence each,
/// naming the file) when it is given.
PointCloud read_points(const std::filesystem::path& path, const PlyReadOptions& options = {},
                       std::vector<std::string>* notes = nullptr);

/// Reads a triangle mesh from .ply, .off or .obj (vertex normals when the file has them).
/// Throws std::runtime_error when the file holds no triangle, std::invalid_argument when a face
/// names a vertex that does not exist, and as read_points otherwise.
TriangleMesh read_mesh(const std::filesystem::path& path);

/// Writes points in the format of `path`'s extension: PLY (ply_io.h's options), PCD (binary,
/// float32 x y z, normal_x normal_y normal_z and packed rgb when present), XYZ (with the normals
/// when present), PWN (normals required), PTS (x y z, quality as intensity and 8-bit colours when
/// present), OFF and OBJ (vertices, and normals as NOFF / vn).
/// Throws std::invalid_argument for an inconsistent cloud or a format that cannot hold it,
/// std::runtime_error on IO failure.
void write_points(const std::filesystem::path& path, const PointCloud& cloud,
                  const PlyWriteOptions& ply_options = {});

/// Writes a mesh as PLY (ply_io.h's options), OFF (NOFF with normals) or OBJ (v, vn, f v//n),
/// by `path`'s extension. Text formats use 9 significant digits (float precision).
void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                const PlyWriteOptions& ply_options = {});

/// The points of a file of any format above in chunks, for files larger than memory. Binary PLY
/// files whose first element is `vertex` with scalar properties are decoded chunk by chunk
/// straight from the file (float, double or integer properties, either endianness); any other
/// file is read whole on construction and served in chunks. Every chunk is checked as
/// read_ply_points checks a whole file (the header against the file size on construction, then
/// finite values and non-zero normals, naming the vertex by its index in the file), and the
/// chunks concatenate to read_points' cloud.
class PointStream {
 public:
  /// Throws as read_points for a bad file.
  explicit PointStream(const std::filesystem::path& path, const PlyReadOptions& options = {});
  ~PointStream();
  PointStream(PointStream&&) noexcept;
  PointStream& operator=(PointStream&&) noexcept;

  std::int64_t size() const;   ///< points in the file
  bool has_normals() const;    ///< the file has normals
  bool has_colours() const;    ///< the file has colours
  bool streamed() const;       ///< decoded chunk by chunk (false: read whole)
  /// What the reader left out or dropped (read_points' notes), known on construction.
  const std::vector<std::string>& notes() const;
  /// Next read starts at point `first` (0 <= first <= size()); throws std::out_of_range.
  void seek(std::int64_t first);
  /// The next at most `max_points` points (none at the end). Throws as read_points.
  PointCloud read(std::int64_t max_points);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace vc3d::geometry
