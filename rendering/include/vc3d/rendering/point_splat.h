#pragma once
// A small point-cloud rasteriser for visualisation (the course's point_vis.png): every point is a
// disk of a fixed NDC radius, composited front to back like PyTorch3D's PointsRasterizer with
// AlphaCompositor.

#include <array>
#include <cstdint>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"

namespace vc3d::rendering {

/// Options of splat_points().
struct PointSplatOptions {
  double radius = 0.01;                       // disk radius in NDC units, > 0
  std::int64_t points_per_pixel = 8;          // K nearest points composited per pixel, > 0
  std::array<double, 3> background{0, 0, 0};  // RGB behind the points
};

/// Renders points (N, 3) in world coordinates with colours (N, 3) or (3,) in [0, 1] as seen by
/// `camera` (its image_size; pixel centres as get_pixels_from_image). Each point within `radius`
/// of a pixel centre (in NDC) and in front of the camera contributes alpha = 1 - d^2 / r^2; the K
/// nearest in depth are composited front to back, c = sum_k alpha_k c_k prod_{j<k} (1 - alpha_j),
/// plus the background times the remaining transmittance. Returns float32 (H, W, 3). Not
/// differentiable (a visualisation).
/// Throws std::invalid_argument for bad shapes or options.
torch::Tensor splat_points(const torch::Tensor& points, const torch::Tensor& colors,
                           const PerspectiveCamera& camera, const PointSplatOptions& options = {});

}  // namespace vc3d::rendering
