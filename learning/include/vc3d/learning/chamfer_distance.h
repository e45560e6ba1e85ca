#pragma once
// Chamfer distance between point sets as a differentiable libtorch op (custom autograd Function
// with C++ forward and backward kernels, float and double, exact nearest neighbours).
// Definition, tie rule and comparison with PyTorch3D / Open3D / point-cloud-utils:
// docs/conventions.md, section "learning".

#include <torch/types.h>

#include "vc3d/learning/nearest_neighbors.h"

namespace vc3d::learning {

/// Chamfer distance
///   CD(x, y) = 1/N sum_i min_j d(x_i, y_j) + 1/M sum_j min_i d(y_j, x_i),
/// with d = |.|^2 when `squared` (the default, PyTorch3D's chamfer_distance) and d = |.| otherwise.
/// x: (B, N, 3) or (N, 3); y: (B, M, 3) or (M, 3) (both batched or both not), float or double,
/// CPU, finite, N, M >= 1. Returns (B,) or a scalar, differentiable in x and y.
/// Gradient: each point moves towards its nearest neighbour (lowest index among exact ties);
/// with squared = false the gradient of |v| at v = 0 is taken as 0.
/// Memory O(B (N + M)); the neighbour search follows `options` (all methods exact).
/// Throws c10::Error naming the argument on bad shape, dtype, device, empty or non-finite input.
torch::Tensor chamfer_distance(const torch::Tensor& x, const torch::Tensor& y, bool squared = true);

/// chamfer_distance() with an explicit neighbour-search method.
torch::Tensor chamfer_distance(const torch::Tensor& x, const torch::Tensor& y, bool squared,
                               const NeighborOptions& options);

}  // namespace vc3d::learning
