#include "vc3d/rendering/nerf/fields.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include <torch/nn/modules/activation.h>

#include "vc3d/common/check.h"
#include "vc3d/rendering/nerf/harmonic_embedding.h"

namespace vc3d::rendering::nerf {
namespace {

// The points and directions of `samples`, checked: (N, 3) each.
std::pair<torch::Tensor, torch::Tensor> points_and_directions(const FieldSamples& samples,
                                                              const char* field) {
  const auto& p = samples.points;
  const auto& d = samples.directions;
  TORCH_CHECK(p.defined() && p.dim() == 2 && p.size(1) == 3, field, ": points must be (N, 3), got ",
              p.defined() ? c10::str(p.sizes()) : std::string("undefined"));
  TORCH_CHECK(d.defined() && d.sizes() == p.sizes(), field, ": directions must be ", p.sizes(),
              ", got ", d.defined() ? c10::str(d.sizes()) : std::string("undefined"));
  return {p, d};
}

}  // namespace

void validate(const HarmonicMlpOptions& o) {
  common::require(o.n_harmonic_functions_xyz >= 0, "HarmonicMlpOptions.n_harmonic_functions_xyz",
          o.n_harmonic_functions_xyz, ">= 0");
  common::require(o.n_harmonic_functions_dir >= 0, "HarmonicMlpOptions.n_harmonic_functions_dir",
          o.n_harmonic_functions_dir, ">= 0");
  common::require(o.n_hidden_neurons_xyz >= 1, "HarmonicMlpOptions.n_hidden_neurons_xyz",
          o.n_hidden_neurons_xyz, ">= 1");
  common::require(o.n_hidden_neurons_dir >= 1, "HarmonicMlpOptions.n_hidden_neurons_dir",
          o.n_hidden_neurons_dir, ">= 1");
  common::require(o.n_layers_xyz >= 1, "HarmonicMlpOptions.n_layers_xyz", o.n_layers_xyz, ">= 1");
  for (int s : o.append_xyz)
    common::require(s >= 1 && s < o.n_layers_xyz, "HarmonicMlpOptions.append_xyz entry", s,
            "1..n_layers_xyz-1");
}

void validate(const GridFieldOptions& o) {
  validate(o.grid);
  for (int d = 0; d < 3; ++d)
    common::require(o.aabb[d + 3] > o.aabb[d], "GridFieldOptions.aabb max - min on axis " + std::to_string(d),
            o.aabb[d + 3] - o.aabb[d], "> 0");
  common::require(o.hidden_width >= 1, "GridFieldOptions.hidden_width", o.hidden_width, ">= 1");
  common::require(o.geo_features >= 0, "GridFieldOptions.geo_features", o.geo_features, ">= 0");
  common::require(o.sh_degree >= 1 && o.sh_degree <= 4, "GridFieldOptions.sh_degree", o.sh_degree, "1..4");
  common::require(o.color_layers >= 1, "GridFieldOptions.color_layers", o.color_layers, ">= 1");
  common::require(o.init_scale >= 0, "GridFieldOptions.init_scale", o.init_scale, ">= 0");
}

std::string to_string(FieldType type) { return type == FieldType::grid ? "grid" : "harmonic"; }

FieldType parse_field_type(const std::string& name) {
  if (name == "grid") return FieldType::grid;
  if (name == "harmonic") return FieldType::harmonic;
  throw std::invalid_argument("field type '" + name + "' is unknown; expected grid or harmonic");
}

void validate(const FieldOptions& o) {
  if (o.type == FieldType::grid) validate(o.grid);
  else validate(o.harmonic);
}

HarmonicMlpField::HarmonicMlpField(const HarmonicMlpOptions& options) : options_(options) {
  validate(options_);
  const int embed = harmonic_embedding_dim(3, options_.n_harmonic_functions_xyz);
  const int embed_dir = harmonic_embedding_dim(3, options_.n_harmonic_functions_dir);
  const int width = options_.n_hidden_neurons_xyz;
  for (int i = 0; i < options_.n_layers_xyz; ++i) {
    int in = i == 0 ? embed : width;
    if (std::find(options_.append_xyz.begin(), options_.append_xyz.end(), i) !=
        options_.append_xyz.end())
      in += embed;
    layers_.push_back(register_module("trunk" + std::to_string(i), torch::nn::Linear(in, width)));
  }
  density_head_ = register_module("density", torch::nn::Linear(width, 1));
  feature_ = register_module("feature", torch::nn::Linear(width, width));
  color_hidden_ =
      register_module("color_hidden", torch::nn::Linear(width + embed_dir, options_.n_hidden_neurons_dir));
  color_out_ = register_module("color_out", torch::nn::Linear(options_.n_hidden_neurons_dir, 3));
}

torch::Tensor HarmonicMlpField::trunk(const torch::Tensor& points) {
  const auto embedding = harmonic_embedding(points, options_.n_harmonic_functions_xyz);
  torch::Tensor h = embedding;
  for (int i = 0; i < options_.n_layers_xyz; ++i) {
    if (std::find(options_.append_xyz.begin(), options_.append_xyz.end(), i) !=
        options_.append_xyz.end())
      h = torch::cat({h, embedding}, -1);
    h = torch::relu(layers_[i]->forward(h));
  }
  return h;
}

torch::Tensor HarmonicMlpField::density(const torch::Tensor& points) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 3, "density: points must be (N, 3), got ",
              points.sizes());
  return torch::softplus(density_head_->forward(trunk(points))).squeeze(-1);
}

FieldOutput HarmonicMlpField::forward(const FieldSamples& samples) {
  const auto [points, directions] = points_and_directions(samples, "HarmonicMlpField");
  const auto h = trunk(points);
  FieldOutput out;
  out.density = torch::softplus(density_head_->forward(h)).squeeze(-1);
  const auto dir = harmonic_embedding(directions, options_.n_harmonic_functions_dir);
  const auto c = torch::relu(color_hidden_->forward(torch::cat({feature_->forward(h), dir}, -1)));
  out.color = torch::sigmoid(color_out_->forward(c));
  return out;
}

std::string HarmonicMlpField::describe() const {
  std::ostringstream s;
  s << "harmonic(xyz " << options_.n_harmonic_functions_xyz << ", dir "
    << options_.n_harmonic_functions_dir << ", layers " << options_.n_layers_xyz << "x"
    << options_.n_hidden_neurons_xyz << ", dir " << options_.n_hidden_neurons_dir << ", skips";
  for (int k : options_.append_xyz) s << " " << k;
  s << ")";
  return s.str();
}

GridField::GridField(const GridFieldOptions& options) : options_(options) {
  validate(options_);
  const auto rows = grid_encoding_rows(options_.grid);
  table_ = register_parameter(
      "table", torch::empty({rows, options_.grid.n_features}).uniform_(-options_.init_scale,
                                                                       options_.init_scale));
  aabb_min_ = register_buffer("aabb_min", torch::tensor({options_.aabb[0], options_.aabb[1],
                                                         options_.aabb[2]}, torch::kFloat));
  aabb_size_ = register_buffer(
      "aabb_size", torch::tensor({options_.aabb[3] - options_.aabb[0],
                                  options_.aabb[4] - options_.aabb[1],
                                  options_.aabb[5] - options_.aabb[2]}, torch::kFloat));
  const int enc = options_.grid.n_levels * options_.grid.n_features;
  const int w = options_.hidden_width;
  density_mlp_ = register_module(
      "density_mlp", torch::nn::Sequential(torch::nn::Linear(enc, w), torch::nn::ReLU(),
                                           torch::nn::Linear(w, 1 + options_.geo_features)));
  torch::nn::Sequential color;
  int in = options_.geo_features + options_.sh_degree * options_.sh_degree;
  for (int i = 0; i < options_.color_layers; ++i) {
    color->push_back(torch::nn::Linear(in, w));
    color->push_back(torch::nn::ReLU());
    in = w;
  }
  color->push_back(torch::nn::Linear(in, 3));
  color_mlp_ = register_module("color_mlp", color);
}

std::pair<torch::Tensor, torch::Tensor> GridField::encode(const torch::Tensor& points) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 3, "GridField: points must be (N, 3), got ",
              points.sizes());
  const auto unit = (points - aabb_min_) / aabb_size_;
  const auto inside = ((unit >= 0) & (unit <= 1)).all(-1).to(table_.scalar_type());
  return {grid_encode(unit.to(table_.scalar_type()), table_, options_.grid), inside};
}

GridMlpParameters GridField::mlp_parameters() const {
  return {density_mlp_->parameters(), color_mlp_->parameters()};
}

bool GridField::fused(const torch::Tensor& encoded) const {
  return options_.kernel == FieldKernel::fused && encoded.device().is_cpu() &&
         encoded.scalar_type() == torch::kFloat;
}

torch::Tensor GridField::density(const torch::Tensor& points) {
  const auto [encoded, inside] = encode(points);
  // The fused density is forward only: with a gradient wanted, the op graph.
  if (fused(encoded) && !torch::GradMode::is_enabled()) {
    return grid_density_fused(encoded, inside, mlp_parameters());
  }
  return grid_density_ops(encoded, inside, mlp_parameters());
}

FieldOutput GridField::forward(const FieldSamples& samples) {
  const auto [points, directions] = points_and_directions(samples, "GridField");
  const auto [encoded, inside] = encode(points);
  // The fused kernel gives no gradient to the directions: where one is wanted, the op graph.
  const bool direction_grad = torch::GradMode::is_enabled() && directions.requires_grad();
  if (fused(encoded) && !direction_grad) {
    return grid_mlps_fused(encoded, directions, inside, mlp_parameters(), options_.sh_degree);
  }
  return grid_mlps_ops(encoded, directions.to(encoded.scalar_type()), inside, mlp_parameters(),
                       options_.sh_degree);
}

std::string GridField::describe() const {
  std::ostringstream s;
  const auto& g = options_.grid;
  s << "grid(levels " << g.n_levels << ", features " << g.n_features << ", log2T "
    << g.log2_table_size << ", res " << g.base_resolution << ".." << g.max_resolution
    << ", width " << options_.hidden_width << ", geo " << options_.geo_features << ", sh "
    << options_.sh_degree << ", color layers " << options_.color_layers << ", aabb";
  for (double v : options_.aabb) s << " " << v;
  s << ")";
  return s.str();
}

std::shared_ptr<RadianceField> make_field(const FieldOptions& options) {
  validate(options);
  if (options.type == FieldType::grid) return std::make_shared<GridField>(options.grid);
  return std::make_shared<HarmonicMlpField>(options.harmonic);
}

}  // namespace vc3d::rendering::nerf
