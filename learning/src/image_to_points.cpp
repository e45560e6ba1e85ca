// The image encoder and the two point decoders.
#include "vc3d/learning/image_to_points.h"

#include "vc3d/learning/data_parallel.h"

#include <cmath>
#include <stdexcept>

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/utils.h>

#include "vc3d/common/check.h"

namespace vc3d::learning {

torch::Tensor fibonacci_sphere(int n) {
  if (n < 1) throw std::invalid_argument("num_points is " + std::to_string(n) + "; expected >= 1");
  torch::Tensor p = torch::empty({n, 3}, torch::kFloat);
  auto a = p.accessor<float, 2>();
  const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - y * y), t = golden * i;
    a[i][0] = static_cast<float>(r * std::cos(t));
    a[i][1] = static_cast<float>(y);
    a[i][2] = static_cast<float>(r * std::sin(t));
  }
  return p;
}

std::string to_string(PointDecoder decoder) { return decoder == PointDecoder::fc ? "fc" : "folding"; }

PointDecoder parse_point_decoder(const std::string& name) {
  if (name == "fc") return PointDecoder::fc;
  if (name == "folding") return PointDecoder::folding;
  throw std::invalid_argument("model.decoder is '" + name + "'; expected fc or folding");
}

void validate(const ImageToPointsOptions& o) {
  using vc3d::common::require;
  require(o.image_size >= 16 && o.image_size % 16 == 0 && o.image_size <= 1024, "model.image_size", o.image_size,
          "a multiple of 16 in 16..1024");
  require(o.channels >= 1 && o.channels <= 512, "model.channels", o.channels, "1..512");
  require(o.feature_dim >= 1 && o.feature_dim <= 8192, "model.feature_dim", o.feature_dim, "1..8192");
  require(o.num_points >= 1 && o.num_points <= 100000, "model.num_points", o.num_points, "1..100000");
  require(o.decoder == PointDecoder::fc || o.decoder == PointDecoder::folding, "model.decoder",
          static_cast<int>(o.decoder), "PointDecoder::fc or PointDecoder::folding");
}

ImageToPointsImpl::ImageToPointsImpl(const ImageToPointsOptions& o) : options_(o) {
  validate(o);
  namespace nn = torch::nn;
  encoder_ = nn::Sequential();
  int in = 3, out = o.channels;
  for (int level = 0; level < 4; ++level) {
    encoder_->push_back(nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(2).padding(1).bias(false)));
    encoder_->push_back(nn::BatchNorm2d(out));
    encoder_->push_back(nn::ReLU());
    encoder_->push_back(nn::Conv2d(nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
    encoder_->push_back(nn::BatchNorm2d(out));
    encoder_->push_back(nn::ReLU());
    in = out;
    out *= 2;
  }
  const int side = o.image_size / 16;
  // Flatten (not pool): the object's position and size in the image carry its depth and scale.
  encoder_->push_back(nn::Flatten());
  encoder_->push_back(nn::Linear(in * side * side, o.feature_dim));
  encoder_->push_back(nn::ReLU());
  register_module("encoder", encoder_);
  if (o.decoder == PointDecoder::fc) {
    fc_decoder_ = nn::Sequential(nn::Linear(o.feature_dim, 512), nn::ReLU(), nn::Linear(512, 512), nn::ReLU(),
                                 nn::Linear(512, 3 * o.num_points));
    register_module("fc_decoder", fc_decoder_);
  } else {
    fold_decoder_ = nn::Sequential(nn::Linear(o.feature_dim + 3, 256), nn::ReLU(), nn::Linear(256, 256),
                                   nn::ReLU(), nn::Linear(256, 3));
    register_module("fold_decoder", fold_decoder_);
  }
  center_ = register_buffer("center", torch::zeros({3}));
  sphere_ = register_buffer("sphere", fibonacci_sphere(o.num_points));
}

void ImageToPointsImpl::set_center(const torch::Tensor& center) {
  TORCH_CHECK(center.numel() == 3, "center has shape ", center.sizes(), "; expected (3,)");
  torch::NoGradGuard no_grad;
  center_.copy_(center.reshape({3}).to(torch::kFloat));
}

torch::Tensor ImageToPointsImpl::forward(const torch::Tensor& images) {
  const int S = options_.image_size, P = options_.num_points;
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3 && images.size(2) == S && images.size(3) == S,
              "images has shape ", images.sizes(), "; expected (B, 3, ", S, ", ", S, ")");
  torch::Tensor feature;
  if (group_ && group_->distributed() && is_training()) {
    feature = images;
    for (auto& layer : *encoder_) {
      auto* bn = layer.ptr()->as<torch::nn::BatchNorm2dImpl>();
      feature = bn ? sync_batch_norm(*group_, *bn, feature) : layer.forward(feature);
    }
  } else {
    feature = encoder_->forward(images);
  }
  const auto B = images.size(0);
  torch::Tensor points;
  if (fc_decoder_) {
    points = fc_decoder_->forward(feature).view({B, P, 3});
  } else {
    const torch::Tensor grid = sphere_.unsqueeze(0).expand({B, P, 3});
    const torch::Tensor f = feature.unsqueeze(1).expand({B, P, feature.size(1)});
    points = fold_decoder_->forward(torch::cat({f, grid}, 2));
  }
  return points + center_;
}

}  // namespace vc3d::learning
