// StratifiedSampler: deterministic linspace samples for rendering, jittered strata for training.
#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/rays.h"
#include "vc3d/rendering/sampler.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

namespace {
vr::RayBundle some_rays(std::int64_t n) {
  torch::manual_seed(3);
  vr::RayBundle rays;
  rays.origins = torch::randn({n, 3});
  auto d = torch::randn({n, 3});
  rays.directions = d / d.norm(2, 1, true);
  return rays;
}
}  // namespace

BOOST_AUTO_TEST_SUITE(sampler)

BOOST_AUTO_TEST_CASE(rendering_samples_are_linspace_near_far) {
  const auto rays = some_rays(5);
  const vr::StratifiedSampler sampler(64, 0.0, 5.0);
  const auto s = sampler.sample(rays);
  BOOST_TEST(s.sample_lengths.sizes() == torch::IntArrayRef({5, 64}));
  BOOST_TEST(s.sample_points.sizes() == torch::IntArrayRef({5, 64, 3}));
  BOOST_TEST(all_close(s.sample_lengths[3], torch::linspace(0.0, 5.0, 64), 1e-6));
  BOOST_TEST(all_close(s.sample_points,
                       rays.origins.unsqueeze(1) + s.sample_lengths.unsqueeze(-1) * rays.directions.unsqueeze(1),
                       1e-6));
  // Deterministic.
  BOOST_TEST(all_close(sampler.sample(rays).sample_lengths, s.sample_lengths, 0.0));
  BOOST_TEST(sampler.samples_per_ray() == 64);
}

BOOST_AUTO_TEST_CASE(training_samples_are_jittered_within_strata) {
  const auto rays = some_rays(2000);
  const vr::StratifiedSampler sampler(8, 1.0, 3.0);
  vr::SampleContext ctx;
  ctx.training = true;
  ctx.generator = at::detail::createCPUGenerator(9);
  const auto t = sampler.sample(rays, ctx).sample_lengths;
  const auto grid = torch::linspace(1.0, 3.0, 8);
  const double half = 0.5 * 2.0 / 7.0;
  const auto lo = (grid - half).clamp_min(1.0), hi = (grid + half).clamp_max(3.0);
  BOOST_TEST((t >= lo).all().item<bool>());
  BOOST_TEST((t <= hi).all().item<bool>());
  BOOST_TEST((t.diff(1, 1) >= 0).all().item<bool>());
  // Jitter covers each stratum: means near the stratum centres, not the grid.
  const auto mean = t.mean(0);
  BOOST_TEST(all_close(mean, 0.5 * (lo + hi), 0.01));
  // Different draws differ; the same seed repeats.
  vr::SampleContext again = ctx;
  again.generator = at::detail::createCPUGenerator(9);
  BOOST_TEST(all_close(sampler.sample(rays, again).sample_lengths, t, 0.0));
  BOOST_TEST(!torch::allclose(sampler.sample(rays, ctx).sample_lengths, t));
}

BOOST_AUTO_TEST_CASE(bad_options_are_rejected) {
  BOOST_CHECK_THROW(vr::StratifiedSampler(0, 0.0, 1.0), std::invalid_argument);
  BOOST_CHECK_THROW(vr::StratifiedSampler(4, 2.0, 1.0), std::invalid_argument);
  BOOST_CHECK_THROW(vr::StratifiedSampler(4, -1.0, 1.0), std::invalid_argument);
  vr::RayBundle bad;
  bad.origins = torch::zeros({3, 2});
  bad.directions = torch::zeros({3, 2});
  BOOST_CHECK_THROW(vr::StratifiedSampler(4, 0.0, 1.0).sample(bad), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
