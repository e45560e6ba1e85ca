#include "vc3d/rendering/sdf_scene.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "vc3d/common/check.h"

namespace vc3d::rendering {
namespace {

torch::Tensor vec(std::initializer_list<double> values) {
  return torch::tensor(std::vector<double>(values), torch::kFloat);
}

void check_points(const torch::Tensor& points, const char* who) {
  TORCH_CHECK(points.defined() && points.dim() >= 1 && points.size(-1) == 3, who,
              ": points must be (..., 3), got ",
              points.defined() ? c10::str(points.sizes()) : std::string("undefined"));
}

}  // namespace

BoxSdf::BoxSdf(const std::array<double, 3>& center, const std::array<double, 3>& side_lengths) {
  for (int i = 0; i < 3; ++i)
    common::require(side_lengths[i] > 0, "BoxSdf.side_lengths[" + std::to_string(i) + "]",
                    side_lengths[i], "> 0");
  center_ = register_parameter("center", vec({center[0], center[1], center[2]}));
  side_lengths_ = register_parameter(
      "side_lengths", vec({side_lengths[0], side_lengths[1], side_lengths[2]}));
}

torch::Tensor BoxSdf::forward(const torch::Tensor& points) {
  check_points(points, "BoxSdf");
  const auto dtype = points.scalar_type();
  const torch::Tensor q =
      (points - center_.to(dtype)).abs() - 0.5 * side_lengths_.to(dtype);
  const torch::Tensor outside = q.clamp_min(0).norm(2, -1);
  const torch::Tensor inside = std::get<0>(q.max(-1)).clamp_max(0);
  return outside + inside;
}

SphereSdf::SphereSdf(const std::array<double, 3>& center, double radius) {
  common::require(radius > 0, "SphereSdf.radius", radius, "> 0");
  center_ = register_parameter("center", vec({center[0], center[1], center[2]}));
  radius_ = register_parameter("radius", vec({radius}));
}

torch::Tensor SphereSdf::forward(const torch::Tensor& points) {
  check_points(points, "SphereSdf");
  const auto dtype = points.scalar_type();
  return (points - center_.to(dtype)).norm(2, -1) - radius_.to(dtype).squeeze(0);
}

TorusSdf::TorusSdf(const std::array<double, 3>& center, const std::array<double, 2>& radii) {
  common::require(radii[0] > 0, "TorusSdf.radii[0] (major)", radii[0], "> 0");
  common::require(radii[1] > 0, "TorusSdf.radii[1] (minor)", radii[1], "> 0");
  center_ = register_parameter("center", vec({center[0], center[1], center[2]}));
  radii_ = register_parameter("radii", vec({radii[0], radii[1]}));
}

torch::Tensor TorusSdf::forward(const torch::Tensor& points) {
  check_points(points, "TorusSdf");
  const auto dtype = points.scalar_type();
  const torch::Tensor d = points - center_.to(dtype);
  const torch::Tensor r = radii_.to(dtype);
  const torch::Tensor ring = d.narrow(-1, 0, 2).norm(2, -1) - r[0];
  return torch::stack({ring, d.select(-1, 2)}, -1).norm(2, -1) - r[1];
}

torch::Tensor sdf_optical_depth(const torch::Tensor& sdf, double alpha, double beta) {
  TORCH_CHECK(alpha > 0 && alpha <= 1, "sdf_optical_depth: alpha ", alpha, " must lie in (0, 1]");
  TORCH_CHECK(beta > 0, "sdf_optical_depth: beta ", beta, " must be positive");
  // Each branch sees only its own half-line, so the unused branch is finite (no NaN gradients
  // leak through torch::where).
  const torch::Tensor s_out = sdf.clamp_min(0);
  const torch::Tensor s_in = sdf.clamp_max(0);
  // s > 0: 1 - a = 1 - 0.5 alpha exp(-s / beta).
  const torch::Tensor od_out = -torch::log1p(-0.5 * alpha * torch::exp(-s_out / beta));
  // s <= 0: 1 - a = (1 - alpha) + 0.5 alpha exp(s / beta); for alpha = 1 take the log exactly.
  const torch::Tensor od_in =
      (alpha == 1.0) ? std::log(2.0) - s_in / beta
                     : -torch::log((1.0 - alpha) + 0.5 * alpha * torch::exp(s_in / beta));
  return torch::where(sdf > 0, od_out, od_in);
}

SdfVolume::SdfVolume(std::shared_ptr<SdfShape> shape, SdfVolumeOptions options)
    : shape_(std::move(shape)), options_(options) {
  if (!shape_) throw std::invalid_argument("SdfVolume: shape is null");
  common::require(options_.alpha > 0 && options_.alpha <= 1, "SdfVolumeOptions.alpha",
                  options_.alpha, "in (0, 1]");
  common::require(options_.beta > 0, "SdfVolumeOptions.beta", options_.beta, "> 0");
  register_module("sdf", shape_);
  feature_ = register_parameter(
      "feature", vec({options_.feature[0], options_.feature[1], options_.feature[2]}));
}

FieldOutput SdfVolume::forward(const FieldSamples& samples) {
  const torch::Tensor& points = samples.points;  // (N, 3)
  check_points(points, "SdfVolume");
  TORCH_CHECK(samples.deltas.defined() && samples.deltas.sizes() == points.sizes().slice(0, 1),
              "SdfVolume: its density depends on the sampling; deltas must be ",
              points.sizes().slice(0, 1), ", got ",
              samples.deltas.defined() ? c10::str(samples.deltas.sizes()) : "undefined");
  const auto dtype = points.scalar_type();
  const torch::Tensor sdf = shape_->forward(points);  // (N)
  const torch::Tensor deltas = samples.deltas.to(dtype);
  const torch::Tensor od = sdf_optical_depth(sdf, options_.alpha, options_.beta);
  FieldOutput out;
  // sigma = -log(1 - a) / delta; a zero-length segment gets density 0.
  out.density = torch::where(deltas > 0, od / deltas.clamp_min(1e-30), torch::zeros_like(od));
  torch::Tensor base = torch::ones_like(points);
  if (options_.rainbow) {
    base = (points - shape_->center().to(dtype)).abs().clamp(0.02, 0.98);
  }
  out.color = base * feature_.to(dtype);
  return out;
}

}  // namespace vc3d::rendering
