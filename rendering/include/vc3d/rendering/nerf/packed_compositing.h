#pragma once
// Emission-absorption compositing of packed samples (the course's volume rendering equation,
// homework.txt Problem 1.4, on samples packed ray by ray as ray_marching.h makes them):
//   w_i = T_i (1 - exp(-sigma_i delta_i)),  T_i = T_0 exp(-sum_{j < i} sigma_j delta_j),
//   C = sum_i w_i c_i + (1 - sum_i w_i) background (when a background is given).
// The weights are compute_weights_packed (compositing.h), the one fused op of every renderer
// (-expm1, optical depths summed in double per ray, never differenced); the per-ray sums are
// index_add, so autograd carries the backward through them.

#include <torch/types.h>

#include "vc3d/rendering/nerf/ray_marching.h"

namespace vc3d::rendering::nerf {

/// Per-ray results of composite_packed().
struct CompositeResult {
  torch::Tensor rgb;            // (R, 3) composited colour (background included when given)
  torch::Tensor opacity;        // (R) sum of weights, in [0, 1]
  torch::Tensor depth;          // (R) sum of w_i t_i, t_i = sample_positions (not normalised)
  torch::Tensor weights;        // (M) w_i
  torch::Tensor optical_depth;  // (R) initial optical depth + sum sigma_i delta_i (no gradient)
};

/// Composites `sigma` (M) >= 0 and `rgb` (M, 3) over `samples` (M intervals of R rays).
/// `background` (3) or undefined (no background term); `initial_optical_depth` (R) or undefined
/// (zero): continues a ray marched in chunks (no gradient flows into it). Differentiable in sigma
/// and rgb; float32 or float64 CPU tensors.
/// TORCH_CHECKs shapes.
CompositeResult composite_packed(const torch::Tensor& sigma, const torch::Tensor& rgb,
                                 const PackedSamples& samples, const torch::Tensor& background,
                                 const torch::Tensor& initial_optical_depth = torch::Tensor());

}  // namespace vc3d::rendering::nerf
