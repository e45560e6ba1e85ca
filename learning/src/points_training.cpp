// Training, evaluation, the mean-shape baseline and the four-way experiment of Problem 2.
#include "vc3d/learning/points_training.h"

#include <algorithm>
#include <csignal>
#include <cmath>
#include <iomanip>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <nlohmann/json.hpp>

#include <torch/optim/adam.h>
#include <torch/serialize.h>
#include <torch/utils.h>


#include "vc3d/common/check.h"
#include "vc3d/common/clock.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/detail/checkpoint_archive.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/f_score.h"
#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/learning/points_memory.h"

namespace vc3d::learning {
namespace {

using common::Clock;
using common::seconds_since;

torch::Tensor loss_of(PointsLoss loss, const torch::Tensor& pred, const torch::Tensor& target) {
  return loss == PointsLoss::chamfer ? chamfer_distance(pred, target) : hausdorff_distance(pred, target);
}

void validate(const TrainOptions& o) {
  using vc3d::common::require;
  require(o.loss == PointsLoss::chamfer || o.loss == PointsLoss::hausdorff, "train.loss", static_cast<int>(o.loss),
          "PointsLoss::chamfer or PointsLoss::hausdorff");
  require(o.epochs >= 1 && o.epochs <= 100000, "train.epochs", o.epochs, "1..100000");
  require(o.batch_size >= 2 && o.batch_size <= 4096, "train.batch_size", o.batch_size, "2..4096");
  require(o.learning_rate > 0 && o.learning_rate < 1, "train.learning_rate", o.learning_rate, "0 < lr < 1");
  require(o.lr_decay > 0 && o.lr_decay <= 1, "train.lr_decay", o.lr_decay, "0 < d <= 1");
  require(o.eval_every >= 1, "train.eval_every", o.eval_every, ">= 1");
  require(o.fscore_threshold > 0 && std::isfinite(o.fscore_threshold), "train.fscore_threshold",
          o.fscore_threshold, "> 0");
}

void validate(const ParallelHooks& h, const TrainOptions& o) {
  using vc3d::common::require;
  require(h.world_size >= 1, "parallel.world_size", h.world_size, ">= 1");
  require(h.rank >= 0 && h.rank < h.world_size, "parallel.rank", h.rank, "0..world_size - 1");
  require(h.world_size == 1 || o.batch_size >= h.world_size, "train.batch_size", o.batch_size,
          ">= world_size (" + std::to_string(h.world_size) + " processes; at least one view each)");
}

nlohmann::json to_json(const EvalMetrics& m) {
  return {{"own_loss", m.own_loss}, {"chamfer", m.chamfer}, {"hausdorff", m.hausdorff}, {"fscore", m.fscore}};
}

nlohmann::json record_to_json(const EpochRecord& r) {
  return {{"epoch", r.epoch}, {"evaluated", r.evaluated}, {"train_loss", r.train_loss},
          {"grad_fraction", r.grad_fraction}, {"eval", to_json(r.eval)}, {"seconds", r.seconds}};
}

EpochRecord record_from_json(const nlohmann::json& j) {
  EpochRecord r;
  r.epoch = j.at("epoch").get<int>();
  r.evaluated = j.at("evaluated").get<bool>();
  r.train_loss = j.at("train_loss").get<double>();
  r.grad_fraction = j.at("grad_fraction").get<double>();
  const auto& e = j.at("eval");
  r.eval.own_loss = e.at("own_loss").get<double>();
  r.eval.chamfer = e.at("chamfer").get<double>();
  r.eval.hausdorff = e.at("hausdorff").get<double>();
  r.eval.fscore = e.at("fscore").get<double>();
  r.seconds = j.at("seconds").get<double>();
  return r;
}

constexpr const char* kCheckpointFormat = "vc3d points checkpoint 1";

// The options a resumed run must share with the one that wrote the checkpoint.
std::string describe(const TrainOptions& o) {
  std::ostringstream s;
  s << std::setprecision(17) << "loss=" << to_string(o.loss) << " epochs=" << o.epochs << " batch_size=" << o.batch_size
    << " learning_rate=" << o.learning_rate << " lr_decay=" << o.lr_decay << " seed=" << o.seed
    << " eval_every=" << o.eval_every << " fscore_threshold=" << o.fscore_threshold;
  return s.str();
}

// The in-progress position of train_image_to_points.
struct LoopState {
  int epoch = 1;
  std::int64_t next = 0;     // next position in `order`
  torch::Tensor order;       // the epoch's permutation; undefined before it is drawn
  double loss_sum = 0, frac_sum = 0;
  int steps = 0;
  std::vector<EpochRecord> history;
};

void save_state(const std::filesystem::path& path, ImageToPoints& model, torch::optim::Adam& optimizer,
                const TrainOptions& o, const LoopState& st) {
  torch::serialize::OutputArchive ar;
  model->save(ar);  // the module's own keys at the top: torch::load(model, path) reads them
  ar.write("vc3d_format", c10::IValue(std::string(kCheckpointFormat)));
  ar.write("vc3d_options", c10::IValue(describe(o)));
  torch::serialize::OutputArchive optim;
  optimizer.save(optim);
  ar.write("vc3d_optimizer", optim);
  ar.write("vc3d_epoch", torch::tensor({static_cast<std::int64_t>(st.epoch)}, torch::kLong));
  ar.write("vc3d_next", torch::tensor({st.next}, torch::kLong));
  ar.write("vc3d_order", st.order.defined() ? st.order : torch::empty({0}, torch::kLong));
  ar.write("vc3d_sums", torch::tensor({st.loss_sum, st.frac_sum, static_cast<double>(st.steps)}, torch::kDouble));
  ar.write("vc3d_rng", at::detail::getDefaultCPUGenerator().get_state());
  nlohmann::json hist = nlohmann::json::array();
  for (const auto& r : st.history) hist.push_back(record_to_json(r));
  ar.write("vc3d_history", c10::IValue(hist.dump()));
  write_atomically(path, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); });
}

torch::serialize::InputArchive open_state(const std::filesystem::path& path) {
  return vc3d::detail::open_checkpoint_archive(path, "vc3d_format", kCheckpointFormat, "vc3d-points checkpoint");
}

// Reads the loop position and history (not the weights, optimiser or generator).
LoopState read_loop_state(torch::serialize::InputArchive& ar, const std::filesystem::path& path) {
  LoopState st;
  try {
    torch::Tensor epoch, next, sums;
    ar.read("vc3d_epoch", epoch);
    ar.read("vc3d_next", next);
    ar.read("vc3d_order", st.order);
    ar.read("vc3d_sums", sums);
    st.epoch = static_cast<int>(epoch.item<std::int64_t>());
    st.next = next.item<std::int64_t>();
    if (st.order.numel() == 0) st.order = torch::Tensor();
    if (sums.numel() != 3) throw std::runtime_error("sums");
    sums = sums.to(torch::kDouble);
    st.loss_sum = sums[0].item<double>();
    st.frac_sum = sums[1].item<double>();
    st.steps = static_cast<int>(sums[2].item<double>());
    c10::IValue hist;
    ar.read("vc3d_history", hist);
    if (!hist.isString()) throw std::runtime_error("history");
    const auto j = nlohmann::json::parse(hist.toStringRef());
    if (!j.is_array()) throw std::runtime_error("history");
    for (const auto& r : j) st.history.push_back(record_from_json(r));
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": corrupt checkpoint (" + std::string(e.what()).substr(0, 160) + ")");
  }
  if (st.epoch < 1 || st.next < 0 || st.steps < 0 || st.history.size() != static_cast<std::size_t>(st.epoch - 1))
    throw InputError(path.string() + ": corrupt checkpoint (epoch " + std::to_string(st.epoch) + " with " +
                     std::to_string(st.history.size()) + " epochs of history)");
  return st;
}

// Restores a whole state written by save_state with the same options.
LoopState load_state(const std::filesystem::path& path, ImageToPoints& model, torch::optim::Adam& optimizer,
                     const TrainOptions& o, std::int64_t K) {
  auto ar = open_state(path);
  c10::IValue options;
  ar.read("vc3d_options", options);
  if (!options.isString() || options.toStringRef() != describe(o))
    throw InputError(path.string() + ": written with other training options (" +
                     (options.isString() ? options.toStringRef() : std::string("?")) + "; this run has " + describe(o) +
                     "); resume with the same config");
  LoopState st = read_loop_state(ar, path);
  if (st.order.defined() && (st.order.dim() != 1 || st.order.size(0) != K || st.next > K))
    throw InputError(path.string() + ": its batch order covers " + std::to_string(st.order.numel()) +
                     " views; this run trains " + std::to_string(K));
  try {
    model->load(ar);
    torch::serialize::InputArchive optim;
    ar.read("vc3d_optimizer", optim);
    optimizer.load(optim);
    torch::Tensor rng;
    ar.read("vc3d_rng", rng);
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    generator.set_state(rng);
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": corrupt checkpoint or another architecture (" +
                     std::string(e.what()).substr(0, 160) + ")");
  }
  return st;
}

}  // namespace

std::pair<std::vector<int>, std::vector<int>> split_cubes(const std::vector<int>& cubes, const SplitOptions& o) {
  if (o.train_cubes < 1 || o.eval_cubes < 1)
    throw std::invalid_argument("split: train_cubes " + std::to_string(o.train_cubes) + " and eval_cubes " +
                                std::to_string(o.eval_cubes) + "; expected both >= 1");
  if (static_cast<std::size_t>(o.train_cubes + o.eval_cubes) > cubes.size())
    throw std::invalid_argument("split: train_cubes + eval_cubes is " + std::to_string(o.train_cubes + o.eval_cubes) +
                                "; the dataset has only " + std::to_string(cubes.size()) + " cubes");
  std::vector<int> shuffled = cubes;
  std::mt19937_64 rng(o.seed);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  std::vector<int> train(shuffled.begin(), shuffled.begin() + o.train_cubes);
  std::vector<int> eval(shuffled.begin() + o.train_cubes, shuffled.begin() + o.train_cubes + o.eval_cubes);
  std::sort(train.begin(), train.end());
  std::sort(eval.begin(), eval.end());
  return {train, eval};
}

torch::Tensor predict(ImageToPoints& model, const torch::Tensor& images, int batch_size) {
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  std::vector<torch::Tensor> parts;
  for (int64_t i = 0; i < images.size(0); i += batch_size)
    parts.push_back(model->forward(images.slice(0, i, std::min<int64_t>(images.size(0), i + batch_size))));
  model->train(was_training);
  return torch::cat(parts);
}

std::string to_string(PointsLoss loss) { return loss == PointsLoss::chamfer ? "chamfer" : "hausdorff"; }

PointsLoss parse_points_loss(const std::string& name) {
  if (name == "chamfer") return PointsLoss::chamfer;
  if (name == "hausdorff") return PointsLoss::hausdorff;
  throw std::invalid_argument("loss is '" + name + "'; expected chamfer or hausdorff");
}

EvalMetrics evaluate_predictions(const torch::Tensor& pred, const torch::Tensor& target, const torch::Tensor& clean,
                                 PointsLoss loss, double fscore_threshold) {
  torch::NoGradGuard no_grad;
  vc3d::common::require(fscore_threshold > 0 && std::isfinite(fscore_threshold), "fscore_threshold", fscore_threshold,
                  "> 0");
  EvalMetrics m;
  m.chamfer = chamfer_distance(pred, clean).to(torch::kDouble).mean().item<double>();
  m.hausdorff = hausdorff_distance(pred, clean).to(torch::kDouble).mean().item<double>();
  m.fscore = f_score(pred, clean, fscore_threshold).fscore.mean().item<double>();
  if (target.is_same(clean))
    m.own_loss = loss == PointsLoss::chamfer ? m.chamfer : m.hausdorff;
  else
    m.own_loss = loss_of(loss, pred, target).to(torch::kDouble).mean().item<double>();
  return m;
}

PointsCheckpointInfo read_points_checkpoint(const std::filesystem::path& path) {
  auto ar = open_state(path);
  LoopState st = read_loop_state(ar, path);
  return PointsCheckpointInfo{st.epoch, st.next, std::move(st.history)};
}

std::vector<EpochRecord> train_image_to_points(ImageToPoints& model, const CubeSamples& train,
                                               const torch::Tensor& eval_images, const torch::Tensor& eval_target,
                                               const torch::Tensor& eval_clean, const TrainOptions& o,
                                               const std::function<void(const EpochRecord&)>& on_epoch,
                                               const TrainCheckpoint& checkpoint, const ParallelHooks& parallel) {
  validate(o);
  validate(parallel, o);
  const int64_t K = train.images.size(0);
  if (train.points.size(0) != K || K < 2)
    throw std::invalid_argument("train: " + std::to_string(K) + " images and " +
                                std::to_string(train.points.size(0)) + " clouds; expected equal counts >= 2");
  if (eval_images.size(0) != eval_target.size(0) || eval_images.size(0) != eval_clean.size(0))
    throw std::invalid_argument("eval: images, targets and clean clouds differ in count");
  const bool checkpoints = !checkpoint.path.empty() && parallel.writes_outputs;
  if (!checkpoint.path.empty() && checkpoint.every_epochs < 1)
    throw std::invalid_argument("checkpoint.every_epochs is " + std::to_string(checkpoint.every_epochs) +
                                "; expected >= 1");
  if (checkpoint.resume && checkpoint.path.empty()) throw std::invalid_argument("resume needs a checkpoint path");
  torch::manual_seed(o.seed);
  model->set_center(train.points.mean(std::vector<int64_t>{0, 1}));
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(o.learning_rate));
  LoopState st;
  if (checkpoint.resume) st = load_state(checkpoint.path, model, optimizer, o, K);
  const std::vector<torch::Tensor> parameters = model->parameters();
  if (parallel.synchronize) {
    std::vector<torch::Tensor> tensors = parameters;
    for (const auto& b : model->buffers()) tensors.push_back(b);
    parallel.synchronize(tensors);
  }
  // A signal stops the loop after its step (only when there is somewhere to save the state).
  // With several processes every one waits for the common decision (ParallelHooks::any).
  std::optional<vc3d::InterruptibleScope> interruptible;
  if (checkpoints || parallel.world_size > 1) interruptible.emplace();
  auto stop_requested = [&] {
    const bool stop = vc3d::interrupt_requested();
    return parallel.any ? parallel.any(stop) : stop;
  };
  model->set_process_group(parallel.world_size > 1 ? parallel.group : nullptr);
  model->train();
  for (; st.epoch <= o.epochs; ++st.epoch) {
    const int epoch = st.epoch;
    const auto start = Clock::now();
    double lr = o.learning_rate;
    if (epoch > static_cast<int>(0.6 * o.epochs)) lr *= o.lr_decay;
    if (epoch > static_cast<int>(0.85 * o.epochs)) lr *= o.lr_decay;
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    if (!st.order.defined()) {
      st.order = torch::randperm(K, torch::kLong);
      st.next = 0;
      st.loss_sum = st.frac_sum = 0;
      st.steps = 0;
    }
    for (int64_t& i = st.next; i + 1 < K;) {  // a last batch of 1 is skipped (BatchNorm)
      // The batch one process trains; this process's share of it.
      torch::Tensor idx = st.order.slice(0, i, std::min<int64_t>(K, i + o.batch_size));
      double loss_scale = 1;
      if (parallel.world_size > 1) {
        if (idx.size(0) < parallel.world_size) {
          i += o.batch_size;
          continue;
        }
        const BatchShare share = batch_share(idx.size(0), parallel.rank, parallel.world_size);
        idx = idx.narrow(0, share.begin, share.count);
        loss_scale = share.loss_scale;
      }
      const torch::Tensor images = train.images.index_select(0, idx);
      const torch::Tensor target = train.points.index_select(0, idx);
      torch::Tensor pred = model->forward(images);
      pred.retain_grad();
      const torch::Tensor share_loss = loss_of(o.loss, pred, target).mean();
      const torch::Tensor loss = loss_scale == 1 ? share_loss : share_loss * loss_scale;
      optimizer.zero_grad();
      loss.backward();
      if (parallel.after_backward) parallel.after_backward(parameters);
      optimizer.step();
      st.loss_sum += share_loss.item<double>();
      st.frac_sum += (pred.grad().abs().sum(-1) > 0).to(torch::kDouble).mean().item<double>();
      ++st.steps;
      i += o.batch_size;
      if ((checkpoints || parallel.world_size > 1) && stop_requested()) {
        if (checkpoints) save_state(checkpoint.path, model, optimizer, o, st);
        throw vc3d::Interrupted(vc3d::interrupt_signal() ? vc3d::interrupt_signal() : SIGTERM,
                                "interrupted at epoch " + std::to_string(epoch) + ", step " +
                                    std::to_string(st.steps) + "; checkpoint saved to " +
                                    checkpoint.path.string());
      }
    }
    EpochRecord rec;
    rec.epoch = epoch;
    rec.train_loss = st.loss_sum / std::max(st.steps, 1);
    rec.grad_fraction = st.frac_sum / std::max(st.steps, 1);
    if (epoch % o.eval_every == 0 || epoch == o.epochs || epoch == 1)
      rec.eval = evaluate_predictions(predict(model, eval_images), eval_target, eval_clean, o.loss, o.fscore_threshold);
    else
      rec.eval = st.history.back().eval;  // carried over; `evaluated` tells which epochs were measured
    rec.evaluated = epoch % o.eval_every == 0 || epoch == o.epochs || epoch == 1;
    rec.seconds = seconds_since(start);
    st.history.push_back(rec);
    st.order = torch::Tensor();  // the next epoch draws its own order
    if (checkpoints && (epoch % checkpoint.every_epochs == 0 || epoch == o.epochs)) {
      LoopState next = st;
      next.epoch = epoch + 1;
      next.next = 0;
      next.loss_sum = next.frac_sum = 0;
      next.steps = 0;
      save_state(checkpoint.path, model, optimizer, o, next);
    }
    if (on_epoch) on_epoch(rec);
    if ((checkpoints || parallel.world_size > 1) && stop_requested() && epoch < o.epochs) {
      LoopState next = st;
      next.epoch = epoch + 1;
      next.next = 0;
      next.loss_sum = next.frac_sum = 0;
      next.steps = 0;
      if (checkpoints) save_state(checkpoint.path, model, optimizer, o, next);
      throw vc3d::Interrupted(vc3d::interrupt_signal() ? vc3d::interrupt_signal() : SIGTERM, "interrupted after epoch " + std::to_string(epoch) +
                                                            "; checkpoint saved to " + checkpoint.path.string());
    }
  }
  return st.history;
}

MeanShape mean_shape_baseline(const torch::Tensor& train_points, int num_points, int steps, std::uint64_t seed) {
  TORCH_CHECK(train_points.dim() == 3 && train_points.size(2) == 3 && train_points.size(0) >= 1,
              "train_points has shape ", train_points.sizes(), "; expected (K, P, 3)");
  if (num_points < 1 || steps < 0)
    throw std::invalid_argument("mean_shape_baseline: num_points " + std::to_string(num_points) + ", steps " +
                                std::to_string(steps) + "; expected >= 1 and >= 0");
  torch::manual_seed(seed);
  const torch::Tensor all = train_points.reshape({-1, 3}).to(torch::kFloat);
  MeanShape out;
  out.pooled = all.index_select(0, torch::randperm(all.size(0), torch::kLong).slice(0, 0, num_points)).clone();
  torch::Tensor cloud = out.pooled.clone().requires_grad_(true);
  torch::optim::Adam optimizer({cloud}, torch::optim::AdamOptions(0.01));
  const int64_t K = train_points.size(0), batch = std::min<int64_t>(64, K);
  for (int s = 0; s < steps; ++s) {
    const torch::Tensor idx = torch::randint(K, {batch}, torch::kLong);
    const torch::Tensor target = train_points.index_select(0, idx).to(torch::kFloat);
    const torch::Tensor loss = chamfer_distance(cloud.unsqueeze(0).expand({batch, num_points, 3}), target).mean();
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  }
  out.fitted = cloud.detach().clone();
  return out;
}

void validate(const PointsRunOptions& o) {
  vc3d::common::require(o.variant == CubeVariant::clean || o.variant == CubeVariant::noisy, "variant",
                  static_cast<int>(o.variant), "CubeVariant::clean or CubeVariant::noisy");
  vc3d::common::require(o.checkpoint_every >= 1, "checkpoint_every", o.checkpoint_every, ">= 1");
  validate(o.train);
  validate(o.model);
  split_cubes(list_cubes(o.data_dir, CubeVariant::clean), o.split);
  const CubeDatasetMeta meta = read_cube_meta(o.data_dir);
  // A batch or a model that cannot fit is refused before the data and the weights are allocated.
  common::MemoryEstimate e =
      estimate_points_memory(o.model, o.train.batch_size, std::int64_t(o.split.train_cubes) * meta.views_per_cube,
                             std::int64_t(o.split.eval_cubes) * meta.views_per_cube, meta.points_per_view);
  e.what = "train.batch_size = " + std::to_string(o.train.batch_size) + " with model.image_size = " +
           std::to_string(o.model.image_size) + ", channels = " + std::to_string(o.model.channels) +
           ", num_points = " + std::to_string(o.model.num_points) + ", decoder = " + to_string(o.model.decoder);
  common::require_memory(e);
}

PointsRunResult run_points_training(const PointsRunOptions& o, const std::filesystem::path& checkpoint,
                                    const std::function<void(const EpochRecord&)>& on_epoch,
                                    const ParallelHooks& parallel) {
  const auto start = Clock::now();
  validate(o);
  PointsRunResult result;
  result.meta = read_cube_meta(o.data_dir);
  torch::manual_seed(o.train.seed);  // the initialisation is the seed's, whatever ran before
  ImageToPoints model(o.model);
  std::tie(result.train_cubes, result.eval_cubes) = split_cubes(list_cubes(o.data_dir, CubeVariant::clean), o.split);
  const int S = o.model.image_size;
  const CubeSamples train = load_cube_samples(o.data_dir, o.variant, result.train_cubes, S);
  result.eval = load_cube_samples(o.data_dir, CubeVariant::clean, result.eval_cubes, S);
  result.eval_target = o.variant == CubeVariant::clean
                           ? result.eval.points
                           : load_cube_samples(o.data_dir, o.variant, result.eval_cubes, S).points;
  result.history = train_image_to_points(model, train, result.eval.images, result.eval_target, result.eval.points,
                                         o.train, on_epoch, TrainCheckpoint{checkpoint, o.checkpoint_every, o.resume},
                                         parallel);
  result.final_eval = result.history.back().eval;
  result.predictions = predict(model, result.eval.images);
  result.seconds = seconds_since(start);
  return result;
}

std::string run_name(CubeVariant variant, PointsLoss loss) { return to_string(variant) + "_" + to_string(loss); }

const PointsExperimentRun& find_run(const PointsExperiment& experiment, CubeVariant variant, PointsLoss loss) {
  for (const auto& r : experiment.runs)
    if (r.variant == variant && r.loss == loss) return r;
  throw std::out_of_range("the experiment has no run " + run_name(variant, loss));
}

PointsExperiment run_points_experiment(
    const PointsRunOptions& base, int baseline_steps,
    const std::function<std::filesystem::path(const std::string& run)>& checkpoint_for,
    const std::function<void(const std::string& run, const EpochRecord&)>& on_epoch,
    const std::function<void(const PointsExperimentRun&)>& on_run, const ParallelHooks& parallel) {
  const auto start = Clock::now();
  vc3d::common::require(baseline_steps >= 0, "baseline.steps", baseline_steps, ">= 0");
  PointsExperiment experiment;
  for (const CubeVariant variant : {CubeVariant::clean, CubeVariant::noisy})
    for (const PointsLoss loss : {PointsLoss::chamfer, PointsLoss::hausdorff}) {
      PointsRunOptions o = base;
      o.variant = variant;
      o.train.loss = loss;
      const std::string name = run_name(variant, loss);
      const std::filesystem::path checkpoint = checkpoint_for ? checkpoint_for(name) : std::filesystem::path();
      // Resuming: a run that left a checkpoint continues from it (a finished one takes no step).
      o.resume = base.resume && !checkpoint.empty() && std::filesystem::is_regular_file(checkpoint);
      std::function<void(const EpochRecord&)> progress;
      if (on_epoch) progress = [&](const EpochRecord& r) { on_epoch(name, r); };
      experiment.runs.push_back({variant, loss, run_points_training(o, checkpoint, progress, parallel)});
      if (on_run) on_run(experiment.runs.back());
    }
  // Mean-shape baselines from the clean training clouds, evaluated like the models.
  const PointsRunResult& first = experiment.runs.front().result;
  const CubeSamples train =
      load_cube_samples(base.data_dir, CubeVariant::clean, first.train_cubes, base.model.image_size);
  const MeanShape mean = mean_shape_baseline(train.points, base.model.num_points, baseline_steps, base.train.seed);
  const torch::Tensor& clean = first.eval.points;
  auto baseline_metrics = [&](const torch::Tensor& cloud) {
    const torch::Tensor pred = cloud.unsqueeze(0).expand({clean.size(0), cloud.size(0), 3}).contiguous();
    return evaluate_predictions(pred, clean, clean, PointsLoss::chamfer, base.train.fscore_threshold);
  };
  experiment.mean_shape_pooled = baseline_metrics(mean.pooled);
  experiment.mean_shape_fitted = baseline_metrics(mean.fitted);
  experiment.seconds = seconds_since(start);
  return experiment;
}

}  // namespace vc3d::learning
