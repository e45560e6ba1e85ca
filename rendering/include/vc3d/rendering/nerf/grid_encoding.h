#pragma once
// Multi-resolution grid encoding (Mueller et al., "Instant Neural Graphics Primitives with a
// Multiresolution Hash Encoding", SIGGRAPH 2022, eq. 1-4) as a differentiable libtorch op.
//
// Level l has resolution R_l = floor(base_resolution * b^l), b = (max/base)^(1/(L-1)), and
// (R_l + 1)^3 grid vertices. A level whose vertices fit in the table (<= 2^log2_table_size rows)
// is indexed densely (x + y (R+1) + z (R+1)^2); finer levels are hashed with the paper's spatial
// hash (x * 1 XOR y * 2654435761 XOR z * 805459861) mod T. The feature of a point at level l is
// the trilinear interpolation of the F-vectors at the 8 vertices of its cell; the output stacks
// the levels: (N, L * F), level-major.
//
// Shapes: points (N, 3) in the unit cube [0, 1]^3 (clamped), table (P, F) with
// P = grid_encoding_rows(options), float or double, on the CPU (C++/OpenMP forward and backward
// kernels) or any other device (the same maths with torch ops). Gradients flow to the table and
// to the points.

#include <cstdint>
#include <vector>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// Layout of a multi-resolution grid encoding.
struct GridEncodingOptions {
  int n_levels = 8;           // L, number of resolutions
  int n_features = 2;         // F, features per vertex and level
  int log2_table_size = 16;   // T = 2^log2_table_size rows per level at most
  int base_resolution = 16;   // R_0, cells per axis of the coarsest level
  int max_resolution = 256;   // R_{L-1}, cells per axis of the finest level
};

/// Throws std::invalid_argument naming the first field out of range.
void validate(const GridEncodingOptions& options);

/// Per-level resolution (cells per axis), row offset into the table, and whether it is hashed.
struct GridLevel {
  int resolution = 0;
  std::int64_t offset = 0;
  std::int64_t rows = 0;
  bool hashed = false;
};

/// The L levels of `options`, with offsets into the (P, F) table. Throws like validate().
std::vector<GridLevel> grid_levels(const GridEncodingOptions& options);

/// P, the number of table rows (sum of the levels' rows). Throws like validate().
std::int64_t grid_encoding_rows(const GridEncodingOptions& options);

/// Encodes `points` (N, 3) in [0, 1]^3 with the grid `table` (P, F): returns (N, L * F), dtype of
/// the table. Differentiable in `table` and `points` (a custom autograd Function; CPU kernels use
/// OpenMP, gradients to the table are accumulated with atomic adds).
/// Throws c10::Error (TORCH_CHECK) on a shape, dtype or device mismatch.
torch::Tensor grid_encode(const torch::Tensor& points, const torch::Tensor& table,
                          const GridEncodingOptions& options);

/// The same encoding written with torch ops (gather + weights), differentiable by autograd, on
/// any device. grid_encode() uses it for non-CPU tensors; tests compare the two.
torch::Tensor grid_encode_torch(const torch::Tensor& points, const torch::Tensor& table,
                                const GridEncodingOptions& options);

}  // namespace vc3d::rendering::nerf
