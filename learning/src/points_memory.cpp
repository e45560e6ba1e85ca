#include "vc3d/learning/points_memory.h"

#include <algorithm>
#include <sstream>

#include "vc3d/common/check.h"

namespace vc3d::learning {
namespace {

// Per-view costs, measured on configs/points.yaml (image_size 64, channels 16, feature_dim 256,
// num_points 1024) with a vc3d-cubes data set of the default 100 cubes x 16 views (1280 training
// views, 1024 points per cloud): peak RSS (/usr/bin/time -f %M) of `vc3d-points train --threads
// 1 --set train.epochs=1` at several train.batch_size values; the cost is the largest slope
// between two runs (RSS difference / views difference). Runs of 32 views or fewer are left out:
// their peak is the evaluation's (64 views at a time), not the step's.
//
// fc decoder: batch 256 / 640 / 1280 -> 664 / 947 / 1,328 MiB: 753 KiB per view between 256
// and 640 (610 KiB between 640 and 1280).
constexpr double kFcViewBytes = 771072;
// folding decoder: batch 128 / 256 / 640 -> 1,123 / 1,873 / 4,046 MiB: 6,004 KiB per view
// between 128 and 256 (5,793 KiB between 256 and 640).
constexpr double kFoldingViewBytes = 6148096;
// Bytes per parameter in training: the value, its gradient and Adam's two moments (float32).
constexpr double kParameterBytes = 16;
// Views predicted at a time by the evaluation (points_training.cpp's predict()).
constexpr std::int64_t kEvalBatch = 64;

ImageToPointsOptions shipped(PointDecoder decoder) {
  ImageToPointsOptions o;  // configs/points.yaml's model, but for its channels
  o.channels = 16;
  o.decoder = decoder;
  return o;
}
constexpr std::int64_t kShippedTargetPoints = 1024;

std::int64_t linear(std::int64_t in, std::int64_t out) { return in * out + out; }

}  // namespace

std::int64_t activation_floats_per_view(const ImageToPointsOptions& m, std::int64_t target_points) {
  validate(m);
  common::require(target_points >= 1, "activation_floats_per_view: target_points", target_points, ">= 1");
  const std::int64_t S = m.image_size, P = m.num_points, f = m.feature_dim;
  std::int64_t floats = 0;
  for (int level = 0; level < 4; ++level) {
    const std::int64_t side = S >> (level + 1), channels = std::int64_t(m.channels) << level;
    floats += 6 * channels * side * side;  // two convolutions, batch norms and ReLUs
  }
  floats += 2 * f;  // the feature's linear layer and ReLU
  if (m.decoder == PointDecoder::fc)
    floats += 2 * 512 * 2 + 2 * 3 * P;  // two hidden layers (linear + ReLU), the output and its offset
  else
    floats += P * ((f + 3) + 2 * 256 + 2 * 256 + 3 + 3);  // per point: input, two hidden layers, output
  return floats + 6 * (P + target_points);  // the loss: indices, distances, gradients
}

double bytes_per_view(const ImageToPointsOptions& m, std::int64_t target_points) {
  const double measured = m.decoder == PointDecoder::fc ? kFcViewBytes : kFoldingViewBytes;
  return measured * double(activation_floats_per_view(m, target_points)) /
         double(activation_floats_per_view(shipped(m.decoder), kShippedTargetPoints));
}

std::int64_t parameter_count(const ImageToPointsOptions& m) {
  validate(m);
  std::int64_t n = 0, in = 3, out = m.channels;
  for (int level = 0; level < 4; ++level, in = out, out *= 2)
    n += 9 * in * out + 9 * out * out + 4 * out;  // two 3x3 convolutions (no bias), two batch norms
  const std::int64_t side = m.image_size / 16;
  n += linear(in * side * side, m.feature_dim);
  if (m.decoder == PointDecoder::fc)
    return n + linear(m.feature_dim, 512) + linear(512, 512) + linear(512, 3 * std::int64_t(m.num_points));
  return n + linear(m.feature_dim + 3, 256) + linear(256, 256) + linear(256, 3);
}

common::MemoryEstimate estimate_points_memory(const ImageToPointsOptions& m, int batch_size, std::int64_t train_views,
                                              std::int64_t eval_views, std::int64_t target_points) {
  common::require(batch_size >= 1, "estimate_points_memory: batch_size", batch_size, ">= 1");
  common::require(train_views >= 1, "estimate_points_memory: train_views", train_views, ">= 1");
  common::require(eval_views >= 1, "estimate_points_memory: eval_views", eval_views, ">= 1");
  const double per_view = bytes_per_view(m, target_points);
  const std::int64_t in_flight = std::max(std::min<std::int64_t>(batch_size, train_views), std::min(kEvalBatch, eval_views));
  const double S2 = double(m.image_size) * m.image_size, M = double(target_points);
  // Images and clouds of both sets (the evaluation's targets and clean clouds may differ) and the
  // evaluation's predictions, float32.
  const double data = 4 * (double(train_views) * (3 * S2 + 3 * M) +
                           double(eval_views) * (3 * S2 + 2 * 3 * M + 3 * double(m.num_points)));
  const double params = double(parameter_count(m));
  const double bytes = data + double(in_flight) * per_view + kParameterBytes * params;
  std::ostringstream detail;
  detail << common::format_count(in_flight) << " views in flight x " << common::format_bytes(per_view) << " per view for the "
         << to_string(m.decoder) << " decoder's forward and backward, " << common::format_count(std::int64_t(params))
         << " parameters, " << common::format_bytes(data) << " of data";
  return {common::saturate_bytes(bytes), "", detail.str()};
}

}  // namespace vc3d::learning
