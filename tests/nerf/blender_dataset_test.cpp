// The Blender loader on a hand-made two-view fixture, and its errors.
#include <fstream>

#include <boost/test/unit_test.hpp>
#include <nlohmann/json.hpp>

#include "compare_tensor.h"
#include "fixture.h"
#include "vc3d/common/input_error.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/nerf/blender_dataset.h"
#include "vc3d/rendering/rays.h"

namespace rn = vc3d::rendering::nerf;
namespace fs = std::filesystem;
using vc3d::testing::all_close;
using vc3d::testing::TempDir;

namespace {

// Two 4x4 RGBA views: view 0 is opaque red on the left half and fully transparent on the right;
// view 1 is half-transparent green everywhere. Poses: identity, and a camera at (0, 0, 4).
void write_two_views(const fs::path& root, const std::string& second_path = "./train/b") {
  fs::create_directories(root / "train");
  auto a = torch::zeros({4, 4, 4});
  a.narrow(1, 0, 2).select(2, 0).fill_(1.0);
  a.narrow(1, 0, 2).select(2, 3).fill_(1.0);
  vc3d::rendering::write_png(root / "train" / "a.png", a);
  auto b = torch::zeros({4, 4, 4});
  b.select(2, 1).fill_(1.0);
  b.select(2, 3).fill_(128.0 / 255.0);
  vc3d::rendering::write_png(root / "train" / "b.png", b);
  nlohmann::json doc = {{"camera_angle_x", 2 * std::atan(0.5)},
                        {"frames",
                         {{{"file_path", "./train/a"},
                           {"transform_matrix", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}}},
                          {{"file_path", second_path},
                           {"transform_matrix", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 4}, {0, 0, 0, 1}}}}}}};
  std::ofstream(root / "transforms_train.json") << doc.dump();
}

}  // namespace

BOOST_AUTO_TEST_SUITE(blender_dataset)

BOOST_AUTO_TEST_CASE(two_view_fixture_loads_composited_and_downsampled) {
  TempDir dir("vc3d_blender");
  write_two_views(dir.path);
  rn::BlenderOptions o;
  o.width = o.height = 2;
  o.background = {0.0f, 0.0f, 1.0f};
  const auto s = rn::load_blender_split(dir.path, "train", o);
  BOOST_TEST(s.images.sizes() == torch::IntArrayRef({2, 2, 2, 3}));
  // View 0: the left column is red, the right column the blue background (area average of 2x2).
  BOOST_TEST(all_close(s.images[0].select(1, 0), torch::tensor({{1.0f, 0.f, 0.f}, {1.0f, 0.f, 0.f}}), 1e-6));
  BOOST_TEST(all_close(s.images[0].select(1, 1), torch::tensor({{0.f, 0.f, 1.0f}, {0.f, 0.f, 1.0f}}), 1e-6));
  // View 1: green over blue at alpha 128/255.
  const float a = 128.0f / 255.0f;
  BOOST_TEST(all_close(s.images[1][0][0], torch::tensor({0.f, a, 1 - a}), 1e-6));
  // focal = 0.5 W / tan(0.5 fov) = 0.5 * 2 / 0.5 = 2 pixels at the output size.
  BOOST_TEST(std::abs(s.focal_px - 2.0) < 1e-9);
  // Camera 1 sits at the pose's translation and looks down its -Z axis.
  BOOST_TEST(all_close(s.cameras[1].center(), torch::tensor({0.f, 0.f, 4.f}), 1e-5));
  auto [origins, directions] = rn::split_rays(s);
  BOOST_TEST(origins.sizes() == torch::IntArrayRef({8, 3}));
  const auto mean_dir = directions.narrow(0, 4, 4).mean(0);
  BOOST_TEST(all_close(mean_dir / mean_dir.norm(), torch::tensor({0.f, 0.f, -1.f}), 1e-5));
  // Pixel (0, 0) is the top-left: its ray points left (-X) and up (+Y) in the Blender camera.
  BOOST_TEST(directions[0][0].item<float>() < 0);
  BOOST_TEST(directions[0][1].item<float>() > 0);
}

BOOST_AUTO_TEST_CASE(errors_name_the_problem) {
  rn::BlenderOptions o;
  o.width = o.height = 4;
  {
    TempDir dir("vc3d_blender_missing_json");
    BOOST_CHECK_THROW(rn::load_blender_split(dir.path, "train", o), std::runtime_error);
  }
  {
    TempDir dir("vc3d_blender_missing_image");
    write_two_views(dir.path, "./train/nothere");
    BOOST_CHECK_EXCEPTION(rn::load_blender_split(dir.path, "train", o), std::runtime_error,
                          [](const std::runtime_error& e) { return std::string(e.what()).find("nothere") != std::string::npos; });
  }
  {
    TempDir dir("vc3d_blender_escape");
    write_two_views(dir.path, "../../etc/passwd");
    BOOST_CHECK_EXCEPTION(rn::load_blender_split(dir.path, "train", o), std::runtime_error,
                          [](const std::runtime_error& e) { return std::string(e.what()).find("leaves") != std::string::npos; });
    write_two_views(dir.path, "/etc/hostname");
    BOOST_CHECK_THROW(rn::load_blender_split(dir.path, "train", o), std::runtime_error);
  }
  {
    TempDir dir("vc3d_blender_bad_json");
    write_two_views(dir.path);
    std::ofstream(dir.path / "transforms_train.json") << "{\"camera_angle_x\": 0.5, \"frames\": [";
    BOOST_CHECK_EXCEPTION(rn::load_blender_split(dir.path, "train", o), std::runtime_error,
                          [](const std::runtime_error& e) { return std::string(e.what()).find("malformed JSON") != std::string::npos; });
    std::ofstream(dir.path / "transforms_train.json") << "{\"camera_angle_x\": \"wide\", \"frames\": []}";
    BOOST_CHECK_THROW(rn::load_blender_split(dir.path, "train", o), std::runtime_error);
    std::ofstream(dir.path / "transforms_train.json")
        << "{\"camera_angle_x\": 0.5, \"frames\": [{\"file_path\": \"./train/a\", \"transform_matrix\": [[1,0,0]]}]}";
    BOOST_CHECK_THROW(rn::load_blender_split(dir.path, "train", o), std::runtime_error);
  }
  {
    TempDir dir("vc3d_blender_sizes");
    write_two_views(dir.path);
    vc3d::rendering::write_png(dir.path / "train" / "b.png", torch::zeros({6, 6, 4}));
    BOOST_CHECK_EXCEPTION(rn::load_blender_split(dir.path, "train", o), std::runtime_error,
                          [](const std::runtime_error& e) { return std::string(e.what()).find("expected 4x4") != std::string::npos; });
    rn::BlenderOptions wide = o;
    wide.width = 8;
    BOOST_CHECK_THROW(rn::load_blender_split(dir.path, "train", wide), std::runtime_error);  // aspect
  }
  rn::BlenderOptions bad = o;
  bad.width = 0;
  BOOST_CHECK_THROW(rn::validate(bad), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(linked_folders_load_and_paths_are_judged_on_their_text) {
  // train/ is a symbolic link to a folder elsewhere, as people link large data sets.
  TempDir elsewhere("vc3d_blender_elsewhere"), dir("vc3d_blender_linked");
  write_two_views(elsewhere.path);
  fs::create_directory_symlink(elsewhere.path / "train", dir.path / "train");
  fs::copy_file(elsewhere.path / "transforms_train.json", dir.path / "transforms_train.json");
  rn::BlenderOptions o;
  o.width = o.height = 4;
  BOOST_TEST(rn::load_blender_split(dir.path, "train", o).images.size(0) == 2);
  // A ".." that stays inside is fine; one that climbs out is refused, as is an absolute path.
  write_two_views(dir.path / "x", "./train/../train/b");
  BOOST_TEST(rn::load_blender_split(dir.path / "x", "train", o).images.size(0) == 2);
  for (const std::string bad : {"train/../../b", "../x/train/b", "/tmp/b"}) {
    write_two_views(dir.path / "y", bad);
    BOOST_CHECK_EXCEPTION(rn::load_blender_split(dir.path / "y", "train", o), vc3d::InputError,
                          [&](const vc3d::InputError& e) { return std::string(e.what()).find(bad) != std::string::npos; });
  }
}

BOOST_AUTO_TEST_SUITE_END()
