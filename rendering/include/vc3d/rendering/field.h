#pragma once
// The one field interface of every renderer: density and colour at N samples along rays.
//
// The course's SDF volumes (sdf_scene.h), the course's NeRF MLP and the grid field
// (nerf/fields.h) all implement Field; render() (volume_renderer.h) and the NeRF renderer
// (nerf/nerf_renderer.h) call it with the samples of all rays flattened to N = sum of samples.

#include <torch/nn/module.h>
#include <torch/types.h>

namespace vc3d::rendering {

/// Where a field is evaluated: N samples, each a point on a ray, that ray's direction and the
/// length of the ray segment the sample stands for (the compositing's delta_i). World frame,
/// scene units, one dtype for all three.
struct FieldSamples {
  torch::Tensor points;      // (N, 3)
  torch::Tensor directions;  // (N, 3) unit
  torch::Tensor deltas;      // (N) >= 0; a field whose density does not depend on the sampling
                             // ignores it (the course's SDF volume does not)
};

/// What a field returns at N samples.
struct FieldOutput {
  torch::Tensor density;  // (N) sigma >= 0, 1 / scene units
  torch::Tensor color;    // (N, C) emitted colour, C = 3 for RGB, usually in [0, 1]
};

/// A radiance field. Derive from it (it is a torch::nn::Module, so parameters register, train
/// and serialise as usual) and implement forward(). Renderers check the returned shapes.
class Field : public torch::nn::Module {
 public:
  ~Field() override = default;
  virtual FieldOutput forward(const FieldSamples& samples) = 0;
};

}  // namespace vc3d::rendering
