#include "vc3d/rendering/nerf/capture_dataset.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vc3d/common/input_error.h"
#include "vc3d/rendering/nerf/ndc_rays.h"
#include "npy_matrix.h"
#include "photo.h"

namespace vc3d::rendering::nerf {
namespace fs = std::filesystem;
namespace {

using torch::indexing::Slice;

// Photographs whose aspect ratio differs from the output's by more than this are refused.
constexpr double kAspectTolerance = 0.01;

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

// One posed photograph before its image is read. Intrinsics may be partly unknown for
// nerfstudio files (w, h from the image, cx = w / 2, ...): `camera` then holds zeros (NaN for
// cx, cy) that resolve_intrinsics fills in once the image size is known.
struct Frame {
  fs::path image;          // file to read
  std::string key;         // relative path, for sorting and split lists
  torch::Tensor c2w;       // (4, 4) float64, OpenGL camera axes, capture frame
  PixelCamera camera;      // at (camera.width, camera.height), or zeros when unknown
  double angle_x = 0, angle_y = 0;  // nerfstudio camera_angle_x / _y when no fl_x / fl_y
  fs::path source;         // the pose file, for messages
  double near = 0, far = 0;  // LLFF's depth bounds (capture units), 0 when unknown
};

// ---- nerfstudio -------------------------------------------------------------------------

double number_or(const nlohmann::json& frame, const nlohmann::json& doc, const char* key,
                 double fallback, const fs::path& file, const std::string& where) {
  const nlohmann::json* v = frame.contains(key) ? &frame[key] : doc.contains(key) ? &doc[key] : nullptr;
  if (!v || v->is_null()) return fallback;
  if (!v->is_number()) fail(file, where + ": '" + key + "' is not a number");
  const double d = v->get<double>();
  if (!std::isfinite(d)) fail(file, where + ": '" + key + "' is not finite");
  return d;
}

torch::Tensor read_matrix(const nlohmann::json& m, const fs::path& file, const std::string& where) {
  if (!m.is_array() || (m.size() != 4 && m.size() != 3))
    fail(file, where + ": 'transform_matrix' must be a 4x4 (or 3x4) array");
  auto out = torch::eye(4, torch::kDouble);
  for (std::size_t r = 0; r < m.size(); ++r) {
    if (!m[r].is_array() || m[r].size() != 4) fail(file, where + ": 'transform_matrix' rows must have 4 numbers");
    for (int c = 0; c < 4; ++c) {
      if (!m[r][c].is_number()) fail(file, where + ": 'transform_matrix' has a non-number");
      const double v = m[r][c].get<double>();
      if (!std::isfinite(v)) fail(file, where + ": 'transform_matrix' has a non-finite value");
      out[r][c] = v;
    }
  }
  return out;
}

struct NerfstudioCapture {
  std::vector<Frame> frames;  // sorted by key
  std::map<std::string, std::set<std::string>> lists;  // "train" / "val" / "test" -> keys
  std::optional<SceneTransform> ngp_frame;  // instant-ngp's unit cube, when the file sets it
  double aabb_scale = 0;                    // instant-ngp's aabb_scale (0: not given)
};

// instant-ngp's frame (its nerf_loader: a position p of the capture is s * (p_y, p_z, p_x) +
// offset, the scene of interest the unit cube [0, 1]^3, the background out to aabb_scale times
// it) as vc3d's transform: the cube becomes the foreground [-1, 1]^3 (scale 2 s), its centre
// the capture point that maps to (0.5, 0.5, 0.5). Defaults: scale 0.33, offset 0.5 (instant-ngp's).
std::optional<SceneTransform> read_ngp_frame(const nlohmann::json& doc, const fs::path& json) {
  if (!doc.contains("aabb_scale") && !doc.contains("scale") && !doc.contains("offset")) return std::nullopt;
  const double s = doc.value("scale", 0.33);
  std::array<double, 3> offset{0.5, 0.5, 0.5};
  if (doc.contains("offset")) {
    const auto& o = doc["offset"];
    if (!o.is_array() || o.size() != 3 || !o[0].is_number() || !o[1].is_number() || !o[2].is_number())
      fail(json, "'offset' must be an array of 3 numbers (instant-ngp's)");
    for (int a = 0; a < 3; ++a) offset[a] = o[a].get<double>();
  }
  if (!(s > 0) || !std::isfinite(s)) fail(json, "'scale' must be a positive number (instant-ngp's), got " + std::to_string(s));
  SceneTransform t;
  t.scale = 2 * s;
  t.centre = {(0.5 - offset[2]) / s, (0.5 - offset[0]) / s, (0.5 - offset[1]) / s};
  return t;
}

nlohmann::json read_json(const fs::path& file, const std::string& expected) {
  std::ifstream in(file);
  if (!in) fail(file, "missing or unreadable (expected " + expected + ")");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("malformed JSON: ") + e.what());
  }
}

NerfstudioCapture read_nerfstudio(const fs::path& root) {
  const fs::path json = root / "transforms.json";
  const nlohmann::json doc = read_json(json, "nerfstudio's transforms.json");
  NerfstudioCapture out;
  try {
    if (!doc.is_object()) fail(json, "expected a JSON object at the top level");
    if (!doc.contains("frames") || !doc["frames"].is_array() || doc["frames"].empty())
      fail(json, "missing or empty array 'frames'");
    const auto check_model = [&](const nlohmann::json& o, const std::string& where) {
      if (!o.contains("camera_model")) return;
      if (!o["camera_model"].is_string()) fail(json, where + "'camera_model' is not a string");
      const std::string m = o["camera_model"].get<std::string>();
      if (m != "OPENCV" && m != "PINHOLE" && m != "SIMPLE_PINHOLE" && m != "PERSPECTIVE")
        fail(json, where + "camera_model '" + m +
                       "' is not supported, expected OPENCV, PINHOLE or SIMPLE_PINHOLE (a "
                       "perspective camera with k1 k2 k3 p1 p2 distortion)");
    };
    check_model(doc, "");
    const auto& frames = doc["frames"];
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto& f = frames[i];
      const std::string where = "frames[" + std::to_string(i) + "]";
      if (!f.is_object() || !f.contains("file_path") || !f["file_path"].is_string())
        fail(json, where + ": missing string 'file_path'");
      if (!f.contains("transform_matrix")) fail(json, where + ": missing 'transform_matrix'");
      check_model(f, where + ": ");
      Frame fr;
      fr.source = json;
      const fs::path rel = detail::path_inside(root, f["file_path"].get<std::string>(), json, where, true);
      fr.key = rel.generic_string();
      fr.image = root / rel;
      fr.c2w = read_matrix(f["transform_matrix"], json, where);
      PixelCamera& c = fr.camera;
      c.width = static_cast<int>(number_or(f, doc, "w", 0, json, where));
      c.height = static_cast<int>(number_or(f, doc, "h", 0, json, where));
      c.fx = number_or(f, doc, "fl_x", 0, json, where);
      c.fy = number_or(f, doc, "fl_y", 0, json, where);
      c.cx = number_or(f, doc, "cx", std::nan(""), json, where);
      c.cy = number_or(f, doc, "cy", std::nan(""), json, where);
      c.k1 = number_or(f, doc, "k1", 0, json, where);
      c.k2 = number_or(f, doc, "k2", 0, json, where);
      c.k3 = number_or(f, doc, "k3", 0, json, where);
      c.p1 = number_or(f, doc, "p1", 0, json, where);
      c.p2 = number_or(f, doc, "p2", 0, json, where);
      if (number_or(f, doc, "k4", 0, json, where) != 0)
        fail(json, where + ": k4 is not zero: fisheye and FULL_OPENCV distortion are not "
                           "supported, expected OPENCV's k1 k2 k3 p1 p2");
      fr.angle_x = number_or(f, doc, "camera_angle_x", 0, json, where);
      fr.angle_y = number_or(f, doc, "camera_angle_y", 0, json, where);
      if (c.fx == 0 && !(fr.angle_x > 0 && fr.angle_x < M_PI))
        fail(json, where + ": no focal length: expected 'fl_x' (pixels) or 'camera_angle_x' "
                           "(radians, in (0, pi))");
      if (c.fx < 0 || c.fy < 0 || c.width < 0 || c.height < 0)
        fail(json, where + ": negative fl_x, fl_y, w or h");
      out.frames.push_back(std::move(fr));
    }
    if (doc.contains("aabb_scale")) {
      if (!doc["aabb_scale"].is_number() || !(doc["aabb_scale"].get<double>() >= 1))
        fail(json, "'aabb_scale' must be a number >= 1 (instant-ngp's)");
      out.aabb_scale = doc["aabb_scale"].get<double>();
    }
    out.ngp_frame = read_ngp_frame(doc, json);
    for (const char* split : {"train", "val", "test"}) {
      const std::string key = std::string(split) + "_filenames";
      if (!doc.contains(key)) continue;
      if (!doc[key].is_array()) fail(json, "'" + key + "' is not an array of file names");
      auto& set = out.lists[split];
      for (const auto& name : doc[key]) {
        if (!name.is_string()) fail(json, "'" + key + "' holds a non-string");
        set.insert(detail::path_inside(root, name.get<std::string>(), json, key, true).generic_string());
      }
    }
  } catch (const nlohmann::json::exception& e) {
    fail(json, std::string("malformed field: ") + e.what());
  }
  std::stable_sort(out.frames.begin(), out.frames.end(),
                   [](const Frame& a, const Frame& b) { return a.key < b.key; });
  std::set<std::string> keys;
  for (const auto& f : out.frames) keys.insert(f.key);
  for (const auto& [split, names] : out.lists)
    for (const auto& n : names)
      if (!keys.count(n))
        fail(json, "'" + split + "_filenames' names '" + n + "', which no frame's file_path is");
  return out;
}

// ---- COLMAP -------------------------------------------------------------------------------

fs::path colmap_model_dir(const fs::path& root) {
  for (const fs::path& dir : {root / "sparse" / "0", root / "sparse"})
    if (fs::exists(dir / "cameras.bin") || fs::exists(dir / "cameras.txt")) return dir;
  return {};
}

struct ColmapCapture {
  std::vector<Frame> frames;  // sorted by image name
  torch::Tensor points;       // (N, 3) float64
  std::set<std::string> test_names;
  bool has_test_list = false;
};

ColmapCapture read_colmap(const fs::path& root) {
  const fs::path dir = colmap_model_dir(root);
  const ColmapModel model = read_colmap_model(dir);
  const fs::path images_file = dir / (fs::exists(dir / "images.bin") && fs::exists(dir / "cameras.bin")
                                          ? "images.bin"
                                          : "images.txt");
  ColmapCapture out;
  out.points = model.points;
  for (const auto& im : model.images) {
    Frame fr;
    fr.source = images_file;
    const fs::path rel = detail::path_inside(root / "images", im.name, images_file, "image '" + im.name + "'", false);
    fr.key = rel.generic_string();
    fr.image = root / "images" / rel;
    fr.c2w = camera_to_world_opengl(im);
    fr.camera = model.cameras.at(im.camera_id).intrinsics;
    out.frames.push_back(std::move(fr));
  }
  std::stable_sort(out.frames.begin(), out.frames.end(),
                   [](const Frame& a, const Frame& b) { return a.key < b.key; });
  // test_images.txt beside sparse/ (the root), one image name a line.
  const fs::path list = root / "test_images.txt";
  if (fs::exists(list)) {
    std::ifstream in(list);
    if (!in) fail(list, "unreadable");
    out.has_test_list = true;
    std::set<std::string> keys;
    for (const auto& f : out.frames) keys.insert(f.key);
    std::string line;
    int no = 0;
    while (std::getline(in, line)) {
      ++no;
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
      const auto first = line.find_first_not_of(" \t");
      if (first == std::string::npos || line[first] == '#') continue;
      const std::string key =
          detail::path_inside(root / "images", line.substr(first), list, "line " + std::to_string(no), false)
              .generic_string();
      if (!keys.count(key))
        fail(list, "line " + std::to_string(no) + ": '" + key + "' is not an image of the model");
      out.test_names.insert(key);
    }
  }
  return out;
}

// ---- LLFF ---------------------------------------------------------------------------------

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

// The image files of `dir`, sorted by name.
std::vector<fs::path> sorted_images(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && is_image_file(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// The image folder to read: images/ or images_N/, the smallest whose photographs' longest side
// is at least `want_longest` (the largest when none is, or when want_longest is 0).
fs::path llff_image_dir(const fs::path& root, int want_longest) {
  struct Candidate {
    fs::path dir;
    int longest;
  };
  std::vector<Candidate> found;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || (name != "images" && name.rfind("images_", 0) != 0)) continue;
    const auto files = sorted_images(e.path());
    if (files.empty()) continue;
    const cv::Mat first = detail::read_photo(files.front(), {0, 0, 0}, "the first image of " + e.path().string());
    found.push_back({e.path(), std::max(first.cols, first.rows)});
  }
  if (found.empty()) fail(root, "an LLFF capture (poses_bounds.npy) without images/ or images_N/ holding images");
  std::sort(found.begin(), found.end(), [](const Candidate& a, const Candidate& b) { return a.longest < b.longest; });
  if (want_longest > 0)
    for (const auto& c : found)
      if (c.longest >= want_longest) return c.dir;
  return found.back().dir;
}

std::vector<Frame> read_llff(const fs::path& root, int want_longest) {
  const fs::path npy = root / "poses_bounds.npy";
  const torch::Tensor rows = detail::read_npy_matrix(npy);
  if (rows.size(1) != 17)
    fail(npy, "shape (" + std::to_string(rows.size(0)) + ", " + std::to_string(rows.size(1)) +
                  "); expected (images, 17): a 3x5 pose [R | t | (H, W, focal)] and near, far per image");
  if (rows.size(0) < 1) fail(npy, "holds no pose");
  if (!torch::isfinite(rows).all().item<bool>()) fail(npy, "holds a non-finite value");
  const fs::path dir = llff_image_dir(root, want_longest);
  const auto files = sorted_images(dir);
  if (std::int64_t(files.size()) != rows.size(0))
    fail(npy, std::to_string(rows.size(0)) + " poses for the " + std::to_string(files.size()) + " images of " +
                  dir.string() + "; expected one row per image, in sorted file order");
  std::vector<Frame> frames;
  for (std::int64_t i = 0; i < rows.size(0); ++i) {
    const std::string where = "row " + std::to_string(i) + " (" + files[std::size_t(i)].filename().string() + ")";
    const torch::Tensor m = rows[i].narrow(0, 0, 15).view({3, 5});
    const double h = m[0][4].item<double>(), w = m[1][4].item<double>(), f = m[2][4].item<double>();
    if (!(h >= 1 && w >= 1 && f > 0)) fail(npy, where + ": H, W, focal = " + std::to_string(h) + ", " +
                                                    std::to_string(w) + ", " + std::to_string(f) + "; expected positive");
    Frame fr;
    fr.source = npy;
    fr.image = files[std::size_t(i)];
    fr.key = fr.image.filename().generic_string();
    // LLFF's (down, right, back) columns to OpenGL's (right, up, back): [col1, -col0, col2].
    fr.c2w = torch::eye(4, torch::kDouble);
    fr.c2w.narrow(0, 0, 3).select(1, 0).copy_(m.select(1, 1));
    fr.c2w.narrow(0, 0, 3).select(1, 1).copy_(-m.select(1, 0));
    fr.c2w.narrow(0, 0, 3).select(1, 2).copy_(m.select(1, 2));
    fr.c2w.narrow(0, 0, 3).select(1, 3).copy_(m.select(1, 3));
    fr.camera.width = static_cast<int>(std::lround(w));
    fr.camera.height = static_cast<int>(std::lround(h));
    fr.camera.fx = fr.camera.fy = f;
    fr.camera.cx = 0.5 * w;
    fr.camera.cy = 0.5 * h;
    fr.near = rows[i][15].item<double>();
    fr.far = rows[i][16].item<double>();
    if (!(fr.near > 0 && fr.far > fr.near))
      fail(npy, where + ": near, far = " + std::to_string(fr.near) + ", " + std::to_string(fr.far) +
                    "; expected 0 < near < far");
    frames.push_back(std::move(fr));
  }
  return frames;
}

// NeRF's LLFF normalisation: the mean camera centre as the origin, and 0.75 x the nearest near
// bound as unit length (so the NDC near plane z = -1 lies before every view's content).
SceneTransform llff_bounds_transform(const std::vector<Frame>& frames, const std::vector<std::size_t>& idx) {
  SceneTransform t;
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i : idx) {
    nearest = std::min(nearest, frames[i].near);
    for (int a = 0; a < 3; ++a) t.centre[std::size_t(a)] += frames[i].c2w[a][3].item<double>() / double(idx.size());
  }
  t.scale = 1.0 / (0.75 * nearest);
  return t;
}

// ---- splits -----------------------------------------------------------------------------

void check_split_name(const std::string& split) {
  if (split != "train" && split != "val" && split != "test")
    throw std::invalid_argument("capture split '" + split + "', expected train, val or test");
}

// Indices of `frames` (sorted) in `split`, given explicit lists or the hold-out rule.
std::vector<std::size_t> split_indices(const std::vector<Frame>& frames,
                                       const std::map<std::string, std::set<std::string>>& lists,
                                       const std::string& split, int holdout_every) {
  std::vector<std::size_t> out;
  if (lists.empty()) {
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const bool test = i % static_cast<std::size_t>(holdout_every) == 0;
      if ((split == "train") != test) out.push_back(i);
    }
    return out;
  }
  const auto get = [&](const char* s) -> const std::set<std::string>* {
    const auto it = lists.find(s);
    return it == lists.end() ? nullptr : &it->second;
  };
  const std::set<std::string>* val = get("val");
  const std::set<std::string>* test = get("test");
  if (split == "val" && !val) val = test;
  if (split == "test" && !test) test = val;
  const std::set<std::string>* train = get("train");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string& k = frames[i].key;
    bool in = false;
    if (split == "train") {
      in = train ? train->count(k) > 0
                 : !((val && val->count(k)) || (test && test->count(k)));
    } else {
      const std::set<std::string>* s = split == "val" ? val : test;
      in = s && s->count(k);
    }
    if (in) out.push_back(i);
  }
  return out;
}

// Every frame of the capture with the lists that define its splits.
struct Capture {
  CaptureLayout layout;
  std::vector<Frame> frames;
  std::map<std::string, std::set<std::string>> lists;
  torch::Tensor points;  // (N, 3) or empty
  fs::path pose_file;    // for messages
  std::optional<SceneTransform> ngp_frame;  // instant-ngp's transforms.json frame
  double aabb_scale = 0;
};

Capture read_capture(const fs::path& root, CaptureLayout layout, int want_longest) {
  Capture c;
  c.layout = layout;
  if (layout == CaptureLayout::llff) {
    c.frames = read_llff(root, want_longest);
    c.pose_file = root / "poses_bounds.npy";
  } else if (layout == CaptureLayout::nerfstudio) {
    NerfstudioCapture ns = read_nerfstudio(root);
    c.frames = std::move(ns.frames);
    c.lists = std::move(ns.lists);
    c.pose_file = root / "transforms.json";
    c.ngp_frame = ns.ngp_frame;
    c.aabb_scale = ns.aabb_scale;
  } else {
    ColmapCapture cm = read_colmap(root);
    c.frames = std::move(cm.frames);
    c.points = cm.points;
    if (cm.has_test_list) c.lists["test"] = cm.test_names;
    c.pose_file = colmap_model_dir(root);
  }
  return c;
}

torch::Tensor stack_poses(const std::vector<Frame>& frames, const std::vector<std::size_t>& idx) {
  std::vector<torch::Tensor> p;
  for (std::size_t i : idx) p.push_back(frames[i].c2w);
  return torch::stack(p);
}

// ---- Blender ------------------------------------------------------------------------------

// The camera-to-world matrices of transforms_train.json, without opening an image.
torch::Tensor blender_train_poses(const fs::path& root) {
  const fs::path json = root / "transforms_train.json";
  const nlohmann::json doc = read_json(json, "the Blender format's transforms_train.json");
  std::vector<torch::Tensor> poses;
  try {
    if (!doc.is_object() || !doc.contains("frames") || !doc["frames"].is_array() || doc["frames"].empty())
      fail(json, "missing or empty array 'frames'");
    for (std::size_t i = 0; i < doc["frames"].size(); ++i) {
      const auto& f = doc["frames"][i];
      const std::string where = "frames[" + std::to_string(i) + "]";
      if (!f.is_object() || !f.contains("transform_matrix")) fail(json, where + ": missing 'transform_matrix'");
      poses.push_back(read_matrix(f["transform_matrix"], json, where));
    }
  } catch (const nlohmann::json::exception& e) {
    fail(json, std::string("malformed field: ") + e.what());
  }
  return torch::stack(poses);
}

// ---- images -------------------------------------------------------------------------------

// Fills the unknowns of a nerfstudio camera from the image size, and scales stated intrinsics
// to the image actually read (a downscaled copy of the photographs).
PixelCamera resolve_intrinsics(const Frame& frame, int image_w, int image_h) {
  PixelCamera c = frame.camera;
  const int w = c.width > 0 ? c.width : image_w;
  const int h = c.height > 0 ? c.height : image_h;
  if (c.fx == 0) c.fx = 0.5 * w / std::tan(0.5 * frame.angle_x);
  if (c.fy == 0) c.fy = frame.angle_y > 0 && frame.angle_y < M_PI ? 0.5 * h / std::tan(0.5 * frame.angle_y) : c.fx;
  if (std::isnan(c.cx)) c.cx = 0.5 * w;
  if (std::isnan(c.cy)) c.cy = 0.5 * h;
  const double sx = double(image_w) / w, sy = double(image_h) / h;
  c.fx *= sx;
  c.cx *= sx;
  c.fy *= sy;
  c.cy *= sy;
  c.width = image_w;
  c.height = image_h;
  return c;
}

// Undistorts `img` (float32 RGB, camera `c` at its size) into the pinhole camera of the same
// fx fy cx cy. OpenCV puts the centre of the top-left pixel at (0, 0), COLMAP at (0.5, 0.5).
cv::Mat undistort(const cv::Mat& img, const PixelCamera& c, const std::array<float, 3>& background) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx - 0.5, 0, c.fy, c.cy - 0.5, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3);
  cv::Mat map_x, map_y, out;
  cv::initUndistortRectifyMap(K, D, cv::Mat(), K, img.size(), CV_32FC1, map_x, map_y);
  cv::remap(img, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(background[0], background[1], background[2]));
  return out;
}

CaptureSplit load_frames(const Capture& capture, const std::vector<std::size_t>& idx,
                         const SceneTransform& transform, const CaptureOptions& o) {
  CaptureSplit out;
  out.layout = capture.layout;
  out.transform = transform;
  BlenderSplit& s = out.views;
  int width = o.image.width, height = o.image.height;  // with longest_side: from the first photograph
  std::vector<torch::Tensor> images, poses;
  for (std::size_t i : idx) {
    const Frame& f = capture.frames[i];
    cv::Mat img = detail::read_photo(f.image, o.image.background, "named by " + f.source.string());
    PixelCamera cam = resolve_intrinsics(f, img.cols, img.rows);
    if (o.longest_side > 0 && images.empty()) {
      const double k = double(o.longest_side) / std::max(img.cols, img.rows);
      width = std::max(1, int(std::lround(img.cols * k)));
      height = std::max(1, int(std::lround(img.rows * k)));
    }
    const double want = double(width) / height, have = double(img.cols) / img.rows;
    if (std::abs(want - have) > kAspectTolerance * have)
      fail(f.image, "is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                        ", whose aspect ratio differs from the " + (o.longest_side > 0 ? "first photograph's " : "requested ") +
                        std::to_string(width) + "x" + std::to_string(height) + " by more than 1%");
    if (capture.layout == CaptureLayout::llff) {
      // hwf states the full-size photograph's aspect ratio: the images_N copy must keep it.
      const double stated = double(f.camera.width) / f.camera.height;
      if (std::abs(stated - have) > kAspectTolerance * have)
        fail(f.source, "H, W = " + std::to_string(f.camera.height) + ", " + std::to_string(f.camera.width) +
                           " of " + f.image.filename().string() + ", which is " + std::to_string(img.cols) + "x" +
                           std::to_string(img.rows) + ": aspect ratios differ by more than 1%");
    }
    if (cam.distorted()) img = undistort(img, cam, o.image.background);
    cam.k1 = cam.k2 = cam.k3 = cam.p1 = cam.p2 = 0;
    const double sx = double(width) / cam.width, sy = double(height) / cam.height;
    cam.fx *= sx;
    cam.cx *= sx;
    cam.fy *= sy;
    cam.cy *= sy;
    cam.width = width;
    cam.height = height;
    images.push_back(detail::photo_tensor(img, width, height));
    const torch::Tensor pose = poses_to_field_frame(f.c2w, transform).to(torch::kFloat);
    poses.push_back(pose);
    s.cameras.push_back(camera_from_pixels(pose, cam));
    out.intrinsics.push_back(cam);
    s.files.push_back(f.image);
  }
  s.width = width;
  s.height = height;
  s.images = torch::stack(images);
  s.camera_to_world = torch::stack(poses);
  s.focal_px = out.intrinsics.front().fx;
  s.camera_angle_x = 2 * std::atan(0.5 * s.width / s.focal_px);
  return out;
}

// The longest output side the options ask for (0: any).
int want_longest(const CaptureOptions& o) {
  return o.longest_side > 0 ? o.longest_side : std::max(o.image.width, o.image.height);
}

}  // namespace

std::string to_string(CaptureLayout layout) {
  switch (layout) {
    case CaptureLayout::blender: return "blender";
    case CaptureLayout::nerfstudio: return "nerfstudio";
    case CaptureLayout::colmap: return "colmap";
    case CaptureLayout::llff: return "llff";
  }
  return "blender";
}

CaptureLayout detect_capture_layout(const fs::path& root) {
  if (!fs::is_directory(root)) fail(root, "capture folder not found");
  if (fs::exists(root / "transforms_train.json")) return CaptureLayout::blender;
  if (fs::exists(root / "transforms.json")) return CaptureLayout::nerfstudio;
  if (fs::exists(root / "poses_bounds.npy")) return CaptureLayout::llff;
  if (!colmap_model_dir(root).empty()) return CaptureLayout::colmap;
  fail(root, "no capture found: looked for transforms_train.json (Blender), transforms.json "
             "(nerfstudio), poses_bounds.npy (LLFF), and sparse/0/cameras.{bin,txt} or "
             "sparse/cameras.{bin,txt} (COLMAP)");
}

void validate(const CaptureOptions& o) {
  validate(o.image);
  validate(o.normalization);
  if (o.longest_side < 0)
    throw std::invalid_argument("CaptureOptions.longest_side = " + std::to_string(o.longest_side) +
                                ", expected >= 0 (0: image.width x image.height)");
  if (o.holdout_every < 2)
    throw std::invalid_argument("CaptureOptions.holdout_every = " + std::to_string(o.holdout_every) +
                                ", expected >= 2");
  if (o.transform && (!(o.transform->scale > 0) || !std::isfinite(o.transform->scale) ||
                      !std::isfinite(o.transform->centre[0]) || !std::isfinite(o.transform->centre[1]) ||
                      !std::isfinite(o.transform->centre[2])))
    throw std::invalid_argument("CaptureOptions.transform: scale " +
                                std::to_string(o.transform->scale) +
                                ", expected > 0 and a finite centre");
}

SceneTransform capture_scene_transform(const fs::path& root, const CaptureOptions& options) {
  validate(options);
  if (options.transform) return *options.transform;
  const CaptureLayout layout = detect_capture_layout(root);
  NormalizationOptions n = options.normalization;
  if (layout == CaptureLayout::blender) {
    if (n.mode == PoseNormalization::automatic || n.mode == PoseNormalization::none) return {};
    return fit_scene_transform(blender_train_poses(root), torch::Tensor(), n);
  }
  const Capture capture = read_capture(root, layout, want_longest(options));  // read and checked whatever the mode
  if (n.mode == PoseNormalization::none) return {};
  const auto train = split_indices(capture.frames, capture.lists, "train", options.holdout_every);
  if (train.empty()) fail(capture.pose_file, "the training split is empty");
  if (layout == CaptureLayout::llff && (n.mode == PoseNormalization::automatic || n.mode == PoseNormalization::bounds))
    return llff_bounds_transform(capture.frames, train);
  if (capture.ngp_frame && n.mode == PoseNormalization::automatic) return *capture.ngp_frame;
  if (n.mode == PoseNormalization::bounds)
    fail(capture.pose_file, "normalisation 'bounds' needs an LLFF capture's near/far bounds; this is a " +
                                to_string(layout) + " capture (use auto, points or cameras)");
  try {
    return fit_scene_transform(stack_poses(capture.frames, train), capture.points, n);
  } catch (const std::invalid_argument& e) {
    fail(capture.pose_file, e.what());
  }
}

CaptureSplit load_capture_split(const fs::path& root, const std::string& split,
                                const CaptureOptions& options) {
  validate(options);
  check_split_name(split);
  const CaptureLayout layout = detect_capture_layout(root);
  const SceneTransform transform = capture_scene_transform(root, options);
  if (layout == CaptureLayout::blender) {
    CaptureSplit out;
    out.layout = layout;
    out.transform = transform;
    BlenderOptions image = options.image;
    if (options.longest_side > 0) image.width = image.height = options.longest_side;  // square renders
    out.views = load_blender_split(root, split, image);
    BlenderSplit& s = out.views;
    s.camera_to_world = poses_to_field_frame(s.camera_to_world, transform);
    for (std::int64_t v = 0; v < s.camera_to_world.size(0); ++v) {
      PixelCamera c;
      c.width = s.width;
      c.height = s.height;
      c.fx = c.fy = s.focal_px;
      c.cx = 0.5 * s.width;
      c.cy = 0.5 * s.height;
      out.intrinsics.push_back(c);
      s.cameras[v] = camera_from_blender(s.camera_to_world[v], s.camera_angle_x,
                                         ImageSize{s.width, s.height});
    }
    out.forward_facing = is_forward_facing(s.camera_to_world);
    return out;
  }
  const Capture capture = read_capture(root, layout, want_longest(options));
  std::vector<std::size_t> idx = split_indices(capture.frames, capture.lists, split, options.holdout_every);
  if (idx.empty()) fail(capture.pose_file, "the " + split + " split is empty");
  if (options.image.max_views > 0 && idx.size() > static_cast<std::size_t>(options.image.max_views))
    idx.resize(options.image.max_views);
  CaptureSplit out = load_frames(capture, idx, transform, options);
  if (layout == CaptureLayout::llff) {
    out.near = std::numeric_limits<double>::infinity();
    for (std::size_t i : idx) {
      out.near = std::min(out.near, capture.frames[i].near * transform.scale);
      out.far = std::max(out.far, capture.frames[i].far * transform.scale);
    }
  }
  out.forward_facing = is_forward_facing(out.views.camera_to_world);
  out.aabb_scale = capture.aabb_scale;
  return out;
}

PerspectiveCamera camera_from_pixels(const torch::Tensor& c2w, const PixelCamera& c) {
  if (!(c.width > 0 && c.height > 0 && c.fx > 0 && c.fy > 0))
    throw std::invalid_argument("camera_from_pixels: camera " + std::to_string(c.width) + "x" +
                                std::to_string(c.height) + " with focal (" + std::to_string(c.fx) +
                                ", " + std::to_string(c.fy) + "), expected positive");
  const ImageSize size{c.width, c.height};
  // camera_from_blender's pose; its focal length is replaced by the camera's own.
  PerspectiveCamera camera = camera_from_blender(c2w.to(torch::kFloat), 2 * std::atan(0.5 * c.width / c.fx), size);
  camera.focal_length = {2.0 * c.fx / c.width, 2.0 * c.fy / c.height};
  camera.principal_point = {1.0 - 2.0 * c.cx / c.width, 1.0 - 2.0 * c.cy / c.height};
  return camera;
}

}  // namespace vc3d::rendering::nerf
