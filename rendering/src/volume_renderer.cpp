#include "vc3d/rendering/volume_renderer.h"

#include <stdexcept>
#include <string>
#include <vector>

#include "vc3d/common/check.h"
#include "vc3d/rendering/compositing.h"

namespace vc3d::rendering {
namespace {

RenderOutput render_chunk(Field& field, const Sampler& sampler, const RayBundle& rays,
                          const RenderOptions& options) {
  const RayBundle sampled = sampler.sample(rays, options.sampling);
  check_ray_bundle(sampled);
  const auto R = sampled.size();
  const auto S = sampled.sample_lengths.size(1);
  const torch::Tensor deltas = deltas_from_lengths(sampled.sample_lengths);
  FieldSamples samples;
  samples.points = sampled.sample_points.reshape({R * S, 3});
  samples.directions = sampled.directions.unsqueeze(1).expand({R, S, 3}).reshape({R * S, 3});
  samples.deltas = deltas.reshape({R * S});
  const FieldOutput out = field.forward(samples);
  auto shape_error = [&](const torch::Tensor& t, const char* what, const char* expected) {
    return std::runtime_error(std::string("render: the field returned ") + what + " of shape " +
                              (t.defined() ? c10::str(t.sizes()) : std::string("undefined")) +
                              ", expected (" + std::to_string(R * S) + expected);
  };
  if (!out.density.defined() || out.density.dim() != 1 || out.density.size(0) != R * S)
    throw shape_error(out.density, "density", ")");
  if (!out.color.defined() || out.color.dim() != 2 || out.color.size(0) != R * S)
    throw shape_error(out.color, "colour", ", C)");
  const torch::Tensor density = out.density.reshape({R, S}).to(deltas.scalar_type());
  const torch::Tensor color = out.color.reshape({R, S, out.color.size(1)});
  const torch::Tensor weights = compute_weights(deltas, density);
  RenderOutput result;
  result.opacity = weights.sum(-1);
  result.depth = (weights * sampled.sample_lengths).sum(-1);
  result.color = aggregate(weights, color.to(weights.scalar_type()));
  if (options.white_background) result.color = result.color + (1.0 - result.opacity).unsqueeze(-1);
  if (options.return_weights) {
    result.weights = weights;
    result.sample_lengths = sampled.sample_lengths;
  }
  return result;
}

}  // namespace

RenderOutput render(Field& field, const Sampler& sampler, const RayBundle& rays,
                    const RenderOptions& options) {
  common::require(options.chunk_size > 0, "RenderOptions.chunk_size", options.chunk_size, "> 0");
  RayBundle bare;
  bare.origins = rays.origins;
  bare.directions = rays.directions;
  check_ray_bundle(bare);
  const auto R = bare.size();
  if (R <= options.chunk_size) return render_chunk(field, sampler, bare, options);
  std::vector<RenderOutput> parts;
  for (std::int64_t begin = 0; begin < R; begin += options.chunk_size) {
    const std::int64_t end = std::min(R, begin + options.chunk_size);
    parts.push_back(render_chunk(field, sampler, bare.slice(begin, end), options));
  }
  auto cat = [&](torch::Tensor RenderOutput::*member) {
    std::vector<torch::Tensor> pieces;
    for (const RenderOutput& part : parts) pieces.push_back(part.*member);
    return pieces.front().defined() ? torch::cat(pieces, 0) : torch::Tensor();
  };
  return {cat(&RenderOutput::color), cat(&RenderOutput::depth), cat(&RenderOutput::opacity),
          cat(&RenderOutput::weights), cat(&RenderOutput::sample_lengths)};
}

RenderOutput render(Field& field, const Sampler& sampler, const PerspectiveCamera& camera,
                    const RenderOptions& options) {
  const RenderOutput out = render(field, sampler, get_rays_for_image(camera), options);
  const auto H = camera.image_size.height, W = camera.image_size.width;
  auto image = [&](const torch::Tensor& t, bool channels) {
    if (!t.defined()) return t;
    return channels ? t.reshape({H, W, t.size(-1)}) : t.reshape({H, W});
  };
  return {image(out.color, true), image(out.depth, false), image(out.opacity, false),
          image(out.weights, true), image(out.sample_lengths, true)};
}

}  // namespace vc3d::rendering
