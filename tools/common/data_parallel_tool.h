#pragma once
// What the training tools (vc3d-nerf train, vc3d-points train) share to run data-parallel
// (vc3d/learning/data_parallel.h): the --nproc and --dist-timeout options, the local launch of
// N ranks, and joining the job that PyTorch's launch variables describe (torchrun, Slurm, or the
// local launcher). Rank 0 alone claims the output folder and writes; the others only train.

#include <optional>

#include <CLI/CLI.hpp>

#include "vc3d/learning/data_parallel.h"

namespace vc3d::tools {

/// The data-parallel options of a training tool.
struct DataParallelOptions {
  int nproc = 1;                 // --nproc N: start N ranks on this machine (1: this process)
  double timeout_seconds = 300;  // --dist-timeout S: a rank silent this long fails the job
};

/// Adds --nproc and --dist-timeout to `app` (a training subcommand).
void add_data_parallel_options(CLI::App& app, DataParallelOptions& options);

/// With --nproc N > 1 in a process that is not itself a rank: runs this executable's command line
/// (argv without --nproc, each rank with --threads cores / N unless given) as ranks 0 .. N-1 on
/// this machine, waits for them, prints one line when one failed, and returns the exit code for
/// the tool (0, or the first failed rank's). Otherwise std::nullopt: the caller trains itself.
std::optional<int> launch_ranks_if_requested(const DataParallelOptions& options, int argc,
                                             char** argv);

/// Joins the job of the launch variables (a world of one when none are set) with the timeout of
/// `options`. Throws UsageError for bad launch variables, std::runtime_error (DistributedError)
/// when the rendezvous fails.
learning::ProcessGroup join_process_group(const DataParallelOptions& options);

}  // namespace vc3d::tools
