// A rank of the data-parallel tests (data_parallel_test.cpp, data_parallel_env.cmake): trains
// small models on its share of a global batch and compares them with one process trained on the
// whole batch, or reports its launch environment.
//
//   vc3d_data_parallel_worker train [--models linear,bn,points] [--optimizers sgd,adam] [--steps K]
//       [--batch B] [--timeout S] [--rtol R] [--out FILE]
//       [--fail-rank R --fail-step S --fail-mode exit|kill|stall [--stall S]]
//       [--mismatch 1]   (rank 1 broadcasts one tensor more than the others)
//   vc3d_data_parallel_worker report --out PREFIX [--threads N]   (writes PREFIX.<rank>)
//   vc3d_data_parallel_worker wait --out PREFIX                   (PREFIX.<rank>, then sleeps)
//   vc3d_data_parallel_worker compare A.pt B.pt RTOL [SKIP]  (torch archives, e.g. two checkpoints:
//       exit 0 when |a - b| / |b| <= RTOL for every floating tensor (norms over the tensor) and
//       every other tensor is equal; keys starting with SKIP are left out; also prints the worst
//       element difference relative to its tensor's largest value)
//
// The training, for each model and optimiser: y = x A + noise, the global batch of step s drawn
// from seed 1000 + s, the same on every rank; rank r trains on its batch_share() of it with the
// mean squared error weighted by loss_scale and averages the gradients over the ranks. Rank r
// initialises from seed 100 + r and rank 0's weights are broadcast, so the run should equal one
// process (seed 100) on the whole batch, which every rank also trains (a world of one) as the
// reference. "linear": Linear(6, 3) on x (B, 6). "bn": x (B, 2, 4, 4) through a 3x3 convolution,
// sync_batch_norm, ReLU and Linear(48, 3); its running statistics are compared too. "points":
// a small ImageToPoints (16 px images, 64 points; batch norms through its process group) on random
// images against fixed random clouds, Chamfer loss, learning rate 1e-3, at most 5 steps.
// Rank 0 writes one line per run to --out: "<model> <optimizer> <worst difference relative to the
// largest reference value> <bytes all-reduced per step>"; any rank exits 1 when its parameters
// differ from rank 0's, or when the difference exceeds --rtol (when given).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/loss.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>
#include <torch/optim/sgd.h>
#include <torch/serialize/input-archive.h>
#include <torch/types.h>
#include <torch/utils.h>

#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/data_parallel.h"
#include "vc3d/learning/image_to_points.h"

namespace vl = vc3d::learning;

namespace {

// --models bn: conv 3x3 -> batch norm over the global batch (sync_batch_norm) -> ReLU -> linear.
struct BnNet : torch::nn::Module {
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
  torch::nn::Linear fc{nullptr};
  BnNet() {
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(2, 3, 3).padding(1).bias(false)));
    bn = register_module("bn", torch::nn::BatchNorm2d(3));
    fc = register_module("fc", torch::nn::Linear(3 * 4 * 4, 3));
  }
  torch::Tensor forward(const torch::Tensor& x, vl::ProcessGroup& group) {
    torch::Tensor h = vl::sync_batch_norm(group, *bn, conv->forward(x.view({-1, 2, 4, 4})));
    return fc->forward(torch::relu(h).flatten(1));
  }
};

std::map<std::string, std::string> parse_flags(int argc, char** argv, int first) {
  std::map<std::string, std::string> flags;
  for (int i = first; i + 1 < argc; i += 2) flags[argv[i]] = argv[i + 1];
  return flags;
}

std::string flag(const std::map<std::string, std::string>& flags, const std::string& name,
                 const std::string& fallback) {
  const auto it = flags.find(name);
  return it == flags.end() ? fallback : it->second;
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(item);
  return out;
}

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v ? v : fallback;
}

struct Failure {
  int rank = -1, step = -1;
  std::string mode = "exit";
  double stall = 30;
};

struct Run {
  torch::Tensor state;     // parameters then buffers, flattened, float
  std::int64_t bytes = 0;  // all-reduced per step
};

// Trains `model` with `optimizer_name` in `group` (this rank's share) for `steps` steps.
Run train_one(vl::ProcessGroup& group, const std::string& model, const std::string& optimizer_name,
              int steps, std::int64_t batch, const Failure& failure) {
  const int rank = group.rank(), world = group.world_size();
  const bool bn_model = model == "bn", points_model = model == "points";
  const std::int64_t in = bn_model ? 32 : 6;
  torch::manual_seed(100 + rank);
  torch::nn::Linear linear(in, 3);
  auto bn_net = std::make_shared<BnNet>();
  vl::ImageToPoints points(vl::ImageToPointsOptions{16, 4, 16, 64, vl::PointDecoder::fc});
  points->set_process_group(&group);
  torch::nn::Module& net = bn_model ? static_cast<torch::nn::Module&>(*bn_net)
                           : points_model ? static_cast<torch::nn::Module&>(*points)
                                          : static_cast<torch::nn::Module&>(*linear);
  std::vector<torch::Tensor> params = net.parameters();
  std::vector<torch::Tensor> buffers = net.buffers();
  group.broadcast(params, 0);
  group.broadcast(buffers, 0);
  const double lr = points_model ? 1e-3 : optimizer_name == "sgd" ? 0.1 : 0.05;
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  if (optimizer_name == "sgd") {
    optimizer = std::make_unique<torch::optim::SGD>(params, torch::optim::SGDOptions(lr).momentum(0.9));
  } else {
    optimizer = std::make_unique<torch::optim::Adam>(params, torch::optim::AdamOptions(lr));
  }
  torch::manual_seed(7);
  const torch::Tensor a = torch::randn({in, 3});
  const torch::Tensor shapes = 0.3 * torch::randn({batch, 64, 3});
  const vl::BatchShare share = vl::batch_share(batch, rank, world);
  Run run;
  // Adam turns float rounding in near-zero gradients into steps of the learning rate; the
  // points model is compared after at most 5 steps, where that stays below 1e-5.
  const int model_steps = points_model ? std::min(steps, 5) : steps;
  for (int step = 0; step < model_steps; ++step) {
    if (rank == failure.rank && step == failure.step) {
      if (failure.mode == "kill") std::raise(SIGKILL);
      if (failure.mode == "stall") {
        std::this_thread::sleep_for(std::chrono::duration<double>(failure.stall));
        std::_Exit(0);
      }
      std::_Exit(3);
    }
    torch::manual_seed(1000 + step);
    optimizer->zero_grad();
    torch::Tensor loss;
    if (points_model) {
      const torch::Tensor images = torch::rand({batch, 3, 16, 16});
      const torch::Tensor pred = points->forward(images.narrow(0, share.begin, share.count));
      loss = vl::chamfer_distance(pred, shapes.narrow(0, share.begin, share.count)).mean();
    } else {
      const torch::Tensor x = torch::randn({batch, in});
      const torch::Tensor y = x.mm(a) + 0.1 * torch::randn({batch, 3});
      const torch::Tensor xs = x.narrow(0, share.begin, share.count);
      const torch::Tensor pred = bn_model ? bn_net->forward(xs, group) : linear->forward(xs);
      loss = torch::nn::functional::mse_loss(pred, y.narrow(0, share.begin, share.count));
    }
    loss = loss * share.loss_scale;
    loss.backward();
    run.bytes = group.average_gradients(params).bytes;
    optimizer->step();
  }
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  for (const auto& p : params) parts.push_back(p.detach().reshape({-1}));
  for (const auto& b : buffers) parts.push_back(b.detach().reshape({-1}).to(torch::kFloat));
  run.state = torch::cat(parts);
  return run;
}

int train(const std::map<std::string, std::string>& flags) {
  const auto start = std::chrono::steady_clock::now();
  int rank = -1;
  try {
    vl::ProcessGroupOptions options;
    options.timeout_seconds = std::stod(flag(flags, "--timeout", "30"));
    vl::ProcessGroup group = vl::ProcessGroup::from_environment(options);
    rank = group.rank();
    const int steps = std::stoi(flag(flags, "--steps", "15"));
    const std::int64_t batch = std::stoll(flag(flags, "--batch", "12"));
    const double rtol = std::stod(flag(flags, "--rtol", "-1"));
    Failure failure;
    failure.rank = std::stoi(flag(flags, "--fail-rank", "-1"));
    failure.step = std::stoi(flag(flags, "--fail-step", "-1"));
    failure.mode = flag(flags, "--fail-mode", "exit");
    failure.stall = std::stod(flag(flags, "--stall", "30"));

    // Mixed dtypes and strides travel too: every rank ends with rank 0's draws (seed 200).
    auto draws = [](int seed) {
      torch::manual_seed(seed);
      return std::vector<torch::Tensor>{torch::rand({17}) > 0.5,
                                        torch::randint(0, 100, {4, 3}, torch::kLong),
                                        torch::randn({4, 6}).t()};
    };
    std::vector<torch::Tensor> mine = draws(200 + rank);
    if (flag(flags, "--mismatch", "0") == "1" && rank == 1) mine.push_back(torch::zeros({2}));
    group.broadcast(mine, 0);
    const std::vector<torch::Tensor> root = draws(200);
    for (std::size_t i = 0; i < root.size(); ++i) {
      if (!mine[i].equal(root[i])) throw std::runtime_error("broadcast tensor " + std::to_string(i) + " differs");
    }

    std::ostringstream lines;
    bool ok = true;
    for (const std::string& model : split(flag(flags, "--models", "linear"))) {
      for (const std::string& optimizer : split(flag(flags, "--optimizers", "adam"))) {
        const Run run = train_one(group, model, optimizer, steps, batch, failure);
        vl::ProcessGroup one;
        const Run reference = train_one(one, model, optimizer, steps, batch, Failure{});
        // Every rank must hold rank 0's parameters.
        torch::Tensor hi = run.state.clone(), lo = run.state.clone();
        group.all_reduce(hi, vl::ReduceOp::max);
        group.all_reduce(lo, vl::ReduceOp::min);
        const double spread = (hi - lo).abs().max().item<double>();
        if (spread != 0) {
          std::cerr << "worker: rank " << rank << ": " << model << "/" << optimizer
                    << " parameters differ across ranks by " << spread << "\n";
          return 1;
        }
        const double worst = (run.state - reference.state).abs().max().item<double>() /
                             reference.state.abs().max().item<double>();
        lines << model << " " << optimizer << " " << std::setprecision(3) << worst << " "
              << run.bytes << "\n";
        if (group.is_root()) {
          std::cerr << "worker: world " << group.world_size() << ", " << model << "/" << optimizer
                    << ": worst difference to one process " << std::setprecision(3) << worst
                    << " of the largest value, " << run.bytes << " bytes all-reduced per step\n";
        }
        if (rtol >= 0 && worst > rtol) ok = false;
      }
    }
    group.barrier();
    const std::string out = flag(flags, "--out", "");
    if (group.is_root() && !out.empty()) {
      std::ofstream file(out);
      file << lines.str();
      if (!file) throw std::runtime_error("cannot write " + out);
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cerr << "worker: rank " << rank << " failed after " << std::fixed << std::setprecision(1)
              << seconds << " s: " << e.what() << "\n";
    return 1;
  }
}

// Every tensor of a torch archive, by dotted key (nested archives flattened).
void collect(torch::serialize::InputArchive& archive, const std::string& prefix,
             std::map<std::string, torch::Tensor>& out) {
  for (const std::string& key : archive.keys()) {
    torch::Tensor t;
    if (archive.try_read(key, t)) {
      out[prefix + key] = t;
      continue;
    }
    torch::serialize::InputArchive sub;
    if (archive.try_read(key, sub)) collect(sub, prefix + key + ".", out);
  }
}

int compare_archives(const std::string& a, const std::string& b, double rtol, const std::string& skip) {
  std::map<std::string, torch::Tensor> x, y;
  torch::serialize::InputArchive ax, ay;
  ax.load_from(a);
  ay.load_from(b);
  collect(ax, "", x);
  collect(ay, "", y);
  double worst = 0, worst_norm = 0;
  std::string where;
  bool ok = !y.empty();
  for (const auto& [key, e] : y) {
    if (!skip.empty() && key.rfind(skip, 0) == 0) continue;
    const auto it = x.find(key);
    if (it == x.end() || it->second.sizes() != e.sizes()) {
      std::cerr << "compare: " << key << " missing or of another shape in " << a << "\n";
      ok = false;
      continue;
    }
    if (e.is_floating_point()) {
      const torch::Tensor d = it->second.to(torch::kDouble) - e.to(torch::kDouble);
      const double scale = e.numel() ? e.abs().max().item<double>() : 0;
      const double diff = e.numel() ? d.abs().max().item<double>() : 0;
      const double rel = diff / std::max(scale, 1e-30);
      if (rel > worst) worst = rel, where = key;
      const double norm = e.numel() ? d.norm().item<double>() / std::max(e.to(torch::kDouble).norm().item<double>(), 1e-30) : 0;
      worst_norm = std::max(worst_norm, norm);
    } else if (!it->second.equal(e)) {
      std::cerr << "compare: " << key << " differs\n";
      ok = false;
    }
  }
  std::cerr << "compare: " << y.size() << " tensors; worst difference " << worst
            << " of the largest value, in " << (where.empty() ? "-" : where)
            << "; worst |a - b| / |b| of a tensor " << worst_norm << "\n";
  return ok && worst_norm <= rtol ? 0 : 1;
}

// Writes PREFIX.<rank>: RANK WORLD_SIZE LOCAL_RANK MASTER_ADDR MASTER_PORT OMP_NUM_THREADS threads.
void report(const std::map<std::string, std::string>& flags) {
  const vl::LaunchEnv env = vl::launch_env_from_environment();
  std::ofstream out(flag(flags, "--out", "report") + "." + std::to_string(env.rank));
  out << env.rank << " " << env.world_size << " " << env.local_rank << " " << env.master_addr << " "
      << env.master_port << " " << env_or("OMP_NUM_THREADS", "-") << " "
      << flag(flags, "--threads", "-") << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "compare" && (argc == 5 || argc == 6))
      return compare_archives(argv[2], argv[3], std::stod(argv[4]), argc == 6 ? argv[5] : "");
    const auto flags = parse_flags(argc, argv, 2);
    if (mode == "train") return train(flags);
    if (mode == "report") {
      report(flags);
      return 0;
    }
    if (mode == "wait") {
      report(flags);
      std::this_thread::sleep_for(std::chrono::seconds(60));
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "worker: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "usage: vc3d_data_parallel_worker train|report|wait|compare ...\n";
  return 2;
}
