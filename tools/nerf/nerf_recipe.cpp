#include "nerf_recipe.h"

#include <algorithm>

namespace vc3d::tools::nerf {
namespace rn = vc3d::rendering::nerf;

namespace {

std::array<double, 6> read_aabb(Config& c, const std::string& key, const std::array<double, 6>& def) {
  const auto v = c.get<std::vector<double>>(key, std::vector<double>(def.begin(), def.end()));
  if (v.size() != 6) throw ConfigError(c.source() + ": key '" + key + "' must hold 6 numbers (min xyz, max xyz)");
  std::array<double, 6> out;
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

}  // namespace

NerfRecipe read_recipe(Config& c) {
  NerfRecipe r;
  r.seed = static_cast<std::uint64_t>(c.get<long long>("seed", 1));
  // data
  const auto size = c.get<std::vector<int>>("data.image_size", {128, 128});
  if (size.size() != 2) throw ConfigError(c.source() + ": data.image_size must be [W, H]");
  r.data.width = size[0];
  r.data.height = size[1];
  const bool white = c.get<bool>("renderer.white_background", false);
  const auto bg = c.get<std::vector<double>>("data.background", white ? std::vector<double>{1, 1, 1}
                                                                      : std::vector<double>{0, 0, 0});
  if (bg.size() != 3) throw ConfigError(c.source() + ": data.background must be [r, g, b]");
  for (int i = 0; i < 3; ++i) r.data.background[i] = float(bg[i]);
  r.data.max_views = c.get<int>("data.max_train_views", 0);
  c.get<std::string>("data.dataset_name", "lego");
  auto& n = r.normalization;
  n.mode = rn::parse_pose_normalization(c.get<std::string>("data.normalization", "auto"));
  n.camera_radius = c.get<double>("data.camera_radius", n.camera_radius);
  n.points_half_extent = c.get<double>("data.points_half_extent", n.points_half_extent);
  n.points_quantile = c.get<double>("data.points_quantile", n.points_quantile);
  r.holdout_every = c.get<int>("data.holdout_every", r.holdout_every);
  r.longest_side = c.get<int>("data.longest_side", r.longest_side);
  r.scene_model = rn::parse_scene_model(c.get<std::string>("scene.model", rn::to_string(r.scene_model)));
  r.loop.render_chunk = c.get<long long>("renderer.chunk_size", 16384);
  // field
  auto& f = r.field;
  const std::string field_type = c.get<std::string>("implicit_function.type", "nerf");
  f.type = rn::parse_field_type(field_type == "nerf" ? "harmonic" : field_type);
  auto& h = f.harmonic;
  h.n_harmonic_functions_xyz = c.get<int>("implicit_function.n_harmonic_functions_xyz", h.n_harmonic_functions_xyz);
  h.n_harmonic_functions_dir = c.get<int>("implicit_function.n_harmonic_functions_dir", h.n_harmonic_functions_dir);
  h.n_hidden_neurons_xyz = c.get<int>("implicit_function.n_hidden_neurons_xyz", h.n_hidden_neurons_xyz);
  h.n_hidden_neurons_dir = c.get<int>("implicit_function.n_hidden_neurons_dir", h.n_hidden_neurons_dir);
  h.n_layers_xyz = c.get<int>("implicit_function.n_layers_xyz", h.n_layers_xyz);
  h.append_xyz = c.get<std::vector<int>>("implicit_function.append_xyz", h.append_xyz);
  if (f.type == rn::FieldType::grid) {
    auto& g = f.grid;
    g.grid.n_levels = c.get<int>("implicit_function.n_levels", g.grid.n_levels);
    g.grid.n_features = c.get<int>("implicit_function.n_features_per_level", g.grid.n_features);
    g.grid.log2_table_size = c.get<int>("implicit_function.log2_table_size", g.grid.log2_table_size);
    g.grid.base_resolution = c.get<int>("implicit_function.base_resolution", g.grid.base_resolution);
    g.grid.max_resolution = c.get<int>("implicit_function.max_resolution", g.grid.max_resolution);
    g.aabb = read_aabb(c, "implicit_function.aabb", g.aabb);
    g.hidden_width = c.get<int>("implicit_function.hidden_width", g.hidden_width);
    g.geo_features = c.get<int>("implicit_function.geo_features", g.geo_features);
    g.sh_degree = c.get<int>("implicit_function.sh_degree", g.sh_degree);
    g.color_layers = c.get<int>("implicit_function.color_layers", g.color_layers);
    g.kernel = rn::parse_field_kernel(c.get<std::string>("implicit_function.kernel", rn::to_string(g.kernel)));
  }
  rn::validate(f);
  // sampler
  auto& s = r.sampler;
  s.type = rn::parse_sampler_type(c.get<std::string>("sampler.type", to_string(s.type)));
  s.n_pts_per_ray = c.get<int>("sampler.n_pts_per_ray", s.n_pts_per_ray);
  s.min_depth = c.get<double>("sampler.min_depth", s.min_depth);
  s.max_depth = c.get<double>("sampler.max_depth", s.max_depth);
  if (s.type == rn::SamplerType::hierarchical) s.n_importance = c.get<int>("sampler.n_importance", s.n_importance);
  if (s.type == rn::SamplerType::occupancy) {
    s.aabb = read_aabb(c, "sampler.aabb", f.type == rn::FieldType::grid ? f.grid.aabb : s.aabb);
    s.step_size = c.get<double>("sampler.step_size", s.step_size);
    s.early_stop_eps = c.get<double>("sampler.early_stop_eps", s.early_stop_eps);
    s.chunk_samples = c.get<int>("sampler.chunk_samples", s.chunk_samples);
    s.train_early_stop = c.get<bool>("sampler.train_early_stop", s.train_early_stop);
    s.cone_angle = c.get<double>("sampler.cone_angle", s.cone_angle);
    rn::OccupancyGridOptions o;
    o.aabb = s.aabb;
    o.step_size = s.step_size;
    o.resolution = c.get<int>("occupancy.resolution", o.resolution);
    o.decay = c.get<double>("occupancy.decay", o.decay);
    o.threshold = c.get<double>("occupancy.threshold", o.threshold);
    o.cell_fraction = c.get<double>("occupancy.cell_fraction", o.cell_fraction);
    rn::validate(o);
    r.occupancy = o;
    r.train.occupancy_update_every = c.get<int>("occupancy.update_every", r.train.occupancy_update_every);
    r.train.occupancy_warmup_steps = c.get<int>("occupancy.warmup_steps", r.train.occupancy_warmup_steps);
  }
  rn::validate(s);
  // training
  auto& t = r.train;
  t.seed = r.seed;
  t.batch_size = c.get<int>("training.batch_size", t.batch_size);
  t.lr = c.get<double>("training.lr", t.lr);
  t.lr_schedule = rn::parse_lr_schedule(c.get<std::string>("training.lr_schedule", "step"));
  t.lr_step_size = c.get<long long>("training.lr_scheduler_step_size", t.lr_step_size);
  t.lr_gamma = c.get<double>("training.lr_scheduler_gamma", t.lr_gamma);
  t.lr_final_factor = c.get<double>("training.lr_final_factor", t.lr_final_factor);
  t.max_steps = c.get<long long>("training.max_steps", t.max_steps);
  t.samples_per_step = c.get<long long>("training.samples_per_step", t.samples_per_step);
  {
    const std::string a = c.get<std::string>("training.appearance", "off");
    if (a == "auto") r.appearance_auto = true;
    else t.appearance = rn::parse_appearance_model(a);
  }
  t.appearance_regularization = c.get<double>("training.appearance_regularization", t.appearance_regularization);
  t.adam_eps = c.get<double>("training.adam_eps", f.type == rn::FieldType::grid ? 1e-15 : 1e-8);
  t.adam_beta2 = c.get<double>("training.adam_beta2", f.type == rn::FieldType::grid ? 0.99 : 0.999);
  rn::validate(t);
  auto& l = r.loop;
  l.max_minutes = c.get<double>("training.max_minutes", 0.0);
  l.checkpoint_every = c.get<long long>("training.checkpoint_interval", l.checkpoint_every);
  l.validate_every = c.get<long long>("training.validate_interval", l.validate_every);
  r.n_val_views = c.get<int>("training.n_val_views", r.n_val_views);
  l.log_every = c.get<int>("training.log_interval", l.log_every);
  l.checkpoint_minutes = c.get<std::vector<double>>("training.checkpoint_minutes", {});
  if (l.checkpoint_every < 1 || l.validate_every < 1 || l.log_every < 1 || r.n_val_views < 0)
    throw ConfigError(c.source() + ": training intervals must be >= 1 and n_val_views >= 0");
  // render
  r.shipped_weights = c.get<std::string>("render.weights", "");
  r.orbit_views = c.get<int>("render.n_views", r.orbit_views);
  r.orbit_radius = c.get<double>("render.radius", r.orbit_radius);
  r.orbit_height = c.get<double>("render.height", r.orbit_height);
  r.orbit_focal = c.get<double>("render.focal", r.orbit_focal);
  r.grid_views = c.get<int>("evaluate.grid_views", r.grid_views);
  rn::validate(capture_options(r, 0));
  return r;
}

rn::CaptureOptions capture_options(const NerfRecipe& recipe, int max_views,
                                   const std::optional<rn::SceneTransform>& transform) {
  rn::CaptureOptions o;
  o.image = recipe.data;
  o.image.max_views = max_views;
  o.normalization = recipe.normalization;
  o.holdout_every = recipe.holdout_every;
  o.longest_side = recipe.longest_side;
  if (transform) o.transform = *transform;
  return o;
}

rn::SceneModel apply_scene_model(NerfRecipe& recipe, const rn::CaptureSplit& train) {
  const rn::SceneModel model = rn::choose_scene_model(recipe.scene_model, train);
  rn::apply_scene_model(model, train, recipe.sampler, recipe.field, recipe.occupancy ? &*recipe.occupancy : nullptr);
  if (recipe.appearance_auto)
    recipe.train.appearance = train.layout == rn::CaptureLayout::blender ? rn::AppearanceModel::off
                                                                         : rn::AppearanceModel::affine;
  recipe.data.width = train.views.width;
  recipe.data.height = train.views.height;
  return model;
}

torch::Tensor background_tensor(const NerfRecipe& recipe) {
  return torch::tensor({recipe.data.background[0], recipe.data.background[1], recipe.data.background[2]},
                       torch::kFloat);
}

void require_training_memory(const NerfRecipe& recipe) {
  common::MemoryEstimate e =
      rn::estimate_training_memory(recipe.field, recipe.sampler, recipe.occupancy, recipe.train.batch_size);
  e.what = "training.batch_size = " + std::to_string(recipe.train.batch_size);
  common::require_memory(e);
  if (recipe.n_val_views > 0) require_render_memory(recipe, std::int64_t(recipe.data.width) * recipe.data.height);
}

void require_render_memory(const NerfRecipe& recipe, std::int64_t rays) {
  common::MemoryEstimate e = rn::estimate_render_memory(recipe.field, recipe.sampler, recipe.loop.render_chunk, rays);
  e.what = "renderer.chunk_size = " + std::to_string(recipe.loop.render_chunk);
  common::require_memory(e);
}

}  // namespace vc3d::tools::nerf
