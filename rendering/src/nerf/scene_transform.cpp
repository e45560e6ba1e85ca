#include "vc3d/rendering/nerf/scene_transform.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <torch/types.h>

#include "vc3d/common/check.h"

namespace vc3d::rendering::nerf {
namespace {

using torch::indexing::Slice;

// Axes whose smallest spread (an eigenvalue of sum_i (I - d_i d_i^T), per camera) is below this
// are treated as parallel: their nearest point is then ill-determined along the viewing direction
// (a forward-facing capture). 0.01 is about 8 degrees of spread in the directions.
constexpr double kParallelAxes = 0.01;

double median(std::vector<double> v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  double hi = v[m];
  if (v.size() % 2 == 1) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + m));
}

// Linear-interpolated quantile of sorted values (numpy's default).
double quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * double(sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - double(lo)) * (sorted[hi] - sorted[lo]);
}

SceneTransform from_cameras(const torch::Tensor& c2w, const NormalizationOptions& o) {
  const torch::Tensor m = c2w.to(torch::kDouble).contiguous();
  const torch::Tensor centres = m.index({Slice(), Slice(0, 3), 3});
  // OpenGL cameras look down their -Z axis.
  const torch::Tensor dirs = -m.index({Slice(), Slice(0, 3), 2});
  const torch::Tensor d = dirs / dirs.norm(2, -1, true);
  const std::int64_t V = m.size(0);
  // argmin_x sum_i |(I - d_i d_i^T)(x - o_i)|^2: A x = b with A = sum (I - d d^T), b = sum (I - d d^T) o.
  const torch::Tensor P = torch::eye(3, torch::kDouble).expand({V, 3, 3}) -
                          d.unsqueeze(2) * d.unsqueeze(1);
  const torch::Tensor A = P.sum(0);
  const torch::Tensor b = torch::matmul(P, centres.unsqueeze(2)).sum(0).squeeze(1);
  const double smallest = std::get<0>(at::linalg_eigh(A)).min().item<double>();
  torch::Tensor centre;
  if (V >= 2 && smallest > kParallelAxes * double(V)) {
    centre = at::linalg_solve(A, b);
  } else {
    centre = centres.mean(0);
  }
  std::vector<double> dist;
  const torch::Tensor r = (centres - centre).norm(2, -1);
  for (std::int64_t i = 0; i < V; ++i) dist.push_back(r[i].item<double>());
  const double med = median(dist);
  if (!(med > 0) || !std::isfinite(med))
    throw std::invalid_argument("fit_scene_transform: the cameras coincide with their centre "
                                "(median distance " + std::to_string(med) +
                                "), no scale can be chosen; use normalisation 'none' or 'points'");
  SceneTransform t;
  for (int k = 0; k < 3; ++k) t.centre[k] = centre[k].item<double>();
  t.scale = o.camera_radius / med;
  return t;
}

SceneTransform from_points(const torch::Tensor& points, const NormalizationOptions& o) {
  const torch::Tensor p = points.to(torch::kDouble).contiguous();
  const std::int64_t N = p.size(0);
  const double* data = p.data_ptr<double>();
  SceneTransform t;
  double half = 0;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v(N);
    for (std::int64_t i = 0; i < N; ++i) v[i] = data[3 * i + k];
    std::sort(v.begin(), v.end());
    const double lo = quantile(v, o.points_quantile), hi = quantile(v, 1.0 - o.points_quantile);
    t.centre[k] = 0.5 * (lo + hi);
    half = std::max(half, 0.5 * (hi - lo));
  }
  if (!(half > 0))
    throw std::invalid_argument("fit_scene_transform: the " + std::to_string(N) +
                                " points coincide (zero quantile box), no scale can be chosen; "
                                "use normalisation 'none' or 'cameras'");
  t.scale = o.points_half_extent / half;
  return t;
}

void check_points3(const torch::Tensor& points, const char* who) {
  TORCH_CHECK(points.defined() && points.dim() >= 1 && points.size(-1) == 3, who,
              ": points must be (..., 3), got ",
              points.defined() ? c10::str(points.sizes()) : std::string("undefined"));
}

}  // namespace

PoseNormalization parse_pose_normalization(const std::string& name) {
  if (name == "none") return PoseNormalization::none;
  if (name == "cameras") return PoseNormalization::cameras;
  if (name == "points") return PoseNormalization::points;
  if (name == "bounds") return PoseNormalization::bounds;
  if (name == "auto") return PoseNormalization::automatic;
  throw std::invalid_argument("pose normalisation '" + name +
                              "', expected one of none, cameras, points, bounds, auto");
}

std::string to_string(PoseNormalization mode) {
  switch (mode) {
    case PoseNormalization::none: return "none";
    case PoseNormalization::cameras: return "cameras";
    case PoseNormalization::points: return "points";
    case PoseNormalization::bounds: return "bounds";
    case PoseNormalization::automatic: return "auto";
  }
  return "auto";
}

void validate(const NormalizationOptions& o) {
  common::require(o.camera_radius > 0 && std::isfinite(o.camera_radius),
                  "NormalizationOptions.camera_radius", o.camera_radius, "> 0");
  common::require(o.points_half_extent > 0 && std::isfinite(o.points_half_extent),
                  "NormalizationOptions.points_half_extent", o.points_half_extent, "> 0");
  common::require(o.points_quantile >= 0 && o.points_quantile < 0.5,
                  "NormalizationOptions.points_quantile", o.points_quantile, "in [0, 0.5)");
}

SceneTransform fit_scene_transform(const torch::Tensor& camera_to_world, const torch::Tensor& points,
                                   const NormalizationOptions& options) {
  validate(options);
  const bool have_points = points.defined() && points.numel() > 0;
  if (have_points) {
    if (points.dim() != 2 || points.size(1) != 3 || !points.is_floating_point())
      throw std::invalid_argument("fit_scene_transform: points must be floating (N, 3), got " +
                                  c10::str(points.sizes()));
    if (!torch::isfinite(points).all().item<bool>())
      throw std::invalid_argument("fit_scene_transform: points hold a non-finite value");
  }
  PoseNormalization mode = options.mode;
  if (mode == PoseNormalization::automatic)
    mode = have_points ? PoseNormalization::points : PoseNormalization::cameras;
  if (mode == PoseNormalization::none) return SceneTransform{};
  if (mode == PoseNormalization::bounds)
    throw std::invalid_argument("fit_scene_transform: normalisation 'bounds' needs the near/far bounds of an "
                                "LLFF capture (capture_scene_transform fits it); use 'cameras' or 'points'");
  if (mode == PoseNormalization::points) {
    if (!have_points)
      throw std::invalid_argument("fit_scene_transform: normalisation 'points' but the capture "
                                  "has no 3D points; use 'cameras'");
    return from_points(points, options);
  }
  if (!camera_to_world.defined() || camera_to_world.dim() != 3 || camera_to_world.size(0) < 1 ||
      (camera_to_world.size(1) != 3 && camera_to_world.size(1) != 4) ||
      camera_to_world.size(2) != 4 || !camera_to_world.is_floating_point())
    throw std::invalid_argument("fit_scene_transform: camera_to_world must be floating (V, 4, 4) or "
                                "(V, 3, 4) with V >= 1, got " +
                                (camera_to_world.defined() ? c10::str(camera_to_world.sizes())
                                                           : std::string("undefined")));
  if (!torch::isfinite(camera_to_world).all().item<bool>())
    throw std::invalid_argument("fit_scene_transform: camera_to_world holds a non-finite value");
  return from_cameras(camera_to_world, options);
}

torch::Tensor to_field_frame(const torch::Tensor& points, const SceneTransform& t) {
  check_points3(points, "to_field_frame");
  const auto c = torch::tensor({t.centre[0], t.centre[1], t.centre[2]}, points.options());
  return (points - c) * t.scale;
}

torch::Tensor to_capture_frame(const torch::Tensor& points, const SceneTransform& t) {
  check_points3(points, "to_capture_frame");
  const auto c = torch::tensor({t.centre[0], t.centre[1], t.centre[2]}, points.options());
  return points / t.scale + c;
}

torch::Tensor poses_to_field_frame(const torch::Tensor& camera_to_world, const SceneTransform& t) {
  TORCH_CHECK(camera_to_world.defined() && camera_to_world.dim() >= 2 &&
                  camera_to_world.size(-1) == 4 &&
                  (camera_to_world.size(-2) == 4 || camera_to_world.size(-2) == 3),
              "poses_to_field_frame: poses must be (..., 4, 4) or (..., 3, 4)");
  torch::Tensor out = camera_to_world.clone();
  auto trans = out.index({"...", Slice(0, 3), 3});
  trans.copy_(to_field_frame(trans, t));
  return out;
}

}  // namespace vc3d::rendering::nerf
