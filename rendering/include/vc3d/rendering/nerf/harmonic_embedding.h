#pragma once
// Positional encodings of the course's NeRF (Mildenhall et al., ECCV 2020, eq. 4, in PyTorch3D's
// HarmonicEmbedding layout) and the spherical-harmonics direction encoding of the fast field.

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// Harmonic embedding: for x (..., D) returns (..., D * (2 K + 1)) laid out as
/// [sin(2^0 x), ..., sin(2^{K-1} x), cos(2^0 x), ..., cos(2^{K-1} x), x], each block (..., D)
/// ordered frequency-major within it (x_d * 2^k at index k * D + d), as PyTorch3D does.
/// `n_frequencies` K >= 0 (K = 0 returns x). Differentiable. Throws std::invalid_argument for K < 0.
torch::Tensor harmonic_embedding(const torch::Tensor& x, int n_frequencies);

/// Output width of harmonic_embedding for input width `dim`: dim * (2 K + 1).
int harmonic_embedding_dim(int dim, int n_frequencies);

/// Real spherical harmonics of unit directions d (..., 3) up to `degree` bands (1..4): returns
/// (..., degree^2), the basis Y_l^m in the order l = 0..degree-1, m = -l..l, with the standard
/// normalisation (Sloan, "Stupid Spherical Harmonics Tricks", 2008, appendix A2).
/// Throws std::invalid_argument for a degree outside 1..4; TORCH_CHECK on the last dimension.
torch::Tensor spherical_harmonics(const torch::Tensor& directions, int degree);

}  // namespace vc3d::rendering::nerf
