// point_io.h: the format of a file from its extension, and the readers and writers by format.
#include "vc3d/geometry/point_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "point_formats.h"

namespace vc3d::geometry {
namespace {

namespace fs = std::filesystem;

constexpr const char* kFormats = "ply, pcd, xyz, pwn, pts, off or obj";
constexpr FileFormat kAllFormats[] = {FileFormat::ply, FileFormat::pcd, FileFormat::xyz, FileFormat::pwn,
                                      FileFormat::pts, FileFormat::off, FileFormat::obj};

PointCloud mesh_points(TriangleMesh mesh, const fs::path& path, const PlyReadOptions& options,
                       std::vector<std::string>* notes) {
  PointCloud out;
  out.points = std::move(mesh.vertices);
  out.normals = std::move(mesh.normals);
  const std::string label = to_string(file_format_of(path)) + " file " + path.string();
  if (options.require_normals && !out.has_normals())
    throw std::invalid_argument(label + " has no vertex normals; this input needs oriented points");
  detail::settle_normals(out, label, options, notes);
  return out;
}

// Rows `keep` of an attribute matrix (empty stays empty).
Points rows_of(const Points& m, const std::vector<Eigen::Index>& keep) {
  if (m.rows() == 0) return m;
  Points out(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t r = 0; r < keep.size(); ++r) out.row(Eigen::Index(r)) = m.row(keep[r]);
  return out;
}

}  // namespace

std::string to_string(FileFormat format) {
  switch (format) {
    case FileFormat::ply: return "ply";
    case FileFormat::pcd: return "pcd";
    case FileFormat::xyz: return "xyz";
    case FileFormat::pwn: return "pwn";
    case FileFormat::pts: return "pts";
    case FileFormat::off: return "off";
    case FileFormat::obj: return "obj";
  }
  return "?";
}

FileFormat parse_file_format(const std::string& name) {
  for (FileFormat f : kAllFormats)
    if (to_string(f) == name) return f;
  throw std::invalid_argument("file format '" + name + "'; expected " + kFormats);
}

FileFormat file_format_of(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext.size() > 1) {
    for (FileFormat f : kAllFormats)
      if (ext.substr(1) == to_string(f)) return f;
  }
  throw std::invalid_argument("file " + path.string() + ": extension '" + ext + "' is not a point or mesh format; expected " +
                              ".ply, .pcd, .xyz, .pwn, .pts, .off or .obj");
}

namespace detail {

void settle_normals(PointCloud& cloud, const std::string& label, const PlyReadOptions& options,
                    std::vector<std::string>* notes) {
  if (!cloud.has_normals()) return;
  const Eigen::Index n = cloud.normals.rows();
  std::vector<Eigen::Index> usable;
  usable.reserve(std::size_t(n));
  Eigen::Index nan = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool finite = cloud.normals.row(i).allFinite();
    nan += !finite;
    if (finite && (!options.normalise_normals || cloud.normals.row(i).squaredNorm() > 0)) usable.push_back(i);
  }
  const Eigen::Index missing = n - Eigen::Index(usable.size());
  const auto note = [&](const std::string& line) {
    if (notes) notes->push_back(line);
  };
  const std::string what = nan == missing ? "NaN" : nan == 0 ? "zero" : "NaN or zero";
  if (missing == n) {
    cloud.normals.resize(0, 3);
    if (options.require_normals)
      throw std::invalid_argument(label + ": every normal is " + what + ", so the file holds no normals; this input "
                                  "needs oriented points");
    note(label + ": every one of the " + std::to_string(n) + " normals is " + what +
         "; read as points without normals");
    return;
  }
  if (missing > 0) {
    if (options.require_normals) {
      cloud.points = rows_of(cloud.points, usable);
      cloud.normals = rows_of(cloud.normals, usable);
      cloud.colours = rows_of(cloud.colours, usable);
      if (cloud.has_quality()) {
        Eigen::VectorXd q(static_cast<Eigen::Index>(usable.size()));
        for (std::size_t r = 0; r < usable.size(); ++r) q(Eigen::Index(r)) = cloud.quality(usable[r]);
        cloud.quality = std::move(q);
      }
      note(label + ": " + std::to_string(missing) + " of " + std::to_string(n) + " points have a " + what +
           " normal (no normal could be fitted there); those points were left out");
    } else {
      cloud.normals.resize(0, 3);
      note(label + ": " + std::to_string(missing) + " of " + std::to_string(n) + " normals are " + what +
           "; the normals were dropped and every point kept");
      return;
    }
  }
  if (options.normalise_normals) cloud.normals.rowwise().normalize();
}

}  // namespace detail

PointCloud read_points(const fs::path& path, const PlyReadOptions& options, std::vector<std::string>* notes) {
  switch (file_format_of(path)) {
    case FileFormat::ply: return read_ply_points(path, options, notes);
    case FileFormat::pcd: return detail::read_pcd_points(path, options, notes);
    case FileFormat::xyz: return detail::read_xyz_points(path, options, false, notes);
    case FileFormat::pwn: return detail::read_xyz_points(path, options, true, notes);
    case FileFormat::pts: return detail::read_pts_points(path, options, notes);
    case FileFormat::off: return mesh_points(detail::read_off(path, true), path, options, notes);
    case FileFormat::obj: return mesh_points(detail::read_obj(path, true), path, options, notes);
  }
  throw std::logic_error("read_points: unhandled format");
}

TriangleMesh read_mesh(const fs::path& path) {
  const FileFormat format = file_format_of(path);
  switch (format) {
    case FileFormat::ply: return read_ply_mesh(path);
    case FileFormat::off: return detail::read_off(path, false);
    case FileFormat::obj: return detail::read_obj(path, false);
    default:
      throw std::invalid_argument("read_mesh: " + path.string() + " is a " + to_string(format) +
                                  " file, which holds points; expected a mesh in .ply, .off or .obj");
  }
}

void write_points(const fs::path& path, const PointCloud& cloud, const PlyWriteOptions& ply_options) {
  switch (file_format_of(path)) {
    case FileFormat::ply: return write_ply_points(path, cloud, ply_options);
    case FileFormat::pcd: return detail::write_pcd_points(path, cloud);
    case FileFormat::xyz: return detail::write_xyz_points(path, cloud, false);
    case FileFormat::pwn: return detail::write_xyz_points(path, cloud, true);
    case FileFormat::pts: return detail::write_pts_points(path, cloud);
    case FileFormat::off:
    case FileFormat::obj: {
      validate(cloud, "write_points: cloud");
      TriangleMesh vertices{cloud.points, Faces(0, 3), cloud.normals};
      return file_format_of(path) == FileFormat::off ? detail::write_off(path, vertices) : detail::write_obj(path, vertices);
    }
  }
}

void write_mesh(const fs::path& path, const TriangleMesh& mesh, const PlyWriteOptions& ply_options) {
  const FileFormat format = file_format_of(path);
  switch (format) {
    case FileFormat::ply: return write_ply_mesh(path, mesh, ply_options);
    case FileFormat::off: return detail::write_off(path, mesh);
    case FileFormat::obj: return detail::write_obj(path, mesh);
    default:
      throw std::invalid_argument("write_mesh: " + path.string() + " is a " + to_string(format) +
                                  " path, a points format; expected .ply, .off or .obj");
  }
}

}  // namespace vc3d::geometry
