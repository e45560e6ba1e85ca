// Point splatting: a point on a pixel centre paints it with full alpha; nearer points cover
// farther ones; points behind the camera are dropped.
#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/point_splat.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

BOOST_AUTO_TEST_SUITE(point_splat)

BOOST_AUTO_TEST_CASE(single_points_and_occlusion) {
  const auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0}, 1.0, {21, 21});
  vr::PointSplatOptions opts;
  opts.radius = 0.05;  // about half a pixel: one pixel per point
  // On the axis: the centre pixel (10, 10).
  const auto img = vr::splat_points(torch::tensor({{0.0f, 0.0f, 0.0f}}), torch::tensor({0.2f, 0.5f, 0.9f}), cam, opts);
  BOOST_TEST(all_close(img[10][10], torch::tensor({0.2f, 0.5f, 0.9f}), 1e-6));
  BOOST_TEST(img.sum().item<double>() == 1.6, boost::test_tools::tolerance(1e-5));
  // World +X is to the left: x_ndc = 0.1 at depth 3 -> world x = 0.3, column 9 (one left of centre).
  const auto left = vr::splat_points(torch::tensor({{0.3f, 0.0f, 0.0f}}), torch::tensor({1.0f, 1.0f, 1.0f}), cam, opts);
  BOOST_TEST(left[10][9].sum().item<double>() == 3.0, boost::test_tools::tolerance(1e-5));
  // Two points on one pixel: the nearer (red) covers the farther (green) fully at alpha 1.
  const auto both = vr::splat_points(torch::tensor({{0.0f, 0.0f, 1.0f}, {0.0f, 0.0f, -1.0f}}),
                                     torch::tensor({{0.0f, 1.0f, 0.0f}, {1.0f, 0.0f, 0.0f}}), cam, opts);
  BOOST_TEST(all_close(both[10][10], torch::tensor({1.0f, 0.0f, 0.0f}), 1e-6));
  // Behind the camera: nothing; background shows.
  opts.background = {0.1, 0.1, 0.1};
  const auto behind = vr::splat_points(torch::tensor({{0.0f, 0.0f, -5.0f}}), torch::tensor({1.0f, 1.0f, 1.0f}), cam, opts);
  BOOST_TEST(all_close(behind, torch::full({21, 21, 3}, 0.1f), 1e-6));
  opts.radius = 0;
  BOOST_CHECK_THROW(vr::splat_points(torch::zeros({1, 3}), torch::ones({3}), cam, opts), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
