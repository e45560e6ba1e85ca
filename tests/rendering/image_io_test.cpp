// PNG and GIF round trips, 8-bit quantisation bounds, errors, and no half-written files.
#include <filesystem>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/image_io.h"

namespace fs = std::filesystem;
namespace vr = vc3d::rendering;
using vc3d::testing::all_close;

namespace {
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vc3d_image_io_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}
}  // namespace

BOOST_AUTO_TEST_SUITE(image_io)

BOOST_AUTO_TEST_CASE(png_round_trip_within_half_a_level) {
  torch::manual_seed(41);
  for (int c : {1, 3, 4}) {
    const auto image = torch::rand({7, 9, c});
    const auto path = scratch("rt" + std::to_string(c) + ".png");
    vr::write_png(path, image);
    const auto back = vr::read_image(path);
    BOOST_TEST(back.sizes() == image.sizes());
    BOOST_TEST(all_close(back, image, 0.5 / 255.0 + 1e-6));
  }
  // RGB order: a pure red image reads back red (OpenCV stores BGR).
  auto red = torch::zeros({2, 2, 3});
  red.select(2, 0).fill_(1.0);
  vr::write_png(scratch("red.png"), red);
  BOOST_TEST(all_close(vr::read_image(scratch("red.png")), red, 0.0));
  // 8-bit images given as level / 255 in float are stored exactly (the tools write bytes so).
  const auto levels = torch::arange(256, torch::kFloat).reshape({16, 16, 1}).expand({16, 16, 3}).contiguous();
  vr::write_png(scratch("levels.png"), levels / 255);
  BOOST_TEST(torch::equal((vr::read_image(scratch("levels.png")) * 255).round(), levels));
  // Values outside [0, 1] are clamped; (H, W) writes grey.
  vr::write_png(scratch("grey.png"), torch::tensor({{-1.0f, 2.0f}}));
  BOOST_TEST(all_close(vr::read_image(scratch("grey.png")), torch::tensor({{{0.0f}, {1.0f}}}), 0.0));
}

BOOST_AUTO_TEST_CASE(png_errors_and_no_partial_files) {
  BOOST_CHECK_THROW(vr::read_image(scratch("missing.png")), std::runtime_error);
  const auto path = scratch("bad.png");
  BOOST_CHECK_THROW(vr::write_png(path, torch::rand({4, 4, 2})), std::invalid_argument);
  BOOST_CHECK_THROW(vr::write_png(path, torch::zeros({4, 4, 3}, torch::kInt)), std::invalid_argument);
  BOOST_TEST(!fs::exists(path));
  // A folder that cannot be created: the write throws and leaves nothing.
  BOOST_CHECK_THROW(vr::write_png("/proc/vc3d_no_such/x.png", torch::rand({2, 2, 3})), std::exception);
}

BOOST_AUTO_TEST_CASE(gif_round_trip_through_giflib) {
  // Frames of at most 256 colours are stored exactly (8-bit rounding only).
  std::vector<torch::Tensor> frames;
  for (int k = 0; k < 3; ++k) {
    auto f = torch::zeros({12, 10, 3});
    f.narrow(0, 0, 4 * (k + 1)).select(2, k).fill_(1.0);
    frames.push_back(f);
  }
  const auto path = scratch("anim.gif");
  vr::write_gif(path, frames, {5, 0});
  const auto back = vr::read_gif(path);
  BOOST_TEST(back.size() == 3u);
  for (int k = 0; k < 3; ++k) BOOST_TEST(all_close(back[k], frames[k], 0.0));
  const auto ramp = torch::linspace(0.0, 1.0, 64).view({1, 64, 1}).expand({8, 64, 3}).contiguous();
  vr::write_gif(path, {ramp});
  BOOST_TEST(all_close(vr::read_gif(path)[0], ramp, 0.5 / 255.0 + 1e-6));
  // Many colours (smooth 2D gradient, 4096 distinct): median cut keeps every pixel close and the
  // mean colour unbiased.
  const auto u = torch::linspace(0.0, 1.0, 64);
  const auto smooth = torch::stack({u.view({64, 1}).expand({64, 64}), u.view({1, 64}).expand({64, 64}),
                                    torch::full({64, 64}, 0.5f)}, -1).contiguous();
  vr::write_gif(path, {smooth});
  const auto q = vr::read_gif(path)[0];
  BOOST_TEST((q - smooth).abs().max().item<double>() < 8.0 / 255.0);
  BOOST_TEST(std::abs((q - smooth).mean().item<double>()) < 0.5 / 255.0);
  BOOST_TEST(((fs::status(path).permissions() & fs::perms::others_read) != fs::perms::none));
}

BOOST_AUTO_TEST_CASE(gif_rejects_bad_frames) {
  const auto path = scratch("bad.gif");
  BOOST_CHECK_THROW(vr::write_gif(path, {}), std::invalid_argument);
  BOOST_CHECK_THROW(vr::write_gif(path, {torch::rand({4, 4, 3}), torch::rand({4, 5, 3})}),
                    std::invalid_argument);
  BOOST_CHECK_THROW(vr::write_gif(path, {torch::rand({4, 4, 4})}), std::invalid_argument);
  BOOST_CHECK_THROW(vr::write_gif(path, {torch::rand({4, 4, 3})}, {0, 0}), std::invalid_argument);
  BOOST_TEST(!fs::exists(path));
  BOOST_CHECK_THROW(vr::read_gif(scratch("missing.gif")), std::runtime_error);
}

BOOST_AUTO_TEST_SUITE_END()
