#pragma once
// Private to vc3d::geometry: the readers and writers behind point_io.h's dispatch by extension.
#include <filesystem>

#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry::detail {

// pcd_io.cpp
PointCloud read_pcd_points(const std::filesystem::path& path, const PlyReadOptions& options);
void write_pcd_points(const std::filesystem::path& path, const PointCloud& cloud);

// text_io.cpp. `with_normals`: .pwn (six numbers a line required) against .xyz (three or six).
PointCloud read_xyz_points(const std::filesystem::path& path, const PlyReadOptions& options, bool pwn);
void write_xyz_points(const std::filesystem::path& path, const PointCloud& cloud, bool pwn);
// A mesh with `allow_no_faces`: the vertices of a points-only OFF/OBJ file.
TriangleMesh read_off(const std::filesystem::path& path, bool allow_no_faces);
TriangleMesh read_obj(const std::filesystem::path& path, bool allow_no_faces);
void write_off(const std::filesystem::path& path, const TriangleMesh& mesh);
void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace vc3d::geometry::detail
