#pragma once
// Data-parallel training over processes with libtorch's distributed engine (c10d: a TCPStore for
// the rendezvous and ProcessGroupGloo for the collectives, the engine under PyTorch's
// DistributedDataParallel). Every rank holds a full copy of the model, trains on its share of the
// global batch, and averages the gradients with an all-reduce before the optimiser step, so the
// ranks' parameters stay identical and the run optimises the same objective as one process on the
// whole batch (Goyal et al., "Accurate, Large Minibatch SGD", 2017, section 2).
//
// Launch follows PyTorch's convention (what torchrun and Slurm scripts set): MASTER_ADDR,
// MASTER_PORT, RANK, WORLD_SIZE, LOCAL_RANK. Without RANK and WORLD_SIZE the group is a world of
// one and touches no socket. The c10d and Gloo headers stay in data_parallel.cpp.
//
// Every collective must be called by every rank in the same order with tensors of the same
// shapes and dtypes (checked on the first call of each kind); a rank that dies or stops answering
// makes the others throw DistributedError within ProcessGroupOptions::timeout_seconds.

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <torch/types.h>

namespace torch::nn {
class BatchNorm2dImpl;  // <torch/nn/modules/batchnorm.h>
}

namespace vc3d::learning {

/// Where this process stands in a job, as the launch environment says.
struct LaunchEnv {
  int rank = 0;             // RANK, 0 .. world_size - 1
  int world_size = 1;       // WORLD_SIZE, >= 1
  int local_rank = 0;       // LOCAL_RANK: rank on this machine (absent: 0)
  std::string master_addr;  // MASTER_ADDR: host of rank 0's store (needed when world_size > 1)
  int master_port = 0;      // MASTER_PORT, 1 .. 65535 (needed when world_size > 1)
};

/// Reads the launch variables from `env` (name -> value; absent names are unset). Neither RANK nor
/// WORLD_SIZE set: a world of one. Throws std::invalid_argument naming the variable, its value and
/// what was expected: one of RANK / WORLD_SIZE without the other, a non-integer, RANK outside
/// [0, WORLD_SIZE), LOCAL_RANK < 0, and for WORLD_SIZE > 1 a missing MASTER_ADDR or a
/// MASTER_PORT outside 1..65535.
LaunchEnv parse_launch_env(const std::map<std::string, std::string>& env);

/// parse_launch_env() of this process's environment.
LaunchEnv launch_env_from_environment();

/// A collective failed: a rank exited, hung past the timeout, or the ranks disagree on what they
/// exchange. The message names this rank, the world size, the operation and the timeout.
struct DistributedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// How the group talks.
struct ProcessGroupOptions {
  double timeout_seconds = 300;           // rendezvous and every collective fail after this (> 0)
  std::int64_t bucket_bytes = 25 << 20;   // gradients are all-reduced in flat buckets of at most
                                          // this size (PyTorch DDP's default, 25 MiB), > 0
  int gloo_threads = 2;                   // Gloo's worker threads (buckets in flight at once), >= 1
};

/// Throws std::invalid_argument naming the first field out of range.
void validate(const ProcessGroupOptions& options);

/// What one average_gradients() call moved.
struct AllReduceStats {
  std::int64_t bytes = 0;  // payload all-reduced by this rank (sum of the buckets' sizes)
  int buckets = 0;         // all-reduce calls issued
  double seconds = 0;      // wall time of the call (flatten, all-reduce, divide, copy back)
};

/// This rank's slice of a global batch of `global` items: items [begin, begin + count) of the
/// batch drawn for the step. The first global % world ranks take one item more. `loss_scale`
/// (count * world / global) weighs the rank's mean loss so that the average over the ranks of the
/// scaled means is the mean over the whole batch, also when the shares differ.
struct BatchShare {
  std::int64_t begin = 0;
  std::int64_t count = 0;
  double loss_scale = 1;
};

/// Throws std::invalid_argument unless global >= world >= 1 and 0 <= rank < world.
BatchShare batch_share(std::int64_t global, int rank, int world);

/// Reductions of all_reduce().
enum class ReduceOp { sum, max, min };

/// A process group: this rank's handle on the job. A class because it holds the connections.
/// Not copyable; movable. Collectives return when done and are not thread-safe (one caller at a
/// time); they wait by polling, yielding the core, for up to 50 ms, then block (a blocking wait
/// lets a virtual machine's core idle and go cold: docs/distributed.md).
class ProcessGroup {
 public:
  /// A world of one: every collective returns at once, averaging and broadcasting change nothing.
  ProcessGroup();
  /// Joins the job `env` describes (world_size > 1: rank 0 serves the TCPStore at
  /// master_addr:master_port and waits for the others up to the timeout). Throws
  /// std::invalid_argument for bad options, DistributedError when the rendezvous fails (address
  /// unreachable, port taken, a rank missing past the timeout) or when vc3d was built without
  /// c10d's Gloo backend (libgloo-dev) and world_size > 1.
  explicit ProcessGroup(const LaunchEnv& env, const ProcessGroupOptions& options = {});
  /// ProcessGroup(launch_env_from_environment(), options).
  static ProcessGroup from_environment(const ProcessGroupOptions& options = {});
  ~ProcessGroup();
  ProcessGroup(ProcessGroup&&) noexcept;
  ProcessGroup& operator=(ProcessGroup&&) noexcept;
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const;
  int world_size() const;
  int local_rank() const;
  /// True when world_size() > 1.
  bool distributed() const;
  /// True on rank 0, the rank that writes checkpoints, logs and outputs.
  bool is_root() const;
  const ProcessGroupOptions& options() const;

  /// Replaces the gradient of every parameter that requires one by the mean over the ranks
  /// (sum / world_size), in flat buckets of options().bucket_bytes (consecutive parameters of
  /// one dtype; a larger one alone, in place), all in flight at once. A parameter without a gradient on this rank takes part with zeros (and gets a
  /// zero gradient), so ranks whose graphs skipped a parameter stay in step. Float and double
  /// parameters. Throws DistributedError when the ranks' parameter lists differ (checked on the
  /// first call) or a rank fails. World of one: nothing moves, bytes = 0.
  AllReduceStats average_gradients(const std::vector<torch::Tensor>& parameters);

  /// Overwrites every tensor (in place, under NoGradGuard) with rank `root`'s values: parameters
  /// and optimiser state at start and on resume, the occupancy grid after its refresh. Any dtype
  /// (bool travels as uint8), any strides. Throws DistributedError when the ranks' tensor counts
  /// or element counts differ, std::invalid_argument for a root outside the world.
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);

  /// Reduces `tensor` (any shape, float/double/int64/int32) over the ranks in place.
  void all_reduce(const torch::Tensor& tensor, ReduceOp op = ReduceOp::sum);

  /// True on every rank when `flag` is true on any (a signal seen by one rank stops all at the
  /// same step).
  bool any(bool flag);

  /// Returns once every rank has called it (or throws DistributedError after the timeout).
  void barrier();

  /// Totals of every average_gradients() call so far.
  AllReduceStats gradient_totals() const;
  /// Number of average_gradients() calls so far.
  std::int64_t gradient_steps() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Whether this build has c10d's Gloo backend (false: only a world of one works).
bool distributed_backend_available();

/// Batch normalisation of `input` (N, C, H, W) with the statistics of the global batch (PyTorch's
/// SyncBatchNorm; Ioffe and Szegedy 2015, eq. in algorithm 1): the per-channel sum and element
/// count, then the sum of squared deviations from the global mean, are summed over the ranks, so
/// every rank normalises as one process on the whole batch would, and `bn`'s running mean,
/// running variance (unbiased) and num_batches_tracked are updated as BatchNorm2d updates them,
/// identically on every rank. Differentiable in `input`, `bn->weight` and `bn->bias`: the
/// backward sums the statistics' gradients over the ranks, so after average_gradients() the
/// parameters' gradients are those of the whole batch (the rank's loss weighted by its
/// BatchShare::loss_scale). Every rank must call it for the same layers in the same order.
/// A world of one, or `bn` in eval mode: bn.forward(input). Throws c10::Error for a
/// non-4-D input or a `bn` without affine parameters or running statistics.
torch::Tensor sync_batch_norm(ProcessGroup& group, torch::nn::BatchNorm2dImpl& bn,
                              const torch::Tensor& input);

}  // namespace vc3d::learning
