// Tests of the point-set distance ops against a slow all-pairs reference (values), finite
// differences in double (gradients), the kd-tree path against the brute-force path, and hard cases.
#include <boost/test/unit_test.hpp>

#include <limits>

#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/learning.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

const vl::NeighborOptions kBrute{vl::NeighborMethod::BruteForce};
const vl::NeighborOptions kTree{vl::NeighborMethod::KdTree};

// Slow obvious reference: all pairwise squared distances in double, explicit lowest-index argmin.
struct RefNN {
  torch::Tensor d2;   // (B, N) double
  torch::Tensor idx;  // (B, N) int64
};
RefNN reference_nn(const torch::Tensor& x, const torch::Tensor& y) {
  const torch::Tensor a = x.to(torch::kDouble), b = y.to(torch::kDouble);
  const auto B = a.size(0), n = a.size(1), m = b.size(1);
  RefNN r{torch::empty({B, n}, torch::kDouble), torch::empty({B, n}, torch::kLong)};
  auto pa = a.accessor<double, 3>();
  auto pb = b.accessor<double, 3>();
  for (int64_t k = 0; k < B; ++k)
    for (int64_t i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      int64_t arg = -1;
      for (int64_t j = 0; j < m; ++j) {
        double d = 0;
        for (int c = 0; c < 3; ++c) d += (pa[k][i][c] - pb[k][j][c]) * (pa[k][i][c] - pb[k][j][c]);
        if (d < best) {
          best = d;
          arg = j;
        }
      }
      r.d2[k][i] = best;
      r.idx[k][i] = arg;
    }
  return r;
}

torch::Tensor reference_chamfer(const torch::Tensor& x, const torch::Tensor& y, bool squared) {
  auto a = reference_nn(x, y).d2, b = reference_nn(y, x).d2;
  if (!squared) {
    a = a.sqrt();
    b = b.sqrt();
  }
  return a.mean(1) + b.mean(1);
}

torch::Tensor reference_hausdorff(const torch::Tensor& x, const torch::Tensor& y) {
  return torch::max(std::get<0>(reference_nn(x, y).d2.max(1)), std::get<0>(reference_nn(y, x).d2.max(1)))
      .sqrt();
}

torch::Tensor cloud(std::vector<int64_t> shape, torch::ScalarType type, uint64_t seed) {
  torch::manual_seed(seed);
  return torch::randn(shape, torch::kDouble).to(type);
}

// Points on an integer lattice: many exactly equal distances, exactly representable.
torch::Tensor lattice(int64_t B, int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  return torch::randint(-3, 4, {B, n, 3}, torch::kDouble);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(nearest_neighbors)

BOOST_AUTO_TEST_CASE(matches_reference_both_methods_float_and_double) {
  for (auto type : {torch::kFloat, torch::kDouble}) {
    const auto x = cloud({3, 200, 3}, type, 1), y = cloud({3, 150, 3}, type, 2);
    const RefNN ref = reference_nn(x, y);
    for (const auto& opts : {kBrute, kTree}) {
      const auto nn = vl::nearest_neighbors(x, y, opts);
      BOOST_TEST(torch::equal(nn.index, ref.idx));
      BOOST_TEST(vt::all_close(nn.squared_distance, ref.d2, 0, type == torch::kFloat ? 1e-6 : 1e-14));
    }
  }
}

BOOST_AUTO_TEST_CASE(ties_resolve_to_lowest_index_on_both_methods) {
  // Lattice queries against a lattice with duplicates: ties everywhere, including distance 0.
  const auto x = lattice(2, 300, 3), y = lattice(2, 400, 4);
  const auto yy = torch::cat({y, y}, 1);  // every reference point twice: the first copy must win
  const RefNN ref = reference_nn(x, yy);
  const auto brute = vl::nearest_neighbors(x, yy, kBrute);
  const auto tree = vl::nearest_neighbors(x, yy, kTree);
  BOOST_TEST(torch::equal(brute.index, ref.idx));
  BOOST_TEST(torch::equal(tree.index, ref.idx));
  BOOST_TEST(torch::equal(tree.squared_distance, brute.squared_distance));
  BOOST_TEST((ref.idx < 400).all().item<bool>());
}

BOOST_AUTO_TEST_CASE(kd_tree_equals_brute_force_on_larger_clouds) {
  for (auto type : {torch::kFloat, torch::kDouble}) {
    const auto x = cloud({1, 20000, 3}, type, 5), y = cloud({1, 3000, 3}, type, 6);
    const auto brute = vl::nearest_neighbors(x, y, kBrute);
    const auto tree = vl::nearest_neighbors(x, y, kTree);
    BOOST_TEST(torch::equal(brute.index, tree.index));
    BOOST_TEST(torch::equal(brute.squared_distance, tree.squared_distance));
  }
}

BOOST_AUTO_TEST_CASE(auto_picks_brute_force_for_small_and_kd_tree_for_large) {
  BOOST_TEST((vl::resolve_method(vl::NeighborMethod::Auto, 100, 100) == vl::NeighborMethod::BruteForce));
  BOOST_TEST((vl::resolve_method(vl::NeighborMethod::Auto, 100000, 100000) == vl::NeighborMethod::KdTree));
  BOOST_TEST((vl::resolve_method(vl::NeighborMethod::BruteForce, 100000, 100000) ==
              vl::NeighborMethod::BruteForce));
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(chamfer)

BOOST_AUTO_TEST_CASE(values_match_reference) {
  for (auto type : {torch::kFloat, torch::kDouble})
    for (bool squared : {true, false})
      for (const auto& opts : {kBrute, kTree}) {
        const auto x = cloud({4, 64, 3}, type, 7), y = cloud({4, 80, 3}, type, 8);
        const auto v = vl::chamfer_distance(x, y, squared, opts);
        BOOST_TEST(v.scalar_type() == type);
        BOOST_TEST(vt::all_close(v, reference_chamfer(x, y, squared), 0,
                                 type == torch::kFloat ? 1e-5 : 1e-12));
      }
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences_in_double) {
  const auto x0 = cloud({2, 7, 3}, torch::kDouble, 9), y0 = cloud({2, 5, 3}, torch::kDouble, 10);
  for (bool squared : {true, false})
    for (const auto& opts : {kBrute, kTree}) {
      auto fx = [&](const torch::Tensor& x) { return vl::chamfer_distance(x, y0, squared, opts).sum(); };
      auto fy = [&](const torch::Tensor& y) { return vl::chamfer_distance(x0, y, squared, opts).sum(); };
      BOOST_TEST(vt::all_close(vt::autograd_gradient(fx, x0), vt::numerical_gradient(fx, x0), vt::kFdTol));
      BOOST_TEST(vt::all_close(vt::autograd_gradient(fy, y0), vt::numerical_gradient(fy, y0), vt::kFdTol));
    }
}

BOOST_AUTO_TEST_CASE(gradient_scales_with_upstream_gradient_per_item) {
  const auto x = cloud({2, 6, 3}, torch::kDouble, 11).requires_grad_(true);
  const auto y = cloud({2, 9, 3}, torch::kDouble, 12);
  const auto w = torch::tensor({0.5, -3.0}, torch::kDouble);
  (vl::chamfer_distance(x, y) * w).sum().backward();
  const auto g_weighted = x.grad().clone();
  x.grad().zero_();
  vl::chamfer_distance(x, y).sum().backward();
  BOOST_TEST(vt::all_close(g_weighted, x.grad() * w.view({2, 1, 1}), 1e-12));
}

BOOST_AUTO_TEST_CASE(symmetric_zero_for_identical_and_batch_equals_per_item) {
  const auto x = cloud({3, 50, 3}, torch::kDouble, 13), y = cloud({3, 70, 3}, torch::kDouble, 14);
  BOOST_TEST(vt::all_close(vl::chamfer_distance(x, y), vl::chamfer_distance(y, x), 1e-14));
  BOOST_TEST(vt::all_close(vl::chamfer_distance(x, x), torch::zeros({3}, torch::kDouble), 0));
  const auto batched = vl::chamfer_distance(x, y, false);
  for (int64_t b = 0; b < 3; ++b) {
    const auto single = vl::chamfer_distance(x[b], y[b], false);
    BOOST_TEST(single.dim() == 0);
    BOOST_TEST(vt::all_close(single, batched[b], 0));
  }
  // Identical clouds: zero gradient (each point is its own neighbour).
  const auto xg = x.clone().requires_grad_(true);
  vl::chamfer_distance(xg, x).sum().backward();
  BOOST_TEST(vt::all_close(xg.grad(), torch::zeros_like(x), 0));
}

BOOST_AUTO_TEST_CASE(one_point_cloud_has_the_analytic_value_and_gradient) {
  // x = {p}, y = {q_j}: CD = min_j |p - q_j|^2 + mean_j |q_j - p|^2.
  const auto p = torch::tensor({{0.0, 0.0, 0.0}}, torch::kDouble).requires_grad_(true);
  const auto q = torch::tensor({{1.0, 0.0, 0.0}, {0.0, 2.0, 0.0}, {0.0, 0.0, 3.0}}, torch::kDouble);
  const auto v = vl::chamfer_distance(p, q);
  BOOST_TEST(v.item<double>() == 1.0 + (1.0 + 4.0 + 9.0) / 3.0, boost::test_tools::tolerance(1e-14));
  v.backward();
  // d/dp = 2 (p - q_0) + (2/3) sum_j (p - q_j) = (-2, 0, 0) + (2/3)(-1, -2, -3).
  const auto expected = torch::tensor({{-2.0 - 2.0 / 3, -4.0 / 3, -2.0}}, torch::kDouble);
  BOOST_TEST(vt::all_close(p.grad(), expected, 1e-14));
}

BOOST_AUTO_TEST_CASE(equidistant_neighbours_take_the_lowest_index) {
  // x = {0} is equidistant from y_0 = +e_x and y_1 = -e_x; the rule picks y_0 on both methods:
  // d/dx = 2 (x - y_0) + (2/2) ((x - y_0) + (x - y_1)) = (-2, 0, 0); d/dy_0 = (2 (y_0 - x) / 2 -
  // 2 (x - y_0)) = (3, 0, 0), d/dy_1 = 2 (y_1 - x) / 2 = (-1, 0, 0).
  for (const auto& opts : {kBrute, kTree}) {
    const auto x = torch::zeros({1, 3}, torch::kDouble).requires_grad_(true);
    const auto y = torch::tensor({{1.0, 0.0, 0.0}, {-1.0, 0.0, 0.0}}, torch::kDouble).requires_grad_(true);
    vl::chamfer_distance(x, y, true, opts).backward();
    BOOST_TEST(vt::all_close(x.grad(), torch::tensor({{-2.0, 0.0, 0.0}}, torch::kDouble), 1e-14));
    BOOST_TEST(vt::all_close(y.grad(), torch::tensor({{3.0, 0.0, 0.0}, {-1.0, 0.0, 0.0}}, torch::kDouble), 1e-14));
  }
}

BOOST_AUTO_TEST_CASE(coincident_points_give_finite_gradients) {
  // Duplicated points and a point coinciding with its neighbour (|v| = 0, Euclidean form).
  const auto base = cloud({1, 10, 3}, torch::kDouble, 15);
  const auto x = torch::cat({base, base.slice(1, 0, 3)}, 1).requires_grad_(true);
  const auto y = base.clone().requires_grad_(true);
  for (bool squared : {true, false}) {
    x.mutable_grad() = torch::Tensor();
    y.mutable_grad() = torch::Tensor();
    const auto v = vl::chamfer_distance(x, y, squared);
    BOOST_TEST(v.item<double>() == 0.0);
    v.backward();
    BOOST_TEST(torch::isfinite(x.grad()).all().item<bool>());
    BOOST_TEST(vt::all_close(x.grad(), torch::zeros_like(x), 0));
    BOOST_TEST(vt::all_close(y.grad(), torch::zeros_like(y), 0));
  }
}

BOOST_AUTO_TEST_CASE(float_gradient_matches_double_gradient) {
  const auto x = cloud({2, 300, 3}, torch::kDouble, 16), y = cloud({2, 200, 3}, torch::kDouble, 17);
  auto grad_of = [&](torch::ScalarType t, const vl::NeighborOptions& o) {
    auto xf = x.detach().to(t).clone().requires_grad_(true);
    vl::chamfer_distance(xf, y.to(t), true, o).sum().backward();
    return xf.grad();
  };
  BOOST_TEST(vt::all_close(grad_of(torch::kFloat, kBrute), grad_of(torch::kDouble, kBrute), 1e-6));
  BOOST_TEST(vt::all_close(grad_of(torch::kFloat, kTree), grad_of(torch::kDouble, kBrute), 1e-6));
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(hausdorff)

BOOST_AUTO_TEST_CASE(values_match_reference_and_are_symmetric) {
  for (auto type : {torch::kFloat, torch::kDouble})
    for (const auto& opts : {kBrute, kTree}) {
      const auto x = cloud({3, 90, 3}, type, 18), y = cloud({3, 60, 3}, type, 19);
      const auto h = vl::hausdorff_distance(x, y, opts);
      const double tol = type == torch::kFloat ? 1e-6 : 1e-14;
      BOOST_TEST(vt::all_close(h, reference_hausdorff(x, y), 0, tol));
      BOOST_TEST(vt::all_close(vl::hausdorff_distance(y, x, opts), h, 0, tol));
      const auto d = vl::directed_hausdorff_distance(x, y, opts);
      BOOST_TEST(vt::all_close(d, std::get<0>(reference_nn(x, y).d2.max(1)).sqrt(), 0, tol));
      BOOST_TEST((d <= h).all().item<bool>());
    }
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences_in_double) {
  const auto x0 = cloud({2, 6, 3}, torch::kDouble, 20), y0 = cloud({2, 8, 3}, torch::kDouble, 21);
  for (const auto& opts : {kBrute, kTree}) {
    auto hx = [&](const torch::Tensor& x) { return vl::hausdorff_distance(x, y0, opts).sum(); };
    auto hy = [&](const torch::Tensor& y) { return vl::hausdorff_distance(x0, y, opts).sum(); };
    auto dx = [&](const torch::Tensor& x) { return vl::directed_hausdorff_distance(x, y0, opts).sum(); };
    auto dy = [&](const torch::Tensor& y) { return vl::directed_hausdorff_distance(x0, y, opts).sum(); };
    BOOST_TEST(vt::all_close(vt::autograd_gradient(hx, x0), vt::numerical_gradient(hx, x0), vt::kFdTol));
    BOOST_TEST(vt::all_close(vt::autograd_gradient(hy, y0), vt::numerical_gradient(hy, y0), vt::kFdTol));
    BOOST_TEST(vt::all_close(vt::autograd_gradient(dx, x0), vt::numerical_gradient(dx, x0), vt::kFdTol));
    BOOST_TEST(vt::all_close(vt::autograd_gradient(dy, y0), vt::numerical_gradient(dy, y0), vt::kFdTol));
  }
}

BOOST_AUTO_TEST_CASE(gradient_reaches_one_pair_per_item) {
  const auto x = cloud({4, 100, 3}, torch::kFloat, 22).requires_grad_(true);
  const auto y = cloud({4, 100, 3}, torch::kFloat, 23).requires_grad_(true);
  vl::hausdorff_distance(x, y).sum().backward();
  const auto rows_x = (x.grad().abs().sum(-1) > 0).sum(-1);
  const auto rows_y = (y.grad().abs().sum(-1) > 0).sum(-1);
  BOOST_TEST(torch::equal(rows_x, torch::ones({4}, torch::kLong)));
  BOOST_TEST(torch::equal(rows_y, torch::ones({4}, torch::kLong)));
  // The unit vector: |grad| = 1 per item.
  BOOST_TEST(vt::all_close(x.grad().norm(2, {1, 2}), torch::ones({4}), 1e-6));
}

BOOST_AUTO_TEST_CASE(hand_derived_value_ties_and_zero) {
  // x = {0, 4 e_x}, y = {e_x}: d(x, y) = 3 (from x_1), d(y, x) = 1, h = 3, gradient on x_1 = +e_x.
  const auto x = torch::tensor({{0.0, 0.0, 0.0}, {4.0, 0.0, 0.0}}, torch::kDouble).requires_grad_(true);
  const auto y = torch::tensor({{1.0, 0.0, 0.0}}, torch::kDouble).requires_grad_(true);
  const auto h = vl::hausdorff_distance(x, y);
  BOOST_TEST(h.item<double>() == 3.0);
  h.backward();
  BOOST_TEST(vt::all_close(x.grad(), torch::tensor({{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}}, torch::kDouble), 0));
  BOOST_TEST(vt::all_close(y.grad(), torch::tensor({{-1.0, 0.0, 0.0}}, torch::kDouble), 0));
  // Tie between farthest points: x_0 = -e_x and x_1 = +e_x both at 1 from y = {0}: x_0 wins.
  const auto xt = torch::tensor({{-1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}}, torch::kDouble).requires_grad_(true);
  vl::hausdorff_distance(xt, torch::zeros({1, 3}, torch::kDouble)).backward();
  BOOST_TEST(vt::all_close(xt.grad(), torch::tensor({{-1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}, torch::kDouble), 0));
  // Identical clouds: h = 0 and a zero gradient.
  const auto z = cloud({5, 3}, torch::kDouble, 24).requires_grad_(true);
  const auto h0 = vl::hausdorff_distance(z, z.detach());
  BOOST_TEST(h0.item<double>() == 0.0);
  h0.backward();
  BOOST_TEST(vt::all_close(z.grad(), torch::zeros_like(z), 0));
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(f_score)

BOOST_AUTO_TEST_CASE(hand_derived_precision_recall) {
  // ref = 4 points; pred = ref with two points moved 0.5 away and one extra far point.
  const auto ref = torch::tensor({{0.0, 0.0, 0.0}, {10.0, 0.0, 0.0}, {0.0, 10.0, 0.0}, {0.0, 0.0, 10.0}},
                                 torch::kDouble);
  const auto pred = torch::tensor(
      {{0.0, 0.0, 0.0}, {10.0, 0.5, 0.0}, {0.0, 10.5, 0.0}, {0.0, 0.0, 10.0}, {50.0, 0.0, 0.0}}, torch::kDouble);
  const auto tight = vl::f_score(pred, ref, 0.1);
  BOOST_TEST(tight.precision.item<double>() == 2.0 / 5);
  BOOST_TEST(tight.recall.item<double>() == 2.0 / 4);
  BOOST_TEST(tight.fscore.item<double>() == 2 * 0.4 * 0.5 / 0.9, boost::test_tools::tolerance(1e-14));
  const auto loose = vl::f_score(pred, ref, 1.0);
  BOOST_TEST(loose.precision.item<double>() == 4.0 / 5);
  BOOST_TEST(loose.recall.item<double>() == 1.0);
  const auto none = vl::f_score(pred + 1000, ref, 1.0);
  BOOST_TEST(none.fscore.item<double>() == 0.0);
  BOOST_CHECK_THROW(vl::f_score(pred, ref, 0.0), std::invalid_argument);
  BOOST_CHECK_THROW(vl::f_score(pred, ref, std::nan("")), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(bad_input)

BOOST_AUTO_TEST_CASE(clear_errors) {
  const auto good = torch::rand({2, 5, 3});
  auto nan = good.clone();
  nan[1][2][0] = std::numeric_limits<float>::quiet_NaN();
  auto inf = good.clone();
  inf[0][0][1] = std::numeric_limits<float>::infinity();
  using F = std::function<void()>;
  const std::vector<F> bad = {
      [&] { vl::chamfer_distance(nan, good); },
      [&] { vl::chamfer_distance(good, inf); },
      [&] { vl::hausdorff_distance(nan, good); },
      [&] { vl::chamfer_distance(torch::rand({2, 0, 3}), good); },         // empty x
      [&] { vl::hausdorff_distance(good, torch::rand({2, 0, 3})); },       // empty y
      [&] { vl::chamfer_distance(torch::rand({3, 5, 3}), good); },         // batch mismatch
      [&] { vl::chamfer_distance(torch::rand({2, 5, 2}), good); },         // last dim 2
      [&] { vl::directed_hausdorff_distance(torch::rand({5, 4}), torch::rand({5, 4})); },
      [&] { vl::chamfer_distance(torch::rand({5, 3}), good); },            // batched vs not
      [&] { vl::chamfer_distance(good.to(torch::kDouble), good); },        // dtype mismatch
      [&] { vl::chamfer_distance(good.to(torch::kHalf), good.to(torch::kHalf)); },
      [&] { vl::chamfer_distance(torch::rand({1, 2, 5, 3}), torch::rand({1, 2, 5, 3})); },
      [&] { vl::nearest_neighbors(torch::Tensor(), good); },
  };
  for (const auto& f : bad) BOOST_CHECK_THROW(f(), c10::Error);
  try {
    vl::chamfer_distance(torch::rand({2, 5, 2}), good);
  } catch (const c10::Error& e) {
    const std::string msg = e.what_without_backtrace();
    BOOST_TEST(msg.find("x has shape") != std::string::npos);
    BOOST_TEST(msg.find("expected last dimension 3") != std::string::npos);
  }
}

BOOST_AUTO_TEST_SUITE_END()
