#include "vc3d/rendering/nerf/trainer.h"

#include <cmath>
#include <functional>
#include <stdexcept>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/optim/adam.h>
#include <torch/serialize.h>
#include <torch/utils.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/check.h"
#include "vc3d/common/clock.h"
#include "vc3d/common/input_error.h"
#include "vc3d/detail/checkpoint_archive.h"

namespace vc3d::rendering::nerf {
namespace {

constexpr const char* kFormat = "vc3d-nerf-checkpoint-1";

at::Generator step_generator(std::uint64_t seed, std::int64_t step) {
  // SplitMix-style mixing so that neighbouring (seed, step) give unrelated streams.
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(step) + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return at::detail::createCPUGenerator(z ^ (z >> 31));
}

torch::serialize::InputArchive open_checkpoint(const std::filesystem::path& path) {
  return vc3d::detail::open_checkpoint_archive(path, "format", kFormat, "vc3d-nerf checkpoint");
}

// A weights file (format, field, grid, step, scene transform) plus what `extra` adds, written
// atomically.
void write_archive(const std::filesystem::path& path, RadianceField& field,
                   const OccupancyGrid* grid, std::int64_t steps, const SceneTransform& scene,
                   const std::function<void(torch::serialize::OutputArchive&)>& extra) {
  torch::serialize::OutputArchive ar, field_ar;
  ar.write("format", c10::IValue(std::string(kFormat)));
  ar.write("field_description", c10::IValue(field.describe()));
  ar.write("step", torch::tensor(steps, torch::kLong));
  ar.write("scene_centre", torch::tensor({scene.centre[0], scene.centre[1], scene.centre[2]}, torch::kDouble));
  ar.write("scene_scale", torch::tensor(scene.scale, torch::kDouble));
  if (extra) extra(ar);
  field.save(field_ar);
  ar.write("field", field_ar);
  if (grid) ar.write("occupancy", grid->estimates());
  write_atomically(path, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); });
}

// The scene transform of a checkpoint; files without one (written before transforms were
// saved) hold the identity.
SceneTransform read_scene(torch::serialize::InputArchive& ar, const std::filesystem::path& path) {
  SceneTransform t;
  torch::Tensor centre, scale;
  if (!ar.try_read("scene_centre", centre) || !ar.try_read("scene_scale", scale)) return t;
  if (centre.numel() != 3 || scale.numel() != 1)
    throw InputError(path.string() + ": corrupt checkpoint (scene transform of the wrong shape)");
  centre = centre.to(torch::kDouble).flatten();
  for (int k = 0; k < 3; ++k) t.centre[k] = centre[k].item<double>();
  t.scale = scale.to(torch::kDouble).item<double>();
  if (!(t.scale > 0) || !std::isfinite(t.scale) || !std::isfinite(t.centre[0]) ||
      !std::isfinite(t.centre[1]) || !std::isfinite(t.centre[2]))
    throw InputError(path.string() + ": corrupt checkpoint (scene scale " + std::to_string(t.scale) +
                     ", expected positive and a finite centre)");
  return t;
}

void read_field(torch::serialize::InputArchive& ar, const std::filesystem::path& path,
                RadianceField& field, OccupancyGrid* grid) {
  c10::IValue description;
  ar.read("field_description", description);
  if (!description.isString() || description.toStringRef() != field.describe())
    throw InputError(path.string() + ": checkpoint holds field '" +
                             (description.isString() ? description.toStringRef() : "?") +
                             "', the config asks for '" + field.describe() + "'");
  try {
    torch::serialize::InputArchive sub;
    ar.read("field", sub);
    field.load(sub);
    if (grid) {
      torch::Tensor estimates;
      ar.read("occupancy", estimates);
      grid->set_estimates(estimates);
    }
  } catch (const c10::Error& e) {
    throw InputError(path.string() + ": corrupt checkpoint (" +
                             std::string(e.what_without_backtrace()).substr(0, 160) + ")");
  }
}

}  // namespace

std::string to_string(LrSchedule schedule) {
  return schedule == LrSchedule::step ? "step" : "exponential";
}

LrSchedule parse_lr_schedule(const std::string& name) {
  if (name == "step") return LrSchedule::step;
  if (name == "exponential") return LrSchedule::exponential;
  throw std::invalid_argument("lr schedule '" + name + "' is unknown; expected step or exponential");
}

void validate(const TrainOptions& o) {
  common::require(o.batch_size >= 1, "TrainOptions.batch_size", o.batch_size, ">= 1");
  common::require(o.lr > 0, "TrainOptions.lr", o.lr, "> 0");
  common::require(o.lr_step_size >= 1, "TrainOptions.lr_step_size", double(o.lr_step_size), ">= 1");
  common::require(o.lr_gamma > 0 && o.lr_gamma <= 1, "TrainOptions.lr_gamma", o.lr_gamma, "in (0, 1]");
  common::require(o.lr_final_factor > 0 && o.lr_final_factor <= 1, "TrainOptions.lr_final_factor", o.lr_final_factor,
          "in (0, 1]");
  common::require(o.max_steps >= 1, "TrainOptions.max_steps", double(o.max_steps), ">= 1");
  common::require(o.adam_beta1 >= 0 && o.adam_beta1 < 1, "TrainOptions.adam_beta1", o.adam_beta1, "in [0, 1)");
  common::require(o.adam_beta2 >= 0 && o.adam_beta2 < 1, "TrainOptions.adam_beta2", o.adam_beta2, "in [0, 1)");
  common::require(o.adam_eps > 0, "TrainOptions.adam_eps", o.adam_eps, "> 0");
  common::require(o.occupancy_update_every >= 1, "TrainOptions.occupancy_update_every", o.occupancy_update_every, ">= 1");
  common::require(o.world_size >= 1, "TrainOptions.world_size", o.world_size, ">= 1");
  common::require(o.rank >= 0 && o.rank < o.world_size, "TrainOptions.rank", o.rank,
                  "in [0, world_size)");
  common::require(o.batch_size % o.world_size == 0, "TrainOptions.batch_size", o.batch_size,
                  "a multiple of world_size " + std::to_string(o.world_size));
  common::require(o.occupancy_warmup_steps >= 0, "TrainOptions.occupancy_warmup_steps", o.occupancy_warmup_steps, ">= 0");
}

NerfTrainer::NerfTrainer(std::shared_ptr<RadianceField> field, const NerfSamplerOptions& sampler,
                         const std::optional<OccupancyGridOptions>& grid,
                         const TrainOptions& options, torch::Tensor pixels, torch::Tensor origins,
                         torch::Tensor directions, torch::Tensor background)
    : field_(std::move(field)), sampler_(sampler), options_(options) {
  validate(options_);
  validate(sampler_);
  if (!field_) throw std::invalid_argument("NerfTrainer: field is null");
  // A batch that cannot fit is refused here, before the first step allocates it.
  if (const auto f = field_options(*field_)) {
    common::MemoryEstimate e =
        estimate_training_memory(*f, sampler_, grid, options_.batch_size / options_.world_size);
    e.what = "TrainOptions.batch_size = " + std::to_string(options_.batch_size);
    common::require_memory(e);
  }
  if (sampler_.type == SamplerType::occupancy && !grid)
    throw std::invalid_argument("NerfTrainer: the 'occupancy' sampler needs occupancy-grid options");
  if (grid) grid_.emplace(*grid);
  TORCH_CHECK(pixels.dim() == 2 && pixels.size(1) == 3, "NerfTrainer: pixels must be (N, 3)");
  TORCH_CHECK(origins.sizes() == pixels.sizes() && directions.sizes() == pixels.sizes(),
              "NerfTrainer: origins and directions must be (N, 3) like pixels");
  TORCH_CHECK(pixels.size(0) > 0, "NerfTrainer: no training pixels");
  pixels_ = pixels.to(torch::kFloat).contiguous();
  origins_ = origins.to(torch::kFloat).contiguous();
  directions_ = directions.to(torch::kFloat).contiguous();
  background_ = background.to(torch::kFloat).view({3});
  optimizer_ = std::make_unique<torch::optim::Adam>(
      field_->parameters(), torch::optim::AdamOptions(options_.lr)
                                .betas({options_.adam_beta1, options_.adam_beta2})
                                .eps(options_.adam_eps));
}

NerfTrainer::~NerfTrainer() = default;
NerfTrainer::NerfTrainer(NerfTrainer&&) noexcept = default;
NerfTrainer& NerfTrainer::operator=(NerfTrainer&&) noexcept = default;

double NerfTrainer::learning_rate(std::int64_t step) const {
  if (options_.lr_schedule == LrSchedule::step)
    return options_.lr * std::pow(options_.lr_gamma, double(step / options_.lr_step_size));
  const double progress = std::min(1.0, double(step) / double(options_.max_steps));
  return options_.lr * std::pow(options_.lr_final_factor, progress);
}

StepStats NerfTrainer::step() {
  const auto start = common::Clock::now();
  // The grid refresh draws from the step's stream on every process (the same cells everywhere),
  // then the rays, as one process does; each process evaluates its share of the cells.
  at::Generator gen = step_generator(options_.seed, step_);
  double grid_seconds = 0;
  if (grid_ && step_ % options_.occupancy_update_every == 0) {
    if (options_.world_size > 1 && !hooks_.sum_grid_density)
      throw std::logic_error("NerfTrainer: a run of " + std::to_string(options_.world_size) +
                             " processes needs StepHooks::sum_grid_density");
    const auto grid_start = common::Clock::now();
    GridUpdateShare share;
    share.part = options_.rank;
    share.parts = options_.world_size;
    share.sum = hooks_.sum_grid_density;
    field_->eval();
    grid_->update([&](const torch::Tensor& p) { return field_->density(p); }, gen,
                  step_ < options_.occupancy_warmup_steps, share);
    field_->train();
    grid_seconds = common::seconds_since(grid_start);
  }
  // Every process draws the step's whole batch, as one process does, and trains on its slice;
  // it then skips the renderer's per-ray draws of the rays before the slice (one per ray for
  // the occupancy sampler, one per sample for the stratified one), so N processes take the
  // steps one process takes. The hierarchical sampler's two rounds of draws cannot be aligned
  // that way: its processes > 0 draw other (equally distributed) values.
  const std::int64_t share = options_.batch_size / options_.world_size;
  const std::int64_t begin = share * options_.rank;
  const auto all = torch::randint(pixels_.size(0), {options_.batch_size}, gen, torch::kLong);
  const auto index = options_.world_size == 1 ? all : all.narrow(0, begin, share);
  if (begin > 0) {
    const std::int64_t per_ray = sampler_.type == SamplerType::occupancy ? 1 : sampler_.n_pts_per_ray;
    torch::rand({begin * per_ray}, gen);
  }
  const auto target = pixels_.index_select(0, index);
  const double lr = learning_rate(step_);
  for (auto& group : optimizer_->param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  optimizer_->zero_grad();
  NerfRenderResult r = render_rays(*field_, origins_.index_select(0, index),
                                   directions_.index_select(0, index), sampler_,
                                   grid_ ? &*grid_ : nullptr, background_, true, gen);
  const auto loss = torch::mse_loss(r.rgb, target);
  loss.backward();
  double sync_seconds = 0;
  if (hooks_.after_backward) {
    const auto sync_start = common::Clock::now();
    hooks_.after_backward(field_->parameters());
    sync_seconds = common::seconds_since(sync_start);
  }
  optimizer_->step();
  StepStats stats;
  stats.step = step_;
  stats.loss = loss.item<double>();
  stats.psnr = -10.0 * std::log10(std::max(stats.loss, 1e-12));
  stats.lr = lr;
  stats.n_rays = share;
  stats.n_samples = r.n_samples;
  stats.n_density_samples = r.n_density_samples;
  stats.grid_seconds = grid_seconds;
  stats.sync_seconds = sync_seconds;
  ++step_;
  stats.seconds = common::seconds_since(start);
  elapsed_ += stats.seconds;
  return stats;
}

void NerfTrainer::synchronize(
    const std::function<void(std::vector<torch::Tensor>& tensors)>& sync) {
  if (!sync) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> tensors = field_->parameters();
  for (const auto& b : field_->buffers()) tensors.push_back(b);
  if (grid_) tensors.push_back(grid_->estimates().clone());
  sync(tensors);
  if (grid_) grid_->set_estimates(tensors.back());
}

void NerfTrainer::save_checkpoint(const std::filesystem::path& path) const {
  write_archive(path, *field_, grid(), step_, scene_, [&](torch::serialize::OutputArchive& ar) {
    ar.write("elapsed_seconds", torch::tensor(elapsed_, torch::kDouble));
    torch::serialize::OutputArchive optim_ar;
    optimizer_->save(optim_ar);
    ar.write("optimizer", optim_ar);
  });
}

void NerfTrainer::save_weights(const std::filesystem::path& path) const {
  save_field_weights(path, *field_, grid_ ? &*grid_ : nullptr, step_, scene_);
}

void save_field_weights(const std::filesystem::path& path, RadianceField& field,
                        const OccupancyGrid* grid, std::int64_t steps,
                        const SceneTransform& transform) {
  write_archive(path, field, grid, steps, transform, nullptr);
}

void NerfTrainer::load_weights(const std::filesystem::path& path) {
  load_field_checkpoint(path, *field_, grid_ ? &*grid_ : nullptr);
}

void NerfTrainer::load_checkpoint(const std::filesystem::path& path) {
  auto ar = open_checkpoint(path);
  read_field(ar, path, *field_, grid_ ? &*grid_ : nullptr);
  scene_ = read_scene(ar, path);
  try {
    torch::Tensor step, elapsed;
    ar.read("step", step);
    ar.read("elapsed_seconds", elapsed);
    torch::serialize::InputArchive optim_ar;
    ar.read("optimizer", optim_ar);
    optimizer_->load(optim_ar);
    step_ = step.item<std::int64_t>();
    elapsed_ = elapsed.item<double>();
  } catch (const c10::Error& e) {
    throw InputError(path.string() + ": corrupt checkpoint (" +
                             std::string(e.what_without_backtrace()).substr(0, 160) + ")");
  }
}

SceneTransform checkpoint_scene_transform(const std::filesystem::path& path) {
  auto ar = open_checkpoint(path);
  return read_scene(ar, path);
}

std::int64_t load_field_checkpoint(const std::filesystem::path& path, RadianceField& field,
                                   OccupancyGrid* grid, SceneTransform* transform) {
  auto ar = open_checkpoint(path);
  read_field(ar, path, field, grid);
  if (transform) *transform = read_scene(ar, path);
  try {
    torch::Tensor step;
    ar.read("step", step);
    return step.item<std::int64_t>();
  } catch (const c10::Error&) {
    throw InputError(path.string() + ": corrupt checkpoint (no step)");
  }
}

}  // namespace vc3d::rendering::nerf
