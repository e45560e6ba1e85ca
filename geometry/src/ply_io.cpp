// PLY IO. Read here, not through PCL's PLYReader: PCL miscounts the vertices of a file with an
// element it has no callback for (a range scan's range_grid), aborts on a list where it expects
// a scalar, and its typed loaders zero double-typed coordinates. The format is a header and rows
// of scalars and lists (Turk's PLY specification, docs/geometry.md), so one decoder here reads
// every element: the vertices it keeps, the faces for meshes, the rest skipped. The header is
// parsed once (PlyHeader) and checked against the file size before anything is allocated.
// Writing is done here too, so that property names (nx, red ...) and types (double or float,
// uchar colours) are exactly what the rest of vc3d expects. PointStream (point_io.h) decodes
// binary vertices chunk by chunk from the same header and serves every other format whole.
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/point_io.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "vc3d/common/atomic_file.h"
#include "point_formats.h"

namespace vc3d::geometry {
namespace {

namespace fs = std::filesystem;

// A PLY scalar type: its kind (f float, i signed, u unsigned) and size in bytes.
struct PlyScalar {
  char kind = 'f';
  int size = 4;
};

struct PlyProperty {
  std::string name;
  PlyScalar type;         // a scalar's type, or a list's item type
  bool list = false;
  PlyScalar count_type;   // a list's count type
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  bool has_lists() const {
    return std::any_of(properties.begin(), properties.end(), [](const PlyProperty& p) { return p.list; });
  }
  std::uint64_t row_bytes() const {  // fixed-size rows (no lists)
    std::uint64_t row = 0;
    for (const auto& p : properties) row += std::uint64_t(p.type.size);
    return row;
  }
  int find(const char* name) const {
    for (std::size_t k = 0; k < properties.size(); ++k)
      if (!properties[k].list && properties[k].name == name) return int(k);
    return -1;
  }
};

struct PlyHeader {
  std::string format;  // ascii, binary_little_endian, binary_big_endian
  std::vector<PlyElement> elements;
  std::uint64_t header_bytes = 0;
  std::vector<std::string> skipped_lines;  // header lines that are no PLY keyword
};

PlyScalar scalar_type(const std::string& type, const fs::path& path) {
  if (type == "char" || type == "int8") return {'i', 1};
  if (type == "uchar" || type == "uint8") return {'u', 1};
  if (type == "short" || type == "int16") return {'i', 2};
  if (type == "ushort" || type == "uint16") return {'u', 2};
  if (type == "int" || type == "int32") return {'i', 4};
  if (type == "uint" || type == "uint32") return {'u', 4};
  if (type == "float" || type == "float32") return {'f', 4};
  if (type == "double" || type == "float64") return {'f', 8};
  throw std::runtime_error("PLY file " + path.string() + ": unknown property type '" + type.substr(0, 40) +
                           "'; expected char, uchar, short, ushort, int, uint, float or double (or int8 ... float64)");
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
  for (int lines = 2; std::getline(in, line); ++lines) {
    if (lines > 10000) break;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    const auto malformed = [&](const std::string& expected) {
      throw std::runtime_error("PLY file " + path.string() + ", header line " + std::to_string(lines) + ": '" +
                               line.substr(0, 80) + "'; expected " + expected);
    };
    if (keyword == "format") {
      words >> header.format;
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      words >> element.name >> count;
      if (!words || count < 0) malformed("'element NAME COUNT'");
      element.count = static_cast<std::uint64_t>(count);
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty()) malformed("an element line before its properties");
      std::string type;
      words >> type;
      PlyProperty property;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> property.name;
        property.list = true;
        property.count_type = scalar_type(count_type, path);
        property.type = scalar_type(item_type, path);
        if (property.count_type.kind == 'f') malformed("an integer list count type");
      } else {
        words >> property.name;
        property.type = scalar_type(type, path);
      }
      if (!words) malformed("'property TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME'");
      header.elements.back().properties.push_back(property);
    } else if (keyword == "end_header") {
      ended = true;
      break;
    } else if (!keyword.empty() && keyword != "comment" && keyword != "obj_info") {
      // Not a PLY keyword (Blender 2.4x writes "Created by Blender3D ..." without "comment"):
      // a comment to every reader that reads the file right; noted.
      header.skipped_lines.push_back(line.substr(0, 80));
    }
  }
  if (!ended) throw std::runtime_error("PLY file " + path.string() + " has no end_header line");
  if (header.format != "ascii" && header.format != "binary_little_endian" && header.format != "binary_big_endian")
    throw std::runtime_error("PLY file " + path.string() + ": unknown format '" + header.format.substr(0, 40) +
                             "'; expected ascii, binary_little_endian or binary_big_endian");
  header.header_bytes = static_cast<std::uint64_t>(in.tellg());
  const std::uint64_t file_bytes = fs::file_size(path);
  const std::uint64_t body_bytes = file_bytes - std::min(file_bytes, header.header_bytes);
  if (header.format == "ascii") {
    // Every value takes at least two characters (a digit and a separator): a header claiming
    // more than the body can hold fails here, before anything is allocated.
    long double needed = 0;
    for (const auto& e : header.elements)
      needed += static_cast<long double>(e.count) * static_cast<long double>(std::max<std::size_t>(1, e.properties.size()));
    if (2 * needed > static_cast<long double>(body_bytes) + 1) {
      std::ostringstream message;
      message << "PLY file " << path.string() << " is truncated: the header declares at least "
              << static_cast<unsigned long long>(needed) << " values, the file holds " << body_bytes << " bytes of data";
      throw std::runtime_error(message.str());
    }
  } else {
    // Lower bound of the binary body: lists count at least their length field.
    long double needed = 0;
    for (const auto& e : header.elements) {
      std::uint64_t row = 0;
      for (const auto& p : e.properties) row += std::uint64_t(p.list ? p.count_type.size : p.type.size);
      needed += static_cast<long double>(row) * static_cast<long double>(e.count);
    }
    if (needed > static_cast<long double>(body_bytes)) {
      std::ostringstream message;
      message << "PLY file " << path.string() << " is truncated: the header declares at least "
              << static_cast<unsigned long long>(needed) << " bytes of data, the file holds " << body_bytes;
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

// Decodes one value of `type` from binary bytes in the file's byte order.
double decode_binary(const char* p, const PlyScalar& type, bool big_endian) {
  unsigned char b[8];
  std::memcpy(b, p, std::size_t(type.size));
  if (big_endian) std::reverse(b, b + type.size);
  switch (type.kind) {
    case 'f':
      if (type.size == 4) {
        float v;
        std::memcpy(&v, b, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, b, 8);
        return v;
      }
    case 'i':
      switch (type.size) {
        case 1: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
        case 2: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
        default: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      }
    default:
      switch (type.size) {
        case 1: { std::uint8_t v; std::memcpy(&v, b, 1); return v; }
        case 2: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
        default: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      }
  }
}

// The body of a PLY file, read whole, and a cursor over its values in either encoding. Every read
// is bounds-checked and fails naming the element and row it was in.
class PlyBody {
 public:
  PlyBody(const fs::path& path, const PlyHeader& header) : path_(path) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(std::streamoff(header.header_bytes));
    const std::uint64_t bytes = fs::file_size(path) - header.header_bytes;
    data_.resize(std::size_t(bytes) + 1);  // a terminator for strtod
    in.read(data_.data(), std::streamsize(bytes));
    if (std::uint64_t(in.gcount()) != bytes) throw std::runtime_error("cannot read PLY file " + path.string());
    data_[std::size_t(bytes)] = '\0';
    end_ = std::size_t(bytes);
    ascii_ = header.format == "ascii";
    big_endian_ = header.format == "binary_big_endian";
  }
  void at(const PlyElement& element, std::uint64_t row) {
    element_ = &element;
    row_ = row;
  }
  double value(const PlyScalar& type) {
    if (ascii_) {
      const char* p = data_.data() + pos_;
      while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
      char* stop = nullptr;
      const double v = std::strtod(p, &stop);
      if (stop == p) {
        if (std::size_t(p - data_.data()) >= end_) truncated();
        fail("'" + std::string(p, std::min<std::size_t>(20, std::strcspn(p, " \t\r\n"))) + "' is not a number");
      }
      pos_ = std::size_t(stop - data_.data());
      return v;
    }
    if (pos_ + std::size_t(type.size) > end_) truncated();
    const double v = decode_binary(data_.data() + pos_, type, big_endian_);
    pos_ += std::size_t(type.size);
    return v;
  }
  std::uint64_t list_count(const PlyProperty& property) {
    const double c = value(property.count_type);
    if (!(c >= 0) || c != std::floor(c) || c > 1e7)
      fail("list '" + property.name + "' has length " + std::to_string(c) + "; expected a count from 0 to 10^7");
    return std::uint64_t(c);
  }
  // Skips the rest of a row's property `p` (a scalar, or a list with its items).
  void skip(const PlyProperty& p) {
    if (!p.list) {
      value(p.type);
      return;
    }
    const std::uint64_t n = list_count(p);
    if (!ascii_) {
      if (pos_ + n * std::uint64_t(p.type.size) > end_) truncated();
      pos_ += std::size_t(n * std::uint64_t(p.type.size));
      return;
    }
    for (std::uint64_t k = 0; k < n; ++k) value(p.type);
  }
  // Skips a whole element (fixed-size binary rows in one step).
  void skip(const PlyElement& e) {
    if (!ascii_ && !e.has_lists()) {
      const long double bytes = static_cast<long double>(e.row_bytes()) * e.count;
      if (static_cast<long double>(pos_) + bytes > static_cast<long double>(end_)) {
        at(e, 0);
        truncated();
      }
      pos_ += std::size_t(bytes);
      return;
    }
    for (std::uint64_t r = 0; r < e.count; ++r) {
      at(e, r);
      for (const auto& p : e.properties) skip(p);
    }
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument("PLY file " + path_.string() + ", element " + element_->name + " row " +
                                std::to_string(row_) + ": " + what);
  }
  [[noreturn]] void truncated() const {
    throw std::runtime_error("PLY file " + path_.string() + " is truncated: it ends inside element " +
                             element_->name + " row " + std::to_string(row_) + " of " + std::to_string(element_->count));
  }

 private:
  fs::path path_;
  std::vector<char> data_;
  std::size_t pos_ = 0, end_ = 0;
  bool ascii_ = true, big_endian_ = false;
  const PlyElement* element_ = nullptr;
  std::uint64_t row_ = 0;
};

// Where each attribute vc3d reads sits in the vertex element (-1: absent).
struct VertexLayout {
  int xyz[3] = {-1, -1, -1};
  int normal[3] = {-1, -1, -1};
  int colour[3] = {-1, -1, -1};
  int quality = -1;
  bool has_normals() const { return normal[0] >= 0 && normal[1] >= 0 && normal[2] >= 0; }
  bool has_colours() const { return colour[0] >= 0 && colour[1] >= 0 && colour[2] >= 0; }
};

int find_any(const PlyElement& e, std::initializer_list<const char*> names) {
  for (const char* name : names)
    if (const int k = e.find(name); k >= 0) return k;
  return -1;
}

VertexLayout vertex_layout(const PlyElement& vertex, const fs::path& path) {
  VertexLayout l;
  l.xyz[0] = vertex.find("x");
  l.xyz[1] = vertex.find("y");
  l.xyz[2] = vertex.find("z");
  if (l.xyz[0] < 0 || l.xyz[1] < 0 || l.xyz[2] < 0)
    throw std::runtime_error("PLY file " + path.string() + " has no vertex element with x, y and z properties");
  l.normal[0] = find_any(vertex, {"nx", "normal_x"});
  l.normal[1] = find_any(vertex, {"ny", "normal_y"});
  l.normal[2] = find_any(vertex, {"nz", "normal_z"});
  l.colour[0] = find_any(vertex, {"red", "r", "diffuse_red"});
  l.colour[1] = find_any(vertex, {"green", "g", "diffuse_green"});
  l.colour[2] = find_any(vertex, {"blue", "b", "diffuse_blue"});
  l.quality = vertex.find("quality");
  return l;
}

const PlyElement& vertex_element(const PlyHeader& header, const fs::path& path) {
  const PlyElement* vertex = find_element(header, "vertex");
  if (!vertex) throw std::runtime_error("PLY file " + path.string() + " has no vertex element with x, y and z properties");
  return *vertex;
}

// The factor that maps a colour property's values to [0, 1]: 8- and 16-bit integers by their
// range, floats as they are.
double colour_scale(const PlyScalar& type) {
  if (type.kind == 'f') return 1.0;
  return type.size == 1 ? 1.0 / 255.0 : type.size == 2 ? 1.0 / 65535.0 : 1.0 / 4294967295.0;
}

// Decodes every element of the file: the vertices into `cloud`, the faces (when `faces` is given)
// as fan-triangulated index triples, the rest skipped. Positions are checked finite.
void decode_ply(const fs::path& path, const PlyHeader& header, PointCloud& cloud,
                std::vector<std::array<std::int32_t, 3>>* faces) {
  const PlyElement& vertex = vertex_element(header, path);
  const VertexLayout layout = vertex_layout(vertex, path);
  const auto n = static_cast<Eigen::Index>(vertex.count);
  PlyBody body(path, header);
  std::vector<double> row(vertex.properties.size());
  std::vector<long long> corners;
  for (const PlyElement& e : header.elements) {
    if (&e == &vertex) {
      cloud.points.resize(n, 3);
      if (layout.has_normals()) cloud.normals.resize(n, 3);
      if (layout.has_colours()) cloud.colours.resize(n, 3);
      if (layout.quality >= 0) cloud.quality.resize(n);
      double scale[3] = {1, 1, 1};
      if (layout.has_colours())
        for (int k = 0; k < 3; ++k) scale[k] = colour_scale(e.properties[std::size_t(layout.colour[k])].type);
      for (Eigen::Index i = 0; i < n; ++i) {
        body.at(e, std::uint64_t(i));
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          if (e.properties[k].list)
            body.skip(e.properties[k]);
          else
            row[k] = body.value(e.properties[k].type);
        }
        for (int a = 0; a < 3; ++a) {
          cloud.points(i, a) = row[std::size_t(layout.xyz[a])];
          if (!std::isfinite(cloud.points(i, a)))
            body.fail("the position is not finite (" + std::to_string(cloud.points(i, a)) + "); expected finite values");
          if (layout.has_normals()) cloud.normals(i, a) = row[std::size_t(layout.normal[a])];
          if (layout.has_colours()) cloud.colours(i, a) = row[std::size_t(layout.colour[a])] * scale[a];
        }
        if (layout.quality >= 0) {
          cloud.quality(i) = row[std::size_t(layout.quality)];
          if (!std::isfinite(cloud.quality(i))) body.fail("the quality is not finite; expected finite values");
        }
      }
      if (layout.has_colours()) {
        if (!cloud.colours.allFinite() || cloud.colours.minCoeff() < 0)
          throw std::invalid_argument("PLY file " + path.string() + ": a colour is negative or not finite; expected "
                                      "8- or 16-bit integers, or floats in [0, 1]");
        cloud.colours = cloud.colours.cwiseMin(1.0);
      }
    } else if (faces && (e.name == "face") && find_element(header, "vertex")) {
      int indices = -1;
      for (std::size_t k = 0; k < e.properties.size(); ++k)
        if (e.properties[k].list && (e.properties[k].name == "vertex_indices" || e.properties[k].name == "vertex_index"))
          indices = int(k);
      if (indices < 0)
        throw std::runtime_error("PLY file " + path.string() +
                                 ": the face element has no list vertex_indices (or vertex_index); expected one");
      for (std::uint64_t f = 0; f < e.count; ++f) {
        body.at(e, f);
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          if (int(k) != indices) {
            body.skip(e.properties[k]);
            continue;
          }
          const std::uint64_t m = body.list_count(e.properties[k]);
          corners.clear();
          for (std::uint64_t j = 0; j < m; ++j) {
            const double index = body.value(e.properties[k].type);
            if (!(index >= 0 && index < double(vertex.count)))
              throw std::invalid_argument("PLY file " + path.string() + ", face " + std::to_string(f) + ": vertex index " +
                                          std::to_string(index) + " is out of range; expected [0, " +
                                          std::to_string(vertex.count) + ")");
            corners.push_back(static_cast<long long>(index));
          }
          if (m > 0 && m < 3)
            body.fail("a face with " + std::to_string(m) + " vertices; expected at least 3");
          for (std::size_t c = 2; c < corners.size(); ++c)
            faces->push_back({std::int32_t(corners[0]), std::int32_t(corners[c - 1]), std::int32_t(corners[c])});
        }
      }
    } else {
      body.skip(e);
    }
  }
}

void note_skipped_lines(const PlyHeader& header, const fs::path& path, std::vector<std::string>* notes) {
  if (!notes) return;
  for (const auto& line : header.skipped_lines)
    notes->push_back("PLY file " + path.string() + ": skipped the header line '" + line +
                     "', which is no PLY keyword (read as a comment)");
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

PointCloud read_ply_points(const fs::path& path, const PlyReadOptions& options, std::vector<std::string>* notes) {
  const PlyHeader header = inspect_header(path);
  const VertexLayout layout = vertex_layout(vertex_element(header, path), path);
  if (options.require_normals && !layout.has_normals())
    throw std::invalid_argument("PLY file " + path.string() +
                                " has no normals (nx, ny, nz); this input needs oriented points");
  PointCloud cloud;
  decode_ply(path, header, cloud, nullptr);
  note_skipped_lines(header, path, notes);
  detail::settle_normals(cloud, "PLY file " + path.string(), options, notes);
  return cloud;
}

struct PointStream::State {
  fs::path path;
  PlyReadOptions options;
  std::int64_t size = 0, next = 0;
  bool normals = false, colours = false, quality = false;
  std::vector<std::string> notes;
  // Streamed decoding: fixed-size binary vertex rows from data_start.
  bool streamed = false;
  std::ifstream in;
  std::uint64_t data_start = 0;
  int row_bytes = 0;
  bool big_endian = false;
  struct Field {
    int offset = -1;
    PlyScalar type;
  };
  Field fields[10];  // x y z nx ny nz red green blue quality
  double colour_scale[3] = {1, 1, 1};
  // Whole-file fallback.
  PointCloud whole;

  double decode(const char* row, int f) const { return decode_binary(row + fields[f].offset, fields[f].type, big_endian); }

  // Reads the rows [first, first + n) of a streamed vertex element.
  std::vector<char> read_rows(std::int64_t first, std::int64_t n) {
    std::vector<char> bytes(std::size_t(n) * std::size_t(row_bytes));
    in.clear();
    in.seekg(std::streamoff(data_start + std::uint64_t(first) * std::uint64_t(row_bytes)));
    in.read(bytes.data(), std::streamsize(bytes.size()));
    if (in.gcount() != std::streamsize(bytes.size()))
      throw std::runtime_error("PLY file " + path.string() + " is truncated at vertex " + std::to_string(first));
    return bytes;
  }

  // Counts the rows whose normal is missing (not finite, or zero when normalised): read_points'
  // rule needs to know before the first chunk whether the file has usable normals.
  std::int64_t count_missing_normals() {
    std::int64_t missing = 0;
    constexpr std::int64_t kChunk = 1 << 16;
    for (std::int64_t first = 0; first < size; first += kChunk) {
      const std::int64_t n = std::min(kChunk, size - first);
      const std::vector<char> bytes = read_rows(first, n);
      for (std::int64_t r = 0; r < n; ++r) {
        const char* row = bytes.data() + std::size_t(r) * std::size_t(row_bytes);
        const double x = decode(row, 3), y = decode(row, 4), z = decode(row, 5);
        const bool finite = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
        missing += !finite || (options.normalise_normals && x * x + y * y + z * z == 0);
      }
    }
    return missing;
  }
};

PointStream::PointStream(const fs::path& path, const PlyReadOptions& options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = path;
  s.options = options;
  const auto read_whole = [&] {
    s.whole = read_points(path, options, &s.notes);
    s.size = s.whole.points.rows();
    s.normals = s.whole.has_normals();
    s.colours = s.whole.has_colours();
    s.quality = s.whole.has_quality();
  };
  if (file_format_of(path) != FileFormat::ply) {
    read_whole();
    return;
  }
  const PlyHeader header = inspect_header(path);
  const PlyElement& vertex = vertex_element(header, path);
  const VertexLayout layout = vertex_layout(vertex, path);
  if (options.require_normals && !layout.has_normals())
    throw std::invalid_argument("PLY file " + path.string() +
                                " has no normals (nx, ny, nz); this input needs oriented points");
  // Streamed when the vertex rows can be found without decoding what precedes them and have a
  // fixed size: binary, vertex rows of scalars, every element before them of scalars too.
  bool streamable = header.format != "ascii" && !vertex.has_lists();
  std::uint64_t offset = header.header_bytes;
  for (const PlyElement& e : header.elements) {
    if (&e == &vertex) break;
    streamable = streamable && !e.has_lists();
    offset += e.row_bytes() * e.count;
  }
  if (!streamable) {
    read_whole();
    return;
  }
  s.streamed = true;
  s.size = std::int64_t(vertex.count);
  s.normals = layout.has_normals();
  s.colours = layout.has_colours();
  s.quality = layout.quality >= 0;
  s.big_endian = header.format == "binary_big_endian";
  const int index[10] = {layout.xyz[0],    layout.xyz[1],    layout.xyz[2],    layout.normal[0], layout.normal[1],
                         layout.normal[2], layout.colour[0], layout.colour[1], layout.colour[2], layout.quality};
  std::vector<int> offsets;
  int row = 0;
  for (const auto& p : vertex.properties) {
    offsets.push_back(row);
    row += p.type.size;
  }
  for (int f = 0; f < 10; ++f)
    if (index[f] >= 0) {
      s.fields[f].offset = offsets[std::size_t(index[f])];
      s.fields[f].type = vertex.properties[std::size_t(index[f])].type;
    }
  if (s.colours)
    for (int k = 0; k < 3; ++k) s.colour_scale[k] = colour_scale(s.fields[6 + k].type);
  s.row_bytes = row;
  s.data_start = offset;
  s.in.open(path, std::ios::binary);
  if (!s.in) throw std::runtime_error("cannot open PLY file " + path.string());
  note_skipped_lines(header, path, &s.notes);
  if (s.normals) {
    const std::int64_t missing = s.count_missing_normals();
    if (missing == s.size && s.size > 0) {
      if (options.require_normals)
        throw std::invalid_argument("PLY file " + path.string() + ": every normal is NaN or zero, so the file holds "
                                    "no normals; this input needs oriented points");
      s.normals = false;
      s.notes.push_back("PLY file " + path.string() + ": every one of the " + std::to_string(s.size) +
                        " normals is NaN or zero; read as points without normals");
    } else if (missing > 0) {
      // Some points lack a normal: read_points' rule changes the point count or drops the
      // normals, so the file is read whole.
      s.streamed = false;
      s.in.close();
      s.notes.clear();
      read_whole();
      return;
    }
  }
}

PointStream::~PointStream() = default;
PointStream::PointStream(PointStream&&) noexcept = default;
PointStream& PointStream::operator=(PointStream&&) noexcept = default;

std::int64_t PointStream::size() const { return state_->size; }
bool PointStream::has_normals() const { return state_->normals; }
bool PointStream::has_colours() const { return state_->colours; }
bool PointStream::streamed() const { return state_->streamed; }
const std::vector<std::string>& PointStream::notes() const { return state_->notes; }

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
  const std::vector<char> bytes = s.read_rows(first, n);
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
      if (s.colours) out.colours(r, a) = s.decode(row, 6 + a) * s.colour_scale[a];
    }
  }
  // The same checks as read_ply_points, naming the vertex by its index in the file (the normals
  // were checked on construction: all usable, or dropped).
  for (std::int64_t r = 0; r < n; ++r) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(out.points(r, a)))
        throw std::invalid_argument("PLY file " + s.path.string() + ", element vertex row " +
                                    std::to_string(first + r) + ": the position is not finite (" +
                                    std::to_string(out.points(r, a)) + "); expected finite values");
      if (s.quality && a == 0 && !std::isfinite(out.quality(r)))
        throw std::invalid_argument("PLY file " + s.path.string() + ", element vertex row " +
                                    std::to_string(first + r) + ": the quality is not finite; expected finite values");
    }
    if (s.normals && s.options.normalise_normals) out.normals.row(r).normalize();
  }
  if (s.colours && out.colours.rows() > 0) {
    if (!out.colours.allFinite() || out.colours.minCoeff() < 0)
      throw std::invalid_argument("PLY file " + s.path.string() + ": a colour is negative or not finite; expected "
                                  "8- or 16-bit integers, or floats in [0, 1]");
    out.colours = out.colours.cwiseMin(1.0);
  }
  return out;
}

TriangleMesh read_ply_mesh(const fs::path& path) {
  const PlyHeader header = inspect_header(path);
  const PlyElement* face = find_element(header, "face");
  if (!face || face->count == 0)
    throw std::runtime_error("PLY file " + path.string() + " has no faces; expected a mesh");
  PointCloud vertices;
  std::vector<std::array<std::int32_t, 3>> faces;
  decode_ply(path, header, vertices, &faces);
  if (faces.empty())
    throw std::runtime_error("PLY file " + path.string() + " has no triangles; expected a mesh");
  TriangleMesh out;
  out.vertices = std::move(vertices.points);
  // A mesh may carry zero normals (isolated vertices); NaN ones follow read_points' rule.
  PlyReadOptions vertex_options;
  vertex_options.normalise_normals = false;
  detail::settle_normals(vertices, "PLY file " + path.string(), vertex_options, nullptr);
  out.normals = std::move(vertices.normals);
  out.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) out.faces(Eigen::Index(f), k) = faces[f][std::size_t(k)];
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
