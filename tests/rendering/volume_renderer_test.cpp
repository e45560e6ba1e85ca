// The volume renderer: analytic depths (opaque slab, box entry), agreement with a naive
// per-sample loop on the box, chunking, backgrounds, rays that miss, gradients to SDF parameters.
#include <cmath>
#include <memory>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>
#include <torch/utils.h>

#include "compare_tensor.h"
#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/compositing.h"
#include "vc3d/rendering/sdf_scene.h"
#include "vc3d/rendering/volume_renderer.h"

namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

namespace {

// Density 1e10 from distance `distance` from the origin on, colour constant: for rays from the
// origin (rays_from_origin), an opaque wall at ray length `distance`. Counts its calls and the
// samples of the largest call.
struct SlabField : vr::Field {
  double distance;
  std::int64_t max_samples_seen = 0, calls = 0;
  explicit SlabField(double d) : distance(d) {}
  vr::FieldOutput forward(const vr::FieldSamples& samples) override {
    const auto n = samples.points.size(0);
    max_samples_seen = std::max(max_samples_seen, n);
    ++calls;
    const auto r = samples.points.norm(2, -1);
    vr::FieldOutput out;
    out.density = (r >= distance - 1e-5).to(r.scalar_type()) * 1e10;  // float32 norms
    out.color = torch::tensor({0.2, 0.4, 0.6}, samples.points.options()).expand({n, 3});
    return out;
  }
};

vr::RayBundle random_rays(std::int64_t n, torch::Dtype dtype = torch::kFloat) {
  vr::RayBundle rays;
  rays.origins = torch::randn({n, 3}, dtype);
  auto d = torch::randn({n, 3}, dtype);
  rays.directions = d / d.norm(2, 1, true);
  return rays;
}

vr::RayBundle rays_from_origin(std::int64_t n) {
  vr::RayBundle rays = random_rays(n);
  rays.origins = torch::zeros_like(rays.origins);
  return rays;
}

std::shared_ptr<vr::SdfVolume> course_box(double side = 1.75) {
  return std::make_shared<vr::SdfVolume>(
      std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0}, std::array<double, 3>{side, side, side}));
}

}  // namespace

BOOST_AUTO_TEST_SUITE(volume_renderer)

BOOST_AUTO_TEST_CASE(opaque_slab_depth_equals_its_distance) {
  torch::manual_seed(21);
  const vr::StratifiedSampler sampler(41, 0.0, 4.0);  // samples every 0.1
  for (double d : {0.0, 1.5, 3.2}) {
    SlabField slab(d);
    const auto out = vr::render(slab, sampler, rays_from_origin(64));
    BOOST_TEST(all_close(out.depth, torch::full({64}, d), 1e-5));
    BOOST_TEST(all_close(out.opacity, torch::ones({64}), 1e-6));
    BOOST_TEST(all_close(out.color, torch::tensor({0.2f, 0.4f, 0.6f}).expand({64, 3}), 1e-6));
  }
  // Off the sample grid, the depth is the first sample at or behind the slab.
  SlabField slab(1.53);
  const auto out = vr::render(slab, sampler, rays_from_origin(8));
  BOOST_TEST(all_close(out.depth, torch::full({8}, 1.6), 1e-5));
}

BOOST_AUTO_TEST_CASE(box_centre_pixel_depth_is_the_analytic_entry) {
  auto box = course_box();
  torch::NoGradGuard no_grad;
  // Odd size so one pixel sits on the optical axis; camera 0 of the orbit at (0, 0, -3).
  const auto cam = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0}, 1.0, {33, 33});
  // The course's mapping gives every sample the opacity a(s) whatever the spacing, so the
  // expected depth drifts in front of the surface as S grows (at S = 256 it is 0.045 early);
  // at the course's sampling it lies within one sample spacing of the entry.
  for (int S : {32, 64}) {
    const vr::StratifiedSampler sampler(S, 0.0, 5.0);
    const auto out = vr::render(*box, sampler, cam);
    const double depth = out.depth[16][16].item<double>();
    const double spacing = 5.0 / (S - 1);
    BOOST_TEST_MESSAGE("S = " << S << ": centre depth " << depth << ", entry 2.125");
    BOOST_TEST(std::abs(depth - 2.125) < spacing);
    BOOST_TEST(out.opacity[16][16].item<double>() > 0.999);
  }
}

BOOST_AUTO_TEST_CASE(box_matches_a_naive_per_sample_loop) {
  // On the optical axis the box SDF is s(t) = |t - 3| - 0.875; the course composites the per-sample
  // opacity a(s) front to back. Colour: rainbow clamp(|p|, 0.02, 0.98) with p = (0, 0, t - 3).
  auto box = course_box();
  box->to(torch::kDouble);
  const int S = 64;
  const vr::StratifiedSampler sampler(S, 0.0, 5.0);
  vr::RayBundle ray;
  ray.origins = torch::tensor({{0.0, 0.0, -3.0}}, torch::kDouble);
  ray.directions = torch::tensor({{0.0, 0.0, 1.0}}, torch::kDouble);
  const auto out = vr::render(*box, sampler, ray);
  double T = 1.0, depth = 0.0, blue = 0.0, opacity = 0.0;
  for (int k = 0; k < S; ++k) {
    const double t = 5.0 * k / (S - 1);
    const double s = std::abs(t - 3.0) - 0.875;
    const double a = s > 0 ? 0.5 * std::exp(-s / 0.05) : 1.0 - 0.5 * std::exp(s / 0.05);
    const double w = T * a;
    depth += w * t;
    opacity += w;
    blue += w * std::min(0.98, std::max(0.02, std::abs(t - 3.0)));
    T *= 1.0 - a;
  }
  BOOST_TEST(out.depth.item<double>() == depth, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(out.opacity.item<double>() == opacity, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(out.color[0][2].item<double>() == blue, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(out.color[0][0].item<double>() == 0.02 * opacity, boost::test_tools::tolerance(1e-12));
}

BOOST_AUTO_TEST_CASE(chunked_equals_unchunked_and_chunks_bound_the_batch) {
  torch::manual_seed(22);
  auto box = course_box();
  torch::NoGradGuard no_grad;
  const auto cam = vr::look_at({1.0, 1.2, -2.6}, {0, 0, 0}, {0, 1, 0}, 1.0, {20, 15});
  const vr::StratifiedSampler sampler(32, 0.0, 5.0);
  vr::RenderOptions whole, chunked;
  whole.chunk_size = 1 << 20;
  chunked.chunk_size = 7;
  const auto a = vr::render(*box, sampler, cam, whole);
  const auto b = vr::render(*box, sampler, cam, chunked);
  BOOST_TEST(all_close(a.color, b.color, 0.0));
  BOOST_TEST(all_close(a.depth, b.depth, 0.0));
  BOOST_TEST(all_close(a.opacity, b.opacity, 0.0));
  BOOST_TEST(a.color.sizes() == torch::IntArrayRef({15, 20, 3}));
  SlabField slab(1.0);
  vr::RenderOptions small;
  small.chunk_size = 10;
  vr::render(slab, sampler, rays_from_origin(95), small);
  BOOST_TEST(slab.max_samples_seen == 10 * 32);
  BOOST_TEST(slab.calls == 10);
  small.chunk_size = 0;
  BOOST_CHECK_THROW(vr::render(slab, sampler, random_rays(5), small), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(rays_that_miss_show_the_background) {
  auto box = course_box(0.5);
  torch::NoGradGuard no_grad;
  vr::RayBundle rays;
  rays.origins = torch::tensor({{0.0f, 0.0f, -3.0f}, {0.0f, 0.0f, -3.0f}});
  rays.directions = torch::tensor({{0.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f}});  // away, sideways
  const vr::StratifiedSampler sampler(64, 0.0, 5.0);
  vr::RenderOptions white;
  white.white_background = true;
  const auto w = vr::render(*box, sampler, rays, white);
  const auto b = vr::render(*box, sampler, rays);
  BOOST_TEST(w.opacity.max().item<double>() < 1e-12);
  BOOST_TEST(all_close(w.color, torch::ones({2, 3}), 1e-6));
  BOOST_TEST(all_close(b.color, torch::zeros({2, 3}), 1e-6));
  BOOST_TEST(all_close(w.depth, torch::zeros({2}), 1e-6));
}

BOOST_AUTO_TEST_CASE(gradients_reach_the_sdf_parameters) {
  auto box = course_box();
  const auto cam = vr::look_at({0.5, 0.8, -3.0}, {0, 0, 0}, {0, 1, 0}, 1.0, {16, 16});
  const vr::StratifiedSampler sampler(48, 0.0, 5.0);
  const auto out = vr::render(*box, sampler, cam);
  (out.color.mean() + out.depth.mean()).backward();
  for (const auto& p : box->named_parameters()) {
    BOOST_TEST_CONTEXT("parameter " << p.key()) {
      BOOST_TEST(p.value().grad().defined());
      BOOST_TEST(torch::isfinite(p.value().grad()).all().item<bool>());
      BOOST_TEST(p.value().grad().abs().sum().item<double>() > 0.0);
    }
  }
}

BOOST_AUTO_TEST_CASE(sdf_parameter_gradients_match_finite_differences) {
  auto shape = std::make_shared<vr::BoxSdf>(std::array<double, 3>{0.1, -0.05, 0.0},
                                            std::array<double, 3>{1.5, 1.2, 1.0});
  vr::SdfVolume volume(shape, {1.0, 0.3, true, {1.0, 1.0, 1.0}});  // wide beta: smooth in params
  volume.to(torch::kDouble);
  const auto cam = vr::look_at({0.7, 0.4, -2.5}, {0, 0, 0}, {0, 1, 0}, 1.0, {5, 4}).to(torch::kDouble);
  const auto rays = vr::get_rays_for_image(cam);
  const vr::StratifiedSampler sampler(40, 0.5, 4.5);
  const auto probe = torch::rand({20, 3}, torch::kDouble);
  const torch::Tensor c0 = shape->center_.detach().clone();
  const torch::Tensor s0 = shape->side_lengths_.detach().clone();
  auto through_center = [&](const torch::Tensor& c) {
    shape->center_ = c;
    const auto out = vr::render(volume, sampler, rays);
    return (out.color * probe).sum() + out.depth.sum();
  };
  auto through_sides = [&](const torch::Tensor& s) {
    shape->side_lengths_ = s;
    const auto out = vr::render(volume, sampler, rays);
    return (out.color * probe).sum() + out.depth.sum();
  };
  const auto gc = vc3d::testing::autograd_gradient(through_center, c0);
  const auto nc = vc3d::testing::numerical_gradient(through_center, c0);
  shape->center_ = c0;
  const auto gs = vc3d::testing::autograd_gradient(through_sides, s0);
  const auto ns = vc3d::testing::numerical_gradient(through_sides, s0);
  BOOST_TEST(all_close(gc, nc, 1e-6, 1e-6));
  BOOST_TEST(all_close(gs, ns, 1e-6, 1e-6));
  BOOST_TEST(gc.abs().sum().item<double>() > 1e-3);
}

BOOST_AUTO_TEST_CASE(bad_field_outputs_are_reported) {
  struct Broken : vr::Field {
    vr::FieldOutput forward(const vr::FieldSamples& samples) override {
      const auto n = samples.points.size(0);
      return {torch::zeros({n, 1}), torch::zeros({n, 1, 3})};
    }
  } broken;
  torch::manual_seed(1);
  BOOST_CHECK_THROW(vr::render(broken, vr::StratifiedSampler(4, 0.0, 1.0), random_rays(3)),
                    std::runtime_error);
}

BOOST_AUTO_TEST_SUITE_END()
