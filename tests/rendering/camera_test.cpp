// Cameras and rays: look_at against its definition, the orbit path, Blender conversion, the NDC
// pixel grid's orientation, unit ray directions, and sample points re-projecting to their pixels.
#include <cmath>
#include <set>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/rays.h"
#include "vc3d/rendering/sampler.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

BOOST_AUTO_TEST_SUITE(camera)

BOOST_AUTO_TEST_CASE(look_at_puts_the_target_on_the_optical_axis) {
  const auto cam = vr::look_at({1.0, 2.0, -3.0}, {0.2, -0.1, 0.4}, {0, 1, 0}).to(torch::kDouble);
  // R is a rotation.
  BOOST_TEST(all_close(torch::matmul(cam.R.t(), cam.R), torch::eye(3, torch::kDouble), 1e-7));
  BOOST_TEST(std::abs(torch::det(cam.R).item<double>() - 1.0) < 1e-6);
  // The eye maps to the view origin, the target onto +Z at its distance, NDC (0, 0).
  BOOST_TEST(all_close(cam.center(), torch::tensor({1.0, 2.0, -3.0}, torch::kDouble), 1e-6));
  const auto target = torch::tensor({{0.2, -0.1, 0.4}}, torch::kDouble);
  const auto ndc = vr::world_to_ndc(target, cam);
  const double dist = std::sqrt(0.8 * 0.8 + 2.1 * 2.1 + 3.4 * 3.4);
  BOOST_TEST(all_close(ndc, torch::tensor({{0.0, 0.0, dist}}, torch::kDouble), 1e-6));
}

BOOST_AUTO_TEST_CASE(view_frame_is_x_left_y_up) {
  // Camera at (0, 0, -3) looking at the origin with up +Y: world +Y projects up (y_ndc > 0) and
  // world +X projects to the left (x_ndc > 0), PyTorch3D's convention.
  const auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0});
  const auto up = vr::world_to_ndc(torch::tensor({{0.0f, 0.5f, 0.0f}}), cam);
  const auto left = vr::world_to_ndc(torch::tensor({{0.5f, 0.0f, 0.0f}}), cam);
  BOOST_TEST(up[0][1].item<double>() == 0.5 / 3.0, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(left[0][0].item<double>() == 0.5 / 3.0, boost::test_tools::tolerance(1e-6));
  BOOST_CHECK_THROW(vr::look_at({0, 0, 0}, {0, 0, 0}, {0, 1, 0}), std::invalid_argument);
  BOOST_CHECK_THROW(vr::look_at({0, 3, 0}, {0, 0, 0}, {0, 1, 0}), std::invalid_argument);
  BOOST_CHECK_THROW(vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0}, -1.0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(orbit_follows_the_course_formula) {
  const auto cams = vr::orbit_cameras({});
  BOOST_TEST(cams.size() == 20u);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const double th = 2 * M_PI * double(i) / 20.0;
    const auto expected = torch::tensor({3 * std::cos(th + M_PI / 2), 0.0, -3 * std::sin(th + M_PI / 2)});
    BOOST_TEST(all_close(cams[i].center(), expected.to(torch::kFloat), 1e-5));
  }
  // Camera 0 sits at (0, 0, -3).
  BOOST_TEST(all_close(cams[0].center(), torch::tensor({0.0f, 0.0f, -3.0f}), 1e-6));
  vr::OrbitOptions lego;
  lego.z_up = true;
  lego.focal = 2.0;
  const auto z = vr::orbit_cameras(lego);
  BOOST_TEST(all_close(z[5].center(), torch::tensor({float(3 * std::cos(M_PI / 2 + M_PI / 2)),
                                                     float(3 * std::sin(M_PI / 2 + M_PI / 2)), 2.0f}),
                       1e-5));
  BOOST_TEST(z[5].focal_length[0] == 2.0);
  vr::OrbitOptions bad;
  bad.n_views = 0;
  BOOST_CHECK_THROW(vr::orbit_cameras(bad), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(blender_camera_sees_along_minus_z_of_its_frame) {
  // A Blender camera at (0, 0, 4) with identity rotation looks down world -Z, +X to its right.
  auto c2w = torch::eye(4, torch::kDouble);
  c2w[2][3] = 4.0;
  const double angle = 0.6911112070083618;
  const auto cam = vr::camera_from_blender(c2w, angle, {400, 400});
  BOOST_TEST(all_close(cam.center(), torch::tensor({0.0, 0.0, 4.0}, torch::kDouble), 1e-12));
  const double f = 1.0 / std::tan(angle / 2);
  BOOST_TEST(cam.focal_length[0] == f, boost::test_tools::tolerance(1e-12));
  // Origin is 4 in front; a point to the camera's right (+X world) appears on the right (x_ndc < 0).
  const auto ndc = vr::world_to_ndc(torch::tensor({{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}},
                                                  torch::kDouble), cam);
  BOOST_TEST(all_close(ndc[0], torch::tensor({0.0, 0.0, 4.0}, torch::kDouble), 1e-12));
  BOOST_TEST(ndc[1][0].item<double>() == -f / 4.0, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(ndc[2][1].item<double>() == f / 4.0, boost::test_tools::tolerance(1e-12));
  // The focal length in pixels is 0.5 W / tan(angle / 2): a pixel offset of 10 px at depth 4.
  const double fpx = 0.5 * 400 / std::tan(angle / 2);
  const auto p = vr::world_to_ndc(torch::tensor({{10.0 * 4.0 / fpx, 0.0, 0.0}}, torch::kDouble), cam);
  BOOST_TEST(-p[0][0].item<double>() * 200.0 == 10.0, boost::test_tools::tolerance(1e-9));
  BOOST_CHECK_THROW(vr::camera_from_blender(torch::eye(3), angle, {4, 4}), std::invalid_argument);
  BOOST_CHECK_THROW(vr::camera_from_blender(c2w, 0.0, {4, 4}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(pixel_grid_orientation_matches_the_course) {
  const auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0});
  const vr::ImageSize size{4, 3};  // W = 4, H = 3
  const auto xy = vr::get_pixels_from_image(size, cam);
  BOOST_TEST(xy.sizes() == torch::IntArrayRef({12, 2}));
  // Top-left (+1, +1); top-right (-1, +1); bottom-left (+1, -1); row-major.
  BOOST_TEST(all_close(xy[0], torch::tensor({1.0f, 1.0f}), 1e-7));
  BOOST_TEST(all_close(xy[3], torch::tensor({-1.0f, 1.0f}), 1e-7));
  BOOST_TEST(all_close(xy[8], torch::tensor({1.0f, -1.0f}), 1e-7));
  BOOST_TEST(all_close(xy[1], torch::tensor({1.0f / 3.0f, 1.0f}), 1e-6));
  BOOST_TEST(all_close(xy[4], torch::tensor({1.0f, 0.0f}), 1e-7));
  BOOST_TEST(all_close(vr::ndc_to_pixel(xy, size),
                       torch::stack({torch::arange(12) % 4, torch::floor_divide(torch::arange(12), 4)}, 1).to(torch::kFloat),
                       1e-5));
  BOOST_CHECK_THROW(vr::get_pixels_from_image({0, 3}, cam), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(random_pixels_are_distinct_grid_pixels) {
  const auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0});
  at::Generator gen = at::detail::createCPUGenerator(5);
  torch::Tensor idx;
  const auto xy = vr::get_random_pixels_from_image(50, {16, 8}, cam, gen, &idx);
  BOOST_TEST(xy.sizes() == torch::IntArrayRef({50, 2}));
  std::set<std::int64_t> seen;
  for (std::int64_t i = 0; i < 50; ++i) seen.insert(idx[i].item<std::int64_t>());
  BOOST_TEST(seen.size() == 50u);
  BOOST_TEST(all_close(xy, vr::get_pixels_from_image({16, 8}, cam).index_select(0, idx), 0.0));
  BOOST_CHECK_THROW(vr::get_random_pixels_from_image(129, {16, 8}, cam), std::invalid_argument);
  BOOST_CHECK_THROW(vr::get_random_pixels_from_image(0, {16, 8}, cam), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(rays_are_unit_and_samples_reproject_to_their_pixels) {
  for (const auto& cam0 : {vr::look_at({1.0, 0.5, -2.5}, {0, 0, 0}, {0, 1, 0}, 1.3, {24, 16}),
                           vr::orbit_cameras({})[7]}) {
    const auto cam = cam0.to(torch::kDouble);
    const auto size = cam.image_size;
    const auto xy = vr::get_pixels_from_image(size, cam);
    const auto rays = vr::get_rays_from_pixels(xy, size, cam);
    BOOST_TEST(all_close(rays.directions.norm(2, 1), torch::ones({xy.size(0)}, torch::kDouble), 1e-12));
    BOOST_TEST(all_close(rays.origins, cam.center().expand({xy.size(0), 3}), 1e-12));
    const auto sampled = vr::StratifiedSampler(9, 0.5, 5.0).sample(rays);
    const auto ndc = vr::world_to_ndc(sampled.sample_points, cam);  // (R, S, 3)
    // 1e-6: R was rounded to float32 by look_at, so R^T inverts it to about 1e-7.
    BOOST_TEST(all_close(ndc.narrow(-1, 0, 2), xy.unsqueeze(1).expand({xy.size(0), 9, 2}), 1e-6));
    // Depth along the axis grows with the sample length.
    BOOST_TEST((ndc.select(-1, 2).diff(1, 1) > 0).all().item<bool>());
  }
}

BOOST_AUTO_TEST_CASE(principal_point_and_focal_move_the_image) {
  auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0}, 2.0).to(torch::kDouble);
  cam.principal_point = {0.1, -0.2};
  cam.focal_length = {2.0, 1.5};
  const auto xy = torch::tensor({{0.3, 0.4}}, torch::kDouble);
  const auto rays = vr::get_rays_from_pixels(xy, cam.image_size, cam);
  const auto p = rays.origins + 2.0 * rays.directions;
  BOOST_TEST(all_close(vr::world_to_ndc(p, cam).narrow(-1, 0, 2), xy, 1e-12));
}

BOOST_AUTO_TEST_SUITE_END()
