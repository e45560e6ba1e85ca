#include "vc3d/rendering/nerf/nerf_renderer.h"

#include <stdexcept>

#include <torch/utils.h>

#include "vc3d/common/check.h"
#include "vc3d/rendering/nerf/inverse_cdf.h"
#include "vc3d/rendering/nerf/memory_estimate.h"
#include "vc3d/rendering/nerf/packed_compositing.h"
#include "vc3d/rendering/nerf/ray_marching.h"
#include "vc3d/rendering/rays.h"
#include "vc3d/rendering/sampler.h"

namespace vc3d::rendering::nerf {
namespace {

struct Accumulated {
  torch::Tensor rgb, opacity, depth, t_stop;
  std::int64_t n = 0, n_beyond = 0;
};

// Of contracted positions `pts` (M, 3), those beyond the foreground |x|_inf > 1 (0 unless the
// scene is contracted).
std::int64_t count_beyond(const torch::Tensor& pts, const NerfSamplerOptions& s) {
  if (!s.contract || pts.size(0) == 0) return 0;
  return (pts.abs().amax(1) > 1.0f).sum().item<std::int64_t>();
}

// The marching options of the occupancy sampler.
MarchOptions march_options(const NerfSamplerOptions& s) {
  MarchOptions m;
  m.aabb = s.aabb;
  m.step_size = s.step_size;
  m.contract = s.contract;
  m.cone_angle = s.cone_angle;
  return m;
}

// Where the field is evaluated: the points themselves, or their contraction (unbounded scenes).
torch::Tensor model_positions(const torch::Tensor& points, const NerfSamplerOptions& s) {
  return s.contract ? contract_points(points) : points;
}

// Marches the rays in rounds of chunk_samples per ray, compositing as it goes, and stops each
// ray once its transmittance falls below early_stop_eps. No gradient. With `colour` false only
// density is evaluated (the training pre-pass): rgb is then meaningless.
Accumulated march_chunked(RadianceField& field, const torch::Tensor& o, const torch::Tensor& d,
                          const torch::Tensor& view, const torch::Tensor& jitter, const NerfSamplerOptions& s,
                          const OccupancyGrid& grid, bool colour) {
  torch::NoGradGuard no_grad;
  const std::int64_t R = o.size(0);
  Accumulated acc;
  acc.rgb = torch::zeros({R, 3});
  acc.opacity = torch::zeros({R});
  acc.depth = torch::zeros({R});
  acc.t_stop = torch::full({R}, float(s.max_depth));
  torch::Tensor od = torch::zeros({R});
  torch::Tensor t_cur = torch::full({R}, float(s.min_depth));
  const torch::Tensor t_far = torch::full({R}, float(s.max_depth));
  torch::Tensor active = torch::arange(R, torch::kLong);
  MarchOptions m = march_options(s);
  m.max_samples_per_ray = s.chunk_samples;
  const double log_eps = s.early_stop_eps > 0 ? -std::log(s.early_stop_eps) : 1e30;
  bool first = true;
  while (active.size(0) > 0) {
    const auto oa = o.index_select(0, active), da = d.index_select(0, active);
    const auto va = view.index_select(0, active);
    const PackedSamples samples =
        march_rays(oa, da, t_cur.index_select(0, active), t_far.index_select(0, active),
                   grid.occupied(), first && jitter.defined() ? jitter.index_select(0, active)
                                                              : torch::Tensor(),
                   m);
    first = false;
    const std::int64_t M = samples.size();
    const auto counts = samples.offsets.narrow(0, 1, active.size(0)) -
                        samples.offsets.narrow(0, 0, active.size(0));
    torch::Tensor od_a = od.index_select(0, active);
    if (M > 0) {
      const auto ri = samples.ray_indices;
      const auto pts = model_positions(
          oa.index_select(0, ri) + sample_positions(samples).unsqueeze(1) * da.index_select(0, ri), s);
      torch::Tensor sigma, rgb;
      if (colour) {
        auto out = field.forward({pts, va.index_select(0, ri), samples.t_ends - samples.t_starts});
        sigma = out.density;
        rgb = out.color;
      } else {
        sigma = field.density(pts);
        rgb = torch::zeros({M, 3});
      }
      const auto c = composite_packed(sigma.to(torch::kFloat), rgb.to(torch::kFloat), samples,
                                      torch::Tensor(), od_a);
      acc.rgb.index_add_(0, active, c.rgb);
      acc.opacity.index_add_(0, active, c.opacity);
      acc.depth.index_add_(0, active, c.depth);
      od_a = c.optical_depth;
      od.index_copy_(0, active, od_a);
      acc.n += M;
      acc.n_beyond += count_beyond(pts, s);
    }
    t_cur.index_copy_(0, active, samples.t_next);
    const auto terminated = od_a > log_eps;
    acc.t_stop.index_copy_(0, active,
                           torch::where(terminated, samples.t_next, t_far.index_select(0, active)));
    const auto keep = (counts >= s.chunk_samples) & (samples.t_next < float(s.max_depth)) & ~terminated;
    active = active.masked_select(keep);
  }
  return acc;
}

// Field evaluation + compositing of packed samples; `view` (R, 3) the field's viewing directions.
NerfRenderResult shade(RadianceField& field, const torch::Tensor& o, const torch::Tensor& d,
                       const torch::Tensor& view, const PackedSamples& samples, const torch::Tensor& background,
                       const NerfSamplerOptions& s) {
  const auto ri = samples.ray_indices;
  const auto dirs = d.index_select(0, ri);
  const auto pts = model_positions(o.index_select(0, ri) + sample_positions(samples).unsqueeze(1) * dirs, s);
  const FieldOutput f = field.forward({pts, view.index_select(0, ri), samples.t_ends - samples.t_starts});
  const auto c = composite_packed(f.density, f.color, samples, background);
  NerfRenderResult out;
  out.rgb = c.rgb;
  out.opacity = c.opacity;
  out.depth = c.depth;
  out.n_samples = samples.size();
  out.n_samples_beyond = count_beyond(pts, s);
  return out;
}

}  // namespace

std::string to_string(SamplerType type) {
  switch (type) {
    case SamplerType::stratified: return "stratified";
    case SamplerType::hierarchical: return "hierarchical";
    case SamplerType::occupancy: return "occupancy";
  }
  return "?";
}

SamplerType parse_sampler_type(const std::string& name) {
  for (SamplerType t : {SamplerType::stratified, SamplerType::hierarchical, SamplerType::occupancy})
    if (name == to_string(t)) return t;
  throw std::invalid_argument("sampler type '" + name +
                              "' is unknown; expected stratified, hierarchical or occupancy");
}

void validate(const NerfSamplerOptions& o) {
  common::require(o.n_pts_per_ray >= 1, "NerfSamplerOptions.n_pts_per_ray", o.n_pts_per_ray, ">= 1");
  common::require(o.n_importance >= 1, "NerfSamplerOptions.n_importance", o.n_importance, ">= 1");
  common::require(o.min_depth >= 0, "NerfSamplerOptions.min_depth", o.min_depth, ">= 0");
  common::require(o.max_depth > o.min_depth, "NerfSamplerOptions.max_depth", o.max_depth, "> min_depth");
  common::require(o.step_size > 0, "NerfSamplerOptions.step_size", o.step_size, "> 0");
  common::require(o.early_stop_eps >= 0 && o.early_stop_eps < 1, "NerfSamplerOptions.early_stop_eps", o.early_stop_eps,
          "in [0, 1)");
  common::require(o.chunk_samples >= 1, "NerfSamplerOptions.chunk_samples", o.chunk_samples, ">= 1");
  validate(march_options(o));
  validate(o.ndc);
  if (o.contract) {
    if (o.type != SamplerType::occupancy)
      throw std::invalid_argument("NerfSamplerOptions.contract: only the occupancy sampler marches contracted space");
    if (o.ndc.enabled) throw std::invalid_argument("NerfSamplerOptions: contract and ndc are exclusive scene models");
    for (int a = 0; a < 3; ++a)
      common::require(o.aabb[a] == -2.0 && o.aabb[a + 3] == 2.0, "NerfSamplerOptions.aabb (contract) axis " +
                      std::to_string(a), o.aabb[a + 3], "the contracted cube [-2, 2]");
  }
}

NerfRenderResult render_rays(RadianceField& field, const torch::Tensor& origins,
                             const torch::Tensor& directions, const NerfSamplerOptions& s,
                             const OccupancyGrid* grid, const torch::Tensor& background,
                             bool training, c10::optional<at::Generator> generator) {
  validate(s);
  TORCH_CHECK(origins.dim() == 2 && origins.size(1) == 3, "render_rays: origins must be (R, 3), got ",
              origins.sizes());
  TORCH_CHECK(directions.sizes() == origins.sizes(), "render_rays: directions must be (R, 3)");
  TORCH_CHECK(background.numel() == 3, "render_rays: background must have 3 values");
  std::optional<torch::NoGradGuard> no_grad;
  if (!training) no_grad.emplace();
  const std::int64_t R = origins.size(0);
  torch::Tensor o = origins.to(torch::kFloat), d = directions.to(torch::kFloat);
  const torch::Tensor view = d;  // the world direction, in NDC too
  if (s.ndc.enabled) {
    auto od = ndc_rays(o, d, s.ndc);
    o = od[0];
    d = od[1];
  }
  const auto bg = background.to(torch::kFloat);

  if (s.type == SamplerType::occupancy) {
    if (!grid) throw std::invalid_argument("render_rays: the 'occupancy' sampler needs an OccupancyGrid");
    const torch::Tensor jitter = training ? torch::rand({R}, generator) : torch::Tensor();
    if (!training) {
      Accumulated a = march_chunked(field, o, d, view, jitter, s, *grid, true);
      NerfRenderResult out;
      out.rgb = a.rgb + (1 - a.opacity).unsqueeze(1) * bg.view({1, 3});
      out.opacity = a.opacity;
      out.depth = a.depth;
      out.n_samples = a.n;
      out.n_samples_beyond = a.n_beyond;
      return out;
    }
    torch::Tensor t_far = torch::full({R}, float(s.max_depth));
    std::int64_t extra = 0;
    if (s.train_early_stop && s.early_stop_eps > 0) {
      Accumulated pre = march_chunked(field, o, d, view, jitter, s, *grid, false);
      t_far = pre.t_stop;
      extra = pre.n;
    }
    const MarchOptions m = march_options(s);
    const PackedSamples samples = march_rays(o, d, torch::full({R}, float(s.min_depth)), t_far,
                                             grid->occupied(), jitter, m);
    NerfRenderResult out = shade(field, o, d, view, samples, bg, s);
    out.n_density_samples = extra;
    return out;
  }

  // The course's stratified samples (sampler.h), sample k standing for [t_k, t_{k+1}) and the
  // last for [t_{S-1}, max_depth].
  const auto t = stratified_lengths(R, {s.n_pts_per_ray, s.min_depth, s.max_depth},
                                    {training, generator}, o.options());
  const std::int64_t S = s.n_pts_per_ray;
  const auto t_far = torch::full({R, 1}, float(s.max_depth));
  const auto t_next = torch::cat({t.narrow(1, 1, S - 1), t_far}, 1);
  const PackedSamples coarse = pack_dense(t, t_next, t);
  if (s.type == SamplerType::stratified) return shade(field, o, d, view, coarse, bg, s);

  // Hierarchical: coarse weights (no gradient) -> inverse-CDF samples -> union, sorted.
  torch::Tensor weights;
  {
    torch::NoGradGuard guard;
    const auto ri = coarse.ray_indices;
    const auto pts = o.index_select(0, ri) + coarse.t_samples.unsqueeze(1) * d.index_select(0, ri);
    const auto sigma = field.density(pts);
    weights = composite_packed(sigma, torch::zeros({coarse.size(), 3}), coarse, torch::Tensor())
                  .weights.view({R, S});
  }
  const auto edges = torch::cat({t, t_far}, 1);
  const auto fine = sample_pdf(edges, weights, s.n_importance, !training, generator);
  const auto all = std::get<0>(torch::cat({t, fine}, 1).sort(1));
  const std::int64_t n = all.size(1);
  const auto mids = 0.5 * (all.narrow(1, 1, n - 1) + all.narrow(1, 0, n - 1));
  const auto starts = torch::cat({torch::full({R, 1}, float(s.min_depth)), mids}, 1);
  const auto ends = torch::cat({mids, torch::full({R, 1}, float(s.max_depth))}, 1);
  NerfRenderResult out = shade(field, o, d, view, pack_dense(starts, ends, all), bg, s);
  out.n_density_samples = coarse.size();
  return out;
}

NerfRenderResult render_rays_chunked(RadianceField& field, const torch::Tensor& origins,
                                     const torch::Tensor& directions,
                                     const NerfSamplerOptions& sampler, const OccupancyGrid* grid,
                                     const torch::Tensor& background, std::int64_t chunk) {
  TORCH_CHECK(chunk >= 1, "render_rays_chunked: chunk must be >= 1");
  if (const auto f = field_options(field); f && origins.size(0) > 0) {
    common::MemoryEstimate e = estimate_render_memory(*f, sampler, chunk, origins.size(0));
    e.what = "render chunk = " + std::to_string(chunk) + " rays";
    common::require_memory(e);
  }
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> rgb, opacity, depth;
  NerfRenderResult out;
  for (std::int64_t s = 0; s < origins.size(0); s += chunk) {
    const std::int64_t n = std::min(chunk, origins.size(0) - s);
    auto r = render_rays(field, origins.narrow(0, s, n), directions.narrow(0, s, n), sampler, grid,
                         background, false);
    rgb.push_back(r.rgb);
    opacity.push_back(r.opacity);
    depth.push_back(r.depth);
    out.n_samples += r.n_samples;
    out.n_samples_beyond += r.n_samples_beyond;
    out.n_density_samples += r.n_density_samples;
  }
  out.rgb = torch::cat(rgb);
  out.opacity = torch::cat(opacity);
  out.depth = torch::cat(depth);
  return out;
}

NerfRenderResult render_image(RadianceField& field, const PerspectiveCamera& camera,
                              const NerfSamplerOptions& sampler, const OccupancyGrid* grid,
                              const torch::Tensor& background, std::int64_t chunk) {
  const RayBundle rays = get_rays_for_image(camera);
  field.eval();
  NerfRenderResult r = render_rays_chunked(field, rays.origins.to(torch::kFloat),
                                           rays.directions.to(torch::kFloat), sampler, grid,
                                           background, chunk);
  const auto H = camera.image_size.height, W = camera.image_size.width;
  r.rgb = r.rgb.view({H, W, 3});
  r.opacity = r.opacity.view({H, W});
  r.depth = r.depth.view({H, W});
  return r;
}

}  // namespace vc3d::rendering::nerf
