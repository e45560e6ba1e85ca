#pragma once
// Training and evaluation of ImageToPoints on the cube dataset (the course's Problem 2), the
// mean-shape baseline, and the four-way experiment (Chamfer / Hausdorff x clean / noisy).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <torch/types.h>

#include "vc3d/learning/cube_dataset.h"
#include "vc3d/learning/image_to_points.h"

namespace vc3d::learning {

/// Which cubes train and which evaluate; never a cube in both.
struct SplitOptions {
  int train_cubes = 80;        // cubes used for training
  int eval_cubes = 20;         // cubes used for evaluation (disjoint from the training cubes)
  std::uint64_t seed = 0;      // shuffles the cube list before the split
};

/// The training recipe; validated by train_image_to_points().
struct TrainOptions {
  std::string loss = "chamfer";    // "chamfer" (squared, chamfer_distance) or "hausdorff"
  int epochs = 40;                 // passes over the training views
  int batch_size = 32;             // views per step
  double learning_rate = 1e-3;     // Adam
  double lr_decay = 0.3;           // learning rate multiplied by this at 60% and 85% of the epochs
  std::uint64_t seed = 0;          // initialisation and batch order
  double fscore_threshold = 0.05;  // F-score threshold, scene units
  int eval_every = 1;              // epochs between evaluations (the first and last always)
};

/// Metrics on an evaluation set (means over its views).
struct EvalMetrics {
  double own_loss = 0;  // the training loss against the variant's own targets
  double chamfer = 0;   // squared Chamfer against the clean ground truth
  double hausdorff = 0; // Hausdorff against the clean ground truth
  double fscore = 0;    // F-score at TrainOptions::fscore_threshold against the clean ground truth
};

/// One epoch of training.
struct EpochRecord {
  int epoch = 0;
  double train_loss = 0;         // mean training loss over the epoch's steps
  double grad_fraction = 0;      // mean fraction of predicted points with a non-zero gradient
  EvalMetrics eval;              // after the epoch (carried over from the last evaluation)
  bool evaluated = false;        // whether `eval` was measured after this epoch
  double seconds = 0;            // wall time of the epoch (training + evaluation)
};

/// Splits `cubes` (shuffled by options.seed) into (train, eval). Throws std::invalid_argument
/// when there are fewer than train_cubes + eval_cubes cubes or either count is < 1.
std::pair<std::vector<int>, std::vector<int>> split_cubes(const std::vector<int>& cubes,
                                                          const SplitOptions& options);

/// Predicts clouds for all images in batches, eval mode, no gradient: (K, P, 3).
torch::Tensor predict(ImageToPoints& model, const torch::Tensor& images, int batch_size = 64);

/// Metrics of predictions (K, P, 3) against `target` (the variant's clouds, for own_loss) and
/// `clean` (K, M, 3).
EvalMetrics evaluate_predictions(const torch::Tensor& pred, const torch::Tensor& target,
                                 const torch::Tensor& clean, const std::string& loss,
                                 double fscore_threshold);

/// Where train_image_to_points() keeps its resumable state.
struct TrainCheckpoint {
  std::filesystem::path path;  // state file (empty: no checkpoints, signals are not caught)
  int every_epochs = 10;       // epochs between writes (the last epoch always), >= 1
  bool resume = false;         // continue from `path` instead of starting afresh
};

/// Trains `model` on `train` (images, the variant's clouds) and evaluates after every epoch on
/// `eval_images` against `eval_target` and `eval_clean`; `on_epoch` is called after each epoch
/// (for logs). Returns the per-epoch history (a resumed run's includes the epochs before it).
///
/// With `checkpoint.path` set, the whole state (model, Adam, epoch and batch reached, the epoch's
/// batch order, running sums, generator state, history) is written atomically every
/// `every_epochs` epochs, and after the current step when SIGINT/SIGTERM arrives
/// (vc3d/common/interrupt.h), which then throws vc3d::Interrupted naming the file. A run resumed
/// from such a file ends with the parameters an uninterrupted one reaches (bit for bit on one
/// thread). The file is also a plain torch::save(model) archive: torch::load(model, path) works.
/// Throws std::invalid_argument for a bad option or mismatched sample counts, vc3d::InputError
/// for a checkpoint that is missing, corrupt, or written with other options.
std::vector<EpochRecord> train_image_to_points(
    ImageToPoints& model, const CubeSamples& train, const torch::Tensor& eval_images,
    const torch::Tensor& eval_target, const torch::Tensor& eval_clean, const TrainOptions& options,
    const std::function<void(const EpochRecord&)>& on_epoch = {},
    const TrainCheckpoint& checkpoint = {});

/// What a checkpoint of train_image_to_points() holds besides the weights.
struct PointsCheckpointInfo {
  int epoch = 1;                     // the epoch in progress (1-based; epochs + 1 when finished)
  std::int64_t next_view = 0;        // first position in the epoch's batch order not yet trained
  std::vector<EpochRecord> history;  // the finished epochs
};

/// Reads the state of a checkpoint (not the weights). Throws vc3d::InputError naming the file
/// when it is missing or not such a checkpoint.
PointsCheckpointInfo read_points_checkpoint(const std::filesystem::path& path);

/// The mean-shape baseline: one cloud for every image. `pooled`: P points drawn from all training
/// clouds pooled together (the mean training cloud as a distribution); `fitted`: that cloud moved
/// by Adam to minimise the mean squared Chamfer distance to the training clouds (`steps` steps).
struct MeanShape {
  torch::Tensor pooled;  // (P, 3)
  torch::Tensor fitted;  // (P, 3)
};
MeanShape mean_shape_baseline(const torch::Tensor& train_points, int num_points, int steps,
                              std::uint64_t seed);

/// Everything one training run of the tool needs.
struct PointsRunOptions {
  std::filesystem::path data_dir;   // the cube dataset (DIR/{clean,noisy}/...)
  std::string variant = "clean";    // "clean" or "noisy": the training targets
  SplitOptions split;
  ImageToPointsOptions model;
  TrainOptions train;
  int checkpoint_every = 10;        // epochs between checkpoints (the last epoch always)
  int grid_views = 6;               // evaluation views in the picture grid and saved as PLY
  bool resume = false;              // continue from <out>/checkpoint.pt (train_image_to_points)
};

/// Checks every option and that the data set at data_dir can make the split, reading no more
/// than its folder names: what run_points_training() checks before it trains. Throws
/// std::invalid_argument for a bad option, vc3d::InputError for a missing data set.
void validate(const PointsRunOptions& options);

/// Summary of one run.
struct PointsRunResult {
  std::vector<EpochRecord> history;
  EvalMetrics final_eval;
  double seconds = 0;
};

/// Trains one model and writes to `out`: history.csv, history.json, checkpoint.pt (atomically,
/// every checkpoint_every epochs and on SIGINT/SIGTERM, see train_image_to_points), predictions/<cube>_<view>_{pred,gt}.ply, predictions.png
/// (input | ground truth | prediction for grid_views evaluation views) and metrics.json.
/// Throws std::invalid_argument for bad options, std::runtime_error for IO failures.
PointsRunResult run_points_training(const PointsRunOptions& options, const std::filesystem::path& out);

/// Runs the four trainings (chamfer/hausdorff x clean/noisy) into out/<variant>_<loss>/, the
/// mean-shape baselines, and writes out/table.md, out/table.json and out/analysis.md.
void run_points_experiment(const PointsRunOptions& options, int baseline_steps,
                           const std::filesystem::path& out);

}  // namespace vc3d::learning
