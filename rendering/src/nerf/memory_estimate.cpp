#include "vc3d/rendering/nerf/memory_estimate.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vc3d/common/check.h"
#include "vc3d/rendering/nerf/grid_encoding.h"

namespace vc3d::rendering::nerf {
namespace {

// Per-sample costs, measured on the shipped recipes: peak RSS (/usr/bin/time -f %M) of
// `vc3d-nerf train --data lego_400 --threads 1 --set training.max_steps=2
// --set training.n_val_views=0` (128x128 images) at several training.batch_size values, and of
// `vc3d-nerf evaluate --max-views 1` at several renderer.chunk_size values (the image's 16384
// rays); the cost is the largest slope between two runs (RSS difference / rays difference /
// samples per ray, the samples per ray read from train_log.json and metrics.json). What does not
// grow with the rays (libtorch, the data, about 300-450 MiB) is not part of it.
//
// configs/nerf_lego_fast.yaml (GridField, occupancy sampler; 49.1-49.3 samples per ray in the
// first steps): batch 4096 / 16384 / 32768 / 65536 -> 632 / 1,430 / 2,556 / 4,597 MiB: 70.4 KiB
// per ray between 16384 and 32768, 1,465 bytes per sample (63.8 KiB, 1,333 bytes, above).
constexpr double kGridTrainBytes = 1465;
// The same field rendering (evaluate with a 2-step checkpoint, every cell still occupied, so
// each marching round holds chunk_samples = 16 samples per ray): chunk 4096 / 16384 -> 290 /
// 419 MiB: 10.7 KiB per ray in flight, 685 bytes per sample in flight.
constexpr double kGridRenderBytes = 685;
// configs/nerf_lego.yaml (HarmonicMlpField, 128 stratified samples per ray): batch 1024 / 2048
// / 4096 -> 1,065 / 1,808 / 3,194 MiB: 742 KiB per ray between 1024 and 2048, 5,939 bytes per
// sample.
constexpr double kMlpTrainBytes = 5939;
// Its renders: chunk 4096 / 8192 / 16384 -> 1,424 / 2,587 / 4,699 MiB: 291 KiB per ray between
// 4096 and 8192, 2,327 bytes per sample (273 KiB, 2,184 bytes, above).
constexpr double kMlpRenderBytes = 2327;
// Floats per sample outside the field: positions, interval ends, ray index, gathered origins and
// directions, the compositing's alphas, transmittances and weights.
constexpr std::int64_t kSampleBookkeeping = 24;
// Bytes per ray outside its samples: the drawn index, target colour, origin, direction, jitter,
// output colour, opacity and depth, and their gradients (training); the image's rays in double
// and its three outputs (rendering).
constexpr double kRayBytes = 256;
// Bytes per parameter in training: the value, its gradient and Adam's two moments (float32).
constexpr double kParameterBytes = 16;
// Bytes per occupancy cell: estimates, bitfield, and an update over every cell (index, random
// point, world point, density).
constexpr double kCellBytes = 64;

// The shipped recipes' fields, the ones the costs above were measured on.
FieldOptions shipped(FieldType type) {
  FieldOptions f;
  f.type = type;
  f.grid.color_layers = 1;  // nerf_lego_fast.yaml; the other fields are GridFieldOptions' defaults
  return f;
}

std::int64_t linear_parameters(std::int64_t in, std::int64_t out) { return in * out + out; }

}  // namespace

std::int64_t max_samples_per_ray(const NerfSamplerOptions& s) {
  validate(s);
  switch (s.type) {
    case SamplerType::stratified: return s.n_pts_per_ray;
    case SamplerType::hierarchical: return std::int64_t(s.n_pts_per_ray) + s.n_importance;
    case SamplerType::occupancy: {
      const double dx = s.aabb[3] - s.aabb[0], dy = s.aabb[4] - s.aabb[1], dz = s.aabb[5] - s.aabb[2];
      const double length = std::min(s.max_depth - s.min_depth, std::sqrt(dx * dx + dy * dy + dz * dz));
      return std::int64_t(std::ceil(length / s.step_size)) + 1;
    }
  }
  return s.n_pts_per_ray;
}

std::int64_t activation_floats_per_sample(const FieldOptions& f) {
  validate(f);
  if (f.type == FieldType::grid) {
    const auto& g = f.grid;
    const std::int64_t encoded = std::int64_t(g.grid.n_levels) * g.grid.n_features;
    const std::int64_t sh = std::int64_t(g.sh_degree) * g.sh_degree;
    // Encoding; density MLP (linear + ReLU, then 1 + geo); sigma (clamp, exp, mask); the SH and
    // their intermediates; the colour MLP's input, its layers (linear + ReLU each) and output
    // with its sigmoid.
    return kSampleBookkeeping + encoded + 2 * g.hidden_width + (1 + g.geo_features) + 3 + 2 * sh +
           (g.geo_features + sh) + 2 * std::int64_t(g.color_layers) * g.hidden_width + 6;
  }
  const auto& h = f.harmonic;
  const std::int64_t embed = 3 * (2 * std::int64_t(h.n_harmonic_functions_xyz) + 1);
  const std::int64_t embed_dir = 3 * (2 * std::int64_t(h.n_harmonic_functions_dir) + 1);
  const std::int64_t w = h.n_hidden_neurons_xyz;
  std::int64_t floats = kSampleBookkeeping + 2 * embed;  // the embedding and its sin / cos
  for (int i = 0; i < h.n_layers_xyz; ++i) {
    floats += 2 * w;  // linear + ReLU
    if (std::find(h.append_xyz.begin(), h.append_xyz.end(), i) != h.append_xyz.end())
      floats += (i == 0 ? embed : w) + embed;  // the skip's concatenation
  }
  // Density head and softplus, feature layer, direction embedding, colour input, hidden layer
  // (linear + ReLU), output and sigmoid.
  return floats + 2 + w + 2 * embed_dir + (w + embed_dir) + 2 * std::int64_t(h.n_hidden_neurons_dir) + 6;
}

double bytes_per_sample(const FieldOptions& f, bool training) {
  const double measured = f.type == FieldType::grid ? (training ? kGridTrainBytes : kGridRenderBytes)
                                                    : (training ? kMlpTrainBytes : kMlpRenderBytes);
  return measured * double(activation_floats_per_sample(f)) / double(activation_floats_per_sample(shipped(f.type)));
}

std::int64_t parameter_count(const FieldOptions& f) {
  validate(f);
  if (f.type == FieldType::grid) {
    const auto& g = f.grid;
    std::int64_t n = grid_encoding_rows(g.grid) * g.grid.n_features;
    n += linear_parameters(std::int64_t(g.grid.n_levels) * g.grid.n_features, g.hidden_width);
    n += linear_parameters(g.hidden_width, 1 + g.geo_features);
    std::int64_t in = std::int64_t(g.geo_features) + std::int64_t(g.sh_degree) * g.sh_degree;
    for (int i = 0; i < g.color_layers; ++i, in = g.hidden_width) n += linear_parameters(in, g.hidden_width);
    return n + linear_parameters(in, 3);
  }
  const auto& h = f.harmonic;
  const std::int64_t embed = 3 * (2 * std::int64_t(h.n_harmonic_functions_xyz) + 1);
  const std::int64_t embed_dir = 3 * (2 * std::int64_t(h.n_harmonic_functions_dir) + 1);
  const std::int64_t w = h.n_hidden_neurons_xyz;
  std::int64_t n = 0;
  for (int i = 0; i < h.n_layers_xyz; ++i) {
    std::int64_t in = i == 0 ? embed : w;
    if (std::find(h.append_xyz.begin(), h.append_xyz.end(), i) != h.append_xyz.end()) in += embed;
    n += linear_parameters(in, w);
  }
  return n + linear_parameters(w, 1) + linear_parameters(w, w) + linear_parameters(w + embed_dir, h.n_hidden_neurons_dir) +
         linear_parameters(h.n_hidden_neurons_dir, 3);
}

common::MemoryEstimate estimate_training_memory(const FieldOptions& field, const NerfSamplerOptions& sampler,
                                                const std::optional<OccupancyGridOptions>& grid,
                                                std::int64_t rays) {
  common::require(rays >= 1, "estimate_training_memory: rays", rays, ">= 1");
  const std::int64_t samples = max_samples_per_ray(sampler);
  const double per_sample = bytes_per_sample(field, true);
  double bytes = double(rays) * (double(samples) * per_sample + kRayBytes) +
                 kParameterBytes * double(parameter_count(field));
  if (grid) {
    validate(*grid);
    const double g = grid->resolution;
    // The update evaluates the density of every cell in chunks of 2^16 points.
    bytes += kCellBytes * g * g * g + double(1 << 16) * bytes_per_sample(field, false);
  }
  std::ostringstream detail;
  detail << common::format_count(rays) << " rays x up to " << samples << " samples per ray x "
         << common::format_bytes(per_sample) << " per sample for the " << to_string(field.type)
         << " field's forward and backward";
  return {common::saturate_bytes(bytes), "", detail.str()};
}

common::MemoryEstimate estimate_render_memory(const FieldOptions& field, const NerfSamplerOptions& sampler,
                                              std::int64_t chunk, std::int64_t rays) {
  common::require(chunk >= 1, "estimate_render_memory: chunk", chunk, ">= 1");
  common::require(rays >= 1, "estimate_render_memory: rays", rays, ">= 1");
  validate(sampler);
  const std::int64_t in_flight = std::min(chunk, rays);
  std::int64_t samples = sampler.n_pts_per_ray;  // stratified
  if (sampler.type == SamplerType::hierarchical)
    samples = 2 * std::int64_t(sampler.n_pts_per_ray) + sampler.n_importance;  // coarse, then both
  if (sampler.type == SamplerType::occupancy) samples = sampler.chunk_samples;  // one marching round
  const double per_sample = bytes_per_sample(field, false);
  const double bytes = double(in_flight) * double(samples) * per_sample + double(rays) * kRayBytes;
  std::ostringstream detail;
  detail << common::format_count(in_flight) << " rays in flight x " << samples << " samples x " << common::format_bytes(per_sample)
         << " per sample for the " << to_string(field.type) << " field";
  return {common::saturate_bytes(bytes), "", detail.str()};
}

std::optional<FieldOptions> field_options(const RadianceField& field) {
  FieldOptions f;
  if (const auto* grid = dynamic_cast<const GridField*>(&field)) {
    f.type = FieldType::grid;
    f.grid = grid->options();
    return f;
  }
  if (const auto* mlp = dynamic_cast<const HarmonicMlpField*>(&field)) {
    f.type = FieldType::harmonic;
    f.harmonic = mlp->options();
    return f;
  }
  return std::nullopt;
}

}  // namespace vc3d::rendering::nerf
