#pragma once
// Hausdorff distance between point sets as a differentiable libtorch op (custom autograd Function
// with C++ forward and backward kernels, float and double, exact nearest neighbours).
// Definition, tie rule and comparison with other libraries: docs/conventions.md, "learning".

#include <torch/types.h>

#include "vc3d/learning/nearest_neighbors.h"

namespace vc3d::learning {

/// Symmetric Hausdorff distance (homework Problem 2, eq. 2), Euclidean:
///   h(x, y) = max( max_i min_j |x_i - y_j|, max_j min_i |y_j - x_i| ).
/// x: (B, N, 3) or (N, 3); y: (B, M, 3) or (M, 3), float or double, CPU, finite, N, M >= 1.
/// Returns (B,) or a scalar, differentiable in x and y: the gradient reaches exactly one pair
/// (the farthest point and its nearest neighbour); ties: lowest index for the farthest point and
/// for its neighbour, and the x -> y side when both sides are equal; zero gradient when h = 0.
/// Throws c10::Error naming the argument on bad shape, dtype, device, empty or non-finite input.
torch::Tensor hausdorff_distance(const torch::Tensor& x, const torch::Tensor& y,
                                 const NeighborOptions& options = {});

/// One-sided (directed) Hausdorff distance d(x, y) = max_i min_j |x_i - y_j|; same shapes, ties
/// and errors as hausdorff_distance(). Not symmetric.
torch::Tensor directed_hausdorff_distance(const torch::Tensor& x, const torch::Tensor& y,
                                          const NeighborOptions& options = {});

}  // namespace vc3d::learning
