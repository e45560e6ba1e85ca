#pragma once
// Packed ray marching through an occupancy grid (the sampling of Instant-NGP and nerfacc):
// fixed steps along each ray inside the scene's box, keeping only the steps whose midpoint lies
// in an occupied cell. Samples of all rays are packed into flat (M) arrays, ray by ray: the one
// sample layout of the renderers; R rays of S samples each are its fixed-stride case (pack_dense).

#include <array>
#include <cstdint>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// Samples of R rays packed ray by ray: the samples of ray r are [offsets[r], offsets[r + 1]).
/// Sample i stands for the interval [t_starts[i], t_ends[i]) (its delta is the interval's length)
/// and is evaluated at t_samples[i] inside it (the midpoint where t_samples is undefined).
/// Invariants: ray_indices non-decreasing; t_starts <= t_ends; intervals of one ray disjoint and
/// increasing. Distances are along the unit direction (scene units).
struct PackedSamples {
  torch::Tensor ray_indices;  // (M) int64, the ray of each sample
  torch::Tensor t_starts;     // (M) float32, interval start
  torch::Tensor t_ends;       // (M) float32, interval end
  torch::Tensor t_samples;    // (M) float32, evaluation point in the interval, or undefined
  torch::Tensor offsets;      // (R + 1) int64
  torch::Tensor t_next;       // (R) float32, where marching stopped (resume point for chunking)
  std::int64_t size() const { return ray_indices.defined() ? ray_indices.size(0) : 0; }
};

/// Options of march_rays().
struct MarchOptions {
  std::array<double, 6> aabb = {-1.5, -1.5, -1.5, 1.5, 1.5, 1.5};  // scene box, min xyz, max xyz
  double step_size = 0.01;      // interval length (scene units), > 0
  int max_samples_per_ray = 0;  // stop a ray after this many kept samples (0: no limit)
  // Unbounded scenes: rays are not clipped to the box; the occupancy cell of a step is looked up
  // at the contracted midpoint (contract_points), so `aabb` must hold the contracted space
  // [-2, 2]^3; steps grow with the distance, max(step_size, cone_angle * t) (instant-ngp's).
  bool contract = false;
  double cone_angle = 0.0;      // >= 0; 0: fixed steps
};

/// mip-NeRF 360's contraction (Barron et al. 2022, eq. 10) in the L-infinity norm (nerfacto's,
/// which fills a cube rather than a ball): points (..., 3) with |x|_inf <= 1 (the foreground)
/// are kept, the others map to (2 - 1 / |x|_inf) x / |x|_inf, inside [-2, 2]^3; continuous,
/// and its resolution falls as the inverse distance. Any floating dtype.
torch::Tensor contract_points(const torch::Tensor& points);
/// Its inverse on [-2, 2]^3 (|y|_inf < 2): y for |y|_inf <= 1, y / (|y|_inf (2 - |y|_inf)) otherwise.
torch::Tensor uncontract_points(const torch::Tensor& points);

/// Throws std::invalid_argument naming the first bad field.
void validate(const MarchOptions& options);

/// Marches R rays (origins (R, 3), unit directions (R, 3), float32, CPU) from t_min (R) to
/// t_max (R), clipped to the box (unless options.contract), in steps of step_size (growing as
/// cone_angle * t when that is larger) starting at t_min + jitter * step_size
/// (jitter (R) in [0, 1), or undefined for 0). A step is kept when its midpoint's cell in
/// `occupied` (G, G, G) bool, indexed [x][y][z] over the box) is set; `occupied` undefined keeps
/// every step. Runs in two OpenMP passes (count, fill).
/// TORCH_CHECKs shapes, dtypes and devices; throws like validate().
PackedSamples march_rays(const torch::Tensor& origins, const torch::Tensor& directions,
                         const torch::Tensor& t_min, const torch::Tensor& t_max,
                         const torch::Tensor& occupied, const torch::Tensor& jitter,
                         const MarchOptions& options);

/// Where the field is evaluated: samples.t_samples, or the intervals' midpoints (M).
torch::Tensor sample_positions(const PackedSamples& samples);

/// Packs R rays of S intervals each, t_starts/t_ends (R, S), evaluated at t_samples (R, S)
/// (undefined: the midpoints), into PackedSamples.
PackedSamples pack_dense(const torch::Tensor& t_starts, const torch::Tensor& t_ends,
                         const torch::Tensor& t_samples = torch::Tensor());

}  // namespace vc3d::rendering::nerf
