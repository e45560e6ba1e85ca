#include "vc3d/rendering/sampler.h"

#include <stdexcept>
#include <string>

#include "vc3d/common/check.h"

namespace vc3d::rendering {

namespace {

void validate(const StratifiedSamplerOptions& o) {
  common::require(o.n_pts_per_ray > 0, "StratifiedSamplerOptions.n_pts_per_ray", o.n_pts_per_ray,
                  "> 0");
  common::require(o.min_depth >= 0, "StratifiedSamplerOptions.min_depth", o.min_depth, ">= 0");
  common::require(o.max_depth > o.min_depth, "StratifiedSamplerOptions.max_depth", o.max_depth,
                  "> min_depth " + std::to_string(o.min_depth));
}

}  // namespace

StratifiedSampler::StratifiedSampler(std::int64_t n_pts_per_ray, double min_depth,
                                     double max_depth)
    : StratifiedSampler(StratifiedSamplerOptions{n_pts_per_ray, min_depth, max_depth}) {}

StratifiedSampler::StratifiedSampler(StratifiedSamplerOptions options) : options_(options) {
  validate(options_);
}

torch::Tensor stratified_lengths(std::int64_t n_rays, const StratifiedSamplerOptions& options,
                                 const SampleContext& context, const torch::TensorOptions& like) {
  validate(options);
  const auto R = n_rays;
  const auto S = options.n_pts_per_ray;
  const double near = options.min_depth, far = options.max_depth;
  torch::Tensor t = (S == 1) ? torch::full({1}, near, like) : torch::linspace(near, far, S, like);
  if (!context.training) return t.unsqueeze(0).expand({R, S});
  // Jitter within the stratum bounded by the midpoints of neighbouring samples.
  torch::Tensor lo, hi;
  if (S == 1) {
    lo = torch::full({1}, near, like);
    hi = torch::full({1}, far, like);
  } else {
    const torch::Tensor mids = 0.5 * (t.slice(0, 1) + t.slice(0, 0, -1));
    lo = torch::cat({t.slice(0, 0, 1), mids});
    hi = torch::cat({mids, t.slice(0, -1)});
  }
  const torch::Tensor u = torch::rand({R, S}, context.generator, like);
  return lo.unsqueeze(0) + u * (hi - lo).unsqueeze(0);
}

RayBundle place_samples(const RayBundle& rays, const torch::Tensor& lengths) {
  check_ray_bundle(rays);
  if (!lengths.defined() || lengths.dim() != 2 || lengths.size(0) != rays.size())
    throw std::invalid_argument("place_samples: lengths must be (R, S) with R = " +
                                std::to_string(rays.size()));
  RayBundle out = rays;
  out.sample_lengths = lengths;
  out.sample_points =
      rays.origins.unsqueeze(1) + lengths.unsqueeze(-1) * rays.directions.unsqueeze(1);
  return out;
}

RayBundle StratifiedSampler::sample(const RayBundle& rays, const SampleContext& context) const {
  check_ray_bundle(rays);
  return place_samples(rays, stratified_lengths(rays.size(), options_, context,
                                                rays.origins.options()));
}

}  // namespace vc3d::rendering
