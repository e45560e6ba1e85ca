#pragma once
// A tiny Blender-format dataset made with the project's own renderer (a rainbow box SDF rendered
// by vc3d::rendering::render from cameras on a sphere), written as RGBA PNGs + transforms JSON.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include <torch/utils.h>

#include "test_files.h"
#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/sampler.h"
#include "vc3d/rendering/sdf_scene.h"
#include "vc3d/rendering/volume_renderer.h"

namespace vc3d::testing {

/// Camera-to-world (Blender / OpenGL axes: +X right, +Y up, looking down -Z) of a camera at
/// `eye` looking at `at`, its up axis as close to `up` as it can be.
inline torch::Tensor look_at_pose(const std::array<double, 3>& eye, const std::array<double, 3>& at,
                                  const std::array<double, 3>& up) {
  const auto e = torch::tensor({eye[0], eye[1], eye[2]}, torch::kDouble);
  auto back = e - torch::tensor({at[0], at[1], at[2]}, torch::kDouble);  // camera +Z points away from the target
  back = back / back.norm();
  auto right = torch::cross(torch::tensor({up[0], up[1], up[2]}, torch::kDouble), back, 0);
  right = right / right.norm();
  const auto camera_up = torch::cross(back, right, 0);
  auto m = torch::eye(4, torch::kDouble);
  m.narrow(0, 0, 3).select(1, 0).copy_(right);
  m.narrow(0, 0, 3).select(1, 1).copy_(camera_up);
  m.narrow(0, 0, 3).select(1, 2).copy_(back);
  m.narrow(0, 0, 3).select(1, 3).copy_(e);
  return m;
}

/// Camera-to-world (Blender axes) of a camera at `eye` looking at the origin, +Z up.
inline torch::Tensor blender_look_at(const std::array<double, 3>& eye) {
  return look_at_pose(eye, {0, 0, 0}, {0, 0, 1});
}

/// Writes `n_views` views of size x size of a rainbow box to <root>/<split>/r_<i>.png and
/// <root>/transforms_<split>.json, cameras at radius 4 around the origin.
inline void write_box_fixture(const std::filesystem::path& root, const std::string& split,
                              int n_views, int size, double phase = 0.0) {
  namespace vr = vc3d::rendering;
  torch::NoGradGuard no_grad;
  const double angle_x = 0.69;
  auto shape = std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0},
                                            std::array<double, 3>{1.0, 0.8, 0.6});
  vr::SdfVolume volume(shape);
  vr::StratifiedSampler sampler(96, 2.0, 6.0);
  nlohmann::json doc;
  doc["camera_angle_x"] = angle_x;
  doc["frames"] = nlohmann::json::array();
  std::filesystem::create_directories(root / split);
  for (int i = 0; i < n_views; ++i) {
    const double theta = phase + 2 * M_PI * i / n_views;
    const double elev = 0.3 + 0.4 * (i % 2);
    const std::array<double, 3> eye = {4 * std::cos(theta) * std::cos(elev),
                                       4 * std::sin(theta) * std::cos(elev), 4 * std::sin(elev)};
    const auto c2w = blender_look_at(eye);
    const auto camera = vr::camera_from_blender(c2w.to(torch::kFloat), angle_x, vr::ImageSize{size, size});
    const auto out = vr::render(volume, sampler, camera);
    // Rendered on black, the colour is premultiplied by the opacity: divide it out for RGBA.
    const auto alpha = out.opacity.unsqueeze(-1);
    const auto rgba = torch::cat({(out.color / alpha.clamp_min(1e-6)).clamp(0, 1), alpha}, -1);
    const std::string name = "r_" + std::to_string(i);
    vr::write_png(root / split / (name + ".png"), rgba);
    nlohmann::json frame;
    frame["file_path"] = "./" + split + "/" + name;
    std::vector<std::vector<double>> m(4, std::vector<double>(4));
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[r][c] = c2w[r][c].item<double>();
    frame["transform_matrix"] = m;
    doc["frames"].push_back(frame);
  }
  std::ofstream(root / ("transforms_" + split + ".json")) << doc.dump(1);
}

}  // namespace vc3d::testing
