#pragma once
// The NeRF training loop around NerfTrainer::step(): to max_steps or a time budget, progress
// reports, validation PSNR, checkpoints every N steps and at given training minutes, resume from
// the trainer's step, a clean stop on SIGINT/SIGTERM. Other files (logs, weights) are the
// caller's. Data-parallel training runs one loop per process: TrainingHooks::synchronize aligns
// the start, StepHooks (trainer.h) each step, write_checkpoints is true on one process only.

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

/// What the loop reports every log_every steps and at the last one (means since the last report).
struct TrainingProgress {
  std::int64_t step = 0, max_steps = 0;   // steps done, TrainOptions::max_steps
  double elapsed_s = 0;                   // training wall time so far (seconds)
  double loss = 0, lr = 0;                // mean batch MSE, learning rate of the last step
  double samples_per_ray = 0;             // samples evaluated with gradient per ray
  double samples_beyond_per_ray = 0;      // of them, beyond the foreground (contracted scenes)
  double rays_per_step = 0;               // rays of this process's batches
  double density_samples_per_ray = 0;     // density-only samples per ray
  std::optional<double> occupancy;        // fraction of occupied cells (with a grid)
  std::optional<double> val_psnr;         // mean validation PSNR in dB (on validation steps)
};

/// How a run ended.
struct TrainingSummary {
  std::int64_t steps = 0;      // steps done (across resumes)
  double elapsed_s = 0;        // training wall time (seconds)
  double final_val_psnr = 0;   // after the last step (NaN: no validation views, or interrupted)
  bool interrupted = false;    // a signal stopped the loop; checkpoint.pt holds its state
  // The steps of this call alone (not those before a resume), from StepStats:
  std::int64_t steps_run = 0;  // steps taken
  double step_seconds = 0;     // their wall time (seconds)
  double grid_seconds = 0;     // of which occupancy-grid refreshes
  double sync_seconds = 0;     // of which StepHooks::after_backward (the gradient all-reduce)
};

/// Callbacks of run_training; each may be empty.
struct TrainingHooks {
  std::function<void(const TrainingProgress&)> on_progress;  // every log_every steps, at the end
  /// After each checkpoint is written (where write_checkpoints), e.g. to write a log beside it.
  std::function<void(const std::filesystem::path& checkpoint)> on_checkpoint;
  /// Called once before the first step with NerfTrainer::synchronize's tensors: overwrite them
  /// in place so that every process starts from the same state (a broadcast from rank 0).
  std::function<void(std::vector<torch::Tensor>& tensors)> synchronize;
  /// Data-parallel runs: returns true on every process when any passes true (an all-reduce of
  /// the flag), so that the time budget and a signal stop every process after the same step.
  std::function<bool(bool stop)> any;
};

/// Mean PSNR (dB) of the field's renders of `views` (render_rays_chunked with the trainer's
/// sampler, grid and background; with appearance maps, the mean map applied) against their
/// images. Leaves the field in training mode.
double validation_psnr(NerfTrainer& trainer, const BlenderSplit& views, std::int64_t chunk);

/// Trains from the trainer's current step (0, or where load_checkpoint left it) to max_steps or
/// the time budget, writing checkpoints under `checkpoint_dir`; validates on `validation` when
/// given (PSNR at validation steps and at the end). Returns how it ended; a signal ends it with
/// a checkpoint written and summary.interrupted set (the caller exits as it should).
/// Throws std::invalid_argument for bad options, std::runtime_error when a write fails,
/// vc3d::InputError (before the first step) when a validation render's estimated memory
/// (estimate_render_memory with render_chunk) exceeds the available memory.
TrainingSummary run_training(NerfTrainer& trainer, const std::filesystem::path& checkpoint_dir,
                             const TrainingLoopOptions& options,
                             const BlenderSplit* validation = nullptr,
                             const TrainingHooks& hooks = {});

}  // namespace vc3d::rendering::nerf
