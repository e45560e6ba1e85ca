#include "nerf_recipe.h"

#include <algorithm>

namespace vc3d::tools::nerf {
namespace rn = vc3d::rendering::nerf;

namespace {

// Config::get with a fallback records the default but leaves the key unmarked, so
// check_all_used() would reject it; has() marks it.
template <typename T>
T get_or(Config& c, const std::string& key, const T& fallback) {
  T value = c.get<T>(key, fallback);
  (void)c.has(key);
  return value;
}

std::array<double, 6> read_aabb(Config& c, const std::string& key, const std::array<double, 6>& def) {
  const auto v = get_or<std::vector<double>>(c, key, std::vector<double>(def.begin(), def.end()));
  if (v.size() != 6) throw ConfigError(c.source() + ": key '" + key + "' must hold 6 numbers (min xyz, max xyz)");
  std::array<double, 6> out;
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

}  // namespace

NerfRecipe read_recipe(Config& c) {
  NerfRecipe r;
  r.seed = static_cast<std::uint64_t>(get_or<long long>(c, "seed", 1));
  // data
  const auto size = get_or<std::vector<int>>(c, "data.image_size", {128, 128});
  if (size.size() != 2) throw ConfigError(c.source() + ": data.image_size must be [W, H]");
  r.data.width = size[0];
  r.data.height = size[1];
  const bool white = get_or<bool>(c, "renderer.white_background", false);
  const auto bg = get_or<std::vector<double>>(c, "data.background", white ? std::vector<double>{1, 1, 1}
                                                                      : std::vector<double>{0, 0, 0});
  if (bg.size() != 3) throw ConfigError(c.source() + ": data.background must be [r, g, b]");
  for (int i = 0; i < 3; ++i) r.data.background[i] = float(bg[i]);
  r.data.max_views = get_or<int>(c, "data.max_train_views", 0);
  get_or<std::string>(c, "data.dataset_name", "lego");
  r.render_chunk = get_or<long long>(c, "renderer.chunk_size", 16384);
  // field
  auto& f = r.field;
  f.type = get_or<std::string>(c, "implicit_function.type", "nerf");
  if (f.type == "nerf") f.type = "harmonic";
  auto& h = f.harmonic;
  h.n_harmonic_functions_xyz = get_or<int>(c, "implicit_function.n_harmonic_functions_xyz", h.n_harmonic_functions_xyz);
  h.n_harmonic_functions_dir = get_or<int>(c, "implicit_function.n_harmonic_functions_dir", h.n_harmonic_functions_dir);
  h.n_hidden_neurons_xyz = get_or<int>(c, "implicit_function.n_hidden_neurons_xyz", h.n_hidden_neurons_xyz);
  h.n_hidden_neurons_dir = get_or<int>(c, "implicit_function.n_hidden_neurons_dir", h.n_hidden_neurons_dir);
  h.n_layers_xyz = get_or<int>(c, "implicit_function.n_layers_xyz", h.n_layers_xyz);
  h.append_xyz = get_or<std::vector<int>>(c, "implicit_function.append_xyz", h.append_xyz);
  if (f.type == "grid") {
    auto& g = f.grid;
    g.grid.n_levels = get_or<int>(c, "implicit_function.n_levels", g.grid.n_levels);
    g.grid.n_features = get_or<int>(c, "implicit_function.n_features_per_level", g.grid.n_features);
    g.grid.log2_table_size = get_or<int>(c, "implicit_function.log2_table_size", g.grid.log2_table_size);
    g.grid.base_resolution = get_or<int>(c, "implicit_function.base_resolution", g.grid.base_resolution);
    g.grid.max_resolution = get_or<int>(c, "implicit_function.max_resolution", g.grid.max_resolution);
    g.aabb = read_aabb(c, "implicit_function.aabb", g.aabb);
    g.hidden_width = get_or<int>(c, "implicit_function.hidden_width", g.hidden_width);
    g.geo_features = get_or<int>(c, "implicit_function.geo_features", g.geo_features);
    g.sh_degree = get_or<int>(c, "implicit_function.sh_degree", g.sh_degree);
    g.color_layers = get_or<int>(c, "implicit_function.color_layers", g.color_layers);
  }
  rn::validate(f);
  // sampler
  auto& s = r.sampler;
  s.type = get_or<std::string>(c, "sampler.type", s.type);
  s.n_pts_per_ray = get_or<int>(c, "sampler.n_pts_per_ray", s.n_pts_per_ray);
  s.min_depth = get_or<double>(c, "sampler.min_depth", s.min_depth);
  s.max_depth = get_or<double>(c, "sampler.max_depth", s.max_depth);
  if (s.type == "hierarchical") s.n_importance = get_or<int>(c, "sampler.n_importance", s.n_importance);
  if (s.type == "occupancy") {
    s.aabb = read_aabb(c, "sampler.aabb", f.type == "grid" ? f.grid.aabb : s.aabb);
    s.step_size = get_or<double>(c, "sampler.step_size", s.step_size);
    s.early_stop_eps = get_or<double>(c, "sampler.early_stop_eps", s.early_stop_eps);
    s.chunk_samples = get_or<int>(c, "sampler.chunk_samples", s.chunk_samples);
    s.train_early_stop = get_or<bool>(c, "sampler.train_early_stop", s.train_early_stop);
    rn::OccupancyGridOptions o;
    o.aabb = s.aabb;
    o.step_size = s.step_size;
    o.resolution = get_or<int>(c, "occupancy.resolution", o.resolution);
    o.decay = get_or<double>(c, "occupancy.decay", o.decay);
    o.threshold = get_or<double>(c, "occupancy.threshold", o.threshold);
    o.cell_fraction = get_or<double>(c, "occupancy.cell_fraction", o.cell_fraction);
    rn::validate(o);
    r.occupancy = o;
    r.train.occupancy_update_every = get_or<int>(c, "occupancy.update_every", r.train.occupancy_update_every);
    r.train.occupancy_warmup_steps = get_or<int>(c, "occupancy.warmup_steps", r.train.occupancy_warmup_steps);
  }
  rn::validate(s);
  // training
  auto& t = r.train;
  t.seed = r.seed;
  t.batch_size = get_or<int>(c, "training.batch_size", t.batch_size);
  t.lr = get_or<double>(c, "training.lr", t.lr);
  t.lr_schedule = get_or<std::string>(c, "training.lr_schedule", "step");
  t.lr_step_size = get_or<long long>(c, "training.lr_scheduler_step_size", t.lr_step_size);
  t.lr_gamma = get_or<double>(c, "training.lr_scheduler_gamma", t.lr_gamma);
  t.lr_final_factor = get_or<double>(c, "training.lr_final_factor", t.lr_final_factor);
  t.max_steps = get_or<long long>(c, "training.max_steps", t.max_steps);
  t.adam_eps = get_or<double>(c, "training.adam_eps", f.type == "grid" ? 1e-15 : 1e-8);
  t.adam_beta2 = get_or<double>(c, "training.adam_beta2", f.type == "grid" ? 0.99 : 0.999);
  rn::validate(t);
  r.max_minutes = get_or<double>(c, "training.max_minutes", 0.0);
  r.checkpoint_every = get_or<long long>(c, "training.checkpoint_interval", r.checkpoint_every);
  r.validate_every = get_or<long long>(c, "training.validate_interval", r.validate_every);
  r.n_val_views = get_or<int>(c, "training.n_val_views", r.n_val_views);
  r.log_every = get_or<int>(c, "training.log_interval", r.log_every);
  r.checkpoint_minutes = get_or<std::vector<double>>(c, "training.checkpoint_minutes", {});
  if (r.checkpoint_every < 1 || r.validate_every < 1 || r.log_every < 1 || r.n_val_views < 0)
    throw ConfigError(c.source() + ": training intervals must be >= 1 and n_val_views >= 0");
  // render
  r.shipped_weights = get_or<std::string>(c, "render.weights", "");
  r.orbit_views = get_or<int>(c, "render.n_views", r.orbit_views);
  r.orbit_radius = get_or<double>(c, "render.radius", r.orbit_radius);
  r.orbit_height = get_or<double>(c, "render.height", r.orbit_height);
  r.orbit_focal = get_or<double>(c, "render.focal", r.orbit_focal);
  r.grid_views = get_or<int>(c, "evaluate.grid_views", r.grid_views);
  rn::validate(r.data);
  return r;
}

torch::Tensor background_tensor(const NerfRecipe& recipe) {
  return torch::tensor({recipe.data.background[0], recipe.data.background[1], recipe.data.background[2]},
                       torch::kFloat);
}

}  // namespace vc3d::tools::nerf
