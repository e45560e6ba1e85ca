// Data parallelism on libtorch's c10d: the launch environment, a TCPStore rendezvous, and
// ProcessGroupGloo collectives behind vc3d::learning::ProcessGroup (data_parallel.h).
#include "vc3d/learning/data_parallel.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <thread>
#include <utility>

#include <c10/util/Exception.h>
#include <torch/autograd.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/utils.h>

#ifdef VC3D_WITH_GLOO
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

#include "vc3d/common/clock.h"

namespace vc3d::learning {
namespace {

// The launch variables of PyTorch's convention.
const char* const kLaunchVariables[] = {"MASTER_ADDR", "MASTER_PORT", "RANK", "WORLD_SIZE",
                                        "LOCAL_RANK"};

const std::string* find(const std::map<std::string, std::string>& env, const std::string& name) {
  const auto it = env.find(name);
  return it == env.end() ? nullptr : &it->second;
}

// Parses the whole of `text` as a decimal integer in [lo, hi]; throws naming the variable.
long long parse_integer(const std::string& name, const std::string& text, long long lo,
                        long long hi, const std::string& expected) {
  std::size_t used = 0;
  long long value = 0;
  bool ok = !text.empty();
  if (ok) {
    try {
      value = std::stoll(text, &used, 10);
    } catch (const std::exception&) {
      ok = false;
    }
  }
  if (!ok || used != text.size() || value < lo || value > hi) {
    throw std::invalid_argument("launch environment: " + name + " is '" + text + "'; expected " +
                                expected);
  }
  return value;
}

#ifdef VC3D_WITH_GLOO
// The first line of an exception's message (c10::Error appends a backtrace).
std::string first_line(const std::exception& e) {
  const auto* c10_error = dynamic_cast<const c10::Error*>(&e);
  std::string text = c10_error ? c10_error->what_without_backtrace() : e.what();
  const auto end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}
#endif

std::string seconds_text(double seconds) {
  std::ostringstream s;
  s << seconds << " s";
  return s.str();
}

}  // namespace

LaunchEnv parse_launch_env(const std::map<std::string, std::string>& env) {
  const std::string* rank = find(env, "RANK");
  const std::string* world = find(env, "WORLD_SIZE");
  LaunchEnv out;
  if (!rank && !world) return out;
  if (!rank || !world) {
    throw std::invalid_argument(std::string("launch environment: ") +
                                (rank ? "RANK is set but WORLD_SIZE is not"
                                      : "WORLD_SIZE is set but RANK is not") +
                                "; expected both (as torchrun sets them) or neither (one process)");
  }
  out.world_size = static_cast<int>(
      parse_integer("WORLD_SIZE", *world, 1, 1 << 20, "an integer from 1 to 1048576"));
  out.rank = static_cast<int>(parse_integer(
      "RANK", *rank, 0, out.world_size - 1,
      "an integer from 0 to WORLD_SIZE - 1 = " + std::to_string(out.world_size - 1)));
  if (const std::string* local = find(env, "LOCAL_RANK")) {
    out.local_rank = static_cast<int>(
        parse_integer("LOCAL_RANK", *local, 0, 1 << 20, "an integer from 0 to 1048576"));
  }
  const std::string* addr = find(env, "MASTER_ADDR");
  const std::string* port = find(env, "MASTER_PORT");
  if (addr) out.master_addr = *addr;
  if (out.world_size > 1) {
    if (!addr || addr->empty()) {
      throw std::invalid_argument(
          "launch environment: MASTER_ADDR is not set; expected the host name or address of rank "
          "0 (WORLD_SIZE is " + std::to_string(out.world_size) + ")");
    }
    if (!port) {
      throw std::invalid_argument(
          "launch environment: MASTER_PORT is not set; expected a free TCP port on MASTER_ADDR "
          "from 1 to 65535 (WORLD_SIZE is " + std::to_string(out.world_size) + ")");
    }
  }
  if (port) {
    out.master_port =
        static_cast<int>(parse_integer("MASTER_PORT", *port, 1, 65535, "an integer from 1 to 65535"));
  }
  return out;
}

LaunchEnv launch_env_from_environment() {
  std::map<std::string, std::string> env;
  for (const char* name : kLaunchVariables) {
    if (const char* value = std::getenv(name)) env[name] = value;
  }
  return parse_launch_env(env);
}

void validate(const ProcessGroupOptions& options) {
  if (!(options.timeout_seconds > 0) || options.timeout_seconds > 1e7) {
    throw std::invalid_argument("ProcessGroupOptions::timeout_seconds is " +
                                std::to_string(options.timeout_seconds) +
                                "; expected a number of seconds > 0");
  }
  if (options.bucket_bytes < 1) {
    throw std::invalid_argument("ProcessGroupOptions::bucket_bytes is " +
                                std::to_string(options.bucket_bytes) + "; expected >= 1");
  }
  if (options.gloo_threads < 1 || options.gloo_threads > 64) {
    throw std::invalid_argument("ProcessGroupOptions::gloo_threads is " +
                                std::to_string(options.gloo_threads) + "; expected 1 to 64");
  }
}

BatchShare batch_share(std::int64_t global, int rank, int world) {
  if (world < 1 || rank < 0 || rank >= world) {
    throw std::invalid_argument("batch_share: rank " + std::to_string(rank) + " of world " +
                                std::to_string(world) + "; expected 0 <= rank < world, world >= 1");
  }
  if (global < world) {
    throw std::invalid_argument("batch_share: global batch " + std::to_string(global) +
                                " is smaller than the world size " + std::to_string(world) +
                                "; expected at least one item per rank");
  }
  const std::int64_t base = global / world, extra = global % world;
  BatchShare share;
  share.count = base + (rank < extra ? 1 : 0);
  share.begin = rank * base + std::min<std::int64_t>(rank, extra);
  share.loss_scale = static_cast<double>(share.count) * world / static_cast<double>(global);
  return share;
}

struct ProcessGroup::Impl {
  LaunchEnv env;
  ProcessGroupOptions options;
  AllReduceStats totals;
  std::int64_t steps = 0;
  bool gradients_checked = false;
#ifdef VC3D_WITH_GLOO
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
#endif

  // "data-parallel <what> on rank r of W failed ...: <cause>"
  [[noreturn]] void fail(const std::string& what, const std::string& cause) const {
    throw DistributedError("data-parallel " + what + " failed on rank " + std::to_string(env.rank) +
                           " of " + std::to_string(env.world_size) +
                           " (a rank exited, was killed, or did not answer within the timeout of " +
                           seconds_text(options.timeout_seconds) + "): " + cause);
  }

#ifdef VC3D_WITH_GLOO
  // Waits for a collective: polls it, yielding the core, for up to 50 ms, then blocks. The
  // collectives of a training step take milliseconds; a blocking wait lets this process's core
  // go idle, and on a virtual machine its caches are then cold when it wakes (docs/distributed.md:
  // the NeRF step of 2 ranks on 2 cores, 37.3 ms blocking against 32.2 ms polling).
  static void wait_for(c10d::Work& work) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(50);
    while (!work.isCompleted() && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    work.wait();
  }

  // Starts every collective of `starts` (in flight together, up to gloo_threads at once), then
  // waits for each; any failure becomes a DistributedError.
  void run_all(const std::string& what,
               const std::vector<std::function<c10::intrusive_ptr<c10d::Work>()>>& starts) {
    try {
      std::vector<c10::intrusive_ptr<c10d::Work>> works;
      for (const auto& start : starts) works.push_back(start());
      for (const auto& work : works) wait_for(*work);
    } catch (const DistributedError&) {
      throw;
    } catch (const std::exception& e) {
      fail(what, first_line(e));
    }
  }

  // Runs one collective and waits for it.
  template <typename Start>
  void run(const std::string& what, Start&& start) {
    run_all(what, {std::function<c10::intrusive_ptr<c10d::Work>()>(std::forward<Start>(start))});
  }

  void all_reduce_flat(torch::Tensor& flat, c10d::ReduceOp op, const std::string& what) {
    std::vector<at::Tensor> tensors{flat};
    c10d::AllreduceOptions opts;
    opts.reduceOp = op;
    run(what, [&] { return group->allreduce(tensors, opts); });
  }

  // Every rank learns the smallest and largest of `values` over the ranks; throws on all ranks
  // (with the same message) when they differ.
  void check_same(const std::vector<std::int64_t>& values, const std::vector<std::string>& names,
                  const std::string& what) {
    const auto n = static_cast<std::int64_t>(values.size());
    torch::Tensor t = torch::empty({2 * n}, torch::kLong);
    for (std::int64_t i = 0; i < n; ++i) {
      t[i] = values[i];
      t[n + i] = -values[i];
    }
    all_reduce_flat(t, c10d::ReduceOp::MAX, what + " (consistency check)");
    for (std::int64_t i = 0; i < n; ++i) {
      const std::int64_t hi = t[i].item<std::int64_t>(), lo = -t[n + i].item<std::int64_t>();
      if (hi != lo) {
        throw DistributedError("data-parallel " + what + ": the ranks disagree on the " +
                               names[i] + " (from " + std::to_string(lo) + " to " +
                               std::to_string(hi) + "; this rank " + std::to_string(env.rank) +
                               " has " + std::to_string(values[i]) +
                               "); expected the same model and options on every rank");
      }
    }
  }
#endif
};

bool distributed_backend_available() {
#ifdef VC3D_WITH_GLOO
  return true;
#else
  return false;
#endif
}

ProcessGroup::ProcessGroup() : impl_(std::make_unique<Impl>()) {}

ProcessGroup::ProcessGroup(const LaunchEnv& env, const ProcessGroupOptions& options)
    : impl_(std::make_unique<Impl>()) {
  validate(options);
  if (env.world_size < 1 || env.rank < 0 || env.rank >= env.world_size) {
    throw std::invalid_argument("ProcessGroup: rank " + std::to_string(env.rank) + " of world " +
                                std::to_string(env.world_size) +
                                "; expected 0 <= rank < world_size");
  }
  impl_->env = env;
  impl_->options = options;
  if (env.world_size == 1) return;
#ifdef VC3D_WITH_GLOO
  const auto timeout = std::chrono::milliseconds(
      static_cast<std::int64_t>(options.timeout_seconds * 1000.0 + 0.5));
  const std::string where = env.master_addr + ":" + std::to_string(env.master_port);
  try {
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<std::uint16_t>(env.master_port);
    store_options.isServer = env.rank == 0;
    store_options.numWorkers = static_cast<std::size_t>(env.world_size);
    store_options.waitWorkers = true;
    store_options.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, store_options);
  } catch (const std::exception& e) {
    impl_->fail("rendezvous at MASTER_ADDR:MASTER_PORT = " + where +
                    (env.rank == 0 ? " (serving the store)" : " (reaching rank 0's store)"),
                first_line(e));
  }
  try {
    auto gloo_options = c10d::ProcessGroupGloo::Options::create(timeout);
    // GLOO_SOCKET_IFNAME picks the interface (as in PyTorch); a loopback master means one
    // machine; else the address this host's name resolves to.
    const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
    const bool loopback = env.master_addr == "localhost" || env.master_addr.rfind("127.", 0) == 0;
    if (ifname && *ifname) {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (loopback) {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    gloo_options->threads = options.gloo_threads;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank,
                                                               env.world_size, gloo_options);
  } catch (const std::exception& e) {
    impl_->fail("connecting the ranks (Gloo, store at " + where + ")", first_line(e));
  }
#else
  throw DistributedError(
      "data-parallel training over " + std::to_string(env.world_size) +
      " ranks needs libtorch's c10d Gloo backend, and this build of vc3d has none (install "
      "libgloo-dev and reconfigure); unset RANK and WORLD_SIZE to train in one process");
#endif
}

ProcessGroup ProcessGroup::from_environment(const ProcessGroupOptions& options) {
  return ProcessGroup(launch_env_from_environment(), options);
}

ProcessGroup::~ProcessGroup() = default;
ProcessGroup::ProcessGroup(ProcessGroup&&) noexcept = default;
ProcessGroup& ProcessGroup::operator=(ProcessGroup&&) noexcept = default;

int ProcessGroup::rank() const { return impl_->env.rank; }
int ProcessGroup::world_size() const { return impl_->env.world_size; }
int ProcessGroup::local_rank() const { return impl_->env.local_rank; }
bool ProcessGroup::distributed() const { return impl_->env.world_size > 1; }
bool ProcessGroup::is_root() const { return impl_->env.rank == 0; }
const ProcessGroupOptions& ProcessGroup::options() const { return impl_->options; }
AllReduceStats ProcessGroup::gradient_totals() const { return impl_->totals; }
std::int64_t ProcessGroup::gradient_steps() const { return impl_->steps; }

AllReduceStats ProcessGroup::average_gradients(const std::vector<torch::Tensor>& parameters) {
  const auto start = common::Clock::now();
  AllReduceStats stats;
  ++impl_->steps;
  if (!distributed()) return stats;
#ifdef VC3D_WITH_GLOO
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> grads;
  std::int64_t elements = 0;
  for (const torch::Tensor& p : parameters) {
    if (!p.defined() || !p.requires_grad()) continue;
    TORCH_CHECK(p.scalar_type() == torch::kFloat || p.scalar_type() == torch::kDouble,
                "average_gradients: parameters must be float or double, got ", p.scalar_type());
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad());
    elements += p.numel();
  }
  if (!impl_->gradients_checked) {
    impl_->check_same({static_cast<std::int64_t>(grads.size()), elements},
                      {"number of parameters with gradients", "number of gradient elements"},
                      "gradient averaging");
    impl_->gradients_checked = true;
  }
  const double inv_world = 1.0 / world_size();
  // Buckets of consecutive gradients of one dtype, up to bucket_bytes each (a larger tensor
  // alone, all-reduced in place), all in flight at once.
  struct Bucket {
    std::vector<at::Tensor> flat;     // one flat tensor (c10d takes a list)
    std::size_t first = 0, last = 0;  // gradients [first, last) copied into `flat`
    bool in_place = false;
  };
  std::vector<Bucket> buckets;
  const auto limit = static_cast<std::size_t>(impl_->options.bucket_bytes);
  std::size_t i = 0;
  while (i < grads.size()) {
    std::size_t j = i;
    std::size_t bytes = 0;
    while (j < grads.size() && grads[j].scalar_type() == grads[i].scalar_type() &&
           (j == i || bytes + grads[j].nbytes() <= limit)) {
      bytes += grads[j].nbytes();
      ++j;
    }
    if (j == i + 1 && grads[i].is_contiguous()) {
      buckets.push_back({{grads[i].view({-1})}, i, j, true});
    } else {
      std::vector<torch::Tensor> parts;
      for (std::size_t k = i; k < j; ++k) parts.push_back(grads[k].reshape({-1}));
      buckets.push_back({{torch::cat(parts)}, i, j, false});
    }
    stats.bytes += static_cast<std::int64_t>(bytes);
    i = j;
  }
  std::vector<std::function<c10::intrusive_ptr<c10d::Work>()>> starts;
  c10d::AllreduceOptions opts;
  opts.reduceOp = c10d::ReduceOp::SUM;
  for (Bucket& b : buckets) starts.push_back([&] { return impl_->group->allreduce(b.flat, opts); });
  impl_->run_all("gradient all-reduce", starts);
  for (const Bucket& b : buckets) {
    b.flat[0].mul_(inv_world);
    if (b.in_place) continue;
    std::int64_t offset = 0;
    for (std::size_t k = b.first; k < b.last; ++k) {
      const std::int64_t n = grads[k].numel();
      grads[k].copy_(b.flat[0].narrow(0, offset, n).view_as(grads[k]));
      offset += n;
    }
  }
  stats.buckets = static_cast<int>(buckets.size());
#endif
  stats.seconds = common::seconds_since(start);
  impl_->totals.bytes += stats.bytes;
  impl_->totals.buckets += stats.buckets;
  impl_->totals.seconds += stats.seconds;
  return stats;
}

void ProcessGroup::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (root < 0 || root >= world_size()) {
    throw std::invalid_argument("broadcast: root " + std::to_string(root) +
                                "; expected a rank from 0 to " + std::to_string(world_size() - 1));
  }
  if (!distributed()) return;
#ifdef VC3D_WITH_GLOO
  torch::NoGradGuard no_grad;
  std::int64_t elements = 0;
  for (const torch::Tensor& t : tensors) {
    TORCH_CHECK(t.defined(), "broadcast: an undefined tensor");
    elements += t.numel();
  }
  impl_->check_same({static_cast<std::int64_t>(tensors.size()), elements},
                    {"number of tensors to broadcast", "number of elements to broadcast"},
                    "broadcast");
  // One flat buffer per dtype (bool as uint8), in the order of first appearance.
  std::vector<torch::ScalarType> types;
  for (const torch::Tensor& t : tensors) {
    const auto type = t.scalar_type() == torch::kBool ? torch::kByte : t.scalar_type();
    if (std::find(types.begin(), types.end(), type) == types.end()) types.push_back(type);
  }
  for (const auto type : types) {
    std::vector<torch::Tensor> members, parts;
    for (const torch::Tensor& t : tensors) {
      const auto own = t.scalar_type() == torch::kBool ? torch::kByte : t.scalar_type();
      if (own != type || t.numel() == 0) continue;
      members.push_back(t);
      parts.push_back(t.reshape({-1}).to(type));
    }
    if (members.empty()) continue;
    torch::Tensor flat = parts.size() == 1 ? parts[0].contiguous().clone() : torch::cat(parts);
    std::vector<at::Tensor> list{flat};
    c10d::BroadcastOptions opts;
    opts.rootRank = root;
    impl_->run("broadcast", [&] { return impl_->group->broadcast(list, opts); });
    std::int64_t offset = 0;
    for (const torch::Tensor& t : members) {
      const std::int64_t n = t.numel();
      const_cast<torch::Tensor&>(t).copy_(flat.narrow(0, offset, n).view(t.sizes()).to(t.scalar_type()));
      offset += n;
    }
  }
#endif
}

void ProcessGroup::all_reduce(const torch::Tensor& tensor, ReduceOp op) {
  TORCH_CHECK(tensor.defined(), "all_reduce: an undefined tensor");
  const auto type = tensor.scalar_type();
  TORCH_CHECK(type == torch::kFloat || type == torch::kDouble || type == torch::kLong ||
                  type == torch::kInt,
              "all_reduce: expected a float, double, int64 or int32 tensor, got ", type);
  if (!distributed()) return;
#ifdef VC3D_WITH_GLOO
  torch::NoGradGuard no_grad;
  torch::Tensor flat = tensor.is_contiguous() ? tensor.view({-1}) : tensor.reshape({-1}).clone();
  const c10d::ReduceOp reduce = op == ReduceOp::sum   ? c10d::ReduceOp::SUM
                                : op == ReduceOp::max ? c10d::ReduceOp::MAX
                                                      : c10d::ReduceOp::MIN;
  impl_->all_reduce_flat(flat, reduce, "all-reduce");
  if (!tensor.is_contiguous()) const_cast<torch::Tensor&>(tensor).copy_(flat.view(tensor.sizes()));
#endif
}

bool ProcessGroup::any(bool flag) {
  if (!distributed()) return flag;
  torch::Tensor t = torch::full({1}, flag ? 1 : 0, torch::kInt);
  all_reduce(t, ReduceOp::max);
  return t.item<int>() != 0;
}

void ProcessGroup::barrier() {
  if (!distributed()) return;
#ifdef VC3D_WITH_GLOO
  impl_->run("barrier", [&] { return impl_->group->barrier(); });
#endif
}

namespace {

// y = sum over the ranks of x; the backward sums the ranks' output gradients likewise (the
// gradient of sum_s L_s with respect to rank r's x, each rank's L_s seeing the shared sum).
struct AllReduceSum : public torch::autograd::Function<AllReduceSum> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               std::int64_t group_address) {
    ctx->saved_data["group"] = group_address;
    torch::Tensor y = x.detach().clone();
    reinterpret_cast<ProcessGroup*>(group_address)->all_reduce(y, ReduceOp::sum);
    return y;
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad) {
    auto* group = reinterpret_cast<ProcessGroup*>(ctx->saved_data["group"].toInt());
    torch::Tensor g = grad[0].contiguous().clone();
    group->all_reduce(g, ReduceOp::sum);
    return {g, torch::Tensor()};
  }
};

torch::Tensor all_reduce_sum(ProcessGroup& group, const torch::Tensor& x) {
  return AllReduceSum::apply(x, static_cast<std::int64_t>(reinterpret_cast<std::intptr_t>(&group)));
}

}  // namespace

torch::Tensor sync_batch_norm(ProcessGroup& group, torch::nn::BatchNorm2dImpl& bn,
                              const torch::Tensor& input) {
  if (!group.distributed() || !bn.is_training()) return bn.forward(input);
  TORCH_CHECK(input.dim() == 4, "sync_batch_norm: input has shape ", input.sizes(),
              "; expected (N, C, H, W)");
  TORCH_CHECK(bn.weight.defined() && bn.bias.defined() && bn.running_mean.defined() &&
                  bn.running_var.defined(),
              "sync_batch_norm: expected a BatchNorm2d with affine parameters and running statistics");
  const std::int64_t C = input.size(1);
  const std::vector<std::int64_t> dims{0, 2, 3};
  // Pass 1: global mean (the local sums and the local count in one all-reduce).
  const double local_count = static_cast<double>(input.numel() / std::max<std::int64_t>(C, 1));
  torch::Tensor packed = torch::cat(
      {input.sum(dims), torch::full({1}, local_count, input.options())});
  packed = all_reduce_sum(group, packed);
  const torch::Tensor total = packed.narrow(0, C, 1).detach();
  const double count = total.item<double>();
  const torch::Tensor mean = packed.narrow(0, 0, C) / total;
  // Pass 2: biased variance about the global mean.
  const torch::Tensor centred = input - mean.view({1, C, 1, 1});
  const torch::Tensor var = all_reduce_sum(group, centred.pow(2).sum(dims)) / total;
  const double eps = bn.options.eps();
  const torch::Tensor out = centred * (var + eps).rsqrt().view({1, C, 1, 1}) *
                                bn.weight.view({1, C, 1, 1}) +
                            bn.bias.view({1, C, 1, 1});
  {
    torch::NoGradGuard no_grad;
    double factor = bn.options.momentum().has_value() ? *bn.options.momentum() : 0.0;
    if (bn.num_batches_tracked.defined()) {
      bn.num_batches_tracked += 1;
      if (!bn.options.momentum().has_value()) factor = 1.0 / bn.num_batches_tracked.item<double>();
    }
    const double unbiased = count > 1 ? count / (count - 1) : 1.0;
    bn.running_mean.mul_(1 - factor).add_(mean.detach(), factor);
    bn.running_var.mul_(1 - factor).add_(var.detach() * unbiased, factor);
  }
  return out;
}

}  // namespace vc3d::learning
