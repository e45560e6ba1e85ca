#pragma once
// Exact nearest neighbours between two batched point sets, the kernel under the point-set
// distances (chamfer_distance.h, hausdorff_distance.h, f_score.h). Definitions and the tie rule:
// docs/conventions.md, section "learning".

#include <torch/types.h>

namespace vc3d::learning {

/// How nearest neighbours are found. Every method is exact and returns the same result.
enum class NeighborMethod {
  Auto,        // brute force for small clouds, kd-tree for large ones (see kAutoBruteForcePairs)
  BruteForce,  // tiled all-pairs scan, OpenMP over query points, O(N M) time, O(1) extra memory
  KdTree,      // nanoflann kd-tree on the reference cloud, O((N + M) log M) time, O(M) memory
};

/// Auto picks brute force while N * M <= this many pairs per batch item (measured crossover,
/// bench/points).
constexpr long long kAutoBruteForcePairs = 1LL << 16;

/// Options of the nearest-neighbour search and of every distance built on it.
struct NeighborOptions {
  NeighborMethod method = NeighborMethod::Auto;  // search method; all methods are exact
};

/// Result of nearest_neighbors(): for every query point, its nearest reference point.
struct NearestNeighbors {
  torch::Tensor squared_distance;  // (B, N), same dtype as the input: |x_i - y_idx(i)|^2
  torch::Tensor index;             // (B, N), int64, index into the reference cloud's N axis
};

/// For each x[b, i], the nearest y[b, j] in Euclidean distance; among exactly equidistant
/// candidates the lowest j wins (the same on every method, so gradients are well defined).
/// x: (B, N, 3), y: (B, M, 3), float or double, CPU; N, M >= 1; finite values.
/// Throws c10::Error (TORCH_CHECK) naming the argument on bad shape, dtype, device, empty or
/// non-finite input. Not differentiable (use chamfer_distance / hausdorff_distance).
NearestNeighbors nearest_neighbors(const torch::Tensor& x, const torch::Tensor& y,
                                   const NeighborOptions& options = {});

/// The method Auto resolves to for clouds of n and m points.
NeighborMethod resolve_method(NeighborMethod method, long long n, long long m);

namespace detail {
/// Checks one batched or unbatched cloud argument (name used in messages) and returns it as a
/// contiguous (B, N, 3) tensor. `batched` tells whether the input had a batch axis.
torch::Tensor check_cloud(const torch::Tensor& t, const char* name, bool& batched);
/// Checks that two checked clouds agree in dtype and batch size.
void check_pair(const torch::Tensor& x, const torch::Tensor& y, bool x_batched, bool y_batched);
}  // namespace detail

}  // namespace vc3d::learning
