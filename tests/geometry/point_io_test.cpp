// point_io: every format round-trips the course's bunny against the PLY reader; files as PCL,
// CGAL, MeshLab and Blender write them; corrupt files fail with one message naming the problem.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "compare_eigen.h"
#include "test_util.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/vertex_normals.h"

namespace fs = std::filesystem;
using namespace vc3d::geometry;
using vc3d::testing::all_close;
using test::contains;
using test::message_of;
using test::put;
using test::write_file;

namespace {

// Every writer stores float32 (9 significant digits in text): positions of the bunny (about
// 0.1 m) come back within float rounding, unit normals within 1e-7 relative.
constexpr double kFloatTol = 1e-7;

PointCloud bunny() { return read_ply_points(fs::path(VC3D_DATA_DIR) / "bunny/bunny_3dvc_hw2_normals.ply"); }



// A PCD as PCL's pcl::PointNormal writes it: x y z, padding, normal_x normal_y normal_z, curvature.
std::string pcl_point_normal_pcd(const PointCloud& c, bool binary) {
  const auto n = std::to_string(c.points.rows());
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
                    "FIELDS x y z normal_x normal_y normal_z curvature\nSIZE 4 4 4 4 4 4 4\n"
                    "TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH " + n + "\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA " + (binary ? "binary\n" : "ascii\n");
  for (Eigen::Index i = 0; i < c.points.rows(); ++i) {
    std::ostringstream line;
    line.precision(9);
    for (int k = 0; k < 3; ++k) {
      if (binary) put(out, float(c.points(i, k)));
      line << c.points(i, k) << " ";
    }
    for (int k = 0; k < 3; ++k) {
      if (binary) put(out, float(c.normals(i, k)));
      line << c.normals(i, k) << " ";
    }
    if (binary) put(out, 0.0f);
    line << "0\n";
    if (!binary) out += line.str();
  }
  return out;
}


// The bunny's first three points with their normals: a small cloud for hand-edited files.
PointCloud three_points() {
  PointCloud c = bunny();
  c.points.conservativeResize(3, 3);
  c.normals.conservativeResize(3, 3);
  return c;
}

// read_points' message for a file of tests/fuzz/regressions/.
std::string regression_message(const std::string& name) {
  return message_of([&] { read_points(fs::path(VC3D_SOURCE_DIR) / "tests/fuzz/regressions" / name); });
}


// A regular octahedron with outward (counter-clockwise) faces: every vertex normal is the
// vertex's own direction by symmetry.
TriangleMesh octahedron() {
  TriangleMesh m;
  m.vertices.resize(6, 3);
  m.vertices << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  m.faces.resize(8, 3);
  m.faces << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  return m;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(point_io)

BOOST_AUTO_TEST_CASE(every_format_round_trips_the_bunny) {
  const auto dir = test::temp_dir("point_io");
  const PointCloud cloud = bunny();
  for (const char* ext : {"ply", "pcd", "xyz", "pwn", "off", "obj"}) {
    BOOST_TEST_CONTEXT(ext) {
      const fs::path path = dir / (std::string("bunny.") + ext);
      write_points(path, cloud);
      const PointCloud back = read_points(path);
      BOOST_TEST(back.points.rows() == cloud.points.rows());
      BOOST_TEST(all_close(back.points, cloud.points, kFloatTol));
      BOOST_TEST(all_close(back.normals, cloud.normals, kFloatTol));
      PointStream stream(path);
      BOOST_TEST(stream.size() == cloud.points.rows());
      BOOST_TEST(stream.has_normals());
      const PointCloud a = stream.read(1000), b = stream.read(cloud.points.rows());
      BOOST_TEST(a.points.rows() + b.points.rows() == back.points.rows());
      BOOST_TEST(all_close(b.points, back.points.bottomRows(b.points.rows()), 0.0));
    }
  }
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(pcd_as_pcl_writes_it_ascii_and_binary) {
  const auto dir = test::temp_dir("pcd");
  PointCloud cloud = bunny();
  for (bool binary : {true, false}) {
    const fs::path path = dir / (binary ? "b.pcd" : "a.pcd");
    write_file(path, pcl_point_normal_pcd(cloud, binary));
    const PointCloud back = read_points(path);
    BOOST_TEST(all_close(back.points, cloud.points, kFloatTol));
    BOOST_TEST(all_close(back.normals, cloud.normals, kFloatTol));
  }
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(pcd_invalid_points_of_an_organised_scan_are_left_out) {
  const auto dir = test::temp_dir("pcd_nan");
  PointCloud c;
  c.points.resize(4, 3);
  c.points << 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1;
  c.normals = Points::Zero(4, 3);
  c.normals.col(2).setConstant(1.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // A 2 x 2 organised cloud whose point 2 is invalid (x, y, z all NaN), as PCL's grabbers write.
  std::string pcd = pcl_point_normal_pcd(c, true);
  pcd.replace(pcd.find("WIDTH 4\nHEIGHT 1"), 16, "WIDTH 2\nHEIGHT 2");
  const std::size_t row = 7 * 4, body = pcd.size() - 4 * row;
  for (int k = 0; k < 3; ++k) std::memcpy(&pcd[body + 2 * row + std::size_t(k) * 4], &nan, 4);
  write_file(dir / "organised.pcd", pcd);
  const PointCloud back = read_points(dir / "organised.pcd");
  BOOST_TEST(back.points.rows() == 3);
  BOOST_TEST(back.points(2, 0) == 1.0);  // file point 3 follows point 1
  // A NaN in one coordinate only is not PCL's invalid point: an error naming the point.
  const float one = 1.0f;
  for (int k = 0; k < 2; ++k) std::memcpy(&pcd[body + 2 * row + std::size_t(k) * 4], &one, 4);
  write_file(dir / "half.pcd", pcd);
  const std::string m = message_of([&] { read_points(dir / "half.pcd"); });
  BOOST_TEST(contains(m, "vertex 2"), m);
  BOOST_TEST(contains(m, "not finite"), m);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(corrupt_pcd_fails_before_allocating) {
  const auto dir = test::temp_dir("pcd_bad");
  PointCloud c = bunny();
  c.points.conservativeResize(100, 3);
  c.normals.conservativeResize(100, 3);
  const std::string good = pcl_point_normal_pcd(c, true);
  write_file(dir / "truncated.pcd", good.substr(0, good.size() - 100));
  BOOST_TEST(contains(message_of([&] { read_points(dir / "truncated.pcd"); }), "truncated"));
  std::string huge = good;
  huge.replace(huge.find("WIDTH 100"), 9, "WIDTH 100000000000000");
  huge.replace(huge.find("POINTS 100"), 10, "POINTS 100000000000000");
  write_file(dir / "huge.pcd", huge);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "huge.pcd"); }), "truncated"));
  std::string mismatch = good;
  mismatch.replace(mismatch.find("POINTS 100"), 10, "POINTS 99 ");
  write_file(dir / "mismatch.pcd", mismatch);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "mismatch.pcd"); }), "WIDTH x HEIGHT"));
  write_file(dir / "garbage.pcd", "hello\nworld\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "garbage.pcd"); }), "unknown header line"));
  std::string ascii = pcl_point_normal_pcd(c, false);
  write_file(dir / "short.pcd", ascii.substr(0, ascii.size() / 2));
  BOOST_TEST(contains(message_of([&] { read_points(dir / "short.pcd"); }), "truncated"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(xyz_as_cgal_writes_it) {
  const auto dir = test::temp_dir("xyz");
  // Positions only, a comment, CGAL's optional leading count, and blank lines.
  write_file(dir / "a.xyz", "# scan\n3\n0 0 0\n\n1 2 3\n4 5 6 # last\n");
  const PointCloud a = read_points(dir / "a.xyz");
  BOOST_TEST(a.points.rows() == 3);
  BOOST_TEST(!a.has_normals());
  BOOST_TEST(a.points(2, 1) == 5.0);
  write_file(dir / "count.xyz", "4\n0 0 0\n1 2 3\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "count.xyz"); }), "declares 4 points"));
  write_file(dir / "four.xyz", "0 0 0\n1 2 3 4\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "four.xyz"); }), "line 2"));
  write_file(dir / "mixed.xyz", "0 0 0 0 0 1\n1 2 3\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "mixed.xyz"); }), "the same on every line"));
  write_file(dir / "nan.xyz", "0 0 0\n1 nan 3\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "nan.xyz"); }), "not finite"));
  write_file(dir / "text.xyz", "0 0 zero\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "text.xyz"); }), "line 1"));
  write_file(dir / "a.pwn", "0 0 0\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "a.pwn"); }), "expected 6 numbers"));
  // All-zero normals are no normals (point_io.h's rule), said in a note; refused when needed.
  write_file(dir / "zero.pwn", "0 0 0 0 0 0\n1 1 1 0 0 0\n");
  std::vector<std::string> notes;
  BOOST_TEST(!read_points(dir / "zero.pwn", {}, &notes).has_normals());
  BOOST_TEST(notes.size() == 1u);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "zero.pwn", {true, true}); }), "holds no normals"));
  PlyReadOptions oriented;
  oriented.require_normals = true;
  BOOST_TEST(contains(message_of([&] { read_points(dir / "a.xyz", oriented); }), "no normals"));
  fs::remove_all(dir);
}

// Found by fuzz_points: a leading "count" line of 55 digits converted to long long overflowed
// (UBSan: outside the range of representable values); it is refused with the line number.
BOOST_AUTO_TEST_CASE(fuzz_regression_huge_leading_point_count) {
  const fs::path file = fs::path(VC3D_SOURCE_DIR) / "tests/fuzz/regressions/xyz_huge_point_count.xyz";
  try {
    vc3d::geometry::read_points(file);
    BOOST_FAIL("expected std::invalid_argument");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("expected a point count below 2^53") != std::string::npos,
               e.what());
  }
}

// PCL's header parser goes on past DATA through empty lines, comments and keyword lines: a binary
// body whose first line began with COLUMNS replaced the fields and PCL read out of bounds.
BOOST_AUTO_TEST_CASE(fuzz_regression_header_keyword_after_data) {
  const std::string m = regression_message("pcd_header_keyword_after_data.pcd");
  BOOST_TEST(contains(m, "begin with a line starting 'COLUMNS'"), m);

  // Data bytes that look like an empty line, a comment or a keyword: PCL parses the first two
  // and reads the points; a keyword after them is refused.
  const auto dir = test::temp_dir("pcd_after_data");
  PointCloud c = three_points();
  const float newline_first = [] {  // a float whose first (little-endian) byte is '\n'
    const std::uint32_t bits = 0x3f80000a;
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }();
  c.points(0, 0) = newline_first;
  const std::string good = pcl_point_normal_pcd(c, true);
  const std::size_t body = good.find("DATA binary\n") + 12;
  write_file(dir / "newline.pcd", good);
  const PointCloud back = read_points(dir / "newline.pcd");
  BOOST_TEST(back.points.rows() == 3);
  BOOST_TEST(all_close(back.points, c.points, kFloatTol));
  std::string comment = good;
  comment[body + 1] = '#';  // "\n#...": an empty line, then a comment to the next '\n' byte
  write_file(dir / "comment.pcd", comment);
  BOOST_TEST(read_points(dir / "comment.pcd").points.rows() == 3);
  std::string keyword = good;
  keyword.replace(body + 1, 7, "\nPOINTS");
  write_file(dir / "keyword.pcd", keyword);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "keyword.pcd"); }), "starting 'POINTS'"));
  fs::remove_all(dir);
}

// PCL takes a field's offset from SIZE and its decoding from TYPE (float32 with no TYPE line) and
// checks neither against the other: SIZE 1 for a field read as a float read past the last point.
BOOST_AUTO_TEST_CASE(fuzz_regression_sizes_that_disagree_with_types) {
  const std::string m = regression_message("pcd_size_without_type.pcd");
  BOOST_TEST(contains(m, "no TYPE line, so PCL reads field 'x' as a 4-byte float, but its SIZE is 8"), m);

  const auto dir = test::temp_dir("pcd_types");
  const PointCloud c = three_points();
  const std::string good = pcl_point_normal_pcd(c, true);
  const auto edit = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  // No TYPE (and so no COUNT) line and every SIZE 4: PCL's float32 default, read as such.
  write_file(dir / "untyped.pcd", edit("TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\n", ""));
  BOOST_TEST(all_close(read_points(dir / "untyped.pcd").points, c.points, kFloatTol));
  const std::pair<std::string, std::string> bad[] = {
      {"TYPE F F F F F F F", "TYPE F F F F F F"},                 // a value short
      {"TYPE F F F F F F F", "TYPE F F F F F F X"},               // not F, I or U
      {"SIZE 4 4 4 4 4 4 4\nTYPE F F F F F F F", "SIZE 4 4 4 4 4 4 2\nTYPE F F F F F F F"},  // a 2-byte float
      {"WIDTH 3", "FIELDS x y z\nWIDTH 3"},                     // a second FIELDS line
      {"TYPE F F F F F F F\n", ""},                               // COUNT without TYPE
  };
  const char* const expected[] = {"TYPE has 6 values; expected one per field", "TYPE of field 'curvature' is 'X'",
                                  "field 'curvature' has TYPE F and SIZE 2", "header line FIELDS appears twice",
                                  "COUNT line before a TYPE line"};
  for (std::size_t k = 0; k < std::size(bad); ++k) {
    write_file(dir / "bad.pcd", edit(bad[k].first, bad[k].second));
    const std::string why = message_of([&] { read_points(dir / "bad.pcd"); });
    BOOST_TEST(contains(why, expected[k]), why);
  }
  fs::remove_all(dir);
}

// PCL's header parser skips empty lines but stops at a line of white space ("\r" of a CRLF blank
// line): the header before it was never read and PCL dereferenced a null pointer (SEGV).
BOOST_AUTO_TEST_CASE(fuzz_regression_white_space_line_in_the_header) {
  const std::string m = regression_message("pcd_white_space_line_in_header.pcd");
  BOOST_TEST(contains(m, "header line 1 holds only white space, where PCL's reader ends the header"), m);

  const auto dir = test::temp_dir("pcd_crlf");
  const PointCloud c = three_points();
  const std::string good = pcl_point_normal_pcd(c, false);
  // CRLF line ends throughout (header and ASCII data) read as LF ones; an empty line is skipped.
  std::string crlf;
  for (const char ch : good) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  write_file(dir / "crlf.pcd", crlf);
  BOOST_TEST(all_close(read_points(dir / "crlf.pcd").points, c.points, kFloatTol));
  std::string empty_line = good;
  empty_line.insert(empty_line.find("FIELDS"), "\n");
  write_file(dir / "empty_line.pcd", empty_line);
  BOOST_TEST(all_close(read_points(dir / "empty_line.pcd").points, c.points, kFloatTol));
  std::string blank = crlf;
  blank.insert(blank.find("FIELDS"), "\r\n");
  write_file(dir / "blank.pcd", blank);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "blank.pcd"); }), "header line 3 holds only white space"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(meshes_round_trip_in_ply_off_and_obj_with_normals) {
  const auto dir = test::temp_dir("mesh_io");
  TriangleMesh mesh = octahedron();
  mesh.normals = vertex_normals(mesh);
  for (const char* ext : {"ply", "off", "obj"}) {
    BOOST_TEST_CONTEXT(ext) {
      const fs::path path = dir / (std::string("m.") + ext);
      write_mesh(path, mesh);
      const TriangleMesh back = read_mesh(path);
      BOOST_TEST(all_close(back.vertices, mesh.vertices, kFloatTol));
      BOOST_TEST(all_close(back.normals, mesh.normals, kFloatTol));
      BOOST_TEST((back.faces == mesh.faces));
    }
  }
  BOOST_TEST(contains(message_of([&] { write_mesh(dir / "m.xyz", mesh); }), "expected .ply, .off or .obj"));
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "m.pcd"); }), "holds points"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(obj_polygons_negative_indices_and_corner_normals) {
  const auto dir = test::temp_dir("obj");
  // A unit square as one quad with v//n corners, a triangle with v/t/n and negative indices.
  write_file(dir / "q.obj",
             "o square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nvt 0 0\nvn 0 0 2\nvn 0 0 1\n"
             "f 1//1 2//1 3//1 4//1\nf -5/1/-1 -4/1/-1 -1/1/2\n");
  const TriangleMesh m = read_mesh(dir / "q.obj");
  BOOST_TEST(m.faces.rows() == 3);  // the quad fans into two triangles
  BOOST_TEST((m.faces.row(1) == Eigen::RowVector3i(0, 2, 3)));
  BOOST_TEST((m.faces.row(2) == Eigen::RowVector3i(0, 1, 4)));
  BOOST_TEST(m.has_normals());
  const PointCloud points = read_points(dir / "q.obj");  // summed corner normals, normalised
  BOOST_TEST(all_close(points.normals.row(0), Eigen::RowVector3d(0, 0, 1), 1e-15));
  write_file(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "zero.obj"); }), "start at 1"));
  write_file(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "range.obj"); }), "out of range"));
  write_file(dir / "partial.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "partial.obj"); }), "vertex 3 has no normal"));
  write_file(dir / "points.obj", "v 0 0 0\nv 1 0 0\nvn 0 0 1\nvn 0 1 0\n");
  const PointCloud paired = read_points(dir / "points.obj");
  BOOST_TEST(all_close(paired.normals.row(1), Eigen::RowVector3d(0, 1, 0), 0.0));
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "points.obj"); }), "no faces"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(corrupt_off_fails_without_trusting_its_counts) {
  const auto dir = test::temp_dir("off");
  write_file(dir / "huge.off", "OFF\n2000000000 1 0\n0 0 0\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "huge.off"); }), "truncated"));
  write_file(dir / "inline.off", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  BOOST_TEST(read_mesh(dir / "inline.off").faces.rows() == 1);
  write_file(dir / "range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "range.off"); }), "out of range"));
  write_file(dir / "nan.off", "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "nan.off"); }), "line 4"));
  write_file(dir / "four.off", "4OFF\n1 0 0\n0 0 0 1\n");
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "four.off"); }), "expected OFF, NOFF"));
  write_file(dir / "colour.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 \n");
  BOOST_TEST(read_points(dir / "colour.off").points.rows() == 3);
  BOOST_TEST(contains(message_of([&] { read_points(dir / "bunny.las"); }), "expected .ply, .pcd"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(quality_is_a_ply_vertex_property_read_back_whole_and_streamed) {
  const auto dir = test::temp_dir("quality");
  PointCloud cloud = bunny();
  cloud.quality = cloud.points.col(1);
  for (bool binary : {true, false}) {
    const fs::path path = dir / (binary ? "b.ply" : "a.ply");
    write_ply_points(path, cloud, {binary, true});
    BOOST_TEST(all_close(read_ply_points(path).quality, cloud.quality, kFloatTol));
    PlyPointStream stream(path);
    const PointCloud a = stream.read(5000), b = stream.read(cloud.points.rows());
    BOOST_TEST(all_close(b.quality, cloud.quality.tail(b.quality.size()), kFloatTol));
    BOOST_TEST(a.quality.size() == 5000);
  }
  cloud.quality.resize(3);
  BOOST_TEST(contains(message_of([&] { write_ply_points(dir / "bad.ply", cloud); }), "quality has 3 values"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(vertex_normals_of_an_octahedron_point_along_its_vertices) {
  TriangleMesh mesh = octahedron();
  BOOST_TEST(all_close(vertex_normals(mesh), mesh.vertices, 1e-15));
  // A vertex whose only face has zero area gets a zero normal, the others are unaffected.
  mesh.vertices.conservativeResize(8, 3);
  mesh.vertices.row(6) << 2, 2, 2;
  mesh.vertices.row(7) << 2, 2, 2;
  mesh.faces.conservativeResize(9, 3);
  mesh.faces.row(8) << 6, 7, 6;
  const Points n = vertex_normals(mesh);
  BOOST_TEST(n.row(6).norm() == 0.0);
  BOOST_TEST(all_close(n.topRows(6), mesh.vertices.topRows(6), 1e-15));
}

BOOST_AUTO_TEST_SUITE_END()
