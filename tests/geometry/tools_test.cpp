// vc3d-reconstruct end to end: outputs on a small sphere, and one-line exit-2 failures on bad
// input without half-written outputs.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <boost/test/unit_test.hpp>
#include <nlohmann/json.hpp>

#include "test_process.h"
#include "test_util.h"
#include "vc3d/geometry/point_io.h"

namespace fs = std::filesystem;
using namespace vc3d::geometry;

namespace {

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(VC3D_BIN_DIR) + "/vc3d-reconstruct " + args + " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

BOOST_AUTO_TEST_SUITE(reconstruct_tool)

BOOST_AUTO_TEST_CASE(noise_estimate_in_the_metrics_and_switched_off_by_config) {
  const fs::path dir = test::temp_dir("tool_noise");
  PointCloud sphere = test::sample_sphere(30000, 1.0, Eigen::Vector3d::Zero(), 55);
  std::mt19937 rng(56);
  std::normal_distribution<double> g(0.0, 0.03);  // 0.9% of the diagonal, 0.9 voxels at 64
  for (Eigen::Index i = 0; i < sphere.points.rows(); ++i) sphere.points.row(i) += Eigen::RowVector3d(g(rng), g(rng), g(rng));
  write_ply_points(dir / "noisy.ply", sphere);
  const std::string base = "--input " + (dir / "noisy.ply").string() + " --resolution 64 --set images.size=64 ";
  BOOST_TEST_REQUIRE(run(base + "--output-dir " + (dir / "on").string(), dir / "on.txt") == 0, read(dir / "on.txt"));
  BOOST_TEST_REQUIRE(run(base + "--set adapt_to_noise=false --output-dir " + (dir / "off").string(), dir / "off.txt") == 0,
                     read(dir / "off.txt"));
  const auto on = nlohmann::json::parse(read(dir / "on/metrics.json")).at("noise");
  const auto off = nlohmann::json::parse(read(dir / "off/metrics.json")).at("noise");
  BOOST_TEST(on.at("adapted").get<bool>());
  // Sparse for its noise (neighbourhoods of about 2 sigma): estimated 25% low, as noise.h says.
  BOOST_TEST(std::abs(on.at("estimated").get<double>() / 0.03 - 1.0) < 0.3, on.dump());
  BOOST_TEST(!off.at("adapted").get<bool>());
  BOOST_TEST(off.at("estimated").get<double>() == 0.0);  // not estimated
}

BOOST_AUTO_TEST_CASE(writes_every_output) {
  const fs::path dir = test::temp_dir("tool");
  const PointCloud sphere = test::sample_sphere(3000, 1.0, Eigen::Vector3d::Zero(), 50);
  write_ply_points(dir / "sphere.ply", sphere);
  // The sphere's own marching-cubes mesh at a finer resolution serves as the reference.
  BOOST_TEST(run("--input " + (dir / "sphere.ply").string() + " --resolution 48 --output-dir " +
                     (dir / "ref").string() + " --threads 2",
                 dir / "log0.txt") == 0);
  const int rc = run("--input " + (dir / "sphere.ply").string() + " --degree 2 --resolution 24 --reference " +
                         (dir / "ref/mesh.ply").string() + " --set metrics.samples=2000 --set images.size=128 " +
                         "--output-dir " + (dir / "out").string(),
                     dir / "log1.txt");
  BOOST_TEST(rc == 0, read(dir / "log1.txt"));
  for (const char* f : {"mesh.ply", "constraints.ply", "constraints.png", "mesh.png", "metrics.json", "config.yaml"})
    BOOST_TEST(fs::exists(dir / "out" / f), f);
  const std::string metrics = read(dir / "out/metrics.json");
  for (const char* key : {"\"voxel_size\"", "\"voxel_count\"", "\"time_s\"", "\"triangles\"", "\"chamfer\"",
                          "\"hausdorff\"", "\"fscore\"", "\"normal_consistency\""})
    BOOST_TEST(metrics.find(key) != std::string::npos, key);
  const PointCloud constraints = read_ply_points(dir / "out/constraints.ply");
  // Three constraints per point MLS used: the 3000 samples, or their per-cell representatives.
  const auto mls_points = nlohmann::json::parse(metrics).at("mls_points").get<Eigen::Index>();
  BOOST_TEST(mls_points <= 3000);
  BOOST_TEST(mls_points > 300);
  BOOST_TEST(constraints.points.rows() == 3 * mls_points);
  BOOST_TEST(constraints.has_colours());
  BOOST_TEST(constraints.quality.size() == constraints.points.rows());  // f, as MeshLab's quality
  BOOST_TEST(constraints.quality.maxCoeff() > 0.0);
  BOOST_TEST(constraints.quality.minCoeff() < 0.0);
  const TriangleMesh mesh = read_ply_mesh(dir / "out/mesh.ply");
  BOOST_TEST(mesh.faces.rows() > 500);
  // float32 with unit vertex normals pointing out of the sphere (PCL's typed loaders read it).
  BOOST_TEST(read(dir / "out/mesh.ply").find("property float nx") != std::string::npos);
  BOOST_TEST(mesh.has_normals());
  BOOST_TEST((mesh.normals.array() * mesh.vertices.array()).rowwise().sum().minCoeff() > 0.9);
  // The finished run is not replaced without --overwrite (exit 2, its mesh untouched).
  const std::string again = "--input " + (dir / "sphere.ply").string() + " --resolution 16 --set images.size=64 " +
                            "--output-dir " + (dir / "out").string();
  BOOST_TEST(run(again, dir / "log2.txt") == 2, read(dir / "log2.txt"));
  BOOST_TEST(read_ply_mesh(dir / "out/mesh.ply").faces.rows() == mesh.faces.rows());
  BOOST_TEST(run(again + " --overwrite", dir / "log3.txt") == 0, read(dir / "log3.txt"));
  BOOST_TEST(read_ply_mesh(dir / "out/mesh.ply").faces.rows() < mesh.faces.rows());
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(reads_pcd_xyz_and_writes_obj_or_off) {
  const fs::path dir = test::temp_dir("tool_formats");
  const PointCloud sphere = test::sample_sphere(2000, 1.0, Eigen::Vector3d::Zero(), 52);
  write_points(dir / "sphere.ply", sphere);
  write_points(dir / "sphere.pcd", sphere);
  write_points(dir / "sphere.xyz", sphere);
  const std::string common = " --resolution 20 --set images.size=64 --output-dir ";
  BOOST_TEST(run("--input " + (dir / "sphere.ply").string() + common + (dir / "ply").string(), dir / "l0.txt") == 0);
  BOOST_TEST(run("--input " + (dir / "sphere.pcd").string() + " --format obj" + common + (dir / "pcd").string(),
                 dir / "l1.txt") == 0, read(dir / "l1.txt"));
  BOOST_TEST(run("--input " + (dir / "sphere.xyz").string() + " --format off" + common + (dir / "xyz").string(),
                 dir / "l2.txt") == 0, read(dir / "l2.txt"));
  // The same points in three formats give the same surface (float32 storage in all three).
  const TriangleMesh a = read_mesh(dir / "ply/mesh.ply"), b = read_mesh(dir / "pcd/mesh.obj"),
                     c = read_mesh(dir / "xyz/mesh.off");
  BOOST_TEST(b.faces.rows() == a.faces.rows());
  BOOST_TEST(c.faces.rows() == a.faces.rows());
  BOOST_TEST(b.has_normals());
  BOOST_TEST(!fs::exists(dir / "pcd/mesh.ply"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(sigterm_stops_at_a_brick_and_resume_writes_the_same_mesh) {
  namespace vt = vc3d::testing;
  const fs::path dir = test::temp_dir("tool_signal");
  write_ply_points(dir / "sphere.ply", test::sample_sphere(20000, 1.0, Eigen::Vector3d::Zero(), 53));
  const std::string tool = std::string(VC3D_BIN_DIR) + "/vc3d-reconstruct";
  // Small bricks: thousands of brick boundaries, about two seconds of bricks on one thread.
  const std::string args = " --input " + (dir / "sphere.ply").string() +
                           " --resolution 160 --set brick_cells=8 --threads 1 --set images.size=64 --output-dir ";
  BOOST_TEST_REQUIRE(run(args + (dir / "a").string(), dir / "a.txt") == 0, read(dir / "a.txt"));
  // SIGTERM once the brick loop reports progress.
  const fs::path b = dir / "b", log = dir / "b.txt";
  const pid_t pid = vt::spawn(tool + args + b.string(), log);
  BOOST_TEST_REQUIRE(pid > 0);
  BOOST_TEST(vt::wait_for_text(log, "mls: ", pid, 30.0), read(log));
  ::kill(pid, SIGTERM);
  const int code = vt::wait_exit(pid);
  const std::string text = read(log);
  BOOST_TEST_REQUIRE(code == 143, text);
  BOOST_TEST(text.find("interrupted by SIGTERM at a brick boundary") != std::string::npos, text);
  BOOST_TEST(text.find("checkpoint saved to " + (b / "checkpoint.bricks").string()) != std::string::npos, text);
  BOOST_TEST(text.find("resume with: vc3d-reconstruct") != std::string::npos, text);
  BOOST_TEST(text.find(" --resume") != std::string::npos, text);
  BOOST_TEST(fs::exists(b / "checkpoint.bricks"));
  for (const char* f : {"mesh.ply", "metrics.json", "mesh.png", ".vc3d.lock"}) BOOST_TEST(!fs::exists(b / f), f);
  // Without --resume the folder is refused; with other options the checkpoint is (exit 2, kept).
  BOOST_TEST(run(args + b.string(), dir / "c.txt") == 2, read(dir / "c.txt"));
  BOOST_TEST(run(args + b.string() + " --degree 2 --resume", dir / "d.txt") == 2, read(dir / "d.txt"));
  BOOST_TEST(read(dir / "d.txt").find("another input or options") != std::string::npos, read(dir / "d.txt"));
  BOOST_TEST(fs::exists(b / "checkpoint.bricks"));
  // --resume finishes it: the same mesh.ply, byte for byte, and the same counts.
  BOOST_TEST_REQUIRE(run(args + b.string() + " --resume", dir / "e.txt") == 0, read(dir / "e.txt"));
  BOOST_TEST(read(dir / "e.txt").find("resuming with") != std::string::npos, read(dir / "e.txt"));
  BOOST_TEST(read(b / "mesh.ply") == read(dir / "a" / "mesh.ply"));
  const auto ma = nlohmann::json::parse(read(dir / "a" / "metrics.json")),
             mb = nlohmann::json::parse(read(b / "metrics.json"));
  for (const char* key : {"triangles", "vertices", "bricks", "narrow_band", "boundary_edges"})
    BOOST_TEST(ma.at(key) == mb.at(key), key);
  BOOST_TEST(!fs::exists(b / "checkpoint.bricks"));
  // A finished run has nothing to resume.
  BOOST_TEST(run(args + b.string() + " --resume", dir / "f.txt") == 2, read(dir / "f.txt"));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(bad_input_exits_2_with_one_line) {
  const fs::path dir = test::temp_dir("tool");
  const PointCloud sphere = test::sample_sphere(500, 1.0, Eigen::Vector3d::Zero(), 51);
  write_ply_points(dir / "good.ply", sphere);
  std::ifstream in(dir / "good.ply", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "truncated.ply", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  write_points(dir / "good.pcd", sphere);
  std::ifstream pin(dir / "good.pcd", std::ios::binary);
  std::string pcd((std::istreambuf_iterator<char>(pin)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "truncated.pcd", std::ios::binary) << pcd.substr(0, pcd.size() - 7);
  std::ofstream(dir / "nan.xyz") << "0 0 0 0 0 1\n1 0 nan 0 0 1\n0 1 0 0 0 1\n";
  std::ofstream(dir / "scan.las") << "LASF";
  write_ply_points(dir / "empty.ply", PointCloud{});  // zero vertices
  const std::string good = (dir / "good.ply").string();
  const struct {
    std::string args;
    const char* why;
  } cases[] = {
      {"--input " + (dir / "truncated.ply").string(), "truncated"},
      {"--input " + (dir / "missing.ply").string(), "missing"},
      {"--input " + good + " --degree 3", "degree"},
      {"--input " + good + " --basis plane", "basis"},
      {"--input " + good + " --set mls.basis=quadric", "basis key"},
      {"--input " + good + " --method magic", "method"},
      {"--input " + good + " --mesher magic", "mesher"},
      {"--input " + good + " --set mls.wieght=gaussian", "typo key"},
      {"--input " + good + " --set mls.weight=box", "bad weight"},
      {"--input " + good + " --set mls.radius=-1", "negative radius"},
      {"--input " + good + " --reference " + good, "reference without faces"},
      {"--input " + (dir / "truncated.pcd").string(), "truncated pcd"},
      {"--input " + (dir / "nan.xyz").string(), "nan xyz"},
      {"--input " + (dir / "scan.las").string(), "unknown extension"},
      {"--input " + good + " --format stl", "mesh format"},
      {"--input " + good + " --format pcd", "points format for a mesh"},
      {"--input " + (dir / "empty.ply").string(), "no points"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path out = dir / ("out" + std::to_string(n));
    const fs::path log = dir / ("log" + std::to_string(n++) + ".txt");
    BOOST_TEST(run(c.args + " --resolution 16 --output-dir " + out.string(), log) == 2, c.why);
    const std::string text = read(log);
    BOOST_TEST(text.find("vc3d-reconstruct:") != std::string::npos, c.why);
    BOOST_TEST(std::count(text.begin(), text.end(), '\n') == 1, c.why << ": " << text);
    BOOST_TEST(!fs::exists(out), c.why << ": a refused run leaves --output-dir as it was (absent)");
  }
  BOOST_TEST(run("--help", dir / "help.txt") == 0);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
