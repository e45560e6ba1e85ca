// vc3d-nerf on captures: scripts/blender_to_capture.py exports the box fixture as COLMAP and
// nerfstudio folders, train saves the fitted frame in its checkpoint, evaluate reuses it on any
// layout, and export-mesh writes the shipped lego's mesh in the checkpoint's capture frame.
#include <cstdlib>
#include <fstream>

#include <sys/wait.h>

#include <boost/test/unit_test.hpp>
#include <nlohmann/json.hpp>

#include "config.h"
#include "density_mesh.h"
#include "fixture.h"
#include "nerf_recipe.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/nerf.h"

namespace rn = vc3d::rendering::nerf;
namespace fs = std::filesystem;

namespace {

int run(const std::string& command) {
  const int status = std::system((command + " > /dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kTool = std::string(VC3D_BIN_DIR) + "/vc3d-nerf";
const std::string kFast = std::string(VC3D_SOURCE_DIR) + "/configs/nerf_lego_fast.yaml";

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// The box fixture (8 training and 2 test views of 16 x 16) under <root>/blender, exported by
// scripts/blender_to_capture.py to <root>/<name> in `layout`.
fs::path export_box_fixture(const fs::path& root, const std::string& name, const std::string& layout) {
  const fs::path blender = root / "blender";
  if (!fs::exists(blender)) {
    vc3d::testing::write_box_fixture(blender, "train", 8, 16);
    vc3d::testing::write_box_fixture(blender, "test", 2, 16, 0.3);
  }
  const std::string script = std::string(VC3D_PYTHON) + " " + VC3D_SOURCE_DIR + "/scripts/blender_to_capture.py ";
  BOOST_REQUIRE(run(script + blender.string() + " " + (root / name).string() + " --layout " + layout) == 0);
  return root / name;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(capture_tool)

BOOST_AUTO_TEST_CASE(train_saves_the_capture_frame_and_evaluate_reuses_it) {
  vc3d::testing::TempDir dir("vc3d_capture_tool");
  const fs::path blender = dir.path / "blender";
  export_box_fixture(dir.path, "colmap", "colmap-text");
  export_box_fixture(dir.path, "ns", "nerfstudio");
  // Cameras normalisation with radius 3: the fixture's cameras sit at 4 around the origin, so
  // the frame is centre 0, scale 0.75.
  const std::string tiny = " --config " + kFast +
                           " --set data.image_size=[16,16] --set training.max_steps=3 --set training.batch_size=64"
                           " --set training.n_val_views=0 --set occupancy.warmup_steps=1 --set data.camera_radius=3"
                           " --threads 1";
  const fs::path out = dir.path / "run";
  BOOST_REQUIRE(run(kTool + " train --data " + (dir.path / "colmap").string() + " --output-dir " + out.string() + tiny) == 0);
  const rn::SceneTransform t = rn::checkpoint_scene_transform(out / "checkpoint.pt");
  BOOST_TEST(std::abs(t.scale - 0.75) < 1e-6);
  for (double c : t.centre) BOOST_TEST(std::abs(c) < 1e-6);
  BOOST_TEST(std::abs(rn::checkpoint_scene_transform(out / "weights.pt").scale - 0.75) < 1e-6);
  // The same frame on every layout: equal PSNR on the same test views.
  std::vector<double> psnr;
  for (const fs::path& data : {dir.path / "colmap", dir.path / "ns", blender}) {
    const fs::path eval = dir.path / ("eval_" + data.filename().string());
    BOOST_REQUIRE(run(kTool + " evaluate --data " + data.string() + " --checkpoint " +
                      (out / "checkpoint.pt").string() + " --output-dir " + eval.string() + tiny) == 0);
    psnr.push_back(read_json(eval / "metrics.json")["psnr_mean"].get<double>());
  }
  BOOST_TEST(std::abs(psnr[0] - psnr[2]) < 1e-3);
  BOOST_TEST(std::abs(psnr[1] - psnr[2]) < 1e-3);
  // A bad normalisation name is refused with exit 2.
  BOOST_TEST(run(kTool + " train --data " + (dir.path / "colmap").string() + " --output-dir " +
                 (dir.path / "bad").string() + tiny + " --set data.normalization=sphere") == 2);
}

BOOST_AUTO_TEST_CASE(export_mesh_writes_the_capture_frame) {
  // The shipped lego weights saved again with the transform centre (1, 2, 3), scale 0.5: the
  // tool's mesh is the library's field-frame mesh mapped by x / 0.5 + (1, 2, 3).
  vc3d::testing::TempDir dir("vc3d_export_mesh");
  auto config = vc3d::tools::Config::from_file(kFast);
  const auto recipe = vc3d::tools::nerf::read_recipe(config);
  auto field = rn::make_field(recipe.field);
  rn::OccupancyGrid grid(*recipe.occupancy);
  const auto steps = rn::load_field_checkpoint(fs::path(VC3D_DATA_DIR) / "nerf" / "lego_fast.pt", *field, &grid);
  rn::save_field_weights(dir.path / "moved.pt", *field, &grid, steps, rn::SceneTransform{{1, 2, 3}, 0.5});
  vc3d::tools::nerf::DensityMeshOptions o;
  o.resolution = 48;
  const auto lib = vc3d::tools::nerf::extract_density_mesh(*field, recipe.sampler.aabb, &grid, {}, o);
  const fs::path out = dir.path / "mesh";
  BOOST_REQUIRE(run(kTool + " export-mesh --config " + kFast + " --checkpoint " + (dir.path / "moved.pt").string() +
                    " --resolution 48 --output-dir " + out.string() + " --threads 1") == 0);
  const auto mesh = vc3d::geometry::read_ply_mesh(out / "mesh.ply");
  BOOST_REQUIRE(mesh.vertices.rows() == lib.mesh.vertices.rows());
  BOOST_TEST(mesh.faces.rows() == lib.mesh.faces.rows());
  const Eigen::RowVector3d shift(1, 2, 3);
  double worst = 0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    worst = std::max(worst, (mesh.vertices.row(v) - (lib.mesh.vertices.row(v) / 0.5 + shift)).cwiseAbs().maxCoeff());
  BOOST_TEST(worst < 1e-5);  // float32 in the PLY
  const auto info = read_json(out / "mesh.json");
  BOOST_TEST(info["open_edges"].get<std::int64_t>() == 0);
  BOOST_TEST(info["scene_scale"].get<double>() == 0.5);
  // The shipped weights hold no transform: the identity, as before transforms were saved.
  BOOST_TEST(rn::checkpoint_scene_transform(fs::path(VC3D_DATA_DIR) / "nerf" / "lego_fast.pt").scale == 1.0);
  // A threshold the density never reaches: exit 2, no mesh.
  BOOST_TEST(run(kTool + " export-mesh --config " + kFast + " --threshold 1e8 --resolution 16 --output-dir " +
                 (dir.path / "none").string()) == 2);
  BOOST_TEST(!fs::exists(dir.path / "none" / "mesh.ply"));
}

BOOST_AUTO_TEST_CASE(a_capture_run_evaluates_with_its_maps_renders_its_paths_and_meshes_its_foreground) {
  // The box fixture exported as COLMAP through the capture recipe, shrunk: scene model
  // unbounded, appearance auto (affine for a photograph layout), the sample budget.
  vc3d::testing::TempDir dir("vc3d_capture_recipe");
  const fs::path colmap = export_box_fixture(dir.path, "colmap", "colmap-text");
  const std::string recipe = " --config " + std::string(VC3D_SOURCE_DIR) + "/configs/nerf_capture.yaml" +
                             " --set data.longest_side=16 --set training.max_steps=3 --set training.batch_size=64"
                             " --set training.samples_per_step=4000 --set training.n_val_views=0"
                             " --set occupancy.warmup_steps=1 --set occupancy.resolution=16"
                             " --set implicit_function.log2_table_size=10 --set implicit_function.max_resolution=32"
                             " --threads 1";
  const fs::path out = dir.path / "run";
  BOOST_REQUIRE(run(kTool + " train --data " + colmap.string() + " --output-dir " + out.string() + recipe) == 0);
  BOOST_TEST(rn::checkpoint_appearance(out / "weights.pt").sizes() == torch::IntArrayRef({8, 3, 4}));
  const auto log = read_json(out / "train_log.json");
  BOOST_TEST(log[0].contains("rays_per_step"));
  BOOST_TEST(log[0].contains("samples_beyond_per_ray"));
  // evaluate states the protocol and reports the figures with and without the maps.
  const fs::path eval = dir.path / "eval";
  BOOST_REQUIRE(run(kTool + " evaluate --data " + colmap.string() + " --checkpoint " + (out / "weights.pt").string() +
                    " --output-dir " + eval.string() + recipe) == 0);
  const auto m = read_json(eval / "metrics.json");
  BOOST_TEST(m["appearance"]["model"].get<std::string>() == "affine");
  for (const char* key : {"psnr_no_map", "psnr_right_half", "psnr_right_half_fit_left", "protocol"})
    BOOST_TEST(m["appearance"].contains(key), key);
  // render follows the capture's cameras: colour and depth.
  const fs::path path = dir.path / "path";
  BOOST_REQUIRE(run(kTool + " render --data " + colmap.string() + " --checkpoint " + (out / "weights.pt").string() +
                    " --path interpolate --views 3 --output-dir " + path.string() + recipe) == 0);
  BOOST_TEST(fs::file_size(path / "render_nerf.gif") > 0);
  BOOST_TEST(fs::file_size(path / "render_depth.gif") > 0);
  // A capture path without the capture, an unknown path: exit 2, nothing written.
  BOOST_TEST(run(kTool + " render --path spiral --checkpoint " + (out / "weights.pt").string() + " --output-dir " +
                 (dir.path / "no_data").string() + recipe) == 2);
  BOOST_TEST(run(kTool + " render --path zigzag --data " + colmap.string() + " --checkpoint " +
                 (out / "weights.pt").string() + " --output-dir " + (dir.path / "zigzag").string() + recipe) == 2);
  BOOST_TEST(!fs::exists(dir.path / "no_data"));
  BOOST_TEST(!fs::exists(dir.path / "zigzag"));
  // export-mesh meshes the foreground cube only, in the capture's frame; without --data it
  // cannot know the scene model: exit 2.
  BOOST_TEST(run(kTool + " export-mesh --checkpoint " + (out / "weights.pt").string() + " --resolution 16 --output-dir " +
                 (dir.path / "mesh_no_data").string() + recipe) == 2);
  const fs::path mesh = dir.path / "mesh";
  const std::string mesh_command = kTool + " export-mesh --data " + colmap.string() + " --checkpoint " +
                                   (out / "weights.pt").string() + " --threshold 1e-6 --resolution 16 --output-dir " +
                                   mesh.string() + recipe;
  BOOST_REQUIRE_MESSAGE(run(mesh_command) == 0, "failed: " << mesh_command);
  const auto info = read_json(mesh / "mesh.json");
  BOOST_TEST(info["scene_model"].get<std::string>() == "unbounded");
  const rn::SceneTransform t = rn::checkpoint_scene_transform(out / "weights.pt");
  const double voxel = 2.0 / 16;  // the grid's border voxel around the foreground
  for (int a = 0; a < 3; ++a) {
    BOOST_TEST(info["box_max"][a].get<double>() <= (1 + voxel + 1e-6) / t.scale + t.centre[a]);
    BOOST_TEST(info["box_min"][a].get<double>() >= -(1 + voxel + 1e-6) / t.scale + t.centre[a]);
  }
}

BOOST_AUTO_TEST_SUITE_END()
