#include "vc3d/rendering/nerf/harmonic_embedding.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace vc3d::rendering::nerf {

torch::Tensor harmonic_embedding(const torch::Tensor& x, int n_frequencies) {
  if (n_frequencies < 0)
    throw std::invalid_argument("harmonic_embedding: n_frequencies = " +
                                std::to_string(n_frequencies) + ", expected >= 0");
  TORCH_CHECK(x.dim() >= 1, "harmonic_embedding: x must have a last dimension");
  if (n_frequencies == 0) return x;
  const auto freqs = torch::pow(2.0, torch::arange(n_frequencies, x.options()));  // (K)
  // (..., D, 1) * (K) -> (..., D, K) -> (..., K, D) -> (..., K * D)
  auto scaled = (x.unsqueeze(-1) * freqs).transpose(-1, -2).flatten(-2);
  return torch::cat({torch::sin(scaled), torch::cos(scaled), x}, -1);
}

int harmonic_embedding_dim(int dim, int n_frequencies) { return dim * (2 * n_frequencies + 1); }

torch::Tensor spherical_harmonics(const torch::Tensor& d, int degree) {
  if (degree < 1 || degree > 4)
    throw std::invalid_argument("spherical_harmonics: degree = " + std::to_string(degree) +
                                ", expected 1..4");
  TORCH_CHECK(d.size(-1) == 3, "spherical_harmonics: directions must be (..., 3), got ", d.sizes());
  const auto x = d.select(-1, 0), y = d.select(-1, 1), z = d.select(-1, 2);
  std::vector<torch::Tensor> out;
  out.push_back(torch::full_like(x, 0.28209479177387814));
  if (degree > 1) {
    out.push_back(-0.48860251190291987 * y);
    out.push_back(0.48860251190291987 * z);
    out.push_back(-0.48860251190291987 * x);
  }
  if (degree > 2) {
    const auto xx = x * x, yy = y * y, zz = z * z;
    out.push_back(1.0925484305920792 * x * y);
    out.push_back(-1.0925484305920792 * y * z);
    out.push_back(0.31539156525252005 * (3 * zz - 1));
    out.push_back(-1.0925484305920792 * x * z);
    out.push_back(0.5462742152960396 * (xx - yy));
    if (degree > 3) {
      out.push_back(-0.5900435899266435 * y * (3 * xx - yy));
      out.push_back(2.890611442640554 * x * y * z);
      out.push_back(-0.4570457994644658 * y * (5 * zz - 1));
      out.push_back(0.3731763325901154 * z * (5 * zz - 3));
      out.push_back(-0.4570457994644658 * x * (5 * zz - 1));
      out.push_back(1.445305721320277 * z * (xx - yy));
      out.push_back(-0.5900435899266435 * x * (xx - 3 * yy));
    }
  }
  return torch::stack(out, -1);
}

}  // namespace vc3d::rendering::nerf
