#pragma once
// Emission-absorption compositing along rays (Max 1995; NeRF, Mildenhall et al. 2020, eq. 3).
// The S samples of a ray lie on the last axis; any leading axes are batch axes.

#include <torch/types.h>

namespace vc3d::rendering {

/// Per-sample compositing weights
///   w_i = T_i (1 - exp(-sigma_i delta_i)),  T_1 = 1,  T_i = T_{i-1} exp(-sigma_{i-1} delta_{i-1}),
/// computed in log space: T_i = exp(-sum_{j<i} sigma_j delta_j) (an exclusive cumulative sum)
/// and 1 - exp(-x) = -expm1(-x), so densities up to 1e10 with a last delta of 1e10, zero
/// densities and zero-length segments give finite weights and gradients (a zero-length segment
/// has weight 0 whatever its density, no 0 * inf).
/// @param deltas    (..., S) segment lengths delta_i >= 0 (scene units; the last one is usually
///                  1e10, see deltas_from_lengths)
/// @param densities (..., S) densities sigma_i >= 0, finite (1 / scene units)
/// @return (..., S) weights in [0, 1], summing to at most 1 per ray; differentiable, float or
///         double (the inputs' common dtype).
/// TORCH_CHECKs equal shapes, a floating dtype, one device and at least one axis.
///
/// Backends: Fused (float32/float64 CPU tensors; the kernels of compute_weights_packed, with a
/// fixed stride of S samples a ray) runs one pass per ray forward and one reverse pass backward
/// (dL/dtau_k = g_k T_{k+1} - sum_{i>k} g_i w_i), with no (..., S) temporaries; it gives first
/// derivatives only. TorchOps builds the formula from torch ops (where, cumsum,
/// exp, expm1): any device, higher derivatives. Auto picks Fused where it applies.
enum class WeightsBackend { Auto, Fused, TorchOps };
torch::Tensor compute_weights(const torch::Tensor& deltas, const torch::Tensor& densities,
                              WeightsBackend backend = WeightsBackend::Auto);

/// The same weights over samples packed ray by ray (the layout of nerf::PackedSamples): ray r
/// owns samples [offsets[r], offsets[r + 1]), so rays may hold different numbers of samples
/// (compute_weights is the case offsets = S * arange(R + 1)). Both run the same fused kernels.
/// @param deltas    (M) segment lengths >= 0 (scene units)
/// @param densities (M) densities >= 0, finite (1 / scene units)
/// @param offsets   (R + 1) int64, offsets[0] = 0, non-decreasing, offsets[R] = M
/// @param initial_optical_depth (R) optical depth before each ray's first sample (a ray marched
///                  in chunks: T_1 = exp(-initial)), or undefined for 0; no gradient flows into it
/// @return (M) weights, differentiable in deltas and densities (first derivatives), float32 or
///         float64 on the CPU. TORCH_CHECKs shapes, dtypes, device and the offsets.
torch::Tensor compute_weights_packed(const torch::Tensor& deltas, const torch::Tensor& densities,
                                     const torch::Tensor& offsets,
                                     const torch::Tensor& initial_optical_depth = {});

/// Weighted sum of per-sample values, L = sum_i w_i v_i (the course's eq. 1).
/// @param weights (..., S)
/// @param values  (..., S, C)
/// @return (..., C). TORCH_CHECKs matching shapes.
torch::Tensor aggregate(const torch::Tensor& weights, const torch::Tensor& values);

/// Segment lengths of sorted sample lengths (..., S): delta_i = t_{i+1} - t_i, and `last_delta`
/// (the course's 1e10: "the rest of the ray") for the last sample. Returns (..., S).
torch::Tensor deltas_from_lengths(const torch::Tensor& sample_lengths, double last_delta = 1e10);

/// Transmittance of a piecewise-constant medium: T = exp(-sum_i sigma_i l_i) over the last axis.
/// @param sigmas  (..., K) densities of the K homogeneous segments (1 / scene units), >= 0
/// @param lengths (..., K) their lengths (scene units), >= 0
/// @return (...) transmittance in [0, 1]. TORCH_CHECKs equal shapes.
///
/// The course's Figure 1 (Problem 1.3): from x1 the ray crosses 2 m at sigma = 3, then 1 m at
/// sigma = 10, then 3 m at sigma = 5, so
///   T(x1, x4) = T(x4, x1) = exp(-(3*2 + 10*1 + 5*3)) = exp(-31) ~ 3.44e-14
/// (transmittance is symmetric: the optical depth does not depend on the direction of travel).
torch::Tensor transmittance(const torch::Tensor& sigmas, const torch::Tensor& lengths);

}  // namespace vc3d::rendering
