#pragma once
// Tensor comparison and finite-difference gradients for tests of libtorch code.

#include <functional>

#include <torch/autograd.h>
#include <torch/types.h>
#include <torch/utils.h>

#include "compare.h"

namespace vc3d::testing {

/// Element-wise comparison of two tensors of equal shape (compared in double).
inline boost::test_tools::assertion_result all_close(const torch::Tensor& actual,
                                                     const torch::Tensor& expected, double atol,
                                                     double rtol = 0.0) {
  if (actual.sizes() != expected.sizes()) {
    boost::test_tools::assertion_result result(false);
    result.message() << "shape mismatch: actual " << actual.sizes() << ", expected "
                     << expected.sizes();
    return result;
  }
  const torch::Tensor a = actual.detach().to(torch::kCPU, torch::kDouble).contiguous().flatten();
  const torch::Tensor e = expected.detach().to(torch::kCPU, torch::kDouble).contiguous().flatten();
  const double* pa = a.data_ptr<double>();
  const double* pe = e.data_ptr<double>();
  std::ostringstream what;
  what << "tensor of shape " << actual.sizes();
  return all_close_n(a.numel(), [&](std::int64_t i) { return pa[i]; },
                     [&](std::int64_t i) { return pe[i]; }, atol, rtol, what.str());
}

/// Central-difference gradient of the scalar `f` at `x` (double), same shape as x.
inline torch::Tensor numerical_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                        const torch::Tensor& x, double step = kFdStep) {
  torch::NoGradGuard no_grad;
  torch::Tensor point = x.detach().to(torch::kDouble).clone().contiguous();
  torch::Tensor grad = torch::zeros_like(point);
  auto flat = point.view({-1});
  auto g = grad.view({-1});
  for (std::int64_t i = 0; i < flat.numel(); ++i) {
    const double x0 = flat[i].item<double>();
    flat[i] = x0 + step;
    const double fp = f(point).item<double>();
    flat[i] = x0 - step;
    const double fm = f(point).item<double>();
    flat[i] = x0;
    g[i] = (fp - fm) / (2 * step);
  }
  return grad;
}

/// Analytic gradient of the scalar `f` at `x` through autograd (double).
inline torch::Tensor autograd_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                       const torch::Tensor& x) {
  torch::Tensor point = x.detach().to(torch::kDouble).clone().requires_grad_(true);
  torch::Tensor value = f(point);
  return torch::autograd::grad({value}, {point})[0];
}

}  // namespace vc3d::testing
