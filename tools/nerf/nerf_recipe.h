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
  bool appearance_auto = false;           // training.appearance "auto": affine for photographs,
                                          // off for Blender renders (apply_scene_model decides)
  rendering::nerf::BlenderOptions data;
  rendering::nerf::NormalizationOptions normalization;  // data.normalization, camera_radius, ...
  int holdout_every = 8;                  // data.holdout_every: test frame every n-th (no lists)
  int longest_side = 0;                   // data.longest_side: > 0, the output size from the
                                          // photographs' aspect ratio (data.image_size ignored)
  rendering::nerf::SceneModel scene_model = rendering::nerf::SceneModel::box;  // scene.model
  rendering::nerf::TrainingLoopOptions loop;  // its render_chunk is renderer.chunk_size
  int n_val_views = 2;                    // test views rendered for validation PSNR
  // Rendering.
  std::string shipped_weights;            // path under data/ of the shipped weights
  int orbit_views = 20;
  double orbit_radius = 4.0;              // the course's create_surround_cameras(4.0, ...)
  double orbit_height = 2.0;
  double orbit_focal = 2.0;
  int grid_views = 8;                     // views in evaluate's side-by-side grid
};

/// Reads every key (defaults recorded in the config). Throws ConfigError / std::invalid_argument.
NerfRecipe read_recipe(Config& config);

/// The capture loader's options of the recipe's data section (capture_dataset.h): the image
/// options, normalisation and hold-out rule, and `transform` when a checkpoint fixes the frame.
rendering::nerf::CaptureOptions capture_options(
    const NerfRecipe& recipe, int max_views,
    const std::optional<rendering::nerf::SceneTransform>& transform = std::nullopt);

/// The background colour as a (3) tensor.
torch::Tensor background_tensor(const NerfRecipe& recipe);

/// Refuses a recipe whose training step (training.batch_size rays, all ranks together) or
/// validation render (renderer.chunk_size, when training.n_val_views > 0) would need more memory
/// than is available: throws vc3d::InputError naming the key, its value and the estimate
/// (rendering/nerf/memory_estimate.h). Tools call it before reading any data.
void require_training_memory(const NerfRecipe& recipe);

/// The same for rendering images of `rays` rays in chunks of renderer.chunk_size.
void require_render_memory(const NerfRecipe& recipe, std::int64_t rays);

/// Resolves the recipe's scene model for the capture whose training split is `train`
/// (scene_model.h) and sets up the sampler, field and occupancy grid for it, and resolves
/// training.appearance "auto"; the image size becomes the split's. Returns the model used.
rendering::nerf::SceneModel apply_scene_model(NerfRecipe& recipe, const rendering::nerf::CaptureSplit& train);

}  // namespace vc3d::tools::nerf
