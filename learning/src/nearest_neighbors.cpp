// Exact nearest neighbours: a tiled brute-force scan and a nanoflann kd-tree (the shared
// wrapper vc3d/detail/kd_tree.h), both with the lowest-index tie rule. nanoflann is used (rather than a hand-written tree) because it is a kept,
// header-only, exact kd-tree; the brute-force scan is hand-written because it is a few lines and
// torch::cdist would need O(N M) memory.
#include "vc3d/learning/nearest_neighbors.h"

#include <cmath>
#include <limits>
#include <memory>
#include <vector>


#include <torch/utils.h>

#include "vc3d/detail/kd_tree.h"

namespace vc3d::learning {

namespace detail {

torch::Tensor check_cloud(const torch::Tensor& t, const char* name, bool& batched) {
  TORCH_CHECK(t.defined(), name, " is an undefined tensor; expected (B, N, 3) or (N, 3)");
  TORCH_CHECK(t.dim() == 2 || t.dim() == 3, name, " has shape ", t.sizes(),
              "; expected (B, N, 3) or (N, 3)");
  TORCH_CHECK(t.size(-1) == 3, name, " has shape ", t.sizes(), "; expected last dimension 3");
  TORCH_CHECK(t.device().is_cpu(), name, " is on ", t.device(), "; expected a CPU tensor");
  TORCH_CHECK(t.scalar_type() == torch::kFloat || t.scalar_type() == torch::kDouble, name,
              " has dtype ", t.scalar_type(), "; expected float32 or float64");
  TORCH_CHECK(t.size(-2) > 0, name, " has shape ", t.sizes(), "; expected at least one point");
  batched = t.dim() == 3;
  torch::Tensor b = batched ? t : t.unsqueeze(0);
  TORCH_CHECK(b.size(0) > 0, name, " has shape ", t.sizes(), "; expected a batch of at least one");
  TORCH_CHECK(torch::isfinite(b).all().item<bool>(), name,
              " holds NaN or infinite coordinates; expected finite values");
  return b.contiguous();
}

void check_pair(const torch::Tensor& x, const torch::Tensor& y, bool x_batched, bool y_batched) {
  TORCH_CHECK(x_batched == y_batched, "x is ", x_batched ? "batched" : "unbatched", " but y is ",
              y_batched ? "batched" : "unbatched", "; expected both (B, N, 3) or both (N, 3)");
  TORCH_CHECK(x.size(0) == y.size(0), "x has batch size ", x.size(0), " but y has batch size ",
              y.size(0), "; expected equal batch sizes");
  TORCH_CHECK(x.scalar_type() == y.scalar_type(), "x has dtype ", x.scalar_type(),
              " but y has dtype ", y.scalar_type(), "; expected the same dtype");
}

}  // namespace detail

namespace {

// The one distance formula used everywhere, evaluated in the same order as nanoflann's
// L2_Simple_Adaptor ((0 + dx^2) + dy^2) + dz^2, so both methods see bit-identical distances.
template <typename T>
inline T sq_dist(T ax, T ay, T az, T bx, T by, T bz) {
  const T dx = ax - bx, dy = ay - by, dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}

// Brute force for one batch item's query block [i0, i1): y is given as structure-of-arrays.
template <typename T>
void brute_block(const T* x, std::int64_t i0, std::int64_t i1, const T* yx, const T* yy,
                 const T* yz, std::int64_t m, T* d2, std::int64_t* idx) {
  constexpr std::int64_t kTile = 4096;  // reference points per tile: 48 KiB of floats
  constexpr std::int64_t kBlock = 16;   // query points kept in registers/L1 per tile pass
  T best[kBlock];
  std::int64_t arg[kBlock];
  for (std::int64_t ib = i0; ib < i1; ib += kBlock) {
    const std::int64_t nb = std::min(kBlock, i1 - ib);
    for (std::int64_t k = 0; k < nb; ++k) {
      best[k] = std::numeric_limits<T>::infinity();
      arg[k] = 0;
    }
    for (std::int64_t j0 = 0; j0 < m; j0 += kTile) {
      const std::int64_t j1 = std::min(m, j0 + kTile);
      for (std::int64_t k = 0; k < nb; ++k) {
        const T px = x[3 * (ib + k)], py = x[3 * (ib + k) + 1], pz = x[3 * (ib + k) + 2];
        T b = best[k];
        std::int64_t a = arg[k];
        for (std::int64_t j = j0; j < j1; ++j) {
          const T d = sq_dist(px, py, pz, yx[j], yy[j], yz[j]);
          // Strict '<' while j increases: the lowest index wins among equal distances.
          if (d < b) {
            b = d;
            a = j;
          }
        }
        best[k] = b;
        arg[k] = a;
      }
    }
    for (std::int64_t k = 0; k < nb; ++k) {
      d2[ib + k] = best[k];
      idx[ib + k] = arg[k];
    }
  }
}

template <typename T>
void brute_force(const T* x, const T* y, std::int64_t B, std::int64_t n, std::int64_t m, T* d2,
                 std::int64_t* idx) {
  std::vector<T> soa(static_cast<std::size_t>(3 * B * m));
#pragma omp parallel for schedule(static)
  for (std::int64_t t = 0; t < B * m; ++t) {
    const std::int64_t b = t / m, j = t % m;
    soa[3 * b * m + j] = y[3 * t];
    soa[3 * b * m + m + j] = y[3 * t + 1];
    soa[3 * b * m + 2 * m + j] = y[3 * t + 2];
  }
  constexpr std::int64_t kChunk = 64;  // query points per parallel work item
  const std::int64_t chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(dynamic, 1)
  for (std::int64_t c = 0; c < B * chunks; ++c) {
    const std::int64_t b = c / chunks, i0 = (c % chunks) * kChunk;
    const std::int64_t i1 = std::min(n, i0 + kChunk);
    const T* ys = soa.data() + 3 * b * m;
    brute_block(x + 3 * b * n, i0, i1, ys, ys + m, ys + 2 * m, m, d2 + b * n, idx + b * n);
  }
}

// A 1-NN result set that keeps the lowest index among exactly equal distances. worstDist() is
// widened by a few ulps so that nanoflann (which prunes with '<' at leaves) still offers
// candidates at exactly the current best distance, including 0 for coincident points.
template <typename T>
struct LowestIndexNearest {
  using DistanceType = T;
  T best = std::numeric_limits<T>::infinity();
  std::uint32_t index = std::numeric_limits<std::uint32_t>::max();
  std::size_t size() const { return index == std::numeric_limits<std::uint32_t>::max() ? 0 : 1; }
  bool full() const { return size() == 1; }
  bool addPoint(T dist, std::uint32_t i) {
    if (dist < best || (dist == best && i < index)) {
      best = dist;
      index = i;
    }
    return true;
  }
  T worstDist() const {
    if (!std::isfinite(best)) return best;
    const T widened = best + best * (8 * std::numeric_limits<T>::epsilon());
    return std::nextafter(widened, std::numeric_limits<T>::infinity());
  }
};

template <typename T>
using KdTree = vc3d::detail::PointKdTree<T, std::uint32_t>;

template <typename T>
void kd_tree(const T* x, const T* y, std::int64_t B, std::int64_t n, std::int64_t m, T* d2,
             std::int64_t* idx) {
  TORCH_CHECK(m < static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max()),
              "y has ", m, " points; the kd-tree path supports fewer than 2^32");
  std::vector<std::unique_ptr<KdTree<T>>> trees(static_cast<std::size_t>(B));
#pragma omp parallel for schedule(dynamic, 1) if (B > 1)
  for (std::int64_t b = 0; b < B; ++b)
    trees[b] = std::make_unique<KdTree<T>>(y + 3 * b * m, static_cast<std::size_t>(m));  // leaf size 10
#pragma omp parallel for schedule(dynamic, 256)
  for (std::int64_t t = 0; t < B * n; ++t) {
    const std::int64_t b = t / n;
    LowestIndexNearest<T> result;
    trees[b]->find(result, x + 3 * t, 32, /*sorted=*/false);  // eps 0: exact
    idx[t] = result.index;
    const T* q = y + 3 * (b * m + result.index);
    d2[t] = sq_dist(x[3 * t], x[3 * t + 1], x[3 * t + 2], q[0], q[1], q[2]);
  }
}

}  // namespace

NeighborMethod resolve_method(NeighborMethod method, long long n, long long m) {
  if (method != NeighborMethod::Auto) return method;
  return n * m <= kAutoBruteForcePairs ? NeighborMethod::BruteForce : NeighborMethod::KdTree;
}

NearestNeighbors nearest_neighbors(const torch::Tensor& x_in, const torch::Tensor& y_in,
                                   const NeighborOptions& options) {
  bool xb = false, yb = false;
  const torch::Tensor x = detail::check_cloud(x_in, "x", xb);
  const torch::Tensor y = detail::check_cloud(y_in, "y", yb);
  detail::check_pair(x, y, xb, yb);
  TORCH_CHECK(options.method == NeighborMethod::Auto || options.method == NeighborMethod::BruteForce ||
                  options.method == NeighborMethod::KdTree,
              "options.method is ", static_cast<int>(options.method), "; expected Auto, BruteForce or KdTree");
  torch::NoGradGuard no_grad;
  const std::int64_t B = x.size(0), n = x.size(1), m = y.size(1);
  NearestNeighbors out;
  out.squared_distance = torch::empty({B, n}, x.options());
  out.index = torch::empty({B, n}, x.options().dtype(torch::kLong));
  const NeighborMethod method = resolve_method(options.method, n, m);
  AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "nearest_neighbors", [&] {
    const scalar_t* px = x.data_ptr<scalar_t>();
    const scalar_t* py = y.data_ptr<scalar_t>();
    scalar_t* pd = out.squared_distance.data_ptr<scalar_t>();
    std::int64_t* pi = out.index.data_ptr<std::int64_t>();
    if (method == NeighborMethod::BruteForce) {
      brute_force(px, py, B, n, m, pd, pi);
    } else {
      kd_tree(px, py, B, n, m, pd, pi);
    }
  });
  if (!xb) {
    out.squared_distance = out.squared_distance.squeeze(0);
    out.index = out.index.squeeze(0);
  }
  return out;
}

}  // namespace vc3d::learning
