// point_io.h: the format of a file from its extension, and the readers and writers by format.
#include "vc3d/geometry/point_io.h"

#include <algorithm>
#include <cctype>
#include <optional>
#include <stdexcept>

#include "point_formats.h"

namespace vc3d::geometry {
namespace {

namespace fs = std::filesystem;

constexpr const char* kFormats = "ply, pcd, xyz, pwn, off or obj";

PointCloud mesh_points(TriangleMesh mesh, const fs::path& path, const PlyReadOptions& options) {
  PointCloud out;
  out.points = std::move(mesh.vertices);
  out.normals = std::move(mesh.normals);
  if (options.require_normals && !out.has_normals())
    throw std::invalid_argument(to_string(file_format_of(path)) + " file " + path.string() +
                                " has no vertex normals; this input needs oriented points");
  if (options.normalise_normals)
    for (Eigen::Index i = 0; i < out.normals.rows(); ++i) {
      const double len = out.normals.row(i).norm();
      if (!(len > 0))
        throw std::invalid_argument(to_string(file_format_of(path)) + " file " + path.string() + ": normal of vertex " +
                                    std::to_string(i) + " has zero length; expected non-zero");
      out.normals.row(i) /= len;
    }
  return out;
}

}  // namespace

std::string to_string(FileFormat format) {
  switch (format) {
    case FileFormat::ply: return "ply";
    case FileFormat::pcd: return "pcd";
    case FileFormat::xyz: return "xyz";
    case FileFormat::pwn: return "pwn";
    case FileFormat::off: return "off";
    case FileFormat::obj: return "obj";
  }
  return "?";
}

FileFormat parse_file_format(const std::string& name) {
  for (FileFormat f : {FileFormat::ply, FileFormat::pcd, FileFormat::xyz, FileFormat::pwn, FileFormat::off, FileFormat::obj})
    if (to_string(f) == name) return f;
  throw std::invalid_argument("file format '" + name + "'; expected " + kFormats);
}

FileFormat file_format_of(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext.size() > 1) {
    for (FileFormat f : {FileFormat::ply, FileFormat::pcd, FileFormat::xyz, FileFormat::pwn, FileFormat::off, FileFormat::obj})
      if (ext.substr(1) == to_string(f)) return f;
  }
  throw std::invalid_argument("file " + path.string() + ": extension '" + ext + "' is not a point or mesh format; expected " +
                              ".ply, .pcd, .xyz, .pwn, .off or .obj");
}

PointCloud read_points(const fs::path& path, const PlyReadOptions& options) {
  switch (file_format_of(path)) {
    case FileFormat::ply: return read_ply_points(path, options);
    case FileFormat::pcd: return detail::read_pcd_points(path, options);
    case FileFormat::xyz: return detail::read_xyz_points(path, options, false);
    case FileFormat::pwn: return detail::read_xyz_points(path, options, true);
    case FileFormat::off: return mesh_points(detail::read_off(path, true), path, options);
    case FileFormat::obj: return mesh_points(detail::read_obj(path, true), path, options);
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

struct PointStream::State {
  std::optional<PlyPointStream> ply;  // binary or ASCII PLY (streams when it can)
  PointCloud whole;                   // every other format, read on construction
  std::int64_t next = 0;
};

PointStream::PointStream(const fs::path& path, const PlyReadOptions& options) : state_(std::make_unique<State>()) {
  if (file_format_of(path) == FileFormat::ply)
    state_->ply.emplace(path, options);
  else
    state_->whole = read_points(path, options);
}

PointStream::~PointStream() = default;
PointStream::PointStream(PointStream&&) noexcept = default;
PointStream& PointStream::operator=(PointStream&&) noexcept = default;

std::int64_t PointStream::size() const { return state_->ply ? state_->ply->size() : state_->whole.points.rows(); }
bool PointStream::has_normals() const { return state_->ply ? state_->ply->has_normals() : state_->whole.has_normals(); }
bool PointStream::streamed() const { return state_->ply && state_->ply->streamed(); }

void PointStream::seek(std::int64_t first) {
  if (state_->ply) return state_->ply->seek(first);
  if (first < 0 || first > size())
    throw std::out_of_range("PointStream::seek: point " + std::to_string(first) + " is outside [0, " + std::to_string(size()) + "]");
  state_->next = first;
}

PointCloud PointStream::read(std::int64_t max_points) {
  if (state_->ply) return state_->ply->read(max_points);
  const PointCloud& w = state_->whole;
  const std::int64_t first = state_->next;
  const std::int64_t n = std::max<std::int64_t>(0, std::min(max_points, size() - first));
  state_->next = first + n;
  PointCloud out;
  out.points = w.points.middleRows(first, n);
  if (w.has_normals()) out.normals = w.normals.middleRows(first, n);
  if (w.has_colours()) out.colours = w.colours.middleRows(first, n);
  if (w.has_quality()) out.quality = w.quality.segment(first, n);
  return out;
}

}  // namespace vc3d::geometry
