#include "vc3d/rendering/nerf/grid_encoding.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <omp.h>

#include <torch/autograd.h>

#include "simd_clones.h"

namespace vc3d::rendering::nerf {
namespace {

constexpr std::uint32_t kPrime1 = 2654435761u;
constexpr std::uint32_t kPrime2 = 805459861u;

inline std::int64_t vertex_index(const GridLevel& level, std::int64_t x, std::int64_t y,
                                 std::int64_t z) {
  if (!level.hashed) {
    const std::int64_t side = level.resolution + 1;
    return x + side * (y + side * z);
  }
  const std::uint32_t h = static_cast<std::uint32_t>(x) ^
                          (static_cast<std::uint32_t>(y) * kPrime1) ^
                          (static_cast<std::uint32_t>(z) * kPrime2);
  return static_cast<std::int64_t>(h % static_cast<std::uint32_t>(level.rows));
}

// Cell of `p` (clamped to [0, 1]) at resolution `res`: integer corner and fraction in [0, 1].
// `inside` is false where the coordinate was clamped (no gradient to the point there).
template <typename T>
inline void locate(T p, int res, std::int64_t& cell, T& frac, bool& inside) {
  inside = p >= T(0) && p <= T(1);
  const T q = std::min(std::max(p, T(0)), T(1)) * T(res);
  std::int64_t c = static_cast<std::int64_t>(std::floor(q));
  if (c >= res) c = res - 1;
  cell = c;
  frac = q - T(c);
}

// The 8 corners of a point's cell at one level: table rows (offset included) and trilinear
// weights, corner k = (k & 1, k >> 1 & 1, k >> 2 & 1). The per-axis terms of the index are
// formed once (x, y P1, z P2 for a hashed level, whose row count is a power of two; x, y side,
// z side^2 for a dense one), so that a corner costs two XORs or adds. The per-axis fractions and
// inside flags (locate()) come with them for the gradient to the points.
template <typename T>
struct Corners {
  std::int64_t row[8];
  T weight[8];
  T frac[3];
  bool inside[3];
};

template <typename T>
[[gnu::always_inline]] inline void corners_of(const T* p, const GridLevel& level, Corners<T>& out) {
  std::int64_t c[3];
  T* w = out.frac;
  for (int d = 0; d < 3; ++d) locate(p[d], level.resolution, c[d], w[d], out.inside[d]);
  std::uint64_t ax[2], ay[2], az[2];
  if (level.hashed) {
    for (int b = 0; b < 2; ++b) {
      ax[b] = static_cast<std::uint32_t>(c[0] + b);
      ay[b] = static_cast<std::uint32_t>(static_cast<std::uint32_t>(c[1] + b) * kPrime1);
      az[b] = static_cast<std::uint32_t>(static_cast<std::uint32_t>(c[2] + b) * kPrime2);
    }
  } else {
    const std::uint64_t side = static_cast<std::uint64_t>(level.resolution) + 1;
    for (int b = 0; b < 2; ++b) {
      ax[b] = static_cast<std::uint64_t>(c[0] + b);
      ay[b] = static_cast<std::uint64_t>(c[1] + b) * side;
      az[b] = static_cast<std::uint64_t>(c[2] + b) * side * side;
    }
  }
  const std::uint64_t mask = static_cast<std::uint64_t>(level.rows) - 1;
  const T wx[2] = {T(1) - w[0], w[0]}, wy[2] = {T(1) - w[1], w[1]}, wz[2] = {T(1) - w[2], w[2]};
  for (int k = 0; k < 8; ++k) {
    const int bx = k & 1, by = (k >> 1) & 1, bz = (k >> 2) & 1;
    const std::uint64_t index =
        level.hashed ? ((ax[bx] ^ ay[by] ^ az[bz]) & mask) : ax[bx] + ay[by] + az[bz];
    out.row[k] = level.offset + static_cast<std::int64_t>(index);
    out.weight[k] = wx[bx] * wy[by] * wz[bz];
  }
}

// Samples per block of the forward pass: the block's output (block x L x F values) stays in L1
// while the levels are visited one after the other.
constexpr std::int64_t kForwardBlock = 256;

template <typename T>
[[gnu::always_inline]] inline void forward_body(const T* points, const T* table, T* out,
                                                std::int64_t n, int features,
                                                const std::vector<GridLevel>& levels) {
  const int n_levels = static_cast<int>(levels.size());
  const std::int64_t stride = static_cast<std::int64_t>(n_levels) * features;
  const std::int64_t blocks = (n + kForwardBlock - 1) / kForwardBlock;
#pragma omp parallel for schedule(static)
  for (std::int64_t block = 0; block < blocks; ++block) {
    const std::int64_t begin = block * kForwardBlock, end = std::min(n, begin + kForwardBlock);
    for (int l = 0; l < n_levels; ++l) {
      const GridLevel& level = levels[l];
      for (std::int64_t i = begin; i < end; ++i) {
        Corners<T> k;
        corners_of(points + 3 * i, level, k);
        T acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // features <= 8 (validated)
        for (int corner = 0; corner < 8; ++corner) {
          const T* row = table + k.row[corner] * features;
          for (int f = 0; f < features; ++f) acc[f] += k.weight[corner] * row[f];
        }
        T* o = out + stride * i + l * features;
        for (int f = 0; f < features; ++f) o[f] = acc[f];
      }
    }
  }
}

// Gradient to the table, without atomics: a level's rows belong to one task, which visits all
// samples in order, so the sums are the same whatever the number of threads and the level's
// rows stay in cache while it runs (a hashed level of 2^16 x 2 floats is 512 KiB). Where there
// are more threads than levels, each level's samples are split into `parts` ranges; part 0
// adds into grad_table, the others into scratch rows reduced afterwards.
template <typename T>
[[gnu::always_inline]] inline void backward_table_body(const T* points, const T* grad_out,
                                                       T* grad_table, std::int64_t n,
                                                       int features,
                                                       const std::vector<GridLevel>& levels) {
  const int n_levels = static_cast<int>(levels.size());
  const std::int64_t stride = static_cast<std::int64_t>(n_levels) * features;
  const int threads = omp_get_max_threads();
  const int parts = std::max(1, std::min<int>((threads + n_levels - 1) / n_levels,
                                              static_cast<int>(std::min<std::int64_t>(n, 64))));
  // scratch[l][part - 1]: rows of level l, for parts 1..parts-1.
  std::vector<std::vector<std::vector<T>>> scratch(n_levels);
  if (parts > 1) {
    for (int l = 0; l < n_levels; ++l) {
      scratch[l].assign(parts - 1, std::vector<T>(levels[l].rows * features, T(0)));
    }
  }
  const int tasks = n_levels * parts;
#pragma omp parallel for schedule(dynamic, 1)
  for (int task = 0; task < tasks; ++task) {
    // Finest levels first: their rows miss the cache most, so they take longest.
    const int l = n_levels - 1 - task / parts;
    const int part = task % parts;
    const GridLevel& level = levels[l];
    const std::int64_t begin = n * part / parts, end = n * (part + 1) / parts;
    // Rows of this level: in grad_table (part 0) or in this part's scratch rows.
    T* target = part == 0 ? grad_table + level.offset * features : scratch[l][part - 1].data();
    for (std::int64_t i = begin; i < end; ++i) {
      Corners<T> k;
      corners_of(points + 3 * i, level, k);
      const T* g = grad_out + stride * i + l * features;
      for (int corner = 0; corner < 8; ++corner) {
        T* row = target + (k.row[corner] - level.offset) * features;
        for (int f = 0; f < features; ++f) row[f] += k.weight[corner] * g[f];
      }
    }
  }
  if (parts > 1) {
#pragma omp parallel for schedule(static)
    for (int l = 0; l < n_levels; ++l) {
      T* row = grad_table + levels[l].offset * features;
      for (int part = 1; part < parts; ++part) {
        const std::vector<T>& s = scratch[l][part - 1];
        for (std::size_t j = 0; j < s.size(); ++j) row[j] += s[j];
      }
    }
  }
}

// Gradient to the points: per sample, summed over levels and corners (no shared writes).
template <typename T>
[[gnu::always_inline]] inline void backward_points_body(const T* points, const T* table,
                                                        const T* grad_out, T* grad_points,
                                                        std::int64_t n, int features,
                                                        const std::vector<GridLevel>& levels) {
  const int n_levels = static_cast<int>(levels.size());
  const std::int64_t stride = static_cast<std::int64_t>(n_levels) * features;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    const T* p = points + 3 * i;
    const T* g = grad_out + stride * i;
    T gp[3] = {0, 0, 0};
    bool inside[3] = {true, true, true};  // the same at every level: whether p[d] is in [0, 1]
    for (int l = 0; l < n_levels; ++l) {
      const GridLevel& level = levels[l];
      Corners<T> k;
      corners_of(p, level, k);
      const T* w = k.frac;
      for (int d = 0; d < 3; ++d) inside[d] = k.inside[d];
      const T* gl = g + l * features;
      for (int corner = 0; corner < 8; ++corner) {
        const int b[3] = {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
        T f1[3];  // per-axis linear weights of this corner
        for (int d = 0; d < 3; ++d) f1[d] = b[d] ? w[d] : T(1) - w[d];
        T dot = 0;  // <grad_out, table row>
        const T* row = table + k.row[corner] * features;
        for (int f = 0; f < features; ++f) dot += gl[f] * row[f];
        const T scale = T(level.resolution) * dot;
        gp[0] += scale * (b[0] ? T(1) : T(-1)) * f1[1] * f1[2];
        gp[1] += scale * (b[1] ? T(1) : T(-1)) * f1[0] * f1[2];
        gp[2] += scale * (b[2] ? T(1) : T(-1)) * f1[0] * f1[1];
      }
    }
    for (int d = 0; d < 3; ++d) grad_points[3 * i + d] = inside[d] ? gp[d] : T(0);
  }
}

// float32 takes the AVX2/FMA clone where the CPU has it (simd_clones.h); double (tests,
// references) the baseline.
VC3D_SIMD_CLONES void forward_float(const float* points, const float* table, float* out,
                                    std::int64_t n, int features,
                                    const std::vector<GridLevel>& levels) {
  forward_body(points, table, out, n, features, levels);
}
VC3D_SIMD_CLONES void backward_table_float(const float* points, const float* grad_out,
                                           float* grad_table, std::int64_t n, int features,
                                           const std::vector<GridLevel>& levels) {
  backward_table_body(points, grad_out, grad_table, n, features, levels);
}

template <typename T>
void forward_kernel(const T* points, const T* table, T* out, std::int64_t n, int features,
                    const std::vector<GridLevel>& levels) {
  if constexpr (std::is_same_v<T, float>) {
    forward_float(points, table, out, n, features, levels);
  } else {
    forward_body(points, table, out, n, features, levels);
  }
}

template <typename T>
void backward_kernel(const T* points, const T* table, const T* grad_out, T* grad_table,
                     T* grad_points, std::int64_t n, int features,
                     const std::vector<GridLevel>& levels) {
  if (grad_table) {
    if constexpr (std::is_same_v<T, float>) {
      backward_table_float(points, grad_out, grad_table, n, features, levels);
    } else {
      backward_table_body(points, grad_out, grad_table, n, features, levels);
    }
  }
  if (grad_points) backward_points_body(points, table, grad_out, grad_points, n, features, levels);
}

void check_inputs(const torch::Tensor& points, const torch::Tensor& table,
                  const GridEncodingOptions& options) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 3, "grid_encode: points must be (N, 3), got ",
              points.sizes());
  TORCH_CHECK(table.dim() == 2 && table.size(1) == options.n_features,
              "grid_encode: table must be (P, ", options.n_features, "), got ", table.sizes());
  TORCH_CHECK(table.size(0) == grid_encoding_rows(options), "grid_encode: table has ",
              table.size(0), " rows, the options need ", grid_encoding_rows(options));
  TORCH_CHECK(points.scalar_type() == table.scalar_type(),
              "grid_encode: points and table must share a dtype, got ", points.scalar_type(),
              " and ", table.scalar_type());
  TORCH_CHECK(table.scalar_type() == torch::kFloat || table.scalar_type() == torch::kDouble,
              "grid_encode: dtype must be float32 or float64, got ", table.scalar_type());
  TORCH_CHECK(points.device() == table.device(), "grid_encode: points on ", points.device(),
              ", table on ", table.device());
}

class GridEncodeFunction : public torch::autograd::Function<GridEncodeFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, torch::Tensor points,
                               torch::Tensor table, const GridEncodingOptions& options) {
    points = points.contiguous();
    table = table.contiguous();
    const auto levels = grid_levels(options);
    auto out = torch::empty({points.size(0), options.n_levels * options.n_features},
                            table.options());
    AT_DISPATCH_FLOATING_TYPES(table.scalar_type(), "grid_encode_forward", [&] {
      forward_kernel<scalar_t>(points.data_ptr<scalar_t>(), table.data_ptr<scalar_t>(),
                               out.data_ptr<scalar_t>(), points.size(0), options.n_features,
                               levels);
    });
    ctx->save_for_backward({points, table});
    ctx->saved_data["n_levels"] = options.n_levels;
    ctx->saved_data["n_features"] = options.n_features;
    ctx->saved_data["log2_table_size"] = options.log2_table_size;
    ctx->saved_data["base_resolution"] = options.base_resolution;
    ctx->saved_data["max_resolution"] = options.max_resolution;
    return out;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& points = saved[0];
    const torch::Tensor& table = saved[1];
    GridEncodingOptions options;
    options.n_levels = static_cast<int>(ctx->saved_data["n_levels"].toInt());
    options.n_features = static_cast<int>(ctx->saved_data["n_features"].toInt());
    options.log2_table_size = static_cast<int>(ctx->saved_data["log2_table_size"].toInt());
    options.base_resolution = static_cast<int>(ctx->saved_data["base_resolution"].toInt());
    options.max_resolution = static_cast<int>(ctx->saved_data["max_resolution"].toInt());
    const auto levels = grid_levels(options);
    const torch::Tensor grad_out = grads[0].contiguous();
    const bool want_table = ctx->needs_input_grad(1);
    const bool want_points = ctx->needs_input_grad(0);
    torch::Tensor grad_table = want_table ? torch::zeros_like(table) : torch::Tensor();
    torch::Tensor grad_points = want_points ? torch::empty_like(points) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(table.scalar_type(), "grid_encode_backward", [&] {
      backward_kernel<scalar_t>(points.data_ptr<scalar_t>(), table.data_ptr<scalar_t>(),
                                grad_out.data_ptr<scalar_t>(),
                                want_table ? grad_table.data_ptr<scalar_t>() : nullptr,
                                want_points ? grad_points.data_ptr<scalar_t>() : nullptr,
                                points.size(0), options.n_features, levels);
    });
    return {grad_points, grad_table, torch::Tensor()};
  }
};

}  // namespace

void validate(const GridEncodingOptions& o) {
  auto fail = [](const std::string& field, int value, const std::string& expected) {
    throw std::invalid_argument("GridEncodingOptions." + field + " = " + std::to_string(value) +
                                ", expected " + expected);
  };
  if (o.n_levels < 1 || o.n_levels > 32) fail("n_levels", o.n_levels, "1..32");
  if (o.n_features < 1 || o.n_features > 8) fail("n_features", o.n_features, "1..8");
  if (o.log2_table_size < 4 || o.log2_table_size > 24)
    fail("log2_table_size", o.log2_table_size, "4..24");
  if (o.base_resolution < 1) fail("base_resolution", o.base_resolution, ">= 1");
  if (o.max_resolution < o.base_resolution || o.max_resolution > 65536)
    fail("max_resolution", o.max_resolution, "base_resolution..65536");
}

std::vector<GridLevel> grid_levels(const GridEncodingOptions& options) {
  validate(options);
  std::vector<GridLevel> levels(options.n_levels);
  const double growth =
      options.n_levels > 1
          ? std::exp((std::log(double(options.max_resolution)) - std::log(double(options.base_resolution))) /
                     (options.n_levels - 1))
          : 1.0;
  const std::int64_t table = std::int64_t(1) << options.log2_table_size;
  std::int64_t offset = 0;
  for (int l = 0; l < options.n_levels; ++l) {
    GridLevel& level = levels[l];
    level.resolution = static_cast<int>(std::floor(options.base_resolution * std::pow(growth, l) + 1e-6));
    if (l == options.n_levels - 1) level.resolution = options.max_resolution;
    const std::int64_t side = level.resolution + 1;
    const std::int64_t dense = side * side * side;
    level.hashed = dense > table;
    level.rows = level.hashed ? table : dense;
    level.offset = offset;
    offset += level.rows;
  }
  return levels;
}

std::int64_t grid_encoding_rows(const GridEncodingOptions& options) {
  const auto levels = grid_levels(options);
  return levels.back().offset + levels.back().rows;
}

torch::Tensor grid_encode(const torch::Tensor& points, const torch::Tensor& table,
                          const GridEncodingOptions& options) {
  validate(options);
  check_inputs(points, table, options);
  if (!points.device().is_cpu()) return grid_encode_torch(points, table, options);
  return GridEncodeFunction::apply(points, table, options);
}

torch::Tensor grid_encode_torch(const torch::Tensor& points, const torch::Tensor& table,
                                const GridEncodingOptions& options) {
  validate(options);
  check_inputs(points, table, options);
  const auto levels = grid_levels(options);
  const torch::Tensor inside = (points >= 0) & (points <= 1);
  // Clamped points whose gradient is zero outside the cube, as in the kernel.
  const torch::Tensor p = torch::where(inside, points, points.detach().clamp(0, 1));
  std::vector<torch::Tensor> outs;
  for (const GridLevel& level : levels) {
    const torch::Tensor q = p * static_cast<double>(level.resolution);
    const torch::Tensor cell = q.detach().floor().clamp(0, level.resolution - 1).to(torch::kLong);
    const torch::Tensor frac = q - cell.to(q.scalar_type());
    torch::Tensor acc;
    for (int corner = 0; corner < 8; ++corner) {
      const int b[3] = {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
      torch::Tensor weight;
      torch::Tensor c[3];
      for (int d = 0; d < 3; ++d) {
        const torch::Tensor fd = frac.select(1, d);
        const torch::Tensor wd = b[d] ? fd : 1 - fd;
        weight = d == 0 ? wd : weight * wd;
        c[d] = cell.select(1, d) + b[d];
      }
      torch::Tensor index;
      if (!level.hashed) {
        const std::int64_t side = level.resolution + 1;
        index = c[0] + side * (c[1] + side * c[2]);
      } else {
        // uint32 arithmetic emulated in int64: products masked to 32 bits before the XOR.
        const std::int64_t mask = 0xffffffffLL;
        index = (c[0] ^ ((c[1] * static_cast<std::int64_t>(kPrime1)) & mask) ^
                 ((c[2] * static_cast<std::int64_t>(kPrime2)) & mask)) %
                level.rows;
      }
      const torch::Tensor rows = table.index_select(0, index + level.offset);
      const torch::Tensor term = weight.unsqueeze(1) * rows;
      acc = corner == 0 ? term : acc + term;
    }
    outs.push_back(acc);
  }
  return torch::cat(outs, 1);
}

}  // namespace vc3d::rendering::nerf
