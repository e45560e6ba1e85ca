// point_io on files written by other programs: one small hand-written file per class of what
// scanners, photogrammetry tools, PCL, PDAL, CloudCompare, Blender, Rhino, Geomview and ModelNet
// write, read right or refused with a message naming the file, what was found and what is read.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "compare_eigen.h"
#include "test_util.h"
#include "vc3d/geometry/point_io.h"

namespace fs = std::filesystem;
using namespace vc3d::geometry;
using vc3d::testing::all_close;
using test::contains;
using test::message_of;
using test::put;
using test::write_file;

namespace {





bool any_note_contains(const std::vector<std::string>& notes, const std::string& part) {
  for (const auto& n : notes)
    if (contains(n, part)) return true;
  return false;
}

// The four points of the tests below (a unit tetrahedron's corners) and their unit normals.
Points corners() {
  Points p(4, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  return p;
}

PlyReadOptions oriented() {
  PlyReadOptions o;
  o.require_normals = true;
  return o;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(point_io_foreign)

// Agisoft and CloudCompare export colours as 0-255 integers after x y z: never normals.
BOOST_AUTO_TEST_CASE(xyz_colour_columns_are_colours) {
  const auto dir = test::temp_dir("xyz_rgb");
  write_file(dir / "rgb.xyz", "0 0 0 255 0 0\n1 0 0 0 128 0\n0 1 0 0 0 255\n0 0 1 10 20 30\n");
  std::vector<std::string> notes;
  const PointCloud rgb = read_points(dir / "rgb.xyz", {}, &notes);
  BOOST_TEST(!rgb.has_normals());
  BOOST_REQUIRE(rgb.has_colours());
  BOOST_TEST(rgb.colours(1, 1) == 128.0 / 255.0);
  BOOST_TEST(rgb.colours(3, 2) == 30.0 / 255.0);
  BOOST_TEST(all_close(rgb.points, corners(), 0.0));
  BOOST_TEST(any_note_contains(notes, "x y z r g b (0-255)"));
  // Seven columns with alpha (ignored), and Leica's order x y z intensity r g b.
  write_file(dir / "rgba.xyz", "0 0 0 255 0 0 255\n1 0 0 0 128 0 255\n");
  const PointCloud rgba = read_points(dir / "rgba.xyz");
  BOOST_TEST(rgba.colours(1, 1) == 128.0 / 255.0);
  BOOST_TEST(!rgba.has_quality());
  write_file(dir / "irgb.xyz", "0 0 0 -1200.5 255 0 0\n1 0 0 310 0 128 0\n");
  const PointCloud irgb = read_points(dir / "irgb.xyz");
  BOOST_TEST(irgb.quality(0) == -1200.5);
  BOOST_TEST(irgb.colours(1, 1) == 128.0 / 255.0);
  // Float colours in [0, 1] that are not unit vectors.
  write_file(dir / "float.xyz", "0 0 0 0.5 0.5 0.5\n1 0 0 0.1 0.2 0.3\n");
  BOOST_TEST(read_points(dir / "float.xyz").colours(1, 2) == 0.3);
  // Unit vectors are normals, even when each is an integer triple (an axis-aligned box).
  write_file(dir / "normals.xyz", "0 0 0 0 0 1\n1 0 0 0.6 0.8 0\n0 1 0 1 0 0\n");
  const PointCloud n = read_points(dir / "normals.xyz");
  BOOST_TEST(!n.has_colours());
  BOOST_TEST(n.normals(1, 1) == 0.8);
  // Both, in either order (CloudCompare writes x y z r g b nx ny nz).
  write_file(dir / "both.xyz", "0 0 0 255 0 0 0 0 1\n1 0 0 0 128 0 0.6 0.8 0\n");
  const PointCloud both = read_points(dir / "both.xyz");
  BOOST_TEST(both.colours(1, 1) == 128.0 / 255.0);
  BOOST_TEST(both.normals(1, 0) == 0.6);
  write_file(dir / "both2.xyz", "0 0 0 0 0 1 255 0 0\n1 0 0 0.6 0.8 0 0 128 0\n");
  BOOST_TEST(read_points(dir / "both2.xyz").normals(1, 1) == 0.8);
  // Neither unit vectors nor colours: refused, saying how to read them as normals.
  write_file(dir / "odd.xyz", "0 0 0 -3 2 7\n1 0 0 0.1 -0.2 9\n");
  const std::string m = message_of([&] { read_points(dir / "odd.xyz"); });
  BOOST_TEST(contains(m, "odd.xyz"), m);
  BOOST_TEST(contains(m, "columns 4-6"), m);
  BOOST_TEST(contains(m, ".pwn"), m);
  // A .pwn is x y z nx ny nz whatever the values (normalised).
  write_file(dir / "odd.pwn", "0 0 0 -3 0 4\n1 0 0 0 2 0\n");
  BOOST_TEST(read_points(dir / "odd.pwn").normals(0, 2) == 0.8);
  // CloudCompare's optional line of column names.
  write_file(dir / "header.xyz", "//X,Y,Z,R,G,B\n0,0,0,255,0,0\n1,0,0,0,128,0\n");
  BOOST_TEST(read_points(dir / "header.xyz").colours(1, 1) == 128.0 / 255.0);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(leica_pts_blocks_intensity_and_colours) {
  const auto dir = test::temp_dir("pts");
  // Two scans, each a count line then x y z intensity r g b.
  write_file(dir / "scan.pts", "2\n0 0 0 -2048 255 0 0\n1 0 0 2047 0 128 0\n1\n0 1 0 0 0 0 255\n");
  const PointCloud scan = read_points(dir / "scan.pts");
  BOOST_TEST(scan.points.rows() == 3);
  BOOST_TEST(scan.quality(0) == -2048.0);
  BOOST_TEST(scan.quality(1) == 2047.0);
  BOOST_TEST(scan.colours(2, 2) == 1.0);
  BOOST_TEST(scan.points(2, 1) == 1.0);
  write_file(dir / "xyz.pts", "3\n0 0 0\n1 0 0\n0 1 0\n");
  BOOST_TEST(!read_points(dir / "xyz.pts").has_colours());
  // Counts that disagree with the lines, and colours out of range.
  write_file(dir / "short.pts", "3\n0 0 0 1 2 3 4\n1 0 0 1 2 3 4\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "short.pts"); }), "lacks 1"));
  write_file(dir / "long.pts", "1\n0 0 0\n1 0 0\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "long.pts"); }), "line 3"));
  write_file(dir / "colour.pts", "1\n0 0 0 5 256 0 0\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "colour.pts"); }), "expected 0 to 255"));
  BOOST_TEST(contains(message_of([&] { read_points(dir / "scan.pts", oriented()); }), "no normals"));
  // Written and read back: positions, intensity (quality) and 8-bit colours.
  write_points(dir / "back.pts", scan);
  const PointCloud back = read_points(dir / "back.pts");
  BOOST_TEST(all_close(back.points, scan.points, 0.0));
  BOOST_TEST(all_close(back.colours, scan.colours, 0.0));
  BOOST_TEST(back.quality(1) == 2047.0);
  fs::remove_all(dir);
}

// Stanford's range scans carry a range_grid element (lists) after the vertices; other programs
// put elements before them. Every other element is skipped wherever it stands.
BOOST_AUTO_TEST_CASE(ply_extra_elements_before_and_after_the_vertices) {
  const auto dir = test::temp_dir("ply_extra");
  write_file(dir / "range.ply",
             "ply\nformat ascii 1.0\nobj_info num_cols 2\nelement vertex 4\nproperty float x\nproperty float y\n"
             "property float z\nelement range_grid 4\nproperty list uchar int vertex_indices\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0\n1 1\n0\n1 3\n3 0 1 2\n");
  BOOST_TEST(all_close(read_points(dir / "range.ply").points, corners(), 0.0));
  const TriangleMesh mesh = read_mesh(dir / "range.ply");
  BOOST_TEST(mesh.faces.rows() == 1);
  BOOST_TEST(mesh.faces(0, 2) == 2);
  // Binary, big endian: a material element of scalars and an edge element of lists before the
  // vertices, a range_grid after them.
  for (bool lists_before : {false, true}) {
    std::string b = "ply\nformat binary_big_endian 1.0\nelement material 2\nproperty uchar red\nproperty double shine\n";
    if (lists_before) b += "element tags 2\nproperty list uchar short ids\n";
    b += "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
         "element range_grid 2\nproperty list uchar int vertex_indices\nend_header\n";
    const auto be = [&](auto v) {
      std::string bytes;
      put(bytes, v);
      std::reverse(bytes.begin(), bytes.end());
      b += bytes;
    };
    for (int m = 0; m < 2; ++m) {
      be(std::uint8_t(7));
      be(0.5);
    }
    if (lists_before)
      for (int t = 0; t < 2; ++t) {
        be(std::uint8_t(2));
        be(std::int16_t(1));
        be(std::int16_t(2));
      }
    const Points c = corners();
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 3; ++k) be(c(i, k));
    be(std::uint8_t(1));
    be(std::int32_t(3));
    be(std::uint8_t(0));
    const fs::path path = dir / (lists_before ? "lists.ply" : "scalars.ply");
    write_file(path, b);
    BOOST_TEST_CONTEXT(path.filename()) {
      BOOST_TEST(all_close(read_points(path).points, c, 0.0));
      PointStream stream(path);
      BOOST_TEST(stream.streamed() == !lists_before);  // rows found without decoding: streamed
      BOOST_TEST(all_close(stream.read(10).points, c, 0.0));
    }
  }
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(ply_header_line_that_is_no_keyword_is_a_comment) {
  const auto dir = test::temp_dir("ply_blender");
  write_file(dir / "blender.ply",
             "ply\nformat ascii 1.0\nCreated by Blender3D 249 - www.blender.org, source file: 'a.blend'\n"
             "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
             "property list uchar uint vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  std::vector<std::string> notes;
  BOOST_TEST(read_points(dir / "blender.ply", {}, &notes).points.rows() == 3);
  BOOST_TEST(any_note_contains(notes, "Created by Blender3D"));
  BOOST_TEST(read_mesh(dir / "blender.ply").faces.rows() == 1);
  // A misspelt element line is skipped the same way: what it held is then missing.
  write_file(dir / "typo.ply",
             "ply\nformat ascii 1.0\nelemnt vertex 3\nproperty float x\nend_header\n0\n");
  BOOST_TEST(contains(message_of([&] { read_points(dir / "typo.ply"); }), "before its properties"));
  fs::remove_all(dir);
}

// 3D Gaussian Splatting's point_cloud.ply has nx ny nz properties, all zero: a cloud without
// normals, read whole and streamed alike.
BOOST_AUTO_TEST_CASE(ply_all_zero_normals_are_no_normals) {
  const auto dir = test::temp_dir("ply_zero");
  PointCloud c;
  c.points = corners();
  c.normals = Points::Zero(4, 3);
  write_ply_points(dir / "splat.ply", c);
  std::vector<std::string> notes;
  const PointCloud back = read_points(dir / "splat.ply", {}, &notes);
  BOOST_TEST(!back.has_normals());
  BOOST_TEST(all_close(back.points, c.points, 0.0));
  BOOST_TEST(any_note_contains(notes, "every one of the 4 normals is zero"));
  PointStream stream(dir / "splat.ply");
  BOOST_TEST(stream.streamed());
  BOOST_TEST(!stream.has_normals());
  BOOST_TEST(!stream.read(4).has_normals());
  BOOST_TEST(contains(message_of([&] { read_points(dir / "splat.ply", oriented()); }), "holds no normals"));
  fs::remove_all(dir);
}

// A cloud of pcl::PointNormal after PCL's normal estimation: NaN normals where no plane could be
// fitted, on finite points.
std::string pcd_with_nan_normals(const std::string& separator) {
  const Points p = corners();
  std::string out = "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"
                    "COUNT 1 1 1 1 1 1\nWIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n";
  const char* normals[4] = {"0 0 1", "nan nan nan", "0 1 0", "nan nan nan"};
  for (int i = 0; i < 4; ++i) {
    std::string line = std::to_string(p(i, 0)) + " " + std::to_string(p(i, 1)) + " " + std::to_string(p(i, 2)) + " " +
                       normals[i];
    for (auto& ch : line)
      if (ch == ' ') ch = separator[0];
    out += line + "\n";
  }
  return out;
}

BOOST_AUTO_TEST_CASE(pcd_nan_normals_on_finite_points) {
  const auto dir = test::temp_dir("pcd_nan_normals");
  write_file(dir / "normals.pcd", pcd_with_nan_normals(" "));
  std::vector<std::string> notes;
  const PointCloud all = read_points(dir / "normals.pcd", {}, &notes);
  BOOST_TEST(all.points.rows() == 4);  // every point kept, the normals dropped
  BOOST_TEST(!all.has_normals());
  BOOST_TEST(any_note_contains(notes, "2 of 4 normals are NaN"));
  notes.clear();
  const PointCloud kept = read_points(dir / "normals.pcd", oriented(), &notes);
  BOOST_TEST(kept.points.rows() == 2);  // the oriented points
  BOOST_TEST(kept.points(1, 1) == 1.0);
  BOOST_TEST(kept.normals(1, 1) == 1.0);
  BOOST_TEST(any_note_contains(notes, "2 of 4 points have a NaN normal"));
  // Tab-separated data, as some writers produce.
  write_file(dir / "tabs.pcd", pcd_with_nan_normals("\t"));
  BOOST_TEST(read_points(dir / "tabs.pcd", oriented()).points.rows() == 2);
  fs::remove_all(dir);
}

// PDAL's writer: upper-case field names, double values.
BOOST_AUTO_TEST_CASE(pcd_upper_case_double_fields) {
  const auto dir = test::temp_dir("pcd_pdal");
  std::string pcd = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS X Y Z Intensity\nSIZE 8 8 8 2\n"
                    "TYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary\n";
  const Points c = corners() * 1000.125;  // not representable in float: doubles must stay doubles
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 3; ++k) put(pcd, c(i, k) + 0.1);
    put(pcd, std::uint16_t(17));
  }
  write_file(dir / "pdal.pcd", pcd);
  const PointCloud back = read_points(dir / "pdal.pcd");
  BOOST_TEST(all_close(back.points, (c.array() + 0.1).matrix(), 0.0));
  fs::remove_all(dir);
}

// Rhino and other exporters continue long lines with a backslash.
BOOST_AUTO_TEST_CASE(obj_lines_continued_with_a_backslash) {
  const auto dir = test::temp_dir("obj_continued");
  write_file(dir / "rhino.obj", "v 0 0 0\nv 1 0 \\\n 0\nv 0 1 0\nv 0 0 1\nf 1 2 \\\n3 \\\n4\n");
  const TriangleMesh m = read_mesh(dir / "rhino.obj");
  BOOST_TEST(all_close(m.vertices, corners(), 0.0));
  BOOST_TEST(m.faces.rows() == 2);  // the quad 1 2 3 4, fan-triangulated
  BOOST_TEST(m.faces(1, 2) == 3);
  fs::remove_all(dir);
}

// Geomview allows the OFF keyword to be left out; ModelNet's files glue the counts to it.
BOOST_AUTO_TEST_CASE(off_without_keyword_and_with_glued_counts) {
  const auto dir = test::temp_dir("off_forms");
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n";
  for (const std::string header : {"4 2 0\n", "OFF4 2 0\n", "OFF\n4 2 0\n", "OFF 4 2 0\n"}) {
    write_file(dir / "m.off", header + body);
    BOOST_TEST_CONTEXT(header) {
      const TriangleMesh m = read_mesh(dir / "m.off");
      BOOST_TEST(all_close(m.vertices, corners(), 0.0));
      BOOST_TEST(m.faces.rows() == 2);
    }
  }
  write_file(dir / "bad.off", "OFFX 4 2 0\n" + body);
  BOOST_TEST(contains(message_of([&] { read_mesh(dir / "bad.off"); }), "counts"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
