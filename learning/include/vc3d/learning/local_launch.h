#pragma once
// The local launcher behind the tools' `--nproc N`: starts N copies of an executable on this
// machine as the ranks of one data-parallel job (data_parallel.h), with PyTorch's launch
// variables set as torchrun sets them, and splits the cores between them.
//
// Each rank gets MASTER_ADDR (127.0.0.1 by default), MASTER_PORT (a free port), RANK,
// LOCAL_RANK, WORLD_SIZE = LOCAL_WORLD_SIZE = N and OMP_NUM_THREADS = its thread share, and its
// own process group (so a terminal's Ctrl-C reaches the launcher alone, which forwards SIGINT and
// SIGTERM to every rank once; a rank whose launcher dies gets SIGTERM). When a rank fails (a
// non-zero exit or a signal), the others get SIGTERM and, after a grace period, SIGKILL.
// POSIX (Linux) only.

#include <filesystem>
#include <string>
#include <vector>

namespace vc3d::learning {

/// How launch_local_ranks() starts the ranks.
struct LocalLaunchOptions {
  int nproc = 2;                      // ranks to start, 1 .. 1024
  int threads_per_rank = 0;           // 0: hardware threads / nproc, at least 1
  std::filesystem::path executable;   // empty: this process's own executable (/proc/self/exe)
  std::string master_addr = "127.0.0.1";  // where rank 0 serves the store
  int master_port = 0;                // 0: a free port on master_addr, chosen here
  std::string threads_flag = "--threads";  // appended as `<flag> <threads>` to the ranks' arguments
                                           // unless they hold it already (empty: not appended)
  double grace_seconds = 10;          // after a rank fails, how long the others get before SIGKILL
};

/// Throws std::invalid_argument naming the first field out of range.
void validate(const LocalLaunchOptions& options);

/// How the ranks ended.
struct LocalLaunchResult {
  int exit_code = 0;                // 0 when every rank exited 0; else the first failure's code
                                    // (128 + signal for a rank killed by a signal)
  int failed_rank = -1;             // the first rank that failed, -1 when none
  std::vector<int> rank_exit_codes; // per rank, same convention as exit_code
  std::string message;              // one line naming the failed rank and how it ended; empty: none
  double seconds = 0;               // wall time from the first start to the last exit
};

/// Runs `args` (argv without argv[0]) as ranks 0 .. nproc - 1 of one job and waits for all of
/// them. Throws std::invalid_argument for bad options, std::runtime_error when a process cannot
/// be started (all that were started are then killed).
LocalLaunchResult launch_local_ranks(const std::vector<std::string>& args,
                                     const LocalLaunchOptions& options);

/// argv[1 .. argc) without the option `name` and its value (`name V` and `name=V` forms): the
/// arguments a tool passes to its ranks after reading `--nproc`.
std::vector<std::string> arguments_without(int argc, const char* const* argv,
                                           const std::string& name);

/// Whether this process was started as a rank (RANK or WORLD_SIZE set): a tool then ignores its
/// own --nproc.
bool launched_as_rank();

/// A TCP port that is free on `address` now (bound to port 0, read back, closed). Throws
/// std::runtime_error when no socket can be bound there.
int free_tcp_port(const std::string& address = "127.0.0.1");

}  // namespace vc3d::learning
