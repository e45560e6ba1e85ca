// harmonic_embedding against a per-element loop (values, layout, gradients by finite
// differences); spherical_harmonics against the analytic answers: orthonormality on the sphere
// (midpoint quadrature in double), Y_0^0 = 1 / (2 sqrt(pi)), and the degree-1 band.
#include <cmath>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/nerf/harmonic_embedding.h"

using vc3d::testing::all_close;
namespace rn = vc3d::rendering::nerf;

BOOST_AUTO_TEST_SUITE(harmonic_embedding)

// The reference: sin and cos of x_d 2^k, one element at a time, at index k * D + d.
BOOST_AUTO_TEST_CASE(embedding_matches_a_loop_in_pytorch3d_layout) {
  const int N = 4, D = 3, K = 5;
  torch::manual_seed(31);
  const auto x = torch::randn({N, D}, torch::kDouble);
  const auto got = rn::harmonic_embedding(x, K);
  BOOST_TEST(got.size(1) == rn::harmonic_embedding_dim(D, K));
  auto expected = torch::empty({N, D * (2 * K + 1)}, torch::kDouble);
  for (int n = 0; n < N; ++n)
    for (int k = 0; k < K; ++k)
      for (int d = 0; d < D; ++d) {
        const double v = x[n][d].item<double>() * std::pow(2.0, k);
        expected[n][k * D + d] = std::sin(v);
        expected[n][K * D + k * D + d] = std::cos(v);
        expected[n][2 * K * D + d] = x[n][d].item<double>();
      }
  BOOST_TEST(all_close(got, expected, 1e-12));
  BOOST_TEST(torch::equal(rn::harmonic_embedding(x, 0), x));
  BOOST_CHECK_THROW(rn::harmonic_embedding(x, -1), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(embedding_gradients_match_finite_differences) {
  torch::manual_seed(32);
  const auto x = torch::randn({3, 2}, torch::kDouble);
  const auto probe = torch::randn({3, 2 * 9}, torch::kDouble);
  auto f = [&](const torch::Tensor& p) { return (rn::harmonic_embedding(p, 4) * probe).sum(); };
  BOOST_TEST(all_close(vc3d::testing::autograd_gradient(f, x), vc3d::testing::numerical_gradient(f, x), 1e-7));
}

BOOST_AUTO_TEST_CASE(spherical_harmonics_are_orthonormal_on_the_sphere) {
  // Midpoint rule in (theta, phi) with the sin(theta) Jacobian: int Y_i Y_j dOmega = delta_ij.
  const int n_theta = 200, n_phi = 400;
  const auto theta = (torch::arange(n_theta, torch::kDouble) + 0.5) * (M_PI / n_theta);
  const auto phi = (torch::arange(n_phi, torch::kDouble) + 0.5) * (2 * M_PI / n_phi);
  auto grids = torch::meshgrid({theta, phi}, "ij");
  const auto t = grids[0].reshape({-1}), p = grids[1].reshape({-1});
  const auto dirs = torch::stack({t.sin() * p.cos(), t.sin() * p.sin(), t.cos()}, -1);
  const auto area = t.sin() * (M_PI / n_theta) * (2 * M_PI / n_phi);  // (n)
  for (int degree = 1; degree <= 4; ++degree) {
    const auto Y = rn::spherical_harmonics(dirs, degree);  // (n, degree^2)
    BOOST_TEST(Y.size(1) == degree * degree);
    const auto gram = Y.t().mm(Y * area.unsqueeze(1));
    BOOST_TEST(all_close(gram, torch::eye(degree * degree, torch::kDouble), 1e-4));
  }
}

BOOST_AUTO_TEST_CASE(low_bands_match_their_closed_forms) {
  torch::manual_seed(33);
  auto d = torch::randn({6, 3}, torch::kDouble);
  d = d / d.norm(2, -1, true);
  const auto Y = rn::spherical_harmonics(d, 2);
  const double c0 = 0.5 / std::sqrt(M_PI), c1 = std::sqrt(3.0 / (4 * M_PI));
  BOOST_TEST(all_close(Y.select(1, 0), torch::full({6}, c0, torch::kDouble), 1e-15));
  const auto x = d.select(1, 0), y = d.select(1, 1), z = d.select(1, 2);
  BOOST_TEST(all_close(Y.narrow(1, 1, 3), torch::stack({-c1 * y, c1 * z, -c1 * x}, 1), 1e-15));
  BOOST_CHECK_THROW(rn::spherical_harmonics(d, 0), std::invalid_argument);
  BOOST_CHECK_THROW(rn::spherical_harmonics(d, 5), std::invalid_argument);
  BOOST_CHECK_THROW(rn::spherical_harmonics(torch::zeros({2, 2}), 2), c10::Error);
}

BOOST_AUTO_TEST_SUITE_END()
