// vc3d's libtorch ops for Python: torch tensors cross through libtorch_python's type caster
// (<torch/extension.h>), so the tensors Python sees are the C++ op's outputs, with their C++
// autograd nodes: loss.backward() in Python runs vc3d's own backward kernels.
#include <chrono>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <torch/extension.h>

#include "bindings.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/f_score.h"
#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/learning/nearest_neighbors.h"
#include "vc3d/rendering/compositing.h"
#include "vc3d/rendering/nerf/grid_encoding.h"

namespace py = pybind11;
namespace vl = vc3d::learning;
namespace vr = vc3d::rendering;

namespace {

// Runs `f` without the GIL (the ops are OpenMP C++; the tensors are already converted) and turns
// the c10::Error of an argument check (TORCH_CHECK) into ValueError with the library's message.
template <typename F>
auto call(F&& f) -> decltype(f()) {
  try {
    py::gil_scoped_release release;
    return f();
  } catch (const c10::TypeError& e) {
    throw py::type_error(e.what_without_backtrace());
  } catch (const c10::IndexError& e) {
    throw py::index_error(e.what_without_backtrace());
  } catch (const c10::Error& e) {
    throw py::value_error(e.what_without_backtrace());
  }
}

vl::NeighborOptions neighbor_options(const std::string& method) {
  if (method == "auto") return {vl::NeighborMethod::Auto};
  if (method == "brute_force") return {vl::NeighborMethod::BruteForce};
  if (method == "kd_tree") return {vl::NeighborMethod::KdTree};
  throw std::invalid_argument("method = '" + method + "'; expected 'auto', 'brute_force' or 'kd_tree'");
}

vr::WeightsBackend weights_backend(const std::string& backend) {
  if (backend == "auto") return vr::WeightsBackend::Auto;
  if (backend == "fused") return vr::WeightsBackend::Fused;
  if (backend == "torch_ops") return vr::WeightsBackend::TorchOps;
  throw std::invalid_argument("backend = '" + backend + "'; expected 'auto', 'fused' or 'torch_ops'");
}

vr::nerf::GridEncodingOptions grid_options(int n_levels, int n_features, int log2_table_size,
                                           int base_resolution, int max_resolution) {
  vr::nerf::GridEncodingOptions o;
  o.n_levels = n_levels;
  o.n_features = n_features;
  o.log2_table_size = log2_table_size;
  o.base_resolution = base_resolution;
  o.max_resolution = max_resolution;
  vr::nerf::validate(o);  // std::invalid_argument naming the field -> ValueError
  return o;
}

// The C++ side of the Python-overhead benchmark (tests/python/bench_chamfer.py): the loop of
// bench/points' `op` (fresh leaf copies, forward, sum, backward) timed in C++, one entry per
// repetition, seconds.
std::vector<double> time_chamfer_cpp(const torch::Tensor& x0, const torch::Tensor& y0, bool squared,
                                     const std::string& method, int repetitions) {
  if (repetitions < 1)
    throw std::invalid_argument("repetitions = " + std::to_string(repetitions) + "; expected >= 1");
  const vl::NeighborOptions options = neighbor_options(method);
  std::vector<double> seconds;
  for (int r = 0; r < repetitions; ++r) {
    const auto start = std::chrono::steady_clock::now();
    const torch::Tensor x = x0.detach().clone().requires_grad_(true);
    const torch::Tensor y = y0.detach().clone().requires_grad_(true);
    const torch::Tensor s = vl::chamfer_distance(x, y, squared, options).sum();
    s.backward();
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return seconds;
}

}  // namespace

namespace vc3d::python {

void bind_ops(py::module_& m) {
  // --- learning: point-set distances ------------------------------------------------------
  m.def(
      "chamfer_distance",
      [](const torch::Tensor& x, const torch::Tensor& y, bool squared, const std::string& method) {
        const auto options = neighbor_options(method);
        return call([&] { return vl::chamfer_distance(x, y, squared, options); });
      },
      py::arg("x"), py::arg("y"), py::arg("squared") = true, py::kw_only(), py::arg("method") = "auto",
      R"(Chamfer distance  1/N sum_i min_j d(x_i, y_j) + 1/M sum_j min_i d(y_j, x_i).

d = |.|^2 when squared (the default, PyTorch3D's chamfer_distance), |.| otherwise.
x: (B, N, 3) or (N, 3), y: (B, M, 3) or (M, 3) (both batched or neither), float32 or float64,
CPU, finite, N, M >= 1. Returns (B,) or a scalar; differentiable in x and y through vc3d's C++
backward (each point moves towards its nearest neighbour, lowest index among exact ties).
Exact at every size: brute force for small clouds, a kd-tree above (O(N + M) memory).
method: 'auto', 'brute_force' or 'kd_tree' (all exact).
Raises ValueError on a bad shape, dtype, device, empty or non-finite cloud.)");

  m.def(
      "hausdorff_distance",
      [](const torch::Tensor& x, const torch::Tensor& y, const std::string& method) {
        const auto options = neighbor_options(method);
        return call([&] { return vl::hausdorff_distance(x, y, options); });
      },
      py::arg("x"), py::arg("y"), py::kw_only(), py::arg("method") = "auto",
      R"(Symmetric Hausdorff distance max(max_i min_j |x_i - y_j|, max_j min_i |y_j - x_i|).

Shapes, dtypes and errors as chamfer_distance. Differentiable: the gradient reaches the one pair
that attains the maximum (ties: lowest index, the x -> y side first); zero when the distance is 0.)");

  m.def(
      "directed_hausdorff_distance",
      [](const torch::Tensor& x, const torch::Tensor& y, const std::string& method) {
        const auto options = neighbor_options(method);
        return call([&] { return vl::directed_hausdorff_distance(x, y, options); });
      },
      py::arg("x"), py::arg("y"), py::kw_only(), py::arg("method") = "auto",
      "One-sided Hausdorff distance max_i min_j |x_i - y_j|; as hausdorff_distance, not symmetric.");

  m.def(
      "_f_score",
      [](const torch::Tensor& pred, const torch::Tensor& ref, double threshold, const std::string& method) {
        const auto options = neighbor_options(method);
        const vl::FScore f = call([&] { return vl::f_score(pred, ref, threshold, options); });
        return py::make_tuple(f.precision, f.recall, f.fscore);
      },
      py::arg("pred"), py::arg("ref"), py::arg("threshold"), py::kw_only(), py::arg("method") = "auto",
      "(precision, recall, fscore) of pred against ref at threshold; vc3d.f_score wraps it.");

  // --- rendering: compositing -------------------------------------------------------------
  m.def(
      "compute_weights",
      [](const torch::Tensor& deltas, const torch::Tensor& densities, const std::string& backend) {
        const auto b = weights_backend(backend);
        return call([&] { return vr::compute_weights(deltas, densities, b); });
      },
      py::arg("deltas"), py::arg("densities"), py::kw_only(), py::arg("backend") = "auto",
      R"(Compositing weights w_i = T_i (1 - exp(-sigma_i delta_i)), T_i = exp(-sum_{j<i} sigma_j delta_j).

deltas, densities: (..., S), samples on the last axis, >= 0, float32 or float64. Returns (..., S),
differentiable. backend: 'auto' (the fused C++ kernel where it applies), 'fused' (one pass per ray
forward and backward, first derivatives) or 'torch_ops' (torch ops, higher derivatives).)");

  m.def(
      "aggregate",
      [](const torch::Tensor& weights, const torch::Tensor& values) {
        return call([&] { return vr::aggregate(weights, values); });
      },
      py::arg("weights"), py::arg("values"),
      "Weighted sum over samples sum_i w_i v_i: weights (..., S), values (..., S, C) -> (..., C).");

  m.def(
      "deltas_from_lengths",
      [](const torch::Tensor& lengths, double last_delta) {
        return call([&] { return vr::deltas_from_lengths(lengths, last_delta); });
      },
      py::arg("sample_lengths"), py::arg("last_delta") = 1e10,
      "Segment lengths t_{i+1} - t_i of sorted sample lengths (..., S), last_delta for the last sample.");

  m.def(
      "transmittance",
      [](const torch::Tensor& sigmas, const torch::Tensor& lengths) {
        return call([&] { return vr::transmittance(sigmas, lengths); });
      },
      py::arg("sigmas"), py::arg("lengths"),
      "Transmittance exp(-sum_i sigma_i l_i) over the last axis: (..., K), (..., K) -> (...).");

  // --- rendering: NeRF grid encoding ------------------------------------------------------
  m.def(
      "grid_encode",
      [](const torch::Tensor& points, const torch::Tensor& table, int n_levels, int n_features,
         int log2_table_size, int base_resolution, int max_resolution) {
        const auto o = grid_options(n_levels, n_features, log2_table_size, base_resolution, max_resolution);
        return call([&] { return vr::nerf::grid_encode(points, table, o); });
      },
      py::arg("points"), py::arg("table"), py::kw_only(), py::arg("n_levels") = 8, py::arg("n_features") = 2,
      py::arg("log2_table_size") = 16, py::arg("base_resolution") = 16, py::arg("max_resolution") = 256,
      R"(Multi-resolution (hash) grid encoding (Mueller et al. 2022, eq. 1-4).

points: (N, 3) in [0, 1]^3 (clamped); table: (P, F) with P = grid_encoding_rows(...) and
F = n_features, float32 or float64. Returns (N, n_levels * F), level-major, differentiable in the
table and the points (C++/OpenMP forward and backward kernels).
Raises ValueError for options out of range or mismatched shapes.)");

  m.def(
      "grid_encoding_rows",
      [](int n_levels, int n_features, int log2_table_size, int base_resolution, int max_resolution) {
        return vr::nerf::grid_encoding_rows(
            grid_options(n_levels, n_features, log2_table_size, base_resolution, max_resolution));
      },
      py::kw_only(), py::arg("n_levels") = 8, py::arg("n_features") = 2, py::arg("log2_table_size") = 16,
      py::arg("base_resolution") = 16, py::arg("max_resolution") = 256,
      "P, the number of table rows of grid_encode with these options.");

  m.def(
      "_time_chamfer_cpp",
      [](const torch::Tensor& x, const torch::Tensor& y, bool squared, const std::string& method, int repetitions) {
        return call([&] { return time_chamfer_cpp(x, y, squared, method, repetitions); });
      },
      py::arg("x"), py::arg("y"), py::arg("squared") = true, py::arg("method") = "auto", py::arg("repetitions") = 1,
      "Benchmark peer: seconds of each C++ forward + backward of chamfer_distance (bench_chamfer.py).");
}

}  // namespace vc3d::python
