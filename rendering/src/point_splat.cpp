#include "vc3d/rendering/point_splat.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "vc3d/common/check.h"

namespace vc3d::rendering {

// Written here rather than taken from a library: PyTorch3D's rasteriser is Python/CUDA only and
// OpenCV has no depth-sorted alpha splatting; the loop below is a few dozen lines.
torch::Tensor splat_points(const torch::Tensor& points, const torch::Tensor& colors,
                           const PerspectiveCamera& camera, const PointSplatOptions& options) {
  common::require(options.radius > 0, "PointSplatOptions.radius", options.radius, "> 0");
  common::require(options.points_per_pixel > 0, "PointSplatOptions.points_per_pixel",
                  options.points_per_pixel, "> 0");
  if (!points.defined() || points.dim() != 2 || points.size(1) != 3) {
    throw std::invalid_argument("splat_points: points must be (N, 3)");
  }
  const auto N = points.size(0);
  if (!colors.defined() || !((colors.dim() == 1 && colors.size(0) == 3) ||
                             (colors.dim() == 2 && colors.size(0) == N && colors.size(1) == 3))) {
    throw std::invalid_argument("splat_points: colors must be (N, 3) or (3,)");
  }
  check_camera(camera);
  const auto H = camera.image_size.height, W = camera.image_size.width;
  const torch::Tensor ndc = world_to_ndc(points.detach().to(torch::kDouble), camera.to(torch::kDouble))
                                .contiguous();
  const torch::Tensor col = colors.detach().to(torch::kDouble).expand({N, 3}).contiguous();
  const double* p = ndc.data_ptr<double>();
  const double* c = col.data_ptr<double>();
  const std::int64_t K = options.points_per_pixel;
  struct Hit {
    double z, alpha;
    std::int64_t point;
  };
  std::vector<std::vector<Hit>> hits(std::size_t(H * W));
  const double r = options.radius, r2 = r * r;
  // NDC <-> pixel: x = 1 - 2 col / (W - 1), y = 1 - 2 row / (H - 1).
  const double sx = W > 1 ? 0.5 * double(W - 1) : 0.0, sy = H > 1 ? 0.5 * double(H - 1) : 0.0;
  for (std::int64_t i = 0; i < N; ++i) {
    const double x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
    if (!(z > 0) || !std::isfinite(x) || !std::isfinite(y)) continue;
    const double cc = (1.0 - x) * sx, rc = (1.0 - y) * sy;
    const std::int64_t c0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(cc - r * sx)));
    const std::int64_t c1 = std::min<std::int64_t>(W - 1, std::int64_t(std::floor(cc + r * sx)));
    const std::int64_t r0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(rc - r * sy)));
    const std::int64_t r1 = std::min<std::int64_t>(H - 1, std::int64_t(std::floor(rc + r * sy)));
    for (std::int64_t row = r0; row <= r1; ++row) {
      const double py = H > 1 ? 1.0 - double(row) / sy : 0.0;
      for (std::int64_t cl = c0; cl <= c1; ++cl) {
        const double px = W > 1 ? 1.0 - double(cl) / sx : 0.0;
        const double d2 = (px - x) * (px - x) + (py - y) * (py - y);
        if (d2 >= r2) continue;
        auto& list = hits[std::size_t(row * W + cl)];
        const Hit hit{z, 1.0 - d2 / r2, i};
        if (std::int64_t(list.size()) < K) {
          list.push_back(hit);
        } else {
          auto farthest = std::max_element(list.begin(), list.end(),
                                           [](const Hit& a, const Hit& b) { return a.z < b.z; });
          if (hit.z < farthest->z) *farthest = hit;
        }
      }
    }
  }
  torch::Tensor image = torch::empty({H, W, 3}, torch::kFloat);
  float* out = image.data_ptr<float>();
  for (std::int64_t k = 0; k < H * W; ++k) {
    auto& list = hits[std::size_t(k)];
    std::sort(list.begin(), list.end(), [](const Hit& a, const Hit& b) { return a.z < b.z; });
    double rgb[3] = {0, 0, 0}, T = 1.0;
    for (const Hit& h : list) {
      for (int ch = 0; ch < 3; ++ch) rgb[ch] += T * h.alpha * c[3 * h.point + ch];
      T *= 1.0 - h.alpha;
    }
    for (int ch = 0; ch < 3; ++ch) out[3 * k + ch] = float(rgb[ch] + T * options.background[ch]);
  }
  return image;
}

}  // namespace vc3d::rendering
