#pragma once
// Point samplers along rays. A sampler fills RayBundle::sample_points and sample_lengths; the
// volume renderer accepts any Sampler.

#include <cstdint>
#include <memory>

#include <torch/types.h>

#include "vc3d/rendering/rays.h"

namespace vc3d::rendering {

/// How a sampler is called: training draws jittered samples, rendering deterministic ones.
struct SampleContext {
  bool training = false;                          // true: stochastic (jittered) samples
  c10::optional<at::Generator> generator{};       // RNG for the jitter (default: torch's global)
};

/// The sampler interface. Implementations return a copy of `rays` with sample_points (R, S, 3)
/// and sample_lengths (R, S) set (S may differ between samplers, never between rays of one call;
/// a sampler that needs fewer samples on a ray may repeat its last length: zero-length segments
/// get zero weight). Existing samples in `rays` may be used (e.g. hierarchical resampling).
class Sampler {
 public:
  virtual ~Sampler() = default;
  /// Places the samples. Throws std::invalid_argument for a malformed bundle.
  virtual RayBundle sample(const RayBundle& rays, const SampleContext& context = {}) const = 0;
  /// The number of samples per ray this sampler produces (for memory planning).
  virtual std::int64_t samples_per_ray() const = 0;
};

/// Options of StratifiedSampler.
struct StratifiedSamplerOptions {
  std::int64_t n_pts_per_ray = 64;  // S, > 0
  double min_depth = 0.0;           // near bound along the ray, >= 0
  double max_depth = 5.0;           // far bound, > min_depth
};

/// Stratified sample lengths in [min_depth, max_depth] (NeRF, Mildenhall et al. 2020, eq. 2, in
/// the form of the official code): (n_rays, S) in the dtype and device of `like`. Rendering (no
/// jitter) places the S samples at t_k = linspace(near, far, S), as the course's sampler does.
/// Training draws, per ray and sample, t_k = lo_k + u_k (hi_k - lo_k), u_k ~ U[0, 1), where
/// [lo_k, hi_k] is the stratum around t_k bounded by the midpoints of neighbouring samples
/// (clamped to [near, far]); lengths stay sorted. Throws like StratifiedSampler's constructor.
torch::Tensor stratified_lengths(std::int64_t n_rays, const StratifiedSamplerOptions& options,
                                 const SampleContext& context, const torch::TensorOptions& like);

/// A copy of `rays` with sample_lengths = `lengths` (R, S) and sample_points
/// o + t d (R, S, 3). Throws std::invalid_argument for a malformed bundle or lengths.
RayBundle place_samples(const RayBundle& rays, const torch::Tensor& lengths);

/// The Sampler form of stratified_lengths + place_samples.
class StratifiedSampler final : public Sampler {
 public:
  /// Throws std::invalid_argument naming the option when it is out of range.
  explicit StratifiedSampler(StratifiedSamplerOptions options = {});
  StratifiedSampler(std::int64_t n_pts_per_ray, double min_depth, double max_depth);

  RayBundle sample(const RayBundle& rays, const SampleContext& context = {}) const override;
  std::int64_t samples_per_ray() const override { return options_.n_pts_per_ray; }
  const StratifiedSamplerOptions& options() const { return options_; }

 private:
  StratifiedSamplerOptions options_;
};

}  // namespace vc3d::rendering
