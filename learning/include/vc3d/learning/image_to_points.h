#pragma once
// Single image to point cloud: a CNN image encoder and a point decoder (fully connected, or a
// folding decoder that deforms a sphere template, as in AtlasNet / FoldingNet), libtorch.

#include <string>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/types.h>

namespace vc3d::learning {

class ProcessGroup;  // vc3d/learning/data_parallel.h

/// The point decoder of ImageToPoints.
enum class PointDecoder {
  fc,       // an MLP from the feature to P x 3
  folding,  // an MLP on (feature, sphere point) per point, deforming a Fibonacci sphere
};
/// "fc" or "folding".
std::string to_string(PointDecoder decoder);
/// The decoder named `name`; throws std::invalid_argument listing the valid names.
PointDecoder parse_point_decoder(const std::string& name);

/// Architecture of ImageToPoints; validated by the constructor.
struct ImageToPointsOptions {
  int image_size = 64;                      // input side S (multiple of 16): 4 stride-2 conv blocks to S/16
  int channels = 32;                        // channels of the first conv block (doubling per block)
  int feature_dim = 256;                    // image feature (latent) size
  int num_points = 1024;                    // predicted points P
  PointDecoder decoder = PointDecoder::fc;  // the point decoder
};

/// Throws std::invalid_argument naming the first option out of range (what the constructor
/// checks first).
void validate(const ImageToPointsOptions& options);

/// images (B, 3, S, S) in [0, 1] -> points (B, P, 3) in camera coordinates (docs/conventions.md).
/// The output is offset by a `center` buffer (3,), set from the training data's mean centroid
/// with set_center(), so the network learns shapes around the typical object position.
class ImageToPointsImpl : public torch::nn::Module {
 public:
  /// Throws std::invalid_argument naming a bad option.
  explicit ImageToPointsImpl(const ImageToPointsOptions& options);
  /// images: (B, 3, S, S) float; returns (B, P, 3). TORCH_CHECK on the shape.
  torch::Tensor forward(const torch::Tensor& images);
  /// Sets the output offset (3,) (e.g. the mean centroid of the training clouds).
  void set_center(const torch::Tensor& center);
  const ImageToPointsOptions& options() const { return options_; }
  /// Data-parallel training: while `group` is set (and spans more than one rank) the encoder's
  /// batch norms use the statistics of the global batch (sync_batch_norm), so N ranks train as
  /// one process on the whole batch. nullptr (the default): per-process batch statistics. The
  /// group must outlive the forward calls; it is not saved with the weights.
  void set_process_group(ProcessGroup* group) { group_ = group; }

 private:
  ImageToPointsOptions options_;
  ProcessGroup* group_ = nullptr;
  torch::nn::Sequential encoder_{nullptr};
  torch::nn::Sequential fc_decoder_{nullptr};
  torch::nn::Sequential fold_decoder_{nullptr};
  torch::Tensor center_, sphere_;
};
TORCH_MODULE(ImageToPoints);

/// P points spread evenly on the unit sphere (Fibonacci lattice), (P, 3) float.
torch::Tensor fibonacci_sphere(int num_points);

}  // namespace vc3d::learning
