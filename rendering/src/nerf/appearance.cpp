#include "vc3d/rendering/nerf/appearance.h"

#include <stdexcept>

#include "vc3d/rendering/image_metrics.h"

namespace vc3d::rendering::nerf {

std::string to_string(AppearanceModel model) {
  return model == AppearanceModel::affine ? "affine" : "off";
}

AppearanceModel parse_appearance_model(const std::string& name) {
  if (name == "off") return AppearanceModel::off;
  if (name == "affine") return AppearanceModel::affine;
  throw std::invalid_argument("appearance model '" + name + "' is unknown; expected off or affine");
}

torch::Tensor identity_appearance(std::int64_t n_images) {
  if (n_images < 1)
    throw std::invalid_argument("identity_appearance: n_images is " + std::to_string(n_images) +
                                ", expected >= 1");
  auto maps = torch::zeros({n_images, 3, 4}, torch::kFloat);
  maps.narrow(2, 0, 3).copy_(torch::eye(3, torch::kFloat).expand({n_images, 3, 3}));
  return maps;
}

torch::Tensor apply_appearance(const torch::Tensor& rgb, const torch::Tensor& maps) {
  if (rgb.dim() < 1 || rgb.size(-1) != 3)
    throw std::invalid_argument("apply_appearance: rgb must be (..., 3)");
  if (maps.dim() == 2 && maps.size(0) == 3 && maps.size(1) == 4)  // one map for all
    return torch::addmm(maps.select(1, 3), rgb.reshape({-1, 3}), maps.narrow(1, 0, 3).t()).view(rgb.sizes());
  if (rgb.dim() != 2 || maps.dim() != 3 || maps.size(0) != rgb.size(0) || maps.size(1) != 3 || maps.size(2) != 4)
    throw std::invalid_argument("apply_appearance: maps must be (3, 4), or (R, 3, 4) with rgb (R, 3)");
  // (R, 3, 3) x (R, 3, 1) + (R, 3)
  return torch::bmm(maps.narrow(2, 0, 3), rgb.unsqueeze(2)).squeeze(2) + maps.select(2, 3);
}

torch::Tensor fit_appearance(const torch::Tensor& rendered, const torch::Tensor& target,
                             double ridge) {
  if (rendered.dim() != 2 || rendered.size(1) != 3 || target.sizes() != rendered.sizes())
    throw std::invalid_argument("fit_appearance: rendered and target must both be (N, 3)");
  const std::int64_t n = rendered.size(0);
  if (n == 0) throw std::invalid_argument("fit_appearance: no pixels");
  if (!(ridge >= 0)) throw std::invalid_argument("fit_appearance: ridge must be >= 0");
  // Rows [c, 1] (N, 4); the map's transpose W (4, 3) solves (X^T X + l I) W = X^T Y + l W0.
  const auto x = torch::cat({rendered.to(torch::kDouble), torch::ones({n, 1}, torch::kDouble)}, 1);
  const auto y = target.to(torch::kDouble);
  const double l = ridge * double(n);
  const auto w0 = identity_appearance(1)[0].to(torch::kDouble).t();
  const auto lhs = x.t().mm(x) + l * torch::eye(4, torch::kDouble);
  const auto rhs = x.t().mm(y) + l * w0;
  return at::linalg_solve(lhs, rhs).t().to(torch::kFloat).contiguous();
}

torch::Tensor mean_appearance(const torch::Tensor& maps) {
  if (maps.dim() != 3 || maps.size(1) != 3 || maps.size(2) != 4 || maps.size(0) == 0)
    throw std::invalid_argument("mean_appearance: maps must be (V, 3, 4), V >= 1");
  return maps.mean(0);
}

AppearanceScores score_view(const torch::Tensor& render, const torch::Tensor& photo, const torch::Tensor& map) {
  if (render.dim() != 3 || render.size(2) != 3 || photo.sizes() != render.sizes() || render.size(1) < 2)
    throw std::invalid_argument("score_view: render and photo must both be (H, W, 3) with W >= 2");
  const auto mapped = [&](const torch::Tensor& image, const torch::Tensor& m) {
    return m.defined() ? apply_appearance(image, m) : image;
  };
  AppearanceScores out;
  const auto image = mapped(render, map);
  out.psnr = psnr(image, photo);
  out.ssim = ssim(image, photo);
  out.psnr_no_map = psnr(render, photo);
  const std::int64_t w = render.size(1), half = w / 2;
  const auto left = render.narrow(1, 0, half), right = render.narrow(1, half, w - half);
  const auto right_photo = photo.narrow(1, half, w - half);
  const auto fit = fit_appearance(left.reshape({-1, 3}), photo.narrow(1, 0, half).reshape({-1, 3}));
  out.psnr_right_half = psnr(mapped(right, map), right_photo);
  out.psnr_right_half_fit_left = psnr(mapped(right, fit), right_photo);
  return out;
}

}  // namespace vc3d::rendering::nerf
