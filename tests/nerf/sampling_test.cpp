// Inverse-CDF sampling, packed marching and packed compositing against slow references; dense
// and packed compositing of the same samples, and the dense and packed renderers of one field,
// agree on values and gradients.
#include <cmath>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "compare_tensor.h"
#include "vc3d/rendering/compositing.h"
#include "vc3d/rendering/nerf/inverse_cdf.h"
#include "vc3d/rendering/nerf/packed_compositing.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/nerf_renderer.h"
#include "vc3d/rendering/nerf/ray_marching.h"
#include "vc3d/rendering/sdf_scene.h"
#include "vc3d/rendering/volume_renderer.h"

namespace rn = vc3d::rendering::nerf;
namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

BOOST_AUTO_TEST_SUITE(sampling)

// Reference: the inverse of the piecewise-linear CDF at u, by a per-ray scan over the bins.
BOOST_AUTO_TEST_CASE(inverse_cdf_quantiles_match_reference) {
  torch::manual_seed(5);
  const int R = 3, S = 7, n = 11;
  auto bins = std::get<0>(torch::rand({R, S + 1}, torch::kDouble).mul(4).add(2).sort(1));
  auto weights = torch::rand({R, S}, torch::kDouble);
  weights[1].zero_();  // all-zero weights: uniform in the (unequal) bins' mass of 1e-5 each
  const auto got = rn::sample_pdf(bins, weights, n, /*deterministic=*/true);
  auto expected = torch::empty({R, n}, torch::kDouble);
  for (int r = 0; r < R; ++r) {
    std::vector<double> w(S);
    double total = 0;
    for (int i = 0; i < S; ++i) total += (w[i] = weights[r][i].item<double>() + 1e-5);
    for (int k = 0; k < n; ++k) {
      const double u = (k + 0.5) / n;
      double acc = 0;
      for (int i = 0; i < S; ++i) {
        const double p = w[i] / total;
        if (u < acc + p || i == S - 1) {
          const double lo = bins[r][i].item<double>(), hi = bins[r][i + 1].item<double>();
          expected[r][k] = lo + (u - acc) / p * (hi - lo);
          break;
        }
        acc += p;
      }
    }
  }
  BOOST_TEST(all_close(got, expected, 1e-9));
}

BOOST_AUTO_TEST_CASE(random_samples_follow_the_weights) {
  auto gen = at::detail::createCPUGenerator(11);
  const auto bins = torch::linspace(0, 1, 5, torch::kDouble).unsqueeze(0);  // 4 bins of 0.25
  const auto weights = torch::tensor({{0.1, 0.0, 0.6, 0.3}}, torch::kDouble);
  const int n = 20000;
  const auto t = rn::sample_pdf(bins, weights, n, false, gen);
  BOOST_TEST(bool((t.select(0, 0).diff() >= 0).all().item<bool>()));
  const auto bin = (t * 4).floor().clamp(0, 3).to(torch::kLong).view({-1});
  const auto counts = torch::bincount(bin, {}, 4).to(torch::kDouble) / n;
  // Binomial standard error sqrt(p (1 - p) / n) <= 0.0036: 5 sigma.
  BOOST_TEST(all_close(counts, torch::tensor({0.1, 0.0, 0.6, 0.3}, torch::kDouble), 0.018));
}

BOOST_AUTO_TEST_CASE(march_without_grid_tiles_the_box) {
  // One ray along +x through the box [-1, 1]^3 from x = -3: inside from t = 2 to t = 4.
  const auto o = torch::tensor({{-3.0f, 0.1f, 0.2f}});
  const auto d = torch::tensor({{1.0f, 0.0f, 0.0f}});
  rn::MarchOptions m;
  m.aabb = {-1, -1, -1, 1, 1, 1};
  m.step_size = 0.25;
  const auto s = rn::march_rays(o, d, torch::tensor({0.0f}), torch::tensor({10.0f}), torch::Tensor(),
                                torch::Tensor(), m);
  BOOST_TEST(s.size() == 8);
  BOOST_TEST(s.t_starts[0].item<float>() == 2.0f);
  BOOST_TEST(s.t_ends[7].item<float>() == 4.0f);
  // An occupancy grid with only the cell x in [0, 1) occupied (G = 2) keeps 4 steps.
  auto occ = torch::zeros({2, 2, 2}, torch::kBool);
  occ.index_put_({1}, true);
  const auto s2 = rn::march_rays(o, d, torch::tensor({0.0f}), torch::tensor({10.0f}), occ,
                                 torch::Tensor(), m);
  BOOST_TEST(s2.size() == 4);
  BOOST_TEST(s2.t_starts[0].item<float>() == 3.0f);
  // A ray missing the box gets no samples; max_samples_per_ray stops early and reports where.
  m.max_samples_per_ray = 3;
  const auto s3 = rn::march_rays(torch::cat({o, torch::tensor({{-3.0f, 5.0f, 0.0f}})}),
                                 torch::cat({d, d}), torch::zeros({2}), torch::full({2}, 10.0f),
                                 torch::Tensor(), torch::Tensor(), m);
  BOOST_TEST(s3.size() == 3);
  BOOST_TEST(s3.offsets[2].item<std::int64_t>() == 3);
  BOOST_TEST(s3.t_next[0].item<float>() == 2.75f);
}

BOOST_AUTO_TEST_CASE(compositing_matches_per_ray_loop_and_gradients) {
  torch::manual_seed(6);
  // Three rays with 4, 0 and 3 samples.
  rn::PackedSamples s;
  s.ray_indices = torch::tensor({0, 0, 0, 0, 2, 2, 2}, torch::kLong);
  s.offsets = torch::tensor({0, 4, 4, 7}, torch::kLong);
  s.t_starts = torch::tensor({1.0f, 1.5f, 2.0f, 2.7f, 0.5f, 0.9f, 1.0f});
  s.t_ends = torch::tensor({1.5f, 2.0f, 2.7f, 3.0f, 0.9f, 1.0f, 2.0f});
  const auto sigma = torch::rand({7}, torch::kDouble) * 3;
  const auto rgb = torch::rand({7, 3}, torch::kDouble);
  const auto bg = torch::tensor({0.2, 0.3, 0.4}, torch::kDouble);
  const auto c = rn::composite_packed(sigma, rgb, s, bg);
  auto expected = torch::zeros({3, 3}, torch::kDouble);
  for (int r = 0; r < 3; ++r) {
    double T = 1, acc = 0;
    for (int i = s.offsets[r].item<int>(); i < s.offsets[r + 1].item<int>(); ++i) {
      const double delta = s.t_ends[i].item<double>() - s.t_starts[i].item<double>();
      const double w = T * (1 - std::exp(-sigma[i].item<double>() * delta));
      expected[r] += w * rgb[i];
      acc += w;
      T *= std::exp(-sigma[i].item<double>() * delta);
    }
    expected[r] += (1 - acc) * bg;
  }
  BOOST_TEST(all_close(c.rgb, expected, 1e-6));
  BOOST_TEST(all_close(c.rgb[1], bg, 1e-12));  // empty ray: background
  auto loss = [&](const torch::Tensor& sg) {
    return (rn::composite_packed(sg, rgb, s, bg).rgb * torch::tensor({1.0, -2.0, 0.5}, torch::kDouble)).sum();
  };
  BOOST_TEST(all_close(vc3d::testing::autograd_gradient(loss, sigma),
                       vc3d::testing::numerical_gradient(loss, sigma), 1e-6));
  // Chunked compositing: splitting ray 0 after two samples with the first chunk's optical depth
  // gives the same colour.
  rn::PackedSamples a, b;
  a.ray_indices = torch::tensor({0, 0}, torch::kLong);
  a.offsets = torch::tensor({0, 2}, torch::kLong);
  a.t_starts = s.t_starts.narrow(0, 0, 2);
  a.t_ends = s.t_ends.narrow(0, 0, 2);
  b = a;
  b.t_starts = s.t_starts.narrow(0, 2, 2);
  b.t_ends = s.t_ends.narrow(0, 2, 2);
  const auto ca = rn::composite_packed(sigma.narrow(0, 0, 2), rgb.narrow(0, 0, 2), a, torch::Tensor());
  const auto cb = rn::composite_packed(sigma.narrow(0, 2, 2), rgb.narrow(0, 2, 2), b, torch::Tensor(),
                                       ca.optical_depth);
  BOOST_TEST(all_close(ca.rgb[0] + cb.rgb[0] + (1 - ca.opacity[0] - cb.opacity[0]) * bg, expected[0], 1e-6));
}

// The dense renderer's compositing (compute_weights over (R, S) with deltas_from_lengths, then
// aggregate) and the packed one (composite_packed over pack_dense of the same intervals) give the
// same colour, opacity and gradients in sigma and rgb. Lengths are multiples of 1/8 (exact in
// float32, where packed samples keep their t).
BOOST_AUTO_TEST_CASE(dense_and_packed_rendering_agree_on_values_and_gradients) {
  torch::manual_seed(8);
  const int R = 5, S = 9;
  const auto t = torch::cumsum(torch::randint(1, 5, {R, S}, torch::kDouble), 1) / 8.0 + 2.0;
  const auto deltas = vc3d::rendering::deltas_from_lengths(t);  // last: 1e10
  const auto sigma = torch::rand({R, S}, torch::kDouble) * 3.0;
  const auto rgb = torch::rand({R, S, 3}, torch::kDouble);
  const auto bg = torch::tensor({0.2, 0.5, 1.0}, torch::kDouble);
  const rn::PackedSamples packed = rn::pack_dense(t, t + deltas);
  auto dense_rgb = [&](const torch::Tensor& s, const torch::Tensor& c) {
    const auto w = vc3d::rendering::compute_weights(deltas, s);
    return vc3d::rendering::aggregate(w, c) + (1 - w.sum(-1, true)) * bg;
  };
  auto packed_rgb = [&](const torch::Tensor& s, const torch::Tensor& c) {
    return rn::composite_packed(s.reshape({-1}), c.reshape({-1, 3}), packed, bg).rgb;
  };
  BOOST_TEST(all_close(packed_rgb(sigma, rgb), dense_rgb(sigma, rgb), 1e-12));
  const auto probe = torch::randn({R, 3}, torch::kDouble);
  auto by_sigma = [&](auto f) {
    return vc3d::testing::autograd_gradient([&](const torch::Tensor& s) { return (f(s, rgb) * probe).sum(); }, sigma);
  };
  auto by_rgb = [&](auto f) {
    return vc3d::testing::autograd_gradient([&](const torch::Tensor& c) { return (f(sigma, c) * probe).sum(); }, rgb);
  };
  BOOST_TEST(all_close(by_sigma(packed_rgb), by_sigma(dense_rgb), 1e-12));
  BOOST_TEST(all_close(by_rgb(packed_rgb), by_rgb(dense_rgb), 1e-12));
}

// One field interface, one stratified sampler: the course's volume renderer (dense RayBundle,
// StratifiedSampler) and the NeRF renderer's stratified sampler (packed) render the same grid
// field to the same colour, opacity and depth, with the same gradients in its parameters. The
// rays leave the field's box before max_depth, so the last sample's delta (the course's 1e10,
// the packed layout's max_depth - t) meets zero density either way.
BOOST_AUTO_TEST_CASE(dense_and_packed_renderers_agree_on_one_field) {
  torch::manual_seed(8);
  rn::GridFieldOptions g;
  g.grid.n_levels = 4;
  g.grid.log2_table_size = 10;
  g.grid.max_resolution = 32;
  g.init_scale = 0.5;
  g.aabb = {-1, -1, -1, 1, 1, 1};
  rn::GridField field(g);
  const int R = 6, S = 24;
  vr::RayBundle rays;
  rays.origins = torch::randn({R, 3});
  rays.origins = 2.5 * rays.origins / rays.origins.norm(2, 1, true);
  const auto towards = 0.3 * torch::randn({R, 3}) - rays.origins;
  rays.directions = towards / towards.norm(2, 1, true);
  rn::NerfSamplerOptions packed;
  packed.type = rn::SamplerType::stratified;
  packed.n_pts_per_ray = S;
  packed.min_depth = 0.5;
  packed.max_depth = 5.0;
  const vr::StratifiedSampler dense(S, packed.min_depth, packed.max_depth);
  const auto white = torch::ones({3});
  vr::RenderOptions options;
  options.white_background = true;
  auto parameters_gradient = [&](const torch::Tensor& loss) {
    field.zero_grad();
    loss.backward();
    return field.named_parameters()["table"].grad().clone();
  };
  // Deterministic samples (inference), then jittered ones from equal generators (training).
  const auto a = vr::render(field, dense, rays, options);
  const auto b =
      rn::render_rays(field, rays.origins, rays.directions, packed, nullptr, white, false);
  BOOST_TEST(all_close(a.color, b.rgb, 1e-5));
  BOOST_TEST(all_close(a.opacity, b.opacity, 1e-5));
  BOOST_TEST(all_close(a.depth, b.depth, 1e-4));
  BOOST_TEST(a.opacity.max().item<float>() > 0.2f);  // the field is visible, not empty
  const auto probe = torch::rand({R, 3});
  options.sampling = {true, at::detail::createCPUGenerator(3)};
  const auto at = vr::render(field, dense, rays, options);
  const auto ga = parameters_gradient((at.color * probe).sum());
  const auto bt = rn::render_rays(field, rays.origins, rays.directions, packed, nullptr, white,
                                  true, at::detail::createCPUGenerator(3));
  BOOST_TEST(all_close(at.color, bt.rgb, 1e-5));
  BOOST_TEST(!all_close(at.color, a.color, 1e-4));  // the jitter moved the samples
  const auto gb = parameters_gradient((bt.rgb * probe).sum());
  BOOST_TEST(ga.abs().sum().item<double>() > 0);
  BOOST_TEST(all_close(ga, gb, 1e-5, 1e-4));
}

// The course's SDF volume is a Field whose density depends on the sampling: without deltas it
// refuses to guess.
BOOST_AUTO_TEST_CASE(sdf_volume_needs_deltas) {
  vr::SdfVolume box(std::make_shared<vr::SphereSdf>(std::array<double, 3>{0, 0, 0}, 1.0));
  vr::FieldSamples samples{torch::zeros({4, 3}), torch::zeros({4, 3}), torch::Tensor()};
  BOOST_CHECK_THROW(box.forward(samples), c10::Error);
  samples.deltas = torch::full({4}, 0.1);
  const auto out = box.forward(samples);
  // At the centre s = -1: optical depth log 2 + 1 / beta over delta 0.1.
  BOOST_TEST(all_close(out.density, torch::full({4}, (std::log(2.0) + 20.0) / 0.1), 1e-5));
  BOOST_TEST(out.color.sizes() == torch::IntArrayRef({4, 3}));
}

// mip-NeRF 360's contraction in the L-infinity norm, written out per point: values, the
// foreground kept, continuity across |x|_inf = 1, the far limit, and the inverse.
BOOST_AUTO_TEST_CASE(contraction_values_continuity_and_inverse) {
  torch::manual_seed(11);
  const auto x = torch::randn({200, 3}, torch::kDouble) * 3;
  const auto y = rn::contract_points(x);
  for (std::int64_t i = 0; i < x.size(0); ++i) {
    const double n = x[i].abs().max().item<double>();
    const auto expect = n <= 1 ? x[i] : (2 - 1 / n) * x[i] / n;
    BOOST_TEST(all_close(y[i].unsqueeze(0), expect.unsqueeze(0), 1e-15));
  }
  BOOST_TEST(y.abs().max().item<double>() < 2.0);
  BOOST_TEST(all_close(rn::uncontract_points(y), x, 1e-12));
  // Continuity: points just inside and just outside the foreground's face map together.
  const auto inside = torch::tensor({{1.0 - 1e-9, 0.3, -0.2}}, torch::kDouble);
  const auto outside = torch::tensor({{1.0 + 1e-9, 0.3, -0.2}}, torch::kDouble);
  BOOST_TEST(all_close(rn::contract_points(inside), rn::contract_points(outside), 1e-8));
  // Resolution falls as the inverse distance: |x| = 10 and 1000 are 0.099 apart in contracted space.
  const auto far = rn::contract_points(torch::tensor({{10.0, 0.0, 0.0}, {1000.0, 0.0, 0.0}}, torch::kDouble));
  BOOST_TEST(far[0][0].item<double>() == 1.9, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(far[1][0].item<double>() == 1.999, boost::test_tools::tolerance(1e-12));
  BOOST_CHECK_THROW(rn::uncontract_points(torch::tensor({{2.0, 0.0, 0.0}}, torch::kDouble)), c10::Error);
}

// Marching unbounded space: no box clipping, steps max(step, cone_angle * t), and the occupancy
// cell of each step looked up at its contracted midpoint.
BOOST_AUTO_TEST_CASE(contracted_marching_grows_its_steps_and_reads_the_contracted_grid) {
  const auto o = torch::tensor({{0.0f, 0.0f, 0.0f}});
  const auto d = torch::tensor({{1.0f, 0.0f, 0.0f}});
  rn::MarchOptions m;
  m.aabb = {-2, -2, -2, 2, 2, 2};
  m.step_size = 0.1;
  m.contract = true;
  m.cone_angle = 0.05;
  const auto s = rn::march_rays(o, d, torch::tensor({0.0f}), torch::tensor({100.0f}), torch::Tensor(), torch::Tensor(), m);
  // Reference: the same recurrence in double, a step at a time.
  std::vector<double> starts;
  for (double t = 0; t < 100;) {
    starts.push_back(t);
    t = std::min(t + std::max(0.1, 0.05 * t), 100.0);
  }
  BOOST_REQUIRE(s.size() == std::int64_t(starts.size()));
  for (std::size_t k = 0; k < starts.size(); k += 7) BOOST_TEST(s.t_starts[std::int64_t(k)].item<double>() == starts[k], boost::test_tools::tolerance(1e-4));
  BOOST_TEST(s.t_ends[s.size() - 1].item<double>() == 100.0);
  // A grid (4^3 over [-2, 2]^3) with only the cell of contracted x in [1, 2) at y, z in [0, 1)
  // occupied keeps exactly the steps whose midpoint lies beyond x = 1 (contracted x >= 1).
  auto occ = torch::zeros({4, 4, 4}, torch::kBool);
  occ[3][2][2] = true;
  const auto kept = rn::march_rays(o + torch::tensor({{0.0f, 0.5f, 0.5f}}), d, torch::tensor({0.0f}), torch::tensor({100.0f}),
                                   occ, torch::Tensor(), m);
  const auto mid = 0.5 * (kept.t_starts + kept.t_ends);
  BOOST_TEST(kept.size() > 0);
  BOOST_TEST(mid.min().item<double>() >= 1.0);
  std::int64_t beyond = 0;
  for (std::size_t k = 0; k < starts.size(); ++k)
    beyond += 0.5 * (starts[k] + (k + 1 < starts.size() ? starts[k + 1] : 100.0)) >= 1.0;
  BOOST_TEST(kept.size() == beyond);
}

BOOST_AUTO_TEST_CASE(bad_options_are_rejected) {
  BOOST_CHECK_THROW(rn::sample_pdf(torch::zeros({2, 4}), torch::zeros({2, 4}), 3, true), c10::Error);
  BOOST_CHECK_THROW(rn::sample_pdf(torch::zeros({2, 5}), torch::zeros({2, 4}), 0, true), std::invalid_argument);
  rn::MarchOptions m;
  m.step_size = 0;
  BOOST_CHECK_THROW(rn::validate(m), std::invalid_argument);
  BOOST_CHECK_THROW(rn::pack_dense(torch::zeros({2, 4}), torch::zeros({2, 3})), c10::Error);
  BOOST_CHECK_THROW(rn::pack_dense(torch::zeros({2, 4}), torch::ones({2, 4}), torch::zeros({4})),
                    c10::Error);
}

BOOST_AUTO_TEST_SUITE_END()
