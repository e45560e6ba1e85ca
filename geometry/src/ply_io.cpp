// PLY IO. Reading goes through PCL's PLY reader into pcl::PCLPointCloud2 (PCL's typed loaders
// silently zero double-typed coordinates, see docs/toolchain.md), after our own header check
// against the file size. Writing is done here (a few lines) so that property names (nx, red ...)
// and types (double or float, uchar colours) are exactly what the rest of vc3d expects.
// PointStream (point_io.h) lives here too: it decodes binary PLY chunk by chunk and serves
// every other format from a whole read.
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/point_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/io/ply_io.h>

#include "vc3d/common/atomic_file.h"
#include "pcl_cloud.h"
#include "point_formats.h"

namespace vc3d::geometry {
namespace {

namespace fs = std::filesystem;

struct PlyProperty {
  std::string name;
  int size = 0;        // bytes of a scalar property, or of a list's element
  int count_size = 0;  // bytes of a list's count (0 for a scalar property)
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  std::string format;  // ascii, binary_little_endian, binary_big_endian
  std::vector<PlyElement> elements;
  std::uint64_t header_bytes = 0;
};

int type_size(const std::string& type, const fs::path& path) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  throw std::runtime_error("PLY file " + path.string() + ": unknown property type '" + type + "'");
}

// Parses the header and checks that the file can hold what it declares, before anything is read.
PlyHeader inspect_header(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open PLY file " + path.string());
  std::string line;
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r"))
    throw std::runtime_error("file " + path.string() + " is not a PLY file (no 'ply' magic line)");
  PlyHeader header;
  bool ended = false;
  int lines = 0;
  while (std::getline(in, line)) {
    if (++lines > 10000) break;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      words >> header.format;
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      words >> element.name >> count;
      if (!words || count < 0)
        throw std::runtime_error("PLY file " + path.string() + ": malformed line '" + line + "'");
      element.count = static_cast<std::uint64_t>(count);
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty())
        throw std::runtime_error("PLY file " + path.string() + ": property before any element");
      std::string type;
      words >> type;
      PlyProperty property;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> property.name;
        property.count_size = type_size(count_type, path);
        property.size = type_size(item_type, path);
      } else {
        words >> property.name;
        property.size = type_size(type, path);
      }
      header.elements.back().properties.push_back(property);
    } else if (keyword == "end_header") {
      ended = true;
      break;
    } else if (!keyword.empty() && keyword != "comment" && keyword != "obj_info") {
      // PCL's reader misreads (or aborts on) what it does not expect: refuse it here.
      throw std::runtime_error("PLY file " + path.string() + ": unknown header line '" + line +
                               "'; expected format, element, property, comment or end_header");
    }
  }
  if (!ended) throw std::runtime_error("PLY file " + path.string() + " has no end_header line");
  for (const auto& e : header.elements)
    if (e.name == "vertex")
      for (const auto& p : e.properties)
        if (p.count_size > 0)
          throw std::runtime_error("PLY file " + path.string() + ": vertex property '" + p.name +
                                   "' is a list; expected scalar vertex properties");
  if (header.format != "ascii" && header.format != "binary_little_endian" &&
      header.format != "binary_big_endian")
    throw std::runtime_error("PLY file " + path.string() + ": unknown format '" + header.format +
                             "'");
  header.header_bytes = static_cast<std::uint64_t>(in.tellg());
  const std::uint64_t file_bytes = fs::file_size(path);
  const std::uint64_t body_bytes = file_bytes - header.header_bytes;
  if (header.format == "ascii") {
    // Every element row is one non-empty line: count them (cheap, no allocation).
    std::uint64_t rows = 0, needed = 0;
    for (const auto& e : header.elements) needed += e.count;
    bool in_line = false;
    char buffer[1 << 16];
    while (in) {
      in.read(buffer, sizeof buffer);
      const std::streamsize got = in.gcount();
      for (std::streamsize i = 0; i < got; ++i) {
        const char c = buffer[i];
        if (c == '\n') {
          if (in_line) ++rows;
          in_line = false;
        } else if (c != ' ' && c != '\t' && c != '\r') {
          in_line = true;
        }
      }
    }
    if (in_line) ++rows;
    if (rows < needed)
      throw std::runtime_error("PLY file " + path.string() + " is truncated: the header declares " +
                               std::to_string(needed) + " rows, the file holds " +
                               std::to_string(rows));
  } else {
    // Lower bound of the binary body: lists count at least their length field.
    long double needed = 0;
    for (const auto& e : header.elements) {
      std::uint64_t row = 0;
      for (const auto& p : e.properties) row += p.count_size > 0 ? p.count_size : p.size;
      needed += static_cast<long double>(row) * static_cast<long double>(e.count);
    }
    if (needed > static_cast<long double>(body_bytes)) {
      std::ostringstream message;
      message << "PLY file " << path.string() << " is truncated: the header declares at least "
              << static_cast<unsigned long long>(needed) << " bytes of data, the file holds "
              << body_bytes;
      throw std::runtime_error(message.str());
    }
  }
  return header;
}

const PlyElement* find_element(const PlyHeader& header, const std::string& name) {
  for (const auto& e : header.elements)
    if (e.name == name) return &e;
  return nullptr;
}

bool has_property(const PlyElement& element, const std::string& name) {
  for (const auto& p : element.properties)
    if (p.name == name) return true;
  return false;
}

pcl::PCLPointCloud2 load_cloud(const fs::path& path, const PlyHeader& header) {
  const PlyElement* vertex = find_element(header, "vertex");
  if (!vertex || !has_property(*vertex, "x") || !has_property(*vertex, "y") ||
      !has_property(*vertex, "z"))
    throw std::runtime_error("PLY file " + path.string() +
                             " has no vertex element with x, y and z properties");
  pcl::PCLPointCloud2 cloud;
  pcl::PLYReader reader;
  const detail::QuietPcl quiet;
  if (reader.read(path.string(), cloud) < 0)
    throw std::runtime_error("PCL could not read PLY file " + path.string());
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (n != vertex->count)
    throw std::runtime_error("PLY file " + path.string() + ": read " + std::to_string(n) +
                             " vertices, the header declares " + std::to_string(vertex->count));
  return cloud;
}

std::string format_line(const PlyWriteOptions& options) {
  return options.binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
}

void put_real(std::string& out, double v, const PlyWriteOptions& options, bool first) {
  if (options.binary) {
    if (options.float32)
      detail::put(out, static_cast<float>(v));
    else
      detail::put(out, v);
  } else {
    char text[40];
    std::snprintf(text, sizeof text, options.float32 ? "%s%.9g" : "%s%.17g", first ? "" : " ", v);
    out += text;
  }
}

}  // namespace

void validate(const PointCloud& cloud, const std::string& what) {
  const auto n = cloud.points.rows();
  if (cloud.normals.rows() != 0 && cloud.normals.rows() != n)
    throw std::invalid_argument(what + ".normals has " + std::to_string(cloud.normals.rows()) +
                                " rows; expected 0 or " + std::to_string(n));
  if (cloud.colours.rows() != 0 && cloud.colours.rows() != n)
    throw std::invalid_argument(what + ".colours has " + std::to_string(cloud.colours.rows()) +
                                " rows; expected 0 or " + std::to_string(n));
  if (!cloud.points.allFinite()) throw std::invalid_argument(what + ".points has non-finite values");
  if (!cloud.normals.allFinite())
    throw std::invalid_argument(what + ".normals has non-finite values");
  if (!cloud.colours.allFinite())
    throw std::invalid_argument(what + ".colours has non-finite values");
  if (cloud.quality.size() != 0 && cloud.quality.size() != n)
    throw std::invalid_argument(what + ".quality has " + std::to_string(cloud.quality.size()) +
                                " values; expected 0 or " + std::to_string(n));
  if (!cloud.quality.allFinite()) throw std::invalid_argument(what + ".quality has non-finite values");
}

void validate(const TriangleMesh& mesh, const std::string& what) {
  if (!mesh.vertices.allFinite())
    throw std::invalid_argument(what + ".vertices has non-finite values");
  const auto v = mesh.vertices.rows();
  if (mesh.normals.rows() != 0 && mesh.normals.rows() != v)
    throw std::invalid_argument(what + ".normals has " + std::to_string(mesh.normals.rows()) +
                                " rows; expected 0 or " + std::to_string(v));
  if (!mesh.normals.allFinite()) throw std::invalid_argument(what + ".normals has non-finite values");
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces(f, k) < 0 || mesh.faces(f, k) >= v)
        throw std::invalid_argument(what + ".faces(" + std::to_string(f) + ", " +
                                    std::to_string(k) + ") = " + std::to_string(mesh.faces(f, k)) +
                                    " is out of range; expected [0, " + std::to_string(v) + ")");
}

PointCloud read_ply_points(const fs::path& path, const PlyReadOptions& options) {
  const PlyHeader header = inspect_header(path);
  const PlyElement* vertex = find_element(header, "vertex");
  const bool file_has_normals = vertex && has_property(*vertex, "nx") &&
                                has_property(*vertex, "ny") && has_property(*vertex, "nz");
  if (options.require_normals && !file_has_normals)
    throw std::invalid_argument("PLY file " + path.string() +
                                " has no normals (nx, ny, nz); this input needs oriented points");
  const pcl::PCLPointCloud2 cloud = load_cloud(path, header);
  return detail::cloud_from_pcl(cloud, "PLY file " + path.string(), options, /*skip_invalid=*/false);
}

struct PointStream::State {
  fs::path path;
  PlyReadOptions options;
  std::int64_t size = 0, next = 0;
  bool normals = false, colours = false;
  // Streamed decoding.
  bool streamed = false;
  std::ifstream in;
  std::uint64_t data_start = 0;
  int row_bytes = 0;
  bool big_endian = false;
  struct Field {
    int offset = -1;
    int size = 0;
    char kind = 'f';  // f float, i signed, u unsigned
  };
  bool quality = false;
  Field fields[10];  // x y z nx ny nz red green blue quality
  // Whole-file fallback.
  PointCloud whole;

  double decode(const char* p, int f) const {
    const auto& field = fields[f];
    unsigned char b[8];
    std::memcpy(b, p + field.offset, std::size_t(field.size));
    if (big_endian) std::reverse(b, b + field.size);
    switch (field.kind) {
      case 'f':
        if (field.size == 4) {
          float v;
          std::memcpy(&v, b, 4);
          return v;
        } else {
          double v;
          std::memcpy(&v, b, 8);
          return v;
        }
      case 'i':
        switch (field.size) {
          case 1: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
          case 2: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
          default: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
        }
      default:
        switch (field.size) {
          case 1: { std::uint8_t v; std::memcpy(&v, b, 1); return v; }
          case 2: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
          default: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
        }
    }
  }
};

namespace {

// The kind of a PLY scalar type name (sizes come from type_size).
char type_kind(const std::string& type) {
  if (type == "float" || type == "double" || type == "float32" || type == "float64") return 'f';
  if (type == "char" || type == "short" || type == "int" || type == "int8" || type == "int16" ||
      type == "int32")
    return 'i';
  return 'u';
}

// Property type names of the vertex element (inspect_header keeps sizes only).
std::vector<std::string> vertex_property_types(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::vector<std::string> types;
  bool in_vertex = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "element") {
      std::string name;
      words >> name;
      in_vertex = name == "vertex";
    } else if (keyword == "property" && in_vertex) {
      std::string type;
      words >> type;
      types.push_back(type);
    } else if (keyword == "end_header") {
      break;
    }
  }
  return types;
}

}  // namespace

PointStream::PointStream(const fs::path& path, const PlyReadOptions& options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = path;
  s.options = options;
  if (file_format_of(path) != FileFormat::ply) {
    s.whole = read_points(path, options);
    s.size = s.whole.points.rows();
    s.normals = s.whole.has_normals();
    s.colours = s.whole.has_colours();
    s.quality = s.whole.has_quality();
    return;
  }
  const PlyHeader header = inspect_header(path);
  const PlyElement* vertex = find_element(header, "vertex");
  if (!vertex || !has_property(*vertex, "x") || !has_property(*vertex, "y") || !has_property(*vertex, "z"))
    throw std::runtime_error("PLY file " + path.string() + " has no vertex element with x, y and z properties");
  s.normals = has_property(*vertex, "nx") && has_property(*vertex, "ny") && has_property(*vertex, "nz");
  s.colours = has_property(*vertex, "red") && has_property(*vertex, "green") && has_property(*vertex, "blue");
  s.quality = has_property(*vertex, "quality");
  if (options.require_normals && !s.normals)
    throw std::invalid_argument("PLY file " + path.string() +
                                " has no normals (nx, ny, nz); this input needs oriented points");
  s.size = std::int64_t(vertex->count);
  bool scalar = true;
  for (const auto& p : vertex->properties) scalar = scalar && p.count_size == 0;
  s.streamed = header.format != "ascii" && &header.elements.front() == vertex && scalar;
  if (!s.streamed) {
    s.whole = read_ply_points(path, options);
    return;
  }
  s.big_endian = header.format == "binary_big_endian";
  const std::vector<std::string> types = vertex_property_types(path);
  const char* names[10] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "quality"};
  int offset = 0;
  for (std::size_t t = 0; t < vertex->properties.size(); ++t) {
    const auto& p = vertex->properties[t];
    for (int f = 0; f < 10; ++f)
      if (p.name == names[f]) s.fields[f] = {offset, p.size, t < types.size() ? type_kind(types[t]) : 'f'};
    offset += p.size;
  }
  s.row_bytes = offset;
  s.data_start = header.header_bytes;
  s.in.open(path, std::ios::binary);
  if (!s.in) throw std::runtime_error("cannot open PLY file " + path.string());
}

PointStream::~PointStream() = default;
PointStream::PointStream(PointStream&&) noexcept = default;
PointStream& PointStream::operator=(PointStream&&) noexcept = default;

std::int64_t PointStream::size() const { return state_->size; }
bool PointStream::has_normals() const { return state_->normals; }
bool PointStream::has_colours() const { return state_->colours; }
bool PointStream::streamed() const { return state_->streamed; }

void PointStream::seek(std::int64_t first) {
  if (first < 0 || first > state_->size)
    throw std::out_of_range("PointStream::seek: vertex " + std::to_string(first) + " is outside [0, " +
                            std::to_string(state_->size) + "]");
  state_->next = first;
}

PointCloud PointStream::read(std::int64_t max_points) {
  State& s = *state_;
  const std::int64_t first = s.next;
  const std::int64_t n = std::max<std::int64_t>(0, std::min(max_points, s.size - first));
  s.next = first + n;
  PointCloud out;
  if (!s.streamed) {
    out.points = s.whole.points.middleRows(first, n);
    if (s.whole.has_normals()) out.normals = s.whole.normals.middleRows(first, n);
    if (s.whole.has_colours()) out.colours = s.whole.colours.middleRows(first, n);
    if (s.whole.has_quality()) out.quality = s.whole.quality.segment(first, n);
    return out;
  }
  std::vector<char> bytes(std::size_t(n) * std::size_t(s.row_bytes));
  s.in.clear();
  s.in.seekg(std::streamoff(s.data_start + std::uint64_t(first) * std::uint64_t(s.row_bytes)));
  s.in.read(bytes.data(), std::streamsize(bytes.size()));
  if (s.in.gcount() != std::streamsize(bytes.size()))
    throw std::runtime_error("PLY file " + s.path.string() + " is truncated at vertex " + std::to_string(first));
  out.points.resize(n, 3);
  if (s.normals) out.normals.resize(n, 3);
  if (s.colours) out.colours.resize(n, 3);
  if (s.quality) out.quality.resize(n);
  for (std::int64_t r = 0; r < n; ++r) {
    const char* row = bytes.data() + std::size_t(r) * std::size_t(s.row_bytes);
    if (s.quality) out.quality(r) = s.decode(row, 9);
    for (int a = 0; a < 3; ++a) {
      out.points(r, a) = s.decode(row, a);
      if (s.normals) out.normals(r, a) = s.decode(row, 3 + a);
      if (s.colours) out.colours(r, a) = s.decode(row, 6 + a) / 255.0;
    }
  }
  // The same checks as read_ply_points, naming the vertex by its index in the file.
  for (std::int64_t r = 0; r < n; ++r) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(out.points(r, a)))
        throw std::invalid_argument("PLY file " + s.path.string() + ": position of vertex " +
                                    std::to_string(first + r) + " is not finite (" +
                                    std::to_string(out.points(r, a)) + "); expected finite values");
      if (s.quality && a == 0 && !std::isfinite(out.quality(r)))
        throw std::invalid_argument("PLY file " + s.path.string() + ": quality of vertex " +
                                    std::to_string(first + r) + " is not finite; expected finite values");
      if (s.normals && !std::isfinite(out.normals(r, a)))
        throw std::invalid_argument("PLY file " + s.path.string() + ": normal of vertex " +
                                    std::to_string(first + r) + " is not finite (" +
                                    std::to_string(out.normals(r, a)) + "); expected finite values");
    }
    if (s.normals && s.options.normalise_normals) {
      const double len = out.normals.row(r).norm();
      if (!(len > 0))
        throw std::invalid_argument("PLY file " + s.path.string() + ": normal of vertex " +
                                    std::to_string(first + r) + " has zero length; expected non-zero");
      out.normals.row(r) /= len;
    }
  }
  return out;
}

TriangleMesh read_ply_mesh(const fs::path& path) {
  const PlyHeader header = inspect_header(path);
  const PlyElement* face = find_element(header, "face");
  if (!face || face->count == 0)
    throw std::runtime_error("PLY file " + path.string() + " has no faces; expected a mesh");
  (void)load_cloud(path, header);  // validates the vertex element
  pcl::PolygonMesh mesh;
  pcl::PLYReader reader;
  const detail::QuietPcl quiet;
  if (reader.read(path.string(), mesh) < 0)
    throw std::runtime_error("PCL could not read PLY mesh " + path.string());
  TriangleMesh out;
  PlyReadOptions vertex_options;
  vertex_options.normalise_normals = false;  // a mesh may carry zero normals (isolated vertices)
  PointCloud vertices = detail::cloud_from_pcl(mesh.cloud, "PLY file " + path.string(), vertex_options, false);
  out.vertices = std::move(vertices.points);
  out.normals = std::move(vertices.normals);
  std::vector<std::array<std::int32_t, 3>> faces;
  faces.reserve(mesh.polygons.size());
  for (const auto& polygon : mesh.polygons) {
    const auto& v = polygon.vertices;
    for (std::size_t k = 2; k < v.size(); ++k)
      faces.push_back({static_cast<std::int32_t>(v[0]), static_cast<std::int32_t>(v[k - 1]),
                       static_cast<std::int32_t>(v[k])});
  }
  if (faces.empty())
    throw std::runtime_error("PLY file " + path.string() + " has no triangles; expected a mesh");
  out.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) out.faces(f, k) = faces[f][k];
  validate(out, "PLY mesh " + path.string());
  return out;
}

void write_ply_points(const fs::path& path, const PointCloud& cloud,
                      const PlyWriteOptions& options) {
  validate(cloud, "write_ply_points: cloud");
  const char* real = options.float32 ? "float" : "double";
  std::string out = "ply\n" + format_line(options) + "comment written by vc3d\n";
  out += "element vertex " + std::to_string(cloud.points.rows()) + "\n";
  for (const char* name : {"x", "y", "z"}) out += std::string("property ") + real + " " + name + "\n";
  if (cloud.has_normals())
    for (const char* name : {"nx", "ny", "nz"})
      out += std::string("property ") + real + " " + name + "\n";
  if (cloud.has_colours())
    for (const char* name : {"red", "green", "blue"}) out += std::string("property uchar ") + name + "\n";
  if (cloud.has_quality()) out += std::string("property ") + real + " quality\n";
  out += "end_header\n";
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    for (int k = 0; k < 3; ++k) put_real(out, cloud.points(i, k), options, k == 0);
    if (cloud.has_normals())
      for (int k = 0; k < 3; ++k) put_real(out, cloud.normals(i, k), options, false);
    if (cloud.has_colours()) {
      for (int k = 0; k < 3; ++k) {
        const double c = std::min(1.0, std::max(0.0, cloud.colours(i, k)));
        const auto byte = static_cast<std::uint8_t>(std::lround(c * 255.0));
        if (options.binary)
          detail::put(out, byte);
        else
          out += " " + std::to_string(static_cast<int>(byte));
      }
    }
    if (cloud.has_quality()) put_real(out, cloud.quality(i), options, false);
    if (!options.binary) out += "\n";
  }
  write_text_atomically(path, out);
}

void write_ply_mesh(const fs::path& path, const TriangleMesh& mesh, const PlyWriteOptions& options) {
  validate(mesh, "write_ply_mesh: mesh");
  const char* real = options.float32 ? "float" : "double";
  std::string out = "ply\n" + format_line(options) + "comment written by vc3d\n";
  out += "element vertex " + std::to_string(mesh.vertices.rows()) + "\n";
  for (const char* name : {"x", "y", "z"}) out += std::string("property ") + real + " " + name + "\n";
  if (mesh.has_normals())
    for (const char* name : {"nx", "ny", "nz"}) out += std::string("property ") + real + " " + name + "\n";
  out += "element face " + std::to_string(mesh.faces.rows()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    for (int k = 0; k < 3; ++k) put_real(out, mesh.vertices(i, k), options, k == 0);
    if (mesh.has_normals())
      for (int k = 0; k < 3; ++k) put_real(out, mesh.normals(i, k), options, false);
    if (!options.binary) out += "\n";
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    if (options.binary) {
      detail::put(out, static_cast<std::uint8_t>(3));
      for (int k = 0; k < 3; ++k) detail::put(out, static_cast<std::int32_t>(mesh.faces(f, k)));
    } else {
      out += "3 " + std::to_string(mesh.faces(f, 0)) + " " + std::to_string(mesh.faces(f, 1)) +
             " " + std::to_string(mesh.faces(f, 2)) + "\n";
    }
  }
  write_text_atomically(path, out);
}

}  // namespace vc3d::geometry
