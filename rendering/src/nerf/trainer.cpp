#include "vc3d/rendering/nerf/trainer.h"

#include <algorithm>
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
                   const torch::Tensor& appearance,
                   const std::function<void(torch::serialize::OutputArchive&)>& extra) {
  torch::serialize::OutputArchive ar, field_ar;
  ar.write("format", c10::IValue(std::string(kFormat)));
  ar.write("field_description", c10::IValue(field.describe()));
  ar.write("step", torch::tensor(steps, torch::kLong));
  ar.write("scene_centre", torch::tensor({scene.centre[0], scene.centre[1], scene.centre[2]}, torch::kDouble));
  ar.write("scene_scale", torch::tensor(scene.scale, torch::kDouble));
  if (appearance.defined()) ar.write("appearance", appearance.detach().clone());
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
  common::require(o.samples_per_step >= 0, "TrainOptions.samples_per_step", double(o.samples_per_step), ">= 0");
  common::require(o.samples_per_step == 0 || o.world_size == 1, "TrainOptions.samples_per_step",
                  double(o.samples_per_step), "0 in a data-parallel run (world_size > 1)");
  common::require(o.appearance_regularization >= 0 && std::isfinite(o.appearance_regularization),
                  "TrainOptions.appearance_regularization", o.appearance_regularization, ">= 0");
}

// The appearance maps of `ar` (undefined when it has none), checked against `images` when > 0.
torch::Tensor read_appearance(torch::serialize::InputArchive& ar, const std::filesystem::path& path,
                              std::int64_t images) {
  torch::Tensor maps;
  if (!ar.try_read("appearance", maps)) return {};
  if (maps.dim() != 3 || maps.size(1) != 3 || maps.size(2) != 4 || maps.size(0) < 1 ||
      (images > 0 && maps.size(0) != images))
    throw InputError(path.string() + ": checkpoint holds appearance maps of shape " +
                     c10::str(maps.sizes()) + ", expected (" +
                     (images > 0 ? std::to_string(images) : std::string("V")) + ", 3, 4)");
  return maps.to(torch::kFloat).contiguous();
}

NerfTrainer::NerfTrainer(std::shared_ptr<RadianceField> field, const NerfSamplerOptions& sampler,
                         const std::optional<OccupancyGridOptions>& grid,
                         const TrainOptions& options, torch::Tensor pixels, torch::Tensor origins,
                         torch::Tensor directions, torch::Tensor background,
                         torch::Tensor image_index)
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
  if (options_.appearance == AppearanceModel::affine) {
    if (!image_index.defined() || image_index.dim() != 1 || image_index.size(0) != pixels_.size(0))
      throw std::invalid_argument("NerfTrainer: appearance 'affine' needs image_index (N) with N = " +
                                  std::to_string(pixels_.size(0)) + ", the image of each ray");
    image_index_ = image_index.to(torch::kLong).contiguous();
    if (image_index_.min().item<std::int64_t>() < 0)
      throw std::invalid_argument("NerfTrainer: image_index holds a negative image");
    appearance_ = identity_appearance(image_index_.max().item<std::int64_t>() + 1).requires_grad_(true);
  }
  batch_rays_ = options_.batch_size;
  optimizer_ = std::make_unique<torch::optim::Adam>(
      parameters(), torch::optim::AdamOptions(options_.lr)
                                .betas({options_.adam_beta1, options_.adam_beta2})
                                .eps(options_.adam_eps));
}

NerfTrainer::~NerfTrainer() = default;
NerfTrainer::NerfTrainer(NerfTrainer&&) noexcept = default;
NerfTrainer& NerfTrainer::operator=(NerfTrainer&&) noexcept = default;

std::vector<torch::Tensor> NerfTrainer::parameters() const {
  std::vector<torch::Tensor> p = field_->parameters();
  if (appearance_.defined()) p.push_back(appearance_);
  return p;
}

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
  const std::int64_t rays = batch_rays_;  // batch_size unless the sample budget chose
  const std::int64_t share = rays / options_.world_size;
  const std::int64_t begin = share * options_.rank;
  const auto all = torch::randint(pixels_.size(0), {rays}, gen, torch::kLong);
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
  torch::Tensor loss;
  if (appearance_.defined()) {
    const auto maps = appearance_.index_select(0, image_index_.index_select(0, index));
    loss = torch::mse_loss(apply_appearance(r.rgb, maps), target);
    // Only the maps relative to the field's colours are seen: their mean is held at the
    // identity so that the field keeps the photographs' average colours (the gauge).
    const auto drift = (appearance_.mean(0) - identity_appearance(1)[0]).pow(2).sum();
    (loss + options_.appearance_regularization * drift).backward();
  } else {
    loss = torch::mse_loss(r.rgb, target);
    loss.backward();
  }
  double sync_seconds = 0;
  if (hooks_.after_backward) {
    const auto sync_start = common::Clock::now();
    hooks_.after_backward(parameters());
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
  stats.n_samples_beyond = r.n_samples_beyond;
  stats.n_density_samples = r.n_density_samples;
  stats.grid_seconds = grid_seconds;
  stats.sync_seconds = sync_seconds;
  if (options_.samples_per_step > 0) {
    const double per_ray = std::max(1.0, double(r.n_samples) / double(share));
    const auto wanted = std::llround(double(options_.samples_per_step) / per_ray);
    batch_rays_ = std::clamp<std::int64_t>(wanted, std::max(1, options_.batch_size / 16),
                                           4 * std::int64_t(options_.batch_size));
  }
  ++step_;
  stats.seconds = common::seconds_since(start);
  elapsed_ += stats.seconds;
  return stats;
}

void NerfTrainer::synchronize(
    const std::function<void(std::vector<torch::Tensor>& tensors)>& sync) {
  if (!sync) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> tensors = parameters();
  for (const auto& b : field_->buffers()) tensors.push_back(b);
  if (grid_) tensors.push_back(grid_->estimates().clone());
  sync(tensors);
  if (grid_) grid_->set_estimates(tensors.back());
}

void NerfTrainer::save_checkpoint(const std::filesystem::path& path) const {
  write_archive(path, *field_, grid(), step_, scene_, appearance_, [&](torch::serialize::OutputArchive& ar) {
    ar.write("elapsed_seconds", torch::tensor(elapsed_, torch::kDouble));
    ar.write("batch_rays", torch::tensor(batch_rays_, torch::kLong));
    torch::serialize::OutputArchive optim_ar;
    optimizer_->save(optim_ar);
    ar.write("optimizer", optim_ar);
  });
}

void NerfTrainer::save_weights(const std::filesystem::path& path) const {
  save_field_weights(path, *field_, grid_ ? &*grid_ : nullptr, step_, scene_, appearance_);
}

void save_field_weights(const std::filesystem::path& path, RadianceField& field,
                        const OccupancyGrid* grid, std::int64_t steps,
                        const SceneTransform& transform, const torch::Tensor& appearance) {
  write_archive(path, field, grid, steps, transform, appearance, nullptr);
}

void NerfTrainer::load_weights(const std::filesystem::path& path) {
  load_field_checkpoint(path, *field_, grid_ ? &*grid_ : nullptr);
  auto ar = open_checkpoint(path);
  load_appearance(ar, path);
}

void NerfTrainer::load_appearance(torch::serialize::InputArchive& ar, const std::filesystem::path& path) {
  const torch::Tensor maps = read_appearance(ar, path, appearance_.defined() ? appearance_.size(0) : 0);
  if (maps.defined() != appearance_.defined())
    throw InputError(path.string() + ": checkpoint was trained with appearance " +
                     (maps.defined() ? "affine" : "off") + ", the config asks for " +
                     to_string(options_.appearance));
  if (maps.defined()) {
    torch::NoGradGuard no_grad;
    appearance_.copy_(maps);
  }
}

void NerfTrainer::load_checkpoint(const std::filesystem::path& path) {
  auto ar = open_checkpoint(path);
  read_field(ar, path, *field_, grid_ ? &*grid_ : nullptr);
  scene_ = read_scene(ar, path);
  load_appearance(ar, path);
  try {
    torch::Tensor step, elapsed, batch;
    ar.read("step", step);
    ar.read("elapsed_seconds", elapsed);
    if (ar.try_read("batch_rays", batch)) batch_rays_ = batch.item<std::int64_t>();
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

torch::Tensor checkpoint_appearance(const std::filesystem::path& path) {
  auto ar = open_checkpoint(path);
  return read_appearance(ar, path, 0);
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
