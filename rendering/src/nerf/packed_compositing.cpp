#include "vc3d/rendering/nerf/packed_compositing.h"

namespace vc3d::rendering::nerf {

CompositeResult composite_packed(const torch::Tensor& sigma, const torch::Tensor& rgb,
                                 const PackedSamples& samples, const torch::Tensor& background,
                                 const torch::Tensor& initial_optical_depth) {
  const std::int64_t M = samples.size();
  const std::int64_t R = samples.offsets.size(0) - 1;
  TORCH_CHECK(sigma.dim() == 1 && sigma.size(0) == M, "composite_packed: sigma must be (", M,
              "), got ", sigma.sizes());
  TORCH_CHECK(rgb.dim() == 2 && rgb.size(0) == M && rgb.size(1) == 3,
              "composite_packed: rgb must be (", M, ", 3), got ", rgb.sizes());
  TORCH_CHECK(!background.defined() || background.numel() == 3,
              "composite_packed: background must have 3 values");
  TORCH_CHECK(!initial_optical_depth.defined() ||
                  (initial_optical_depth.dim() == 1 && initial_optical_depth.size(0) == R),
              "composite_packed: initial_optical_depth must be (", R, ")");
  const auto delta = (samples.t_ends - samples.t_starts).to(sigma.scalar_type());
  const auto tau = sigma * delta;  // (M) optical depth of each interval
  // Exclusive prefix sum within each ray: global inclusive cumsum (double), minus the sample's
  // own tau, minus the exclusive sum at the ray's first sample.
  const auto tau_d = tau.to(torch::kDouble);
  const auto inclusive = tau_d.cumsum(0);
  const auto exclusive = inclusive - tau_d;
  const auto first = samples.offsets.narrow(0, 0, R).index_select(0, samples.ray_indices);
  torch::Tensor before = M > 0 ? exclusive - exclusive.index_select(0, first) : exclusive;
  if (initial_optical_depth.defined())
    before = before + initial_optical_depth.to(torch::kDouble).index_select(0, samples.ray_indices);
  CompositeResult out;
  out.transmittance = torch::exp(-before).to(sigma.scalar_type());
  out.weights = out.transmittance * (1 - torch::exp(-tau));
  const auto zeros = torch::zeros({R}, sigma.options());
  out.opacity = zeros.index_add(0, samples.ray_indices, out.weights);
  const auto t_mid = (0.5 * (samples.t_starts + samples.t_ends)).to(sigma.scalar_type());
  out.depth = zeros.index_add(0, samples.ray_indices, out.weights * t_mid);
  out.rgb = torch::zeros({R, 3}, rgb.options())
                .index_add(0, samples.ray_indices, out.weights.unsqueeze(1) * rgb);
  torch::Tensor od = zeros.index_add(0, samples.ray_indices, tau);
  if (initial_optical_depth.defined()) od = od + initial_optical_depth.to(sigma.scalar_type());
  out.optical_depth = od;
  if (background.defined()) {
    out.rgb = out.rgb + (1 - out.opacity).unsqueeze(1) * background.to(rgb.options()).view({1, 3});
  }
  return out;
}

}  // namespace vc3d::rendering::nerf
