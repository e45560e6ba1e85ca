// PLY IO. Reading goes through PCL's PLY reader into pcl::PCLPointCloud2 (PCL's typed loaders
// silently zero double-typed coordinates, see docs/toolchain.md), after our own header check
// against the file size. Writing is done here (a few lines) so that property names (nx, red ...)
// and types (double or float, uchar colours) are exactly what the rest of vc3d expects.
#include "vc3d/geometry/ply_io.h"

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

// Reads field `name` of point i from a PCLPointCloud2 as double.
class FieldReader {
 public:
  FieldReader(const pcl::PCLPointCloud2& cloud, const std::string& name) : cloud_(cloud) {
    for (const auto& f : cloud.fields) {
      if (f.name == name) {
        offset_ = f.offset;
        type_ = f.datatype;
        found_ = true;
      }
    }
  }
  bool found() const { return found_; }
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
      default: throw std::runtime_error("PLY reader: unsupported field datatype");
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
  const pcl::PCLPointCloud2& cloud_;
  std::uint32_t offset_ = 0;
  std::uint8_t type_ = 0;
  bool found_ = false;
};

// PCL prints a warning for every PLY property it has no callback for (faces when reading points,
// extra vertex properties): silence its console while it reads, restore afterwards.
class QuietPcl {
 public:
  QuietPcl() : saved_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(saved_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL saved_;
};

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

void check_finite(const Points& values, const std::string& what, const fs::path& path) {
  for (Eigen::Index i = 0; i < values.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(values(i, k)))
        throw std::invalid_argument("PLY file " + path.string() + ": " + what + " of vertex " +
                                    std::to_string(i) + " is not finite (" +
                                    std::to_string(values(i, k)) + "); expected finite values");
}

Points read_xyz(const pcl::PCLPointCloud2& cloud, const std::string& a, const std::string& b,
                const std::string& c) {
  const FieldReader fa(cloud, a), fb(cloud, b), fc(cloud, c);
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  Points out(static_cast<Eigen::Index>(n), 3);
  for (std::size_t i = 0; i < n; ++i) {
    out(i, 0) = fa(i);
    out(i, 1) = fb(i);
    out(i, 2) = fc(i);
  }
  return out;
}

bool has_field(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  return FieldReader(cloud, name).found();
}

pcl::PCLPointCloud2 load_cloud(const fs::path& path, const PlyHeader& header) {
  const PlyElement* vertex = find_element(header, "vertex");
  if (!vertex || !has_property(*vertex, "x") || !has_property(*vertex, "y") ||
      !has_property(*vertex, "z"))
    throw std::runtime_error("PLY file " + path.string() +
                             " has no vertex element with x, y and z properties");
  pcl::PCLPointCloud2 cloud;
  pcl::PLYReader reader;
  const QuietPcl quiet;
  if (reader.read(path.string(), cloud) < 0)
    throw std::runtime_error("PCL could not read PLY file " + path.string());
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (n != vertex->count || cloud.data.size() < n * cloud.point_step)
    throw std::runtime_error("PLY file " + path.string() + ": read " + std::to_string(n) +
                             " vertices, the header declares " + std::to_string(vertex->count));
  return cloud;
}

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

std::string format_line(const PlyWriteOptions& options) {
  return options.binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
}

void put_real(std::string& out, double v, const PlyWriteOptions& options, bool first) {
  if (options.binary) {
    if (options.float32)
      put(out, static_cast<float>(v));
    else
      put(out, v);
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
}

void validate(const TriangleMesh& mesh, const std::string& what) {
  if (!mesh.vertices.allFinite())
    throw std::invalid_argument(what + ".vertices has non-finite values");
  const auto v = mesh.vertices.rows();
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
  PointCloud out;
  out.points = read_xyz(cloud, "x", "y", "z");
  check_finite(out.points, "position", path);
  if (file_has_normals) {
    // PCL renames nx/ny/nz to normal_x/normal_y/normal_z.
    const bool renamed = has_field(cloud, "normal_x");
    out.normals = renamed ? read_xyz(cloud, "normal_x", "normal_y", "normal_z")
                          : read_xyz(cloud, "nx", "ny", "nz");
    check_finite(out.normals, "normal", path);
    if (options.normalise_normals) {
      for (Eigen::Index i = 0; i < out.normals.rows(); ++i) {
        const double len = out.normals.row(i).norm();
        if (!(len > 0))
          throw std::invalid_argument("PLY file " + path.string() + ": normal of vertex " +
                                      std::to_string(i) + " has zero length; expected non-zero");
        out.normals.row(i) /= len;
      }
    }
  }
  // PCL packs red/green/blue(/alpha) into one 32-bit "rgb" or "rgba" field, 0x(AA)RRGGBB.
  for (const char* packed : {"rgb", "rgba"}) {
    const FieldReader rgb(cloud, packed);
    if (!rgb.found() || out.has_colours()) continue;
    out.colours.resize(out.points.rows(), 3);
    for (Eigen::Index i = 0; i < out.points.rows(); ++i) {
      const std::uint32_t v = rgb.raw32(i);
      out.colours(i, 0) = ((v >> 16) & 0xff) / 255.0;
      out.colours(i, 1) = ((v >> 8) & 0xff) / 255.0;
      out.colours(i, 2) = (v & 0xff) / 255.0;
    }
  }
  if (!out.has_colours() && has_field(cloud, "red") && has_field(cloud, "green") &&
      has_field(cloud, "blue"))
    out.colours = read_xyz(cloud, "red", "green", "blue") / 255.0;
  return out;
}

struct PlyPointStream::State {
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
  Field fields[9];  // x y z nx ny nz red green blue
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

PlyPointStream::PlyPointStream(const fs::path& path, const PlyReadOptions& options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = path;
  s.options = options;
  const PlyHeader header = inspect_header(path);
  const PlyElement* vertex = find_element(header, "vertex");
  if (!vertex || !has_property(*vertex, "x") || !has_property(*vertex, "y") || !has_property(*vertex, "z"))
    throw std::runtime_error("PLY file " + path.string() + " has no vertex element with x, y and z properties");
  s.normals = has_property(*vertex, "nx") && has_property(*vertex, "ny") && has_property(*vertex, "nz");
  s.colours = has_property(*vertex, "red") && has_property(*vertex, "green") && has_property(*vertex, "blue");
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
  const char* names[9] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
  int offset = 0;
  for (std::size_t t = 0; t < vertex->properties.size(); ++t) {
    const auto& p = vertex->properties[t];
    for (int f = 0; f < 9; ++f)
      if (p.name == names[f]) s.fields[f] = {offset, p.size, t < types.size() ? type_kind(types[t]) : 'f'};
    offset += p.size;
  }
  s.row_bytes = offset;
  s.data_start = header.header_bytes;
  s.in.open(path, std::ios::binary);
  if (!s.in) throw std::runtime_error("cannot open PLY file " + path.string());
}

PlyPointStream::~PlyPointStream() = default;
PlyPointStream::PlyPointStream(PlyPointStream&&) noexcept = default;
PlyPointStream& PlyPointStream::operator=(PlyPointStream&&) noexcept = default;

std::int64_t PlyPointStream::size() const { return state_->size; }
bool PlyPointStream::has_normals() const { return state_->normals; }
bool PlyPointStream::has_colours() const { return state_->colours; }
bool PlyPointStream::streamed() const { return state_->streamed; }

void PlyPointStream::seek(std::int64_t first) {
  if (first < 0 || first > state_->size)
    throw std::out_of_range("PlyPointStream::seek: vertex " + std::to_string(first) + " is outside [0, " +
                            std::to_string(state_->size) + "]");
  state_->next = first;
}

PointCloud PlyPointStream::read(std::int64_t max_points) {
  State& s = *state_;
  const std::int64_t first = s.next;
  const std::int64_t n = std::max<std::int64_t>(0, std::min(max_points, s.size - first));
  s.next = first + n;
  PointCloud out;
  if (!s.streamed) {
    out.points = s.whole.points.middleRows(first, n);
    if (s.whole.has_normals()) out.normals = s.whole.normals.middleRows(first, n);
    if (s.whole.has_colours()) out.colours = s.whole.colours.middleRows(first, n);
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
  for (std::int64_t r = 0; r < n; ++r) {
    const char* row = bytes.data() + std::size_t(r) * std::size_t(s.row_bytes);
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
  const QuietPcl quiet;
  if (reader.read(path.string(), mesh) < 0)
    throw std::runtime_error("PCL could not read PLY mesh " + path.string());
  TriangleMesh out;
  out.vertices = read_xyz(mesh.cloud, "x", "y", "z");
  check_finite(out.vertices, "position", path);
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
          put(out, byte);
        else
          out += " " + std::to_string(static_cast<int>(byte));
      }
    }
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
  out += "element face " + std::to_string(mesh.faces.rows()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    for (int k = 0; k < 3; ++k) put_real(out, mesh.vertices(i, k), options, k == 0);
    if (!options.binary) out += "\n";
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    if (options.binary) {
      put(out, static_cast<std::uint8_t>(3));
      for (int k = 0; k < 3; ++k) put(out, static_cast<std::int32_t>(mesh.faces(f, k)));
    } else {
      out += "3 " + std::to_string(mesh.faces(f, 0)) + " " + std::to_string(mesh.faces(f, 1)) +
             " " + std::to_string(mesh.faces(f, 2)) + "\n";
    }
  }
  write_text_atomically(path, out);
}

}  // namespace vc3d::geometry
