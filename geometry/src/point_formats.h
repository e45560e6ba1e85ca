#pragma once
// Private to vc3d::geometry: the readers and writers behind point_io.h's dispatch by extension.
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry::detail {

/// Appends the bytes of `value` (little endian on the machines vc3d runs on) to a binary body.
template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

// point_io.cpp. The readers' one rule for normals (docs/geometry.md): a normal that is not
// finite, or (when options.normalise_normals) of zero length, is missing. None missing: normals
// are made unit length (when options.normalise_normals). Every one missing (3D Gaussian
// Splatting's zeros, a cloud PCL could fit no normal to): the cloud has no normals. Some missing
// (PCL's NaN normals where its fit failed): with options.require_normals the points without a
// normal are left out (the oriented points remain), otherwise the normals are dropped and every
// point kept. Each case but the first appends a sentence naming `label` to `notes` (when given).
// Throws std::invalid_argument when options.require_normals and no normal is usable.
void settle_normals(PointCloud& cloud, const std::string& label, const PlyReadOptions& options,
                    std::vector<std::string>* notes);

// pcd_io.cpp
PointCloud read_pcd_points(const std::filesystem::path& path, const PlyReadOptions& options,
                           std::vector<std::string>* notes);
void write_pcd_points(const std::filesystem::path& path, const PointCloud& cloud);

// text_io.cpp. `pwn`: .pwn (six numbers a line, x y z nx ny nz) against .xyz (columns decided
// from the values, docs/geometry.md). Leica's .pts: blocks of a count line then x y z
// [intensity] [r g b] lines.
PointCloud read_xyz_points(const std::filesystem::path& path, const PlyReadOptions& options, bool pwn,
                           std::vector<std::string>* notes);
PointCloud read_pts_points(const std::filesystem::path& path, const PlyReadOptions& options,
                           std::vector<std::string>* notes);
void write_pts_points(const std::filesystem::path& path, const PointCloud& cloud);
void write_xyz_points(const std::filesystem::path& path, const PointCloud& cloud, bool pwn);
// A mesh with `allow_no_faces`: the vertices of a points-only OFF/OBJ file.
TriangleMesh read_off(const std::filesystem::path& path, bool allow_no_faces);
TriangleMesh read_obj(const std::filesystem::path& path, bool allow_no_faces);
void write_off(const std::filesystem::path& path, const TriangleMesh& mesh);
void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace vc3d::geometry::detail
