#pragma once
// Rays and their samples (docs/conventions.md, "rendering").

#include <cstdint>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"

namespace vc3d::rendering {

/// A batch of R rays in world coordinates, with the S samples a sampler placed on each.
/// Invariants (check_ray_bundle): origins and directions (R, 3), directions of unit length;
/// sample_points (R, S, 3) and sample_lengths (R, S) either both undefined (not sampled yet) or
/// both set, with sample_points = origins + sample_lengths * directions and lengths
/// non-decreasing along S. Lengths are distances along the unit direction (scene units).
struct RayBundle {
  torch::Tensor origins;         // (R, 3) world
  torch::Tensor directions;      // (R, 3) world, unit length
  torch::Tensor sample_points;   // (R, S, 3) world, or undefined
  torch::Tensor sample_lengths;  // (R, S) distance from the origin, or undefined

  std::int64_t size() const { return origins.defined() ? origins.size(0) : 0; }
  /// Rays [begin, end) of the bundle (views, no copy), samples included when present.
  RayBundle slice(std::int64_t begin, std::int64_t end) const;
};

/// Throws std::invalid_argument naming the field when `rays` breaks a RayBundle invariant
/// (shapes and dtypes only; unit length is not re-checked).
void check_ray_bundle(const RayBundle& rays);

/// The NDC coordinates of every pixel centre, (H*W, 2) as (x, y), row-major over pixels (index
/// row * W + col), in the course's orientation: x = linspace(+1, -1, W) across columns,
/// y = linspace(+1, -1, H) down the rows, so the top-left pixel is (+1, +1).
/// The dtype is the camera's. Throws std::invalid_argument for a non-positive size.
torch::Tensor get_pixels_from_image(ImageSize image_size, const PerspectiveCamera& camera);

/// `n` distinct pixels drawn uniformly without replacement (the training batch): (n, 2) NDC as
/// get_pixels_from_image. When `pixel_indices` is given it receives the (n,) int64 row-major
/// pixel indices, to gather the matching target colours. Throws std::invalid_argument when n <= 0
/// or n > H*W.
torch::Tensor get_random_pixels_from_image(std::int64_t n, ImageSize image_size,
                                           const PerspectiveCamera& camera,
                                           c10::optional<at::Generator> generator = c10::nullopt,
                                           torch::Tensor* pixel_indices = nullptr);

/// Rays through NDC points `xy_grid` (N, 2): origin the camera centre, direction the unit
/// world-space vector towards the point unprojected at depth 1,
/// X_view = ((x - px) / fx, (y - py) / fy, 1), X_world = (X_view - T) R^T.
/// Returns a RayBundle without samples, in the camera's dtype. TORCH_CHECKs the shape.
RayBundle get_rays_from_pixels(const torch::Tensor& xy_grid, ImageSize image_size,
                               const PerspectiveCamera& camera);

/// All H*W rays of `camera`, row-major over pixels (get_rays_from_pixels of
/// get_pixels_from_image).
RayBundle get_rays_for_image(const PerspectiveCamera& camera);

}  // namespace vc3d::rendering
