// SDF shapes against hand-derived distances; the course's opacity mapping against its formula.
#include <cmath>

#include <boost/test/unit_test.hpp>
#include <torch/autograd.h>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/compositing.h"
#include "vc3d/rendering/sdf_scene.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

BOOST_AUTO_TEST_SUITE(sdf_scene)

BOOST_AUTO_TEST_CASE(box_distances_by_hand) {
  vr::BoxSdf box({0.5, 0.0, 0.0}, {2.0, 1.0, 4.0});  // half sizes (1, 0.5, 2)
  const auto p = torch::tensor({{0.5f, 0.0f, 0.0f},    // centre: -0.5 (nearest face in y)
                                {2.5f, 0.0f, 0.0f},    // 1 beyond the +x face
                                {2.5f, 1.5f, 3.0f},    // beyond the corner by (1, 1, 1)
                                {0.5f, 0.4f, 0.0f}});  // inside, 0.1 from the +y face
  BOOST_TEST(all_close(box.forward(p), torch::tensor({-0.5f, 1.0f, float(std::sqrt(3.0)), -0.1f}), 1e-6));
  BOOST_CHECK_THROW(vr::BoxSdf({0, 0, 0}, {1.0, 0.0, 1.0}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(sphere_and_torus_distances_by_hand) {
  vr::SphereSdf sphere({0.0, 1.0, 0.0}, 0.5);
  BOOST_TEST(all_close(sphere.forward(torch::tensor({{0.0f, 1.0f, 0.0f}, {0.0f, 3.0f, 0.0f}})),
                       torch::tensor({-0.5f, 1.5f}), 1e-6));
  vr::TorusSdf torus({0.0, 0.0, 0.0}, {1.0, 0.25});  // ring in the XY plane
  BOOST_TEST(all_close(torus.forward(torch::tensor({{1.0f, 0.0f, 0.0f},    // on the core circle
                                                    {0.0f, 0.0f, 0.0f},    // centre hole
                                                    {0.0f, 2.0f, 0.0f},    // outside in the plane
                                                    {1.0f, 0.0f, 1.0f}})), // above the core
                       torch::tensor({-0.25f, 0.75f, 0.75f, 0.75f}), 1e-6));
  BOOST_CHECK_THROW(vr::SphereSdf({0, 0, 0}, -1.0), std::invalid_argument);
  BOOST_CHECK_THROW(vr::TorusSdf({0, 0, 0}, {1.0, 0.0}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(sdf_gradients_are_unit_outside) {
  torch::manual_seed(31);
  vr::BoxSdf box({0, 0, 0}, {1, 1, 1});
  vr::SphereSdf sphere({0, 0, 0}, 1.0);
  auto p = (torch::randn({200, 3}, torch::kDouble) * 3).requires_grad_(true);
  box.to(torch::kDouble);
  sphere.to(torch::kDouble);
  for (vr::SdfShape* shape : std::initializer_list<vr::SdfShape*>{&box, &sphere}) {
    const auto s = shape->forward(p);
    const auto g = torch::autograd::grad({s.sum()}, {p})[0];
    const auto outside = s.detach() > 0.05;
    BOOST_TEST(all_close(g.norm(2, 1).masked_select(outside),
                         torch::ones({outside.sum().item<std::int64_t>()}, torch::kDouble), 1e-9));
  }
}

BOOST_AUTO_TEST_CASE(optical_depth_is_minus_log_one_minus_course_opacity) {
  for (double alpha : {1.0, 0.7}) {
    const auto s = torch::linspace(-0.5, 0.5, 101, torch::kDouble);
    const double beta = 0.05;
    const auto a = torch::where(s > 0, alpha * 0.5 * torch::exp(-s / beta),
                                alpha * (1 - 0.5 * torch::exp(s / beta)));
    BOOST_TEST(all_close(vr::sdf_optical_depth(s, alpha, beta), -torch::log(1 - a), 1e-10, 1e-10));
  }
  // Deep inside, 1 - a underflows to 0 in float; the log form stays finite: log 2 - s / beta.
  auto deep = torch::tensor({-100.0f, -1.0f, 0.0f, 1.0f, 100.0f}).requires_grad_(true);
  const auto od = vr::sdf_optical_depth(deep, 1.0, 0.05);
  BOOST_TEST(torch::isfinite(od).all().item<bool>());
  BOOST_TEST(od[0].item<double>() == std::log(2.0) + 2000.0, boost::test_tools::tolerance(1e-6));
  od.sum().backward();
  BOOST_TEST(torch::isfinite(deep.grad()).all().item<bool>());
  BOOST_CHECK_THROW(vr::sdf_optical_depth(deep, 0.0, 0.05), c10::Error);
}

BOOST_AUTO_TEST_CASE(volume_density_gives_each_sample_the_course_opacity) {
  // sigma_i delta_i = -log(1 - a(s_i)) for any spacing, including the last (delta = 1e10).
  auto sphere = std::make_shared<vr::SphereSdf>(std::array<double, 3>{0, 0, 0}, 1.0);
  vr::SdfVolume volume(sphere);
  volume.to(torch::kDouble);
  const auto lengths = torch::tensor({1.0, 1.9, 2.0, 2.0, 2.6, 4.5}, torch::kDouble);
  const auto origin = torch::tensor({0.0, 0.0, -3.0}, torch::kDouble);
  const auto direction = torch::tensor({0.0, 0.0, 1.0}, torch::kDouble);
  vr::FieldSamples samples;
  samples.points = origin + lengths.unsqueeze(-1) * direction;
  samples.directions = direction.expand({6, 3});
  samples.deltas = vr::deltas_from_lengths(lengths.unsqueeze(0)).squeeze(0);
  const auto out = volume.forward(samples);
  const auto s = (lengths - 3.0).abs() - 1.0;
  const auto expected = vr::sdf_optical_depth(s, 1.0, 0.05);
  const auto od = out.density * samples.deltas;
  BOOST_TEST(od[2].item<double>() == 0.0);  // zero-length segment
  const auto keep = torch::tensor({0, 1, 3, 4, 5});
  BOOST_TEST(all_close(od.index_select(0, keep), expected.index_select(0, keep), 1e-9, 1e-9));
  // Rainbow colour: clamp(|p - c|, 0.02, 0.98).
  BOOST_TEST(all_close(out.color[0], torch::tensor({0.02, 0.02, 0.98}, torch::kDouble), 1e-12));
  BOOST_TEST(all_close(out.color[4], torch::tensor({0.02, 0.02, 0.4}, torch::kDouble), 1e-12));
}

BOOST_AUTO_TEST_SUITE_END()
