#include "vc3d/rendering/nerf/ray_marching.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <omp.h>

#include "vc3d/common/check.h"

namespace vc3d::rendering::nerf {
namespace {

// Slab test: [t0, t1] of the ray inside the box; t0 > t1 when it misses.
inline void intersect_box(const float* o, const float* d, const double* box, double& t0,
                          double& t1) {
  t0 = -std::numeric_limits<double>::infinity();
  t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double inv = 1.0 / (std::abs(d[a]) > 1e-12 ? double(d[a]) : (d[a] < 0 ? -1e-12 : 1e-12));
    double ta = (box[a] - o[a]) * inv, tb = (box[a + 3] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
}

struct Marcher {
  const float* o;
  const float* d;
  const float* tmin;
  const float* tmax;
  const bool* occ;
  const float* jitter;
  std::int64_t grid;
  double box[6];
  double step;
  int max_samples;
  bool contract = false;
  double cone = 0.0;

  // The contracted point (contract_points, L-infinity) of p.
  static void contracted(double* p) {
    const double n = std::max({std::abs(p[0]), std::abs(p[1]), std::abs(p[2])});
    if (n <= 1.0) return;
    const double k = (2.0 - 1.0 / n) / n;
    for (int a = 0; a < 3; ++a) p[a] *= k;
  }

  // Visits the kept steps of ray r: emit(t_start, t_end). Returns where marching stopped.
  template <typename Emit>
  float march(std::int64_t r, Emit&& emit) const {
    const float* orr = o + 3 * r;
    const float* dr = d + 3 * r;
    double t0 = double(tmin[r]), t1 = double(tmax[r]);
    if (!contract) {
      intersect_box(orr, dr, box, t0, t1);
      t0 = std::max(t0, double(tmin[r]));
      t1 = std::min(t1, double(tmax[r]));
    }
    if (!(t0 < t1)) return tmax[r];
    double t = t0 + (jitter ? double(jitter[r]) : 0.0) * step;
    int kept = 0;
    const double scale[3] = {grid / (box[3] - box[0]), grid / (box[4] - box[1]),
                             grid / (box[5] - box[2])};
    while (t < t1) {
      const double dt = cone > 0 ? std::max(step, cone * t) : step;
      const double te = std::min(t + dt, t1);
      if (occ) {
        const double tm = 0.5 * (t + te);
        double p[3] = {orr[0] + tm * dr[0], orr[1] + tm * dr[1], orr[2] + tm * dr[2]};
        if (contract) contracted(p);
        std::int64_t c[3];
        for (int a = 0; a < 3; ++a)
          c[a] = std::min<std::int64_t>(grid - 1, std::max<std::int64_t>(0, std::int64_t(std::floor((p[a] - box[a]) * scale[a]))));
        if (!occ[(c[0] * grid + c[1]) * grid + c[2]]) {
          t = te;
          continue;
        }
      }
      emit(t, te);
      t = te;
      if (max_samples > 0 && ++kept >= max_samples) return float(t);
    }
    return tmax[r];
  }
};

}  // namespace

void validate(const MarchOptions& o) {
  for (int a = 0; a < 3; ++a)
    common::require(o.aabb[a + 3] > o.aabb[a], "MarchOptions.aabb max - min on axis " +
                    std::to_string(a), o.aabb[a + 3] - o.aabb[a], "> 0");
  common::require(o.step_size > 0, "MarchOptions.step_size", o.step_size, "> 0");
  common::require(o.max_samples_per_ray >= 0, "MarchOptions.max_samples_per_ray",
                  o.max_samples_per_ray, ">= 0");
  common::require(o.cone_angle >= 0 && std::isfinite(o.cone_angle), "MarchOptions.cone_angle", o.cone_angle, ">= 0");
}

torch::Tensor contract_points(const torch::Tensor& points) {
  TORCH_CHECK(points.dim() >= 1 && points.size(-1) == 3 && points.is_floating_point(),
              "contract_points: points must be floating (..., 3), got ", points.sizes());
  const auto n = points.abs().amax(-1, true);
  const auto outside = n > 1;
  const auto safe = torch::where(outside, n, torch::ones_like(n));
  return torch::where(outside, (2 - 1 / safe) * points / safe, points);
}

torch::Tensor uncontract_points(const torch::Tensor& points) {
  TORCH_CHECK(points.dim() >= 1 && points.size(-1) == 3 && points.is_floating_point(),
              "uncontract_points: points must be floating (..., 3), got ", points.sizes());
  const auto m = points.abs().amax(-1, true);
  TORCH_CHECK((m < 2).all().item<bool>(), "uncontract_points: points must lie inside (-2, 2)^3");
  const auto outside = m > 1;
  const auto safe = torch::where(outside, m, torch::ones_like(m));
  return torch::where(outside, points / (safe * (2 - safe)), points);
}

PackedSamples march_rays(const torch::Tensor& origins, const torch::Tensor& directions,
                         const torch::Tensor& t_min, const torch::Tensor& t_max,
                         const torch::Tensor& occupied, const torch::Tensor& jitter,
                         const MarchOptions& options) {
  validate(options);
  TORCH_CHECK(origins.dim() == 2 && origins.size(1) == 3, "march_rays: origins must be (R, 3), got ",
              origins.sizes());
  const std::int64_t R = origins.size(0);
  TORCH_CHECK(directions.sizes() == origins.sizes(), "march_rays: directions must be (R, 3)");
  TORCH_CHECK(t_min.dim() == 1 && t_min.size(0) == R, "march_rays: t_min must be (R)");
  TORCH_CHECK(t_max.dim() == 1 && t_max.size(0) == R, "march_rays: t_max must be (R)");
  TORCH_CHECK(origins.device().is_cpu(), "march_rays: CPU tensors expected");
  const auto f32 = [](const torch::Tensor& t) { return t.detach().to(torch::kFloat).contiguous(); };
  const torch::Tensor o = f32(origins), d = f32(directions), a = f32(t_min), b = f32(t_max);
  torch::Tensor occ, jit;
  Marcher m{};
  m.o = o.data_ptr<float>();
  m.d = d.data_ptr<float>();
  m.tmin = a.data_ptr<float>();
  m.tmax = b.data_ptr<float>();
  if (occupied.defined()) {
    TORCH_CHECK(occupied.dim() == 3 && occupied.size(0) == occupied.size(1) &&
                    occupied.size(1) == occupied.size(2),
                "march_rays: occupied must be (G, G, G), got ", occupied.sizes());
    occ = occupied.to(torch::kBool).contiguous();
    m.occ = occ.data_ptr<bool>();
    m.grid = occ.size(0);
  }
  if (jitter.defined()) {
    TORCH_CHECK(jitter.dim() == 1 && jitter.size(0) == R, "march_rays: jitter must be (R)");
    jit = f32(jitter);
    m.jitter = jit.data_ptr<float>();
  }
  for (int i = 0; i < 6; ++i) m.box[i] = options.aabb[i];
  m.step = options.step_size;
  m.max_samples = options.max_samples_per_ray;
  m.contract = options.contract;
  m.cone = options.cone_angle;

  auto counts = torch::zeros({R + 1}, torch::kLong);
  auto* cnt = counts.data_ptr<std::int64_t>();
#pragma omp parallel for schedule(dynamic, 256)
  for (std::int64_t r = 0; r < R; ++r) {
    std::int64_t n = 0;
    m.march(r, [&](double, double) { ++n; });
    cnt[r + 1] = n;
  }
  PackedSamples out;
  out.offsets = counts.cumsum(0);
  const std::int64_t M = out.offsets[R].item<std::int64_t>();
  out.ray_indices = torch::empty({M}, torch::kLong);
  out.t_starts = torch::empty({M}, torch::kFloat);
  out.t_ends = torch::empty({M}, torch::kFloat);
  out.t_next = torch::empty({R}, torch::kFloat);
  const auto* off = out.offsets.data_ptr<std::int64_t>();
  auto* ri = out.ray_indices.data_ptr<std::int64_t>();
  auto* ts = out.t_starts.data_ptr<float>();
  auto* te = out.t_ends.data_ptr<float>();
  auto* tn = out.t_next.data_ptr<float>();
#pragma omp parallel for schedule(dynamic, 256)
  for (std::int64_t r = 0; r < R; ++r) {
    std::int64_t k = off[r];
    tn[r] = m.march(r, [&](double s, double e) {
      ri[k] = r;
      ts[k] = float(s);
      te[k] = float(e);
      ++k;
    });
  }
  return out;
}

torch::Tensor sample_positions(const PackedSamples& samples) {
  return samples.t_samples.defined() ? samples.t_samples
                                     : 0.5 * (samples.t_starts + samples.t_ends);
}

PackedSamples pack_dense(const torch::Tensor& t_starts, const torch::Tensor& t_ends,
                         const torch::Tensor& t_samples) {
  TORCH_CHECK(t_starts.dim() == 2 && t_ends.sizes() == t_starts.sizes(),
              "pack_dense: t_starts and t_ends must be (R, S), got ", t_starts.sizes(), " and ",
              t_ends.sizes());
  TORCH_CHECK(!t_samples.defined() || t_samples.sizes() == t_starts.sizes(),
              "pack_dense: t_samples must be ", t_starts.sizes(), ", got ", t_samples.sizes());
  const std::int64_t R = t_starts.size(0), S = t_starts.size(1);
  PackedSamples out;
  out.t_starts = t_starts.to(torch::kFloat).contiguous().view({-1});
  out.t_ends = t_ends.to(torch::kFloat).contiguous().view({-1});
  if (t_samples.defined()) out.t_samples = t_samples.to(torch::kFloat).contiguous().view({-1});
  out.ray_indices = torch::arange(R, torch::kLong).repeat_interleave(S);
  out.offsets = torch::arange(R + 1, torch::kLong) * S;
  out.t_next = R > 0 ? t_ends.select(1, S - 1).to(torch::kFloat).contiguous()
                     : torch::empty({0}, torch::kFloat);
  return out;
}

}  // namespace vc3d::rendering::nerf
