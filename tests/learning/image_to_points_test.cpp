// ImageToPoints and fibonacci_sphere against hand-derived answers and a per-point loop.
#include <boost/test/unit_test.hpp>

#include <cmath>

#include <torch/types.h>
#include <torch/utils.h>

#include "compare_tensor.h"
#include "vc3d/learning/image_to_points.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

vl::ImageToPointsOptions small(vl::PointDecoder decoder) {
  vl::ImageToPointsOptions o;
  o.image_size = 32;
  o.channels = 4;
  o.feature_dim = 8;
  o.num_points = 50;
  o.decoder = decoder;
  return o;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(image_to_points)

BOOST_AUTO_TEST_CASE(fibonacci_sphere_matches_the_lattice_formula) {
  // Point i: y = 1 - 2 (i + 1/2) / n, radius sqrt(1 - y^2), angle i pi (3 - sqrt 5), in double.
  const int n = 101;
  const auto p = vl::fibonacci_sphere(n);
  BOOST_TEST(p.sizes() == torch::IntArrayRef({n, 3}));
  auto a = p.accessor<float, 2>();
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const double y = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - y * y);
    worst = std::max({worst, std::abs(a[i][0] - r * std::cos(golden * i)), std::abs(a[i][1] - y),
                      std::abs(a[i][2] - r * std::sin(golden * i))});
  }
  BOOST_TEST(worst < 1e-6);
  BOOST_TEST(vt::all_close(p.norm(2, 1), torch::ones({n}), 1e-6));
  BOOST_TEST(p.mean(0).abs().max().item<float>() < 0.02);  // spread evenly: centroid near 0
  BOOST_CHECK_THROW(vl::fibonacci_sphere(0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(output_shape_and_centre_offset_for_both_decoders) {
  for (const vl::PointDecoder decoder : {vl::PointDecoder::fc, vl::PointDecoder::folding}) {
    torch::manual_seed(0);
    vl::ImageToPoints model(small(decoder));
    model->eval();
    const auto images = torch::rand({3, 3, 32, 32});
    torch::NoGradGuard no_grad;
    const auto before = model->forward(images);
    BOOST_TEST(before.sizes() == torch::IntArrayRef({3, 50, 3}));
    // The centre is a plain offset of every output point.
    model->set_center(torch::tensor({0.5, -1.0, 4.0}));
    const auto after = model->forward(images);
    BOOST_TEST(vt::all_close(after - before, torch::tensor({0.5f, -1.0f, 4.0f}).expand({3, 50, 3}), 1e-5));
    // One image at a time gives the batch's answer (eval mode: no batch statistics).
    BOOST_TEST(vt::all_close(model->forward(images.slice(0, 1, 2)), after.slice(0, 1, 2), 1e-5));
    BOOST_CHECK_THROW(model->forward(torch::rand({3, 3, 16, 16})), c10::Error);
    BOOST_CHECK_THROW(model->set_center(torch::zeros({2})), c10::Error);
  }
}

BOOST_AUTO_TEST_CASE(bad_options_name_the_field) {
  auto expect = [](vl::ImageToPointsOptions o, const std::string& field) {
    try {
      vl::ImageToPoints model(o);
      BOOST_TEST(false, "no error for " << field);
    } catch (const std::invalid_argument& e) {
      BOOST_TEST(std::string(e.what()).find(field) != std::string::npos, e.what());
    }
  };
  auto o = small(vl::PointDecoder::fc);
  o.image_size = 30;
  expect(o, "model.image_size");
  o = small(vl::PointDecoder::fc);
  o.channels = 0;
  expect(o, "model.channels");
  o = small(vl::PointDecoder::fc);
  o.num_points = 0;
  expect(o, "model.num_points");
  o = small(vl::PointDecoder::fc);
  o.decoder = static_cast<vl::PointDecoder>(7);
  expect(o, "model.decoder");
  BOOST_CHECK_THROW(vl::parse_point_decoder("deconv"), std::invalid_argument);
  for (const auto d : {vl::PointDecoder::fc, vl::PointDecoder::folding})
    BOOST_TEST((vl::parse_point_decoder(vl::to_string(d)) == d));
}

BOOST_AUTO_TEST_SUITE_END()
