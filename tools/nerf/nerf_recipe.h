#pragma once
// A NeRF recipe read from a YAML config (configs/nerf_lego*.yaml): the course's keys (data,
// sampler, implicit_function, training, renderer) plus the fast field's. Shared by vc3d-nerf,
// its tests and bench/nerf.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "config.h"
#include "vc3d/rendering/nerf.h"

namespace vc3d::tools::nerf {

/// Everything a config says, as the library's option structs.
struct NerfRecipe {
  std::uint64_t seed = 1;
  rendering::nerf::FieldOptions field;
  rendering::nerf::NerfSamplerOptions sampler;
  std::optional<rendering::nerf::OccupancyGridOptions> occupancy;  // set for the occupancy sampler
  rendering::nerf::TrainOptions train;
  rendering::nerf::BlenderOptions data;
  rendering::nerf::TrainingLoopOptions loop;  // its render_chunk is renderer.chunk_size
  int n_val_views = 2;                    // test views rendered for validation PSNR
  // Rendering.
  std::string shipped_weights;            // path under data/ of the shipped weights
  int orbit_views = 20;
  double orbit_radius = 3.0;
  double orbit_height = 2.0;
  double orbit_focal = 2.0;
  int grid_views = 8;                     // views in evaluate's side-by-side grid
};

/// Reads every key (defaults recorded in the config). Throws ConfigError / std::invalid_argument.
NerfRecipe read_recipe(Config& config);

/// The background colour as a (3) tensor.
torch::Tensor background_tensor(const NerfRecipe& recipe);

}  // namespace vc3d::tools::nerf
