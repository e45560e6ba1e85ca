#pragma once
// Radiance fields: a density sigma(x) >= 0 and a view-dependent colour c(x, d) in [0, 1]^3.
//
// - HarmonicMlpField: the course's NeRF (Mildenhall et al. 2020): harmonic embedding of points and
//   directions, an MLP with an input skip connection, density and view-dependent colour heads.
// - GridField: the fast CPU field, a multi-resolution grid encoding (grid_encoding.h) followed by
//   a tiny density MLP and a tiny colour MLP on spherical harmonics of the direction
//   (Mueller et al. 2022, section 5.4).
//
// Both are rendering::Field (field.h): points and directions in the world frame (scene units),
// directions unit length; (N, 3) each -> density (N), colour (N, 3); float32. Their density does
// not depend on the sampling: FieldSamples::deltas is not read.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/types.h>

#include "vc3d/rendering/field.h"
#include "vc3d/rendering/nerf/grid_encoding.h"
#include "vc3d/rendering/nerf/grid_mlp.h"

namespace vc3d::rendering::nerf {

/// A Field whose density is a function of position alone, so that it can be queried without
/// rays (occupancy grids, meshing), and that can describe itself.
class RadianceField : public Field {
 public:
  /// Density only (N) at points (N, 3); cheaper than forward() where colour is not needed.
  virtual torch::Tensor density(const torch::Tensor& points) = 0;
  /// A one-line description of the architecture (for logs and checkpoint checks).
  virtual std::string describe() const = 0;
};

/// The course's NeRF MLP (config keys of implicit_function in the course's nerf_lego.yaml).
struct HarmonicMlpOptions {
  int n_harmonic_functions_xyz = 6;  // K for points: embedding width 3 (2K + 1)
  int n_harmonic_functions_dir = 2;  // K for directions
  int n_hidden_neurons_xyz = 128;    // width of the trunk MLP
  int n_hidden_neurons_dir = 64;     // width of the colour head's hidden layer
  int n_layers_xyz = 6;              // trunk layers (Linear + ReLU each)
  std::vector<int> append_xyz = {3};  // trunk layers whose input is [h, embedding(x)]
};

/// The fast field: grid encoding + tiny MLPs.
struct GridFieldOptions {
  GridEncodingOptions grid;          // the encoding's layout
  std::array<double, 6> aabb = {-1.5, -1.5, -1.5, 1.5, 1.5, 1.5};  // min xyz, max xyz (scene units)
  int hidden_width = 64;             // width of both tiny MLPs' hidden layers
  int geo_features = 15;             // features passed from the density MLP to the colour MLP
  int sh_degree = 4;                 // spherical-harmonics bands of the direction (degree^2 values)
  int color_layers = 2;              // hidden layers of the colour MLP
  double init_scale = 1e-4;          // table initialised uniform in [-init_scale, init_scale]
  FieldKernel kernel = FieldKernel::fused;  // the MLPs on the CPU (grid_mlp.h); not part of the
                                            // architecture (describe() and checkpoints ignore it)
};

/// The two fields: GridField and HarmonicMlpField.
enum class FieldType { grid, harmonic };
/// "grid", "harmonic".
std::string to_string(FieldType type);
/// Throws std::invalid_argument listing the valid names.
FieldType parse_field_type(const std::string& name);

/// Which field a config asks for.
struct FieldOptions {
  FieldType type = FieldType::grid;
  HarmonicMlpOptions harmonic;
  GridFieldOptions grid;
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const HarmonicMlpOptions& options);
void validate(const GridFieldOptions& options);
void validate(const FieldOptions& options);

/// The course's NeRF. Density uses softplus (a ReLU head can die at initialisation on a black
/// background); colour uses a sigmoid.
class HarmonicMlpField : public RadianceField {
 public:
  explicit HarmonicMlpField(const HarmonicMlpOptions& options = {});
  torch::Tensor density(const torch::Tensor& points) override;
  FieldOutput forward(const FieldSamples& samples) override;
  std::string describe() const override;
  const HarmonicMlpOptions& options() const { return options_; }

 private:
  torch::Tensor trunk(const torch::Tensor& points);
  HarmonicMlpOptions options_;
  std::vector<torch::nn::Linear> layers_;
  torch::nn::Linear density_head_{nullptr}, feature_{nullptr}, color_hidden_{nullptr},
      color_out_{nullptr};
};

/// The fast field. Points outside the aabb have zero density.
/// Density is exp(h) (h clamped to <= 15), as in Instant-NGP. On the CPU in float32 the MLPs run
/// as one fused kernel (grid_mlp.h; GridFieldOptions::kernel), except where a gradient to the
/// directions, or with the density alone any gradient, is wanted: there the op graph runs.
class GridField : public RadianceField {
 public:
  explicit GridField(const GridFieldOptions& options = {});
  torch::Tensor density(const torch::Tensor& points) override;
  FieldOutput forward(const FieldSamples& samples) override;
  std::string describe() const override;
  const GridFieldOptions& options() const { return options_; }
  /// The MLPs' parameters (the tensors themselves, not copies), for grid_mlp.h's functions.
  GridMlpParameters mlp_parameters() const;
  /// Chooses the MLPs' implementation from now on (the parameters are unchanged).
  void set_kernel(FieldKernel kernel) { options_.kernel = kernel; }

 private:
  // (N, L F) grid encoding and the inside-aabb mask (N, float 0/1).
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& points);
  // Whether the fused kernel can take tensors like `encoded` (float32, CPU, option on).
  bool fused(const torch::Tensor& encoded) const;
  GridFieldOptions options_;
  torch::Tensor table_, aabb_min_, aabb_size_;
  torch::nn::Sequential density_mlp_{nullptr}, color_mlp_{nullptr};
};

/// Builds the field `options` describe (validated first).
std::shared_ptr<RadianceField> make_field(const FieldOptions& options);

}  // namespace vc3d::rendering::nerf
