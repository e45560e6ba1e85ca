// Gradient all-reduce between data-parallel ranks on this machine (data_parallel.h), for the
// parameter lists of the fast NeRF field (configs/nerf_lego_fast.yaml: grid table + tiny MLPs)
// and of the points model (configs/points.yaml). Prints JSON on stdout.
//
//   vc3d-bench-data-parallel [--nproc N] [--steps S] [--points-steps P] [--threads T]
//       [--nerf-data lego_400 --nerf-steps K [--nerf-resume CHECKPOINT]]
//   (ranks: --mode allreduce|points, --bucket B, --out F)
//
// Without launch variables it counts the parameters, measures which fraction of the grid table's
// rows one training step's samples touch (the case for sparse updates), then starts itself on N
// ranks (T threads each) with the local launcher, once per bucket size; each rank fills every
// gradient with random values and times average_gradients() over S steps (after 3 warm-up
// steps). Rank 0 writes the timings; the parent merges them into the JSON. Then the points
// recipe's training step (P timed steps) at 1 rank x 1 thread, 2 ranks x 1 thread and 1 rank x 2
// threads: samples/s and scaling efficiency = 2-rank samples/s / (2 x 1-rank 1-thread samples/s).
// With --nerf-data, the same three for vc3d-nerf train on the fast recipe (K steps): steps/s,
// rays/s, all-reduce time and bytes per step, scaling efficiency; with --nerf-resume, K steps
// from that checkpoint (the trained regime) instead of from step 0; --nerf-repeats R rounds of
// the layouts in turn, the efficiency from each layout's median.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include <ATen/Parallel.h>
#include <nlohmann/json.hpp>
#include <torch/optim/adam.h>
#include <torch/types.h>
#include <unistd.h>

#include "config.h"
#include "nerf_recipe.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/data_parallel.h"
#include "vc3d/learning/image_to_points.h"
#include "vc3d/learning/local_launch.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/grid_encoding.h"
#include "vc3d/rendering/nerf/trainer.h"

namespace vl = vc3d::learning;
namespace vn = vc3d::rendering::nerf;
using json = nlohmann::json;

namespace {

vc3d::tools::Config config_file(const std::string& name) {
  return vc3d::tools::Config::from_file(std::filesystem::path(VC3D_SOURCE_DIR_BENCH) / "configs" / name);
}

// configs/nerf_lego_fast.yaml's field.
vn::GridFieldOptions lego_fast_field() {
  vc3d::tools::Config config = config_file("nerf_lego_fast.yaml");
  return vc3d::tools::nerf::read_recipe(config).field.grid;
}

// configs/points.yaml's model.
vl::ImageToPointsOptions points_model() {
  vc3d::tools::Config c = config_file("points.yaml");
  vl::ImageToPointsOptions o;
  o.image_size = c.get<int>("model.image_size", o.image_size);
  o.channels = c.get<int>("model.channels", o.channels);
  o.feature_dim = c.get<int>("model.feature_dim", o.feature_dim);
  o.num_points = c.get<int>("model.num_points", o.num_points);
  o.decoder = vl::parse_point_decoder(c.get<std::string>("model.decoder", vl::to_string(o.decoder)));
  return o;
}

std::vector<torch::Tensor> model_parameters(const std::string& name) {
  torch::manual_seed(0);
  if (name == "nerf_grid_field") return vn::GridField(lego_fast_field()).parameters();
  return vl::ImageToPoints(points_model())->parameters();
}

std::int64_t count(const std::vector<torch::Tensor>& params) {
  std::int64_t n = 0;
  for (const auto& p : params) n += p.numel();
  return n;
}

// Fraction of the table's rows (per level and overall) with a non-zero gradient after encoding
// `points` (N, 3) in [0, 1]^3.
json touched_rows(const torch::Tensor& points, const vn::GridEncodingOptions& grid) {
  const std::int64_t rows = vn::grid_encoding_rows(grid);
  torch::Tensor table = (torch::rand({rows, grid.n_features}) * 2 - 1).mul_(1e-4).requires_grad_(true);
  vn::grid_encode(points, table, grid).sum().backward();
  const torch::Tensor hit = table.grad().abs().sum(1) > 0;
  json levels = json::array();
  for (const vn::GridLevel& l : vn::grid_levels(grid)) {
    const double f = hit.narrow(0, l.offset, l.rows).to(torch::kDouble).mean().item<double>();
    levels.push_back({{"resolution", l.resolution}, {"rows", l.rows}, {"hashed", l.hashed},
                      {"touched_fraction", f}});
  }
  return {{"points", points.size(0)},
          {"touched_fraction", hit.to(torch::kDouble).mean().item<double>()},
          {"levels", levels}};
}

// The 1-minute load average (other jobs on the machine make the timings noisy).
double load_average() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// One rank: times average_gradients() for both models; rank 0 writes JSON to `out`.
int run_rank(int steps, std::int64_t bucket, const std::string& out) {
  vl::ProcessGroupOptions options;
  options.timeout_seconds = 60;
  options.bucket_bytes = bucket;
  vl::ProcessGroup group = vl::ProcessGroup::from_environment(options);
  json results = json::array();
  for (const std::string model : {"nerf_grid_field", "points_model"}) {
    std::vector<torch::Tensor> params = model_parameters(model);
    for (auto& p : params) p.mutable_grad() = torch::randn_like(p);
    std::vector<double> seconds;
    vl::AllReduceStats last;
    for (int s = 0; s < steps + 3; ++s) {
      group.barrier();
      last = group.average_gradients(params);
      if (s >= 3) seconds.push_back(last.seconds);
    }
    double mean = 0;
    for (double t : seconds) mean += t;
    mean /= std::max<std::size_t>(1, seconds.size());
    results.push_back({{"model", model},
                       {"bucket_bytes", bucket},
                       {"buckets_per_step", last.buckets},
                       {"bytes_per_step", last.bytes},
                       {"allreduce_ms_median", 1e3 * median(seconds)},
                       {"allreduce_ms_mean", 1e3 * mean},
                       {"payload_gbytes_per_s", last.bytes / std::max(1e-12, median(seconds)) / 1e9}});
  }
  // The per-step agreement on stopping (a signal, a time budget): one 4-byte all-reduce.
  std::vector<double> flag_seconds;
  for (int s = 0; s < steps + 3; ++s) {
    group.barrier();
    const auto t0 = std::chrono::steady_clock::now();
    group.any(false);
    if (s >= 3) flag_seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  if (group.is_root()) {
    std::ofstream f(out);
    f << json{{"world_size", group.world_size()}, {"threads_per_rank", at::get_num_threads()},
              {"stop_flag_allreduce_ms_median", 1e3 * median(flag_seconds)},
              {"results", results}}.dump(2);
  }
  return 0;
}

// One rank of a points training throughput run: the points recipe's model and global batch (32
// views of 64 px, 1024-point target clouds), random data, Chamfer loss, Adam; the batch norms over
// the global batch. Rank 0 writes steps/s, samples/s and the all-reduce share to `out`.
int run_points_rank(int steps, const std::string& out) {
  vl::ProcessGroupOptions options;
  options.timeout_seconds = 120;
  vl::ProcessGroup group = vl::ProcessGroup::from_environment(options);
  torch::manual_seed(0);
  vl::ImageToPoints model(points_model());
  model->set_process_group(&group);
  model->train();
  std::vector<torch::Tensor> params = model->parameters();
  std::vector<torch::Tensor> state = params;
  for (const auto& b : model->buffers()) state.push_back(b);
  group.broadcast(state, 0);
  torch::optim::Adam optimizer(params, torch::optim::AdamOptions(1e-3));
  const int global = 32;
  const vl::BatchShare share = vl::batch_share(global, group.rank(), group.world_size());
  const int side = model->options().image_size;
  const torch::Tensor images = torch::rand({global, 3, side, side}).narrow(0, share.begin, share.count);
  const torch::Tensor targets = (0.3 * torch::randn({global, 1024, 3})).narrow(0, share.begin, share.count);
  double allreduce = 0;
  std::int64_t bytes = 0;
  std::chrono::steady_clock::time_point start;
  for (int s = 0; s < steps + 2; ++s) {
    if (s == 2) {
      group.barrier();
      start = std::chrono::steady_clock::now();
      allreduce = 0;
    }
    optimizer.zero_grad();
    const torch::Tensor loss = vl::chamfer_distance(model->forward(images), targets).mean() * share.loss_scale;
    loss.backward();
    const vl::AllReduceStats st = group.average_gradients(params);
    allreduce += st.seconds;
    bytes = st.bytes;
    optimizer.step();
  }
  group.barrier();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (group.is_root()) {
    std::ofstream f(out);
    f << json{{"ranks", group.world_size()},
              {"threads_per_rank", at::get_num_threads()},
              {"global_batch", global},
              {"steps_timed", steps},
              {"seconds", seconds},
              {"steps_per_s", steps / seconds},
              {"samples_per_s", steps * global / seconds},
              {"allreduce_ms_per_step", 1e3 * allreduce / steps},
              {"bytes_per_step", bytes}}.dump(2);
  }
  return 0;
}

// vc3d-nerf train on the fast recipe for `steps` steps at `ranks` x `threads` (the tool next to
// this benchmark, no validation); from step 0, or with `resume` (a checkpoint of a run of the
// recipe, beside its config.yaml, command.txt and train_log.json) from that checkpoint. Its
// train_log.json summary gives the time of these steps (grid refreshes and all-reduces included,
// data loading not) and their split.
json nerf_training(const std::filesystem::path& data, const std::filesystem::path& resume, int steps,
                   int ranks, int threads, const std::filesystem::path& dir) {
  const auto exe = std::filesystem::read_symlink("/proc/self/exe").parent_path() / "vc3d-nerf";
  const auto out = dir / ("nerf_" + std::to_string(ranks) + "x" + std::to_string(threads));
  std::filesystem::remove_all(out);
  std::int64_t first = 0;
  std::string resume_flag;
  if (!resume.empty()) {
    std::filesystem::create_directories(out);
    for (const char* name : {"config.yaml", "command.txt", "train_log.json"})
      std::filesystem::copy_file(resume.parent_path() / name, out / name);
    std::filesystem::copy_file(resume, out / "checkpoint.pt");
    vn::GridField field(lego_fast_field());
    first = vn::load_field_checkpoint(resume, field, nullptr);
    resume_flag = " --resume";
  }
  const std::string command =
      exe.string() + " train --config " + VC3D_SOURCE_DIR_BENCH + "/configs/nerf_lego_fast.yaml --data " +
      data.string() + " --output-dir " + out.string() + resume_flag + " --threads " + std::to_string(threads) +
      " --nproc " + std::to_string(ranks) + " --set training.max_steps=" + std::to_string(first + steps) +
      " --set training.n_val_views=0 --set training.checkpoint_interval=100000 --max-minutes 1000 > " +
      (out.string() + ".log") + " 2>&1";
  if (std::system(command.c_str()) != 0) throw std::runtime_error("failed: " + command);
  std::ifstream in(out / "train_log.json");
  const json log = json::parse(in);
  const json summary = log.back()["summary"];
  const double n = summary["steps_run"].get<double>();
  const double seconds = summary["step_seconds"].get<double>();
  const int batch = 2048;
  return {{"ranks", ranks},
          {"threads_per_rank", threads},
          {"first_step", first},
          {"steps", n},
          {"training_seconds", seconds},
          {"steps_per_s", n / seconds},
          {"rays_per_s", n * batch / seconds},
          {"ms_per_step", 1e3 * seconds / n},
          {"grid_update_ms_per_step", 1e3 * summary["grid_update_seconds"].get<double>() / n},
          {"allreduce_ms_per_step", 1e3 * summary["gradient_sync_seconds"].get<double>() / n},
          {"allreduce_bytes_per_step", summary.value("allreduce_bytes_per_step", 0.0)}};
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int nproc = 2, steps = 30, threads = 1;
    std::int64_t bucket = 25 << 20;
    std::string out, mode = "allreduce";
    int points_steps = 10, nerf_steps = 0, nerf_repeats = 1;
    std::string nerf_data, nerf_resume;
    for (int i = 1; i < argc; ++i)
      if (std::string(argv[i]) == "-h" || std::string(argv[i]) == "--help") {
        std::cout << "vc3d-bench-data-parallel: gradient all-reduce and training throughput of data-parallel ranks on "
                     "this machine (JSON on stdout)\n"
                     "Usage: vc3d-bench-data-parallel [--nproc N] [--steps S] [--points-steps P] [--threads T]\n"
                     "       [--nerf-data DIR --nerf-steps K [--nerf-resume CHECKPOINT] [--nerf-repeats R]]\n"
                     "  --nproc N         ranks of the all-reduce timing (default 2)\n"
                     "  --steps S         timed all-reduce steps (default 30)\n"
                     "  --points-steps P  timed steps of the points recipe per layout (default 10)\n"
                     "  --threads T       threads per rank of the all-reduce timing (default 1)\n"
                     "  --nerf-data DIR   also time vc3d-nerf train's fast recipe on this dataset for K steps\n"
                     "  --nerf-resume F   ... from this checkpoint of a fast-recipe run (config.yaml, command.txt and\n"
                     "                    train_log.json beside it), e.g. a trained regime; default: from step 0\n"
                     "  --nerf-repeats R  rounds of the three NeRF layouts, in turn; efficiency from the medians (default 1)\n"
                     "Layouts timed: 1 rank x 1 thread, 2 ranks x 1 thread, 1 rank x 2 threads; scaling efficiency =\n"
                     "2-rank throughput / (2 x 1-rank 1-thread throughput).\n";
        return 0;
      }
    if (argc % 2 == 0) {
      std::cerr << "vc3d-bench-data-parallel: option " << argv[argc - 1] << " has no value; see --help\n";
      return 2;
    }
    for (int i = 1; i + 1 < argc; i += 2) {
      const std::string a = argv[i];
      if (a == "--nproc") nproc = std::stoi(argv[i + 1]);
      else if (a == "--steps") steps = std::stoi(argv[i + 1]);
      else if (a == "--threads") threads = std::stoi(argv[i + 1]);
      else if (a == "--bucket") bucket = std::stoll(argv[i + 1]);
      else if (a == "--out") out = argv[i + 1];
      else if (a == "--mode") mode = argv[i + 1];
      else if (a == "--points-steps") points_steps = std::stoi(argv[i + 1]);
      else if (a == "--nerf-steps") nerf_steps = std::stoi(argv[i + 1]);
      else if (a == "--nerf-data") nerf_data = argv[i + 1];
      else if (a == "--nerf-resume") nerf_resume = argv[i + 1];
      else if (a == "--nerf-repeats") nerf_repeats = std::stoi(argv[i + 1]);
      else {
        std::cerr << "vc3d-bench-data-parallel: unknown option " << a
                  << "; expected --nproc, --steps, --threads, --points-steps, --nerf-data, --nerf-steps, "
                     "--nerf-resume, --nerf-repeats (see --help)\n";
        return 2;
      }
    }
    if (nerf_repeats < 1) {
      std::cerr << "vc3d-bench-data-parallel: --nerf-repeats " << nerf_repeats << "; expected >= 1\n";
      return 2;
    }
    at::set_num_threads(threads);
    if (vl::launched_as_rank()) {
      return mode == "points" ? run_points_rank(points_steps, out) : run_rank(steps, bucket, out);
    }
    json report;
    report["benchmark"] = "data_parallel_allreduce";
    report["backend"] = vl::distributed_backend_available() ? "c10d gloo (TCP, localhost)" : "none";
    report["hardware_threads"] = std::thread::hardware_concurrency();
    report["load_average_at_start"] = load_average();
    for (const std::string model : {"nerf_grid_field", "points_model"}) {
      const auto params = model_parameters(model);
      report["parameters"][model] = {{"tensors", params.size()}, {"floats", count(params)},
                                     {"bytes", 4 * count(params)}};
    }
    const vn::GridFieldOptions field = lego_fast_field();
    report["parameters"]["nerf_grid_field"]["table_floats"] =
        vn::grid_encoding_rows(field.grid) * field.grid.n_features;
    // One fast-recipe step: 2048 rays x about 5.5 samples per ray (docs/nerf.md) = 11,264
    // samples; spread uniformly through the box (the most rows) and on a sphere (a surface, as
    // the samples of a trained occupancy grid are).
    torch::manual_seed(3);
    const std::int64_t n = 11264;
    const torch::Tensor uniform = torch::rand({n, 3});
    torch::Tensor dirs = torch::randn({n, 3});
    dirs = dirs / dirs.norm(2, 1, true);
    const torch::Tensor shell = 0.5 + 0.3 * dirs;
    report["sparse_updates"] = {{"samples_per_step", n},
                                {"uniform_in_box", touched_rows(uniform, field.grid)},
                                {"on_a_surface", touched_rows(shell, field.grid)}};
    if (!vl::distributed_backend_available()) {
      std::cout << report.dump(2) << std::endl;
      return 0;
    }
    const auto dir = std::filesystem::temp_directory_path() /
                     ("vc3d_bench_data_parallel_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    vl::LocalLaunchOptions launch;
    launch.nproc = nproc;
    launch.threads_per_rank = threads;
    report["allreduce"] = json::array();
    // PyTorch DDP's default bucket (the whole model in one all-reduce here) and 1 MiB buckets.
    for (const std::int64_t b : {std::int64_t(25) << 20, std::int64_t(1) << 20}) {
      const auto file = dir / ("rank0_" + std::to_string(b) + ".json");
      const auto result = vl::launch_local_ranks(
          {"--steps", std::to_string(steps), "--bucket", std::to_string(b), "--out", file.string()},
          launch);
      if (result.exit_code != 0) {
        std::cerr << "vc3d-bench-data-parallel: " << result.message << "\n";
        return 1;
      }
      std::ifstream in(file);
      json ranks = json::parse(in);
      ranks["steps_timed"] = steps;
      report["allreduce"].push_back(ranks);
    }
    // Training throughput: 1 rank x 1 thread, 2 ranks x 1 thread, 1 rank x 2 threads.
    report["points_training"] = json::array();
    double one_by_one = 0;
    for (const auto& [ranks, per_rank] : std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {1, 2}}) {
      vl::LocalLaunchOptions l;
      l.nproc = ranks;
      l.threads_per_rank = per_rank;
      const auto file = dir / ("points_" + std::to_string(ranks) + "x" + std::to_string(per_rank) + ".json");
      const auto result = vl::launch_local_ranks(
          {"--mode", "points", "--points-steps", std::to_string(points_steps), "--out", file.string()}, l);
      if (result.exit_code != 0) {
        std::cerr << "vc3d-bench-data-parallel: " << result.message << "\n";
        return 1;
      }
      std::ifstream in(file);
      json run = json::parse(in);
      const double rate = run["samples_per_s"].get<double>();
      if (ranks == 1 && per_rank == 1) one_by_one = rate;
      if (ranks == 2) run["scaling_efficiency"] = rate / (2 * one_by_one);
      report["points_training"].push_back(run);
    }
    if (nerf_steps > 0 && !nerf_data.empty()) {
      // The layouts in turn, `nerf_repeats` rounds (this machine's speed drifts by 10% between
      // runs); each layout's median rays/s gives the efficiency.
      report["nerf_training"] = json::array();
      const std::vector<std::pair<int, int>> layouts{{1, 1}, {2, 1}, {1, 2}};
      std::vector<std::vector<double>> rates(layouts.size());
      for (int round = 0; round < nerf_repeats; ++round)
        for (std::size_t l = 0; l < layouts.size(); ++l) {
          json run = nerf_training(nerf_data, nerf_resume, nerf_steps, layouts[l].first, layouts[l].second, dir);
          run["round"] = round;
          rates[l].push_back(run["rays_per_s"].get<double>());
          report["nerf_training"].push_back(run);
        }
      json medians = json::array();
      for (std::size_t l = 0; l < layouts.size(); ++l)
        medians.push_back({{"ranks", layouts[l].first}, {"threads_per_rank", layouts[l].second},
                           {"median_rays_per_s", median(rates[l])}, {"median_steps_per_s", median(rates[l]) / 2048}});
      report["nerf_medians"] = medians;
      report["nerf_scaling_efficiency"] = median(rates[1]) / (2 * median(rates[0]));
    }
    std::filesystem::remove_all(dir);
    report["load_average_at_end"] = load_average();
    std::cout << report.dump(2) << std::endl;
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "vc3d-bench-data-parallel: " << e.what() << "\n";
    return 1;
  }
}
