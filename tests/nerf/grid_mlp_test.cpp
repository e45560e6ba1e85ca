// The fused grid-field MLPs against the libtorch op graph they replace, evaluated in double as
// the oracle: values and gradients (to the encoding and every weight and bias) on random
// networks of the recipes' sizes and of odd sizes, with samples outside the box, densities at
// the clamp, blocks that do not fill, and the GridField using either implementation.
#include <cstdint>
#include <filesystem>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "compare_tensor.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/grid_mlp.h"
#include "vc3d/rendering/nerf/trainer.h"

namespace rn = vc3d::rendering::nerf;
using vc3d::testing::all_close;

namespace {

struct Sizes {
  int encoding, width, geo, sh_degree, color_layers;
};

// Random parameters, scaled so that activations are O(1) and ReLUs are mixed.
rn::GridMlpParameters random_parameters(const Sizes& s, std::uint64_t seed) {
  torch::manual_seed(seed);
  auto layer = [](int in, int out) {
    return std::vector<torch::Tensor>{torch::randn({out, in}) / std::sqrt(double(in)),
                                      0.1 * torch::randn({out})};
  };
  rn::GridMlpParameters p;
  for (auto& t : layer(s.encoding, s.width)) p.density.push_back(t);
  for (auto& t : layer(s.width, 1 + s.geo)) p.density.push_back(t);
  int in = s.geo + s.sh_degree * s.sh_degree;
  for (int j = 0; j < s.color_layers; ++j) {
    for (auto& t : layer(in, s.width)) p.color.push_back(t);
    in = s.width;
  }
  for (auto& t : layer(in, 3)) p.color.push_back(t);
  for (auto& t : p.density) t.requires_grad_(true);
  for (auto& t : p.color) t.requires_grad_(true);
  return p;
}

rn::GridMlpParameters to_double(const rn::GridMlpParameters& p) {
  rn::GridMlpParameters d;
  for (const auto& t : p.density) d.density.push_back(t.detach().to(torch::kDouble).requires_grad_(true));
  for (const auto& t : p.color) d.color.push_back(t.detach().to(torch::kDouble).requires_grad_(true));
  return d;
}

torch::Tensor unit_rows(const torch::Tensor& v) { return v / v.norm(2, 1, true); }

struct Inputs {
  torch::Tensor encoded, directions, inside;
};

Inputs random_inputs(std::int64_t n, int encoding) {
  Inputs in;
  in.encoded = torch::randn({n, encoding});
  in.directions = unit_rows(torch::randn({n, 3}));
  in.inside = (torch::rand({n}) > 0.2).to(torch::kFloat);  // a fifth outside the box
  return in;
}

// A loss touching density and colour with random weights; returns it and the gradients.
struct Result {
  torch::Tensor density, color, grad_encoded;
  std::vector<torch::Tensor> grad_params;
};

Result evaluate(bool fused, const Inputs& in, const rn::GridMlpParameters& p, int sh_degree,
                const torch::Tensor& wd, const torch::Tensor& wc) {
  const auto dtype = p.density[0].scalar_type();
  const auto encoded = in.encoded.to(dtype).detach().requires_grad_(true);
  const auto out = fused ? rn::grid_mlps_fused(encoded, in.directions, in.inside, p, sh_degree)
                         : rn::grid_mlps_ops(encoded, in.directions.to(dtype), in.inside, p, sh_degree);
  const auto loss = (out.density * wd.to(dtype)).sum() + (out.color * wc.to(dtype)).sum();
  std::vector<torch::Tensor> all = p.density;
  all.insert(all.end(), p.color.begin(), p.color.end());
  for (auto& t : all) t.mutable_grad() = torch::Tensor();
  loss.backward();
  Result r{out.density.detach(), out.color.detach(), encoded.grad(), {}};
  for (auto& t : all) r.grad_params.push_back(t.grad().clone());
  return r;
}

// Fused float32 against the op graph in double, values and every gradient. Tolerances: float32
// rounding of sums over up to 64 terms (values, 1e-5 relative) and of the weight gradients'
// sums over n samples (1e-4 relative, 1e-5 of the gradient's largest entry absolute).
void check_against_double(const Sizes& s, std::int64_t n, std::uint64_t seed) {
  const auto p = random_parameters(s, seed);
  const auto in = random_inputs(n, s.encoding);
  const auto wd = 0.01 * torch::randn({n});
  const auto wc = torch::randn({n, 3});
  const auto fused = evaluate(true, in, p, s.sh_degree, wd, wc);
  const auto exact = evaluate(false, in, to_double(p), s.sh_degree, wd, wc);
  BOOST_TEST(all_close(fused.density, exact.density, 1e-6, 1e-5));
  BOOST_TEST(all_close(fused.color, exact.color, 1e-6, 1e-5));
  BOOST_TEST(all_close(fused.grad_encoded, exact.grad_encoded, 1e-6, 1e-4));
  BOOST_REQUIRE(fused.grad_params.size() == exact.grad_params.size());
  for (std::size_t j = 0; j < fused.grad_params.size(); ++j) {
    BOOST_TEST_CONTEXT("parameter " << j) {
      // Sums over n samples: tolerance relative to the gradient's scale.
      const double scale = exact.grad_params[j].abs().max().item<double>() + 1e-12;
      BOOST_TEST(all_close(fused.grad_params[j], exact.grad_params[j], 1e-5 * scale, 1e-4));
    }
  }
  // And against the float32 op graph it replaces.
  const auto ops = evaluate(false, in, p, s.sh_degree, wd, wc);
  BOOST_TEST(all_close(fused.color, ops.color, 1e-6, 1e-5));
}

}  // namespace

BOOST_AUTO_TEST_SUITE(grid_mlp)

BOOST_AUTO_TEST_CASE(recipe_sizes_match_the_op_graph_in_double) {
  check_against_double({16, 64, 15, 4, 1}, 1000, 1);  // nerf_lego_fast
  check_against_double({20, 64, 15, 4, 1}, 333, 2);   // nerf_capture (10 levels)
}

BOOST_AUTO_TEST_CASE(odd_sizes_and_deeper_colour_match) {
  check_against_double({10, 20, 3, 3, 2}, 130, 3);  // widths not multiples of 8, 2 hidden layers
  check_against_double({3, 40, 0, 1, 3}, 65, 4);    // no geometry features, SH degree 1
  check_against_double({16, 64, 15, 4, 1}, 1, 5);   // one sample: a block of one row
}

BOOST_AUTO_TEST_CASE(clamped_density_has_no_gradient_past_the_clamp) {
  Sizes s{8, 16, 4, 2, 1};
  auto p = random_parameters(s, 6);
  {
    torch::NoGradGuard g;
    p.density[3][0] = 40.0;  // h_0 far above the clamp of 15 for every sample
  }
  const auto in = random_inputs(50, s.encoding);
  const auto wd = torch::ones({50});
  const auto wc = torch::zeros({50, 3});
  const auto fused = evaluate(true, in, p, s.sh_degree, wd, wc);
  const auto exact = evaluate(false, in, to_double(p), s.sh_degree, wd, wc);
  BOOST_TEST(all_close(fused.density, exact.density, 0.0, 1e-6));
  BOOST_TEST(fused.density.max().item<double>() == std::exp(15.0f));
  BOOST_TEST(fused.grad_encoded.abs().max().item<double>() == 0.0);
  BOOST_TEST(exact.grad_encoded.abs().max().item<double>() == 0.0);
}

BOOST_AUTO_TEST_CASE(density_alone_matches_and_refuses_gradients) {
  Sizes s{16, 64, 15, 4, 1};
  const auto p = random_parameters(s, 7);
  const auto in = random_inputs(200, s.encoding);
  torch::Tensor fused, exact;
  {
    torch::NoGradGuard g;
    fused = rn::grid_density_fused(in.encoded, in.inside, p);
    exact = rn::grid_density_ops(in.encoded.to(torch::kDouble), in.inside, to_double(p));
  }
  BOOST_TEST(all_close(fused, exact, 1e-6, 1e-5));
  // Outside the box: exactly zero.
  BOOST_TEST((fused * (1 - in.inside)).abs().max().item<double>() == 0.0);
  BOOST_CHECK_THROW(rn::grid_density_fused(in.encoded, in.inside, p), c10::Error);
}

// The field's outputs and its parameters' gradients with the fused kernel and with the op graph,
// on n samples uniform in `box` (min xyz, max xyz) enlarged by 10% (some outside).
void check_field_kernels(rn::GridField& field, const std::array<double, 6>& box, std::int64_t n) {
  vc3d::rendering::FieldSamples s;
  const auto lo = torch::tensor({box[0], box[1], box[2]}, torch::kFloat);
  const auto hi = torch::tensor({box[3], box[4], box[5]}, torch::kFloat);
  s.points = lo - 0.1 * (hi - lo) + 1.2 * (hi - lo) * torch::rand({n, 3});
  s.points[0] = hi + 0.5;  // outside the aabb
  s.directions = unit_rows(torch::randn({n, 3}));
  s.deltas = torch::full({n}, 0.01);
  const auto wc = torch::randn({n, 3});
  std::vector<torch::Tensor> grads[2];
  torch::Tensor color[2], density[2], density_only[2];
  for (int k = 0; k < 2; ++k) {
    field.set_kernel(k == 0 ? rn::FieldKernel::fused : rn::FieldKernel::ops);
    field.zero_grad();
    const auto out = field.forward(s);
    ((out.color * wc).sum() + 1e-3 * out.density.sum()).backward();
    for (const auto& t : field.parameters()) grads[k].push_back(t.grad().clone());
    color[k] = out.color.detach();
    density[k] = out.density.detach();
    torch::NoGradGuard g;
    density_only[k] = field.density(s.points);
  }
  BOOST_TEST(density[0][0].item<double>() == 0.0);
  BOOST_TEST(all_close(color[0], color[1], 1e-6, 1e-5));
  BOOST_TEST(all_close(density[0], density[1], 1e-6, 1e-5));
  BOOST_TEST(all_close(density_only[0], density[1], 1e-6, 1e-5));
  for (std::size_t j = 0; j < grads[0].size(); ++j) {
    BOOST_TEST_CONTEXT("parameter " << j) {
      const double scale = grads[1][j].abs().max().item<double>() + 1e-12;
      BOOST_TEST(all_close(grads[0][j], grads[1][j], 1e-5 * scale, 1e-4));
    }
  }
}

BOOST_AUTO_TEST_CASE(grid_field_gives_the_same_with_either_kernel) {
  rn::GridFieldOptions o;
  o.grid.n_levels = 4;
  o.grid.log2_table_size = 10;
  o.grid.max_resolution = 64;
  o.aabb = {-1, -1, -1, 1, 1, 1};
  o.init_scale = 0.5;  // a table far from zero, so that the encoding matters
  torch::manual_seed(8);
  rn::GridField field(o);
  check_field_kernels(field, o.aabb, 300);
}

BOOST_AUTO_TEST_CASE(shipped_lego_weights_give_the_same_with_either_kernel) {
  // The fast recipe's field (configs/nerf_lego_fast.yaml) with its shipped weights: densities up
  // to the clamp, trained ReLU patterns.
  rn::GridFieldOptions o;
  o.aabb = {-0.8, -1.3, -0.5, 0.8, 1.3, 1.2};
  o.color_layers = 1;
  rn::GridField field(o);
  rn::load_field_checkpoint(std::filesystem::path(VC3D_DATA_DIR) / "nerf" / "lego_fast.pt", field, nullptr);
  torch::manual_seed(10);
  check_field_kernels(field, o.aabb, 4000);
}

BOOST_AUTO_TEST_CASE(bad_input_is_rejected) {
  Sizes s{16, 64, 15, 4, 1};
  const auto p = random_parameters(s, 9);
  const auto in = random_inputs(10, s.encoding);
  BOOST_CHECK_THROW(rn::grid_mlps_fused(in.encoded.to(torch::kDouble), in.directions, in.inside, p, 4),
                    c10::Error);
  BOOST_CHECK_THROW(rn::grid_mlps_fused(in.encoded.narrow(1, 0, 15), in.directions, in.inside, p, 4),
                    c10::Error);
  BOOST_CHECK_THROW(rn::grid_mlps_fused(in.encoded, in.directions, in.inside, p, 3), c10::Error);
  BOOST_CHECK_THROW(rn::grid_mlps_fused(in.encoded, in.directions.narrow(0, 0, 9), in.inside, p, 4),
                    c10::Error);
  BOOST_CHECK_THROW(rn::parse_field_kernel("avx"), std::invalid_argument);
  BOOST_TEST(rn::to_string(rn::parse_field_kernel("ops")) == "ops");
}

BOOST_AUTO_TEST_SUITE_END()
