#pragma once
// An occupancy grid over the scene box, updated during training to skip empty space
// (Mueller et al. 2022, appendix E.2; nerfacc's OccGridEstimator): a G^3 grid of density
// estimates, decayed by `decay` and refreshed with the field's density at a random point of
// (a subset of) the cells every few steps; a cell is occupied when its estimate times the march
// step (an opacity) exceeds `threshold`, or the mean estimate, whichever is smaller.

#include <array>
#include <cstdint>
#include <functional>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// Options of OccupancyGrid.
struct OccupancyGridOptions {
  std::array<double, 6> aabb = {-1.5, -1.5, -1.5, 1.5, 1.5, 1.5};  // box, min xyz, max xyz
  int resolution = 64;        // G, cells per axis, >= 1
  double decay = 0.95;        // EMA factor applied to old estimates at each update, in [0, 1]
  double threshold = 0.01;    // opacity sigma * step_size above which a cell is occupied, >= 0
  double step_size = 0.01;    // march step used to turn density into opacity, > 0
  double cell_fraction = 0.25;  // fraction of the cells re-evaluated per update, in (0, 1]
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const OccupancyGridOptions& options);

/// How processes that keep one grid between them (data-parallel training) share an update's
/// density evaluations: every process draws the same K cells and points, evaluates those of its
/// part, [K * part / parts, K * (part + 1) / parts), leaves zeros at the others and passes the
/// (K) vector to `sum`, which must add the processes' vectors in place (an all-reduce sum).
/// Every process then applies the densities one process would have computed (each entry is one
/// process's value plus zeros, so exactly), and the grids stay identical.
struct GridUpdateShare {
  int part = 0;   // this process, in [0, parts)
  int parts = 1;  // processes sharing the update, >= 1 (1: no sharing, `sum` unused)
  std::function<void(torch::Tensor& density)> sum;  // needed when parts > 1
};

/// State reused across training steps, hence a class.
class OccupancyGrid {
 public:
  explicit OccupancyGrid(const OccupancyGridOptions& options = {});

  /// One update: decays every estimate, evaluates `density` (points (K, 3) world -> (K) density)
  /// at a uniformly random point in K = cell_fraction * G^3 random cells (all cells when
  /// `all_cells`), takes the maximum of decayed and new values, and rebuilds the bitfield.
  /// Randomness from `generator`. The density callback runs without autograd, on chunks of at
  /// most 2^16 points. With `share.parts` > 1 this process evaluates only its part of the K
  /// points (GridUpdateShare); throws std::invalid_argument for a part outside [0, parts) or a
  /// missing `sum`.
  void update(const std::function<torch::Tensor(const torch::Tensor&)>& density,
              at::Generator generator, bool all_cells = false, const GridUpdateShare& share = {});

  /// (G, G, G) bool, indexed [x][y][z] over the box.
  const torch::Tensor& occupied() const { return occupied_; }
  /// (G, G, G) float32 density estimates.
  const torch::Tensor& estimates() const { return estimates_; }
  /// Fraction of occupied cells in [0, 1].
  double occupancy() const;
  const OccupancyGridOptions& options() const { return options_; }

  /// Replaces the state (checkpoint resume). TORCH_CHECKs the shape (G, G, G).
  void set_estimates(const torch::Tensor& estimates);

  /// World coordinates of the centres of all cells, (G^3, 3), in bitfield order.
  torch::Tensor cell_centers() const;

 private:
  void rebuild();
  OccupancyGridOptions options_;
  torch::Tensor estimates_, occupied_;
};

}  // namespace vc3d::rendering::nerf
