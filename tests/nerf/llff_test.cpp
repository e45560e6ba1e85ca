// LLFF captures (poses_bounds.npy + images/ or images_N/): a Blender dataset exported by hand to
// the LLFF layout loads to the Blender loader's rays; bounds, folder choice and bad files; the
// .npy reader; NDC rays against NeRF's formula; the scene model chosen from the cameras.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <map>
#include <random>
#include <sstream>

#include <boost/test/unit_test.hpp>
#include <nlohmann/json.hpp>

#include "capture_checks.h"
#include "compare_tensor.h"
#include "fixture.h"
#include "vc3d/common/input_error.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/nerf/capture_dataset.h"
#include "vc3d/rendering/nerf/ndc_rays.h"
#include "vc3d/rendering/nerf/scene_model.h"
#include "vc3d/rendering/rays.h"

namespace rn = vc3d::rendering::nerf;
namespace vr = vc3d::rendering;
namespace fs = std::filesystem;
using vc3d::testing::all_close;
using vc3d::testing::TempDir;

namespace {

// Rays agree with the Blender loader's to this (float32 poses, two routes).
constexpr double kRayTol = 1e-5;

// A .npy file as NumPy writes it: version 1.0, a dict header padded to 64 bytes, then the data.
std::string npy_bytes(const std::vector<double>& values, std::int64_t rows, std::int64_t cols,
                      const std::string& descr = "<f8", const std::string& order = "False",
                      const std::string& shape = "") {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': " + order + ", 'shape': " +
                       (shape.empty() ? "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")" : shape) + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += char(1);
  out += char(0);
  out += char(header.size() & 0xff);
  out += char(header.size() >> 8);
  out += header;
  for (double v : values) {
    if (descr == "<f4") {
      const float f = float(v);
      out.append(reinterpret_cast<const char*>(&f), 4);
    } else {
      out.append(reinterpret_cast<const char*>(&v), 8);
    }
  }
  return out;
}

void write_file(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

// One LLFF row: the OpenGL pose turned into LLFF's (down, right, back) columns, the inverse of
// the loader's [col1, -col0, col2]: llff col0 = -gl col1, col1 = gl col0, col2 = gl col2.
std::vector<double> llff_row(const torch::Tensor& c2w_gl, double h, double w, double focal, double near, double far) {
  std::vector<double> row(17);
  const auto g = [&](int r, int c) { return c2w_gl[r][c].item<double>(); };
  for (int r = 0; r < 3; ++r) {
    row[std::size_t(r * 5 + 0)] = -g(r, 1);
    row[std::size_t(r * 5 + 1)] = g(r, 0);
    row[std::size_t(r * 5 + 2)] = g(r, 2);
    row[std::size_t(r * 5 + 3)] = g(r, 3);
  }
  row[4] = h;
  row[9] = w;
  row[14] = focal;
  row[15] = near;
  row[16] = far;
  return row;
}

struct BlenderView {
  fs::path file;
  torch::Tensor c2w;
};

std::vector<BlenderView> blender_views(const fs::path& root, const std::string& split) {
  std::ifstream in(root / ("transforms_" + split + ".json"));
  const auto doc = nlohmann::json::parse(in);
  std::vector<BlenderView> out;
  for (const auto& f : doc["frames"]) {
    std::string p = f["file_path"].get<std::string>();
    if (p.rfind("./", 0) == 0) p = p.substr(2);
    if (fs::path(p).extension().empty()) p += ".png";
    BlenderView v;
    v.file = root / p;
    v.c2w = torch::empty({4, 4}, torch::kDouble);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) v.c2w[r][c] = f["transform_matrix"][r][c].get<double>();
    out.push_back(v);
  }
  return out;
}

// The box fixture's 16 views (12 train, 4 test) exported as an LLFF capture: image000 ... image015
// in images/ (16 x 16) and images_2/ (8 x 8, area-averaged), bounds near = 2 + i / 10, far = 6.
struct LlffBox {
  TempDir dir{"vc3d_llff"};
  fs::path blender = dir.path / "blender", llff = dir.path / "llff";
  std::vector<BlenderView> views;
  double angle = 0, focal = 0;
  LlffBox() {
    vc3d::testing::write_box_fixture(blender, "train", 12, 16);
    vc3d::testing::write_box_fixture(blender, "test", 4, 16, 0.3);
    views = blender_views(blender, "train");
    for (auto& v : blender_views(blender, "test")) views.push_back(v);
    std::ifstream in(blender / "transforms_train.json");
    angle = nlohmann::json::parse(in)["camera_angle_x"].get<double>();
    focal = 0.5 * 16 / std::tan(0.5 * angle);
    fs::create_directories(llff / "images");
    fs::create_directories(llff / "images_2");
    std::vector<double> rows;
    for (std::size_t i = 0; i < views.size(); ++i) {
      std::ostringstream name;
      name << "image" << std::setw(3) << std::setfill('0') << i << ".png";
      const torch::Tensor img = vr::read_image(views[i].file).narrow(2, 0, 3);
      vr::write_png(llff / "images" / name.str(), img);
      const torch::Tensor half = torch::avg_pool2d(img.permute({2, 0, 1}).unsqueeze(0), 2).squeeze(0).permute({1, 2, 0});
      vr::write_png(llff / "images_2" / name.str(), half.contiguous());
      const auto row = llff_row(views[i].c2w, 16, 16, focal, 2.0 + 0.1 * double(i), 6.0);
      rows.insert(rows.end(), row.begin(), row.end());
    }
    write_file(llff / "poses_bounds.npy", npy_bytes(rows, std::int64_t(views.size()), 17));
  }
};

rn::CaptureOptions options(int size, rn::PoseNormalization mode = rn::PoseNormalization::none) {
  return vc3d::testing::capture_options(size, mode);
}

using vc3d::testing::check_input_error;

}  // namespace

BOOST_AUTO_TEST_SUITE(llff_capture)

BOOST_AUTO_TEST_CASE(an_llff_export_gives_the_blender_rays) {
  LlffBox box;
  BOOST_TEST(rn::to_string(rn::detect_capture_layout(box.llff)) == "llff");
  for (const int size : {16, 8}) {  // 8: read from images_2/, hwf scaled by 1/2
    // Every 8th image (image000, image008) is the test split, as in the NeRF paper.
    for (const std::string split : {"train", "test"}) {
      BOOST_TEST_CONTEXT(split << " at " << size) {
        const rn::CaptureSplit c = rn::load_capture_split(box.llff, split, options(size));
        BOOST_TEST(c.views.cameras.size() == (split == "test" ? 2u : 14u));
        BOOST_TEST(c.views.files.front().parent_path().filename().string() == (size == 16 ? "images" : "images_2"));
        for (std::size_t v = 0; v < c.views.cameras.size(); ++v) {
          const std::string name = c.views.files[v].filename().string();
          const std::size_t i = std::stoul(name.substr(5, 3));
          BOOST_TEST_CONTEXT(name) {
            const auto ref = vr::get_rays_for_image(
                vr::camera_from_blender(box.views[i].c2w.to(torch::kFloat), box.angle, vr::ImageSize{size, size}));
            const auto rays = vr::get_rays_for_image(c.views.cameras[v]);
            BOOST_TEST(all_close(rays.origins, ref.origins, kRayTol));
            BOOST_TEST(all_close(rays.directions, ref.directions, kRayTol));
          }
        }
        BOOST_TEST(std::abs(c.views.focal_px - box.focal * size / 16) < 1e-9);
        // Bounds in the field's frame (identity here): the nearest near, the farthest far.
        BOOST_TEST(c.near == (split == "test" ? 2.0 : 2.1), boost::test_tools::tolerance(1e-12));
        BOOST_TEST(c.far == 6.0, boost::test_tools::tolerance(1e-12));
        BOOST_TEST(!c.forward_facing);  // the box's cameras stand around it
      }
    }
  }
  // The bounds normalisation: centre the mean training camera centre, 0.75 x nearest near -> 1.
  const rn::SceneTransform t = rn::capture_scene_transform(box.llff, options(16, rn::PoseNormalization::automatic));
  BOOST_TEST(t.scale == 1.0 / (0.75 * 2.1), boost::test_tools::tolerance(1e-12));
  double mean_x = 0;
  int n = 0;
  for (std::size_t i = 0; i < box.views.size(); ++i)
    if (i % 8 != 0) {
      mean_x += box.views[i].c2w[0][3].item<double>();
      ++n;
    }
  BOOST_TEST(t.centre[0] == mean_x / n, boost::test_tools::tolerance(1e-9));
  // longest_side keeps the photographs' aspect ratio.
  rn::CaptureOptions longest = options(16);
  longest.longest_side = 8;
  BOOST_TEST(rn::load_capture_split(box.llff, "test", longest).views.width == 8);
}

BOOST_AUTO_TEST_CASE(bad_llff_files_are_refused_with_one_line) {
  LlffBox box;
  const fs::path npy = box.llff / "poses_bounds.npy";
  std::ifstream in(npy, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const auto load = [&] { rn::load_capture_split(box.llff, "train", options(16)); };
  // A row per image: 15 rows for 16 images.
  std::vector<double> rows(15 * 17, 1.0);
  write_file(npy, npy_bytes(rows, 15, 17));
  check_input_error(load, {"poses_bounds.npy", "15 poses for the 16 images"});
  write_file(npy, npy_bytes(std::vector<double>(16 * 16, 1.0), 16, 16));
  check_input_error(load, {"poses_bounds.npy", "shape (16, 16)", "expected (images, 17)"});
  write_file(npy, good.substr(0, good.size() - 9));
  check_input_error(load, {"poses_bounds.npy", "truncated"});
  write_file(npy, npy_bytes(std::vector<double>(16 * 17, 1.0), 16, 17, "<i8"));
  check_input_error(load, {"dtype '<i8'"});
  write_file(npy, npy_bytes(std::vector<double>(16 * 17, 1.0), 16, 17, "<f8", "True"));
  check_input_error(load, {"fortran_order True"});
  write_file(npy, "not numpy at all");
  check_input_error(load, {"not a .npy file"});
  write_file(npy, npy_bytes(std::vector<double>(17, 1.0), 1, 17, "<f8", "False", "(17,)"));
  check_input_error(load, {"shape (17,) has 1 dimensions", "expected a 2-D array"});
  // float32 files read too; a near bound beyond the far one is refused naming the row.
  std::vector<double> bad;
  for (std::size_t i = 0; i < box.views.size(); ++i) {
    const auto r = llff_row(box.views[i].c2w, 16, 16, box.focal, i == 3 ? 7.0 : 2.0, 6.0);
    bad.insert(bad.end(), r.begin(), r.end());
  }
  write_file(npy, npy_bytes(bad, 16, 17, "<f4"));
  check_input_error(load, {"row 3 (image003.png)", "0 < near < far"});
}

// NeRF's ndc_rays (run_nerf_helpers.py) written out for one ray, against the library.
BOOST_AUTO_TEST_CASE(ndc_rays_follow_nerfs_formula) {
  rn::NdcSpace ndc;
  ndc.enabled = true;
  ndc.focal_x = 2.0 * 400 / 504;
  ndc.focal_y = 2.0 * 400 / 378;
  ndc.near = 1.0;
  const double o[3] = {0.1, -0.2, 0.3}, d[3] = {0.2, 0.1, -1.0};
  const auto out = rn::ndc_rays(torch::tensor({o[0], o[1], o[2]}, torch::kDouble).view({1, 3}),
                                torch::tensor({d[0], d[1], d[2]}, torch::kDouble).view({1, 3}), ndc);
  const double W = 504, H = 378, focal = 400, near = 1.0;
  const double t = -(near + o[2]) / d[2];
  const double ox = o[0] + t * d[0], oy = o[1] + t * d[1], oz = o[2] + t * d[2];
  const double expect_o[3] = {-1. / (W / (2. * focal)) * ox / oz, -1. / (H / (2. * focal)) * oy / oz, 1. + 2. * near / oz};
  const double expect_d[3] = {-1. / (W / (2. * focal)) * (d[0] / d[2] - ox / oz),
                              -1. / (H / (2. * focal)) * (d[1] / d[2] - oy / oz), -2. * near / oz};
  for (int k = 0; k < 3; ++k) {
    BOOST_TEST(out[0][0][k].item<double>() == expect_o[k], boost::test_tools::tolerance(1e-12));
    BOOST_TEST(out[1][0][k].item<double>() == expect_d[k], boost::test_tools::tolerance(1e-12));
  }
  // With a rotated, shifted reference camera, every world point of a ray beyond the near plane
  // maps onto its NDC ray at t = 1 - z_near / z (in [0, 1)), and infinity to t = 1.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  torch::Tensor poses = torch::eye(4, torch::kDouble).repeat({3, 1, 1});
  for (int v = 0; v < 3; ++v) {
    const auto axis = torch::tensor({u(rng), 1.0, u(rng)}, torch::kDouble);
    const auto a = axis / axis.norm() * 0.4;  // a rotation of 0.4 rad about a near-y axis
    const auto K = torch::tensor({0.0, -a[2].item<double>(), a[1].item<double>(), a[2].item<double>(), 0.0,
                                  -a[0].item<double>(), -a[1].item<double>(), a[0].item<double>(), 0.0},
                                 torch::kDouble)
                       .view({3, 3});
    poses[v].narrow(0, 0, 3).narrow(1, 0, 3).copy_(torch::matrix_exp(K));
    poses[v][0][3] = 1.0 + u(rng);
    poses[v][1][3] = -2.0 + u(rng);
    poses[v][2][3] = 0.5 + u(rng);
  }
  const rn::NdcSpace fitted = rn::fit_ndc_space(poses, 1.6, 2.1, 0.7);
  BOOST_TEST(rn::is_forward_facing(poses));
  const auto R = torch::tensor(std::vector<double>(fitted.rotation.begin(), fitted.rotation.end()), torch::kDouble).view({3, 3});
  BOOST_TEST(all_close(R.t().matmul(R), torch::eye(3, torch::kDouble), 1e-12));
  // The origin is the mean camera centre.
  BOOST_TEST(fitted.origin[0] == poses.select(2, 3).select(1, 0).mean().item<double>(), boost::test_tools::tolerance(1e-12));
  const auto c = torch::tensor(std::vector<double>(fitted.origin.begin(), fitted.origin.end()), torch::kDouble);
  const auto origin = (c + torch::tensor({0.05, 0.02, 0.0}, torch::kDouble)).view({1, 3});
  const auto dir = R.matmul(torch::tensor({0.1, -0.05, -1.0}, torch::kDouble));
  const auto direction = (dir / dir.norm()).view({1, 3});
  const auto nd = rn::ndc_rays(origin, direction, fitted);
  for (double s : {2.0, 5.0, 40.0, 1e4}) {
    const auto p = origin + s * direction;                     // world
    const auto q = (p - c).matmul(R);                          // reference frame
    const double z = q[0][2].item<double>();
    const auto p_ndc = torch::tensor({-fitted.focal_x * q[0][0].item<double>() / z, -fitted.focal_y * q[0][1].item<double>() / z,
                                      1 + 2 * fitted.near / z}, torch::kDouble);
    const double t_ndc = 1 - (-fitted.near) / z;  // the near plane is at z = -near
    BOOST_TEST_CONTEXT("s = " << s) {
      BOOST_TEST(all_close((nd[0][0] + t_ndc * nd[1][0]).unsqueeze(0), p_ndc.unsqueeze(0), 1e-9));
      BOOST_TEST((t_ndc >= 0 && t_ndc < 1));
      // ndc_to_world inverts the point map (export-mesh's way back to the world).
      if (s < 1e3) BOOST_TEST(all_close(rn::ndc_to_world(p_ndc.unsqueeze(0), fitted), p, 1e-9));
    }
  }
  BOOST_CHECK_THROW(rn::ndc_to_world(torch::tensor({0.0, 0.0, 1.0}, torch::kDouble).view({1, 3}), fitted), c10::Error);
  BOOST_CHECK_THROW(rn::ndc_to_world(torch::zeros({1, 3}, torch::kDouble), rn::NdcSpace{}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(the_scene_model_is_chosen_from_the_cameras) {
  LlffBox box;
  // Cameras around the scene in a real capture's layout: unbounded (contracted) space; the same
  // cameras as Blender renders: the box.
  const rn::CaptureSplit orbit = rn::load_capture_split(box.llff, "train", options(16));
  BOOST_TEST(rn::to_string(rn::choose_scene_model(rn::SceneModel::automatic, orbit)) == "unbounded");
  const rn::CaptureSplit blender = rn::load_capture_split(box.blender, "train", options(16));
  BOOST_TEST(rn::to_string(rn::choose_scene_model(rn::SceneModel::automatic, blender)) == "box");
  {
    rn::NerfSamplerOptions sampler;
    sampler.type = rn::SamplerType::occupancy;
    rn::FieldOptions field;
    rn::OccupancyGridOptions grid;
    rn::apply_scene_model(rn::SceneModel::unbounded, orbit, sampler, field, &grid);
    BOOST_TEST(sampler.contract);
    BOOST_TEST(sampler.max_depth >= 1000.0);
    BOOST_TEST(sampler.cone_angle > 0.0);
    BOOST_TEST((grid.aabb == std::array<double, 6>{-2, -2, -2, 2, 2, 2}));
    BOOST_TEST((field.grid.aabb == grid.aabb));
    rn::validate(sampler);
    BOOST_CHECK_THROW(rn::apply_scene_model(rn::SceneModel::ndc, blender, sampler, field, &grid), std::invalid_argument);
  }
  BOOST_TEST(rn::to_string(rn::parse_scene_model("ndc")) == "ndc");
  BOOST_CHECK_THROW(rn::parse_scene_model("sphere"), std::invalid_argument);
  // The shared fern (forward-facing, LLFF) when present: NDC, at the photographs' aspect ratio.
  const fs::path fern = fs::path(VC3D_SHARED_DATA_DIR) / "llff_fern";
  if (!fs::exists(fern / "poses_bounds.npy")) {
    BOOST_TEST_MESSAGE("llff_fern not found under " << fern << "; skipped");
    return;
  }
  rn::CaptureOptions o = options(0, rn::PoseNormalization::automatic);
  o.image.width = o.image.height = 8;
  o.longest_side = 252;
  const rn::CaptureSplit train = rn::load_capture_split(fern, "train", o);
  BOOST_TEST(train.views.cameras.size() == 17u);
  BOOST_TEST(train.views.width == 252);
  BOOST_TEST(train.views.height == 189);
  BOOST_TEST(train.forward_facing);
  BOOST_TEST(train.near == 1.0 / 0.75, boost::test_tools::tolerance(1e-9));  // the bounds normalisation
  BOOST_TEST(rn::to_string(rn::choose_scene_model(rn::SceneModel::automatic, train)) == "ndc");
  rn::NerfSamplerOptions sampler;
  rn::FieldOptions field;
  rn::OccupancyGridOptions grid;
  rn::apply_scene_model(rn::SceneModel::ndc, train, sampler, field, &grid);
  BOOST_TEST(sampler.ndc.enabled);
  BOOST_TEST(sampler.ndc.near == 1.0, boost::test_tools::tolerance(1e-9));
  BOOST_TEST(sampler.max_depth == 1.0);
  // Every training pixel's ray enters the NDC cube at the near plane inside the widened box.
  const auto rays = vr::get_rays_for_image(train.views.cameras[3]);
  const auto nd = rn::ndc_rays(rays.origins.view({-1, 3}).to(torch::kDouble), rays.directions.view({-1, 3}).to(torch::kDouble),
                               sampler.ndc);
  BOOST_TEST(nd[0].select(1, 0).abs().max().item<double>() < 1.25);
  BOOST_TEST(nd[0].select(1, 1).abs().max().item<double>() < 1.25);
  BOOST_TEST(all_close(nd[0].select(1, 2), torch::full({nd[0].size(0)}, -1.0, torch::kDouble), 1e-9));
}

BOOST_AUTO_TEST_SUITE_END()
