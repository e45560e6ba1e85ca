#pragma once
// The NeRF training loop around NerfTrainer::step(): runs to TrainOptions::max_steps or a time
// budget, reports progress every few steps (loss, PSNR, samples per ray, occupancy, validation
// PSNR), writes checkpoint.pt every few steps and checkpoint_<M>min.pt at given training
// minutes, continues a resumed trainer where it stopped, and stops cleanly on SIGINT/SIGTERM
// (checkpoint written, summary.interrupted set). Files other than checkpoints (logs, weights)
// are the caller's: the hooks say when.
//
// Data-parallel training runs one loop per process: TrainingHooks::synchronize makes the
// processes' states agree at the start (fresh or resumed), StepHooks (trainer.h) average the
// gradients and the occupancy grid inside each step, and TrainingLoopOptions::write_checkpoints
// is true on one process only. One process (rank 0 of 1, no hooks) trains as it always did.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

#include <torch/types.h>

#include "vc3d/rendering/nerf/blender_dataset.h"
#include "vc3d/rendering/nerf/trainer.h"

namespace vc3d::rendering::nerf {

/// Options of run_training.
struct TrainingLoopOptions {
  double max_minutes = 0;                  // training time budget (0: none), >= 0
  std::int64_t checkpoint_every = 1000;    // steps between writes of checkpoint.pt, >= 1
  std::int64_t validate_every = 1000;      // steps between validation PSNRs (at report steps), >= 1
  int log_every = 50;                      // steps between progress reports, >= 1
  std::vector<double> checkpoint_minutes;  // extra checkpoint_<M>min.pt at these training minutes
  std::int64_t render_chunk = 16384;       // rays per chunk of the validation renders, >= 1
  bool write_checkpoints = true;           // false on all processes but one of a parallel run
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const TrainingLoopOptions& options);

/// What the loop reports every log_every steps (and at the last step).
struct TrainingProgress {
  std::int64_t step = 0;                  // steps done
  std::int64_t max_steps = 0;             // TrainOptions::max_steps
  double elapsed_s = 0;                   // training wall time so far (seconds)
  double loss = 0;                        // mean batch MSE since the previous report
  double lr = 0;                          // learning rate of the last step
  double samples_per_ray = 0;             // mean samples evaluated with gradient per ray
  double density_samples_per_ray = 0;     // mean density-only samples per ray
  std::optional<double> occupancy;        // fraction of occupied cells (with a grid)
  std::optional<double> val_psnr;         // mean validation PSNR in dB (on validation steps)
};

/// How a run ended.
struct TrainingSummary {
  std::int64_t steps = 0;       // steps done (all of them, across resumes)
  double elapsed_s = 0;         // training wall time (seconds)
  double final_val_psnr = 0;    // validation PSNR after the last step (NaN: no validation views,
                                // or interrupted)
  bool interrupted = false;     // a signal stopped the loop; checkpoint.pt holds its state
};

/// Callbacks of run_training; each may be empty.
struct TrainingHooks {
  /// Every log_every steps and after the last one.
  std::function<void(const TrainingProgress&)> on_progress;
  /// After each checkpoint file is written (only where write_checkpoints), e.g. to write a log
  /// next to it.
  std::function<void(const std::filesystem::path& checkpoint)> on_checkpoint;
  /// Called once before the first step with NerfTrainer::synchronize's tensors: overwrite them
  /// in place so that every process starts from the same state (a broadcast from rank 0).
  std::function<void(std::vector<torch::Tensor>& tensors)> synchronize;
};

/// Mean PSNR (dB) of the field's renders of `views` (render_rays_chunked with the trainer's
/// sampler, grid and background) against their images. Leaves the field in training mode.
double validation_psnr(NerfTrainer& trainer, const BlenderSplit& views, std::int64_t chunk);

/// Trains from the trainer's current step (0, or where load_checkpoint left it) to max_steps or
/// the time budget, writing checkpoints under `checkpoint_dir`; validates on `validation` when
/// given (PSNR at validation steps and at the end). Returns how it ended; a signal ends it with
/// a checkpoint written and summary.interrupted set (the caller exits as it should).
/// Throws std::invalid_argument for bad options, std::runtime_error when a write fails.
TrainingSummary run_training(NerfTrainer& trainer, const std::filesystem::path& checkpoint_dir,
                             const TrainingLoopOptions& options,
                             const BlenderSplit* validation = nullptr,
                             const TrainingHooks& hooks = {});

}  // namespace vc3d::rendering::nerf
