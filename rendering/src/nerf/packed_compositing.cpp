#include "vc3d/rendering/nerf/packed_compositing.h"

#include "vc3d/rendering/compositing.h"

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
  const auto delta = (samples.t_ends - samples.t_starts).to(sigma.scalar_type());
  CompositeResult out;
  out.weights = compute_weights_packed(delta, sigma, samples.offsets, initial_optical_depth);
  const auto zeros = torch::zeros({R}, sigma.options());
  out.opacity = zeros.index_add(0, samples.ray_indices, out.weights);
  out.depth = zeros.index_add(0, samples.ray_indices,
                              out.weights * sample_positions(samples).to(sigma.scalar_type()));
  out.rgb = torch::zeros({R, 3}, rgb.options())
                .index_add(0, samples.ray_indices, out.weights.unsqueeze(1) * rgb);
  const auto tau = torch::where(delta > 0, sigma * delta, torch::zeros_like(sigma));
  out.optical_depth = zeros.index_add(0, samples.ray_indices, tau.detach());
  if (initial_optical_depth.defined())
    out.optical_depth = out.optical_depth + initial_optical_depth.to(sigma.scalar_type());
  if (background.defined()) {
    out.rgb = out.rgb + (1 - out.opacity).unsqueeze(1) * background.to(rgb.options()).view({1, 3});
  }
  return out;
}

}  // namespace vc3d::rendering::nerf
