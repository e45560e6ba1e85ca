// Text point and mesh formats: XYZ / PWN (CGAL's), OFF and OBJ. Written here rather than through
// CGAL's or PCL's readers: those return a bool (CGAL) or print to stderr (PCL) without naming the
// line that was wrong, and the formats are a few lines each. Counts in a header (OFF) are never
// trusted for allocation: lines are parsed one by one and the count is checked at the end.
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "point_formats.h"
#include "vc3d/common/atomic_file.h"

namespace vc3d::geometry::detail {
namespace {

namespace fs = std::filesystem;

// Reads a text file line by line, tracking the line number for messages.
class LineReader {
 public:
  LineReader(const fs::path& path, const char* format) : path_(path), format_(format), in_(path, std::ios::binary) {
    if (!in_) throw std::runtime_error("cannot open " + format_ + " file " + path.string());
  }
  // The next line that is neither empty nor a '#' comment (comments after data are cut off).
  bool next(std::string& line) {
    while (std::getline(in_, line)) {
      ++number_;
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(format_ + " file " + path_.string() + ", line " + std::to_string(number_) + ": " + what);
  }
  [[noreturn]] void fail_end(const std::string& what) const {
    throw std::runtime_error(format_ + " file " + path_.string() + " is truncated: " + what);
  }
  const std::string& format() const { return format_; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  std::string format_;
  std::ifstream in_;
  long long number_ = 0;
};

// The numbers of a line (at most `limit`; one more is reported as "too many").
int parse_numbers(const std::string& line, double* values, int limit) {
  const char* p = line.c_str();
  int count = 0;
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    if (*p == '\0') return count;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p) return -1;  // not a number
    if (count == limit) return limit + 1;
    values[count++] = v;
    p = end;
  }
}

std::string describe(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

void check_finite(const LineReader& reader, const double* v, int n, const char* what) {
  for (int k = 0; k < n; ++k)
    if (!std::isfinite(v[k])) reader.fail(std::string(what) + " value " + describe(v[k]) + " is not finite; expected finite values");
}

Points to_points(const std::vector<std::array<double, 3>>& rows) {
  Points out(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int k = 0; k < 3; ++k) out(Eigen::Index(i), k) = rows[i][std::size_t(k)];
  return out;
}

void normalise(Points& normals, const std::string& label) {
  for (Eigen::Index i = 0; i < normals.rows(); ++i) {
    const double len = normals.row(i).norm();
    if (!(len > 0))
      throw std::invalid_argument(label + ": normal of vertex " + std::to_string(i) + " has zero length; expected non-zero");
    normals.row(i) /= len;
  }
}

// Fan-triangulates polygon `corners` (0-based vertex indices) into `faces`.
void add_polygon(const LineReader& reader, const std::vector<long long>& corners, long long vertices,
                 std::vector<std::array<std::int32_t, 3>>& faces) {
  if (corners.size() < 3) reader.fail("a face with " + std::to_string(corners.size()) + " vertices; expected at least 3");
  for (long long c : corners)
    if (c < 0 || c >= vertices)
      throw std::invalid_argument(reader.format() + " file " + reader.path().string() + ": face vertex " +
                                  std::to_string(c) + " is out of range; expected [0, " + std::to_string(vertices) + ")");
  for (std::size_t k = 2; k < corners.size(); ++k)
    faces.push_back({std::int32_t(corners[0]), std::int32_t(corners[k - 1]), std::int32_t(corners[k])});
}

Faces to_faces(const std::vector<std::array<std::int32_t, 3>>& rows) {
  Faces out(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t f = 0; f < rows.size(); ++f)
    for (int k = 0; k < 3; ++k) out(Eigen::Index(f), k) = rows[f][std::size_t(k)];
  return out;
}

void append(std::string& out, const char* prefix, const double* v, int n) {
  char text[96];
  int used = std::snprintf(text, sizeof text, "%s", prefix);
  for (int k = 0; k < n; ++k) used += std::snprintf(text + used, sizeof text - std::size_t(used), k ? " %.9g" : "%.9g", v[k]);
  out.append(text, std::size_t(used));
  out += '\n';
}

}  // namespace

PointCloud read_xyz_points(const fs::path& path, const PlyReadOptions& options, bool pwn) {
  LineReader reader(path, pwn ? "PWN" : "XYZ");
  std::vector<std::array<double, 3>> points, normals;
  std::string line;
  int columns = 0;  // 3 or 6, fixed by the first point line
  bool first = true;
  long long declared = -1;
  double v[6];
  while (reader.next(line)) {
    const int n = parse_numbers(line, v, 6);
    if (first && n == 1 && v[0] >= 0 && v[0] == std::floor(v[0])) {
      // CGAL's optional leading point count; above 2^53 a double holds no exact count (and no
      // file that many points), and converting it could overflow.
      if (!(v[0] <= 9007199254740992.0))
        reader.fail("the first line declares " + line + " points; expected a point count below 2^53");
      declared = static_cast<long long>(v[0]);
      first = false;
      continue;
    }
    first = false;
    if (n != 3 && n != 6) reader.fail("expected 3 numbers (x y z) or 6 (x y z nx ny nz), found '" + line + "'");
    if (pwn && n != 6) reader.fail("expected 6 numbers (x y z nx ny nz), found '" + line + "'");
    if (columns == 0) columns = n;
    if (n != columns) reader.fail(std::to_string(n) + " numbers after lines of " + std::to_string(columns) + "; expected the same on every line");
    check_finite(reader, v, n, "a point");
    points.push_back({v[0], v[1], v[2]});
    if (n == 6) normals.push_back({v[3], v[4], v[5]});
  }
  if (declared >= 0 && declared != static_cast<long long>(points.size()))
    reader.fail_end("the first line declares " + std::to_string(declared) + " points, the file holds " + std::to_string(points.size()));
  if (points.empty()) throw std::runtime_error(reader.format() + " file " + path.string() + " holds no points");
  if (options.require_normals && normals.empty())
    throw std::invalid_argument(reader.format() + " file " + path.string() +
                                " has no normals (3 numbers a line); this input needs oriented points");
  PointCloud out;
  out.points = to_points(points);
  if (!normals.empty()) {
    out.normals = to_points(normals);
    if (options.normalise_normals) normalise(out.normals, reader.format() + " file " + path.string());
  }
  return out;
}

TriangleMesh read_off(const fs::path& path, bool allow_no_faces) {
  LineReader reader(path, "OFF");
  std::string line;
  if (!reader.next(line)) reader.fail_end("the file is empty; expected an OFF header");
  // [C][N]OFF, optionally followed by the counts on the same line.
  std::size_t start = line.find_first_not_of(" \t");
  std::size_t end = line.find_first_of(" \t\r", start);
  const std::string keyword = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
  if (keyword != "OFF" && keyword != "NOFF" && keyword != "COFF" && keyword != "CNOFF" && keyword != "NCOFF")
    reader.fail("header '" + keyword + "'; expected OFF, NOFF, COFF or CNOFF (4OFF, nOFF and STOFF are not read)");
  const bool has_normals = keyword.find('N') != std::string::npos;
  const bool has_colours = keyword.find('C') != std::string::npos;
  std::string counts = end == std::string::npos ? "" : line.substr(end);
  double c[3];
  if (counts.find_first_not_of(" \t\r") == std::string::npos && !reader.next(counts))
    reader.fail_end("no vertex and face counts after the header");
  const int nc = parse_numbers(counts, c, 3);
  if (nc < 2 || c[0] < 0 || c[1] < 0 || c[0] != std::floor(c[0]) || c[1] != std::floor(c[1]) || c[0] > 2147483647.0 ||
      c[1] > 2147483647.0)
    reader.fail("counts '" + counts + "'; expected 'vertices faces [edges]', non-negative integers");
  const long long vertices = static_cast<long long>(c[0]), polygons = static_cast<long long>(c[1]);
  const int per_vertex = 3 + (has_normals ? 3 : 0);
  std::vector<std::array<double, 3>> positions, normals;
  double v[11];
  for (long long i = 0; i < vertices; ++i) {
    if (!reader.next(line))
      reader.fail_end("the header declares " + std::to_string(vertices) + " vertices, the file holds " + std::to_string(i));
    const int n = parse_numbers(line, v, 10);
    if (n < per_vertex || n > per_vertex + (has_colours ? 4 : 0))
      reader.fail("vertex " + std::to_string(i) + ": " + std::to_string(n) + " numbers; expected " + std::to_string(per_vertex) +
                  (has_colours ? " plus 3 or 4 colour values" : ""));
    check_finite(reader, v, per_vertex, "a vertex");
    positions.push_back({v[0], v[1], v[2]});
    if (has_normals) normals.push_back({v[3], v[4], v[5]});
  }
  std::vector<std::array<std::int32_t, 3>> faces;
  std::vector<long long> corners;
  for (long long f = 0; f < polygons; ++f) {
    if (!reader.next(line))
      reader.fail_end("the header declares " + std::to_string(polygons) + " faces, the file holds " + std::to_string(f));
    const char* p = line.c_str();
    char* stop = nullptr;
    const long long k = std::strtoll(p, &stop, 10);
    if (stop == p || k < 0 || k > 1 << 20) reader.fail("face " + std::to_string(f) + ": expected a vertex count first");
    corners.clear();
    for (long long j = 0; j < k; ++j) {
      p = stop;
      const long long index = std::strtoll(p, &stop, 10);
      if (stop == p) reader.fail("face " + std::to_string(f) + " lists fewer than its " + std::to_string(k) + " vertices");
      corners.push_back(index);
    }
    add_polygon(reader, corners, vertices, faces);
  }
  if (faces.empty() && !allow_no_faces) throw std::runtime_error("OFF file " + path.string() + " has no faces; expected a mesh");
  TriangleMesh out;
  out.vertices = to_points(positions);
  out.faces = to_faces(faces);
  if (has_normals) out.normals = to_points(normals);
  return out;
}

TriangleMesh read_obj(const fs::path& path, bool allow_no_faces) {
  LineReader reader(path, "OBJ");
  std::vector<std::array<double, 3>> positions, normal_table;
  std::vector<std::array<double, 3>> vertex_normals;  // summed per vertex from face corners
  std::vector<char> has_normal;
  std::vector<std::array<std::int32_t, 3>> faces;
  std::vector<long long> corners;
  std::string line;
  double v[7];
  bool corner_normals = false;
  while (reader.next(line)) {
    const std::size_t start = line.find_first_not_of(" \t");
    const std::size_t end = line.find_first_of(" \t\r", start);
    const std::string key = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const std::string rest = end == std::string::npos ? "" : line.substr(end);
    if (key == "v") {
      const int n = parse_numbers(rest, v, 7);
      if (n != 3 && n != 4 && n != 6 && n != 7) reader.fail("'v' with " + std::to_string(n) + " numbers; expected x y z [w] [r g b]");
      check_finite(reader, v, 3, "a vertex");
      positions.push_back({v[0], v[1], v[2]});
    } else if (key == "vn") {
      if (parse_numbers(rest, v, 3) != 3) reader.fail("'vn' expects 3 numbers");
      check_finite(reader, v, 3, "a normal");
      normal_table.push_back({v[0], v[1], v[2]});
    } else if (key == "f") {
      corners.clear();
      const char* p = rest.c_str();
      while (true) {
        while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
        if (*p == '\0') break;
        char* stop = nullptr;
        long long index = std::strtoll(p, &stop, 10);
        if (stop == p) reader.fail("face corner '" + std::string(p) + "'; expected v, v/t, v//n or v/t/n");
        if (index == 0) reader.fail("face index 0; OBJ indices start at 1 (or count back from -1)");
        index = index > 0 ? index - 1 : static_cast<long long>(positions.size()) + index;
        long long normal = -1;
        p = stop;
        if (*p == '/') {
          ++p;
          if (*p != '/') {
            std::strtoll(p, &stop, 10);  // texture index, unused
            p = stop;
          }
          if (*p == '/') {
            ++p;
            long long n = std::strtoll(p, &stop, 10);
            if (stop == p) reader.fail("face corner without its normal index after '//' or '/t/'");
            n = n > 0 ? n - 1 : static_cast<long long>(normal_table.size()) + n;
            if (n < 0 || n >= static_cast<long long>(normal_table.size()))
              reader.fail("normal index " + std::to_string(n + 1) + " is out of range; " + std::to_string(normal_table.size()) +
                          " normals so far");
            normal = n;
            p = stop;
          }
        }
        if (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r') reader.fail("malformed face corner near '" + std::string(p) + "'");
        if (index >= 0 && index < static_cast<long long>(positions.size()) && normal >= 0) {
          if (vertex_normals.size() < positions.size()) {
            vertex_normals.resize(positions.size(), {0, 0, 0});
            has_normal.resize(positions.size(), 0);
          }
          for (int k = 0; k < 3; ++k) vertex_normals[std::size_t(index)][std::size_t(k)] += normal_table[std::size_t(normal)][std::size_t(k)];
          has_normal[std::size_t(index)] = 1;
          corner_normals = true;
        }
        corners.push_back(index);
      }
      add_polygon(reader, corners, static_cast<long long>(positions.size()), faces);
    }
    // vt, o, g, s, usemtl, mtllib, l, p ...: not geometry vc3d reads.
  }
  if (positions.empty()) throw std::runtime_error("OBJ file " + path.string() + " holds no vertices");
  if (faces.empty() && !allow_no_faces) throw std::runtime_error("OBJ file " + path.string() + " has no faces; expected a mesh");
  TriangleMesh out;
  out.vertices = to_points(positions);
  out.faces = to_faces(faces);
  if (corner_normals) {
    vertex_normals.resize(positions.size(), {0, 0, 0});
    has_normal.resize(positions.size(), 0);
    for (std::size_t i = 0; i < positions.size(); ++i)
      if (!has_normal[i])
        throw std::invalid_argument("OBJ file " + path.string() + ": vertex " + std::to_string(i) +
                                    " has no normal while others have; expected a normal for every vertex or none");
    out.normals = to_points(vertex_normals);
    for (Eigen::Index i = 0; i < out.normals.rows(); ++i) {  // corners' normals summed: unit again
      const double len = out.normals.row(i).norm();
      if (len > 0) out.normals.row(i) /= len;
    }
  } else if (!normal_table.empty() && normal_table.size() == positions.size()) {
    out.normals = to_points(normal_table);  // a point-cloud OBJ: v and vn paired by index
  }
  return out;
}

void write_xyz_points(const fs::path& path, const PointCloud& cloud, bool pwn) {
  validate(cloud, "write_points: cloud");
  if (pwn && !cloud.has_normals())
    throw std::invalid_argument("write_points: " + path.string() + " is PWN (points with normals); the cloud has no normals");
  std::string out;
  out.reserve(std::size_t(cloud.points.rows()) * (cloud.has_normals() ? 96 : 48));
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    double v[6] = {cloud.points(i, 0), cloud.points(i, 1), cloud.points(i, 2), 0, 0, 0};
    if (cloud.has_normals())
      for (int k = 0; k < 3; ++k) v[3 + k] = cloud.normals(i, k);
    append(out, "", v, cloud.has_normals() ? 6 : 3);
  }
  write_text_atomically(path, out);
}

void write_off(const fs::path& path, const TriangleMesh& mesh) {
  validate(mesh, "write_mesh: mesh");
  std::string out = mesh.has_normals() ? "NOFF\n" : "OFF\n";
  out += std::to_string(mesh.vertices.rows()) + " " + std::to_string(mesh.faces.rows()) + " 0\n";
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    double v[6] = {mesh.vertices(i, 0), mesh.vertices(i, 1), mesh.vertices(i, 2), 0, 0, 0};
    if (mesh.has_normals())
      for (int k = 0; k < 3; ++k) v[3 + k] = mesh.normals(i, k);
    append(out, "", v, mesh.has_normals() ? 6 : 3);
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    out += "3 " + std::to_string(mesh.faces(f, 0)) + " " + std::to_string(mesh.faces(f, 1)) + " " +
           std::to_string(mesh.faces(f, 2)) + "\n";
  write_text_atomically(path, out);
}

void write_obj(const fs::path& path, const TriangleMesh& mesh) {
  validate(mesh, "write_mesh: mesh");
  std::string out = "# written by vc3d\n";
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    const double v[3] = {mesh.vertices(i, 0), mesh.vertices(i, 1), mesh.vertices(i, 2)};
    append(out, "v ", v, 3);
  }
  for (Eigen::Index i = 0; i < mesh.normals.rows(); ++i) {
    const double v[3] = {mesh.normals(i, 0), mesh.normals(i, 1), mesh.normals(i, 2)};
    append(out, "vn ", v, 3);
  }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    out += "f";
    for (int k = 0; k < 3; ++k) {
      const std::string index = std::to_string(mesh.faces(f, k) + 1);
      out += " " + index + (mesh.has_normals() ? "//" + index : "");
    }
    out += "\n";
  }
  write_text_atomically(path, out);
}

}  // namespace vc3d::geometry::detail
