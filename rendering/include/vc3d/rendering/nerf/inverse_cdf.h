#pragma once
// Inverse-CDF (importance) sampling of a piecewise-constant density along rays: the fine pass of
// hierarchical sampling (Mildenhall et al. 2020, section 5.2, eq. 5).

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// Draws `n_samples` distances per ray from the piecewise-constant pdf that puts mass
/// weights[r, i] (+ 1e-5, normalised) uniformly on bin [bins[r, i], bins[r, i + 1]).
/// bins (R, S + 1) non-decreasing, weights (R, S) >= 0 -> (R, n_samples), sorted along each ray.
/// `deterministic`: u = (k + 0.5) / n (the quantiles), otherwise u ~ U[0, 1) from `generator`,
/// sorted. No gradient flows (the samples are detached). TORCH_CHECKs shapes; throws
/// std::invalid_argument for n_samples < 1.
torch::Tensor sample_pdf(const torch::Tensor& bins, const torch::Tensor& weights, int n_samples,
                         bool deterministic, c10::optional<at::Generator> generator = c10::nullopt);

}  // namespace vc3d::rendering::nerf
