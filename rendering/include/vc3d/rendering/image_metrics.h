#pragma once
// Image quality metrics (PSNR, SSIM) for every renderer, tool and benchmark.

#include <torch/types.h>

namespace vc3d::rendering {

/// PSNR in dB of `image` against `reference`, both (H, W, C) in [0, 1]:
/// -10 log10(mean((image - reference)^2)); +inf when identical. TORCH_CHECKs equal shapes.
double psnr(const torch::Tensor& image, const torch::Tensor& reference);

/// SSIM (Wang et al., IEEE TIP 2004, eq. 13) with an 11x11 Gaussian window of sigma 1.5,
/// C1 = (0.01)^2, C2 = (0.03)^2 for data range 1, computed per channel over the 'valid' region and
/// averaged. image and reference (H, W, C) in [0, 1], H and W >= 11. TORCH_CHECKs shapes.
double ssim(const torch::Tensor& image, const torch::Tensor& reference);

}  // namespace vc3d::rendering
