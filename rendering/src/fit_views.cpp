#include "vc3d/rendering/fit_views.h"

#include <stdexcept>
#include <string>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/optim/adam.h>

#include "vc3d/common/check.h"
#include "vc3d/rendering/rays.h"

namespace vc3d::rendering {

double fit_views(Field& field, const Sampler& sampler, const std::vector<PosedImage>& views,
                 const FitViewsOptions& options, const FitProgress& progress) {
  if (views.empty()) throw std::invalid_argument("fit_views: no views");
  common::require(options.num_epochs > 0, "FitViewsOptions.num_epochs", options.num_epochs, "> 0");
  common::require(options.batch_size > 0, "FitViewsOptions.batch_size", options.batch_size, "> 0");
  common::require(options.lr > 0, "FitViewsOptions.lr", options.lr, "> 0");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const auto& v = views[i];
    check_camera(v.camera);
    const auto& s = v.camera.image_size;
    if (!v.image.defined() || v.image.dim() != 3 || v.image.size(0) != s.height ||
        v.image.size(1) != s.width || v.image.size(2) != 3) {
      throw std::invalid_argument("fit_views: view " + std::to_string(i) + " image must be (" +
                                  std::to_string(s.height) + ", " + std::to_string(s.width) +
                                  ", 3), got " +
                                  (v.image.defined() ? c10::str(v.image.sizes()) : std::string("undefined")));
    }
  }
  std::vector<torch::Tensor> params;
  for (const auto& p : field.parameters()) {
    if (p.requires_grad()) params.push_back(p);
  }
  if (params.empty()) throw std::invalid_argument("fit_views: the field has no trainable parameter");
  torch::optim::Adam optimizer(params, torch::optim::AdamOptions(options.lr));
  at::Generator generator = at::detail::createCPUGenerator(options.seed);
  RenderOptions render_options = options.render;
  render_options.sampling.training = true;
  render_options.sampling.generator = generator;
  std::vector<torch::Tensor> targets;
  for (const auto& v : views) targets.push_back(v.image.reshape({-1, 3}).to(torch::kFloat));
  double last = 0.0;
  for (std::int64_t epoch = 0; epoch < options.num_epochs; ++epoch) {
    double sum = 0.0;
    for (std::size_t i = 0; i < views.size(); ++i) {
      const auto& cam = views[i].camera;
      const std::int64_t n =
          std::min<std::int64_t>(options.batch_size, cam.image_size.width * cam.image_size.height);
      torch::Tensor idx;
      const torch::Tensor xy = get_random_pixels_from_image(n, cam.image_size, cam, generator, &idx);
      const RayBundle rays = get_rays_from_pixels(xy, cam.image_size, cam);
      const RenderOutput out = render(field, sampler, rays, render_options);
      const torch::Tensor target = targets[i].index_select(0, idx).to(out.color.scalar_type());
      const torch::Tensor loss = torch::mse_loss(out.color, target);
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      sum += loss.item<double>();
    }
    last = sum / double(views.size());
    if (progress) progress(epoch, last);
  }
  return last;
}

}  // namespace vc3d::rendering
