#pragma once
// Private to vc3d::geometry: a pcl::PCLPointCloud2 (what PCL's PLY and PCD readers fill) turned
// into a PointCloud, shared by ply_io.cpp and pcd_io.cpp. PCL's typed loaders silently zero
// double-typed fields (docs/toolchain.md), so fields are decoded here by their declared type.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>

#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/types.h"

namespace vc3d::geometry::detail {

// Bytes of one element of a PCL field type; 0 for an unknown type.
inline std::size_t element_bytes(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8: return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16: return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32: return 4;
    case pcl::PCLPointField::FLOAT64: return 8;
    default: return 0;
  }
}

// Field names compare without case: PDAL writes X Y Z.
inline bool same_name(const std::string& a, const std::string& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

// Reads field `name` of point i (first element of the field) as double.
class FieldReader {
 public:
  FieldReader(const pcl::PCLPointCloud2& cloud, const std::string& name) : cloud_(cloud) {
    for (const auto& f : cloud.fields) {
      if (same_name(f.name, name)) {
        offset_ = f.offset;
        type_ = f.datatype;
        found_ = true;
      }
    }
  }
  bool found() const { return found_; }
  std::size_t bytes() const { return element_bytes(type_); }
  double operator()(std::size_t i) const {
    const std::uint8_t* p = cloud_.data.data() + i * cloud_.point_step + offset_;
    switch (type_) {
      case pcl::PCLPointField::INT8: return load<std::int8_t>(p);
      case pcl::PCLPointField::UINT8: return load<std::uint8_t>(p);
      case pcl::PCLPointField::INT16: return load<std::int16_t>(p);
      case pcl::PCLPointField::UINT16: return load<std::uint16_t>(p);
      case pcl::PCLPointField::INT32: return load<std::int32_t>(p);
      case pcl::PCLPointField::UINT32: return load<std::uint32_t>(p);
      case pcl::PCLPointField::FLOAT32: return load<float>(p);
      case pcl::PCLPointField::FLOAT64: return load<double>(p);
      default: throw std::runtime_error("point reader: unsupported field datatype of field '" + name_of() + "'");
    }
  }
  std::uint32_t raw32(std::size_t i) const {
    std::uint32_t v;
    std::memcpy(&v, cloud_.data.data() + i * cloud_.point_step + offset_, 4);
    return v;
  }

 private:
  template <typename T>
  static double load(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<double>(v);
  }
  std::string name_of() const {
    for (const auto& f : cloud_.fields)
      if (f.offset == offset_) return f.name;
    return "?";
  }
  const pcl::PCLPointCloud2& cloud_;
  std::uint32_t offset_ = 0;
  std::uint8_t type_ = 0;
  bool found_ = false;
};

// PCL prints a warning for every property it has no callback for (faces when reading points,
// extra vertex properties) and its own errors to stderr: silence its console while it reads (our
// exceptions say what went wrong), restore afterwards.
class QuietPcl {
 public:
  QuietPcl() : saved_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(saved_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL saved_;
};

// Checks that the data hold width x height points and that every field, as its type decodes it,
// lies inside a point: PCL takes a field's offsets from the declared sizes and its decoding from
// the declared type, and checks neither against the other.
inline void check_layout(const pcl::PCLPointCloud2& cloud, const std::string& label) {
  const long double n = static_cast<long double>(cloud.width) * cloud.height;
  if (n * cloud.point_step > static_cast<long double>(cloud.data.size()))
    throw std::invalid_argument(label + ": " + std::to_string(cloud.data.size()) + " bytes of data for " +
                                std::to_string(cloud.width) + " x " + std::to_string(cloud.height) + " points of " +
                                std::to_string(cloud.point_step) + " bytes");
  for (const auto& f : cloud.fields) {
    const std::uint64_t bytes = std::uint64_t{element_bytes(f.datatype)} * std::max<std::uint32_t>(f.count, 1);
    if (bytes == 0 || std::uint64_t{f.offset} + bytes > cloud.point_step)
      throw std::invalid_argument(label + ": field '" + f.name + "' (" + std::to_string(bytes) + " bytes at offset " +
                                  std::to_string(f.offset) + ") does not fit in a point of " +
                                  std::to_string(cloud.point_step) + " bytes; expected each field's type to match its size");
  }
}

inline bool has_field(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  return FieldReader(cloud, name).found();
}

// Rows `keep` (all rows when empty) of three fields as an n x 3 matrix.
inline Points read_fields(const pcl::PCLPointCloud2& cloud, const char* a, const char* b, const char* c,
                          const std::vector<std::size_t>& keep) {
  const FieldReader fa(cloud, a), fb(cloud, b), fc(cloud, c);
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  const std::size_t rows = keep.empty() ? n : keep.size();
  Points out(static_cast<Eigen::Index>(rows), 3);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t i = keep.empty() ? r : keep[r];
    out(r, 0) = fa(i);
    out(r, 1) = fb(i);
    out(r, 2) = fc(i);
  }
  return out;
}

// `label` names the file in messages ("PLY file a.ply"); `kept` maps output rows to the file's
// points (empty: all, in order), so errors name the point by its index in the file.
inline void check_finite(const Points& values, const char* what, const std::string& label,
                         const std::vector<std::size_t>& kept) {
  for (Eigen::Index i = 0; i < values.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(values(i, k)))
        throw std::invalid_argument(label + ": " + what + " of vertex " +
                                    std::to_string(kept.empty() ? std::size_t(i) : kept[std::size_t(i)]) +
                                    " is not finite (" + std::to_string(values(i, k)) + "); expected finite values");
}

// Positions (x, y, z, in any case), normals (nx/ny/nz or PCL's normal_x/normal_y/normal_z, not
// yet checked: settle_normals does), colours (packed rgb/rgba or red/green/blue, 8-bit) and
// quality of a PCL cloud, checked as read_ply_points documents. With `skip_invalid`, points whose x, y and z are all NaN (PCL's marker of an
// invalid point of an organised scan) are left out; any other non-finite value throws.
inline PointCloud cloud_from_pcl(const pcl::PCLPointCloud2& cloud, const std::string& label,
                                 const PlyReadOptions& options, bool skip_invalid) {
  check_layout(cloud, label);
  if (!has_field(cloud, "x") || !has_field(cloud, "y") || !has_field(cloud, "z"))
    throw std::runtime_error(label + " has no x, y and z fields");
  const bool normal_x = has_field(cloud, "normal_x");
  const bool normals = normal_x || (has_field(cloud, "nx") && has_field(cloud, "ny") && has_field(cloud, "nz"));
  if (options.require_normals && !normals)
    throw std::invalid_argument(label + " has no normals (nx, ny, nz or normal_x, normal_y, normal_z); "
                                "this input needs oriented points");
  std::vector<std::size_t> kept;
  if (skip_invalid) {
    const FieldReader x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
    const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
    for (std::size_t i = 0; i < n; ++i)
      if (!(std::isnan(x(i)) && std::isnan(y(i)) && std::isnan(z(i)))) kept.push_back(i);
    if (kept.size() == n) kept.clear();
    else if (kept.empty()) throw std::invalid_argument(label + " holds no valid point (every x, y, z is NaN)");
  }
  PointCloud out;
  out.points = read_fields(cloud, "x", "y", "z", kept);
  check_finite(out.points, "position", label, kept);
  if (normals) {  // checked by settle_normals (point_formats.h): NaN normals are missing ones
    out.normals = normal_x ? read_fields(cloud, "normal_x", "normal_y", "normal_z", kept)
                           : read_fields(cloud, "nx", "ny", "nz", kept);
  }
  // PCL packs red/green/blue(/alpha) into one 32-bit "rgb" or "rgba" field, 0x(AA)RRGGBB.
  for (const char* packed : {"rgb", "rgba"}) {
    const FieldReader rgb(cloud, packed);
    if (!rgb.found() || out.has_colours()) continue;
    if (rgb.bytes() != 4)
      throw std::invalid_argument(label + ": packed colour field '" + packed + "' has " + std::to_string(rgb.bytes()) +
                                  " bytes; expected 4 (0x00RRGGBB)");
    out.colours.resize(out.points.rows(), 3);
    for (Eigen::Index r = 0; r < out.points.rows(); ++r) {
      const std::uint32_t v = rgb.raw32(kept.empty() ? std::size_t(r) : kept[std::size_t(r)]);
      out.colours(r, 0) = ((v >> 16) & 0xff) / 255.0;
      out.colours(r, 1) = ((v >> 8) & 0xff) / 255.0;
      out.colours(r, 2) = (v & 0xff) / 255.0;
    }
  }
  if (!out.has_colours() && has_field(cloud, "red") && has_field(cloud, "green") && has_field(cloud, "blue"))
    out.colours = read_fields(cloud, "red", "green", "blue", kept) / 255.0;
  const FieldReader quality(cloud, "quality");
  if (quality.found()) {
    out.quality.resize(out.points.rows());
    for (Eigen::Index r = 0; r < out.points.rows(); ++r) {
      const std::size_t i = kept.empty() ? std::size_t(r) : kept[std::size_t(r)];
      out.quality(r) = quality(i);
      if (!std::isfinite(out.quality(r)))
        throw std::invalid_argument(label + ": quality of vertex " + std::to_string(i) +
                                    " is not finite; expected finite values");
    }
  }
  return out;
}

}  // namespace vc3d::geometry::detail
