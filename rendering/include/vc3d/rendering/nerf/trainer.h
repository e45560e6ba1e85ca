#pragma once
// NeRF training: random ray batches over all training pixels, MSE on colour, Adam, a learning
// rate schedule, occupancy-grid updates, and checkpoints that resume bit for bit (seeded: the
// randomness of step k comes from a generator seeded with (seed, k), so a resumed run draws what
// an uninterrupted one would); the loop is run_training (training_loop.h). Data parallel: one
// NerfTrainer per process, each drawing the step's whole batch and training on its slice
// (TrainOptions::rank / world_size), so a run does not depend on the number of processes;
// StepHooks average gradients and the occupancy grid.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <torch/types.h>

#include "vc3d/rendering/nerf/appearance.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/memory_estimate.h"
#include "vc3d/rendering/nerf/nerf_renderer.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"
#include "vc3d/rendering/nerf/scene_transform.h"

namespace torch::optim {
class Adam;  // <torch/optim/adam.h>, included by trainer.cpp only
}
namespace torch::serialize {
class InputArchive;  // <torch/serialize/input-archive.h>, included by trainer.cpp only
}

namespace vc3d::rendering::nerf {

/// Learning-rate schedules: step, lr gamma^floor(k / step_size); exponential,
/// lr final_factor^(k / max_steps).
enum class LrSchedule { step, exponential };
/// "step", "exponential".
std::string to_string(LrSchedule schedule);
/// Throws std::invalid_argument listing the valid names.
LrSchedule parse_lr_schedule(const std::string& name);

/// Options of NerfTrainer.
struct TrainOptions {
  int batch_size = 4096;                 // rays per step, >= 1
  double lr = 1e-2;                      // Adam learning rate at step 0, > 0
  LrSchedule lr_schedule = LrSchedule::exponential;  // see LrSchedule
  std::int64_t lr_step_size = 10000;     // "step" schedule period in steps, >= 1
  double lr_gamma = 0.8;                 // "step" schedule factor, in (0, 1]
  double lr_final_factor = 0.1;          // "exponential" schedule: lr at max_steps / lr, (0, 1]
  std::int64_t max_steps = 20000;        // schedule horizon (training may stop earlier), >= 1
  double adam_beta1 = 0.9;               // Adam first-moment decay
  double adam_beta2 = 0.99;              // Adam second-moment decay
  double adam_eps = 1e-15;               // Adam epsilon (Instant-NGP's; 1e-8 for the MLP field)
  int occupancy_update_every = 16;       // steps between occupancy-grid updates, >= 1
  int occupancy_warmup_steps = 256;      // before this step updates evaluate every cell
  std::uint64_t seed = 1;                // base seed of all randomness
  int rank = 0;                          // this process in a data-parallel run, in [0, world_size)
  int world_size = 1;                    // processes sharing a step; each trains on its slice
                                         // of batch_size / world_size rays (batch_size a
                                         // multiple of it) of the step's batch
  // A sample budget (instant-ngp's and nerfacc's): > 0, the rays of a step adapt so that it
  // evaluates about this many samples with gradient: batch_size rays at the first step, then
  // samples_per_step / (the last step's samples per ray), within [batch_size / 16,
  // 4 batch_size]. A fog of untrained density costs hundreds of samples a ray in an unbounded
  // scene and a few once the occupancy grid has learnt where space is empty; the budget keeps
  // every step's cost near the same. 0: batch_size rays every step. Needs world_size 1.
  std::int64_t samples_per_step = 0;     // >= 0
  AppearanceModel appearance = AppearanceModel::off;  // per-image colour maps (appearance.h)
  double appearance_regularization = 1.0;  // affine: weight of |mean_i M_i - [I | 0]|^2 in the
                                           // loss: holds the maps' mean at the identity (the
                                           // field keeps the photographs' average colour), >= 0
};

/// Per-step callbacks of NerfTrainer::step() for data-parallel training; each may be empty.
struct StepHooks {
  /// Called after loss.backward() and before the optimiser step with the field's parameters,
  /// whose grad() hold this process's gradients of its batch share: average them over the
  /// processes here (an all-reduce sum divided by world_size), in place.
  std::function<void(const std::vector<torch::Tensor>& parameters)> after_backward;
  /// Called in each occupancy-grid refresh of a run of world_size > 1 processes with the (K)
  /// float32 densities of the refreshed cells: this process evaluated its share of them
  /// (GridUpdateShare) and left zeros at the others; sum the vectors over the processes here,
  /// in place (an all-reduce sum). Every process then applies the same densities, so the grids
  /// agree without sending them. Needed when world_size > 1 and the trainer has a grid.
  std::function<void(torch::Tensor& density)> sum_grid_density;
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const TrainOptions& options);

/// What one step did.
struct StepStats {
  std::int64_t step = 0;         // index of the step just taken (0-based)
  double loss = 0;               // MSE on the batch
  double psnr = 0;               // -10 log10(loss)
  double lr = 0;                 // learning rate used
  std::int64_t n_rays = 0;             // rays of this process's batch
  std::int64_t n_samples = 0;          // samples evaluated with gradient
  std::int64_t n_samples_beyond = 0;   // of them, beyond the foreground (contracted scenes)
  std::int64_t n_density_samples = 0;  // density-only samples (early-stop pass, coarse pass)
  double seconds = 0;            // wall time of the step (grid update included)
  double grid_seconds = 0;       // of which the occupancy-grid refresh (0 on steps without one)
  double sync_seconds = 0;       // of which StepHooks::after_backward (the gradient all-reduce)
};

/// Training state (field, optimiser, occupancy grid, step), reused across steps: a class.
class NerfTrainer {
 public:
  /// pixels (N, 3) target colours, origins (N, 3) and unit directions (N, 3): all training rays,
  /// float32, world frame. `grid` set for the "occupancy" sampler. image_index (N) int64: the
  /// training image of each ray, in [0, V), needed for options.appearance = affine (V maps).
  /// Throws std::invalid_argument, and vc3d::InputError when a step's estimated memory
  /// (estimate_training_memory of this process's batch_size / world_size rays) exceeds the
  /// available memory.
  NerfTrainer(std::shared_ptr<RadianceField> field, const NerfSamplerOptions& sampler,
              const std::optional<OccupancyGridOptions>& grid, const TrainOptions& options,
              torch::Tensor pixels, torch::Tensor origins, torch::Tensor directions,
              torch::Tensor background, torch::Tensor image_index = {});
  ~NerfTrainer();
  NerfTrainer(NerfTrainer&&) noexcept;
  NerfTrainer& operator=(NerfTrainer&&) noexcept;

  /// One optimisation step (occupancy update first when due), calling the StepHooks.
  StepStats step();
  /// Installs the per-step callbacks (replacing earlier ones).
  void set_step_hooks(StepHooks hooks) { hooks_ = std::move(hooks); }

  /// Passes every tensor that must agree between processes (the field's parameters and buffers,
  /// then the occupancy estimates when there is a grid) to `sync`, which overwrites them in place
  /// (e.g. a broadcast from rank 0); the grid's bitfield is then rebuilt. run_training calls it
  /// at the start of a run and after a resume.
  void synchronize(const std::function<void(std::vector<torch::Tensor>& tensors)>& sync);

  std::int64_t steps_done() const { return step_; }
  /// Training wall time accumulated over step() calls, checkpoints included (seconds).
  double elapsed_seconds() const { return elapsed_; }
  RadianceField& field() { return *field_; }
  /// The per-image colour maps (V, 3, 4) of options.appearance = affine, undefined when off.
  const torch::Tensor& appearance() const { return appearance_; }
  /// Everything the optimiser updates: the field's parameters, then the appearance maps.
  std::vector<torch::Tensor> parameters() const;
  /// Rays of the next step's batch (all processes together): batch_size, or what the sample
  /// budget chose.
  std::int64_t batch_rays() const { return batch_rays_; }
  std::shared_ptr<RadianceField> field_ptr() const { return field_; }
  const OccupancyGrid* grid() const { return grid_ ? &*grid_ : nullptr; }
  const NerfSamplerOptions& sampler() const { return sampler_; }
  const TrainOptions& options() const { return options_; }
  /// (3) float32 background colour.
  const torch::Tensor& background() const { return background_; }
  double learning_rate(std::int64_t step) const;

  /// The capture-to-field transform the training rays were moved by (capture_dataset.h); saved
  /// with every checkpoint and weights file so that evaluation, rendering and meshing use the
  /// same frame. The identity unless set.
  void set_scene_transform(const SceneTransform& transform) { scene_ = transform; }
  const SceneTransform& scene_transform() const { return scene_; }

  /// Writes the whole state to `path` atomically (field, optimiser, grid, step, elapsed time,
  /// scene transform).
  void save_checkpoint(const std::filesystem::path& path) const;
  /// Writes only what rendering needs (field, grid, step, appearance maps) to `path` atomically: the shipped
  /// weights. load_field_checkpoint() reads it; load_checkpoint() does not (no optimiser).
  void save_weights(const std::filesystem::path& path) const;
  /// Loads field and occupancy grid from a weights file or checkpoint; the optimiser and step
  /// count stay as they are (e.g. to measure speed on a trained scene). Throws like
  /// load_field_checkpoint().
  void load_weights(const std::filesystem::path& path);
  /// Restores a state written by save_checkpoint() with the same field architecture (the scene
  /// transform included).
  /// Throws std::runtime_error naming the path when it is missing, corrupt or does not match.
  void load_checkpoint(const std::filesystem::path& path);

 private:
  std::shared_ptr<RadianceField> field_;
  NerfSamplerOptions sampler_;
  std::optional<OccupancyGrid> grid_;
  TrainOptions options_;
  torch::Tensor pixels_, origins_, directions_, background_, image_index_, appearance_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::int64_t batch_rays_ = 0;
  // Reads the maps of a checkpoint into appearance_; throws when off/affine do not match.
  void load_appearance(torch::serialize::InputArchive& ar, const std::filesystem::path& path);
  StepHooks hooks_;
  SceneTransform scene_;
  std::int64_t step_ = 0;
  double elapsed_ = 0;
};

/// Writes the field, the occupancy grid (when given), `steps` and the appearance maps (when
/// defined) as a weights file readable by load_field_checkpoint() (what NerfTrainer::save_weights
/// writes), atomically.
void save_field_weights(const std::filesystem::path& path, RadianceField& field,
                        const OccupancyGrid* grid, std::int64_t steps,
                        const SceneTransform& transform = {},
                        const torch::Tensor& appearance = {});

/// Loads the field (and, when `grid` is given, the occupancy grid) of a checkpoint written by
/// NerfTrainer::save_checkpoint: for rendering and evaluation. Throws std::runtime_error naming
/// the path when it is missing, not a vc3d-nerf checkpoint, or holds another architecture.
/// Returns the checkpoint's step count.
/// When `transform` is given it receives the checkpoint's scene transform: the identity for
/// files written before transforms were saved (the shipped lego weights).
std::int64_t load_field_checkpoint(const std::filesystem::path& path, RadianceField& field,
                                   OccupancyGrid* grid, SceneTransform* transform = nullptr);

/// The appearance maps (V, 3, 4) saved in a checkpoint or weights file, undefined when it has
/// none (trained with appearance off). Throws vc3d::InputError like checkpoint_scene_transform.
torch::Tensor checkpoint_appearance(const std::filesystem::path& path);

/// The scene transform saved in a checkpoint or weights file (the identity when it has none).
/// Throws vc3d::InputError naming the path when the file is not a vc3d-nerf checkpoint or its
/// transform is malformed.
SceneTransform checkpoint_scene_transform(const std::filesystem::path& path);

}  // namespace vc3d::rendering::nerf
