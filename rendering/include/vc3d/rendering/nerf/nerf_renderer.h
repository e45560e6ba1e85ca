#pragma once
// Volume rendering of a radiance field along rays with one of three samplers:
// - "stratified": the course's sampler, S uniform intervals in [min_depth, max_depth]
//   (jittered inside each interval in training, midpoints otherwise);
// - "hierarchical": a stratified coarse pass (no gradient) whose weights drive n_importance
//   inverse-CDF samples (inverse_cdf.h); the field is trained on the union, sorted;
// - "occupancy": packed marching through an occupancy grid (ray_marching.h), with early ray
//   termination once the transmittance falls below early_stop_eps (in training, a density-only
//   pass without gradient finds where each ray stops, then only the samples before it are
//   evaluated with gradient).
// Compositing: packed_compositing.h. Frames: world; distances along unit directions. With
// NerfSamplerOptions::ndc enabled (forward-facing captures, ndc_rays.h) the rays are first mapped
// into NDC, where the field, the box and the depths [min_depth, max_depth] (then [0, 1]) live;
// the field's viewing direction stays the world ray's. With NerfSamplerOptions::contract
// (unbounded scenes) the occupancy sampler marches all of space and evaluates the field at the
// contracted sample positions.

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/ndc_rays.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"

namespace vc3d::rendering::nerf {

/// The three samplers described at the top of this header.
enum class SamplerType { stratified, hierarchical, occupancy };
/// "stratified", "hierarchical", "occupancy".
std::string to_string(SamplerType type);
/// Throws std::invalid_argument listing the valid names.
SamplerType parse_sampler_type(const std::string& name);

/// Sampler options (the course's `sampler` config block, extended).
struct NerfSamplerOptions {
  SamplerType type = SamplerType::stratified;
  int n_pts_per_ray = 128;          // stratified (and hierarchical coarse) samples per ray, >= 1
  int n_importance = 64;            // hierarchical: inverse-CDF samples per ray, >= 1
  double min_depth = 2.0;           // near distance (scene units), >= 0
  double max_depth = 6.0;           // far distance, > min_depth
  std::array<double, 6> aabb = {-1.5, -1.5, -1.5, 1.5, 1.5, 1.5};  // occupancy: marching box
  double step_size = 0.01;          // occupancy: march step (scene units), > 0
  double early_stop_eps = 1e-4;     // occupancy: stop a ray when T < eps (0: never), in [0, 1)
  int chunk_samples = 16;           // occupancy: samples per ray per marching round, >= 1
  bool train_early_stop = true;     // occupancy: early termination in training too
  NdcSpace ndc;                     // forward-facing captures: sample in NDC (off by default)
  // occupancy, unbounded scenes: the field and the grid live in contracted space
  // (contract_points, ray_marching.h: the foreground |x|_inf <= 1 kept, the rest of space in
  // [-2, 2]^3, so aabb must be that cube), rays marched to max_depth unclipped, steps
  // max(step_size, cone_angle * t).
  bool contract = false;
  double cone_angle = 0.0;          // >= 0
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const NerfSamplerOptions& options);

/// Rendered rays.
struct NerfRenderResult {
  torch::Tensor rgb;      // (R, 3), background composited
  torch::Tensor opacity;  // (R)
  torch::Tensor depth;    // (R) expected distance, sum w_i t_i (background contributes 0); in
                          // NDC t in [0, 1] when the sampler's ndc is enabled
  std::int64_t n_samples = 0;          // samples evaluated with colour (with gradient in training)
  std::int64_t n_samples_beyond = 0;   // of them, beyond the foreground |x|_inf > 1 (contracted
                                       // scenes, NerfSamplerOptions::contract; else 0)
  std::int64_t n_density_samples = 0;  // extra density-only evaluations (early-stop pass, coarse)
};

/// Renders rays origins (R, 3), unit directions (R, 3), world frame, float32, on `background`
/// (3). `grid` is required for the "occupancy" sampler (nullptr otherwise is fine).
/// `training`: jittered samples from `generator` and gradients through the field; otherwise
/// deterministic and evaluated under NoGradGuard (chunk R yourself: render_rays_chunked).
/// Throws std::invalid_argument for bad options or a missing grid; TORCH_CHECKs shapes.
NerfRenderResult render_rays(RadianceField& field, const torch::Tensor& origins,
                             const torch::Tensor& directions, const NerfSamplerOptions& sampler,
                             const OccupancyGrid* grid, const torch::Tensor& background,
                             bool training, c10::optional<at::Generator> generator = c10::nullopt);

/// Inference in chunks of `chunk` rays (no gradient): rgb (R, 3), opacity, depth concatenated.
/// Throws vc3d::InputError, before rendering, when its estimated memory (estimate_render_memory,
/// memory_estimate.h) exceeds the available memory.
NerfRenderResult render_rays_chunked(RadianceField& field, const torch::Tensor& origins,
                                     const torch::Tensor& directions,
                                     const NerfSamplerOptions& sampler, const OccupancyGrid* grid,
                                     const torch::Tensor& background, std::int64_t chunk = 16384);

/// Inference over the full image of `camera` (render_rays_chunked on get_rays_for_image; the
/// field is put in eval mode): rgb (H, W, 3), opacity and depth (H, W), row 0 at the top.
NerfRenderResult render_image(RadianceField& field, const PerspectiveCamera& camera,
                              const NerfSamplerOptions& sampler, const OccupancyGrid* grid,
                              const torch::Tensor& background, std::int64_t chunk = 16384);

}  // namespace vc3d::rendering::nerf
