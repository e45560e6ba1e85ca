#include "vc3d/rendering/nerf/training_loop.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "vc3d/common/check.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/rendering/image_metrics.h"

namespace vc3d::rendering::nerf {

void validate(const TrainingLoopOptions& o) {
  common::require(o.max_minutes >= 0, "TrainingLoopOptions.max_minutes", o.max_minutes, ">= 0");
  common::require(o.checkpoint_every >= 1, "TrainingLoopOptions.checkpoint_every",
                  o.checkpoint_every, ">= 1");
  common::require(o.validate_every >= 1, "TrainingLoopOptions.validate_every", o.validate_every,
                  ">= 1");
  common::require(o.log_every >= 1, "TrainingLoopOptions.log_every", o.log_every, ">= 1");
  common::require(o.render_chunk >= 1, "TrainingLoopOptions.render_chunk", o.render_chunk, ">= 1");
}

double validation_psnr(NerfTrainer& trainer, const BlenderSplit& views, std::int64_t chunk) {
  double sum = 0;
  // Views without maps of their own are rendered with the mean of the training images' maps.
  const torch::Tensor map =
      trainer.appearance().defined() ? mean_appearance(trainer.appearance().detach()) : torch::Tensor();
  for (std::size_t v = 0; v < views.cameras.size(); ++v) {
    torch::Tensor rgb = render_image(trainer.field(), views.cameras[v], trainer.sampler(),
                                     trainer.grid(), trainer.background(), chunk).rgb;
    if (map.defined()) rgb = apply_appearance(rgb, map);
    sum += psnr(rgb, views.images[v]);
  }
  trainer.field().train();
  return sum / double(views.cameras.size());
}

TrainingSummary run_training(NerfTrainer& trainer, const std::filesystem::path& checkpoint_dir,
                             const TrainingLoopOptions& options, const BlenderSplit* validation,
                             const TrainingHooks& hooks) {
  validate(options);
  if (validation && validation->cameras.empty()) validation = nullptr;
  // The validation renders' memory, checked before the first step rather than at the first
  // validation.
  if (const auto f = field_options(trainer.field()); f && validation) {
    common::MemoryEstimate e = estimate_render_memory(*f, trainer.sampler(), options.render_chunk,
                                                      std::int64_t(validation->width) * validation->height);
    e.what = "TrainingLoopOptions.render_chunk = " + std::to_string(options.render_chunk);
    common::require_memory(e);
  }
  trainer.synchronize(hooks.synchronize);
  const std::filesystem::path last = checkpoint_dir / "checkpoint.pt";
  auto save = [&](const std::filesystem::path& path) {
    if (!options.write_checkpoints) return;
    trainer.save_checkpoint(path);
    if (hooks.on_checkpoint) hooks.on_checkpoint(path);
  };
  // Timed checkpoints still ahead of the (possibly resumed) trainer, earliest first.
  std::vector<double> pending = options.checkpoint_minutes;
  std::sort(pending.begin(), pending.end());
  pending.erase(std::remove_if(pending.begin(), pending.end(),
                               [&](double m) { return m * 60 <= trainer.elapsed_seconds(); }),
                pending.end());
  const std::int64_t total = trainer.options().max_steps;
  const double budget_s = options.max_minutes * 60;
  TrainingProgress acc;
  int acc_n = 0;
  TrainingSummary summary;
  InterruptibleScope interruptible;  // a signal stops the loop after its step
  // Stop decisions taken by every process alike (TrainingHooks::any): one exchange after each
  // step (a signal or the time budget), a second only when it says stop, to agree on which.
  auto agreed = [&](bool stop) { return hooks.any ? hooks.any(stop) : stop; };
  auto over_budget = [&] { return budget_s > 0 && trainer.elapsed_seconds() >= budget_s; };
  bool stop = agreed(over_budget());
  while (trainer.steps_done() < total && !stop) {
    const StepStats st = trainer.step();
    ++summary.steps_run;
    summary.step_seconds += st.seconds;
    summary.grid_seconds += st.grid_seconds;
    summary.sync_seconds += st.sync_seconds;
    acc.loss += st.loss;
    acc.samples_per_ray += double(st.n_samples) / st.n_rays;
    acc.samples_beyond_per_ray += double(st.n_samples_beyond) / st.n_rays;
    acc.rays_per_step += double(st.n_rays);
    acc.density_samples_per_ray += double(st.n_density_samples) / st.n_rays;
    ++acc_n;
    const std::int64_t k = trainer.steps_done();
    if (k % options.log_every == 0 || k == total) {
      TrainingProgress report;
      report.step = k;
      report.max_steps = total;
      report.elapsed_s = trainer.elapsed_seconds();
      report.loss = acc.loss / acc_n;
      report.lr = st.lr;
      report.samples_per_ray = acc.samples_per_ray / acc_n;
      report.samples_beyond_per_ray = acc.samples_beyond_per_ray / acc_n;
      report.rays_per_step = acc.rays_per_step / acc_n;
      report.density_samples_per_ray = acc.density_samples_per_ray / acc_n;
      if (trainer.grid()) report.occupancy = trainer.grid()->occupancy();
      if (k % options.validate_every == 0 && validation)
        report.val_psnr = validation_psnr(trainer, *validation, options.render_chunk);
      if (hooks.on_progress) hooks.on_progress(report);
      acc = TrainingProgress();
      acc_n = 0;
    }
    if (agreed(interrupt_requested() || over_budget())) {
      if (agreed(interrupt_requested())) {
        save(last);
        summary.interrupted = true;
        break;
      }
      stop = true;  // out of time: the checkpoints below, then the end of the run
    }
    if (k % options.checkpoint_every == 0) save(last);
    while (!pending.empty() && trainer.elapsed_seconds() >= pending.front() * 60) {
      std::ostringstream name;
      name << "checkpoint_" << std::fixed << std::setprecision(0) << pending.front() << "min.pt";
      save(checkpoint_dir / name.str());
      pending.erase(pending.begin());
    }
  }
  summary.steps = trainer.steps_done();
  summary.elapsed_s = trainer.elapsed_seconds();
  summary.final_val_psnr = std::numeric_limits<double>::quiet_NaN();
  if (summary.interrupted) return summary;
  if (validation) summary.final_val_psnr = validation_psnr(trainer, *validation, options.render_chunk);
  save(last);
  return summary;
}

}  // namespace vc3d::rendering::nerf
