#pragma once
// GridField's two tiny MLPs (fields.h) on the grid encoding of N samples, as one fused CPU
// kernel and as the libtorch op graph it replaces (the reference).
//
//   h   = W1 relu(W0 e + b0) + b1                       density MLP, e = encoding (E values)
//   sigma = exp(min(h_0, 15)) * inside
//   x   = [h_1 .. h_G, SH(d)]                           G geometry features, S = degree^2 SH values
//   c   = sigmoid(Wout relu(... relu(Wc_0 x + bc_0) ...) + bout)    colour MLP
//
// The fused kernel evaluates blocks of 64 samples with every activation of a block in the
// core's cache: forward, and backward by recomputing the block's forward (cheaper than storing
// about 650 bytes a sample between the passes), with per-thread weight gradients summed at the
// end. It is one torch::autograd::Function: differentiable in the encoding and every weight and
// bias, not in the directions or the mask (the renderer never asks for those). float32, CPU;
// the layers' widths are any (padded to 8 inside). The AVX2/FMA build is chosen at run time
// (the baseline x86-64 elsewhere).

#include <string>
#include <vector>

#include <torch/types.h>

#include "vc3d/rendering/field.h"

namespace vc3d::rendering::nerf {

/// The MLPs' parameters as torch::nn::Linear holds them: weight (out, in), bias (out).
struct GridMlpParameters {
  std::vector<torch::Tensor> density;  // {W0 (W, E), b0 (W), W1 (1 + G, W), b1 (1 + G)}
  std::vector<torch::Tensor> color;    // {Wc_0 (W, G + S), bc_0 (W), ..., Wout (3, W), bout (3)}
};

/// Which implementation GridField uses on the CPU: the fused kernel, or the op graph (the
/// reference; also what runs on other devices and dtypes, and wherever directions or points need
/// a gradient).
enum class FieldKernel { fused, ops };
/// "fused", "ops".
std::string to_string(FieldKernel kernel);
/// Throws std::invalid_argument listing the valid names.
FieldKernel parse_field_kernel(const std::string& name);

/// Density (N) and colour (N, 3) from `encoded` (N, E), unit `directions` (N, 3), `inside` (N)
/// (1 inside the field's box, 0 outside; any dtype), spherical harmonics of `sh_degree` (1..4).
/// Fused kernel; differentiable in `encoded` and the parameters.
/// Throws c10::Error on shapes, dtype (float32) or device (CPU) that do not fit.
FieldOutput grid_mlps_fused(const torch::Tensor& encoded, const torch::Tensor& directions,
                            const torch::Tensor& inside, const GridMlpParameters& parameters,
                            int sh_degree);

/// The density alone (N) (the first layer and one row of the second): for occupancy updates
/// and the early-stop pass. Not differentiable: throws c10::Error when grad mode is on and
/// `encoded` or a density parameter requires a gradient.
torch::Tensor grid_density_fused(const torch::Tensor& encoded, const torch::Tensor& inside,
                                 const GridMlpParameters& parameters);

/// The same maths with libtorch ops, differentiable in everything by autograd.
FieldOutput grid_mlps_ops(const torch::Tensor& encoded, const torch::Tensor& directions,
                          const torch::Tensor& inside, const GridMlpParameters& parameters,
                          int sh_degree);
torch::Tensor grid_density_ops(const torch::Tensor& encoded, const torch::Tensor& inside,
                               const GridMlpParameters& parameters);

}  // namespace vc3d::rendering::nerf
