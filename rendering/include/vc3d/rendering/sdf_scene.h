#pragma once
// Signed-distance scenes rendered as volumes (the course's SDFVolume): a shape's SDF s(p) mapped
// to per-sample opacity, then to density, with a constant or "rainbow" colour.

#include <array>
#include <memory>
#include <string>

#include <torch/nn/module.h>
#include <torch/types.h>

#include "vc3d/rendering/field.h"

namespace vc3d::rendering {

/// A signed distance function s(p): negative inside, positive outside, in scene units.
/// Shape parameters are torch parameters (float32 by default), registered under the names given
/// below; freeze one with `param.requires_grad_(false)`.
class SdfShape : public torch::nn::Module {
 public:
  ~SdfShape() override = default;
  /// (..., 3) world points -> (...) signed distances, differentiable in points and parameters.
  virtual torch::Tensor forward(const torch::Tensor& points) = 0;
  /// The shape's centre (3,), used by the rainbow colour.
  virtual torch::Tensor center() const = 0;
};

/// Axis-aligned box: parameters "center" (3,) and "side_lengths" (3,).
/// q = |p - c| - side / 2, s = |max(q, 0)| + min(max(q_x, q_y, q_z), 0) (Quilez's exact box SDF).
class BoxSdf final : public SdfShape {
 public:
  /// Throws std::invalid_argument when a side length is <= 0.
  BoxSdf(const std::array<double, 3>& center, const std::array<double, 3>& side_lengths);
  torch::Tensor forward(const torch::Tensor& points) override;
  torch::Tensor center() const override { return center_; }
  torch::Tensor center_, side_lengths_;
};

/// Sphere: parameters "center" (3,) and "radius" (1,); s = |p - c| - r.
class SphereSdf final : public SdfShape {
 public:
  /// Throws std::invalid_argument when radius <= 0.
  SphereSdf(const std::array<double, 3>& center, double radius);
  torch::Tensor forward(const torch::Tensor& points) override;
  torch::Tensor center() const override { return center_; }
  torch::Tensor center_, radius_;
};

/// Torus around the Z axis through `center`: parameters "center" (3,) and "radii" (2,) =
/// (major R, minor r); s = |(|(d_x, d_y)| - R, d_z)| - r with d = p - c (the course's torus).
class TorusSdf final : public SdfShape {
 public:
  /// Throws std::invalid_argument unless 0 < minor radius and 0 < major radius.
  TorusSdf(const std::array<double, 3>& center, const std::array<double, 2>& radii);
  torch::Tensor forward(const torch::Tensor& points) override;
  torch::Tensor center() const override { return center_; }
  torch::Tensor center_, radii_;
};

/// Options of SdfVolume.
struct SdfVolumeOptions {
  double alpha = 1.0;                        // peak opacity in (0, 1]
  double beta = 0.05;                        // transition width of the opacity (scene units), > 0
  bool rainbow = true;                       // colour = clamp(|p - centre|, 0.02, 0.98) * feature
  std::array<double, 3> feature{1.0, 1.0, 1.0};  // constant colour (parameter "feature")
};

/// The course's opacity of a sample at signed distance s (alpha, beta as in SdfVolumeOptions):
///   a(s) = alpha * 0.5 * exp(-s / beta)          for s > 0,
///   a(s) = alpha * (1 - 0.5 * exp(s / beta))     for s <= 0.
/// Returns -log(1 - a(s)) (the optical depth of the sample) computed stably (log-space for
/// s <= 0, log1p for s > 0), finite for any finite s. Shape of `sdf`.
torch::Tensor sdf_optical_depth(const torch::Tensor& sdf, double alpha, double beta);

/// A volume made from an SdfShape. Density sigma_i = -log(1 - a(s(p_i))) / delta_i with
/// delta_i = FieldSamples::deltas (render() passes deltas_from_lengths(t), the last 1e10), so
/// that sigma_i delta_i = -log(1 - a): each sample's opacity is a(s) whatever the sampling.
/// Zero-length segments get density 0; forward() throws c10::Error without deltas.
/// Parameter "feature" (3,) holds the constant colour.
class SdfVolume final : public Field {
 public:
  /// Throws std::invalid_argument for a null shape or options out of range.
  SdfVolume(std::shared_ptr<SdfShape> shape, SdfVolumeOptions options = {});
  FieldOutput forward(const FieldSamples& samples) override;
  SdfShape& shape() { return *shape_; }
  const SdfVolumeOptions& options() const { return options_; }
  torch::Tensor feature_;

 private:
  std::shared_ptr<SdfShape> shape_;
  SdfVolumeOptions options_;
};

}  // namespace vc3d::rendering
