#include "vc3d/rendering/volume_renderer.h"

#include <stdexcept>
#include <string>
#include <vector>

#include "vc3d/rendering/compositing.h"

namespace vc3d::rendering {
namespace {

RenderOutput render_chunk(Field& field, const Sampler& sampler, const RayBundle& rays,
                          const RenderOptions& options) {
  const RayBundle sampled = sampler.sample(rays, options.sampling);
  check_ray_bundle(sampled);
  const auto R = sampled.size();
  const auto S = sampled.sample_lengths.size(1);
  const FieldOutput out = field.forward(sampled);
  auto check = [&](const torch::Tensor& t, const char* what, int dim, const char* expected) {
    if (!t.defined() || t.dim() != dim || t.size(0) != R || t.size(1) != S)
      throw std::runtime_error(std::string("render: the field returned ") + what + " of shape " +
                               (t.defined() ? c10::str(t.sizes()) : std::string("undefined")) +
                               ", expected (" + std::to_string(R) + ", " + std::to_string(S) +
                               expected);
  };
  check(out.density, "density", 2, ")");
  check(out.color, "colour", 3, ", C)");
  const torch::Tensor deltas = deltas_from_lengths(sampled.sample_lengths);
  const torch::Tensor weights = compute_weights(deltas, out.density.to(deltas.scalar_type()));
  RenderOutput result;
  result.opacity = weights.sum(-1);
  result.depth = (weights * sampled.sample_lengths).sum(-1);
  result.color = aggregate(weights, out.color.to(weights.scalar_type()));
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
  if (options.chunk_size <= 0)
    throw std::invalid_argument("render: chunk_size " + std::to_string(options.chunk_size) +
                                " must be positive");
  RayBundle bare;
  bare.origins = rays.origins;
  bare.directions = rays.directions;
  check_ray_bundle(bare);
  const auto R = bare.size();
  if (R <= options.chunk_size) return render_chunk(field, sampler, bare, options);
  std::vector<torch::Tensor> color, depth, opacity, weights, lengths;
  for (std::int64_t begin = 0; begin < R; begin += options.chunk_size) {
    const std::int64_t end = std::min(R, begin + options.chunk_size);
    RenderOutput part = render_chunk(field, sampler, bare.slice(begin, end), options);
    color.push_back(part.color);
    depth.push_back(part.depth);
    opacity.push_back(part.opacity);
    if (options.return_weights) {
      weights.push_back(part.weights);
      lengths.push_back(part.sample_lengths);
    }
  }
  RenderOutput result;
  result.color = torch::cat(color, 0);
  result.depth = torch::cat(depth, 0);
  result.opacity = torch::cat(opacity, 0);
  if (options.return_weights) {
    result.weights = torch::cat(weights, 0);
    result.sample_lengths = torch::cat(lengths, 0);
  }
  return result;
}

RenderOutput render(Field& field, const Sampler& sampler, const PerspectiveCamera& camera,
                    const RenderOptions& options) {
  const RayBundle rays = get_rays_for_image(camera);
  RenderOutput out = render(field, sampler, rays, options);
  const auto H = camera.image_size.height, W = camera.image_size.width;
  RenderOutput image;
  image.color = out.color.reshape({H, W, out.color.size(-1)});
  image.depth = out.depth.reshape({H, W});
  image.opacity = out.opacity.reshape({H, W});
  if (out.weights.defined()) {
    image.weights = out.weights.reshape({H, W, out.weights.size(-1)});
    image.sample_lengths = out.sample_lengths.reshape({H, W, out.sample_lengths.size(-1)});
  }
  return image;
}

}  // namespace vc3d::rendering
