// Fitting: a sphere's centre recovered from views rendered from a known sphere.
#include <csignal>
#include <filesystem>
#include <memory>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>
#include <torch/utils.h>

#include "compare_tensor.h"
#include "test_files.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/rendering/fit_views.h"
#include "vc3d/rendering/sdf_scene.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;
using vc3d::testing::TempDir;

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

// A signal ends the fit after its epoch with the state in the checkpoint; resuming from it gives
// the uninterrupted fit's parameters bit for bit (one thread); a missing or damaged checkpoint
// is an input error.
BOOST_AUTO_TEST_CASE(interrupted_fit_resumes_to_the_uninterrupted_result) {
  torch::set_num_threads(1);
  const vr::StratifiedSampler sampler(16, 0.0, 5.0);
  auto truth = std::make_shared<vr::SdfVolume>(
      std::make_shared<vr::BoxSdf>(std::array<double, 3>{0.1, 0.0, -0.1}, std::array<double, 3>{1.2, 1.0, 1.4}));
  std::vector<vr::PosedImage> views;
  for (const auto& eye : std::vector<std::array<double, 3>>{{0, 0, -3}, {3, 0, 0}}) {
    vr::PosedImage v;
    v.camera = vr::look_at(eye, {0, 0, 0}, {0, 1, 0}, 1.0, {12, 12});
    torch::NoGradGuard no_grad;
    v.image = vr::render(*truth, sampler, v.camera).color;
    views.push_back(v);
  }
  auto box = [] {
    return std::make_shared<vr::SdfVolume>(
        std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0}, std::array<double, 3>{1, 1, 1}));
  };
  const TempDir dir{"vc3d_fit_resume"};
  vr::FitViewsOptions opts;
  opts.num_epochs = 8;
  opts.batch_size = 64;
  opts.lr = 0.02;
  auto straight = box();
  const double whole = vr::fit_views(*straight, sampler, views, opts);

  opts.checkpoint = dir.path / "checkpoint.pt";
  auto cut = box();
  std::vector<std::int64_t> epochs;
  auto stop_at_3 = [&](std::int64_t e, double) {
    epochs.push_back(e);
    if (e == 2) vc3d::request_interrupt(SIGTERM);
  };
  try {
    vr::fit_views(*cut, sampler, views, opts, stop_at_3);
    BOOST_FAIL("expected vc3d::Interrupted");
  } catch (const vc3d::Interrupted& e) {
    BOOST_TEST(e.signal() == SIGTERM);
    BOOST_TEST(std::string(e.what()) == "epoch 3 of 8");
  }
  vc3d::clear_interrupt();
  BOOST_TEST(epochs == std::vector<std::int64_t>({0, 1, 2}), boost::test_tools::per_element());
  BOOST_TEST(std::filesystem::is_regular_file(opts.checkpoint));

  auto resumed = box();
  opts.resume = true;
  epochs.clear();
  const double rest = vr::fit_views(*resumed, sampler, views, opts, [&](std::int64_t e, double) { epochs.push_back(e); });
  BOOST_TEST(epochs.front() == 3);
  BOOST_TEST(rest == whole);
  for (const auto& kv : straight->named_parameters())
    BOOST_TEST(torch::equal(kv.value(), resumed->named_parameters()[kv.key()]), kv.key());

  opts.checkpoint = dir.path / "missing.pt";
  BOOST_CHECK_THROW(vr::fit_views(*resumed, sampler, views, opts), vc3d::InputError);
  opts.checkpoint = dir.write("damaged.pt", "PK not a zip archive");
  BOOST_CHECK_THROW(vr::fit_views(*resumed, sampler, views, opts), vc3d::InputError);
  torch::set_num_threads(2);
}

BOOST_AUTO_TEST_SUITE_END()
