// The memory estimate of reconstructions: the triangle bounds derived by hand, resolution 4096 on
// a small input within this machine's memory while a brick of 2048 cells is not within a small
// limit, the library refusing over a fake limit, and vc3d-reconstruct refusing with one line and
// nothing written.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include <boost/test/unit_test.hpp>

#include "test_util.h"
#include "test_files.h"
#include "vc3d/common/input_error.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/reconstruct_memory.h"

namespace fs = std::filesystem;
using namespace vc3d::geometry;

namespace {

using vc3d::testing::read_text;
using Limit = vc3d::testing::MemoryLimit;

constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

}  // namespace

BOOST_AUTO_TEST_SUITE(reconstruct_memory)

BOOST_AUTO_TEST_CASE(triangles_are_bounded_by_the_grid_and_by_the_band) {
  ReconstructOptions o;
  o.resolution = 128;
  // Dense points: the grid bound, 8 x 128^2.
  BOOST_TEST(estimate_mls_triangles(o, 1000000) == 8.0 * 128 * 128);
  // Sparse points at a fine grid: each point's band holds a disc of 3 + 4 voxels,
  // 2 pi 7^2 = 307.9 triangles (the course bunny measures 298 per point at resolution 2048).
  o.resolution = 4096;
  BOOST_TEST(std::abs(estimate_mls_triangles(o, 500) - 500 * 2 * M_PI * 49) < 1e-6);
  // Without the narrow band the whole grid may hold the surface.
  o.mls.narrow_band = false;
  BOOST_TEST(estimate_mls_triangles(o, 500) == 8.0 * 4096 * 4096);
}

BOOST_AUTO_TEST_CASE(resolution_4096_fits_a_small_input_but_not_a_huge_brick_in_a_small_limit) {
  ReconstructOptions o;
  o.resolution = 4096;
  // 500 points: bricks of 128 cells, about 154,000 triangles: well under a GiB.
  const auto small = estimate_reconstruct_memory(o, 500, true);
  BOOST_TEST(double(small.bytes) < 1 * kGiB, small.detail);
  // One brick of 2048^3 cells: its block table alone is 513^3 blocks x 13 bytes = 1.64 GiB.
  o.brick_cells = 2048;
  const auto brick = estimate_reconstruct_memory(o, 500, true);
  BOOST_TEST(double(brick.bytes) > 513.0 * 513 * 513 * 13, brick.detail);
  BOOST_TEST(double(brick.bytes) < 4 * kGiB, brick.detail);  // still fine on this machine
  Limit limit("1000000000");
  BOOST_CHECK_NO_THROW(require_reconstruct_memory(ReconstructOptions{}, 35947, true));  // the default run
  BOOST_CHECK_EXCEPTION(require_reconstruct_memory(o, 500, true), vc3d::InputError, [](const vc3d::InputError& e) {
    const std::string m = e.what();
    return m.find("resolution = 4096, brick_cells = 2048 on 500 points needs about 1.") == 0 &&
           m.find("GiB") != std::string::npos;
  });
}

BOOST_AUTO_TEST_CASE(binning_keeps_at_most_the_surface_cells) {
  ReconstructOptions o;  // resolution 128, bins of one voxel
  // 10^8 points sampling a surface bin into at most 8 x 128^2 / 2 = 65,536 cells: the estimate
  // is that of 65,536 points plus their bins (freed once the representatives are made, so the
  // count the library passes afterwards leaves them out), not that of 10^8 points.
  const auto binned = estimate_reconstruct_memory(o, 100000000, true);
  const auto kept = estimate_reconstruct_memory(o, 100000000, true, 65536);
  BOOST_TEST(kept.bytes < binned.bytes);
  BOOST_TEST(double(binned.bytes - kept.bytes) < 65536.0 * 1024, binned.detail);
  BOOST_TEST(double(binned.bytes) < 1 * kGiB, binned.detail);
  // Binning off: all 10^8 points are kept, tens of GiB.
  o.bin_voxels = 0;
  BOOST_TEST(double(estimate_reconstruct_memory(o, 100000000, true).bytes) > 32 * kGiB);
}

BOOST_AUTO_TEST_CASE(reference_methods_scale_with_the_points) {
  ReconstructOptions o;
  o.method = SurfaceMethod::cgal_poisson;
  const auto a = estimate_reconstruct_memory(o, 100000, true), b = estimate_reconstruct_memory(o, 200000, true);
  BOOST_TEST(double(b.bytes) == 2.0 * double(a.bytes));
  o.method = SurfaceMethod::pcl_poisson;
  o.reference.pcl_poisson_depth = 12;
  const auto deep = estimate_reconstruct_memory(o, 100000, true);
  o.reference.pcl_poisson_depth = 8;
  BOOST_TEST(deep.bytes > estimate_reconstruct_memory(o, 100000, true).bytes);
}

BOOST_AUTO_TEST_CASE(the_library_refuses_before_its_costly_stages) {
  const PointCloud sphere = test::sample_sphere(2000, 1.0, Eigen::Vector3d::Zero(), 61);
  ReconstructOptions o;
  o.resolution = 32;
  BOOST_CHECK_NO_THROW(reconstruct(sphere, o));
  Limit limit("1000000");  // 2000 points alone are 1.3 MB
  BOOST_CHECK_THROW(reconstruct(sphere, o), vc3d::InputError);
  o.method = SurfaceMethod::cgal_poisson;  // 10.6 MB
  BOOST_CHECK_THROW(reconstruct(sphere, o), vc3d::InputError);
}

BOOST_AUTO_TEST_CASE(vc3d_reconstruct_refuses_with_one_line_and_writes_nothing) {
  const fs::path dir = test::temp_dir("memory_tool");
  write_ply_points(dir / "sphere.ply", test::sample_sphere(500, 1.0, Eigen::Vector3d::Zero(), 62));
  const fs::path out = dir / "out", log = dir / "log.txt";
  const std::string command = "VC3D_MEMORY_LIMIT_BYTES=1000000000 " + std::string(VC3D_BIN_DIR) +
                              "/vc3d-reconstruct --input " + (dir / "sphere.ply").string() +
                              " --resolution 4096 --set brick_cells=2048 --output-dir " + out.string() + " > " +
                              log.string() + " 2>&1";
  const int status = std::system(command.c_str());
  BOOST_TEST((WIFEXITED(status) ? WEXITSTATUS(status) : -1) == 2);
  const std::string text = read_text(log);
  BOOST_TEST(std::count(text.begin(), text.end(), '\n') == 1, text);
  BOOST_TEST(text.find("vc3d-reconstruct: resolution = 4096, brick_cells = 2048 on 500 points needs about ") == 0, text);
  BOOST_TEST(text.find(" GiB (") != std::string::npos, text);
  BOOST_TEST(!fs::exists(out));
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
