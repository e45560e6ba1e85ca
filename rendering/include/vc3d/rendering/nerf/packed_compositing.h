#pragma once
// Emission-absorption compositing of packed samples (the course's volume rendering equation,
// homework.txt Problem 1.4, on samples packed ray by ray as ray_marching.h makes them):
//   w_i = T_i (1 - exp(-sigma_i delta_i)),  T_i = T_0 exp(-sum_{j < i} sigma_j delta_j),
//   C = sum_i w_i c_i + (1 - sum_i w_i) background (when a background is given).
// Written with torch ops so autograd gives the backward pass; the per-ray exclusive prefix sums
// are taken in double over the whole packed array and differenced at ray starts.

#include <torch/types.h>

#include "vc3d/rendering/nerf/ray_marching.h"

namespace vc3d::rendering::nerf {

/// Per-ray results of composite_packed().
struct CompositeResult {
  torch::Tensor rgb;            // (R, 3) composited colour (background included when given)
  torch::Tensor opacity;        // (R) sum of weights, in [0, 1]
  torch::Tensor depth;          // (R) sum of w_i * t_mid_i (not normalised by opacity)
  torch::Tensor weights;        // (M) w_i
  torch::Tensor transmittance;  // (M) T_i, before sample i
  torch::Tensor optical_depth;  // (R) initial optical depth + sum sigma_i delta_i along the ray
};

/// Composites `sigma` (M) >= 0 and `rgb` (M, 3) over `samples` (M intervals of R rays).
/// `background` (3) or undefined (no background term); `initial_optical_depth` (R) or undefined
/// (zero): continues a ray marched in chunks. Differentiable in sigma and rgb.
/// TORCH_CHECKs shapes.
CompositeResult composite_packed(const torch::Tensor& sigma, const torch::Tensor& rgb,
                                 const PackedSamples& samples, const torch::Tensor& background,
                                 const torch::Tensor& initial_optical_depth = torch::Tensor());

}  // namespace vc3d::rendering::nerf
