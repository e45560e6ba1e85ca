// vc3d-nerf: trains, evaluates and renders NeRFs on Blender, nerfstudio and COLMAP captures, and
// meshes their density (docs/nerf.md).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data_parallel_tool.h"
#include "density_mesh.h"
#include "nerf_recipe.h"
#include "progress.h"
#include "tool_main.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/image_metrics.h"

namespace fs = std::filesystem;
namespace rn = vc3d::rendering::nerf;
namespace vr = vc3d::rendering;
using vc3d::tools::UsageError;
using vc3d::tools::nerf::NerfRecipe;

namespace {

std::string format(double v, int digits = 2) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// The field and grid of `recipe`, loaded from --checkpoint or the shipped weights.
struct LoadedModel {
  std::shared_ptr<rn::RadianceField> field;
  std::optional<rn::OccupancyGrid> grid;
  fs::path weights;
  std::int64_t steps = 0;
  rn::SceneTransform scene;  // the capture-to-field transform training saved
};

// Renders one camera's image with the model (rgb (H, W, 3), depth and opacity (H, W)), adding
// its samples to `samples` and, when given, those beyond the foreground to `beyond`.
rn::NerfRenderResult render_full(LoadedModel& m, const NerfRecipe& recipe, const vr::PerspectiveCamera& camera,
                                 std::int64_t& samples, std::int64_t* beyond = nullptr) {
  auto r = rn::render_image(*m.field, camera, recipe.sampler, m.grid ? &*m.grid : nullptr,
                            vc3d::tools::nerf::background_tensor(recipe), recipe.loop.render_chunk);
  samples += r.n_samples + r.n_density_samples;
  if (beyond) *beyond += r.n_samples_beyond;
  return r;
}

torch::Tensor render_view(LoadedModel& m, const NerfRecipe& recipe, const vr::PerspectiveCamera& camera,
                          std::int64_t& samples, std::int64_t* beyond = nullptr) {
  return render_full(m, recipe, camera, samples, beyond).rgb;
}

// Depth maps (H, W) of one path as grey frames (H, W, 3): near bright, far and empty dark, the
// scale the 99th percentile of the whole path's depths where something is hit.
std::vector<torch::Tensor> depth_frames(const std::vector<torch::Tensor>& depth,
                                        const std::vector<torch::Tensor>& opacity) {
  std::vector<torch::Tensor> hit;
  for (std::size_t i = 0; i < depth.size(); ++i) hit.push_back(depth[i].masked_select(opacity[i] > 0.5));
  const auto all = torch::cat(hit);
  const double far = all.numel() > 0 ? torch::quantile(all.to(torch::kDouble), 0.99).item<double>() : 1.0;
  std::vector<torch::Tensor> frames;
  for (std::size_t i = 0; i < depth.size(); ++i) {
    const auto v = ((1 - depth[i] / std::max(far, 1e-6)).clamp(0, 1) * opacity[i]).unsqueeze(2);
    frames.push_back(v.expand({-1, -1, 3}).contiguous());
  }
  return frames;
}

// --checkpoint, or the shipped weights the config names.
fs::path weights_path(const NerfRecipe& recipe, const fs::path& checkpoint) {
  if (!checkpoint.empty()) return checkpoint;
  if (recipe.shipped_weights.empty())
    throw UsageError("no --checkpoint given and the config names no render.weights");
  return vc3d::tools::data_path(recipe.shipped_weights);
}

LoadedModel load_model(const NerfRecipe& recipe, const fs::path& checkpoint) {
  LoadedModel m;
  m.field = rn::make_field(recipe.field);
  if (recipe.occupancy) m.grid.emplace(*recipe.occupancy);
  m.weights = weights_path(recipe, checkpoint);
  m.steps = rn::load_field_checkpoint(m.weights, *m.field, m.grid ? &*m.grid : nullptr, &m.scene);
  m.field->eval();
  return m;
}

// The training split of the capture `data` in the frame the model of `checkpoint` (or the
// shipped weights) was trained in, with the recipe's scene model fitted to it as training did;
// `model` receives the model chosen.
rn::CaptureSplit fit_recipe_to_capture(NerfRecipe& recipe, const fs::path& data, const fs::path& checkpoint,
                                       rn::SceneModel& model) {
  const rn::SceneTransform scene = rn::checkpoint_scene_transform(weights_path(recipe, checkpoint));
  rn::CaptureSplit train = rn::load_capture_split(data, "train", vc3d::tools::nerf::capture_options(recipe, 0, scene));
  model = vc3d::tools::nerf::apply_scene_model(recipe, train);
  return train;
}

// The kept entries of the train_log.json of a run resumed at `step` (later ones are trained
// again). Throws vc3d::InputError naming the file when it is not a JSON array of log entries.
nlohmann::json read_train_log(const fs::path& path, std::int64_t step) {
  nlohmann::json kept = nlohmann::json::array();
  if (!fs::exists(path)) return kept;
  try {
    std::ifstream in(path);
    const nlohmann::json log = nlohmann::json::parse(in);
    if (!log.is_array()) throw std::runtime_error("not a JSON array");
    for (const auto& e : log)
      if (e.contains("step") && e["step"].get<std::int64_t>() <= step) kept.push_back(e);
  } catch (const std::exception& e) {
    throw vc3d::InputError(path.string() + ": corrupt training log (" +
                           std::string(e.what()).substr(0, 120) +
                           "); fix or remove it to resume");
  }
  return kept;
}

int run_train(const vc3d::tools::CommonOptions& opts, const fs::path& data, bool resume,
              double max_minutes_flag, const vc3d::tools::DataParallelOptions& parallel) {
  vc3d::tools::configure_threads(opts.threads);
  auto config = vc3d::tools::load_config(opts);
  NerfRecipe recipe = vc3d::tools::nerf::read_recipe(config);
  config.check_all_used();
  if (max_minutes_flag > 0) recipe.loop.max_minutes = max_minutes_flag;
  // A step or a validation render that cannot fit is refused before any data is read.
  vc3d::tools::nerf::require_training_memory(recipe);
  // Data-parallel ranks (a world of one without launch variables): every rank trains, rank 0
  // alone writes the run folder.
  vc3d::learning::ProcessGroup group = vc3d::tools::join_process_group(parallel);
  const bool root = group.is_root();
  recipe.train.rank = group.rank();
  recipe.train.world_size = group.world_size();
  recipe.loop.write_checkpoints = root;
  const fs::path last = opts.output_dir / "checkpoint.pt";
  if (resume && !fs::exists(last)) throw UsageError("--resume: no checkpoint at " + last.string());

  // Every input is read and checked before the run folder is claimed.
  std::cerr << "vc3d-nerf train: loading " << data << "\n";
  // The field's frame: the checkpoint's when resuming (the one training saw), else fitted on
  // the capture (the identity for Blender data unless data.normalization says otherwise).
  namespace vn = vc3d::tools::nerf;
  const rn::SceneTransform scene = resume ? rn::checkpoint_scene_transform(last)
                                          : rn::capture_scene_transform(data, vn::capture_options(recipe, 0));
  const rn::CaptureSplit capture =
      rn::load_capture_split(data, "train", vn::capture_options(recipe, recipe.data.max_views, scene));
  const rn::BlenderSplit& train = capture.views;
  const rn::SceneModel scene_model = vn::apply_scene_model(recipe, capture);
  std::optional<rn::BlenderSplit> val;
  if (recipe.n_val_views > 0)
    val = rn::load_capture_split(data, "test", vn::capture_options(recipe, recipe.n_val_views, scene)).views;
  auto [origins, directions] = rn::split_rays(train);
  torch::manual_seed(recipe.seed);
  const std::int64_t pixels_per_view = std::int64_t(train.width) * train.height;
  const torch::Tensor image_index =
      torch::arange(train.images.size(0), torch::kLong).repeat_interleave(pixels_per_view);
  rn::NerfTrainer trainer(rn::make_field(recipe.field), recipe.sampler, recipe.occupancy,
                          recipe.train, train.images.reshape({-1, 3}), origins, directions,
                          vc3d::tools::nerf::background_tensor(recipe), image_index);
  trainer.set_scene_transform(scene);
  const fs::path log_path = opts.output_dir / "train_log.json";
  nlohmann::json log = nlohmann::json::array();
  if (resume) {
    trainer.load_checkpoint(last);  // vc3d::InputError when corrupt: exit 2
    log = read_train_log(log_path, trainer.steps_done());
  }
  vc3d::tools::RunStart start;
  start.resume = resume;
  start.resume_hint = "--resume to continue its training";
  if (root) vc3d::tools::begin_run(opts, config, start);
  if (group.distributed()) {
    std::cerr << "vc3d-nerf train: rank " << group.rank() << " of " << group.world_size() << ", "
              << recipe.train.batch_size / group.world_size() << " of " << recipe.train.batch_size
              << " rays per step\n";
  }
  // Identical state on every rank: rank 0's at the start and on resume (broadcast), the
  // gradients averaged, the occupancy grid's refresh shared (each rank evaluates its part of
  // the cells, the densities summed), one stop decision.
  rn::TrainingHooks hooks;
  if (group.distributed()) {
    hooks.synchronize = [&](std::vector<torch::Tensor>& t) { group.broadcast(t, 0); };
    hooks.any = [&](bool stop) { return group.any(stop); };
    trainer.set_step_hooks({[&](const std::vector<torch::Tensor>& p) { group.average_gradients(p); },
                            [&](torch::Tensor& d) { group.all_reduce(d, vc3d::learning::ReduceOp::sum); }});
  }
  if (!root) {
    const rn::TrainingSummary summary =
        rn::run_training(trainer, opts.output_dir, recipe.loop, val ? &*val : nullptr, hooks);
    group.barrier();
    if (summary.interrupted)
      throw vc3d::tools::interrupted_with_checkpoint("step " + std::to_string(summary.steps), last);
    return 0;
  }
  if (resume) {
    std::cerr << "vc3d-nerf train: resumed at step " << trainer.steps_done() << " ("
              << format(trainer.elapsed_seconds(), 1) << " s trained)\n";
  }
  std::cerr << "vc3d-nerf train: " << to_string(capture.layout) << " capture"
            << (capture.forward_facing ? " (forward-facing)" : "") << ", scene model " << rn::to_string(scene_model)
            << ", scene centre (" << scene.centre[0] << ", " << scene.centre[1] << ", " << scene.centre[2]
            << ") scale " << scene.scale << "\n";
  std::cerr << "vc3d-nerf train: " << trainer.field().describe() << ", " << train.images.size(0)
            << " views " << train.width << "x" << train.height << ", sampler "
            << to_string(recipe.sampler.type) << ", appearance " << rn::to_string(recipe.train.appearance)
            << (recipe.train.samples_per_step > 0
                    ? ", " + std::to_string(recipe.train.samples_per_step) + " samples a step"
                    : ", " + std::to_string(recipe.train.batch_size) + " rays a step")
            << ", " << torch::get_num_threads() << " threads\n";
  vc3d::tools::Progress progress("train", static_cast<std::size_t>(recipe.train.max_steps),
                                 static_cast<std::size_t>(trainer.steps_done()));
  hooks.on_progress = [&](const rn::TrainingProgress& p) {
    const double psnr = -10 * std::log10(p.loss);
    nlohmann::json entry = {{"step", p.step},
                            {"elapsed_s", p.elapsed_s},
                            {"loss", p.loss},
                            {"psnr", psnr},
                            {"lr", p.lr},
                            {"samples_per_ray", p.samples_per_ray},
                            {"rays_per_step", p.rays_per_step},
                            {"samples_beyond_per_ray", p.samples_beyond_per_ray},
                            {"density_samples_per_ray", p.density_samples_per_ray}};
    if (p.occupancy) entry["occupancy"] = *p.occupancy;
    std::string msg = "loss " + format(p.loss, 5) + " psnr " + format(psnr) + " samples/ray " +
                      format(p.samples_per_ray, 1) + " t " + format(p.elapsed_s, 0) + "s";
    if (p.val_psnr) {
      entry["val_psnr"] = *p.val_psnr;
      msg += " val_psnr " + format(*p.val_psnr);
    }
    progress.update(static_cast<std::size_t>(p.step), msg);
    log.push_back(entry);
  };
  hooks.on_checkpoint = [&](const fs::path&) {
    vc3d::write_text_atomically(log_path, log.dump(1));
  };
  const rn::TrainingSummary summary =
      rn::run_training(trainer, opts.output_dir, recipe.loop, val ? &*val : nullptr, hooks);
  group.barrier();
  if (summary.interrupted)
    throw vc3d::tools::interrupted_with_checkpoint("step " + std::to_string(summary.steps), last);
  const vc3d::learning::AllReduceStats reduced = group.gradient_totals();
  const double reduce_steps = std::max<double>(1, double(group.gradient_steps()));
  log.push_back({{"summary",
                  {{"steps", summary.steps},
                   {"elapsed_s", summary.elapsed_s},
                   {"final_val_psnr", summary.final_val_psnr},
                   {"threads", torch::get_num_threads()},
                   {"ranks", group.world_size()},
                   {"allreduce_bytes_per_step", double(reduced.bytes) / reduce_steps},
                   {"allreduce_ms_per_step", 1e3 * reduced.seconds / reduce_steps},
                   {"steps_run", summary.steps_run},
                   {"step_seconds", summary.step_seconds},
                   {"grid_update_seconds", summary.grid_seconds},
                   {"gradient_sync_seconds", summary.sync_seconds},
                   {"field", trainer.field().describe()}}}});
  vc3d::write_text_atomically(log_path, log.dump(1));
  trainer.save_weights(opts.output_dir / "weights.pt");
  progress.finish("done: " + std::to_string(summary.steps) + " steps in " +
                  format(summary.elapsed_s, 0) + " s, val psnr " + format(summary.final_val_psnr));
  return 0;
}

int run_evaluate(const vc3d::tools::CommonOptions& opts, const fs::path& data,
                 const fs::path& checkpoint, int max_views) {
  vc3d::tools::configure_threads(opts.threads);
  auto config = vc3d::tools::load_config(opts);
  NerfRecipe recipe = vc3d::tools::nerf::read_recipe(config);
  config.check_all_used();
  if (recipe.scene_model != rn::SceneModel::box) {
    rn::SceneModel model;
    fit_recipe_to_capture(recipe, data, checkpoint, model);
  }
  LoadedModel model = load_model(recipe, checkpoint);
  // Per-image colour maps, when the model was trained with them: a test view has none, so the
  // mean of the training maps renders it (the headline figures); the same renders without a map,
  // and every model (with maps or not) scored on the right half of each view after fitting a
  // map to its left half (fit_appearance), are reported beside them (docs/nerf.md,
  // "Appearance").
  const torch::Tensor maps = rn::checkpoint_appearance(model.weights);
  const torch::Tensor mean_map = maps.defined() ? rn::mean_appearance(maps) : torch::Tensor();
  const rn::BlenderSplit test =
      rn::load_capture_split(data, "test", vc3d::tools::nerf::capture_options(recipe, max_views, model.scene)).views;
  vc3d::tools::nerf::require_render_memory(recipe, std::int64_t(test.width) * test.height);
  vc3d::tools::begin_run(opts, config);
  const std::int64_t V = test.images.size(0);
  vc3d::tools::Progress progress("evaluate", static_cast<std::size_t>(V));
  nlohmann::json views = nlohmann::json::array();
  double psnr_sum = 0, ssim_sum = 0, raw_sum = 0, half_fit_sum = 0, half_sum = 0;
  std::int64_t samples = 0, samples_beyond = 0;
  std::vector<torch::Tensor> top, bottom;
  double seconds = 0;  // rendering only, not the metrics
  for (std::int64_t v = 0; v < V; ++v) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto raw = render_view(model, recipe, test.cameras[v], samples, &samples_beyond);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto& truth = test.images[v];
    const rn::AppearanceScores score = rn::score_view(raw, truth, mean_map);
    const auto image = mean_map.defined() ? rn::apply_appearance(raw, mean_map) : raw;
    const double p = score.psnr, s = score.ssim;
    psnr_sum += p;
    ssim_sum += s;
    half_fit_sum += score.psnr_right_half_fit_left;
    half_sum += score.psnr_right_half;
    nlohmann::json view = {{"file", test.files[v].filename().string()}, {"psnr", p}, {"ssim", s},
                           {"psnr_right_half", score.psnr_right_half},
                           {"psnr_right_half_fit_left", score.psnr_right_half_fit_left}};
    if (maps.defined()) {
      raw_sum += score.psnr_no_map;
      view["psnr_no_map"] = score.psnr_no_map;
    }
    views.push_back(view);
    if (v < recipe.grid_views) {
      top.push_back(test.images[v]);
      bottom.push_back(image);
    }
    progress.update(static_cast<std::size_t>(v + 1), "psnr " + format(psnr_sum / (v + 1)));
  }
  const double rays = double(V) * test.width * test.height;
  nlohmann::json metrics = {{"psnr_mean", psnr_sum / V},
                            {"ssim_mean", ssim_sum / V},
                            {"n_views", V},
                            {"image_size", {test.width, test.height}},
                            {"weights", model.weights.string()},
                            {"weights_steps", model.steps},
                            {"field", model.field->describe()},
                            {"sampler", to_string(recipe.sampler.type)},
                            {"render_seconds", seconds},
                            {"render_rays_per_second", rays / seconds},
                            {"samples_per_ray", double(samples) / rays},
                            {"samples_beyond_per_ray", double(samples_beyond) / rays},
                            {"threads", torch::get_num_threads()},
                            {"appearance",
                             {{"model", maps.defined() ? "affine" : "off"},
                              {"protocol", maps.defined()
                                               ? "psnr_mean/ssim_mean: the mean of the training "
                                                 "images' colour maps; psnr_no_map: no map"
                                               : "no colour maps"},
                              {"half_protocol", "right half of each view, after fitting a colour map "
                                                "to its left half by least squares (fit_appearance)"},
                              {"psnr_right_half_fit_left", half_fit_sum / V},
                              {"psnr_right_half", half_sum / V}}},
                            {"views", views}};
  if (maps.defined()) metrics["appearance"]["psnr_no_map"] = raw_sum / V;
  vc3d::write_text_atomically(opts.output_dir / "metrics.json", metrics.dump(2) + "\n");
  if (!top.empty()) {
    const auto grid = torch::cat({torch::cat(top, 1), torch::cat(bottom, 1)}, 0);
    vr::write_png(opts.output_dir / "test_grid.png", grid);
  }
  progress.finish("mean psnr " + format(psnr_sum / V) + " dB, ssim " + format(ssim_sum / V, 4) +
                  "; right halves " + format(half_sum / V) + " dB, " + format(half_fit_sum / V) +
                  " dB with a map fitted to the left halves");
  std::cout << metrics.dump(2) << "\n";
  return 0;
}

// A command that reads weights and no data: threads set, recipe read and checked, the model
// loaded (and, for `render`, the memory of an orbit frame checked), then the run folder claimed.
std::pair<NerfRecipe, LoadedModel> start_model_run(const vc3d::tools::CommonOptions& opts,
                                                   const fs::path& checkpoint, bool render = false) {
  vc3d::tools::configure_threads(opts.threads);
  auto config = vc3d::tools::load_config(opts);
  NerfRecipe recipe = vc3d::tools::nerf::read_recipe(config);
  config.check_all_used();
  if (render) vc3d::tools::nerf::require_render_memory(recipe, std::int64_t(recipe.data.width) * recipe.data.height);
  LoadedModel model = load_model(recipe, checkpoint);
  vc3d::tools::begin_run(opts, config);
  return {std::move(recipe), std::move(model)};
}

// The cameras of a capture's render path (camera_paths.h) in the field's frame, at the size and
// with the intrinsics of its first training view.
std::vector<vr::PerspectiveCamera> capture_path(const rn::CaptureSplit& train, rn::CameraPath path, int n_frames) {
  const torch::Tensor c2w = train.views.camera_to_world.to(torch::kDouble);
  torch::Tensor poses;
  if (path == rn::CameraPath::interpolate) {
    if (c2w.size(0) < 2) throw UsageError("--path interpolate needs at least 2 training cameras");
    poses = rn::interpolate_poses(c2w, n_frames);
  } else if (path == rn::CameraPath::spiral) {
    poses = rn::spiral_poses(c2w, n_frames, train.near, train.far);
  } else {
    // About the cameras' up axis through the field's origin, at their median radius and height.
    const auto up = rn::estimate_up(c2w);
    const auto u = torch::tensor({up[0], up[1], up[2]}, torch::kDouble);
    const auto centres = c2w.narrow(1, 0, 3).select(2, 3);
    const auto height = centres.mv(u);
    const auto radius = (centres - height.unsqueeze(1) * u.unsqueeze(0)).norm(2, 1);
    poses = rn::orbit_poses(up, radius.median().item<double>(), height.median().item<double>(), n_frames);
  }
  std::vector<vr::PerspectiveCamera> cameras;
  for (std::int64_t k = 0; k < poses.size(0); ++k)
    cameras.push_back(rn::camera_from_pixels(poses[k].to(torch::kFloat), train.intrinsics.front()));
  return cameras;
}

int run_render(const vc3d::tools::CommonOptions& opts, const fs::path& checkpoint, int n_views,
               const fs::path& data, const std::string& path_name) {
  std::optional<rn::CameraPath> path;
  if (path_name != "auto") path = rn::parse_camera_path(path_name);  // std::invalid_argument: exit 2
  if (data.empty() && path && *path != rn::CameraPath::orbit)
    throw UsageError("--path " + path_name + " follows a capture's cameras: give its --data");
  std::vector<vr::PerspectiveCamera> cameras;
  NerfRecipe recipe;
  LoadedModel model;
  if (data.empty()) {
    // The course's orbit: radius 4, up +Z, the config's image size.
    std::tie(recipe, model) = start_model_run(opts, checkpoint, /*render=*/true);
    vr::OrbitOptions orbit;
    orbit.n_views = n_views > 0 ? n_views : recipe.orbit_views;
    orbit.radius = recipe.orbit_radius;
    orbit.z_up = true;
    orbit.height = recipe.orbit_height;
    orbit.focal = recipe.orbit_focal;
    orbit.image_size = vr::ImageSize{recipe.data.width, recipe.data.height};
    cameras = vr::orbit_cameras(orbit);
  } else {
    vc3d::tools::configure_threads(opts.threads);
    auto config = vc3d::tools::load_config(opts);
    recipe = vc3d::tools::nerf::read_recipe(config);
    config.check_all_used();
    rn::SceneModel scene_model;
    const rn::CaptureSplit train = fit_recipe_to_capture(recipe, data, checkpoint, scene_model);
    vc3d::tools::nerf::require_render_memory(recipe, std::int64_t(train.views.width) * train.views.height);
    model = load_model(recipe, checkpoint);
    const rn::CameraPath chosen = path ? *path
                                  : train.forward_facing                     ? rn::CameraPath::spiral
                                  : train.layout == rn::CaptureLayout::blender ? rn::CameraPath::orbit
                                                                             : rn::CameraPath::interpolate;
    const int frames = n_views > 0 ? n_views : chosen == rn::CameraPath::orbit ? recipe.orbit_views : 120;
    cameras = capture_path(train, chosen, frames);
    vc3d::tools::begin_run(opts, config);
    std::cerr << "vc3d-nerf render: " << rn::to_string(chosen) << " path, " << cameras.size() << " frames "
              << train.views.width << "x" << train.views.height << "\n";
  }
  // Views of a model with colour maps take the training maps' mean.
  const torch::Tensor maps = rn::checkpoint_appearance(model.weights);
  const torch::Tensor mean_map = maps.defined() ? rn::mean_appearance(maps) : torch::Tensor();
  vc3d::tools::Progress progress("render", cameras.size());
  std::vector<torch::Tensor> frames, depth, opacity;
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t samples = 0;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    auto r = render_full(model, recipe, cameras[i], samples);
    if (mean_map.defined())
      r.rgb = rn::apply_appearance(r.rgb, mean_map).clamp(0, 1);
    frames.push_back(r.rgb);
    depth.push_back(r.depth);
    opacity.push_back(r.opacity);
    progress.update(i + 1);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  vr::write_gif(opts.output_dir / "render_nerf.gif", frames);
  vr::write_png(opts.output_dir / "render_nerf_frame0.png", frames.front());
  if (!data.empty()) vr::write_gif(opts.output_dir / "render_depth.gif", depth_frames(depth, opacity));
  const double rays = double(cameras.size()) * cameras.front().image_size.width * cameras.front().image_size.height;
  progress.finish("wrote " + (opts.output_dir / "render_nerf.gif").string() + " (" +
                  format(rays / seconds, 0) + " rays/s, " + format(double(samples) / rays, 1) +
                  " samples/ray)");
  return 0;
}

int run_export(const vc3d::tools::CommonOptions& opts, const fs::path& checkpoint,
               const fs::path& output) {
  auto config = vc3d::tools::load_config(opts);
  NerfRecipe recipe = vc3d::tools::nerf::read_recipe(config);
  config.check_all_used();
  if (checkpoint.empty()) throw UsageError("export needs --checkpoint");
  LoadedModel model = load_model(recipe, checkpoint);
  rn::save_field_weights(output, *model.field, model.grid ? &*model.grid : nullptr, model.steps, model.scene);
  std::cerr << "vc3d-nerf export: wrote " << output << " (" << fs::file_size(output) << " bytes)\n";
  return 0;
}

int run_export_mesh(const vc3d::tools::CommonOptions& opts, const fs::path& checkpoint,
                    const vc3d::tools::nerf::DensityMeshOptions& mesh_opts, const fs::path& data) {
  // As start_model_run, with the memory estimate between loading the model (the occupancy grid
  // says which blocks are sampled) and claiming the folder: a refusal writes nothing.
  vc3d::tools::configure_threads(opts.threads);
  auto config = vc3d::tools::load_config(opts);
  NerfRecipe recipe = vc3d::tools::nerf::read_recipe(config);
  config.check_all_used();
  // A capture's scene model is fitted again from its training cameras; only its foreground is
  // meshed: the box itself, the foreground cube [-1, 1]^3 of a contracted scene, or the NDC
  // frustum from the near plane to the far bound, mapped back to the world.
  rn::SceneModel scene_model = rn::SceneModel::box;
  std::array<double, 6> box = recipe.sampler.aabb;
  if (recipe.scene_model != rn::SceneModel::box) {
    if (data.empty())
      throw UsageError("scene.model is " + rn::to_string(recipe.scene_model) +
                       ": give the capture the checkpoint was trained on with --data");
    const rn::CaptureSplit train = fit_recipe_to_capture(recipe, data, checkpoint, scene_model);
    box = recipe.sampler.aabb;
    if (scene_model == rn::SceneModel::unbounded) box = {-1, -1, -1, 1, 1, 1};
    if (scene_model == rn::SceneModel::ndc && train.far > 0)
      box[5] = std::min(box[5], 1 - 2 * recipe.sampler.ndc.near / train.far);
  }
  LoadedModel model = load_model(recipe, checkpoint);
  vc3d::common::require_memory(vc3d::tools::nerf::estimate_density_mesh_memory(
      *model.field, box, model.grid ? &*model.grid : nullptr, mesh_opts));
  vc3d::tools::begin_run(opts, config);
  const auto t0 = std::chrono::steady_clock::now();
  const bool ndc = scene_model == rn::SceneModel::ndc;
  auto m = vc3d::tools::nerf::extract_density_mesh(*model.field, box, model.grid ? &*model.grid : nullptr,
                                                   ndc ? rn::SceneTransform{} : model.scene, mesh_opts);
  if (ndc && m.mesh.vertices.rows() > 0) {
    // NDC -> the field's frame -> the capture's; the NDC map reverses orientation (its Jacobian's
    // determinant is negative), so the triangles are turned back to face outwards.
    const auto v = torch::from_blob(m.mesh.vertices.data(), {m.mesh.vertices.rows(), 3}, torch::kDouble);
    const auto world = rn::to_capture_frame(rn::ndc_to_world(v.clone(), recipe.sampler.ndc), model.scene).contiguous();
    std::copy(world.data_ptr<double>(), world.data_ptr<double>() + world.numel(), m.mesh.vertices.data());
    m.mesh.faces.col(1).swap(m.mesh.faces.col(2));
    m.mesh.normals.resize(0, 3);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (m.mesh.faces.rows() == 0)
    throw vc3d::InputError("no surface: the density of " + model.weights.string() +
                           " never crosses --threshold " + format(mesh_opts.threshold) +
                           " inside sampler.aabb; try a lower threshold");
  const fs::path mesh_path = opts.output_dir / "mesh.ply";
  vc3d::geometry::write_ply_mesh(mesh_path, m.mesh);
  const Eigen::RowVector3d lo = m.mesh.vertices.colwise().minCoeff(), hi = m.mesh.vertices.colwise().maxCoeff();
  nlohmann::json info = {{"mesh", mesh_path.filename().string()},
                         {"frame", "capture"},
                         {"scene_model", rn::to_string(scene_model)},
                         {"vertices", m.mesh.vertices.rows()},
                         {"faces", m.mesh.faces.rows()},
                         {"open_edges", m.open_edges},
                         {"nonmanifold_edges", m.nonmanifold_edges},
                         {"box_min", {lo[0], lo[1], lo[2]}},
                         {"box_max", {hi[0], hi[1], hi[2]}},
                         {"threshold", mesh_opts.threshold},
                         {"resolution", mesh_opts.resolution},
                         {"evaluated_vertices", m.evaluated},
                         {"grid_vertices", m.grid_vertices},
                         {"seconds", seconds},
                         {"scene_centre", model.scene.centre},
                         {"scene_scale", model.scene.scale},
                         {"weights", model.weights.string()},
                         {"threads", torch::get_num_threads()}};
  vc3d::write_text_atomically(opts.output_dir / "mesh.json", info.dump(2) + "\n");
  std::cerr << "vc3d-nerf export-mesh: wrote " << mesh_path << " (" << m.mesh.faces.rows()
            << " faces, " << m.open_edges << " open edges, " << m.evaluated << " of "
            << m.grid_vertices << " grid vertices evaluated, " << format(seconds, 1) << " s)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-nerf: train, evaluate, render and mesh NeRFs of Blender, nerfstudio, LLFF and COLMAP captures"};
  app.require_subcommand(1);
  vc3d::tools::CommonOptions train_opts, eval_opts, render_opts;
  fs::path train_data, eval_data, eval_ckpt, render_ckpt;
  bool resume = false;
  double max_minutes = 0;
  int max_views = 0, render_views = 0;
  auto* train = app.add_subcommand("train", "Train a field (checkpoints in --output-dir)");
  vc3d::tools::add_common_options(*train, train_opts);
  train->add_option("--data", train_data, "Capture folder: Blender, nerfstudio, LLFF or COLMAP layout")->required();
  train->add_flag("--resume", resume, "Continue from <output-dir>/checkpoint.pt");
  train->add_option("--max-minutes", max_minutes, "Training time budget (overrides the config)")
      ->check(vc3d::tools::number_range(0, 1e6));
  vc3d::tools::DataParallelOptions parallel;
  vc3d::tools::add_data_parallel_options(*train, parallel);
  auto* evaluate = app.add_subcommand("evaluate", "PSNR/SSIM over the test split -> metrics.json");
  vc3d::tools::add_common_options(*evaluate, eval_opts);
  evaluate->add_option("--data", eval_data, "Capture folder: Blender, nerfstudio, LLFF or COLMAP layout")->required();
  evaluate->add_option("--checkpoint", eval_ckpt, "Checkpoint (default: the shipped weights)");
  evaluate->add_option("--max-views", max_views, "Evaluate the first N test views (0: all)")
      ->check(vc3d::tools::integer_range(0, 1000000));
  auto* render = app.add_subcommand(
      "render", "Render a camera path -> render_nerf.gif: the course's orbit, or with --data the capture's path (and render_depth.gif)");
  vc3d::tools::add_common_options(*render, render_opts);
  fs::path render_data;
  std::string render_path = "auto";
  render->add_option("--checkpoint", render_ckpt, "Checkpoint (default: the shipped weights)");
  render->add_option("--views", render_views, "Frames (0: the config's 20 for an orbit, 120 for a capture's path)")
      ->check(vc3d::tools::integer_range(0, 100000));
  render->add_option("--data", render_data,
                     "The capture the checkpoint was trained on: its cameras set the path, size and intrinsics");
  render->add_option("--path", render_path,
                     "orbit (about the cameras' up axis), interpolate (through the training cameras in order), spiral "
                     "(NeRF's, forward-facing captures) or auto (spiral when forward-facing, orbit for Blender, else interpolate)");
  vc3d::tools::CommonOptions export_opts;
  fs::path export_ckpt, export_out;
  auto* exporter = app.add_subcommand("export", "Write the weights-only file of a checkpoint (for data/)");
  vc3d::tools::add_common_options(*exporter, export_opts, true, false);
  exporter->add_option("--checkpoint", export_ckpt, "Training checkpoint")->required();
  exporter->add_option("--output", export_out, "Weights file to write")->required();
  vc3d::tools::CommonOptions mesh_opts;
  fs::path mesh_ckpt;
  vc3d::tools::nerf::DensityMeshOptions mesh;
  auto* mesher = app.add_subcommand("export-mesh", "Marching cubes on the density -> mesh.ply (capture frame)");
  vc3d::tools::add_common_options(*mesher, mesh_opts);
  mesher->add_option("--checkpoint", mesh_ckpt, "Checkpoint (default: the shipped weights)");
  fs::path mesh_data;
  mesher->add_option("--data", mesh_data,
                     "The capture the checkpoint was trained on (needed unless scene.model is box): only its foreground is meshed");
  mesher->add_option("--resolution", mesh.resolution, "Grid cells along the box's longest side")
      ->check(vc3d::tools::integer_range(8, 4096));
  mesher->add_option("--threshold", mesh.threshold, "Density of the surface (1 / field unit)")
      ->check(vc3d::tools::number_range(1e-6, 1e9));
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    if (*exporter) return run_export(export_opts, export_ckpt, export_out);
    if (*mesher) return run_export_mesh(mesh_opts, mesh_ckpt, mesh, mesh_data);
    if (*train) {
      if (const auto code = vc3d::tools::launch_ranks_if_requested(parallel, argc, argv)) return *code;
      return run_train(train_opts, train_data, resume, max_minutes, parallel);
    }
    if (*evaluate) return run_evaluate(eval_opts, eval_data, eval_ckpt, max_views);
    return run_render(render_opts, render_ckpt, render_views, render_data, render_path);
  });
}
