#include "vc3d/rendering/rays.h"

#include <stdexcept>
#include <string>

#include "vc3d/common/check.h"

namespace vc3d::rendering {

using torch::indexing::Slice;

RayBundle RayBundle::slice(std::int64_t begin, std::int64_t end) const {
  RayBundle out;
  out.origins = origins.slice(0, begin, end);
  out.directions = directions.slice(0, begin, end);
  if (sample_points.defined()) out.sample_points = sample_points.slice(0, begin, end);
  if (sample_lengths.defined()) out.sample_lengths = sample_lengths.slice(0, begin, end);
  return out;
}

void check_ray_bundle(const RayBundle& rays) {
  if (!rays.origins.defined() || rays.origins.dim() != 2 || rays.origins.size(1) != 3)
    throw std::invalid_argument("RayBundle.origins must be (R, 3)");
  if (!rays.directions.defined() || rays.directions.sizes() != rays.origins.sizes())
    throw std::invalid_argument("RayBundle.directions must be (R, 3) like origins");
  if (!rays.origins.is_floating_point() ||
      rays.origins.scalar_type() != rays.directions.scalar_type()) {
    throw std::invalid_argument("RayBundle origins and directions must share a floating dtype");
  }
  if (rays.sample_points.defined() != rays.sample_lengths.defined())
    throw std::invalid_argument("RayBundle.sample_points and sample_lengths must both be set or "
                                "both undefined");
  if (rays.sample_lengths.defined()) {
    const auto R = rays.origins.size(0);
    if (rays.sample_lengths.dim() != 2 || rays.sample_lengths.size(0) != R)
      throw std::invalid_argument("RayBundle.sample_lengths must be (R, S) with R = " +
                                  std::to_string(R) + ", got " +
                                  c10::str(rays.sample_lengths.sizes()));
    const auto S = rays.sample_lengths.size(1);
    if (rays.sample_points.dim() != 3 || rays.sample_points.size(0) != R ||
        rays.sample_points.size(1) != S || rays.sample_points.size(2) != 3) {
      throw std::invalid_argument("RayBundle.sample_points must be (R, S, 3) = (" +
                                  std::to_string(R) + ", " + std::to_string(S) + ", 3), got " +
                                  c10::str(rays.sample_points.sizes()));
    }
  }
}

torch::Tensor get_pixels_from_image(ImageSize image_size, const PerspectiveCamera& camera) {
  common::require(image_size.width > 0 && image_size.height > 0,
                  "get_pixels_from_image: image_size",
                  std::to_string(image_size.width) + "x" + std::to_string(image_size.height),
                  "positive");
  const auto dtype = camera.R.defined() ? camera.R.scalar_type() : torch::kFloat;
  auto opts = torch::TensorOptions().dtype(dtype);
  const torch::Tensor x = torch::linspace(1.0, -1.0, image_size.width, opts);
  const torch::Tensor y = torch::linspace(1.0, -1.0, image_size.height, opts);
  if (image_size.width == 1) x.fill_(0.0);
  if (image_size.height == 1) y.fill_(0.0);
  // Row-major over pixels: index = row * W + col.
  auto grid = torch::meshgrid({y, x}, "ij");
  return torch::stack({grid[1], grid[0]}, -1).reshape({-1, 2});
}

torch::Tensor get_random_pixels_from_image(std::int64_t n, ImageSize image_size,
                                           const PerspectiveCamera& camera,
                                           c10::optional<at::Generator> generator,
                                           torch::Tensor* pixel_indices) {
  const std::int64_t total = image_size.width * image_size.height;
  common::require(n > 0 && n <= total, "get_random_pixels_from_image: n", n,
                  "in [1, " + std::to_string(total) + "]");
  const torch::Tensor grid = get_pixels_from_image(image_size, camera);
  const torch::Tensor idx = torch::randperm(total, generator, torch::kLong).slice(0, 0, n);
  if (pixel_indices) *pixel_indices = idx;
  return grid.index_select(0, idx);
}

RayBundle get_rays_from_pixels(const torch::Tensor& xy_grid, ImageSize image_size,
                               const PerspectiveCamera& camera) {
  check_camera(camera);
  TORCH_CHECK(xy_grid.dim() == 2 && xy_grid.size(1) == 2,
              "get_rays_from_pixels: xy_grid must be (N, 2), got ", xy_grid.sizes());
  const auto dtype = camera.R.scalar_type();
  const torch::Tensor xy = xy_grid.to(dtype);
  const torch::Tensor xv = (xy.select(1, 0) - camera.principal_point[0]) / camera.focal_length[0];
  const torch::Tensor yv = (xy.select(1, 1) - camera.principal_point[1]) / camera.focal_length[1];
  const torch::Tensor view = torch::stack({xv, yv, torch::ones_like(xv)}, 1);
  // X_world = (X_view - T) R^T; the direction is rotation only: d_world = d_view R^T.
  const torch::Tensor dirs = torch::matmul(view, camera.R.transpose(0, 1));
  RayBundle rays;
  rays.directions = dirs / dirs.norm(2, 1, true);
  rays.origins = camera.center().unsqueeze(0).expand({xy.size(0), 3});
  return rays;
}

RayBundle get_rays_for_image(const PerspectiveCamera& camera) {
  return get_rays_from_pixels(get_pixels_from_image(camera.image_size, camera), camera.image_size,
                              camera);
}

}  // namespace vc3d::rendering
