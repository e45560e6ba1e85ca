// Camera paths (camera_paths.h): the interpolated path starts, passes and ends on the training
// cameras and moves continuously between them; the spiral looks at its focus from around the
// mean pose; the orbit about an estimated up axis is the course's lego orbit when up is +Z.
#include <cmath>

#include <boost/test/unit_test.hpp>

#include "fixture.h"
#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/nerf/camera_paths.h"
#include "vc3d/rendering/nerf/capture_dataset.h"

namespace vr = vc3d::rendering;
namespace rn = vc3d::rendering::nerf;

namespace {

// An object capture: V cameras on an uneven arc around the origin, looking at it, +Z up.
torch::Tensor arc_cameras(int V) {
  std::vector<torch::Tensor> poses;
  for (int v = 0; v < V; ++v) {
    const double a = 0.3 * v + 0.05 * v * v;  // uneven spacing
    poses.push_back(vc3d::testing::look_at_pose({4 * std::cos(a), 4 * std::sin(a), 1.0 + 0.2 * std::sin(3.0 * v)}, {0, 0, 0}, {0, 0, 1}));
  }
  return torch::stack(poses);
}

double angle_between(const torch::Tensor& a, const torch::Tensor& b) {  // rotations (3, 3)
  const double c = 0.5 * ((a.transpose(0, 1).mm(b)).trace().item<double>() - 1);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

}  // namespace

BOOST_AUTO_TEST_SUITE(camera_paths)

BOOST_AUTO_TEST_CASE(the_interpolated_path_passes_through_every_camera_continuously) {
  const int V = 6, per_segment = 10;
  const auto cams = arc_cameras(V);
  const auto path = rn::interpolate_poses(cams, 1 + per_segment * (V - 1));
  BOOST_TEST(path.size(0) == 1 + per_segment * (V - 1));
  for (int v = 0; v < V; ++v)  // frame per_segment * v is camera v
    BOOST_TEST(torch::allclose(path[per_segment * v], cams[v], 1e-9, 1e-9), "camera " << v);
  // Continuity: no jump between consecutive frames larger than 2x the longest camera gap / frames
  // per segment, in position and in angle; every rotation orthonormal.
  double gap = 0, turn = 0;
  for (int v = 0; v + 1 < V; ++v) {
    gap = std::max(gap, (cams[v + 1].narrow(0, 0, 3).select(1, 3) - cams[v].narrow(0, 0, 3).select(1, 3)).norm().item<double>());
    turn = std::max(turn, angle_between(cams[v].narrow(0, 0, 3).narrow(1, 0, 3), cams[v + 1].narrow(0, 0, 3).narrow(1, 0, 3)));
  }
  for (std::int64_t k = 0; k + 1 < path.size(0); ++k) {
    const auto a = path[k].narrow(0, 0, 3), b = path[k + 1].narrow(0, 0, 3);
    BOOST_TEST((b.select(1, 3) - a.select(1, 3)).norm().item<double>() <= 2 * gap / per_segment);
    BOOST_TEST(angle_between(a.narrow(1, 0, 3), b.narrow(1, 0, 3)) <= 1.01 * turn / per_segment + 1e-9);
    const auto r = a.narrow(1, 0, 3);
    BOOST_TEST(torch::allclose(r.transpose(0, 1).mm(r), torch::eye(3, torch::kDouble), 1e-9, 1e-9));
  }
  // C1 at a camera: the velocity just before and just after it agree (to the spline's order).
  const int k = per_segment * 2;
  const auto before = path[k].select(1, 3) - path[k - 1].select(1, 3);
  const auto after = path[k + 1].select(1, 3) - path[k].select(1, 3);
  BOOST_TEST((before - after).norm().item<double>() < 0.2 * after.norm().item<double>());
  BOOST_CHECK_THROW(rn::interpolate_poses(cams.narrow(0, 0, 1), 10), std::invalid_argument);
  BOOST_CHECK_THROW(rn::interpolate_poses(cams, 1), std::invalid_argument);
  BOOST_CHECK_THROW(rn::interpolate_poses(torch::zeros({3, 2, 4}, torch::kDouble), 5), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(the_spiral_looks_at_its_focus_from_around_the_mean_pose) {
  // A forward-facing capture: cameras on the plane z = 0 in a 0.4 x 0.2 patch, looking down -Z.
  std::vector<torch::Tensor> poses;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) {
      auto m = torch::eye(4, torch::kDouble);
      m[0][3] = -0.2 + 0.4 * i / 3;
      m[1][3] = -0.1 + 0.2 * j / 2;
      poses.push_back(m);
    }
  const auto cams = torch::stack(poses);
  const double near = 1.0, far = 10.0;
  const auto spiral = rn::spiral_poses(cams, 40, near, far);
  const double focus = 1.0 / (0.25 / (0.9 * near) + 0.75 / (5.0 * far));
  for (std::int64_t k = 0; k < spiral.size(0); ++k) {
    const auto m = spiral[k];
    const auto eye = m.narrow(0, 0, 3).select(1, 3);
    const auto forward = -m.narrow(0, 0, 3).select(1, 2);
    const auto to_focus = torch::tensor({0.0, 0.0, -focus}, torch::kDouble) - eye;
    // The viewing axis passes through the focus point.
    BOOST_TEST(torch::linalg_cross(forward, to_focus / to_focus.norm()).norm().item<double>() < 1e-9);
    BOOST_TEST(std::abs(eye[0].item<double>()) <= 0.2 + 1e-9);  // within the 90th-percentile radii
    BOOST_TEST(std::abs(eye[1].item<double>()) <= 0.1 + 1e-9);
    BOOST_TEST(m[1][1].item<double>() > 0.9);  // up stays up
  }
  // theta = 0: the eye at the mean centre plus the x radius.
  const double rx = spiral[0][0][3].item<double>();
  BOOST_TEST(rx > 0.15);
  BOOST_TEST(std::abs(spiral[0][1][3].item<double>()) < 1e-12);
  BOOST_CHECK_THROW(rn::spiral_poses(cams, 0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(the_orbit_about_plus_z_is_the_course_orbit_and_up_is_estimated) {
  vr::OrbitOptions o;
  o.n_views = 8;
  o.radius = 4;
  o.z_up = true;
  o.height = 2;
  o.focal = 2;
  o.image_size = {32, 32};
  const auto course = vr::orbit_cameras(o);
  const auto poses = rn::orbit_poses({0, 0, 1}, 4, 2, 8);
  rn::PixelCamera pixels;
  pixels.width = pixels.height = 32;
  pixels.fx = pixels.fy = 32;  // NDC focal 2
  pixels.cx = pixels.cy = 16;
  for (int k = 0; k < 8; ++k) {
    const auto cam = rn::camera_from_pixels(poses[k], pixels);
    BOOST_TEST(torch::allclose(cam.center().to(torch::kDouble), course[k].center().to(torch::kDouble), 1e-5, 1e-5));
    BOOST_TEST(torch::allclose(cam.R.to(torch::kDouble), course[k].R.to(torch::kDouble), 1e-5, 1e-5));
  }
  // A capture whose up is +Y (tilted cameras around it): the estimate is +Y, and the orbit
  // about it keeps its height along +Y and its radius around the axis.
  std::vector<torch::Tensor> tilted;
  for (int v = 0; v < 12; ++v) {
    const double a = 2 * M_PI * v / 12;
    tilted.push_back(vc3d::testing::look_at_pose({3 * std::cos(a), 0.5, 3 * std::sin(a)}, {0, 0, 0}, {0.1 * std::cos(3 * a), 1, 0.1 * std::sin(3 * a)}));
  }
  const auto up = rn::estimate_up(torch::stack(tilted));
  BOOST_TEST(up[1] > 0.99);
  const auto around_y = rn::orbit_poses(up, 3, 0.5, 6);
  for (int k = 0; k < 6; ++k) {
    const auto eye = around_y[k].narrow(0, 0, 3).select(1, 3);
    const auto u = torch::tensor({up[0], up[1], up[2]}, torch::kDouble);
    BOOST_TEST(eye.dot(u).item<double>() == 0.5, boost::test_tools::tolerance(1e-9));
    BOOST_TEST((eye - eye.dot(u) * u).norm().item<double>() == 3.0, boost::test_tools::tolerance(1e-9));
  }
  // Up axes that cancel (half the cameras upside down) give no estimate.
  std::vector<torch::Tensor> flipped = {vc3d::testing::look_at_pose({3, 0, 0}, {0, 0, 0}, {0, 0, 1}),
                                        vc3d::testing::look_at_pose({3, 0, 0}, {0, 0, 0}, {0, 0, -1})};
  BOOST_CHECK_THROW(rn::estimate_up(torch::stack(flipped)), std::invalid_argument);
  BOOST_CHECK_THROW(rn::orbit_poses({0, 0, 0}, 1, 0, 4), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
