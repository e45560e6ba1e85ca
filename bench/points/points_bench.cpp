// bench/points: forward+backward time and peak memory of chamfer_distance and hausdorff_distance
// for B=8 at N=M=1k, 4k, 16k and B=1 at 1e5 and 1e6, next to a brute-force torch::cdist version,
// Open3D's compute_point_cloud_distance (when python3-open3d is installed) and a bare nanoflann
// kd-tree query of the same points, all in the same run. Prints JSON on stdout.
//
// Usage: vc3d-bench-points [--threads N] [--quick] [--max-n N]
#include <malloc.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nanoflann.hpp>
#include <nlohmann/json.hpp>
#include <torch/types.h>
#include <torch/utils.h>

#include "tool_main.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/learning.h"

namespace vl = vc3d::learning;
using Clock = std::chrono::steady_clock;

namespace {

// Resident and peak resident memory of this process, bytes (/proc/self/status).
std::pair<double, double> rss_and_peak() {
  std::ifstream in("/proc/self/status");
  std::string line;
  double rss = 0, hwm = 0;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) rss = std::stod(line.substr(6)) * 1024;
    if (line.rfind("VmHWM:", 0) == 0) hwm = std::stod(line.substr(6)) * 1024;
  }
  return {rss, hwm};
}
// Resets the peak (VmHWM) to the current RSS (Linux clear_refs, value 5).
void reset_peak() {
  std::ofstream("/proc/self/clear_refs") << "5";
}

struct Measure {
  double seconds = 0;     // best of the repetitions
  double peak_bytes = 0;  // peak RSS above the RSS before the first repetition
  double value = 0;       // sum of the per-item results (for the error columns)
};

template <typename F>
Measure measure(int reps, F&& f) {
  Measure m;
  m.seconds = 1e300;
  malloc_trim(0);  // return freed heap pages, so the peak below counts this case's memory only
  reset_peak();
  const double before = rss_and_peak().first;
  for (int r = 0; r < reps; ++r) {
    const auto t = Clock::now();
    m.value = f();
    m.seconds = std::min(m.seconds, std::chrono::duration<double>(Clock::now() - t).count());
  }
  m.peak_bytes = std::max(0.0, rss_and_peak().second - before);
  return m;
}

// Bare kd-tree query: nanoflann's own KNNResultSet, tree on each cloud, query the other, both ways.
struct Adaptor {
  const float* p;
  size_t n;
  size_t kdtree_get_point_count() const { return n; }
  float kdtree_get_pt(uint32_t i, size_t d) const { return p[3 * i + d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor, float, uint32_t>,
                                                 Adaptor, 3, uint32_t>;
double bare_kd_chamfer(const torch::Tensor& x, const torch::Tensor& y) {
  const int64_t B = x.size(0);
  double total = 0;
  for (int64_t b = 0; b < B; ++b) {
    for (int dir = 0; dir < 2; ++dir) {
      const torch::Tensor q = dir == 0 ? x[b] : y[b], r = dir == 0 ? y[b] : x[b];
      Adaptor a{r.data_ptr<float>(), static_cast<size_t>(r.size(0))};
      Tree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(10));
      const float* pq = q.data_ptr<float>();
      const int64_t n = q.size(0);
      double sum = 0;
#pragma omp parallel for reduction(+ : sum) schedule(dynamic, 256)
      for (int64_t i = 0; i < n; ++i) {
        uint32_t idx;
        float d2;
        nanoflann::KNNResultSet<float, uint32_t> rs(1);
        rs.init(&idx, &d2);
        tree.findNeighbors(rs, pq + 3 * i, nanoflann::SearchParams(32, 0.0f, false));
        sum += d2;
      }
      total += sum / n;
    }
  }
  return total;
}

double cdist_chamfer(const torch::Tensor& x0, const torch::Tensor& y0, bool hausdorff) {
  const torch::Tensor x = x0.detach().clone().requires_grad_(true), y = y0.detach().clone().requires_grad_(true);
  const torch::Tensor d = torch::cdist(x, y);
  torch::Tensor v;
  if (hausdorff)
    v = torch::max(std::get<0>(d.min(2)).amax(1), std::get<0>(d.min(1)).amax(1));
  else
    v = std::get<0>(d.min(2)).pow(2).mean(1) + std::get<0>(d.min(1)).pow(2).mean(1);
  const torch::Tensor s = v.sum();
  s.backward();
  return s.item<double>();
}

double op(const torch::Tensor& x0, const torch::Tensor& y0, bool hausdorff, vl::NeighborMethod method) {
  const torch::Tensor x = x0.detach().clone().requires_grad_(true), y = y0.detach().clone().requires_grad_(true);
  const vl::NeighborOptions o{method};
  const torch::Tensor s = (hausdorff ? vl::hausdorff_distance(x, y, o) : vl::chamfer_distance(x, y, true, o)).sum();
  s.backward();
  return s.item<double>();
}

nlohmann::json entry(const Measure& m, double reference) {
  return {{"seconds", m.seconds}, {"peak_mib", m.peak_bytes / (1 << 20)},
          {"rel_error_vs_reference", reference != 0 ? std::abs(m.value - reference) / std::abs(reference) : 0.0}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-bench-points: Chamfer/Hausdorff ops vs torch::cdist, Open3D and a bare kd-tree query (JSON)"};
  int threads = 0;
  bool quick = false;
  long long max_n = 1000000;
  std::string python = "/usr/bin/python3";
  app.add_option("--threads", threads, "threads (0: all)");
  app.add_flag("--quick", quick, "small sizes only (1k, 4k, 1e5), one repetition");
  app.add_option("--max-n", max_n, "skip cases with more points per cloud");
  app.add_option("--python", python, "Python with open3d for the Open3D peer");
  CLI11_PARSE(app, argc, argv);
  const int used_threads = vc3d::tools::configure_threads(threads);

  struct Case {
    int64_t B, N;
  };
  std::vector<Case> cases = {{8, 1000}, {8, 4000}, {8, 16000}, {1, 100000}, {1, 1000000}};
  if (quick) cases = {{8, 1000}, {8, 4000}, {1, 100000}};
  const bool open3d = std::system((python + " -c 'import open3d' > /dev/null 2>&1").c_str()) == 0;

  nlohmann::json out;
  out["threads"] = used_threads;
  out["units"] = {{"seconds", "best of the repetitions, forward + backward (peers: what they offer)"},
                  {"peak_mib", "peak RSS above the RSS before the case"},
                  {"rel_error_vs_reference", "relative difference of the summed value to the double-precision "
                                             "brute-force reference (bare kd-tree value where brute force is skipped)"}};
  out["open3d"] = open3d ? "available (python3-open3d, forward only: no gradient)"
                         : "unavailable: apt-get install python3-open3d (benchmark only)";
  // Where brute force beats the kd-tree (sets vl::kAutoBruteForcePairs): B=32, N=M small.
  out["crossover"] = nlohmann::json::array();
  for (const int64_t n : {16, 32, 64, 128, 256, 512}) {
    torch::manual_seed(1);
    const torch::Tensor x = torch::rand({32, n, 3}), y = torch::rand({32, n, 3});
    const Measure b = measure(quick ? 3 : 10, [&] { return op(x, y, false, vl::NeighborMethod::BruteForce); });
    const Measure k = measure(quick ? 3 : 10, [&] { return op(x, y, false, vl::NeighborMethod::KdTree); });
    out["crossover"].push_back({{"B", 32}, {"N", n}, {"brute_force_seconds", b.seconds}, {"kd_tree_seconds", k.seconds},
                                {"auto_method", vl::resolve_method(vl::NeighborMethod::Auto, n, n) ==
                                                        vl::NeighborMethod::KdTree ? "kd_tree" : "brute_force"}});
  }
  out["cases"] = nlohmann::json::array();
  for (const Case& c : cases) {
    if (c.N > max_n) continue;
    torch::manual_seed(0);
    const torch::Tensor x = torch::rand({c.B, c.N, 3}), y = torch::rand({c.B, c.N, 3});
    const int reps = quick ? 1 : (c.N >= 1000000 ? 1 : (c.N >= 100000 ? 2 : 5));
    const double pairs = static_cast<double>(c.B) * c.N * c.N;
    nlohmann::json row = {{"B", c.B}, {"N", c.N}, {"M", c.N}, {"repetitions", reps},
                          {"auto_method", vl::resolve_method(vl::NeighborMethod::Auto, c.N, c.N) ==
                                                  vl::NeighborMethod::KdTree ? "kd_tree" : "brute_force"}};
    std::cerr << "vc3d-bench-points: B=" << c.B << " N=M=" << c.N << "\n";
    const Measure kd = measure(reps, [&] { return bare_kd_chamfer(x, y); });
    // Reference values: double-precision brute force where affordable, else the bare kd-tree.
    double ref_cd = kd.value, ref_hd = 0;
    const bool brute_ok = pairs <= 2.5e9;
    if (brute_ok) {
      torch::NoGradGuard g;
      const auto xd = x.to(torch::kDouble), yd = y.to(torch::kDouble);
      ref_cd = vl::chamfer_distance(xd, yd, true, {vl::NeighborMethod::BruteForce}).sum().item<double>();
      ref_hd = vl::hausdorff_distance(xd, yd, {vl::NeighborMethod::BruteForce}).sum().item<double>();
    } else {
      torch::NoGradGuard g;
      ref_hd = vl::hausdorff_distance(x.to(torch::kDouble), y.to(torch::kDouble), {vl::NeighborMethod::KdTree})
                   .sum().item<double>();
    }
    row["bare_kd_tree_query"] = entry(kd, ref_cd);
    for (const bool hd : {false, true}) {
      const std::string name = hd ? "hausdorff" : "chamfer";
      const double ref = hd ? ref_hd : ref_cd;
      nlohmann::json r;
      const Measure ours = measure(reps, [&] { return op(x, y, hd, vl::NeighborMethod::Auto); });
      r["vc3d_auto"] = entry(ours, ref);
      if (brute_ok)
        r["vc3d_brute_force"] = entry(measure(reps, [&] { return op(x, y, hd, vl::NeighborMethod::BruteForce); }), ref);
      else
        r["vc3d_brute_force"] = {{"skipped", "more than 2.5e9 pairs"}};
      r["vc3d_kd_tree"] = entry(measure(reps, [&] { return op(x, y, hd, vl::NeighborMethod::KdTree); }), ref);
      const double cdist_bytes = 3.0 * 4 * pairs;  // distance matrix, its gradient, the min mask
      if (cdist_bytes <= 3.0 * (1LL << 30)) {
        const Measure cd = measure(1, [&] { return cdist_chamfer(x, y, hd); });  // slow: one run
        r["torch_cdist"] = entry(cd, ref);
        r["speedup_vs_cdist"] = cd.seconds / ours.seconds;
      } else {
        r["torch_cdist"] = {{"skipped", "needs about " + std::to_string(static_cast<long long>(cdist_bytes / (1 << 30))) +
                                            " GiB for the B x N x M matrix and its gradient"}};
      }
      r["ratio_to_bare_kd_tree_query"] = ours.seconds / kd.seconds;
      row[name] = r;
    }
    if (open3d) {
      const auto dir = std::filesystem::temp_directory_path();
      const auto xf = dir / "points_bench_x.bin", yf = dir / "points_bench_y.bin";
      std::ofstream(xf, std::ios::binary).write(reinterpret_cast<const char*>(x.data_ptr<float>()), x.numel() * 4);
      std::ofstream(yf, std::ios::binary).write(reinterpret_cast<const char*>(y.data_ptr<float>()), y.numel() * 4);
      const std::string cmd = python + " " + VC3D_OPEN3D_SCRIPT + " " + xf.string() + " " + yf.string() + " " +
                              std::to_string(c.B) + " " + std::to_string(c.N) + " " + std::to_string(c.N) + " " +
                              std::to_string(reps);
      std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
      std::string text;
      char buf[4096];
      while (pipe && fgets(buf, sizeof buf, pipe.get())) text += buf;
      const auto j = nlohmann::json::parse(text, nullptr, false);
      if (!j.is_discarded() && j.contains("seconds")) {
        double sum = 0;
        for (double v : j["chamfer"]) sum += v;
        row["open3d_forward_only"] = {{"seconds", j["seconds"]}, {"version", j["version"]},
                                      {"rel_error_vs_reference", std::abs(sum - ref_cd) / ref_cd}};
        row["chamfer"]["speedup_vs_open3d"] = j["seconds"].get<double>() / row["chamfer"]["vc3d_auto"]["seconds"].get<double>();
      } else {
        row["open3d_forward_only"] = {{"skipped", "the Open3D script failed"}};
      }
      std::filesystem::remove(xf);
      std::filesystem::remove(yf);
    }
    out["cases"].push_back(row);
  }
  std::cout << out.dump(1) << std::endl;
  return 0;
}
