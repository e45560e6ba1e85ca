// Data parallelism (data_parallel.h, local_launch.h): the launch environment, batch shares, a
// world of one, and real multi-process runs of vc3d_data_parallel_worker started by the local
// launcher: gradient averaging over 2 and 3 ranks equals one process on the whole batch, a
// killed or stalled rank fails the job within the timeout, signals reach every rank.
// data_parallel_env.cmake starts the ranks through the environment alone (as torchrun does).
#include <boost/test/unit_test.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/learning/data_parallel.h"
#include "vc3d/learning/local_launch.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

using Env = std::map<std::string, std::string>;

// Agreement of world N with world 1, relative to the largest parameter (float32 sums in another
// order, 15 steps).
constexpr double kWorldRtol = 1e-5;

const std::string kWorker = std::string(VC3D_BIN_DIR) + "/vc3d_data_parallel_worker";

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() /
           ("vc3d_data_parallel_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Checks that parse_launch_env(env) throws std::invalid_argument mentioning `needle`.
void check_env_error(const Env& env, const std::string& needle) {
  try {
    vl::parse_launch_env(env);
    BOOST_ERROR("no error for a launch environment that should mention " << needle);
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find(needle) != std::string::npos, e.what());
  }
}

vl::LocalLaunchOptions launch(int nproc) {
  vl::LocalLaunchOptions o;
  o.nproc = nproc;
  o.executable = kWorker;
  o.threads_flag = "--threads";
  o.grace_seconds = 5;
  return o;
}

// Trains every model and optimiser of the worker on `nproc` ranks; checks each run against one
// process on the whole batch (the worker's reference, trained in the same process).
void check_against_one_process(int nproc, int batch, const std::filesystem::path& out) {
  const auto result = vl::launch_local_ranks(
      {"train", "--models", "linear,bn,points", "--optimizers", "sgd,adam", "--batch",
       std::to_string(batch), "--out", out.string()},
      launch(nproc));
  BOOST_TEST_REQUIRE(result.exit_code == 0, result.message);
  std::ifstream in(out);
  int runs = 0;
  std::string model, optimizer;
  double worst = 0;
  std::int64_t bytes = 0;
  while (in >> model >> optimizer >> worst >> bytes) {
    ++runs;
    BOOST_TEST(worst <= kWorldRtol, model << "/" << optimizer << " on " << nproc << " ranks, batch "
                                          << batch << ": worst difference " << worst);
    if (model == "linear") BOOST_TEST(bytes == 4 * 21);
    if (model == "bn") BOOST_TEST(bytes == 4 * (54 + 6 + 147));
  }
  BOOST_TEST(runs == 6);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(data_parallel)

BOOST_AUTO_TEST_CASE(launch_env_world_of_one_when_unset) {
  const vl::LaunchEnv env = vl::parse_launch_env({{"MASTER_ADDR", "somewhere"}});
  BOOST_TEST(env.world_size == 1);
  BOOST_TEST(env.rank == 0);
}

BOOST_AUTO_TEST_CASE(launch_env_reads_torchrun_variables) {
  const vl::LaunchEnv env = vl::parse_launch_env({{"MASTER_ADDR", "10.0.0.1"},
                                                  {"MASTER_PORT", "29500"},
                                                  {"RANK", "3"},
                                                  {"WORLD_SIZE", "4"},
                                                  {"LOCAL_RANK", "1"}});
  BOOST_TEST(env.rank == 3);
  BOOST_TEST(env.world_size == 4);
  BOOST_TEST(env.local_rank == 1);
  BOOST_TEST(env.master_addr == "10.0.0.1");
  BOOST_TEST(env.master_port == 29500);
  // WORLD_SIZE=1 needs no master.
  BOOST_TEST(vl::parse_launch_env({{"RANK", "0"}, {"WORLD_SIZE", "1"}}).world_size == 1);
}

BOOST_AUTO_TEST_CASE(launch_env_errors_name_the_variable) {
  const Env master{{"MASTER_ADDR", "127.0.0.1"}, {"MASTER_PORT", "29500"}};
  auto with = [&](Env extra) {
    Env e = master;
    for (auto& [k, v] : extra) e[k] = v;
    return e;
  };
  check_env_error({{"RANK", "0"}}, "WORLD_SIZE is not");
  check_env_error({{"WORLD_SIZE", "2"}}, "RANK is not");
  check_env_error(with({{"RANK", "x"}, {"WORLD_SIZE", "2"}}), "RANK is 'x'");
  check_env_error(with({{"RANK", "2"}, {"WORLD_SIZE", "2"}}), "RANK is '2'; expected an integer from 0 to");
  check_env_error(with({{"RANK", "-1"}, {"WORLD_SIZE", "2"}}), "RANK is '-1'");
  check_env_error(with({{"RANK", "0"}, {"WORLD_SIZE", "0"}}), "WORLD_SIZE is '0'");
  check_env_error(with({{"RANK", "0"}, {"WORLD_SIZE", "2 "}}), "WORLD_SIZE is '2 '");
  check_env_error(with({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"LOCAL_RANK", "-3"}}), "LOCAL_RANK");
  check_env_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "1"}}, "MASTER_ADDR is not set");
  check_env_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}, "MASTER_PORT is not set");
  check_env_error(with({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "70000"}}),
                  "MASTER_PORT is '70000'; expected an integer from 1 to 65535");
}

BOOST_AUTO_TEST_CASE(batch_shares_tile_the_batch_and_weigh_the_mean) {
  torch::manual_seed(0);
  for (const auto& [global, world] : std::vector<std::pair<int, int>>{{12, 1}, {12, 2}, {10, 3}, {7, 7}, {9, 4}}) {
    const torch::Tensor loss = torch::rand({global}, torch::kDouble);
    std::int64_t next = 0;
    double averaged = 0;
    for (int r = 0; r < world; ++r) {
      const vl::BatchShare s = vl::batch_share(global, r, world);
      BOOST_TEST(s.begin == next);
      BOOST_TEST((s.count == global / world || s.count == global / world + 1));
      next += s.count;
      averaged += loss.narrow(0, s.begin, s.count).mean().item<double>() * s.loss_scale / world;
    }
    BOOST_TEST(next == global);
    // The mean over the ranks of the scaled per-rank means is the whole batch's mean.
    BOOST_TEST(std::abs(averaged - loss.mean().item<double>()) < 1e-14);
  }
  BOOST_CHECK_THROW(vl::batch_share(3, 0, 4), std::invalid_argument);
  BOOST_CHECK_THROW(vl::batch_share(8, 2, 2), std::invalid_argument);
  BOOST_CHECK_THROW(vl::batch_share(8, 0, 0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(world_of_one_changes_nothing) {
  vl::ProcessGroup group;
  BOOST_TEST(!group.distributed());
  BOOST_TEST(group.is_root());
  torch::manual_seed(1);
  torch::Tensor p = torch::randn({5}, torch::requires_grad());
  (p * p).sum().backward();
  const torch::Tensor before = p.grad().clone();
  const vl::AllReduceStats stats = group.average_gradients({p});
  BOOST_TEST(stats.bytes == 0);
  BOOST_TEST(vt::all_close(p.grad(), before, 0.0));
  torch::Tensor q = p.detach().clone();
  group.broadcast({q});
  BOOST_TEST(vt::all_close(q, p.detach(), 0.0));
  BOOST_TEST(group.any(true));
  BOOST_TEST(!group.any(false));
  group.barrier();
  BOOST_CHECK_THROW(group.broadcast({q}, 1), std::invalid_argument);
  BOOST_TEST(group.gradient_steps() == 1);
  // WORLD_SIZE=1 builds no connection either.
  vl::LaunchEnv one;
  BOOST_TEST(!vl::ProcessGroup(one).distributed());
}

BOOST_AUTO_TEST_CASE(bad_options_are_refused) {
  vl::ProcessGroupOptions o;
  o.timeout_seconds = 0;
  BOOST_CHECK_THROW(vl::validate(o), std::invalid_argument);
  o = {};
  o.bucket_bytes = 0;
  BOOST_CHECK_THROW(vl::validate(o), std::invalid_argument);
  vl::LaunchEnv bad;
  bad.rank = 2;
  bad.world_size = 2;
  BOOST_CHECK_THROW(vl::ProcessGroup{bad}, std::invalid_argument);
  vl::LocalLaunchOptions l;
  l.nproc = 0;
  BOOST_CHECK_THROW(vl::validate(l), std::invalid_argument);
  l.nproc = 2;
  l.master_port = 70000;
  BOOST_CHECK_THROW(vl::validate(l), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(launcher_arguments) {
  const char* argv[] = {"tool", "train", "--nproc", "4", "--set", "a=1", "--nproc=2", "x"};
  const auto args = vl::arguments_without(8, argv, "--nproc");
  BOOST_TEST((args == std::vector<std::string>{"train", "--set", "a=1", "x"}));
  const int port = vl::free_tcp_port();
  BOOST_TEST((port > 0 && port < 65536));
}

BOOST_AUTO_TEST_CASE(launcher_sets_the_torchrun_variables_and_splits_the_cores) {
  const auto dir = temp_dir("report");
  vl::LocalLaunchOptions o = launch(2);
  o.threads_per_rank = 3;
  const auto result = vl::launch_local_ranks({"report", "--out", (dir / "r").string()}, o);
  BOOST_TEST_REQUIRE(result.exit_code == 0, result.message);
  std::string port0;
  for (int r = 0; r < 2; ++r) {
    std::ifstream in(dir / ("r." + std::to_string(r)));
    int rank = -1, world = 0, local = -1;
    std::string addr, port, omp, threads;
    in >> rank >> world >> local >> addr >> port >> omp >> threads;
    BOOST_TEST(rank == r);
    BOOST_TEST(world == 2);
    BOOST_TEST(local == r);
    BOOST_TEST(addr == "127.0.0.1");
    BOOST_TEST(omp == "3");
    BOOST_TEST(threads == "3");
    if (r == 0) port0 = port;
    BOOST_TEST(port == port0);
  }
  std::filesystem::remove_all(dir);
}

// Linear models, a convolution + sync_batch_norm (15 steps) and ImageToPoints with its batch
// norms synchronised (5 steps), SGD with momentum and Adam: the ranks' parameters and running
// statistics equal one process's on the whole batch.
BOOST_AUTO_TEST_CASE(two_and_three_ranks_match_one_process) {
  if (!vl::distributed_backend_available()) {
    BOOST_TEST_MESSAGE("built without c10d Gloo: skipped");
    return;
  }
  const auto dir = temp_dir("match");
  check_against_one_process(2, 12, dir / "two.txt");
  // 10 samples over 3 ranks: shares of 4, 3, 3 weighed by loss_scale.
  check_against_one_process(3, 10, dir / "three.txt");
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(ranks_that_disagree_fail_together) {
  if (!vl::distributed_backend_available()) return;
  const auto dir = temp_dir("mismatch");
  const auto result = vl::launch_local_ranks(
      {"train", "--mismatch", "1", "--steps", "1"}, launch(2));
  // Both ranks see the disagreement in the consistency check and exit 1 on their own, unless the
  // launcher stops the slower one first (SIGTERM, 143) once the other has failed.
  for (const int code : result.rank_exit_codes) BOOST_TEST((code == 1 || code == 143), "rank exit code " << code);
  BOOST_TEST(result.exit_code == 1);
  BOOST_TEST_REQUIRE(result.failed_rank >= 0);
  BOOST_TEST(result.rank_exit_codes[std::size_t(result.failed_rank)] == 1);
  BOOST_TEST(result.seconds < 20);
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(a_killed_rank_fails_the_job) {
  if (!vl::distributed_backend_available()) return;
  const auto dir = temp_dir("kill");
  const auto result = vl::launch_local_ranks(
      {"train", "--steps", "50", "--fail-rank", "1", "--fail-step", "3", "--fail-mode", "kill",
       "--out", (dir / "p.txt").string()},
      launch(2));
  BOOST_TEST(result.exit_code == 128 + SIGKILL);
  BOOST_TEST(result.failed_rank == 1);
  BOOST_TEST(result.rank_exit_codes[0] != 0);
  BOOST_TEST(result.message.find("rank 1 of 2 was killed by signal 9") != std::string::npos, result.message);
  BOOST_TEST(result.seconds < 20);
  BOOST_TEST(!std::filesystem::exists(dir / "p.txt"));
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(a_stalled_rank_fails_the_job_after_the_timeout) {
  if (!vl::distributed_backend_available()) return;
  const auto dir = temp_dir("stall");
  const auto result = vl::launch_local_ranks(
      {"train", "--steps", "50", "--timeout", "2", "--fail-rank", "1", "--fail-step", "3",
       "--fail-mode", "stall", "--stall", "60", "--out", (dir / "p.txt").string()},
      launch(2));
  // Rank 0 gives up after 2 s and exits 1; the launcher then stops the sleeping rank.
  BOOST_TEST(result.failed_rank == 0);
  BOOST_TEST(result.exit_code == 1);
  BOOST_TEST(result.rank_exit_codes[1] == 128 + SIGTERM);
  BOOST_TEST(result.seconds < 15);
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(signals_reach_every_rank) {
  const auto dir = temp_dir("signal");
  std::thread interrupter([&] {
    for (int i = 0; i < 400; ++i) {
      if (std::filesystem::exists(dir / "w.0") && std::filesystem::exists(dir / "w.1")) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    ::kill(::getpid(), SIGINT);
  });
  const auto result = vl::launch_local_ranks({"wait", "--out", (dir / "w").string()}, launch(2));
  interrupter.join();
  BOOST_TEST(result.rank_exit_codes[0] == 128 + SIGINT);
  BOOST_TEST(result.rank_exit_codes[1] == 128 + SIGINT);
  BOOST_TEST(result.exit_code == 128 + SIGINT);
  BOOST_TEST(result.seconds < 20);
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_SUITE_END()
