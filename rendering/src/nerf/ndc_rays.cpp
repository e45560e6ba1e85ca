#include "vc3d/rendering/nerf/ndc_rays.h"

#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include "vc3d/common/check.h"

namespace vc3d::rendering::nerf {
namespace {

torch::Tensor poses_3x4(const torch::Tensor& c2w, const char* who) {
  TORCH_CHECK(c2w.dim() == 3 && c2w.size(0) >= 1 && (c2w.size(1) == 3 || c2w.size(1) == 4) && c2w.size(2) == 4,
              who, ": camera_to_world must be (V, 4, 4) or (V, 3, 4), got ", c2w.sizes());
  return c2w.detach().to(torch::kDouble).narrow(1, 0, 3);
}

// The reference camera's rotation (3, 3) and centre (3) in `dtype`.
std::pair<torch::Tensor, torch::Tensor> reference_frame(const NdcSpace& ndc, torch::ScalarType dtype) {
  const auto r = torch::tensor(std::vector<double>(ndc.rotation.begin(), ndc.rotation.end()), torch::kDouble).view({3, 3});
  const auto c = torch::tensor(std::vector<double>(ndc.origin.begin(), ndc.origin.end()), torch::kDouble);
  return {r.to(dtype), c.to(dtype)};
}

}  // namespace

void validate(const NdcSpace& n) {
  if (!n.enabled) return;
  common::require(n.focal_x > 0, "NdcSpace.focal_x", n.focal_x, "> 0");
  common::require(n.focal_y > 0, "NdcSpace.focal_y", n.focal_y, "> 0");
  common::require(n.near > 0, "NdcSpace.near", n.near, "> 0");
}

NdcSpace fit_ndc_space(const torch::Tensor& camera_to_world, double focal_x, double focal_y, double near) {
  const torch::Tensor p = poses_3x4(camera_to_world, "fit_ndc_space");
  NdcSpace n;
  n.enabled = true;
  n.focal_x = focal_x;
  n.focal_y = focal_y;
  n.near = near;
  validate(n);
  // NeRF's poses_avg: z the mean back axis, y the mean up axis made orthogonal to it.
  const torch::Tensor back = p.select(2, 2).mean(0);
  const torch::Tensor up = p.select(2, 1).mean(0);
  const torch::Tensor z = back / back.norm();
  torch::Tensor x = torch::cross(up, z, 0);
  if (!(x.norm().item<double>() > 1e-9))
    throw std::invalid_argument("fit_ndc_space: the cameras' mean up and view axes are parallel");
  x = x / x.norm();
  const torch::Tensor y = torch::cross(z, x, 0);
  const torch::Tensor r = torch::stack({x, y, z}, 1);  // columns: the reference camera's axes
  for (int i = 0; i < 9; ++i) n.rotation[std::size_t(i)] = r[i / 3][i % 3].item<double>();
  const torch::Tensor c = p.select(2, 3).mean(0);
  for (int a = 0; a < 3; ++a) n.origin[std::size_t(a)] = c[a].item<double>();
  return n;
}

std::vector<torch::Tensor> ndc_rays(const torch::Tensor& origins, const torch::Tensor& directions,
                                    const NdcSpace& ndc) {
  TORCH_CHECK(origins.dim() == 2 && origins.size(1) == 3, "ndc_rays: origins must be (R, 3), got ", origins.sizes());
  TORCH_CHECK(directions.sizes() == origins.sizes(), "ndc_rays: directions must be (R, 3)");
  if (!ndc.enabled) throw std::invalid_argument("ndc_rays: the NDC space is not enabled");
  validate(ndc);
  const auto [r, c] = reference_frame(ndc, origins.scalar_type());
  // Into the reference camera's frame: x_ref = R^T (x - c), rows: (x - c) R.
  torch::Tensor o = (origins - c).matmul(r);
  torch::Tensor d = directions.matmul(r);
  const double n = ndc.near;
  auto dz = d.select(1, 2);
  dz = torch::where(dz < 0, dz, torch::full_like(dz, -1e-6));
  const auto dx = d.select(1, 0), dy = d.select(1, 1);
  // Shift to the near plane z = -near.
  const auto t = -(n + o.select(1, 2)) / dz;
  const auto ox = o.select(1, 0) + t * dx, oy = o.select(1, 1) + t * dy, oz = torch::full_like(t, -n);
  const double fx = ndc.focal_x, fy = ndc.focal_y;
  const auto o0 = -fx * ox / oz, o1 = -fy * oy / oz, o2 = 1 + 2 * n / oz;
  const auto d0 = -fx * (dx / dz - ox / oz), d1 = -fy * (dy / dz - oy / oz), d2 = -2 * n / oz;
  return {torch::stack({o0, o1, o2}, 1), torch::stack({d0, d1, d2}, 1)};
}

torch::Tensor ndc_to_world(const torch::Tensor& points, const NdcSpace& ndc) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 3, "ndc_to_world: points must be (N, 3), got ", points.sizes());
  if (!ndc.enabled) throw std::invalid_argument("ndc_to_world: the NDC space is not enabled");
  validate(ndc);
  TORCH_CHECK(points.numel() == 0 || (points.select(1, 2) < 1).all().item<bool>(),
              "ndc_to_world: z' must be < 1 (z' = 1 is infinitely far)");
  const auto [r, c] = reference_frame(ndc, points.scalar_type());
  const auto z = 2 * ndc.near / (points.select(1, 2) - 1);
  const auto x = -points.select(1, 0) * z / ndc.focal_x, y = -points.select(1, 1) * z / ndc.focal_y;
  // Back to the world: x = R x_ref + c, rows: x_ref R^T + c.
  return torch::stack({x, y, z}, 1).matmul(r.t()) + c;
}

bool is_forward_facing(const torch::Tensor& camera_to_world, double max_angle_deg) {
  const torch::Tensor p = poses_3x4(camera_to_world, "is_forward_facing");
  const torch::Tensor back = p.select(2, 2);
  torch::Tensor mean = back.mean(0);
  if (!(mean.norm().item<double>() > 1e-9)) return false;
  mean = mean / mean.norm();
  const double min_cos = (back.matmul(mean) / back.norm(2, 1)).min().item<double>();
  return min_cos >= std::cos(max_angle_deg * M_PI / 180.0);
}

}  // namespace vc3d::rendering::nerf
