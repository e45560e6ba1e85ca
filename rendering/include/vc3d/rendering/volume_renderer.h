#pragma once
// A volume renderer over any radiance field: sample, evaluate, composite, chunked over rays.

#include <cstdint>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/field.h"
#include "vc3d/rendering/rays.h"
#include "vc3d/rendering/sampler.h"

namespace vc3d::rendering {

/// Options of render().
struct RenderOptions {
  std::int64_t chunk_size = 32768;  // rays evaluated at once (the course's renderer.chunk_size), > 0
  bool white_background = false;    // composite onto white (true) or black (false)
  bool return_weights = false;      // also return the per-sample weights and lengths
  SampleContext sampling{};         // passed to the sampler (training = jittered samples)
};

/// Rendered quantities. For render(rays) the leading shape is (R); for render(camera) it is
/// (H, W). Weights and lengths are set only with RenderOptions::return_weights.
struct RenderOutput {
  torch::Tensor color;           // (..., C) sum_i w_i c_i + (1 - opacity) * background
  torch::Tensor depth;           // (...) expected ray length sum_i w_i t_i (0 where nothing is hit)
  torch::Tensor opacity;         // (...) sum_i w_i in [0, 1]
  torch::Tensor weights;         // (..., S) compositing weights, or undefined
  torch::Tensor sample_lengths;  // (..., S) the sampler's t_i, or undefined
};

/// Renders the rays of `rays` (samples are drawn by `sampler`; existing ones are ignored) in
/// chunks of options.chunk_size rays, so peak memory is set by the chunk, not by R; under
/// torch::NoGradGuard each chunk's intermediates are freed before the next. With autograd on, the
/// output is differentiable with respect to the field's parameters.
/// The field sees the R x S samples of a chunk flattened (FieldSamples, N = R S) with
/// deltas = deltas_from_lengths(t); weights are compute_weights(deltas, sigma) (compositing.h).
/// Throws std::invalid_argument for a malformed bundle or chunk_size <= 0, and
/// std::runtime_error when the field returns tensors of the wrong shape.
RenderOutput render(Field& field, const Sampler& sampler, const RayBundle& rays,
                    const RenderOptions& options = {});

/// Renders the full image of `camera` (its image_size): shapes (H, W, C), (H, W), (H, W); row 0
/// is the top of the image, column 0 its left (get_pixels_from_image).
RenderOutput render(Field& field, const Sampler& sampler, const PerspectiveCamera& camera,
                    const RenderOptions& options = {});

}  // namespace vc3d::rendering
