#pragma once
// Working-memory estimates of NeRF training steps and renders, so that a request that cannot fit
// (a batch of 10^9 rays, a render chunk of 10^7 rays through the MLP field) is refused before it
// starts (vc3d/common/memory_budget.h) instead of being killed half way.
//
// The model: a step keeps, for every sample of every ray, the activations autograd saves for the
// backward pass; a render keeps the activations of the samples in flight only. Both are linear
// in the samples, at a per-sample cost measured with /usr/bin/time on the shipped recipes and
// scaled to other field sizes by activation_floats_per_sample() (memory_estimate.cpp states the
// measurements). Samples per ray are the sampler's maximum (max_samples_per_ray), reached at the
// start of training when every occupancy cell is still occupied, so the estimate bounds the
// first steps, the costliest ones. Frames and units: bytes; rays as in nerf_renderer.h.
//
//   auto e = estimate_training_memory(recipe.field, recipe.sampler, recipe.occupancy, 4096);
//   e.what = "training.batch_size = 4096";
//   vc3d::common::require_memory(e);  // vc3d::InputError when it exceeds the available memory

#include <cstdint>
#include <optional>

#include "vc3d/common/memory_budget.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/nerf_renderer.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"

namespace vc3d::rendering::nerf {

/// The most samples `sampler` evaluates along one ray: "stratified" n_pts_per_ray;
/// "hierarchical" n_pts_per_ray + n_importance (the fine pass; the coarse one is density only);
/// "occupancy" ceil(min(max_depth - min_depth, diagonal of aabb) / step_size) + 1 (a ray through
/// occupied cells only). Throws std::invalid_argument for bad options.
std::int64_t max_samples_per_ray(const NerfSamplerOptions& sampler);

/// Floats of activation per sample in one forward pass of the field (the widths of its layers,
/// its encodings and the sample's bookkeeping added up): what the per-sample cost scales with.
std::int64_t activation_floats_per_sample(const FieldOptions& field);

/// Estimated bytes per sample of the field: forward and backward (`training`), or forward alone
/// without autograd (rendering). The measured cost of the shipped recipe of that field type
/// times activation_floats_per_sample(field) / that of the shipped recipe.
double bytes_per_sample(const FieldOptions& field, bool training);

/// Trainable parameters of the field (the grid table and the MLPs' weights and biases),
/// counted from the options without building the field.
std::int64_t parameter_count(const FieldOptions& field);

/// Peak bytes of one training step of `rays` rays: every sample's forward and backward (at
/// max_samples_per_ray), the rays' own tensors, the parameters with their gradients and Adam's
/// two moments, and the occupancy grid's update when `grid` is set. `what` is left empty for
/// the caller to name its option. Throws std::invalid_argument for bad options or rays < 1.
common::MemoryEstimate estimate_training_memory(const FieldOptions& field,
                                                const NerfSamplerOptions& sampler,
                                                const std::optional<OccupancyGridOptions>& grid,
                                                std::int64_t rays);

/// Peak bytes of rendering `rays` rays in chunks of `chunk` (render_rays_chunked, render_image):
/// min(chunk, rays) rays in flight with their samples in flight (every sample of a ray for the
/// stratified and hierarchical samplers, chunk_samples per marching round for the occupancy
/// one), plus the whole image's rays and outputs. `what` is left empty for the caller.
/// Throws std::invalid_argument for bad options, chunk < 1 or rays < 1.
common::MemoryEstimate estimate_render_memory(const FieldOptions& field,
                                              const NerfSamplerOptions& sampler,
                                              std::int64_t chunk, std::int64_t rays);

/// The options of a GridField or HarmonicMlpField (what the estimates need); std::nullopt for a
/// RadianceField of another type, whose cost vc3d does not know (it is then not checked).
std::optional<FieldOptions> field_options(const RadianceField& field);

}  // namespace vc3d::rendering::nerf
