// Hausdorff distance: forward = exact nearest neighbours both ways and a lowest-index argmax;
// backward = the unit vector of the one pair that attains the maximum.
#include "vc3d/learning/hausdorff_distance.h"

#include <cmath>

#include <torch/autograd.h>

namespace vc3d::learning {
namespace {

enum Sides : std::int64_t { kBoth = 0, kXToY = 1, kYToX = 2 };

// First (lowest) index of the maximum of a row of n values.
template <typename T>
std::int64_t argmax_lowest(const T* v, std::int64_t n) {
  std::int64_t best = 0;
  for (std::int64_t i = 1; i < n; ++i)
    if (v[i] > v[best]) best = i;
  return best;
}

struct HausdorffFunction : public torch::autograd::Function<HausdorffFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& y, std::int64_t sides, std::int64_t method) {
    const NeighborOptions opts{static_cast<NeighborMethod>(method)};
    const std::int64_t B = x.size(0), n = x.size(1), m = y.size(1);
    NearestNeighbors xy, yx;
    if (sides != kYToX) xy = nearest_neighbors(x, y, opts);
    if (sides != kXToY) yx = nearest_neighbors(y, x, opts);
    // pairs[b] = (index in x, index in y) of the pair attaining the maximum.
    torch::Tensor pairs = torch::empty({B, 2}, torch::kLong);
    torch::Tensor value = torch::empty({B}, x.options());
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "hausdorff_forward", [&] {
      auto* pp = pairs.data_ptr<std::int64_t>();
      auto* pv = value.data_ptr<scalar_t>();
      for (std::int64_t b = 0; b < B; ++b) {
        scalar_t dxy = -1, dyx = -1;
        std::int64_t ixy = 0, iyx = 0;
        if (xy.index.defined()) {
          const scalar_t* d = xy.squared_distance.data_ptr<scalar_t>() + b * n;
          ixy = argmax_lowest(d, n);
          dxy = d[ixy];
        }
        if (yx.index.defined()) {
          const scalar_t* d = yx.squared_distance.data_ptr<scalar_t>() + b * m;
          iyx = argmax_lowest(d, m);
          dyx = d[iyx];
        }
        if (dxy >= dyx) {  // tie between sides: the x -> y pair
          pp[2 * b] = ixy;
          pp[2 * b + 1] = xy.index.data_ptr<std::int64_t>()[b * n + ixy];
          pv[b] = std::sqrt(dxy);
        } else {
          pp[2 * b] = yx.index.data_ptr<std::int64_t>()[b * m + iyx];
          pp[2 * b + 1] = iyx;
          pv[b] = std::sqrt(dyx);
        }
      }
    });
    ctx->save_for_backward({x, y, pairs});
    return value;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& x = saved[0];
    const torch::Tensor& y = saved[1];
    const torch::Tensor pairs = saved[2].contiguous();
    const torch::Tensor g = grad_outputs[0].to(x.scalar_type()).contiguous();
    torch::Tensor gx = torch::zeros_like(x), gy = torch::zeros_like(y);
    const std::int64_t B = x.size(0), n = x.size(1), m = y.size(1);
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "hausdorff_backward", [&] {
      const scalar_t* px = x.data_ptr<scalar_t>();
      const scalar_t* py = y.data_ptr<scalar_t>();
      const scalar_t* pg = g.data_ptr<scalar_t>();
      const std::int64_t* pp = pairs.data_ptr<std::int64_t>();
      scalar_t* pgx = gx.data_ptr<scalar_t>();
      scalar_t* pgy = gy.data_ptr<scalar_t>();
      for (std::int64_t b = 0; b < B; ++b) {
        const std::int64_t i = pp[2 * b], j = pp[2 * b + 1];
        const scalar_t* p = px + 3 * (b * n + i);
        const scalar_t* q = py + 3 * (b * m + j);
        const scalar_t v[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
        const scalar_t len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (!(len > 0)) continue;  // h = 0: zero (sub)gradient
        for (int k = 0; k < 3; ++k) {
          pgx[3 * (b * n + i) + k] += pg[b] * v[k] / len;
          pgy[3 * (b * m + j) + k] -= pg[b] * v[k] / len;
        }
      }
    });
    return {gx, gy, torch::Tensor(), torch::Tensor()};
  }
};

torch::Tensor hausdorff_impl(const torch::Tensor& x_in, const torch::Tensor& y_in, Sides sides,
                             const NeighborOptions& options) {
  bool xb = false, yb = false;
  const torch::Tensor x = detail::check_cloud(x_in, "x", xb);
  const torch::Tensor y = detail::check_cloud(y_in, "y", yb);
  detail::check_pair(x, y, xb, yb);
  torch::Tensor value = HausdorffFunction::apply(x, y, static_cast<std::int64_t>(sides),
                                                 static_cast<std::int64_t>(options.method));
  return xb ? value : value.squeeze(0);
}

}  // namespace

torch::Tensor hausdorff_distance(const torch::Tensor& x, const torch::Tensor& y,
                                 const NeighborOptions& options) {
  return hausdorff_impl(x, y, kBoth, options);
}

torch::Tensor directed_hausdorff_distance(const torch::Tensor& x, const torch::Tensor& y,
                                          const NeighborOptions& options) {
  return hausdorff_impl(x, y, kXToY, options);
}

}  // namespace vc3d::learning
