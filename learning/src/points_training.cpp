// Training, evaluation, the mean-shape baseline and the four-way experiment of Problem 2.
#include "vc3d/learning/points_training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <torch/optim/adam.h>
#include <torch/serialize.h>
#include <torch/utils.h>

#include <ATen/CPUGeneratorImpl.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/f_score.h"
#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/learning/nearest_neighbors.h"

namespace vc3d::learning {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

torch::Tensor loss_of(const std::string& loss, const torch::Tensor& pred, const torch::Tensor& target) {
  if (loss == "chamfer") return chamfer_distance(pred, target);
  if (loss == "hausdorff") return hausdorff_distance(pred, target);
  throw std::invalid_argument("loss is '" + loss + "'; expected chamfer or hausdorff");
}

void validate(const TrainOptions& o) {
  if (o.loss != "chamfer" && o.loss != "hausdorff")
    throw std::invalid_argument("train.loss is '" + o.loss + "'; expected chamfer or hausdorff");
  if (o.epochs < 1 || o.epochs > 100000)
    throw std::invalid_argument("train.epochs is " + std::to_string(o.epochs) + "; expected 1..100000");
  if (o.batch_size < 2 || o.batch_size > 4096)
    throw std::invalid_argument("train.batch_size is " + std::to_string(o.batch_size) + "; expected 2..4096");
  if (!(o.learning_rate > 0 && o.learning_rate < 1))
    throw std::invalid_argument("train.learning_rate is " + std::to_string(o.learning_rate) +
                                "; expected 0 < lr < 1");
  if (!(o.lr_decay > 0 && o.lr_decay <= 1))
    throw std::invalid_argument("train.lr_decay is " + std::to_string(o.lr_decay) + "; expected 0 < d <= 1");
  if (o.eval_every < 1)
    throw std::invalid_argument("train.eval_every is " + std::to_string(o.eval_every) + "; expected >= 1");
  if (!(o.fscore_threshold > 0 && std::isfinite(o.fscore_threshold)))
    throw std::invalid_argument("train.fscore_threshold is " + std::to_string(o.fscore_threshold) +
                                "; expected > 0");
}

std::string fmt(double v, int precision = 5) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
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
  s << std::setprecision(17) << "loss=" << o.loss << " epochs=" << o.epochs << " batch_size=" << o.batch_size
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
  if (!std::filesystem::is_regular_file(path)) throw InputError(path.string() + ": checkpoint not found");
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path.string());
    c10::IValue format;
    ar.read("vc3d_format", format);
    if (!format.isString() || format.toStringRef() != kCheckpointFormat) throw std::runtime_error("format");
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": not a resumable vc3d-points checkpoint (" +
                     std::string(e.what()).substr(0, 120) + ")");
  }
  return ar;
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

// Draws a cloud in camera coordinates into a C x C BGR cell (z-buffered 2x2 splats).
cv::Mat draw_cloud(const torch::Tensor& pts, double focal, int C, const cv::Vec3b& near_colour) {
  cv::Mat img(C, C, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat depth(C, C, CV_64F, cv::Scalar(INFINITY));
  const torch::Tensor p = pts.to(torch::kDouble).contiguous();
  auto a = p.accessor<double, 2>();
  const double zmean = p.select(1, 2).mean().item<double>();
  for (int64_t i = 0; i < p.size(0); ++i) {
    const double z = a[i][2];
    if (!(z > 1e-6)) continue;
    const double col = (1 - focal * a[i][0] / z) * C / 2, row = (1 - focal * a[i][1] / z) * C / 2;
    const double shade = std::clamp(0.75 - 0.5 * (z - zmean), 0.25, 1.0);
    const cv::Vec3b c(static_cast<uchar>(near_colour[0] * shade), static_cast<uchar>(near_colour[1] * shade),
                      static_cast<uchar>(near_colour[2] * shade));
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int r = static_cast<int>(std::floor(row)) + dy, cc = static_cast<int>(std::floor(col)) + dx;
        if (r < 0 || r >= C || cc < 0 || cc >= C) continue;
        if (z < depth.at<double>(r, cc)) {
          depth.at<double>(r, cc) = z;
          img.at<cv::Vec3b>(r, cc) = c;
        }
      }
  }
  return img;
}

double read_focal(const std::filesystem::path& data_dir) {
  if (!std::filesystem::exists(data_dir / "meta.json")) return CubeDatasetMeta{}.focal;  // the generator's default
  return read_cube_meta(data_dir).focal;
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

EvalMetrics evaluate_predictions(const torch::Tensor& pred, const torch::Tensor& target, const torch::Tensor& clean,
                                 const std::string& loss, double fscore_threshold) {
  torch::NoGradGuard no_grad;
  if (!(fscore_threshold > 0 && std::isfinite(fscore_threshold)))
    throw std::invalid_argument("fscore_threshold is " + std::to_string(fscore_threshold) + "; expected > 0");
  // One pair of exact neighbour searches gives CD, HD and F (same definitions as the ops).
  const NearestNeighbors pc = nearest_neighbors(pred, clean), cp = nearest_neighbors(clean, pred);
  const torch::Tensor a = pc.squared_distance.to(torch::kDouble), b = cp.squared_distance.to(torch::kDouble);
  EvalMetrics m;
  m.chamfer = (a.mean(-1) + b.mean(-1)).mean().item<double>();
  m.hausdorff = torch::max(std::get<0>(a.max(-1)), std::get<0>(b.max(-1))).sqrt().mean().item<double>();
  const double t2 = fscore_threshold * fscore_threshold;
  const torch::Tensor prec = (a < t2).to(torch::kDouble).mean(-1), rec = (b < t2).to(torch::kDouble).mean(-1);
  m.fscore = torch::where(prec + rec > 0, 2 * prec * rec / (prec + rec).clamp_min(1e-300), torch::zeros_like(prec))
                 .mean()
                 .item<double>();
  if (target.is_same(clean))
    m.own_loss = loss == "chamfer" ? m.chamfer : m.hausdorff;
  else
    m.own_loss = loss_of(loss, pred, target).mean().item<double>();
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
                                               const TrainCheckpoint& checkpoint) {
  validate(o);
  const int64_t K = train.images.size(0);
  if (train.points.size(0) != K || K < 2)
    throw std::invalid_argument("train: " + std::to_string(K) + " images and " +
                                std::to_string(train.points.size(0)) + " clouds; expected equal counts >= 2");
  if (eval_images.size(0) != eval_target.size(0) || eval_images.size(0) != eval_clean.size(0))
    throw std::invalid_argument("eval: images, targets and clean clouds differ in count");
  const bool checkpoints = !checkpoint.path.empty();
  if (checkpoints && checkpoint.every_epochs < 1)
    throw std::invalid_argument("checkpoint.every_epochs is " + std::to_string(checkpoint.every_epochs) +
                                "; expected >= 1");
  if (checkpoint.resume && !checkpoints) throw std::invalid_argument("resume needs a checkpoint path");
  torch::manual_seed(o.seed);
  model->set_center(train.points.mean(std::vector<int64_t>{0, 1}));
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(o.learning_rate));
  LoopState st;
  if (checkpoint.resume) st = load_state(checkpoint.path, model, optimizer, o, K);
  // A signal stops the loop after its step (only when there is somewhere to save the state).
  std::optional<vc3d::InterruptibleScope> interruptible;
  if (checkpoints) interruptible.emplace();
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
      const torch::Tensor idx = st.order.slice(0, i, std::min<int64_t>(K, i + o.batch_size));
      const torch::Tensor images = train.images.index_select(0, idx);
      const torch::Tensor target = train.points.index_select(0, idx);
      torch::Tensor pred = model->forward(images);
      pred.retain_grad();
      const torch::Tensor loss = loss_of(o.loss, pred, target).mean();
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      st.loss_sum += loss.item<double>();
      st.frac_sum += (pred.grad().abs().sum(-1) > 0).to(torch::kDouble).mean().item<double>();
      ++st.steps;
      i += o.batch_size;
      if (checkpoints && vc3d::interrupt_requested()) {
        save_state(checkpoint.path, model, optimizer, o, st);
        throw vc3d::Interrupted(vc3d::interrupt_signal(),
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
    if (checkpoints && vc3d::interrupt_requested() && epoch < o.epochs) {
      LoopState next = st;
      next.epoch = epoch + 1;
      next.next = 0;
      next.loss_sum = next.frac_sum = 0;
      next.steps = 0;
      save_state(checkpoint.path, model, optimizer, o, next);
      throw vc3d::Interrupted(vc3d::interrupt_signal(), "interrupted after epoch " + std::to_string(epoch) +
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
  if (o.variant != "clean" && o.variant != "noisy")
    throw std::invalid_argument("variant is '" + o.variant + "'; expected clean or noisy");
  if (o.checkpoint_every < 1)
    throw std::invalid_argument("checkpoint_every is " + std::to_string(o.checkpoint_every) + "; expected >= 1");
  if (o.grid_views < 0 || o.grid_views > 64)
    throw std::invalid_argument("grid_views is " + std::to_string(o.grid_views) + "; expected 0..64");
  validate(o.train);
  ImageToPoints model(o.model);  // validates the architecture
  split_cubes(list_cubes(o.data_dir, "clean"), o.split);
}

PointsRunResult run_points_training(const PointsRunOptions& o, const std::filesystem::path& out) {
  const auto start = Clock::now();
  validate(o);
  torch::manual_seed(o.train.seed);  // the initialisation is the seed's, whatever ran before
  ImageToPoints model(o.model);
  const auto [train_cubes, eval_cubes] = split_cubes(list_cubes(o.data_dir, "clean"), o.split);
  const int S = o.model.image_size;
  const CubeSamples train = load_cube_samples(o.data_dir, o.variant, train_cubes, S);
  const CubeSamples eval_clean = load_cube_samples(o.data_dir, "clean", eval_cubes, S);
  const CubeSamples eval_target = o.variant == "clean" ? eval_clean : load_cube_samples(o.data_dir, o.variant, eval_cubes, S);
  std::cerr << "vc3d-points: " << o.variant << "/" << o.train.loss << ": " << train.images.size(0)
            << " training views (" << train_cubes.size() << " cubes), " << eval_clean.images.size(0)
            << " evaluation views (" << eval_cubes.size() << " cubes)\n";

  std::filesystem::create_directories(out);
  std::ostringstream csv;
  csv << "epoch,evaluated,train_loss,grad_fraction,eval_own_loss,eval_chamfer,eval_hausdorff,eval_fscore,seconds\n";
  nlohmann::json hist = nlohmann::json::array();
  const std::filesystem::path checkpoint_path = out / "checkpoint.pt";
  bool logging = false;  // on_epoch also replays a resumed run's earlier epochs, without writing
  auto on_epoch = [&](const EpochRecord& r) {
    csv << r.epoch << ',' << (r.evaluated ? 1 : 0) << ',' << fmt(r.train_loss, 8) << ',' << fmt(r.grad_fraction, 6) << ',' << fmt(r.eval.own_loss, 8)
        << ',' << fmt(r.eval.chamfer, 8) << ',' << fmt(r.eval.hausdorff, 8) << ',' << fmt(r.eval.fscore, 6) << ','
        << fmt(r.seconds, 4) << '\n';
    hist.push_back(record_to_json(r));
    if (!logging) return;
    write_text_atomically(out / "history.csv", csv.str());
    write_text_atomically(out / "history.json", hist.dump(1));
    std::cerr << "vc3d-points: " << o.variant << "/" << o.train.loss << " epoch " << r.epoch << "/" << o.train.epochs
              << " train " << fmt(r.train_loss);
    if (r.evaluated)
      std::cerr << " eval " << fmt(r.eval.own_loss) << " CD " << fmt(r.eval.chamfer) << " HD " << fmt(r.eval.hausdorff)
                << " F " << fmt(r.eval.fscore, 3);
    std::cerr << " (" << fmt(r.seconds, 3) << " s)\n";
  };
  if (o.resume) {
    const PointsCheckpointInfo info = read_points_checkpoint(checkpoint_path);
    for (const auto& r : info.history) on_epoch(r);
    std::cerr << "vc3d-points: resuming at epoch " << info.epoch << " (view " << info.next_view << " of its order)\n";
  }
  logging = true;
  PointsRunResult result;
  result.history = train_image_to_points(model, train, eval_clean.images, eval_target.points, eval_clean.points,
                                         o.train, on_epoch, TrainCheckpoint{checkpoint_path, o.checkpoint_every, o.resume});
  result.final_eval = result.history.back().eval;

  // Predictions of grid_views evaluation views spread over the evaluation set.
  const torch::Tensor pred = predict(model, eval_clean.images);
  const int64_t K = eval_clean.images.size(0);
  const int G = static_cast<int>(std::min<int64_t>(o.grid_views, K));
  const double focal = read_focal(o.data_dir);
  const int C = 128;
  std::vector<cv::Mat> rows;
  for (int g = 0; g < G; ++g) {
    const int64_t k = (g * K) / std::max(G, 1);
    const std::string name = std::to_string(eval_clean.cube[k].item<int64_t>()) + "_" +
                             std::to_string(eval_clean.view[k].item<int64_t>());
    for (const auto& [suffix, cloud] : {std::pair<std::string, torch::Tensor>{"pred", pred[k]},
                                        std::pair<std::string, torch::Tensor>{"gt", eval_target.points[k]}}) {
      geometry::PointCloud pc;
      const torch::Tensor d = cloud.to(torch::kDouble).contiguous();
      pc.points = Eigen::Map<const geometry::Points>(d.data_ptr<double>(), d.size(0), 3);
      geometry::write_ply_points(out / "predictions" / (name + "_" + suffix + ".ply"), pc,
                                 geometry::PlyWriteOptions{true, true});
    }
    const torch::Tensor hwc = (eval_clean.images[k].permute({1, 2, 0}) * 255).clamp(0, 255).to(torch::kUInt8).contiguous();
    cv::Mat rgb(S, S, CV_8UC3, hwc.data_ptr<uint8_t>()), bgr, input;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::resize(bgr, input, cv::Size(C, C), 0, 0, cv::INTER_NEAREST);
    cv::Mat row;
    cv::hconcat(std::vector<cv::Mat>{input, draw_cloud(eval_target.points[k], focal, C, cv::Vec3b(255, 200, 120)),
                                     draw_cloud(pred[k], focal, C, cv::Vec3b(80, 170, 255))},
                row);
    rows.push_back(row);
  }
  if (!rows.empty()) {
    cv::Mat grid;
    cv::vconcat(rows, grid);
    write_atomically(out / "predictions.png", [&](const std::filesystem::path& tmp) {
      if (!cv::imwrite(tmp.string(), grid)) throw std::runtime_error("cannot write " + tmp.string());
    });
  }
  result.seconds = seconds_since(start);
  nlohmann::json metrics = {{"variant", o.variant}, {"loss", o.train.loss}, {"eval", to_json(result.final_eval)},
                            {"seconds", result.seconds}, {"train_cubes", train_cubes}, {"eval_cubes", eval_cubes},
                            {"fscore_threshold", o.train.fscore_threshold}};
  write_text_atomically(out / "metrics.json", metrics.dump(1));
  return result;
}

void run_points_experiment(const PointsRunOptions& base, int baseline_steps, const std::filesystem::path& out) {
  const auto start = Clock::now();
  if (baseline_steps < 0)
    throw std::invalid_argument("baseline.steps is " + std::to_string(baseline_steps) + "; expected >= 0");
  struct Run {
    std::string variant, loss;
    PointsRunResult result;
  };
  std::vector<Run> runs;
  for (const std::string variant : {"clean", "noisy"})
    for (const std::string loss : {"chamfer", "hausdorff"}) {
      PointsRunOptions o = base;
      o.variant = variant;
      o.train.loss = loss;
      runs.push_back({variant, loss, run_points_training(o, out / (variant + "_" + loss))});
    }
  // Mean-shape baselines from the clean training clouds, evaluated like the models.
  const auto [train_cubes, eval_cubes] = split_cubes(list_cubes(base.data_dir, "clean"), base.split);
  const int S = base.model.image_size;
  const CubeSamples train = load_cube_samples(base.data_dir, "clean", train_cubes, S);
  const CubeSamples eval = load_cube_samples(base.data_dir, "clean", eval_cubes, S);
  const MeanShape mean = mean_shape_baseline(train.points, base.model.num_points, baseline_steps, base.train.seed);
  const int64_t K = eval.points.size(0);
  auto baseline_metrics = [&](const torch::Tensor& cloud) {
    const torch::Tensor pred = cloud.unsqueeze(0).expand({K, cloud.size(0), 3}).contiguous();
    EvalMetrics m = evaluate_predictions(pred, eval.points, eval.points, "chamfer", base.train.fscore_threshold);
    return m;
  };
  const EvalMetrics pooled = baseline_metrics(mean.pooled), fitted = baseline_metrics(mean.fitted);
  const EvalMetrics* cd_clean = &runs[0].result.final_eval;

  nlohmann::json table = nlohmann::json::array();
  std::ostringstream md;
  md << "# Single image to point cloud: four trainings and the mean-shape baseline\n\n"
     << "Evaluation on " << eval_cubes.size() << " held-out cubes (" << K << " views); every metric except the "
     << "own-loss column is against the clean ground truth. CD: squared Chamfer (chamfer_distance), HD: Hausdorff, "
     << "F: F-score at " << base.train.fscore_threshold << " scene units.\n\n"
     << "| model | training targets | training loss | own loss (eval) | CD | HD | F | CD / CD of clean-CD model | time (s) |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const Run& r : runs) {
    const EvalMetrics& m = r.result.final_eval;
    md << "| " << r.variant << "_" << r.loss << " | " << r.variant << " | " << r.loss << " | " << fmt(m.own_loss) << " | "
       << fmt(m.chamfer) << " | " << fmt(m.hausdorff) << " | " << fmt(m.fscore, 3) << " | "
       << fmt(m.chamfer / cd_clean->chamfer, 3) << " | " << fmt(r.result.seconds, 4) << " |\n";
    table.push_back({{"model", r.variant + "_" + r.loss}, {"variant", r.variant}, {"loss", r.loss},
                     {"eval", to_json(m)}, {"seconds", r.result.seconds}});
  }
  for (const auto& [name, m] : {std::pair<std::string, EvalMetrics>{"mean_shape_pooled", pooled},
                                std::pair<std::string, EvalMetrics>{"mean_shape_fitted", fitted}}) {
    md << "| " << name << " | clean | - | " << fmt(m.chamfer) << " (CD) | " << fmt(m.chamfer) << " | "
       << fmt(m.hausdorff) << " | " << fmt(m.fscore, 3) << " | " << fmt(m.chamfer / cd_clean->chamfer, 3) << " | - |\n";
    table.push_back({{"model", name}, {"variant", "clean"}, {"loss", "none"}, {"eval", to_json(m)}});
  }
  const double ratio_fitted = fitted.chamfer / cd_clean->chamfer, ratio_pooled = pooled.chamfer / cd_clean->chamfer;
  md << "\nThe clean CD model's evaluation Chamfer is " << fmt(ratio_fitted, 3)
     << "x lower than the fitted mean shape's and " << fmt(ratio_pooled, 3)
     << "x lower than the pooled mean cloud's (target: at least 5x).\n";
  const double total = seconds_since(start);
  md << "\nTotal experiment time: " << fmt(total, 4) << " s on " << torch::get_num_threads() << " threads.\n";
  write_text_atomically(out / "table.md", md.str());
  write_text_atomically(out / "table.json",
                        nlohmann::json{{"rows", table}, {"seconds", total}, {"threads", torch::get_num_threads()},
                                       {"cd_ratio_fitted_mean_shape", ratio_fitted},
                                       {"cd_ratio_pooled_mean_shape", ratio_pooled}}
                            .dump(1));

  // analysis.md: the measurements behind "why is HD less used in practice?".
  auto mean_grad = [](const std::vector<EpochRecord>& h) {
    double s = 0;
    for (const auto& r : h) s += r.grad_fraction;
    return s / h.size();
  };
  auto at_fraction = [](const std::vector<EpochRecord>& h, double f) {
    const std::size_t i = std::min(h.size() - 1, static_cast<std::size_t>(std::ceil(f * h.size())) - 1);
    return h[i];
  };
  std::ostringstream an;
  an << "# Why is the Hausdorff loss less used in practice? Measurements\n\n"
     << "All numbers come from this experiment's runs (see table.md and each run's history.csv).\n\n"
     << "## 1. How many predicted points receive a gradient\n\n"
     << "Mean over all training steps of the fraction of the " << base.model.num_points
     << " predicted points whose loss gradient is non-zero:\n\n| model | fraction of points with a gradient |\n|---|---|\n";
  for (const Run& r : runs)
    an << "| " << r.variant << "_" << r.loss << " | " << fmt(mean_grad(r.result.history), 4) << " |\n";
  an << "\nThe Hausdorff loss is a max over one pair: per cloud and step, at most one predicted point (the farthest "
        "one, or the nearest to the farthest ground-truth point) is moved, i.e. at most 1/"
     << base.model.num_points << " of the points; Chamfer moves every predicted point each step.\n\n"
     << "## 2. Convergence (evaluation Chamfer against clean ground truth)\n\n"
     << "| model | after 25% of epochs | after 50% | after 100% |\n|---|---|---|---|\n";
  for (const Run& r : runs)
    an << "| " << r.variant << "_" << r.loss << " | " << fmt(at_fraction(r.result.history, 0.25).eval.chamfer) << " | "
       << fmt(at_fraction(r.result.history, 0.5).eval.chamfer) << " | " << fmt(r.result.history.back().eval.chamfer)
       << " |\n";
  an << "\n## 3. Sensitivity to the noisy set's outliers\n\n"
     << "Evaluation metrics against the clean ground truth when trained on noisy instead of clean targets "
        "(ratio noisy / clean; 1 means no degradation):\n\n| loss | CD ratio | HD ratio | F clean -> noisy |\n|---|---|---|---|\n";
  for (int l = 0; l < 2; ++l) {
    const EvalMetrics& c = runs[l].result.final_eval;
    const EvalMetrics& n = runs[2 + l].result.final_eval;
    an << "| " << runs[l].loss << " | " << fmt(n.chamfer / c.chamfer, 3) << " | " << fmt(n.hausdorff / c.hausdorff, 3)
       << " | " << fmt(c.fscore, 3) << " -> " << fmt(n.fscore, 3) << " |\n";
  }
  const EvalMetrics& hd_clean = runs[1].result.final_eval;
  an << "\n## 4. Reading\n\n"
     << "- On clean data the HD-trained model's evaluation Chamfer is " << fmt(hd_clean.chamfer / cd_clean->chamfer, 3)
     << "x that of the CD-trained model, and its own metric (HD) is " << fmt(hd_clean.hausdorff, 4)
     << " against the CD model's " << fmt(cd_clean->hausdorff, 4) << ".\n"
     << "- Training with HD on noisy targets changes the evaluation HD by a factor "
     << fmt(runs[3].result.final_eval.hausdorff / hd_clean.hausdorff, 3) << " and CD by "
     << fmt(runs[3].result.final_eval.chamfer / hd_clean.chamfer, 3)
     << "; for CD training the factors are " << fmt(runs[2].result.final_eval.hausdorff / cd_clean->hausdorff, 3)
     << " and " << fmt(runs[2].result.final_eval.chamfer / cd_clean->chamfer, 3) << ".\n"
     << "- The Hausdorff loss is decided by a single worst point of either cloud, so an outlier in the target "
        "(the noisy set has " << "outliers by construction) sets the loss and receives all of the gradient, while the "
        "rest of the prediction gets none; Chamfer averages over all points, so its gradient is dense and its value "
        "robust to a few outliers. That sparse, outlier-driven gradient is why HD is mostly used as an evaluation "
        "metric (worst-case error) rather than as a training loss.\n";
  write_text_atomically(out / "analysis.md", an.str());
}

}  // namespace vc3d::learning
