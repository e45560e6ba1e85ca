// psnr against its analytic value for a constant error; ssim against a per-pixel loop over the
// 11x11 Gaussian windows (Wang et al. 2004, eq. 13) on a small image, and its analytic values
// (1 for identical images, the closed form for a constant image against a brighter one).
#include <cmath>
#include <limits>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "vc3d/rendering/image_metrics.h"

namespace vr = vc3d::rendering;

namespace {

// SSIM by the definition: for every valid 11x11 window and channel, Gaussian-weighted means,
// variances and covariance, then the mean of the SSIM map.
double naive_ssim(const torch::Tensor& a, const torch::Tensor& b) {
  const auto x = a.to(torch::kDouble), y = b.to(torch::kDouble);
  const int H = int(x.size(0)), W = int(x.size(1)), C = int(x.size(2));
  double g[11], total = 0;
  for (int i = 0; i < 11; ++i) total += (g[i] = std::exp(-(i - 5.0) * (i - 5.0) / (2 * 1.5 * 1.5)));
  const double c1 = 1e-4, c2 = 9e-4;
  double sum = 0;
  int count = 0;
  for (int c = 0; c < C; ++c)
    for (int r = 0; r + 11 <= H; ++r)
      for (int q = 0; q + 11 <= W; ++q) {
        double mx = 0, my = 0, xx = 0, yy = 0, xy = 0;
        for (int i = 0; i < 11; ++i)
          for (int j = 0; j < 11; ++j) {
            const double w = g[i] * g[j] / (total * total);
            const double u = x[r + i][q + j][c].item<double>(), v = y[r + i][q + j][c].item<double>();
            mx += w * u;
            my += w * v;
            xx += w * u * u;
            yy += w * v * v;
            xy += w * u * v;
          }
        const double sx = xx - mx * mx, sy = yy - my * my, sxy = xy - mx * my;
        sum += ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sx + sy + c2));
        ++count;
      }
  return sum / count;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(image_metrics)

BOOST_AUTO_TEST_CASE(psnr_of_a_constant_error_is_minus_ten_log_of_its_square) {
  torch::manual_seed(41);
  const auto ref = torch::rand({8, 9, 3}) * 0.8;
  BOOST_TEST(std::abs(vr::psnr(ref + 0.1, ref) - 20.0) < 1e-5);
  BOOST_TEST(std::abs(vr::psnr(ref, ref - 0.01) - 40.0) < 1e-3);
  BOOST_TEST(vr::psnr(ref, ref) == std::numeric_limits<double>::infinity());
  BOOST_CHECK_THROW(vr::psnr(ref, ref.narrow(0, 0, 4)), c10::Error);
}

BOOST_AUTO_TEST_CASE(ssim_matches_the_windowed_definition) {
  torch::manual_seed(42);
  const auto a = torch::rand({14, 16, 2}, torch::kDouble);
  const auto b = (a + 0.2 * torch::randn({14, 16, 2}, torch::kDouble)).clamp(0, 1);
  BOOST_TEST(std::abs(vr::ssim(a, b) - naive_ssim(a, b)) < 1e-12);
  BOOST_TEST(std::abs(vr::ssim(a, a) - 1.0) < 1e-12);
  // Constant images m and n: variances vanish, SSIM = (2 m n + c1) / (m^2 + n^2 + c1).
  const double m = 0.3, n = 0.6, c1 = 1e-4;
  const double expected = (2 * m * n + c1) / (m * m + n * n + c1);
  BOOST_TEST(std::abs(vr::ssim(torch::full({12, 12, 3}, m), torch::full({12, 12, 3}, n)) - expected) < 1e-6);
  BOOST_CHECK_THROW(vr::ssim(torch::zeros({10, 12, 3}), torch::zeros({10, 12, 3})), c10::Error);
}

BOOST_AUTO_TEST_SUITE_END()
