// Grid encoding against a naive per-point trilinear lookup written from the paper's definition,
// on values (float and double, dense and hashed levels, boundary points) and gradients (finite
// differences in double, to the table and to the points).
#include <cmath>
#include <cstdint>
#include <vector>

#include <boost/test/unit_test.hpp>
#include <omp.h>

#include "compare_tensor.h"
#include "vc3d/rendering/nerf/grid_encoding.h"

namespace rn = vc3d::rendering::nerf;
using vc3d::testing::all_close;

namespace {

// Slow reference: loops over points, levels, corners with its own hash and dense indexing.
torch::Tensor naive_encode(const torch::Tensor& points, const torch::Tensor& table,
                           const rn::GridEncodingOptions& o) {
  const auto p = points.to(torch::kDouble);
  const auto t = table.to(torch::kDouble);
  const std::int64_t n = p.size(0);
  auto out = torch::zeros({n, o.n_levels * o.n_features}, torch::kDouble);
  const double b = o.n_levels > 1 ? std::exp((std::log(o.max_resolution) - std::log(o.base_resolution)) / (o.n_levels - 1)) : 1;
  const std::int64_t T = std::int64_t(1) << o.log2_table_size;
  std::int64_t offset = 0;
  for (int l = 0; l < o.n_levels; ++l) {
    std::int64_t res = l == o.n_levels - 1 ? o.max_resolution : std::int64_t(std::floor(o.base_resolution * std::pow(b, l) + 1e-6));
    const std::int64_t side = res + 1;
    const bool hashed = side * side * side > T;
    const std::int64_t rows = hashed ? T : side * side * side;
    for (std::int64_t i = 0; i < n; ++i) {
      double x[3];
      std::int64_t c[3];
      for (int d = 0; d < 3; ++d) {
        x[d] = std::min(1.0, std::max(0.0, p[i][d].item<double>())) * res;
        c[d] = std::min<std::int64_t>(res - 1, std::int64_t(std::floor(x[d])));
        x[d] -= c[d];
      }
      for (int dx = 0; dx < 2; ++dx)
        for (int dy = 0; dy < 2; ++dy)
          for (int dz = 0; dz < 2; ++dz) {
            const double w = (dx ? x[0] : 1 - x[0]) * (dy ? x[1] : 1 - x[1]) * (dz ? x[2] : 1 - x[2]);
            const std::uint64_t vx = c[0] + dx, vy = c[1] + dy, vz = c[2] + dz;
            std::int64_t idx;
            if (hashed) {
              const std::uint32_t h = std::uint32_t(vx) ^ std::uint32_t(vy * 2654435761ull) ^ std::uint32_t(vz * 805459861ull);
              idx = h % std::uint32_t(T);
            } else {
              idx = vx + side * (vy + side * vz);
            }
            for (int f = 0; f < o.n_features; ++f)
              out[i][l * o.n_features + f] += w * t[offset + idx][f].item<double>();
          }
    }
    offset += rows;
  }
  return out;
}

rn::GridEncodingOptions small_options() {
  rn::GridEncodingOptions o;
  o.n_levels = 4;
  o.n_features = 2;
  o.log2_table_size = 8;  // 256 rows: levels 2 and 3 (res 6.., 16) are hashed
  o.base_resolution = 2;
  o.max_resolution = 16;
  return o;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(grid_encoding)

BOOST_AUTO_TEST_CASE(levels_dense_then_hashed) {
  const auto levels = rn::grid_levels(small_options());
  BOOST_TEST(levels.size() == 4u);
  BOOST_TEST(levels[0].resolution == 2);
  BOOST_TEST(!levels[0].hashed);
  BOOST_TEST(levels[0].rows == 27);
  BOOST_TEST(levels[3].resolution == 16);
  BOOST_TEST(levels[3].hashed);
  BOOST_TEST(levels[3].rows == 256);
  BOOST_TEST(rn::grid_encoding_rows(small_options()) == levels[3].offset + 256);
}

BOOST_AUTO_TEST_CASE(values_match_naive_lookup_float_and_double) {
  torch::manual_seed(3);
  const auto o = small_options();
  const auto rows = rn::grid_encoding_rows(o);
  auto points = torch::rand({64, 3}, torch::kDouble);
  // Hard cases: corners and faces of the cube, and points outside it (clamped).
  points[0] = torch::tensor({0.0, 0.0, 0.0}, torch::kDouble);
  points[1] = torch::tensor({1.0, 1.0, 1.0}, torch::kDouble);
  points[2] = torch::tensor({0.5, 1.0, 0.0}, torch::kDouble);
  points[3] = torch::tensor({-0.2, 1.3, 0.5}, torch::kDouble);
  const auto table = torch::randn({rows, 2}, torch::kDouble);
  const auto expected = naive_encode(points, table, o);
  BOOST_TEST(all_close(rn::grid_encode(points, table, o), expected, vc3d::testing::kDoubleTol));
  BOOST_TEST(all_close(rn::grid_encode(points.to(torch::kFloat), table.to(torch::kFloat), o),
                       expected, 1e-5, 1e-5));
  BOOST_TEST(all_close(rn::grid_encode_torch(points, table, o), expected, vc3d::testing::kDoubleTol));
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences) {
  torch::manual_seed(4);
  const auto o = small_options();
  const auto rows = rn::grid_encoding_rows(o);
  // Interior points away from cell faces (where trilinear interpolation is not differentiable).
  const auto points = 0.05 + 0.9 * torch::rand({6, 3}, torch::kDouble);
  const auto table = torch::randn({rows, 2}, torch::kDouble);
  const auto weights = torch::randn({6, o.n_levels * o.n_features}, torch::kDouble);
  auto loss_table = [&](const torch::Tensor& t) { return (rn::grid_encode(points, t, o) * weights).sum(); };
  auto loss_points = [&](const torch::Tensor& p) { return (rn::grid_encode(p, table, o) * weights).sum(); };
  BOOST_TEST(all_close(vc3d::testing::autograd_gradient(loss_table, table),
                       vc3d::testing::numerical_gradient(loss_table, table), vc3d::testing::kFdTol));
  BOOST_TEST(all_close(vc3d::testing::autograd_gradient(loss_points, points),
                       vc3d::testing::numerical_gradient(loss_points, points), 1e-5, 1e-6));
  // The torch-ops path (used on other devices) has the same gradients.
  auto loss_torch = [&](const torch::Tensor& p) { return (rn::grid_encode_torch(p, table, o) * weights).sum(); };
  BOOST_TEST(all_close(vc3d::testing::autograd_gradient(loss_torch, points),
                       vc3d::testing::autograd_gradient(loss_points, points), 1e-9));
}

BOOST_AUTO_TEST_CASE(table_gradient_is_the_same_for_any_thread_count) {
  // Each level's rows are summed by one task in sample order: bit for bit the same for 1 and 2
  // threads (4 levels); with 8 threads each level's samples are split in two parts summed into
  // scratch rows (another order, equal to rounding).
  torch::manual_seed(5);
  const auto o = small_options();
  const auto points = torch::rand({500, 3}, torch::kDouble);
  const auto weights = torch::randn({500, o.n_levels * o.n_features}, torch::kDouble);
  const int saved = omp_get_max_threads();
  std::vector<torch::Tensor> grads;
  for (int threads : {1, 2, 8}) {
    omp_set_num_threads(threads);
    auto table = torch::randn({rn::grid_encoding_rows(o), 2}, torch::kDouble);
    torch::manual_seed(6);  // the same table every time
    table = torch::randn_like(table).requires_grad_(true);
    (rn::grid_encode(points, table, o) * weights).sum().backward();
    grads.push_back(table.grad().clone());
  }
  omp_set_num_threads(saved);
  BOOST_TEST(torch::equal(grads[0], grads[1]));
  BOOST_TEST(all_close(grads[2], grads[0], 1e-12));
  BOOST_TEST(grads[0].abs().sum().item<double>() > 0.0);
}

BOOST_AUTO_TEST_CASE(points_outside_get_no_gradient) {
  const auto o = small_options();
  const auto table = torch::randn({rn::grid_encoding_rows(o), 2}, torch::kDouble);
  auto points = torch::tensor({{1.5, 0.3, 0.4}}, torch::kDouble).requires_grad_(true);
  rn::grid_encode(points, table, o).sum().backward();
  BOOST_TEST(points.grad()[0][0].item<double>() == 0.0);
  BOOST_TEST(points.grad()[0][1].item<double>() != 0.0);
}

BOOST_AUTO_TEST_CASE(bad_input_is_rejected) {
  const auto o = small_options();
  const auto table = torch::zeros({rn::grid_encoding_rows(o), 2});
  BOOST_CHECK_THROW(rn::grid_encode(torch::zeros({4, 2}), table, o), c10::Error);
  BOOST_CHECK_THROW(rn::grid_encode(torch::zeros({4, 3}), torch::zeros({5, 2}), o), c10::Error);
  BOOST_CHECK_THROW(rn::grid_encode(torch::zeros({4, 3}, torch::kDouble), table, o), c10::Error);
  auto bad = o;
  bad.n_features = 0;
  BOOST_CHECK_THROW(rn::grid_levels(bad), std::invalid_argument);
  bad = o;
  bad.max_resolution = 1;
  BOOST_CHECK_THROW(rn::grid_levels(bad), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
