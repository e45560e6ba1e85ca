// compute_weights, compute_weights_packed, aggregate, deltas_from_lengths and transmittance
// against naive per-sample loops and analytic answers, on values and gradients (finite
// differences in double), plus hard cases (1e10 densities, zero-length segments, empty rays).
#include <cmath>
#include <vector>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/compositing.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;
using vc3d::testing::autograd_gradient;
using vc3d::testing::numerical_gradient;

namespace {

// The course's recurrence, one sample at a time: w_i = T_i (1 - e^{-s_i d_i}), T_{i+1} = T_i e^{-s_i d_i}.
torch::Tensor naive_weights(const torch::Tensor& deltas, const torch::Tensor& densities) {
  const auto d = deltas.reshape({-1, deltas.size(-1)});
  const auto s = densities.reshape({-1, deltas.size(-1)});
  std::vector<torch::Tensor> rows;
  for (std::int64_t r = 0; r < d.size(0); ++r) {
    torch::Tensor T = torch::ones({}, d.options());
    std::vector<torch::Tensor> w;
    for (std::int64_t i = 0; i < d.size(1); ++i) {
      const torch::Tensor a = torch::exp(-s[r][i] * d[r][i]);
      w.push_back(T * (1 - a));
      T = T * a;
    }
    rows.push_back(torch::stack(w));
  }
  return torch::stack(rows).reshape(deltas.sizes());
}

torch::Tensor naive_aggregate(const torch::Tensor& w, const torch::Tensor& v) {
  torch::Tensor out = torch::zeros({w.size(0), v.size(-1)}, v.options());
  for (std::int64_t r = 0; r < w.size(0); ++r)
    for (std::int64_t i = 0; i < w.size(1); ++i) out[r] += w[r][i] * v[r][i];
  return out;
}

// The recurrence over packed rays: ray r owns samples [offsets[r], offsets[r + 1]).
torch::Tensor naive_packed_weights(const torch::Tensor& deltas, const torch::Tensor& densities,
                                   const std::vector<std::int64_t>& offsets) {
  std::vector<torch::Tensor> w;
  for (std::size_t r = 0; r + 1 < offsets.size(); ++r) {
    torch::Tensor T = torch::ones({}, deltas.options());
    for (std::int64_t i = offsets[r]; i < offsets[r + 1]; ++i) {
      const torch::Tensor a = torch::exp(-densities[i] * deltas[i]);
      w.push_back(T * (1 - a));
      T = T * a;
    }
  }
  return w.empty() ? torch::zeros({0}, deltas.options()) : torch::stack(w);
}

torch::Tensor offsets_tensor(const std::vector<std::int64_t>& offsets) {
  return torch::tensor(offsets, torch::kLong);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(compositing)

BOOST_AUTO_TEST_CASE(packed_weights_match_naive_loop_float_and_double) {
  torch::manual_seed(21);
  const std::vector<std::int64_t> offsets = {0, 5, 5, 12, 13, 20};  // an empty ray, a one-sample ray
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    const auto deltas = torch::rand({20}, dtype) * 0.3;
    const auto densities = torch::rand({20}, dtype) * 4.0;
    const auto w = vr::compute_weights_packed(deltas, densities, offsets_tensor(offsets));
    BOOST_TEST(w.scalar_type() == dtype);
    const double tol = dtype == torch::kFloat ? 1e-6 : 1e-13;
    BOOST_TEST(all_close(w, naive_packed_weights(deltas, densities, offsets), tol));
  }
}

BOOST_AUTO_TEST_CASE(packed_weights_gradients_match_finite_differences) {
  torch::manual_seed(22);
  const auto offsets = offsets_tensor({0, 4, 4, 9});
  const auto deltas = torch::rand({9}, torch::kDouble) * 0.4 + 0.05;
  const auto densities = torch::rand({9}, torch::kDouble) * 3.0;
  const auto probe = torch::randn({9}, torch::kDouble);
  auto by_sigma = [&](const torch::Tensor& s) {
    return (vr::compute_weights_packed(deltas, s, offsets) * probe).sum();
  };
  auto by_delta = [&](const torch::Tensor& d) {
    return (vr::compute_weights_packed(d, densities, offsets) * probe).sum();
  };
  BOOST_TEST(all_close(autograd_gradient(by_sigma, densities), numerical_gradient(by_sigma, densities), 1e-7));
  BOOST_TEST(all_close(autograd_gradient(by_delta, deltas), numerical_gradient(by_delta, deltas), 1e-7));
}

BOOST_AUTO_TEST_CASE(packed_weights_hard_cases_huge_densities_zero_lengths_initial_depth) {
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    // A 1e10 density on a 1e10 last segment, a zero-length segment with a huge density, a zero
    // density: finite weights and gradients; the zero-length segment weighs exactly 0.
    const auto deltas = torch::tensor({0.1, 0.0, 0.2, 1e10, 0.1, 0.3}, dtype);
    const auto sigmas = torch::tensor({2.0, 1e10, 0.0, 1e10, 1e10, 0.5}, dtype).requires_grad_(true);
    const auto offsets = offsets_tensor({0, 4, 6});
    const auto w = vr::compute_weights_packed(deltas, sigmas, offsets);
    BOOST_TEST(torch::isfinite(w).all().item<bool>());
    BOOST_TEST(w[1].item<double>() == 0.0);
    BOOST_TEST(w[2].item<double>() == 0.0);
    BOOST_TEST(std::abs(w.narrow(0, 0, 4).sum().item<double>() - 1.0) < 1e-6);  // opaque end
    BOOST_TEST(std::abs(w[4].item<double>() - 1.0) < 1e-6);  // the second ray stops at once
    BOOST_TEST(w[5].item<double>() == 0.0);
    w.sum().backward();
    BOOST_TEST(torch::isfinite(sigmas.grad()).all().item<bool>());
    // An initial optical depth scales the ray's weights by exp(-initial).
    const auto d = torch::tensor({0.1, 0.2, 0.3}, dtype), s = torch::tensor({1.0, 2.0, 3.0}, dtype);
    const auto one = offsets_tensor({0, 3});
    const auto scaled = vr::compute_weights_packed(d, s, one, torch::tensor({0.7}, dtype));
    BOOST_TEST(all_close(scaled, vr::compute_weights_packed(d, s, one) * std::exp(-0.7), 1e-7));
  }
}

BOOST_AUTO_TEST_CASE(dense_weights_are_packed_weights_with_a_fixed_stride) {
  torch::manual_seed(23);
  const auto deltas = torch::rand({6, 7}, torch::kDouble) * 0.3;
  const auto densities = torch::rand({6, 7}, torch::kDouble) * 5.0;
  const auto offsets = torch::arange(7, torch::kLong) * 7;
  BOOST_TEST(all_close(vr::compute_weights(deltas, densities).flatten(),
                       vr::compute_weights_packed(deltas.flatten(), densities.flatten(), offsets), 0.0));
  const auto probe = torch::randn({6, 7}, torch::kDouble);
  auto dense = [&](const torch::Tensor& s) { return (vr::compute_weights(deltas, s) * probe).sum(); };
  auto packed = [&](const torch::Tensor& s) {
    return (vr::compute_weights_packed(deltas.flatten(), s.flatten(), offsets) * probe.flatten()).sum();
  };
  BOOST_TEST(all_close(autograd_gradient(dense, densities), autograd_gradient(packed, densities), 1e-15));
}

BOOST_AUTO_TEST_CASE(packed_weights_reject_bad_offsets) {
  const auto d = torch::ones({4}), s = torch::ones({4});
  BOOST_CHECK_THROW(vr::compute_weights_packed(d, s, offsets_tensor({0, 3})), c10::Error);     // M = 4
  BOOST_CHECK_THROW(vr::compute_weights_packed(d, s, offsets_tensor({0, 3, 2, 4})), c10::Error);
  BOOST_CHECK_THROW(vr::compute_weights_packed(d, s, torch::tensor({0, 4}, torch::kInt)), c10::Error);
  BOOST_CHECK_THROW(vr::compute_weights_packed(d, s.narrow(0, 0, 3), offsets_tensor({0, 4})), c10::Error);
  BOOST_CHECK_THROW(vr::compute_weights_packed(d, s, offsets_tensor({0, 4}), torch::zeros({2})), c10::Error);
}

BOOST_AUTO_TEST_CASE(weights_match_naive_loop_float_and_double) {
  torch::manual_seed(11);
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    const auto deltas = torch::rand({3, 5, 16}, dtype) * 0.3;
    const auto densities = torch::rand({3, 5, 16}, dtype) * 4.0;
    const auto w = vr::compute_weights(deltas, densities);
    BOOST_TEST(w.scalar_type() == dtype);
    const double tol = dtype == torch::kFloat ? 1e-6 : 1e-13;
    BOOST_TEST(all_close(w, naive_weights(deltas, densities), tol));
  }
}

BOOST_AUTO_TEST_CASE(weights_gradients_match_finite_differences) {
  torch::manual_seed(12);
  const auto deltas = torch::rand({2, 7}, torch::kDouble) * 0.5 + 0.01;
  const auto densities = torch::rand({2, 7}, torch::kDouble) * 3.0;
  const auto probe = torch::rand({2, 7}, torch::kDouble);  // random linear functional of w
  auto f_sigma = [&](const torch::Tensor& s) { return (vr::compute_weights(deltas, s) * probe).sum(); };
  auto f_delta = [&](const torch::Tensor& d) { return (vr::compute_weights(d, densities) * probe).sum(); };
  BOOST_TEST(all_close(autograd_gradient(f_sigma, densities), numerical_gradient(f_sigma, densities),
                       vc3d::testing::kFdTol));
  BOOST_TEST(all_close(autograd_gradient(f_delta, deltas), numerical_gradient(f_delta, deltas),
                       vc3d::testing::kFdTol));
  // The naive loop's autograd gradient agrees too (same function, different graph).
  auto f_naive = [&](const torch::Tensor& s) { return (naive_weights(deltas, s) * probe).sum(); };
  BOOST_TEST(all_close(autograd_gradient(f_sigma, densities), autograd_gradient(f_naive, densities),
                       1e-12));
}

BOOST_AUTO_TEST_CASE(aggregate_matches_naive_loop_and_gradients) {
  torch::manual_seed(13);
  const auto w = torch::rand({4, 9}, torch::kDouble);
  const auto v = torch::rand({4, 9, 3}, torch::kDouble);
  BOOST_TEST(all_close(vr::aggregate(w, v), naive_aggregate(w, v), 1e-14));
  const auto probe = torch::rand({4, 3}, torch::kDouble);
  auto fw = [&](const torch::Tensor& x) { return (vr::aggregate(x, v) * probe).sum(); };
  auto fv = [&](const torch::Tensor& x) { return (vr::aggregate(w, x) * probe).sum(); };
  BOOST_TEST(all_close(autograd_gradient(fw, w), numerical_gradient(fw, w), vc3d::testing::kFdTol));
  BOOST_TEST(all_close(autograd_gradient(fv, v), numerical_gradient(fv, v), vc3d::testing::kFdTol));
  // Leading batch axes: (2, 3, S) with (2, 3, S, C).
  const auto w2 = torch::rand({2, 3, 5}), v2 = torch::rand({2, 3, 5, 4});
  BOOST_TEST(vr::aggregate(w2, v2).sizes() == torch::IntArrayRef({2, 3, 4}));
  BOOST_CHECK_THROW(vr::aggregate(torch::rand({2, 5}), torch::rand({2, 4, 3})), c10::Error);
}

BOOST_AUTO_TEST_CASE(homogeneous_medium_transmittance_is_exp_minus_sigma_d) {
  // Uniform density sigma over a length d cut into S segments: 1 - sum w = T = exp(-sigma d).
  const double sigma = 1.7, d = 0.9;
  for (int S : {1, 4, 64}) {
    const auto deltas = torch::full({1, S}, d / S, torch::kDouble);
    const auto densities = torch::full({1, S}, sigma, torch::kDouble);
    const auto w = vr::compute_weights(deltas, densities);
    BOOST_TEST(std::abs((1.0 - w.sum().item<double>()) - std::exp(-sigma * d)) < 1e-14);
    const auto T = vr::transmittance(densities, deltas);
    BOOST_TEST(std::abs(T.item<double>() - std::exp(-sigma * d)) < 1e-15);
  }
}

BOOST_AUTO_TEST_CASE(figure_one_transmittance_is_exp_minus_31) {
  const auto sigmas = torch::tensor({3.0, 10.0, 5.0}, torch::kDouble);
  const auto lengths = torch::tensor({2.0, 1.0, 3.0}, torch::kDouble);
  BOOST_TEST(std::abs(vr::transmittance(sigmas, lengths).item<double>() / std::exp(-31.0) - 1.0) < 1e-14);
  // Symmetric: the reversed ray sees the same optical depth.
  BOOST_TEST(vr::transmittance(sigmas.flip(0), lengths.flip(0)).item<double>() ==
             vr::transmittance(sigmas, lengths).item<double>());
}

BOOST_AUTO_TEST_CASE(huge_densities_and_last_delta_stay_finite) {
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    // Density 1e10 everywhere, last delta 1e10: the first sample takes all the weight.
    const auto lengths = torch::linspace(0.0, 1.0, 8, dtype).unsqueeze(0);
    const auto deltas = vr::deltas_from_lengths(lengths);
    BOOST_TEST(deltas[0][7].item<double>() == 1e10, boost::test_tools::tolerance(1e-6));
    auto densities = torch::full({1, 8}, 1e10, dtype).requires_grad_(true);
    const auto w = vr::compute_weights(deltas, densities);
    BOOST_TEST(torch::isfinite(w).all().item<bool>());
    BOOST_TEST(all_close(w, torch::cat({torch::ones({1, 1}, dtype), torch::zeros({1, 7}, dtype)}, 1), 0.0));
    w.sum().backward();
    BOOST_TEST(torch::isfinite(densities.grad()).all().item<bool>());
    // Zero density: all weights 0, gradient of the sum w.r.t. density is the segment length.
    auto zero = torch::zeros({1, 8}, dtype).requires_grad_(true);
    const auto w0 = vr::compute_weights(deltas.clamp_max(1.0), zero);
    BOOST_TEST(w0.abs().max().item<double>() == 0.0);
    w0.sum().backward();
    BOOST_TEST(torch::isfinite(zero.grad()).all().item<bool>());
    BOOST_TEST(zero.grad()[0][0].item<double>() == deltas[0][0].item<double>(),
               boost::test_tools::tolerance(1e-6));
  }
}

BOOST_AUTO_TEST_CASE(zero_length_segments_get_zero_weight_without_nan) {
  // Repeated lengths (padding): the duplicated samples have delta 0 even at density 1e10.
  auto lengths = torch::tensor({{0.5, 0.5, 0.5, 1.0, 2.0}}, torch::kDouble);
  auto deltas = vr::deltas_from_lengths(lengths, 1e10);
  auto densities = torch::tensor({{1e10, 1e10, 2.0, 1.0, 1.0}}, torch::kDouble).requires_grad_(true);
  const auto w = vr::compute_weights(deltas, densities);
  BOOST_TEST(w[0][0].item<double>() == 0.0);
  BOOST_TEST(w[0][1].item<double>() == 0.0);
  BOOST_TEST(all_close(w, naive_weights(deltas.detach(), densities.detach()), 1e-15));
  w.sum().backward();
  BOOST_TEST(torch::isfinite(densities.grad()).all().item<bool>());
}

BOOST_AUTO_TEST_CASE(weights_sum_to_at_most_one_and_rays_that_miss_give_zero) {
  torch::manual_seed(14);
  const auto deltas = torch::rand({100, 32}) * 0.2;
  const auto densities = torch::rand({100, 32}) * torch::rand({100, 1}) * 50;
  const auto w = vr::compute_weights(deltas, densities);
  BOOST_TEST((w >= 0).all().item<bool>());
  BOOST_TEST((w.sum(-1) <= 1.0 + 1e-6).all().item<bool>());
  const auto empty = vr::compute_weights(deltas, torch::zeros_like(deltas));
  BOOST_TEST(empty.abs().max().item<double>() == 0.0);
}

BOOST_AUTO_TEST_CASE(fused_and_torch_ops_backends_agree_on_values_and_gradients) {
  // Mixed scales in one batch: ordinary samples, zero-length segments, a run of huge densities
  // and the 1e10 last delta; both inputs get a gradient through both backends.
  using torch::indexing::Slice;
  torch::manual_seed(15);
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    auto deltas = torch::rand({6, 33}, dtype) * 0.2;
    deltas.index_put_({Slice(), 5}, 0.0);
    deltas.index_put_({Slice(), -1}, 1e10);
    auto densities = torch::rand({6, 33}, dtype) * 5;
    densities.index_put_({2, Slice(10, 14)}, 1e8);
    densities.index_put_({3}, 0.0);
    const auto probe = torch::rand({6, 33}, dtype);
    std::vector<torch::Tensor> w, gd, gs;
    for (auto backend : {vr::WeightsBackend::Fused, vr::WeightsBackend::TorchOps}) {
      auto d = deltas.clone().requires_grad_(true), s = densities.clone().requires_grad_(true);
      const auto out = vr::compute_weights(d, s, backend);
      (out * probe).sum().backward();
      w.push_back(out.detach());
      gd.push_back(d.grad());
      gs.push_back(s.grad());
    }
    const double tol = dtype == torch::kFloat ? 1e-6 : 1e-14;
    BOOST_TEST(all_close(w[0], w[1], tol));
    BOOST_TEST(all_close(gd[0], gd[1], tol, tol));
    BOOST_TEST(all_close(gs[0], gs[1], tol, tol));
    BOOST_TEST(torch::isfinite(gs[0]).all().item<bool>());
    // Zero-length segments pass no gradient to either input.
    BOOST_TEST(gs[0].select(1, 5).abs().max().item<double>() == 0.0);
    BOOST_TEST(gd[0].select(1, 5).abs().max().item<double>() == 0.0);
  }
  // Non-contiguous inputs (a transposed view) and mixed dtypes give the same weights.
  const auto d = (torch::rand({16, 4}, torch::kDouble) * 0.3).t();
  const auto s = torch::rand({4, 16}) * 3;
  BOOST_TEST(vr::compute_weights(d, s).scalar_type() == torch::kDouble);
  BOOST_TEST(all_close(vr::compute_weights(d, s, vr::WeightsBackend::Fused),
                       vr::compute_weights(d, s, vr::WeightsBackend::TorchOps), 1e-15));
}

BOOST_AUTO_TEST_CASE(fused_backend_rejects_what_it_cannot_run) {
  const auto half = torch::rand({2, 3}).to(torch::kHalf);
  BOOST_CHECK_THROW(vr::compute_weights(half, half, vr::WeightsBackend::Fused), c10::Error);
  // Auto falls back to the torch ops for a dtype the kernel does not cover.
  BOOST_TEST(vr::compute_weights(half.to(torch::kBFloat16), half.to(torch::kBFloat16)).defined());
}

BOOST_AUTO_TEST_CASE(bad_shapes_are_rejected) {
  BOOST_CHECK_THROW(vr::compute_weights(torch::rand({2, 3}), torch::rand({2, 4})), c10::Error);
  BOOST_CHECK_THROW(vr::compute_weights(torch::rand({2, 0}), torch::rand({2, 0})), c10::Error);
  BOOST_CHECK_THROW(vr::transmittance(torch::rand({3}), torch::rand({4})), c10::Error);
}

BOOST_AUTO_TEST_SUITE_END()
