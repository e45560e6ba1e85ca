#include "vc3d/rendering/sampler.h"

#include <stdexcept>
#include <string>

namespace vc3d::rendering {

StratifiedSampler::StratifiedSampler(std::int64_t n_pts_per_ray, double min_depth,
                                     double max_depth)
    : StratifiedSampler(StratifiedSamplerOptions{n_pts_per_ray, min_depth, max_depth}) {}

StratifiedSampler::StratifiedSampler(StratifiedSamplerOptions options) : options_(options) {
  if (options_.n_pts_per_ray <= 0) {
    throw std::invalid_argument("StratifiedSampler: n_pts_per_ray " +
                                std::to_string(options_.n_pts_per_ray) + " must be positive");
  }
  if (!(options_.min_depth >= 0)) {
    throw std::invalid_argument("StratifiedSampler: min_depth " +
                                std::to_string(options_.min_depth) + " must be >= 0");
  }
  if (!(options_.max_depth > options_.min_depth)) {
    throw std::invalid_argument("StratifiedSampler: max_depth " +
                                std::to_string(options_.max_depth) +
                                " must be greater than min_depth " +
                                std::to_string(options_.min_depth));
  }
}

RayBundle StratifiedSampler::sample(const RayBundle& rays, const SampleContext& context) const {
  check_ray_bundle(rays);
  const auto R = rays.size();
  const auto S = options_.n_pts_per_ray;
  auto opts = rays.origins.options();
  const double near = options_.min_depth, far = options_.max_depth;
  torch::Tensor t = (S == 1) ? torch::full({1}, near, opts) : torch::linspace(near, far, S, opts);
  torch::Tensor lengths;
  if (context.training) {
    // Jitter within the stratum bounded by the midpoints of neighbouring samples.
    torch::Tensor lo, hi;
    if (S == 1) {
      lo = torch::full({1}, near, opts);
      hi = torch::full({1}, far, opts);
    } else {
      const torch::Tensor mids = 0.5 * (t.slice(0, 1) + t.slice(0, 0, -1));
      lo = torch::cat({t.slice(0, 0, 1), mids});
      hi = torch::cat({mids, t.slice(0, -1)});
    }
    const torch::Tensor u = torch::rand({R, S}, context.generator, opts);
    lengths = lo.unsqueeze(0) + u * (hi - lo).unsqueeze(0);
  } else {
    lengths = t.unsqueeze(0).expand({R, S});
  }
  RayBundle out = rays;
  out.sample_lengths = lengths;
  out.sample_points =
      rays.origins.unsqueeze(1) + lengths.unsqueeze(-1) * rays.directions.unsqueeze(1);
  return out;
}

}  // namespace vc3d::rendering
