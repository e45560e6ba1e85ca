// PCD IO. Reading goes through PCL's PCD reader (ASCII, binary and binary_compressed), after our
// own check of the header against the file size, so that a header claiming more points than the
// file holds fails before PCL allocates for them. Writing is a binary PCD v0.7 written here (a
// header and float32 rows), atomically, which PCL, Open3D and CloudCompare read.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include "pcl_cloud.h"
#include "point_formats.h"
#include "vc3d/common/atomic_file.h"

namespace vc3d::geometry::detail {
namespace {

namespace fs = std::filesystem;

struct PcdHeader {
  std::vector<std::string> fields;
  std::uint64_t row_bytes = 0;
  std::uint64_t points = 0;
  std::string data;  // ascii, binary, binary_compressed
  std::uint64_t header_bytes = 0;
};

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error("PCD file " + path.string() + ": " + what);
}

std::uint64_t parse_count(const fs::path& path, const std::string& word, const std::string& line) {
  if (word.empty() || word.find_first_not_of("0123456789") != std::string::npos || word.size() > 18)
    fail(path, "malformed line '" + line + "'; expected non-negative integers");
  return std::stoull(word);
}

// PCL's header parser does not stop at the DATA line: it goes on reading lines, skipping empty
// lines and comments, and parses every line whose first word begins with a header keyword, until
// the first line that is none of these. A body whose first such line begins with, say, COLUMNS
// would replace the fields after the point count was fixed (PCL then reads out of bounds). This
// scans the body from `in`'s position as that parser would and refuses such a file; it reads at
// most a word of each line, and leaves `in` where it was.
void check_body_is_not_header(std::istream& in, const fs::path& path) {
  static const char* const kKeywords[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE",   "TYPE", "COUNT",
                                          "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  const auto start = in.tellg();
  const auto is_space = [](int c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r'; };
  for (int c = in.get(); c != std::char_traits<char>::eof(); c = in.get()) {
    if (c == '\n') continue;  // an empty line
    while (c != std::char_traits<char>::eof() && is_space(c)) c = in.get();
    std::string word;
    while (c != std::char_traits<char>::eof() && c != '\n' && !is_space(c) && word.size() < 9) {
      word += static_cast<char>(c);
      c = in.get();
    }
    if (word.empty()) break;  // a line of blanks: PCL's parser stops
    if (word[0] != '#') {
      for (const char* key : kKeywords)
        if (word.rfind(key, 0) == 0)
          fail(path, std::string("the data after the DATA line begin with a line starting '") + key +
                         "', which PCL's reader takes for a header line; expected the point data");
      break;  // the data: PCL's parser stops here
    }
    while (c != std::char_traits<char>::eof() && c != '\n') c = in.get();  // the rest of a comment
  }
  in.clear();
  in.seekg(start);
}

// Parses the header and checks that the body can hold what it declares.
PcdHeader inspect_header(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open PCD file " + path.string());
  PcdHeader h;
  std::vector<std::uint64_t> sizes, counts;
  std::vector<std::string> types, seen;
  bool have_types = false;
  std::uint64_t width = 0, height = 0;
  bool have_points = false;
  std::string line;
  for (int lines = 0; std::getline(in, line); ++lines) {
    if (lines > 64) fail(path, "no DATA line in the first 64 lines; not a PCD file?");
    if (line.empty()) continue;
    std::istringstream words(line);
    std::string key, word;
    words >> key;
    // PCL's parser skips empty lines but ends the header at a line of white space (a CRLF blank line).
    if (key.empty())
      fail(path, "header line " + std::to_string(lines + 1) +
                     " holds only white space, where PCL's reader ends the header; expected a header line or none");
    if (key[0] == '#') continue;
    std::vector<std::string> values;
    while (words >> word) values.push_back(word);
    // PCL applies every line in turn (a second FIELDS line resets the types and offsets): one each.
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      fail(path, "header line " + key.substr(0, 20) + " appears twice; expected each header line once");
    seen.push_back(key);
    const auto before = [&](const char* earlier) {
      if (std::find(seen.begin(), seen.end(), earlier) == seen.end())
        fail(path, key + " line before a " + earlier + " line; PCL reads FIELDS, SIZE, TYPE and COUNT in that order");
    };
    if (key == "SIZE") before("FIELDS");
    if (key == "TYPE") before("SIZE");
    if (key == "COUNT") before("TYPE");
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;  // the viewpoint is not used
    } else if (key == "TYPE") {
      types = values;
      have_types = true;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      h.fields = values;
    } else if (key == "SIZE") {
      for (const auto& v : values) sizes.push_back(parse_count(path, v, line));
    } else if (key == "COUNT") {
      for (const auto& v : values) counts.push_back(parse_count(path, v, line));
    } else if (key == "WIDTH" && values.size() == 1) {
      width = parse_count(path, values[0], line);
    } else if (key == "HEIGHT" && values.size() == 1) {
      height = parse_count(path, values[0], line);
    } else if (key == "POINTS" && values.size() == 1) {
      h.points = parse_count(path, values[0], line);
      have_points = true;
    } else if (key == "DATA" && values.size() == 1) {
      h.data = values[0];
      h.header_bytes = static_cast<std::uint64_t>(in.tellg());
      check_body_is_not_header(in, path);
      break;
    } else {
      fail(path, "unknown header line '" + line +
                     "'; expected VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS or DATA");
    }
  }
  if (h.data.empty()) fail(path, "no DATA line; not a PCD file?");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    fail(path, "DATA " + h.data + "; expected ascii, binary or binary_compressed");
  if (h.fields.empty() || sizes.size() != h.fields.size())
    fail(path, std::to_string(h.fields.size()) + " FIELDS and " + std::to_string(sizes.size()) +
                   " SIZE values; expected one size per field");
  if (counts.empty()) counts.assign(h.fields.size(), 1);
  if (counts.size() != h.fields.size()) fail(path, "COUNT has " + std::to_string(counts.size()) + " values; expected one per field");
  if (have_types && types.size() != h.fields.size())
    fail(path, "TYPE has " + std::to_string(types.size()) + " values; expected one per field");
  for (std::size_t f = 0; f < sizes.size(); ++f) {
    if (sizes[f] != 1 && sizes[f] != 2 && sizes[f] != 4 && sizes[f] != 8)
      fail(path, "SIZE of field '" + h.fields[f] + "' is " + std::to_string(sizes[f]) + "; expected 1, 2, 4 or 8");
    // PCL decodes a field by its TYPE, and as float32 when there is no TYPE line, whatever its SIZE.
    if (!have_types && sizes[f] != 4)
      fail(path, "no TYPE line, so PCL reads field '" + h.fields[f] + "' as a 4-byte float, but its SIZE is " +
                     std::to_string(sizes[f]) + "; expected a TYPE line or SIZE 4");
    if (have_types) {
      const std::string& t = types[f];
      if (t != "F" && t != "I" && t != "U")
        fail(path, "TYPE of field '" + h.fields[f] + "' is '" + t.substr(0, 20) + "'; expected F, I or U");
      if (t == "F" && sizes[f] != 4 && sizes[f] != 8)
        fail(path, "field '" + h.fields[f] + "' has TYPE F and SIZE " + std::to_string(sizes[f]) + "; expected 4 or 8");
    }
    if (counts[f] < 1 || counts[f] > 4096)
      fail(path, "COUNT of field '" + h.fields[f] + "' is " + std::to_string(counts[f]) + "; expected 1 to 4096");
    h.row_bytes += sizes[f] * counts[f];
  }
  if (width > 0 && height == 0) height = 1;
  const long double grid = static_cast<long double>(width) * static_cast<long double>(height);
  if (!have_points && grid < 1e18L) h.points = width * height;
  if (static_cast<long double>(h.points) != grid)
    fail(path, "POINTS " + std::to_string(h.points) + " disagrees with WIDTH x HEIGHT = " + std::to_string(width) +
                   " x " + std::to_string(height));
  const std::uint64_t file_bytes = fs::file_size(path);
  const std::uint64_t body = file_bytes - std::min(file_bytes, h.header_bytes);
  const long double needed = static_cast<long double>(h.points) * static_cast<long double>(h.row_bytes);
  if (h.data == "binary") {
    if (needed > static_cast<long double>(body))
      fail(path, "truncated: the header declares " + std::to_string(h.points) + " points of " +
                     std::to_string(h.row_bytes) + " bytes, the file holds " + std::to_string(body) + " bytes of data");
  } else if (h.data == "binary_compressed") {
    std::uint32_t sizes_field[2] = {0, 0};
    in.read(reinterpret_cast<char*>(sizes_field), sizeof sizes_field);
    if (in.gcount() != sizeof sizes_field) fail(path, "truncated: no compressed-size field after DATA");
    if (static_cast<std::uint64_t>(sizes_field[0]) + 8 > body)
      fail(path, "truncated: the compressed block claims " + std::to_string(sizes_field[0]) + " bytes, the file holds " +
                     std::to_string(body - std::min<std::uint64_t>(body, 8)));
    if (static_cast<long double>(sizes_field[1]) != needed)
      fail(path, "the compressed block unpacks to " + std::to_string(sizes_field[1]) + " bytes; the header declares " +
                     std::to_string(h.points) + " points of " + std::to_string(h.row_bytes) + " bytes");
  } else {
    // One point a non-empty line: count the lines (cheap, no allocation).
    std::uint64_t rows = 0;
    bool in_line = false;
    char buffer[1 << 16];
    while (in) {
      in.read(buffer, sizeof buffer);
      for (std::streamsize i = 0, got = in.gcount(); i < got; ++i) {
        const char c = buffer[i];
        if (c == '\n') {
          rows += in_line;
          in_line = false;
        } else if (c != ' ' && c != '\t' && c != '\r') {
          in_line = true;
        }
      }
    }
    rows += in_line;
    if (rows < h.points)
      fail(path, "truncated: the header declares " + std::to_string(h.points) + " points, the file holds " +
                     std::to_string(rows) + " lines");
  }
  if (h.points == 0) fail(path, "holds no points");
  return h;
}

}  // namespace

PointCloud read_pcd_points(const fs::path& path, const PlyReadOptions& options, std::vector<std::string>* notes) {
  const PcdHeader header = inspect_header(path);
  pcl::PCLPointCloud2 cloud;
  {
    const QuietPcl quiet;
    pcl::PCDReader reader;
    if (reader.read(path.string(), cloud) < 0) throw std::runtime_error("PCL could not read PCD file " + path.string());
  }
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (n != header.points)
    throw std::runtime_error("PCD file " + path.string() + ": read " + std::to_string(n) + " points, the header declares " +
                             std::to_string(header.points));
  const std::string label = "PCD file " + path.string();
  PointCloud out = cloud_from_pcl(cloud, label, options, /*skip_invalid=*/true);
  if (notes && out.points.rows() < static_cast<Eigen::Index>(n))
    notes->push_back(label + ": left out " + std::to_string(n - std::size_t(out.points.rows())) + " of " +
                     std::to_string(n) + " points whose x, y and z are NaN (PCL's invalid points)");
  settle_normals(out, label, options, notes);
  return out;
}

void write_pcd_points(const fs::path& path, const PointCloud& cloud) {
  validate(cloud, "write_points: cloud");
  const Eigen::Index n = cloud.points.rows();
  std::string fields = "x y z", size = "4 4 4", type = "F F F", count = "1 1 1";
  if (cloud.has_normals()) {
    fields += " normal_x normal_y normal_z";
    size += " 4 4 4";
    type += " F F F";
    count += " 1 1 1";
  }
  if (cloud.has_colours()) {
    // PCL's packed colour: 0x00RRGGBB in the bits of a float field named rgb.
    fields += " rgb";
    size += " 4";
    type += " F";
    count += " 1";
  }
  std::string out = "# .PCD v0.7 - Point Cloud Data file format, written by vc3d\nVERSION 0.7\nFIELDS " + fields +
                    "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(n) +
                    "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA binary\n";
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) put(out, static_cast<float>(cloud.points(i, k)));
    if (cloud.has_normals())
      for (int k = 0; k < 3; ++k) put(out, static_cast<float>(cloud.normals(i, k)));
    if (cloud.has_colours()) {
      std::uint32_t packed = 0;
      for (int k = 0; k < 3; ++k) {
        const double c = std::min(1.0, std::max(0.0, cloud.colours(i, k)));
        packed = (packed << 8) | static_cast<std::uint32_t>(std::lround(c * 255.0));
      }
      put(out, packed);
    }
  }
  write_text_atomically(path, out);
}

}  // namespace vc3d::geometry::detail
