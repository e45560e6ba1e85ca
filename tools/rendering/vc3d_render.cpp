// vc3d-render: the course's Problem 1 on SDF scenes. `type: render` configs (box.yaml, sphere.yaml)
// write grid_vis.png, ray_vis.png, point_vis.png, depth_vis.png and render_cube.gif; `type: train`
// configs (train_box.yaml, train_sphere.yaml) fit the SDF's parameters to posed images first.
#include <array>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <torch/types.h>
#include <torch/utils.h>

#include "progress.h"
#include "tool_main.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/rendering.h"

namespace fs = std::filesystem;
namespace vr = vc3d::rendering;
using vc3d::tools::Config;
using vc3d::tools::UsageError;

namespace {

template <std::size_t N>
std::array<double, N> get_array(Config& config, const std::string& key) {
  const auto values = config.get<std::vector<double>>(key);
  if (values.size() != N) {
    throw UsageError(config.source() + ": key '" + key + "' needs " + std::to_string(N) +
                     " numbers, got " + std::to_string(values.size()));
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = values[i];
  return out;
}

void require_value(Config& config, const std::string& key, const std::string& expected) {
  const auto value = config.get<std::string>(key);
  if (value != expected) {
    throw UsageError(config.source() + ": key '" + key + "' is '" + value + "', only '" + expected +
                     "' is supported");
  }
}

// Reads `<key>.val` as a number array and `<key>.opt`; returns opt.
template <std::size_t N>
std::pair<std::array<double, N>, bool> get_param(Config& config, const std::string& key) {
  auto value = get_array<N>(config, key + ".val");
  return {value, config.get<bool>(key + ".opt", false)};
}

std::pair<double, bool> get_scalar_param(Config& config, const std::string& key) {
  return {config.get<double>(key + ".val"), config.get<bool>(key + ".opt", false)};
}

// The scene of `implicit_function`: the SDF shape and its volume, parameters frozen unless opt.
std::shared_ptr<vr::SdfVolume> make_scene(Config& config) {
  require_value(config, "implicit_function.type", "sdf_volume");
  const std::string kind = config.get<std::string>("implicit_function.sdf.type");
  const auto [center, center_opt] = get_param<3>(config, "implicit_function.sdf.center");
  std::shared_ptr<vr::SdfShape> shape;
  if (kind == "box") {
    const auto [sides, sides_opt] = get_param<3>(config, "implicit_function.sdf.side_lengths");
    auto box = std::make_shared<vr::BoxSdf>(center, sides);
    box->side_lengths_.requires_grad_(sides_opt);
    shape = box;
  } else if (kind == "sphere") {
    const auto [radius, radius_opt] = get_scalar_param(config, "implicit_function.sdf.radius");
    auto sphere = std::make_shared<vr::SphereSdf>(center, radius);
    sphere->radius_.requires_grad_(radius_opt);
    shape = sphere;
  } else if (kind == "torus") {
    const auto [radii, radii_opt] = get_param<2>(config, "implicit_function.sdf.radii");
    auto torus = std::make_shared<vr::TorusSdf>(center, radii);
    torus->radii_.requires_grad_(radii_opt);
    shape = torus;
  } else {
    throw UsageError(config.source() + ": implicit_function.sdf.type '" + kind +
                     "' is not one of box, sphere, torus");
  }
  shape->named_parameters()["center"].requires_grad_(center_opt);
  vr::SdfVolumeOptions options;
  options.rainbow = config.get<bool>("implicit_function.feature.rainbow", false);
  const auto [feature, feature_opt] = get_param<3>(config, "implicit_function.feature");
  options.feature = feature;
  const auto [alpha, alpha_opt] = get_scalar_param(config, "implicit_function.alpha");
  const auto [beta, beta_opt] = get_scalar_param(config, "implicit_function.beta");
  if (alpha_opt || beta_opt) {
    throw UsageError(config.source() + ": optimising alpha or beta is not supported (opt: True)");
  }
  options.alpha = alpha;
  options.beta = beta;
  auto volume = std::make_shared<vr::SdfVolume>(shape, options);
  volume->feature_.requires_grad_(feature_opt);
  return volume;
}

vr::StratifiedSampler make_sampler(Config& config) {
  require_value(config, "sampler.type", "stratified");
  return vr::StratifiedSampler(config.get<std::int64_t>("sampler.n_pts_per_ray"),
                               config.get<double>("sampler.min_depth"),
                               config.get<double>("sampler.max_depth"));
}

vr::ImageSize get_image_size(Config& config) {
  const auto size = get_array<2>(config, "data.image_size");  // the course writes [W, H]
  if (size[0] < 1 || size[1] < 1 || size[0] > 8192 || size[1] > 8192 ||
      size[0] != std::floor(size[0]) || size[1] != std::floor(size[1])) {
    throw UsageError(config.source() + ": data.image_size must be two integers in [1, 8192]");
  }
  return {std::int64_t(size[0]), std::int64_t(size[1])};
}

// Finds a target image named in a config: as given, beside the config, or in data/.
fs::path resolve_input(const std::string& name, const vc3d::tools::CommonOptions& opts) {
  std::vector<fs::path> candidates{fs::path(name)};
  if (!opts.config_path.empty()) candidates.push_back(opts.config_path.parent_path() / name);
  candidates.push_back(vc3d::tools::data_path(name));
  const std::string prefix = "data/";
  if (name.rfind(prefix, 0) == 0) candidates.push_back(vc3d::tools::data_path(name.substr(prefix.size())));
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c)) return c;
  }
  throw UsageError("image '" + name + "' not found (looked beside the config and in data/)");
}

std::string json_array(const torch::Tensor& t) {
  const torch::Tensor d = t.detach().to(torch::kDouble).flatten();
  std::ostringstream s;
  s << std::setprecision(6) << "[";
  for (std::int64_t i = 0; i < d.numel(); ++i) s << (i ? ", " : "") << d[i].item<double>();
  s << "]";
  return s.str();
}

// Problem 1's pictures of camera 0 and the 20-view orbit GIF.
void write_pictures(vr::SdfVolume& scene, const vr::StratifiedSampler& sampler,
                    const vr::RenderOptions& render_options, vr::ImageSize size, int n_views,
                    const fs::path& out_dir) {
  torch::NoGradGuard no_grad;
  vr::OrbitOptions orbit;
  orbit.n_views = n_views;
  orbit.image_size = size;
  const auto cameras = vr::orbit_cameras(orbit);
  const auto& cam0 = cameras.front();
  const auto H = size.height, W = size.width;

  // grid_vis: (xy + 1) / 2.001 as red/green, blue 0.
  const torch::Tensor xy = vr::get_pixels_from_image(size, cam0);
  const torch::Tensor grid = ((xy + 1.0) / 2.001).reshape({H, W, 2});
  vr::write_png(out_dir / "grid_vis.png", torch::cat({grid, torch::zeros({H, W, 1})}, -1));

  // ray_vis: |direction| of camera 0's unit world-space rays.
  const vr::RayBundle rays = vr::get_rays_from_pixels(xy, size, cam0);
  vr::write_png(out_dir / "ray_vis.png", rays.directions.abs().reshape({H, W, 3}));

  // point_vis: camera 0's sample points seen from the course's side view (PyTorch3D
  // look_at_view_transform(dist 10, elev 10, azim 90), 60-degree FoV), light blue on black.
  const vr::RayBundle sampled = sampler.sample(rays);
  const double elev = 10.0 * M_PI / 180.0, azim = 90.0 * M_PI / 180.0, dist = 10.0;
  const std::array<double, 3> eye{dist * std::cos(elev) * std::sin(azim), dist * std::sin(elev),
                                  dist * std::cos(elev) * std::cos(azim)};
  const vr::PerspectiveCamera side =
      vr::look_at(eye, {0, 0, 0}, {0, 1, 0}, 1.0 / std::tan(M_PI / 6.0), {256, 256});
  const torch::Tensor colour = torch::tensor({0.7, 0.7, 1.0}) * 0.5;
  vr::write_png(out_dir / "point_vis.png",
                vr::splat_points(sampled.sample_points.reshape({-1, 3}), colour, side));

  // Orbit: colour frames for the GIF; camera 0's depth for depth_vis (normalised by its maximum).
  vc3d::tools::Progress progress("render", cameras.size());
  std::vector<torch::Tensor> frames;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const vr::RenderOutput out = vr::render(scene, sampler, cameras[i], render_options);
    frames.push_back(out.color);
    if (i == 0) {
      const double max_depth = out.depth.max().item<double>();
      const torch::Tensor depth = max_depth > 0 ? out.depth / max_depth : out.depth;
      vr::write_png(out_dir / "depth_vis.png", depth);
    }
    progress.update(i + 1);
  }
  progress.finish();
  vr::write_gif(out_dir / "render_cube.gif", frames);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-render: volume-render an SDF scene (course Problem 1), or fit one to views"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts);
  bool resume = false;
  app.add_flag("--resume", resume,
               "Continue an interrupted fit (type: train) from <output-dir>/checkpoint.pt");
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    const int threads = vc3d::tools::configure_threads(opts.threads);
    Config config = vc3d::tools::load_config(opts);
    const auto seed = config.get<std::int64_t>("seed", 1);
    const std::string type = config.get<std::string>("type");
    if (type != "render" && type != "train") {
      throw UsageError(config.source() + ": type '" + type + "' is not 'render' or 'train'");
    }
    const vr::ImageSize size = get_image_size(config);
    require_value(config, "renderer.type", "volume");
    vr::RenderOptions render_options;
    render_options.chunk_size = config.get<std::int64_t>("renderer.chunk_size");
    if (render_options.chunk_size <= 0) {
      throw UsageError(config.source() + ": renderer.chunk_size must be positive");
    }
    render_options.white_background = config.get<bool>("renderer.white_background", false);
    const vr::StratifiedSampler sampler = make_sampler(config);
    auto scene = make_scene(config);
    const int n_views = config.get<int>("output.n_views", 20);
    if (n_views < 1 || n_views > 1000) throw UsageError("output.n_views must lie in [1, 1000]");

    vr::FitViewsOptions fit;
    std::vector<vr::PosedImage> views;
    if (type == "train") {
      fit.num_epochs = config.get<std::int64_t>("training.num_epochs");
      fit.batch_size = config.get<std::int64_t>("training.batch_size");
      fit.lr = config.get<double>("training.lr");
      fit.seed = std::uint64_t(seed);
      fit.render = render_options;
      const YAML::Node cams = config.get<YAML::Node>("data.cameras");
      if (!cams.IsMap() || cams.size() == 0) throw UsageError("data.cameras must map names to cameras");
      std::vector<std::string> names;
      for (const auto& kv : cams) names.push_back(kv.first.as<std::string>());
      for (const auto& name : names) {
        const std::string key = "data.cameras." + name;
        const double focal = config.get<double>(key + ".focal");
        const auto eye = get_array<3>(config, key + ".eye");
        const auto pp = get_array<2>(config, key + ".principal_point");
        const auto at = get_array<3>(config, key + ".scene_center");
        const auto up = get_array<3>(config, key + ".up");
        vr::PosedImage view;
        view.camera = vr::look_at(eye, at, up, focal, size);
        view.camera.principal_point = pp;
        if (config.has(key + ".image")) {
          const fs::path path = resolve_input(config.get<std::string>(key + ".image"), opts);
          torch::Tensor image = vr::read_image(path);
          if (image.size(2) < 3) throw UsageError("image '" + path.string() + "' is not RGB");
          view.image = image.narrow(2, 0, 3).contiguous();
          if (view.image.size(0) != size.height || view.image.size(1) != size.width) {
            throw UsageError("image '" + path.string() + "' is not " + std::to_string(size.width) +
                             "x" + std::to_string(size.height));
          }
        }
        views.push_back(view);
      }
    }
    config.check_all_used();
    fit.checkpoint = opts.output_dir / "checkpoint.pt";
    fit.resume = resume;
    if (resume && type != "train") throw UsageError("--resume: only a fit (type: train) resumes");
    if (resume && !fs::is_regular_file(fit.checkpoint))
      throw UsageError("--resume: no checkpoint at " + fit.checkpoint.string());
    vc3d::tools::RunStart start;
    start.resume = resume;
    if (type == "train") start.resume_hint = "--resume to continue its fit";
    vc3d::tools::begin_run(opts, config, start);
    torch::manual_seed(std::uint64_t(seed));

    std::ostringstream report;
    report << "{\n  \"threads\": " << threads;
    if (type == "train") {
      // Fitting needs a target image for every camera (train_sphere.yaml names none).
      for (const auto& v : views) {
        if (!v.image.defined()) {
          throw UsageError("type 'train' needs an image for every camera in data.cameras");
        }
      }
      // Progress counts from the end of the first epoch run (a resumed fit's first is not 0).
      std::optional<vc3d::tools::Progress> progress;
      double loss = 0;
      try {
        loss = vr::fit_views(*scene, sampler, views, fit, [&](std::int64_t e, double l) {
          if (!progress) {
            progress.emplace("fit", std::size_t(fit.num_epochs), std::size_t(e + 1));
            return;
          }
          std::ostringstream msg;
          msg << "loss " << std::setprecision(4) << l;
          progress->update(std::size_t(e + 1), msg.str());
        });
      } catch (const vc3d::Interrupted& e) {
        throw vc3d::tools::interrupted_with_checkpoint(e.what(), fit.checkpoint);
      }
      if (progress) progress->finish();
      fs::remove(fit.checkpoint);  // the fit is complete: nothing left to resume
      report << ",\n  \"final_loss\": " << std::setprecision(6) << loss;
      for (const auto& kv : scene->named_parameters()) {
        report << ",\n  \"" << kv.key() << "\": " << json_array(kv.value());
      }
    }
    report << "\n}\n";
    write_pictures(*scene, sampler, render_options, size, n_views, opts.output_dir);
    vc3d::write_text_atomically(opts.output_dir / "scene.json", report.str());
    return 0;
  });
}
