#pragma once
// Working-memory estimate of training ImageToPoints (points_training.h), so that a batch or a
// model that cannot fit is refused before the data are loaded (vc3d/common/memory_budget.h)
// instead of being killed half way through the first epoch.
//
// The model: the data set in memory (images at model.image_size, clouds), the parameters with
// their gradients and Adam's two moments, and the activations autograd saves for every view of
// a batch: the encoder's feature maps, the decoder's layers (per point for the folding decoder)
// and the loss's nearest-neighbour terms. The per-view cost is measured with /usr/bin/time on
// configs/points.yaml for each decoder and scaled to other sizes by activation_floats_per_view()
// (points_memory.cpp states the measurements). Units: bytes.

#include <cstdint>

#include "vc3d/common/memory_budget.h"
#include "vc3d/learning/image_to_points.h"

namespace vc3d::learning {

/// Floats of activation one view keeps through a training step: the encoder's four blocks
/// (two convolutions, batch norms and ReLUs each), the feature, the decoder (fc: its layers and
/// the P x 3 output; folding: per point the concatenated input, two hidden layers and the
/// output) and the loss's per-point terms for the P predicted and `target_points` target points.
/// Throws std::invalid_argument for bad options or target_points < 1.
std::int64_t activation_floats_per_view(const ImageToPointsOptions& model, std::int64_t target_points);

/// Estimated bytes per view of a training step (forward and backward): the measured cost of
/// configs/points.yaml with the same decoder, times activation_floats_per_view / that recipe's.
double bytes_per_view(const ImageToPointsOptions& model, std::int64_t target_points);

/// Trainable parameters of ImageToPoints with these options, counted without building it.
std::int64_t parameter_count(const ImageToPointsOptions& model);

/// Peak bytes of training `model` on `train_views` views with batches of `batch_size` (at most
/// train_views views at a time; evaluation predicts up to 64 of the `eval_views` at a time) on
/// clouds of `target_points` points: the data set, the parameters with gradients and Adam's
/// moments, and the views in flight. `what` is left empty for the caller to name its option.
/// Throws std::invalid_argument for bad options or counts < 1.
common::MemoryEstimate estimate_points_memory(const ImageToPointsOptions& model, int batch_size,
                                              std::int64_t train_views, std::int64_t eval_views,
                                              std::int64_t target_points);

}  // namespace vc3d::learning
