#pragma once
// Fitting a field's parameters to posed images by gradient descent on the rendered colour
// (the course's train_box / train_sphere recipe).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <vector>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/sampler.h"
#include "vc3d/rendering/volume_renderer.h"

namespace vc3d::rendering {

/// One training view: a camera and the image it saw.
struct PosedImage {
  PerspectiveCamera camera;  // its image_size must match the image
  torch::Tensor image;       // (H, W, 3) RGB in [0, 1]
};

/// Options of fit_views().
struct FitViewsOptions {
  std::int64_t num_epochs = 1000;   // passes over the views, > 0
  std::int64_t batch_size = 4096;   // random rays per view and step, > 0
  double lr = 5e-4;                 // Adam learning rate, > 0
  std::uint64_t seed = 1;           // pixel draws and sampler jitter
  RenderOptions render{};           // chunking and background (sampling.training is forced on)
  /// With a path, SIGINT/SIGTERM (vc3d/common/interrupt.h) ends the fit after the epoch in which
  /// it arrived: the field's parameters, Adam's state, the next epoch and the random stream are
  /// written there atomically and vc3d::Interrupted is thrown. Empty: a signal ends the process.
  std::filesystem::path checkpoint;
  bool resume = false;  // continue from `checkpoint`: the same result as an uninterrupted fit
};

/// Per-epoch report: epoch index (0-based) and the mean MSE over that epoch's steps.
using FitProgress = std::function<void(std::int64_t epoch, double mean_loss)>;

/// Minimises the mean squared colour error between render(field, sampler, rays) and the target
/// pixels with Adam over the field's parameters that require grad. Each epoch takes one step per
/// view (in order), on options.batch_size pixels drawn without replacement. Returns the last
/// epoch's mean loss. Throws std::invalid_argument for no views, a size mismatch, bad options or
/// a field with no trainable parameter, vc3d::InputError for a missing or unreadable checkpoint
/// to resume from, vc3d::Interrupted as described at FitViewsOptions::checkpoint.
double fit_views(Field& field, const Sampler& sampler, const std::vector<PosedImage>& views,
                 const FitViewsOptions& options = {}, const FitProgress& progress = {});

}  // namespace vc3d::rendering
