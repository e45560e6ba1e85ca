// vc3d-cubes: writes the cube dataset (course Problem 2) to --output-dir.
#include "tool_main.h"
#include "progress.h"
#include "vc3d/learning/cube_dataset.h"

#include <chrono>
#include <iostream>

namespace {
// Every option of the generator, with its default; --config / --set override them.
const char* kDefaults = R"(
cubes:
  num_cubes: 100
  views_per_cube: 16
  image_size: 256
  points_per_view: 1024
  seed: 0
  min_side: 0.5
  max_side: 1.5
  camera_distance: 4.0
  focal: 2.5
  min_elevation_deg: 10
  max_elevation_deg: 50
noise:
  jitter: 0.02
  outlier_fraction: 0.03
  outlier_margin: 0.5
  holes: 0
  hole_radius: 0.15
)";
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-cubes: generate the cube dataset DIR/{clean,noisy}/<cube>/<view>.{png,ply}"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false);
  int num_cubes = 0;
  long long seed = 0;
  auto* num_cubes_opt = app.add_option("--num-cubes", num_cubes, "number of cubes (default 100)")
                            ->check(vc3d::tools::integer_range(1, 100000));
  auto* seed_opt = app.add_option("--seed", seed, "random seed (default 0)")
                       ->check(vc3d::tools::integer_range(0, 9223372036854775807LL));
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    vc3d::tools::configure_threads(opts.threads);
    auto config = vc3d::tools::load_config(opts, kDefaults);
    if (num_cubes_opt->count()) config.set("cubes.num_cubes=" + std::to_string(num_cubes));
    if (seed_opt->count()) config.set("cubes.seed=" + std::to_string(seed));
    vc3d::learning::CubeDatasetOptions o;
    o.num_cubes = config.get<int>("cubes.num_cubes", o.num_cubes);
    o.views_per_cube = config.get<int>("cubes.views_per_cube", o.views_per_cube);
    o.image_size = config.get<int>("cubes.image_size", o.image_size);
    o.points_per_view = config.get<int>("cubes.points_per_view", o.points_per_view);
    o.seed = config.get<std::uint64_t>("cubes.seed", o.seed);
    o.min_side = config.get<double>("cubes.min_side", o.min_side);
    o.max_side = config.get<double>("cubes.max_side", o.max_side);
    o.camera_distance = config.get<double>("cubes.camera_distance", o.camera_distance);
    o.focal = config.get<double>("cubes.focal", o.focal);
    o.min_elevation_deg = config.get<double>("cubes.min_elevation_deg", o.min_elevation_deg);
    o.max_elevation_deg = config.get<double>("cubes.max_elevation_deg", o.max_elevation_deg);
    o.jitter = config.get<double>("noise.jitter", o.jitter);
    o.outlier_fraction = config.get<double>("noise.outlier_fraction", o.outlier_fraction);
    o.outlier_margin = config.get<double>("noise.outlier_margin", o.outlier_margin);
    o.holes = config.get<int>("noise.holes", o.holes);
    o.hole_radius = config.get<double>("noise.hole_radius", o.hole_radius);
    config.check_all_used();
    vc3d::learning::validate(o);  // bad values: one line, exit 2, before anything is written
    vc3d::tools::begin_run(opts, config);
    const auto start = std::chrono::steady_clock::now();
    vc3d::learning::write_cube_dataset(opts.output_dir, o);
    std::cerr << "vc3d-cubes: wrote " << o.num_cubes << " cubes x " << o.views_per_cube << " views to "
              << opts.output_dir.string() << " in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s\n";
    return 0;
  });
}
