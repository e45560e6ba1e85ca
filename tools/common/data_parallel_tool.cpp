// The training tools' data-parallel options, local launch and process group (data_parallel_tool.h).
#include "data_parallel_tool.h"

#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "tool_main.h"
#include "vc3d/learning/local_launch.h"

namespace vc3d::tools {

void add_data_parallel_options(CLI::App& app, DataParallelOptions& options) {
  app.add_option("--nproc", options.nproc,
                 "Train data-parallel on N processes of this machine, the cores split between "
                 "them (torchrun-style MASTER_ADDR/MASTER_PORT/RANK/WORLD_SIZE also work)")
      ->check(integer_range(1, 1024));
  app.add_option("--dist-timeout", options.timeout_seconds,
                 "Seconds after which a rank that stopped answering fails the others")
      ->check(number_range(1, 86400));
}

std::optional<int> launch_ranks_if_requested(const DataParallelOptions& options, int argc,
                                             char** argv) {
  if (options.nproc <= 1 || learning::launched_as_rank()) return std::nullopt;
  learning::LocalLaunchOptions launch;
  launch.nproc = options.nproc;
  const learning::LocalLaunchResult result =
      learning::launch_local_ranks(learning::arguments_without(argc, argv, "--nproc"), launch);
  if (result.exit_code != 0) {
    const std::string tool = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : "vc3d";
    std::cerr << tool << ": " << result.message << "\n";
  }
  return result.exit_code;
}

learning::ProcessGroup join_process_group(const DataParallelOptions& options) {
  learning::LaunchEnv env;
  try {
    env = learning::launch_env_from_environment();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  learning::ProcessGroupOptions group;
  group.timeout_seconds = options.timeout_seconds;
  return learning::ProcessGroup(env, group);
}

}  // namespace vc3d::tools
