// PLY IO: round trips in every format, the course's files, and bad input.
#include <fstream>
#include <random>
#include <sstream>

#include <boost/test/unit_test.hpp>

#include "compare_eigen.h"
#include "test_util.h"
#include "vc3d/geometry/ply_io.h"

namespace fs = std::filesystem;
using namespace vc3d::geometry;
using vc3d::testing::all_close;

namespace {

PointCloud random_cloud(int n, unsigned seed, bool normals, bool colours) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PointCloud c;
  c.points.resize(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) c.points(i, k) = u(rng);
  if (normals) {
    c.normals = c.points.rowwise().normalized();
  }
  if (colours) {
    c.colours.resize(n, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) c.colours(i, k) = std::floor((u(rng) + 1) * 127.5) / 255.0;
  }
  return c;
}

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(ply_io)

BOOST_AUTO_TEST_CASE(round_trip_every_format) {
  const auto dir = test::temp_dir("ply");
  const PointCloud cloud = random_cloud(257, 1, true, true);
  for (bool binary : {true, false}) {
    for (bool float32 : {false, true}) {
      const fs::path path = dir / ("c" + std::to_string(binary) + std::to_string(float32) + ".ply");
      write_ply_points(path, cloud, {binary, float32});
      const PointCloud back = read_ply_points(path);
      // double: exact (binary) or 17 significant digits (ASCII); float: float rounding.
      const double tol = float32 ? 1e-7 : 0.0;
      BOOST_TEST(all_close(back.points, cloud.points, tol));
      BOOST_TEST(all_close(back.normals, cloud.normals, float32 ? 1e-6 : 1e-15));
      BOOST_TEST(all_close(back.colours, cloud.colours, 1e-12));
    }
  }
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(the_default_is_float32_binary) {
  const auto dir = test::temp_dir("ply");
  const PointCloud cloud = random_cloud(10, 3, true, false);
  write_ply_points(dir / "f.ply", cloud);
  std::stringstream all;
  all << std::ifstream(dir / "f.ply", std::ios::binary).rdbuf();
  BOOST_TEST(all.str().find("format binary_little_endian") != std::string::npos);
  BOOST_TEST(all.str().find("property float x") != std::string::npos);
  BOOST_TEST(all.str().find("double") == std::string::npos);
  // Float rounding of each value: within half an ulp of float at |v| <= 1.
  BOOST_TEST(all_close(read_ply_points(dir / "f.ply").points, cloud.points, 6e-8));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(points_without_attributes_and_normalisation) {
  const auto dir = test::temp_dir("ply");
  PointCloud cloud = random_cloud(10, 2, false, false);
  const PlyWriteOptions exact{true, false};  // double, so the values come back bit for bit
  write_ply_points(dir / "p.ply", cloud, exact);
  const PointCloud back = read_ply_points(dir / "p.ply");
  BOOST_TEST(!back.has_normals());
  BOOST_TEST(!back.has_colours());
  BOOST_TEST(all_close(back.points, cloud.points, 0.0));
  BOOST_CHECK_THROW(read_ply_points(dir / "p.ply", {true, true}), std::invalid_argument);
  // Non-unit normals come back unit length, same direction.
  cloud.normals = 3.0 * cloud.points;
  write_ply_points(dir / "n.ply", cloud, exact);
  const PointCloud unit = read_ply_points(dir / "n.ply");
  BOOST_TEST(all_close(unit.normals, cloud.points.rowwise().normalized(), 1e-15));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(mesh_round_trip) {
  const auto dir = test::temp_dir("ply");
  TriangleMesh mesh;
  mesh.vertices.resize(4, 3);
  mesh.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  mesh.faces.resize(4, 3);
  mesh.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  for (bool binary : {true, false}) {
    write_ply_mesh(dir / "m.ply", mesh, {binary, false});
    const TriangleMesh back = read_ply_mesh(dir / "m.ply");
    BOOST_TEST(all_close(back.vertices, mesh.vertices, 0.0));
    BOOST_TEST((back.faces == mesh.faces));
  }
  mesh.faces(0, 0) = 4;
  BOOST_CHECK_THROW(write_ply_mesh(dir / "bad.ply", mesh), std::invalid_argument);
  BOOST_TEST(!fs::exists(dir / "bad.ply"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(course_bunny_and_scan) {
  const fs::path bunny = fs::path(VC3D_DATA_DIR) / "bunny/bunny_3dvc_hw2_normals.ply";
  const PointCloud cloud = read_ply_points(bunny, {true, true});
  BOOST_TEST(cloud.points.rows() == 16384);
  BOOST_TEST(cloud.normals.rows() == 16384);
  BOOST_TEST((cloud.normals.rowwise().norm().array() - 1.0).abs().maxCoeff() < 1e-12);
  // Double-typed coordinates must not come back as zeros (PCL's typed-loader trap): the bunny
  // spans about 0.15 m along x.
  const double span = cloud.points.col(0).maxCoeff() - cloud.points.col(0).minCoeff();
  BOOST_TEST(span > 0.1);
  BOOST_TEST(span < 0.2);
  const fs::path scan =
      fs::path(VC3D_SHARED_DATA_DIR) / "bunny/stanford_reconstruction/bun_zipper.ply";
  if (fs::exists(scan)) {
    const TriangleMesh mesh = read_ply_mesh(scan);
    BOOST_TEST(mesh.vertices.rows() == 35947);
    BOOST_TEST(mesh.faces.rows() == 69451);
    BOOST_TEST(all_close(mesh.vertices.row(0), Eigen::RowVector3d(-0.0378297, 0.12794, 0.00447467),
                         1e-7));
  }
}

BOOST_AUTO_TEST_CASE(bad_input) {
  const auto dir = test::temp_dir("ply");
  // Missing file, not a PLY file.
  BOOST_CHECK_THROW(read_ply_points(dir / "missing.ply"), std::runtime_error);
  write_file(dir / "text.ply", "hello\nworld\n");
  BOOST_CHECK_THROW(read_ply_points(dir / "text.ply"), std::runtime_error);
  // Truncated binary file.
  const PointCloud cloud = random_cloud(100, 3, true, false);
  write_ply_points(dir / "full.ply", cloud);
  std::ifstream in(dir / "full.ply", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  write_file(dir / "truncated.ply", bytes.substr(0, bytes.size() - 100));
  BOOST_CHECK_THROW(read_ply_points(dir / "truncated.ply"), std::runtime_error);
  // A header claiming four billion vertices in a tiny file: fails fast on the size check.
  write_file(dir / "huge.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
             "property double x\nproperty double y\nproperty double z\nend_header\n" +
                 std::string(48, '\0'));
  BOOST_CHECK_THROW(read_ply_points(dir / "huge.ply"), std::runtime_error);
  // Truncated ASCII file (the header claims 3 rows, 2 are present).
  write_file(dir / "short.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n0 0 0\n1 1 1\n");
  BOOST_CHECK_THROW(read_ply_points(dir / "short.ply"), std::runtime_error);
  // NaN coordinates and NaN normals.
  write_file(dir / "nan.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n0 0 0\n1 nan 1\n");
  BOOST_CHECK_THROW(read_ply_points(dir / "nan.ply"), std::invalid_argument);
  write_file(dir / "nan_normal.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
             "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
             "end_header\n0 0 0 nan 0 1\n");
  // The file's only normal is NaN: it holds no normals (point_io.h's rule), which an input that
  // needs oriented points refuses.
  BOOST_TEST(!read_ply_points(dir / "nan_normal.ply").has_normals());
  BOOST_CHECK_THROW(read_ply_points(dir / "nan_normal.ply", {true, true}), std::invalid_argument);
  // No x/y/z.
  write_file(dir / "noxyz.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n");
  BOOST_CHECK_THROW(read_ply_points(dir / "noxyz.ply"), std::runtime_error);
  // A point file read as a mesh.
  BOOST_CHECK_THROW(read_ply_mesh(dir / "full.ply"), std::runtime_error);
  // Writing an inconsistent cloud leaves no file.
  PointCloud bad = cloud;
  bad.normals.conservativeResize(50, 3);
  BOOST_CHECK_THROW(write_ply_points(dir / "bad.ply", bad), std::invalid_argument);
  BOOST_TEST(!fs::exists(dir / "bad.ply"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
