// Chamfer distance: forward = two exact nearest-neighbour searches and two means; backward =
// one closed-form kernel per direction (see chamfer_distance.h for the equation).
#include "vc3d/learning/chamfer_distance.h"

#include <cmath>

#include <torch/autograd.h>

namespace vc3d::learning {
namespace {

// Adds the gradient of g_b / n * sum_i d(a_i, b_nn(i)) to grad_a and grad_b.
// a: (B, n, 3), b: (B, m, 3), nn: (B, n), g: (B,). d = |v|^2 or |v| (gradient 0 at v = 0).
template <typename T>
void chamfer_direction_backward(const T* a, const T* b, const std::int64_t* nn, const T* g,
                                std::int64_t B, std::int64_t n, std::int64_t m, bool squared,
                                T* grad_a, T* grad_b) {
  // Per point: the coefficient times v = a_i - b_nn(i); stored in a scratch (B, n, 3) buffer so the
  // scatter onto grad_b (a reduction with collisions) stays serial per batch item.
  std::vector<T> contrib(static_cast<std::size_t>(3 * B * n));
#pragma omp parallel for schedule(static)
  for (std::int64_t t = 0; t < B * n; ++t) {
    const std::int64_t bi = t / n;
    const T* p = a + 3 * t;
    const T* q = b + 3 * (bi * m + nn[t]);
    const T vx = p[0] - q[0], vy = p[1] - q[1], vz = p[2] - q[2];
    T c = g[bi] / static_cast<T>(n);
    if (squared) {
      c *= T(2);
    } else {
      const T len = std::sqrt(vx * vx + vy * vy + vz * vz);
      c = len > T(0) ? c / len : T(0);
    }
    contrib[3 * t] = c * vx;
    contrib[3 * t + 1] = c * vy;
    contrib[3 * t + 2] = c * vz;
    grad_a[3 * t] += contrib[3 * t];
    grad_a[3 * t + 1] += contrib[3 * t + 1];
    grad_a[3 * t + 2] += contrib[3 * t + 2];
  }
#pragma omp parallel for schedule(static) if (B > 1)
  for (std::int64_t bi = 0; bi < B; ++bi) {
    for (std::int64_t i = 0; i < n; ++i) {
      const std::int64_t t = bi * n + i;
      T* q = grad_b + 3 * (bi * m + nn[t]);
      q[0] -= contrib[3 * t];
      q[1] -= contrib[3 * t + 1];
      q[2] -= contrib[3 * t + 2];
    }
  }
}

struct ChamferFunction : public torch::autograd::Function<ChamferFunction> {
  // x: (B, N, 3), y: (B, M, 3), contiguous, checked.
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& y, bool squared, std::int64_t method) {
    const NeighborOptions opts{static_cast<NeighborMethod>(method)};
    const NearestNeighbors xy = nearest_neighbors(x, y, opts);
    const NearestNeighbors yx = nearest_neighbors(y, x, opts);
    torch::Tensor dx = squared ? xy.squared_distance : xy.squared_distance.sqrt();
    torch::Tensor dy = squared ? yx.squared_distance : yx.squared_distance.sqrt();
    ctx->save_for_backward({x, y, xy.index, yx.index});
    ctx->saved_data["squared"] = squared;
    return dx.mean(1) + dy.mean(1);
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& x = saved[0];
    const torch::Tensor& y = saved[1];
    const torch::Tensor ixy = saved[2].contiguous(), iyx = saved[3].contiguous();
    const bool squared = ctx->saved_data["squared"].toBool();
    const torch::Tensor g = grad_outputs[0].to(x.scalar_type()).contiguous();
    torch::Tensor gx = torch::zeros_like(x), gy = torch::zeros_like(y);
    const std::int64_t B = x.size(0), n = x.size(1), m = y.size(1);
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "chamfer_backward", [&] {
      const scalar_t* px = x.data_ptr<scalar_t>();
      const scalar_t* py = y.data_ptr<scalar_t>();
      const scalar_t* pg = g.data_ptr<scalar_t>();
      scalar_t* pgx = gx.data_ptr<scalar_t>();
      scalar_t* pgy = gy.data_ptr<scalar_t>();
      chamfer_direction_backward(px, py, ixy.data_ptr<std::int64_t>(), pg, B, n, m, squared, pgx, pgy);
      chamfer_direction_backward(py, px, iyx.data_ptr<std::int64_t>(), pg, B, m, n, squared, pgy, pgx);
    });
    return {gx, gy, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor chamfer_distance(const torch::Tensor& x, const torch::Tensor& y, bool squared) {
  return chamfer_distance(x, y, squared, NeighborOptions{});
}

torch::Tensor chamfer_distance(const torch::Tensor& x_in, const torch::Tensor& y_in, bool squared,
                               const NeighborOptions& options) {
  bool xb = false, yb = false;
  const torch::Tensor x = detail::check_cloud(x_in, "x", xb);
  const torch::Tensor y = detail::check_cloud(y_in, "y", yb);
  detail::check_pair(x, y, xb, yb);
  torch::Tensor value =
      ChamferFunction::apply(x, y, squared, static_cast<std::int64_t>(options.method));
  return xb ? value : value.squeeze(0);
}

}  // namespace vc3d::learning
