#include "vc3d/rendering/nerf/blender_dataset.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "vc3d/common/input_error.h"
#include "vc3d/rendering/rays.h"
#include "photo.h"

namespace vc3d::rendering::nerf {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

}  // namespace

void validate(const BlenderOptions& o) {
  if (o.width <= 0 || o.height <= 0)
    throw std::invalid_argument("BlenderOptions image size = " + std::to_string(o.width) + "x" +
                                std::to_string(o.height) + ", expected positive");
  for (float c : o.background)
    if (!(c >= 0 && c <= 1))
      throw std::invalid_argument("BlenderOptions.background value " + std::to_string(c) +
                                  ", expected in [0, 1]");
  if (o.max_views < 0)
    throw std::invalid_argument("BlenderOptions.max_views = " + std::to_string(o.max_views) +
                                ", expected >= 0");
}

BlenderSplit load_blender_split(const fs::path& root, const std::string& split,
                                const BlenderOptions& options) {
  validate(options);
  if (!fs::is_directory(root)) fail(root, "dataset folder not found");
  const fs::path json_path = root / ("transforms_" + split + ".json");
  std::ifstream in(json_path);
  if (!in) fail(json_path, "missing (expected the Blender format's transforms_" + split + ".json)");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    fail(json_path, std::string("malformed JSON: ") + e.what());
  }
  BlenderSplit out;
  std::vector<torch::Tensor> images, poses;
  int src_w = -1, src_h = -1;
  try {
    if (!doc.is_object()) fail(json_path, "expected a JSON object at the top level");
    if (!doc.contains("camera_angle_x") || !doc["camera_angle_x"].is_number())
      fail(json_path, "missing number 'camera_angle_x'");
    out.camera_angle_x = doc["camera_angle_x"].get<double>();
    if (!(out.camera_angle_x > 0 && out.camera_angle_x < M_PI))
      fail(json_path, "camera_angle_x = " + std::to_string(out.camera_angle_x) + ", expected in (0, pi)");
    if (!doc.contains("frames") || !doc["frames"].is_array() || doc["frames"].empty())
      fail(json_path, "missing or empty array 'frames'");
    const auto& frames = doc["frames"];
    const std::size_t n = options.max_views > 0
                              ? std::min<std::size_t>(frames.size(), options.max_views)
                              : frames.size();
    for (std::size_t i = 0; i < n; ++i) {
      const auto& f = frames[i];
      const std::string where = "frames[" + std::to_string(i) + "]";
      if (!f.is_object() || !f.contains("file_path") || !f["file_path"].is_string())
        fail(json_path, where + ": missing string 'file_path'");
      if (!f.contains("transform_matrix") || !f["transform_matrix"].is_array() ||
          f["transform_matrix"].size() != 4)
        fail(json_path, where + ": 'transform_matrix' must be a 4x4 array");
      auto pose = torch::empty({4, 4}, torch::kFloat);
      for (int r = 0; r < 4; ++r) {
        const auto& row = f["transform_matrix"][r];
        if (!row.is_array() || row.size() != 4) fail(json_path, where + ": 'transform_matrix' must be 4x4");
        for (int c = 0; c < 4; ++c) {
          if (!row[c].is_number()) fail(json_path, where + ": 'transform_matrix' has a non-number");
          pose[r][c] = row[c].get<float>();
        }
      }
      const fs::path file = root / detail::path_inside(root, f["file_path"].get<std::string>(), json_path, "file_path", true);
      const cv::Mat rgb = detail::read_photo(file, options.background, where + " of " + json_path.string());
      if (src_w < 0) {
        src_w = rgb.cols;
        src_h = rgb.rows;
        const double want = double(options.width) / options.height, have = double(src_w) / src_h;
        if (std::abs(want - have) > 1e-3 * have)
          fail(file, "is " + std::to_string(src_w) + "x" + std::to_string(src_h) +
                         ", whose aspect ratio differs from the requested " +
                         std::to_string(options.width) + "x" + std::to_string(options.height));
      } else if (rgb.cols != src_w || rgb.rows != src_h) {
        fail(file, "is " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) +
                       ", expected " + std::to_string(src_w) + "x" + std::to_string(src_h) +
                       " like the split's first image");
      }
      images.push_back(detail::photo_tensor(rgb, options.width, options.height));
      poses.push_back(pose);
      out.files.push_back(file);
    }
  } catch (const nlohmann::json::exception& e) {
    fail(json_path, std::string("malformed field: ") + e.what());
  }
  out.images = torch::stack(images);
  out.camera_to_world = torch::stack(poses);
  out.width = options.width;
  out.height = options.height;
  out.focal_px = 0.5 * options.width / std::tan(0.5 * out.camera_angle_x);
  for (const auto& pose : poses)
    out.cameras.push_back(camera_from_blender(pose, out.camera_angle_x,
                                              ImageSize{options.width, options.height}));
  return out;
}

std::pair<torch::Tensor, torch::Tensor> split_rays(const BlenderSplit& split) {
  std::vector<torch::Tensor> origins, directions;
  for (const auto& camera : split.cameras) {
    const RayBundle rays = get_rays_for_image(camera);
    origins.push_back(rays.origins.to(torch::kFloat));
    directions.push_back(rays.directions.to(torch::kFloat));
  }
  return {torch::cat(origins), torch::cat(directions)};
}

}  // namespace vc3d::rendering::nerf
