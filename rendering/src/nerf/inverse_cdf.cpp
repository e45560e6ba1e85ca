#include "vc3d/rendering/nerf/inverse_cdf.h"

#include <stdexcept>
#include <string>

#include <torch/utils.h>

namespace vc3d::rendering::nerf {

torch::Tensor sample_pdf(const torch::Tensor& bins, const torch::Tensor& weights, int n_samples,
                         bool deterministic, c10::optional<at::Generator> generator) {
  if (n_samples < 1)
    throw std::invalid_argument("sample_pdf: n_samples = " + std::to_string(n_samples) +
                                ", expected >= 1");
  TORCH_CHECK(weights.dim() == 2, "sample_pdf: weights must be (R, S), got ", weights.sizes());
  TORCH_CHECK(bins.dim() == 2 && bins.size(0) == weights.size(0) &&
                  bins.size(1) == weights.size(1) + 1,
              "sample_pdf: bins must be (R, S + 1) = (", weights.size(0), ", ",
              weights.size(1) + 1, "), got ", bins.sizes());
  torch::NoGradGuard no_grad;
  const std::int64_t R = weights.size(0), S = weights.size(1);
  const auto w = weights.detach().clamp_min(0) + 1e-5;
  const auto pdf = w / w.sum(-1, true);
  auto cdf = torch::cat({torch::zeros({R, 1}, pdf.options()), pdf.cumsum(-1)}, -1);  // (R, S+1)
  cdf.select(1, S).fill_(1.0);
  torch::Tensor u;
  if (deterministic) {
    u = ((torch::arange(n_samples, pdf.options()) + 0.5) / n_samples).expand({R, n_samples}).contiguous();
  } else {
    u = std::get<0>(torch::rand({R, n_samples}, generator, pdf.options()).sort(-1));
  }
  // Bin i with cdf[i] <= u < cdf[i + 1].
  const auto above = torch::searchsorted(cdf, u, /*out_int32=*/false, /*right=*/true).clamp(1, S);
  const auto below = above - 1;
  const auto cdf_lo = cdf.gather(1, below), cdf_hi = cdf.gather(1, above);
  const auto b = bins.detach().to(pdf.scalar_type());
  const auto bin_lo = b.gather(1, below), bin_hi = b.gather(1, above);
  const auto denom = cdf_hi - cdf_lo;
  const auto frac = torch::where(denom > 1e-12, (u - cdf_lo) / denom.clamp_min(1e-12), torch::zeros_like(u));
  return (bin_lo + frac * (bin_hi - bin_lo)).to(bins.scalar_type());
}

}  // namespace vc3d::rendering::nerf
