#include "vc3d/rendering/compositing.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include <ATen/Parallel.h>
#include <torch/autograd.h>

namespace vc3d::rendering {

namespace {

// The log-space formula in torch ops: any device, any order of derivative.
torch::Tensor weights_from_torch_ops(const torch::Tensor& deltas, const torch::Tensor& densities) {
  // Optical depth of each segment; a zero-length segment contributes exactly 0 (no 0 * inf).
  const torch::Tensor tau =
      torch::where(deltas > 0, densities * deltas, torch::zeros_like(densities));
  // log T_i = -sum_{j<i} tau_j: the inclusive cumulative sum shifted by one sample (T_1 = 1).
  // Shifting rather than subtracting tau keeps T exact when a huge tau precedes small ones.
  const torch::Tensor inclusive = torch::cumsum(tau, -1);
  const torch::Tensor shifted = torch::cat(
      {torch::zeros_like(tau.narrow(-1, 0, 1)), inclusive.narrow(-1, 0, tau.size(-1) - 1)}, -1);
  // w_i = T_i (1 - exp(-tau_i)) with 1 - exp(-x) = -expm1(-x) (accurate for small tau).
  return torch::exp(-shifted) * -torch::expm1(-tau);
}

// Rays per parallel task: one ray is S samples of a few flops, so tasks hold many rays.
constexpr std::int64_t kRaysPerTask = 256;

template <typename scalar_t>
scalar_t optical_depth(scalar_t delta, scalar_t sigma) {
  return delta > 0 ? sigma * delta : scalar_t(0);
}

// Ray r owns samples [off[r], off[r + 1]) (the dense (..., S) layout is off = S * arange(R + 1));
// init (R) holds optical depths before each ray's first sample, or is null for 0.
// One pass per ray: the exclusive sum of optical depths is accumulated in double and never
// formed by subtraction, so T_i stays accurate after a huge tau; no per-sample temporaries.
template <typename scalar_t>
void weights_forward_kernel(const scalar_t* d, const scalar_t* s, scalar_t* w, std::int64_t rays,
                            const std::int64_t* off, const double* init) {
  at::parallel_for(0, rays, kRaysPerTask, [&](std::int64_t first, std::int64_t last) {
    for (std::int64_t r = first; r < last; ++r) {
      double depth = init ? init[r] : 0.0;  // sum_{j<i} tau_j
      for (std::int64_t i = off[r]; i < off[r + 1]; ++i) {
        const scalar_t tau = optical_depth(d[i], s[i]);
        w[i] = std::exp(static_cast<scalar_t>(-depth)) * -std::expm1(-tau);
        depth += tau;
      }
    }
  });
}

// Backward of L(w): with T_{k+1} = exp(-sum_{j<=k} tau_j), dw_k/dtau_k = T_{k+1} and
// dw_i/dtau_k = -w_i for i > k, so dL/dtau_k = g_k T_{k+1} - sum_{i>k} g_i w_i (a suffix sum,
// one reverse pass over the saved weights); then dtau/dsigma = delta and dtau/ddelta = sigma
// where delta > 0, else 0. The sums run in double, the exponentials in scalar_t.
template <typename scalar_t>
void weights_backward_kernel(const scalar_t* d, const scalar_t* s, const scalar_t* w,
                             const scalar_t* g, scalar_t* gd, scalar_t* gs, std::int64_t rays,
                             const std::int64_t* off, const double* init) {
  at::parallel_for(0, rays, kRaysPerTask, [&](std::int64_t first, std::int64_t last) {
    std::vector<scalar_t> t_next;  // T_{k+1}
    for (std::int64_t r = first; r < last; ++r) {
      const std::int64_t b = off[r], e = off[r + 1];
      t_next.resize(static_cast<std::size_t>(e - b));
      double depth = init ? init[r] : 0.0;
      for (std::int64_t i = b; i < e; ++i) {
        depth += optical_depth(d[i], s[i]);
        t_next[i - b] = std::exp(static_cast<scalar_t>(-depth));
      }
      double suffix = 0.0;  // sum_{i>k} g_i w_i
      for (std::int64_t k = e - 1; k >= b; --k) {
        const scalar_t grad_tau = static_cast<scalar_t>(g[k] * t_next[k - b] - suffix);
        suffix += static_cast<double>(g[k]) * w[k];
        const bool open = d[k] > 0;
        if (gs) gs[k] = open ? grad_tau * d[k] : scalar_t(0);
        if (gd) gd[k] = open ? grad_tau * s[k] : scalar_t(0);
      }
    }
  });
}

// The one compositing op over samples packed ray by ray (offsets (R + 1) int64; initial (R)
// float64 optical depths, or empty for none). First derivatives only: the backward is a loop,
// not a graph of torch ops. No gradient flows into offsets or the initial optical depths.
class WeightsFunction : public torch::autograd::Function<WeightsFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& deltas,
                               const torch::Tensor& densities, const torch::Tensor& offsets,
                               const torch::Tensor& initial) {
    const auto d = deltas.contiguous(), s = densities.contiguous();
    auto w = torch::empty_like(d);
    ctx->save_for_backward({d, s, w, offsets, initial});
    AT_DISPATCH_FLOATING_TYPES(d.scalar_type(), "compute_weights_forward", [&] {
      weights_forward_kernel<scalar_t>(d.data_ptr<scalar_t>(), s.data_ptr<scalar_t>(),
                                       w.data_ptr<scalar_t>(), offsets.size(0) - 1,
                                       offsets.data_ptr<std::int64_t>(), initial_ptr(initial));
    });
    return w;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &d = saved[0], &s = saved[1], &w = saved[2];
    const torch::Tensor g = grads[0].contiguous();
    const bool want_d = ctx->needs_input_grad(0), want_s = ctx->needs_input_grad(1);
    torch::Tensor grad_d = want_d ? torch::empty_like(d) : torch::Tensor();
    torch::Tensor grad_s = want_s ? torch::empty_like(s) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(d.scalar_type(), "compute_weights_backward", [&] {
      weights_backward_kernel<scalar_t>(
          d.data_ptr<scalar_t>(), s.data_ptr<scalar_t>(), w.data_ptr<scalar_t>(),
          g.data_ptr<scalar_t>(), want_d ? grad_d.data_ptr<scalar_t>() : nullptr,
          want_s ? grad_s.data_ptr<scalar_t>() : nullptr, saved[3].size(0) - 1,
          saved[3].data_ptr<std::int64_t>(), initial_ptr(saved[4]));
    });
    return {grad_d, grad_s, torch::Tensor(), torch::Tensor()};
  }

 private:
  static const double* initial_ptr(const torch::Tensor& t) {
    return t.numel() > 0 ? t.data_ptr<double>() : nullptr;
  }
};

}  // namespace

torch::Tensor compute_weights(const torch::Tensor& deltas, const torch::Tensor& densities,
                              WeightsBackend backend) {
  TORCH_CHECK(deltas.defined() && densities.defined(), "compute_weights: undefined input");
  TORCH_CHECK(deltas.sizes() == densities.sizes(), "compute_weights: deltas ", deltas.sizes(),
              " and densities ", densities.sizes(), " must have the same shape (..., S)");
  TORCH_CHECK(deltas.dim() >= 1 && deltas.size(-1) >= 1,
              "compute_weights: inputs need a non-empty sample axis, got ", deltas.sizes());
  TORCH_CHECK(deltas.is_floating_point() && densities.is_floating_point(),
              "compute_weights: inputs must be floating point");
  TORCH_CHECK(deltas.device() == densities.device(), "compute_weights: deltas on ",
              deltas.device(), ", densities on ", densities.device());
  const auto dtype = torch::promote_types(deltas.scalar_type(), densities.scalar_type());
  const bool fused_ok = deltas.device().is_cpu() &&
                        (dtype == torch::kFloat || dtype == torch::kDouble);
  if (backend == WeightsBackend::TorchOps || (backend == WeightsBackend::Auto && !fused_ok))
    return weights_from_torch_ops(deltas, densities);
  TORCH_CHECK(fused_ok, "compute_weights: the fused backend needs float32 or float64 CPU "
              "tensors, got ", dtype, " on ", deltas.device());
  const std::int64_t S = deltas.size(-1);
  const auto offsets = torch::arange(deltas.numel() / S + 1, torch::kLong) * S;
  // The kernels index the contiguous (..., S) data as flat (M): the weights keep the shape.
  return WeightsFunction::apply(deltas.to(dtype), densities.to(dtype), offsets,
                                torch::empty({0}, torch::kDouble));
}

torch::Tensor compute_weights_packed(const torch::Tensor& deltas, const torch::Tensor& densities,
                                     const torch::Tensor& offsets,
                                     const torch::Tensor& initial_optical_depth) {
  TORCH_CHECK(deltas.defined() && densities.defined() && offsets.defined(),
              "compute_weights_packed: undefined input");
  TORCH_CHECK(deltas.dim() == 1 && densities.sizes() == deltas.sizes(),
              "compute_weights_packed: deltas ", deltas.sizes(), " and densities ",
              densities.sizes(), " must both be (M)");
  TORCH_CHECK(deltas.is_floating_point() && densities.is_floating_point() &&
                  deltas.device().is_cpu() && densities.device().is_cpu(),
              "compute_weights_packed: deltas and densities must be floating-point CPU tensors");
  TORCH_CHECK(offsets.dim() == 1 && offsets.size(0) >= 1 && offsets.scalar_type() == torch::kLong,
              "compute_weights_packed: offsets must be (R + 1) int64, got ", offsets.sizes(), " ",
              offsets.scalar_type());
  const std::int64_t R = offsets.size(0) - 1;
  const auto off = offsets.contiguous();
  TORCH_CHECK(off[0].item<std::int64_t>() == 0 && off[R].item<std::int64_t>() == deltas.size(0) &&
                  (R == 0 || (off.narrow(0, 1, R) >= off.narrow(0, 0, R)).all().item<bool>()),
              "compute_weights_packed: offsets must rise from 0 to M = ", deltas.size(0));
  TORCH_CHECK(!initial_optical_depth.defined() ||
                  (initial_optical_depth.dim() == 1 && initial_optical_depth.size(0) == R),
              "compute_weights_packed: initial_optical_depth must be (", R, ")");
  const auto dtype = torch::promote_types(deltas.scalar_type(), densities.scalar_type());
  TORCH_CHECK(dtype == torch::kFloat || dtype == torch::kDouble,
              "compute_weights_packed: float32 or float64 inputs expected, got ", dtype);
  const torch::Tensor initial = initial_optical_depth.defined()
                                    ? initial_optical_depth.detach().to(torch::kDouble).contiguous()
                                    : torch::empty({0}, torch::kDouble);
  return WeightsFunction::apply(deltas.to(dtype), densities.to(dtype), off, initial);
}

torch::Tensor aggregate(const torch::Tensor& weights, const torch::Tensor& values) {
  TORCH_CHECK(weights.defined() && values.defined(), "aggregate: undefined input");
  TORCH_CHECK(values.dim() == weights.dim() + 1 &&
                  values.sizes().slice(0, weights.dim()) == weights.sizes(),
              "aggregate: weights (..., S) ", weights.sizes(), " and values (..., S, C) ",
              values.sizes(), " do not match");
  return (weights.unsqueeze(-1) * values).sum(-2);
}

torch::Tensor deltas_from_lengths(const torch::Tensor& sample_lengths, double last_delta) {
  TORCH_CHECK(sample_lengths.defined() && sample_lengths.dim() >= 1 && sample_lengths.size(-1) >= 1,
              "deltas_from_lengths: lengths must be (..., S) with S >= 1");
  const auto S = sample_lengths.size(-1);
  const torch::Tensor diffs = sample_lengths.narrow(-1, 1, S - 1) - sample_lengths.narrow(-1, 0, S - 1);
  const torch::Tensor last = torch::full_like(sample_lengths.narrow(-1, 0, 1), last_delta);
  return torch::cat({diffs, last}, -1);
}

torch::Tensor transmittance(const torch::Tensor& sigmas, const torch::Tensor& lengths) {
  TORCH_CHECK(sigmas.defined() && lengths.defined() && sigmas.sizes() == lengths.sizes(),
              "transmittance: sigmas and lengths must have the same shape (..., K)");
  TORCH_CHECK(sigmas.dim() >= 1, "transmittance: inputs need a segment axis");
  const torch::Tensor tau = torch::where(lengths > 0, sigmas * lengths, torch::zeros_like(sigmas));
  return torch::exp(-tau.sum(-1));
}

}  // namespace vc3d::rendering
