#include "vc3d/rendering/compositing.h"

namespace vc3d::rendering {

torch::Tensor compute_weights(const torch::Tensor& deltas, const torch::Tensor& densities) {
  TORCH_CHECK(deltas.defined() && densities.defined(), "compute_weights: undefined input");
  TORCH_CHECK(deltas.sizes() == densities.sizes(), "compute_weights: deltas ", deltas.sizes(),
              " and densities ", densities.sizes(), " must have the same shape (..., S)");
  TORCH_CHECK(deltas.dim() >= 1 && deltas.size(-1) >= 1,
              "compute_weights: inputs need a non-empty sample axis, got ", deltas.sizes());
  TORCH_CHECK(deltas.is_floating_point() && densities.is_floating_point(),
              "compute_weights: inputs must be floating point");
  // Optical depth of each segment; a zero-length segment contributes exactly 0 (no 0 * inf).
  const torch::Tensor tau =
      torch::where(deltas > 0, densities * deltas, torch::zeros_like(densities));
  // log T_i = -sum_{j<i} tau_j: the inclusive cumulative sum shifted by one sample (T_1 = 1).
  // Shifting rather than subtracting tau keeps T exact when a huge tau precedes small ones.
  const torch::Tensor inclusive = torch::cumsum(tau, -1);
  const torch::Tensor shifted = torch::cat(
      {torch::zeros_like(tau.narrow(-1, 0, 1)), inclusive.narrow(-1, 0, tau.size(-1) - 1)}, -1);
  // w_i = T_i (1 - exp(-tau_i)) with 1 - exp(-x) = -expm1(-x) (accurate for small tau).
  return torch::exp(-shifted) * -torch::expm1(-tau);
}

torch::Tensor aggregate(const torch::Tensor& weights, const torch::Tensor& values) {
  TORCH_CHECK(weights.defined() && values.defined(), "aggregate: undefined input");
  TORCH_CHECK(values.dim() == weights.dim() + 1 &&
                  values.sizes().slice(0, weights.dim()) == weights.sizes(),
              "aggregate: weights (..., S) ", weights.sizes(), " and values (..., S, C) ",
              values.sizes(), " do not match");
  return (weights.unsqueeze(-1) * values).sum(-2);
}

torch::Tensor deltas_from_lengths(const torch::Tensor& sample_lengths, double last_delta) {
  TORCH_CHECK(sample_lengths.defined() && sample_lengths.dim() >= 1 && sample_lengths.size(-1) >= 1,
              "deltas_from_lengths: lengths must be (..., S) with S >= 1");
  const auto S = sample_lengths.size(-1);
  const torch::Tensor diffs = sample_lengths.narrow(-1, 1, S - 1) - sample_lengths.narrow(-1, 0, S - 1);
  const torch::Tensor last = torch::full_like(sample_lengths.narrow(-1, 0, 1), last_delta);
  return torch::cat({diffs, last}, -1);
}

torch::Tensor transmittance(const torch::Tensor& sigmas, const torch::Tensor& lengths) {
  TORCH_CHECK(sigmas.defined() && lengths.defined() && sigmas.sizes() == lengths.sizes(),
              "transmittance: sigmas and lengths must have the same shape (..., K)");
  TORCH_CHECK(sigmas.dim() >= 1, "transmittance: inputs need a segment axis");
  const torch::Tensor tau = torch::where(lengths > 0, sigmas * lengths, torch::zeros_like(sigmas));
  return torch::exp(-tau.sum(-1));
}

}  // namespace vc3d::rendering
