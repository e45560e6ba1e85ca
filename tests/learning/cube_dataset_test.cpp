// Tests of the cube dataset: points on the cube surface, inside the rendered silhouette,
// determinism, the noise model, file layout and loading.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <filesystem>
#include <random>

#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/learning/cube_dataset.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

// Camera coordinates back to the cube's (world) frame: p_world = R^T p_cam + eye.
torch::Tensor to_world(const vl::CubeCamera& cam, const torch::Tensor& p_cam) {
  const auto R = torch::tensor(std::vector<double>(cam.rotation.begin(), cam.rotation.end()), torch::kDouble).view({3, 3});
  const auto eye = torch::tensor(std::vector<double>(cam.eye.begin(), cam.eye.end()), torch::kDouble);
  return p_cam.matmul(R) + eye;
}

vl::CubeDatasetOptions small_options() {
  vl::CubeDatasetOptions o;
  o.num_cubes = 3;
  o.views_per_cube = 4;
  o.image_size = 64;
  o.points_per_view = 256;
  o.seed = 7;
  return o;
}

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("vc3d_learning_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(cube_dataset)

BOOST_AUTO_TEST_CASE(clean_points_lie_on_the_cube_surface) {
  const auto o = small_options();
  for (int c = 0; c < o.num_cubes; ++c) {
    const auto scene = vl::make_cube_scene(c, o);
    BOOST_TEST(scene.side >= o.min_side);
    BOOST_TEST(scene.side <= o.max_side);
    for (int v = 0; v < o.views_per_cube; ++v) {
      const auto p = vl::sample_cube_points(scene, c, v, false, o);
      BOOST_TEST(p.size(0) == o.points_per_view);
      const auto w = to_world(scene.views[v], p).abs();
      // On the surface: the largest |coordinate| is s/2 for every point (up to rounding).
      const auto linf = std::get<0>(w.max(1));
      BOOST_TEST(vt::all_close(linf, torch::full_like(linf, scene.side / 2), 1e-12));
    }
  }
}

BOOST_AUTO_TEST_CASE(cameras_look_at_the_cube_and_points_project_inside_the_silhouette) {
  const auto o = small_options();
  for (int c = 0; c < o.num_cubes; ++c) {
    const auto scene = vl::make_cube_scene(c, o);
    for (int v = 0; v < o.views_per_cube; ++v) {
      // The cube centre (world origin) is on the optical axis at the camera distance.
      const auto centre = vl::sample_cube_points(scene, c, v, false, o).mean(0);
      const auto img = vl::render_cube(scene, v, o);
      BOOST_TEST(img.sizes() == torch::IntArrayRef({o.image_size, o.image_size, 3}));
      const auto mask = img.to(torch::kInt).sum(2) > 0;  // black background
      const auto p = vl::sample_cube_points(scene, c, v, false, o);
      auto a = p.accessor<double, 2>();
      int inside = 0, near = 0;
      const int S = o.image_size;
      for (int64_t i = 0; i < p.size(0); ++i) {
        BOOST_TEST_REQUIRE(a[i][2] > 0);
        const double col = (1 - o.focal * a[i][0] / a[i][2]) * S / 2, row = (1 - o.focal * a[i][1] / a[i][2]) * S / 2;
        const int ci = static_cast<int>(std::floor(col)), ri = static_cast<int>(std::floor(row));
        BOOST_TEST_REQUIRE(ci >= 0);
        BOOST_TEST_REQUIRE(ci < S);
        BOOST_TEST_REQUIRE(ri >= 0);
        BOOST_TEST_REQUIRE(ri < S);
        if (mask[ri][ci].item<bool>()) ++inside;
        bool any = false;  // within one pixel of the silhouette (edge pixels are partly covered)
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int r = std::clamp(ri + dr, 0, S - 1), q = std::clamp(ci + dc, 0, S - 1);
            any = any || mask[r][q].item<bool>();
          }
        near += any;
      }
      BOOST_TEST(near == p.size(0));
      BOOST_TEST(inside >= 0.97 * p.size(0));
      // A corner of the image is background, the image centre is the cube.
      BOOST_TEST(!mask[0][0].item<bool>());
      BOOST_TEST(mask[S / 2][S / 2].item<bool>());
      BOOST_TEST(centre[2].item<double>() > 0);
    }
  }
}

BOOST_AUTO_TEST_CASE(deterministic_from_the_seed_and_distinct_colours) {
  const auto o = small_options();
  auto o2 = o;
  o2.seed = 8;
  const auto s0 = vl::make_cube_scene(1, o), s1 = vl::make_cube_scene(1, o), s2 = vl::make_cube_scene(1, o2);
  BOOST_TEST(s0.side == s1.side);
  BOOST_TEST(torch::equal(vl::sample_cube_points(s0, 1, 2, true, o), vl::sample_cube_points(s1, 1, 2, true, o)));
  BOOST_TEST(torch::equal(vl::render_cube(s0, 2, o), vl::render_cube(s1, 2, o)));
  BOOST_TEST(s0.side != s2.side);
  const auto c0 = vl::make_cube_scene(0, o).colour, c1 = vl::make_cube_scene(1, o).colour;
  const double diff = std::abs(c0[0] - c1[0]) + std::abs(c0[1] - c1[1]) + std::abs(c0[2] - c1[2]);
  BOOST_TEST(diff > 0.1);
}

BOOST_AUTO_TEST_CASE(noise_model_jitter_outliers_and_holes) {
  auto o = small_options();
  o.points_per_view = 4000;
  o.outlier_fraction = 0;
  const auto scene = vl::make_cube_scene(0, o);
  const auto clean = vl::sample_cube_points(scene, 0, 0, false, o);
  const auto noisy = vl::sample_cube_points(scene, 0, 0, true, o);
  // Jitter only: the residual is Gaussian with sigma = jitter * s per coordinate.
  const double sigma = (noisy - clean).std().item<double>();
  BOOST_TEST(sigma == o.jitter * scene.side, boost::test_tools::tolerance(0.05));
  // Outliers: floor(fraction * P) points replaced, everything else jittered.
  o.outlier_fraction = 0.05;
  o.jitter = 0;
  const auto with_outliers = vl::sample_cube_points(scene, 0, 0, true, o);
  const auto moved = ((with_outliers - clean).abs().sum(1) > 0).sum().item<int64_t>();
  BOOST_TEST(moved == static_cast<int64_t>(std::floor(0.05 * o.points_per_view)));
  // Holes with no jitter: every point still on the surface, and the clouds differ from clean.
  o.outlier_fraction = 0;
  o.holes = 3;
  const auto holed = vl::sample_cube_points(scene, 0, 0, true, o);
  const auto linf = std::get<0>(to_world(scene.views[0], holed).abs().max(1));
  BOOST_TEST(vt::all_close(linf, torch::full_like(linf, scene.side / 2), 1e-12));
  BOOST_TEST(!torch::equal(holed, clean));
}

BOOST_AUTO_TEST_CASE(bad_options_throw_naming_the_field) {
  auto o = small_options();
  o.num_cubes = 0;
  BOOST_CHECK_THROW(vl::validate(o), std::invalid_argument);
  o = small_options();
  o.max_side = 0.1;
  BOOST_CHECK_THROW(vl::write_cube_dataset(temp_dir("bad"), o), std::invalid_argument);
  o = small_options();
  o.camera_distance = 1.0;
  try {
    vl::validate(o);
    BOOST_FAIL("expected std::invalid_argument");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("camera_distance") != std::string::npos);
  }
  BOOST_CHECK_THROW(vl::render_cube(vl::make_cube_scene(0, small_options()), 99, small_options()),
                    std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(writes_the_course_layout_and_loads_it_back) {
  auto o = small_options();
  o.num_cubes = 2;
  o.views_per_cube = 2;
  const auto dir = temp_dir("layout");
  vl::write_cube_dataset(dir, o);
  for (const char* variant : {"clean", "noisy"})
    for (int c = 0; c < 2; ++c)
      for (int v = 0; v < 2; ++v) {
        BOOST_TEST(std::filesystem::exists(dir / variant / std::to_string(c) / (std::to_string(v) + ".png")));
        BOOST_TEST(std::filesystem::exists(dir / variant / std::to_string(c) / (std::to_string(v) + ".ply")));
      }
  BOOST_TEST(std::filesystem::exists(dir / "meta.json"));
  BOOST_TEST((vl::list_cubes(dir, vl::CubeVariant::clean) == std::vector<int>{0, 1}));
  const auto samples = vl::load_cube_samples(dir, vl::CubeVariant::noisy, {1}, 32);
  BOOST_TEST(samples.images.sizes() == torch::IntArrayRef({2, 3, 32, 32}));
  BOOST_TEST(samples.points.sizes() == torch::IntArrayRef({2, o.points_per_view, 3}));
  const auto scene = vl::make_cube_scene(1, o);
  BOOST_TEST(vt::all_close(samples.points[1], vl::sample_cube_points(scene, 1, 1, true, o).to(torch::kFloat), 0, 1e-6));
  BOOST_TEST(samples.images.max().item<float>() <= 1.0f);
  BOOST_TEST(samples.images.max().item<float>() > 0.1f);
  BOOST_CHECK_THROW(vl::parse_cube_variant("dirty"), std::invalid_argument);
  BOOST_TEST((vl::parse_cube_variant(vl::to_string(vl::CubeVariant::noisy)) == vl::CubeVariant::noisy));
  // The PNGs hold the rendered bytes exactly (loaded at their own size, no resampling).
  const auto full = vl::load_cube_samples(dir, vl::CubeVariant::clean, {1}, o.image_size);
  const auto rendered = vl::render_cube(scene, 1, o).permute({2, 0, 1}).to(torch::kFloat) / 255;
  BOOST_TEST(vt::all_close(full.images[1], rendered, 0, 1e-6));
  BOOST_CHECK_THROW(vl::load_cube_samples(dir, vl::CubeVariant::clean, {5}, 32), std::runtime_error);
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
