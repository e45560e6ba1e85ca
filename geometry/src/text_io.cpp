// Text point and mesh formats: XYZ / PWN (CGAL's), OFF and OBJ. Written here rather than through
// CGAL's or PCL's readers: those return a bool (CGAL) or print to stderr (PCL) without naming the
// line that was wrong, and the formats are a few lines each. Counts in a header (OFF) are never
// trusted for allocation: lines are parsed one by one and the count is checked at the end.
#include <algorithm>
#include <array>
#include <cctype>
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
  // `continued`: a line ending in a backslash goes on on the next line (OBJ).
  LineReader(const fs::path& path, const char* format, bool continued = false)
      : path_(path), format_(format), in_(path, std::ios::binary), continued_(continued) {
    if (!in_) throw std::runtime_error("cannot open " + format_ + " file " + path.string());
  }
  // The next line that is neither empty nor a '#' comment (comments after data are cut off).
  bool next(std::string& line) {
    while (std::getline(in_, line)) {
      ++number_;
      while (continued_ && ends_with_backslash(line)) {
        line.erase(line.find_last_of('\\'));
        std::string more;
        if (!std::getline(in_, more)) break;
        ++number_;
        line += ' ' + more;
      }
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(format_ + " file " + path_.string() + ", line " + std::to_string(number_) + ": " + what);
  }
  // A failure of the file as a whole (not of one line).
  [[noreturn]] void fail_all(const std::string& what) const {
    throw std::invalid_argument(format_ + " file " + path_.string() + ": " + what);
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
  bool continued_ = false;

  static bool ends_with_backslash(const std::string& line) {
    const auto last = line.find_last_not_of(" \t\r");
    return last != std::string::npos && line[last] == '\\';
  }
};

// The numbers of a line (at most `limit`; one more is reported as "too many").
int parse_numbers(const std::string& line, double* values, int limit) {
  const char* p = line.c_str();
  int count = 0;
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == ',' || *p == ';') ++p;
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

// How the columns after x y z of a text point file are read: a triple as normals or as colours
// (0-255 integers or [0, 1] floats), one column as intensity, one ignored (alpha).
struct TextColumns {
  int normals = -1;    // first column of the normals, or -1
  int colours = -1;    // first column of the colours, or -1
  double colour_scale = 1.0 / 255.0;
  int intensity = -1;  // column of a scalar (read as quality), or -1
  std::string description;  // "x y z r g b", for the note
};

// What the values of the triple at column `c` of every row can be.
struct TripleKind {
  bool unit = true;     // every row a unit vector (or zero: a missing normal)
  bool bytes = true;    // every value an integer in [0, 255]
  bool unit_range = true;  // every value in [0, 1]
};

TripleKind classify(const std::vector<double>& values, int columns, int c) {
  TripleKind k;
  const std::size_t rows = values.size() / std::size_t(columns);
  for (std::size_t r = 0; r < rows; ++r) {
    const double* v = values.data() + r * std::size_t(columns) + c;
    const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    k.unit = k.unit && (std::abs(len - 1) <= 1e-2 || len == 0);
    for (int j = 0; j < 3; ++j) {
      k.bytes = k.bytes && v[j] >= 0 && v[j] <= 255 && v[j] == std::floor(v[j]);
      k.unit_range = k.unit_range && v[j] >= 0 && v[j] <= 1;
    }
  }
  return k;
}

// Decides the columns of an .xyz file from its values (docs/geometry.md): a triple of unit
// vectors is normals, one of 0-255 integers or [0, 1] values that are not unit vectors is
// colours, anything else is refused with how to choose.
TextColumns decide_xyz_columns(const LineReader& reader, const std::vector<double>& values, int columns) {
  TextColumns t;
  const auto colour_scale = [](const TripleKind& k) { return k.bytes ? 1.0 / 255.0 : 1.0; };
  const auto ambiguous = [&](int c) {
    reader.fail_all("columns " + std::to_string(c + 1) + "-" + std::to_string(c + 3) +
                    " are neither unit vectors (normals) nor colours (0-255 integers, or values in [0, 1]); "
                    "expected x y z [nx ny nz] [r g b]. Rename the file .pwn to read x y z nx ny nz as "
                    "points with normals");
  };
  if (columns == 3) return t;
  if (columns == 4) {
    t.intensity = 3;
    t.description = "x y z intensity";
    return t;
  }
  if (columns == 6) {
    const TripleKind k = classify(values, 6, 3);
    if (k.unit) {
      t.normals = 3;
      t.description = "x y z nx ny nz";
    } else if (k.bytes || k.unit_range) {
      t.colours = 3;
      t.colour_scale = colour_scale(k);
      t.description = k.bytes ? "x y z r g b (0-255)" : "x y z r g b (0-1)";
    } else {
      ambiguous(3);
    }
    return t;
  }
  if (columns == 7) {
    // x y z r g b a (Agisoft, CloudCompare) or x y z intensity r g b (Leica's order).
    const TripleKind first = classify(values, 7, 3), last = classify(values, 7, 4);
    bool alpha_bytes = true;
    for (std::size_t r = 0; r < values.size() / 7; ++r) {
      const double a = values[r * 7 + 6];
      alpha_bytes = alpha_bytes && a >= 0 && a <= 255 && a == std::floor(a);
    }
    if (first.bytes && alpha_bytes) {
      t.colours = 3;
      t.description = "x y z r g b a (0-255, alpha ignored)";
    } else if (last.bytes) {
      t.intensity = 3;
      t.colours = 4;
      t.description = "x y z intensity r g b (0-255)";
    } else {
      reader.fail_all("7 columns that are neither x y z r g b a nor x y z intensity r g b with 0-255 colours");
    }
    return t;
  }
  if (columns == 9) {
    // x y z with normals and colours in either order (CloudCompare writes both).
    const TripleKind a = classify(values, 9, 3), b = classify(values, 9, 6);
    if (a.unit && !b.unit && (b.bytes || b.unit_range)) {
      t.normals = 3;
      t.colours = 6;
      t.colour_scale = colour_scale(b);
      t.description = "x y z nx ny nz r g b";
    } else if (b.unit && !a.unit && (a.bytes || a.unit_range)) {
      t.colours = 3;
      t.normals = 6;
      t.colour_scale = colour_scale(a);
      t.description = "x y z r g b nx ny nz";
    } else {
      reader.fail_all("9 columns without one triple of unit vectors (normals) and one of colours "
                      "(0-255 integers or values in [0, 1]); expected x y z nx ny nz r g b or x y z r g b nx ny nz");
    }
    return t;
  }
  reader.fail_all(std::to_string(columns) + " columns; expected 3 (x y z), 4 (x y z intensity), 6 (x y z nx ny nz "
                  "or x y z r g b), 7 (x y z r g b a or x y z intensity r g b) or 9 (normals and colours)");
}

// Builds the cloud of a text point file from its rows of `columns` values.
PointCloud text_cloud(const std::vector<double>& values, int columns, const TextColumns& t) {
  const auto n = static_cast<Eigen::Index>(values.size() / std::size_t(columns));
  PointCloud out;
  out.points.resize(n, 3);
  if (t.normals >= 0) out.normals.resize(n, 3);
  if (t.colours >= 0) out.colours.resize(n, 3);
  if (t.intensity >= 0) out.quality.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double* v = values.data() + std::size_t(i) * std::size_t(columns);
    for (int k = 0; k < 3; ++k) {
      out.points(i, k) = v[k];
      if (t.normals >= 0) out.normals(i, k) = v[t.normals + k];
      if (t.colours >= 0) out.colours(i, k) = std::min(1.0, v[t.colours + k] * t.colour_scale);
    }
    if (t.intensity >= 0) out.quality(i) = v[t.intensity];
  }
  return out;
}

}  // namespace

PointCloud read_xyz_points(const fs::path& path, const PlyReadOptions& options, bool pwn,
                           std::vector<std::string>* notes) {
  LineReader reader(path, pwn ? "PWN" : "XYZ");
  std::vector<double> values;
  std::string line;
  int columns = 0;  // fixed by the first point line
  bool first = true;
  long long declared = -1;
  double v[10];
  while (reader.next(line)) {
    const int n = parse_numbers(line, v, 9);
    if (first && n == 1 && v[0] >= 0 && v[0] == std::floor(v[0])) {
      // CGAL's optional leading point count; above 2^53 a double holds no exact count (and no
      // file that many points), and converting it could overflow.
      if (!(v[0] <= 9007199254740992.0))
        reader.fail("the first line declares " + line + " points; expected a point count below 2^53");
      declared = static_cast<long long>(v[0]);
      first = false;
      continue;
    }
    if (first && n < 0 && line.find_first_not_of(" \t") == line.find("//")) {
      // CloudCompare's optional header line of column names ("//X,Y,Z,R,G,B").
      first = false;
      continue;
    }
    first = false;
    if (pwn && n != 6) reader.fail("expected 6 numbers (x y z nx ny nz), found '" + line.substr(0, 80) + "'");
    if (n < 3 || n > 9)
      reader.fail("expected 3 to 9 numbers (x y z, then normals and/or colours), found '" + line.substr(0, 80) + "'");
    if (columns == 0) columns = n;
    if (n != columns) reader.fail(std::to_string(n) + " numbers after lines of " + std::to_string(columns) + "; expected the same on every line");
    check_finite(reader, v, 3, "a point");
    values.insert(values.end(), v, v + n);
  }
  const std::size_t points = columns ? values.size() / std::size_t(columns) : 0;
  if (declared >= 0 && declared != static_cast<long long>(points))
    reader.fail_end("the first line declares " + std::to_string(declared) + " points, the file holds " + std::to_string(points));
  if (points == 0) throw std::runtime_error(reader.format() + " file " + path.string() + " holds no points");
  TextColumns t;
  if (pwn) {
    t.normals = 3;
  } else {
    t = decide_xyz_columns(reader, values, columns);
    if (columns > 3 && notes)
      notes->push_back("XYZ file " + path.string() + ": " + std::to_string(columns) + " columns read as " + t.description +
                       ", decided from the values");
  }
  PointCloud out = text_cloud(values, columns, t);
  if (options.require_normals && !out.has_normals())
    throw std::invalid_argument(reader.format() + " file " + path.string() + " has no normals (columns " +
                                (t.description.empty() ? "x y z" : t.description) + "); this input needs oriented points");
  settle_normals(out, reader.format() + " file " + path.string(), options, notes);
  return out;
}

PointCloud read_pts_points(const fs::path& path, const PlyReadOptions& options, std::vector<std::string>* notes) {
  // Leica's PTS: one or more blocks (scans), each a line with its point count, then that many
  // lines of x y z, x y z intensity, x y z r g b or x y z intensity r g b (colours 0-255).
  LineReader reader(path, "PTS");
  std::vector<double> values;
  std::string line;
  int columns = 0;
  long long block_left = -1;  // points still due in the current block (-1: no count line seen)
  double v[8];
  while (reader.next(line)) {
    const int n = parse_numbers(line, v, 7);
    if (n == 1) {
      if (block_left > 0)
        reader.fail("a count line " + line.substr(0, 40) + " while the block before it still lacks " +
                    std::to_string(block_left) + " points");
      if (!(v[0] >= 0 && v[0] == std::floor(v[0]) && v[0] <= 9007199254740992.0))
        reader.fail("count line '" + line.substr(0, 40) + "'; expected a non-negative point count");
      block_left = static_cast<long long>(v[0]);
      continue;
    }
    if (n != 3 && n != 4 && n != 6 && n != 7)
      reader.fail("expected x y z [intensity] [r g b] (3, 4, 6 or 7 numbers), found '" + line.substr(0, 80) + "'");
    if (columns == 0) columns = n;
    if (n != columns) reader.fail(std::to_string(n) + " numbers after lines of " + std::to_string(columns) + "; expected the same on every line");
    if (block_left == 0) reader.fail("more points than the block's count line declares");
    if (block_left > 0) --block_left;
    check_finite(reader, v, n, "a point");
    values.insert(values.end(), v, v + n);
  }
  if (block_left > 0) reader.fail_end("the last block lacks " + std::to_string(block_left) + " of the points its count line declares");
  if (values.empty()) throw std::runtime_error("PTS file " + path.string() + " holds no points");
  TextColumns t;
  if (columns == 4 || columns == 7) t.intensity = 3;
  if (columns >= 6) t.colours = columns == 7 ? 4 : 3;
  for (std::size_t r = 0; t.colours >= 0 && r < values.size() / std::size_t(columns); ++r)
    for (int k = 0; k < 3; ++k) {
      const double c = values[r * std::size_t(columns) + std::size_t(t.colours + k)];
      if (!(c >= 0 && c <= 255))
        throw std::invalid_argument("PTS file " + path.string() + ", point " + std::to_string(r) + ": colour value " +
                                    describe(c) + "; expected 0 to 255");
    }
  if (options.require_normals)
    throw std::invalid_argument("PTS file " + path.string() + " has no normals (the format holds none); this input "
                                "needs oriented points");
  (void)notes;
  return text_cloud(values, columns, t);
}

void write_pts_points(const fs::path& path, const PointCloud& cloud) {
  validate(cloud, "write_points: cloud");
  std::string out = std::to_string(cloud.points.rows()) + "\n";
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    double v[7] = {cloud.points(i, 0), cloud.points(i, 1), cloud.points(i, 2), 0, 0, 0, 0};
    int n = 3;
    if (cloud.has_quality()) v[n++] = cloud.quality(i);
    if (cloud.has_colours())
      for (int k = 0; k < 3; ++k) v[n++] = std::lround(std::min(1.0, std::max(0.0, cloud.colours(i, k))) * 255.0);
    append(out, "", v, n);
  }
  write_text_atomically(path, out);
}

TriangleMesh read_off(const fs::path& path, bool allow_no_faces) {
  LineReader reader(path, "OFF");
  std::string line;
  if (!reader.next(line)) reader.fail_end("the file is empty; expected an OFF header");
  // [C][N]OFF, the counts after it on the same line (glued to it too: ModelNet's "OFF8 6 12")
  // or on the next; Geomview's keyword is optional, so a first line of numbers is the counts.
  const std::size_t start = line.find_first_not_of(" \t");
  std::size_t end = line.find_first_of(" \t\r", start);
  std::string keyword = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
  std::string counts;
  if (keyword.find("OFF") == std::string::npos && keyword.find_first_not_of("0123456789+") == std::string::npos) {
    counts = line;  // no keyword: a plain OFF
    keyword = "OFF";
  } else {
    const std::size_t off = keyword.find("OFF");
    if (off != std::string::npos && off + 3 < keyword.size()) {  // counts glued to the keyword
      counts = keyword.substr(off + 3) + (end == std::string::npos ? "" : line.substr(end));
      keyword.erase(off + 3);
    } else if (end != std::string::npos) {
      counts = line.substr(end);
    }
  }
  if (keyword != "OFF" && keyword != "NOFF" && keyword != "COFF" && keyword != "CNOFF" && keyword != "NCOFF")
    reader.fail("header '" + keyword.substr(0, 40) + "'; expected OFF, NOFF, COFF or CNOFF, or the counts "
                "'vertices faces [edges]' (4OFF, nOFF and STOFF are not read)");
  const bool has_normals = keyword.find('N') != std::string::npos;
  const bool has_colours = keyword.find('C') != std::string::npos;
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
  LineReader reader(path, "OBJ", /*continued=*/true);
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
