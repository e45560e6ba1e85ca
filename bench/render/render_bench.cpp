// vc3d-bench-render: volume rendering speed of the course's box (256x256) against samples per
// ray and chunk size, next to the memory-copy bandwidth of this machine measured in the same run,
// compositing (fused kernel, torch ops, naive per-sample loop), and speed against error (PSNR
// against a 1024-sample render). Prints JSON on stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <torch/types.h>
#include <torch/utils.h>

#include "tool_main.h"
#include "vc3d/rendering.h"

namespace vr = vc3d::rendering;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Best of `repeats` wall times of f().
template <typename F>
double best_time(int repeats, F&& f) {
  double best = INFINITY;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, seconds_since(t0));
  }
  return best;
}

// The box with a true (sampling-independent) density, VolSDF's sigma = Psi_beta(-s) / beta
// (Yariv et al. 2021), where Psi_beta(-s) is exactly the course's opacity a(s) at alpha = 1. Unlike
// the course's per-sample opacity, its renders converge as the samples per ray grow.
struct VolSdfBox : vr::Field {
  std::shared_ptr<vr::BoxSdf> box = std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0},
                                                                 std::array<double, 3>{1.75, 1.75, 1.75});
  double beta = 0.05;
  vr::FieldOutput forward(const vr::FieldSamples& samples) override {
    const auto s = box->forward(samples.points);
    const auto a = torch::where(s > 0, 0.5 * torch::exp(-s.clamp_min(0) / beta),
                                1 - 0.5 * torch::exp(s.clamp_max(0) / beta));
    return {a / beta, samples.points.abs().clamp(0.02, 0.98)};
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-bench-render: volume renderer speed and error on the course's box (JSON)"};
  int threads = 0, size = 256, repeats = 2, reference_samples = 1024;
  app.add_option("--threads", threads, "worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_option("--size", size, "image width and height")->check(CLI::Range(8, 2048));
  app.add_option("--repeats", repeats, "timed runs per setting (best is reported)")->check(CLI::Range(1, 20));
  app.add_option("--reference-samples", reference_samples, "samples per ray of the reference render")
      ->check(CLI::Range(128, 8192));
  bool no_speed = false;
  app.add_flag("--no-speed", no_speed, "skip the speed sweep (speed against error only)");
  CLI11_PARSE(app, argc, argv);
  const int n_threads = vc3d::tools::configure_threads(threads);
  torch::NoGradGuard no_grad;

  // Memory-copy bandwidth: 256 MiB float copy, read + write counted.
  const auto src = torch::rand({64 * 1024 * 1024});
  auto dst = torch::empty_like(src);
  const double t_copy = best_time(3, [&] { dst.copy_(src); });
  const double copy_gbs = 2.0 * double(src.numel()) * 4.0 / t_copy / 1e9;

  auto box = std::make_shared<vr::SdfVolume>(
      std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0}, std::array<double, 3>{1.75, 1.75, 1.75}));
  const auto camera = vr::orbit_cameras({20, 3.0, false, 2.0, 1.0, {size, size}})[3];
  const double rays = double(size) * size;

  std::ostringstream json;
  json << std::setprecision(5);
  json << "{\n  \"benchmark\": \"render\",\n  \"scene\": \"box (configs/box.yaml), orbit view 3\",\n"
       << "  \"image_size\": [" << size << ", " << size << "],\n  \"threads\": " << n_threads
       << ",\n  \"memcpy_GBps\": " << copy_gbs << ",\n  \"speed\": [";

  // Speed: samples per ray x chunk size.
  bool first = true;
  for (int S : {64, 128}) {
    if (no_speed) break;
    const vr::StratifiedSampler sampler(S, 0.0, 5.0);
    for (std::int64_t chunk : {1024, 4096, 16384, 32768, 65536}) {
      vr::RenderOptions options;
      options.chunk_size = chunk;
      const double t = best_time(repeats, [&] { vr::render(*box, sampler, camera, options); });
      // Ratio against a trivial kernel moving one float per sample (read + write) at memcpy speed.
      const double samples_per_s = rays * S / t;
      json << (first ? "\n" : ",\n") << "    {\"samples_per_ray\": " << S << ", \"chunk_size\": " << chunk
           << ", \"seconds\": " << t << ", \"rays_per_s\": " << rays / t
           << ", \"samples_per_s\": " << samples_per_s
           << ", \"ratio_to_one_float_memcpy_per_sample\": " << samples_per_s / (copy_gbs * 1e9 / 8.0) << "}";
      first = false;
    }
  }
  json << "\n  ],\n";

  // Compositing alone: the fused kernel against the same formula in torch ops and against the
  // naive per-sample recurrence (the course's formula as a loop of torch ops over samples),
  // forward alone and forward + backward.
  {
    const std::int64_t R = 65536, S = 64;
    const auto deltas = torch::rand({R, S}) * 0.1;
    const auto sigmas = torch::rand({R, S}) * 10;
    const auto probe = torch::rand({R, S});
    auto naive = [&](const torch::Tensor& s) {
      auto T = torch::ones({R});
      std::vector<torch::Tensor> w;
      for (std::int64_t i = 0; i < S; ++i) {
        const auto a = torch::exp(-s.select(1, i) * deltas.select(1, i));
        w.push_back(T * (1 - a));
        T = T * a;
      }
      return torch::stack(w, 1);
    };
    auto backend = [&](vr::WeightsBackend b) {
      return [&deltas, b](const torch::Tensor& s) { return vr::compute_weights(deltas, s, b); };
    };
    const std::pair<const char*, std::function<torch::Tensor(const torch::Tensor&)>> variants[] = {
        {"fused", backend(vr::WeightsBackend::Fused)},
        {"torch_ops", backend(vr::WeightsBackend::TorchOps)},
        {"naive_loop", naive}};
    const auto reference = naive(sigmas.to(torch::kDouble)).to(torch::kFloat);
    json << "  \"compute_weights\": {\"rays\": " << R << ", \"samples\": " << S << ", \"variants\": [";
    bool first_variant = true;
    for (const auto& [name, f] : variants) {
      const double forward = best_time(std::max(repeats, 3), [&] {
        torch::NoGradGuard no_grad;
        f(sigmas);
      });
      const double both = best_time(std::max(repeats, 3), [&] {
        torch::AutoGradMode enable_grad(true);  // main() runs under NoGradGuard
        auto s = sigmas.clone().requires_grad_(true);
        (f(s) * probe).sum().backward();
      });
      torch::NoGradGuard no_grad;
      const double diff = (f(sigmas) - reference).abs().max().item<double>();
      json << (first_variant ? "" : ", ") << "{\"name\": \"" << name
           << "\", \"forward_seconds\": " << forward << ", \"forward_backward_seconds\": " << both
           << ", \"max_abs_diff_vs_double\": " << diff << "}";
      first_variant = false;
    }
    json << "]},\n";
  }

  // Speed against error: PSNR of the colour against a reference_samples render, for the course's
  // per-sample opacity (box.yaml) and for a true density (VolSDF) of the same box.
  // Chunks of 4096 rays keep the 1024-sample reference under ~0.5 GB.
  vr::RenderOptions small_chunks;
  small_chunks.chunk_size = 4096;
  VolSdfBox volsdf;
  const std::pair<const char*, vr::Field*> fields[] = {{"course_sdf_volume", box.get()},
                                                       {"volsdf_density", &volsdf}};
  json << "  \"speed_vs_error\": [";
  first = true;
  for (const auto& [name, field] : fields) {
    const auto t_ref0 = Clock::now();
    const auto reference =
        vr::render(*field, vr::StratifiedSampler(reference_samples, 0.0, 5.0), camera, small_chunks);
    const double t_ref = seconds_since(t_ref0);
    for (int S : {16, 32, 64, 128, 256, 512}) {
      const vr::StratifiedSampler sampler(S, 0.0, 5.0);
      vr::RenderOutput out;
      const double t = best_time(1, [&] { out = vr::render(*field, sampler, camera, small_chunks); });
      json << (first ? "\n" : ",\n") << "    {\"field\": \"" << name << "\", \"samples_per_ray\": " << S
           << ", \"seconds\": " << t << ", \"reference_samples\": " << reference_samples
           << ", \"reference_seconds\": " << t_ref << ", \"speedup_vs_reference\": " << t_ref / t
           << ", \"psnr_color_dB\": " << std::min(999.0, vr::psnr(out.color, reference.color))
           << ", \"mean_abs_depth_error\": " << (out.depth - reference.depth).abs().mean().item<double>()
           << "}";
      first = false;
    }
  }
  json << "\n  ]\n}\n";
  std::cout << json.str();
  return 0;
}
