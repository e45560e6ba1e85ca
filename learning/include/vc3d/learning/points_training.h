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
#include "vc3d/learning/data_parallel.h"
#include "vc3d/learning/image_to_points.h"

namespace vc3d::learning {

/// Which cubes train and which evaluate; never a cube in both.
struct SplitOptions {
  int train_cubes = 80;        // cubes used for training
  int eval_cubes = 20;         // cubes used for evaluation (disjoint from the training cubes)
  std::uint64_t seed = 0;      // shuffles the cube list before the split
};

/// The training loss of ImageToPoints.
enum class PointsLoss {
  chamfer,    // squared Chamfer distance (chamfer_distance)
  hausdorff,  // Hausdorff distance (hausdorff_distance)
};
/// "chamfer" or "hausdorff".
std::string to_string(PointsLoss loss);
/// The loss named `name`; throws std::invalid_argument listing the valid names.
PointsLoss parse_points_loss(const std::string& name);

/// The training recipe; validated by train_image_to_points().
struct TrainOptions {
  PointsLoss loss = PointsLoss::chamfer;  // training loss
  int epochs = 40;                 // passes over the training views
  int batch_size = 32;             // views per step (the global batch, over all processes)
  double learning_rate = 1e-3;     // Adam
  double lr_decay = 0.3;           // learning rate multiplied by this at 60% and 85% of the epochs
  std::uint64_t seed = 0;          // initialisation and batch order
  double fscore_threshold = 0.05;  // F-score threshold, scene units
  int eval_every = 1;              // epochs between evaluations (the first and last always)
};

/// How train_image_to_points() shares its work with other processes (data-parallel training,
/// vc3d/learning/data_parallel.h). The default is one process: every hook is empty and nothing
/// changes.
///
/// With world_size > 1, every process runs the same loop on the same data and options:
/// - the model is initialised from TrainOptions::seed on every process, then `synchronize` is
///   called once with every parameter and buffer (after a resume too), so a broadcast from rank
///   0 makes the processes start equal;
/// - every process draws the batch one process would (the epoch's permutation from the seeded
///   generator, which advances alike everywhere) and trains on its batch_share() of it, its loss
///   weighted by the share's loss_scale; with `group` set the encoder's batch norms use the
///   statistics of the whole batch (ImageToPoints::set_process_group). So N processes train the
///   model one process trains, up to float rounding, and a checkpoint resumes with any number of
///   processes. A batch with fewer views than processes is skipped (one process would train it);
/// - `after_backward` is called after every backward pass and before the optimiser step with the
///   parameters, whose gradients it should average over the processes (all-reduce / world_size);
/// - `any` (when set) turns each process's stop request (a signal) into one decision, so that
///   every process stops after the same step; only a process with writes_outputs set writes
///   checkpoints; the others still evaluate and call on_epoch (the metrics are the same on every
///   process once the parameters agree).
struct ParallelHooks {
  int rank = 0;               // this process, in [0, world_size)
  int world_size = 1;         // processes sharing the global batch, >= 1
  bool writes_outputs = true; // whether this process writes checkpoints (rank 0 in practice)
  std::function<void(const std::vector<torch::Tensor>& parameters)> after_backward;  // gradient all-reduce
  std::function<void(const std::vector<torch::Tensor>& tensors)> synchronize;        // broadcast at start/resume
  std::function<bool(bool stop)> any;  // true on every process when any passes true
  ProcessGroup* group = nullptr;       // batch norms over the global batch (not owned)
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
/// CD, HD and F are those of chamfer_distance(), hausdorff_distance() and f_score() (means over
/// the views). Throws std::invalid_argument for a threshold that is not finite and > 0.
EvalMetrics evaluate_predictions(const torch::Tensor& pred, const torch::Tensor& target,
                                 const torch::Tensor& clean, PointsLoss loss,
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
/// `parallel` shares the work with other processes (ParallelHooks; the default is one process).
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
    const TrainCheckpoint& checkpoint = {}, const ParallelHooks& parallel = {});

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

/// Everything one training run needs.
struct PointsRunOptions {
  std::filesystem::path data_dir;                // the cube dataset (DIR/{clean,noisy}/..., DIR/meta.json)
  CubeVariant variant = CubeVariant::clean;      // the training targets
  SplitOptions split;
  ImageToPointsOptions model;
  TrainOptions train;
  int checkpoint_every = 10;        // epochs between checkpoints (the last epoch always), >= 1
  bool resume = false;              // continue from the checkpoint (train_image_to_points)
};

/// Checks every option and that the data set at data_dir can make the split, reading no more
/// than its folder names and meta.json: what run_points_training() checks before it trains.
/// Throws std::invalid_argument for a bad option, vc3d::InputError for a missing data set or a
/// missing or corrupt meta.json, or when the training's estimated memory (estimate_points_memory,
/// points_memory.h) exceeds the available memory.
void validate(const PointsRunOptions& options);

/// What one training run returns: the history, the final model's predictions on the
/// evaluation views and what they are compared with.
struct PointsRunResult {
  std::vector<EpochRecord> history;
  EvalMetrics final_eval;          // history.back().eval
  std::vector<int> train_cubes;    // the split
  std::vector<int> eval_cubes;
  CubeSamples eval;                // the evaluation views: images, clean clouds, cube and view ids (K)
  torch::Tensor eval_target;       // (K, P, 3) the variant's evaluation clouds
  torch::Tensor predictions;       // (K, P', 3) the trained model's clouds of the evaluation views
  CubeDatasetMeta meta;            // the data set's meta.json (the cameras' focal length)
  double seconds = 0;              // wall time of the run
};

/// Loads the split of `options.data_dir`, trains one model (train_image_to_points, checkpoints
/// at `checkpoint` every checkpoint_every epochs when not empty, resumed from it when
/// options.resume) and predicts the evaluation views. `on_epoch` sees every epoch (a resumed
/// run's earlier ones are in the result's history, not replayed). Throws like validate() and
/// train_image_to_points().
PointsRunResult run_points_training(const PointsRunOptions& options, const std::filesystem::path& checkpoint = {},
                                    const std::function<void(const EpochRecord&)>& on_epoch = {},
                                    const ParallelHooks& parallel = {});

/// One training of the experiment.
struct PointsExperimentRun {
  CubeVariant variant = CubeVariant::clean;
  PointsLoss loss = PointsLoss::chamfer;
  PointsRunResult result;
};
/// "<variant>_<loss>", e.g. "noisy_hausdorff": the run's name in tables and folders.
std::string run_name(CubeVariant variant, PointsLoss loss);

/// The four-way experiment: chamfer/hausdorff x clean/noisy and the mean-shape baselines.
struct PointsExperiment {
  std::vector<PointsExperimentRun> runs;  // clean_chamfer, clean_hausdorff, noisy_chamfer, noisy_hausdorff
  EvalMetrics mean_shape_pooled;          // MeanShape::pooled on the evaluation views (against clean)
  EvalMetrics mean_shape_fitted;          // MeanShape::fitted, likewise
  double seconds = 0;                     // wall time of the whole experiment
};
/// The experiment's run of `variant` and `loss`; throws std::out_of_range when it has none.
const PointsExperimentRun& find_run(const PointsExperiment& experiment, CubeVariant variant, PointsLoss loss);

/// Runs the four trainings of `base` (variant and loss replaced), each checkpointed at
/// checkpoint_for(run name) when that function is given, and the mean-shape baselines (clean
/// training clouds, `baseline_steps` Adam steps). `on_epoch(run name, record)` follows each
/// training, `on_run` sees each finished run. `parallel` trains every run data-parallel, as
/// run_points_training does (every process calls this; give the callbacks on rank 0 only).
/// With base.resume (an interrupted experiment continued), each run whose checkpoint exists
/// continues from it: a finished run's last checkpoint restores its model and history without a
/// training step (its result is the same, except `seconds`, the time of the restore), the
/// interrupted run continues where it stopped, and runs without a checkpoint start afresh; every
/// process then needs checkpoint_for and sees the same files. A SIGINT/SIGTERM during a training
/// throws vc3d::Interrupted after saving that run's checkpoint (train_image_to_points).
/// Throws std::invalid_argument for bad options.
PointsExperiment run_points_experiment(
    const PointsRunOptions& base, int baseline_steps,
    const std::function<std::filesystem::path(const std::string& run)>& checkpoint_for = {},
    const std::function<void(const std::string& run, const EpochRecord&)>& on_epoch = {},
    const std::function<void(const PointsExperimentRun&)>& on_run = {}, const ParallelHooks& parallel = {});

}  // namespace vc3d::learning
