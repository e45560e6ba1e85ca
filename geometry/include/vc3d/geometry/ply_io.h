#pragma once
// PLY input and output for point clouds (positions, normals, colours) and triangle meshes.
// Reading accepts ASCII and binary (little or big endian) files with float or double (or any
// integer) properties and any further elements; writing produces ASCII or binary little-endian
// files (float32 by default), atomically. Other formats (PCD, XYZ, PWN, PTS, OFF, OBJ): point_io.h.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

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

/// Reads the vertices of a PLY file: x/y/z, and nx/ny/nz (or normal_x/normal_y/normal_z),
/// red/green/blue (or r/g/b, diffuse_red/...; 8- and 16-bit integers are mapped to [0, 1]) and
/// quality when present. Every other element (faces, edges, a range scan's range_grid ...) and
/// property is skipped, wherever it stands; header lines that are not PLY keywords (Blender 2.4x's
/// "Created by ...") are skipped as comments and noted. Normals follow read_points' rule
/// (point_io.h). The header is checked against the file size before any data is read, so a header
/// that claims more data than the file holds (or a truncated file) fails without allocating what
/// it claims.
/// Throws std::runtime_error when the file cannot be opened, is not a PLY file, is truncated or
/// lacks x/y/z; std::invalid_argument for a non-finite position, or missing normals when
/// options.require_normals is set.
PointCloud read_ply_points(const std::filesystem::path& path, const PlyReadOptions& options = {},
                           std::vector<std::string>* notes = nullptr);

/// Reads a triangle mesh (vertex x/y/z, nx/ny/nz when present, and face vertex_indices or
/// vertex_index; polygons are fan-triangulated; other elements are skipped).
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

// PointStream (point_io.h) decodes binary PLY vertices chunk by chunk straight from the file;
// PlyPointStream is its name from before the other formats.
#include "vc3d/geometry/point_io.h"

namespace vc3d::geometry {
class PointStream;
using PlyPointStream = PointStream;
}  // namespace vc3d::geometry
