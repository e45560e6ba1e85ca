// Captures in the nerfstudio and COLMAP layouts, exported here from Blender-format data (the box
// fixture and, when present, the real lego), load to the Blender loader's rays; every camera
// model, undistortion against hand-computed distorted points, normalisation, and the errors.
#include <cstdio>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <random>

#include <boost/test/unit_test.hpp>
#include <nlohmann/json.hpp>

#include "capture_checks.h"
#include "compare_tensor.h"
#include "fixture.h"
#include "vc3d/common/input_error.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/nerf/capture_dataset.h"
#include "vc3d/rendering/nerf/scene_model.h"
#include "vc3d/rendering/rays.h"

namespace rn = vc3d::rendering::nerf;
namespace vr = vc3d::rendering;
namespace fs = std::filesystem;
using torch::indexing::Slice;
using vc3d::testing::all_close;
using vc3d::testing::TempDir;

namespace {

// Rays of the loaded views agree with the Blender loader's to this (float32 poses and focal
// lengths computed along two routes).
constexpr double kRayTol = 1e-5;

// ---- exporters (the "slow, obvious" side: written out by hand from the Blender poses) -------

// One Blender view: its image file relative to the dataset, and its pose.
struct View {
  std::string split;    // "train" or "test"
  fs::path file;        // absolute image path
  std::string rel;      // path relative to the Blender root ("train/r_0.png")
  torch::Tensor c2w;    // (4, 4) float64, OpenGL axes
};

std::vector<View> blender_views(const fs::path& root, const std::vector<std::string>& splits,
                                int max_views) {
  std::vector<View> out;
  for (const auto& split : splits) {
    std::ifstream in(root / ("transforms_" + split + ".json"));
    const auto doc = nlohmann::json::parse(in);
    int n = 0;
    for (const auto& f : doc["frames"]) {
      if (max_views > 0 && n++ >= max_views) break;
      View v;
      v.split = split;
      std::string p = f["file_path"].get<std::string>();
      if (p.rfind("./", 0) == 0) p = p.substr(2);
      if (fs::path(p).extension().empty()) p += ".png";
      v.rel = p;
      v.file = root / p;
      v.c2w = torch::empty({4, 4}, torch::kDouble);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) v.c2w[r][c] = f["transform_matrix"][r][c].get<double>();
      out.push_back(v);
    }
  }
  return out;
}

double blender_angle(const fs::path& root) {
  std::ifstream in(root / "transforms_train.json");
  return nlohmann::json::parse(in)["camera_angle_x"].get<double>();
}

// Image size of a PNG read by the project's own reader is not needed: the exporters take it.
// A similarity x_capture = s * x_blender + shift applied to the exported poses and points.
struct Similarity {
  double s = 1.0;
  std::array<double, 3> shift{0, 0, 0};
  torch::Tensor pose(const torch::Tensor& c2w) const {
    auto m = c2w.clone();
    for (int k = 0; k < 3; ++k) m[k][3] = s * c2w[k][3].item<double>() + shift[k];
    return m;
  }
};

// How an export states the intrinsics: shared at the top level, repeated in every frame, or as
// instant-ngp's camera_angle_x alone (w, h from the images, principal point at the centre).
enum class Intrinsics { shared, per_frame, angle };

// nerfstudio transforms.json beside links to the Blender images, with explicit split lists.
void export_nerfstudio(const fs::path& out, const std::vector<View>& views, double angle_x, int w,
                       int h, const Similarity& sim = {}, Intrinsics how = Intrinsics::shared) {
  fs::create_directories(out);
  const double f = 0.5 * w / std::tan(0.5 * angle_x);
  const nlohmann::json intrinsics = {{"fl_x", f}, {"fl_y", f}, {"cx", 0.5 * w}, {"cy", 0.5 * h},
                                     {"w", w},    {"h", h},    {"k1", 0.0}};
  nlohmann::json doc = {{"camera_model", "OPENCV"}};
  if (how == Intrinsics::shared) doc.update(intrinsics);
  if (how == Intrinsics::angle) doc["camera_angle_x"] = angle_x;
  doc["frames"] = nlohmann::json::array();
  for (const char* s : {"train_filenames", "test_filenames"}) doc[s] = nlohmann::json::array();
  for (const auto& v : views) {
    fs::create_directories((out / v.rel).parent_path());
    if (!fs::exists(out / v.rel)) fs::create_symlink(v.file, out / v.rel);
    std::vector<std::vector<double>> m(4, std::vector<double>(4));
    const auto p = sim.pose(v.c2w);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[r][c] = p[r][c].item<double>();
    nlohmann::json frame = {{"file_path", v.rel}, {"transform_matrix", m}};
    if (how == Intrinsics::per_frame) frame.update(intrinsics);
    doc["frames"].push_back(frame);
    doc[v.split + "_filenames"].push_back(v.rel);
  }
  std::ofstream(out / "transforms.json") << std::setprecision(17) << doc.dump(1);
}

// Unit quaternion (qw, qx, qy, qz), qw >= 0, of a rotation matrix (Shepperd's method).
std::array<double, 4> rotation_to_quaternion(const torch::Tensor& R) {
  auto r = [&](int i, int j) { return R[i][j].item<double>(); };
  const double tr = r(0, 0) + r(1, 1) + r(2, 2);
  std::array<double, 4> q;
  if (tr > 0) {
    const double s = 2 * std::sqrt(tr + 1);
    q = {0.25 * s, (r(2, 1) - r(1, 2)) / s, (r(0, 2) - r(2, 0)) / s, (r(1, 0) - r(0, 1)) / s};
  } else if (r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(0, 0) - r(1, 1) - r(2, 2));
    q = {(r(2, 1) - r(1, 2)) / s, 0.25 * s, (r(0, 1) + r(1, 0)) / s, (r(0, 2) + r(2, 0)) / s};
  } else if (r(1, 1) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(1, 1) - r(0, 0) - r(2, 2));
    q = {(r(0, 2) - r(2, 0)) / s, (r(0, 1) + r(1, 0)) / s, 0.25 * s, (r(1, 2) + r(2, 1)) / s};
  } else {
    const double s = 2 * std::sqrt(1 + r(2, 2) - r(0, 0) - r(1, 1));
    q = {(r(1, 0) - r(0, 1)) / s, (r(0, 2) + r(2, 0)) / s, (r(1, 2) + r(2, 1)) / s, 0.25 * s};
  }
  if (q[0] < 0)
    for (auto& v : q) v = -v;
  return q;
}

// A COLMAP image record from a Blender pose: OpenGL -> OpenCV axes (flip Y and Z of the camera),
// then world-to-camera: R_w2c = R_c2w_cv^T, t = -R_w2c centre.
struct ColmapPose {
  std::array<double, 4> q;
  std::array<double, 3> t;
};
ColmapPose colmap_pose(const torch::Tensor& c2w_gl) {
  const auto R_cv = c2w_gl.index({Slice(0, 3), Slice(0, 3)}) *
                    torch::tensor({1.0, -1.0, -1.0}, torch::kDouble).view({1, 3});
  const auto R_w2c = R_cv.transpose(0, 1).contiguous();
  const auto t = -torch::matmul(R_w2c, c2w_gl.index({Slice(0, 3), 3}));
  return {rotation_to_quaternion(R_w2c), {t[0].item<double>(), t[1].item<double>(), t[2].item<double>()}};
}

struct ColmapCam {
  std::string model;  // COLMAP name
  int id;             // COLMAP model id
  int w, h;
  std::vector<double> params;
};

// A COLMAP model under <out>/sparse/0 (text and/or binary), images linked under <out>/images
// as "<split>_<name>", and test_images.txt naming the test views.
void export_colmap(const fs::path& out, const std::vector<View>& views, const ColmapCam& cam,
                   bool text, bool binary, const torch::Tensor& points = torch::zeros({0, 3}, torch::kDouble),
                   const Similarity& sim = {}, bool test_list = true) {
  const fs::path sparse = out / "sparse" / "0";
  fs::create_directories(sparse);
  fs::create_directories(out / "images");
  std::vector<std::string> names;
  for (const auto& v : views) {
    const std::string name = v.split + "_" + v.file.filename().string();
    names.push_back(name);
    if (!fs::exists(out / "images" / name)) fs::create_symlink(v.file, out / "images" / name);
  }
  if (test_list) {
    std::ofstream t(out / "test_images.txt");
    for (std::size_t i = 0; i < views.size(); ++i)
      if (views[i].split == "test") t << names[i] << "\n";
  }
  if (text) {
    std::ofstream c(sparse / "cameras.txt");
    c << std::setprecision(17) << "# Camera list with one line of data per camera:\n1 " << cam.model
      << " " << cam.w << " " << cam.h;
    for (double p : cam.params) c << " " << p;
    c << "\n";
    std::ofstream im(sparse / "images.txt");
    im << std::setprecision(17) << "# Image list with two lines of data per image:\n";
    for (std::size_t i = 0; i < views.size(); ++i) {
      const auto p = colmap_pose(sim.pose(views[i].c2w));
      im << i + 1 << " " << p.q[0] << " " << p.q[1] << " " << p.q[2] << " " << p.q[3] << " " << p.t[0]
         << " " << p.t[1] << " " << p.t[2] << " 1 " << names[i] << "\n";
      im << (i % 2 ? "10.5 20.5 -1\n" : "\n");  // a 2D point line, or an empty one
    }
    std::ofstream pt(sparse / "points3D.txt");
    pt << std::setprecision(17) << "# 3D point list\n";
    for (std::int64_t k = 0; k < points.size(0); ++k) {
      pt << k + 1;
      for (int d = 0; d < 3; ++d) pt << " " << sim.s * points[k][d].item<double>() + sim.shift[d];
      pt << " 128 128 128 0.5 1 0\n";
    }
  }
  if (binary) {
    auto put = [](std::ofstream& f, auto v) { f.write(reinterpret_cast<const char*>(&v), sizeof(v)); };
    std::ofstream c(sparse / "cameras.bin", std::ios::binary);
    put(c, std::uint64_t(1));
    put(c, std::uint32_t(1));
    put(c, std::int32_t(cam.id));
    put(c, std::uint64_t(cam.w));
    put(c, std::uint64_t(cam.h));
    for (double p : cam.params) put(c, p);
    std::ofstream im(sparse / "images.bin", std::ios::binary);
    put(im, std::uint64_t(views.size()));
    for (std::size_t i = 0; i < views.size(); ++i) {
      const auto p = colmap_pose(sim.pose(views[i].c2w));
      put(im, std::uint32_t(i + 1));
      for (double v : p.q) put(im, v);
      for (double v : p.t) put(im, v);
      put(im, std::uint32_t(1));
      im.write(names[i].c_str(), static_cast<std::streamsize>(names[i].size() + 1));
      put(im, std::uint64_t(1));  // one 2D point: x, y, point3D_id
      put(im, 10.5);
      put(im, 20.5);
      put(im, std::int64_t(-1));
    }
    std::ofstream pt(sparse / "points3D.bin", std::ios::binary);
    put(pt, std::uint64_t(points.size(0)));
    for (std::int64_t k = 0; k < points.size(0); ++k) {
      put(pt, std::uint64_t(k + 1));
      for (int d = 0; d < 3; ++d) put(pt, sim.s * points[k][d].item<double>() + sim.shift[d]);
      for (int d = 0; d < 3; ++d) put(pt, std::uint8_t(128));
      put(pt, 0.5);
      put(pt, std::uint64_t(1));
      put(pt, std::int32_t(1));
      put(pt, std::int32_t(0));
    }
  }
}

// The Blender loader's rays of `root`'s split, keyed by the image's path relative to root.
std::map<std::string, std::pair<torch::Tensor, torch::Tensor>> blender_rays(
    const fs::path& root, const std::string& split, const rn::BlenderOptions& o) {
  const auto s = rn::load_blender_split(root, split, o);
  std::map<std::string, std::pair<torch::Tensor, torch::Tensor>> out;
  for (std::size_t v = 0; v < s.cameras.size(); ++v) {
    const auto rays = vr::get_rays_for_image(s.cameras[v]);
    out[fs::relative(s.files[v], root).generic_string()] = {rays.origins, rays.directions};
  }
  return out;
}

// The Blender key ("train/r_3.png") of a capture's image: nerfstudio keeps the relative path,
// the COLMAP export names it "<split>_<file>" (resolved through its link).
std::string blender_key(const fs::path& file, const fs::path& blender_root) {
  return fs::relative(fs::canonical(file), fs::canonical(blender_root)).generic_string();
}

// Checks every view of `capture` against the Blender rays, mapped by `t` into the field's frame.
void check_same_rays(const rn::CaptureSplit& capture, const fs::path& blender_root,
                     const std::map<std::string, std::pair<torch::Tensor, torch::Tensor>>& ref,
                     const rn::SceneTransform& t = {}) {
  BOOST_TEST(capture.views.cameras.size() == ref.size());
  for (std::size_t v = 0; v < capture.views.cameras.size(); ++v) {
    const std::string key = blender_key(capture.views.files[v], blender_root);
    BOOST_TEST_CONTEXT("view " << key) {
      BOOST_REQUIRE(ref.count(key) == 1);
      const auto rays = vr::get_rays_for_image(capture.views.cameras[v]);
      const auto& [o, d] = ref.at(key);
      BOOST_TEST(all_close(rays.origins, rn::to_field_frame(o.to(torch::kDouble), t), kRayTol));
      BOOST_TEST(all_close(rays.directions, d, kRayTol));
    }
  }
}

// The box fixture: 12 train and 4 test views of 16 x 16.
struct BoxCapture {
  TempDir dir{"vc3d_capture"};
  fs::path blender = dir.path / "blender";
  BoxCapture() {
    vc3d::testing::write_box_fixture(blender, "train", 12, 16);
    vc3d::testing::write_box_fixture(blender, "test", 4, 16, 0.3);
  }
  std::vector<View> views() const { return blender_views(blender, {"train", "test"}, 0); }
  double angle() const { return blender_angle(blender); }
};

rn::CaptureOptions options(int size, rn::PoseNormalization mode = rn::PoseNormalization::none) {
  return vc3d::testing::capture_options(size, mode);
}

using vc3d::testing::check_input_error;

}  // namespace

BOOST_AUTO_TEST_SUITE(capture_dataset)

BOOST_AUTO_TEST_CASE(nerfstudio_and_colmap_exports_give_the_blender_rays) {
  BoxCapture box;
  const auto views = box.views();
  const double f = 0.5 * 16 / std::tan(0.5 * box.angle());
  export_nerfstudio(box.dir.path / "ns", views, box.angle(), 16, 16);
  export_nerfstudio(box.dir.path / "ns_frames", views, box.angle(), 16, 16, {}, Intrinsics::per_frame);
  export_nerfstudio(box.dir.path / "ns_angle", views, box.angle(), 16, 16, {}, Intrinsics::angle);
  const ColmapCam pinhole{"PINHOLE", 1, 16, 16, {f, f, 8.0, 8.0}};
  export_colmap(box.dir.path / "colmap_txt", views, pinhole, true, false);
  export_colmap(box.dir.path / "colmap_bin", views, pinhole, false, true);
  BOOST_TEST(rn::to_string(rn::detect_capture_layout(box.blender)) == "blender");
  BOOST_TEST(rn::to_string(rn::detect_capture_layout(box.dir.path / "ns")) == "nerfstudio");
  BOOST_TEST(rn::to_string(rn::detect_capture_layout(box.dir.path / "colmap_bin")) == "colmap");
  for (const int size : {16, 8}) {  // 8: resized, intrinsics scaled
    rn::BlenderOptions bo;
    bo.width = bo.height = size;
    for (const std::string split : {"train", "test"}) {
      const auto ref = blender_rays(box.blender, split, bo);
      for (const char* layout : {"ns", "ns_frames", "ns_angle", "colmap_txt", "colmap_bin"}) {
        BOOST_TEST_CONTEXT(layout << " " << split << " at " << size) {
          const auto c = rn::load_capture_split(box.dir.path / layout, split, options(size));
          check_same_rays(c, box.blender, ref);
          BOOST_TEST(c.views.images.sizes() == torch::IntArrayRef({std::int64_t(ref.size()), size, size, 3}));
          BOOST_TEST(std::abs(c.views.focal_px - f * size / 16) < 1e-9);
        }
      }
    }
  }
  // Through load_capture_split, the Blender layout is load_blender_split unchanged.
  rn::BlenderOptions bo;
  bo.width = bo.height = 16;
  const auto direct = rn::load_blender_split(box.blender, "train", bo);
  const auto via = rn::load_capture_split(box.blender, "train", options(16, rn::PoseNormalization::automatic));
  BOOST_TEST(torch::equal(direct.images, via.views.images));
  BOOST_TEST(torch::equal(direct.camera_to_world, via.views.camera_to_world));
  BOOST_TEST(via.transform.scale == 1.0);
  // The same images come back, whatever the layout.
  const auto ns = rn::load_capture_split(box.dir.path / "ns", "train", options(16));
  for (std::size_t v = 0; v < ns.views.files.size(); ++v) {
    const auto key = blender_key(ns.views.files[v], box.blender);
    std::size_t k = 0;
    while (fs::relative(direct.files[k], box.blender).generic_string() != key) ++k;
    BOOST_TEST(torch::equal(ns.views.images[v], direct.images[k]));
  }
}

BOOST_AUTO_TEST_CASE(normalisation_recovers_the_frame_and_maps_back) {
  // The capture is the Blender scene scaled by 2.5 and moved by (1, -2, 3). Normalising from the
  // cameras (all aimed at the box centre, at radius 4 in the Blender frame) or from points whose
  // quantile box is the box itself must recover the Blender frame: centre (1, -2, 3), scale 0.4.
  BoxCapture box;
  const auto views = box.views();
  const double f = 0.5 * 16 / std::tan(0.5 * box.angle());
  const Similarity sim{2.5, {1.0, -2.0, 3.0}};
  // Points: the 8 corners of [-1, 1] x [-0.8, 0.8] x [-0.6, 0.6] and seeded points inside it.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto points = torch::empty({200, 3}, torch::kDouble);
  for (int k = 0; k < 200; ++k) {
    const double x = k < 8 ? ((k & 1) ? 1 : -1) : u(rng), y = k < 8 ? ((k & 2) ? 1 : -1) : u(rng),
                 z = k < 8 ? ((k & 4) ? 1 : -1) : u(rng);
    points[k][0] = x;
    points[k][1] = 0.8 * y;
    points[k][2] = 0.6 * z;
  }
  export_colmap(box.dir.path / "colmap", views, {"SIMPLE_PINHOLE", 0, 16, 16, {f, 8.0, 8.0}}, true,
                false, points, sim);
  export_nerfstudio(box.dir.path / "ns", views, box.angle(), 16, 16, sim);
  rn::BlenderOptions bo;
  bo.width = bo.height = 16;
  const auto ref = blender_rays(box.blender, "test", bo);
  struct Case {
    const char* layout;
    rn::PoseNormalization mode;
  } cases[] = {{"colmap", rn::PoseNormalization::cameras},
               {"ns", rn::PoseNormalization::cameras},
               {"ns", rn::PoseNormalization::automatic}};  // no points: cameras
  for (const auto& c : cases) {
    BOOST_TEST_CONTEXT(c.layout << " " << rn::to_string(c.mode)) {
      const auto o = options(16, c.mode);
      const auto t = rn::capture_scene_transform(box.dir.path / c.layout, o);
      BOOST_TEST(std::abs(t.scale - 0.4) < 1e-9);
      for (int k = 0; k < 3; ++k) BOOST_TEST(std::abs(t.centre[k] - sim.shift[k]) < 1e-9);
      const auto s = rn::load_capture_split(box.dir.path / c.layout, "test", o);
      check_same_rays(s, box.blender, ref);
      // And back: the field-frame camera centres map to the capture's.
      const auto centres = s.views.camera_to_world.index({Slice(), Slice(0, 3), 3}).to(torch::kDouble);
      const auto back = rn::to_capture_frame(centres, s.transform);
      BOOST_TEST(all_close(back, centres / 0.4 + torch::tensor({1.0, -2.0, 3.0}, torch::kDouble), 1e-5));
    }
  }
  // Points (automatic picks them when the model has some): quantile 0 gives the box exactly, whose
  // largest half side (1 in the Blender frame, 2.5 in the capture) becomes 1.
  for (const auto mode : {rn::PoseNormalization::points, rn::PoseNormalization::automatic}) {
    auto o = options(16, mode);
    o.normalization.points_quantile = 0.0;
    const auto s = rn::load_capture_split(box.dir.path / "colmap", "test", o);
    BOOST_TEST(std::abs(s.transform.scale - 0.4) < 1e-9);
    check_same_rays(s, box.blender, ref);
  }
  // With q = 0.1 the centre and half side are those of torch::quantile (numpy's linear rule).
  auto o = options(16, rn::PoseNormalization::points);
  o.normalization.points_quantile = 0.1;
  o.normalization.points_half_extent = 1.5;
  const auto t = rn::capture_scene_transform(box.dir.path / "colmap", o);
  const auto cap = points * 2.5 + torch::tensor({1.0, -2.0, 3.0}, torch::kDouble);
  const auto lo = torch::quantile(cap, 0.1, 0), hi = torch::quantile(cap, 0.9, 0);
  for (int k = 0; k < 3; ++k) BOOST_TEST(std::abs(t.centre[k] - 0.5 * (lo[k] + hi[k]).item<double>()) < 1e-9);
  BOOST_TEST(std::abs(t.scale - 1.5 / (0.5 * (hi - lo)).max().item<double>()) < 1e-9);
  // A transform given in the options (from a checkpoint) is used as it is.
  o.transform = rn::SceneTransform{{1.0, -2.0, 3.0}, 0.4};
  check_same_rays(rn::load_capture_split(box.dir.path / "colmap", "test", o), box.blender, ref);
  // The Blender layout normalises only when asked.
  const auto bt = rn::capture_scene_transform(box.blender, options(16, rn::PoseNormalization::cameras));
  BOOST_TEST(std::abs(bt.scale - 1.0) < 1e-9);  // cameras at radius 4 aimed at the origin
  BOOST_CHECK_THROW(rn::capture_scene_transform(box.blender, options(16, rn::PoseNormalization::points)),
                    std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(scene_transform_fits_against_references) {
  // Forward-facing cameras (all looking down -Z, centres on a 3 x 3 grid at z = 2 + 0.1 k): the
  // axes are parallel, so the centre is the mean camera centre; the scale puts the median camera
  // at camera_radius.
  std::vector<torch::Tensor> poses;
  for (int i = 0; i < 9; ++i) {
    auto m = torch::eye(4, torch::kDouble);
    m[0][3] = (i % 3) - 1.0;
    m[1][3] = (i / 3) - 1.0;
    m[2][3] = 2 + 0.1 * i;
    poses.push_back(m);
  }
  const auto c2w = torch::stack(poses);
  rn::NormalizationOptions o;
  o.mode = rn::PoseNormalization::cameras;
  const auto t = rn::fit_scene_transform(c2w, torch::Tensor(), o);
  const auto centres = c2w.index({Slice(), Slice(0, 3), 3});
  const auto mean = centres.mean(0);
  for (int k = 0; k < 3; ++k) BOOST_TEST(std::abs(t.centre[k] - mean[k].item<double>()) < 1e-12);
  const double med = (centres - mean).norm(2, -1).median().item<double>();  // 9 values: the middle one
  BOOST_TEST(std::abs(t.scale - 4.0 / med) < 1e-12);
  // Cameras on a circle of radius 3 around (5, 0, 1), aimed at it: the nearest point to the axes.
  poses.clear();
  for (int i = 0; i < 6; ++i) {
    const double a = 2 * M_PI * i / 6;
    auto m = vc3d::testing::blender_look_at({3 * std::cos(a), 3 * std::sin(a), 0.5 * (i % 2)});
    for (int k = 0; k < 3; ++k) m[k][3] = m[k][3].item<double>() + std::array<double, 3>{5, 0, 1}[k];
    poses.push_back(m);
  }
  const auto ring = rn::fit_scene_transform(torch::stack(poses), torch::Tensor(), o);
  for (int k = 0; k < 3; ++k) BOOST_TEST(std::abs(ring.centre[k] - std::array<double, 3>{5, 0, 1}[k]) < 1e-9);
  // Identity, round trips, and the refusals.
  o.mode = rn::PoseNormalization::none;
  BOOST_TEST(rn::fit_scene_transform(c2w, torch::Tensor(), o).scale == 1.0);
  const rn::SceneTransform s{{1, 2, 3}, 0.25};
  const auto p = torch::randn({5, 3}, torch::kDouble);
  BOOST_TEST(all_close(rn::to_capture_frame(rn::to_field_frame(p, s), s), p, 1e-12));
  BOOST_TEST(all_close(rn::poses_to_field_frame(c2w, s).index({Slice(), Slice(0, 3), 3}),
                       rn::to_field_frame(centres, s), 1e-12));
  o.mode = rn::PoseNormalization::points;
  BOOST_CHECK_THROW(rn::fit_scene_transform(c2w, torch::Tensor(), o), std::invalid_argument);
  BOOST_CHECK_THROW(rn::fit_scene_transform(c2w, torch::zeros({4, 3}, torch::kDouble), o),
                    std::invalid_argument);  // coincident points
  o.mode = rn::PoseNormalization::cameras;
  BOOST_CHECK_THROW(rn::fit_scene_transform(torch::stack({torch::eye(4), torch::eye(4)}), torch::Tensor(), o),
                    std::invalid_argument);  // coincident cameras
  BOOST_TEST(rn::to_string(rn::parse_pose_normalization("auto")) == "auto");
  BOOST_CHECK_EXCEPTION(rn::parse_pose_normalization("sphere"), std::invalid_argument,
                        [](const std::invalid_argument& e) {
                          return std::string(e.what()).find("none, cameras, points, bounds, auto") != std::string::npos;
                        });
}

BOOST_AUTO_TEST_CASE(every_camera_model_reads_and_projects_where_colmap_says) {
  // One view of 16 x 12 with its principal point off centre. For each model, a world point at
  // pixel (u, v) by COLMAP's pinhole formula (u = fx X / Z + cx, OpenCV axes) must land at NDC
  // (1 - 2 u / W, 1 - 2 v / H) under the loaded camera.
  TempDir dir("vc3d_capture_models");
  vr::write_png(dir.path / "view.png", torch::rand({12, 16, 3}));
  View view{"train", dir.path / "view.png", "view.png",
            vc3d::testing::blender_look_at({1.0, -3.0, 2.0})};
  struct Model {
    const char* name;
    int id;
    std::vector<double> params;
    rn::PixelCamera expect;  // fx fy cx cy k1 k2 k3 p1 p2
  };
  const Model models[] = {
      {"SIMPLE_PINHOLE", 0, {14, 7.5, 5.0}, {16, 12, 14, 14, 7.5, 5.0}},
      {"PINHOLE", 1, {14, 13, 7.5, 5.0}, {16, 12, 14, 13, 7.5, 5.0}},
      {"SIMPLE_RADIAL", 2, {14, 7.5, 5.0, 0.0}, {16, 12, 14, 14, 7.5, 5.0}},
      {"RADIAL", 3, {14, 7.5, 5.0, 0.0, 0.0}, {16, 12, 14, 14, 7.5, 5.0}},
      {"OPENCV", 4, {14, 13, 7.5, 5.0, 0.0, 0.0, 0.0, 0.0}, {16, 12, 14, 13, 7.5, 5.0}},
  };
  for (const auto& m : models) {
    for (const bool binary : {false, true}) {
      BOOST_TEST_CONTEXT(m.name << (binary ? " bin" : " txt")) {
        const fs::path root = dir.path / (std::string(m.name) + (binary ? "_bin" : "_txt"));
        export_colmap(root, {view}, {m.name, m.id, 16, 12, m.params}, !binary, binary,
                      torch::zeros({0, 3}, torch::kDouble), {}, false);
        const auto model = rn::read_colmap_model(root / "sparse" / "0");
        BOOST_REQUIRE(model.cameras.size() == 1);
        BOOST_TEST(rn::to_string(model.cameras.at(1).model) == m.name);
        const auto& c = model.cameras.at(1).intrinsics;
        BOOST_TEST(c.width == 16);
        BOOST_TEST(c.height == 12);
        BOOST_TEST(c.fx == m.expect.fx);
        BOOST_TEST(c.fy == m.expect.fy);
        BOOST_TEST(c.cx == m.expect.cx);
        BOOST_TEST(c.cy == m.expect.cy);
        // One view, held out as the test split by the every-8th rule (index 0).
        auto o = options(16);
        o.image.height = 12;
        const auto s = rn::load_capture_split(root, "test", o);
        const auto cam = s.views.cameras[0];
        // A point in the OpenCV camera frame at depth 3, pixel (u, v) = (3.25, 9.5).
        const double u = 3.25, v = 9.5, Z = 3.0;
        const double X = (u - c.cx) / c.fx * Z, Y = (v - c.cy) / c.fy * Z;
        const auto c2w = view.c2w;  // OpenGL: camera Y up, Z back
        const auto pw = torch::matmul(c2w.index({Slice(0, 3), Slice(0, 3)}),
                                      torch::tensor({X, -Y, -Z}, torch::kDouble)) +
                        c2w.index({Slice(0, 3), 3});
        const auto ndc = vr::world_to_ndc(pw.to(torch::kFloat).view({1, 3}), cam);
        BOOST_TEST(all_close(ndc.index({0, Slice(0, 2)}),
                             torch::tensor({1 - 2 * u / 16, 1 - 2 * v / 12}, torch::kDouble), 1e-5));
      }
    }
  }
  // A Blender-equivalent camera gives camera_from_blender's exactly.
  const rn::PixelCamera eq{20, 10, 0.5 * 20 / std::tan(0.4), 0.5 * 20 / std::tan(0.4), 10, 5};
  const auto a = rn::camera_from_pixels(view.c2w, eq);
  const auto b = vr::camera_from_blender(view.c2w.to(torch::kFloat), 0.8, vr::ImageSize{20, 10});
  BOOST_TEST(torch::equal(a.R, b.R));
  BOOST_TEST(torch::equal(a.T, b.T));
  for (int k = 0; k < 2; ++k) {
    BOOST_TEST(std::abs(a.focal_length[k] - b.focal_length[k]) < 1e-12);
    BOOST_TEST(std::abs(a.principal_point[k] - b.principal_point[k]) < 1e-12);
  }
}

BOOST_AUTO_TEST_CASE(undistortion_moves_pixels_to_their_pinhole_place) {
  // A 256 x 256 photograph whose red channel is column / 255 and green row / 255 (exact in 8
  // bits): after undistortion, output pixel (i, j) holds the source position its ray came from,
  // which is computed here by hand from OpenCV's model in COLMAP's pixel frame:
  // x = (i + 0.5 - cx) / fx, ... distorted (x_d, y_d), u_d = fx x_d + cx; source index u_d - 0.5.
  TempDir dir("vc3d_capture_undistort");
  const int W = 256, H = 256;
  auto ramp = torch::empty({H, W, 3});
  ramp.select(2, 0).copy_(torch::arange(W, torch::kFloat).div(255).view({1, W}).expand({H, W}));
  ramp.select(2, 1).copy_(torch::arange(H, torch::kFloat).div(255).view({H, 1}).expand({H, W}));
  ramp.select(2, 2).zero_();
  vr::write_png(dir.path / "ramp.png", ramp);
  const double fx = 300, fy = 290, cx = 131.0, cy = 124.5;
  struct Dist {
    const char* layout;
    double k1, k2, k3, p1, p2;
  } cases[] = {{"OPENCV", -0.25, 0.08, 0.0, 0.002, -0.003},
               {"SIMPLE_RADIAL", 0.2, 0, 0, 0, 0},
               {"RADIAL", -0.2, 0.05, 0, 0, 0},
               {"nerfstudio", -0.2, 0.05, 0.01, 0.001, 0.002}};
  for (const auto& d : cases) {
    BOOST_TEST_CONTEXT(d.layout) {
      const fs::path root = dir.path / d.layout;
      const View view{"train", dir.path / "ramp.png", "ramp.png", torch::eye(4, torch::kDouble)};
      const std::string name = d.layout;
      if (name == "nerfstudio") {
        fs::create_directories(root);
        fs::create_symlink(view.file, root / "ramp.png");
        nlohmann::json doc = {{"fl_x", fx}, {"fl_y", fy}, {"cx", cx}, {"cy", cy}, {"w", W}, {"h", H},
                              {"k1", d.k1}, {"k2", d.k2}, {"k3", d.k3}, {"p1", d.p1}, {"p2", d.p2}};
        doc["frames"] = {{{"file_path", "ramp.png"},
                          {"transform_matrix", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}}}};
        std::ofstream(root / "transforms.json") << doc.dump();
      } else if (name == "OPENCV") {
        export_colmap(root, {view}, {"OPENCV", 4, W, H, {fx, fy, cx, cy, d.k1, d.k2, d.p1, d.p2}},
                      true, false, torch::zeros({0, 3}, torch::kDouble), {}, false);
      } else if (name == "SIMPLE_RADIAL") {
        export_colmap(root, {view}, {"SIMPLE_RADIAL", 2, W, H, {fx, cx, cy, d.k1}}, true, false,
                      torch::zeros({0, 3}, torch::kDouble), {}, false);
      } else {
        export_colmap(root, {view}, {"RADIAL", 3, W, H, {fx, cx, cy, d.k1, d.k2}}, false, true,
                      torch::zeros({0, 3}, torch::kDouble), {}, false);
      }
      const bool square = name == "OPENCV" || name == "nerfstudio";
      const double fyy = square ? fy : fx;
      const auto s = rn::load_capture_split(root, "test", options(W));
      BOOST_TEST(s.intrinsics[0].distorted() == false);
      BOOST_TEST(s.intrinsics[0].fy == fyy);
      const auto img = s.views.images[0];
      double worst = 0;
      for (int j = 20; j < H - 20; j += 23) {
        for (int i = 20; i < W - 20; i += 19) {
          const double x = (i + 0.5 - cx) / fx, y = (j + 0.5 - cy) / fyy;
          const double r2 = x * x + y * y;
          const double radial = 1 + d.k1 * r2 + d.k2 * r2 * r2 + d.k3 * r2 * r2 * r2;
          const double xd = x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x);
          const double yd = y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y;
          const double su = fx * xd + cx - 0.5, sv = fyy * yd + cy - 0.5;
          if (su < 0 || su > W - 1 || sv < 0 || sv > H - 1) continue;
          worst = std::max(worst, std::abs(img[j][i][0].item<double>() * 255 - su));
          worst = std::max(worst, std::abs(img[j][i][1].item<double>() * 255 - sv));
        }
      }
      // OpenCV's remap interpolates with 1/32-pixel weights: 1/64 pixel of rounding at most.
      BOOST_TEST(worst < 0.03, "worst source-position error " << worst << " px");
    }
  }
  // The distortion is large enough to matter: without undistortion a pixel near the corner would
  // be several pixels away from where its ray came from.
  const double x = (20.5 - cx) / fx, y = (20.5 - cy) / fy, r2 = x * x + y * y;
  BOOST_TEST(std::abs(fx * x * (-0.25 * r2) ) > 3.0);
}

BOOST_AUTO_TEST_CASE(splits_follow_the_lists_or_every_eighth_frame) {
  BoxCapture box;
  auto views = box.views();  // 12 train + 4 test
  const double f = 0.5 * 16 / std::tan(0.5 * box.angle());
  // No lists: 16 frames sorted by name, indices 0 and 8 held out.
  export_colmap(box.dir.path / "colmap", views, {"PINHOLE", 1, 16, 16, {f, f, 8, 8}}, false, true,
                torch::zeros({0, 3}, torch::kDouble), {}, false);
  std::vector<std::string> names;
  for (const auto& v : views) names.push_back(v.split + "_" + v.file.filename().string());
  std::sort(names.begin(), names.end());
  const auto test = rn::load_capture_split(box.dir.path / "colmap", "test", options(8));
  BOOST_REQUIRE(test.views.files.size() == 2);
  BOOST_TEST(test.views.files[0].filename().string() == names[0]);
  BOOST_TEST(test.views.files[1].filename().string() == names[8]);
  const auto val = rn::load_capture_split(box.dir.path / "colmap", "val", options(8));
  BOOST_TEST(val.views.files == test.views.files);
  const auto train = rn::load_capture_split(box.dir.path / "colmap", "train", options(8));
  BOOST_TEST(train.views.files.size() == 14);
  auto o = options(8);
  o.image.max_views = 3;
  BOOST_TEST(rn::load_capture_split(box.dir.path / "colmap", "train", o).views.files.size() == 3);
  o.holdout_every = 4;
  o.image.max_views = 0;
  BOOST_TEST(rn::load_capture_split(box.dir.path / "colmap", "test", o).views.files.size() == 4);
  // nerfstudio with a val list only: test = val, train = the rest.
  export_nerfstudio(box.dir.path / "ns", views, box.angle(), 16, 16);
  std::ifstream in(box.dir.path / "ns" / "transforms.json");
  auto doc = nlohmann::json::parse(in);
  in.close();
  doc.erase("train_filenames");
  doc.erase("test_filenames");
  doc["val_filenames"] = {"./test/r_1.png", "train/r_5.png"};
  std::ofstream(box.dir.path / "ns" / "transforms.json") << doc.dump();
  const auto nt = rn::load_capture_split(box.dir.path / "ns", "test", options(8));
  BOOST_REQUIRE(nt.views.files.size() == 2);
  BOOST_TEST(nt.views.files[0].generic_string() == (box.dir.path / "ns" / "test/r_1.png").generic_string());
  BOOST_TEST(rn::load_capture_split(box.dir.path / "ns", "train", options(8)).views.files.size() == 14);
  BOOST_CHECK_THROW(rn::load_capture_split(box.dir.path / "ns", "training", options(8)), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(corrupt_captures_fail_naming_the_file) {
  BoxCapture box;
  auto views = box.views();
  views.resize(3);
  const double f = 0.5 * 16 / std::tan(0.5 * box.angle());
  const ColmapCam cam{"PINHOLE", 1, 16, 16, {f, f, 8, 8}};
  const auto o = options(16);
  const auto load = [&](const fs::path& root) { return [&, root] { rn::load_capture_split(root, "train", o); }; };
  {  // nothing recognisable
    TempDir empty("vc3d_capture_empty");
    check_input_error(load(empty.path), {empty.path.string(), "transforms.json", "sparse/0/cameras"});
    check_input_error(load(empty.path / "absent"), {"absent", "not found"});
  }
  const auto fresh = [&](const std::string& name, bool text, bool binary) {
    const fs::path root = box.dir.path / name;
    export_colmap(root, views, cam, text, binary, torch::ones({2, 3}, torch::kDouble));
    return root;
  };
  {  // cameras.txt without images.txt
    const auto root = fresh("no_images", true, false);
    fs::remove(root / "sparse/0/images.txt");
    check_input_error(load(root), {"images.txt", "missing"});
  }
  {  // an unknown and an unsupported model
    const auto root = fresh("bad_model", true, false);
    std::ofstream(root / "sparse/0/cameras.txt") << "1 PINHOLY 16 16 1 1 8 8\n";
    check_input_error(load(root), {"cameras.txt", "PINHOLY", "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL"});
    std::ofstream(root / "sparse/0/cameras.txt") << "1 OPENCV_FISHEYE 16 16 1 1 8 8 0 0 0 0\n";
    check_input_error(load(root), {"cameras.txt", "OPENCV_FISHEYE"});
    std::ofstream(root / "sparse/0/cameras.txt") << "1 PINHOLE 16 16 1 1 8\n";
    check_input_error(load(root), {"cameras.txt", "line 1", "missing PARAMS"});
    std::ofstream(root / "sparse/0/cameras.txt") << "1 PINHOLE 16 16 0 1 8 8\n";
    check_input_error(load(root), {"cameras.txt", "focal length"});
  }
  {  // a binary model id vc3d refuses
    const auto root = fresh("bad_model_bin", false, true);
    std::fstream c(root / "sparse/0/cameras.bin", std::ios::in | std::ios::out | std::ios::binary);
    c.seekp(8 + 4);
    const std::int32_t fisheye = 5;
    c.write(reinterpret_cast<const char*>(&fisheye), 4);
    c.close();
    check_input_error(load(root), {"cameras.bin", "OPENCV_FISHEYE"});
  }
  {  // truncated binary files, at every cut of images.bin and a few of the others
    const auto root = fresh("truncated", false, true);
    for (const char* file : {"cameras.bin", "images.bin", "points3D.bin"}) {
      const fs::path p = root / "sparse/0" / file;
      std::ifstream in(p, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      in.close();
      for (std::size_t cut : {std::size_t(0), std::size_t(5), bytes.size() / 3, bytes.size() - 1}) {
        std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(cut));
        BOOST_TEST_CONTEXT(file << " cut at " << cut) { check_input_error(load(root), {file}); }
      }
      std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    // A huge count is refused before any allocation.
    std::fstream im(root / "sparse/0/images.bin", std::ios::in | std::ios::out | std::ios::binary);
    const std::uint64_t huge = std::uint64_t(1) << 60;
    im.write(reinterpret_cast<const char*>(&huge), 8);
    im.close();
    check_input_error(load(root), {"images.bin", "exceed"});
  }
  {  // NaN and zero quaternions, text and binary
    const auto root = fresh("nan_txt", true, false);
    std::ofstream(root / "sparse/0/images.txt") << "1 nan 0 0 0 0 0 4 1 train_r_0.png\n\n";
    check_input_error(load(root), {"images.txt", "quaternion"});
    std::ofstream(root / "sparse/0/images.txt") << "1 0 0 0 0 0 0 4 1 train_r_0.png\n\n";
    check_input_error(load(root), {"images.txt", "quaternion is zero"});
    std::ofstream(root / "sparse/0/images.txt") << "1 1 0 0 0 0 0 4 2 train_r_0.png\n\n";
    check_input_error(load(root), {"images.txt", "camera 2"});
    const auto bin = fresh("nan_bin", false, true);
    std::fstream im(bin / "sparse/0/images.bin", std::ios::in | std::ios::out | std::ios::binary);
    im.seekp(8 + 4);
    const double nan = std::nan("");
    im.write(reinterpret_cast<const char*>(&nan), 8);
    im.close();
    check_input_error(load(bin), {"images.bin", "quaternion has a non-finite"});
  }
  {  // a missing image, and a name that climbs out of images/
    const auto root = fresh("missing_image", true, false);
    fs::remove(root / "images" / "train_r_1.png");
    check_input_error(load(root), {"train_r_1.png", "missing or unreadable image", "images.txt"});
    std::ofstream(root / "sparse/0/images.txt") << "1 1 0 0 0 0 0 4 1 ../../etc/passwd\n\n";
    check_input_error(load(root), {"images.txt", "leaves"});
    std::ofstream(root / "test_images.txt") << "nothere.png\n";
    fs::remove(root / "sparse/0/images.txt");
    export_colmap(root, views, cam, true, false);
    std::ofstream(root / "test_images.txt") << "nothere.png\n";
    check_input_error(load(root), {"test_images.txt", "nothere.png"});
  }
  {  // nerfstudio
    const fs::path root = box.dir.path / "ns";
    export_nerfstudio(root, views, box.angle(), 16, 16);
    std::ifstream in(root / "transforms.json");
    const auto good = nlohmann::json::parse(in);
    in.close();
    const auto write = [&](const nlohmann::json& doc) { std::ofstream(root / "transforms.json") << doc.dump(); };
    std::ofstream(root / "transforms.json") << "{\"frames\": [";
    check_input_error(load(root), {"transforms.json", "malformed JSON"});
    auto doc = good;
    doc["camera_model"] = "OPENCV_FISHEYE";
    write(doc);
    check_input_error(load(root), {"transforms.json", "OPENCV_FISHEYE"});
    doc = good;
    doc.erase("fl_x");
    write(doc);
    check_input_error(load(root), {"transforms.json", "frames[0]", "fl_x"});
    doc = good;
    doc["frames"][1]["transform_matrix"][0][0] = "x";
    write(doc);
    check_input_error(load(root), {"transforms.json", "frames[1]", "transform_matrix"});
    doc = good;
    doc["k4"] = 0.1;
    write(doc);
    check_input_error(load(root), {"transforms.json", "k4"});
    doc = good;
    doc["train_filenames"].push_back("train/r_99.png");
    write(doc);
    check_input_error(load(root), {"transforms.json", "train/r_99.png"});
    doc = good;
    doc["frames"][0]["file_path"] = "train/gone.png";
    doc["train_filenames"][0] = "train/gone.png";
    write(doc);
    check_input_error(load(root), {"gone.png", "missing or unreadable image"});
    doc = good;
    doc["frames"][0]["file_path"] = "/etc/hostname";
    write(doc);
    check_input_error(load(root), {"transforms.json", "absolute"});
  }
}

BOOST_AUTO_TEST_CASE(lego_exports_give_the_blender_rays) {
  // The real lego (shared data), three train and two test views exported from its Blender
  // transforms as nerfstudio, COLMAP text and COLMAP binary, loaded at 128 x 128.
  const fs::path lego = fs::path(VC3D_SHARED_DATA_DIR) / "lego_400";
  if (!fs::exists(lego / "transforms_train.json") || !fs::exists(lego / "train" / "r_0.png")) {
    BOOST_TEST_MESSAGE("lego_400 not found under " << lego << "; skipped");
    return;
  }
  TempDir dir("vc3d_capture_lego");
  const auto views = blender_views(lego, {"train", "test"}, 3);
  std::vector<View> picked;
  for (const auto& v : views)
    if (v.split == "train" || picked.size() < 5) picked.push_back(v);
  const double angle = blender_angle(lego);
  const double f = 0.5 * 400 / std::tan(0.5 * angle);
  export_nerfstudio(dir.path / "ns", picked, angle, 400, 400);
  export_colmap(dir.path / "colmap_txt", picked, {"PINHOLE", 1, 400, 400, {f, f, 200, 200}}, true, false);
  export_colmap(dir.path / "colmap_bin", picked, {"SIMPLE_PINHOLE", 0, 400, 400, {f, 200, 200}}, false, true);
  rn::BlenderOptions bo;
  bo.width = bo.height = 128;
  for (const std::string split : {"train", "test"}) {
    bo.max_views = split == "train" ? 3 : 2;
    const auto ref = blender_rays(lego, split, bo);
    const auto blender = rn::load_blender_split(lego, split, bo);
    for (const char* layout : {"ns", "colmap_txt", "colmap_bin"}) {
      BOOST_TEST_CONTEXT(layout << " " << split) {
        const auto c = rn::load_capture_split(dir.path / layout, split, options(128));
        check_same_rays(c, lego, ref);
        // The same pixels: the images are read, composited and resized alike.
        for (std::size_t v = 0; v < c.views.files.size(); ++v) {
          const auto key = blender_key(c.views.files[v], lego);
          std::size_t k = 0;
          while (fs::relative(blender.files[k], lego).generic_string() != key) ++k;
          BOOST_TEST(all_close(c.views.images[v], blender.images[k], 1e-6));
        }
      }
    }
  }
}

BOOST_AUTO_TEST_CASE(instant_ngp_scale_and_offset_make_its_unit_cube_the_foreground) {
  // instant-ngp's nerf_loader: p_ngp = scale * (p_y, p_z, p_x) + offset, the scene of interest
  // [0, 1]^3. vc3d's field frame must map that cube to [-1, 1]^3: x_field = 2 (p_ngp - 0.5) with
  // the axes back in the capture's order.
  BoxCapture box;
  const auto views = box.views();
  export_nerfstudio(box.dir.path / "ngp", views, box.angle(), 16, 16);
  const fs::path json = box.dir.path / "ngp" / "transforms.json";
  const auto edit = [&](const std::function<void(nlohmann::json&)>& change) {
    std::ifstream in(json);
    auto doc = nlohmann::json::parse(in);
    in.close();
    change(doc);
    std::ofstream(json) << std::setprecision(17) << doc.dump(1);
  };
  const double s = 0.5;
  const std::array<double, 3> off{0.2, 0.4, 0.6};
  edit([&](nlohmann::json& d) {
    d["aabb_scale"] = 4;
    d["scale"] = s;
    d["offset"] = off;
  });
  const auto split = rn::load_capture_split(box.dir.path / "ngp", "train", options(16, rn::PoseNormalization::automatic));
  BOOST_TEST(split.aabb_scale == 4.0);
  const auto raw = rn::load_capture_split(box.dir.path / "ngp", "train", options(16));  // capture frame
  for (std::int64_t v = 0; v < split.views.camera_to_world.size(0); ++v) {
    const auto p = raw.views.camera_to_world[v].narrow(0, 0, 3).select(1, 3).to(torch::kDouble);
    const double x = p[0].item<double>(), y = p[1].item<double>(), z = p[2].item<double>();
    const std::array<double, 3> ngp{s * y + off[0], s * z + off[1], s * x + off[2]};
    const std::array<double, 3> expected{2 * (ngp[2] - 0.5), 2 * (ngp[0] - 0.5), 2 * (ngp[1] - 0.5)};
    const auto got = split.views.camera_to_world[v].narrow(0, 0, 3).select(1, 3);
    for (int a = 0; a < 3; ++a) BOOST_TEST(got[a].item<double>() == expected[a], boost::test_tools::tolerance(1e-5));
  }
  // aabb_scale alone: instant-ngp's defaults, scale 0.33 and offset 0.5: centred at the origin.
  edit([&](nlohmann::json& d) {
    d.erase("scale");
    d.erase("offset");
    d["aabb_scale"] = 1;
  });
  const auto t = rn::capture_scene_transform(box.dir.path / "ngp", options(16, rn::PoseNormalization::automatic));
  BOOST_TEST(t.scale == 0.66, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(t.centre[0] == 0.0);
  const auto one = rn::load_capture_split(box.dir.path / "ngp", "train", options(16, rn::PoseNormalization::automatic));
  BOOST_TEST((rn::choose_scene_model(rn::SceneModel::automatic, one) == rn::SceneModel::box));
  // Bad values are refused naming the key.
  edit([&](nlohmann::json& d) { d["aabb_scale"] = 0; });
  check_input_error([&] { rn::capture_scene_transform(box.dir.path / "ngp", options(16, rn::PoseNormalization::automatic)); },
                    {"transforms.json", "aabb_scale"});
  edit([&](nlohmann::json& d) {
    d["aabb_scale"] = 2;
    d["offset"] = {0.5, 0.5};
  });
  check_input_error([&] { rn::capture_scene_transform(box.dir.path / "ngp", options(16, rn::PoseNormalization::automatic)); },
                    {"transforms.json", "offset"});
}

BOOST_AUTO_TEST_SUITE_END()
