#include "vc3d/rendering/nerf/grid_encoding.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <omp.h>

#include <torch/autograd.h>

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

template <typename T>
void forward_kernel(const T* points, const T* table, T* out, std::int64_t n, int features,
                    const std::vector<GridLevel>& levels) {
  const int n_levels = static_cast<int>(levels.size());
  const std::int64_t stride = static_cast<std::int64_t>(n_levels) * features;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    const T* p = points + 3 * i;
    T* o = out + stride * i;
    for (int l = 0; l < n_levels; ++l) {
      const GridLevel& level = levels[l];
      std::int64_t c[3];
      T w[3];
      bool inside;
      for (int d = 0; d < 3; ++d) locate(p[d], level.resolution, c[d], w[d], inside);
      T acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // features <= 8 (validated)
      for (int corner = 0; corner < 8; ++corner) {
        const int bx = corner & 1, by = (corner >> 1) & 1, bz = (corner >> 2) & 1;
        const T weight = (bx ? w[0] : T(1) - w[0]) * (by ? w[1] : T(1) - w[1]) *
                         (bz ? w[2] : T(1) - w[2]);
        const T* row =
            table + (level.offset + vertex_index(level, c[0] + bx, c[1] + by, c[2] + bz)) * features;
        for (int f = 0; f < features; ++f) acc[f] += weight * row[f];
      }
      for (int f = 0; f < features; ++f) o[l * features + f] = acc[f];
    }
  }
}

template <typename T>
void backward_kernel(const T* points, const T* table, const T* grad_out, T* grad_table,
                     T* grad_points, std::int64_t n, int features,
                     const std::vector<GridLevel>& levels) {
  const int n_levels = static_cast<int>(levels.size());
  const std::int64_t stride = static_cast<std::int64_t>(n_levels) * features;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    const T* p = points + 3 * i;
    const T* g = grad_out + stride * i;
    T gp[3] = {0, 0, 0};
    bool inside[3] = {true, true, true};
    for (int l = 0; l < n_levels; ++l) {
      const GridLevel& level = levels[l];
      std::int64_t c[3];
      T w[3];
      for (int d = 0; d < 3; ++d) locate(p[d], level.resolution, c[d], w[d], inside[d]);
      const T* gl = g + l * features;
      for (int corner = 0; corner < 8; ++corner) {
        const int b[3] = {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
        T f1[3];  // per-axis linear weights of this corner
        for (int d = 0; d < 3; ++d) f1[d] = b[d] ? w[d] : T(1) - w[d];
        const T weight = f1[0] * f1[1] * f1[2];
        const std::int64_t row =
            (level.offset + vertex_index(level, c[0] + b[0], c[1] + b[1], c[2] + b[2])) * features;
        if (grad_table) {
          for (int f = 0; f < features; ++f) {
            const T v = weight * gl[f];
#pragma omp atomic
            grad_table[row + f] += v;
          }
        }
        if (grad_points) {
          T dot = 0;  // <grad_out, table row>
          for (int f = 0; f < features; ++f) dot += gl[f] * table[row + f];
          const T scale = T(level.resolution) * dot;
          gp[0] += scale * (b[0] ? T(1) : T(-1)) * f1[1] * f1[2];
          gp[1] += scale * (b[1] ? T(1) : T(-1)) * f1[0] * f1[2];
          gp[2] += scale * (b[2] ? T(1) : T(-1)) * f1[0] * f1[1];
        }
      }
    }
    if (grad_points) {
      for (int d = 0; d < 3; ++d) grad_points[3 * i + d] = inside[d] ? gp[d] : T(0);
    }
  }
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
