// Fitting: a sphere's centre recovered from views rendered from a known sphere.
#include <memory>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>
#include <torch/utils.h>

#include "compare_tensor.h"
#include "vc3d/rendering/fit_views.h"
#include "vc3d/rendering/sdf_scene.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

BOOST_AUTO_TEST_SUITE(fit_views)

BOOST_AUTO_TEST_CASE(recovers_a_sphere_centre) {
  torch::manual_seed(51);
  const vr::StratifiedSampler sampler(48, 0.0, 5.0);
  auto truth = std::make_shared<vr::SdfVolume>(
      std::make_shared<vr::SphereSdf>(std::array<double, 3>{0.2, -0.15, 0.1}, 0.8));
  std::vector<vr::PosedImage> views;
  for (const auto& eye : std::vector<std::array<double, 3>>{{0, 0, -3}, {3, 0, 0}, {0, 3, 0.01}}) {
    vr::PosedImage v;
    v.camera = vr::look_at(eye, {0, 0, 0}, {0, 1, 0}, 1.0, {24, 24});
    torch::NoGradGuard no_grad;
    v.image = vr::render(*truth, sampler, v.camera).color;
    views.push_back(v);
  }
  auto shape = std::make_shared<vr::SphereSdf>(std::array<double, 3>{0.0, 0.0, 0.0}, 0.8);
  shape->radius_.requires_grad_(false);
  vr::SdfVolume fitted(shape);
  fitted.feature_.requires_grad_(false);
  vr::FitViewsOptions opts;
  opts.num_epochs = 150;
  opts.batch_size = 256;
  opts.lr = 0.01;
  std::vector<double> losses;
  const double loss = vr::fit_views(fitted, sampler, views, opts, [&](std::int64_t, double l) { losses.push_back(l); });
  BOOST_TEST(losses.size() == 150u);
  BOOST_TEST(loss < 0.1 * losses.front());
  BOOST_TEST(all_close(shape->center_, torch::tensor({0.2f, -0.15f, 0.1f}), 0.02));
  BOOST_CHECK_THROW(vr::fit_views(fitted, sampler, {}, opts), std::invalid_argument);
  opts.lr = 0;
  BOOST_CHECK_THROW(vr::fit_views(fitted, sampler, views, opts), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
