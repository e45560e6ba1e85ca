#include "vc3d/rendering/image_metrics.h"

#include <cmath>
#include <limits>

#include <torch/utils.h>

namespace vc3d::rendering {

double psnr(const torch::Tensor& image, const torch::Tensor& reference) {
  TORCH_CHECK(image.sizes() == reference.sizes(), "psnr: shapes differ, ", image.sizes(), " vs ",
              reference.sizes());
  const double mse = (image.to(torch::kDouble) - reference.to(torch::kDouble)).pow(2).mean().item<double>();
  if (mse <= 0) return std::numeric_limits<double>::infinity();
  return -10.0 * std::log10(mse);
}

double ssim(const torch::Tensor& image, const torch::Tensor& reference) {
  TORCH_CHECK(image.sizes() == reference.sizes(), "ssim: shapes differ, ", image.sizes(), " vs ",
              reference.sizes());
  TORCH_CHECK(image.dim() == 3 && image.size(0) >= 11 && image.size(1) >= 11,
              "ssim: images must be (H, W, C) with H, W >= 11, got ", image.sizes());
  torch::NoGradGuard no_grad;
  const auto x = image.to(torch::kDouble).permute({2, 0, 1}).unsqueeze(1);  // (C, 1, H, W)
  const auto y = reference.to(torch::kDouble).permute({2, 0, 1}).unsqueeze(1);
  const auto r = torch::arange(11, torch::kDouble) - 5.0;
  auto g = torch::exp(-(r * r) / (2 * 1.5 * 1.5));
  g = g / g.sum();
  const auto window = (g.unsqueeze(1) * g.unsqueeze(0)).view({1, 1, 11, 11});
  auto filt = [&](const torch::Tensor& t) { return torch::conv2d(t, window); };
  const auto mx = filt(x), my = filt(y);
  const auto sxx = filt(x * x) - mx * mx, syy = filt(y * y) - my * my, sxy = filt(x * y) - mx * my;
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  const auto map = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sxx + syy + c2));
  return map.mean().item<double>();
}

}  // namespace vc3d::rendering
