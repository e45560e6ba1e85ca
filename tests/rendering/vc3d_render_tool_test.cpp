// vc3d-render end to end: exit codes on bad input (2, nothing written), a small run, and the
// Problem 1 pictures against the TA's (grid_vis, ray_vis, point_vis).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include <sys/wait.h>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "vc3d/rendering/image_io.h"

namespace fs = std::filesystem;
namespace vr = vc3d::rendering;

namespace {

const std::string kTool = std::string(VC3D_BIN_DIR) + "/vc3d-render";
const std::string kBox = std::string(VC3D_SOURCE_DIR) + "/configs/box.yaml";

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vc3d_render_tool_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  return dir;
}

int run(const std::string& args) {
  const std::string cmd = kTool + " " + args + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool empty_or_missing(const fs::path& dir) { return !fs::exists(dir) || fs::is_empty(dir); }

struct Match {
  double mad, psnr;
};
Match compare_rgb(const fs::path& a, const fs::path& b) {
  const auto x = vr::read_image(a).narrow(2, 0, 3).to(torch::kDouble);
  const auto y = vr::read_image(b).narrow(2, 0, 3).to(torch::kDouble);
  BOOST_REQUIRE(x.sizes() == y.sizes());
  const double mad = (x - y).abs().mean().item<double>();
  const double mse = (x - y).pow(2).mean().item<double>();
  return {mad, mse > 0 ? 10.0 * std::log10(1.0 / mse) : INFINITY};
}

}  // namespace

BOOST_AUTO_TEST_SUITE(vc3d_render_tool)

BOOST_AUTO_TEST_CASE(exit_codes_on_bad_input) {
  BOOST_TEST(run("--help") == 0);
  BOOST_TEST(run("") == 2);
  const auto out = fresh_dir("bad");
  const std::string o = " --output-dir " + out.string();
  BOOST_TEST(run("--config /nonexistent/box.yaml" + o) == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set renderer.typo=1") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set sampler.n_pts_per_ray=-3") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set sampler.min_depth=abc") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set implicit_function.sdf.type=cone") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set data.image_size=[0,5]") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --set type=train") == 2);  // no training section
  BOOST_TEST(run("--config " + kBox + o + " --set 'implicit_function.sdf.side_lengths.val=[1,-1,1]'") == 2);
  BOOST_TEST(run("--config " + kBox + o + " --threads -1") == 2);
  // --resume: only a fit resumes, and only from a checkpoint an interrupted fit left.
  BOOST_TEST(run("--config " + kBox + o + " --resume") == 2);
  BOOST_TEST(run("--config " + std::string(VC3D_SOURCE_DIR) + "/configs/train_box.yaml" + o +
                 " --resume") == 2);
  BOOST_TEST(empty_or_missing(out));
}

BOOST_AUTO_TEST_CASE(small_render_writes_every_picture) {
  const auto out = fresh_dir("small");
  BOOST_TEST(run("--config " + kBox + " --output-dir " + out.string() +
                 " --set 'data.image_size=[24,20]' --set output.n_views=3 --set sampler.n_pts_per_ray=16") == 0);
  for (const char* f : {"grid_vis.png", "ray_vis.png", "point_vis.png", "depth_vis.png", "render_cube.gif",
                        "config.yaml", "scene.json"}) {
    BOOST_TEST_CONTEXT(f) { BOOST_TEST(fs::is_regular_file(out / f)); }
  }
  BOOST_TEST(vr::read_gif(out / "render_cube.gif").size() == 3u);
  BOOST_TEST(vr::read_image(out / "grid_vis.png").sizes() == torch::IntArrayRef({20, 24, 3}));
}

BOOST_AUTO_TEST_CASE(box_fit_runs_and_reports_parameters) {
  const std::string train = std::string(VC3D_SOURCE_DIR) + "/configs/train_box.yaml";
  const auto bad = fresh_dir("train_bad");
  BOOST_TEST(run("--config " + train + " --output-dir " + bad.string() +
                 " --set data.cameras.cam1.image=render/no_such.png") == 2);
  BOOST_TEST(empty_or_missing(bad));
  const auto out = fresh_dir("train");
  BOOST_TEST(run("--config " + train + " --output-dir " + out.string() +
                 " --set training.num_epochs=2 --set training.batch_size=512 --set output.n_views=1 --threads 1") == 0);
  BOOST_TEST(fs::is_regular_file(out / "scene.json"));
  BOOST_TEST(fs::is_regular_file(out / "render_cube.gif"));
}

BOOST_AUTO_TEST_CASE(pictures_match_the_ta_images) {
  const fs::path ta = fs::path(VC3D_SHARED_DATA_DIR) / "reference/3dvc_hw2/ta_images";
  if (!fs::exists(ta / "grid_vis.png")) {
    BOOST_TEST_MESSAGE("TA images not found under " << ta << "; skipped");
    return;
  }
  const auto out = fresh_dir("ta");
  BOOST_REQUIRE(run("--config " + kBox + " --output-dir " + out.string() + " --set output.n_views=1") == 0);
  // Thresholds: grid and ray pictures are analytic (8-bit rounding only); the point cloud differs
  // by PyTorch3D's exact rasterisation (pixel-centre offsets, sub-pixel disks).
  const struct {
    const char* name;
    double min_psnr;
  } pictures[] = {{"grid_vis.png", 40.0}, {"ray_vis.png", 40.0}, {"point_vis.png", 20.0}};
  for (const auto& p : pictures) {
    const Match m = compare_rgb(out / p.name, ta / p.name);
    std::cout << "vc3d-render vs TA " << p.name << ": mean |diff| " << m.mad << ", PSNR " << m.psnr
              << " dB\n";
    BOOST_TEST_CONTEXT(p.name) { BOOST_TEST(m.psnr > p.min_psnr); }
  }
}

BOOST_AUTO_TEST_SUITE_END()
