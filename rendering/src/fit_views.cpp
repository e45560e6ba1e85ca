#include "vc3d/rendering/fit_views.h"

#include <optional>
#include <stdexcept>
#include <string>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/optim/adam.h>
#include <torch/serialize.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/check.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/detail/checkpoint_archive.h"
#include "vc3d/rendering/rays.h"

namespace vc3d::rendering {
namespace {

constexpr const char* kFormat = "vc3d-fit-checkpoint-1";

void save_fit(const std::filesystem::path& path, Field& field, torch::optim::Adam& optimizer,
              std::int64_t next_epoch, const at::Generator& generator) {
  torch::serialize::OutputArchive ar, field_ar, optimizer_ar;
  ar.write("format", c10::IValue(std::string(kFormat)));
  field.save(field_ar);
  ar.write("field", field_ar);
  optimizer.save(optimizer_ar);
  ar.write("optimizer", optimizer_ar);
  ar.write("epoch", torch::tensor(next_epoch, torch::kLong));
  ar.write("generator", generator.get_state());
  write_atomically(path, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); });
}

// Restores what save_fit wrote; returns the next epoch.
std::int64_t load_fit(const std::filesystem::path& path, Field& field,
                      torch::optim::Adam& optimizer, at::Generator& generator) {
  torch::serialize::InputArchive ar = vc3d::detail::open_checkpoint_archive(path, "format", kFormat, "fit checkpoint");
  try {
    torch::serialize::InputArchive field_ar, optimizer_ar;
    ar.read("field", field_ar);
    field.load(field_ar);
    ar.read("optimizer", optimizer_ar);
    optimizer.load(optimizer_ar);
    torch::Tensor epoch, state;
    ar.read("epoch", epoch);
    ar.read("generator", state);
    generator.set_state(state);
    return epoch.item<std::int64_t>();
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": not a readable fit checkpoint (" +
                     std::string(e.what()).substr(0, 120) + ")");
  }
}

}  // namespace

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
  std::int64_t first = 0;
  if (options.resume) {
    common::require(!options.checkpoint.empty(), "FitViewsOptions.checkpoint", "(empty)",
                    "the checkpoint to resume from");
    first = load_fit(options.checkpoint, field, optimizer, generator);
    common::require(first >= 0 && first < options.num_epochs, "the checkpoint's next epoch",
                    first, "in [0, num_epochs = " + std::to_string(options.num_epochs) + ")");
  }
  std::optional<InterruptibleScope> interruptible;
  if (!options.checkpoint.empty()) interruptible.emplace();
  double last = 0.0;
  for (std::int64_t epoch = first; epoch < options.num_epochs; ++epoch) {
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
    if (interruptible && interrupt_requested() && epoch + 1 < options.num_epochs) {
      save_fit(options.checkpoint, field, optimizer, epoch + 1, generator);
      throw Interrupted(interrupt_signal(), "epoch " + std::to_string(epoch + 1) + " of " +
                                                std::to_string(options.num_epochs));
    }
  }
  return last;
}

}  // namespace vc3d::rendering
