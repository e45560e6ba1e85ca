// vc3d-bench-nerf: training and rendering speed of the two NeRF recipes on the lego data, samples per
// ray with and without the occupancy grid, and PSNR against training wall time from the
// time-stamped checkpoints of a `vc3d-nerf train` run. Prints JSON on stdout.
//
//   vc3d-bench-nerf --data ../shared/data/lego_400 [--run OUT_OF_TRAIN_FAST] [--eval-views 200]
#include <dlfcn.h>

#include <chrono>
#include <cmath>
#include <iostream>

#include <nlohmann/json.hpp>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/serialize.h>

#include "nerf_recipe.h"
#include "tool_main.h"
#include "vc3d/rendering/image_metrics.h"

namespace fs = std::filesystem;
namespace rn = vc3d::rendering::nerf;
namespace vr = vc3d::rendering;
using vc3d::tools::nerf::NerfRecipe;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

NerfRecipe recipe_of(const std::string& name) {
  auto config = vc3d::tools::Config::from_file(fs::path(VC3D_SOURCE_DIR_BENCH) / "configs" / name);
  return vc3d::tools::nerf::read_recipe(config);
}

struct Render {
  double seconds = 0, psnr = 0;
  std::int64_t rays = 0, samples = 0;
};

Render render_views(rn::RadianceField& field, const NerfRecipe& r, const rn::NerfSamplerOptions& s,
                    const rn::OccupancyGrid* grid, const rn::BlenderSplit& test, int n_views) {
  Render out;
  const auto t0 = std::chrono::steady_clock::now();
  for (int v = 0; v < n_views; ++v) {
    const auto res = rn::render_image(field, test.cameras[v], s, grid,
                                      vc3d::tools::nerf::background_tensor(r), r.loop.render_chunk);
    out.psnr += vr::psnr(res.rgb, test.images[v]) / n_views;
    out.rays += res.opacity.numel();
    out.samples += res.n_samples + res.n_density_samples;
  }
  out.seconds = seconds_since(t0);
  return out;
}

// Per-image exposure (a gain 2^u, u uniform in [-0.5, 0.5]) and white balance (each channel
// times 1 + w, w uniform in [-0.08, 0.08]) applied to every image of `images` (V, H, W, 3),
// seeded: what a phone's automatic exposure does between frames.
torch::Tensor vary_exposure(const torch::Tensor& images, std::uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  const std::int64_t V = images.size(0);
  const auto exposure = torch::pow(2.0, torch::rand({V, 1}, gen) - 0.5);
  const auto balance = 1 + 0.16 * (torch::rand({V, 3}, gen) - 0.5);
  return (images * (exposure * balance).view({V, 1, 1, 3})).clamp(0, 1);
}

// The appearance experiment: the fast recipe trained for `minutes` on images of varying
// exposure with appearance off and affine, scored on test views of varying exposure by
// score_view (the mean map; the right halves after a map fitted on the left halves).
nlohmann::json appearance_experiment(const NerfRecipe& base, const rn::BlenderSplit& train,
                                     const rn::BlenderSplit& test, int n_views, double minutes) {
  const auto images = vary_exposure(train.images, 7), photos = vary_exposure(test.images, 8);
  auto [o, d] = rn::split_rays(train);
  const std::int64_t V = train.images.size(0), per_view = train.images[0].numel() / 3;
  const auto index = torch::arange(V, torch::kLong).repeat_interleave(per_view);
  nlohmann::json out = {{"minutes", minutes},
                        {"test_views", n_views},
                        {"changes", "exposure 2^u, u in [-0.5, 0.5]; white balance 1 + w per channel, "
                                    "w in [-0.08, 0.08]; train and test views alike, seeded"}};
  for (const auto model : {rn::AppearanceModel::off, rn::AppearanceModel::affine}) {
    NerfRecipe r = base;
    r.train.appearance = model;
    torch::manual_seed(r.seed);
    rn::NerfTrainer trainer(rn::make_field(r.field), r.sampler, r.occupancy, r.train, images.reshape({-1, 3}), o, d,
                            vc3d::tools::nerf::background_tensor(r), index);
    while (trainer.elapsed_seconds() < 60 * minutes && trainer.steps_done() < r.train.max_steps) trainer.step();
    const torch::Tensor map =
        trainer.appearance().defined() ? rn::mean_appearance(trainer.appearance().detach()) : torch::Tensor();
    rn::AppearanceScores mean;
    for (int v = 0; v < n_views; ++v) {
      const auto raw = rn::render_image(trainer.field(), test.cameras[v], r.sampler, trainer.grid(),
                                        vc3d::tools::nerf::background_tensor(r), r.loop.render_chunk).rgb;
      const auto s = rn::score_view(raw, photos[v], map);
      mean.psnr += s.psnr / n_views;
      mean.ssim += s.ssim / n_views;
      mean.psnr_no_map += s.psnr_no_map / n_views;
      mean.psnr_right_half += s.psnr_right_half / n_views;
      mean.psnr_right_half_fit_left += s.psnr_right_half_fit_left / n_views;
    }
    out[rn::to_string(model)] = {{"steps", trainer.steps_done()},
                                 {"train_seconds", trainer.elapsed_seconds()},
                                 {"test_psnr", mean.psnr},
                                 {"test_ssim", mean.ssim},
                                 {"test_psnr_no_map", mean.psnr_no_map},
                                 {"test_psnr_right_half", mean.psnr_right_half},
                                 {"test_psnr_right_half_fit_left", mean.psnr_right_half_fit_left}};
  }
  return out;
}

// FLOPs of one sample through the MLPs, forward: 2 in out a layer.
double mlp_forward_flops(const rn::GridFieldOptions& f) {
  const int e = f.grid.n_levels * f.grid.n_features, w = f.hidden_width, g = f.geo_features;
  double flops = 2.0 * (e * w + w * (1 + g));
  int in = g + f.sh_degree * f.sh_degree;
  for (int j = 0; j < f.color_layers; ++j) {
    flops += 2.0 * in * w;
    in = w;
  }
  return flops + 2.0 * in * 3;
}

// Threads of libtorch and OpenMP, and of OpenBLAS where it is the BLAS (its own pool, which
// at::set_num_threads does not cap): the op graph's matrix products then use as many cores as
// the fused kernel does.
void set_threads_everywhere(int threads) {
  vc3d::tools::configure_threads(threads);
  using SetThreads = void (*)(int);
  if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(threads);
}

// Samples/s of a timed call, the best of `reps` (after one warm-up), n samples a call.
template <typename F>
double samples_per_second(std::int64_t n, int reps, F&& call) {
  call();
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    call();
    best = std::min(best, seconds_since(t0));
  }
  return n / best;
}

// The grid field's evaluation rate, fused kernel against the op graph, at 1 and `max_threads`
// threads, on n samples uniform in the field's box (the shipped weights where present), with
// FLOPs and table bytes per sample and the fraction of the measured matrix-product peak.
nlohmann::json field_kernel_benchmark(const NerfRecipe& fast, std::int64_t n, int max_threads) {
  auto field = rn::make_field(fast.field);
  const fs::path weights = vc3d::tools::data_path(fast.shipped_weights);
  if (fs::exists(weights)) rn::load_field_checkpoint(weights, *field, nullptr);
  auto& grid_field = dynamic_cast<rn::GridField&>(*field);
  const auto& f = fast.field.grid;
  torch::manual_seed(5);
  vr::FieldSamples s;
  const auto lo = torch::tensor({f.aabb[0], f.aabb[1], f.aabb[2]}, torch::kFloat);
  const auto hi = torch::tensor({f.aabb[3], f.aabb[4], f.aabb[5]}, torch::kFloat);
  s.points = lo + (hi - lo) * torch::rand({n, 3});
  s.directions = torch::randn({n, 3});
  s.directions /= s.directions.norm(2, 1, true);
  s.deltas = torch::full({n}, 0.01f);
  const auto wc = torch::randn({n, 3}), wd = 1e-3 * torch::randn({n});
  const double fwd = mlp_forward_flops(f);
  const double enc = f.grid.n_levels * 8.0 * (2.0 * f.grid.n_features + 3.0);  // weights + FMAs
  const double flops_fwd = fwd + enc, flops_train = 3 * fwd + 2 * enc;
  const double table_bytes = f.grid.n_levels * 8.0 * f.grid.n_features * 4.0;
  nlohmann::json out = {{"samples", n},
                        {"field", field->describe()},
                        {"flops_per_sample_forward", flops_fwd},
                        {"flops_per_sample_forward_backward", flops_train},
                        {"flops_note", "useful FLOPs: MLP 2 in out a layer forward, twice that backward; "
                                       "the fused backward also recomputes the forward (not counted)"},
                        {"table_bytes_per_sample_forward", table_bytes},
                        {"table_bytes_per_sample_backward", 2 * table_bytes}};
  nlohmann::json rows = nlohmann::json::array();
  for (int threads : {1, max_threads}) {
    set_threads_everywhere(threads);
    // Matrix-product peak of these cores: 1024^3 float32 products.
    const auto a = torch::randn({1024, 1024}), b = torch::randn({1024, 1024});
    const double peak = 2.0 * 1024 * 1024 * 1024 * samples_per_second(1, 3, [&] { (void)torch::mm(a, b); });
    nlohmann::json row = {{"threads", threads}, {"matmul_gflops", peak / 1e9}};
    for (const auto kernel : {rn::FieldKernel::fused, rn::FieldKernel::ops}) {
      grid_field.set_kernel(kernel);
      const double forward = samples_per_second(n, 5, [&] {
        torch::NoGradGuard g;
        (void)field->forward(s);
      });
      const double train = samples_per_second(n, 5, [&] {
        field->zero_grad();
        const auto o = field->forward(s);
        ((o.color * wc).sum() + (o.density * wd).sum()).backward();
      });
      const std::string k = rn::to_string(kernel);
      row[k] = {{"forward_samples_per_second", forward},
                {"forward_backward_samples_per_second", train},
                {"forward_fraction_of_matmul_peak", forward * flops_fwd / peak},
                {"forward_backward_fraction_of_matmul_peak", train * flops_train / peak}};
    }
    row["fused_over_ops_forward"] = row["fused"]["forward_samples_per_second"].get<double>() /
                                    row["ops"]["forward_samples_per_second"].get<double>();
    row["fused_over_ops_forward_backward"] =
        row["fused"]["forward_backward_samples_per_second"].get<double>() /
        row["ops"]["forward_backward_samples_per_second"].get<double>();
    rows.push_back(row);
  }
  set_threads_everywhere(max_threads);
  out["by_threads"] = rows;
  // Where the fused path's time goes, at max_threads: the encoding and the MLPs, forward and
  // backward, each timed alone on the same samples.
  grid_field.set_kernel(rn::FieldKernel::fused);
  const auto unit = ((s.points - lo) / (hi - lo)).contiguous();
  const auto inside = torch::ones({n});
  const auto table = grid_field.named_parameters()["table"];
  const auto mlps = grid_field.mlp_parameters();
  torch::Tensor encoded;
  {
    torch::NoGradGuard g;
    encoded = rn::grid_encode(unit, table, f.grid);
  }
  const double encode_forward = samples_per_second(n, 5, [&] {
    torch::NoGradGuard g;
    (void)rn::grid_encode(unit, table, f.grid);
  });
  const double encode_train = samples_per_second(n, 5, [&] {
    grid_field.zero_grad();
    (rn::grid_encode(unit, table, f.grid) * encoded).sum().backward();
  });
  const double mlp_forward = samples_per_second(n, 5, [&] {
    torch::NoGradGuard g;
    (void)rn::grid_mlps_fused(encoded, s.directions, inside, mlps, f.sh_degree);
  });
  const auto e = encoded.detach().requires_grad_(true);
  const double mlp_train = samples_per_second(n, 5, [&] {
    grid_field.zero_grad();
    const auto o = rn::grid_mlps_fused(e, s.directions, inside, mlps, f.sh_degree);
    ((o.color * wc).sum() + (o.density * wd).sum()).backward();
  });
  out["fused_stages_samples_per_second"] = {
      {"threads", max_threads},
      {"encoding_forward", encode_forward},
      {"encoding_forward_backward", encode_train},
      {"mlps_forward", mlp_forward},
      {"mlps_forward_backward", mlp_train},
      {"mlps_forward_backward_fraction_of_matmul_peak",
       mlp_train * 3 * fwd / rows.back()["matmul_gflops"].get<double>() / 1e9}};
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-bench-nerf: NeRF training/rendering speed and PSNR against wall time (JSON)"};
  fs::path data, run_dir;
  int threads = 0, eval_views = 200, train_steps = 10, speed_views = 2;
  app.add_option("--data", data, "Blender-format lego folder")->required();
  app.add_option("--run", run_dir, "Output folder of a `vc3d-nerf train` run of nerf_lego_fast");
  app.add_option("--eval-views", eval_views, "Test views for PSNR against time (200: all)");
  app.add_option("--train-steps", train_steps, "Timed training steps per field");
  app.add_option("--speed-views", speed_views, "Test views rendered for render speed");
  app.add_option("--threads", threads, "Threads (0: all cores)");
  std::int64_t kernel_samples = 1 << 16;
  app.add_option("--kernel-samples", kernel_samples,
                 "Samples a call in the field-kernel benchmark, fused against the op graph (0: skip)")
      ->check(CLI::Range(std::int64_t(0), std::int64_t(1) << 24));
  double appearance_minutes = 0;
  app.add_option("--appearance-minutes", appearance_minutes,
                 "Train the fast recipe this long with appearance off and affine on images of varying exposure (0: skip)")
      ->check(CLI::Range(0.0, 600.0));
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    const int n_threads = vc3d::tools::configure_threads(threads);
    nlohmann::json out = {{"threads", n_threads}, {"image_size", {128, 128}}};
    const NerfRecipe fast = recipe_of("nerf_lego_fast.yaml"), mlp = recipe_of("nerf_lego.yaml");
    if (kernel_samples > 0) out["field_kernel"] = field_kernel_benchmark(fast, kernel_samples, n_threads);
    const auto train = rn::load_blender_split(data, "train", fast.data);
    rn::BlenderOptions test_opts = fast.data;
    test_opts.max_views = std::max(eval_views, speed_views);
    const auto test = rn::load_blender_split(data, "test", test_opts);
    auto [o, d] = rn::split_rays(train);
    const auto pixels = train.images.reshape({-1, 3});
    // Training speed of both fields, each started from its shipped weights (so that the fast
    // field's occupancy grid is the trained scene's, as in the second half of training).
    nlohmann::json training;
    NerfRecipe fast_ops = fast;
    fast_ops.field.grid.kernel = rn::FieldKernel::ops;
    for (const NerfRecipe* r : {&fast, static_cast<const NerfRecipe*>(&fast_ops), &mlp}) {
      const std::string key = r == &fast ? "fast" : r == &fast_ops ? "fast_op_graph" : "mlp";
      torch::manual_seed(1);
      rn::NerfTrainer trainer(rn::make_field(r->field), r->sampler, r->occupancy, r->train, pixels, o,
                              d, vc3d::tools::nerf::background_tensor(*r));
      const fs::path weights = vc3d::tools::data_path(r->shipped_weights);
      const bool trained = fs::exists(weights);
      if (trained) trainer.load_weights(weights);
      trainer.step();  // warm-up (and the first grid update)
      double secs = 0;
      std::int64_t rays = 0, samples = 0;
      for (int i = 0; i < train_steps; ++i) {
        const auto st = trainer.step();
        secs += st.seconds;
        rays += st.n_rays;
        samples += st.n_samples;
      }
      training[key] = {{"field", trainer.field().describe()},
                       {"sampler", to_string(r->sampler.type)},
                       {"from_shipped_weights", trained},
                       {"steps", train_steps},
                       {"rays_per_second", rays / secs},
                       {"samples_per_second", samples / secs},
                       {"samples_per_ray", double(samples) / rays}};
    }
    training["fused_over_op_graph_rays_per_second"] =
        training["fast"]["rays_per_second"].get<double>() /
        training["fast_op_graph"]["rays_per_second"].get<double>();
    training["fast_over_mlp_rays_per_second"] =
        training["fast"]["rays_per_second"].get<double>() / training["mlp"]["rays_per_second"].get<double>();
    out["training"] = training;
    // Rendering speed of the shipped fast field with its grid, with an empty grid (everything
    // occupied: early termination only), and with neither; and of the MLP field.
    nlohmann::json rendering;
    {
      auto field = rn::make_field(fast.field);
      rn::OccupancyGrid grid(*fast.occupancy);
      rn::load_field_checkpoint(vc3d::tools::data_path(fast.shipped_weights), *field, &grid);
      rn::OccupancyGrid everything(*fast.occupancy);
      auto no_stop = fast.sampler;
      no_stop.early_stop_eps = 0;
      const auto a = render_views(*field, fast, fast.sampler, &grid, test, speed_views);
      const auto b = render_views(*field, fast, fast.sampler, &everything, test, speed_views);
      const auto c = render_views(*field, fast, no_stop, &everything, test, speed_views);
      auto entry = [](const Render& x) {
        return nlohmann::json{{"rays_per_second", x.rays / x.seconds},
                              {"samples_per_ray", double(x.samples) / x.rays},
                              {"psnr", x.psnr}};
      };
      rendering["fast_with_grid"] = entry(a);
      rendering["fast_without_grid"] = entry(b);
      rendering["fast_without_grid_or_early_stop"] = entry(c);
      rendering["grid_speedup"] = (a.rays / a.seconds) / (c.rays / c.seconds);
      auto mfield = rn::make_field(mlp.field);
      const fs::path mweights = vc3d::tools::data_path(mlp.shipped_weights);
      if (fs::exists(mweights)) {
        rn::load_field_checkpoint(mweights, *mfield, nullptr);
        const auto m = render_views(*mfield, mlp, mlp.sampler, nullptr, test, 1);
        rendering["mlp"] = entry(m);
        rendering["fast_over_mlp_rays_per_second"] = (a.rays / a.seconds) / (m.rays / m.seconds);
      }
    }
    out["rendering"] = rendering;
    // PSNR against training wall time, from a fast training run's checkpoints.
    if (!run_dir.empty()) {
      nlohmann::json curve = nlohmann::json::array();
      for (const std::string name : {"checkpoint_1min", "checkpoint_2min", "checkpoint_5min",
                                     "checkpoint_10min", "checkpoint_15min", "checkpoint"}) {
        const fs::path p = run_dir / (name + ".pt");
        if (!fs::exists(p)) continue;
        auto field = rn::make_field(fast.field);
        rn::OccupancyGrid grid(*fast.occupancy);
        const auto steps = rn::load_field_checkpoint(p, *field, &grid);
        torch::serialize::InputArchive ar;
        ar.load_from(p.string());
        torch::Tensor elapsed;
        ar.read("elapsed_seconds", elapsed);
        const int views = std::min<int>(eval_views, test.images.size(0));
        const auto res = render_views(*field, fast, fast.sampler, &grid, test, views);
        curve.push_back({{"checkpoint", name},
                         {"train_seconds", elapsed.item<double>()},
                         {"steps", steps},
                         {"test_views", views},
                         {"test_psnr", res.psnr}});
      }
      out["psnr_against_time"] = curve;
    }
    if (appearance_minutes > 0)
      out["appearance"] = appearance_experiment(fast, train, test, std::min<int>(eval_views, test.images.size(0)),
                                                appearance_minutes);
    std::cout << out.dump(2) << std::endl;
    return 0;
  });
}
